"""The compiled RK45 of :mod:`pptc.compiled`: scipy's Dormand–Prince 5(4) tableau and step control, in numba.

``rk45_t`` and ``stages_t`` are templates (see :mod:`pptc._templates`): LOOP, STAGES, WORKSPACE and RATIO
are bound by :class:`pptc.compiled.CompiledLoop`. The tableau and the step control are scipy's, written
out here (tests check them against ``scipy.integrate.RK45``), so this module imports no scipy.
"""

# ruff: noqa: F821
from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit

__all__ = ["BREACHED", "FINISHED", "NONFINITE_RHS", "NONFINITE_STATE", "RUNNING", "STEP_TOO_SMALL", "RK45Dense",
           "rk45_t", "stages_t", "start"]

# Return codes of the compiled stepper.
RUNNING, FINISHED, BREACHED, NONFINITE_RHS, NONFINITE_STATE, STEP_TOO_SMALL = range(6)

# Dormand–Prince 5(4) (Dormand & Prince 1980; the dense output of Shampine 1986): nodes C, stages A,
# weights B, error E, dense P, written out as scipy.integrate.RK45 has them (a test checks that they are
# equal bit for bit), so that importing this module does not import scipy.integrate (about 0.15 s).
_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])
_ERROR_ESTIMATOR_ORDER = 4
_EPS = np.finfo(float).eps


def _rms(x: np.ndarray) -> float:
    """The RMS norm of scipy's solvers (``scipy.integrate._ivp.common.norm``)."""
    return np.linalg.norm(x) / x.size ** 0.5


def start(fun, t0: float, y0: np.ndarray, t_bound: float, rtol: float, atol: float, max_step: float):
    """What ``scipy.integrate.RK45(fun, t0, y0, t_bound, rtol=, atol=, max_step=)`` computes before its first
    step, the same float operations (tests compare them): the tolerances (rtol raised to 100 ε with scipy's
    warning), f0 = fun(t0, y0) and the first step size of Hairer, Nørsett & Wanner (Solving ODEs I, II.4),
    which costs one more right-hand side. Returns (rtol, f0, h_abs).
    """
    if rtol < 100 * _EPS:
        warnings.warn("At least one element of `rtol` is too small. "
                      f"Setting `rtol = np.maximum(rtol, {100 * _EPS})`.", stacklevel=3)
        rtol = max(rtol, 100 * _EPS)
    f0 = np.asarray(fun(t0, y0), dtype=float)
    if y0.size == 0:
        return rtol, f0, np.inf
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return rtol, f0, 0.0
    direction = np.sign(t_bound - t0)
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, interval)
    f1 = np.asarray(fun(t0 + h0 * direction, y0 + h0 * direction * f0), dtype=float)
    d2 = _rms((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / (_ERROR_ESTIMATOR_ORDER + 1))
    return rtol, f0, min(100 * h0, h1, interval, max_step)


_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk
_ERROR_EXPONENT = -1.0 / (_ERROR_ESTIMATOR_ORDER + 1)


def stages_t(t, h, y, K, y_stage, y_new, kinds, P, gains, scal, ws):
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


def rk45_t(t, y0, f0, h_abs, t_bound, rtol, atol, max_step, t_eval, i_next, Y_out, max_steps, kinds, P, gains,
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
