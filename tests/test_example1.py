"""The paper's Example 1: its claims, and agreement with an independent implementation (tests/independent.py)."""

import itertools

import numpy as np
import pytest

from scenarios.paper.ex1 import Example1Config, run_example1
from scenarios.registry import RunContext
from tests.independent import simulate_example1

CFG = Example1Config()
SIGMA_BARS = CFG.sigma_bars


@pytest.fixture(scope="module")
def ex1():
    return run_example1(CFG, RunContext(quiet=True))


def rows(out):
    return [out.metrics[f"{sb:g}"] for sb in SIGMA_BARS]


def test_runs_complete(ex1):
    assert ex1.status == "completed", ex1.message
    assert set(f"{sb:g}" for sb in SIGMA_BARS) <= set(ex1.metrics)


def test_state_stays_inside_the_funnel(ex1):
    for sb in SIGMA_BARS:
        x, rho = ex1.timeseries[f"{sb:g}/x"], ex1.timeseries[f"{sb:g}/rho"]
        assert np.all(np.abs(x) < rho)
    assert all(m["max_ratio"] < 1 for m in rows(ex1))


def test_error_at_T_strictly_decreases_with_sigma_bar(ex1):
    xT = [abs(m["x_T"]) for m in rows(ex1)]
    assert all(a > b for a, b in itertools.pairwise(xT))
    assert all(v < CFG.rho_T for v in xT)


def test_initial_control_is_the_same_for_every_sigma_bar(ex1):
    u0 = [m["u_0"] for m in rows(ex1)]
    assert max(u0) - min(u0) == 0.0
    # hand computation at t = 0: z = 2/3, λ = 9/5, κ = λ/(g̲ρ₀) = 1.2, ζ = z/(4ρ₀), ᾱ = ς ρ₀ z + ζ
    z, lam = 2 / 3, 1 / (1 - 4 / 9)
    kap, abar = lam / (0.5 * 3), 1 * 3 * z + z / 12
    assert u0[0] == pytest.approx(-kap * z * abar**2 / (0.5 * np.sqrt((kap * z * abar) ** 2 + 1)), rel=1e-12)


def test_energy_increases_with_sigma_bar(ex1):
    en = [m["energy"] for m in rows(ex1)]
    assert all(a < b for a, b in itertools.pairwise(en))


def test_converges_and_estimate_stays_bounded(ex1):
    for m in rows(ex1):
        assert abs(m["x_10"]) < 1e-2 * CFG.x0
        assert 0.0 <= m["theta_final"] <= m["theta_max"] < 1.0
        assert np.isfinite(m["u_max"]) and m["u_max"] < 100


def test_measured_values_are_locked(ex1):
    """The table as measured (RK45, rtol 1e-8); a change beyond solver noise is a regression."""
    measured = {20.0: (1.3560e-02, 66.254), 30.0: (9.7475e-03, 69.04), 50.0: (6.3665e-03, 73.27),
                100.0: (3.4554e-03, 80.27)}
    for sb, m in zip(SIGMA_BARS, rows(ex1), strict=True):
        assert m["x_T"] == pytest.approx(measured[sb][0], rel=2e-3)
        assert m["energy"] == pytest.approx(measured[sb][1], rel=2e-3)


@pytest.mark.parametrize("sigma_bar", [20.0, 100.0])
def test_agrees_with_independent_implementation(ex1, sigma_bar):
    p = {k: getattr(CFG, k) for k in ("T", "rho_0", "rho_T", "upsilon_rho", "upsilon_sigma", "epsilon_rate",
                                      "g_lower", "varsigma_z", "iota_theta", "x0")}
    ref = simulate_example1(sigma_bar, p, t_final=CFG.t_final)
    m = ex1.metrics[f"{sigma_bar:g}"]
    assert m["x_T"] == pytest.approx(ref["x_T"], rel=1e-4)
    assert m["x_10"] == pytest.approx(ref["x_10"], rel=1e-3)
    assert m["energy"] == pytest.approx(ref["energy"], rel=1e-5)


def test_table_and_comparison_sentence(ex1):
    assert "Example 1" in ex1.table and "1066" in ex1.table
    c = ex1.claims
    assert set(ex1.metrics) == {f"{sb:g}" for sb in SIGMA_BARS}  # one entry per sigma_bar, nothing else
    assert ex1.metrics["20"]["paper_energy"] == 1066.0
    assert "decreasing in sigma_bar: yes" in c and "energy increasing in sigma_bar: yes" in c
    assert "do not agree" in c  # the paper's absolute energies are not reproduced, and we say so
