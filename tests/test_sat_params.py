"""SatelliteParams: the default spacecraft file, TOML loading, and every validation error."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from sat_model import (
    Disturbance,
    Gyro,
    Hub,
    IdealTorque,
    Panel,
    PhysicsOptions,
    ReactionWheel,
    ReactionWheels,
    Satellite,
    SatelliteParams,
    Sensors,
    StarTracker,
    TorquePulse,
    load_satellite_params,
)
from tests.spacecraft import DEFAULT_TOML


def _panel(**kw) -> Panel:
    base = dict(
        name="p",
        hinge_point_B=(0.0, 1.0, 0.0),
        hinge_axis_B=(0.0, 0.0, 1.0),
        cm_direction_B=(0.0, 1.0, 0.0),
        cm_distance=2.0,
        mass=50.0,
        inertia_S=(16.677, 66.68, 83.33),
        stiffness=6740.0,
        damping=53.6,
    )
    base.update(kw)
    return Panel(**base)


def _wheel(**kw) -> ReactionWheel:
    base = dict(
        name="w",
        spin_axis_B=(1.0, 0.0, 0.0),
        position_B=(0.0, 0.0, 0.0),
        mass=5.0,
        spin_inertia=0.1,
        transverse_inertia=0.06,
        torque_limit=0.5,
        speed_limit=600.0,
    )
    base.update(kw)
    return ReactionWheel(**base)


def test_default_spacecraft_file():
    p = load_satellite_params(DEFAULT_TOML)
    assert p.hub.mass == 750.0
    assert p.hub.inertia_B == ((900.0, 0.0, 0.0), (0.0, 800.0, 0.0), (0.0, 0.0, 600.0))
    assert [q.name for q in p.panels] == ["panel_pos_y", "panel_neg_y"]
    for sign, q in zip((1, -1), p.panels, strict=True):
        assert q.hinge_point_B == (0.0, sign * 1.0, 0.0)
        assert q.cm_direction_B == (0.0, sign * 1.0, 0.0)
        assert q.hinge_axis_B == (0.0, 0.0, 1.0)
        assert (q.cm_distance, q.mass, q.stiffness, q.damping) == (2.0, 50.0, 6740.0, 53.6)
        assert np.allclose(np.diag(q.inertia_S), (16.677, 66.68, 83.33))
        assert math.isclose(math.sqrt(q.stiffness / q.hinge_inertia), 5.02734, rel_tol=1e-5)
    assert p.actuator == IdealTorque((40.0, 40.0, 40.0))
    assert p.total_mass == 850.0
    # the flight-grade sensors of docs/attitude.md: 5″/40″ at 10 Hz, 0.005 °/√h, up to 1 °/h of bias
    arcsec = math.pi / 180 / 3600
    st, g = p.sensors.star_tracker, p.sensors.gyro
    assert math.isclose(st.cross_boresight_std, 5 * arcsec) and math.isclose(st.about_boresight_std, 40 * arcsec)
    assert (st.boresight_B, st.period) == ((1.0, 0.0, 0.0), 0.1)
    assert math.isclose(g.angle_random_walk, 0.005 * math.pi / 180 / 60, rel_tol=0.01)
    assert (g.rate_random_walk, g.initial_bias_max) == (1e-9, 1.0 * arcsec)
    # s3 = s1 x s2: +x for the +y panel, -x for the -y panel
    assert np.allclose(p.panels[0].dcm_BS[:, 2], [1, 0, 0])
    assert np.allclose(p.panels[1].dcm_BS[:, 2], [-1, 0, 0])


def test_every_default_value_has_a_units_comment():
    for line in DEFAULT_TOML.read_text().splitlines():
        if "=" in line and not line.lstrip().startswith("#"):
            assert "#" in line, f"value without a comment: {line!r}"


def test_commented_reaction_wheel_variant_loads(tmp_path):
    """Swapping the [actuator] table for the commented reaction-wheel block gives a valid file."""
    text = DEFAULT_TOML.read_text()
    ideal = re.search(r"\n\[actuator\]\ntype = \"ideal_torque\".*?\n\n", text, re.S)
    assert ideal
    rw_lines = re.findall(r"^# (\[actuator\]|type = \"reaction_wheels\".*|[a-z_]+ = .*)$", text, re.M)
    rw = "\n".join(rw_lines)
    path = tmp_path / "rw.toml"
    path.write_text(text.replace(ideal.group(0), "\n" + rw + "\n\n"))
    p = load_satellite_params(path)
    assert isinstance(p.actuator, ReactionWheels) and len(p.wheels) == 4
    axes = p.actuator.axes_B
    assert np.allclose(np.linalg.norm(axes, axis=0), 1.0)
    assert np.allclose(axes[2], 1 / np.sqrt(3))
    Satellite(p).step(10)


def test_layouts():
    o = ReactionWheels.orthogonal(
        mass=1, spin_inertia=0.1, transverse_inertia=0.06, torque_limit=1, speed_limit=100, offset=0.2
    )
    assert np.allclose(o.axes_B, np.eye(3))
    assert o.wheels[2].position_B == (0.0, 0.0, 0.2)
    beta = 0.7
    pyr = ReactionWheels.pyramid(
        half_angle=beta, mass=1, spin_inertia=0.1, transverse_inertia=0.06, torque_limit=1, speed_limit=100
    )
    assert np.allclose(np.arccos(pyr.axes_B[2]), beta)
    assert np.linalg.matrix_rank(pyr.axes_B) == 3
    with pytest.raises(ValueError, match=r"pyramid_half_angle must be in \(0, pi/2\) rad, got 2.0"):
        ReactionWheels.pyramid(
            half_angle=2.0, mass=1, spin_inertia=0.1, transverse_inertia=0.06, torque_limit=1, speed_limit=100
        )
    with pytest.raises(ValueError, match=r"actuator.initial_speed must have 3 entries, got 2"):
        ReactionWheels.orthogonal(
            mass=1,
            spin_inertia=0.1,
            transverse_inertia=0.06,
            torque_limit=1,
            speed_limit=100,
            initial_speed=(1.0, 2.0),
        )


def test_tolerated_axes_are_normalised_and_orthogonalised():
    p = _panel(hinge_axis_B=(0.0, 0.0, 1.0000004), cm_direction_B=(0.0, 1.0, 5e-7))
    assert np.allclose(p.dcm_BS.T @ p.dcm_BS, np.eye(3), atol=1e-15)


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda: Hub(mass=0.0, inertia_B=(1, 1, 1)), "hub.mass must be > 0, got 0.0"),
        (lambda: Hub(mass=-750.0, inertia_B=(1, 1, 1)), "hub.mass must be > 0, got -750.0"),
        (lambda: Hub(mass=float("nan"), inertia_B=(1, 1, 1)), "hub.mass must be finite, got nan"),
        (
            lambda: Hub(mass=1.0, inertia_B=((1, 0.5, 0), (0, 1, 0), (0, 0, 1))),
            "hub.inertia_B must be symmetric",
        ),
        (lambda: Hub(mass=1.0, inertia_B=(1, -1, 1)), "hub.inertia_B must be positive definite"),
        (
            lambda: Hub(mass=1.0, inertia_B=((1, 2, 0), (2, 1, 0), (0, 0, 1))),
            "hub.inertia_B must be positive definite",
        ),
        (
            lambda: Hub(mass=1.0, inertia_B=(1, 1, 3)),
            r"hub.inertia_B breaks the triangle inequality.*1.0 \+ 1.0 < 3.0",
        ),
        (
            lambda: Hub(mass=1.0, inertia_B=(1, 1, float("inf"))),
            r"hub.inertia_B\[2\] must be finite, got inf",
        ),
        (
            lambda: Hub(mass=1.0, inertia_B=(1, 1)),
            "hub.inertia_B must be 3 principal moments or a 3x3 matrix",
        ),
        (lambda: _panel(mass=0.0), "panel 'p': mass must be > 0, got 0.0"),
        (lambda: _panel(cm_distance=-2.0), "panel 'p': cm_distance must be > 0, got -2.0"),
        (lambda: _panel(stiffness=-1.0), "panel 'p': stiffness must be >= 0, got -1.0"),
        (lambda: _panel(damping=-0.5), "panel 'p': damping must be >= 0, got -0.5"),
        (lambda: _panel(damping=float("inf")), "panel 'p': damping must be finite, got inf"),
        (
            lambda: _panel(hinge_axis_B=(0.0, 0.0, 2.0)),
            r"panel 'p': hinge_axis_B must be a unit vector.*\|v\| = 2.0",
        ),
        (
            lambda: _panel(cm_direction_B=(0.0, 0.5, 0.0)),
            r"panel 'p': cm_direction_B must be a unit vector.*\(0.0, 0.5, 0.0\)",
        ),
        (
            lambda: _panel(cm_direction_B=(0.0, 0.0, -1.0)),
            r"panel 'p': hinge_axis_B \(0.0, 0.0, 1.0\) is parallel to cm_direction_B \(0.0, 0.0, -1.0\)",
        ),
        (
            lambda: _panel(cm_direction_B=(0.0, 0.8, 0.6)),
            r"panel 'p': cm_direction_B \(0.0, 0.8, 0.6\) must be perpendicular to hinge_axis_B",
        ),
        (
            lambda: _panel(hinge_point_B=(0.0, float("nan"), 0.0)),
            r"panel 'p': hinge_point_B\[1\] must be finite, got nan",
        ),
        (lambda: _panel(inertia_S=(1.0, 1.0, 2.5)), "panel 'p': inertia_S breaks the triangle inequality"),
        (
            lambda: _panel(inertia_S=((16, 1, 0), (0, 66, 0), (0, 0, 83))),
            "panel 'p': inertia_S must be symmetric",
        ),
        (lambda: _panel(initial_angle=float("nan")), "panel 'p': initial_angle must be finite, got nan"),
        (lambda: _panel(name="bad name"), "panel name must be a non-empty name without spaces"),
        (lambda: _wheel(mass=-1.0), "wheel 'w': mass must be > 0, got -1.0"),
        (lambda: _wheel(spin_inertia=0.0), "wheel 'w': spin_inertia must be > 0, got 0.0"),
        (lambda: _wheel(spin_inertia=0.2, transverse_inertia=0.05), "breaks the triangle inequality"),
        (lambda: _wheel(spin_axis_B=(1.0, 1.0, 0.0)), r"wheel 'w': spin_axis_B must be a unit vector"),
        (lambda: _wheel(torque_limit=0.0), "wheel 'w': torque_limit must be > 0, got 0.0"),
        (lambda: _wheel(speed_limit=-5.0), "wheel 'w': speed_limit must be > 0, got -5.0"),
        (lambda: _wheel(initial_speed=700.0), "wheel 'w': initial_speed 700.0 exceeds speed_limit 600.0"),
        (lambda: IdealTorque((40.0, 0.0, 40.0)), r"actuator.torque_limit\[1\] must be > 0, got 0.0"),
        (lambda: IdealTorque((40.0, 40.0)), "actuator.torque_limit must have 3 entries, got 2"),
        (lambda: ReactionWheels(()), r"actuator.wheels must hold at least one wheel"),
        (lambda: ReactionWheels((_wheel(), _wheel())), "actuator.wheels names must be unique"),
        (lambda: StarTracker(cross_boresight_std=-1e-5),
         "sensors.star_tracker.cross_boresight_std must be >= 0, got -1e-05"),
        (lambda: StarTracker(latency=0.1, period=0.1), "sensors.star_tracker.latency must be < period = 0.1 s"),
        (lambda: StarTracker(boresight_B=(1.0, 1.0, 0.0)), "sensors.star_tracker.boresight_B must be a unit vector"),
        (lambda: StarTracker(outages=((5.0, 2.0),)), r"sensors.star_tracker.outages\[0\] must be \[start, end\]"),
        (lambda: StarTracker(period=0.0), "sensors.star_tracker.period must be > 0, got 0.0"),
        (lambda: Gyro(angle_random_walk=float("nan")), "sensors.gyro.angle_random_walk must be finite, got nan"),
        (lambda: Gyro(initial_bias_max=-1.0), "sensors.gyro.initial_bias_max must be >= 0, got -1.0"),
        (lambda: Gyro(bias_B=(0.0, float("inf"), 0.0)), r"sensors.gyro.bias_B\[1\] must be finite, got inf"),
        (lambda: Sensors(seed=-1), "sensors.seed must be >= 0, got -1"),
        (lambda: Sensors(seed=1.5), "sensors.seed must be an integer, got 1.5"),
        (lambda: Disturbance(frequency=-1.0), "disturbance.frequency must be >= 0, got -1.0"),
        (lambda: TorquePulse((1.0, 0.0, 0.0), -0.5, 1.0), "pulse.start must be >= 0, got -0.5"),
        (lambda: TorquePulse((1.0, 0.0, 0.0), 2.0, 0.0), "pulse.duration must be > 0, got 0.0"),
        (lambda: TorquePulse((1.0, float("nan"), 0.0), 2.0, 1.0), r"pulse.torque_B\[1\] must be finite, got nan"),
        (lambda: TorquePulse((1.0, 0.0), 2.0, 1.0), "pulse.torque_B must have 3 entries, got 2"),
        (lambda: TorquePulse((1.0, 0.0, 0.0), 1e308, 1e308), r"pulse.start \+ pulse.duration must be finite"),
        (lambda: Disturbance(pulses=(TorquePulse((1.0, 0.0, 0.0), 2.0, 1.0), {"start": 1.0})),
         r"disturbance.pulses\[1\] must be a TorquePulse, got \{'start': 1.0\}"),
        (lambda: Disturbance(pulses=TorquePulse((1.0, 0.0, 0.0), 2.0, 1.0)),
         "disturbance.pulses must be a sequence of TorquePulse, got TorquePulse"),
        (
            lambda: Disturbance(constant_B=(0.0, 0.0, float("nan"))),
            r"disturbance.constant_B\[2\] must be finite",
        ),
        (
            lambda: SatelliteParams(Hub(1.0, (1, 1, 1)), IdealTorque((1, 1, 1)), panels=(_panel(), _panel())),
            "panel and wheel names must be unique",
        ),
        (
            lambda: PhysicsOptions(integrator="RK45"),
            "physics.integrator must be one of 'RK4', 'implicitfast'.*got 'RK45'",
        ),
        (lambda: PhysicsOptions(timestep=0.0), "physics.timestep must be > 0, got 0.0"),
    ],
)
def test_validation_errors_name_the_field_and_value(make, pattern):
    with pytest.raises((ValueError, TypeError), match=pattern):
        make()


def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "sc.toml"
    path.write_text(text)
    return path


MINIMAL = """
[hub]
mass = 100.0
inertia_B = [10.0, 10.0, 10.0]
[actuator]
type = "ideal_torque"
torque_limit = [1.0, 1.0, 1.0]
"""


def test_minimal_toml_and_full_inertia(tmp_path):
    p = load_satellite_params(_write(tmp_path, MINIMAL))
    assert p.panels == () and p.sensors == Sensors() and p.disturbance == Disturbance()
    full = MINIMAL.replace("[10.0, 10.0, 10.0]", "[[10.0, 1.0, 0.0], [1.0, 12.0, 0.0], [0.0, 0.0, 9.0]]")
    assert load_satellite_params(_write(tmp_path, full)).hub.inertia_B[0] == (10.0, 1.0, 0.0)


@pytest.mark.parametrize(
    ("edit", "pattern"),
    [
        (lambda t: t.replace("mass = 100.0", "mas = 100.0"), r"\[hub\]: unknown key\(s\) \['mas'\]"),
        (lambda t: t.replace("mass = 100.0", "mass = -100.0"), r"\[hub\]: hub.mass must be > 0, got -100.0"),
        (lambda t: t.replace("mass = 100.0\n", ""), r"\[hub\]: missing required key\(s\) \['mass'\]"),
        (
            lambda t: t.replace('"ideal_torque"', '"thrusters"'),
            r"\[actuator\].type must be 'ideal_torque' or 'reaction_wheels', got 'thrusters'",
        ),
        (lambda t: t + "\n[extra]\nx = 1\n", r"unknown key\(s\) \['extra'\]"),
        (lambda t: t + "\n[sensors.gyro]\nnoise = 1.0\n", r"\[sensors.gyro\]: unknown key\(s\) \['noise'\]"),
        (
            lambda t: t + "\n[disturbance]\nfrequency = -2.0\n",
            r"\[disturbance\]: disturbance.frequency must be >= 0, got -2.0",
        ),
        (
            lambda t: t.replace(
                '"ideal_torque"\ntorque_limit = [1.0, 1.0, 1.0]', '"reaction_wheels"\nlayout = "cube"'
            ),
            r"\[actuator\].layout must be 'orthogonal' or 'pyramid', got 'cube'",
        ),
        (lambda t: t + "\n[[panels]]\nname = 'a'\n", r"\[\[panels\]\] #0: missing required key\(s\)"),
        (
            lambda t: (
                t + "\n[[panels]]\nname='a'\nhinge_point_B=[0,1,0]\nhinge_axis_B=[0,1,0]\n"
                "cm_direction_B=[0,1,0]\n"
                "cm_distance=1.0\nmass=1.0\ninertia_S=[1,1,1]\nstiffness=1.0\ndamping=0.0\n"
            ),
            r"\[\[panels\]\] #0: panel 'a': hinge_axis_B \[0, 1, 0\] is parallel to cm_direction_B",
        ),
        (
            lambda t: (
                t + "\n[[panels]]\nname='a'\nhinge_point_B=[0,1,0]\nhinge_axis_B=[0,0,1]\n"
                "cm_direction_B=[0,1,0]\n"
                "cm_distance=1.0\nmass=1.0\ninertia_S=[1,1,1]\nstiffness=-1.0\ndamping=0.0\n"
            ),
            r"\[\[panels\]\] #0: panel 'a': stiffness must be >= 0, got -1.0",
        ),
        (lambda t: t + "\nnot toml = = \n", "not valid TOML"),
        (lambda t: t + "\n[[disturbance.pulses]]\ntorque_B = [1.0, 0.0, 0.0]\nstart = 1.0\n",
         r"\[\[disturbance.pulses\]\] #0: missing required key\(s\) \['duration'\]"),
        (lambda t: t + PULSES + "\n[[disturbance.pulses]]\ntorque_B = [1.0, 0.0, 0.0]\nstart = 1.0\nduration = -2.0\n",
         r"\[\[disturbance.pulses\]\] #2: pulse.duration must be > 0, got -2.0"),
        (lambda t: t + "\n[[disturbance.pulses]]\ntorque = [1.0, 0.0, 0.0]\nstart = 1.0\nduration = 2.0\n",
         r"\[\[disturbance.pulses\]\] #0: unknown key\(s\) \['torque'\]"),
        (lambda t: t + "\n[disturbance]\npulses = 3\n", r"\[disturbance\]: pulses must be an array of tables"),
    ],
)
def test_toml_errors_name_file_table_key_and_value(tmp_path, edit, pattern):
    path = _write(tmp_path, edit(MINIMAL))
    with pytest.raises((ValueError, TypeError), match=pattern) as info:
        load_satellite_params(path)
    assert str(path) in str(info.value)


PULSES = """
[disturbance]
constant_B = [0.0, 0.01, 0.0]
[[disturbance.pulses]]
torque_B = [0.0, 0.0, 2.5]
start = 31.25
duration = 0.5
[[disturbance.pulses]]
torque_B = [-1.0, 0.0, 0.0]
start = 40
duration = 1e-3
"""


def test_torque_pulses_toml_round_trip_and_torque(tmp_path):
    """[[disturbance.pulses]] loads into TorquePulse objects, equal to the same pulses built in Python; an override
    reaches a pulse's key; the torque is the pulses on at t (start included, end excluded)."""
    p = load_satellite_params(_write(tmp_path, MINIMAL + PULSES))
    d = Disturbance(constant_B=(0.0, 0.01, 0.0), pulses=[TorquePulse((0.0, 0.0, 2.5), 31.25, 0.5),
                                                         TorquePulse((-1, 0, 0), 40, 0.001)])
    assert p.disturbance == d and isinstance(d.pulses, tuple) and d.pulses[1].torque_B == (-1.0, 0.0, 0.0)
    assert Disturbance().pulses == () and not d.is_constant
    moved = load_satellite_params(_write(tmp_path, MINIMAL + PULSES), ["disturbance.pulses[1].start = 50.0"])
    assert moved.disturbance.pulses[1] == TorquePulse((-1.0, 0.0, 0.0), 50.0, 0.001)
    for t, tau in ((31.2499, (0, 0.01, 0)), (31.25, (0, 0.01, 2.5)), (31.7499, (0, 0.01, 2.5)), (31.75, (0, 0.01, 0)),
                   (40.0005, (-1, 0.01, 0))):
        assert np.array_equal(d.torque_B(t), tau), t
        assert np.array_equal(Satellite(p).disturbance_torque_B(t), tau), t


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no_such.toml"):
        load_satellite_params("no_such.toml")


def test_params_are_frozen_and_replaceable():
    p = load_satellite_params(DEFAULT_TOML)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.hub.mass = 1.0  # type: ignore[misc]
    heavier = dataclasses.replace(p, hub=Hub(1000.0, p.hub.inertia_B))
    assert heavier.total_mass == 1100.0
    with pytest.raises(ValueError, match="hub.mass must be > 0, got -1"):
        dataclasses.replace(p.hub, mass=-1)


def test_sat_model_imports_no_controller_scenario_or_recording_code():
    import subprocess
    import sys

    code = (
        "import sys, sat_model, sat_model.satellite, sat_model.attitude; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'pptc', 'scenarios', 'rerun'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
