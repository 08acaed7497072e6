"""The campaign's configuration: the base scenario (the nominal spacecraft and the controller), what is dispersed
in the true spacecraft, and the pass criteria (frozen dataclasses, TOML via :mod:`scenarios.config`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from scenarios.attitude.scenarios import Slew3DConfig, SlewConfig, SlewRWConfig, TrackConfig
from scenarios.attitude.targets import TARGETS
from scenarios.config import ConfigError, apply_overrides, load_toml, to_toml
from scenarios.runfolder import atomic_write_bytes

__all__ = [
    "CAMPAIGN_TYPES",
    "PASS_CRITERIA",
    "CampaignError",
    "DispersionConfig",
    "DisturbanceDispersion",
    "FaultDispersion",
    "InertiaDispersion",
    "InitialStateDispersion",
    "MonteCarloConfig",
    "PanelDispersion",
    "PulseDispersion",
    "SensorDispersion",
    "campaign_header",
    "resolve_campaign",
    "write_campaign_file",
]

TRUNCATION_SIGMA = 3.0  # normal dispersions are truncated at ±3σ (redrawn beyond), so bounds are known


def _check_spread(name: str, value: float, distribution: str, upper: float | None) -> None:
    """A spread must be finite, >= 0 and (for relative spreads) keep the factor 1 + δ positive."""
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} = {value!r} must be a finite number >= 0")
    if upper is not None:
        reach = value * (TRUNCATION_SIGMA if distribution == "normal" else 1.0)
        if reach >= upper:
            what = f"{TRUNCATION_SIGMA:g}·{name}" if distribution == "normal" else name
            raise ValueError(f"{name} = {value!r} is too large for a {distribution} dispersion: {what} must be "
                             f"< {upper:g} % so that every drawn value stays positive")


def _check_distribution(value: str) -> None:
    if value not in ("uniform", "normal"):
        raise ValueError(f"distribution = {value!r} is not allowed; allowed: 'uniform', 'normal'")


@dataclass(frozen=True)
class InertiaDispersion:
    """Hub inertia of the true spacecraft (the controller keeps the nominal locked inertia J0)."""

    distribution: Literal["uniform", "normal"] = "uniform"  # uniform: δ in ±spread; normal: 1σ = spread, ±3σ
    principal_pct: tuple[float, ...] = (20.0, 20.0, 20.0)  # %, hub J_xx, J_yy, J_zz: true = nominal·(1 + δ)
    products_pct: float = 5.0  # %, of the smallest nominal hub principal moment, added to J_xy, J_xz, J_yz
    non_physical: Literal["refuse", "redraw"] = "refuse"  # a draw that is no rigid body: refuse the campaign, or redraw

    def __post_init__(self):
        _check_distribution(self.distribution)
        if len(self.principal_pct) != 3:
            raise ValueError(f"principal_pct = {list(self.principal_pct)!r} must have 3 entries (x, y, z)")
        for i, p in enumerate(self.principal_pct):
            _check_spread(f"principal_pct[{i}]", p, self.distribution, 100.0)
        _check_spread("products_pct", self.products_pct, self.distribution, None)


@dataclass(frozen=True)
class PanelDispersion:
    """Hinge stiffness and damping of each panel, drawn independently per panel."""

    distribution: Literal["uniform", "normal"] = "uniform"  # uniform: δ in ±spread; normal: 1σ = spread, ±3σ
    stiffness_pct: float = 30.0  # %, each panel's hinge stiffness: true = nominal·(1 + δ)
    damping_pct: float = 30.0  # %, each panel's hinge damping: true = nominal·(1 + δ)

    def __post_init__(self):
        _check_distribution(self.distribution)
        _check_spread("stiffness_pct", self.stiffness_pct, self.distribution, 100.0)
        _check_spread("damping_pct", self.damping_pct, self.distribution, 100.0)


@dataclass(frozen=True)
class InitialStateDispersion:
    """Initial attitude and rate errors of the true spacecraft relative to the reference at t = 0."""

    distribution: Literal["uniform", "normal"] = "normal"  # uniform: δ in ±spread; normal: 1σ = spread, ±3σ
    attitude_deg: float = 0.0  # deg, per body axis of the initial rotation vector from the reference
    rate_deg_s: float = 0.0  # deg/s, per body axis of the initial angular velocity

    def __post_init__(self):
        _check_distribution(self.distribution)
        _check_spread("attitude_deg", self.attitude_deg, self.distribution, None)
        _check_spread("rate_deg_s", self.rate_deg_s, self.distribution, None)

    @property
    def attitude_bound_deg(self) -> float:
        """The largest per-axis initial attitude error this dispersion can draw (uniform: spread; normal: 3σ)."""
        return self.attitude_deg * (1.0 if self.distribution == "uniform" else TRUNCATION_SIGMA)


@dataclass(frozen=True)
class SensorDispersion:
    """Gyro bias per sample (on top of the spacecraft's own initial-bias draw); the noise levels are the
    spacecraft's, the noise seed is per sample."""

    distribution: Literal["uniform", "normal"] = "normal"  # uniform: δ in ±spread; normal: 1σ = spread, ±3σ
    gyro_bias: float = 0.0  # rad/s, per body axis, added to the scenario's sensors.gyro_bias_B

    def __post_init__(self):
        _check_distribution(self.distribution)
        _check_spread("gyro_bias", self.gyro_bias, self.distribution, None)


@dataclass(frozen=True)
class DisturbanceDispersion:
    """Amplitude (and phase) of the scenario's disturbance torque."""

    distribution: Literal["uniform", "normal"] = "uniform"  # uniform: δ in ±spread; normal: 1σ = spread, ±3σ
    amplitude_pct: float = 0.0  # %, scales the scenario's disturbance constant_B and amplitude_B by (1 + δ)
    random_phase: bool = False  # draw the harmonic phase of each axis uniformly in [0, 2π) rad

    def __post_init__(self):
        _check_distribution(self.distribution)
        _check_spread("amplitude_pct", self.amplitude_pct, self.distribution, 100.0)


def _check_range(name: str, value: tuple[float, float], lowest: float, strict: bool,
                 highest: float | None = None) -> None:
    lo, hi = value
    above = highest is not None and hi > highest
    if not (math.isfinite(lo) and math.isfinite(hi)) or not (lo > lowest if strict else lo >= lowest) or lo > hi \
            or above:
        most = "" if highest is None else f" <= {highest:g}"
        raise ValueError(f"{name} = {list(value)!r} must be [min, max] with {lowest:g} {'<' if strict else '<='} min "
                         f"<= max{most}, finite")


@dataclass(frozen=True)
class PulseDispersion:
    """Disturbance torque pulses drawn per sample (a thruster misfire), on top of the spacecraft file's own."""

    count: int = 0  # pulses per sample (0: none); pulse k draws from its own stream, whatever the count
    torque: tuple[float, float] = (5.0, 5.0)  # N m, [min, max]: |τ| uniform in it (min = max: fixed)
    duration: tuple[float, float] = (0.5, 0.5)  # s, [min, max]: uniform in it (min = max: fixed)
    window: Literal["after_T", "whole_run"] = "after_T"  # start uniform in [T, t_final − settle − duration] or [0, …]
    direction: Literal["sphere", "axis"] = "sphere"  # uniform on the unit sphere, or ± one body axis (1/6 each)
    settle: float = 0.0  # s kept free at the end of the run: every pulse ends this long before t_final at the latest

    def __post_init__(self):
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 0:
            raise ValueError(f"count = {self.count!r} must be an integer >= 0")
        _check_range("torque", self.torque, 0.0, False)
        _check_range("duration", self.duration, 0.0, True)
        if self.window not in ("after_T", "whole_run"):
            raise ValueError(f"window = {self.window!r} is not allowed; allowed: 'after_T', 'whole_run'")
        if self.direction not in ("sphere", "axis"):
            raise ValueError(f"direction = {self.direction!r} is not allowed; allowed: 'sphere', 'axis'")
        if not (isinstance(self.settle, int | float) and math.isfinite(self.settle) and self.settle >= 0.0):
            raise ValueError(f"settle = {self.settle!r} must be a finite time >= 0 s")

    def earliest_start(self, T: float) -> float:
        """The start of the window a pulse's start is drawn in: T (``after_T``) or 0 (``whole_run``)."""
        return T if self.window == "after_T" else 0.0


_FAULT_KINDS = ("none", "wheel_off", "torque_drop", "star_tracker_outage", "gyro_bias_step")


@dataclass(frozen=True)
class FaultDispersion:
    """One fault per sample (sat_model.faults), on top of the spacecraft file's own; its own random stream.

    A wheel off (one wheel, uniform over the spacecraft's) and a gyro bias step last to the end of the run; a torque
    drop and a star-tracker outage last a drawn duration (a fault still on at t_final lasts to the end)."""

    kind: Literal["none", "wheel_off", "torque_drop", "star_tracker_outage", "gyro_bias_step"] = "none"  # none: off
    start: tuple[float, float] = (0.0, 25.0)  # s, [min, max]: the fault's start, uniform in it
    duration: tuple[float, float] = (5.0, 20.0)  # s, [min, max], uniform (torque_drop, star_tracker_outage)
    factor: tuple[float, float] = (0.4, 0.7)  # [min, max] in (0, 1], uniform: share of every torque limit left
    bias_deg_h: tuple[float, float] = (5.0, 20.0)  # deg/h, [min, max]: |bias step|, uniform; axis uniform on sphere

    def __post_init__(self):
        if self.kind not in _FAULT_KINDS:
            raise ValueError(f"kind = {self.kind!r} is not allowed; allowed: {', '.join(map(repr, _FAULT_KINDS))}")
        _check_range("start", self.start, 0.0, False)
        _check_range("duration", self.duration, 0.0, True)
        _check_range("factor", self.factor, 0.0, True, 1.0)
        _check_range("bias_deg_h", self.bias_deg_h, 0.0, False)

    @property
    def lasts(self) -> bool:
        """Whether the fault has a drawn duration (torque_drop, star_tracker_outage); the others last to the end."""
        return self.kind in ("torque_drop", "star_tracker_outage")


@dataclass(frozen=True)
class DispersionConfig:
    """What is dispersed in the true spacecraft, group by group (each group has its own random stream)."""

    inertia: InertiaDispersion = field(default_factory=InertiaDispersion)  # hub principal moments and products
    panels: PanelDispersion = field(default_factory=PanelDispersion)  # hinge stiffness and damping
    initial: InitialStateDispersion = field(default_factory=InitialStateDispersion)  # initial attitude and rate
    sensors: SensorDispersion = field(default_factory=SensorDispersion)  # gyro bias; per-sample noise seed
    disturbance: DisturbanceDispersion = field(default_factory=DisturbanceDispersion)  # amplitude and phase
    pulses: PulseDispersion = field(default_factory=PulseDispersion)  # torque pulses: count, size, start window
    faults: FaultDispersion = field(default_factory=FaultDispersion)  # one fault per sample: kind, start, size


# name -> what it asks of one sample: the run's targets (scenarios.attitude.targets, the one definition; every
# criterion is also a column of the table)
PASS_CRITERIA: dict[str, str] = {name: t.description for name, t in TARGETS.items()}


@dataclass(frozen=True)
class MonteCarloConfig:
    """A Monte Carlo campaign: the base scenario (nominal spacecraft) and what is dispersed in the truth."""

    samples: int = 3000  # indices 0 .. samples − 1 (--samples overrides); 2995 with no failure show 99.9 %
    seed: int = 0  # campaign seed S: sample i draws from SeedSequence(S, spawn_key=(i, group)) (--seed overrides)
    pass_criteria: tuple[str, ...] = ("funnel_kept", "precision_after_T")  # all must hold for a sample to pass
    required_pass_rate: float = 0.999  # exit code 0 needs the pass rate's one-sided 95 % lower bound >= this
    worst_count: int = 10  # samples listed as the worst in summary.json (every failing sample is listed too)
    dispersion: DispersionConfig = field(default_factory=DispersionConfig)  # what is dispersed in the truth
    scenario: SlewConfig = field(default_factory=SlewConfig)  # the base scenario: nominal spacecraft, controller

    def __post_init__(self):
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise ValueError(f"samples = {self.samples!r} must be an integer >= 1")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed = {self.seed!r} must be an integer >= 0")
        if not self.pass_criteria:
            raise ValueError("pass_criteria = [] must name at least one criterion; allowed: "
                             + ", ".join(PASS_CRITERIA))
        for c in self.pass_criteria:
            if c not in PASS_CRITERIA:
                raise ValueError(f"pass_criteria entry {c!r} is not allowed; allowed: {', '.join(PASS_CRITERIA)}")
        if len(set(self.pass_criteria)) != len(self.pass_criteria):
            raise ValueError(f"pass_criteria = {list(self.pass_criteria)!r} names a criterion twice")
        if not 0.0 <= self.required_pass_rate < 1.0:  # also refuses nan
            raise ValueError(f"required_pass_rate = {self.required_pass_rate!r} must be in [0, 1): the requirement "
                             "is judged on the pass rate's 95 % lower bound, which no finite campaign brings to 1 "
                             "(n passes out of n show 0.05^(1/n))")
        if isinstance(self.worst_count, bool) or not isinstance(self.worst_count, int) or self.worst_count < 0:
            raise ValueError(f"worst_count = {self.worst_count!r} must be an integer >= 0")
        ini, c = self.dispersion.initial, self.scenario.controller
        pd, t_final = self.dispersion.pulses, self.scenario.t_final
        earliest = pd.earliest_start(c.T)
        if pd.count and not earliest + pd.duration[1] <= t_final - pd.settle:
            raise ValueError(
                f"dispersion.pulses.duration = {list(pd.duration)!r} s does not fit in the start window "
                f"(window = {pd.window!r}): a pulse must start at or after {earliest:g} s and end by "
                f"scenario.t_final − dispersion.pulses.settle = {t_final:g} − {pd.settle:g} s")
        fd = self.dispersion.faults
        if fd.kind != "none" and not fd.start[1] < t_final:
            raise ValueError(f"dispersion.faults.start = {list(fd.start)!r} s: a {fd.kind} must start before "
                             f"scenario.t_final = {t_final:g} s")
        if c.kind in ("pptc", "ppc-exp") and not ini.attitude_bound_deg < c.rho_0_deg:
            raise ValueError(
                f"dispersion.initial.attitude_deg = {ini.attitude_deg!r} ({ini.distribution}) can draw initial"
                f" errors up to {ini.attitude_bound_deg:g}° per axis, outside the funnel"
                f" scenario.controller.rho_0_deg = {c.rho_0_deg!r}; the barrier needs |e(0)| < rho_0")


@dataclass(frozen=True)
class Slew3DCampaign(MonteCarloConfig):
    """A Monte Carlo campaign over the ``slew3d`` scenario (120° about (1,1,1)/√3)."""

    scenario: Slew3DConfig = field(default_factory=Slew3DConfig)  # the base scenario: nominal spacecraft, controller


@dataclass(frozen=True)
class SlewRWCampaign(MonteCarloConfig):
    """A Monte Carlo campaign over the ``slew-rw`` scenario (45° on four reaction wheels)."""

    scenario: SlewRWConfig = field(default_factory=SlewRWConfig)  # the base scenario: nominal spacecraft, controller


@dataclass(frozen=True)
class TrackCampaign(MonteCarloConfig):
    """A Monte Carlo campaign over the ``track`` scenario (two-axis ground-target scan)."""

    scenario: TrackConfig = field(default_factory=TrackConfig)  # the base scenario: nominal spacecraft, controller


CAMPAIGN_TYPES: dict[str, type[MonteCarloConfig]] = {
    "slew": MonteCarloConfig, "slew3d": Slew3DCampaign, "slew-rw": SlewRWCampaign, "track": TrackCampaign,
}


class CampaignError(Exception):
    """A campaign that cannot run as asked (dispersion out of physics, foreign run folder, bad file)."""


def campaign_header(name: str) -> str:
    return (f"Monte Carlo campaign over scenario {name!r}: every parameter, with its default.\n"
            f"Run it with: pptc montecarlo {name} --config THIS_FILE [--samples N] [--workers W] [--out DIR]\n"
            "Override one value with --set key.path=value (same dotted paths as here, e.g. "
            "dispersion.inertia.principal_pct=[10.0, 10.0, 10.0]).")


def resolve_campaign(name: str, config_file: str | None, overrides: list[str], samples: int | None,
                     seed: int | None) -> MonteCarloConfig:
    """Defaults (or the file), then --set, then --samples/--seed; ConfigError on any bad key or value."""
    if name not in CAMPAIGN_TYPES:
        raise ConfigError(f"no Monte Carlo campaign for scenario {name!r}; available: {', '.join(CAMPAIGN_TYPES)}")
    cls = CAMPAIGN_TYPES[name]
    cfg = load_toml(cls, config_file) if config_file else cls()
    for option, value, least in (("--samples", samples, 1), ("--seed", seed, 0)):
        if value is not None and not (isinstance(value, int) and value >= least):
            raise ConfigError(f"{option} {value}: must be an integer >= {least}")
    sets = [_campaign_key(cfg, item) for item in overrides]
    if samples is not None:
        sets.append(f"samples={samples}")
    if seed is not None:
        sets.append(f"seed={seed}")
    try:
        return apply_overrides(cfg, sets)  # all at once: the values are checked together, as in pptc run
    except ConfigError as exc:
        text = str(exc)
        for item, typed in zip(sets[: len(overrides)], overrides, strict=True):
            if item != typed:  # say the key as it was typed
                text = text.replace(f"--set {item.split('=', 1)[0].strip()}", f"--set {typed.split('=', 1)[0].strip()}")
        raise ConfigError(text) from None


def _campaign_key(cfg: MonteCarloConfig, item: str) -> str:
    """One --set of a campaign: its own keys (``samples``, ``dispersion.…``, ``scenario.…``) as they are, and a key
    of its scenario as in ``pptc run`` (``controller.T=…`` is ``scenario.controller.T=…``)."""
    head = item.split("=", 1)[0].strip().split(".")[0]
    own = {f.name for f in dataclasses.fields(cfg)}
    scenario = {f.name for f in dataclasses.fields(cfg.scenario)}
    return f"scenario.{item.lstrip()}" if head not in own and head in scenario else item


def write_campaign_file(name: str = "slew") -> Path:
    """(Re)write ``scenarios/configs/montecarlo-NAME.toml`` from the dataclass defaults."""
    path = Path(__file__).resolve().parents[1] / "configs" / f"montecarlo-{name}.toml"
    atomic_write_bytes(path, to_toml(CAMPAIGN_TYPES[name](), header=campaign_header(name), comments=True).encode())
    return path
