"""The paper's Example 1: its claims, and agreement with an independent implementation (tests/independent.py).

The agreement tests compare whole series (x, u, ϑ̂, σ₂ on the 1 ms grid), not a few numbers: in the
paper's run ϑ̂ stays below 0.026, so an error in the regressor Φ or in the leakage σ₂ moves x(T) and
the energy by less than 1e-4, and only ϑ̂ shows it. ``SENSITIVE`` is a second case, chosen so that such
errors show in x and u as well. ``tests/mutations/run.py`` applies deliberate errors to the law and
checks that these tests fail for each one.
"""

import dataclasses
import itertools

import numpy as np
import pytest

from scenarios.paper.ex1 import PAPER_TABLE1_ENERGY, Example1Config, _ex1_claims, run_example1
from scenarios.registry import RunContext
from tests.independent import sigma2, simulate_example1

CFG = Example1Config()
SIGMA_BARS = CFG.sigma_bars
# ϑ̂(0) = 5 makes ϑ̂φ a large part of ᾱ (so an error in Φ moves x and u); ι_ϑ = 0.01 makes the leakage
# 2ι_ϑσ₂ϑ̂ set ϑ̂ over the whole horizon (2ι_ϑσ̄ = 0.4 /s) instead of within milliseconds; ε rate 1
# makes ε(t − T) and ε(t) differ by e^{−T} = 0.61. Not the paper's numbers: a case for the law's terms.
SENSITIVE = dataclasses.replace(CFG, sigma_bars=(20.0,), theta_hat0=5.0, iota_theta=0.01, epsilon_rate=1.0,
                                t_final=5.0)
PARAMS = ("T", "rho_0", "rho_T", "upsilon_rho", "upsilon_sigma", "epsilon_rate", "g_lower", "varsigma_z",
          "iota_theta", "x0")


@pytest.fixture(scope="module")
def ex1():
    return run_example1(CFG, RunContext(quiet=True))


@pytest.fixture(scope="module")
def sensitive():
    return run_example1(SENSITIVE, RunContext(quiet=True))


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


def _series_errors(out, cfg: Example1Config, sigma_bar: float) -> dict:
    """The run's series against the independent implementation on the same grid: max |Δx|/ρ, max |Δu| and
    max |Δϑ̂| relative to the largest |u|, |ϑ̂|, and max |Δσ₂|/σ₂ against the paper's formula for σ₂."""
    ts = {k: out.timeseries[f"{sigma_bar:g}/{k}"] for k in ("t", "x", "u", "rho", "theta_hat", "sigma2")}
    p = {k: getattr(cfg, k) for k in PARAMS}
    ref = simulate_example1(sigma_bar, p, t_final=cfg.t_final, theta_hat0=cfg.theta_hat0, t_eval=ts["t"])
    assert np.array_equal(ref["t"], ts["t"])
    s2 = np.array([sigma2(t, sigma_bar, p) for t in ts["t"]])
    return {"x": np.max(np.abs(ts["x"] - ref["x"]) / ts["rho"]),
            "u": np.max(np.abs(ts["u"] - ref["u"])) / np.max(np.abs(ref["u"])),
            "theta_hat": np.max(np.abs(ts["theta_hat"] - ref["theta_hat"])) / np.max(np.abs(ref["theta_hat"])),
            "sigma2": np.max(np.abs(ts["sigma2"] - s2) / s2)}


# Both sides integrate to rtol ≤ 1e-8 (ours RK45 1e-8, the independent DOP853 1e-10); measured: x 3.6e-8 ρ,
# u 2.1e-8, ϑ̂ 8.3e-8 (paper case, σ̄ = 100, the worst); sensitive case x 3.5e-7 ρ, u 7.1e-8, ϑ̂ 6.2e-9;
# σ₂ to 3e-14. The bounds leave a factor of 5-100 over that noise.
SERIES_TOL = {"x": 2e-6, "u": 2e-6, "theta_hat": 1e-5, "sigma2": 1e-12}


@pytest.mark.parametrize("sigma_bar", [20.0, 100.0])
def test_agrees_with_independent_implementation(ex1, sigma_bar):
    p = {k: getattr(CFG, k) for k in PARAMS}
    ref = simulate_example1(sigma_bar, p, t_final=CFG.t_final)
    m = ex1.metrics[f"{sigma_bar:g}"]
    assert m["x_T"] == pytest.approx(ref["x_T"], rel=1e-4)
    assert m["x_10"] == pytest.approx(ref["x_10"], rel=1e-3)
    assert m["energy"] == pytest.approx(ref["energy"], rel=1e-5)


@pytest.mark.parametrize("sigma_bar", [20.0, 100.0])
def test_series_agree_with_independent_implementation(ex1, sigma_bar):
    err = _series_errors(ex1, CFG, sigma_bar)
    assert all(err[k] < tol for k, tol in SERIES_TOL.items()), err


def test_sensitive_case_agrees_with_independent_implementation(sensitive):
    """ϑ̂ = O(1) throughout (from 5 down to about 1e-2 at 5 s): the regressor's and the leakage's terms
    matter to x, u and ϑ̂ (see SENSITIVE)."""
    assert sensitive.status == "completed", sensitive.message
    th = sensitive.timeseries["20/theta_hat"]
    assert th[0] == 5.0 and np.min(th) > 0.0
    err = _series_errors(sensitive, SENSITIVE, 20.0)
    assert all(err[k] < tol for k, tol in SERIES_TOL.items()), err


def test_claims_follow_the_numbers(ex1):
    """The verdicts of the claims paragraph, from this run's numbers, and the same metrics changed so that
    each claim fails: the verdict follows."""
    verdicts = [c.verdict for c in _ex1_claims(ex1.metrics, CFG)]
    assert verdicts == ["reproduced", "reproduced", "holds by construction", "reproduced", "consistent",
                        "NOT reproduced"]
    bad = {k: dict(m) for k, m in ex1.metrics.items()}
    bad["20"].update(max_ratio=1.2, x_T=1e-4, u_0=bad["20"]["u_0"] + 1e-3, energy=1e5)
    assert [c.verdict for c in _ex1_claims(bad, CFG)] == ["NOT reproduced"] * 4 + ["consistent", "NOT reproduced"]
    # energies set to the paper's Table 1 within 5 %: they agree
    close = {k: dict(m, energy=1.05 * PAPER_TABLE1_ENERGY[float(k)]) for k, m in ex1.metrics.items()}
    claims = _ex1_claims(close, CFG)
    assert claims[-1].verdict == "reproduced" and "agree within 10%" in claims[-1].ours


def test_table_and_claims_text(ex1):
    assert set(ex1.metrics) == {f"{sb:g}" for sb in SIGMA_BARS}  # one entry per sigma_bar, nothing else
    assert ex1.metrics["20"]["paper_energy"] == 1066.0
    lines = ex1.table.splitlines()
    head = next(k for k, line in enumerate(lines) if line.startswith("sigma_bar"))
    widths = {len(line) for line in lines[head:head + 2 + len(SIGMA_BARS)]}
    assert len(widths) == 1  # the header, the units and every row end at the same column
    assert "paper Table 1" in lines[head] and "[s]" in lines[head + 1] and "1066" in lines[head + 2]
    c = ex1.claims.splitlines()
    numbered = [line for line in c if line.startswith("(")]
    assert [line[:4] for line in numbered] == [f"({k}) " for k in range(1, 7)]
    assert max(len(line) for line in c) <= 100 and ex1.claims in ex1.table
    # the factors in the text are the run's: Table 1 / ours, the smallest and the largest over σ̄
    r = [PAPER_TABLE1_ENERGY[sb] / m["energy"] for sb, m in zip(SIGMA_BARS, rows(ex1), strict=True)]
    assert f"ours are {min(r):.3g}-{max(r):.3g} times smaller" in ex1.claims.replace("\n    ", " ")
