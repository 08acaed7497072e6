"""The open-loop scenario: config validation, schedule semantics, outputs."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
import pytest

from scenarios.attitude.open_loop import (
    SCENARIO,
    InitialSection,
    OpenLoopConfig,
    OpenLoopSection,
    OutputSection,
    PhysicsSection,
    resolve_spacecraft,
)
from scenarios.registry import RunContext, get_scenario
from tests.spacecraft import DEFAULT_TOML


def test_registered_and_defaults():
    assert get_scenario("open-loop") is SCENARIO
    c = OpenLoopConfig()
    assert c.t_final == 30.0 and c.spacecraft == "default"
    assert c.physics == PhysicsSection("RK4", 0.001)
    assert c.open_loop.torque_schedule == ((5.0, 0.0, 0.0, 10.0),)
    assert c.output.dt == 0.01
    assert resolve_spacecraft("default").samefile(DEFAULT_TOML)


ALLOWED = (float, int, bool, str)


def _check_types(cls) -> None:
    for name, tp in typing.get_type_hints(cls).items():
        origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            _check_types(tp)
        elif origin is typing.Literal:
            assert all(isinstance(a, str) for a in typing.get_args(tp)), name
        elif origin is tuple:
            args = typing.get_args(tp)
            assert args in ((float, ...), (tuple[float, ...], ...)), (name, tp)
        else:
            assert tp in ALLOWED, (name, tp)


def test_config_uses_only_generic_field_types():
    """float, int, bool, str, Literal[str], tuple[float, ...], tuple[tuple[float, ...], ...], dataclasses."""
    _check_types(OpenLoopConfig)
    for cls in (OpenLoopConfig, PhysicsSection, InitialSection, OpenLoopSection, OutputSection):
        assert cls.__dataclass_params__.frozen  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda: OpenLoopConfig(t_final=-1.0), "t_final must be > 0, got -1.0"),
        (lambda: OpenLoopConfig(t_final=float("nan")), "t_final must be finite, got nan"),
        (
            lambda: OpenLoopConfig(t_final=30.005),
            r"t_final = 30.005 must be a whole multiple of output.dt = 0.01",
        ),
        (lambda: OpenLoopConfig(spacecraft=""), "spacecraft must be 'default' or the path"),
        (lambda: OpenLoopConfig(spacecraft="nope.toml"), r"spacecraft: no such file 'nope.toml'"),
        (lambda: PhysicsSection(integrator="RK45"), "physics.integrator must be one of .* got 'RK45'"),
        (lambda: PhysicsSection(timestep=0.0), "physics.timestep must be > 0, got 0.0"),
        (
            lambda: InitialSection(omega_BN_B=(0.0, 0.1)),
            r"initial.omega_BN_B must be 3 numbers, got \(0.0, 0.1\)",
        ),
        (
            lambda: InitialSection(omega_BN_B=(0.0, float("inf"), 0.0)),
            r"initial.omega_BN_B\[1\] must be finite, got inf",
        ),
        (
            lambda: InitialSection(sigma_BN=(2.0, 0.0, 0.0)),
            r"initial.sigma_BN must be a short-set MRP .* got \(2.0, 0.0, 0.0\)",
        ),
        (
            lambda: OpenLoopSection(((5.0, 1.0, 2.0),)),
            r"open_loop.torque_schedule\[0\] must be \(t_end, tau_x, tau_y, tau_z\), got \(5.0, 1.0, 2.0\)",
        ),
        (
            lambda: OpenLoopSection(((5.0, 0, 0, 1), (4.0, 0, 0, 0))),
            r"open_loop.torque_schedule\[1\]: t_end must be > 5.0 .* got 4.0",
        ),
        (
            lambda: OpenLoopSection(((0.0, 0, 0, 1),)),
            r"open_loop.torque_schedule\[0\]: t_end must be > 0.0 .* got 0.0",
        ),
        (
            lambda: OpenLoopSection(((1.0, 0, float("nan"), 1),)),
            r"open_loop.torque_schedule\[0\]\[2\] must be finite, got nan",
        ),
        (lambda: OutputSection(dt=-0.1), "output.dt must be > 0, got -0.1"),
        (
            lambda: OpenLoopConfig(output=OutputSection(0.0015)),
            r"output.dt = 0.0015 must be a whole multiple of physics.timestep = 0.001",
        ),
        (
            lambda: OpenLoopConfig(open_loop=OpenLoopSection(((5.0005, 0, 0, 1),))),
            r"open_loop.torque_schedule\[0\]\[0\] \(t_end\) = 5.0005 must be a whole multiple of "
            r"physics.timestep",
        ),
    ],
)
def test_config_errors_name_the_key_and_value(make, pattern):
    with pytest.raises(ValueError, match=pattern):
        make()


def test_default_run():
    out = SCENARIO.run(OpenLoopConfig(), RunContext())
    assert out.status == "completed", out.message
    ts = out.timeseries
    n = 3001
    assert ts["t"].shape == (n,) and ts["t"][-1] == 30.0 and np.allclose(np.diff(ts["t"]), 0.01)
    shapes = {
        "sigma_BN": (n, 3),
        "q_BN": (n, 4),
        "omega_BN_B": (n, 3),
        "panel_angle": (n, 2),
        "panel_rate": (n, 2),
        "H_N": (n, 3),
        "energy": (n,),
        "torque_B": (n, 3),
        "wheel_speed": (n, 0),
    }
    for key, shape in shapes.items():
        assert ts[key].shape == shape, key
    # 10 N m about z for exactly 5 s (5000 steps): the planar motion keeps H_N = (0, 0, 50).
    assert np.allclose(ts["H_N"][-1], [0.0, 0.0, 50.0], rtol=0, atol=1e-9)
    t = ts["t"]
    assert np.all(ts["torque_B"][t < 5.0 - 1e-9][:, 2] == 10.0)
    assert np.all(ts["torque_B"][t > 5.0 - 1e-9] == 0.0)
    m = out.metrics
    assert m["steps"] == 30000 and m["torque_free_from"] == 5.0
    assert m["H_N_drift_rel"] < 1e-12
    assert m["energy_max_increase_rel"] <= 1e-12  # damped panels: energy only decreases
    assert 0.0 < m["energy_drift_rel"] < 0.01
    assert np.isclose(m["final_attitude_angle"], 0.8418229, atol=1e-6)
    assert not m["torque_saturated"]
    assert "final sigma_BN" in out.table


def test_multi_row_schedule_saturation_and_initial_rate():
    cfg = OpenLoopConfig(
        t_final=3.0,
        initial=InitialSection(sigma_BN=(0.1, 0.0, 0.0), omega_BN_B=(0.01, 0.0, 0.0)),
        open_loop=OpenLoopSection(((1.0, 50.0, 0.0, 0.0), (2.0, 0.0, -5.0, 0.0))),
        output=OutputSection(0.5),
    )
    out = SCENARIO.run(cfg, RunContext())
    assert out.status == "completed"
    tau = out.timeseries["torque_B"]
    assert np.array_equal(tau[:2], [[40.0, 0, 0]] * 2)  # t = 0, 0.5: saturated at the 40 N m limit
    assert np.array_equal(tau[2:4], [[0, -5.0, 0]] * 2)  # t = 1, 1.5
    assert np.array_equal(tau[4:], [[0, 0, 0]] * 3)  # t = 2, 2.5, 3
    assert out.metrics["torque_saturated"]
    assert np.allclose(out.timeseries["sigma_BN"][0], (0.1, 0.0, 0.0))
    assert np.allclose(out.timeseries["omega_BN_B"][0], (0.01, 0.0, 0.0))


def test_reaction_wheel_spacecraft_file(tmp_path):
    text = DEFAULT_TOML.read_text().replace(
        'type = "ideal_torque"                          # body-frame torque applied to the hub\n'
        "torque_limit = [40.0, 40.0, 40.0]              # N m per body axis; commands saturate\n",
        'type = "reaction_wheels"\nlayout = "orthogonal"\nmass = 5.0\nspin_inertia = 0.1\n'
        "transverse_inertia = 0.06\ntorque_limit = 0.5\nspeed_limit = 600.0\n",
    )
    path = tmp_path / "rw.toml"
    path.write_text(text)
    cfg = OpenLoopConfig(
        t_final=2.0, spacecraft=str(path), open_loop=OpenLoopSection(((1.0, 0.0, 0.0, 0.2),))
    )
    out = SCENARIO.run(cfg, RunContext())
    assert out.status == "completed"
    ts = out.timeseries
    assert ts["wheel_speed"].shape == (201, 3)
    assert np.allclose(ts["wheel_speed"][-1], [0.0, 0.0, -0.2 * 1.0 / 0.1], rtol=0.05)
    assert np.allclose(ts["H_N"], ts["H_N"][0], atol=1e-9)  # wheels are internal


def test_interrupt_returns_partial_results():
    calls = []

    def progress(t, t_final):
        calls.append(t)
        if t >= 1.0:
            raise KeyboardInterrupt

    out = SCENARIO.run(OpenLoopConfig(t_final=5.0), RunContext(progress=progress))
    assert out.status == "interrupted"
    assert 1.0 <= out.timeseries["t"][-1] < 5.0
    assert len(out.timeseries["t"]) == len(out.timeseries["sigma_BN"])
    assert calls and calls == sorted(calls)


def test_bad_spacecraft_contents_fail_before_simulating(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(DEFAULT_TOML.read_text().replace("mass = 750.0", "mass = -750.0"))
    cfg = OpenLoopConfig(spacecraft=str(path))
    with pytest.raises(ValueError, match=r"\[hub\]: hub.mass must be > 0, got -750.0"):
        SCENARIO.run(cfg, RunContext())


def test_the_attitude_loop_applies_a_pulse_inside_a_control_period_at_the_physics_rate():
    """The compiled loop at a 10 ms control period over 1 ms physics steps, two satellites of the default
    spacecraft at rest, no command: the second gets a 4 ms pulse of 10 N m about z that starts 4.3 ms into a
    period. The physics steps whose midpoints it covers (4.5, 5.5, 6.5, 7.5 ms into the period) get it, so H_N
    about z grows by exactly 10 N m × 4 ms across that period, and only there; the first satellite (no pulses,
    the batch pads its list) keeps H_N = 0. Held per control period instead, the pulse would not count at all."""
    import math

    import pptc
    from sat_model import Disturbance, PhysicsOptions, SatelliteBatch, Sensors, TorquePulse
    from scenarios.attitude.guidance import StepReference
    from scenarios.attitude.loop import AttitudeLoop
    from scenarios.attitude.metrics import MetricsSetup
    from scenarios.attitude.navigation import IdealNavigation
    from scenarios.attitude.open_loop import TorqueSchedule
    from tests.spacecraft import DEFAULT

    quiet = dataclasses.replace(DEFAULT, sensors=Sensors())
    pulse = TorquePulse((0.0, 0.0, 10.0), 0.5043, 0.004)
    params = [quiet, dataclasses.replace(quiet, disturbance=Disturbance(pulses=(pulse,)))]
    batch = SatelliteBatch(params, options=PhysicsOptions("RK4", 1e-3), spacing=0.0)
    dt, n = 0.01, 100
    setup = MetricsSetup(dt=dt, T=1.0, n_steps=n + 1, precision_deg=180.0, margin_target=-1.0, torque_limit=40.0,
                         n_panels=2, n_wheels=0)
    loop = AttitudeLoop(batch, IdealNavigation(), StepReference(axis=(0.0, 0.0, 1.0), angle=0.0),
                        TorqueSchedule(OpenLoopSection(((1.0, 0.0, 0.0, 0.0),)), n_sat=2), period=dt, t_final=n * dt,
                        yardstick=pptc.Constant(math.pi), metrics=setup, keep_state=True)
    assert batch.applies_per_step
    ts = loop.run(initial_sigma_BN=np.zeros((2, 3)), initial_omega_BN_B=np.zeros((2, 3)))[0].timeseries
    H, _ = batch.conserved_quantities(ts["qpos"], ts["qvel"])  # (K, 2, 3) at t = k dt
    assert np.allclose(ts["t"], dt * np.arange(n + 1))
    assert np.all(H[:, 0] == 0.0)
    jump = np.diff(H[:, 1, 2])
    assert np.allclose(jump[50], 10.0 * 0.004, rtol=1e-12) and np.allclose(np.delete(jump, 50), 0.0, atol=1e-15)
    assert np.allclose(H[-1, 1], (0.0, 0.0, 0.04), rtol=0, atol=1e-15)
