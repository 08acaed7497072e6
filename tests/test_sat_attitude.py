"""Quaternion / MRP / DCM algebra: conventions, round trips, kinematics, composition, MuJoCo agreement."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sat_model import attitude as att

RNG = np.random.default_rng(1234)


def _random_quats(n: int) -> np.ndarray:
    q = RNG.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _rot_x(angle: float) -> np.ndarray:
    """[BN] for B rotated by ``angle`` about N's x axis (a frame rotation)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


quats = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


def test_dcm_maps_n_components_to_b_components():
    # B is N rotated +90 deg about z: N's x axis is B's -y axis.
    q = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
    C = att.quat_to_dcm(q)
    assert np.allclose(C @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0])
    assert np.allclose(att.mrp_to_dcm(att.quat_to_mrp(q)), C)
    assert np.allclose(att.quat_to_dcm([np.cos(0.15), np.sin(0.15), 0, 0]), _rot_x(0.3))


def test_quaternion_convention_matches_mujoco():
    """MuJoCo's (w, x, y, z) body quaternion equals q_BN; its xmat is [NB] = [BN]^T."""
    for q in _random_quats(20):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        assert np.allclose(mat.reshape(3, 3).T, att.quat_to_dcm(q), atol=1e-14)


def test_round_trips_and_shadow_set():
    q = _random_quats(200)
    C = att.quat_to_dcm(q)
    q_back = att.dcm_to_quat(C)
    assert np.allclose(np.abs(np.sum(q * q_back, axis=-1)), 1.0, atol=1e-14)
    sigma = att.quat_to_mrp(q)
    assert np.all(np.linalg.norm(sigma, axis=-1) <= 1.0 + 1e-15)
    assert np.allclose(att.mrp_to_dcm(sigma), C, atol=1e-13)
    assert np.allclose(att.dcm_to_mrp(C), sigma, atol=1e-13)
    assert np.allclose(att.quat_to_dcm(att.mrp_to_quat(sigma)), C, atol=1e-13)
    long = att.mrp_shadow(sigma)
    assert np.allclose(att.mrp_to_dcm(long), C, atol=1e-12)
    assert np.allclose(att.mrp_switch(long), sigma, atol=1e-13)
    with pytest.raises(ValueError, match="sigma = 0"):
        att.mrp_shadow([0.0, 0.0, 0.0])


def test_dcm_to_quat_at_180_degrees():
    for axis in np.eye(3):
        C = att.quat_to_dcm(np.concatenate([[0.0], axis]))
        q = att.dcm_to_quat(C)
        assert np.allclose(np.abs(q), np.concatenate([[0.0], axis]), atol=1e-15)


def test_principal_angle():
    for angle in (0.0, 0.3, 2.0, np.pi):
        sigma = np.tan(angle / 4) * np.array([0.0, 0.6, 0.8])
        assert np.isclose(att.principal_angle(sigma), angle)


def test_mrp_dot_matches_dcm_kinematics():
    """d[BN]/dt = -[omega x][BN] and sigma_dot = 1/4 B(sigma) omega describe the same motion."""
    sigma = np.array([0.2, -0.4, 0.3])
    omega = np.array([0.3, 0.1, -0.5])
    h = 1e-6
    C = att.mrp_to_dcm(sigma)
    C_dot_num = (
        att.mrp_to_dcm(sigma + h * att.mrp_dot(sigma, omega))
        - att.mrp_to_dcm(sigma - h * att.mrp_dot(sigma, omega))
    ) / (2 * h)
    assert np.allclose(C_dot_num, -att.skew(omega) @ C, atol=1e-8)
    # And the explicit formula.
    s2 = sigma @ sigma
    B = (1 - s2) * np.eye(3) + 2 * att.skew(sigma) + 2 * np.outer(sigma, sigma)
    assert np.allclose(att.mrp_dot(sigma, omega), 0.25 * B @ omega)


def test_quat_dot_matches_dcm_kinematics():
    q = _random_quats(1)[0]
    omega = np.array([0.3, 0.1, -0.5])
    h = 1e-6
    qd = att.quat_dot(q, omega)
    C_dot = (att.quat_to_dcm(q + h * qd) - att.quat_to_dcm(q - h * qd)) / (2 * h)
    assert np.allclose(C_dot, -att.skew(omega) @ att.quat_to_dcm(q), atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(quats, quats)
def test_mrp_add_and_subtract_match_dcm_products(a, b):
    q_bn = np.array(a) / np.linalg.norm(a)
    q_fb = np.array(b) / np.linalg.norm(b)
    s_bn, s_fb = att.quat_to_mrp(q_bn), att.quat_to_mrp(q_fb)
    s_fn = att.mrp_add(s_bn, s_fb)
    assert np.linalg.norm(s_fn) <= 1.0 + 1e-12
    assert np.allclose(att.mrp_to_dcm(s_fn), att.mrp_to_dcm(s_fb) @ att.mrp_to_dcm(s_bn), atol=1e-9)
    # quaternion composition agrees
    assert np.allclose(att.quat_to_dcm(att.quat_multiply(q_bn, q_fb)), att.mrp_to_dcm(s_fn), atol=1e-9)
    # error of B relative to R = F
    s_br = att.mrp_error(s_bn, s_fn)
    assert np.allclose(att.mrp_to_dcm(s_br), att.mrp_to_dcm(s_bn) @ att.mrp_to_dcm(s_fn).T, atol=1e-9)
    assert np.allclose(att.mrp_subtract(s_bn, s_fn), s_br)


def test_mrp_error_near_360_degree_singularity():
    """Shadow-set handling: B and R both near 180 deg about opposite-sign axes."""
    s_bn = np.array([0.0, 0.0, 0.999])
    s_rn = np.array([0.0, 0.0, -0.999])  # nearly the same attitude, other side of 180 deg
    s_br = att.mrp_error(s_bn, s_rn)
    assert np.all(np.isfinite(s_br))
    assert np.allclose(att.mrp_to_dcm(s_br), att.mrp_to_dcm(s_bn) @ att.mrp_to_dcm(s_rn).T, atol=1e-12)
    assert att.principal_angle(s_br) < 0.01


def test_vectorised_over_leading_axes():
    q = _random_quats(24).reshape(2, 3, 4, 4)
    sigma = att.quat_to_mrp(q)
    assert sigma.shape == (2, 3, 4, 3)
    assert att.mrp_to_dcm(sigma).shape == (2, 3, 4, 3, 3)
    assert att.dcm_to_quat(att.quat_to_dcm(q)).shape == q.shape
    assert att.mrp_dot(sigma, np.ones(3)).shape == sigma.shape
    assert att.mrp_error(sigma, np.zeros(3)).shape == sigma.shape
    assert att.principal_angle(sigma).shape == (2, 3, 4)
    assert np.allclose(att.mrp_error(sigma, np.zeros(3)), sigma)
    assert np.allclose(att.mrp_to_dcm(sigma)[1, 2, 3], att.mrp_to_dcm(sigma[1, 2, 3]))


def test_rotation_vector_to_quat():
    phi = np.array([0.0, 0.0, 0.5])
    assert np.allclose(att.rotation_vector_to_quat(phi), [np.cos(0.25), 0, 0, np.sin(0.25)])
    tiny = att.rotation_vector_to_quat([1e-12, 0, 0])
    assert np.allclose(tiny, [1.0, 5e-13, 0.0, 0.0], rtol=0, atol=1e-20)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        att.quat_to_dcm([1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="dcm_BN"):
        att.dcm_to_quat(np.eye(2))
    with pytest.raises(ValueError, match="non-zero"):
        att.quat_normalize([0.0, 0.0, 0.0, 0.0])
