"""Scheduled faults (sat_model/faults.py) and the wheel-failure detector (scenarios/attitude/fdir.py).

Each actuator fault acts on the physics steps whose midpoint lies in [start, end): a fault that starts inside a
control period acts from the physics step where it starts, in the batch (SatelliteBatch.step) and in the compiled
loop alike. The closed forms: a rigid hub turning about a principal axis x under a body torque τ for n steps of h
reaches ω_x = τ n h / I_x (RK4 is exact for a constant acceleration).
"""

import dataclasses
import math

import numpy as np
import pytest

from sat_model import Hub, IdealTorque, PhysicsOptions, ReactionWheels, SatelliteBatch, SatelliteParams
from sat_model.faults import GyroBiasStep, StarTrackerOutage, TorqueDrop, WheelOff, WheelStuck
from sat_model.params import Gyro, Sensors, StarTracker, load_satellite_params
from scenarios.attitude.fdir import FdirParams, detect_into, fdir_state
from tests.spacecraft import pyramid_wheel_spacecraft

H = 1e-3
RK4 = PhysicsOptions("RK4", H)
HUB_J = (400.0, 500.0, 600.0)
J_S = 0.1
MID_PERIOD = 0.0125  # the physics step [0.012, 0.013] has its midpoint here: inside the control period [0.01, 0.02)


def _ideal(*faults) -> SatelliteParams:
    return SatelliteParams(hub=Hub(100.0, HUB_J), actuator=IdealTorque((50.0, 50.0, 50.0)), faults=faults)


def _orthogonal(*faults, coulomb=0.0, viscous=0.0) -> SatelliteParams:
    rw = ReactionWheels.orthogonal(mass=5.0, spin_inertia=J_S, transverse_inertia=0.06, torque_limit=1.0,
                                   speed_limit=600.0, offset=0.0, coulomb_friction=coulomb, viscous_friction=viscous)
    return SatelliteParams(hub=Hub(100.0, HUB_J), actuator=rw, faults=faults)


def _steps(batch: SatelliteBatch, n: int, command) -> list[np.ndarray]:
    """The motor torques of each of n physics steps, commanding ``command`` (body torque) every 10 steps."""
    out = []
    for k in range(n):
        if k % 10 == 0:
            batch.set_torque(command)
        batch.step(1)
        out.append(batch.wheel_torque[0].copy() if batch.n_wheels else batch.torque_B[0].copy())
    return out


def test_torque_drop_acts_from_the_physics_step_it_starts_in_mid_period():
    batch = SatelliteBatch([_ideal(TorqueDrop(0.5, MID_PERIOD, 0.0165))], options=RK4)
    batch.reset()
    torques = np.array(_steps(batch, 20, (40.0, 0.0, 0.0)))[:, 0]
    assert np.array_equal(torques, [40.0] * 12 + [25.0] * 4 + [40.0] * 4)  # the limit 50 × 0.5 from step 12 to 15
    I_x = _ideal().locked_inertia_B[0, 0]
    assert batch.omega_BN_B[0, 0] == pytest.approx((40.0 * 16 + 25.0 * 4) * H / I_x, rel=1e-12)


def test_wheel_off_acts_from_its_physics_step_and_the_wheel_then_keeps_its_speed():
    batch = SatelliteBatch([_orthogonal(WheelOff(0, MID_PERIOD))], options=RK4)
    batch.reset()
    torques = np.array(_steps(batch, 30, (0.5, 0.0, 0.0)))
    assert np.array_equal(torques[:, 0], [-0.5] * 12 + [0.0] * 18)  # u = −G⁺τ on the x wheel, then nothing
    assert np.all(torques[:, 1:] == 0.0)
    speed = batch.wheel_speed[0, 0]
    for _ in range(100):
        batch.step(1)
    assert batch.wheel_speed[0, 0] == pytest.approx(speed, rel=1e-12)  # no friction: it coasts


def test_a_stuck_wheel_gives_its_momentum_to_the_hub_and_the_total_is_kept():
    tau = 0.2
    p = pyramid_wheel_spacecraft()
    p = dataclasses.replace(p, faults=(WheelStuck(1, 0.05, time_constant=tau),))
    batch = SatelliteBatch([p], options=RK4)
    batch.reset(omega_BN_B=np.array([[0.01, -0.02, 0.015]]), wheel_speed=np.array([[50.0, -80.0, 30.0, 10.0]]))
    H0 = batch.H_N[0].copy()
    for _ in range(3000):
        batch.step(1)
    assert abs(batch.wheel_speed[0, 1]) < 1e-3 * 80.0  # 3 s = 15 time constants: stopped against the hub
    assert np.max(np.abs(batch.H_N[0] - H0)) <= 1e-10 * np.linalg.norm(H0)


@pytest.mark.parametrize("fault", [WheelOff(2, 0.0315), WheelStuck(0, 0.0315, time_constant=0.1)])
def test_momentum_is_kept_with_a_failed_wheel_and_friction(fault):
    """A failed wheel of the tumbling flexible four-wheel spacecraft, with bearing friction on every wheel."""
    base = pyramid_wheel_spacecraft()
    rw = dataclasses.replace(base.actuator, wheels=tuple(
        dataclasses.replace(w, coulomb_friction=2e-3, viscous_friction=1e-4) for w in base.actuator.wheels))
    p = dataclasses.replace(base, actuator=rw, faults=(fault,))
    batch = SatelliteBatch([p], options=RK4)
    batch.reset(omega_BN_B=np.array([[0.02, -0.01, 0.03]]), wheel_speed=np.array([[100.0, -50.0, 20.0, 70.0]]))
    H0, E0 = batch.H_N[0].copy(), batch.energy[0]
    energy = []
    for _ in range(2000):
        batch.step(1)
        energy.append(batch.energy[0])
    assert np.max(np.abs(batch.H_N[0] - H0)) <= 1e-10 * np.linalg.norm(H0)
    assert energy[-1] < E0 and np.all(np.diff(energy) <= 1e-9 * E0)  # friction and the panels only dissipate


def _sensors(**kw) -> Sensors:
    return Sensors(star_tracker=StarTracker(period=0.1), gyro=Gyro(), **kw)


def test_gyro_bias_step_shows_from_the_first_sample_at_or_after_its_start():
    b = (1e-4, -2e-4, 3e-4)
    p = dataclasses.replace(_ideal(), sensors=_sensors(), faults=(GyroBiasStep(b, 0.035, 0.07),))
    batch = SatelliteBatch([p], options=RK4)
    batch.reset()
    rates = []
    for _ in range(10):
        rates.append(batch.read_sensors(0.01).omega_BN_B[0])
        batch.step(10)
    rates = np.array(rates)
    on = np.array([0.035 <= k * 0.01 < 0.07 for k in range(10)])
    assert np.array_equal(rates[on], np.tile(b, (on.sum(), 1))) and np.all(rates[~on] == 0.0)


def test_a_star_tracker_outage_fault_is_the_old_outage_window():
    def samples(p):
        batch = SatelliteBatch([p], options=RK4)
        batch.reset()
        out = []
        for _ in range(60):
            out.append(np.isfinite(batch.read_sensors(0.01).star_tracker_time[0]))
            batch.step(10)
        return out

    old = dataclasses.replace(_ideal(), sensors=Sensors(star_tracker=StarTracker(period=0.1, outages=((0.15, 0.42),))))
    new = dataclasses.replace(_ideal(), sensors=_sensors(), faults=(StarTrackerOutage(0.15, 0.42),))
    got = samples(new)
    assert got == samples(old)
    assert [k for k, x in enumerate(got) if x] == [0, 10, 50]  # 0.2, 0.3 and 0.4 s fall in the outage


def test_faults_in_the_compiled_loop_match_the_batch(tmp_path):
    """The open-loop scenario flies the compiled attitude loop: a torque drop and a wheel off starting mid period
    give the batch's state to rounding."""
    from scenarios.attitude.open_loop import OpenLoopConfig, run
    from scenarios.config import apply_overrides
    from scenarios.registry import RunContext

    src = load_satellite_params("scenarios/configs/rw_spacecraft.toml")
    text = tmp_path / "sc.toml"
    base = open("scenarios/configs/rw_spacecraft.toml").read()
    text.write_text(base + f'\n[[faults]]\nkind = "wheel_off"\nwheel = 2\nstart = {MID_PERIOD}\n'
                    f'\n[[faults]]\nkind = "torque_drop"\nfactor = 0.4\nstart = 0.0355\nend = 0.0615\n')
    cfg = apply_overrides(OpenLoopConfig(), [f'spacecraft="{text}"', "t_final=0.1",
                                             "open_loop.torque_schedule=[[1.0, 5.0, -8.0, 20.0]]", "output.dt=0.01"])
    out = run(cfg, RunContext())
    p = dataclasses.replace(src, faults=(WheelOff(2, MID_PERIOD), TorqueDrop(0.4, 0.0355, 0.0615)))
    batch = SatelliteBatch([p], options=RK4)
    batch.reset()
    for _ in range(10):
        batch.set_torque((5.0, -8.0, 20.0))
        batch.step(10)
    assert np.allclose(out.timeseries["omega_BN_B"][-1], batch.omega_BN_B[0], rtol=1e-12, atol=1e-15)
    assert np.allclose(out.timeseries["wheel_speed"][-1], batch.wheel_speed[0], rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------------------- the detector
def _detect(u_of_k, failed: int, k_fail: int, steps: int, fdir: FdirParams, dt=0.01):
    """Run the detector alone on a made-up orthogonal wheel set at rest: wheel w's speed follows its drive's
    torque, but the failed one's stops at k_fail. Returns the isolation times (NaN: never) and G⁺ after."""
    W = 3
    G = np.eye(3)[None]
    G_pinv = np.eye(3)[None].copy()
    state, out = fdir_state(1, W), np.zeros((1, 2 * W))
    speed = np.zeros((1, W))
    u_prev = np.zeros((1, W))
    for k in range(steps):
        detect_into(k * dt, dt, speed, np.zeros((1, 3)), u_prev, np.zeros(1, dtype=np.int64), G,
                    np.full((1, W), J_S), np.ones((1, W)), fdir.packed(), state, G_pinv, out)
        u = u_of_k(k)
        for w in range(W):
            if not (w == failed and k >= k_fail):
                speed[0, w] += u[w] / J_S * dt
        u_prev[0] = u
    _detect.state = state[0]
    return state[0, 3 * W : 4 * W], G_pinv[0]


def test_the_detector_isolates_a_wheel_off_within_its_bound_and_reallocates():
    fdir = FdirParams()
    u = 3.0 * fdir.threshold  # a command above twice the threshold (of a 1 N m motor)
    at, G_pinv = _detect(lambda k: np.array([u, -u, 0.5 * u]), failed=1, k_fail=100, steps=300, fdir=fdir)
    assert np.isnan(at[0]) and np.isnan(at[2])
    delay = at[1] - 1.0
    assert 0.0 < delay <= fdir.delay_bound(0.01)
    assert np.array_equal(G_pinv, np.diag([1.0, 0.0, 1.0]))  # wheel 1's row is zero: allocation over the others


def test_the_detector_cannot_see_a_wheel_that_is_not_asked_for_torque():
    fdir = FdirParams()
    u = 0.5 * fdir.threshold
    at, _ = _detect(lambda k: np.array([u, u, u]), failed=0, k_fail=10, steps=500, fdir=fdir)
    assert np.all(np.isnan(at))
    from scenarios.attitude.fdir import fdir_report

    report = fdir_report(_detect.state, np.eye(3), _orthogonal(WheelOff(0, 0.1)), fdir, 0.01, 5.0, ["x", "y", "z"])
    assert report["missed"] == [{"wheel": 0, "name": "x", "fault": "wheel_off", "start_s": 0.1,
                                 "asked_after_fault": False}]


def test_fdir_parameters_are_checked():
    for kw in ({"threshold": 0.0}, {"threshold": 1.5}, {"time_constant": math.nan}, {"confirm_time": -1.0},
               {"enabled": 1}):
        with pytest.raises((ValueError, TypeError), match="fdir."):
            FdirParams(**kw)


@pytest.mark.parametrize("table, key", [
    ('{kind = "wheel_of", wheel = 1, start = 5.0}', "faults[0].kind"),
    ('{kind = "wheel_off", wheel = 1, start = 5.0, end = 2.0}', "faults[0].end"),
    ('{kind = "wheel_off", wheel = 4, start = 5.0}', "faults[0].wheel = 4"),
    ('{kind = "wheel_off", wheel = 1, start = nan}', "faults[0].start"),
    ('{kind = "torque_drop", factor = 0.0, start = 5.0}', "faults[0].factor"),
    ('{kind = "wheel_off", wheel = 1, start = 5.0}, {kind = "wheel_stuck", wheel = 1, start = 8.0}', "faults[1]"),
])
def test_hostile_fault_tables_exit_2_and_name_the_key(table, key, tmp_path):
    import subprocess
    import sys

    override = "spacecraft.overrides=['faults = [" + table + "]']"
    p = subprocess.run([sys.executable, "-m", "scenarios", "run", "slew-rw", "--set", override, "--no-record",
                        "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert key in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "run").exists()


def _slew_rw(*overrides):
    from scenarios.attitude.scenarios import SlewRWConfig, run_attitude
    from scenarios.config import apply_overrides
    from scenarios.registry import RunContext

    return run_attitude(apply_overrides(SlewRWConfig(), list(overrides)), RunContext())


def test_the_detector_stays_silent_on_the_healthy_spacecraft_with_flight_sensors():
    out = _slew_rw()
    f = out.metrics["fdir"]
    assert f["detections"] == [] and f["false_alarms"] == 0 and out.metrics["bias_resets"] == 0
    resid = out.timeseries["fdir_residual"]
    limit = 20.0  # N m, the motors of rw_spacecraft.toml
    assert np.max(np.abs(resid)) < 0.01 * f["threshold_fraction"] * limit  # a hundredth of the threshold at most


@pytest.mark.parametrize("wheel", [0, 3])
def test_a_wheel_lost_during_the_slew_is_isolated_within_the_bound_and_flown_without(wheel):
    out = _slew_rw(f'spacecraft.overrides=["faults = [{{kind = \\"wheel_off\\", wheel = {wheel}, start = 4.0}}]"]')
    f = out.metrics["fdir"]
    assert [d["wheel"] for d in f["detections"]] == [wheel] and f["false_alarms"] == 0 and f["missed"] == []
    assert 0.0 < f["detection_delay_s"] <= f["delay_bound_s"]
    assert np.all(np.array(f["allocation_after"])[wheel] == 0.0)
    assert f["feasible_after"] is True and f["clipped_after_isolation_s"] == 0.0
    isolated = out.timeseries["wheel_isolated"][:, wheel]
    t = out.timeseries["t"]
    assert t[np.argmax(isolated > 0)] == pytest.approx(f["detections"][0]["at_s"])
    assert out.metrics["recovered"] and out.status.value == "completed"


def test_slew_rw_is_feasible_with_all_wheels_and_with_any_three():
    from scenarios.attitude.scenarios import SlewRWConfig, check_attitude

    built = check_attitude(SlewRWConfig(), 0)
    assert built.feasibility[0].feasible
    for w in range(4):
        report = built.feasibility_without(0, [w])
        assert report.feasible, (w, report.message)
        assert max(r["need"] / r["limit"] for r in report.rows) > 0.8  # sized near the 3-wheel envelope, not far in it


# ----------------------------------------------------------------------------------------- outages before the run
def test_the_outage_model_is_farrenkopfs_filter_and_predicts_the_mekfs_growth():
    """The single-axis Riccati steady state (scipy's DARE) is Farrenkopf's closed form; through an outage the
    prediction from the filter's start matches the flight MEKF's own 3σ on the boresight axis (the largest)."""
    from scenarios.attitude.navigation import farrenkopf
    from scenarios.attitude.outages import outage_growth, steady_state
    from scenarios.attitude.scenarios import SlewConfig, run_attitude
    from scenarios.config import apply_overrides
    from scenarios.registry import RunContext

    p = load_satellite_params("scenarios/configs/default_spacecraft.toml")
    st, g = p.sensors.star_tracker, p.sensors.gyro
    for sn in np.sqrt(np.diag(st.covariance_B)):
        prior, post = steady_state(sn, g.angle_random_walk, g.rate_random_walk, st.period)
        assert (prior[0, 0], post[0, 0]) == pytest.approx(farrenkopf(sn, g.angle_random_walk, g.rate_random_walk,
                                                                     st.period), rel=1e-8)
    cfg = apply_overrides(SlewConfig(), ["t_final=100.0", 'spacecraft.overrides=["faults = [{kind = '
                                         '\\"star_tracker_outage\\", start = 30.0, end = 100.0}]"]'])
    out = run_attitude(cfg, RunContext())
    filter_3sigma = float(np.max(out.timeseries["attitude_3sigma_B"][-1]))
    sn = float(np.max(np.sqrt(np.diag(st.covariance_B))))
    predicted = 3.0 * outage_growth(sn, g.angle_random_walk, g.rate_random_walk, st.period, 30.0, 70.0,
                                    math.radians(cfg.navigation.initial_bias_std_deg_h) / 3600.0)
    assert predicted == pytest.approx(filter_3sigma, rel=0.2)  # (the model leaves out the axes' coupling)
    assert out.metrics["knowledge_within_3sigma"] >= 0.99


def test_an_outage_the_funnel_is_not_designed_for_is_warned_of():
    from scenarios.attitude.scenarios import SlewConfig, outage_warnings
    from scenarios.config import apply_overrides

    def warnings(a, b):
        cfg = apply_overrides(SlewConfig(), ["t_final=175.0"])
        p = load_satellite_params("scenarios/configs/default_spacecraft.toml")
        return outage_warnings(cfg, dataclasses.replace(p, faults=(StarTrackerOutage(a, b),)))

    assert warnings(30.0, 30.5) == []
    (text,) = warnings(30.0, 100.0)
    assert "faults[0]" in text and "70 s from 30 s" in text and "rho_T_deg = 0.0048" in text


def test_a_torque_drop_is_a_cut_the_controller_is_told_of_and_the_metrics_count():
    from scenarios.attitude.scenarios import SlewConfig, run_attitude
    from scenarios.config import apply_overrides
    from scenarios.registry import RunContext

    cfg = apply_overrides(SlewConfig(), ["t_final=40.0", 'spacecraft.overrides=["faults = [{kind = \\"torque_drop\\", '
                                                         'factor = 0.3, start = 5.005, end = 12.0}]"]'])
    out = run_attitude(cfg, RunContext())
    s, m = out.timeseries, out.metrics
    t = s["t"]
    cut = np.any(s["torque_deficit_B"] != 0.0, axis=1)
    assert np.all(np.abs(s["torque_B"][(t >= 5.01) & (t < 12.0)]) <= 0.3 * 40.0 + 1e-12)  # the dropped limit
    assert cut[(t >= 5.01) & (t < 12.0)].any() and not cut[t >= 12.0 + 1.0].any()
    assert m["saturated_time_s"] > 0 and not m["targets"]["torque_unsaturated"]["met"]
    assert m["funnel_widened_by"].startswith("the actuator cut the command") and m["recovered"]


def test_the_filter_finds_a_gyro_bias_step_and_learns_the_new_bias():
    """20 °/h at 30 s: the bias monitor resets the bias covariance within 3 s and the knowledge error 10 s on is a
    fraction of what the filter without the monitor (its bias a random walk of σ_u = 1e-9) is left with."""
    from scenarios.attitude.scenarios import SlewConfig, run_attitude
    from scenarios.config import apply_overrides
    from scenarios.registry import RunContext

    b = math.radians(20.0) / 3600.0 / math.sqrt(3.0)
    step = ('spacecraft.overrides=["faults = [{kind = \\"gyro_bias_step\\", '
            f'bias_B = [{b}, {-b}, {b}], start = 30.0}}]"]')
    runs = {}
    for samples in (50.0, 0.0):
        cfg = apply_overrides(SlewConfig(), ["t_final=45.0", step, f"navigation.bias_monitor_samples={samples}"])
        runs[samples] = run_attitude(cfg, RunContext())
    found, blind = runs[50.0], runs[0.0]
    assert 30.0 < found.metrics["first_bias_reset_s"] < 33.0 and blind.metrics["bias_resets"] == 0
    late = found.timeseries["t"] >= 40.0
    err = {k: np.max(r.timeseries["knowledge_error_deg"][late]) for k, r in runs.items()}
    assert err[50.0] < 0.3 * err[0.0]
    bias = found.timeseries["bias_hat_B"][-1] - found.timeseries["bias_hat_B"][np.argmax(found.timeseries["t"] >= 30)]
    assert np.allclose(bias, [b, -b, b], atol=0.1 * b)  # the step, learnt
