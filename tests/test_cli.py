"""The console script, driven as a user would: exit codes, files written, errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PPTC = [str(Path(sys.executable).with_name("pptc"))]


def run(*args, timeout=120):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run(PPTC + list(args), capture_output=True, text=True, timeout=timeout, env=env)


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["list", "--help"]])
def test_help(args):
    p = run(*args)
    assert p.returncode == 0 and "usage: pptc" in p.stdout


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
    assert summary["parameters"]["sigma_bars"] == [20.0, 100.0]
    m = summary["metrics"]
    assert set(m["20"]) >= {"x_T", "max_ratio", "x_10", "u_0", "u_max", "energy", "theta_final"}
    assert set(m) >= {"20", "100"} and "30" not in m
    ts = np.load(out / "timeseries.npz")
    x = ts["20/x"]
    assert x[0] == 2.0 and ts["20/t"][-1] == 10.0
    assert x[-1] == pytest.approx(m["20"]["x_10"], rel=1e-12)
    assert ts["20/energy"][-1] == pytest.approx(m["20"]["energy"], rel=1e-12)
    assert "sigma_bars = [20.0, 100.0]" in (out / "config.toml").read_text()
    assert not list(out.glob(".*.tmp"))  # nothing half-written left behind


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
