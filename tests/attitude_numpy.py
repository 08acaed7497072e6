"""A second implementation of the attitude layer's kernels, in vectorised numpy (the project's implementation
before the kernels were compiled), for the tests to compare against: the attitude error, the chain states,
the torque map, MRP feedback, the sensors and the actuators. Written with einsum, broadcasting and
``np.linalg.solve`` where the kernels use scalar loops and closed forms."""

from __future__ import annotations

import numpy as np

from sat_model.attitude import (
    cross,
    dcm_to_mrp,
    mrp_b_matrix,
    mrp_error,
    mrp_to_dcm,
    skew,
)


def attitude_error(sigma_BN, omega_BN_B, sigma_RN, omega_RN_R, domega_RN_R):
    """(σ_BR, ω_BR_B, ω_RN_B, [BR]ω̇_RN_R), batched over a leading axis."""
    sigma_BR = mrp_error(sigma_BN, sigma_RN)
    dcm_BR = mrp_to_dcm(sigma_BR)
    omega_RN_B = np.einsum("...ij,j->...i", dcm_BR, omega_RN_R)
    return sigma_BR, omega_BN_B - omega_RN_B, omega_RN_B, np.einsum("...ij,j->...i", dcm_BR, domega_RN_R)


def chain_states(sigma_BR, omega_BR_B):
    """(..., 3, 2): x₁ = 4σ_BR, x₂ = B(σ_BR) ω_BR_B."""
    B = mrp_b_matrix(sigma_BR)
    return np.stack([4.0 * sigma_BR, np.einsum("...ij,...j->...i", B, omega_BR_B)], axis=-1)


def _outer(a, b):
    return a[..., :, None] * b[..., None, :]


def torque_from_acceleration(u, sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B, omega_BN_B, J0, h_w=0.0):
    """τ that gives ẍ₁ = u for the rigid body of inertia J0 with wheel momentum h_w (np.linalg.solve for B⁻¹)."""
    s, w = sigma_BR, omega_BR_B
    B = mrp_b_matrix(s)
    ds = 0.25 * np.einsum("...ij,...j->...i", B, w)
    dB = (-2.0 * np.sum(s * ds, axis=-1)[..., None, None] * np.eye(3) + 2.0 * skew(ds)
          + 2.0 * (_outer(ds, s) + _outer(s, ds)))
    rhs = u - np.einsum("...ij,...j->...i", dB, w)
    domega_BR = np.linalg.solve(B, rhs[..., None])[..., 0]
    domega_BN = domega_BR + domega_RN_B - cross(w, omega_RN_B)
    H = np.einsum("...ij,...j->...i", J0, omega_BN_B) + h_w
    return np.einsum("...ij,...j->...i", J0, domega_BN) + cross(omega_BN_B, H)


def mrp_feedback(K, P, J0, sigma_BN, omega_BN_B, ref, h_w=0.0):
    """τ = −Kσ_BR − Pω_BR + J0(ω̇_RN_B − ω_BN × ω_RN_B) + ω_BN × (J0ω_BN + h_w)."""
    s_br, w_br, w_rn, dw_rn = attitude_error(sigma_BN, omega_BN_B, ref.sigma_RN, ref.omega_RN_R, ref.domega_RN_R)
    ff = dw_rn - cross(omega_BN_B, w_rn)
    H = np.einsum("...ij,...j->...i", J0, omega_BN_B) + h_w
    return -K * s_br - P * w_br + np.einsum("...ij,...j->...i", J0, ff) + cross(omega_BN_B, H)


def ground_scan(t, amplitude, frequency):
    """(σ_RN, ω_RN_R, ω̇_RN_R) of [RN] = M_y(θ) M_z(ψ), σ_RN through the DCM (Sheppard's method)."""
    (Ay, Az), (wy, wz) = amplitude, frequency
    th, dth, ddth = Ay * (1 - np.cos(wy * t)), Ay * wy * np.sin(wy * t), Ay * wy**2 * np.cos(wy * t)
    ps, dps, ddps = Az * (1 - np.cos(wz * t)), Az * wz * np.sin(wz * t), Az * wz**2 * np.cos(wz * t)
    c, s = np.cos(th), np.sin(th)
    My = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    c, s = np.cos(ps), np.sin(ps)
    Mz = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    y, z = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    w_z = My @ (dps * z)
    return dcm_to_mrp(My @ Mz), w_z + dth * y, My @ (ddps * z) - cross(dth * y, w_z) + ddth * y


def sense(k, dt, q_prev, q_now, omega_now, bias, sqrt_R, sigma_v, sigma_u, noise):
    """One sample k of every satellite's star tracker (taken now) and rate-integrating gyro, written with scipy's
    rotations: (q_meas (N, 4) with q0 >= 0, ω̃ (N, 3), the bias after the sample (N, 3)); ``noise`` (N, 9)."""
    from scipy.spatial.transform import Rotation

    def rot(q):  # scalar-first → scipy's scalar-last
        return Rotation.from_quat(np.roll(q, -1, axis=-1))

    dphi = np.einsum("nij,nj->ni", sqrt_R.reshape(-1, 3, 3), noise[:, :3])
    qm = np.roll((rot(q_now) * Rotation.from_rotvec(dphi)).as_quat(), 1, axis=-1)
    qm = np.where(qm[:, :1] < 0, -qm, qm)
    if k == 0:
        return qm, omega_now + bias + (sigma_v / np.sqrt(dt))[:, None] * noise[:, 3:6], bias
    turned = (rot(q_prev).inv() * rot(q_now)).as_rotvec()
    new_bias = bias + (sigma_u * np.sqrt(dt))[:, None] * noise[:, 6:9]
    white = np.sqrt(sigma_v**2 / dt + sigma_u**2 * dt / 12.0)[:, None]
    return qm, turned / dt + 0.5 * (bias + new_bias) + white * noise[:, 3:6], new_bias
