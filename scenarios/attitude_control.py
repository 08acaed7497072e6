r"""Attitude control of the flexible satellite: references, attitude error, the pptc attitude controller
built from generic pptc chains, and the MRP-feedback baseline.

Mapping to the paper's strict-feedback form (``docs/attitude.md`` has the derivation): one chain per
body axis i (m = 3 chains of order n = 2)

    x₁ = 4 σ_BR           (≈ the rotation angle about each axis, rad; exact to third order)
    x₂ = B(σ_BR) ω_BR_B   (= ẋ₁ exactly, since σ̇ = ¼ B(σ) ω)
    ẋ₁ = x₂               g₁ = 1, θ₁ᵀφ₁ = 0, Δ₁ = 0
    ẋ₂ = g₂ u + θ₂ᵀφ₂ + Δ₂

where u is the commanded ẍ₁ and the torque is computed from u with the nominal inertia J0:

    ω̇_BR* = B⁻¹(u − Ḃ ω_BR),  ω̇_BN* = ω̇_BR* + [BR] ω̇_RN_R − ω_BR × ω_RN_B,  τ = J0 ω̇_BN* + ω_BN × J0 ω_BN.

With J0 = J and rigid panels, ẋ₂ = u exactly. With J0 ≠ J, g₂ = (B J⁻¹J0 B⁻¹)_ii ∈ [g̲₂, ḡ₂]; the
off-diagonal part, the gyroscopic residual ω × (J0 − J)ω and the panels' reaction torque are Δ₂,
the panels being the unmodeled dynamics ξ handled by the dynamic signal r.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import pptc
from sat_model.attitude import cross, dcm_to_mrp, mrp_b_matrix, mrp_error, mrp_to_dcm, skew
from sat_model.params import SatelliteParams

__all__ = [
    "AttitudeError",
    "AttitudeReference",
    "GroundScan",
    "MRPFeedback",
    "PPTCAttitude",
    "PPTCAttitudeGains",
    "SmoothEigenaxisSlew",
    "StepReference",
    "attitude_error",
    "locked_inertia_B",
    "septic_profile",
    "torque_from_acceleration",
]


# ----------------------------------------------------------------------------------------- references
@dataclass(frozen=True)
class AttitudeReference:
    """The reference attitude at one time: sigma_RN, omega_RN_R (rad/s) and its derivative (rad/s²)."""

    sigma_RN: np.ndarray
    omega_RN_R: np.ndarray
    domega_RN_R: np.ndarray


def septic_profile(s: np.ndarray | float):
    """Rest-to-rest shape h(s) = 35s⁴ − 84s⁵ + 70s⁶ − 20s⁷ on [0, 1] with h', h'', h''' = 0 at both ends.

    Returns (h, h', h'') as functions of s (derivatives with respect to s).
    """
    s = np.clip(s, 0.0, 1.0)
    h = s**4 * (35 - 84 * s + 70 * s**2 - 20 * s**3)
    dh = 140 * s**3 * (1 - s) ** 3
    ddh = 420 * s**2 * (1 - s) ** 2 * (1 - 2 * s)
    return h, dh, ddh


@dataclass(frozen=True)
class SmoothEigenaxisSlew:
    """Rest-to-rest eigen-axis rotation from N by ``angle`` about ``axis`` over [0, duration] (septic profile).

    The rotation axis is fixed in N and in R, so omega_RN_R = axis·θ̇ and its derivative axis·θ̈.
    """

    axis: tuple[float, float, float]
    angle: float  # rad
    duration: float  # s

    def __call__(self, t: float) -> AttitudeReference:
        e = np.asarray(self.axis, dtype=float)
        h, dh, ddh = septic_profile(t / self.duration)
        theta = self.angle * h
        return AttitudeReference(
            sigma_RN=e * np.tan(theta / 4.0),
            omega_RN_R=e * self.angle * dh / self.duration,
            domega_RN_R=e * self.angle * ddh / self.duration**2,
        )


@dataclass(frozen=True)
class StepReference:
    """The target attitude from t = 0 (no reference rate): a regulation problem."""

    axis: tuple[float, float, float]
    angle: float  # rad

    def __call__(self, t: float) -> AttitudeReference:
        e = np.asarray(self.axis, dtype=float)
        return AttitudeReference(sigma_RN=e * np.tan(self.angle / 4.0), omega_RN_R=np.zeros(3),
                                 domega_RN_R=np.zeros(3))


def _rot_y(a: float) -> np.ndarray:
    """Passive rotation M_y(a): components in the rotated frame from components in the original."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class GroundScan:
    """[RN] = M_y(θ) M_z(ψ) with ψ = A_z(1 − cos Ω_z t), θ = A_y(1 − cos Ω_y t): starts at N, at rest.

    ω_RN_R = M_y(θ) ψ̇ ẑ + θ̇ ŷ and ω̇_RN_R = M_y(θ) ψ̈ ẑ − θ̇ ŷ × (M_y(θ) ψ̇ ẑ) + θ̈ ŷ.
    """

    amplitude: tuple[float, float]  # (A_y, A_z) rad
    frequency: tuple[float, float]  # (Ω_y, Ω_z) rad/s

    def __call__(self, t: float) -> AttitudeReference:
        (Ay, Az), (wy, wz) = self.amplitude, self.frequency
        th, dth, ddth = Ay * (1 - np.cos(wy * t)), Ay * wy * np.sin(wy * t), Ay * wy**2 * np.cos(wy * t)
        ps, dps, ddps = Az * (1 - np.cos(wz * t)), Az * wz * np.sin(wz * t), Az * wz**2 * np.cos(wz * t)
        My = _rot_y(th)
        y, z = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
        w_z = My @ (dps * z)
        return AttitudeReference(
            sigma_RN=dcm_to_mrp(My @ _rot_z(ps)),
            omega_RN_R=w_z + dth * y,
            domega_RN_R=My @ (ddps * z) - cross(dth * y, w_z) + ddth * y,
        )


# ----------------------------------------------------------------------------------------- attitude error
@dataclass(frozen=True)
class AttitudeError:
    """Body B relative to reference R: sigma_BR (short set), omega_BR_B, and the reference rates in B."""

    sigma_BR: np.ndarray
    omega_BR_B: np.ndarray
    omega_RN_B: np.ndarray
    domega_RN_B: np.ndarray  # [BR] ω̇_RN_R (the B-frame derivative adds −ω_BR × ω_RN_B)
    dcm_BR: np.ndarray


def attitude_error(sigma_BN: np.ndarray, omega_BN_B: np.ndarray, ref: AttitudeReference) -> AttitudeError:
    """sigma_BR = sigma_BN ⊖ sigma_RN (MRP subtraction, switched to the short set |σ| ≤ 1).

    Vectorised: ``sigma_BN`` and ``omega_BN_B`` may have a leading batch axis (N, 3).
    """
    sigma_BR = mrp_error(sigma_BN, ref.sigma_RN)
    dcm_BR = mrp_to_dcm(sigma_BR)
    omega_RN_B = np.einsum("...ij,j->...i", dcm_BR, ref.omega_RN_R)
    return AttitudeError(sigma_BR=sigma_BR, omega_BR_B=omega_BN_B - omega_RN_B, omega_RN_B=omega_RN_B,
                         domega_RN_B=np.einsum("...ij,j->...i", dcm_BR, ref.domega_RN_R), dcm_BR=dcm_BR)


def chain_states(err: AttitudeError) -> np.ndarray:
    """(..., 3, 2): x₁ = 4σ_BR, x₂ = B(σ_BR) ω_BR_B = ẋ₁ for each body axis."""
    B = mrp_b_matrix(err.sigma_BR)
    return np.stack([4.0 * err.sigma_BR, np.einsum("...ij,...j->...i", B, err.omega_BR_B)], axis=-1)


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., :, None] * b[..., None, :]


def torque_from_acceleration(u: np.ndarray, err: AttitudeError, omega_BN_B: np.ndarray, J0: np.ndarray) -> np.ndarray:
    """τ that gives ẍ₁ = u for the rigid body with inertia J0 (the inverse of the mapping above); batched."""
    s, w = err.sigma_BR, err.omega_BR_B
    B = mrp_b_matrix(s)
    ds = 0.25 * np.einsum("...ij,...j->...i", B, w)
    dB = (-2.0 * np.sum(s * ds, axis=-1)[..., None, None] * np.eye(3) + 2.0 * skew(ds)
          + 2.0 * (_outer(ds, s) + _outer(s, ds)))
    rhs = u - np.einsum("...ij,...j->...i", dB, w)
    domega_BR = np.linalg.solve(B, rhs[..., None])[..., 0]
    domega_BN = domega_BR + err.domega_RN_B - cross(w, err.omega_RN_B)
    J0w = np.einsum("...ij,...j->...i", J0, omega_BN_B)
    return np.einsum("...ij,...j->...i", J0, domega_BN) + cross(omega_BN_B, J0w)


def locked_inertia_B(params: SatelliteParams) -> np.ndarray:
    """Inertia of the whole spacecraft with the panels locked at zero angle, about the system centre of mass, B axes."""
    bodies = [(params.hub.mass, np.zeros(3), np.asarray(params.hub.inertia_B, dtype=float))]
    for p in params.panels:
        r = np.asarray(p.hinge_point_B) + p.cm_distance * np.asarray(p.cm_direction_B)
        R = p.dcm_BS
        bodies.append((p.mass, r, R @ np.asarray(p.inertia_S, dtype=float) @ R.T))
    for w in params.wheels:
        a = np.asarray(w.spin_axis_B, dtype=float)
        r = np.asarray(w.position_B, dtype=float)
        I = w.transverse_inertia * (np.eye(3) - np.outer(a, a)) + w.spin_inertia * np.outer(a, a)
        bodies.append((w.mass, r, I))
    M = sum(m for m, _, _ in bodies)
    rc = sum(m * r for m, r, _ in bodies) / M
    J = np.zeros((3, 3))
    for m, r, I in bodies:
        d = r - rc
        J += I + m * ((d @ d) * np.eye(3) - np.outer(d, d))
    return J


# ----------------------------------------------------------------------------------------- controllers
@dataclass(frozen=True)
class MRPFeedback:
    """MRP feedback as flown (Schaub & Junkins, Analytical Mechanics of Space Systems, §8.4):

    τ = −K σ_BR − P ω_BR_B + J0(ω̇_RN_B − ω_BN × ω_RN_B) + ω_BN × J0 ω_BN   (batched over a leading axis).
    """

    K: float  # N m
    P: float  # N m s
    J0: np.ndarray  # (3, 3) or (N, 3, 3)

    def torque(self, t: float, sigma_BN, omega_BN_B, ref: AttitudeReference) -> tuple[np.ndarray, AttitudeError]:
        err = attitude_error(sigma_BN, omega_BN_B, ref)
        J0 = self.J0
        ff = err.domega_RN_B - cross(omega_BN_B, err.omega_RN_B)
        tau = (-self.K * err.sigma_BR - self.P * err.omega_BR_B + np.einsum("...ij,...j->...i", J0, ff)
               + cross(omega_BN_B, np.einsum("...ij,...j->...i", J0, omega_BN_B)))
        return tau, err


@dataclass(frozen=True)
class PPTCAttitudeGains:
    """Design of the pptc attitude controller (per-axis funnels in x₁ = 4σ_BR ≈ angle, radians)."""

    T: float
    rho_0: float  # rad
    rho_T: float  # rad
    upsilon_rho: float
    sigma_bar: float
    upsilon_sigma: float
    varsigma_z: tuple[float, float]
    varsigma_omega: float
    iota_theta: tuple[float, float]
    iota_gamma: float
    epsilon_rate: float
    epsilon_floor: float  # 0: the paper's ε = e^{−at}; > 0: the floored family
    g2_lower: float
    state_scale: float  # s: the chain is x̃ = s·x (180/π: degrees)
    r_decay: float  # c̄ of the dynamic signal
    r_gain: float  # Ῡ(x₁) = r_gain·|x₁|², x₁ in rad
    r_offset: float  # d
    psi_r_weight: float  # ψ̂₂₂(r) = psi_r_weight·r

    def epsilon(self) -> pptc.TimeFunction:
        if self.epsilon_floor > 0:
            return pptc.FlooredExponentialEpsilon(rate=self.epsilon_rate, floor=self.epsilon_floor)
        return pptc.ExponentialEpsilon(rate=self.epsilon_rate)


class PPTCAttitude:
    """The proposed controller on three attitude chains per satellite, for N satellites at once.

    The chains of satellite k are rows 3k, 3k+1, 3k+2 of the controller (m = 3N). It is sampled at the
    control period with a zero-order hold (``PPTCController.advance``).
    """

    def __init__(self, gains: PPTCAttitudeGains, J0: np.ndarray, baseline: pptc.DSCDesign | None = None):
        self.gains = gains
        self.J0 = np.asarray(J0, dtype=float)
        self.n_sat = 1 if self.J0.ndim == 2 else self.J0.shape[0]
        g = gains
        w = g.psi_r_weight
        chain = pptc.StrictFeedbackChain(
            order=2,
            g_lower=(1.0, g.g2_lower),
            regressors=(_no_regressor, _rate_regressor),
            regressor_sizes=(0, 1),
            psi_dynamic=(pptc.zero_bound, lambda xbar, r, t: w * r),
            dynamic_signal=pptc.DynamicSignal(c_bar=g.r_decay, upsilon_bar=lambda x1: g.r_gain * x1 * x1,
                                              d=g.r_offset),
        )
        design = pptc.PPTCDesign.paper(
            T=g.T, rho_0=g.rho_0, rho_T=g.rho_T, sigma_bar=g.sigma_bar, upsilon_sigma=g.upsilon_sigma,
            upsilon_rho=g.upsilon_rho, epsilon=g.epsilon(), varsigma_z=g.varsigma_z, varsigma_omega=g.varsigma_omega,
            iota_theta=g.iota_theta, iota_gamma=g.iota_gamma, state_scale=g.state_scale,
        )
        m = 3 * self.n_sat
        # The chains regulate the error itself: y_d = 0 on every axis.
        ref = pptc.ConstantReference((0.0,) * m)
        self.design = design  # the pptc design: its funnel is also the yardstick of the baselines
        if baseline is None:
            self.ctrl = pptc.PPTCController(chain, design, ref, n_chains=m)
        else:
            # A baseline on the same chains and knowledge (per axis), advanced the same sampled-data way.
            self.ctrl = pptc.AdaptiveDSC(chain, baseline, ref, n_chains=m)
        self.state: np.ndarray | None = None
        self.last: pptc.ControllerSignals | None = None

    def _x(self, err: AttitudeError) -> np.ndarray:
        return chain_states(err).reshape(3 * self.n_sat, 2)

    def reset(self, t0: float, sigma_BN, omega_BN_B, ref: AttitudeReference) -> None:
        self.state = self.ctrl.initial_state(t0, self._x(attitude_error(sigma_BN, omega_BN_B, ref)))

    def torque(self, t: float, sigma_BN, omega_BN_B, ref: AttitudeReference, dt: float):
        """Torque command at t, and advance the controller state over [t, t + dt] with the measurement held."""
        err = attitude_error(sigma_BN, omega_BN_B, ref)
        self.state, sig = pptc.sampled_step(self.ctrl, t, self.state, self._x(err), dt)
        self.last = sig
        u = sig.u.reshape(np.shape(err.sigma_BR))
        return torque_from_acceleration(u, err, omega_BN_B, self.J0), err, sig


def _no_regressor(xbar: np.ndarray, t: float) -> np.ndarray:
    return np.zeros((xbar.shape[0], 0))


def _rate_regressor(xbar: np.ndarray, t: float) -> np.ndarray:
    return xbar[:, 1:2]  # φ₂ = x₂: rate-proportional residual (damping, gyroscopic terms)
