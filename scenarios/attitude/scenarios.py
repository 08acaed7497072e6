r"""The attitude scenarios: ``slew`` (60° about +z_B), ``slew3d`` (120° about (1,1,1)/√3), ``track`` (a scan).

A scenario config (:class:`SlewConfig` and its subclasses) owns the maneuver and the controller; the
spacecraft file owns the spacecraft (its sensors, disturbance and actuator included), which a
scenario changes only through ``spacecraft.overrides`` (keys of the file, listed in config.toml and
summary.json) and ``uncertainty`` (the true spacecraft against the controller's model).

:func:`build` makes the GNC boxes from a config (every check that can be made from the inputs, in the
user's units, before anything runs: a :class:`scenarios.config.ConfigError`), :func:`run_batch` runs N
satellites through :class:`scenarios.attitude.loop.AttitudeLoop`, and :func:`run_attitude` is the
scenario run of the command line.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

import pptc
from sat_model.mjcf import PhysicsOptions
from sat_model.params import SatelliteParams, load_satellite_params
from sat_model.satellite import SatelliteBatch
from sat_model.sensors import latency_steps, period_steps
from scenarios.attitude.chains import AttitudeChain
from scenarios.attitude.control import AttitudeController, DSCAttitude, MRPFeedback, PPTCAttitude
from scenarios.attitude.fdir import FdirParams
from scenarios.attitude.feasibility import Feasibility, ReferenceSamples, feasibility, reference_samples
from scenarios.attitude.guidance import GroundScan, Guidance, SmoothEigenaxisSlew, StepReference
from scenarios.attitude.loop import SHARED_COLUMNS, AttitudeLoop, AttitudeResult, truth_layout
from scenarios.attitude.metrics import MetricsSetup
from scenarios.attitude.navigation import MEKF, IdealNavigation, RawSensors, farrenkopf
from scenarios.attitude.outages import outage_growth
from scenarios.attitude.table import attitude_table
from scenarios.config import ConfigError
from scenarios.registry import RunContext, RunOutput, Scenario
from scenarios.resources import check_memory

__all__ = [
    "CONFIGS",
    "CONTROLLERS",
    "SLEW",
    "SLEW3D",
    "TRACK",
    "Built",
    "ControllerConfig",
    "Slew3DConfig",
    "SlewConfig",
    "SlewRWConfig",
    "TrackConfig",
    "build",
    "build_controller",
    "run_attitude",
    "run_batch",
    "spacecraft_params",
]

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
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
    axis: tuple[float, ...] = (0.0, 0.0, 1.0)  # slews: rotation axis in N (= B at t = 0), stored as its unit vector
    duration: float = 25.0  # s, smooth profile only; must end before controller.T
    scan_amplitude_deg: tuple[float, ...] = (3.0, 5.0)  # (A_y, A_z), scan only
    scan_frequency: tuple[float, ...] = (0.15, 0.1)  # (Ω_y, Ω_z) rad/s: peak rates ≈ 0.45°/s and 0.5°/s

    def __post_init__(self):
        # the axis is a direction: kept as the unit vector the slew flies, so the resolved config says what was
        # flown ([0, 0, 2] is stored as [0, 0, 1]); a zero, non-finite or wrong-length axis is refused by the scenario
        a = self.axis
        if isinstance(a, tuple) and len(a) == 3 and all(isinstance(x, float | int) and math.isfinite(x) for x in a):
            norm = math.sqrt(sum(float(x) * x for x in a))
            if norm > 0 and norm != 1.0:
                object.__setattr__(self, "axis", tuple(float(x) / norm for x in a))

    def guidance(self) -> Guidance:
        """The reference of this profile (angles converted to rad)."""
        if self.profile == "scan":
            return GroundScan(amplitude=tuple(a * DEG for a in self.scan_amplitude_deg),
                              frequency=tuple(self.scan_frequency))
        if self.profile == "smooth":
            return SmoothEigenaxisSlew(axis=tuple(self.axis), angle=self.angle_deg * DEG, duration=self.duration)
        return StepReference(axis=tuple(self.axis), angle=self.angle_deg * DEG)


def _finite(key: str, v) -> None:
    vals = v if isinstance(v, tuple) else (v,)
    if not all(isinstance(x, float | int) and math.isfinite(x) for x in vals):
        raise ValueError(f"{key} must be finite, got {list(vals) if isinstance(v, tuple) else v}")


@dataclass(frozen=True)
class ControllerConfig:
    """Controller choice and gains. Funnel values are per axis, in degrees of x₁ = 4σ_BR ≈ angle."""

    kind: Literal["pptc", "mrp-feedback", "dsc", "ppc-exp"] = "pptc"  # the controller
    K: float = 5880.0  # N m, MRP feedback: 4 ς_z1 ς_z2 J0_zz (docs/comparison.md, "Tuning protocol")
    P: float = 3430.0  # N m s, MRP feedback: (ς_z1 + ς_z2) J0_zz, poles (−ς_z1, −ς_z2) on the slew axis
    T: float = 30.0  # s, prescribed time
    rho_0_deg: float = 1.0  # deg, funnel ρ(0) per axis (eq:mu with μ₀ = ρ₀)
    rho_T_deg: float = 0.0048  # deg, funnel ρ(t ≥ T) per axis of the navigated error (fitted to the sensors)
    upsilon_rho: float = 1.0  # υ_ρ, shape of ρ(t)
    sigma_bar: float = 4.0  # σ̄ > 1, final value of the rate function σ₁
    upsilon_sigma: float = 1.0  # υ_σ, shape of σ₁(t)
    varsigma_z: tuple[float, ...] = (0.6, 1.5)  # (ς_z1 > 1/2, ς_z2), 1/s: outer and inner loop gains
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
    dsc_k: tuple[float, ...] = (0.6, 1.5)  # 1/s, constant gains k₁, k₂ (dsc; = varsigma_z); ppc-exp uses k₁·ρ_T (rad)
    dsc_a: tuple[float, ...] = (1.0, 1.0)  # Young's constants a_i of the adaptive bound
    dsc_tau: float = 0.05  # s, linear filter time constant τ
    dsc_iota: tuple[float, ...] = (0.05, 0.05)  # adaptation gains ι_i
    dsc_sigma: tuple[float, ...] = (0.1, 0.1)  # 1/s, standard (constant) σ-modification
    dsc_eta: tuple[float, ...] = (1e-3, 1e-3)  # η_i of the robust terms ν tanh(κ s ν/η)
    # the bending funnel of pptc and ppc-exp (docs/attitude.md, "A funnel that bends")
    recovery: Literal["on", "off"] = "on"  # on: the funnel bends at the limit, returns in recovery_time; off: stops
    recovery_time: float = 10.0  # s, T_rec: the return to the nominal funnel after the cause has ended takes this
    recovery_trigger: float = 0.95  # in (0, 1): the error at this fraction of its funnel widens the funnel
    recovery_upsilon: float = 1.0  # υ of the return's profile (eq:mu with μ₀ = 1, μ_T = 0, T = recovery_time)
    on_infeasible: Literal["warn", "refuse"] = "warn"  # a maneuver the actuator cannot fly: warn and run, or refuse

    def __post_init__(self):
        """Every range the designs need, in this table's keys and units (the designs check again, in rad)."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name not in ("kind", "recovery", "on_infeasible"):
                _finite(f.name, v)
        for name in ("K", "P", "T", "rho_0_deg", "rho_T_deg", "upsilon_rho", "upsilon_sigma", "varsigma_omega",
                     "iota_gamma", "epsilon_rate", "g2_lower", "state_unit_deg", "r_decay", "dsc_tau", "recovery_time",
                     "recovery_upsilon"):
            _above(name, getattr(self, name), 0.0)
        for name in ("epsilon_floor", "r_gain", "r_offset", "psi_r_weight"):
            _above(name, getattr(self, name), 0.0, strict=False)
        if not self.rho_T_deg < self.rho_0_deg:
            raise ValueError(f"rho_T_deg must be < rho_0_deg = {self.rho_0_deg:g} (a shrinking funnel), "
                             f"got {self.rho_T_deg:g}")
        _above("sigma_bar", self.sigma_bar, 1.0)
        if not self.epsilon_floor < 1.0:
            raise ValueError(f"epsilon_floor must be < 1 (ε starts at 1), got {self.epsilon_floor:g}")
        for name, low, strict in (("varsigma_z", 0.0, True), ("iota_theta", 0.0, True), ("dsc_k", 0.0, True),
                                  ("dsc_a", 0.0, True), ("dsc_iota", 0.0, True), ("dsc_sigma", 0.0, False),
                                  ("dsc_eta", 0.0, True)):
            v = getattr(self, name)
            if len(v) != 2:
                raise ValueError(f"{name} must have 2 entries (one per step of the chain), got {list(v)}")
            for i, x in enumerate(v):
                _above(f"{name}[{i}]", x, low, strict)
        if not self.varsigma_z[0] > 0.5:
            raise ValueError(f"varsigma_z[0] must be > 1/2 (the condition below eq:V1dot2), got {self.varsigma_z[0]:g}")
        if not 0.0 < self.recovery_trigger < 1.0:
            raise ValueError(f"recovery_trigger must be in (0, 1) (a fraction of the funnel), got "
                             f"{self.recovery_trigger:g}")

    def funnel_recovery(self) -> pptc.FunnelRecovery | None:
        """The bending funnel of pptc and ppc-exp (None with recovery = "off")."""
        if self.recovery == "off":
            return None
        return pptc.FunnelRecovery(recovery_time=self.recovery_time, trigger=self.recovery_trigger,
                                   upsilon=self.recovery_upsilon)

    def pptc_design(self) -> pptc.PPTCDesign:
        """The paper's design in SI units (rad): also the yardstick funnel of the controllers without one."""
        eps = (pptc.FlooredExponentialEpsilon(rate=self.epsilon_rate, floor=self.epsilon_floor)
               if self.epsilon_floor > 0 else pptc.ExponentialEpsilon(rate=self.epsilon_rate))
        return pptc.PPTCDesign.paper(
            T=self.T, rho_0=self.rho_0_deg * DEG, rho_T=self.rho_T_deg * DEG, sigma_bar=self.sigma_bar,
            upsilon_sigma=self.upsilon_sigma, upsilon_rho=self.upsilon_rho, epsilon=eps,
            varsigma_z=tuple(self.varsigma_z), varsigma_omega=self.varsigma_omega, iota_theta=tuple(self.iota_theta),
            iota_gamma=self.iota_gamma, state_scale=1.0 / (self.state_unit_deg * DEG))

    def chain(self) -> AttitudeChain:
        return AttitudeChain(g2_lower=self.g2_lower, r_decay=self.r_decay, r_gain=self.r_gain,
                             r_offset=self.r_offset, psi_r_weight=self.psi_r_weight)

    def dsc_design(self) -> pptc.DSCDesign:
        """The conventional DSC (kind dsc) or the exponential-funnel PPC (kind ppc-exp)."""
        k = tuple(self.dsc_k)
        funnel = None
        if self.kind == "ppc-exp":
            rho_0, rho_T = self.rho_0_deg * DEG, self.rho_T_deg * DEG
            funnel = pptc.ExponentialFunnel(rho_0=rho_0, rho_inf=rho_T, rate=-math.log(0.01) / self.T)
            k = (k[0] * rho_T, k[1])  # s₁ = atanh(e/ρ) is dimensionless: α₁ = −k₁ s₁ needs a rate scale
        report = None if funnel else self.pptc_design().funnel
        return pptc.DSCDesign(k=k, a=tuple(self.dsc_a), tau=self.dsc_tau, iota=tuple(self.dsc_iota),
                              sigma=tuple(self.dsc_sigma), eta=tuple(self.dsc_eta), funnel=funnel, report_funnel=report)


def _pptc(c: ControllerConfig, model: dict) -> AttitudeController:
    return PPTCAttitude(c.pptc_design(), c.chain(), **model, recovery=c.funnel_recovery())


def _mrp(c: ControllerConfig, model: dict) -> AttitudeController:
    return MRPFeedback(c.K, c.P, **model)


def _dsc(c: ControllerConfig, model: dict) -> AttitudeController:
    return DSCAttitude(c.dsc_design(), c.chain(), **model, recovery=c.funnel_recovery())


# the one place a controller kind becomes a controller
CONTROLLERS = {"pptc": _pptc, "mrp-feedback": _mrp, "dsc": _dsc, "ppc-exp": _dsc}


@dataclass(frozen=True)
class SpacecraftConfig:
    """The true spacecraft: a file, with some of its keys replaced for this scenario."""

    # relative: from the folder of the config file that names it, else the current directory, else scenarios/configs/
    file: str = "default_spacecraft.toml"  # spacecraft TOML: a path, or a file in scenarios/configs/
    overrides: tuple[str, ...] = ()  # keys of the file replaced here: "table.key = TOML value" (a panel: panels[i])

    def path(self) -> Path:
        p = Path(self.file).expanduser()
        return p if p.is_absolute() or p.exists() else CONFIGS / self.file


@dataclass(frozen=True)
class NavigationConfig:
    """What the controllers believe: the same navigation for every controller (docs/attitude.md, "Navigation")."""

    kind: Literal["mekf", "raw", "ideal"] = "mekf"  # mekf: the filter | raw: the measurements | ideal: the true state
    initial_bias_std_deg_h: float = 1.0  # deg/h, the filter's prior 1σ of the gyro bias per axis (it starts at 0)
    measurement_noise_scale: float = 1.0  # the filter's star-tracker 1σ = this × the spacecraft file's
    process_noise_scale: float = 1.0  # the filter's gyro σ_v, σ_u = this × the spacecraft file's
    design_check: bool = True  # refuse a funnel the navigation error does not fit (the design rule of docs/attitude.md)
    bias_monitor_samples: float = 50.0  # star-tracker samples the bias monitor averages its innovations over (0: off)
    bias_monitor_threshold: float = 0.8  # |mean normalised innovation| that resets the bias covariance (8σ at 50)
    bias_reset_std_deg_h: float = 30.0  # deg/h, the bias 1σ the monitor resets the filter's covariance to

    def __post_init__(self):
        for name in ("initial_bias_std_deg_h", "measurement_noise_scale", "process_noise_scale",
                     "bias_monitor_threshold", "bias_reset_std_deg_h"):
            _finite(f"navigation.{name}", getattr(self, name))
            _above(f"navigation.{name}", getattr(self, name), 0.0)
        _finite("navigation.bias_monitor_samples", self.bias_monitor_samples)
        if self.bias_monitor_samples != 0 and not self.bias_monitor_samples >= 2:
            raise ValueError(f"navigation.bias_monitor_samples must be 0 (off) or >= 2, got "
                             f"{self.bias_monitor_samples!r}")

    def build(self, params: list[SatelliteParams], dt: float):
        """The navigation of ``kind`` for these spacecraft at control period dt."""
        if self.kind == "ideal":
            return IdealNavigation()
        if self.kind == "raw":
            return RawSensors()
        R = np.stack([p.sensors.star_tracker.covariance_B for p in params]) * self.measurement_noise_scale ** 2
        g = [p.sensors.gyro for p in params]
        latency = max(latency_steps(p.sensors.star_tracker.latency, dt) for p in params)
        return MEKF(R, self.process_noise_scale * np.array([x.angle_random_walk for x in g]),
                    self.process_noise_scale * np.array([x.rate_random_walk for x in g]),
                    self.initial_bias_std_deg_h * DEG / 3600.0, latency, monitor_samples=self.bias_monitor_samples,
                    monitor_threshold=self.bias_monitor_threshold,
                    reset_bias_std=self.bias_reset_std_deg_h * DEG / 3600.0)

    def knowledge_std(self, p: SatelliteParams) -> np.ndarray:
        """The 1σ knowledge error this navigation predicts per B axis, rad (the design rule's σ_k): 0 for the ideal
        one, the star tracker's noise for raw, Farrenkopf's steady state (pre-update) of each axis for the MEKF."""
        if self.kind == "ideal":
            return np.zeros(3)
        sn = np.sqrt(np.diag(p.sensors.star_tracker.covariance_B))
        if self.kind == "raw":
            return sn
        st, g = p.sensors.star_tracker, p.sensors.gyro
        return np.array([math.sqrt(farrenkopf(x, g.angle_random_walk, g.rate_random_walk, st.period)[0]) for x in sn])


@dataclass(frozen=True)
class UncertaintyConfig:
    inertia_scale: tuple[float, ...] = (1.0, 1.0, 1.0)  # J0 = J_locked · diag(inertia_scale): the controller's model
    panel_stiffness_scale: float = 1.0  # true panel stiffness = the file's × this (the controller ignores panels)


def _above(key: str, v: float, low: float, strict: bool = True) -> None:
    if not (v > low if strict else v >= low):
        raise ValueError(f"{key} must be {'>' if strict else '>='} {low:g}, got {v:g}")


@dataclass(frozen=True)
class SlewConfig:
    """A rest-to-rest slew of the default flexible spacecraft (SI units, angles in degrees where named _deg)."""

    t_final: float = 60.0  # s
    spacecraft: SpacecraftConfig = field(default_factory=SpacecraftConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    fdir: FdirParams = field(default_factory=FdirParams)  # the wheel-failure detector (reaction wheels only)
    precision_deg: float = 0.01  # target: pointing error for all t ≥ T
    margin_target: float = 0.1  # target: funnel_margin_min

    def __post_init__(self):
        for section in ("", "physics", "control", "reference", "uncertainty"):  # the controller checks itself
            obj = getattr(self, section) if section else self
            for f in dataclasses.fields(obj):
                v = getattr(obj, f.name)
                if (isinstance(v, float | int) and not isinstance(v, bool)) or (
                        isinstance(v, tuple) and v and all(isinstance(x, float | int) for x in v)):
                    _finite(f"{section + '.' if section else ''}{f.name}", v)
        self._check_ranges()

    def _check_ranges(self) -> None:
        if not self.t_final > 0:
            raise ValueError(f"t_final must be > 0, got {self.t_final}")
        if not 1e-5 <= self.physics.timestep <= 0.05:
            raise ValueError(f"physics.timestep must be in [1e-05, 0.05] s (the panels' modes need steps well below "
                             f"their periods; below 10 µs a slew would take days), got {self.physics.timestep}")
        p, h = self.control.period, self.physics.timestep
        if not 1e-3 - 1e-12 <= p <= 0.1 + 1e-12:
            raise ValueError(f"control.period must be in [0.001, 0.1] s, got {p}")
        if abs(p / h - round(p / h)) > 1e-9 or round(p / h) < 1:
            raise ValueError(f"control.period must be a whole multiple of physics.timestep={h}, got {p}")
        if not math.isfinite(self.t_final / p):  # round() would overflow; the memory check handles the rest
            raise ValueError(f"t_final = {self.t_final:g} s at control.period = {p:g} s is more control steps "
                             "than a float can count")
        r = self.reference
        if not abs(r.angle_deg) <= 360.0:
            raise ValueError(f"reference.angle_deg must be within ±360°, got {r.angle_deg}")
        if len(r.scan_amplitude_deg) != 2 or len(r.scan_frequency) != 2:
            raise ValueError("reference.scan_amplitude_deg and reference.scan_frequency must have 2 entries (y, z)")
        if len(r.axis) != 3 or not np.linalg.norm(r.axis) > 0:
            raise ValueError(f"reference.axis must be a non-zero 3-vector, got {list(r.axis)}")
        u = self.uncertainty
        if len(u.inertia_scale) != 3 or not all(x > 0 for x in u.inertia_scale):
            raise ValueError(f"uncertainty.inertia_scale must be 3 positive factors, got {list(u.inertia_scale)}")
        if not u.panel_stiffness_scale > 0:
            raise ValueError(f"uncertainty.panel_stiffness_scale must be > 0, got {u.panel_stiffness_scale}")
        c = self.controller
        if not self.t_final > c.T:
            raise ValueError(f"t_final must be > controller.T = {c.T}, got {self.t_final}")
        if r.profile == "smooth" and not 0 < r.duration <= c.T:
            raise ValueError(f"reference.duration must be in (0, controller.T = {c.T}], got {r.duration}")
        if not self.precision_deg > 0:
            raise ValueError(f"precision_deg must be > 0, got {self.precision_deg}")
        if not self.margin_target < 1:
            raise ValueError(f"margin_target must be < 1 (the margin 1 − |e|/ρ is below 1), got {self.margin_target}")


@dataclass(frozen=True)
class Slew3DConfig(SlewConfig):
    """A 120° rest-to-rest rotation about (1, 1, 1)/√3, prescribed time T = 50 s."""

    t_final: float = 80.0
    reference: ReferenceConfig = field(
        default_factory=lambda: ReferenceConfig(angle_deg=120.0, axis=(1.0, 1.0, 1.0), duration=40.0))
    controller: ControllerConfig = field(default_factory=lambda: ControllerConfig(T=50.0))


@dataclass(frozen=True)
class SlewRWConfig(SlewConfig):
    """A 45° rest-to-rest slew about +z_B of the flexible spacecraft with four reaction wheels in a pyramid.

    Sized for a wheel failure: the 60° slew of ``slew`` needs 23.8 N m of one motor (20 N m) once a wheel is lost;
    the reference's torque scales with the angle, so 45° in the same 25 s needs at most 17.9 N m of any motor with
    any 3 of the 4 wheels (8.9 N m with all four), as the feasibility check finds."""

    spacecraft: SpacecraftConfig = field(default_factory=lambda: SpacecraftConfig(file="rw_spacecraft.toml"))
    reference: ReferenceConfig = field(default_factory=lambda: ReferenceConfig(angle_deg=45.0))


@dataclass(frozen=True)
class TrackConfig(SlewConfig):
    """A two-axis ground-target scan with rates near 0.5°/s, prescribed time T = 30 s."""

    t_final: float = 60.0
    reference: ReferenceConfig = field(default_factory=lambda: ReferenceConfig(profile="scan"))


# ----------------------------------------------------------------------------------------- building
def spacecraft_params(cfg: SlewConfig, seed: int) -> SatelliteParams:
    """The true spacecraft: the file with ``spacecraft.overrides``, the panel stiffness × its uncertainty, and the
    run's seed as the sensor-noise seed."""
    path = cfg.spacecraft.path()
    if not path.exists():
        raise ConfigError(f"spacecraft.file = {cfg.spacecraft.file!r}: no such file ({path})")
    try:
        p = load_satellite_params(path, cfg.spacecraft.overrides)
    except OSError as exc:
        raise ConfigError(f"spacecraft.file = {cfg.spacecraft.file!r}: cannot read {path}: {exc.strerror or exc}") \
            from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"spacecraft: {exc}") from None
    k = cfg.uncertainty.panel_stiffness_scale
    panels = tuple(dataclasses.replace(pan, stiffness=pan.stiffness * k) for pan in p.panels)
    return dataclasses.replace(p, panels=panels, sensors=dataclasses.replace(p.sensors, seed=int(seed)))


def _wheels(params: list[SatelliteParams]) -> dict:
    if not params[0].wheels:
        return {}
    return {"wheel_axes_B": np.stack([p.actuator.axes_B for p in params]),
            "wheel_spin_inertia": np.array([[w.spin_inertia for w in p.wheels] for p in params])}


def build_controller(c: ControllerConfig, J0: np.ndarray, params: list[SatelliteParams]) -> AttitudeController:
    """The controller of ``c.kind`` for N spacecraft with nominal inertias J0 (N, 3, 3) (their wheels from
    ``params``, measured wheel speeds); a ConfigError names the key of a design the controller refuses."""
    try:
        return CONTROLLERS[c.kind](c, {"J0": J0, **_wheels(params)})
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"controller (kind {c.kind!r}): {exc}") from None


@dataclass
class Built:
    """Everything one run needs, built and checked from a config: the true spacecraft, the controller's model,
    the GNC boxes and the metrics set-up."""

    config: SlewConfig
    params: list[SatelliteParams]
    controller: AttitudeController
    navigation: object
    guidance: Guidance
    yardstick: pptc.TimeFunction
    metrics: MetricsSetup
    feasibility: list[Feasibility]  # one per satellite: the maneuver against the actuator at this design
    J0: np.ndarray  # (N, 3, 3) the controller's inertias
    reference: ReferenceSamples  # the reference the feasibility check sampled
    initial_sigma_BN: np.ndarray  # (N, 3)

    def loop(self, log: bool = True) -> AttitudeLoop:
        cfg = self.config
        batch = SatelliteBatch(self.params, spacing=0.0,
                               options=PhysicsOptions(integrator=cfg.physics.integrator, timestep=cfg.physics.timestep))
        return AttitudeLoop(batch, self.navigation, self.guidance, self.controller, period=cfg.control.period,
                            t_final=cfg.t_final, yardstick=self.yardstick, metrics=self.metrics, log=log,
                            fdir=cfg.fdir)

    def feasibility_without(self, j: int, wheels: list[int]) -> Feasibility:
        """Satellite j's feasibility report with the envelope of its healthy wheels only (after an isolation)."""
        p = self.params[j]
        keep = tuple(w for i, w in enumerate(p.wheels) if i not in wheels)
        degraded = dataclasses.replace(p, actuator=dataclasses.replace(p.actuator, wheels=keep), faults=())
        return feasibility(self.config, degraded, self.J0[j], self.reference, self.initial_sigma_BN[j])


def _torque_limit(p: SatelliteParams) -> float:
    return float(max(w.torque_limit for w in p.wheels) if p.wheels else max(p.actuator.torque_limit))


def build(cfg: SlewConfig, params: list[SatelliteParams], *, nominal_inertia: np.ndarray | None = None,
          initial_sigma_BN: np.ndarray | None = None, log: bool = True) -> Built:
    """The run of ``cfg`` for the true spacecraft ``params`` (one per satellite).

    The controller's model is ``nominal_inertia`` (N, 3, 3) when given, else J0 = J_locked · diag(inertia_scale)
    of each true spacecraft. Raises ConfigError (in the config's keys and units) when the controller's design
    is refused, the run would start outside its funnel, or (``log``: the time series are kept) its logs would
    not fit in memory.
    """
    scale = np.diag(cfg.uncertainty.inertia_scale)
    J0 = (np.stack([p.locked_inertia_B @ scale for p in params]) if nominal_inertia is None
          else np.asarray(nominal_inertia, dtype=float))
    controller = build_controller(cfg.controller, J0, params)
    navigation = _navigation(cfg, params, controller)
    guidance = cfg.reference.guidance()
    yardstick = cfg.controller.pptc_design().funnel
    _check_start(cfg, controller, guidance, initial_sigma_BN, len(params))
    ref = reference_samples(cfg, guidance)
    s0 = np.zeros((len(params), 3)) if initial_sigma_BN is None else np.asarray(initial_sigma_BN, dtype=float)
    feasible = _feasibility(cfg, params, J0, ref, s0)
    steps = round(cfg.t_final / cfg.control.period) + 1
    if log:
        _check_log_size(cfg, steps, params, controller)
    setup = MetricsSetup(dt=cfg.control.period, T=cfg.controller.T, n_steps=steps, precision_deg=cfg.precision_deg,
                         margin_target=cfg.margin_target, torque_limit=_torque_limit(params[0]),
                         n_panels=len(params[0].panels), n_wheels=len(params[0].wheels))
    return Built(cfg, list(params), controller, navigation, guidance, yardstick, setup, feasible, J0, ref, s0)


def _feasibility(cfg: SlewConfig, params, J0, ref: ReferenceSamples, s0: np.ndarray) -> list[Feasibility]:
    """Each spacecraft's feasibility report (initial attitudes ``s0`` (N, 3)); with controller.on_infeasible =
    "refuse", a ConfigError if one fails."""
    reports = [feasibility(cfg, p, J0[j], ref, s0[j]) for j, p in enumerate(params)]
    bad = [(j, r) for j, r in enumerate(reports) if not r.feasible]
    if bad and cfg.controller.on_infeasible == "refuse":
        j, r = bad[0]
        which = f" (satellite {j}; {len(bad)} of {len(params)} infeasible)" if len(params) > 1 else ""
        raise ConfigError(f"controller.on_infeasible = 'refuse': {r.message}{which}; {r.fix}")
    return reports


def _navigation(cfg: SlewConfig, params: list[SatelliteParams], controller: AttitudeController):
    """The navigation of the config, once its sensors fit the control period and the funnel fits the navigation."""
    dt = cfg.control.period
    for p in params:
        try:
            period_steps(p.sensors.star_tracker.period, dt)
        except ValueError:
            raise ConfigError(f"spacecraft: sensors.star_tracker.period = {p.sensors.star_tracker.period:g} s must be "
                              f"a whole multiple of control.period = {dt:g} s (the loop reads the sensors every "
                              "step)") from None
    nav = cfg.navigation
    if nav.kind == "mekf" and not (params[0].sensors.star_tracker.cross_boresight_std > 0
                                   and params[0].sensors.star_tracker.about_boresight_std > 0):
        raise ConfigError("navigation.kind = 'mekf' needs a star tracker with noise (spacecraft: "
                          "sensors.star_tracker.cross_boresight_std and about_boresight_std > 0); for exact sensors "
                          "use navigation.kind = 'ideal'")
    if nav.design_check and controller.funnel is not None:
        check_design_rule(cfg, params[0])
    return nav.build(params, dt)


def check_design_rule(cfg: SlewConfig, p: SatelliteParams) -> None:
    """The funnel designed for the sensors (docs/attitude.md, "A funnel designed for the sensors"): the navigation's
    3σ knowledge error takes at most half of ρ_T on every axis, and ρ_T plus it meets the precision target."""
    c = cfg.controller
    sk = cfg.navigation.knowledge_std(p) / DEG  # deg
    axis = int(np.argmax(sk))
    if 3.0 * sk[axis] > 0.5 * c.rho_T_deg:
        hint = "the filter (navigation.kind = 'mekf'), " if cfg.navigation.kind != "mekf" else ""
        raise ConfigError(
            f"controller.rho_T_deg = {c.rho_T_deg:g}° is too narrow for navigation.kind = {cfg.navigation.kind!r} with "
            f"this spacecraft's star tracker: the predicted knowledge error 3σ = {3 * sk[axis]:.3g}° about B axis "
            f"{'xyz'[axis]} must be at most half of it (rho_T_deg >= {6 * sk[axis]:.3g}°); use {hint}a better "
            "sensor, a wider funnel, or navigation.design_check = false")
    bound = float(np.sqrt(np.sum((c.rho_T_deg + 3.0 * sk) ** 2)))
    if bound > cfg.precision_deg:
        raise ConfigError(
            f"controller.rho_T_deg = {c.rho_T_deg:g}° with navigation.kind = {cfg.navigation.kind!r} guarantees a "
            f"true pointing error after T of |ρ_T + 3σ_k| = {bound:.4g}° (3σ knowledge error per axis "
            f"{', '.join(f'{3 * x:.3g}' for x in sk)}°), above precision_deg = {cfg.precision_deg:g}°; narrow the "
            "funnel, improve the sensors, or set navigation.design_check = false")


def _check_log_size(cfg: SlewConfig, steps: int, params: list[SatelliteParams], controller) -> None:
    """The time series of a run that logs (one row per control step, per satellite) must fit in memory."""
    p = params[0]
    per_sat = truth_layout(len(p.panels), len(p.wheels)).size + controller.signals.size
    # the loop's buffers, then the named series and the .npz written from them: about twice the buffers
    need = 2 * 8 * steps * (SHARED_COLUMNS + len(params) * per_sat)
    check_memory(need, f"t_final = {cfg.t_final:g} s at control.period = {cfg.control.period:g} s logs {steps:.3g} "
                       "control steps of time series", "shorten t_final or lengthen control.period")


def _check_start(cfg, controller, guidance, initial_sigma_BN, n) -> None:
    """|e(0)| < ρ(0) for a controller with a funnel: the barrier cannot start outside it."""
    if controller.funnel is None:
        return
    from sat_model.attitude import mrp_error

    s0 = np.zeros((n, 3)) if initial_sigma_BN is None else np.asarray(initial_sigma_BN, dtype=float)
    sigma_BR = mrp_error(s0, guidance(0.0).sigma_RN)
    e0 = np.abs(4.0 * sigma_BR)
    rho0 = float(controller.funnel.value(0.0))
    if np.any(e0 >= rho0):
        j, i = np.unravel_index(int(np.argmax(e0)), e0.shape)
        angle = 4.0 * np.arctan(np.linalg.norm(sigma_BR[j])) / DEG  # the principal rotation angle of the error
        raise ConfigError(
            f"reference.profile = {cfg.reference.profile!r} starts {angle:.6g}° (rotation angle) from the "
            f"reference: its error on axis {'xyz'[i]}{f' (satellite {j})' if n > 1 else ''} is e = 4σ_BR = "
            f"{e0[j, i] / DEG:.6g}° (funnel units: degrees of x₁ = 4σ, the rotation angle for small errors), "
            f"outside the funnel controller.rho_0_deg = {cfg.controller.rho_0_deg:g}° of controller.kind = "
            f"{cfg.controller.kind!r}; the barrier needs |e(0)| < rho_0")


# ----------------------------------------------------------------------------------------- running
def run_batch(built: Built, ctx: RunContext, *, initial_sigma_BN=None, initial_omega_BN_B=None,
              log: bool = True) -> list[RunOutput]:
    """Run N satellites at once (one MuJoCo model, one controller of 3N chains): one output per satellite.

    The satellites share one model but never touch (all at the origin: MuJoCo's rounding then does not
    depend on the batch position), so the results equal N separate runs with the same parameters.
    """
    loop = built.loop(log=log)
    results = loop.run(initial_sigma_BN=initial_sigma_BN, initial_omega_BN_B=initial_omega_BN_B,
                       progress=ctx.progress)
    name = built.controller.name
    return [_output(r, built, j, name) for j, r in enumerate(results)]


def _output(r: AttitudeResult, built: Built, j: int, name: str) -> RunOutput:
    feasible = built.feasibility[j]
    metrics = r.metrics | {"feasible": feasible.feasible}
    fdir = metrics.get("fdir")
    if fdir and fdir["detections"]:  # the feasibility check again, with the envelope the isolations left
        after = built.feasibility_without(j, [d["wheel"] for d in fdir["detections"]])
        fdir["feasible_after"], fdir["feasibility_after"] = after.feasible, after.message
    return RunOutput(status=r.status, message=r.message, metrics=metrics, timeseries=r.timeseries,
                     table=attitude_table({name: metrics}), extra={"config": built.config, "params": built.params[j]},
                     report={"feasibility": feasible.as_dict()})


def check_attitude(cfg: SlewConfig, seed: int) -> Built:
    """Every check of a run that can be made from its inputs (ConfigError); the built run."""
    return build(cfg, [spacecraft_params(cfg, seed)])


def outage_warnings(cfg: SlewConfig, p: SatelliteParams) -> list[str]:
    """A star-tracker outage (a fault, or an outage window) that the funnel's design does not account for: with the
    gyro alone the filter's predicted 3σ knowledge error grows by more than 10 % and beyond half of ρ_T by the
    outage's end (the design rule of docs/attitude.md; scenarios/attitude/outages.py, from the covariance the filter
    has when the outage begins)."""
    st, g = p.sensors.star_tracker, p.sensors.gyro
    if cfg.navigation.kind != "mekf" or not st.noisy:
        return []
    windows = [(f"faults[{i}]", f.start, f.end) for i, f in enumerate(p.faults) if f.kind == "star_tracker_outage"]
    windows += [(f"sensors.star_tracker.outages[{i}]", a, b) for i, (a, b) in enumerate(st.outages)]
    sn = np.sqrt(np.diag(st.covariance_B))
    rho_T, bias, out = cfg.controller.rho_T_deg, cfg.navigation.initial_bias_std_deg_h * DEG / 3600.0, []
    for key, a, b in windows:
        if a >= cfg.t_final:
            continue
        d = min(b, cfg.t_final) - a

        def three_sigma(duration, a=a):
            return np.array([3.0 * outage_growth(x, g.angle_random_walk, g.rate_random_walk, st.period, a, duration,
                                                 bias) for x in sn]) / DEG

        before, after = three_sigma(0.0), three_sigma(d)
        axis = int(np.argmax(after))
        if after[axis] > 0.5 * rho_T and after[axis] > 1.1 * before[axis]:
            bound = float(np.sqrt(np.sum((rho_T + after) ** 2)))
            out.append(f"spacecraft {key}: a star-tracker outage of {d:.4g} s from {a:.4g} s: on the gyro alone the "
                       f"predicted 3σ knowledge error about B axis {'xyz'[axis]} grows from {before[axis]:.3g}° to "
                       f"{after[axis]:.3g}° by its end, more than half of controller.rho_T_deg = {rho_T:g}° (the "
                       "funnel is designed for the filter's steady state, without outages): the funnel keeps the "
                       f"navigated error, so the true error is then bounded by {bound:.3g}° instead of precision_deg "
                       f"= {cfg.precision_deg:g}°")
    return out


def _warnings(cfg: SlewConfig, seed: int) -> list[str]:
    """The checks of a run (ConfigError), and what the user should know before it starts."""
    built = check_attitude(cfg, seed)
    report = built.feasibility[0]
    out = outage_warnings(cfg, built.params[0])
    r = cfg.reference
    if r.profile != "scan" and abs(r.angle_deg) > 180.0:
        out.append(f"reference.angle_deg = {r.angle_deg:g}°: the slew flies the long way round, {abs(r.angle_deg):g}° "
                   f"about the axis; the short way to the same attitude is {360.0 - abs(r.angle_deg):g}° about the "
                   "opposite one")
    if not report.feasible:
        out.append(f"{report.message}; {report.fix}. The run goes on: its funnel bends where the actuator cannot keep "
                   "it (controller.on_infeasible = 'refuse' refuses such a run)")
    return out


def run_attitude(cfg: SlewConfig, ctx: RunContext) -> RunOutput:
    """Run one attitude maneuver; returns metrics and time series (units: docs/outputs.md)."""
    return run_batch(check_attitude(cfg, ctx.seed), ctx)[0]


_ATTITUDE = dict(run=run_attitude, record="scenarios.recording.attitude:record_attitude",
                 controllers=tuple(CONTROLLERS), select_controller=lambda name: [f'controller.kind="{name}"'],
                 check=_warnings, feasibility=lambda cfg, seed: check_attitude(cfg, seed).feasibility[0])

SLEW = Scenario(name="slew", config_type=SlewConfig,
                summary="Rest-to-rest 60 deg slew about +z_B of the flexible spacecraft, prescribed time T = 30 s",
                **_ATTITUDE)
SLEW3D = Scenario(name="slew3d", config_type=Slew3DConfig,
                  summary="Rest-to-rest 120 deg rotation about (1,1,1)/sqrt(3), prescribed time T = 50 s",
                  **_ATTITUDE)
SLEW_RW = Scenario(name="slew-rw", config_type=SlewRWConfig,
                   summary="Rest-to-rest 45 deg slew about +z_B of the flexible spacecraft on four reaction wheels "
                           "(feasible with any 3), prescribed time T = 30 s",
                   **_ATTITUDE)
TRACK = Scenario(name="track", config_type=TrackConfig,
                 summary="Track a two-axis ground-target scan (rates near 0.5 deg/s), prescribed time T = 30 s",
                 **_ATTITUDE)
