"""Performance-rate functions (Definition 1, eq:mu), ε families and the vanishing leakage σ₂."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pptc.functions import (
    Constant,
    ExponentialEpsilon,
    ExponentialFunnel,
    FlooredExponentialEpsilon,
    PerformanceRate,
    VanishingLeakage,
    performance_function,
    rate_function,
)

pos = st.floats(min_value=1e-2, max_value=1e2, allow_nan=False, allow_infinity=False)
mu_params = st.tuples(pos, pos, st.floats(0.05, 50.0), st.floats(0.05, 10.0)).filter(
    lambda p: abs(p[0] - p[1]) > 1e-3 * max(p[0], p[1])
)


@given(mu_params)
@settings(max_examples=200, deadline=None)
def test_mu_definition_1(p):
    mu0, muT, T, ups = p
    f = PerformanceRate(mu_0=mu0, mu_T=muT, T=T, upsilon=ups)
    assert f.value(0.0) == pytest.approx(mu0, rel=1e-12)
    assert f.derivative(0.0) == 0.0
    after = np.array([T, 1.0001 * T, 2 * T, 10 * T + 5])
    assert np.all(f.value(after) == muT)
    assert np.all(f.derivative(after) == 0.0)
    # strictly monotone on [0, T)
    t = np.linspace(0.0, T, 2001)[:-1]
    d = np.diff(f.value(t))
    assert np.all(d < 0) if muT < mu0 else np.all(d > 0)
    # C¹ at T: the left value tends to μ_T and the left derivative to 0, linearly in h
    # (|μ̇(T − h)| ≈ 2|μ₀ − μ_T| h/(υ²T²), the jump of μ̈ times h).
    for h in (1e-6 * T, 1e-8 * T):
        assert abs(f.value(T - h) - muT) <= 2.0 * abs(mu0 - muT) * (h / (ups * T)) ** 2 + 1e-14 * mu0
        assert abs(f.derivative(T - h)) <= 1.01 * 2.0 * abs(mu0 - muT) * h / (ups**2 * T**2)


@given(mu_params, st.floats(0.01, 0.99))
@settings(max_examples=200, deadline=None)
def test_mu_derivatives_match_finite_differences(p, frac):
    mu0, muT, T, ups = p
    f = PerformanceRate(mu_0=mu0, mu_T=muT, T=T, upsilon=ups)
    t = frac * T
    h = 1e-6 * T
    fd1 = (f.value(t + h) - f.value(t - h)) / (2 * h)
    fd2 = (f.derivative(t + h) - f.derivative(t - h)) / (2 * h)
    scale1 = abs(mu0 - muT) / T
    assert f.derivative(t) == pytest.approx(fd1, rel=1e-5, abs=1e-6 * scale1)
    assert f.second_derivative(t) == pytest.approx(fd2, rel=1e-4, abs=1e-5 * scale1 / T)


def test_mu_vectorised_and_scalar_agree():
    f = PerformanceRate(mu_0=3.0, mu_T=0.2, T=0.5, upsilon=1.0)
    t = np.linspace(0, 1, 11)
    assert np.allclose(f.value(t), [f.value(float(x)) for x in t])
    assert isinstance(f.value(0.3), float)
    assert f.value(t).shape == t.shape


def test_mu_second_derivative_jumps_at_T():
    """μ is C¹ but not C² at T: μ̈(T⁻) = 2(μ₀ − μ_T)/(υ²T²)."""
    mu0, muT, T, ups = 3.0, 0.2, 0.5, 1.0
    f = PerformanceRate(mu_0=mu0, mu_T=muT, T=T, upsilon=ups)
    assert f.second_derivative(T - 1e-9) == pytest.approx(2 * (mu0 - muT) / (ups**2 * T**2), rel=1e-6)
    assert f.second_derivative(T) == 0.0


def test_rho_and_sigma_builders():
    rho = performance_function(3.0, 0.2, 0.5, 1.0)
    sig = rate_function(100.0, 0.5, 0.4)
    assert rho.value(0.0) == 3.0 and rho.value(0.5) == 0.2
    assert sig.value(0.0) == 1.0 and sig.value(0.7) == 100.0
    assert sig.value(0.25) > 1.0 and rho.value(0.25) < 3.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mu_0": 0.0, "mu_T": 1.0, "T": 1.0, "upsilon": 1.0}, "mu_0"),
        ({"mu_0": 1.0, "mu_T": -1.0, "T": 1.0, "upsilon": 1.0}, "mu_T"),
        ({"mu_0": 1.0, "mu_T": 2.0, "T": 0.0, "upsilon": 1.0}, "T must be > 0, got 0.0"),
        ({"mu_0": 1.0, "mu_T": 2.0, "T": -1.0, "upsilon": 1.0}, "T must be > 0"),
        ({"mu_0": 1.0, "mu_T": 2.0, "T": 1.0, "upsilon": 0.0}, "upsilon"),
        ({"mu_0": 1.0, "mu_T": 1.0, "T": 1.0, "upsilon": 1.0}, "differ"),
        ({"mu_0": float("nan"), "mu_T": 1.0, "T": 1.0, "upsilon": 1.0}, "mu_0 must be finite"),
    ],
)
def test_mu_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PerformanceRate(**kwargs)


def test_builders_bad_input():
    with pytest.raises(ValueError, match="sigma_bar must be > 1, got 1.0"):
        rate_function(1.0, 0.5, 0.4)
    with pytest.raises(ValueError, match="sigma_bar must be > 1"):
        rate_function(0.5, 0.5, 0.4)
    with pytest.raises(ValueError, match="rho_T must be < rho_0"):
        performance_function(0.2, 3.0, 0.5)
    with pytest.raises(ValueError, match="rho_0 must be > 0"):
        performance_function(-1.0, 0.2, 0.5)


@given(st.floats(0.01, 5.0), st.floats(0.0, 30.0))
def test_epsilon_families(a, t):
    e = ExponentialEpsilon(rate=a)
    assert e.value(t) == pytest.approx(np.exp(-a * t))
    assert e.derivative(t) == pytest.approx(-a * np.exp(-a * t))
    f = FlooredExponentialEpsilon(rate=a, floor=1e-3)
    assert f.value(0.0) == pytest.approx(1.0)
    assert f.value(t) >= 1e-3 and f.value(t) >= e.value(t) * (1 - 1e-3)
    h = 1e-6
    assert f.derivative(t + h) == pytest.approx((f.value(t + 2 * h) - f.value(t)) / (2 * h), rel=1e-4, abs=1e-9)


def test_epsilon_bad_input():
    with pytest.raises(ValueError, match="epsilon.rate must be > 0, got 0"):
        ExponentialEpsilon(rate=0)
    with pytest.raises(ValueError, match="epsilon.floor must be > 0"):
        FlooredExponentialEpsilon(rate=1.0, floor=0.0)
    with pytest.raises(ValueError, match="epsilon.floor must be < epsilon.initial"):
        FlooredExponentialEpsilon(rate=1.0, floor=2.0)


def test_vanishing_leakage():
    sig = rate_function(100.0, 0.5, 0.2)
    eps = ExponentialEpsilon(rate=0.3)
    s2 = VanishingLeakage(rate=sig, epsilon=eps)
    t = np.array([0.0, 0.1, 0.3, 0.4999])
    assert np.allclose(s2.value(t), sig.value(t))  # σ₂ = σ before T
    assert s2.value(0.5) == pytest.approx(100.0)  # continuous at T since ε(0) = 1
    assert s2.value(0.5 - 1e-9) == pytest.approx(100.0, rel=1e-6)
    for tt in (0.6, 2.0, 20.0):
        assert s2.value(tt) == pytest.approx(100.0 * np.exp(-0.3 * (tt - 0.5)))
        assert s2.derivative(tt) == pytest.approx(-30.0 * np.exp(-0.3 * (tt - 0.5)))
    assert s2.value(40.0) < 1e-3  # it vanishes


def test_exponential_funnel_and_constant():
    f = ExponentialFunnel(rho_0=0.5, rho_inf=0.02, rate=2.0)
    assert f.value(0.0) == pytest.approx(0.5)
    assert f.value(50.0) == pytest.approx(0.02)
    assert f.derivative(0.0) == pytest.approx(-2.0 * 0.48)
    c = Constant(level=100.0)
    assert c.value(3.0) == 100.0 and c.derivative(3.0) == 0.0
    assert np.all(c.value(np.zeros(4)) == 100.0)
    with pytest.raises(ValueError, match="rho_inf must be < rho_0"):
        ExponentialFunnel(rho_0=0.1, rho_inf=0.2, rate=1.0)


@given(mu_params, st.floats(0.0, 2.0))
@settings(max_examples=200, deadline=None)
def test_compiled_mu_equals_the_papers_form(p, frac):
    """The compiled kernel against eq:mu as the paper prints it, (υ²+1)t² + T² − 2Tt in the denominator."""
    mu0, muT, T, ups = p
    t = frac * T
    f = PerformanceRate(mu_0=mu0, mu_T=muT, T=T, upsilon=ups)
    if t < T:
        den = (ups**2 + 1.0) * t * t + T * T - 2.0 * T * t
        want = muT + (mu0 - muT) * (T - t) ** 2 / den
        dwant = (mu0 - muT) * (-2.0 * (T - t) * den - (T - t) ** 2 * (2.0 * (ups**2 + 1.0) * t - 2.0 * T)) / den**2
    else:
        want, dwant = muT, 0.0
    assert f.value(t) == pytest.approx(want, rel=1e-11, abs=1e-13)
    assert f.derivative(t) == pytest.approx(dwant, rel=1e-8, abs=1e-10 * abs(mu0 - muT) / T)
    arr = f.value(np.array([[t, t], [t, t]]))
    assert arr.shape == (2, 2) and np.all(arr == f.value(t))  # arrays keep their shape, same numbers


class _OwnEpsilon:
    """A user's ε(t) without a compiled kernel: σ₂ then composes it in Python."""

    def value(self, t):
        return np.exp(-0.3 * np.asarray(t, dtype=float)) + 0.0

    def derivative(self, t):
        return -0.3 * np.exp(-0.3 * np.asarray(t, dtype=float))


@given(st.floats(0.0, 30.0))
def test_leakage_with_a_users_epsilon_equals_the_compiled_one(t):
    sig = rate_function(100.0, 0.5, 0.2)
    compiled = VanishingLeakage(rate=sig, epsilon=ExponentialEpsilon(rate=0.3))
    own = VanishingLeakage(rate=sig, epsilon=_OwnEpsilon())
    assert compiled.spec is not None and own.spec is None
    assert float(own.value(t)) == pytest.approx(compiled.value(t), rel=1e-13)
    assert float(own.derivative(t)) == pytest.approx(compiled.derivative(t), rel=1e-12, abs=1e-14)
