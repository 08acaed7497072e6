"""The attitude controller and scenarios on the flexible satellite."""

import json

import numpy as np
import pytest

from sat_model.attitude import mrp_b_matrix, mrp_dot, mrp_to_dcm
from sat_model.params import SatelliteParams
from scenarios.attitude_control import (
    GroundScan,
    SmoothEigenaxisSlew,
    attitude_error,
    chain_states,
    locked_inertia_B,
    septic_profile,
    torque_from_acceleration,
)
from scenarios.config import apply_overrides
from scenarios.registry import RunContext
from scenarios.slew import CONFIGS, SlewConfig, TrackConfig, run_attitude

DEG = np.pi / 180


@pytest.mark.parametrize("ref", [SmoothEigenaxisSlew(axis=(0.0, 0.6, 0.8), angle=1.2, duration=20.0),
                                 GroundScan(amplitude=(0.05, 0.09), frequency=(0.15, 0.1))])
def test_references_are_consistent(ref):
    """σ̇_RN = ¼B(σ)ω_RN_R and ω̇ match finite differences."""
    h = 1e-5
    for t in (0.7, 5.0, 13.3):
        a, b, c = ref(t - h), ref(t), ref(t + h)
        dsig = (c.sigma_RN - a.sigma_RN) / (2 * h)
        assert np.allclose(dsig, mrp_dot(b.sigma_RN, b.omega_RN_R), atol=1e-8)
        assert np.allclose((c.omega_RN_R - a.omega_RN_R) / (2 * h), b.domega_RN_R, atol=1e-8)


def test_septic_profile_is_rest_to_rest():
    h, dh, ddh = septic_profile(np.array([0.0, 1.0]))
    assert np.allclose(h, [0, 1]) and np.allclose(dh, 0) and np.allclose(ddh, 0)
    s = np.linspace(0, 1, 1001)
    assert np.all(np.diff(septic_profile(s)[0]) >= 0)


def test_locked_inertia_of_the_default_spacecraft():
    J = locked_inertia_B(SatelliteParams.from_toml(CONFIGS / "default_spacecraft.toml"))
    # hub + 2 panels: about x: 900 + 2(83.33 + 50·3²); y: 800 + 2·16.677; z: 600 + 2(66.68 + 450)
    assert np.allclose(J, np.diag([1966.66, 833.354, 1633.36]))


def test_torque_mapping_inverts_the_rigid_body():
    """With J0 = J, the torque from torque_from_acceleration gives ẍ₁ = u exactly (x₁ = 4σ_BR)."""
    rng = np.random.default_rng(3)
    J = np.array([[1900.0, 20.0, -10.0], [20.0, 830.0, 5.0], [-10.0, 5.0, 1600.0]])
    ref = GroundScan(amplitude=(0.05, 0.09), frequency=(0.15, 0.1))
    for _ in range(5):
        t = rng.uniform(0, 20)
        sigma_BN, omega_BN_B, u = rng.normal(0, 0.1, 3), rng.normal(0, 0.02, 3), rng.normal(0, 0.01, 3)
        r = ref(t)
        err = attitude_error(sigma_BN, omega_BN_B, r)
        tau = torque_from_acceleration(u, err, omega_BN_B, J)
        domega = np.linalg.solve(J, tau - np.cross(omega_BN_B, J @ omega_BN_B))

        h = 1e-3
        args = (sigma_BN, omega_BN_B, domega, ref, t)
        acc = (_x1_after(h, *args) - 2 * _x1_after(0.0, *args) + _x1_after(-h, *args)) / h**2
        assert np.allclose(acc, u, atol=2e-6)
    assert np.allclose(mrp_b_matrix(np.zeros(3)), np.eye(3)) and np.allclose(mrp_to_dcm(np.zeros(3)), np.eye(3))


def _x1_after(dt, sigma_BN, omega_BN_B, domega, ref, t):
    """x₁ = 4σ_BR after dt, the body propagated to second order with constant ω̇."""
    w = omega_BN_B + domega * dt
    s = sigma_BN + mrp_dot(sigma_BN, omega_BN_B) * dt + 0.5 * dt**2 * _sigma_ddot(sigma_BN, omega_BN_B, domega)
    return chain_states(attitude_error(s, w, ref(t + dt)))[:, 0]


def _sigma_ddot(s, w, dw):
    B = mrp_b_matrix(s)
    ds = 0.25 * B @ w
    dB = -2 * (s @ ds) * np.eye(3) + 2 * np.array([[0, -ds[2], ds[1]], [ds[2], 0, -ds[0]], [-ds[1], ds[0], 0]]) \
        + 2 * (np.outer(ds, s) + np.outer(s, ds))
    return 0.25 * (dB @ w + B @ dw)


SHORT = ["t_final=34.0", "control.period=0.02"]


@pytest.fixture(scope="module")
def slew_short():
    cfg = apply_overrides(SlewConfig(), [*SHORT, "uncertainty.inertia_scale=[0.8, 1.2, 0.8]"])
    return cfg, run_attitude(cfg, RunContext(quiet=True, seed=1))


def test_slew_keeps_the_funnel_and_meets_precision_at_T(slew_short):
    cfg, out = slew_short
    m = out.metrics
    assert out.status == "completed", out.message
    assert not m["funnel_breached"] and m["funnel_margin_min"] >= cfg.margin_target
    ts = out.timeseries
    assert np.all(np.abs(ts["e"]) < ts["rho"])
    iT = int(np.argmin(np.abs(ts["t"] - cfg.controller.T)))
    assert np.all(np.abs(ts["e"][iT]) < cfg.controller.rho_T_deg * DEG)
    assert m["pointing_error_at_T_deg"] < cfg.precision_deg
    assert m["max_pointing_error_after_T_deg"] < cfg.precision_deg
    assert m["peak_torque_Nm"] <= cfg.actuator.torque_limit
    assert np.all(np.abs(ts["torque_B"]) <= cfg.actuator.torque_limit)
    assert ts["sigma_BN"].shape == (ts["t"].size, 3) and ts["panel_angle"].shape[1] == 2


def test_slew_is_deterministic(slew_short):
    cfg, out = slew_short
    again = run_attitude(cfg, RunContext(quiet=True, seed=1))
    for k in ("sigma_BN", "torque_B", "e"):
        assert np.array_equal(out.timeseries[k], again.timeseries[k])
    strip = lambda m: {k: v for k, v in m.items() if k != "timing"}  # noqa: E731 (wall-clock timing differs)
    assert json.dumps(strip(out.metrics)) == json.dumps(strip(again.metrics))


def test_sensor_noise_is_seeded():
    cfg = apply_overrides(SlewConfig(), ["t_final=31.0", "control.period=0.05", "sensors.gyro_noise=1e-5",
                                         "sensors.star_tracker_noise=1e-6"])
    a = run_attitude(cfg, RunContext(seed=2)).timeseries["torque_B"]
    b = run_attitude(cfg, RunContext(seed=2)).timeseries["torque_B"]
    c = run_attitude(cfg, RunContext(seed=3)).timeseries["torque_B"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_mrp_feedback_baseline_converges():
    cfg = apply_overrides(SlewConfig(), ["t_final=45.0", "control.period=0.02", 'controller.kind="mrp-feedback"'])
    out = run_attitude(cfg, RunContext(quiet=True))
    err = out.timeseries["pointing_error_deg"]
    assert out.metrics["final_pointing_error_deg"] < 0.01 and err[0] > 59.9
    assert out.metrics["peak_torque_Nm"] <= 40.0


def test_track_follows_the_scan():
    cfg = apply_overrides(TrackConfig(), ["t_final=32.0", "control.period=0.02"])
    out = run_attitude(cfg, RunContext(quiet=True))
    assert out.status == "completed", out.message
    w = np.linalg.norm(out.timeseries["omega_RN_B"], axis=1)
    assert 0.3 * DEG < np.max(w) < 0.8 * DEG  # rates near 0.5°/s
    assert out.metrics["max_pointing_error_after_T_deg"] < 0.01


def test_a_funnel_too_tight_for_the_torque_breaches_and_stops():
    cfg = apply_overrides(SlewConfig(), [*SHORT, "actuator.torque_limit=5.0"])
    out = run_attitude(cfg, RunContext(quiet=True))
    assert out.status == "funnel_breached" and "funnel breached at t = " in out.message
    t = out.timeseries["t"]
    assert t[-1] < 34.0 and np.all(np.isfinite(out.timeseries["sigma_BN"]))


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("control.period=0.0015", "whole multiple of physics.timestep"),
        ("control.period=0.5", r"control.period must be in \[0.001, 0.1\]"),
        ("uncertainty.inertia_scale=[1.0, -1.0, 1.0]", "inertia_scale must be 3 positive factors"),
        ("reference.duration=40.0", "reference.duration must be in"),
        ("t_final=20.0", "t_final must be > controller.T"),
    ],
)
def test_bad_config(override, match):
    with pytest.raises(ValueError, match=match):
        apply_overrides(SlewConfig(), [override])


def test_reaction_wheel_slew_meets_precision_and_logs_wheels(tmp_path):
    from scenarios.slew import record_attitude
    from tests.rrd import entity_paths

    cfg = apply_overrides(SlewConfig(), ["t_final=31.0", "control.period=0.02", 'spacecraft="rw_spacecraft.toml"'])
    out = run_attitude(cfg, RunContext(quiet=True))
    assert out.status == "completed", out.message
    ws = out.timeseries["wheel_speed"]
    assert ws.shape == (out.timeseries["t"].size, 4) and np.all(np.isfinite(ws))
    assert 10.0 < out.metrics["peak_wheel_speed_rad_s"] < 600.0  # the wheels did the slew, within their limit
    assert out.metrics["max_pointing_error_after_T_deg"] < 0.01
    out.extra["scenario"] = "slew"
    record_attitude(out, tmp_path / "r.rrd", "rw", spawn=False)
    assert "/act/wheels/speed" in entity_paths(tmp_path / "r.rrd")


@pytest.mark.slow
def test_slew_targets_hold_at_every_corner_of_the_inertia_box():
    """inertia_scale ∈ {0.8, 1.2}³, 40 N m: funnel kept with ≥ 10 % margin, ≤ 0.01° after T, torque in limits."""
    import itertools

    from scenarios.slew import run_attitude_batch, spacecraft_params

    corners = np.array(list(itertools.product([0.8, 1.2], repeat=3)))
    cfg = apply_overrides(SlewConfig(), ["control.period=0.02", "t_final=40.0"])
    outs = run_attitude_batch(cfg, [spacecraft_params(cfg, 0)] * len(corners), corners, RunContext())
    for c, out in zip(corners, outs, strict=True):
        m = out.metrics
        assert out.status == "completed", (c, out.message)
        assert m["funnel_margin_min"] >= 0.1 and m["max_pointing_error_after_T_deg"] <= 0.01, c
        assert m["peak_torque_Nm"] <= 40.0


@pytest.mark.parametrize("kind", ["dsc", "ppc-exp"])
def test_per_axis_baselines_run_on_the_slew(kind):
    cfg = apply_overrides(SlewConfig(), ["t_final=31.0", "control.period=0.02", f'controller.kind="{kind}"'])
    out = run_attitude(cfg, RunContext(quiet=True))
    assert out.status == "completed", out.message
    assert out.metrics["max_pointing_error_after_T_deg"] < 0.01  # exact J0: the feedforward does the slew
    assert np.all(np.isfinite(out.timeseries["theta_hat"])) and np.all(np.isnan(out.timeseries["gamma_hat"]))


def test_exponential_funnel_ppc_breach_is_reported_as_a_breach():
    cfg = apply_overrides(SlewConfig(), ["t_final=31.0", "control.period=0.01", 'controller.kind="ppc-exp"',
                                         "uncertainty.inertia_scale=[0.8, 1.2, 0.8]"])
    out = run_attitude(cfg, RunContext(quiet=True))
    assert out.status == "funnel_breached" and "funnel breached at t = " in out.message


def test_noisy_sensors_need_a_funnel_wider_than_the_noise():
    """5″ star tracker, 1e-5 rad/s gyro: ρ_T = 0.02° (14× the noise) holds; measured, see the README."""
    noise = ["sensors.star_tracker_noise=2.4e-5", "sensors.gyro_noise=1e-5", "control.period=0.01", "t_final=36.0"]
    wide = apply_overrides(SlewConfig(), [*noise, "controller.rho_T_deg=0.02", "controller.state_unit_deg=0.02"])
    out = run_attitude(wide, RunContext(quiet=True, seed=4))
    assert out.status == "completed", out.message
    assert out.metrics["funnel_margin_min"] > 0.5 and out.metrics["max_pointing_error_after_T_deg"] < 0.01
