r"""Navigation: what the controllers believe about the attitude, from the sensors' measurements.

A navigation object has

* ``kernel(t, dt, meas, p, state, est, sig)``: a numba function that turns this control step's
  measurements ``meas`` = (star-tracker sample q_BN (N, 4), its delivery (N, 2) = (delivered now?, time
  stamp), gyro ω̃ (N, 3), wheel speeds (N, W), ideal q_BN (N, 4), ideal ω_BN_B (N, 3)) into the estimate
  ``est`` = (σ̂_BN (N, 3), ω̂_BN_B (N, 3), wheel speeds (N, W)), writes its signals ``sig`` (N, 13, the
  columns of :data:`NAV_SIGNALS`) and advances its own ``state``;
* ``params`` (a tuple of arrays) and ``initial_state(n_sat)`` (a float array).

Every controller gets the same estimate, so comparisons stay fair. Three navigations, all behind one
kernel, :func:`navigate_kernel`, that picks its mode from the parameters (so the loop is compiled once per
controller, whichever navigation runs):

* :class:`MEKF`: the multiplicative extended Kalman filter for attitude and gyro bias (Lefferts, Markley
  and Shuster 1982; Markley and Crassidis 2014, §6.2): the error state is δx = (δθ, δβ) with
  q_BN = q̂ ⊗ δq(δθ) (δθ in B) and δβ = β − β̂; the gyro propagates it at the control rate, a star-tracker
  sample updates it when it arrives (a late sample is applied at its time stamp and the filter re-run
  through the stored gyro samples since, so latency costs no accuracy), and the correction is reset into
  q̂ (the quaternion reset form). The noise model is the spacecraft file's sensor specification.
* :class:`RawSensors`: the last star-tracker sample and the gyro as measured (no filter).
* :class:`IdealNavigation`: the true attitude and rate (the paper's assumption of exact states).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

import pptc
from sat_model.attitude_kernels import (
    quat_conj_multiply_into,
    quat_multiply_into,
    quat_to_mrp_into,
    quat_to_rotation_vector_into,
    rotation_vector_to_quat_into,
)

__all__ = ["MEKF", "NAV_SIGNALS", "Estimate", "IdealNavigation", "RawSensors", "mekf_kernel"]

# What every navigation logs (rad, rad/s, s): the bias estimate, the 3σ of the attitude and bias errors from the
# filter's covariance (0 for a navigation without one), the star-tracker sample delivered at this step (MRP) and
# its time stamp (NaN when none was), and how many times the filter's bias monitor has reset its bias covariance.
NAV_SIGNALS = pptc.StateLayout(fields=(("bias_hat_B", (3,)), ("attitude_3sigma_B", (3,)), ("bias_3sigma_B", (3,)),
                                       ("star_tracker_sigma_BN", (3,)), ("star_tracker_time", ()),
                                       ("bias_resets", ())))
_SIG_RESETS = NAV_SIGNALS.slices["bias_resets"][0].start


class Estimate(NamedTuple):
    """The navigation output for N satellites (also the controllers' input)."""

    sigma_BN: np.ndarray  # (N, 3) short-set MRP
    omega_BN_B: np.ndarray  # (N, 3) rad/s
    wheel_speed: np.ndarray  # (N, W) rad/s, relative to the hub

    @classmethod
    def empty(cls, n_sat: int, n_wheels: int) -> Estimate:
        return cls(np.zeros((n_sat, 3)), np.zeros((n_sat, 3)), np.zeros((n_sat, n_wheels)))


@njit(cache=True, inline="always", error_model="numpy")
def _log_sample(j, q_st, st_info, sig):
    """The delivered star-tracker sample (MRP) and its time stamp, NaN when none was delivered now."""
    if st_info[j, 0] > 0.0:
        quat_to_mrp_into(q_st[j], sig[j, 9:12])
        sig[j, 12] = st_info[j, 1]
    else:
        for i in range(9, 13):
            sig[j, i] = math.nan


# ----------------------------------------------------------------------------------------- ideal and raw
@njit(cache=True, error_model="numpy")
def ideal_kernel(t, dt, meas, p, state, est, sig):
    """σ̂_BN, ω̂ = the true attitude and rate (the ideal sensors); nothing estimated."""
    q_st, st_info, _, ws, q_true, w_true = meas
    s_out, w_out, ws_out = est
    for j in range(q_true.shape[0]):
        quat_to_mrp_into(q_true[j], s_out[j])
        for i in range(3):
            w_out[j, i] = w_true[j, i]
        for i in range(ws.shape[1]):
            ws_out[j, i] = ws[j, i]
        for i in range(9):
            sig[j, i] = 0.0
        sig[j, _SIG_RESETS] = 0.0
        _log_sample(j, q_st, st_info, sig)


@njit(cache=True, error_model="numpy")
def raw_kernel(t, dt, meas, p, state, est, sig):
    """σ̂_BN = the last star-tracker sample delivered (held between samples), ω̂ = the gyro as measured."""
    q_st, st_info, w, ws, _, _ = meas
    s_out, w_out, ws_out = est
    for j in range(w.shape[0]):
        if st_info[j, 0] > 0.0:
            quat_to_mrp_into(q_st[j], state[j])
        for i in range(3):
            s_out[j, i] = state[j, i]
            w_out[j, i] = w[j, i]
        for i in range(ws.shape[1]):
            ws_out[j, i] = ws[j, i]
        for i in range(9):
            sig[j, i] = 0.0
        sig[j, _SIG_RESETS] = 0.0
        _log_sample(j, q_st, st_info, sig)


# ----------------------------------------------------------------------------------------- one kernel for all
IDEAL, RAW, FILTER = 0, 1, 2  # the navigation's mode: params[2][1]


def _no_filter(mode: int) -> tuple:
    """The parameters of a navigation without the filter: the MEKF's tuple, empty, and its mode."""
    return (np.zeros((0, 9)), np.zeros((0, _NOISE_WIDTH)), np.array([1, mode], dtype=np.int64))


@njit(cache=True, error_model="numpy")
def navigate_kernel(t, dt, meas, p, state, est, sig):
    """The navigation of every kind, chosen by its parameters' mode (one kernel, so that the loop compiles once
    per controller whatever the navigation)."""
    mode = p[2][1]
    if mode == FILTER:
        mekf_kernel(t, dt, meas, p, state, est, sig)
    elif mode == RAW:
        raw_kernel(t, dt, meas, p, state, est, sig)
    else:
        ideal_kernel(t, dt, meas, p, state, est, sig)


class _Unfiltered:
    """A navigation without the filter: its mode in the shared kernel and the width of its state."""

    name: str
    mode: int
    width: int
    kernel = staticmethod(navigate_kernel)

    @property
    def params(self) -> tuple:
        return _no_filter(self.mode)

    def initial_state(self, n_sat: int) -> np.ndarray:
        return np.zeros((n_sat, self.width))


class IdealNavigation(_Unfiltered):
    """The true attitude and rate (ideal sensors, the paper's exact states): a study switch, not a sensor."""

    name, mode, width = "ideal", IDEAL, 0


class RawSensors(_Unfiltered):
    """The measurements as they are: the star tracker held between its samples (its MRP is the state)."""

    name, mode, width = "raw", RAW, 3


# ----------------------------------------------------------------------------------------- the MEKF
# state columns per satellite: q̂ (4), β̂ (3), P (36, row-major), then a ring of L slots, one per control step,
# each the state at that step (q̂, β̂, P, after the step's propagation and updates) and the gyro sample that
# propagated it (3), then the bias monitor (after the ring, at _RING + L·_SLOT): the running mean of the normalised
# innovations (3) and the resets so far (1)
_Q, _B, _P, _RING = 0, 4, 7, 43
_SLOT = 46
_MONITOR = 4
# the noise parameters per satellite: σ_v, σ_u, the bias prior's variance, the monitor's gain a (0: off), its
# threshold on |mean|, the bias variance it resets to
_NOISE_WIDTH = 6


@njit(cache=True, inline="always", error_model="numpy")
def _set_attitude(x, q):
    """q̂ ← q normalised (the propagation and the reset keep it a unit quaternion)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        x[_Q + i] = q[i] / n


@njit(cache=True, inline="always", error_model="numpy")
def _mul6(A, B):
    """A B for 6×6 matrices in plain loops (a BLAS call costs more than the arithmetic at this size)."""
    out = np.empty((6, 6))
    for r in range(6):
        for c in range(6):
            acc = 0.0
            for i in range(6):
                acc += A[r, i] * B[i, c]
            out[r, c] = acc
    return out


@njit(cache=True, inline="always", error_model="numpy")
def _triple(F, P):
    """F P Fᵀ for 6×6 matrices."""
    return _mul6(_mul6(F, P), F.T)


@njit(cache=True, error_model="numpy")
def _propagate(x, w_gyro, dt, sv, su):
    """q̂ ← q̂ ⊗ q(ω̂ dt), ω̂ = ω̃ − β̂; P ← Φ P Φᵀ + Q (eq. 6.81 ff. of Markley and Crassidis)."""
    wh = np.empty(3)
    for i in range(3):
        wh[i] = w_gyro[i] - x[_B + i]
    dq, q = np.empty(4), np.empty(4)
    phi = wh * dt
    rotation_vector_to_quat_into(phi, dq)
    quat_multiply_into(x[_Q : _Q + 4], dq, q)
    _set_attitude(x, q)
    # Φ11 = exp(−[φ×]) (Rodrigues), Φ12 = −(I dt − [φ×] dt/2): the error-state transition over dt
    a = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    c1 = math.sin(a) / a if a > 1e-8 else 1.0 - a * a / 6.0
    c2 = (1.0 - math.cos(a)) / (a * a) if a > 1e-8 else 0.5 - a * a / 24.0
    X = np.zeros((3, 3))
    X[0, 1], X[0, 2], X[1, 2] = -phi[2], phi[1], -phi[0]
    X[1, 0], X[2, 0], X[2, 1] = phi[2], -phi[1], phi[0]
    F = np.zeros((6, 6))
    for r in range(3):
        for c in range(3):
            x2 = X[r, 0] * X[0, c] + X[r, 1] * X[1, c] + X[r, 2] * X[2, c]
            F[r, c] = (1.0 if r == c else 0.0) - c1 * X[r, c] + c2 * x2
            F[r, 3 + c] = -((1.0 if r == c else 0.0) * dt - 0.5 * dt * X[r, c])
        F[3 + r, 3 + r] = 1.0
    P = x[_P : _P + 36].reshape((6, 6))
    Pn = _triple(F, P)
    q11 = sv * sv * dt + su * su * dt ** 3 / 3.0
    q12 = -0.5 * su * su * dt * dt
    q22 = su * su * dt
    for i in range(3):
        Pn[i, i] += q11
        Pn[i, 3 + i] += q12
        Pn[3 + i, i] += q12
        Pn[3 + i, 3 + i] += q22
    for r in range(6):
        for c in range(6):
            P[r, c] = 0.5 * (Pn[r, c] + Pn[c, r])


@njit(cache=True, inline="always", error_model="numpy")
def _inv3(S):
    out = np.empty((3, 3))
    out[0, 0] = S[1, 1] * S[2, 2] - S[1, 2] * S[2, 1]
    out[0, 1] = S[0, 2] * S[2, 1] - S[0, 1] * S[2, 2]
    out[0, 2] = S[0, 1] * S[1, 2] - S[0, 2] * S[1, 1]
    out[1, 0] = S[1, 2] * S[2, 0] - S[1, 0] * S[2, 2]
    out[1, 1] = S[0, 0] * S[2, 2] - S[0, 2] * S[2, 0]
    out[1, 2] = S[0, 2] * S[1, 0] - S[0, 0] * S[1, 2]
    out[2, 0] = S[1, 0] * S[2, 1] - S[1, 1] * S[2, 0]
    out[2, 1] = S[0, 1] * S[2, 0] - S[0, 0] * S[2, 1]
    out[2, 2] = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    det = S[0, 0] * out[0, 0] + S[0, 1] * out[1, 0] + S[0, 2] * out[2, 0]
    return out / det


@njit(cache=True, error_model="numpy")
def _update(x, q_meas, R, z):
    """The star-tracker update: y = δθ of q̂⁻¹ ⊗ q_meas, K = P Hᵀ (H P Hᵀ + R)⁻¹ with H = [I 0], Joseph form, and
    the reset q̂ ← q̂ ⊗ q(δθ̂), β̂ ← β̂ + δβ̂; ``z`` (3,) ← the normalised innovation y_i/√S_ii."""
    dq, y = np.empty(4), np.empty(3)
    quat_conj_multiply_into(x[_Q : _Q + 4], q_meas, dq)
    quat_to_rotation_vector_into(dq, y)
    P = x[_P : _P + 36].reshape((6, 6))
    S = P[0:3, 0:3] + R
    for i in range(3):
        z[i] = y[i] / math.sqrt(S[i, i])
    K = np.ascontiguousarray(P[:, 0:3]) @ _inv3(S)
    dx = K @ y
    A = np.eye(6)
    A[:, 0:3] -= K
    Pn = A @ P @ A.T + K @ R @ K.T
    for r in range(6):
        for c in range(6):
            P[r, c] = 0.5 * (Pn[r, c] + Pn[c, r])
    q = np.empty(4)
    rotation_vector_to_quat_into(dx[0:3], dq)
    quat_multiply_into(x[_Q : _Q + 4], dq, q)
    _set_attitude(x, q)
    for i in range(3):
        x[_B + i] += dx[3 + i]


@njit(cache=True, inline="always", error_model="numpy")
def _late_update(x, k, k_m, q_meas, R, dt, sv, su, L, z):
    """A sample taken at step k_m applied at its time: back to the state stored at k_m, update, and propagate
    again with the gyro samples stored since. False when it was too old to apply."""
    if k - k_m >= L or k_m < 0:
        return False  # older than the ring (cannot happen when the latency fits it): dropped
    slot = _RING + (k_m % L) * _SLOT
    for i in range(43):
        x[i] = x[slot + i]
    _update(x, q_meas, R, z)
    for kk in range(k_m + 1, k + 1):
        s = _RING + (kk % L) * _SLOT
        _propagate(x, x[s + 43 : s + 46], dt, sv, su)
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _monitor(x, m, z, gain, threshold, reset_var):
    """The bias monitor, after an update: the running mean of the normalised innovations (white with zero mean
    while the filter's model holds) leaves ±threshold on some axis when the gyro bias jumps; the bias covariance is
    then reset to ``reset_var`` (its correlation with the attitude dropped), so the filter learns the new bias at
    the star tracker's rate instead of its random walk's."""
    alarm = False
    for i in range(3):
        x[m + i] += gain * (z[i] - x[m + i])
        alarm = alarm or abs(x[m + i]) > threshold
    if not alarm:
        return
    P = x[_P : _P + 36].reshape((6, 6))
    for r in range(3):
        for c in range(3):
            P[r, 3 + c], P[3 + r, c] = 0.0, 0.0
            P[3 + r, 3 + c] = reset_var if r == c else 0.0
        x[m + r] = 0.0
    x[m + 3] += 1.0


@njit(cache=True, inline="always", error_model="numpy")
def _store_gyro(x, k, w_gyro, L):
    s = _RING + (k % L) * _SLOT
    for i in range(3):
        x[s + 43 + i] = w_gyro[i]


@njit(cache=True, inline="always", error_model="numpy")
def _store_state(x, k, L):
    s = _RING + (k % L) * _SLOT
    for i in range(43):
        x[s + i] = x[i]


@njit(cache=True, inline="always", error_model="numpy")
def _initialise(x, q_meas, R, p0_bias):
    for i in range(4):
        x[_Q + i] = q_meas[i]
    for i in range(x.size - _B):  # (the ring and the monitor too)
        x[_B + i] = 0.0
    P = x[_P : _P + 36].reshape((6, 6))
    for r in range(3):
        for c in range(3):
            P[r, c] = R[r, c]
        P[3 + r, 3 + r] = p0_bias


@njit(cache=True, error_model="numpy")
def mekf_kernel(t, dt, meas, p, state, est, sig):
    """One control step of the MEKF for N satellites (see :class:`MEKF`)."""
    q_st, st_info, w, ws, _, _ = meas
    R_all, noise, ring = p
    s_out, w_out, ws_out = est
    k = round(t / dt)
    L = ring[0]
    m = _RING + L * _SLOT  # the monitor's columns
    z = np.empty(3)
    for j in range(w.shape[0]):
        x = state[j]
        R = R_all[j].reshape((3, 3))
        sv, su = noise[j, 0], noise[j, 1]
        if k == 0:  # the acquisition: q̂ = the first sample (covariance R), β̂ = 0
            _initialise(x, q_st[j], R, noise[j, 2])
        else:
            _propagate(x, w[j], dt, sv, su)
        _store_gyro(x, k, w[j], L)  # before a late update: it propagates through this step's sample too
        if st_info[j, 0] > 0.0 and k > 0:
            k_m = round(st_info[j, 1] / dt)
            applied = True
            if k_m == k:
                _update(x, q_st[j], R, z)
            else:
                applied = _late_update(x, k, k_m, q_st[j], R, dt, sv, su, L, z)
            if applied and noise[j, 3] > 0.0:
                _monitor(x, m, z, noise[j, 3], noise[j, 4], noise[j, 5])
        _store_state(x, k, L)  # after the updates: the state at t_k given every sample taken before t_k
        quat_to_mrp_into(x[_Q : _Q + 4], s_out[j])
        for i in range(3):
            w_out[j, i] = w[j, i] - x[_B + i]
            sig[j, i] = x[_B + i]
            sig[j, 3 + i] = 3.0 * math.sqrt(max(x[_P + 7 * i], 0.0))
            sig[j, 6 + i] = 3.0 * math.sqrt(max(x[_P + 7 * (3 + i)], 0.0))
        sig[j, _SIG_RESETS] = x[m + 3]
        for i in range(ws.shape[1]):
            ws_out[j, i] = ws[j, i]
        _log_sample(j, q_st, st_info, sig)


class MEKF:
    """The multiplicative EKF for attitude and gyro bias of N satellites (see the module docstring).

    Parameters
    ----------
    R_B : (N, 3, 3)
        The star tracker's noise covariance in B, rad² (``SensorSuite``: R = √R √R).
    sigma_v, sigma_u : (N,)
        The gyro's angle random walk (rad/√s) and bias rate random walk (rad/s^(3/2)).
    initial_bias_std : float
        1σ of the initial bias error per axis, rad/s (the filter starts with β̂ = 0).
    latency_steps : int
        The largest star-tracker latency, in control steps (the ring of stored steps is one longer).
    monitor_samples : float
        The bias monitor's memory, in star-tracker samples (its running mean's gain is 1/this; 0: no monitor).
    monitor_threshold : float
        The bound on the running mean of the normalised innovations (its 1σ is √(a/(2 − a)) ≈ 0.1 for 50 samples).
    reset_bias_std : float
        1σ of the bias error, rad/s, the monitor resets the bias covariance to.
    """

    name = "mekf"
    kernel = staticmethod(navigate_kernel)

    def __init__(self, R_B, sigma_v, sigma_u, initial_bias_std: float, latency_steps: int,
                 monitor_samples: float = 0.0, monitor_threshold: float = 0.8, reset_bias_std: float = 0.0):
        R = np.asarray(R_B, dtype=float)
        n = R.shape[0]
        if not np.all(np.linalg.eigvalsh(R) > 0):
            raise ValueError("the MEKF needs a star tracker with noise on every axis (R positive definite)")
        self.n = n
        self.L = int(latency_steps) + 1
        gain = 1.0 / monitor_samples if monitor_samples > 0 else 0.0
        noise = np.column_stack([np.broadcast_to(sigma_v, n), np.broadcast_to(sigma_u, n),
                                 np.full(n, float(initial_bias_std) ** 2), np.full(n, gain),
                                 np.full(n, float(monitor_threshold)), np.full(n, float(reset_bias_std) ** 2)])
        self._params = (np.ascontiguousarray(R.reshape(n, 9)), np.ascontiguousarray(noise),
                        np.array([self.L, FILTER], dtype=np.int64))

    @property
    def params(self) -> tuple:
        return self._params

    def initial_state(self, n_sat: int) -> np.ndarray:
        return np.zeros((n_sat, _RING + self.L * _SLOT + _MONITOR))


# ----------------------------------------------------------------------------------------- the analytic truth
def farrenkopf(sigma_n: float, sigma_v: float, sigma_u: float, dt: float) -> tuple[float, float]:
    """Steady-state attitude error variances (pre-update, post-update), rad², of the single-axis filter of a
    gyro (σ_v rad/√s, σ_u rad/s^(3/2)) and an angle sensor (σ_n rad every dt s): Farrenkopf's solution (1978).

    With S_u = σ_u dt^{3/2}/σ_n and S_v = σ_v dt^{1/2}/σ_n, the steady state of the discrete Riccati equation
    reduces to a palindromic quartic in y = √(1 + P⁻/σ_n²), whose root is y + 1/y = ζ,
    ζ = S_u/2 + √(4 + S_v² + S_u²/12); then P⁻ = σ_n² (y² − 1) and P⁺ = σ_n² (1 − 1/y²).
    """
    if not (sigma_n > 0 and dt > 0 and sigma_v >= 0 and sigma_u >= 0):
        raise ValueError("farrenkopf needs sigma_n > 0, dt > 0 and non-negative gyro noise")
    s_u = sigma_u * dt ** 1.5 / sigma_n
    s_v = sigma_v * math.sqrt(dt) / sigma_n
    zeta = 0.5 * s_u + math.sqrt(4.0 + s_v * s_v + s_u * s_u / 12.0)
    y = 0.5 * (zeta + math.sqrt(max(zeta * zeta - 4.0, 0.0)))
    return sigma_n ** 2 * (y * y - 1.0), sigma_n ** 2 * (1.0 - 1.0 / (y * y))
