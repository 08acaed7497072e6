r"""The compiled closed loop: plant, known functions, time functions and the law in machine code.

:func:`pptc.simulate` with ``engine="compiled"`` (or ``"auto"``, when every part can be compiled)
evaluates the closed-loop right-hand side with one call into numba-compiled code, and with the
RK45 solver it also takes the steps in compiled code (:data:`RK45` tableau and step control as
``scipy.integrate.RK45``). Nothing is written twice: the law is :func:`pptc._law.law` (what
:meth:`pptc.PPTCController.evaluate` runs), the time functions are :func:`pptc.functions.time_signal`
(what their ``value``/``derivative`` run), and the plant and chain functions are the user's own
numba functions, which the Python path calls too. Only the wiring is specific to this path.

What can be compiled
--------------------
* the controller: :class:`pptc.PPTCController` whose design's time functions all have a ``spec``
  (every built-in one; a :class:`~pptc.functions.VanishingLeakage` with a built-in ε);
* the chain: every callable (regressors, ψ̂ bounds, Ῡ) a numba ``@njit`` function with the
  signatures of :mod:`pptc.chain` (``pptc.zero_bound`` is one);
* the reference: :class:`~pptc.reference.ConstantReference`, or a
  :class:`~pptc.reference.FunctionReference` of two ``@njit`` functions t → (m,) arrays;
* the plant: ``derivative_kernel(t, x, u)`` and ``chain_state_kernel(t, x)`` attributes, ``@njit``
  functions returning what ``derivative`` and ``chain_state`` return. :class:`KernelPlant` gives the
  methods that call them; a plant with methods of its own is checked against its kernels at t0 by
  :meth:`pptc.simulate.ClosedLoop.initial_state`.

:func:`compile_reason` says, in one line, why a loop cannot be compiled (or returns None).

Why templates
-------------
The wiring calls the user's functions, so it has to be compiled for each set of them. numba cannot
cache closures, and compiling the wiring takes seconds, longer than a whole Example 2 run. So each
piece of wiring is a plain Python *template* whose free names (``PLANT_DERIVATIVE``, ``KNOWN``, ...)
are bound by :func:`instantiate` to the compiled parts, under a name that carries a hash of what
was bound (see :func:`_identity`) and of the time stamps of pptc's kernel files. numba then caches
every instantiation on disk like any module-level function; a new process loads it in milliseconds.
An instance binding anything that cannot be identified this way (a numba function compiled without
``cache=True``, a closure over an array) is compiled without a disk cache, in every process.
"""

# ruff: noqa: F821
from __future__ import annotations

import hashlib
import inspect
import math
import os
import types

import numpy as np
from numba import njit
from numba.extending import is_jitted
from scipy import integrate

from pptc._law import law_into, row_sq_sums
from pptc.controller import PPTCController
from pptc.functions import time_signal
from pptc.reference import ConstantReference, FunctionReference

__all__ = ["CHUNK_STEPS", "CompiledLoop", "KernelPlant", "RK45Dense", "compile_reason", "instantiate", "sources_stamp"]

# Accepted steps per call of the compiled RK45 stepper: control returns to Python between chunks for
# progress reports and Ctrl-C (a chunk takes a few milliseconds).
CHUNK_STEPS = 2000

# Return codes of the compiled stepper.
RUNNING, FINISHED, BREACHED, NONFINITE_RHS, NONFINITE_STATE, STEP_TOO_SMALL = range(6)


# ------------------------------------------------------------------ what can be compiled
def _controller_reason(ctrl) -> str | None:
    if not isinstance(ctrl, PPTCController):
        return f"the controller is a {type(ctrl).__name__}, only PPTCController has a compiled law"
    d = ctrl.design
    for name in ("funnel", "rate", "leakage", "epsilon"):
        if getattr(getattr(d, name), "spec", None) is None:
            return f"design.{name} ({type(getattr(d, name)).__name__}) has no compiled kernel (spec)"
    chain = ctrl.chain
    for name in ("regressors", "psi_state", "psi_dynamic"):
        for i, f in enumerate(getattr(chain, name)):
            if not is_jitted(f):
                return f"chain.{name}[{i}] ({f!r}) is not a numba @njit function"
    ds = chain.dynamic_signal
    if ds is not None and not is_jitted(ds.upsilon_bar):
        return f"chain.dynamic_signal.upsilon_bar ({ds.upsilon_bar!r}) is not a numba @njit function"
    ref = ctrl.reference
    if isinstance(ref, FunctionReference):
        for name in ("y_d", "dy_d"):
            if not is_jitted(getattr(ref, name)):
                return f"reference.{name} is not a numba @njit function"
    elif not isinstance(ref, ConstantReference):
        return f"the reference is a {type(ref).__name__}; only ConstantReference and FunctionReference compile"
    return None


def compile_reason(plant, controller) -> str | None:
    """Why this closed loop cannot be compiled, in one line; None when it can."""
    for name in ("derivative_kernel", "chain_state_kernel"):
        f = getattr(plant, name, None)
        if f is None or not is_jitted(f):
            return f"the plant has no numba @njit {name}"
    return _controller_reason(controller)


# ------------------------------------------------------------------ instantiating templates
_INSTANCES: dict = {}


def _code_digest(code) -> str:
    """A digest of a code object's content (nested code objects by content, not by address)."""
    h = hashlib.sha1(code.co_code)
    for c in code.co_consts:
        h.update((_code_digest(c) if isinstance(c, types.CodeType) else repr(c)).encode())
    h.update(repr((code.co_names, code.co_varnames, code.co_freevars)).encode())
    return h.hexdigest()[:16]


def _identity(value) -> str | None:
    """A string that changes whenever ``value`` (a bound name of a template) could compile differently,
    or None when that cannot be told (the instance is then compiled without a disk cache).

    A user's numba function counts only if it was compiled with ``cache=True``: it then has numba's own
    caching rules (its module globals are frozen when compiled; edits to functions it calls in other
    files are not detected), and no weaker ones. Its identity is its module, name, code, defaults,
    closure constants and its source file's size and time stamp.
    """
    if isinstance(value, bool | int | float | str) or value is None:
        return repr(value)
    if isinstance(value, tuple) and all(isinstance(v, bool | int | float) for v in value):
        return repr(value)
    if getattr(value, "_pptc_uncacheable", False):
        return None
    key = getattr(value, "_pptc_key", None)
    if key is not None:
        return key
    if not is_jitted(value) or type(getattr(value, "_cache", None)).__name__ == "NullCache":
        return None
    fn = value.py_func
    values = [c.cell_contents for c in fn.__closure__ or ()] + list(fn.__defaults__ or ())
    values += [v for _, v in sorted((fn.__kwdefaults__ or {}).items())]
    parts = [_identity(v) for v in values]
    if any(p is None for p in parts):
        return None
    try:
        path = inspect.getsourcefile(fn)
        st = os.stat(path)
    except (TypeError, OSError):
        return None
    code = fn.__code__  # the qualname alone is not unique (two lambdas in one function)
    return (f"{fn.__module__}.{fn.__qualname__}:{code.co_firstlineno}:{_code_digest(code)}"
            f"@{path}:{st.st_size}:{st.st_mtime_ns}({','.join(parts)})")


def _stamp(path: str) -> str:
    st = os.stat(path)
    return f"{os.path.basename(path)}:{st.st_size}:{st.st_mtime_ns}"


def _kernel_sources_stamp() -> str:
    """Size and time stamp of the pptc files whose kernels the templates inline (numba checks only this file)."""
    here = os.path.dirname(os.path.abspath(__file__))
    return ",".join(_stamp(os.path.join(here, name)) for name in ("_law.py", "_dsc_law.py", "functions.py"))


_KERNEL_SOURCES = _kernel_sources_stamp()


def sources_stamp(*modules) -> str:
    """Size and time stamp of every ``.py`` file of these packages or modules (for :func:`instantiate`)."""
    parts = []
    for mod in modules:
        path = getattr(mod, "__file__", None) or str(mod)
        if os.path.basename(path) == "__init__.py":
            folder = os.path.dirname(path)
            parts += [_stamp(os.path.join(folder, f)) for f in sorted(os.listdir(folder)) if f.endswith(".py")]
        else:
            parts.append(_stamp(path))
    return ",".join(parts)


def instantiate(template, inline: bool = False, sources: str = "", **bound):
    """``template`` compiled with its free names bound to ``bound``, disk-cached under a hashed name.

    The name hashes what was bound, the time stamps of pptc's kernel files and ``sources`` (a
    :func:`sources_stamp` of the files whose kernels the template inlines), so that editing the law, a
    time function, a bound user function or one of those files makes a new instance instead of loading
    a stale one (numba's own cache checks only the file of the function it caches).
    """
    idents = {name: _identity(v) for name, v in bound.items()}
    cacheable = all(v is not None for v in idents.values())
    if cacheable:
        digest = hashlib.sha1(repr((_KERNEL_SOURCES, sources, sorted(idents.items()))).encode()).hexdigest()[:16]
        memo_key = (template.__qualname__, digest)
    else:  # the bound objects stay alive in the instance's globals, so their ids are not reused
        memo_key = (template.__qualname__, sources, tuple((k, id(v)) for k, v in sorted(bound.items())))
        digest = f"nocache{len(_INSTANCES)}"
    inst = _INSTANCES.get(memo_key)
    if inst is None:
        glob = dict(template.__globals__)
        glob.update(bound)
        fn = types.FunctionType(template.__code__, glob, template.__name__, template.__defaults__)
        fn.__qualname__ = f"{template.__qualname__}_{digest}"
        fn.__module__ = template.__module__
        inst = njit(cache=cacheable, inline="always" if inline else "never", error_model="numpy")(fn)
        if cacheable:
            inst._pptc_key = f"{template.__module__}.{fn.__qualname__}"
        else:
            inst._pptc_uncacheable = True
        _INSTANCES[memo_key] = inst
    return inst




# ------------------------------------------------------------------ templates (free names are bound above)
# The upper-case names in the templates (F821 for ruff) are bound per instantiation.


@njit(cache=True, error_model="numpy")
def _no_known(x, r, t, phi_sq, psi):
    return None


@njit(cache=True, error_model="numpy")
def _zero_upsilon(x1):
    return np.zeros(x1.shape[0])


def _known_step_t(x, r, t, phi_sq, psi):
    """Fill column STEP of φ_iᵀφ_i and ψ̂_i1 + ψ̂_i2 after the columns before it (PREV)."""
    PREV(x, r, t, phi_sq, psi)
    xbar = x[:, : STEP + 1]
    ph = PHI(xbar, t)
    a = PSI_STATE(xbar, r, t)
    b = PSI_DYNAMIC(xbar, r, t)
    if ph.ndim != 2 or ph.shape[0] != x.shape[0] or a.size != x.shape[0] or b.size != x.shape[0]:
        raise ValueError("a regressor or psi bound of the chain returned the wrong shape (see pptc.chain)")
    row_sq_sums(ph, phi_sq, STEP)  # φ_iᵀφ_i
    for k in range(x.shape[0]):
        psi[k, STEP] = a[k] + b[k]  # ψ̂_i1 + ψ̂_i2


def _function_reference_t(t):
    return Y_D(t), DY_D(t)


def _constant_reference_t(t):
    vals = np.array(VALUES)
    return vals, np.zeros(vals.size)


def _workspace_t():
    """Arrays the law writes into: u, derivative, decay, e, z, omega, alpha, varphi, λ, φᵀφ, ψ, r."""
    return (np.empty(M), np.empty(N_CTRL), np.empty(N_CTRL), np.empty(M), np.empty((M, N)), np.empty((M, N - 1)),
            np.empty((M, N - 1)), np.empty((M, N)), np.empty(M), np.empty((M, N)), np.empty((M, N)), np.zeros(M))


def _controller_t(t, state, x, kinds, P, gains, scal, ws):
    """The law at (t, state, x), written into the workspace ``ws``; returns (ρ, σ₁, σ₂, ε)."""
    rho_p, drho_p = time_signal(kinds[0], P[0], t)
    sigma1, _ = time_signal(kinds[1], P[1], t)
    sigma2, _ = time_signal(kinds[2], P[2], t)
    eps, _ = time_signal(kinds[3], P[3], t)
    y_d, dy_d = REF(t)
    if y_d.size != M or dy_d.size != M:
        raise ValueError("the reference returned arrays of the wrong size (must be (n_chains,))")
    r = ws[11]
    if N_R:
        for k in range(M):
            r[k] = state[O_R + k]
    phi_sq, psi = ws[9], ws[10]
    KNOWN(x, r, t, phi_sq, psi)
    ups = UPSILON(np.ascontiguousarray(x[:, 0]))
    if ups.size != M:
        raise ValueError("the dynamic signal's upsilon_bar returned an array of the wrong size")
    law_into(rho_p, drho_p, sigma1, sigma2, eps, x, y_d, dy_d, state, phi_sq, psi, ups, gains, scal[0], N_R, scal[1],
             scal[2], False, ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[8])
    return rho_p, sigma1, sigma2, eps


def _loop_t(t, y, kinds, P, gains, scal, ws, out):
    """The closed-loop right-hand side [ẋ_plant, ẋ_controller, u²], written into ``out``."""
    xp = y[:N_PLANT]
    x = np.ascontiguousarray(CHAIN_STATE(t, xp))
    if x.shape[0] != M or x.shape[1] != N:
        raise ValueError("the plant's chain_state_kernel returned the wrong shape (must be (n_chains, order))")
    CONTROLLER(t, y[N_PLANT : N_PLANT + N_CTRL], x, kinds, P, gains, scal, ws)
    u, dc = ws[0], ws[1]
    dp = PLANT_DERIVATIVE(t, xp, u)
    if dp.size != N_PLANT:
        raise ValueError("the plant's derivative_kernel returned an array of the wrong size (must be (state_size,))")
    for i in range(N_PLANT):
        out[i] = dp[i]
    for i in range(N_CTRL):
        out[N_PLANT + i] = dc[i]
    for k in range(M):
        out[N_PLANT + N_CTRL + k] = u[k] * u[k]  # ∫u² as a loop state


def _rhs_t(t, y, kinds, P, gains, scal):
    """The right-hand side as a new array (the entry point for Python-stepped solvers)."""
    out = np.empty(y.size)
    LOOP(t, y, kinds, P, gains, scal, WORKSPACE(), out)
    return out


def _signals_t(ts, Y, kinds, P, gains, scal):
    """The outputs of :func:`pptc.simulate` at the samples (ts[k], Y[k]), as the controller's evaluate gives them."""
    n_t = ts.size
    chain = np.empty((n_t, M, N))
    u = np.empty((n_t, M))
    e = np.empty((n_t, M))
    z = np.empty((n_t, M, N))
    omega = np.empty((n_t, M, N - 1))
    alpha = np.empty((n_t, M, N - 1))
    tsig = np.empty((n_t, 4))  # ρ, σ₁, σ₂, ε
    ws = WORKSPACE()
    for k in range(n_t):
        t = ts[k]
        x = np.ascontiguousarray(CHAIN_STATE(t, Y[k, :N_PLANT]))
        if x.shape[0] != M or x.shape[1] != N:
            raise ValueError("the plant's chain_state_kernel returned the wrong shape (must be (n_chains, order))")
        tsig[k, 0], tsig[k, 1], tsig[k, 2], tsig[k, 3] = CONTROLLER(t, Y[k, N_PLANT : N_PLANT + N_CTRL].copy(), x,
                                                                    kinds, P, gains, scal, ws)
        chain[k] = x
        u[k] = ws[0]
        e[k] = ws[3]
        z[k] = ws[4]
        omega[k] = ws[5]
        alpha[k] = ws[6]
    return chain, u, e, z, omega, alpha, tsig


def _max_ratio_t(t, y, kinds, P):
    """max over chains of |z₁| = |x₁ − y_d|/ρ at (t, y)."""
    x = CHAIN_STATE(t, y[:N_PLANT])
    y_d, _ = REF(t)
    rho, _ = time_signal(kinds[0], P[0], t)
    worst = 0.0
    for k in range(x.shape[0]):
        worst = max(worst, abs(x[k, 0] - y_d[k]) / rho)
    return worst


# Dormand–Prince 5(4), the tableau of scipy.integrate.RK45 (nodes C, stages A, weights B, error E, dense P).
_C = np.array(integrate.RK45.C)
_A = np.array(integrate.RK45.A)
_B = np.array(integrate.RK45.B)
_E = np.array(integrate.RK45.E)
_P = np.array(integrate.RK45.P)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk
_ERROR_EXPONENT = -1.0 / (integrate.RK45.error_estimator_order + 1)


def _stages_t(t, h, y, K, y_stage, y_new, kinds, P, gains, scal, ws):
    """Stages 1..6 of a Dormand–Prince step of LOOP from (t, y) with K[0] = f(t, y): K[s] and, at the last,
    the 5th-order solution y_new (FSAL). Returns the first stage whose right-hand side is not finite (0: none)
    and its time. The sums run in the order of scipy's (K[:s].T @ a) * h."""
    n = y.size
    n_stages = _B.size
    for s in range(1, n_stages + 1):
        if s < n_stages:  # stage s at t + c_s h
            t_s = t + _C[s] * h
            for j in range(n):
                acc = 0.0
                for q in range(s):
                    acc += K[q, j] * _A[s, q]
                y_stage[j] = y[j] + acc * h
            LOOP(t_s, y_stage, kinds, P, gains, scal, ws, K[s])
        else:  # the 5th-order solution and f there (FSAL)
            t_s = t + h
            for j in range(n):
                acc = 0.0
                for q in range(n_stages):
                    acc += K[q, j] * _B[q]
                y_new[j] = y[j] + h * acc
            LOOP(t_s, y_new, kinds, P, gains, scal, ws, K[s])
        total = 0.0
        for j in range(n):
            total += K[s, j]
        if not math.isfinite(total) and not np.all(np.isfinite(K[s])):
            return s, t_s
    return 0, t + h


@njit(cache=True, error_model="numpy")
def _error_norm(K, h, y, y_new, rtol, atol):
    """scipy's RMS norm of the embedded error estimate, scaled by atol + max(|y|, |y_new|)·rtol."""
    n = y.size
    sq = 0.0
    for j in range(n):
        acc = 0.0
        for q in range(K.shape[0]):
            acc += K[q, j] * _E[q]
        sc = atol + max(abs(y[j]), abs(y_new[j])) * rtol
        v = acc * h / sc
        sq += v * v
    return math.sqrt(sq) / math.sqrt(n)


@njit(cache=True, error_model="numpy")
def _fill_outputs(t_eval, i_next, t, t_old, h, y, y_old, K, Q, Y_out):
    """The output times t_eval[i_next:] the step (t_old, t] passed: the step end itself or the quartic dense
    output; returns the next output index."""
    if i_next < t_eval.size and t_eval[i_next] <= t:
        _dense(K, Q)
        while i_next < t_eval.size and t_eval[i_next] <= t:
            if t_eval[i_next] == t:
                Y_out[i_next] = y
            else:
                x = (t_eval[i_next] - t_old) / h
                for j in range(y.size):
                    acc = 0.0
                    p = x
                    for c in range(Q.shape[1]):
                        acc += Q[j, c] * p
                        p *= x
                    Y_out[i_next, j] = y_old[j] + h * acc
            i_next += 1
    return i_next


def _rk45_t(t, y0, f0, h_abs, t_bound, rtol, atol, max_step, t_eval, i_next, Y_out, max_steps, kinds, P, gains,
            scal):
    """Up to ``max_steps`` accepted RK45 steps of LOOP from (t, y0, f0 = LOOP(t, y0)), step control as scipy's RK45.

    After each accepted step: a non-finite state stops (NONFINITE_STATE), |z₁| ≥ 1 stops (BREACHED),
    else the output times t_eval[i_next:] passed are filled into Y_out (the step end itself, or the
    quartic dense output). A non-finite right-hand side stops at once (NONFINITE_RHS, with it).
    Returns (code, t, y, f, h_abs, i_next, n_rhs, t_old, y_old, Q, dy_bad); after NONFINITE_RHS, t is the
    stage time and (t_old, y_old) the last accepted state. The sums run in the order of scipy's
    (K[:s].T @ a) * h, so the steps match scipy's up to the rounding of its BLAS dot products.
    """
    n = y0.size
    n_stages = _B.size
    ws = WORKSPACE()
    K = np.empty((n_stages + 1, n))
    Q = np.zeros((n, _P.shape[1]))
    y, y_old, y_new, y_stage = y0.copy(), y0.copy(), np.empty(n), np.empty(n)
    f = f0.copy()
    t_old = t
    n_rhs = 0
    for _ in range(max_steps):
        if t >= t_bound:
            return FINISHED, t, y, f.copy(), h_abs, i_next, n_rhs, t_old, y_old, Q, f.copy()
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs = min(h_abs, max_step) if h_abs > max_step else max(h_abs, min_step)
        rejected = False
        while True:
            if h_abs < min_step:
                return STEP_TOO_SMALL, t, y, f.copy(), h_abs, i_next, n_rhs, t_old, y_old, Q, f.copy()
            t_new = t + h_abs
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            bad, t_s = STAGES(t, h, y, K, y_stage, y_new, kinds, P, gains, scal, ws)
            n_rhs += bad if bad else n_stages
            if bad:
                return NONFINITE_RHS, t_s, y, f.copy(), h_abs, i_next, n_rhs, t, y.copy(), Q, K[bad].copy()
            error_norm = _error_norm(K, h, y, y_new, rtol, atol)
            if error_norm < 1.0:
                factor = _MAX_FACTOR if error_norm == 0.0 else min(_MAX_FACTOR,
                                                                   _SAFETY * error_norm**_ERROR_EXPONENT)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * error_norm**_ERROR_EXPONENT)
            rejected = True
        t_old = t
        y_old, y, y_new = y, y_new, y_old  # rotate the buffers: y_old keeps the step's start
        t = t_new
        f[:] = K[n_stages]  # FSAL: the next step's first stage (K stays this step's, for the dense output)
        if not np.all(np.isfinite(y)):
            return NONFINITE_STATE, t, y, f.copy(), h_abs, i_next, n_rhs, t_old, y_old, _dense(K, Q), f.copy()
        if RATIO(t, y, kinds, P) >= 1.0:
            return BREACHED, t, y, f.copy(), h_abs, i_next, n_rhs, t_old, y_old, _dense(K, Q), f.copy()
        i_next = _fill_outputs(t_eval, i_next, t, t_old, h, y, y_old, K, Q, Y_out)
    code = FINISHED if t >= t_bound else RUNNING
    return code, t, y, f.copy(), h_abs, i_next, n_rhs, t_old, y_old, Q, f.copy()


@njit(cache=True, error_model="numpy")
def _dense(K, Q):
    """Q = Kᵀ P, the coefficients of the quartic dense output (written into Q, returned)."""
    for j in range(Q.shape[0]):
        for c in range(Q.shape[1]):
            acc = 0.0
            for q in range(K.shape[0]):
                acc += K[q, j] * _P[q, c]
            Q[j, c] = acc
    return Q


class RK45Dense:
    """The dense output of one compiled RK45 step (the same quartic as scipy's ``RkDenseOutput``)."""

    def __init__(self, t_old: float, t: float, y_old: np.ndarray, Q: np.ndarray):
        self.t_old, self.h, self.y_old, self.Q = t_old, t - t_old, y_old, Q

    def __call__(self, t: float) -> np.ndarray:
        x = (t - self.t_old) / self.h
        return self.y_old + self.h * (self.Q @ np.cumprod(np.full(self.Q.shape[1], x)))


class KernelPlant:
    """Base class of a plant given by its numba kernels: ``derivative`` and ``chain_state`` call them.

    A subclass sets ``state_size`` and the two kernels (``staticmethod(f)`` of ``@njit`` functions
    ``derivative_kernel(t, x, u) -> (state_size,)`` and ``chain_state_kernel(t, x) -> (m, n)``); both
    engines of :func:`pptc.simulate` then evaluate the same functions.
    """

    state_size: int

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.derivative_kernel(float(t), np.asarray(x, dtype=float), np.asarray(u, dtype=float))

    def chain_state(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.chain_state_kernel(float(t), np.asarray(x, dtype=float))


class CompiledLoop:
    """The compiled closed loop [x_plant, x_controller, ∫u²] (see the module docstring).

    ``loop(t, y)`` is the right-hand side; :meth:`rk45_chunk` takes compiled RK45 steps.

    Parameters
    ----------
    plant, controller
        As for :func:`pptc.simulate`; :func:`compile_reason` must return None for them.
    """

    def __init__(self, plant, controller):
        reason = compile_reason(plant, controller)
        if reason is not None:
            raise TypeError(f"this closed loop cannot be compiled: {reason}")
        chain, ref = controller.chain, controller.reference
        ds = chain.dynamic_signal
        if isinstance(ref, ConstantReference):
            ref_k = instantiate(_constant_reference_t, VALUES=tuple(float(v) for v in ref.values))
        else:
            ref_k = instantiate(_function_reference_t, Y_D=ref.y_d, DY_D=ref.dy_d)
        known = _no_known
        for i in range(chain.order):
            known = instantiate(_known_step_t, inline=True, PREV=known, STEP=i, PHI=chain.regressors[i],
                                 PSI_STATE=chain.psi_state[i], PSI_DYNAMIC=chain.psi_dynamic[i])
        m, n, n_r = controller.m, controller.n, controller._n_r
        upsilon = ds.upsilon_bar if ds is not None else _zero_upsilon
        ctrl_k = instantiate(_controller_t, inline=True, KNOWN=known, UPSILON=upsilon, REF=ref_k, M=m, N=n, N_R=n_r,
                              O_R=controller._r_slice.start)
        sizes = dict(N_PLANT=int(plant.state_size), N_CTRL=controller.layout.size, M=m)
        ws_k = instantiate(_workspace_t, M=m, N=n, N_CTRL=sizes["N_CTRL"])
        loop_k = instantiate(_loop_t, N=n, PLANT_DERIVATIVE=plant.derivative_kernel,
                              CHAIN_STATE=plant.chain_state_kernel, CONTROLLER=ctrl_k, **sizes)
        self.rhs_kernel = instantiate(_rhs_t, LOOP=loop_k, WORKSPACE=ws_k)
        ratio_k = instantiate(_max_ratio_t, CHAIN_STATE=plant.chain_state_kernel, REF=ref_k,
                               N_PLANT=sizes["N_PLANT"])
        stages_k = instantiate(_stages_t, inline=True, LOOP=loop_k)
        self.rk45_kernel = instantiate(_rk45_t, STAGES=stages_k, WORKSPACE=ws_k, RATIO=ratio_k)
        self.signals_kernel = instantiate(_signals_t, CHAIN_STATE=plant.chain_state_kernel, CONTROLLER=ctrl_k,
                                           WORKSPACE=ws_k, N=n, **sizes)
        law = controller.law_arguments()
        self.args = (law.kinds, law.specs, law.gains, np.array([law.scale, law.c_bar, law.d]))

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        return self.rhs_kernel(float(t), y, *self.args)

    def signals(self, t: np.ndarray, Y: np.ndarray) -> dict:
        """The outputs at samples (t[k], Y[k]): chain_state, u, e, z, omega, alpha, rho, sigma1, sigma2, epsilon."""
        chain, u, e, z, omega, alpha, tsig = self.signals_kernel(np.ascontiguousarray(t, dtype=float),
                                                                 np.ascontiguousarray(Y, dtype=float), *self.args)
        return dict(chain_state=chain, u=u, e=e, z=z, omega=omega, alpha=alpha, rho=tsig[:, 0], sigma1=tsig[:, 1],
                    sigma2=tsig[:, 2], epsilon=tsig[:, 3])

    def rk45_chunk(self, t, y, f, h_abs, t_bound, rtol, atol, max_step, t_eval, i_next, Y_out,
                   max_steps=CHUNK_STEPS):
        """Compiled RK45 steps (see ``_rk45_t``); returns (code, t, y, f, h_abs, i_next, n_rhs, t_old, y_old, Q, dy)."""
        return self.rk45_kernel(float(t), y, f, float(h_abs), float(t_bound), float(rtol), float(atol),
                                float(max_step), t_eval, int(i_next), Y_out, int(max_steps), *self.args)
