"""Attitude scenarios on the flexible satellite: ``slew`` (60° about +z_B), ``slew3d`` (120° about (1,1,1)/√3).

One loop owner (:func:`run_attitude`): every control period read the sensors, form the attitude
error, evaluate the controller, command the torque (zero-order hold), advance the physics by
``control.period / physics.timestep`` MuJoCo steps, and log. The controller and the plant never see
each other.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from sat_model.attitude import mrp_error, principal_angle, quat_to_mrp
from sat_model.mjcf import PhysicsOptions
from sat_model.params import Gyro, IdealTorque, SatelliteParams, StarTracker
from sat_model.satellite import SatelliteBatch, SimulationDiverged
from scenarios.attitude_control import (
    GroundScan,
    MRPFeedback,
    PPTCAttitude,
    PPTCAttitudeGains,
    SmoothEigenaxisSlew,
    StepReference,
    locked_inertia_B,
)
from scenarios.registry import RunContext, RunOutput, Scenario

CONFIGS = Path(__file__).parent / "configs"
DEG = math.pi / 180.0


# ----------------------------------------------------------------------------------------- config
@dataclass(frozen=True)
class PhysicsConfig:
    integrator: Literal["RK4", "implicitfast", "Euler", "implicit"] = "RK4"  # MuJoCo integrator
    timestep: float = 1e-3  # s, physics step


@dataclass(frozen=True)
class ControlConfig:
    period: float = 0.01  # s, zero-order hold; a multiple of physics.timestep, 1 ms to 100 ms


@dataclass(frozen=True)
class ReferenceConfig:
    # smooth: septic eigen-axis profile to the target; step: the target from t = 0;
    # scan: a two-axis ground-target scan [RN] = M_y(θ(t)) M_z(ψ(t)), ψ = A_z(1 − cos Ω_z t), θ = A_y(1 − cos Ω_y t)
    profile: Literal["smooth", "step", "scan"] = "smooth"  # smooth (septic eigen-axis) | step | scan
    angle_deg: float = 60.0  # deg, slew angle
    axis: tuple[float, ...] = (0.0, 0.0, 1.0)  # slews: rotation axis in N (= B at t = 0)
    duration: float = 25.0  # s, smooth profile only; must end before controller.T
    scan_amplitude_deg: tuple[float, ...] = (3.0, 5.0)  # (A_y, A_z), scan only
    scan_frequency: tuple[float, ...] = (0.15, 0.1)  # (Ω_y, Ω_z) rad/s: peak rates ≈ 0.45°/s and 0.5°/s


@dataclass(frozen=True)
class ControllerConfig:
    """Controller choice and gains. Funnel values are per axis, in degrees of x₁ = 4σ_BR ≈ angle."""

    kind: Literal["pptc", "mrp-feedback", "dsc", "ppc-exp"] = "pptc"  # the controller
    K: float = 150.0  # N m, MRP feedback (uses the 40 N m budget on the 60° step)
    P: float = 400.0  # N m s, MRP feedback
    T: float = 30.0  # s, prescribed time
    rho_0_deg: float = 1.0  # deg, funnel ρ(0) per axis (eq:mu with μ₀ = ρ₀)
    rho_T_deg: float = 0.005  # deg, funnel ρ(t ≥ T) per axis: √3·ρ_T bounds the pointing error after T
    upsilon_rho: float = 1.0  # υ_ρ, shape of ρ(t)
    sigma_bar: float = 4.0  # σ̄ > 1, final value of the rate function σ₁
    upsilon_sigma: float = 1.0  # υ_σ, shape of σ₁(t)
    varsigma_z: tuple[float, ...] = (0.6, 3.0)  # (ς_z1 > 1/2, ς_z2), 1/s: outer and inner loop gains
    varsigma_omega: float = 1.0  # ς_ω, 1/s, filter gain (eq:filter1)
    iota_theta: tuple[float, ...] = (0.05, 0.05)  # ι_ϑ per step, adaptation gains (eq:theta1, eq:thetan)
    iota_gamma: float = 0.1  # ι_γ, adaptation gain (eq:gamma1)
    epsilon_rate: float = 0.3  # 1/s, ε(t) = ε_min + (1 − ε_min) e^{−a t}
    epsilon_floor: float = 1e-3  # 0: the paper's pure exponential (chatters once ε is tiny)
    g2_lower: float = 0.75  # lower bound of g₂ = (B J⁻¹ J0 B⁻¹)_ii; covers inertia_scale ≥ 0.75
    state_unit_deg: float = 0.005  # the chains see x̃ = x / unit (s = 1/unit): ρ̃_T = 1 keeps the Young terms O(1)
    r_decay: float = 0.5  # c̄ of the dynamic signal ṙ = −c̄ r + r_gain·x₁² + r_offset (panels as ξ)
    r_gain: float = 1.0  # 1/(s rad²), Ῡ(x₁) = r_gain·x₁²
    r_offset: float = 1e-3  # 1/s, d
    psi_r_weight: float = 1.0  # ψ̂₂₂(r) = psi_r_weight·r
    # baselines on the same chains (pptc.baselines.AdaptiveDSC, x in rad): dsc = conventional adaptive DSC,
    # ppc-exp = the same with s₁ = atanh(e/ρ) and ρ = (ρ₀ − ρ_T)e^{−lt} + ρ_T, l = −ln(0.01)/T
    dsc_k: tuple[float, ...] = (0.6, 3.0)  # 1/s, constant gains k₁, k₂ (dsc); ppc-exp uses k₁·ρ_T (rad)
    dsc_a: tuple[float, ...] = (1.0, 1.0)  # Young's constants a_i of the adaptive bound
    dsc_tau: float = 0.05  # s, linear filter time constant τ
    dsc_iota: tuple[float, ...] = (0.05, 0.05)  # adaptation gains ι_i
    dsc_sigma: tuple[float, ...] = (0.1, 0.1)  # 1/s, standard (constant) σ-modification
    dsc_eta: tuple[float, ...] = (1e-3, 1e-3)  # η_i of the robust terms ν tanh(κ s ν/η)


@dataclass(frozen=True)
class UncertaintyConfig:
    inertia_scale: tuple[float, ...] = (1.0, 1.0, 1.0)  # J0 = J_locked · diag(inertia_scale)
    panel_stiffness_scale: float = 1.0  # true panel stiffness = nominal × this (the controller ignores panels)


@dataclass(frozen=True)
class ActuatorConfig:
    torque_limit: float = 40.0  # N m per body axis


@dataclass(frozen=True)
class DisturbanceConfig:
    constant_B: tuple[float, ...] = (0.0, 0.0, 0.0)  # N m
    amplitude_B: tuple[float, ...] = (0.0, 0.0, 0.0)  # N m
    frequency: float = 0.0  # rad/s


@dataclass(frozen=True)
class SensorConfig:
    star_tracker_noise: float = 0.0  # rad, 1σ per axis
    gyro_noise: float = 0.0  # rad/s, 1σ
    gyro_bias_B: tuple[float, ...] = (0.0, 0.0, 0.0)  # rad/s


@dataclass(frozen=True)
class SlewConfig:
    """A rest-to-rest slew of the default flexible spacecraft (SI units, angles in degrees where named _deg)."""

    t_final: float = 60.0  # s
    spacecraft: str = "default_spacecraft.toml"  # file in scenarios/configs/, or a path
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    precision_deg: float = 0.01  # target: pointing error for all t ≥ T
    margin_target: float = 0.1  # target: funnel_margin_min

    def __post_init__(self):
        if not self.t_final > 0:
            raise ValueError(f"t_final must be > 0, got {self.t_final}")
        if not self.physics.timestep > 0:
            raise ValueError(f"physics.timestep must be > 0, got {self.physics.timestep}")
        p, h = self.control.period, self.physics.timestep
        if not 1e-3 - 1e-12 <= p <= 0.1 + 1e-12:
            raise ValueError(f"control.period must be in [0.001, 0.1] s, got {p}")
        if abs(p / h - round(p / h)) > 1e-9 or round(p / h) < 1:
            raise ValueError(f"control.period must be a whole multiple of physics.timestep={h}, got {p}")
        if len(self.reference.scan_amplitude_deg) != 2 or len(self.reference.scan_frequency) != 2:
            raise ValueError("reference.scan_amplitude_deg and reference.scan_frequency must have 2 entries (y, z)")
        if len(self.reference.axis) != 3 or not np.linalg.norm(self.reference.axis) > 0:
            raise ValueError(f"reference.axis must be a non-zero 3-vector, got {self.reference.axis}")
        for name in ("inertia_scale",):
            v = getattr(self.uncertainty, name)
            if len(v) != 3 or not all(x > 0 for x in v):
                raise ValueError(f"uncertainty.{name} must be 3 positive factors, got {v}")
        if not self.uncertainty.panel_stiffness_scale > 0:
            raise ValueError(
                f"uncertainty.panel_stiffness_scale must be > 0, got {self.uncertainty.panel_stiffness_scale}")
        if not self.actuator.torque_limit > 0:
            raise ValueError(f"actuator.torque_limit must be > 0, got {self.actuator.torque_limit}")
        c = self.controller
        if not self.t_final > c.T:
            raise ValueError(f"t_final must be > controller.T = {c.T}, got {self.t_final}")
        if self.reference.profile == "smooth" and not 0 < self.reference.duration <= c.T:
            raise ValueError(f"reference.duration must be in (0, controller.T = {c.T}], got {self.reference.duration}")
        if len(c.varsigma_z) != 2 or len(c.iota_theta) != 2:
            raise ValueError("controller.varsigma_z and controller.iota_theta must have 2 entries (x1 and x2 steps)")
        for name in ("constant_B", "amplitude_B"):
            if len(getattr(self.disturbance, name)) != 3:
                raise ValueError(f"disturbance.{name} must have 3 entries")
        if len(self.sensors.gyro_bias_B) != 3:
            raise ValueError("sensors.gyro_bias_B must have 3 entries")


# ----------------------------------------------------------------------------------------- building
def spacecraft_params(cfg: SlewConfig, seed: int) -> SatelliteParams:
    path = Path(cfg.spacecraft)
    if not path.is_absolute() and not path.exists():
        path = CONFIGS / cfg.spacecraft
    p = SatelliteParams.from_toml(path)
    k = cfg.uncertainty.panel_stiffness_scale
    panels = tuple(dataclasses.replace(pan, stiffness=pan.stiffness * k) for pan in p.panels)
    actuator = p.actuator
    if isinstance(actuator, IdealTorque):
        actuator = IdealTorque(torque_limit=(cfg.actuator.torque_limit,) * 3)
    sensors = dataclasses.replace(
        p.sensors,
        star_tracker=StarTracker(noise_std=cfg.sensors.star_tracker_noise),
        gyro=Gyro(noise_std=cfg.sensors.gyro_noise, bias_B=tuple(cfg.sensors.gyro_bias_B)),
        seed=seed,
    )
    disturbance = dataclasses.replace(p.disturbance, constant_B=tuple(cfg.disturbance.constant_B),
                                      amplitude_B=tuple(cfg.disturbance.amplitude_B),
                                      frequency=cfg.disturbance.frequency)
    return dataclasses.replace(p, panels=panels, actuator=actuator, sensors=sensors, disturbance=disturbance)


def pptc_gains(c: ControllerConfig) -> PPTCAttitudeGains:
    return PPTCAttitudeGains(
        T=c.T, rho_0=c.rho_0_deg * DEG, rho_T=c.rho_T_deg * DEG, upsilon_rho=c.upsilon_rho, sigma_bar=c.sigma_bar,
        upsilon_sigma=c.upsilon_sigma, varsigma_z=tuple(c.varsigma_z), varsigma_omega=c.varsigma_omega,
        iota_theta=tuple(c.iota_theta), iota_gamma=c.iota_gamma, epsilon_rate=c.epsilon_rate,
        epsilon_floor=c.epsilon_floor, g2_lower=c.g2_lower, state_scale=1.0 / (c.state_unit_deg * DEG),
        r_decay=c.r_decay,
        r_gain=c.r_gain, r_offset=c.r_offset, psi_r_weight=c.psi_r_weight,
    )


def dsc_design(c: ControllerConfig):
    """The DSC / exponential-funnel PPC baselines of ``controller.kind``, or None for pptc and MRP feedback."""
    import pptc

    if c.kind not in ("dsc", "ppc-exp"):
        return None
    k = tuple(c.dsc_k)
    funnel = None
    if c.kind == "ppc-exp":
        rho_0, rho_T = c.rho_0_deg * DEG, c.rho_T_deg * DEG
        funnel = pptc.ExponentialFunnel(rho_0=rho_0, rho_inf=rho_T, rate=-math.log(0.01) / c.T)
        k = (k[0] * rho_T, k[1])  # s₁ = atanh(e/ρ) is dimensionless: α₁ = −k₁ s₁ needs a rate scale
    report = pptc.performance_function(c.rho_0_deg * DEG, c.rho_T_deg * DEG, c.T, c.upsilon_rho)
    return pptc.DSCDesign(k=k, a=tuple(c.dsc_a), tau=c.dsc_tau, iota=tuple(c.dsc_iota), sigma=tuple(c.dsc_sigma),
                          eta=tuple(c.dsc_eta), funnel=funnel, report_funnel=None if funnel else report)


def build_reference(r: ReferenceConfig):
    if r.profile == "scan":
        return GroundScan(amplitude=tuple(a * DEG for a in r.scan_amplitude_deg), frequency=tuple(r.scan_frequency))
    axis = np.asarray(r.axis, dtype=float)
    axis = tuple((axis / np.linalg.norm(axis)).tolist())
    if r.profile == "smooth":
        return SmoothEigenaxisSlew(axis=axis, angle=r.angle_deg * DEG, duration=r.duration)
    return StepReference(axis=axis, angle=r.angle_deg * DEG)


# ----------------------------------------------------------------------------------------- the loop
def run_attitude(cfg: SlewConfig, ctx: RunContext) -> RunOutput:
    """Run one attitude maneuver; returns metrics and time series (SI units)."""
    params = spacecraft_params(cfg, ctx.seed)
    return run_attitude_batch(cfg, [params], np.array([cfg.uncertainty.inertia_scale]), ctx)[0]


class _Timer:
    """Wall time per phase of the loop (µs per control step are reported in the metrics)."""

    def __init__(self):
        self.total = {"sense_control": 0.0, "physics": 0.0, "logging": 0.0}
        self.t = time.perf_counter()

    def lap(self, phase: str) -> None:
        now = time.perf_counter()
        self.total[phase] += now - self.t
        self.t = now


def run_attitude_batch(cfg: SlewConfig, params: list[SatelliteParams], inertia_scale: np.ndarray,
                       ctx: RunContext, *, nominal_inertia: np.ndarray | None = None,
                       initial_sigma_BN: np.ndarray | None = None,
                       initial_omega_BN_B: np.ndarray | None = None) -> list[RunOutput]:
    """Run the maneuver of ``cfg`` for N satellites at once (one MuJoCo model, one controller of 3N chains).

    ``params[k]`` is satellite k's true spacecraft. The controller's nominal inertia is
    ``nominal_inertia[k]`` (N, 3, 3) when given, else J0 = J_locked,k · diag(inertia_scale[k]).
    ``initial_sigma_BN`` and ``initial_omega_BN_B`` (N, 3) set the initial hub state (default: at rest
    at N). A satellite whose funnel breaks (or whose command goes non-finite) keeps its data up to that
    step and gets zero torque from then on; the others go on. The satellites share one model but
    never touch (all at the origin: MuJoCo's rounding then does not depend on the batch position),
    so results equal N separate runs with the same parameters.
    """
    n_sat = len(params)
    batch = SatelliteBatch(params, options=PhysicsOptions(integrator=cfg.physics.integrator,
                                                          timestep=cfg.physics.timestep), spacing=0.0)
    if nominal_inertia is not None:
        J0 = np.asarray(nominal_inertia, dtype=float)
        if J0.shape != (n_sat, 3, 3):
            raise ValueError(f"nominal_inertia must have shape ({n_sat}, 3, 3), got {J0.shape}")
    else:
        J0 = np.stack([locked_inertia_B(p) @ np.diag(sc) for p, sc in zip(params, inertia_scale, strict=True)])
    ref_fn = build_reference(cfg.reference)
    # pointing error: to the final target of a slew; to the moving reference when tracking
    target = None
    if cfg.reference.profile != "scan":
        target = StepReference(axis=ref_fn.axis, angle=ref_fn.angle)(0.0).sigma_RN
    c = cfg.controller
    pp = PPTCAttitude(pptc_gains(c), J0, baseline=dsc_design(c))
    # the funnel that stops a run (pptc, ppc-exp: their own) or only measures it (mrp-feedback, dsc: the pptc one)
    has_funnel = c.kind in ("pptc", "ppc-exp")
    funnel = pp.ctrl.funnel if c.kind == "ppc-exp" else pp.design.funnel
    mrp = MRPFeedback(K=c.K, P=c.P, J0=J0) if c.kind == "mrp-feedback" else None

    batch.reset(sigma_BN=np.zeros((n_sat, 3)) if initial_sigma_BN is None else initial_sigma_BN,
                omega_BN_B=np.zeros((n_sat, 3)) if initial_omega_BN_B is None else initial_omega_BN_B)
    dt = cfg.control.period
    n_sub = round(dt / cfg.physics.timestep)
    N = round(cfg.t_final / dt) + 1
    P = batch.n_panels

    def arr(*shape):
        return np.full((n_sat, N, *shape), np.nan)

    log = {"t": np.full(N, np.nan), "sigma_BN": arr(3), "sigma_RN": np.full((N, 3), np.nan), "omega_BN_B": arr(3),
           "omega_RN_B": arr(3), "torque_B": arr(3), "torque_cmd_B": arr(3), "e": arr(3),
           "rho": np.full((N, 3), np.nan), "sigma_BR": arr(3), "panel_angle": arr(P), "panel_rate": arr(P),
           "pointing_error_deg": arr(), "q_BN": arr(4), "wheel_speed": arr(batch.n_wheels)}
    if mrp is None:
        log.update({"z": arr(3, 2), "omega": arr(3, 1), "theta_hat": arr(3, 2), "gamma_hat": arr(3, 1),
                    "r": arr(3), "u": arr(3), "sigma1": np.full(N, np.nan), "sigma2": np.full(N, np.nan)})
    status = ["completed"] * n_sat
    message = [""] * n_sat
    stop = np.full(n_sat, N)  # samples kept per satellite
    alive = np.ones(n_sat, dtype=bool)
    limit = cfg.actuator.torque_limit
    k_last = -1
    timer = _Timer()
    try:
        for k in range(N):
            t = k * dt
            meas = batch.read_sensors()
            sigma_meas, omega_meas = meas.sigma_BN, meas.omega_BN_B
            ref = ref_fn(t)
            if mrp is None:
                if k == 0:
                    pp.reset(t, sigma_meas, omega_meas, ref)
                tau, err, sig = pp.torque(t, sigma_meas, omega_meas, ref, dt)
            else:
                tau, err = mrp.torque(t, sigma_meas, omega_meas, ref)
            tau_applied = np.where(alive[:, None] & np.isfinite(tau), np.clip(tau, -limit, limit), 0.0)
            batch.set_torque(tau_applied)
            timer.lap("sense_control")
            # log the true state (the sensors may be noisy); derived series are computed after the loop
            q_BN = batch.q_BN
            sigma_BR_true = mrp_error(quat_to_mrp(q_BN), ref.sigma_RN)
            log["t"][k] = t
            log["q_BN"][:, k] = q_BN
            log["sigma_RN"][k] = ref.sigma_RN
            log["omega_BN_B"][:, k] = batch.omega_BN_B
            log["omega_RN_B"][:, k] = err.omega_RN_B
            log["torque_B"][:, k] = batch.torque_B  # what the actuator applies (wheels: −G u after their limits)
            log["wheel_speed"][:, k] = batch.wheel_speed
            log["torque_cmd_B"][:, k] = tau
            log["sigma_BR"][:, k] = sigma_BR_true
            e = 4.0 * sigma_BR_true
            log["e"][:, k] = e
            rho = funnel.value(t)
            log["rho"][k] = rho
            log["panel_angle"][:, k] = batch.panel_angle
            log["panel_rate"][:, k] = batch.panel_rate
            if mrp is None:
                _, th, ga, r = pp.ctrl.layout.unpack(pp.state)
                log["z"][:, k] = sig.z.reshape(n_sat, 3, 2)
                log["omega"][:, k] = sig.omega.reshape(n_sat, 3, 1)
                log["u"][:, k] = sig.u.reshape(n_sat, 3)
                log["theta_hat"][:, k] = th.reshape(n_sat, 3, 2)
                if ga.size:  # the baselines have no γ̂
                    log["gamma_hat"][:, k] = ga.reshape(n_sat, 3, 1)
                log["r"][:, k] = r[:, 0].reshape(n_sat, 3)
                log["sigma1"][k], log["sigma2"][k] = sig.sigma1, sig.sigma2
            k_last = k
            # A funnel stops the runs that have one; for the others it is only the yardstick of funnel_margin_min.
            breach = np.any(np.abs(e) >= rho, axis=1) if has_funnel else np.zeros(n_sat, dtype=bool)
            for j in np.flatnonzero(alive & (breach | ~np.all(np.isfinite(tau), axis=1))):
                ratio = np.abs(e) / rho
                alive[j] = False
                stop[j] = k + 1
                if breach[j]:  # the funnel first: at the barrier the law itself goes non-finite
                    i = int(np.argmax(ratio[j]))
                    status[j] = "funnel_breached"
                    message[j] = (f"funnel breached at t = {t:.6g} s on axis {'xyz'[i]}:"
                                  f" |e| = {abs(e[j, i]) / DEG:.5g}° >= rho = {rho / DEG:.5g}°")
                else:
                    status[j], message[j] = "non_finite", f"non-finite torque command at t = {t:.6g} s"
            timer.lap("logging")
            if not alive.any():
                break
            if k < N - 1:
                batch.step(n_sub)
            timer.lap("physics")
            if ctx.progress is not None and k % 100 == 0:
                ctx.progress(t, cfg.t_final)
    except KeyboardInterrupt:
        for j in np.flatnonzero(alive):
            status[j] = "interrupted"
            message[j] = f"interrupted by the user at t = {log['t'][max(k_last, 0)]:.6g} s"
    except SimulationDiverged as exc:
        for j in np.flatnonzero(alive):
            status[j], message[j] = "non_finite", f"physics diverged: {exc}"
    kept = slice(0, k_last + 1)
    log["sigma_BN"][:, kept] = quat_to_mrp(log["q_BN"][:, kept])
    log["pointing_error_deg"][:, kept] = principal_angle(
        log["sigma_BR"][:, kept] if target is None else mrp_error(log["sigma_BN"][:, kept], target)) / DEG
    steps = max(k_last + 1, 1)
    timing = {f"{name}_us_per_step": 1e6 * v / steps for name, v in timer.total.items()}
    timing["satellites"] = n_sat
    outputs = []
    for j in range(n_sat):
        keep = min(int(stop[j]), k_last + 1)
        series = {name: (a[:keep] if a.shape[0] == N else a[j, :keep]) for name, a in log.items()}
        metrics = attitude_metrics(series, cfg, status[j])
        metrics["timing"] = timing
        st, msg = status[j], message[j]
        if st == "completed":
            missed = [name for name, tgt in metrics["targets"].items() if not tgt["met"]]
            msg = "completed: all targets met" if not missed else f"completed; targets missed: {', '.join(missed)}"
            if missed and has_funnel:
                st = "target_missed"
        outputs.append(RunOutput(status=st, message=msg, metrics=metrics, timeseries=series,
                                 table=attitude_table({c.kind: metrics}),
                                 extra={"config": cfg, "params": params[j]}))
    return outputs


def first_time_below(t: np.ndarray, err: np.ndarray, level: float) -> float | None:
    """First time after which err stays below level (None if it never settles, or nothing was logged)."""
    if err.size == 0:
        return None
    above = np.flatnonzero(err >= level)
    if above.size == 0:
        return float(t[0])
    if above[-1] == err.size - 1:
        return None
    return float(t[above[-1] + 1])


def attitude_metrics(s: dict, cfg: SlewConfig, status: str) -> dict:
    t = s["t"]
    T = cfg.controller.T
    err = s["pointing_error_deg"]
    after = t >= T - 1e-9
    iT = int(np.argmin(np.abs(t - T))) if t.size else 0
    ratio = np.abs(s["e"]) / s["rho"]
    tau = s["torque_B"]
    dt = cfg.control.period
    reached = bool(t.size and t[-1] >= T - 1e-9)
    m = {
        "pointing_error_at_T_deg": float(err[iT]) if reached else None,
        "max_pointing_error_after_T_deg": float(np.max(err[after])) if np.any(after) else None,
        "final_pointing_error_deg": float(err[-1]) if t.size else None,
        "time_below_1deg_s": first_time_below(t, err, 1.0),
        "time_below_0p1deg_s": first_time_below(t, err, 0.1),
        "time_below_0p01deg_s": first_time_below(t, err, 0.01),
        "funnel_margin_min": float(np.min(1.0 - ratio)) if t.size else None,
        "funnel_breached": bool(np.any(ratio >= 1.0)),
        "peak_torque_Nm": float(np.max(np.abs(tau))) if t.size else None,
        "peak_torque_cmd_Nm": float(np.max(np.abs(s["torque_cmd_B"]))) if t.size else None,
        "torque_energy": float(np.sum(tau * tau) * dt),  # ∫‖τ‖² dt, exact for a zero-order hold
        "torque_total_variation": float(np.sum(np.abs(np.diff(tau, axis=0)))),
        "peak_panel_deflection_rad": float(np.max(np.abs(s["panel_angle"]))) if s["panel_angle"].size else 0.0,
        "residual_vibration_rad": float(np.max(np.abs(s["panel_angle"][after]))) if np.any(after) else None,
        "peak_wheel_speed_rad_s": float(np.max(np.abs(s["wheel_speed"]))) if s["wheel_speed"].size else None,
        "sim_time_s": float(t[-1]) if t.size else 0.0,
    }
    prec = m["max_pointing_error_after_T_deg"]
    m["targets"] = {
        "funnel_kept": {"value": not m["funnel_breached"], "met": not m["funnel_breached"] and reached},
        "funnel_margin": {"value": m["funnel_margin_min"], "limit": cfg.margin_target,
                          "met": m["funnel_margin_min"] is not None and m["funnel_margin_min"] >= cfg.margin_target},
        "precision_after_T": {"value": prec, "limit": cfg.precision_deg,
                              "met": prec is not None and prec <= cfg.precision_deg},
        # the applied torque is saturated by construction: the target is that the command never needed it
        "torque_within_limit": {"value": m["peak_torque_cmd_Nm"], "limit": cfg.actuator.torque_limit,
                                "met": m["peak_torque_cmd_Nm"] is not None
                                and m["peak_torque_cmd_Nm"] <= cfg.actuator.torque_limit + 1e-9},
    }
    return m


def attitude_table(rows: dict[str, dict]) -> str:
    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    head = (f"{'controller':<14} {'err@T [deg]':>11} {'max err>T':>10} {'t<1deg':>7} {'t<0.1deg':>8} {'t<0.01':>7}"
            f" {'margin':>7} {'peak tau':>8} {'int tau^2':>10} {'TV(tau)':>9} {'panel pk':>9} {'resid':>9}")
    lines = [head]
    for name, m in rows.items():
        lines.append(
            f"{name:<14} {f(m['pointing_error_at_T_deg'], '11.3e')} {f(m['max_pointing_error_after_T_deg'], '10.3e')}"
            f" {f(m['time_below_1deg_s'], '7.2f')} {f(m['time_below_0p1deg_s'], '8.2f')}"
            f" {f(m['time_below_0p01deg_s'], '7.2f')} {f(m['funnel_margin_min'], '7.3f')}"
            f" {f(m['peak_torque_Nm'], '8.2f')} {m['torque_energy']:>10.4g} {m['torque_total_variation']:>9.4g}"
            f" {m['peak_panel_deflection_rad']:>9.2e} {f(m['residual_vibration_rad'], '9.2e')}"
        )
    return "\n".join(lines)


@dataclass(frozen=True)
class Slew3DConfig(SlewConfig):
    """A 120° rest-to-rest rotation about (1, 1, 1)/√3, prescribed time T = 50 s."""

    t_final: float = 80.0
    reference: ReferenceConfig = field(
        default_factory=lambda: ReferenceConfig(angle_deg=120.0, axis=(1.0, 1.0, 1.0), duration=40.0))
    controller: ControllerConfig = field(default_factory=lambda: ControllerConfig(T=50.0))


@dataclass(frozen=True)
class TrackConfig(SlewConfig):
    """A two-axis ground-target scan with rates near 0.5°/s, prescribed time T = 30 s."""

    t_final: float = 60.0
    reference: ReferenceConfig = field(default_factory=lambda: ReferenceConfig(profile="scan"))


SLEW3D = Scenario(
    name="slew3d",
    summary="Rest-to-rest 120 deg rotation about (1,1,1)/sqrt(3), prescribed time T = 50 s",
    config_type=Slew3DConfig,
    run=run_attitude,
)

TRACK = Scenario(
    name="track",
    summary="Track a two-axis ground-target scan (rates near 0.5 deg/s), prescribed time T = 30 s",
    config_type=TrackConfig,
    run=run_attitude,
)

SLEW = Scenario(
    name="slew",
    summary="Rest-to-rest 60 deg slew about +z_B of the flexible spacecraft, prescribed time T = 30 s",
    config_type=SlewConfig,
    run=run_attitude,
)


# ----------------------------------------------------------------------------------------- recording
def _box_half_sizes(mass: float, inertia) -> np.ndarray:
    """Half sizes of the uniform box with this mass and principal inertia (for display only)."""
    I = np.diag(np.asarray(inertia, dtype=float)) if np.ndim(inertia) == 2 else np.asarray(inertia, dtype=float)
    Ix, Iy, Iz = I
    sq = 6.0 / mass * np.array([Iy + Iz - Ix, Ix + Iz - Iy, Ix + Iy - Iz])
    return 0.5 * np.sqrt(np.maximum(sq, 1e-4))


def _quat_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """xyzw quaternions of rotations by angle (N,) about a fixed unit axis."""
    h = 0.5 * np.asarray(angle)
    return np.column_stack([np.outer(np.sin(h), axis), np.cos(h)])


def record_attitude(out: RunOutput, path: Path, recording_id: str, spawn: bool) -> None:
    """The spacecraft in 3D (hub, panels at their true hinge angles, body axes, boresight, the reference
    attitude as ghost axes), every funnel and signal per axis, and the run's events."""
    import rerun as rr
    import rerun.blueprint as rrb

    from scenarios.recording import Recording

    cfg: SlewConfig = out.extra["config"]
    params: SatelliteParams = out.extra["params"]
    s = out.timeseries
    t = s["t"]
    if t.size == 0:
        return
    axes = "xyz"
    pptc_run = "z" in s
    err_views = [rrb.TimeSeriesView(origin=f"/att/err/{a}", name=f"e_{a} = 4 sigma_BR,{a} inside ±rho [deg]")
                 for a in axes]
    bp = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="spacecraft (ghost axes: reference)",
                                  eye_controls=rrb.EyeControls3D(position=(11.0, -13.0, 8.0), look_target=(0, 0, 0),
                                                                 eye_up=(0, 0, 1))),
                rrb.TextLogView(origin="/events", name="events"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(*err_views, rrb.TimeSeriesView(origin="/att/pointing", name="log10 pointing error [deg]")),
            rrb.Tabs(
                rrb.TimeSeriesView(origin="/act/torque", name="torque tau_B with limits [N m]"),
                rrb.TimeSeriesView(origin="/att/omega", name="omega_BN_B and reference [deg/s]"),
                rrb.TimeSeriesView(origin="/flex", name="panel angles [rad]"),
                rrb.TimeSeriesView(origin="/act/wheels", name="wheel speeds [rad/s]"),
                rrb.TimeSeriesView(origin="/ctrl/estimates", name="estimates theta_hat, gamma_hat, r"),
                rrb.TimeSeriesView(origin="/ctrl/gains", name="sigma1, sigma2"),
                rrb.TimeSeriesView(origin="/ctrl/z", name="z_i"),
                rrb.TimeSeriesView(origin="/ctrl/omega", name="filter errors omega_1"),
                rrb.TimeSeriesView(origin="/ctrl/u", name="u (commanded x1'' per axis)"),
            ),
            column_shares=[2, 2, 2],
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )
    app = f"pptc-{out.extra.get('scenario', 'attitude')}"
    with Recording(path, app, recording_id, blueprint=bp, spawn=spawn) as rec:
        # ---- 3D, static geometry
        rec.static("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
        rec.static("/world/sc", rr.TransformAxes3D(2.0))
        rec.static("/world/sc/hub", rr.Boxes3D(half_sizes=[_box_half_sizes(params.hub.mass, params.hub.inertia_B)],
                                               colors=[(190, 190, 200)], fill_mode="solid"))
        rec.static("/world/sc/boresight", rr.Arrows3D(vectors=[[3.5, 0, 0]], origins=[[0, 0, 0]],
                                                      colors=[(255, 60, 0)], radii=0.04, labels=["boresight +x_B"]))
        for w in params.wheels:
            rec.static(f"/world/sc/wheels/{w.name}", rr.Arrows3D(vectors=[np.asarray(w.spin_axis_B) * 0.3],
                                                                origins=[w.position_B], colors=[(80, 80, 255)]))
        ref_colors = [(255, 120, 120, 110), (120, 255, 120, 110), (120, 120, 255, 110)]
        rec.static("/world/ref", rr.Arrows3D(vectors=np.eye(3) * 2.6, origins=np.zeros((3, 3)), colors=ref_colors,
                                             radii=0.03, labels=["x_R", "y_R", "z_R"]))
        T_col = rr.TimeColumn("sim_time", duration=t)
        q_xyzw = s["q_BN"][:, [1, 2, 3, 0]]  # scalar-first q_BN → Rerun's xyzw; child (B) → parent (N)
        rec.rec.send_columns("/world/sc", indexes=[T_col], columns=rr.Transform3D.columns(quaternion=q_xyzw))
        from sat_model.attitude import mrp_to_quat

        q_RN = mrp_to_quat(s["sigma_RN"])[:, [1, 2, 3, 0]]
        rec.rec.send_columns("/world/ref", indexes=[T_col], columns=rr.Transform3D.columns(quaternion=q_RN))
        for j, p in enumerate(params.panels):
            base = f"/world/sc/{p.name}"
            R = p.dcm_BS
            half = _box_half_sizes(p.mass, p.inertia_S)
            # hinge frame: at the hinge point, axes (s1, s2, s3); the plate sits at d along s1
            from sat_model.attitude import dcm_to_quat

            q0 = dcm_to_quat(R.T)  # [S→B] rotation as q (scalar first) of [SB] = R^T
            rec.static(base, rr.Transform3D(translation=p.hinge_point_B,
                                            quaternion=rr.Quaternion(xyzw=q0[[1, 2, 3, 0]])))
            rec.static(f"{base}/flex/plate", rr.Boxes3D(centers=[[p.cm_distance, 0, 0]], half_sizes=[half],
                                                        colors=[(40, 60, 160)], fill_mode="solid"))
            # the true hinge angle: a right-handed rotation about s2 (the hinge frame's y axis)
            qf = _quat_about(np.array([0.0, 1.0, 0.0]), s["panel_angle"][:, j])
            rec.rec.send_columns(f"{base}/flex", indexes=[T_col], columns=rr.Transform3D.columns(quaternion=qf))
        # ---- time series
        deg = 180.0 / np.pi
        for i, a in enumerate(axes):
            rec.series(f"/att/err/{a}/e", t, s["e"][:, i] * deg, names=f"e_{a}")
            rec.funnel(f"/att/err/{a}/funnel", t, s["rho"][:, i] * deg)
        rec.series("/att/pointing_deg", t, s["pointing_error_deg"], names="pointing error [deg]")
        rec.series("/att/pointing/log10_error", t, np.log10(np.maximum(s["pointing_error_deg"], 1e-9)),
                   names="log10(pointing error / deg)")
        rec.series("/att/pointing/log10_target", t, np.full_like(t, np.log10(cfg.precision_deg)),
                   names="log10(precision target)", colors=[(150, 150, 150)], width=1.0)
        lim = cfg.actuator.torque_limit
        rec.series("/act/torque/applied", t, s["torque_B"], names=["tau_x", "tau_y", "tau_z"])
        rec.series("/act/torque/limits", t, np.column_stack([np.full_like(t, lim), np.full_like(t, -lim)]),
                   names=["+limit", "-limit"], colors=[(150, 150, 150)] * 2, width=1.0)
        rec.series("/att/omega/body", t, s["omega_BN_B"] * deg, names=["wx", "wy", "wz"])
        rec.series("/att/omega/reference", t, s["omega_RN_B"] * deg, names=["wr_x", "wr_y", "wr_z"],
                   colors=[(255, 160, 160), (160, 255, 160), (160, 160, 255)], width=1.0)
        rec.series("/flex/panel_angle", t, s["panel_angle"], names=[p.name for p in params.panels])
        if params.wheels:
            rec.series("/act/wheels/speed", t, s["wheel_speed"], names=[w.name for w in params.wheels])
            w_lim = np.array([w.speed_limit for w in params.wheels])
            hit = np.flatnonzero(np.any(np.abs(s["wheel_speed"]) >= 0.999 * w_lim, axis=1))
            if hit.size:
                rec.event(t[hit[0]], "wheel speed saturation", "warn")
        if pptc_run:
            rec.series("/ctrl/z/z1", t, s["z"][:, :, 0], names=["z1_x", "z1_y", "z1_z"])
            rec.series("/ctrl/z/z2", t, s["z"][:, :, 1], names=["z2_x", "z2_y", "z2_z"])
            rec.series("/ctrl/omega/w1", t, s["omega"][:, :, 0], names=["w1_x", "w1_y", "w1_z"])
            rec.series("/ctrl/u/u", t, s["u"], names=["u_x", "u_y", "u_z"])
            rec.series("/ctrl/gains/sigma", t, np.column_stack([s["sigma1"], s["sigma2"]]), names=["sigma1", "sigma2"])
            for k in range(2):
                rec.series(f"/ctrl/estimates/theta_hat{k + 1}", t, s["theta_hat"][:, :, k],
                           names=[f"theta_hat{k + 1}_{a}" for a in axes])
            rec.series("/ctrl/estimates/gamma_hat1", t, s["gamma_hat"][:, :, 0],
                       names=[f"gamma_hat1_{a}" for a in axes])
            rec.series("/ctrl/estimates/r", t, s["r"], names=[f"r_{a}" for a in axes])
        # ---- events
        T = cfg.controller.T
        if t[-1] >= T:
            rec.event(T, f"prescribed time T = {T:g} s reached: pointing error "
                         f"{out.metrics.get('pointing_error_at_T_deg')} deg")
        margin = 1.0 - np.abs(s["e"]) / s["rho"]
        low = np.flatnonzero(np.min(margin, axis=1) < 0.05)
        if low.size:
            rec.event(t[low[0]], f"funnel margin below 5 % ({np.min(margin[low[0]]):.3f})", "warn")
        sat = np.flatnonzero(np.any(np.abs(s["torque_cmd_B"]) > lim, axis=1))
        if sat.size:
            rec.event(t[sat[0]], f"torque saturation: |tau_cmd| > {lim:g} N m ({sat.size} control steps)", "warn")
        level = {"completed": "info", "target_missed": "warn"}.get(out.status, "error")
        if out.status == "funnel_breached":
            rec.event(t[-1], f"funnel breached: {out.message}", "error")
        if out.status == "non_finite":
            rec.event(t[-1], f"non-finite state: {out.message}", "error")
        rec.event(t[-1], f"run finished: status {out.status} ({out.message})", level)


def select_attitude_controller(name: str) -> list[str]:
    return [f'controller.kind="{name}"']


_ATTITUDE = dict(record=record_attitude, controllers=("pptc", "mrp-feedback", "dsc", "ppc-exp"),
                 select_controller=select_attitude_controller)
SLEW = dataclasses.replace(SLEW, **_ATTITUDE)
SLEW3D = dataclasses.replace(SLEW3D, **_ATTITUDE)
TRACK = dataclasses.replace(TRACK, **_ATTITUDE)
