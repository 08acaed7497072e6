r"""Time functions of the method: performance-rate functions, ε families, the vanishing leakage.

Every function here is a small frozen dataclass with ``value(t)`` and ``derivative(t)``
(the :class:`TimeFunction` protocol), vectorised over ``t`` (scalar in, float out;
array in, array out). The value and derivative of the built-in functions come from one compiled
kernel, :func:`time_signal` (numba), which the compiled closed loop of :mod:`pptc.compiled` calls
too; each class names its kernel parameters in ``spec``.

* :class:`PerformanceRate` -- μ(t) of Definition 1, the example ``eq:mu``, with exact first
  and second derivatives. :func:`performance_function` builds ρ(t) (decreasing, ρ₀ → ρ_T) and
  :func:`rate_function` builds σ(t) (increasing, 1 → σ̄) from it.
* :class:`ExponentialEpsilon` and :class:`FlooredExponentialEpsilon` -- ε(t) of Definition 2.
* :class:`VanishingLeakage` -- σ₂(t) = σ(t) for t < T and σ̄·ε(t − T) for t ≥ T (below ``eq:gamma1``).
* :class:`ExponentialFunnel` and :class:`Constant` -- the classic PPC funnel and constant gains,
  used by baselines and ablations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np
from numba import njit

from pptc._validate import finite, positive

__all__ = [
    "Constant",
    "ExponentialEpsilon",
    "ExponentialFunnel",
    "FlooredExponentialEpsilon",
    "PerformanceRate",
    "TimeFunction",
    "VanishingLeakage",
    "performance_function",
    "rate_function",
]


@runtime_checkable
class TimeFunction(Protocol):
    """A scalar function of time with its first derivative, vectorised over ``t``."""

    def value(self, t): ...

    def derivative(self, t): ...


def _out(t, arr):
    """Return a Python float for scalar ``t`` and an array otherwise."""
    return float(arr) if np.ndim(t) == 0 else arr


# ------------------------------------------------------------------ compiled kernels
# The value and derivative of every built-in time function are computed by one compiled kernel,
# ``time_signal(kind, p, t)``: the classes below call it from Python (scalars and arrays), and the
# compiled closed loop (pptc.compiled) calls it from machine code. ``spec`` gives (kind, p).
KIND_PERFORMANCE_RATE, KIND_EXP_EPSILON, KIND_FLOORED_EPSILON, KIND_LEAKAGE, KIND_EXP_FUNNEL, KIND_CONSTANT = range(6)
SPEC_SIZE = 8  # length of a parameter vector p


@njit(cache=True, error_model="numpy")
def _mu(t, mu0, muT, T, upsilon):
    """(μ, μ̇) of eq:mu."""
    if t < T:
        v2 = upsilon * upsilon
        a = T - t
        D = a * a + v2 * t * t  # = (υ²+1)t² + T² − 2Tt > 0
        return muT + (mu0 - muT) * (a * a / D), (mu0 - muT) * (-2.0 * v2 * T * t * a / (D * D))
    return muT, 0.0


@njit(cache=True, error_model="numpy")
def _epsilon(kind, a, b, c, t):
    """(ε, ε̇): kind 1 ε₀e^{−at} with p = (a, ε₀); kind 2 ε_min + (ε₀ − ε_min)e^{−at} with p = (a, ε_min, ε₀)."""
    decay = math.exp(-a * t)
    if kind == 1:
        return b * decay, -a * b * decay
    return b + (c - b) * decay, -a * (c - b) * decay


@njit(cache=True, error_model="numpy")
def time_signal(kind, p, t):
    """(value, derivative) at t of the built-in time function ``kind`` with parameters ``p``."""
    if kind == 0:  # PerformanceRate (μ₀, μ_T, T, υ)
        return _mu(t, p[0], p[1], p[2], p[3])
    if kind == 1 or kind == 2:  # ExponentialEpsilon, FlooredExponentialEpsilon
        return _epsilon(kind, p[0], p[1], p[2], t)
    if kind == 3:  # VanishingLeakage: σ(t) for t < T, σ̄ ε(t − T) after (μ₀, σ̄, T, υ, ε kind, ε p)
        if t < p[2]:
            return _mu(t, p[0], p[1], p[2], p[3])
        v, d = _epsilon(int(p[4]), p[5], p[6], p[7], t - p[2])
        return p[1] * v, p[1] * d
    if kind == 4:  # ExponentialFunnel (ρ₀, ρ_∞, l)
        decay = math.exp(-p[2] * t)
        return (p[0] - p[1]) * decay + p[1], -p[2] * (p[0] - p[1]) * decay
    return p[0], 0.0  # Constant (level)


@njit(cache=True, error_model="numpy")
def _time_signal_array(kind, p, t):
    out = np.empty((2, t.size))
    for k in range(t.size):
        out[0, k], out[1, k] = time_signal(kind, p, t[k])
    return out


def _spec(kind: int, *params: float) -> tuple[int, np.ndarray]:
    p = np.zeros(SPEC_SIZE)
    p[: len(params)] = params
    p.flags.writeable = False
    return kind, p


def _evaluate(spec: tuple[int, np.ndarray], t, which: int):
    """Column ``which`` (0 value, 1 derivative) of ``time_signal`` at t (float in, float out; array in, array out)."""
    kind, p = spec
    if np.ndim(t) == 0:
        return float(time_signal(kind, p, float(t))[which])
    t_arr = np.asarray(t, dtype=float)
    return _time_signal_array(kind, p, np.ascontiguousarray(t_arr.ravel()))[which].reshape(t_arr.shape)


@dataclass(frozen=True)
class PerformanceRate:
    r"""The performance-rate function μ(t) of Definition 1, in the form of ``eq:mu``.

    .. math::

        μ(t) = μ_T + \frac{(μ_0-μ_T)(T-t)^2}{(υ^2+1)t^2 + T^2 - 2Tt},\ t < T; \qquad μ(t) = μ_T,\ t ≥ T.

    The denominator equals (T−t)² + υ²t² > 0, so with f = (T−t)²/((T−t)² + υ²t²)

    .. math::  \dot f = -\frac{2υ^2 T\,t\,(T-t)}{((T-t)^2+υ^2t^2)^2},

    which vanishes at t = 0 (μ̇(0) = 0) and at t = T (μ is C¹ at T). The second derivative
    jumps at T (from 2(μ₀−μ_T)/(υ²T²) to 0): μ is C¹, not C².

    Parameters
    ----------
    mu_0 : float
        Initial value μ(0) > 0.
    mu_T : float
        Final value μ(t) for t ≥ T, > 0 and different from ``mu_0``.
    T : float
        Prescribed time, > 0 [s].
    upsilon : float
        Shape parameter υ > 0 (small υ: μ stays near μ₀ longer, then moves fast).
    """

    mu_0: float
    mu_T: float
    T: float
    upsilon: float

    def __post_init__(self):
        object.__setattr__(self, "mu_0", positive("mu_0", self.mu_0))
        object.__setattr__(self, "mu_T", positive("mu_T", self.mu_T))
        object.__setattr__(self, "T", positive("T", self.T))
        object.__setattr__(self, "upsilon", positive("upsilon", self.upsilon))
        if self.mu_0 == self.mu_T:
            raise ValueError(f"mu_0 and mu_T must differ (Definition 1 needs a strictly monotone μ), got {self.mu_0}")

    @cached_property
    def spec(self) -> tuple[int, np.ndarray]:
        """(kind, parameters) of the compiled kernel :func:`time_signal`."""
        return _spec(KIND_PERFORMANCE_RATE, self.mu_0, self.mu_T, self.T, self.upsilon)

    def value(self, t):
        """μ(t)."""
        return _evaluate(self.spec, t, 0)

    def derivative(self, t):
        """μ̇(t), exact."""
        return _evaluate(self.spec, t, 1)

    def _parts(self, t):
        t = np.asarray(t, dtype=float)
        T, v2 = self.T, self.upsilon**2
        before = t < T
        tt = np.where(before, t, 0.0)  # keep the formula away from t ≥ T
        a = T - tt
        D = a * a + v2 * tt * tt
        return t, before, tt, a, D, v2

    def second_derivative(self, t):
        """μ̈(t), exact for t ≠ T (at t = T the right-hand value 0 is returned)."""
        t, before, tt, a, D, v2 = self._parts(t)
        T = self.T
        N = -2.0 * v2 * T * tt * a
        dN = -2.0 * v2 * T * (T - 2.0 * tt)
        dD = -2.0 * a + 2.0 * v2 * tt
        d2f = np.where(before, dN / (D * D) - 2.0 * N * dD / (D * D * D), 0.0)
        return _out(t, (self.mu_0 - self.mu_T) * d2f)


def performance_function(rho_0: float, rho_T: float, T: float, upsilon: float = 1.0) -> PerformanceRate:
    """The performance function ρ(t) = μ(t) with μ₀ = ρ₀ > ρ_T = μ_T > 0 (decreasing funnel)."""
    rho_0 = positive("rho_0", rho_0)
    rho_T = positive("rho_T", rho_T)
    if not rho_T < rho_0:
        raise ValueError(f"rho_T must be < rho_0 (a shrinking funnel), got rho_T={rho_T}, rho_0={rho_0}")
    return PerformanceRate(mu_0=rho_0, mu_T=rho_T, T=T, upsilon=upsilon)


def rate_function(sigma_bar: float, T: float, upsilon: float) -> PerformanceRate:
    """The rate function σ(t) = μ(t) with μ₀ = 1 and μ_T = σ̄ > 1 (increasing)."""
    sigma_bar = finite("sigma_bar", sigma_bar)
    if not sigma_bar > 1.0:
        raise ValueError(f"sigma_bar must be > 1, got {sigma_bar}")
    return PerformanceRate(mu_0=1.0, mu_T=sigma_bar, T=T, upsilon=upsilon)


@dataclass(frozen=True)
class ExponentialEpsilon:
    """ε(t) = ε₀·exp(−a t) (Definition 2: positive, integrable, bounded derivative).

    Parameters
    ----------
    rate : float
        Decay rate a > 0 [1/s].
    initial : float
        ε(0) > 0. The paper uses 1 (so that σ₂ is continuous at T).
    """

    rate: float
    initial: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "rate", positive("epsilon.rate", self.rate))
        object.__setattr__(self, "initial", positive("epsilon.initial", self.initial))

    @cached_property
    def spec(self) -> tuple[int, np.ndarray]:
        return _spec(KIND_EXP_EPSILON, self.rate, self.initial)

    def value(self, t):
        return _evaluate(self.spec, t, 0)

    def derivative(self, t):
        return _evaluate(self.spec, t, 1)


@dataclass(frozen=True)
class FlooredExponentialEpsilon:
    """ε(t) = ε_min + (ε₀ − ε_min)·exp(−a t), a floor ε_min > 0 (the paper's last remark).

    The floor keeps the law smooth (no chattering once ε would be tiny) at the price of
    Definition 2's integrability: the leakage σ₂ → σ̄ ε_min no longer vanishes, so the errors
    are ultimately bounded instead of converging asymptotically.
    """

    rate: float
    floor: float
    initial: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "rate", positive("epsilon.rate", self.rate))
        object.__setattr__(self, "floor", positive("epsilon.floor", self.floor))
        object.__setattr__(self, "initial", positive("epsilon.initial", self.initial))
        if not self.floor < self.initial:
            raise ValueError(f"epsilon.floor must be < epsilon.initial={self.initial}, got {self.floor}")

    @cached_property
    def spec(self) -> tuple[int, np.ndarray]:
        return _spec(KIND_FLOORED_EPSILON, self.rate, self.floor, self.initial)

    def value(self, t):
        return _evaluate(self.spec, t, 0)

    def derivative(self, t):
        return _evaluate(self.spec, t, 1)


@dataclass(frozen=True)
class VanishingLeakage:
    """σ₂(t): equal to the rate function σ(t) for t < T, then σ̄·ε(t − T) (text below ``eq:gamma1``).

    Parameters
    ----------
    rate : PerformanceRate
        The rate function σ(t) (its ``T`` and ``mu_T`` = σ̄ are used).
    epsilon : TimeFunction
        The ε(t) family that makes the leakage vanish after T.
    """

    rate: PerformanceRate
    epsilon: TimeFunction

    def __post_init__(self):
        if not isinstance(self.rate, PerformanceRate):
            raise TypeError(f"leakage rate must be a PerformanceRate (its T and sigma_bar are used), got {self.rate!r}")
        if not isinstance(self.epsilon, TimeFunction):
            raise TypeError(f"leakage epsilon must have value(t) and derivative(t), got {self.epsilon!r}")

    @cached_property
    def spec(self) -> tuple[int, np.ndarray] | None:
        """The compiled kernel's (kind, parameters) when ε is a built-in family, else None."""
        eps = getattr(self.epsilon, "spec", None)
        if not isinstance(self.epsilon, ExponentialEpsilon | FlooredExponentialEpsilon) or eps is None:
            return None
        r = self.rate
        return _spec(KIND_LEAKAGE, r.mu_0, r.mu_T, r.T, r.upsilon, eps[0], *eps[1][:3])

    def value(self, t):
        if self.spec is not None:
            return _evaluate(self.spec, t, 0)
        t_arr = np.asarray(t, dtype=float)
        T = self.rate.T
        after = self.rate.mu_T * np.asarray(self.epsilon.value(np.maximum(t_arr - T, 0.0)))
        return _out(t, np.where(t_arr < T, self.rate.value(t_arr), after))

    def derivative(self, t):
        if self.spec is not None:
            return _evaluate(self.spec, t, 1)
        t_arr = np.asarray(t, dtype=float)
        T = self.rate.T
        after = self.rate.mu_T * np.asarray(self.epsilon.derivative(np.maximum(t_arr - T, 0.0)))
        return _out(t, np.where(t_arr < T, self.rate.derivative(t_arr), after))


@dataclass(frozen=True)
class ExponentialFunnel:
    """The classic prescribed-performance funnel ρ(t) = (ρ₀ − ρ_∞)·exp(−l t) + ρ_∞ (Bechlioulis & Rovithakis 2008)."""

    rho_0: float
    rho_inf: float
    rate: float

    def __post_init__(self):
        object.__setattr__(self, "rho_0", positive("rho_0", self.rho_0))
        object.__setattr__(self, "rho_inf", positive("rho_inf", self.rho_inf))
        object.__setattr__(self, "rate", positive("funnel rate l", self.rate))
        if not self.rho_inf < self.rho_0:
            raise ValueError(f"rho_inf must be < rho_0, got rho_inf={self.rho_inf}, rho_0={self.rho_0}")

    @cached_property
    def spec(self) -> tuple[int, np.ndarray]:
        return _spec(KIND_EXP_FUNNEL, self.rho_0, self.rho_inf, self.rate)

    def value(self, t):
        return _evaluate(self.spec, t, 0)

    def derivative(self, t):
        return _evaluate(self.spec, t, 1)


@dataclass(frozen=True)
class Constant:
    """A constant function of time (e.g. σ₁ ≡ σ̄ or a constant leakage in the ablations)."""

    level: float

    def __post_init__(self):
        object.__setattr__(self, "level", finite("level", self.level))

    @cached_property
    def spec(self) -> tuple[int, np.ndarray]:
        return _spec(KIND_CONSTANT, self.level)

    def value(self, t):
        return _evaluate(self.spec, t, 0)

    def derivative(self, t):
        return _evaluate(self.spec, t, 1)
