"""Physics of the MuJoCo satellite: invariants, analytic solutions, modal frequencies, torque frame."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import scipy.linalg

from sat_model import (
    Disturbance,
    Gyro,
    Hub,
    IdealTorque,
    PhysicsOptions,
    Satellite,
    SatelliteBatch,
    SatelliteParams,
    Sensors,
    SimulationDiverged,
    StarTracker,
    TorquePulse,
)
from sat_model.attitude import mrp_to_dcm, quat_to_dcm, quat_to_mrp
from tests.spacecraft import DEFAULT, DEFAULT_IDEAL, pyramid_wheel_spacecraft

RK4 = PhysicsOptions("RK4", 1e-3)


def _undamped(p: SatelliteParams) -> SatelliteParams:
    return dataclasses.replace(p, panels=tuple(dataclasses.replace(q, damping=0.0) for q in p.panels))


def _tumbling(sat: Satellite) -> None:
    sat.reset(
        omega_BN_B=(0.05, -0.03, 0.08),
        sigma_BN=(0.1, -0.2, 0.3),
        panel_angle=(0.01, -0.02),
        panel_rate=(0.02, 0.01),
    )


def _rigid(inertia, limit=100.0) -> SatelliteParams:
    return SatelliteParams(hub=Hub(100.0, inertia), actuator=IdealTorque((limit, limit, limit)))


# ----------------------------------------------------------------------------------------------------------
# invariants


def test_angular_momentum_conserved_over_100_s():
    sat = Satellite(DEFAULT, options=RK4)
    _tumbling(sat)
    H0 = sat.H_N
    worst = 0.0
    for _ in range(100):
        sat.step(1000)
        worst = max(worst, np.linalg.norm(sat.H_N - H0) / np.linalg.norm(H0))
    assert worst < 1e-9, worst
    assert np.abs(sat.panel_angle).max() > 1e-5  # panels still moving (damped but not dead)


def test_undamped_energy_conserved_over_100_s():
    sat = Satellite(_undamped(DEFAULT), options=RK4)
    _tumbling(sat)
    E0 = sat.energy
    worst = 0.0
    for _ in range(100):
        sat.step(1000)
        worst = max(worst, abs(sat.energy / E0 - 1.0))
    assert worst < 1e-8, worst


def test_damped_energy_never_increases():
    sat = Satellite(DEFAULT, options=RK4)
    _tumbling(sat)
    energies = [sat.energy]
    for _ in range(20000):
        sat.step(1)
        energies.append(sat.energy)
    e = np.array(energies)
    assert np.max(np.diff(e)) <= 1e-13 * e[0]
    assert e[-1] < e[0] * (1 - 1e-4)  # and it did dissipate


def test_energy_and_momentum_getters_match_body_sums():
    """H_N (about the system CM) and kinetic energy against sums over MuJoCo's bodies."""
    sat = Satellite(DEFAULT, options=RK4)
    _tumbling(sat)
    sat.step(1234)
    m, d = sat.model, sat.data
    mujoco.mj_forward(m, d)
    masses, pos, vel, H_spin, T = [], [], [], np.zeros(3), 0.0
    for b in range(1, m.nbody):
        v6 = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v6, 0)  # [rot, lin] at the CM, world
        R = d.ximat[b].reshape(3, 3)
        I_N = R @ np.diag(m.body_inertia[b]) @ R.T
        H_spin += I_N @ v6[:3]
        T += 0.5 * m.body_mass[b] * v6[3:] @ v6[3:] + 0.5 * v6[:3] @ I_N @ v6[:3]
        masses.append(m.body_mass[b])
        pos.append(d.xipos[b].copy())
        vel.append(v6[3:].copy())
    masses, pos, vel = np.array(masses), np.array(pos), np.array(vel)
    rc = masses @ pos / masses.sum()
    vc = masses @ vel / masses.sum()
    H = H_spin + np.sum(masses[:, None] * np.cross(pos - rc, vel - vc), axis=0)
    assert np.allclose(sat.r_CN_N, rc, atol=1e-12)
    assert np.allclose(sat.H_N, H, rtol=1e-12, atol=1e-12)
    assert np.isclose(sat.kinetic_energy, T, rtol=1e-12)
    assert np.isclose(sat.potential_energy, 0.5 * 6740.0 * np.sum(sat.panel_angle**2))


# ----------------------------------------------------------------------------------------------------------
# analytic solutions


def test_axisymmetric_rigid_body_matches_torque_free_precession():
    It, Ia = 300.0, 500.0
    sat = Satellite(_rigid((It, It, Ia)), options=RK4)
    w0 = np.array([0.2, 0.0, 0.5])
    sigma0 = np.array([0.1, 0.2, -0.1])
    sat.reset(sigma_BN=sigma0, omega_BN_B=w0)
    C0_NB = mrp_to_dcm(sigma0).T
    lam = (Ia - It) / It * w0[2]
    H_B0 = np.array([It * w0[0], 0.0, Ia * w0[2]])
    H = np.linalg.norm(H_B0)
    h_N = C0_NB @ H_B0 / H
    phi_dot, psi_dot = H / It, -lam

    def rot(axis, angle):
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k

    worst_w = worst_att = 0.0
    for k in range(1, 21):
        sat.step(1000)
        t = float(k)
        w_exact = np.array([w0[0] * np.cos(lam * t), w0[0] * np.sin(lam * t), w0[2]])
        # [NB](t) = R_h(phi_dot t) [NB](0) R_b3(psi_dot t): precession about H, spin about b3.
        C_NB = rot(h_N, phi_dot * t) @ C0_NB @ rot(np.array([0, 0, 1.0]), psi_dot * t)
        dC = quat_to_dcm(sat.q_BN) @ C_NB
        worst_att = max(worst_att, np.arccos(np.clip((np.trace(dC) - 1) / 2, -1, 1)))
        worst_w = max(worst_w, np.abs(sat.omega_BN_B - w_exact).max())
    assert worst_w < 1e-10, worst_w
    assert worst_att < 1e-7, worst_att  # arccos floor ~3e-8


def test_torque_acts_in_the_body_frame():
    """Hub turned 90 deg about N x: a body-z torque spins it about body z, i.e. about N -y."""
    J = (400.0, 500.0, 600.0)
    sat = Satellite(_rigid(J), options=RK4)
    sigma = np.tan(np.pi / 8) * np.array([1.0, 0.0, 0.0])
    sat.reset(sigma_BN=sigma)
    assert np.allclose(sat.dcm_BN.T @ [0, 0, 1], [0, -1, 0])
    sat.set_torque((0.0, 0.0, 6.0))
    sat.step(2000)
    assert np.allclose(sat.omega_BN_B, [0.0, 0.0, 6.0 * 2.0 / J[2]], atol=1e-14)
    assert np.allclose(sat.H_N, [0.0, -12.0, 0.0], atol=1e-10)


def test_generalized_force_is_a_body_frame_couple_while_tumbling():
    """dH_N/dt = [NB] tau_B at every step for the flexible tumbling spacecraft (qfrc_applied frame)."""
    sat = Satellite(DEFAULT, options=RK4)
    _tumbling(sat)
    tau = np.array([3.0, -2.0, 5.0])
    sat.set_torque(tau)
    H0 = sat.H_N
    C = [sat.dcm_BN]
    for _ in range(3000):
        sat.step(1)
        C.append(sat.dcm_BN)
    C = np.array(C)
    # Simpson's rule over the 3000 steps (a smooth integrand: error ~1e-12 here).
    w = np.ones(len(C))
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    impulse_N = (sat.timestep / 3.0) * np.einsum("k,kji,j->i", w, C, tau)
    assert np.allclose(sat.H_N - H0, impulse_N, rtol=0, atol=1e-9 * np.linalg.norm(impulse_N))
    # A world-frame torque would differ by far more than that tolerance.
    assert np.linalg.norm(impulse_N - tau * 3.0) > 1e-2


def test_torque_saturates_per_axis():
    sat = Satellite(DEFAULT)
    sat.set_torque((100.0, -5.0, -60.0))
    assert np.array_equal(sat.torque_B, [40.0, -5.0, -40.0])
    with pytest.raises(ValueError, match="tau_B must broadcast to shape"):
        sat.set_torque((1.0, 2.0))
    with pytest.raises(ValueError, match="tau_B must be finite"):
        sat.set_torque((1.0, np.nan, 0.0))


def test_harmonic_disturbance_with_midpoint_hold():
    a, f, ph = 2.0, 1.3, 0.4
    p = dataclasses.replace(
        _rigid((400.0, 500.0, 600.0)),
        disturbance=Disturbance((0.0, 0.5, 0.0), (0.0, 0.0, a), f, (0.0, 0.0, ph)),
    )
    sat = Satellite(p, options=RK4)
    sat.step(5000)
    t = 5.0
    wz = a / (f * 600.0) * (np.cos(ph) - np.cos(f * t + ph))
    assert np.isclose(sat.omega_BN_B[2], wz, rtol=1e-6)
    assert np.allclose(sat.disturbance_torque_B(t), [0.0, 0.5, a * np.sin(f * t + ph)])


def test_torque_pulses_change_the_momentum_by_torque_times_duration_at_the_midpoints():
    """Two rigid spacecraft at rest in one batch, no other torque: one pulse about z on the first, two overlapping
    pulses about x on the second (the batch pads the first's pulse list). About a principal axis the torque keeps
    its direction in N, so H_N changes by exactly Σ τ·d; step by step, a physics step [t, t + h] gets a pulse's
    torque iff its midpoint t + h/2 is in [start, start + duration) (the starts fall between steps)."""
    h, J = 1e-3, (400.0, 500.0, 600.0)
    pulses = ((TorquePulse((0.0, 0.0, 3.0), 0.1004, 0.25),),
              (TorquePulse((1.5, 0.0, 0.0), 0.0502, 0.1), TorquePulse((-0.4, 0.0, 0.0), 0.1, 0.3)))
    params = [dataclasses.replace(_rigid(J), disturbance=Disturbance(pulses=p)) for p in pulses]
    batch = SatelliteBatch(params, options=PhysicsOptions("RK4", h))
    assert batch.applies_per_step
    H = [batch.H_N.copy()]
    for _ in range(500):
        batch.step(1)
        H.append(batch.H_N.copy())
    H = np.array(H)  # (501, 2, 3): H_N at t = k h
    assert np.array_equal(H[0], np.zeros((2, 3)))
    mid = (np.arange(500) + 0.5) * h
    for j, ps in enumerate(pulses):
        expected = sum(np.outer((p.start <= mid) & (mid < p.end), p.torque_B) for p in ps) * h  # per step
        assert np.allclose(np.diff(H[:, j], axis=0), expected, rtol=0, atol=1e-12)
        total = sum(np.asarray(p.torque_B) * p.duration for p in ps)
        assert np.allclose(H[-1, j], total, rtol=1e-12, atol=1e-13), (H[-1, j], total)
        first = min(p.start for p in ps)
        assert np.all(H[: int(first / h) + 1, j] == 0.0)  # nothing before the first start
    assert np.isclose(batch.omega_BN_B[0, 2], 3.0 * 0.25 / J[2], rtol=1e-12)
    assert np.isclose(batch.omega_BN_B[1, 0], (0.15 - 0.12) / J[0], rtol=1e-12)


def test_a_torque_pulse_on_the_flexible_spacecraft_changes_h_n_by_its_inertial_impulse():
    """The default spacecraft (panels free), a pulse in a general body direction: H_N about the system centre of
    mass changes by ∫ [NB] τ dt over the pulse (the trapezoid of [NB] at the steps' ends, an O(h²) estimate of
    the midpoint's), and by nothing outside it."""
    tau, h = np.array([2.0, -1.0, 3.0]), 1e-3
    pulse = TorquePulse(tuple(tau), 0.2003, 1.0)
    sat = Satellite(dataclasses.replace(DEFAULT_IDEAL, disturbance=Disturbance(pulses=(pulse,))),
                    options=PhysicsOptions("RK4", h))
    H0, impulse = sat.H_N.copy(), np.zeros(3)
    for k in range(1500):
        q0 = sat.q_BN
        sat.step(1)
        if pulse.active((k + 0.5) * h):
            impulse += 0.5 * (quat_to_dcm(q0) + quat_to_dcm(sat.q_BN)).T @ tau * h
        else:
            assert np.allclose(sat.H_N, H0 + impulse, rtol=0, atol=1e-9)
    assert np.linalg.norm(impulse - tau) > 1e-4  # the hub turns during the pulse: not just τ·d
    assert np.allclose(sat.H_N - H0, impulse, rtol=0, atol=1e-9)


# ----------------------------------------------------------------------------------------------------------
# modal frequencies


def _rate_zero_crossing_frequency(sat: Satellite, panel_angle, t_total: float = 10.0) -> float:
    """Angular frequency from zero crossings of the first panel's rate (one mode excited)."""
    sat.reset(panel_angle=panel_angle)
    n = round(t_total / sat.timestep)
    r = np.empty(n + 1)
    r[0] = sat.panel_rate[0]
    for k in range(n):
        sat.step(1)
        r[k + 1] = sat.panel_rate[0]
    t = np.arange(n + 1) * sat.timestep
    i = np.nonzero(np.sign(r[1:]) != np.sign(r[:-1]))[0]
    i = i[i > 0]  # the rate starts at exactly zero
    tz = t[i] - r[i] * (t[i + 1] - t[i]) / (r[i + 1] - r[i])
    assert len(tz) >= 10
    return np.pi / np.mean(np.diff(tz))


def test_clamped_panel_frequency():
    """A panel on a (nearly) immovable hub oscillates at sqrt(k / (I_s2 + m d^2))."""
    panel = dataclasses.replace(DEFAULT.panels[0], damping=0.0)
    p = SatelliteParams(hub=Hub(1e9, (1e9, 1e9, 1e9)), actuator=IdealTorque((1, 1, 1)), panels=(panel,))
    w_meas = _rate_zero_crossing_frequency(Satellite(p, options=RK4), (1e-4,))
    w_expected = np.sqrt(panel.stiffness / (panel.inertia_S[1][1] + panel.mass * panel.cm_distance**2))
    assert abs(w_meas / w_expected - 1) < 1e-3
    assert abs(w_meas / w_expected - 1) < 1e-6  # what we actually get


def _planar_linear_model(p: SatelliteParams) -> tuple[np.ndarray, np.ndarray]:
    """Linear mass and stiffness matrices of the default spacecraft in its plane.

    Coordinates (x, y, psi, theta_1, theta_2): hub CM translation, hub rotation about z, hinge
    angles about +z. A panel CM at p = h + rho moves with velocity
    (x_dot, y_dot) + psi_dot z × p + theta_dot z × rho and spins at psi_dot + theta_dot.
    """
    mh, Jz = p.hub.mass, p.hub.inertia_B[2][2]
    M = np.diag([mh, mh, Jz, 0.0, 0.0])
    K = np.zeros((5, 5))

    def zx(a):
        return np.array([-a[1], a[0]])

    for i, q in enumerate(p.panels):
        assert q.hinge_axis_B == (0.0, 0.0, 1.0)
        rho = q.cm_distance * np.array(q.cm_direction_B[:2])
        pos = np.array(q.hinge_point_B[:2]) + rho
        V = np.zeros((2, 5))
        V[:, 0], V[:, 1], V[:, 2], V[:, 3 + i] = (1, 0), (0, 1), zx(pos), zx(rho)
        W = np.zeros(5)
        W[2] = W[3 + i] = 1.0
        M += q.mass * V.T @ V + q.inertia_S[1][1] * np.outer(W, W)
        K[3 + i, 3 + i] = q.stiffness
    return M, K


def _linear_frequencies(p: SatelliteParams) -> np.ndarray:
    M, K = _planar_linear_model(p)
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(w2[w2 > 1e-9 * w2.max()])


def test_linear_model_closed_forms():
    """The 5-dof eigenvalues equal the two closed forms (rotation-coupled, translation-coupled)."""
    q = DEFAULT.panels[0]
    m, d, I2, k, r = q.mass, q.cm_distance, q.inertia_S[1][1], q.stiffness, 1.0 + q.cm_distance
    Jz, M_tot = DEFAULT.hub.inertia_B[2][2], DEFAULT.total_mass
    # Symmetric panels (theta_1 = theta_2) with hub rotation psi.
    w_rot = np.sqrt(2 * k / (2 * (I2 + m * d**2) - (2 * (I2 + m * r * d)) ** 2 / (Jz + 2 * (I2 + m * r**2))))
    # Antisymmetric panels (theta_1 = -theta_2) with hub translation x.
    w_tr = np.sqrt(2 * k / (2 * (I2 + m * d**2) - (2 * m * d) ** 2 / M_tot))
    assert np.allclose(_linear_frequencies(DEFAULT), sorted([w_rot, w_tr]), rtol=1e-12)
    assert np.isclose(w_rot, 8.12708, rtol=1e-5) and np.isclose(w_tr, 5.26493, rtol=1e-5)


def test_free_free_frequencies_from_mujoco_linearisation():
    """mjd_transitionFD of the (semi-implicit Euler) model: discrete eigenvalues e^{±iθ} of each
    undamped mode satisfy ω = (2/h) sin(θ/2) exactly for that integrator."""
    p = _undamped(DEFAULT)
    sat = Satellite(p, options=PhysicsOptions("Euler", 1e-3))
    m, d = sat.model, sat.data
    mujoco.mj_forward(m, d)
    A = np.zeros((2 * m.nv, 2 * m.nv))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, A, None, None, None)
    theta = np.abs(np.angle(np.linalg.eigvals(A)))
    w = np.unique(np.round((2 / m.opt.timestep) * np.sin(theta / 2), 6))
    w = w[w > 1e-3]
    expected = _linear_frequencies(p)
    assert len(w) == len(expected) == 2
    assert np.allclose(w, expected, rtol=1e-3)
    assert np.allclose(w, expected, rtol=1e-5)  # what we actually get


def test_free_free_frequencies_in_time_domain():
    """RK4 runs started in one mode's shape: symmetric panels (hub rotation), antisymmetric (translation)."""
    p = _undamped(DEFAULT)
    sat = Satellite(p, options=RK4)
    w_lin = _linear_frequencies(p)  # ascending: translation-coupled, rotation-coupled
    w_rot = _rate_zero_crossing_frequency(sat, (1e-4, 1e-4))
    w_tr = _rate_zero_crossing_frequency(sat, (1e-4, -1e-4))
    assert abs(w_rot / w_lin[1] - 1) < 1e-3
    assert abs(w_tr / w_lin[0] - 1) < 1e-3
    assert abs(w_rot / w_lin[1] - 1) < 1e-6 and abs(w_tr / w_lin[0] - 1) < 1e-6


def test_positive_hinge_angle_is_right_handed_about_the_hinge_axis():
    sat = Satellite(DEFAULT)
    sat.reset(panel_angle=(0.1, 0.1))
    mujoco.mj_forward(sat.model, sat.data)
    for q in DEFAULT.panels:
        b = mujoco.mj_name2id(sat.model, mujoco.mjtObj.mjOBJ_BODY, "sat0/" + q.name)
        s1 = np.array(q.cm_direction_B)
        s3 = np.cross(s1, q.hinge_axis_B)
        expected = np.array(q.hinge_point_B) + q.cm_distance * (np.cos(0.1) * s1 - np.sin(0.1) * s3)
        assert np.allclose(sat.data.xipos[b], expected, atol=1e-14)
    # For the +y panel about +z: the centre of mass swings towards -x.
    assert sat.data.xipos[2][0] < 0


# ----------------------------------------------------------------------------------------------------------
# reaction wheels


def test_reaction_wheels_conserve_momentum_and_produce_the_commanded_torque():
    sat = Satellite(pyramid_wheel_spacecraft(), options=RK4)
    sat.reset(omega_BN_B=(0.01, -0.02, 0.005))
    H0 = sat.H_N
    tau = np.array([0.2, -0.1, 0.3])
    sat.set_torque(tau)
    assert np.allclose(sat.torque_B, tau)
    u = sat.wheel_torque
    assert np.allclose(-sat.params.actuator.axes_B @ u, tau)
    for _ in range(20):
        sat.step(1000)
        assert np.linalg.norm(sat.H_N - H0) < 1e-9 * np.linalg.norm(H0)
    # Wheel momentum is physical: the wheels' spin grew by about u t / J_s.
    assert np.allclose(sat.wheel_speed, u * 20.0 / 0.1, rtol=0.02)


def test_wheel_torque_and_speed_limits():
    sat = Satellite(pyramid_wheel_spacecraft(speed_limit=50.0), options=RK4)
    sat.set_wheel_torque((1.0, -1.0, 0.2, 0.0))
    assert np.array_equal(sat.wheel_torque, [0.5, -0.5, 0.2, 0.0])
    sat.step(15000)  # 15 s: wheels 0, 1 would reach 75 rad/s without the limit
    speed = sat.wheel_speed
    assert np.all(np.abs(speed[:2]) <= 50.0 + 0.5 * 1e-3 / 0.1 + 1e-9)
    assert np.all(np.abs(speed[:2]) >= 49.9)
    assert np.array_equal(sat.wheel_torque[:2], [0.0, 0.0])
    sat.set_wheel_torque((-0.5, 0.5, 0.0, 0.0))  # braking is always allowed
    sat.step(1)
    assert np.array_equal(sat.wheel_torque[:2], [-0.5, 0.5])
    with pytest.raises(ValueError, match="wheel_speed must be within the wheel speed limits"):
        sat.reset(wheel_speed=(60.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="set_wheel_torque needs reaction-wheel satellites"):
        Satellite(DEFAULT).set_wheel_torque((0.1,))


# ----------------------------------------------------------------------------------------------------------
# sensors, batches, failures


def test_noise_free_sensors_equal_truth_and_mujoco_sensors():
    sat = Satellite(DEFAULT_IDEAL, options=RK4)
    _tumbling(sat)
    sat.step(777)
    r = sat.read_sensors(0.1)  # sample 0: the star tracker's acquisition, the gyro's instantaneous rate
    assert np.allclose(r.q_BN * np.sign(r.q_BN[0]), sat.q_BN * np.sign(sat.q_BN[0]), atol=1e-15)
    assert np.array_equal(r.omega_BN_B, sat.omega_BN_B) and r.star_tracker_time == 0.0
    mujoco.mj_forward(sat.model, sat.data)

    def sensor(name):
        i = mujoco.mj_name2id(sat.model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        a, n = sat.model.sensor_adr[i], sat.model.sensor_dim[i]
        return sat.data.sensordata[a : a + n]

    q_mj = sensor("sat0/star_tracker")
    assert np.allclose(q_mj * np.sign(q_mj[0]), r.q_BN * np.sign(r.q_BN[0]), atol=1e-15)
    assert np.allclose(sensor("sat0/gyro"), r.omega_BN_B, atol=1e-15)
    assert np.allclose(sensor("sat0/panel_pos_y/angle"), sat.panel_angle[0])
    assert np.allclose(sensor("sat0/panel_neg_y/rate"), sat.panel_rate[1])
    assert np.allclose(r.sigma_BN, sat.sigma_BN)


def test_sensor_noise_and_bias_are_seeded():
    """At rest: the gyro scatters by σ_v/√Δt about its bias (fixed part + the satellite's draw); the star tracker
    by its 1σ about each axis; a reset re-seeds both and draws the same initial bias."""
    st = StarTracker(cross_boresight_std=1e-4, about_boresight_std=1e-4, period=0.01)
    sens = Sensors(st, Gyro(angle_random_walk=1e-4, bias_B=(1e-2, 0.0, -1e-2), initial_bias_max=1e-3), seed=7)
    p = dataclasses.replace(_rigid((400.0, 500.0, 600.0)), sensors=sens)
    sat = Satellite(p)
    sat.reset()
    reads = [sat.read_sensors(0.01) for _ in range(2000)]
    drawn = sat.batch.sensors.initial_bias[0] - (1e-2, 0.0, -1e-2)
    assert np.all(np.abs(drawn) <= 1e-3) and np.all(drawn != 0.0)
    dw = np.array([r.omega_BN_B for r in reads])
    assert np.allclose(dw.mean(axis=0), sat.batch.sensors.initial_bias[0], atol=1e-4)
    assert np.allclose(dw.std(axis=0), 1e-4 / np.sqrt(0.01), rtol=0.1)
    err = np.array([quat_to_mrp(r.q_BN) for r in reads]) - sat.sigma_BN
    assert np.allclose(4 * err.std(axis=0), 1e-4, rtol=0.1)  # small angles: phi ≈ 4 sigma
    sat.reset()
    again = sat.read_sensors(0.01)
    assert np.array_equal(again.omega_BN_B, reads[0].omega_BN_B)  # reset re-seeds


def test_batch_matches_single_satellites():
    heavier = dataclasses.replace(DEFAULT, hub=Hub(900.0, DEFAULT.hub.inertia_B))
    plist = [DEFAULT, heavier, DEFAULT]
    w0 = np.array([[0.01, 0.02, 0.03], [0.0, 0.0, 0.05], [-0.02, 0.01, 0.0]])
    tau = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 10.0], [0.0, -3.0, 2.0]])
    batch = SatelliteBatch(plist, options=RK4)
    batch.reset(omega_BN_B=w0)
    batch.set_torque(tau)
    batch.step(2000)
    assert batch.n == 3 and batch.q_BN.shape == (3, 4) and batch.panel_angle.shape == (3, 2)
    assert batch.H_N.shape == (3, 3) and batch.energy.shape == (3,) and batch.wheel_speed.shape == (3, 0)
    for i, p in enumerate(plist):
        one = Satellite(p, options=RK4)
        one.reset(omega_BN_B=w0[i])
        one.set_torque(tau[i])
        one.step(2000)
        assert np.allclose(batch.q_BN[i], one.q_BN, rtol=0, atol=1e-13)
        assert np.allclose(batch.omega_BN_B[i], one.omega_BN_B, rtol=0, atol=1e-13)
        assert np.allclose(batch.panel_angle[i], one.panel_angle, rtol=0, atol=1e-13)
        assert np.allclose(batch.H_N[i], one.H_N, rtol=1e-12, atol=1e-12)
        assert np.isclose(batch.energy[i], one.energy, rtol=1e-12)
    copies = SatelliteBatch.copies(DEFAULT, 4)
    assert copies.n == 4 and copies.sigma_BN.shape == (4, 3)
    with pytest.raises(ValueError, match="share one layout"):
        SatelliteBatch([DEFAULT, pyramid_wheel_spacecraft()])
    with pytest.raises(ValueError, match="n must be an integer >= 1, got 0"):
        SatelliteBatch.copies(DEFAULT, 0)


def test_divergence_is_reported_not_silently_reset():
    p = SatelliteParams(hub=Hub(1e-6, (1e-9, 1e-9, 1e-9)), actuator=IdealTorque((1e300, 1e300, 1e300)))
    sat = Satellite(p, options=PhysicsOptions("Euler", 1e-3))
    sat.set_torque((1e300, 1e300, 0.0))
    with pytest.raises(SimulationDiverged, match="bad state or acceleration"):
        sat.step(10)


def test_step_argument_and_reset_shapes():
    sat = Satellite(DEFAULT)
    with pytest.raises(ValueError, match="n must be an integer >= 0, got -1"):
        sat.step(-1)
    with pytest.raises(ValueError, match=r"panel_angle must broadcast to shape \(1, 2\)"):
        sat.reset(panel_angle=(0.1, 0.2, 0.3))
    sat.step(0)
    assert sat.time == 0.0
    sat.reset(sigma_BN=(0.0, 0.0, 0.5))
    assert np.allclose(sat.sigma_BN, (0.0, 0.0, 0.5))
    assert np.array_equal(sat.panel_angle, [0.0, 0.0])


@pytest.mark.parametrize("integrator", ["implicitfast", "implicit", "Euler"])
def test_other_integrators_run_and_stay_close(integrator):
    ref = Satellite(DEFAULT, options=RK4)
    other = Satellite(DEFAULT, options=PhysicsOptions(integrator, 1e-3))
    for s in (ref, other):
        _tumbling(s)
        s.set_torque((0.0, 0.0, 10.0))
        s.step(2000)
    assert np.abs(other.sigma_BN - ref.sigma_BN).max() < 1e-3
