"""Closed-loop simulation: statuses, partial results, solvers, a third-order chain."""

import numpy as np
import pytest

import pptc
from pptc import Adaptive, ConstantReference, FixedStep, PPTCController, PPTCDesign, StrictFeedbackChain, simulate


class Integrator1:
    """ẋ = b(t) u + θ x with a configurable sign of the gain."""

    state_size = 1

    def __init__(self, gain=1.0, blow_up_at=None):
        self.gain, self.blow_up_at = gain, blow_up_at

    def derivative(self, t, x, u):
        if self.blow_up_at is not None and t > self.blow_up_at:
            return np.array([np.nan])
        return np.array([self.gain * (1.0 + 0.3 * np.sin(t)) * u[0] + 0.5 * x[0]])

    def chain_state(self, t, x):
        return x.reshape(1, 1)


def first_order_controller(**kw):
    chain = StrictFeedbackChain(order=1, g_lower=(0.7,), regressors=(lambda xb, t: xb,), regressor_sizes=(1,))
    d = PPTCDesign.paper(T=1.0, rho_0=1.0, rho_T=0.05, sigma_bar=20.0, upsilon_sigma=0.4, **kw)
    return PPTCController(chain, d, ConstantReference((0.0,)))


T_EVAL = np.linspace(0.0, 3.0, 301)


def test_first_order_regulation_completes_inside_the_funnel():
    res = simulate(Integrator1(), first_order_controller(), np.array([0.6]), T_EVAL)
    assert res.success and res.status == "completed", res.message
    assert res.t[-1] == 3.0 and res.t.shape == (301,)
    assert np.all(np.abs(res.e[:, 0]) < res.rho)
    assert abs(res.e[res.at(1.0), 0]) < 0.05
    assert res.u.shape == (301, 1) and res.z.shape == (301, 1, 1) and res.omega.shape == (301, 1, 0)
    assert np.all(np.diff(res.energy[:, 0]) >= 0)


def test_wrong_gain_sign_breaches_the_funnel_and_keeps_the_data():
    res = simulate(Integrator1(gain=-1.0), first_order_controller(), np.array([0.6]), T_EVAL)
    assert not res.success and res.status == "funnel_breached"
    assert "funnel breached at t = " in res.message and "chain 0" in res.message
    assert 0.0 < res.t_stop < 3.0
    assert res.t[-1] <= res.t_stop and res.t.size > 1
    assert np.all(np.abs(res.z[:, 0, 0]) < 1.0)  # every kept sample is inside the funnel
    # the breach time is where |e| meets ρ
    rho = first_order_controller().design.funnel
    ctrl = first_order_controller()
    assert ctrl.funnel_ratio(res.t[-1], res.chain_state[-1]) < 1.0
    assert res.t_stop - res.t[-1] <= 0.01 + 1e-12
    assert rho.value(res.t_stop) > 0


def test_breach_is_also_detected_with_fixed_step():
    res = simulate(Integrator1(gain=-1.0), first_order_controller(), np.array([0.6]), T_EVAL, solver=FixedStep(1e-3))
    assert res.status == "funnel_breached"
    assert np.all(np.abs(res.z[:, 0, 0]) < 1.0)


def test_non_finite_stops_with_status_and_partial_result():
    res = simulate(Integrator1(blow_up_at=1.234), first_order_controller(), np.array([0.6]), T_EVAL)
    assert res.status == "non_finite" and not res.success
    assert "plant state derivative [0]" in res.message
    assert 1.234 < res.t_stop < 1.4  # the stage evaluation that met the NaN
    # everything up to the last accepted step is kept (the last sample may lie between output times)
    assert 1.1 <= res.t[-1] <= 1.234 and np.all(np.isfinite(res.plant_state))
    assert res.t[-1] not in T_EVAL  # the last accepted solver step, between two output times


def test_interrupt_returns_partial_result():
    def progress(t):
        if t > 0.5:
            raise KeyboardInterrupt

    res = simulate(Integrator1(), first_order_controller(), np.array([0.6]), T_EVAL, progress=progress)
    assert res.status == "interrupted" and not res.success
    assert 0.4 < res.t[-1] < 3.0


def test_fixed_step_and_adaptive_agree():
    tight = Adaptive(rtol=1e-10, atol=1e-12)
    a = simulate(Integrator1(), first_order_controller(), np.array([0.6]), T_EVAL, solver=tight)
    f = simulate(Integrator1(), first_order_controller(), np.array([0.6]), T_EVAL, solver=FixedStep(1e-3))
    assert np.allclose(a.e, f.e, atol=1e-7)
    assert a.energy[-1, 0] == pytest.approx(f.energy[-1, 0], rel=1e-6)


def test_bad_arguments():
    with pytest.raises(ValueError, match="t_eval must be"):
        simulate(Integrator1(), first_order_controller(), np.array([0.6]), np.array([0.0, 1.0, 0.5]))
    with pytest.raises(ValueError, match=r"x0 must have shape \(plant.state_size,\) = \(1,\), got \(2,\)"):
        simulate(Integrator1(), first_order_controller(), np.array([0.6, 0.0]), T_EVAL)
    with pytest.raises(ValueError, match="initial tracking error outside the funnel"):
        simulate(Integrator1(), first_order_controller(), np.array([1.5]), T_EVAL)
    with pytest.raises(ValueError, match="solver.rtol must be > 0"):
        Adaptive(rtol=0.0)
    with pytest.raises(ValueError, match="solver.dt must be > 0"):
        FixedStep(dt=-1e-3)


class ThirdOrder:
    """A third-order strict-feedback plant with time-varying gains and parameters (m = 2 chains)."""

    state_size = 6

    def derivative(self, t, x, u):
        x = x.reshape(2, 3)
        dx = np.empty_like(x)
        dx[:, 0] = (1.0 + 0.2 * np.sin(t)) * x[:, 1] + 0.3 * np.sin(x[:, 0])
        dx[:, 1] = (1.5 + 0.5 * np.cos(x[:, 0])) * x[:, 2] + 0.2 * x[:, 1] * np.cos(t)
        dx[:, 2] = (2.0 + np.sin(t) ** 2) * u + 0.1 * x[:, 0] * x[:, 2]
        return dx.ravel()

    def chain_state(self, t, x):
        return x.reshape(2, 3)


def test_third_order_two_chains_track_inside_the_funnel():
    regs = (lambda xb, t: np.sin(xb[:, :1]), lambda xb, t: xb[:, 1:2], lambda xb, t: xb[:, :1] * xb[:, 2:3])
    chain = StrictFeedbackChain(order=3, g_lower=(0.8, 1.0, 2.0), regressors=regs, regressor_sizes=(1, 1, 1))
    # A slow filter (varsigma_omega = 1 with sigma_bar = 20) let ω_j grow and the loop diverge here:
    # DSC needs filters faster than the virtual controls they follow.
    d = PPTCDesign.paper(T=2.0, rho_0=1.0, rho_T=0.05, sigma_bar=50.0, upsilon_sigma=0.4, varsigma_z=2.0,
                         varsigma_omega=10.0)
    ref = pptc.FunctionReference(lambda t: 0.2 * np.array([np.sin(t), np.cos(t)]),
                                 lambda t: 0.2 * np.array([np.cos(t), -np.sin(t)]))
    ctrl = PPTCController(chain, d, ref, n_chains=2)
    x0 = np.array([0.5, 0.0, 0.0, -0.1, 0.1, 0.0])
    res = simulate(ThirdOrder(), ctrl, x0, np.linspace(0, 3.0, 301), solver=Adaptive(rtol=1e-6, atol=1e-8))
    assert res.status == "completed", res.message
    assert np.all(np.abs(res.e) < res.rho[:, None])
    after = res.t >= 2.0
    assert np.all(np.abs(res.e[after]) < 0.01)
    assert np.all(np.isfinite(res.theta_hat)) and np.all(res.theta_hat >= 0)
    assert res.omega.shape == (301, 2, 2)
