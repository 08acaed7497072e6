"""The paper's Example 2: what holds by design, the comparison as measured, and an independent implementation.

The full 20 s comparison (six controllers) is run once per session in a module fixture marked slow;
the fast checks use short horizons.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pptc
from scenarios.config import ConfigError, apply_overrides
from scenarios.paper.ex1 import SolverConfig, output_grid
from scenarios.paper.ex2 import (
    CONTROLLERS,
    FAST_SOLVER,
    METRIC_KEYS,
    Example2Config,
    Example2Plant,
    _claims_error,
    build_controller,
    claims_example2,
    run_example2,
)
from scenarios.registry import RunContext, get_scenario

CFG = Example2Config()


# ------------------------------------------------------------------------------------------ independent law
def _mu(t: float, mu0: float, muT: float, T: float, ups: float) -> tuple[float, float]:
    """(μ, μ̇) typed in from eq:mu, derivative by the quotient rule."""
    if t >= T:
        return muT, 0.0
    num = (mu0 - muT) * (T - t) ** 2
    den = (ups**2 + 1.0) * t * t + T * T - 2.0 * T * t
    dnum = -2.0 * (mu0 - muT) * (T - t)
    dden = 2.0 * (ups**2 + 1.0) * t - 2.0 * T
    return muT + num / den, (dnum * den - num * dden) / (den * den)


def _smooth_sign(a: float, eps: float) -> float:
    return a / math.sqrt(a * a + eps * eps)


def independent_example2(t: float, y: list[float], p: Example2Config, init: bool = False):
    """Right-hand side of Example 2 under the proposed law, hand-expanded for n = 2 (plain floats, math).

    y = [ξ, x1, x2, α^c_1, ϑ̂1, ϑ̂2, γ̂1, r, ∫u²]. Returns (dy, u, α1). Shares no code with pptc.
    """
    xi, x1, x2, ac1, th1, th2, ga1, r, _ = y
    T = p.T
    rho, drho = _mu(t, p.rho_0, p.rho_T, T, p.upsilon_rho)
    sig, _ = _mu(t, 1.0, p.sigma_bar, T, p.upsilon_sigma)
    eps = math.exp(-p.epsilon_rate * t)
    sig2 = sig if t < T else p.sigma_bar * math.exp(-p.epsilon_rate * (t - T))
    yd = 0.5 * (math.sin(t) + math.sin(0.5 * t))
    dyd = 0.5 * (math.cos(t) + 0.5 * math.cos(0.5 * t))
    g1, g2 = p.g_lower
    vz1, vz2 = p.varsigma_z
    # step 1
    z1 = (x1 - yd) / rho
    lam = 1.0 / (1.0 - z1 * z1)
    k1 = lam / (g1 * rho)
    psi1 = math.sqrt(x1 * x1 + 0.1) + math.sqrt(r * r + 0.1)
    P1 = (x1 * math.exp(-0.5 * x1)) ** 2 + psi1**2 + (0.25 * z1) ** 2
    vphi1 = P1 * _smooth_sign(k1 * z1 * math.sqrt(P1), eps) / math.sqrt(P1)
    ab1 = vz1 * sig * rho * z1 + (0.25 * z1 / rho - dyd - drho * z1) + th1 * vphi1
    alpha1 = -(ab1 / g1) * _smooth_sign(k1 * z1 * ab1, eps)  # = −κ1 z1 ᾱ1²/(g̲1 √((κ1 z1 ᾱ1)² + ε²))
    if init:
        ac1 = alpha1
    w1 = ac1 - alpha1
    dac1 = -(p.varsigma_omega * sig + k1) * w1 - ga1 * _smooth_sign(ga1 * w1, eps)  # γ̂1 ≥ 0
    # step 2
    z2 = x2 - ac1
    k2 = 1.0 / g2
    P2 = (k1 / k2 * z1) ** 2 + (x1 * x2 * x2) ** 2 + (math.sqrt(r * r + 0.1)) ** 2 + (0.25 * z2) ** 2
    vphi2 = P2 * _smooth_sign(k2 * z2 * math.sqrt(P2), eps) / math.sqrt(P2)
    ab2 = vz2 * sig * z2 + (0.25 * z2 - dac1) + th2 * vphi2
    u = -(ab2 / g2) * _smooth_sign(k2 * z2 * ab2, eps)
    dth1 = p.iota_theta * (k1 * z1 * vphi1 - 2.0 * sig2 * th1)
    dth2 = p.iota_theta * (k2 * z2 * vphi2 - 2.0 * sig2 * th2)
    dga1 = p.iota_gamma * (abs(w1) - 2.0 * sig2 * ga1)
    dr = -p.dynamic_c_bar * r + p.dynamic_upsilon * x1**4 + p.dynamic_d
    # plant
    dxi = -xi + 0.5 * x1 * x1 * math.sin(x1 * t)
    dx1 = x1 * math.exp(-0.5 * x1) + (1.0 + x1 * x1) * x2 + 0.2 * xi * x1 * math.sin(x2 * t)
    dx2 = x1 * x2 * x2 + (3.0 - math.cos(x1 * x2)) * u + 0.1 * xi * math.cos(0.5 * x2 * t)
    return [dxi, dx1, dx2, dac1, dth1, dth2, dga1, dr, u * u], u, alpha1


def _independent_run(t_final: float, t_eval: np.ndarray, method: str = "DOP853", rtol: float = 1e-11,
                     atol: float = 1e-13):
    """The independent law integrated by solve_ivp: states (9, N), u (N,), ω1 = α^c_1 − α1 (N,)."""
    y0 = [*CFG.x0, 0.0, 0.0, 0.0, 0.0, CFG.r0, 0.0]
    _, _, a1 = independent_example2(0.0, y0, CFG, init=True)
    y0[3] = a1
    sol = solve_ivp(lambda t, y: independent_example2(t, list(y), CFG)[0], (0.0, t_final), y0, method=method,
                    rtol=rtol, atol=atol, t_eval=t_eval)
    assert sol.success, sol.message
    out = [independent_example2(tk, list(yk), CFG) for tk, yk in zip(sol.t, sol.y.T, strict=True)]
    u = np.array([o[1] for o in out])
    w1 = sol.y[3] - np.array([o[2] for o in out])
    return sol.y, u, w1


def test_independent_implementation_agrees_over_two_seconds():
    t_final = 2.0
    t_eval = np.linspace(0.0, t_final, 201)
    y_ind, u_ind, _ = _independent_run(t_final, t_eval)
    res = pptc.simulate(Example2Plant(), build_controller("proposed", CFG), np.array(CFG.x0), t_eval,
                        solver=pptc.Adaptive(method="DOP853", rtol=1e-11, atol=1e-13))
    assert res.success, res.message
    ours = np.column_stack([res.plant_state, res.alpha_c[:, 0], res.theta_hat[:, 0], res.gamma_hat[:, 0],
                            res.r[:, 0], res.energy[:, 0]])
    scale = np.max(np.abs(y_ind), axis=1)  # per-state magnitude over the run
    rel = np.max(np.abs(ours - y_ind.T) / scale, axis=0)
    assert np.all(rel < 1e-6), dict(zip(["xi", "x1", "x2", "ac1", "th1", "th2", "ga1", "r", "E"], rel, strict=True))
    e_ind = y_ind[1] - 0.5 * (np.sin(t_eval) + np.sin(0.5 * t_eval))
    assert np.max(np.abs(res.e[:, 0] - e_ind) / res.rho) < 1e-6
    assert np.max(np.abs(res.u[:, 0] - u_ind)) < 1e-6 * np.max(np.abs(u_ind))


@pytest.mark.slow
def test_independent_implementation_agrees_over_twenty_seconds_and_w1_does_not_vanish_in_it_either():
    """The whole horizon, chattering included, with the same solver on both sides (RK45, rtol 1e-8,
    atol 1e-10; the independent loop takes about 15 s in Python). Measured: max |Δe|/ρ = 4.7e-6 (the
    rounding of two implementations amplified by the chattering), ∫u² equal to 1.2e-7, max |ω1| on
    [15, 20] 0.5676 on both. So claim (4) of the paper fails in a second implementation too."""
    t_eval = np.linspace(0.0, 20.0, 20001)
    y_ind, u_ind, w1_ind = _independent_run(20.0, t_eval, method="RK45", rtol=1e-8, atol=1e-10)
    res = pptc.simulate(Example2Plant(), build_controller("proposed", CFG), np.array(CFG.x0), t_eval,
                        solver=pptc.Adaptive(method="RK45", rtol=1e-8, atol=1e-10))
    assert res.success, res.message
    e_ind = y_ind[1] - 0.5 * (np.sin(t_eval) + np.sin(0.5 * t_eval))
    assert np.max(np.abs(res.e[:, 0] - e_ind) / res.rho) < 1e-4
    assert res.energy[-1, 0] == pytest.approx(y_ind[8, -1], rel=1e-5)
    assert np.max(np.abs(res.u[:, 0])) == pytest.approx(np.max(np.abs(u_ind)), rel=1e-3)
    w1 = res.omega[:, 0, 0]
    late = t_eval >= 15.0
    assert np.max(np.abs(w1[late])) == pytest.approx(np.max(np.abs(w1_ind[late])), rel=1e-3)
    for lo, hi in ((CFG.T, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, 20.0)):
        window = (t_eval >= lo) & (t_eval <= hi)
        assert np.max(np.abs(w1_ind[window])) > 0.3, (lo, hi)  # ω1 stays O(0.5): not driven to zero


# ------------------------------------------------------------------------------------------ config
def test_config_defaults_are_the_papers_and_documented_choices():
    assert CFG.controllers == CONTROLLERS
    assert (CFG.T, CFG.sigma_bar, CFG.varsigma_z, CFG.varsigma_omega) == (0.5, 100.0, (5.0, 5.0), 1.0)
    assert (CFG.epsilon_rate, CFG.upsilon_sigma, CFG.iota_gamma, CFG.iota_theta) == (0.3, 0.2, 0.1, 0.05)
    assert (CFG.rho_0, CFG.rho_T, CFG.x0) == (0.5, 0.02, (0.1, 0.2, 0.1))
    assert (CFG.g_lower, CFG.upsilon_rho, CFG.r0, CFG.theta_hat0, CFG.gamma_hat0, CFG.t_final) == (
        (1.0, 2.0), 1.0, 0.0, 0.0, 0.0, 20.0)
    assert CFG.solver == FAST_SOLVER
    assert CFG.exp_funnel_rate == pytest.approx(math.log(100) / 0.5)


def test_controllers_field_selects_and_validates():
    cfg = apply_overrides(CFG, ['controllers=["proposed"]'])
    assert cfg.controllers == ("proposed",)
    with pytest.raises(ConfigError, match="controllers"):
        apply_overrides(CFG, ['controllers=["nope"]'])
    with pytest.raises(ValueError, match="controllers"):
        Example2Config(controllers=())
    with pytest.raises(ValueError, match="controllers"):
        Example2Config(controllers=("dsc", "dsc"))


@pytest.mark.parametrize(("field", "value"), [("rho_T", 0.6), ("T", -1.0), ("g_lower", (1.0,)),
                                              ("exp_funnel_residual", 1.5), ("t_final", 0.4), ("sigma_bar", 1.0)])
def test_bad_config_values_are_rejected_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(CFG, **{field: value})


def test_registry_maps_the_scenario():
    sc = get_scenario("paper-ex2")
    assert sc.config_type is Example2Config and sc.run is run_example2


# ------------------------------------------------------------------------------------------ short runs
def test_every_controller_runs_the_first_second():
    cfg = dataclasses.replace(CFG, t_final=1.0, controllers=tuple(c for c in CONTROLLERS
                                                                   if c != "ablation-constant-rate"))
    out = run_example2(cfg, RunContext(quiet=True))
    assert out.status == "completed", out.message
    for name in cfg.controllers:
        m = out.metrics[name]
        assert set(METRIC_KEYS) <= set(m)
        for col in ("t", "e", "rho", "u", "x1", "x2", "w1", "xi", "r", "theta_hat1", "theta_hat2"):
            assert out.timeseries[f"{name}/{col}"].shape == out.timeseries[f"{name}/t"].shape
    assert "sigma1" in {k.split("/")[1] for k in out.timeseries if k.startswith("proposed/")}
    # the proposed law, by design: inside its funnel, |e(T)| within rho_T
    p = out.metrics["proposed"]
    assert p["max_ratio"] < 1 and abs(p["e_T"]) <= cfg.rho_T
    assert "(1) Paper" in out.claims
    assert set(out.metrics) == set(cfg.controllers)  # keyed by controller name, nothing else


def test_u0_is_the_papers_small_initial_effort():
    """u(0) by hand: σ(0) = 1, ρ(0) = 0.5, ρ̇(0) = 0, estimates 0, α^c_1(0) = α_1(0) (ω1(0) = 0)."""
    y0 = [*CFG.x0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    _, _, a1 = independent_example2(0.0, y0, CFG, init=True)
    y0[3] = a1
    _, u0, _ = independent_example2(0.0, y0, CFG)
    ctrl = build_controller("proposed", CFG)
    state = ctrl.initial_state(0.0, np.array([CFG.x0[1:]]))
    assert ctrl.evaluate(0.0, state, np.array([CFG.x0[1:]])).u[0] == pytest.approx(u0, rel=1e-12)
    assert abs(u0) < 0.2


# ------------------------------------------------------------------------------------------ the comparison
# The full 20 s run of all six controllers (about 25 s: the proposed law and the ablations on the
# compiled engine, the baselines in Python), once per module.
@pytest.fixture(scope="module")
def full():
    return run_example2(CFG, RunContext(quiet=True))


# As measured (RK45 rtol 1e-6, atol 1e-8, 1 ms grid, the compiled engine for the proposed law and the
# ablations; docs/paper_ex2.md). Values set by the loop's fast oscillation after T (max |u|, ∫u², errors
# and ω1 late in the run) move by a few per cent with the solver and get loose tolerances.
MEASURED_20S = {
    "proposed": {"e_T": -3.5380e-04, "max_ratio": 0.4000, "max_e_after_T": 8.451e-04, "max_e_15_20": 7.500e-05,
                 "max_w1_15_20": 0.5574, "u_0": 0.14397, "u_max": 60.744, "energy": 2615.09},
    "dsc": {"e_T": -2.2711e-02, "max_ratio": 4.6804, "max_e_after_T": 9.361e-02, "max_e_15_20": 6.025e-02,
            "max_w1_15_20": 1.486e-02, "u_0": 13.8943, "u_max": 14.413, "energy": 27.367},
    "ppc-exp": {"e_T": -6.5807e-05, "max_ratio": 0.42765, "max_e_after_T": 4.385e-04, "max_e_15_20": 3.106e-04,
                "max_w1_15_20": 1.503, "u_0": 26.774, "u_max": 79.135, "energy": 4619.4},
    "ablation-constant-leakage": {"e_T": -3.5380e-04, "max_ratio": 0.4000, "max_e_after_T": 8.725e-04,
                                  "max_e_15_20": 2.265e-04, "max_w1_15_20": 0.2611, "u_0": 0.14397, "u_max": 56.57,
                                  "energy": 2054.2},
    "ablation-exp-funnel": {"e_T": 3.5453e-05, "max_ratio": 0.62158, "max_e_after_T": 8.385e-04,
                            "max_e_15_20": 7.494e-05, "max_w1_15_20": 0.5600, "u_0": 5.5056, "u_max": 60.46,
                            "energy": 2669.1},
    "ablation-constant-rate": {"e_T": -3.1066e-04, "max_ratio": 0.57730, "max_e_after_T": 8.417e-04,
                               "max_e_15_20": 7.492e-05, "max_w1_15_20": 0.5675, "u_0": 24898.56, "u_max": 24898.56,
                               "energy": 793593.0},
}
LOOSE = ("u_max", "energy", "max_e_15_20", "max_w1_15_20", "max_e_after_T")


# The exponential-funnel PPC's e(T) is a small value (15 % of its error after T) on its fast oscillation; it
# moved by 0.3 % with a fresh install (scipy 1.17.1, numpy 2.4.6); every other entry stayed within a quarter
# of its tolerance.
LOOSE_ENTRIES = {("ppc-exp", "e_T"): 0.01}


def _check_locked(out, measured):
    for name, row in measured.items():
        m = out.metrics[name]
        for key, value in row.items():
            tol = LOOSE_ENTRIES.get((name, key), 0.05 if key in LOOSE else 2e-3)
            assert m[key] == pytest.approx(value, rel=tol), (name, key, m[key])


@pytest.mark.slow
def test_full_run_holds_by_design(full):
    assert full.status == "completed", full.message
    p = full.metrics["proposed"]
    assert p["max_ratio"] < 1.0  # the funnel holds
    assert abs(p["e_T"]) <= CFG.rho_T  # the prescribed precision at T
    assert p["estimates_max"] < 1.0 and all(v >= 0 for v in p["estimates_final"])  # estimates bounded
    assert max(p["max_abs_states"].values()) < 5.0  # states, ξ and r bounded
    s1, s2 = full.timeseries["proposed/sigma1"], full.timeseries["proposed/sigma2"]
    t = full.timeseries["proposed/t"]
    assert s1[0] == s2[0] == 1.0 and np.all(s1[t >= CFG.T] == CFG.sigma_bar)
    assert s2[-1] == pytest.approx(CFG.sigma_bar * math.exp(-CFG.epsilon_rate * (t[-1] - CFG.T)))
    assert np.all(np.abs(full.timeseries["proposed/e"]) < full.timeseries["proposed/rho"])


@pytest.mark.slow
def test_full_run_matches_the_measured_table(full):
    _check_locked(full, MEASURED_20S)
    p, d = full.metrics["proposed"], full.metrics["dsc"]
    # the comparison as the paragraph states it
    assert d["max_e_15_20"] > 100 * p["max_e_15_20"]  # DSC: persistent tracking error
    assert d["u_0"] > 50 * p["u_0"]  # proposed: small initial control
    assert p["max_w1_15_20"] > d["max_w1_15_20"]  # NOT the paper's claim: ω1 does not vanish under the proposed law
    text = full.claims
    assert "(3) Paper" in text and "(4) Paper" in text and "(5) Paper" in text


@pytest.mark.slow
def test_every_controller_with_a_funnel_keeps_it_and_each_ingredient_matters(full):
    m = full.metrics
    for name in ("proposed", "ppc-exp", "ablation-constant-leakage", "ablation-exp-funnel", "ablation-constant-rate"):
        assert m[name]["status"] == "completed" and m[name]["max_ratio"] < 1.0, name  # each keeps its own funnel
    for name in ("proposed", "ablation-constant-leakage", "ablation-exp-funnel", "ablation-constant-rate"):
        assert m[name]["engine"] == "compiled", name  # what `pptc run paper-ex2` runs them on
    assert m["dsc"]["engine"] == m["ppc-exp"]["engine"] == "python"
    p = m["proposed"]
    assert m["ablation-constant-leakage"]["max_e_15_20"] > 2 * p["max_e_15_20"]  # the vanishing leakage
    assert m["ablation-exp-funnel"]["u_0"] > 30 * p["u_0"]  # μ(t)'s zero initial slope
    assert m["ablation-constant-rate"]["u_0"] > 1e5 * p["u_0"]  # the rate function starting at 1


def _proposed_metrics(**changes) -> dict:
    cfg = dataclasses.replace(CFG, controllers=("proposed",), **changes)
    return run_example2(cfg, RunContext(quiet=True)).metrics["proposed"]


def test_the_w1_result_is_set_by_the_filter_gain_not_by_a_small_eps():
    """docs/paper_ex2.md, Sensitivity (measured): with the paper's ς_ω = 1, max |ω1| on [15, 20] is 0.56 and
    ∫u² 2615 (the loop oscillates fast); with ε(t) ≈ 1 throughout (σ₂ ≈ σ̄ too) it is as large (0.52,
    ∫u² 4028), so a small ε is not necessary, while the late error is ten times larger (7.2e-4); with
    ς_ω = 5 and 10 it is 0.012 and 0.0073 and ∫u² 41 and 26, the precision after T unchanged."""
    paper = _proposed_metrics()
    eps_one = _proposed_metrics(epsilon_rate=1e-3)
    filters = [_proposed_metrics(varsigma_omega=v) for v in (5.0, 10.0)]
    assert paper["max_w1_15_20"] > 0.3 and paper["energy"] > 1000
    assert eps_one["max_w1_15_20"] > 0.3 and eps_one["energy"] > 1000
    assert eps_one["max_e_15_20"] > 5 * paper["max_e_15_20"]  # the change took effect: no vanishing ε, σ₂
    for m in filters:
        assert m["max_w1_15_20"] < 0.05 and m["energy"] < 100
        assert m["max_e_15_20"] < 2 * paper["max_e_15_20"]
    for m in (paper, eps_one, *filters):  # the funnel and the precision at T hold in all of them
        assert m["max_ratio"] < 1 and abs(m["e_T"]) <= CFG.rho_T
    # claim (4)'s verdict and numbers follow each run's own windows (ς_ω = 5: 0.058 ... 0.0115, it shrinks)
    for m, v in ((paper, 1.0), (filters[0], 5.0), (filters[1], 10.0)):
        claim = claims_example2({"proposed": m}, dataclasses.replace(CFG, varsigma_omega=v))[3]
        assert claim.paper.startswith("the filter error w1")
        ww = [m[f"max_w1_{a:g}_{b:g}"] for a, b in ((0.5, 5), (5, 10), (10, 15), (15, 20))]
        assert (claim.verdict == "NOT reproduced") == (ww[-1] >= ww[0]), (ww, claim.verdict)
        assert all(f"{w:.3g}" in claim.ours for w in ww)
        if ww[-1] < ww[0]:
            assert f"{ww[0] / ww[-1]:.3g} times smaller in the last window" in claim.ours.replace("\n", " ") or \
                f"{ww[0] / ww[-1]:.3g} times from the first window to the last" in claim.ours
    assert filters[0]["max_w1_15_20"] < filters[0]["max_w1_0.5_5"]  # the case the user reported


@pytest.mark.slow
@pytest.mark.parametrize(("k", "u_0", "max_e_15_20"),
                         [(1.0, 0.48943, 0.34934), (3.0, 2.0683, 0.14599), (10.0, 13.894, 0.060249),
                          (30.0, 101.68, 0.022512)])
def test_the_dsc_comparison_holds_for_every_baseline_gain_in_the_sweep(k, u_0, max_e_15_20):
    """Claims (5) and (6) with our DSC gains k = (k, k), as measured (the proposed law: 0.144 and 7.5e-5).
    Lower gains cost less at t = 0 and more error late; none in 1..30 beats the proposed law on either
    (docs/paper_ex2.md; at k = 0.3, outside the sweep, the DSC's |u(0)| is lower, 0.126)."""
    cfg = dataclasses.replace(CFG, controllers=("dsc",), baseline=dataclasses.replace(CFG.baseline, k=(k, k)))
    d = run_example2(cfg, RunContext(quiet=True)).metrics["dsc"]
    assert d["status"] == "completed"
    assert d["u_0"] == pytest.approx(u_0, rel=1e-4) and d["max_e_15_20"] == pytest.approx(max_e_15_20, rel=0.05)
    assert d["u_0"] > MEASURED_20S["proposed"]["u_0"]  # claim (6) for this gain
    assert d["max_e_15_20"] > 100 * MEASURED_20S["proposed"]["max_e_15_20"]  # claim (5) for this gain


@pytest.mark.parametrize(("max_ratio", "e_T", "verdicts"),
                         [(0.4, 3.5e-4, ("reproduced", "holds by construction")),
                          (1.3, 3.5e-4, ("NOT reproduced", "reproduced")),
                          (1.3, 0.05, ("NOT reproduced", "NOT reproduced"))])
def test_the_precision_at_T_is_by_construction_only_when_the_funnel_holds(max_ratio, e_T, verdicts):
    """Claims (1) and (2): |e(T)| ≤ ρ_T follows from the funnel (ρ(T) = ρ_T); without the funnel it is a
    finding of its own, and a breach of ρ_T fails it."""
    p = {"e_T": e_T, "max_ratio": max_ratio}
    assert tuple(c.verdict for c in _claims_error(p, CFG)[:2]) == verdicts


def test_constant_rate_initial_control():
    """σ₁ ≡ σ̄ from t = 0: the initial control the rate function avoids (the full run: docs/paper_ex2.md)."""
    x0 = np.array([CFG.x0[1:]])
    u0 = {}
    for name in ("proposed", "ablation-constant-rate", "ablation-exp-funnel"):
        ctrl = build_controller(name, CFG)
        u0[name] = abs(ctrl.evaluate(0.0, ctrl.initial_state(0.0, x0), x0).u[0])
    assert u0["proposed"] == pytest.approx(0.14397, rel=1e-4)
    assert u0["ablation-constant-rate"] == pytest.approx(24898.56, rel=1e-4)
    assert u0["ablation-exp-funnel"] == pytest.approx(5.5056, rel=1e-4)


def test_fast_solver_is_the_scenario_default():
    assert isinstance(CFG.solver, SolverConfig) and CFG.solver.method == "RK45"
    t = output_grid(20.0, 1e-3, (0.5,))
    assert np.any(t == 0.5) and t[-1] == 20.0
# ------------------------------------------------------------------------------------------ the fast path
def _chain(n: int, dynamic: bool) -> pptc.StrictFeedbackChain:
    def regressor(k):
        return lambda xb, t: np.column_stack([np.sin(xb[:, -1] * (k + 1)), xb[:, 0] * t])

    return pptc.StrictFeedbackChain(
        order=n, g_lower=tuple(0.5 + 0.25 * k for k in range(n)), regressors=tuple(regressor(k) for k in range(n)),
        regressor_sizes=(2,) * n, psi_state=tuple((lambda xb, r, t: np.sqrt(xb[:, 0] ** 2 + 0.1)) for _ in range(n)),
        psi_dynamic=tuple((lambda xb, r, t: np.sqrt(r**2 + 0.1)) for _ in range(n)),
        dynamic_signal=pptc.DynamicSignal(c_bar=1.0, upsilon_bar=lambda x1: 2.5 * x1**4, d=0.625) if dynamic else None,
    )


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize(("dynamic", "scale"), [(True, 1.0), (False, 2.5)])
def test_m_chains_together_equal_each_alone_and_the_interpreted_kernel(n, dynamic, scale, monkeypatch):
    """The compiled law evaluates m chains in one call: each chain's numbers are those of a one-chain
    controller, bit for bit, and those of the same kernel run by the Python interpreter (law.py_func),
    which would catch a miscompilation (e.g. fast-math reassociation)."""
    design = pptc.PPTCDesign.paper(T=0.5, rho_0=0.5, rho_T=0.02, state_scale=scale)
    ref3 = pptc.FunctionReference(lambda t: 0.1 * np.sin(t) * np.ones(3), lambda t: 0.1 * np.cos(t) * np.ones(3))
    ref1 = pptc.FunctionReference(lambda t: 0.1 * np.sin(t) * np.ones(1), lambda t: 0.1 * np.cos(t) * np.ones(1))
    three = pptc.PPTCController(_chain(n, dynamic), design, ref3, n_chains=3)
    one = pptc.PPTCController(_chain(n, dynamic), design, ref1)
    rng = np.random.default_rng(10 * n + dynamic)
    for t in (0.0, 0.3, 0.5, 2.0):
        x = rng.normal(scale=0.1, size=(3, n))
        x[:, 0] = 0.1 * math.sin(t) + 0.9 * design.funnel.value(t) * rng.uniform(-1, 1, 3)
        st3 = np.abs(rng.normal(size=three.layout.size))
        sig3 = three.evaluate(t, st3, x)
        with monkeypatch.context() as mp:
            mp.setattr(pptc.controller, "law", pptc.controller.law.py_func)
            sig3_py = three.evaluate(t, st3, x)
        for name in ("u", "derivative", "decay", "z", "omega", "alpha", "varphi", "lam", "e"):
            np.testing.assert_allclose(getattr(sig3, name), getattr(sig3_py, name), rtol=1e-14, atol=1e-300)
        blocks = three.layout.unpack(st3)
        for k in range(3):
            st1 = one.layout.pack(**{name: b[k:k + 1] for name, b in zip(one.layout.names, blocks, strict=True)})
            sig1 = one.evaluate(t, st1, x[k:k + 1])
            assert sig1.u[0] == sig3.u[k]
            for name in ("z", "omega", "alpha", "varphi"):
                np.testing.assert_array_equal(getattr(sig1, name)[0], getattr(sig3, name)[k])
            d1, d3 = one.layout.unpack(sig1.derivative), three.layout.unpack(sig3.derivative)
            a1, a3 = one.layout.unpack(sig1.decay), three.layout.unpack(sig3.decay)
            for b1, b3 in zip(d1 + a1, d3 + a3, strict=True):
                np.testing.assert_array_equal(b1[0], b3[k])


@pytest.mark.parametrize("solver", [pptc.Adaptive(method="RK45", rtol=1e-6, atol=1e-8),
                                    pptc.Adaptive(method="DOP853", rtol=1e-6, atol=1e-8), pptc.FixedStep(dt=1e-3)])
def test_prefetching_the_stage_times_changes_no_number(solver):
    t_eval = output_grid(1.0, 1e-2, (0.5,))
    runs, hits = [], []
    for prefetch in (True, False):
        ctrl = build_controller("proposed", CFG)
        if not prefetch:
            ctrl.prefetch_time_signals = None  # the hook is optional: simulate skips it
        counter = [0, 0]
        inner = ctrl._time_signals

        def counted(t, ctrl=ctrl, counter=counter, inner=inner):
            counter[t in ctrl._prefetched] += 1
            return inner(t)

        ctrl._time_signals = counted
        runs.append(pptc.simulate(Example2Plant(), ctrl, np.array(CFG.x0), t_eval, solver=solver, engine="python"))
        hits.append(counter[1] / sum(counter))
    a, b = runs
    assert a.success and b.success and a.n_rhs == b.n_rhs
    np.testing.assert_allclose(a.plant_state, b.plant_state, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.u, b.u, rtol=1e-12, atol=1e-15)
    assert hits[0] > 0.6 and hits[1] == 0.0  # most evaluations use prefetched values
