"""The MuJoCo satellite against an independent model written by hand.

The reference is Kane's method for a free hub with hinged rigid bodies (panels; wheels are hinged
bodies with d = 0, no spring, axisymmetric inertia), in the hub frame B, with generalized speeds
u = (v_B, omega_BN_B, theta_dot): v_B is the hub centre-of-mass velocity in N written in B. It shares
no code with sat_model except the parameter dataclasses, and is integrated by scipy's DOP853 at
tight tolerance, piecewise between torque changes. This is the check users will repeat with an
independent flexible-spacecraft simulator: attitude agreement better than 1e-6 rad over 30 s at
RK4, 1 ms.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sat_model import (
    Hub,
    IdealTorque,
    Panel,
    PhysicsOptions,
    Satellite,
    SatelliteParams,
    load_satellite_params,
)
from tests.spacecraft import DEFAULT_TOML, pyramid_wheel_spacecraft


def _tilde(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Active rotation matrix (Rodrigues) by ``angle`` about unit ``axis``."""
    k = _tilde(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


class KaneReference:
    """Hand-written equations of motion of a free hub with hinged rigid bodies."""

    def __init__(self, params: SatelliteParams) -> None:
        self.m_hub = params.hub.mass
        self.J_hub = np.array(params.hub.inertia_B)
        # Each hinged body: hinge point h, axis g, CM offset d*s1 at zero angle, mass, inertia in B at
        # zero angle (about its CM), spring k, damper c.
        self.bodies = []
        for p in params.panels:
            c = np.column_stack(
                [p.cm_direction_B, p.hinge_axis_B, np.cross(p.cm_direction_B, p.hinge_axis_B)]
            )
            self.bodies.append(
                dict(
                    h=np.array(p.hinge_point_B),
                    g=np.array(p.hinge_axis_B),
                    rho0=p.cm_distance * np.array(p.cm_direction_B),
                    m=p.mass,
                    I0=c @ np.array(p.inertia_S) @ c.T,
                    k=p.stiffness,
                    c=p.damping,
                )
            )
        for w in params.wheels:
            g = np.array(w.spin_axis_B)
            self.bodies.append(
                dict(
                    h=np.array(w.position_B),
                    g=g,
                    rho0=np.zeros(3),
                    m=w.mass,
                    I0=w.spin_inertia * np.outer(g, g) + w.transverse_inertia * (np.eye(3) - np.outer(g, g)),
                    k=0.0,
                    c=0.0,
                )
            )
        self.nb = len(self.bodies)

    # state x = [r_N (3), q_BN (4), theta (nb), v_B (3), omega (3), theta_dot (nb)]
    def split(self, x: np.ndarray):
        nb = self.nb
        r, q, th = x[0:3], x[3:7], x[7 : 7 + nb]
        v, w, thd = x[7 + nb : 10 + nb], x[10 + nb : 13 + nb], x[13 + nb : 13 + 2 * nb]
        return r, q, th, v, w, thd

    def mass_and_rhs(self, x: np.ndarray, tau_B: np.ndarray, u_motor: np.ndarray):
        _, _, th, v, w, thd = self.split(x)
        nb = self.nb
        nu = 6 + nb
        M = np.zeros((nu, nu))
        rhs = np.zeros(nu)
        # Hub: partial velocities [I 0 0] and angular [0 I 0].
        M[0:3, 0:3] += self.m_hub * np.eye(3)
        M[3:6, 3:6] += self.J_hub
        rhs[0:3] -= self.m_hub * np.cross(w, v)  # a = v_dot + w x v
        rhs[3:6] -= np.cross(w, self.J_hub @ w)
        rhs[3:6] += tau_B
        for i, b in enumerate(self.bodies):
            R = _rot(b["g"], th[i])
            rho = R @ b["rho0"]
            I = R @ b["I0"] @ R.T
            g = b["g"]
            p = b["h"] + rho
            bi = np.cross(g, rho)  # d rho / d theta
            Vp = np.zeros((3, nu))
            Vp[:, 0:3] = np.eye(3)
            Vp[:, 3:6] = -_tilde(p)
            Vp[:, 6 + i] = bi
            Wp = np.zeros((3, nu))
            Wp[:, 3:6] = np.eye(3)
            Wp[:, 6 + i] = g
            V = v + np.cross(w, p) + thd[i] * bi
            Om = w + thd[i] * g
            # Velocity-dependent parts of the inertial accelerations (B-frame derivative + w x).
            a_r = np.cross(w, thd[i] * bi) + thd[i] ** 2 * np.cross(g, bi) + np.cross(w, V)
            al_r = thd[i] * np.cross(w, g)
            M += b["m"] * Vp.T @ Vp + Wp.T @ I @ Wp
            rhs -= b["m"] * Vp.T @ a_r + Wp.T @ (I @ al_r + np.cross(Om, I @ Om))
            rhs[6 + i] += -b["k"] * th[i] - b["c"] * thd[i] + u_motor[i]
        return M, rhs

    def deriv(self, t: float, x: np.ndarray, tau_B: np.ndarray, u_motor: np.ndarray) -> np.ndarray:
        _, q, _, v, w, thd = self.split(x)
        M, rhs = self.mass_and_rhs(x, tau_B, u_motor)
        udot = np.linalg.solve(M, rhs)
        q0, qv = q[0], q[1:]
        qdot = 0.5 * np.concatenate([[-qv @ w], q0 * w + np.cross(qv, w)])
        C_BN = (q0**2 - qv @ qv) * np.eye(3) + 2 * np.outer(qv, qv) - 2 * q0 * _tilde(qv)
        return np.concatenate([C_BN.T @ v, qdot, thd, udot])

    def initial_state(self, q_BN, omega_BN_B, theta, theta_dot) -> np.ndarray:
        return np.concatenate([np.zeros(3), q_BN, theta, np.zeros(3), omega_BN_B, theta_dot])

    def run(self, x0, segments, t_eval):
        """Integrate through ``segments`` = [(t_start, t_end, tau_B, u_motor), ...]."""
        out = []
        x = np.array(x0, dtype=float)
        for t0, t1, tau, u in segments:
            te = t_eval[(t_eval >= t0) & (t_eval <= t1)]
            sol = solve_ivp(
                self.deriv, (t0, t1), x, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=te, args=(tau, u)
            )
            assert sol.success, sol.message
            x = sol.y[:, -1] if sol.t[-1] == t1 else sol.sol(t1)
            out.append((sol.t, sol.y))
        ts = np.concatenate([o[0] for o in out])
        ys = np.concatenate([o[1] for o in out], axis=1)
        ts, idx = np.unique(ts, return_index=True)
        return ts, ys[:, idx].T

    def angular_momentum_N(self, x: np.ndarray) -> np.ndarray:
        """Total angular momentum about the system centre of mass, N frame."""
        _, q, th, v, w, thd = self.split(x)
        q0, qv = q[0], q[1:]
        C_BN = (q0**2 - qv @ qv) * np.eye(3) + 2 * np.outer(qv, qv) - 2 * q0 * _tilde(qv)
        ms, ps, Vs, Hs = [self.m_hub], [np.zeros(3)], [v], [self.J_hub @ w]
        for i, b in enumerate(self.bodies):
            R = _rot(b["g"], th[i])
            rho = R @ b["rho0"]
            p = b["h"] + rho
            ms.append(b["m"])
            ps.append(p)
            Vs.append(v + np.cross(w, p) + thd[i] * np.cross(b["g"], rho))
            Hs.append(R @ b["I0"] @ R.T @ (w + thd[i] * b["g"]))
        mt = sum(ms)
        pc = sum(m * p for m, p in zip(ms, ps, strict=True)) / mt
        vc = sum(m * V for m, V in zip(ms, Vs, strict=True)) / mt
        H = sum(Hs) + sum(m * np.cross(p - pc, V - vc) for m, p, V in zip(ms, ps, Vs, strict=True))
        return C_BN.T @ H


def _attitude_error(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Principal angle (rad) of the rotation between two quaternion series (N, 4)."""
    # Vector part of conj(q_a) ⊗ q_b; atan2 keeps full precision at tiny angles (arccos does not).
    a0, av = q_a[:, :1], q_a[:, 1:]
    b0, bv = q_b[:, :1], q_b[:, 1:]
    scalar = a0[:, 0] * b0[:, 0] + np.sum(av * bv, axis=-1)
    vec = a0 * bv - b0 * av - np.cross(av, bv)
    return 2.0 * np.arctan2(np.linalg.norm(vec, axis=-1), np.abs(scalar))


def _mujoco_run(params, schedule, t_final, dt_out, *, sigma0=(0, 0, 0), omega0=(0, 0, 0), wheel_cmd=None):
    """Run the MuJoCo satellite; ``schedule`` = [(t_end, tau_B), ...] (zero after the last)."""
    opts = PhysicsOptions("RK4", 1e-3)
    sat = Satellite(params, options=opts)
    sat.reset(sigma_BN=sigma0, omega_BN_B=omega0)
    n = round(t_final / opts.timestep)
    every = round(dt_out / opts.timestep)
    switch = {round(t_end / opts.timestep): k for k, (t_end, _) in enumerate(schedule)}
    tau = np.asarray(schedule[0][1], dtype=float) if schedule else np.zeros(3)
    if wheel_cmd is None:
        sat.set_torque(tau)
    else:
        sat.set_wheel_torque(wheel_cmd)
    rows = []
    for k in range(n + 1):
        if k % every == 0:
            rows.append(np.concatenate([sat.q_BN, sat.omega_BN_B, sat.panel_angle, sat.panel_rate, sat.H_N]))
        if k == n:
            break
        if k in switch and wheel_cmd is None:
            j = switch[k] + 1
            sat.set_torque(schedule[j][1] if j < len(schedule) else np.zeros(3))
        sat.step(1)
    return np.array(rows)


def test_default_spacecraft_open_loop_matches_reference():
    """Default schedule (10 N m about z for 5 s, then zero; 30 s) from rest: MuJoCo == reference."""
    params = load_satellite_params(DEFAULT_TOML)
    P = len(params.panels)
    t_eval = np.arange(0.0, 30.0 + 1e-9, 0.05)
    ref = KaneReference(params)
    x0 = ref.initial_state([1, 0, 0, 0], np.zeros(3), np.zeros(P), np.zeros(P))
    tau = np.array([0.0, 0.0, 10.0])
    ts, xs = ref.run(x0, [(0.0, 5.0, tau, np.zeros(P)), (5.0, 30.0, np.zeros(3), np.zeros(P))], t_eval)
    mj = _mujoco_run(params, [(5.0, tau)], 30.0, 0.05)
    assert len(ts) == len(mj)
    att = _attitude_error(mj[:, 0:4], xs[:, 3:7])
    _, _, th, _, w, thd = ref.split(xs.T)
    assert att.max() < 1e-6, att.max()
    assert np.abs(mj[:, 4:7] - w.T).max() < 1e-7
    assert np.abs(mj[:, 7 : 7 + P] - th.T).max() < 1e-7
    assert np.abs(mj[:, 7 + P : 7 + 2 * P] - thd.T).max() < 1e-6
    # The motion is not trivial: the hub turned by about a radian and the panels flexed.
    assert 4.0 * np.arctan(np.linalg.norm(mj[-1, 1:4] / (1 + mj[-1, 0]))) > 0.5
    assert np.abs(mj[:, 7 : 7 + P]).max() > 1e-4


def _asymmetric_params() -> SatelliteParams:
    """Off-diagonal inertias, tilted hinges, offset panels: exercises every 3-D coupling term."""
    a1 = np.array([0.3, 0.1, 1.0])
    a1 /= np.linalg.norm(a1)
    s1 = np.cross(a1, [1.0, 0.0, 0.0])
    s1 /= np.linalg.norm(s1)
    a2 = np.array([1.0, 0.2, -0.3])
    a2 /= np.linalg.norm(a2)
    s2 = np.cross(a2, [0.0, 1.0, 0.4])
    s2 /= np.linalg.norm(s2)
    return SatelliteParams(
        hub=Hub(mass=500.0, inertia_B=((700.0, 12.0, -30.0), (12.0, 600.0, 20.0), (-30.0, 20.0, 450.0))),
        actuator=IdealTorque((50.0, 50.0, 50.0)),
        panels=(
            Panel(
                "p1",
                (0.2, 1.1, -0.1),
                tuple(a1),
                tuple(s1),
                1.7,
                40.0,
                ((12.0, 1.0, 0.5), (1.0, 50.0, -2.0), (0.5, -2.0, 60.0)),
                3000.0,
                0.0,
                0.02,
                -0.05,
            ),
            Panel(
                "p2",
                (-0.9, -0.3, 0.4),
                tuple(a2),
                tuple(s2),
                1.2,
                25.0,
                (6.0, 20.0, 25.0),
                1500.0,
                0.0,
                -0.01,
                0.1,
            ),
        ),
    )


@pytest.mark.slow
def test_asymmetric_tumbling_spacecraft_matches_reference():
    """3-D tumbling with torques on all axes, undamped: attitude, rates, panels and H_N agree."""
    params = _asymmetric_params()
    P = 2
    t_eval = np.arange(0.0, 10.0 + 1e-9, 0.05)
    ref = KaneReference(params)
    q0 = np.array([0.9, 0.1, -0.3, 0.2])
    q0 /= np.linalg.norm(q0)
    sigma0 = q0[1:] / (1 + q0[0])
    w0 = np.array([0.05, -0.08, 0.12])
    x0 = ref.initial_state(q0, w0, np.array([0.02, -0.01]), np.array([-0.05, 0.1]))
    tau = np.array([3.0, -5.0, 8.0])
    _, xs = ref.run(x0, [(0.0, 2.0, tau, np.zeros(P)), (2.0, 10.0, np.zeros(3), np.zeros(P))], t_eval)
    mj = _mujoco_run(params, [(2.0, tau)], 10.0, 0.05, sigma0=sigma0, omega0=w0)
    att = _attitude_error(mj[:, 0:4], xs[:, 3:7])
    _, _, th, _, w, _ = ref.split(xs.T)
    assert att.max() < 1e-6, att.max()
    assert np.abs(mj[:, 4:7] - w.T).max() < 1e-7
    assert np.abs(mj[:, 7:9] - th.T).max() < 1e-7
    H_ref = np.array([ref.angular_momentum_N(x) for x in xs])
    assert np.abs(mj[:, 11:14] - H_ref).max() < 1e-6 * np.abs(H_ref).max()


@pytest.mark.slow
def test_reaction_wheel_spacecraft_matches_reference():
    """Pyramid wheels spun up by their motors from rest: wheel reaction torques match the reference."""
    params = pyramid_wheel_spacecraft()
    u = np.array([0.3, -0.2, 0.1, 0.25])
    P = len(params.panels)
    t_eval = np.arange(0.0, 10.0 + 1e-9, 0.05)
    ref = KaneReference(params)
    w0 = np.array([0.01, -0.02, 0.03])
    x0 = ref.initial_state([1, 0, 0, 0], w0, np.zeros(P + 4), np.zeros(P + 4))
    motor = np.concatenate([np.zeros(P), u])
    _, xs = ref.run(x0, [(0.0, 10.0, np.zeros(3), motor)], t_eval)
    mj = _mujoco_run(params, [], 10.0, 0.05, omega0=w0, wheel_cmd=u)
    att = _attitude_error(mj[:, 0:4], xs[:, 3:7])
    assert att.max() < 1e-6, att.max()
    _, _, th, _, w, _ = ref.split(xs.T)
    assert np.abs(mj[:, 4:7] - w.T).max() < 1e-7
    assert np.abs(mj[:, 7 : 7 + P] - th[:P].T).max() < 1e-7
