"""Generated MJCF: loads, names every element, carries the parameters exactly."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from sat_model import (
    Hub,
    IdealTorque,
    PhysicsOptions,
    ReactionWheels,
    Satellite,
    SatelliteBatch,
    SatelliteParams,
    build_mjcf,
    write_mjcf,
)
from sat_model.attitude import quat_to_dcm
from tests.spacecraft import DEFAULT, DEFAULT_TOML

RW = ReactionWheels.orthogonal(
    mass=4.0, spin_inertia=0.08, transverse_inertia=0.05, torque_limit=0.3, speed_limit=500.0, offset=0.4
)
DEFAULT_RW = dataclasses.replace(DEFAULT, actuator=RW)

OBJ = mujoco.mjtObj


def _names(m: mujoco.MjModel, kind, count: int) -> list[str]:
    return [mujoco.mj_id2name(m, kind, i) for i in range(count)]


def _inertia_matrix(m: mujoco.MjModel, b: int) -> np.ndarray:
    """Body inertia about its CM in the body frame, from MuJoCo's principal form."""
    R = quat_to_dcm(m.body_iquat[b]).T  # inertial frame -> body frame
    return R @ np.diag(m.body_inertia[b]) @ R.T


def test_default_model_loads_and_names_every_element():
    m = mujoco.MjModel.from_xml_string(build_mjcf(DEFAULT_RW, torque_actuators=True))
    assert _names(m, OBJ.mjOBJ_BODY, m.nbody) == [
        "world",
        "sat0/hub",
        "sat0/panel_pos_y",
        "sat0/panel_neg_y",
        "sat0/wheel0",
        "sat0/wheel1",
        "sat0/wheel2",
    ]
    assert _names(m, OBJ.mjOBJ_JOINT, m.njnt) == [
        "sat0/hub/free",
        "sat0/panel_pos_y/hinge",
        "sat0/panel_neg_y/hinge",
        "sat0/wheel0/spin",
        "sat0/wheel1/spin",
        "sat0/wheel2/spin",
    ]
    assert _names(m, OBJ.mjOBJ_ACTUATOR, m.nu) == [
        "sat0/wheel0/motor",
        "sat0/wheel1/motor",
        "sat0/wheel2/motor",
    ]
    assert _names(m, OBJ.mjOBJ_SENSOR, m.nsensor) == [
        "sat0/star_tracker",
        "sat0/gyro",
        "sat0/panel_pos_y/angle",
        "sat0/panel_pos_y/rate",
        "sat0/panel_neg_y/angle",
        "sat0/panel_neg_y/rate",
        "sat0/wheel0/speed",
        "sat0/wheel1/speed",
        "sat0/wheel2/speed",
    ]
    assert _names(m, OBJ.mjOBJ_SITE, m.nsite) == ["sat0/imu"]
    assert all(_names(m, OBJ.mjOBJ_GEOM, m.ngeom))
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert list(m.jnt_type[1:]) == [mujoco.mjtJoint.mjJNT_HINGE] * 5


def test_options_zero_gravity_no_contacts():
    for integ, enum in (
        ("RK4", mujoco.mjtIntegrator.mjINT_RK4),
        ("implicitfast", mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
        ("Euler", mujoco.mjtIntegrator.mjINT_EULER),
        ("implicit", mujoco.mjtIntegrator.mjINT_IMPLICIT),
    ):
        m = mujoco.MjModel.from_xml_string(build_mjcf(DEFAULT, options=PhysicsOptions(integ, 0.0025)))
        assert m.opt.integrator == enum and m.opt.timestep == 0.0025
        assert np.array_equal(m.opt.gravity, [0.0, 0.0, 0.0])
        assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
        assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY
        assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert PhysicsOptions() == PhysicsOptions("RK4", 1e-3)


def test_explicit_inertials_carry_the_parameters():
    sat = Satellite(DEFAULT_RW)
    m = sat.model
    hub = mujoco.mj_name2id(m, OBJ.mjOBJ_BODY, "sat0/hub")
    assert m.body_mass[hub] == 750.0
    assert np.allclose(_inertia_matrix(m, hub), DEFAULT.hub.inertia_B, rtol=0, atol=1e-12)
    assert np.allclose(m.body_ipos[hub], 0.0)
    for q in DEFAULT.panels:
        b = mujoco.mj_name2id(m, OBJ.mjOBJ_BODY, "sat0/" + q.name)
        j = mujoco.mj_name2id(m, OBJ.mjOBJ_JOINT, f"sat0/{q.name}/hinge")
        assert m.body_mass[b] == q.mass
        assert np.allclose(m.body_pos[b], q.hinge_point_B)
        C_BS = quat_to_dcm(m.body_quat[b]).T  # panel frame -> hub frame
        assert np.allclose(C_BS, q.dcm_BS, atol=1e-15)
        assert np.allclose(C_BS @ m.body_ipos[b], q.cm_distance * np.array(q.cm_direction_B))
        assert np.allclose(_inertia_matrix(m, b), q.inertia_S, atol=1e-12)
        assert np.allclose(C_BS @ m.jnt_axis[j], q.hinge_axis_B)
        assert m.jnt_stiffness[j] == q.stiffness and m.dof_damping[m.jnt_dofadr[j]] == q.damping
        assert m.qpos_spring[m.jnt_qposadr[j]] == 0.0
    for w in RW.wheels:
        b = mujoco.mj_name2id(m, OBJ.mjOBJ_BODY, "sat0/" + w.name)
        j = mujoco.mj_name2id(m, OBJ.mjOBJ_JOINT, f"sat0/{w.name}/spin")
        C = quat_to_dcm(m.body_quat[b]).T
        assert np.allclose(C @ m.jnt_axis[j], w.spin_axis_B, atol=1e-15)
        assert np.allclose(m.body_pos[b], w.position_B)
        g = np.array(w.spin_axis_B)
        I_hub_axes = 0.08 * np.outer(g, g) + 0.05 * (np.eye(3) - np.outer(g, g))
        assert np.allclose(C @ _inertia_matrix(m, b) @ C.T, I_hub_axes, atol=1e-12)
        a = mujoco.mj_name2id(m, OBJ.mjOBJ_ACTUATOR, f"sat0/{w.name}/motor")
        assert np.allclose(m.actuator_ctrlrange[a], [-0.3, 0.3]) and m.actuator_ctrllimited[a]
    assert np.isclose(sum(m.body_mass), DEFAULT_RW.total_mass)


def test_written_file_loads(tmp_path):
    path = write_mjcf(tmp_path / "sub" / "sat.xml", DEFAULT, options=PhysicsOptions("implicitfast", 0.002))
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nbody == 4 and m.opt.timestep == 0.002
    sat = Satellite(DEFAULT)
    again = mujoco.MjModel.from_xml_path(str(sat.write_mjcf(tmp_path / "s.xml")))
    assert again.nq == sat.model.nq


def test_many_satellites_are_independent_named_trees():
    batch = SatelliteBatch.copies(DEFAULT, 5, spacing=15.0)
    m = batch.model
    assert m.nbody == 1 + 5 * 3 and m.nv == 5 * 8 and m.nq == 5 * 9
    for i in range(5):
        b = mujoco.mj_name2id(m, OBJ.mjOBJ_BODY, f"sat{i}/hub")
        assert m.body_parentid[b] == 0 and m.body_rootid[b] == b
        assert mujoco.mj_name2id(m, OBJ.mjOBJ_SENSOR, f"sat{i}/gyro") >= 0
    assert np.allclose(batch.r_BN_N[:, 0], 15.0 * np.arange(5))


def test_site_torque_actuators_match_generalized_forces():
    """The optional viewer actuators apply the same body torque as qfrc_applied (their frame check)."""
    m = mujoco.MjModel.from_xml_string(build_mjcf(DEFAULT, torque_actuators=True))
    d = mujoco.MjData(m)
    assert _names(m, OBJ.mjOBJ_ACTUATOR, m.nu) == ["sat0/torque_x", "sat0/torque_y", "sat0/torque_z"]
    sat = Satellite(DEFAULT)
    sigma0, w0, tau = (0.2, -0.1, 0.3), (0.02, 0.05, -0.03), np.array([4.0, -3.0, 7.0])
    sat.reset(sigma_BN=sigma0, omega_BN_B=w0)
    d.qpos[:] = sat.data.qpos
    d.qvel[:] = sat.data.qvel
    d.ctrl[:] = tau
    sat.set_torque(tau)
    mujoco.mj_step(m, d, 500)
    sat.step(500)
    assert np.allclose(d.qpos, sat.data.qpos, atol=1e-14)
    assert np.allclose(d.qvel, sat.data.qvel, atol=1e-13)


def test_bad_arguments():
    with pytest.raises(ValueError, match="at least one SatelliteParams"):
        build_mjcf([])
    with pytest.raises(TypeError, match=r"params\[0\] must be SatelliteParams"):
        build_mjcf([object()])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="options must be PhysicsOptions"):
        build_mjcf(DEFAULT, options="RK4")  # type: ignore[arg-type]


def test_full_hub_inertia_round_trips():
    J = ((900.0, 15.0, -20.0), (15.0, 800.0, 10.0), (-20.0, 10.0, 600.0))
    p = SatelliteParams(hub=Hub(750.0, J), actuator=IdealTorque((1, 1, 1)))
    m = mujoco.MjModel.from_xml_string(build_mjcf(p))
    assert np.allclose(_inertia_matrix(m, 1), J, rtol=0, atol=1e-11)


def test_command_line_writes_a_viewable_file(tmp_path, capsys):
    from sat_model.mjcf import main

    out = tmp_path / "sat.xml"
    assert main([str(DEFAULT_TOML), str(out), "--count", "2", "--integrator", "implicitfast"]) == 0
    assert "python -m mujoco.viewer --mjcf" in capsys.readouterr().out
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nbody == 7 and m.nu == 6 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
