"""Rerun recordings of attitude runs, read back: entities, values, the rotation convention, failures."""

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from sat_model.attitude import mrp_to_dcm
from scenarios.attitude.scenarios import SlewConfig, run_attitude
from scenarios.config import apply_overrides
from scenarios.recording.attitude import record_attitude
from scenarios.registry import RunContext
from tests.rrd import blueprint_views, entity_paths, matches, series, text_logs

DEG = 180.0 / np.pi


def quaternions(path, entity):
    ts, qs = [], []
    for ch in RrdReader(str(path)).stream().filter(content=entity, components="Transform3D:quaternion").to_chunks():
        if ch.is_static:
            continue
        rb = ch.to_record_batch()
        c = rb.column("Transform3D:quaternion")
        ok = c.is_valid()
        ts.append(rb.column("sim_time").filter(ok).cast(pa.int64()).to_numpy())
        qs.append(np.asarray(c.filter(ok).flatten().flatten().to_numpy()).reshape(-1, 4))
    t, q = np.concatenate(ts) / 1e9, np.concatenate(qs)
    o = np.argsort(t, kind="stable")
    return t[o], q[o]


def rot_xyzw(q):
    """Rotation matrix of an xyzw quaternion (the Rerun convention, child → parent)."""
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    cfg = apply_overrides(SlewConfig(), ["t_final=32.0", "control.period=0.02"])
    out = run_attitude(cfg, RunContext(quiet=True))
    out.extra["scenario"] = "slew"
    path = tmp_path_factory.mktemp("rec") / "recording.rrd"
    record_attitude(out, path, "test-run", spawn=False)
    return out, path


def test_every_expected_entity_is_present(recorded):
    _, path = recorded
    paths = set(entity_paths(path))
    expected = {"/world", "/world/sc", "/world/sc/hub", "/world/sc/boresight", "/world/ref",
                "/world/sc/panel_pos_y/flex/plate", "/world/sc/panel_neg_y/flex", "/att/err/x/e", "/att/err/z/funnel",
                "/act/torque/applied", "/act/torque/limits", "/att/omega/body", "/att/omega/reference",
                "/att/pointing/log10_error", "/att/pointing_deg", "/flex/panel_angle", "/ctrl/z/z1", "/ctrl/z/z2",
                "/ctrl/omega/w1",
                "/ctrl/estimates/theta_hat1", "/ctrl/estimates/theta_hat2", "/ctrl/estimates/gamma_hat1",
                "/ctrl/estimates/r", "/ctrl/gains/sigma", "/ctrl/u/u", "/events"}
    assert expected <= paths, expected - paths
    assert not any(p.startswith(("/act/wheels", "/act/fdir", "/world/sc/wheels")) for p in paths)  # no wheels
    assert not path.with_name(".recording.rrd.tmp").exists()


def test_logged_funnel_error_and_torque_equal_the_run(recorded):
    out, path = recorded
    s = out.timeseries
    for i, a in enumerate("xyz"):
        t, e = series(path, f"/att/err/{a}/e")
        _, f = series(path, f"/att/err/{a}/funnel")
        assert np.allclose(t, s["t"], atol=1e-9)
        assert np.array_equal(e[:, 0], s["e"][:, i] * DEG)
        assert np.array_equal(f[:, 0], s["rho"][:, i] * DEG) and np.array_equal(f[:, 1], -s["rho"][:, i] * DEG)
    _, tau = series(path, "/act/torque/applied")
    assert np.array_equal(tau, s["torque_B"])


def test_the_funnel_views_are_e_over_rho_and_log10_of_e_and_rho(recorded):
    out, path = recorded
    s = out.timeseries
    floor = 0.01 * np.min(s["rho"]) * DEG
    for i, a in enumerate("xyz"):
        _, n = series(path, f"/att/norm/{a}/e")
        _, n_nav = series(path, f"/att/norm/{a}/e_nav")
        _, b = series(path, f"/att/norm/{a}/bounds")
        assert np.allclose(n[:, 0], s["e"][:, i] / s["rho"][:, i], rtol=1e-12, atol=0)
        assert np.allclose(n_nav[:, 0], s["e_nav"][:, i] / s["rho"][:, i], rtol=1e-12, atol=0)
        assert np.all(b == [1.0, -1.0])
    _, log_e = series(path, "/att/log/e")
    _, log_rho = series(path, "/att/log/rho")
    assert np.allclose(10 ** log_e, np.maximum(np.abs(s["e"]) * DEG, floor), rtol=1e-12)
    assert np.allclose(10 ** log_rho[:, 0], s["rho"][:, 0] * DEG, rtol=1e-12)
    after = s["t"] > 30.0
    assert np.all(np.abs(n[after, 0]) < 1.0)  # the run held its funnel: e/rho inside ±1 where e itself is tiny


def test_every_view_of_the_layouts_shows_logged_data(recorded, tmp_path):
    from scenarios.recording.attitude import TABS, attitude_blueprint, spacecraft_extent

    out, path = recorded
    paths = entity_paths(path)
    bp = attitude_blueprint(spacecraft_extent(out.extra["params"]), wheels=False, chain=True)
    views = blueprint_views(bp)
    assert len(views) == 2 + 4 + 2 * 3 + len(TABS) - 3  # 3D, events; the funnels; the per-axis tabs; no wheels
    for name, _, contents in views:
        assert any(matches(q, p) for q in contents for p in paths), (name, contents)
    with pytest.raises(ValueError, match="active_tab must be one of"):
        attitude_blueprint(active_tab="wheels [rad/s], detector [N m]")  # no wheel tab without wheels


def test_example2_layout_shows_the_papers_figures_and_ranges_after_the_transient(tmp_path):
    from scenarios.config import apply_overrides
    from scenarios.paper.ex2 import Example2Config, run_example2
    from scenarios.recording.paper import EX2_TABS, _y_range, example2_blueprint, example2_series, record_example2

    cfg = apply_overrides(Example2Config(), ["t_final=1.0",
                                             'controllers=["proposed", "dsc", "ablation-constant-rate"]'])
    out = run_example2(cfg, RunContext(quiet=True))
    path = tmp_path / "ex2.rrd"
    record_example2(out, path, "ex2", spawn=False)
    paths = entity_paths(path)
    ts = example2_series(out.timeseries)
    for tab in EX2_TABS:
        for name, _, contents in blueprint_views(example2_blueprint(ts, cfg.T, cfg.rho_T, active_tab=tab)):
            assert any(matches(q, p) for q in contents for p in paths), (tab, name, contents)
    # the constant-rate ablation starts with |u| ~ 1e4; the y range after T holds the rest of the run only
    u = ts["ablation-constant-rate"]["u"]
    late = ts["ablation-constant-rate"]["t"] >= cfg.T
    lo, hi = _y_range(ts, ["ablation-constant-rate"], "u", cfg.T)
    assert np.max(np.abs(u)) > 10 * max(abs(lo), abs(hi))
    span = u[late].max() - u[late].min()
    assert lo == pytest.approx(u[late].min() - 0.1 * span) and hi == pytest.approx(u[late].max() + 0.1 * span)
    _, n = series(path, "/norm/proposed")
    assert np.allclose(n[:, 0], ts["proposed"]["e"] / ts["proposed"]["rho"], rtol=1e-12)


def test_logged_quaternion_turns_the_body_x_axis_where_the_simulation_says(recorded):
    out, path = recorded
    s = out.timeseries
    t, q = quaternions(path, "/world/sc")
    assert q.shape == (s["t"].size, 4)
    for k in (0, len(t) // 3, len(t) - 1):
        x_N = mrp_to_dcm(s["sigma_BN"][k]).T @ np.array([1.0, 0.0, 0.0])  # body x in N: [NB] e_x
        assert np.allclose(rot_xyzw(q[k]) @ [1.0, 0.0, 0.0], x_N, atol=1e-6)
    # after the 60° slew about z the body x axis points at (cos 60°, sin 60°, 0)
    assert np.allclose(rot_xyzw(q[-1]) @ [1.0, 0.0, 0.0], [0.5, np.sqrt(3) / 2, 0.0], atol=1e-5)


def test_panel_transform_follows_the_hinge_angle(recorded):
    out, path = recorded
    _, q = quaternions(path, "/world/sc/panel_pos_y/flex")
    angle = 2 * np.arctan2(q[:, 1], q[:, 3])  # rotation about the hinge frame's y axis (s2)
    assert np.allclose(angle, out.timeseries["panel_angle"][:, 0], atol=1e-6)


def test_events_mark_T_and_the_end(recorded):
    _, path = recorded
    ev = text_logs(path)
    assert any(abs(t - 30.0) < 1e-9 and "prescribed time T = 30 s reached" in e for t, e in ev)
    assert any("run finished: status completed" in e for _, e in ev)


def test_recording_of_a_failing_run_holds_the_failure(tmp_path):
    cfg = apply_overrides(SlewConfig(), ["t_final=34.0", "control.period=0.02", 'controller.recovery="off"',
                                         'spacecraft.overrides=["actuator.torque_limit = [5.0, 5.0, 5.0]"]'])
    out = run_attitude(cfg, RunContext(quiet=True))
    out.extra["scenario"] = "slew"
    assert out.status == "funnel_breached"  # the paper's law
    path = tmp_path / "recording.rrd"
    record_attitude(out, path, "fail", spawn=False)
    ev = text_logs(path)
    t_end = out.timeseries["t"][-1]
    assert any(abs(t - t_end) < 1e-9 and "funnel breached" in e for t, e in ev)
    assert any(e.startswith("actuator at its limit on z") for _, e in ev)
    t, e = series(path, "/att/err/z/e")
    assert t[-1] == pytest.approx(t_end) and e.shape[0] == out.timeseries["t"].size


def test_example2_recording_has_every_controller_beside_the_proposed_one(tmp_path):
    from scenarios.config import apply_overrides
    from scenarios.paper.ex2 import Example2Config, run_example2
    from scenarios.recording.paper import record_example2

    cfg = apply_overrides(Example2Config(), ["t_final=1.0", 'controllers=["proposed", "dsc"]'])
    out = run_example2(cfg, RunContext(quiet=True))
    path = tmp_path / "ex2.rrd"
    record_example2(out, path, "ex2", spawn=False)
    paths = set(entity_paths(path))
    for name in ("proposed", "dsc"):
        for e in ("/e/", "/x1/", "/x2/", "/u/", "/dyn/r/", "/dyn/xi/", "/w1/", "/estimates/"):
            assert any(p.startswith(e + name) for p in paths), (e, name)
    assert {"/e/funnel", "/x1/y_d", "/gains/proposed", "/events"} <= paths
    t, e = series(path, "/e/proposed")
    assert np.array_equal(e[:, 0], out.timeseries["proposed/e"])
    _, yd = series(path, "/x1/y_d")
    assert np.allclose(yd[:, 0], 0.5 * (np.sin(t) + np.sin(0.5 * t)))
