"""The proposed controller: bad input, state layout, vectorisation over chains, any order n."""

import numpy as np
import pytest

import pptc
from pptc import (
    ConstantReference,
    DynamicSignal,
    ExponentialEpsilon,
    FunctionReference,
    PPTCController,
    PPTCDesign,
    StrictFeedbackChain,
)


def linear_regressor(xbar, t):
    return xbar[:, -1:]  # φ_i = x_i


def chain_of(n, g_lower=None, **kw):
    return StrictFeedbackChain(
        order=n, g_lower=g_lower or (1.0,) * n, regressors=(linear_regressor,) * n, regressor_sizes=(1,) * n, **kw
    )


def design(**kw):
    base = dict(T=1.0, rho_0=1.0, rho_T=0.05, sigma_bar=20.0, upsilon_sigma=0.4)
    base.update(kw)
    return PPTCDesign.paper(**base)


# ------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"T": 0.0}, "T must be > 0, got 0.0"),
        ({"T": -2.0}, "T must be > 0, got -2.0"),
        ({"rho_0": 0.0}, "rho_0 must be > 0, got 0.0"),
        ({"rho_T": -0.1}, "rho_T must be > 0, got -0.1"),
        ({"sigma_bar": 1.0}, "sigma_bar must be > 1, got 1.0"),
        ({"varsigma_z": 0.0}, "varsigma_z must be > 0, got 0.0"),
        ({"varsigma_z": 0.4}, r"varsigma_z\[0\] must be > 1/2"),
        ({"varsigma_omega": -1.0}, "varsigma_omega must be > 0, got -1.0"),
        ({"iota_theta": 0.0}, "iota_theta must be > 0, got 0.0"),
        ({"iota_gamma": (0.1, -0.2)}, r"iota_gamma\[1\] must be > 0, got -0.2"),
        ({"state_scale": 0.0}, "state_scale must be > 0, got 0.0"),
    ],
)
def test_design_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        design(**kw)


def test_epsilon_must_be_positive():
    with pytest.raises(ValueError, match="epsilon.rate must be > 0"):
        design(epsilon=ExponentialEpsilon(rate=-0.3))

    class NegativeEps:
        def value(self, t):
            return -1.0

        def derivative(self, t):
            return 0.0

    d = design()
    bad = PPTCDesign(funnel=d.funnel, rate=d.rate, leakage=d.leakage, epsilon=NegativeEps())
    c = PPTCController(chain_of(1), bad, ConstantReference((0.0,)))
    with pytest.raises(ValueError, match=r"epsilon\(t0=0.0\) must be finite and > 0, got -1.0"):
        c.initial_state(0.0, np.array([[0.1]]))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"order": 0, "g_lower": (), "regressors": (), "regressor_sizes": ()}, "order must be an integer >= 1, got 0"),
        ({"order": 2, "g_lower": (1.0, 0.0)}, r"g_lower\[1\] must be > 0, got 0.0"),
        ({"order": 2, "g_lower": (1.0, -3.0)}, r"g_lower\[1\] must be > 0, got -3.0"),
        ({"order": 2, "g_lower": (1.0,)}, "g_lower must have order=2 entries, got 1"),
        ({"order": 2, "regressor_sizes": (1, -1)}, r"regressor_sizes\[1\] must be an integer >= 0"),
        ({"order": 2, "psi_state": (pptc.zero_bound,)}, "psi_state must be empty or have order=2 entries"),
    ],
)
def test_chain_bad_input(kw, match):
    base = {"order": 2, "g_lower": (1.0, 1.0), "regressors": (linear_regressor,) * 2, "regressor_sizes": (1, 1)}
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        StrictFeedbackChain(**base)


def test_dynamic_signal_bad_input():
    with pytest.raises(ValueError, match="dynamic_signal.c_bar must be > 0, got 0"):
        DynamicSignal(c_bar=0, upsilon_bar=lambda x: x, d=0.1)
    with pytest.raises(ValueError, match="dynamic_signal.d must be >= 0, got -1"):
        DynamicSignal(c_bar=1, upsilon_bar=lambda x: x, d=-1)


def test_initial_error_outside_funnel_is_rejected():
    c = PPTCController(chain_of(2), design(rho_0=0.5), ConstantReference((0.0,)))
    with pytest.raises(ValueError, match=r"\|e\(0\)\| = \|x1 - y_d\| = 0.5 >= rho\(0\) = 0.5"):
        c.initial_state(0.0, np.array([[0.5, 0.0]]))
    with pytest.raises(ValueError, match=r"\|e\(0\)\| = .*0.7 >= rho\(0\) = 0.5"):
        c.initial_state(0.0, np.array([[-0.7, 0.0]]))


def test_regressor_shape_and_finiteness_are_checked():
    wrong = StrictFeedbackChain(order=1, g_lower=(1.0,), regressors=(lambda xb, t: np.zeros((1, 2)),),
                                regressor_sizes=(1,))
    c = PPTCController(wrong, design(), ConstantReference((0.0,)))
    with pytest.raises(ValueError, match=r"regressors\[0\] must return shape \(1, 1\), got \(1, 2\)"):
        c.initial_state(0.0, np.array([[0.1]]))
    nan = StrictFeedbackChain(order=1, g_lower=(1.0,), regressors=(lambda xb, t: np.full((1, 1), np.nan),),
                              regressor_sizes=(1,))
    c = PPTCController(nan, design(), ConstantReference((0.0,)))
    with pytest.raises(ValueError, match=r"regressors\[0\] returned a non-finite value"):
        c.initial_state(0.0, np.array([[0.1]]))
    badpsi = chain_of(1, psi_dynamic=(lambda xb, r, t: np.zeros(3),))
    c = PPTCController(badpsi, design(), ConstantReference((0.0,)))
    with pytest.raises(ValueError, match=r"psi_dynamic\[0\] must return shape \(1,\), got \(3,\)"):
        c.initial_state(0.0, np.array([[0.1]]))


def test_chain_state_shape_is_checked():
    c = PPTCController(chain_of(2), design(), ConstantReference((0.0, 0.0)), n_chains=2)
    with pytest.raises(ValueError, match=r"chain states must have shape \(n_chains, order\) = \(2, 2\), got \(2,\)"):
        c.initial_state(0.0, np.array([0.1, 0.2]))


# ------------------------------------------------------------------------------------------- structure
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_initial_filters_equal_virtual_controls(n):
    """α^c_j(0) = α_j(0) (eq:filter1, eq:filteri): every ω_j(0) = 0 and α̇^c_j(0) = 0."""
    c = PPTCController(chain_of(n), design(), ConstantReference((0.0,)))
    x0 = np.array([[0.3, -0.2, 0.5, 0.1][:n]])
    s0 = c.initial_state(0.0, x0)
    sig = c.evaluate(0.0, s0, x0)
    assert sig.omega.shape == (1, n - 1)
    assert np.all(sig.omega == 0.0)
    alpha_c, _theta_hat, _gamma_hat, _r = c.layout.unpack(s0)
    assert np.array_equal(alpha_c, sig.alpha)
    assert np.all(c.layout.unpack(sig.derivative)[0] == 0.0)
    assert c.layout.size == (n - 1) + n + (n - 1)
    assert sig.z.shape == (1, n) and sig.u.shape == (1,)


def test_vectorised_chains_equal_separate_evaluations():
    n, m = 3, 5
    rng = np.random.default_rng(1)
    x0 = rng.uniform(-0.4, 0.4, size=(m, n))
    yd = rng.uniform(-0.2, 0.2, size=m)
    ref = FunctionReference(lambda t: yd * np.cos(t), lambda t: -yd * np.sin(t))
    big = PPTCController(chain_of(n), design(), ref, n_chains=m)
    s_big = big.initial_state(0.0, x0)
    s_big = s_big + rng.uniform(0, 0.1, size=s_big.shape)  # off the initial manifold
    t = 0.37
    sig_big = big.evaluate(t, s_big, x0)
    ab, tb, gb, _ = big.layout.unpack(s_big)
    for k in range(m):
        refk = FunctionReference(lambda t, k=k: np.array([yd[k] * np.cos(t)]),
                                 lambda t, k=k: np.array([-yd[k] * np.sin(t)]))
        one = PPTCController(chain_of(n), design(), refk, n_chains=1)
        s1 = one.layout.pack(alpha_c=ab[k : k + 1], theta_hat=tb[k : k + 1], gamma_hat=gb[k : k + 1],
                             r=np.zeros((1, 0)))
        sig1 = one.evaluate(t, s1, x0[k : k + 1])
        assert np.allclose(sig1.u, sig_big.u[k], rtol=1e-13, atol=0)
        d1 = one.layout.unpack(sig1.derivative)
        db = big.layout.unpack(sig_big.derivative)
        for a, b in zip(d1, db, strict=True):
            assert np.allclose(a[0], b[k], rtol=1e-13, atol=1e-300)


def test_state_scale_one_is_the_paper_law_and_scale_changes_it():
    x0 = np.array([[0.3, -0.2]])
    c1 = PPTCController(chain_of(2), design(), ConstantReference((0.0,)))
    cs = PPTCController(chain_of(2), design(state_scale=1.0), ConstantReference((0.0,)))
    c10 = PPTCController(chain_of(2), design(state_scale=10.0), ConstantReference((0.0,)))
    s1, ss = c1.initial_state(0.0, x0), cs.initial_state(0.0, x0)
    assert np.array_equal(c1.evaluate(0.2, s1, x0).u, cs.evaluate(0.2, ss, x0).u)
    s10 = c10.initial_state(0.0, x0)
    sig1, sig10 = c1.evaluate(0.2, s1, x0), c10.evaluate(0.2, s10, x0)
    assert sig10.z[0, 0] == pytest.approx(sig1.z[0, 0])  # z1 is scale-free
    assert not np.isclose(sig10.u[0], sig1.u[0])  # the law is not unit-invariant (module docstring)


def test_update_law_signs():
    """ϑ̂̇ ≥ −2ισ₂ϑ̂ and γ̂̇ ≥ −2ισ₂γ̂: the driving terms κ z φ and |ω| are never negative."""
    c = PPTCController(chain_of(3), design(), ConstantReference((0.0,)))
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = rng.uniform(-0.5, 0.5, size=(1, 3))
        s = np.abs(rng.normal(size=c.layout.size))
        sig = c.evaluate(0.1, s, x)
        _, th, ga, _ = c.layout.unpack(s)
        _, dth, dga, _ = c.layout.unpack(sig.derivative)
        assert np.all(dth >= -2 * c.iota_theta * sig.sigma2 * th - 1e-12)
        assert np.all(dga >= -2 * c.iota_gamma[:2] * sig.sigma2 * ga - 1e-12)


def test_decay_is_the_linear_part_and_advance_is_exponential_euler():
    c = PPTCController(chain_of(3, dynamic_signal=DynamicSignal(c_bar=2.0, upsilon_bar=lambda x1: x1**2, d=0.1)),
                       design(), ConstantReference((0.0,)))
    x = np.array([[0.3, -0.2, 0.1]])
    s = c.initial_state(0.0, x) + 0.05
    sig = c.evaluate(0.3, s, x)
    # d/ds of the derivative along the diagonal equals −decay for the leakage and r blocks
    assert np.all(sig.decay >= 0)
    _, a_th, a_ga, a_r = c.layout.unpack(sig.decay)
    assert np.allclose(a_th, 2 * c.iota_theta * sig.sigma2) and np.allclose(a_r, 2.0)
    assert np.allclose(a_ga, 2 * c.iota_gamma[:2] * sig.sigma2)
    # a small step of advance equals an Euler step to first order
    dt = 1e-7
    s1, _ = c.advance(0.3, s, x, dt)
    assert np.allclose((s1 - s) / dt, sig.derivative, rtol=1e-5, atol=1e-8)
    # a huge step stays bounded (no explicit-Euler blow-up of the stiff filters)
    s_big, _ = c.advance(0.3, s, x, 1e3)
    assert np.all(np.isfinite(s_big))
