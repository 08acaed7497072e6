"""The baselines of pptc.baselines: contract, equations at a point, funnel handling, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pptc
from pptc.baselines import AdaptiveDSC, DSCDesign


def chain(n: int = 2, dynamic: bool = True) -> pptc.StrictFeedbackChain:
    def regressor(k):
        return lambda xb, t: np.column_stack([np.sin(xb[:, -1] + k), xb[:, 0] * xb[:, -1]])

    regs = tuple(regressor(k) for k in range(n))
    return pptc.StrictFeedbackChain(
        order=n, g_lower=tuple(0.5 + 0.5 * k for k in range(n)), regressors=regs, regressor_sizes=(2,) * n,
        psi_state=tuple((lambda xb, r, t: np.sqrt(xb[:, 0] ** 2 + 0.1)) for _ in range(n)),
        psi_dynamic=tuple((lambda xb, r, t: np.sqrt(r**2 + 0.1)) for _ in range(n)),
        dynamic_signal=pptc.DynamicSignal(c_bar=1.0, upsilon_bar=lambda x1: 2.5 * x1**4, d=0.625) if dynamic else None,
    )


def reference(m: int = 1) -> pptc.FunctionReference:
    return pptc.FunctionReference(lambda t: 0.3 * np.sin(t) * np.ones(m), lambda t: 0.3 * np.cos(t) * np.ones(m))


FUNNEL = pptc.ExponentialFunnel(rho_0=0.5, rho_inf=0.02, rate=4.0)
DESIGN = DSCDesign(k=(3.0, 4.0), a=(1.0, 0.5), tau=0.05, iota=(0.5, 0.3), sigma=(0.1, 0.2), eta=(0.1, 0.2))


def hand_law(t, x1, x2, ac1, th1, th2, r, design: DSCDesign, ppc: bool):
    """The baseline law for n = 2, typed in from the module docstring (plain floats)."""
    g1, g2 = 0.5, 1.0
    yd, dyd = 0.3 * math.sin(t), 0.3 * math.cos(t)
    e = x1 - yd
    if ppc:
        rho, drho = FUNNEL.value(t), FUNNEL.derivative(t)
        z1 = e / rho
        s1, k1, nu1 = math.atanh(z1), 1.0 / (rho * (1.0 - z1 * z1)), -dyd - drho * z1
    else:
        s1, k1, nu1 = e, 1.0, -dyd
    P1 = math.sin(x1) ** 2 + (x1 * x1) ** 2 + (math.sqrt(x1 * x1 + 0.1) + math.sqrt(r * r + 0.1)) ** 2
    a1, a2 = design.a
    reg1 = k1 * s1 * P1 / (2 * a1 * a1)
    alpha1 = -(design.k[0] * s1 + th1 * reg1 + nu1 * math.tanh(k1 * s1 * nu1 / design.eta[0])) / g1
    dac1 = (alpha1 - ac1) / design.tau
    s2 = x2 - ac1
    nu2 = -dac1
    psi2 = math.sqrt(x1 * x1 + 0.1) + math.sqrt(r * r + 0.1)
    P2 = (k1 * s1) ** 2 + math.sin(x2 + 1) ** 2 + (x1 * x2) ** 2 + psi2**2
    reg2 = s2 * P2 / (2 * a2 * a2)
    u = -(design.k[1] * s2 + th2 * reg2 + nu2 * math.tanh(s2 * nu2 / design.eta[1])) / g2
    dth1 = design.iota[0] * (k1 * s1 * reg1 - design.sigma[0] * th1)
    dth2 = design.iota[1] * (s2 * reg2 - design.sigma[1] * th2)
    dr = -r + 2.5 * x1**4 + 0.625
    return u, [dac1, dth1, dth2, dr], alpha1


@pytest.mark.parametrize("ppc", [False, True])
def test_law_matches_the_documented_equations(ppc):
    design = DSCDesign(**{**DESIGN.__dict__, "funnel": FUNNEL if ppc else None})
    ctrl = AdaptiveDSC(chain(), design, reference())
    rng = np.random.default_rng(1)
    for _ in range(20):
        t = float(rng.uniform(0, 2))
        x1 = 0.3 * math.sin(t) + 0.9 * FUNNEL.value(t) * float(rng.uniform(-1, 1))
        x2, ac1 = rng.normal(size=2).tolist()
        th1, th2, r = np.abs(rng.normal(size=3)).tolist()
        state = ctrl.layout.pack(alpha_c=[[ac1]], theta_hat=[[th1, th2]], gamma_hat=np.zeros((1, 0)), r=[[r]])
        sig = ctrl.evaluate(t, state, np.array([[x1, x2]]))
        u, deriv, alpha1 = hand_law(t, x1, x2, ac1, th1, th2, r, design, ppc)
        assert sig.u[0] == pytest.approx(u, rel=1e-10, abs=1e-12)
        np.testing.assert_allclose(sig.derivative, deriv, rtol=1e-10, atol=1e-12)
        assert sig.alpha[0, 0] == pytest.approx(alpha1, rel=1e-10)
        assert sig.omega[0, 0] == pytest.approx(ac1 - alpha1, rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("ppc", [False, True])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_scalar_and_array_lanes_agree(n, ppc):
    """m = 1 is evaluated on floats, m > 1 on arrays: the same law, bit for bit."""
    design = DSCDesign(**{**DESIGN.__dict__, "k": 3.0, "a": 1.0, "iota": 0.5, "sigma": 0.1, "eta": 0.1,
                          "funnel": FUNNEL if ppc else None})
    one = AdaptiveDSC(chain(n), design, reference(1))
    three = AdaptiveDSC(chain(n), design, reference(3), n_chains=3)
    rng = np.random.default_rng(n)
    x = rng.normal(scale=0.1, size=(3, n))
    x[:, 0] = 0.3 * math.sin(0.7) + rng.uniform(-0.04, 0.04, 3)  # inside the funnel (ρ(0.7) ≈ 0.049)
    st3 = np.abs(rng.normal(size=three.layout.size))
    sig3 = three.evaluate(0.7, st3, x)
    ac, th, _, r = three.layout.unpack(st3)
    for k in range(3):
        st1 = one.layout.pack(alpha_c=ac[k:k + 1], theta_hat=th[k:k + 1], gamma_hat=np.zeros((1, 0)), r=r[k:k + 1])
        sig1 = one.evaluate(0.7, st1, x[k:k + 1])
        assert sig1.u[0] == sig3.u[k]
        d1 = one.layout.unpack(sig1.derivative)
        d3 = three.layout.unpack(sig3.derivative)
        for b1, b3 in zip(d1, d3, strict=True):
            np.testing.assert_array_equal(b1[0], b3[k])
        np.testing.assert_array_equal(sig1.z[0], sig3.z[k])


def test_dsc_has_no_funnel_and_is_never_stopped_for_a_breach():
    report = pptc.performance_function(0.5, 0.02, 0.5)
    ctrl = AdaptiveDSC(chain(), DSCDesign(**{**DESIGN.__dict__, "report_funnel": report}), reference())
    assert np.all(ctrl.funnel_ratio(1.0, np.array([[100.0, 0.0]])) == 0.0)
    x = np.array([[0.4, 0.0]])  # far outside the reported funnel after T
    state = ctrl.initial_state(0.0, x)
    sig = ctrl.evaluate(1.0, state, x)
    assert sig.rho == pytest.approx(0.02) and sig.z[0, 0] == pytest.approx(x[0, 0] - 0.3 * math.sin(1.0))
    assert math.isnan(sig.sigma1) and math.isnan(sig.epsilon)


class TwoStatePlant:
    """ẋ1 = x2 + 0.1 sin x1, ẋ2 = (1 + 0.5 sin t) u: a gain-uncertain double integrator."""

    state_size = 2

    def derivative(self, t, x, u):
        return np.array([x[1] + 0.1 * math.sin(x[0]), (1.0 + 0.5 * math.sin(t)) * u[0]])

    def chain_state(self, t, x):
        return x.reshape(1, 2)


def simple_chain():
    return pptc.StrictFeedbackChain(order=2, g_lower=(1.0, 0.5), regressors=(lambda xb, t: np.sin(xb[:, :1]),
                                                                            lambda xb, t: np.zeros((xb.shape[0], 0))),
                                    regressor_sizes=(1, 0))


@pytest.mark.parametrize("ppc", [False, True])
def test_runs_under_simulate_and_tracks(ppc):
    design = DSCDesign(k=5.0, a=1.0, tau=0.02, iota=0.5, sigma=0.1, eta=0.1, funnel=FUNNEL if ppc else None)
    ctrl = AdaptiveDSC(simple_chain(), design, reference())
    res = pptc.simulate(TwoStatePlant(), ctrl, np.array([0.2, 0.0]), np.linspace(0, 8, 801))
    assert res.success, res.message
    assert np.max(np.abs(res.e[-200:, 0])) < 0.1  # ultimately bounded tracking (a residual, not zero)
    assert res.theta_hat.shape == (801, 1, 2) and res.gamma_hat.shape == (801, 1, 0)
    assert np.all(res.theta_hat >= 0) and np.all(np.isfinite(res.u))
    if ppc:
        assert np.max(np.abs(res.e[:, 0]) / res.rho) < 1.0


def test_ppc_breach_stops_the_run():
    """A funnel far too tight for the gains: the PPC variant reports the breach instead of running on."""
    tight = pptc.ExponentialFunnel(rho_0=0.25, rho_inf=1e-4, rate=200.0)
    ctrl = AdaptiveDSC(simple_chain(), DSCDesign(k=0.5, a=5.0, tau=0.5, iota=0.01, sigma=0.1, eta=1.0, funnel=tight),
                       pptc.FunctionReference(lambda t: np.array([math.sin(5 * t)]),
                                              lambda t: np.array([5 * math.cos(5 * t)])))
    res = pptc.simulate(TwoStatePlant(), ctrl, np.array([0.2, 0.0]), np.linspace(0, 2, 201))
    # the transformed error blows up at the funnel: the run stops there (breach or non-finite u), early
    assert res.status in ("funnel_breached", "non_finite"), res.message
    assert res.t_stop < 0.1 and res.t[-1] <= res.t_stop


def test_validation_names_the_parameter():
    with pytest.raises(ValueError, match="tau"):
        DSCDesign(tau=0.0)
    with pytest.raises(ValueError, match=r"k\[1\]"):
        DSCDesign(k=(1.0, -1.0))
    with pytest.raises(TypeError, match="funnel"):
        DSCDesign(funnel=3.0)
    with pytest.raises(ValueError, match="outside the funnel"):
        AdaptiveDSC(simple_chain(), DSCDesign(funnel=FUNNEL), reference()).initial_state(0.0, np.array([[0.9, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        AdaptiveDSC(simple_chain(), DSCDesign(), reference()).initial_state(0.0, np.array([[0.1, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="2 entries"):
        AdaptiveDSC(simple_chain(), DSCDesign(k=(1.0, 2.0, 3.0)), reference())
