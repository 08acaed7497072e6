"""Quaternion, MRP and DCM algebra (Basilisk-style names), vectorised over leading axes.

Conventions
-----------
* ``[BN]`` is the direction cosine matrix that maps N-frame components to B-frame components:
  ``v_B = [BN] v_N``. Its rows are the B axes written in N.
* Quaternions are scalar-first, ``q = [q0, q1, q2, q3]``, the Euler parameters ``beta_BN`` of
  Basilisk: ``[BN] = (q0² − q·q) I + 2 q qᵀ − 2 q0 [q×]`` with ``q = (q1, q2, q3)``. MuJoCo's
  ``qpos`` free-joint quaternion and ``xquat`` are also ``w x y z`` and, for a body B in the world N,
  hold exactly these numbers (MuJoCo's rotation matrix ``xmat`` is ``[NB] = [BN]ᵀ``).
* Quaternion product ``quat_multiply(p, q)`` is the Hamilton product; frames compose as
  ``q_FN = quat_multiply(q_BN, q_FB)`` (so that ``[FN] = [FB][BN]``).
* Modified Rodrigues parameters ``sigma = e tan(phi / 4)`` for principal axis ``e`` and angle ``phi``;
  functions that return an MRP return the short (shadow-switched) set ``|sigma| <= 1``.
* Every function accepts arrays with any leading axes: a quaternion argument has shape ``(..., 4)``,
  a vector or MRP ``(..., 3)``, a DCM ``(..., 3, 3)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "cross",
    "dcm_to_mrp",
    "dcm_to_quat",
    "mrp_add",
    "mrp_b_matrix",
    "mrp_dot",
    "mrp_error",
    "mrp_shadow",
    "mrp_subtract",
    "mrp_switch",
    "mrp_to_dcm",
    "mrp_to_quat",
    "principal_angle",
    "quat_conjugate",
    "quat_dot",
    "quat_multiply",
    "quat_normalize",
    "quat_to_dcm",
    "quat_to_mrp",
    "rotation_vector_to_quat",
    "skew",
]

Array = NDArray[np.float64]


def _vec(x: ArrayLike, n: int, name: str) -> Array:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != n:
        raise ValueError(f"{name} must have shape (..., {n}), got shape {a.shape}")
    return a


def _dot(a: Array, b: Array) -> Array:
    return np.einsum("...i,...i->...", a, b)


def cross(a: Array, b: Array) -> Array:
    """a × b over the last axis (faster than ``np.cross`` for small arrays; broadcasts leading axes)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def skew(v: ArrayLike) -> Array:
    """Cross-product matrix ``[v×]`` such that ``[v×] w = v × w``; shape ``(..., 3, 3)``."""
    v = _vec(v, 3, "v")
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], axis=-2)


# ----------------------------------------------------------------------------------------------------------
# Quaternions (scalar first)
# ----------------------------------------------------------------------------------------------------------


def quat_normalize(q: ArrayLike) -> Array:
    """Unit quaternion of the same direction; raises on a zero quaternion."""
    q = _vec(q, 4, "q")
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0.0) or not np.all(np.isfinite(n)):
        raise ValueError("q must be a finite non-zero quaternion")
    return q / n


def quat_conjugate(q: ArrayLike) -> Array:
    """Conjugate ``[q0, -q1, -q2, -q3]`` (the inverse rotation for a unit quaternion: ``q_NB``)."""
    q = _vec(q, 4, "q")
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product ``p ⊗ q``; ``quat_multiply(q_BN, q_FB) = q_FN``."""
    p = _vec(p, 4, "p")
    q = _vec(q, 4, "q")
    p0, pv = p[..., :1], p[..., 1:]
    q0, qv = q[..., :1], q[..., 1:]
    s = p0 * q0 - _dot(pv, qv)[..., None]
    v = p0 * qv + q0 * pv + cross(pv, qv)
    return np.concatenate([s, v], axis=-1)


def quat_dot(q_BN: ArrayLike, omega_BN_B: ArrayLike) -> Array:
    """Quaternion kinematics ``q̇_BN = ½ q_BN ⊗ (0, omega_BN_B)`` (Basilisk ``BmatEP``)."""
    w = _vec(omega_BN_B, 3, "omega_BN_B")
    w4 = np.concatenate([np.zeros((*w.shape[:-1], 1)), w], axis=-1)
    return 0.5 * quat_multiply(q_BN, w4)


def quat_to_dcm(q_BN: ArrayLike) -> Array:
    """``[BN]`` from the quaternion ``q_BN`` (normalised first)."""
    q = quat_normalize(q_BN)
    q0, qv = q[..., 0], q[..., 1:]
    eye = np.broadcast_to(np.eye(3), (*q.shape[:-1], 3, 3))
    return (
        (q0**2 - _dot(qv, qv))[..., None, None] * eye
        + 2.0 * qv[..., :, None] * qv[..., None, :]
        - 2.0 * q0[..., None, None] * skew(qv)
    )


def dcm_to_quat(dcm_BN: ArrayLike) -> Array:
    """Quaternion ``q_BN`` with ``q0 >= 0`` from ``[BN]`` (Sheppard's method, robust at all angles)."""
    c = np.asarray(dcm_BN, dtype=float)
    if c.ndim < 2 or c.shape[-2:] != (3, 3):
        raise ValueError(f"dcm_BN must have shape (..., 3, 3), got shape {c.shape}")
    tr = c[..., 0, 0] + c[..., 1, 1] + c[..., 2, 2]
    # Squares of 4*q_i^2 (times 1); pick the largest to divide by.
    sq = np.stack(
        [1.0 + tr, 1.0 + 2 * c[..., 0, 0] - tr, 1.0 + 2 * c[..., 1, 1] - tr, 1.0 + 2 * c[..., 2, 2] - tr], -1
    )
    k = np.argmax(sq, axis=-1)
    big = 0.5 * np.sqrt(np.maximum(np.take_along_axis(sq, k[..., None], -1)[..., 0], 0.0))
    # [BN] = C: C12 - C21 = -4 q0 q3 ... from C = (q0²-q·q)I + 2qqᵀ - 2q0[q×].
    d23 = c[..., 1, 2] - c[..., 2, 1]  # 4 q0 q1
    d31 = c[..., 2, 0] - c[..., 0, 2]  # 4 q0 q2
    d12 = c[..., 0, 1] - c[..., 1, 0]  # 4 q0 q3
    s12 = c[..., 0, 1] + c[..., 1, 0]  # 4 q1 q2
    s13 = c[..., 0, 2] + c[..., 2, 0]  # 4 q1 q3
    s23 = c[..., 1, 2] + c[..., 2, 1]  # 4 q2 q3
    f = 4.0 * big
    cand = np.stack(
        [
            np.stack([big, d23 / f, d31 / f, d12 / f], -1),
            np.stack([d23 / f, big, s12 / f, s13 / f], -1),
            np.stack([d31 / f, s12 / f, big, s23 / f], -1),
            np.stack([d12 / f, s13 / f, s23 / f, big], -1),
        ],
        -2,
    )
    q = np.take_along_axis(cand, k[..., None, None], -2)[..., 0, :]
    q = np.where(q[..., :1] < 0.0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotation_vector_to_quat(phi: ArrayLike) -> Array:
    """Quaternion of a rotation by ``|phi|`` about ``phi / |phi|`` (right-handed)."""
    phi = _vec(phi, 3, "phi")
    angle = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(x)/x series near zero keeps the map smooth for tiny noise rotations.
    sinc = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([np.cos(half), sinc * phi], axis=-1)


# ----------------------------------------------------------------------------------------------------------
# Modified Rodrigues parameters
# ----------------------------------------------------------------------------------------------------------


def mrp_shadow(sigma: ArrayLike) -> Array:
    """Shadow set ``-sigma / |sigma|²`` (same attitude); raises for ``sigma = 0``."""
    s = _vec(sigma, 3, "sigma")
    n2 = _dot(s, s)[..., None]
    if np.any(n2 == 0.0):
        raise ValueError("sigma = 0 has no shadow set (it maps to infinity)")
    return -s / n2


def mrp_switch(sigma: ArrayLike, s: float = 1.0) -> Array:
    """Return the shadow set wherever ``|sigma|² > s`` (Basilisk ``MRPswitch``), else ``sigma``."""
    sg = _vec(sigma, 3, "sigma")
    n2 = _dot(sg, sg)[..., None]
    switch = n2 > s
    return np.where(switch, -sg / np.where(switch, n2, 1.0), sg)


def quat_to_mrp(q_BN: ArrayLike) -> Array:
    """Short-set MRP ``sigma_BN`` (``|sigma| <= 1``) from a quaternion of either sign."""
    q = quat_normalize(q_BN)
    q = np.where(q[..., :1] < 0.0, -q, q)
    return q[..., 1:] / (1.0 + q[..., :1])


def mrp_to_quat(sigma_BN: ArrayLike) -> Array:
    """Quaternion ``q_BN`` from an MRP: ``q0 = (1 − σ²)/(1 + σ²)``, ``q_v = 2σ/(1 + σ²)``."""
    s = _vec(sigma_BN, 3, "sigma_BN")
    n2 = _dot(s, s)[..., None]
    return np.concatenate([(1.0 - n2) / (1.0 + n2), 2.0 * s / (1.0 + n2)], axis=-1)


def mrp_to_dcm(sigma_BN: ArrayLike) -> Array:
    """``[BN] = I + (8[σ×]² − 4(1 − σ²)[σ×]) / (1 + σ²)²``."""
    s = _vec(sigma_BN, 3, "sigma_BN")
    n2 = _dot(s, s)[..., None, None]
    sx = skew(s)
    return np.eye(3) + (8.0 * sx @ sx - 4.0 * (1.0 - n2) * sx) / (1.0 + n2) ** 2


def dcm_to_mrp(dcm_BN: ArrayLike) -> Array:
    """Short-set MRP ``sigma_BN`` from ``[BN]``."""
    return quat_to_mrp(dcm_to_quat(dcm_BN))


def mrp_b_matrix(sigma: ArrayLike) -> Array:
    """``B(σ) = (1 − σ²) I + 2[σ×] + 2σσᵀ`` so that ``σ̇ = ¼ B(σ) ω``."""
    s = _vec(sigma, 3, "sigma")
    n2 = _dot(s, s)[..., None, None]
    return (1.0 - n2) * np.eye(3) + 2.0 * skew(s) + 2.0 * s[..., :, None] * s[..., None, :]


def mrp_dot(sigma: ArrayLike, omega: ArrayLike) -> Array:
    """MRP kinematics ``σ̇ = ¼ [(1 − σ²) I + 2[σ×] + 2σσᵀ] ω`` (``omega`` in the body frame)."""
    s = _vec(sigma, 3, "sigma")
    w = _vec(omega, 3, "omega")
    return 0.25 * np.einsum("...ij,...j->...i", mrp_b_matrix(s), w)


def principal_angle(sigma: ArrayLike) -> Array:
    """Principal rotation angle ``4 atan |σ|`` in rad (in ``[0, π]`` for a short-set MRP)."""
    s = _vec(sigma, 3, "sigma")
    return 4.0 * np.arctan(np.linalg.norm(s, axis=-1))


def _mrp_compose(s1: Array, s2: Array) -> Array:
    """MRP of ``[FB(s2)][BN(s1)]`` (first ``s1``, then ``s2``), switched to the short set."""
    den = 1.0 + _dot(s1, s1) * _dot(s2, s2) - 2.0 * _dot(s1, s2)
    # The formula is singular when the composite angle is 360 deg; the shadow of s1 is the same
    # attitude and moves the singularity away.
    bad = np.abs(den) < 0.1
    if np.any(bad):
        n2 = _dot(s1, s1)[..., None]
        s1 = np.where(bad[..., None], -s1 / np.where(n2 > 0.0, n2, 1.0), s1)
        den = 1.0 + _dot(s1, s1) * _dot(s2, s2) - 2.0 * _dot(s1, s2)
    num = (1.0 - _dot(s1, s1))[..., None] * s2 + (1.0 - _dot(s2, s2))[..., None] * s1 - 2.0 * cross(s2, s1)
    return mrp_switch(num / den[..., None])


def mrp_add(sigma_BN: ArrayLike, sigma_FB: ArrayLike) -> Array:
    """MRP addition (Basilisk ``addMRP``): ``sigma_FN`` with ``[FN] = [FB][BN]``."""
    s1 = _vec(sigma_BN, 3, "sigma_BN")
    s2 = _vec(sigma_FB, 3, "sigma_FB")
    s1, s2 = np.broadcast_arrays(s1, s2)
    return _mrp_compose(s1, s2)


def mrp_subtract(sigma_BN: ArrayLike, sigma_RN: ArrayLike) -> Array:
    """MRP subtraction (Basilisk ``subMRP``): ``sigma_BR`` with ``[BR] = [BN][RN]ᵀ``."""
    s_bn = _vec(sigma_BN, 3, "sigma_BN")
    s_rn = _vec(sigma_RN, 3, "sigma_RN")
    s_bn, s_rn = np.broadcast_arrays(s_bn, s_rn)
    # [BR] = [BN][NR]; the inverse rotation of an MRP is its negative.
    return _mrp_compose(-s_rn, s_bn)


def mrp_error(sigma_BN: ArrayLike, sigma_RN: ArrayLike) -> Array:
    """Attitude error ``sigma_BR`` of body B relative to reference R (short set)."""
    return mrp_subtract(sigma_BN, sigma_RN)
