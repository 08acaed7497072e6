"""Recordings of runs with faults, read back: every fault and the detector in the events, the failed wheel marked in
the wheel tab; a run without faults records none of it."""

import json

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from scenarios.attitude.scenarios import SlewRWConfig, run_attitude, spacecraft_params
from scenarios.config import apply_overrides
from scenarios.recording import Recording
from scenarios.recording.attitude import _detector_events, attitude_blueprint, record_attitude, spacecraft_extent
from scenarios.registry import RunContext
from tests.rrd import blueprint_views, entity_paths, matches, series, text_logs

# a short slew (4° in 8 s, T = 10 s) on the four wheels: fast, and feasible on any three of them
SHORT = ["t_final=12.0", "control.period=0.02", "controller.T=10.0", "reference.duration=8.0",
         "reference.angle_deg=4.0"]
# every kind: wheel2 off during the slew (isolated), wheel0 seized too late to be found (missed), a torque drop that
# ends, one that starts after the run, a star-tracker outage of each key, a gyro bias step
FAULTS = ('faults = [{kind = "wheel_off", wheel = 2, start = 3.0}, '
          '{kind = "wheel_stuck", wheel = 0, start = 11.9, time_constant = 2.0}, '
          '{kind = "torque_drop", factor = 0.8, start = 5.0, end = 6.0}, '
          '{kind = "torque_drop", factor = 0.5, start = 50.0}, '
          '{kind = "star_tracker_outage", start = 1.0, end = 2.0}, '
          '{kind = "gyro_bias_step", bias_B = [2e-5, 0.0, 0.0], start = 4.0}]')
OUTAGE = "sensors.star_tracker.outages = [[2.5, 3.0]]"


def _record(tmp_path_factory, overrides, name):
    out = run_attitude(apply_overrides(SlewRWConfig(), [*SHORT, *overrides]), RunContext(quiet=True))
    out.extra["scenario"] = "slew-rw"
    path = tmp_path_factory.mktemp(name) / "recording.rrd"
    record_attitude(out, path, name, spawn=False)
    return out, path


@pytest.fixture(scope="module")
def faulted(tmp_path_factory):
    return _record(tmp_path_factory, ["spacecraft.overrides=" + json.dumps([FAULTS, OUTAGE])], "faults")


@pytest.fixture(scope="module")
def healthy(tmp_path_factory):
    return _record(tmp_path_factory, [], "healthy")


def _event_at(events, t, *parts):
    """The one event at t holding every part."""
    hits = [e for te, e in events if abs(te - t) < 1e-9 and all(p in e for p in parts)]
    assert len(hits) == 1, (t, parts, [e for te, e in events if abs(te - t) < 0.5])
    return hits[0]


def test_every_fault_is_an_event_at_its_start_and_at_its_end(faulted):
    out, path = faulted
    ev = text_logs(path)
    t_end = out.timeseries["t"][-1]
    _event_at(ev, 1.0, "fault: star-tracker outage (no samples) from 1 s, for 1 s (until 2 s)")
    _event_at(ev, 2.0, "fault: star-tracker outage (no samples): over after 1 s")
    _event_at(ev, 2.5, "star-tracker outage", "sensors.star_tracker.outages", "for 0.5 s")
    _event_at(ev, 3.0, "sensors.star_tracker.outages", "over after 0.5 s")
    _event_at(ev, 3.0, "fault: wheel wheel2 off", "from 3 s, to the end of the run")
    _event_at(ev, 4.0, "fault: gyro bias step of [4.13, 0, 0] deg/h", "to the end of the run")
    _event_at(ev, 5.0, "fault: torque drop", "0.8", "for 1 s (until 6 s)")
    _event_at(ev, 6.0, "fault: torque drop", "0.8", "over after 1 s")
    _event_at(ev, 11.9, "fault: wheel wheel0 stuck", "time constant 2 s", "to the end of the run")
    _event_at(ev, t_end, "fault: torque drop", "0.5", "scheduled from 50 s: after the run's end")
    assert sum("fault:" in e for _, e in ev) == 6 + 3 + 1  # each fault started, the three that end, the late one


def test_the_detection_the_reallocation_and_the_miss_are_events(faulted):
    out, path = faulted
    fdir = out.metrics["fdir"]
    ev = text_logs(path)
    (d,) = fdir["detections"]
    assert d["name"] == "wheel2" and not d["false_alarm"] and 3.0 < d["at_s"] <= 3.0 + fdir["delay_bound_s"] + 0.05
    at = d["at_s"]
    _event_at(ev, at, f"detector: wheel wheel2 isolated at {at:g} s, {d['delay_s']:.3g} s after its fault (wheel_off)")
    _event_at(ev, at, "reallocation: allocation over wheels wheel0, wheel1, wheel3 (wheel2 isolated)")
    assert fdir["feasible_after"]
    _event_at(ev, at, "feasibility with the wheels left: feasible", fdir["feasibility_after"])
    assert [m["name"] for m in fdir["missed"]] == ["wheel0"]
    _event_at(ev, out.timeseries["t"][-1], "detector: missed the fault of wheel wheel0 (wheel_stuck from 11.9 s)")
    assert not any("false alarm" in e for _, e in ev)


def test_the_wheel_tab_has_the_residual_its_threshold_and_the_failed_wheel(faulted):
    out, path = faulted
    s, params = out.timeseries, out.extra["params"]
    at = out.metrics["fdir"]["detections"][0]["at_s"]
    t, r = series(path, "/act/fdir/residual")
    assert np.allclose(t, s["t"], atol=1e-9) and np.array_equal(r, s["fdir_residual"])
    _, thr = series(path, "/act/fdir/threshold")
    limit = 0.02 * params.wheels[0].torque_limit
    assert np.all(thr == [limit, -limit]) and np.max(np.abs(r[s["t"] < 3.0])) < limit
    k = int(np.argmin(np.abs(s["t"] - at)))
    for root, y in (("/act/wheels", s["wheel_speed"][:, 2]), ("/act/fdir", s["fdir_residual"][:, 2])):
        t_f, v = series(path, f"{root}/isolated/wheel2")  # the failed wheel's own line from its isolation on
        assert t_f[0] == pytest.approx(at) and t_f[-1] == pytest.approx(s["t"][-1]) and np.array_equal(v[:, 0], y[k:])
        t_x, v = series(path, f"{root}/isolation/wheel2")
        assert t_x == pytest.approx([at]) and v[0, 0] == y[k]
        for i, wheel, start in ((0, "wheel2", 3.0), (1, "wheel0", 11.9)):
            t_d, _ = series(path, f"{root}/fault/{i}_{wheel}")
            assert t_d == pytest.approx([start])
    assert abs(r[k, 2]) > limit  # it was isolated beyond its threshold
    paths = set(entity_paths(path))
    assert not any("/isolated/wheel0" in p or "/isolated/wheel1" in p for p in paths)  # only the failed wheel
    views = blueprint_views(attitude_blueprint(spacecraft_extent(params), wheels=True, chain=True))
    assert {"/act/wheels", "/act/fdir"} <= {origin for _, origin, _ in views}
    for name, _, contents in views:
        assert any(matches(q, p) for q in contents for p in paths), (name, contents)


def test_the_failed_wheel_turns_red_in_the_3d_view_at_its_isolation(faulted):
    out, path = faulted
    at = out.metrics["fdir"]["detections"][0]["at_s"]
    rows = []
    for ch in RrdReader(str(path)).stream().filter(content="/world/sc/wheels/wheel2").to_chunks():
        assert not ch.is_static
        rb = ch.to_record_batch()
        rows += zip(rb.column("sim_time").cast(pa.int64()).to_numpy() / 1e9,
                    rb.column("Arrows3D:colors").flatten().to_pylist(), strict=True)
    (t0, blue), (t1, red) = sorted(rows)
    assert t0 == 0.0 and t1 == pytest.approx(at) and red == 0xFF0000FF and blue != red
    healthy = list(RrdReader(str(path)).stream().filter(content="/world/sc/wheels/wheel1").to_chunks())
    assert healthy and all(ch.is_static for ch in healthy)


def test_a_run_without_faults_records_as_before(healthy):
    out, path = healthy
    assert out.metrics["fdir"]["detections"] == [] and out.extra["params"].faults == ()
    paths = set(entity_paths(path))
    assert not any(part in p for p in paths for part in ("/isolated/", "/isolation/", "/fault/"))
    assert {"/act/wheels/speed", "/act/fdir/residual", "/act/fdir/threshold"} <= paths
    _, r = series(path, "/act/fdir/residual")
    assert r.shape == out.timeseries["fdir_residual"].shape  # the detector's residual, not empty
    ev = [e for _, e in text_logs(path)]
    assert not any(e.startswith(("fault", "detector", "reallocation", "feasibility with")) for e in ev)
    assert any(e.startswith("run finished") for e in ev)


def test_a_false_alarm_and_a_second_isolation_read_as_such(tmp_path):
    """The detector's events from its report alone: a false alarm says so, each reallocation drops one more wheel, an
    infeasible envelope after them is a warning."""
    params = spacecraft_params(SlewRWConfig(), 0)
    fdir = {"detections": [{"wheel": 3, "name": "wheel3", "at_s": 7.5, "fault": None, "delay_s": None,
                            "false_alarm": True},
                           {"wheel": 1, "name": "wheel1", "at_s": 2.0, "fault": "wheel_stuck", "delay_s": 0.75,
                            "false_alarm": False}],
            "missed": [], "feasible_after": False, "feasibility_after": "infeasible: wheel0 needs 31 of 20 N m"}
    path = tmp_path / "r.rrd"
    with Recording(path, "pptc-test", "fdir") as rec:
        _detector_events(rec, fdir, params, 10.0)
    ev = text_logs(path)
    _event_at(ev, 2.0, "detector: wheel wheel1 isolated at 2 s, 0.75 s after its fault (wheel_stuck) began")
    _event_at(ev, 2.0, "allocation over wheels wheel0, wheel2, wheel3 (wheel1 isolated)")
    _event_at(ev, 7.5, "detector: wheel wheel3 isolated at 7.5 s: a false alarm")
    _event_at(ev, 7.5, "allocation over wheels wheel0, wheel2 (wheel1, wheel3 isolated)")
    _event_at(ev, 7.5, "feasibility with the wheels left: infeasible: wheel0 needs 31 of 20 N m")
    assert len(ev) == 5
