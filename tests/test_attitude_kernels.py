"""The compiled kernels of the attitude layer against an independent numpy implementation (tests/attitude_numpy.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sat_model import attitude as att
from sat_model import attitude_kernels as ak
from sat_model.actuators import applied_torque_into, apply_into, command_into
from sat_model.sensors import SensorSuite, sense_into
from scenarios.attitude.chains import (
    attitude_error_into,
    chain_states_into,
    nominal_model,
    reference_array,
    torque_map_into,
    wheel_momentum_into,
)
from scenarios.attitude.control import MRPFeedback, step
from scenarios.attitude.guidance import AttitudeReference, GroundScan
from scenarios.attitude.navigation import Estimate
from tests import attitude_numpy as ref_np

finite = st.floats(-2.0, 2.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)


def _short(s):
    return att.mrp_switch(np.asarray(s, dtype=float))


@settings(max_examples=200, deadline=None)
@given(vec3, vec3)
def test_mrp_subtraction_matches_numpy(a, b):
    a, b = _short(a), _short(b)
    out = np.empty(3)
    ak.mrp_subtract_into(a, b, out)
    want = att.mrp_error(a, b)
    # the same attitude: compare the DCMs (the short set is unique but for |σ| = 1)
    assert np.allclose(att.mrp_to_dcm(out), att.mrp_to_dcm(want), atol=1e-12)
    assert np.dot(out, out) <= 1.0 + 1e-12


@settings(max_examples=200, deadline=None)
@given(vec3)
def test_dcm_b_matrix_and_angle_match_numpy(s):
    s = _short(s)
    C, B = np.empty((3, 3)), np.empty((3, 3))
    ak.mrp_to_dcm_into(s, C)
    ak.mrp_b_matrix_into(s, B)
    assert np.allclose(C, att.mrp_to_dcm(s), atol=1e-13)
    assert np.allclose(B, att.mrp_b_matrix(s), atol=1e-13)
    assert ak.principal_angle3(s) == pytest.approx(float(att.principal_angle(s)), abs=1e-13)


@settings(max_examples=200, deadline=None)
@given(st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 1e-3), vec3)
def test_quaternion_kernels_match_numpy(q, phi):
    q = np.array(q)
    out = np.empty(3)
    ak.quat_to_mrp_into(q, out)
    assert np.allclose(out, att.quat_to_mrp(q), atol=1e-13)
    p, r = np.empty(4), np.empty(4)
    ak.rotation_vector_to_quat_into(phi, p)
    assert np.allclose(p, att.rotation_vector_to_quat(phi), atol=1e-14)
    qn = q / np.linalg.norm(q)
    ak.quat_multiply_into(qn, p, r)
    assert np.allclose(r, att.quat_multiply(qn, p), atol=1e-14)


def _random_case(rng):
    sigma_BN = _short(rng.normal(0, 0.3, 3))
    omega = rng.normal(0, 0.02, 3)
    ref = GroundScan(amplitude=(0.05, 0.09), frequency=(0.15, 0.1))(rng.uniform(0, 20))
    return sigma_BN, omega, ref


def test_attitude_error_chain_states_and_torque_map_match_numpy():
    rng = np.random.default_rng(7)
    J0 = np.array([[1900.0, 20.0, -10.0], [20.0, 830.0, 5.0], [-10.0, 5.0, 1600.0]])
    for _ in range(50):
        sigma_BN, omega, ref = _random_case(rng)
        err = np.empty((4, 3))
        attitude_error_into(sigma_BN, omega, reference_array(ref), err, np.empty((3, 3)))
        want = ref_np.attitude_error(sigma_BN, omega, ref.sigma_RN, ref.omega_RN_R, ref.domega_RN_R)
        assert np.allclose(err, np.stack(want), atol=1e-13)
        x = np.empty((3, 2))
        chain_states_into(err, x, np.empty((3, 3)))
        assert np.allclose(x, ref_np.chain_states(want[0], want[1]), atol=1e-13)
        u, h = rng.normal(0, 0.01, 3), rng.normal(0, 5.0, 3)
        tau = np.empty(3)
        torque_map_into(u, err, omega, J0, h, tau, np.empty((9, 3)))
        assert np.allclose(tau, ref_np.torque_from_acceleration(u, *want, omega, J0, h), rtol=1e-11, atol=1e-11)


def test_wheel_momentum_and_mrp_feedback_with_wheels_match_numpy():
    rng = np.random.default_rng(3)
    n, W = 4, 4
    J0 = np.stack([np.diag(rng.uniform(800, 2000, 3)) for _ in range(n)])
    G = rng.normal(size=(n, 3, W))
    Js = rng.uniform(0.05, 0.2, (n, W))
    speed = rng.normal(0, 100, (n, W))
    h = np.empty(3)
    wheel_momentum_into(G[1], Js[1], speed[1], h)
    assert np.allclose(h, G[1] @ (Js[1] * speed[1]), rtol=1e-14)
    ctrl = MRPFeedback(150.0, 400.0, J0, G, Js)
    sigma = np.stack([_short(rng.normal(0, 0.2, 3)) for _ in range(n)])
    omega = rng.normal(0, 0.01, (n, 3))
    ref = GroundScan(amplitude=(0.05, 0.09), frequency=(0.15, 0.1))(3.3)
    tau, _, _ = step(ctrl, 3.3, 0.01, Estimate(sigma, omega, speed), ref, np.zeros(0))
    h_w = np.einsum("nkw,nw->nk", G, Js * speed)
    assert np.allclose(tau, ref_np.mrp_feedback(150.0, 400.0, J0, sigma, omega, ref, h_w), rtol=1e-11, atol=1e-9)


def test_nominal_model_rows_round_trip():
    rng = np.random.default_rng(1)
    J0, G, Js = rng.normal(size=(2, 3, 3)), rng.normal(size=(2, 3, 4)), rng.uniform(0.1, 1, (2, 4))
    from scenarios.attitude.chains import nominal_row

    m = nominal_model(J0, G, Js)
    for j in range(2):
        a, b, c = nominal_row(m[j], 4)
        assert np.array_equal(a, J0[j]) and np.array_equal(b, G[j]) and np.array_equal(c, Js[j])


@pytest.mark.parametrize("t", [0.0, 0.7, 5.0, 13.3, 41.0])
def test_ground_scan_kernel_matches_the_dcm_form(t):
    amp, freq = (0.05, 0.09), (0.15, 0.1)
    r = GroundScan(amplitude=amp, frequency=freq)(t)
    s, w, dw = ref_np.ground_scan(t, amp, freq)
    assert np.allclose(r.sigma_RN, s, atol=1e-14) and np.allclose(r.omega_RN_R, w, atol=1e-15)
    assert np.allclose(r.domega_RN_R, dw, atol=1e-15)


def _sensor_suite(n, **st):
    from sat_model.params import Gyro, Sensors, StarTracker

    sens = [Sensors(StarTracker(boresight_B=tuple(np.eye(3)[j % 3]), cross_boresight_std=1e-5 * (j + 1),
                                about_boresight_std=8e-5, **st),
                    Gyro(angle_random_walk=1e-6 * (j + 1), rate_random_walk=1e-8, initial_bias_max=1e-5), seed=4)
            for j in range(n)]
    return SensorSuite(sens, streams=range(n))


def test_sensor_kernel_matches_numpy_and_noise_blocks_equal_single_draws():
    """Two samples of a tumbling body: the star tracker (anisotropic noise) and the integrating gyro agree with
    scipy's rotations to 1e-15; one block of 5 samples draws what 5 single samples draw."""
    rng = np.random.default_rng(5)
    n, dt = 3, 0.01
    suite = _sensor_suite(n, period=dt)
    iq = np.arange(4 * n).reshape(n, 4)
    iv = np.arange(3 * n).reshape(n, 3)
    state = suite.initial_state()
    block = suite.block(5)
    q_prev = None
    bias = suite.initial_bias.copy()
    for k in range(2):
        qpos = rng.normal(size=4 * n)
        qvel = rng.normal(size=3 * n)
        q_st, info, w, qt, wt = np.empty((n, 4)), np.empty((n, 2)), np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3))
        sense_into(k, dt, qpos, qvel, iq, iv, np.zeros((n, 0), dtype=np.int64), suite.st_f, suite.schedule(dt),
                   suite.outages, suite.gyro_f, suite.bias_steps, block[k], state, q_st, info, w, np.empty((n, 0)), qt,
                   wt)
        q_now = qpos[iq] / np.linalg.norm(qpos[iq], axis=1, keepdims=True)
        q_np, w_np, bias = ref_np.sense(k, dt, q_prev, q_now, qvel[iv], bias, suite.st_f, suite.gyro_f[:, 0],
                                        suite.gyro_f[:, 1], block[k])
        assert np.allclose(q_st, q_np, atol=1e-15) and np.allclose(w, w_np, atol=1e-13)
        assert np.all(info[:, 0] == 1.0) and np.all(info[:, 1] == k * dt)
        assert np.allclose(np.abs(qt), np.abs(q_now), atol=1e-15) and np.array_equal(wt, qvel[iv])
        q_prev = q_now
    again = _sensor_suite(n, period=dt)
    singles = np.concatenate([again.block(1) for _ in range(5)])
    assert np.array_equal(block, singles)
    assert np.array_equal(again.initial_bias, suite.initial_bias) and np.all(np.abs(suite.initial_bias) <= 1e-5)


def test_actuator_kernels_match_numpy():
    rng = np.random.default_rng(9)
    n, W = 2, 4
    tau = rng.normal(0, 1.0, (n, 3))
    G = rng.normal(size=(n, 3, W))
    Gp = np.linalg.pinv(G)
    u_lim = np.full((n, W), 0.5)
    tau_cmd, u_cmd, clipped = np.empty((n, 3)), np.empty((n, W)), np.empty(n, dtype=np.bool_)
    command_into(tau, np.zeros((n, 3)), Gp, u_lim, tau_cmd, u_cmd, clipped)
    u_np = -np.einsum("nwk,nk->nw", Gp, tau)
    assert np.allclose(u_cmd, np.clip(u_np, -0.5, 0.5), atol=1e-15)
    assert np.array_equal(clipped, np.any(np.abs(u_np) > 0.5, axis=1))
    speed = np.array([[600.0, -600.0, 10.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    qvel = speed.ravel()
    iv_w = np.arange(n * W).reshape(n, W)
    ctrl, qfrc, applied = np.zeros(n * W), np.zeros(3 * n + 8), np.empty((n, W))
    const, amp = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    freq, phase = np.array([0.3, 1.1]), rng.normal(size=(n, 3))
    iv_rot = 8 + np.arange(3 * n).reshape(n, 3)
    # torque pulses (τ, start, end): on at the step's midpoint 2.0005 s or not (end excluded, start included)
    pulses = np.array([[1.0, 2.0, 3.0, 2.0005, 2.5, 10.0, 20.0, 30.0, 1.0, 2.0005],
                       [0.5, 0.0, 0.0, 2.0006, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    no_faults, limits = np.zeros((n, 0)), np.full((n, W), 0.5)
    apply_into(2.0, 1e-3, tau_cmd, u_cmd, qvel, iv_rot, iv_w, iv_w, np.zeros((n, 3)), limits, np.full((n, W), 600.0),
               np.ones((n, W)), const, amp, freq, phase, True, pulses, no_faults, qfrc, ctrl, np.empty((n, 3)), applied,
               np.empty((n, W)))
    blocked = (np.abs(speed) >= 600.0) & (u_cmd * speed > 0)
    assert np.array_equal(applied, np.where(blocked, 0.0, u_cmd))
    on = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    assert np.allclose(qfrc[iv_rot], const + amp * np.sin(freq[:, None] * (2.0 + 0.5e-3) + phase) + on, atol=1e-15)
    out = np.empty((n, 3))
    applied_torque_into(tau_cmd, G, applied, out)
    assert np.allclose(out, -np.einsum("nkw,nw->nk", G, applied), atol=1e-15)


def test_reference_array_and_estimate_shapes():
    r = AttitudeReference(np.ones(3), np.zeros(3), np.zeros(3))
    assert reference_array(r).shape == (3, 3) and Estimate.empty(2, 4).wheel_speed.shape == (2, 4)
