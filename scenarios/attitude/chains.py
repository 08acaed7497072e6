r"""The attitude chains: the mapping of the flexible spacecraft to the paper's strict-feedback form.

One chain per body axis i (m = 3 chains per satellite, order n = 2; ``docs/attitude.md`` derives it)::

    x₁ = 4 σ_BR           (≈ the rotation angle about each axis, rad; exact to third order)
    x₂ = B(σ_BR) ω_BR_B   (= ẋ₁ exactly, since σ̇ = ¼ B(σ) ω)
    ẋ₁ = x₂               g₁ = 1, θ₁ᵀφ₁ = 0, Δ₁ = 0
    ẋ₂ = g₂ u + θ₂ᵀφ₂ + Δ₂

where u is the commanded ẍ₁; the torque that realises it with the nominal inertia J0 is::

    ω̇_BR* = B⁻¹(u − Ḃ ω_BR),  ω̇_BN* = ω̇_BR* + [BR] ω̇_RN_R − ω_BR × ω_RN_B,
    τ = J0 ω̇_BN* + ω_BN × (J0 ω_BN + h_w),   h_w = Σ_w J_s,w Ω_w a_w (reaction wheels; 0 without)

The chains know (:class:`AttitudeChain`): φ₁ = none, φ₂ = x₂ (a rate-proportional residual);
ψ̂₂₂ = w·r with the dynamic signal ṙ = −c̄ r + g·x₁² + d for the panels (the unmodeled dynamics ξ).

Every kernel here works on one satellite (or on every satellite of a batch, for the ``*_all`` ones)
and is the only implementation: the compiled controllers call them, and the Python helpers
(:func:`chain_states`) call them too; the tests compare them with numpy written differently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

import pptc
from pptc._validate import nonnegative, positive
from sat_model.attitude_kernels import cross_into, mrp_b_matrix_into, mrp_subtract_into, mrp_to_dcm_into
from scenarios.attitude.guidance import AttitudeReference
from scenarios.attitude.navigation import Estimate

__all__ = [
    "AttitudeChain",
    "attitude_error_into",
    "chain_inputs_all",
    "chain_states",
    "chain_states_into",
    "known_all",
    "nominal_model",
    "nominal_row",
    "reference_array",
    "torque_map_into",
    "torques_all",
    "wheel_momentum_into",
]

_OPTS = dict(cache=True, inline="always", error_model="numpy")
ERR_SIGMA_BR, ERR_OMEGA_BR_B, ERR_OMEGA_RN_B, ERR_DOMEGA_RN_B = range(4)  # rows of an attitude error (4, 3)
# The scalars of the chain controllers' design vectors: s, c̄, d, ψ̂₂₂ weight, Ῡ gain.
S, C_BAR, D, PSI_W, R_GAIN = range(5)


# ----------------------------------------------------------------------------------------- attitude error, torque
@njit(**_OPTS)
def attitude_error_into(sigma_BN, omega_BN_B, ref, err, ws):
    """Body B relative to reference R, rows of ``err`` (4, 3): σ_BR (short set), ω_BR_B, ω_RN_B = [BR]ω_RN_R and
    [BR]ω̇_RN_R (the B-frame derivative of ω_RN_B adds −ω_BR × ω_RN_B). ``ws``: scratch, (≥ 3, 3)."""
    dcm = ws[0:3]
    mrp_subtract_into(sigma_BN, ref[0], err[ERR_SIGMA_BR])
    mrp_to_dcm_into(err[ERR_SIGMA_BR], dcm)
    for i in range(3):
        w = dcm[i, 0] * ref[1, 0] + dcm[i, 1] * ref[1, 1] + dcm[i, 2] * ref[1, 2]
        err[ERR_OMEGA_RN_B, i] = w
        err[ERR_OMEGA_BR_B, i] = omega_BN_B[i] - w
        err[ERR_DOMEGA_RN_B, i] = dcm[i, 0] * ref[2, 0] + dcm[i, 1] * ref[2, 1] + dcm[i, 2] * ref[2, 2]


@njit(**_OPTS)
def chain_states_into(err, x, ws):
    """x (3, 2): x₁ = 4σ_BR, x₂ = B(σ_BR) ω_BR_B = ẋ₁ for each body axis. ``ws``: scratch, (≥ 3, 3)."""
    B = ws[0:3]
    s = err[ERR_SIGMA_BR]
    w = err[ERR_OMEGA_BR_B]
    mrp_b_matrix_into(s, B)
    for i in range(3):
        x[i, 0] = 4.0 * s[i]
        x[i, 1] = B[i, 0] * w[0] + B[i, 1] * w[1] + B[i, 2] * w[2]


@njit(**_OPTS)
def wheel_momentum_into(G, Js, wheel_speed, h):
    """h_w = Σ_w J_s,w Ω_w a_w in B (N m s): the wheels' spin momentum relative to the hub (0 without wheels)."""
    for i in range(3):
        acc = 0.0
        for w in range(wheel_speed.shape[0]):
            acc += G[i, w] * (Js[w] * wheel_speed[w])
        h[i] = acc


@njit(**_OPTS)
def torque_map_into(u, err, omega_BN_B, J0, h_w, tau, ws):
    """τ that gives ẍ₁ = u (3,) for the rigid body of inertia J0 with wheel momentum h_w (the mapping above).

    B(σ)⁻¹ = B(σ)ᵀ/(1 + σ²)² (B is (1 + σ²) times a rotation), Ḃ = −2(σᵀσ̇) I + 2[σ̇×] + 2(σ̇σᵀ + σσ̇ᵀ).
    ``ws``: scratch, (≥ 9, 3).
    """
    s = err[ERR_SIGMA_BR]
    w = err[ERR_OMEGA_BR_B]
    B = ws[0:3]
    mrp_b_matrix_into(s, B)
    ds, rhs, wxr, dw, H, gyro = ws[3], ws[4], ws[5], ws[6], ws[7], ws[8]
    for i in range(3):
        ds[i] = 0.25 * (B[i, 0] * w[0] + B[i, 1] * w[1] + B[i, 2] * w[2])  # σ̇ = ¼ B ω
    sds = s[0] * ds[0] + s[1] * ds[1] + s[2] * ds[2]
    for i in range(3):
        # (Ḃ ω)_i = −2(σᵀσ̇) ω_i + 2(σ̇ × ω)_i + 2 σ̇_i (σᵀω) + 2 σ_i (σ̇ᵀω)
        cr = ds[(i + 1) % 3] * w[(i + 2) % 3] - ds[(i + 2) % 3] * w[(i + 1) % 3]
        dBw = (-2.0 * sds * w[i] + 2.0 * cr + 2.0 * ds[i] * (s[0] * w[0] + s[1] * w[1] + s[2] * w[2])
               + 2.0 * s[i] * (ds[0] * w[0] + ds[1] * w[1] + ds[2] * w[2]))
        rhs[i] = u[i] - dBw
    n2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2]
    inv = 1.0 / ((1.0 + n2) * (1.0 + n2))
    cross_into(w, err[ERR_OMEGA_RN_B], wxr)
    for i in range(3):
        dw_br = (B[0, i] * rhs[0] + B[1, i] * rhs[1] + B[2, i] * rhs[2]) * inv  # B⁻¹ rhs
        dw[i] = dw_br + err[ERR_DOMEGA_RN_B, i] - wxr[i]
    for i in range(3):
        H[i] = J0[i, 0] * omega_BN_B[0] + J0[i, 1] * omega_BN_B[1] + J0[i, 2] * omega_BN_B[2] + h_w[i]
    cross_into(omega_BN_B, H, gyro)
    for i in range(3):
        tau[i] = J0[i, 0] * dw[0] + J0[i, 1] * dw[1] + J0[i, 2] * dw[2] + gyro[i]


# ----------------------------------------------------------------------------------------- the chains' knowledge
@njit(cache=True, error_model="numpy")
def rate_regressor(xbar, t):
    """φ₂(x̄₂) = x₂: a rate-proportional residual (damping, the gyroscopic terms at small rates); (m, 1)."""
    return np.ascontiguousarray(xbar[:, 1:2])


@njit(cache=True, error_model="numpy")
def no_regressor(xbar, t):
    """φ₁: none (step 1 is exact); (m, 0)."""
    return np.zeros((xbar.shape[0], 0))


@njit(**_OPTS)
def panel_bound(r, weight):
    """ψ̂₂₂(r) = w·r: the bound of the panels' reaction in step 2, from the dynamic signal r."""
    return weight * r


@njit(**_OPTS)
def panel_drive(x1, gain):
    """Ῡ(x₁) = g·x₁² (x₁ in rad): what drives the dynamic signal of the panels."""
    return gain * x1 * x1


@dataclass(frozen=True)
class AttitudeChain:
    """What the chain controllers know of one body axis besides J0 (the mapping in the module docstring).

    Parameters
    ----------
    g2_lower : float
        g̲₂ > 0, the lower bound of g₂ = (B J⁻¹J0 B⁻¹)_ii (g₁ = 1 exactly).
    r_decay, r_gain, r_offset : float
        The dynamic signal of the panels ṙ = −c̄ r + g·x₁² + d: c̄ > 0 (1/s), g ≥ 0 (1/(s rad²)), d ≥ 0 (1/s).
    psi_r_weight : float
        w ≥ 0 in ψ̂₂₂(r) = w·r.
    """

    g2_lower: float
    r_decay: float
    r_gain: float
    r_offset: float
    psi_r_weight: float

    def __post_init__(self):
        object.__setattr__(self, "g2_lower", positive("g2_lower", self.g2_lower))
        object.__setattr__(self, "r_decay", positive("r_decay", self.r_decay))
        for name in ("r_gain", "r_offset", "psi_r_weight"):
            object.__setattr__(self, name, nonnegative(name, getattr(self, name)))

    def strict_feedback(self) -> pptc.StrictFeedbackChain:
        """The chain as pptc sees it; its callables evaluate the same kernels as the compiled loop."""
        w, g = self.psi_r_weight, self.r_gain
        return pptc.StrictFeedbackChain(
            order=2,
            g_lower=(1.0, self.g2_lower),
            regressors=(no_regressor, rate_regressor),
            regressor_sizes=(0, 1),
            psi_dynamic=(pptc.zero_bound, lambda xbar, r, t: panel_bound(np.asarray(r, dtype=float), w)),
            dynamic_signal=pptc.DynamicSignal(c_bar=self.r_decay, d=self.r_offset,
                                              upsilon_bar=lambda x1: panel_drive(np.asarray(x1, dtype=float), g)),
        )

    def scalars(self, scale: float) -> np.ndarray:
        """(s, c̄, d, w, g): the scalars of the compiled chain controllers."""
        return np.array([scale, self.r_decay, self.r_offset, self.psi_r_weight, self.r_gain])


@njit(**_OPTS)
def known_all(x, state, o_r, scal, phi_sq, psi, ups):
    """The chains' known functions at (x, r = state[o_r:]): φ_iᵀφ_i, ψ̂_i1 + ψ̂_i2 and Ῡ(x₁), as the law takes them."""
    for k in range(x.shape[0]):
        phi_sq[k, 0] = 0.0  # φ₁ᵀφ₁: no regressor
        phi_sq[k, 1] = x[k, 1] * x[k, 1]  # φ₂ᵀφ₂ = x₂²
        psi[k, 0] = 0.0
        psi[k, 1] = 0.0 + panel_bound(state[o_r + k], scal[PSI_W])  # ψ̂₂₁ + ψ̂₂₂
        ups[k] = panel_drive(x[k, 0], scal[R_GAIN])


# ----------------------------------------------------------------------------------------- the nominal model
@njit(**_OPTS)
def nominal_row(row, n_wheels):
    """Views of one row of a nominal model: J0 (3, 3), wheel axes G (3, W), wheel spin inertias J_s (W,)."""
    w = n_wheels
    return row[0:9].reshape((3, 3)), row[9 : 9 + 3 * w].reshape((3, w)), row[9 + 3 * w : 9 + 4 * w]


def nominal_model(J0: np.ndarray, wheel_axes_B: np.ndarray | None = None,
                  wheel_spin_inertia: np.ndarray | None = None) -> np.ndarray:
    """The (N, 9 + 4W) model rows of N spacecraft (read-only): J0 (N, 3, 3) row by row and, with reaction wheels,
    their spin axes in B (N, 3, W) row by row and spin inertias (N, W)."""
    J0 = np.asarray(J0, dtype=float)
    if J0.ndim != 3 or J0.shape[1:] != (3, 3) or not np.all(np.isfinite(J0)):
        raise ValueError(f"J0 must be a finite (N, 3, 3) array, got shape {J0.shape}")
    n = J0.shape[0]
    G = np.zeros((n, 3, 0)) if wheel_axes_B is None else np.asarray(wheel_axes_B, dtype=float)
    Js = np.zeros((n, 0)) if wheel_spin_inertia is None else np.asarray(wheel_spin_inertia, dtype=float)
    if G.shape[:2] != (n, 3) or Js.shape != (n, G.shape[2]) or not (np.all(np.isfinite(G)) and np.all(Js > 0)):
        raise ValueError(f"wheel_axes_B must be finite (N, 3, W) and wheel_spin_inertia positive (N, W) with N = {n},"
                         f" got {G.shape} and {Js.shape}")
    model = np.concatenate([J0.reshape(n, 9), G.reshape(n, -1), Js], axis=1)
    model.flags.writeable = False
    return model


@njit(**_OPTS)
def chain_inputs_all(est, ref, err, x):
    """Attitude errors (N, 4, 3) and chain states (3N, 2) of every satellite (rows 3j..3j+2: satellite j)."""
    sigma_BN, omega_BN_B, _ = est
    ws = np.empty((3, 3))
    for j in range(sigma_BN.shape[0]):
        attitude_error_into(sigma_BN[j], omega_BN_B[j], ref, err[j], ws)
        chain_states_into(err[j], x[3 * j : 3 * j + 3], ws)


@njit(**_OPTS)
def torques_all(est, err, u, model, cmd):
    """τ of every satellite for the commanded ẍ₁ = u (3N,)."""
    _, omega_BN_B, wheel = est
    h, ws = np.empty(3), np.empty((9, 3))
    for j in range(omega_BN_B.shape[0]):
        J0, G, Js = nominal_row(model[j], wheel.shape[1])
        wheel_momentum_into(G, Js, wheel[j], h)
        torque_map_into(u[3 * j : 3 * j + 3], err[j], omega_BN_B[j], J0, h, cmd[j], ws)


# ----------------------------------------------------------------------------------------- from Python
def reference_array(ref: AttitudeReference) -> np.ndarray:
    """The reference as the kernels take it: (3, 3), rows σ_RN, ω_RN_R, ω̇_RN_R."""
    return np.ascontiguousarray(np.stack([ref.sigma_RN, ref.omega_RN_R, ref.domega_RN_R]), dtype=float)


def as_kernel_estimate(est: Estimate) -> tuple:
    """An estimate as the kernels take it: a plain tuple of C-contiguous float arrays."""
    return tuple(np.ascontiguousarray(a, dtype=float) for a in est)


def chain_states(est: Estimate, ref: AttitudeReference) -> np.ndarray:
    """(3N, 2): x₁ = 4σ_BR, x₂ = B(σ_BR)ω_BR_B of every satellite (rows 3j..3j+2: satellite j)."""
    n = np.shape(est.sigma_BN)[0]
    err, x = np.empty((n, 4, 3)), np.empty((3 * n, 2))
    chain_inputs_all(as_kernel_estimate(est), reference_array(ref), err, x)
    return x
