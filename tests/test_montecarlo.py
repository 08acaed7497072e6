"""Monte Carlo campaigns: seeds, batch = one at a time, resume after a kill, executors, bad specs.

Tiny campaigns (31 s slews, 50 ms control, 4 samples) keep the file under a minute on 2 cores.
"""

import dataclasses
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenarios.campaign import (
    CampaignError,
    MonteCarloConfig,
    campaign_header,
    draw_sample,
    read_rows,
    rerun_sample,
    resolve_campaign,
    run_campaign,
    run_sample_batch,
)
from scenarios.campaign.folder import max_relative_difference
from scenarios.cli import main
from scenarios.config import ConfigError, field_comments, load_toml, to_toml

# n samples without a failure show a pass rate of at least 0.05^(1/n) (95 % lower bound): 22.4 % for 2, 47.3 % for 4.
# The tiny campaigns require 20 %, which 2 passes do show, so exit code 0 still means the requirement was shown
# (the default 99.9 % needs 2995 samples: test_a_campaign_too_small_to_show_its_requirement_exits_1).
TINY = ["scenario.t_final=31.0", "scenario.control.period=0.05", "required_pass_rate=0.2"]
PPTC = str(Path(sys.executable).with_name("pptc"))
# run_attitude_batch places satellite k at x = 20 k m; MuJoCo's rounding then depends on the position
# (1e-17 in one step), which the closed loop amplifies to ~1e-10 relative in the metrics. Position 0
# of a batch equals the run alone exactly.
POSITION_RTOL = 1e-8


def tiny(samples=4, extra=()):
    return resolve_campaign("slew", None, TINY + list(extra), samples, None)


def cli_args(out, *extra, samples=4):
    sets = [a for s in TINY for a in ("--set", s)]
    return ["montecarlo", "slew", "--samples", str(samples), "--batch", "2", *sets, "--out", str(out), "--quiet",
            *extra]


def table(rows):
    """The rows without their wall times (the only part that may differ between identical runs)."""
    return {i: {k: v for k, v in r.items() if k != "timing"} for i, r in rows.items()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("mc") / "ref"
    summary = run_campaign("slew", tiny(), out, batch=2, record_worst=True)
    rows, _ = read_rows(out)
    return out, summary, rows


def test_draws_depend_only_on_seed_and_index():
    c = tiny()
    a, b = draw_sample(c, 3), draw_sample(c, 3)
    assert a.drawn == b.drawn and a.params == b.params and a.inertia_scale == b.inertia_scale
    assert draw_sample(c, 4).drawn != a.drawn
    assert draw_sample(tiny(extra=["seed=7"]), 3).drawn != a.drawn
    # each dispersion group has its own stream: switching the panels off leaves the inertia draw alone
    no_panels = draw_sample(tiny(extra=["dispersion.panels.stiffness_pct=0.0"]), 3).drawn
    assert no_panels["hub_Jxx_kgm2"] == a.drawn["hub_Jxx_kgm2"]
    assert no_panels["panel_pos_y_stiffness_Nm_rad"] == 6740.0


def test_draws_follow_the_declared_dispersion():
    from scenarios.campaign import nominal_spacecraft

    c = tiny()
    nominal = nominal_spacecraft(c.scenario)
    J_nom = np.diag(nominal.locked_inertia_B)
    samples = [draw_sample(c, i, nominal) for i in range(300)]
    jxx = np.array([s.drawn["hub_Jxx_kgm2"] for s in samples])
    jxy = np.array([s.drawn["hub_Jxy_kgm2"] for s in samples])
    k = np.array([s.drawn["panel_neg_y_stiffness_Nm_rad"] for s in samples])
    assert 900 * 0.8 <= jxx.min() < 900 * 0.82 and 900 * 1.18 < jxx.max() <= 900 * 1.2  # uniform ±20 %
    assert np.abs(jxy).max() <= 0.05 * 600 and np.abs(jxy).max() > 0.045 * 600  # ±5 % of the smallest moment
    assert 6740 * 0.7 <= k.min() < 6740 * 0.73 and 6740 * 1.27 < k.max() <= 6740 * 1.3
    for s in samples[:20]:  # the controller's J0 keeps the nominal principal moments
        J0 = s.params.locked_inertia_B @ np.diag(s.inertia_scale)
        assert np.allclose(np.diag(J0), J_nom, rtol=1e-12)
    normal = tiny(extra=['dispersion.inertia.distribution="normal"',
                         "dispersion.inertia.principal_pct=[10.0, 10.0, 10.0]"])
    d = np.array([draw_sample(normal, i, nominal).drawn["hub_Jzz_kgm2"] / 600 - 1 for i in range(300)])
    assert np.abs(d).max() <= 0.3 + 1e-12 and 0.08 < d.std() < 0.12  # 1σ = 10 %, truncated at ±3σ


def test_batch_equals_one_at_a_time():
    c = tiny()
    batch = run_sample_batch(c, [0, 1, 2])
    alone = [rerun_sample(c, row["index"])[0] for row in batch]
    for a, b in zip(alone, batch, strict=True):
        assert a["params"] == b["params"] and a["status"] == b["status"] and a["criteria"] == b["criteria"]
        assert max_relative_difference(a["metrics"], b["metrics"]) <= POSITION_RTOL
    assert alone[0]["metrics"] == batch[0]["metrics"]  # position 0 of the batch: bit for bit


def test_summary_has_pass_rates_percentiles_and_the_worst(reference):
    out, summary, rows = reference
    assert summary["status"] == "completed" and summary["done"] == 4
    assert summary["pass_rate"]["count"] == 4 and summary["pass_rate"]["rate"] == 1.0
    assert summary["pass_rate"]["lower_95"] == pytest.approx(0.05 ** (1 / 4), rel=1e-12)  # Clopper–Pearson, 4/4
    assert summary["pass_rate"]["met"]  # 47.3 % >= the 20 % required of the tiny campaigns
    assert summary["pass_rate"]["samples_needed"] == summary["pass_rate"]["samples_needed_without_failure"] == 2
    margins = {i: r["metrics"]["funnel_margin_min"] for i, r in rows.items()}
    m = summary["metrics"]["funnel_margin_min"]
    # p50 is an observed value: the least one that at least half of the samples do not exceed (the 2nd of 4)
    assert m["n"] == 4 and m["min"] == min(margins.values()) and m["p50"] == sorted(margins.values())[1]
    assert [w["index"] for w in summary["worst"]] == sorted(margins, key=margins.get)
    assert summary["worst"][0]["params"] == rows[summary["worst"][0]["index"]]["params"]
    assert set(summary["parameters_drawn"]) >= {"hub_Jxx_kgm2", "inertia_error_z", "panel_pos_y_damping_Nms_rad"}
    assert json.loads((out / "summary.json").read_text())["pass_rate"] == summary["pass_rate"]
    rec = summary["worst_recording"]
    assert rec["matches_table"] and rec["index"] == summary["worst"][0]["index"]
    from tests.rrd import entity_paths

    assert "/att/err/x/e" in entity_paths(rec["recording"])


def test_resume_after_a_killed_run(reference, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([PPTC, *cli_args(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None:
        if (out / "samples.jsonl").exists() and (out / "samples.jsonl").read_bytes().count(b"\n") >= 2:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    before, _ = read_rows(out)
    assert 2 <= len(before) < 4, "the run was not killed mid-campaign"
    assert main(cli_args(out)) == 0
    after, _ = read_rows(out)
    assert table(after) == table(reference[2])  # same batches, same numbers
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"


def test_resume_drops_a_partial_last_line(reference, tmp_path):
    out = tmp_path / "cut"
    shutil.copytree(reference[0], out)
    data = (out / "samples.jsonl").read_bytes()
    lines = data.splitlines(keepends=True)
    (out / "samples.jsonl").write_bytes(b"".join(lines[:2]) + lines[2][: len(lines[2]) // 2])
    assert sorted(read_rows(out)[0]) == [0, 1]
    summary = run_campaign("slew", tiny(), out, batch=2)
    rows, good = read_rows(out)
    assert table(rows) == table(reference[2]) and good == (out / "samples.jsonl").stat().st_size
    assert summary["done"] == 4


def test_a_folder_with_another_campaign_is_refused(reference, tmp_path, capsys):
    out = tmp_path / "other"
    shutil.copytree(reference[0], out)
    assert main(cli_args(out, "--set", "dispersion.inertia.products_pct=2.0")) == 2
    err = capsys.readouterr().err
    assert "different campaign" in err and "dispersion.inertia.products_pct = 5.0 in the folder, 2.0 now" in err
    assert main(cli_args(out, "--seed", "3")) == 2
    assert "seed = 0 in the folder, 3 now" in capsys.readouterr().err
    # more samples of the same campaign are a resume, not another campaign
    assert main(cli_args(out, samples=5)) == 0
    rows, _ = read_rows(out)
    assert sorted(rows) == [0, 1, 2, 3, 4] and table({i: rows[i] for i in range(4)}) == table(reference[2])


def test_force_starts_another_campaign_afresh(reference, tmp_path, capsys):
    out = tmp_path / "other"
    shutil.copytree(reference[0], out)
    assert main(cli_args(out, "--seed", "3", "--force", samples=2)) == 0
    rows, _ = read_rows(out)
    assert sorted(rows) == [0, 1] and all(r["seed"]["entropy"] == 3 for r in rows.values())
    assert not (out / "worst").exists()  # nothing of the old campaign is left


def test_a_duplicated_row_is_corruption(reference, tmp_path, capsys):
    out = tmp_path / "dup"
    shutil.copytree(reference[0], out)
    lines = (out / "samples.jsonl").read_bytes().splitlines(keepends=True)
    (out / "samples.jsonl").write_bytes(b"".join(lines) + lines[1])
    with pytest.raises(CampaignError, match="line 5 repeats sample 1"):
        read_rows(out)
    before = (out / "samples.jsonl").read_bytes()
    assert main(cli_args(out)) == 2
    assert "repeats sample 1" in capsys.readouterr().err and (out / "samples.jsonl").read_bytes() == before


def test_an_interrupt_leaves_a_summary_that_agrees_with_the_rows(tmp_path, capsys, monkeypatch):
    """The signal arrives right after a batch reached samples.jsonl, before the campaign counted it."""
    from tests.interrupt import interrupt_after_batches

    interrupt_after_batches(monkeypatch, 2)
    out = tmp_path / "int"
    assert main(cli_args(out, samples=6)) == 130
    s = json.loads((out / "summary.json").read_text())
    rows, _ = read_rows(out)
    assert s["status"] == "interrupted" and s["done"] == len(rows) == 4
    monkeypatch.undo()
    assert main(cli_args(out, samples=6)) == 0  # and it resumes


def test_process_pool_gives_the_same_table(reference, tmp_path):
    run_campaign("slew", tiny(), tmp_path, batch=2, workers=2)
    assert table(read_rows(tmp_path)[0]) == table(reference[2])


def test_dask_local_cluster_gives_the_same_table(reference, tmp_path):
    pytest.importorskip("distributed")
    summary = run_campaign("slew", tiny(), tmp_path, batch=2, workers=2, executor="dask")
    assert summary["execution"]["executor"] == "dask"
    assert table(read_rows(tmp_path)[0]) == table(reference[2])


@pytest.mark.slow
def test_dask_survives_a_killed_worker(tmp_path):
    """A worker of a local Dask cluster is killed mid-campaign: its nanny restarts it, the scheduler reruns the
    lost batch, and the table has every sample once, equal to the sequential run's."""
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster

    campaign = tiny(samples=8)
    sequential_out = tmp_path / "seq"
    run_campaign("slew", campaign, sequential_out, batch=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        out, seen, killed = tmp_path / "dask", [], []

        def kill_one_worker(text):
            seen.append(text)
            if len(seen) == 3:  # the first batches are in: kill a worker that is running another one
                pids = client.run(lambda: __import__("os").getpid())
                busy = [a for a, tasks in client.processing().items() if tasks] or list(pids)
                killed.append(pids[busy[0]])
                __import__("os").kill(killed[0], signal.SIGKILL)

        summary = run_campaign("slew", campaign, out, batch=1, workers=2, executor="dask",
                               scheduler=cluster.scheduler_address, say=kill_one_worker)
        assert killed and killed[0] not in client.run(lambda: __import__("os").getpid()).values()
    lines = (out / "samples.jsonl").read_bytes().splitlines()
    assert summary["status"] == "completed" and len(lines) == 8  # nothing lost, nothing twice
    assert table(read_rows(out)[0]) == table(read_rows(sequential_out)[0])


def test_only_reruns_one_sample_alone(reference, tmp_path, capsys):
    out = tmp_path / "only"
    shutil.copytree(reference[0], out)
    assert main(cli_args(out, "--only", "2")) == 0
    s = json.loads((out / "sample-2" / "summary.json").read_text())
    assert s["matches_table"] and s["metrics"] == reference[2][2]["metrics"]  # position 0 of its batch
    assert (out / "sample-2" / "recording.rrd").stat().st_size > 10_000


def test_failing_samples_are_listed_with_their_parameters(tmp_path):
    out = tmp_path / "fail"
    # a target tighter than the design guarantees (the design rule is switched off to let it run)
    off = ("--set", "scenario.navigation.design_check=false")
    assert main(cli_args(out, "--set", "scenario.precision_deg=0.0004", *off, samples=2)) == 1  # exit 1: rate not met
    s = json.loads((out / "summary.json").read_text())
    rows, _ = read_rows(out)
    failing = sorted(i for i, r in rows.items() if not r["pass"])
    assert failing and sorted(f["index"] for f in s["failures"]) == failing
    for f in s["failures"]:
        assert "precision_after_T" in f["failed_criteria"] and f["params"] == rows[f["index"]]["params"]
        assert "funnel_kept" not in f["failed_criteria"]
        assert f["metrics"]["max_pointing_error_after_T_deg"] > 0.0004


@pytest.mark.parametrize("override, words", [
    ("dispersion.inertia.principal_pct=[120.0, 0.0, 0.0]", ["dispersion.inertia", "principal_pct[0] = 120.0"]),
    ("dispersion.inertia.principal_pct=[20.0, 20.0]", ["dispersion.inertia", "principal_pct", "3 entries"]),
    ('dispersion.inertia.distribution="gaussian"', ["dispersion.inertia.distribution", "'gaussian'"]),
    ("dispersion.panels.stiffness_pct=-5.0", ["dispersion.panels", "stiffness_pct = -5.0"]),
    ('dispersion.panels.distribution="normal"', []),  # 30 % at 1σ: fine
    ("dispersion.panels.damping_pct=40.0", []),
    ("dispersion.initial.attitude_deg=0.5", ["dispersion.initial.attitude_deg = 0.5", "outside the funnel"]),
    ('pass_criteria=["funnel"]', ["pass_criteria", "'funnel'", "funnel_kept"]),
    ("dispersion.inertia.products_pct=true", ["dispersion.inertia.products_pct", "True"]),
])
def test_bad_dispersion_specs_name_the_key_and_the_value(override, words):
    if not words:
        tiny(extra=[override])
        return
    with pytest.raises(ConfigError) as exc:
        tiny(extra=[override])
    for w in words:
        assert w in str(exc.value)


def test_normal_spread_too_wide_and_unphysical_hubs_are_errors(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"3·stiffness_pct must be < 100 %"):
        tiny(extra=['dispersion.panels.distribution="normal"', "dispersion.panels.stiffness_pct=40.0"])
    wide = tiny(extra=["dispersion.inertia.principal_pct=[90.0, 0.0, 90.0]"], samples=50)
    with pytest.raises(CampaignError, match=r"dispersion.inertia .*principal_pct = \[90.0, 0.0, 90.0\].* sample \d+ "
                                            r"draws a non-physical hub.*triangle inequality"):
        run_campaign("slew", wide, tmp_path / "x")
    assert not (tmp_path / "x").exists()  # nothing was run or written
    assert main(cli_args(tmp_path / "y", "--set", "dispersion.inertia.principal_pct=[90.0, 0.0, 90.0]",
                         samples=50)) == 2
    assert "non-physical hub" in capsys.readouterr().err
    assert main(["montecarlo", "open-loop", "--out", str(tmp_path / "z")]) == 2
    assert "available: slew, slew3d, slew-rw, track" in capsys.readouterr().err
    nothing = tiny(extra=["dispersion.disturbance.amplitude_pct=10.0"])  # the spacecraft has no disturbance
    with pytest.raises(CampaignError, match=r"amplitude_pct = 10.0 has nothing to scale"):
        run_campaign("slew", nothing, tmp_path / "w")
    assert not (tmp_path / "w").exists()


def test_campaign_file_is_complete_and_current():
    from scenarios.cli import CONFIG_DIR

    path = CONFIG_DIR / "montecarlo-slew.toml"
    assert load_toml(MonteCarloConfig, path) == MonteCarloConfig()
    assert path.read_text() == to_toml(MonteCarloConfig(), header=campaign_header("slew"), comments=True), (
        f"{path} is stale: regenerate it with scenarios.campaign.write_campaign_file()")

    from scenarios.campaign import DispersionConfig

    for cls in (MonteCarloConfig, DispersionConfig, *(type(getattr(DispersionConfig(), f.name)) for f in
                                     dataclasses.fields(DispersionConfig))):
        assert set(field_comments(cls)) >= {f.name for f in dataclasses.fields(cls)}, cls.__name__


def test_disturbance_and_gyro_bias_dispersions():
    c = tiny(extra=['scenario.spacecraft.overrides=["disturbance.amplitude_B = [0.0, 0.0, 0.2]", '
                    '"disturbance.frequency = 0.5"]', "dispersion.disturbance.amplitude_pct=50.0",
                    "dispersion.disturbance.random_phase=true", "dispersion.sensors.gyro_bias=1e-5"])
    draws = [draw_sample(c, i) for i in range(100)]
    scale = np.array([s.drawn["disturbance_scale"] for s in draws])
    assert 0.5 <= scale.min() < 0.6 and 1.4 < scale.max() <= 1.5
    for s in draws[:10]:
        d = s.params.disturbance
        assert d.amplitude_B[2] == pytest.approx(0.2 * s.drawn["disturbance_scale"], rel=1e-15)
        assert all(0.0 <= ph < 2 * np.pi for ph in d.phase) and d.frequency == 0.5
    bias = np.array([s.params.sensors.gyro.bias_B for s in draws])
    assert 0.7e-5 < bias.std() < 1.3e-5 and np.abs(bias).max() <= 3e-5


DISPERSED = ['scenario.spacecraft.overrides=["disturbance.amplitude_B = [0.0, 0.0, 0.2]", '
             '"disturbance.frequency = 0.5"]',
             "dispersion.disturbance.amplitude_pct=50.0", "dispersion.disturbance.random_phase=true",
             "dispersion.sensors.gyro_bias=1e-5", "dispersion.initial.attitude_deg=0.1",
             "dispersion.initial.rate_deg_s=0.01"]


def _fingerprint(c, indices) -> str:
    import hashlib

    out = []
    for i in indices:
        s = draw_sample(c, i)
        p = dataclasses.asdict(s.params)
        assert p["disturbance"].pop("pulses") == ()
        assert p.pop("faults") == ()  # (the faults came later, off unless drawn)
        out.append([s.drawn, p, s.inertia_scale, s.initial_sigma_BN, s.initial_omega_BN_B])
    return hashlib.sha256(json.dumps(out).encode()).hexdigest()


def test_the_pulse_group_leaves_the_existing_draws_unchanged():
    """Six samples of a campaign that disperses every group but the pulses: their drawn names (in order), values,
    true spacecraft and initial states hash to what commit 39d2719 (before the pulses existed) gave."""
    assert _fingerprint(tiny(6, DISPERSED), range(6)) == \
        "ff04339662b8915f6a2603013e8464f9fbe88299f2d61f46f37b726e87a3ed93"


def test_pulse_draws_are_reproducible_in_their_window_and_independent_of_the_other_groups():
    base = tiny(extra=DISPERSED)
    on = ["dispersion.pulses.count=2", "dispersion.pulses.torque=[2.0, 8.0]", "dispersion.pulses.duration=[0.1, 0.4]"]
    c = tiny(extra=[*DISPERSED, *on])
    T, t_final = c.scenario.controller.T, c.scenario.t_final
    for i in range(40):
        s, again, plain = draw_sample(c, i), draw_sample(c, i), draw_sample(base, i)
        assert s.drawn == again.drawn and s.params == again.params
        pulses = s.params.disturbance.pulses
        assert len(pulses) == 2
        others = {k: v for k, v in s.drawn.items() if not k.startswith("pulse")}
        assert others == plain.drawn and list(others) == list(plain.drawn)  # the other groups' draws, same order
        assert s.params == dataclasses.replace(plain.params, disturbance=dataclasses.replace(
            plain.params.disturbance, pulses=pulses))
        for k, p in enumerate(pulses):
            assert 2.0 <= np.linalg.norm(p.torque_B) <= 8.0 and 0.1 <= p.duration <= 0.4
            assert T <= p.start and p.end <= t_final
            assert s.drawn[f"pulse{k}_start_s"] == p.start and s.drawn[f"pulse{k}_duration_s"] == p.duration
            assert [s.drawn[f"pulse{k}_torque_{a}_Nm"] for a in "xyz"] == list(p.torque_B)
    # pulse k draws from its own stream: one pulse more leaves the first two alone
    three = draw_sample(tiny(extra=[*DISPERSED, *on, "dispersion.pulses.count=3"]), 5)
    assert three.params.disturbance.pulses[:2] == draw_sample(c, 5).params.disturbance.pulses
    # ± a body axis, a fixed size and duration, anywhere in the run; a pulse of the spacecraft file is kept
    kept = 'scenario.spacecraft.overrides=["disturbance.pulses = [{torque_B = [0.0, 1.0, 0.0], start = 3.0, ' \
           'duration = 0.25}]"]'
    axis = tiny(extra=[kept, "dispersion.pulses.count=1", 'dispersion.pulses.direction="axis"',
                       "dispersion.pulses.torque=[3.0, 3.0]", 'dispersion.pulses.window="whole_run"'])
    starts, torques = [], []
    for i in range(60):
        first, drawn = draw_sample(axis, i).params.disturbance.pulses
        assert first.torque_B == (0.0, 1.0, 0.0) and (first.start, first.duration) == (3.0, 0.25)
        assert sorted(np.abs(drawn.torque_B)) == [0.0, 0.0, 3.0] and drawn.duration == 0.5
        starts.append(drawn.start)
        torques.append(drawn.torque_B)
    assert min(starts) < 5.0 and max(starts) > 25.0 and max(starts) <= 30.5
    assert len(set(torques)) == 6  # all six signed axes


@pytest.mark.parametrize("override, words", [
    ("dispersion.pulses.count=-1", ["dispersion.pulses", "count = -1"]),
    ("dispersion.pulses.torque=[3.0, 1.0]", ["dispersion.pulses", "torque = [3.0, 1.0]", "min"]),
    ("dispersion.pulses.duration=[0.0, 1.0]", ["dispersion.pulses", "duration = [0.0, 1.0]"]),
    ('dispersion.pulses.window="before_T"', ["dispersion.pulses.window", "'before_T'", "after_T"]),
    ('dispersion.pulses.direction="x"', ["dispersion.pulses.direction", "'x'", "sphere"]),
    ("dispersion.pulses.count=1\ndispersion.pulses.duration=[0.5, 2.0]",
     ["dispersion.pulses.duration = [0.5, 2.0]", "after_T", "30 s", "scenario.t_final − dispersion.pulses.settle = "
      "31 − 0 s"]),
    ("dispersion.pulses.count=1\ndispersion.pulses.settle=0.6",
     ["dispersion.pulses.duration = [0.5, 0.5]", "scenario.t_final − dispersion.pulses.settle = 31 − 0.6 s"]),
    ("dispersion.pulses.settle=-1.0", ["dispersion.pulses", "settle = -1.0 must be a finite time >= 0 s"]),
])
def test_bad_pulse_specs_name_the_key_and_the_value(override, words):
    with pytest.raises(ConfigError) as exc:
        tiny(extra=override.split("\n"))
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_a_campaign_with_pulses_after_T_runs_and_reports_them():
    """The stress family's smoke test: a 20 N m pulse of 0.3 s after T on each of two samples. The run completes
    (the funnel may or may not hold: that is what the family measures), the rows hold the pulses, and the error
    after T is larger than without them."""
    on = ["dispersion.pulses.count=1", "dispersion.pulses.torque=[20.0, 20.0]", "dispersion.pulses.duration=[0.3, 0.3]"]
    rows = run_sample_batch(tiny(2, on), [0, 1])
    plain = run_sample_batch(tiny(2), [0, 1])
    for r, p in zip(rows, plain, strict=True):
        assert r["status"] in ("completed", "funnel_breached", "target_missed"), r["message"]
        assert 30.0 <= r["params"]["pulse0_start_s"] <= 30.7 and r["params"]["pulse0_torque_Nm"] == 20.0
        assert r["metrics"]["max_pointing_error_after_T_deg"] > p["metrics"]["max_pointing_error_after_T_deg"]


def test_sensor_noise_is_pinned_to_the_sample_and_batches(tmp_path):
    c = tiny(samples=2)  # the default spacecraft's flight-grade sensors
    run_campaign("slew", c, tmp_path, batch=50)  # Sensors.stream pins each sample's noise to itself: one batch
    rows, _ = read_rows(tmp_path)
    assert rows[0]["params"]["sensor_noise_seed"] != rows[1]["params"]["sensor_noise_seed"]
    assert rerun_sample(c, 1)[0]["metrics"] == rows[1]["metrics"]
    ideal = tiny(samples=2, extra=['scenario.navigation.kind="ideal"'])
    assert rows[0]["metrics"] != run_sample_batch(ideal, [0])[0]["metrics"]  # the noise acts
    assert rows[0]["metrics"]["max_knowledge_error_after_T_deg"] > 0.0


def test_help_names_every_option():
    p = subprocess.run([PPTC, "montecarlo", "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "usage: pptc montecarlo" in p.stdout
    for option in ("--samples", "--seed", "--workers", "--executor", "--batch", "--out", "--set", "--record-worst",
                   "--only"):
        assert option in p.stdout


def test_initial_attitude_and_rate_errors_are_drawn_and_reproducible():
    c = tiny(samples=2, extra=['dispersion.initial.distribution="uniform"', "dispersion.initial.attitude_deg=0.3",
                               "dispersion.initial.rate_deg_s=0.01"])
    s0, s1 = draw_sample(c, 0), draw_sample(c, 1)
    assert s0.initial_sigma_BN != s1.initial_sigma_BN and any(s0.initial_omega_BN_B)
    assert max(abs(4 * x) for x in s0.initial_sigma_BN) <= np.radians(0.3) * (1 + 1e-9)
    rows = run_sample_batch(c, [0, 1])
    assert all(r["status"] == "completed" for r in rows)
    assert rows[1]["metrics"] == rerun_sample(c, 1)[0]["metrics"]
    assert rows[0]["params"]["initial_attitude_x_rad"] != 0.0


@pytest.mark.slow
def test_a_flight_grade_campaign_passes_every_sample(tmp_path):
    """The default campaign (flight-grade sensors, a noise seed and an initial bias per sample, the default
    dispersions) on 24 samples: every sample keeps the funnel and 0.01° after T (3000 in the issue's note)."""
    c = resolve_campaign("slew", None, [], 24, None)
    s = run_campaign("slew", c, tmp_path / "flight", batch=24)
    assert s["pass_rate"]["count"] == 24, s["failures"][:3]
    assert s["metrics"]["max_knowledge_error_after_T_deg"]["min"] > 0.0


# ----------------------------------------------------------------------------------------- the requirement
def zero_failure_oracle(required: float, confidence: float = 0.95) -> int:
    """The smallest n with (1 − confidence)^(1/n) >= required, counted up one n at a time (the Clopper–Pearson lower
    bound of n passes out of n: the Beta(n, 1) quantile, whose CDF is p^n)."""
    n = 1
    while (1.0 - confidence) ** (1.0 / n) < required:
        n += 1
    return n


def test_twenty_of_twenty_do_not_show_99_9_percent():
    from scipy.stats import beta

    from scenarios.campaign.statistics import lower_bound, requirement, samples_needed

    assert lower_bound(20, 20) == pytest.approx(0.05 ** (1 / 20), rel=1e-12) == pytest.approx(0.8609, abs=1e-4)
    verdict = requirement({"count": 20, "of": 20, "required": 0.999}, done=20, samples=20)
    assert not verdict["met"]  # the point rate is 100 %; 20 samples show only 86.09 %
    assert verdict["samples_needed"] == verdict["samples_needed_without_failure"] == 2995 == zero_failure_oracle(0.999)
    assert beta.ppf(0.05, 2995, 1) >= 0.999 > beta.ppf(0.05, 2994, 1)  # scipy's Clopper–Pearson as the oracle
    assert requirement({"count": 2995, "of": 2995, "required": 0.999}, done=2995, samples=2995)["met"]
    assert not requirement({"count": 2994, "of": 2994, "required": 0.999}, done=2994, samples=2994)["met"]
    assert lower_bound(1000, 1000) == pytest.approx(0.9970, abs=1e-4)  # docs/montecarlo.md
    assert requirement({"count": 3000, "of": 3000, "required": 0.999}, done=3000, samples=3000)["met"]  # README
    # interrupted: not judged, whatever the counts
    assert not requirement({"count": 2995, "of": 2995, "required": 0.999}, done=2995, samples=3000)["met"]
    # 2 failures: every further sample passing, it takes this many in all (scipy's bound as the oracle)
    n = samples_needed(0.999, failures=2)
    assert beta.ppf(0.05, n - 2, 3) >= 0.999 > beta.ppf(0.05, n - 3, 3)


@settings(max_examples=60, deadline=None)
@given(required=st.floats(0.0, 0.9999), failures=st.integers(0, 30))
def test_samples_needed_is_the_least_count_that_shows_the_requirement(required, failures):
    from scenarios.campaign.statistics import lower_bound, samples_needed

    n = samples_needed(required, failures)
    assert lower_bound(n - failures, n) >= required
    assert n == max(failures, 1) or lower_bound(n - 1 - failures, n - 1) < required
    if failures == 0 and required > 0.0:
        assert n == zero_failure_oracle(required)


def test_no_finite_campaign_shows_a_required_rate_of_one():
    from scenarios.campaign.statistics import samples_needed

    assert samples_needed(1.0) is None
    with pytest.raises(ConfigError) as exc:
        tiny(extra=["required_pass_rate=1.0"])
    assert "required_pass_rate = 1.0 must be in [0, 1)" in str(exc.value)


def test_a_campaign_too_small_to_show_its_requirement_exits_1(tmp_path, capsys):
    out = tmp_path / "small"
    args = [a for a in cli_args(out, samples=2) if a != "--quiet"]
    args[args.index("required_pass_rate=0.2")] = "required_pass_rate=0.999"  # the built-in requirement
    assert main(args) == 1
    text = " ".join(capsys.readouterr().out.split())  # the words, however the lines are wrapped
    s = json.loads((out / "summary.json").read_text())
    assert s["pass_rate"]["count"] == 2 and not s["pass_rate"]["met"]  # every sample passed, and still not shown
    assert s["pass_rate"]["samples_needed"] == 2995
    assert "note: 2 samples cannot show required_pass_rate = 99.90 %" in text  # said before it ran
    assert "requirement: NOT MET (2/2 passed; 95 % lower bound 22.36 % < required 99.90 %)" in text
    assert "2995 samples without a failure would show it (--samples 2995 extends this campaign" in text


def test_the_campaign_tables_have_units_and_aligned_columns(reference, capsys):
    from tests.aligned import assert_aligned, table_block, units_of

    out, summary, rows = reference
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    rates = table_block(text, "criterion", 6)
    assert units_of(rates) == {"criterion": "", "passed": "[samples]", "missed": "[samples]", "of": "[samples]",
                               "rate": "[%]", "lower 95 %": "[%]"}
    cells = assert_aligned(rates)
    assert cells[0] == ["pass", "4", "0", "4", "100.00", "47.29"]
    metrics = assert_aligned(table_block(text, "metric", 9))
    margins = [r["metrics"]["funnel_margin_min"] for r in rows.values()]
    assert metrics[0][:2] == ["funnel margin", "[-]"] and float(metrics[0][-1]) == pytest.approx(min(margins), 1e-3)
    assert "requirement: MET (4/4 passed; 95 % lower bound 47.29 % >= required 20.00 %)" in text
    assert "legend: " in text and "None" not in text and '{"' not in text
    worst = summary["worst_recording"]["index"]
    assert main(["show", str(out / "worst")]) == 0  # the worst sample, rerun alone
    text = capsys.readouterr().out
    assert f"sample {worst}: PASS" in text and "stored row matches" in text
    row = assert_aligned(table_block(text, "sample", 1))[0]
    assert row[0] == f"sample {worst}" and float(row[1]) == pytest.approx(
        rows[worst]["metrics"]["pointing_error_at_T_deg"], rel=1e-3)
    assert_aligned(table_block(text, "drawn parameter", len(rows[worst]["params"])))


HOSTILE = st.one_of(st.none(), st.sampled_from([0.0, -0.0, 1e12, -1e12, 1e-300, 1e300, float("nan"), float("inf")]),
                    st.floats(allow_nan=True, allow_infinity=True))


@settings(max_examples=40, deadline=None)
@given(values=st.lists(st.tuples(HOSTILE, HOSTILE, st.booleans()), min_size=1, max_size=5))
def test_hostile_metrics_keep_the_campaign_tables_aligned(values):
    from scenarios.campaign import PASS_CRITERIA, summarize, summary_table
    from tests.aligned import assert_aligned, table_block

    campaign = tiny(samples=len(values))
    rows = {i: {"index": i, "pass": ok, "status": "completed" if ok else "target_missed", "message": "m",
                "criteria": {c: ok for c in PASS_CRITERIA},
                "params": {"hub_Jxx_kgm2": 900.0}, "metrics": {"funnel_margin_min": a, "torque_total_variation": b,
                                                               "sim_time_s": 31.0},
                "timing": {"batch_size": 1, "batch_wall_s": 0.1}} for i, (a, b, ok) in enumerate(values)}
    text = summary_table(summarize(campaign, rows, {"samples": len(values)}))
    assert_aligned(table_block(text, "criterion", len(PASS_CRITERIA)))
    shown = sum(1 for k in ("funnel_margin_min", "torque_total_variation")
                if any(isinstance(v[0 if k == "funnel_margin_min" else 1], float) for v in values))
    if shown:
        assert_aligned(table_block(text, "metric", shown))
