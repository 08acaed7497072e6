"""Comparison campaigns (``pptc compare NAME --samples N --stress FAMILY``): the stress families, the same samples
for every controller, the statistics, resume, bad input; the tuning protocol's MRP gains.

Tiny campaigns (31 s maneuvers, 50 ms control, 3 samples) keep the file near a minute on 2 cores.
"""

import contextlib
import io
import json
import math
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pptc.status import Status
from scenarios.attitude.scenarios import (
    ControllerConfig,
    Slew3DConfig,
    SlewConfig,
    TrackConfig,
    run_attitude,
    spacecraft_params,
)
from scenarios.campaign import CampaignError, draw_sample, read_rows, resolve_campaign
from scenarios.campaign.comparison import CONTROLLERS, _controller_stats, families, family_file
from scenarios.campaign.config import PASS_CRITERIA
from scenarios.campaign.statistics import by_status, status_note
from scenarios.cli import STRESS_FAMILIES, main
from scenarios.config import ConfigError, apply_overrides
from scenarios.runner import RunContext

TINY = ["scenario.t_final=31.0", "scenario.control.period=0.05", "dispersion.pulses.settle=0.0"]  # 1 s after T
def _family_files(family: str) -> dict[str, Path]:
    """The family's files by scenario (a family may apply to some scenarios only: wheel-failure to slew-rw)."""
    out = {}
    for n in ("slew", "slew3d", "slew-rw", "track"):
        with contextlib.suppress(ConfigError):
            out[n] = family_file(family, n)
    return out


FAMILY_FILES = {f: _family_files(f) for f in STRESS_FAMILIES}


def compare_args(out, *extra, samples=3, family="pulses"):
    sets = [a for s in TINY for a in ("--set", s)]
    return ["compare", "slew", "--samples", str(samples), "--stress", family, "--batch", "2", *sets, "--out", str(out),
            "--quiet", *extra]


def test_the_families_in_the_help_are_the_files():
    assert tuple(families()) == STRESS_FAMILIES


@pytest.mark.parametrize("family", STRESS_FAMILIES)
def test_every_family_is_a_documented_campaign_for_slew_and_track(family):
    """Each family file is commented, holds only keys of the campaign, and resolves for every maneuver."""
    for name, path in FAMILY_FILES[family].items():
        text = path.read_text()
        assert text.startswith(f'# Stress family "{family}"') and "docs/comparison.md" in text.splitlines()[0]
        tomllib.loads(text)
        resolve_campaign(name, str(path), [], 2, None)  # unknown keys would be a ConfigError


def test_the_families_change_what_they_say():
    slew = {f: resolve_campaign("slew", str(FAMILY_FILES[f]["slew"]), [], 2, None) for f in STRESS_FAMILIES
            if "slew" in FAMILY_FILES[f]}
    base = resolve_campaign("slew", None, [], 2, None)
    assert slew["nominal"] == base
    ini = slew["initial"].dispersion.initial
    rho_0 = slew["initial"].scenario.controller.rho_0_deg
    assert ini.distribution == "uniform" and ini.attitude_bound_deg == pytest.approx(0.9 * rho_0)
    inert = slew["inertia"].dispersion
    assert inert.inertia.principal_pct == (25.0,) * 3 and inert.inertia.products_pct > 0.0
    assert inert.panels.stiffness_pct == 50.0
    pulses = slew["pulses"].dispersion.pulses
    assert pulses.count == 1 and pulses.window == "after_T"
    # the same start window as in a 60 s run, and 15 s after it to see the recovery
    assert pulses.settle == 15.0 and slew["pulses"].scenario.t_final == 75.0
    nominal, noisy = (spacecraft_params(c.scenario, 0).sensors for c in (base, slew["sensors-2x"]))
    for part, keys in (("star_tracker", ("cross_boresight_std", "about_boresight_std")),
                       ("gyro", ("angle_random_walk", "rate_random_walk"))):
        for k in keys:
            want = 2.0 * getattr(getattr(nominal, part), k)
            assert getattr(getattr(noisy, part), k) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("name", ["slew", "slew3d", "track"])
def test_the_torque_limit_family_is_below_what_the_maneuver_needs(name):
    """Measured: the nominal maneuver with pptc peaks above the family's limit (by more than 10 %)."""
    cfg_type = {"slew": SlewConfig, "slew3d": Slew3DConfig, "track": TrackConfig}[name]
    cfg = apply_overrides(cfg_type(), [f"t_final={cfg_type().controller.T + 1.0}", "control.period=0.05"])
    need = run_attitude(cfg, RunContext(quiet=True)).metrics["peak_torque_Nm"]
    limited = resolve_campaign(name, str(FAMILY_FILES["torque-limit"][name]), [], 2, None)
    limit = max(spacecraft_params(limited.scenario, 0).actuator.torque_limit)
    assert limit < 0.9 * need


def test_the_mrp_gains_follow_the_tuning_protocol():
    """K = 4 ς_z1 ς_z2 J0_zz and P = (ς_z1 + ς_z2) J0_zz: MRP feedback's linearised z axis has the poles −ς_z."""
    c = ControllerConfig()
    J_zz = spacecraft_params(SlewConfig(), 0).locked_inertia_B[2, 2]
    s1, s2 = c.varsigma_z
    assert c.K == pytest.approx(4.0 * s1 * s2 * J_zz, rel=1e-3) and c.P == pytest.approx((s1 + s2) * J_zz, rel=1e-3)
    assert c.dsc_k == c.varsigma_z
    poles = np.roots([J_zz, c.P, c.K / 4.0])  # J θ̈ + P θ̇ + (K/4) θ = 0 (σ ≈ θ/4)
    assert np.allclose(sorted(-poles.real), [s1, s2], rtol=2e-3)


def test_redraw_keeps_the_rigid_draws_and_replaces_the_others():
    wide = ["dispersion.inertia.principal_pct=[25.0, 25.0, 25.0]", "dispersion.inertia.products_pct=10.0"]
    refuse = resolve_campaign("slew", None, TINY + wide, 300, None)
    redraw = resolve_campaign("slew", None, TINY + wide + ['dispersion.inertia.non_physical="redraw"'], 300, None)
    redrawn = 0
    for i in range(300):
        new = draw_sample(redraw, i)
        J = np.array(new.params.hub.inertia_B)
        d = np.linalg.eigvalsh(J)
        assert d.min() > 0 and 2 * d.max() <= d.sum()  # a rigid body: positive definite, triangle inequality
        try:
            old = draw_sample(refuse, i)
        except CampaignError as exc:
            assert "non-physical hub" in str(exc) and new.drawn["hub_redraws"] >= 1
            redrawn += 1
            continue
        assert new.drawn["hub_redraws"] == 0 and old.params == new.params  # the same stream, the same draw
    assert redrawn >= 1
    with pytest.raises(ConfigError, match=r"dispersion.inertia.non_physical = 'maybe' is not allowed; "
                                          r"allowed: one of 'refuse', 'redraw'"):
        resolve_campaign("slew", None, ['dispersion.inertia.non_physical="maybe"'], 2, None)


def test_stats_count_a_stopped_run_as_an_infinite_error():
    def row(status, err, settle, margin, passed):
        return {"status": status, "pass": passed, "missed": [] if passed else ["precision_after_T"], "metrics": {
            "funnel_margin_min": margin, "true_funnel_margin_min": margin, "max_pointing_error_after_T_deg": err,
            "time_below_0p01deg_s": settle, "peak_torque_Nm": 20.0, "peak_commanded_torque_Nm": 20.0,
            "saturated_time_s": 6.0, "sim_time_s": 60.0, "torque_total_variation": 100.0}}

    rows = [row(Status.COMPLETED, 1e-3, 24.0, 0.5, True)] * 98 + [row(Status.TARGET_MISSED, 0.02, None, 0.4, False),
                                                                   row(Status.FUNNEL_BREACHED, 2e-3, 24.0, -0.1, False)]
    rows = [r | {"index": i} for i, r in enumerate(rows)]
    s = _controller_stats(rows)
    assert s["samples"] == 100 and s["passed"] == 98 and s["stopped"] == 1 and s["failed_samples"] == [98, 99]
    assert s["error_after_T_max_deg"] == math.inf and s["error_after_T_p99_deg"] == 0.02
    assert s["settle_0p01deg_p99_s"] == math.inf and s["settle_0p01deg_p50_s"] == 24.0
    assert s["funnel_margin_min"] == -0.1 and s["funnel_margin_p1"] == 0.4
    assert s["time_at_limit_mean"] == pytest.approx(0.1)
    assert 0.93 < s["pass_rate_lower_95"] < 0.98  # Clopper–Pearson, 98/100: 0.9384


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "pulses"
    assert main(compare_args(out)) == 0
    return out


def test_every_controller_runs_the_same_samples(compared):
    c = json.loads((compared / "comparison.json").read_text())
    assert c["kind"] == "compare-montecarlo" and c["status"] == "completed" and c["same_samples"]
    assert list(c["metrics"]) == list(CONTROLLERS)
    rows = {k: read_rows(compared / k)[0] for k in CONTROLLERS}
    for i in range(3):
        params = [rows[k][i]["params"] for k in CONTROLLERS]
        assert all(p == params[0] for p in params) and "pulse0_torque_Nm" in params[0]
    for k in CONTROLLERS:  # the table's counts, recounted from the rows
        m = c["metrics"][k]
        assert m["samples"] == 3 and m["passed"] == sum(r["pass"] for r in rows[k].values())
        errs = [r["metrics"]["max_pointing_error_after_T_deg"] for r in rows[k].values()]
        stopped = [r["status"] not in ("completed", "target_missed") for r in rows[k].values()]
        worst = max(math.inf if s or e is None else e for e, s in zip(errs, stopped, strict=True))
        assert m["error_after_T_max_deg"] == (None if worst == math.inf else worst)  # strict JSON: inf as null
        assert m["peak_torque_max_Nm"] == max(r["metrics"]["peak_torque_Nm"] for r in rows[k].values())


def test_the_comparison_each_campaign_and_show_count_the_same(compared, capsys):
    """The comparison's counts, recounted from each controller's rows, agree with that controller's campaign summary
    and with what ``pptc show`` prints for it (the pass, every target, the statuses, the worst error after T)."""
    c = json.loads((compared / "comparison.json").read_text())
    for k in CONTROLLERS:
        rows = list(read_rows(compared / k)[0].values())
        summary = json.loads((compared / k / "summary.json").read_text())
        m = c["metrics"][k]
        assert summary["pass_rate"]["count"] == m["passed"] == sum(r["pass"] for r in rows)
        for name in PASS_CRITERIA:
            assert summary["criteria"][name]["count"] == sum(name not in r["missed"] for r in rows), (k, name)
            assert all(r["criteria"][name] == (name not in r["missed"]) for r in rows)
        assert summary["by_status"] == m["by_status"] == by_status(rows)
        assert sum(s["samples"] for s in m["by_status"].values()) == 3
        worst = summary["metrics"]["max_pointing_error_after_T_deg"]
        assert (worst["max"] if not worst["inf"] else None) == m["error_after_T_max_deg"]
        capsys.readouterr()
        assert main(["show", str(compared / k)]) == 0
        shown = capsys.readouterr().out
        for name in PASS_CRITERIA:
            r = summary["criteria"][name]
            assert re.search(rf"^{name} +{r['count']} +{r['of'] - r['count']} +{r['of']} ", shown, re.M), (k, name)
        for status, s in m["by_status"].items():
            assert re.search(rf"^{status} +{s['samples']} +{s['passed']}$", shown, re.M), (k, status)
        assert f"{k}: {status_note(m['by_status'], m['pass_criteria'])}" in " ".join(c["table"].split())


def test_show_prints_the_table_and_a_rerun_resumes(compared, capsys):
    before = {k: (compared / k / "samples.jsonl").read_bytes() for k in CONTROLLERS}
    assert main(compare_args(compared)) == 0  # nothing left to run
    assert {k: (compared / k / "samples.jsonl").read_bytes() for k in CONTROLLERS} == before
    capsys.readouterr()
    assert main(["show", str(compared)]) == 0
    shown = capsys.readouterr().out
    assert "comparison of slew, stress pulses (3 samples, seed 0, the same samples for every controller: yes)" in shown
    for k in CONTROLLERS:
        assert f"\n{k} " in shown
    lines = shown.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("controller "))
    assert len({len(line) for line in lines[head:head + 2 + len(CONTROLLERS)]}) == 1  # aligned


def test_a_comparison_extends_and_refuses_another_in_its_folder(compared, tmp_path, capsys):
    import shutil

    out = tmp_path / "grow"
    shutil.copytree(compared, out)
    assert main(compare_args(out, samples=4)) == 0
    c = json.loads((out / "comparison.json").read_text())
    assert all(m["samples"] == 4 for m in c["metrics"].values())
    capsys.readouterr()
    before = sorted(p.name for p in out.rglob("*"))
    assert main(compare_args(out, family="initial")) == 2
    assert "holds another comparison (family: 'pulses' there, 'initial' here)" in capsys.readouterr().err
    assert sorted(p.name for p in out.rglob("*")) == before
    assert main(compare_args(out, "--set", "dispersion.pulses.count=2")) == 2  # a controller folder differs
    assert "holds a different campaign" in capsys.readouterr().err
    assert main(compare_args(out, "--force", family="initial", samples=1)) == 0  # --force starts afresh
    assert json.loads((out / "comparison.json").read_text())["family"] == "initial"


@pytest.mark.parametrize(("args", "words"), [
    (["--stress", "nominal"], "--stress needs --samples N"),
    (["--workers", "2"], "--workers needs --samples N"),
    (["--samples", "3", "--stress", "bogus"],
     "--stress 'bogus' is not a stress family; available: gyro-bias-step, inertia, initial"),
    (["--samples", "3", "--stress", "../slew"], "--stress '../slew' is not a stress family"),
    (["--samples", "3", "--stress", "torque-limit-slew"], "--stress 'torque-limit-slew' is not a stress family"),
    (["--samples", "0"], "--samples 0: must be an integer >= 1"),
    (["--samples", "3", "--workers", "0"], "--workers 0: must be an integer >= 1"),
    (["--samples", "3", "--no-record"], "--no-record: a comparison over dispersed samples writes no recording"),
    (["--samples", "3", "--stress", "pulses", "--config", "x.toml"], "--stress and --config both name the campaign"),
    (["--samples", "3", "--set", "dispersion.pulses.count=-1"], "dispersion.pulses.count = -1"),
    (["--samples", "3", "--set", "scenario.controller.K=-5.0"], "scenario.controller.K must be > 0, got -5"),
    (["--samples", "3", "--set", 'scenario.controller.kind="dsc"'],
     "--set 'scenario.controller.kind=\"dsc\"': a comparison runs every controller"),
])
def test_bad_comparison_input_names_the_option_and_writes_nothing(tmp_path, capsys, args, words):
    out = tmp_path / "bad"
    assert main(["compare", "slew", *args, "--out", str(out), "--quiet"]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_a_family_without_a_file_for_the_scenario_says_which_it_has(tmp_path, monkeypatch, capsys):
    from scenarios.campaign import comparison

    (tmp_path / "only-slew.toml").write_text('# Stress family "only" (docs/comparison.md)\n')
    monkeypatch.setattr(comparison, "STRESS_DIR", tmp_path)
    assert main(["compare", "track", "--samples", "2", "--stress", "only", "--out", str(tmp_path / "x")]) == 2
    assert "--stress 'only' has no file for scenario 'track' (it has one for: slew)" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_controller_refused_by_its_own_check_is_listed_and_the_others_run(tmp_path, capsys):
    """An initial error beyond ρ₀ is refused by the funnel laws (the barrier needs |e(0)| < ρ₀), not by the others."""
    out = tmp_path / "wide"
    extra = ["--set", 'dispersion.initial.distribution="uniform"', "--set", "dispersion.initial.attitude_deg=1.5"]
    assert main(compare_args(out, *extra, samples=1, family="nominal")) == 0
    c = json.loads((out / "comparison.json").read_text())
    assert set(c["refused"]) == {"pptc", "ppc-exp"} and list(c["metrics"]) == ["mrp-feedback", "dsc"]
    assert "the barrier needs |e(0)| < rho_0" in c["refused"]["pptc"]
    assert "pptc: refused:" in c["table"]


def test_same_samples_says_no_when_a_controller_drew_other_parameters(compared, tmp_path):
    import shutil

    from scenarios.campaign.comparison import plan_comparison, summarize_comparison

    out = tmp_path / "edited"
    shutil.copytree(compared, out)
    path = out / "dsc" / "samples.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    rows[1]["params"]["hub_Jxx_kgm2"] *= 1.01
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    plan = plan_comparison("slew", "pulses", None, TINY, 3, None)
    assert summarize_comparison(plan, compared)["same_samples"]
    assert not summarize_comparison(plan, out)["same_samples"]


def _listing(root: Path) -> list[str]:
    """What a refused command must leave as it was (the lock file beside the folder stays by design: deleting it
    would let two writers lock two different files)."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if not p.name.endswith(".lock"))


HOSTILE_NUMBERS = ["0", "-1", "1.5", "nan", "1e9", "", "x", "2", "1"]
HOSTILE_FAMILIES = ["nominal", "pulses", "bogus", "", "../slew", "nominal.toml", "torque-limit-slew", "/etc/passwd",
                    "\u00e9", "-", "--samples"]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(samples=st.sampled_from(HOSTILE_NUMBERS), workers=st.sampled_from(HOSTILE_NUMBERS),
       batch=st.sampled_from(HOSTILE_NUMBERS), family=st.one_of(st.sampled_from(HOSTILE_FAMILIES), st.text(max_size=8)),
       existing=st.sampled_from(["none", "foreign"]))
@example(samples="1", workers="1", batch="1", family="nominal", existing="foreign")  # valid, into a foreign folder
@example(samples="1", workers="1", batch="2", family="pulses", existing="none")  # valid: it runs
def test_hostile_comparison_options_never_crash_and_never_half_write(samples, workers, batch, family, existing):
    """Whatever is given for --samples, --workers, --batch and --stress: exit 0, 2 or 130, no traceback, a refused
    command leaves its folder as it was; a foreign folder is never replaced."""
    root = Path(tempfile.mkdtemp(prefix="pptc-cmp-prop-"))
    try:
        out = root / "out"
        if existing == "foreign":
            out.mkdir()
            (out / "notes.txt").write_text("mine")
        before = _listing(root)
        sets = [a for s in TINY for a in ("--set", s)]
        args = ["compare", "slew", f"--samples={samples}", f"--workers={workers}", f"--batch={batch}",
                f"--stress={family}", *sets, "--out", str(out), "--quiet"]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(args)
            except SystemExit as exc:  # argparse: a value that is no integer
                code = exc.code
        assert code in (0, 2, 130), (code, args, err.getvalue())
        assert "Traceback" not in err.getvalue(), err.getvalue()
        if existing == "foreign":
            assert code == 2
        if code == 2:
            assert _listing(root) == before, args
        else:
            assert json.loads((out / "comparison.json").read_text())["status"] == "completed"
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _stats_row(passed, samples=300, recovered=None, **values):
    recovered = samples if recovered is None else recovered
    base = {"samples": samples, "passed": passed, "failed_samples": list(range(samples - passed)),
            "funnel_margin_min": 0.7, "error_after_T_p99_deg": 3e-3,
            "settle_0p01deg_p99_s": 24.0, "peak_torque_max_Nm": 21.0, "time_at_limit_mean": 0.0,
            "torque_tv_p50_Nm": 800.0, "recovered": recovered,
            "recovered_rate": recovered / samples if samples else None,
            "unrecovered_samples": list(range(samples - recovered)), "recovery_time_p99_s": 0.0}
    return base | values


def test_verdicts_follow_the_numbers():
    from scenarios.campaign.comparison import verdict_lines, verdicts

    comparison = {"metrics": {
        "pptc": _stats_row(300, funnel_margin_min=0.70, torque_tv_p50_Nm=800.0, error_after_T_p99_deg=3e-3),
        "dsc": _stats_row(299, funnel_margin_min=0.60, torque_tv_p50_Nm=850.0, error_after_T_p99_deg=2e-3),
        "ppc-exp": _stats_row(283, settle_0p01deg_p99_s=None, time_at_limit_mean=0.05, torque_tv_p50_Nm=3000.0),
    }}
    v = verdicts(comparison)
    assert v["dsc"] == {"pass_rate": "level", "recovered_rate": "level", "recovery_time_p99_s": "level",
                        "funnel_margin_min": "ahead", "error_after_T_p99_deg": "behind",
                        "settle_0p01deg_p99_s": "level", "peak_torque_max_Nm": "level", "time_at_limit_mean": "level",
                        "torque_tv_p50_Nm": "level"}  # 300 vs 299 of 300: McNemar p = 1; TV 6 % apart
    assert v["ppc-exp"]["pass_rate"] == "ahead"  # 17 samples only pptc passed, none the other way: p ≈ 1.5e-5
    assert v["ppc-exp"]["settle_0p01deg_p99_s"] == "ahead"  # null: an infinite settle time (a stopped run)
    assert v["ppc-exp"]["time_at_limit_mean"] == "ahead" and v["ppc-exp"]["torque_tv_p50_Nm"] == "ahead"
    assert verdicts({"metrics": {"dsc": _stats_row(3)}}) == {}  # pptc refused: nothing to say
    cut = verdicts({"metrics": {"pptc": _stats_row(0, stopped=300, torque_tv_p50_Nm=39.0), "dsc": _stats_row(0)}})
    assert cut["dsc"]["torque_tv_p50_Nm"] == "n/a" and cut["dsc"]["time_at_limit_mean"] == "n/a"
    assert cut["dsc"]["peak_torque_max_Nm"] == "level"
    # paired: 10 failures each, but on different samples (10 only pptc passed, 10 only dsc did) is level; the same
    # counts with pptc failing a subset of dsc's failures is ahead
    swapped = {"pptc": _stats_row(290, failed_samples=list(range(10))),
               "dsc": _stats_row(290, failed_samples=list(range(10, 20)))}
    assert verdicts({"metrics": swapped})["dsc"]["pass_rate"] == "level"
    nested = {"pptc": _stats_row(299, failed_samples=[0]), "dsc": _stats_row(280, failed_samples=list(range(20)))}
    assert verdicts({"metrics": nested})["dsc"]["pass_rate"] == "ahead"
    slow = {"pptc": _stats_row(0, recovery_time_p99_s=2.0),
            "dsc": _stats_row(0, recovered=270, recovery_time_p99_s=None)}  # 30 never back: p99 infinite
    assert verdicts({"metrics": slow})["dsc"]["recovered_rate"] == "ahead"
    assert verdicts({"metrics": slow})["dsc"]["recovery_time_p99_s"] == "ahead"
    late = {"pptc": _stats_row(0, recovery_time_p99_s=9.0), "dsc": _stats_row(0, recovery_time_p99_s=6.0)}
    assert verdicts({"metrics": late})["dsc"]["recovery_time_p99_s"] == "behind"
    unequal = {"pptc": _stats_row(300), "dsc": _stats_row(100, samples=100)}
    assert verdicts({"metrics": unequal})["dsc"]["pass_rate"] == "n/a"  # an interrupted comparison
    assert any(line.startswith("pptc against dsc: pass rate level, recovered level, p99 recovery time level, worst "
                               "margin ahead") for line in
               verdict_lines(comparison))


def test_ctrl_c_keeps_what_was_done_and_the_same_command_resumes(tmp_path, monkeypatch):
    """SIGINT right after the second batch reached a controller's samples.jsonl: exit 130, comparison.json says
    interrupted and holds the rows so far; the same command finishes the rest without redoing any row."""
    from tests.interrupt import interrupt_after_batches

    interrupt_after_batches(monkeypatch, 2)
    out = tmp_path / "int"
    assert main([*compare_args(out, samples=2, family="nominal"), "--batch", "1"]) == 130
    c = json.loads((out / "comparison.json").read_text())
    assert c["status"] == "interrupted" and "rerun the same command" in c["message"]
    assert c["metrics"]["pptc"]["samples"] == 2 and c["metrics"]["dsc"]["samples"] == 0
    kept = (out / "pptc" / "samples.jsonl").read_bytes()
    monkeypatch.undo()
    assert main(compare_args(out, samples=2, family="nominal")) == 0
    assert (out / "pptc" / "samples.jsonl").read_bytes() == kept
    c = json.loads((out / "comparison.json").read_text())
    assert c["status"] == "completed" and all(m["samples"] == 2 for m in c["metrics"].values())
