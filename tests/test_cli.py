"""The console script, driven as a user would: exit codes, files written, errors."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PPTC = [str(Path(sys.executable).with_name("pptc"))]


def run(*args, timeout=120):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run(PPTC + list(args), capture_output=True, text=True, timeout=timeout, env=env)


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["list", "--help"], ["compare", "--help"],
                                  ["paper", "--help"], ["show", "--help"], ["view", "--help"], ["config", "--help"],
                                  ["montecarlo", "--help"], ["check", "--help"]])
def test_help(args):
    p = run(*args)
    assert p.returncode == 0 and "usage: pptc" in p.stdout


def _help(command: str) -> str:
    from scenarios.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    # the words, whatever the terminal's width (argparse may wrap a line after a hyphen: "ablation- constant-rate")
    return re.sub(r"(\w)- (\w)", r"\1-\2", " ".join(sub.choices[command].format_help().split()))


def test_compare_help_names_what_it_runs_and_where_it_writes():
    from scenarios.cli import COMPARE_CONTROLLERS
    from scenarios.registry import get_scenario, scenario_names

    with_controllers = {n for n in scenario_names() if get_scenario(n).controllers}
    assert {n for names in COMPARE_CONTROLLERS for n in names} == with_controllers
    text = _help("compare")
    for names, controllers in COMPARE_CONTROLLERS.items():
        for name in names:
            assert get_scenario(name).controllers == controllers  # what compare runs (cmd_compare)
        assert f"{', '.join(names)}: {', '.join(controllers)}" in text
    for words in ("DIR/CONTROLLER/", "DIR/comparison.json", "runs/compare-NAME", "Exit code 0", "130"):
        assert words in text


def test_every_help_says_where_it_writes_and_its_defaults():
    from scenarios.campaign import MonteCarloConfig
    from scenarios.campaign.statistics import samples_needed
    from scenarios.cli import DEFAULT_REQUIRED, DEFAULT_SAMPLES, _zero_failure_samples

    assert (DEFAULT_SAMPLES, DEFAULT_REQUIRED) == (MonteCarloConfig().samples, MonteCarloConfig().required_pass_rate)
    assert _zero_failure_samples(DEFAULT_REQUIRED) == samples_needed(DEFAULT_REQUIRED) == 2995
    expected = {"run": ["runs/NAME", "DIR/summary.json", "(default 0)", "Exit code 0"],
                "paper": ["runs/paper", "DIR/paper-ex1", "seed 0", "Exit code"],
                "show": ["comparison.json", "samples.jsonl", "Writes nothing", "2 for a folder"],
                "montecarlo": ["runs/montecarlo-NAME", "95 % lower bound", "required_pass_rate (default 0.999: 2995 "
                               "samples without a failure)", f"{DEFAULT_SAMPLES} built in", "default 50"],
                "view": ["DIR/recording.rrd", "DIR/worst"], "config": ["Writes nothing"]}
    for command, words in expected.items():
        text = _help(command)
        for w in words:
            assert w in text, (command, w)


def test_python_dash_m_is_the_same_cli():
    p = subprocess.run([sys.executable, "-m", "scenarios", "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "usage: pptc" in p.stdout


def test_list_names_the_paper_example():
    p = run("list")
    assert p.returncode == 0 and "paper-ex1" in p.stdout


@pytest.fixture(scope="module")
def ex1_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("ex1")
    p = run("run", "paper-ex1", "--out", str(out), "--no-record", "--set", "sigma_bars=[20.0, 100.0]")
    return out, p


def test_run_writes_a_complete_folder(ex1_folder):
    out, p = ex1_folder
    assert p.returncode == 0, p.stderr
    assert "Example 1" in p.stdout and "status: completed" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "paper-ex1" and summary["status"] == "completed"
    assert summary["sim_time_s"] == 10.0  # the cases' time series are "20/t", "100/t"
    assert summary["parameters"]["sigma_bars"] == [20.0, 100.0]
    m = summary["metrics"]
    assert set(m["20"]) >= {"x_T", "max_ratio", "x_10", "u_0", "u_max", "energy", "theta_final"}
    assert set(m) == {"20", "100"}  # one entry per sigma_bar; the claims paragraph beside them
    assert "sigma_bar" in summary["claims"] and summary["claims"] in summary["table"]
    ts = np.load(out / "timeseries.npz")
    x = ts["20/x"]
    assert x[0] == 2.0 and ts["20/t"][-1] == 10.0
    assert x[-1] == pytest.approx(m["20"]["x_10"], rel=1e-12)
    assert ts["20/energy"][-1] == pytest.approx(m["20"]["energy"], rel=1e-12)
    assert "sigma_bars = [20.0, 100.0]" in (out / "config.toml").read_text()
    assert not list(out.glob(".*.tmp"))  # nothing half-written left behind


def test_show_of_a_paper_run_prints_its_table_and_no_empty_field(ex1_folder):
    out, _ = ex1_folder
    shown = run("show", str(out))
    assert shown.returncode == 0, shown.stderr
    assert "None" not in shown.stdout and "controller:" not in shown.stdout  # Example 1 has no controller choice
    s = json.loads((out / "summary.json").read_text())
    assert s["table"] in shown.stdout and "scenario: paper-ex1   seed: 0" in shown.stdout


def test_config_file_round_trip_repeats_the_run(ex1_folder, tmp_path):
    out, _ = ex1_folder
    again = tmp_path / "again"
    p = run("run", "paper-ex1", "--config", str(out / "config.toml"), "--out", str(again), "--quiet")
    assert p.returncode == 0 and p.stdout == ""
    a = json.loads((out / "summary.json").read_text())["metrics"]
    b = json.loads((again / "summary.json").read_text())["metrics"]
    assert a["100"]["x_T"] == b["100"]["x_T"] and a["20"]["energy"] == b["20"]["energy"]


def test_override_changes_the_result(tmp_path):
    p = run("run", "paper-ex1", "--out", str(tmp_path), "--quiet", "--set", "sigma_bars=[20.0]", "--set", "t_final=2.0")
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["parameters"]["t_final"] == 2.0 and list(s["metrics"]).count("20") == 1
    assert np.load(tmp_path / "timeseries.npz")["20/t"][-1] == 2.0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
        (["run", "paper-ex1", "--set", "nope=1"], "unknown key 'nope'"),
        (["run", "paper-ex1", "--set", "solver.nope=1"], "unknown key 'nope' in solver"),
        (["run", "paper-ex1", "--set", "solver=nan"], "solver is a table; set one of its keys"),
        (["run", "slew", "--set", "controller=1", "--set", "controller.kind=1"], "controller is a table"),
        (["run", "paper-ex1", "--set", "T=-1.0"], "T must be > 0, got -1.0"),
        (["run", "paper-ex1", "--set", "T=fast"], "T = 'fast' must be a number"),
        (["run", "paper-ex1", "--set", "solver.method=\"Euler\""], "allowed: one of 'RK45'"),
        (["run", "paper-ex1", "--set", "sigma_bars=[1.0]"], "sigma_bars[0] must be > 1, got 1.0"),
        (["run", "paper-ex1", "--set", "rho_0=1.5"], "initial tracking error outside the funnel"),
        (["run", "paper-ex1", "--set", "T"], "expected key.path=value"),
        (["run", "paper-ex1", "--config", "/no/such/file.toml"], "config file not found"),
    ],
)
def test_bad_input_exits_2_with_a_message(args, message, tmp_path):
    p = run(*args, "--out", str(tmp_path / "o"))
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert message in p.stderr


def test_funnel_breach_exits_1_and_keeps_the_folder(tmp_path):
    # g̲ far above the true gain's range is still a valid input; a wrong-sign-like failure is forced by
    # a funnel that shrinks faster than any bounded control can follow.
    p = run("run", "paper-ex1", "--out", str(tmp_path), "--quiet", "--set", "sigma_bars=[20.0]",
            "--set", "T=0.01", "--set", "rho_T=0.001", "--set", "t_final=1.0", "--set", "varsigma_z=0.6",
            "--set", "g_lower=50.0")
    s = json.loads((tmp_path / "summary.json").read_text())
    assert p.returncode == 1, (p.stdout, p.stderr, s["message"])
    assert s["status"] == "funnel_breached" and "funnel breached at t = " in s["message"]
    ts = np.load(tmp_path / "timeseries.npz")
    assert ts["20/t"].size > 1 and np.all(np.abs(ts["20/x"]) < ts["20/rho"])


def test_recording_of_example1_holds_the_run(tmp_path):
    from tests.rrd import entity_paths, series, text_logs

    p = run("run", "paper-ex1", "--out", str(tmp_path), "--quiet", "--set", "sigma_bars=[20.0, 50.0]")
    assert p.returncode == 0, p.stderr
    rrd = tmp_path / "recording.rrd"
    paths = entity_paths(rrd)
    for e in ("/x/sigma_bar_20", "/x/sigma_bar_50", "/x/funnel", "/u/sigma_bar_20", "/theta_hat/sigma_bar_50",
              "/gains/sigma_bar_20", "/events"):
        assert e in paths, paths
    ts = np.load(tmp_path / "timeseries.npz")
    t, x = series(rrd, "/x/sigma_bar_50")
    assert np.allclose(t, ts["50/t"], atol=1e-9) and np.array_equal(x[:, 0], ts["50/x"])
    _, funnel = series(rrd, "/x/funnel")
    assert np.array_equal(funnel[:, 0], ts["20/rho"]) and np.array_equal(funnel[:, 1], -ts["20/rho"])
    _, u = series(rrd, "/u/sigma_bar_20")
    assert np.array_equal(u[:, 0], ts["20/u"])
    events = text_logs(rrd)
    assert any("prescribed time T = 0.5 s reached" in e for _, e in events)
    assert any(t_ == 10.0 and "status completed" in e for t_, e in events)


@pytest.mark.parametrize("name", ["paper-ex1", "paper-ex2", "slew", "slew3d", "slew-rw", "track", "open-loop"])
def test_scenario_config_files_are_complete_and_current(name):
    """scenarios/configs/NAME.toml holds every parameter with a comment and equals the defaults."""
    from scenarios.cli import CONFIG_DIR, scenario_config_header
    from scenarios.config import load_toml, to_toml
    from scenarios.registry import get_scenario

    sc = get_scenario(name)
    path = CONFIG_DIR / f"{name}.toml"
    text = path.read_text()
    assert load_toml(sc.config_type, path) == sc.config_type()
    assert text == to_toml(sc.config_type(), header=scenario_config_header(sc), comments=True), (
        f"{path} is stale: regenerate it with `pptc config {name} > {path}`")
    for line in text.splitlines():
        if "=" in line and not line.startswith(("#", "[")):
            assert "#" in line, f"{path}: no comment on {line!r}"


def test_config_file_errors_name_the_key_and_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("t_final = 60.0\n[controller]\nkindd = \"pptc\"\n")
    p = run("run", "slew", "--config", str(bad), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and str(bad) in p.stderr and "unknown key controller.kindd" in p.stderr
    bad.write_text("[controller]\nT = \"thirty\"\n")
    p = run("run", "slew", "--config", str(bad), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "controller.T = 'thirty' must be a number" in p.stderr
    bad.write_text("[control]\nperiod = 0.5\n")
    p = run("run", "slew", "--config", str(bad), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "control.period must be in [0.001, 0.1] s, got 0.5" in p.stderr
    assert not (tmp_path / "o").exists()  # nothing run


def test_controller_option_and_show(tmp_path):
    p = run("run", "slew", "--controller", "mrp-feedback", "--out", str(tmp_path), "--no-record",
            "--set", "t_final=31.0", "--set", "control.period=0.05")
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["controller"] == "mrp-feedback" and s["parameters"]["controller"]["kind"] == "mrp-feedback"
    assert p.returncode == 0, p.stderr
    shown = run("show", str(tmp_path))
    assert shown.returncode == 0 and "mrp-feedback" in shown.stdout and "status: completed" in shown.stdout
    p = run("run", "slew", "--controller", "bang-bang", "--out", str(tmp_path / "x"))
    assert p.returncode == 2 and "allowed: pptc, mrp-feedback, dsc, ppc-exp" in p.stderr


def test_show_and_view_errors(tmp_path):
    assert run("show", str(tmp_path)).returncode == 2
    p = run("view", str(tmp_path))
    assert p.returncode == 2 and "no recording" in p.stderr


def test_view_without_display_says_how_to_serve(tmp_path):
    (tmp_path / "recording.rrd").write_bytes(b"")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([*PPTC, "view", str(tmp_path)], capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 1 and f"view {tmp_path} --serve" in " ".join(p.stderr.split())


def test_compare_writes_one_table(tmp_path):
    # ideal sensors: with the flight-grade ones the exponential-funnel PPC breaches (exit 1; docs/attitude.md)
    p = run("compare", "slew", "--out", str(tmp_path), "--no-record", "--set", "t_final=31.0",
            "--set", "control.period=0.05", "--set", 'navigation.kind="ideal"')
    assert p.returncode == 0, p.stderr
    c = json.loads((tmp_path / "comparison.json").read_text())
    assert set(c["metrics"]) == {"pptc", "mrp-feedback", "dsc", "ppc-exp"}
    from tests.aligned import assert_aligned, table_block

    block = table_block(p.stdout, "controller", 4)
    rows = {r[0]: r for r in assert_aligned(block)}
    assert list(rows) == ["pptc", "mrp-feedback", "dsc", "ppc-exp"]
    assert [r[1] for r in rows.values()] == [c["status"][k] for k in rows]  # the status column
    for name in ("pptc", "mrp-feedback", "dsc", "ppc-exp"):
        assert (tmp_path / name / "timeseries.npz").exists()
    shown = run("show", str(tmp_path))  # the same table, rebuilt from comparison.json
    assert shown.returncode == 0 and table_block(shown.stdout, "controller", 4) == block
    assert "None" not in shown.stdout and "run folders: " in shown.stdout


def test_make_run_job_writes_summary_trajectories_and_recording(tmp_path):
    p = run("run", "slew", "--out", str(tmp_path), "--set", "t_final=31.0", "--set", "control.period=0.02")
    assert p.returncode == 0, p.stderr
    assert "recording:" in p.stdout and "pptc view" in p.stdout
    s = json.loads((tmp_path / "summary.json").read_text())
    m = s["metrics"]
    for k in ("pointing_error_at_T_deg", "max_pointing_error_after_T_deg", "time_below_1deg_s", "time_below_0p1deg_s",
              "funnel_margin_min", "funnel_breached", "peak_torque_Nm", "torque_energy", "torque_total_variation",
              "peak_panel_deflection_rad", "residual_vibration_rad"):
        assert k in m
    ts = np.load(tmp_path / "timeseries.npz")
    for k in ("t", "sigma_BN", "sigma_RN", "omega_BN_B", "torque_B", "e", "rho", "panel_angle"):
        assert k in ts.files
    assert ts["e"].shape == ts["rho"].shape == (ts["t"].size, 3)
    assert np.max(np.abs(ts["torque_B"])) == pytest.approx(m["peak_torque_Nm"]) and m["peak_torque_Nm"] <= 40.0
    assert (tmp_path / "recording.rrd").stat().st_size > 10_000
    assert s["sim_time_s"] == 31.0 and s["wall_time_s"] > 0
    # the table printed: units under the names, columns aligned, the figures those of summary.json
    from tests.aligned import assert_aligned, table_block, units_of

    block = table_block(p.stdout, "controller", 1)
    units = units_of(block)
    assert units["err@T"] == units["max err>T"] == "[deg]" and units["t<0.01°"] == "[s]" and units["margin"] == "[-]"
    assert units["peak τ"] == units["TV(τ)"] == "[N m]" and units["∫τ²dt"] == "[N²m²s]" and units["resid"] == "[rad]"
    row = dict(zip(units, assert_aligned(block)[0], strict=True))
    assert row["controller"] == "pptc" and float(row["peak τ"]) == pytest.approx(m["peak_torque_Nm"], abs=0.005)
    assert float(row["err@T"]) == pytest.approx(m["pointing_error_at_T_deg"], rel=1e-3)
    assert "legend: err@T: true pointing error at the prescribed time T" in p.stdout and "TV(τ): total variation" in \
        p.stdout
    # the navigation: true and knowledge errors apart, the estimate, its 3σ, the bias, the star-tracker samples
    for k in ("rms_pointing_error_after_T_deg", "max_knowledge_error_after_T_deg", "rms_knowledge_error_after_T_deg",
              "true_funnel_margin_min"):
        assert m[k] is not None
    for k in ("sigma_hat_BN", "e_nav", "knowledge_error_B", "attitude_3sigma_B", "bias_hat_B", "star_tracker_sigma_BN",
              "star_tracker_time"):
        assert k in ts.files
    stamps = ts["star_tracker_time"][np.isfinite(ts["star_tracker_time"])]
    assert np.allclose(np.diff(stamps), 0.1)  # 10 Hz samples, each logged once
    from tests.rrd import entity_paths

    paths = entity_paths(tmp_path / "recording.rrd")
    assert {"/nav/knowledge/x/error", "/nav/knowledge/x/3sigma", "/nav/bias/estimate", "/nav/star_tracker/error",
            "/att/err/z/e_nav"} <= set(paths)


def _started(out: Path) -> bool:
    """A run into ``out`` has written its config into its staging sibling (it is past the set-up)."""
    return any(out.parent.glob(f".{out.name}.pptc-*/config.toml"))


def test_sigint_leaves_a_readable_folder(tmp_path):
    import signal
    import time

    out = tmp_path / "run"
    # long enough (about 15 s) that the interrupt lands in the loop, not after it
    args = ["run", "slew", "--out", str(out), "--set", "t_final=1500.0", "--set", "control.period=0.01"]
    # A shell that starts jobs in the background ignores SIGINT for them, and Python then never installs
    # its Ctrl-C handler: give the child the default disposition, as an interactive terminal would.
    proc = subprocess.Popen([*PPTC, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while time.time() < deadline and not _started(out):  # wait until the run has started
        time.sleep(0.05)
    assert not out.exists()  # the run is built beside its folder, not in it
    time.sleep(3.0)  # past the numba cache load (a cold compile takes longer, and the loop then runs 15 s)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and "interrupted by Ctrl-C" in s["message"]
    assert s["files"] == ["config.toml", "recording.rrd", "spacecraft.toml", "summary.json", "timeseries.npz"]
    assert sorted(p.name for p in out.iterdir()) == s["files"]
    ts = np.load(out / "timeseries.npz")
    assert 0 < ts["t"][-1] < 1500.0 and np.all(np.isfinite(ts["sigma_BN"]))
    from tests.rrd import entity_paths

    assert "/att/err/x/e" in entity_paths(out / "recording.rrd")
    assert not list(tmp_path.glob(".run.pptc-*"))  # no staging copy left


def test_ctrl_c_stops_a_campaign_with_workers_at_once(tmp_path):
    """Ctrl-C reaches the whole process group, as at a terminal: the parent stops the workers instead of waiting
    for their batches in flight (a worker that took the signal itself could also hang in the pool's queues)."""
    import signal
    import time

    out = tmp_path / "mc"
    args = ["montecarlo", "slew", "--samples", "400", "--workers", "2", "--batch", "10", "--out", str(out),
            "--set", "scenario.t_final=400.0", "--set", "scenario.control.period=0.01"]  # batches of seconds
    proc = subprocess.Popen([*PPTC, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    rows = out / "samples.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline and not (rows.exists() and rows.read_text().count("\n") >= 10):
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.time()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert time.time() - t0 < 3.0  # not the batches in flight
    assert "Traceback" not in err
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):  # nothing of the group is left
        os.killpg(proc.pid, 0)
    done = rows.read_text().count("\n")
    assert 10 <= done < 400 and json.loads((out / "summary.json").read_text())["status"] == "interrupted"


def test_sigint_before_the_first_sample_is_still_a_clean_interrupt(tmp_path, monkeypatch):
    """Ctrl-C before the loop has logged anything (e.g. while numba compiles): status interrupted, no crash."""
    from scenarios.attitude import loop
    from scenarios.registry import get_scenario
    from scenarios.runner import execute

    calls = [0]

    def interrupted(*args):
        calls[0] += 1
        raise KeyboardInterrupt

    scenario = get_scenario("slew")
    cfg = scenario.config_type()
    monkeypatch.setattr(loop._Buffers, "__init__", interrupted)  # before the first sample is logged
    summary = execute(scenario, cfg, tmp_path, label="t", seed=0, record=True, spawn=False, quiet=True)
    assert calls[0] == 1 and summary["status"] == "interrupted", summary["message"]
    assert summary["files"] == ["config.toml", "spacecraft.toml", "summary.json"]


def test_sigint_while_the_run_is_being_set_up_is_a_clean_interrupt(tmp_path, monkeypatch):
    """Ctrl-C before the scenario has built its loop (the spacecraft model, say): exit status interrupted,
    no timeseries and no recording, and the summary on disk says so (it used to crash the recorder)."""
    from scenarios.attitude import scenarios
    from scenarios.registry import get_scenario
    from scenarios.runner import execute

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    scenario = get_scenario("slew")
    monkeypatch.setattr(scenarios.SatelliteBatch, "__init__", interrupted)
    summary = execute(scenario, scenario.config_type(), tmp_path, label="t", seed=0, record=True, spawn=False,
                      quiet=True)
    assert summary["status"] == "interrupted" and "recording" not in summary
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "interrupted"
    assert not (tmp_path / "timeseries.npz").exists() and not (tmp_path / "recording.rrd").exists()


def test_the_engine_is_a_config_field_and_a_refusal_is_bad_input(tmp_path):
    p = run("run", "paper-ex2", "--controller", "proposed", "--set", "t_final=1.0", "--set",
            'solver.engine="python"', "--out", str(tmp_path / "py"), "--no-record", "--quiet")
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "py" / "summary.json").read_text())
    assert set(s["metrics"]) == {"proposed"} and "(1) Paper" in s["claims"]  # metrics keyed by controller only
    assert s["metrics"]["proposed"]["engine"] == "python"
    # Example 1's plant has no numba kernels: forcing the compiled engine is refused before anything runs
    p = run("run", "paper-ex1", "--set", 'solver.engine="compiled"', "--out", str(tmp_path / "ex1"), "--quiet")
    assert p.returncode == 2 and "the plant has no numba @njit derivative_kernel" in p.stderr
