"""Monte Carlo campaigns (``pptc montecarlo NAME``): dispersed spacecraft, robustness statistics, resumable.

A campaign draws N true spacecraft around the nominal one of an attitude scenario (``slew``,
``slew3d``, ``track``), runs each closed loop, and tells what fraction keep the funnel and the
precision, and which parameters break it. ``docs/montecarlo.md`` has the whole story; in short:

* :class:`MonteCarloConfig` -- the campaign (frozen dataclass, TOML via :mod:`scenarios.config`): the
  base scenario config, a :class:`DispersionConfig`, the pass criteria.
* :func:`draw_sample` -- sample ``i`` of a campaign with seed S, drawn from numpy
  ``SeedSequence(S, spawn_key=(i, group))`` only, so any sample can be drawn (and rerun) alone.
* :func:`run_sample_batch` -- the per-batch function: many samples in one
  :func:`scenarios.slew.run_attitude_batch` call, one table row (a dict) per sample. Every executor
  (sequential, ``concurrent.futures`` processes, Dask) runs this same function.
* :func:`run_campaign` -- the run folder: ``config.toml``, the append-only ``samples.jsonl`` (one row
  per finished sample, fsync'ed per batch; a rerun resumes), ``summary.json``, ``worst/``.

What a dispersion changes is the TRUE spacecraft; the controller keeps the nominal locked inertia
J0 = J_locked,nominal · diag(uncertainty.inertia_scale) (``run_attitude_batch(nominal_inertia=...)``).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from scenarios.config import ConfigError, apply_overrides, load_toml, to_dict, to_toml
from scenarios.runfolder import atomic_write_bytes, jsonable, write_config, write_summary

if TYPE_CHECKING:  # imported on first use (_bind_scenario_types): `pptc --help` must not load MuJoCo
    from sat_model.params import SatelliteParams
    from scenarios.slew import Slew3DConfig, SlewConfig, TrackConfig

__all__ = [
    "CAMPAIGN_TYPES",
    "PASS_CRITERIA",
    "CampaignError",
    "DispersionConfig",
    "DisturbanceDispersion",
    "InertiaDispersion",
    "InitialStateDispersion",
    "MonteCarloConfig",
    "PanelDispersion",
    "Sample",
    "SensorDispersion",
    "add_parser",
    "draw_sample",
    "read_rows",
    "rerun_sample",
    "run_campaign",
    "run_sample_batch",
    "summarize",
]

TRUNCATION_SIGMA = 3.0  # normal dispersions are truncated at ±3σ (redrawn beyond), so bounds are known
ROWS_FILE = "samples.jsonl"
DEFAULT_BATCH = 50  # satellites per run_attitude_batch call; measured in docs/montecarlo.md
LOG_BUDGET_BYTES = 1.5e9  # run_attitude_batch keeps every satellite's full log: cap the batch by it
LOG_FLOATS_PER_STEP = 64  # floats logged per satellite and control step (about; see run_attitude_batch)
DEG = math.pi / 180.0

# Stream numbers of the per-sample SeedSequence(S, spawn_key=(index, stream)): one per dispersion group,
# so switching one group on or off never changes what the others draw.
_STREAM_INERTIA, _STREAM_PANELS, _STREAM_INITIAL, _STREAM_SENSORS, _STREAM_DISTURBANCE, _STREAM_NOISE_SEED = range(6)


# ----------------------------------------------------------------------------------------- config
def _bind_scenario_types() -> None:
    """Import the scenario config classes into this module's namespace.

    The campaign dataclasses name them in (string) annotations, which :mod:`scenarios.config` resolves
    with ``typing.get_type_hints`` in this namespace. The import is deferred because the CLI imports this
    module to build its parser, and ``scenarios.slew`` loads MuJoCo and the controller (about 1 s).
    """
    if "SlewConfig" not in globals():
        from scenarios import slew

        globals().update(SlewConfig=slew.SlewConfig, Slew3DConfig=slew.Slew3DConfig, TrackConfig=slew.TrackConfig)


def _slew_config():
    _bind_scenario_types()
    return SlewConfig()


def _slew3d_config():
    _bind_scenario_types()
    return Slew3DConfig()


def _track_config():
    _bind_scenario_types()
    return TrackConfig()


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
    """Gyro bias per sample; the noise levels are the scenario's ``sensors``, the noise seed is per sample."""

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


@dataclass(frozen=True)
class DispersionConfig:
    """What is dispersed in the true spacecraft, group by group (each group has its own random stream)."""

    inertia: InertiaDispersion = field(default_factory=InertiaDispersion)  # hub principal moments and products
    panels: PanelDispersion = field(default_factory=PanelDispersion)  # hinge stiffness and damping
    initial: InitialStateDispersion = field(default_factory=InitialStateDispersion)  # initial attitude and rate
    sensors: SensorDispersion = field(default_factory=SensorDispersion)  # gyro bias; per-sample noise seed
    disturbance: DisturbanceDispersion = field(default_factory=DisturbanceDispersion)  # amplitude and phase


# name -> what it asks of one sample (every criterion is also a column of the table)
PASS_CRITERIA: dict[str, str] = {
    "funnel_kept": "the run reached T and |e_i| < ρ_i on every axis at every control step",
    "funnel_margin": "funnel_margin_min >= scenario.margin_target",
    "precision_at_T": "pointing error at T <= scenario.precision_deg",
    "precision_after_T": "pointing error <= scenario.precision_deg for all t >= T",
    "torque_unsaturated": "the commanded torque never exceeded scenario.actuator.torque_limit",
}


@dataclass(frozen=True)
class MonteCarloConfig:
    """A Monte Carlo campaign: the base scenario (nominal spacecraft) and what is dispersed in the truth."""

    samples: int = 1000  # number of samples, indices 0 .. samples − 1 (--samples overrides)
    seed: int = 0  # campaign seed S: sample i draws from SeedSequence(S, spawn_key=(i, group)) (--seed overrides)
    pass_criteria: tuple[str, ...] = ("funnel_kept", "precision_after_T")  # all must hold for a sample to pass
    required_pass_rate: float = 0.999  # fraction of samples that must pass for exit code 0
    worst_count: int = 10  # samples listed as the worst in summary.json (every failing sample is listed too)
    dispersion: DispersionConfig = field(default_factory=DispersionConfig)  # what is dispersed in the truth
    scenario: SlewConfig = field(default_factory=_slew_config)  # the base scenario: nominal spacecraft, controller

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
        if not 0.0 <= self.required_pass_rate <= 1.0:
            raise ValueError(f"required_pass_rate = {self.required_pass_rate!r} must be in [0, 1]")
        if isinstance(self.worst_count, bool) or not isinstance(self.worst_count, int) or self.worst_count < 0:
            raise ValueError(f"worst_count = {self.worst_count!r} must be an integer >= 0")
        ini, c = self.dispersion.initial, self.scenario.controller
        if c.kind in ("pptc", "ppc-exp") and not ini.attitude_bound_deg < c.rho_0_deg:
            raise ValueError(
                f"dispersion.initial.attitude_deg = {ini.attitude_deg!r} ({ini.distribution}) can draw initial"
                f" errors up to {ini.attitude_bound_deg:g}° per axis, outside the funnel"
                f" scenario.controller.rho_0_deg = {c.rho_0_deg!r}; the barrier needs |e(0)| < rho_0")
        d, s = self.dispersion.disturbance, self.scenario.disturbance
        if d.amplitude_pct > 0 and not (any(s.constant_B) or any(s.amplitude_B)):
            raise ValueError(f"dispersion.disturbance.amplitude_pct = {d.amplitude_pct!r} has nothing to scale: "
                             "scenario.disturbance.constant_B and amplitude_B are zero")
        if d.random_phase and not any(s.amplitude_B):
            raise ValueError("dispersion.disturbance.random_phase = true has no effect: "
                             "scenario.disturbance.amplitude_B is zero")


@dataclass(frozen=True)
class Slew3DCampaign(MonteCarloConfig):
    """A Monte Carlo campaign over the ``slew3d`` scenario (120° about (1,1,1)/√3)."""

    scenario: Slew3DConfig = field(default_factory=_slew3d_config)  # the base scenario: nominal spacecraft, controller


@dataclass(frozen=True)
class TrackCampaign(MonteCarloConfig):
    """A Monte Carlo campaign over the ``track`` scenario (two-axis ground-target scan)."""

    scenario: TrackConfig = field(default_factory=_track_config)  # the base scenario: nominal spacecraft, controller


CAMPAIGN_TYPES: dict[str, type[MonteCarloConfig]] = {
    "slew": MonteCarloConfig, "slew3d": Slew3DCampaign, "track": TrackCampaign,
}


class CampaignError(Exception):
    """A campaign that cannot run as asked (dispersion out of physics, foreign run folder, bad file)."""


def campaign_header(name: str) -> str:
    return (f"Monte Carlo campaign over scenario {name!r}: every parameter, with its default.\n"
            f"Run it with: pptc montecarlo {name} --config THIS_FILE [--samples N] [--workers W] [--out DIR]\n"
            "Override one value with --set key.path=value (same dotted paths as here, e.g. "
            "dispersion.inertia.principal_pct=[10.0, 10.0, 10.0]).")


# ----------------------------------------------------------------------------------------- drawing samples
@dataclass(frozen=True)
class Sample:
    """One drawn sample: the true spacecraft and what the controller assumes.

    ``inertia_scale`` is what :func:`scenarios.slew.run_attitude_batch` takes: its J0 is
    ``J_locked,true · diag(inertia_scale)``. ``drawn`` holds the drawn values by name (SI units) for
    the table.
    """

    index: int
    params: SatelliteParams  # the true spacecraft
    inertia_scale: tuple[float, float, float]
    drawn: dict[str, float]
    initial_sigma_BN: tuple[float, float, float] = (0.0, 0.0, 0.0)  # MRP of the initial attitude error
    initial_omega_BN_B: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s


def _rng(seed: int, index: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, stream)))


def _deviates(rng: np.random.Generator, distribution: str, size: int) -> np.ndarray:
    """``size`` unit deviates: uniform on [−1, 1], or standard normal truncated at ±3 (redrawn beyond)."""
    if distribution == "uniform":
        return rng.uniform(-1.0, 1.0, size)
    z = rng.standard_normal(size)
    while np.any(bad := np.abs(z) > TRUNCATION_SIGMA):
        z[bad] = rng.standard_normal(int(bad.sum()))
    return z


def nominal_spacecraft(cfg: SlewConfig):
    """The nominal true spacecraft of a scenario config (sensors, actuator, disturbance as configured)."""
    from scenarios.slew import spacecraft_params

    return spacecraft_params(cfg, 0)


def _sensors_have_stream() -> bool:
    """Whether sat_model's Sensors can pin the noise stream (else a batch draws noise by position)."""
    from sat_model.params import Sensors

    return "stream" in {f.name for f in dataclasses.fields(Sensors)}


def draw_sample(campaign: MonteCarloConfig, index: int, nominal=None) -> Sample:
    """Draw sample ``index`` of ``campaign`` from its own seed: the same (S, index) always gives the same sample.

    ``inertia_scale`` records the per-axis ratio diag(J0)/diag(J_locked,true) of the sample (the
    inertia error the controller does not know); the run itself passes the nominal J0 to
    ``run_attitude_batch`` (``nominal_inertia``), so the drawn products of inertia are unknown to it.

    Raises
    ------
    CampaignError
        The draw gives a non-physical hub (not positive definite, triangle inequality broken).
    """
    from sat_model.params import Disturbance, Gyro, Hub, Panel
    from scenarios.attitude_control import locked_inertia_B

    if nominal is None:
        nominal = nominal_spacecraft(campaign.scenario)
    disp, S = campaign.dispersion, campaign.seed
    drawn: dict[str, float] = {}

    # hub inertia: principal moments scaled, products added
    inert = disp.inertia
    dev = _deviates(_rng(S, index, _STREAM_INERTIA), inert.distribution, 6)
    J = np.array(nominal.hub.inertia_B, dtype=float)
    J_small = float(np.min(np.linalg.eigvalsh(J)))
    for i in range(3):
        J[i, i] *= 1.0 + dev[i] * inert.principal_pct[i] / 100.0
    for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        J[i, j] = J[j, i] = J[i, j] + dev[3 + k] * inert.products_pct / 100.0 * J_small
    try:
        hub = Hub(mass=nominal.hub.mass, inertia_B=tuple(tuple(float(x) for x in row) for row in J))
    except ValueError as exc:
        raise CampaignError(
            f"dispersion.inertia (principal_pct = {list(inert.principal_pct)}, products_pct = {inert.products_pct},"
            f" {inert.distribution}): sample {index} draws a non-physical hub: {exc}") from None
    for (i, j), name in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), ("xx", "yy", "zz", "xy", "xz", "yz"),
                            strict=True):
        drawn[f"hub_J{name}_kgm2"] = float(J[i, j])

    # panels: stiffness and damping per panel
    pd = disp.panels
    dev = _deviates(_rng(S, index, _STREAM_PANELS), pd.distribution, 2 * len(nominal.panels))
    panels = []
    for k, p in enumerate(nominal.panels):
        stiffness = p.stiffness * (1.0 + dev[2 * k] * pd.stiffness_pct / 100.0)
        damping = p.damping * (1.0 + dev[2 * k + 1] * pd.damping_pct / 100.0)
        panels.append(dataclasses.replace(p, stiffness=stiffness, damping=damping))
        drawn[f"{p.name}_stiffness_Nm_rad"] = stiffness
        drawn[f"{p.name}_damping_Nms_rad"] = damping
    panels_t: tuple[Panel, ...] = tuple(panels)

    # sensors: bias per sample, noise seed per sample (levels as in the scenario)
    sd = disp.sensors
    dev = _deviates(_rng(S, index, _STREAM_SENSORS), sd.distribution, 3)
    bias = np.asarray(nominal.sensors.gyro.bias_B) + dev * sd.gyro_bias
    noise_seed = int(np.random.SeedSequence(S, spawn_key=(index, _STREAM_NOISE_SEED)).generate_state(1, np.uint64)[0]
                     >> np.uint64(1))
    sensors = dataclasses.replace(nominal.sensors, gyro=Gyro(noise_std=nominal.sensors.gyro.noise_std,
                                                             bias_B=tuple(bias.tolist())), seed=noise_seed)
    if _sensors_have_stream():  # pin the noise to the sample, not to its position in a batch
        sensors = dataclasses.replace(sensors, stream=0)
    for a, b in zip("xyz", bias, strict=True):
        drawn[f"gyro_bias_{a}_rad_s"] = float(b)
    drawn["sensor_noise_seed"] = noise_seed

    # disturbance: amplitude scale, phases
    dd = disp.disturbance
    rng = _rng(S, index, _STREAM_DISTURBANCE)
    scale = 1.0 + float(_deviates(rng, dd.distribution, 1)[0]) * dd.amplitude_pct / 100.0
    phase = rng.uniform(0.0, 2.0 * math.pi, 3) if dd.random_phase else np.asarray(nominal.disturbance.phase)
    dist = nominal.disturbance
    disturbance = Disturbance(constant_B=tuple((np.asarray(dist.constant_B) * scale).tolist()),
                              amplitude_B=tuple((np.asarray(dist.amplitude_B) * scale).tolist()),
                              frequency=dist.frequency, phase=tuple(phase.tolist()))
    drawn["disturbance_scale"] = scale
    for a, ph in zip("xyz", phase, strict=True):
        drawn[f"disturbance_phase_{a}_rad"] = float(ph)

    true = dataclasses.replace(nominal, hub=hub, panels=panels_t, sensors=sensors, disturbance=disturbance)
    J_nom = np.diag(locked_inertia_B(nominal)) * np.asarray(campaign.scenario.uncertainty.inertia_scale)
    J_true = np.diag(locked_inertia_B(true))
    for a, jt, jn in zip("xyz", J_true, J_nom, strict=True):
        drawn[f"inertia_error_{a}"] = float(jt / jn - 1.0)  # truth relative to the controller's model
    # initial attitude (rotation vector, per axis) and rate errors; the reference starts at N (σ_RN(0) = 0)
    ini = disp.initial
    dev = _deviates(_rng(S, index, _STREAM_INITIAL), ini.distribution, 6)
    phi = dev[:3] * math.radians(ini.attitude_deg)
    omega0 = dev[3:] * math.radians(ini.rate_deg_s)
    angle = float(np.linalg.norm(phi))
    sigma0 = phi / angle * math.tan(angle / 4.0) if angle > 0 else np.zeros(3)
    for a, ph, w in zip("xyz", phi, omega0, strict=True):
        drawn[f"initial_attitude_{a}_rad"] = float(ph)
        drawn[f"initial_rate_{a}_rad_s"] = float(w)
    return Sample(index=index, params=true, inertia_scale=tuple((J_nom / J_true).tolist()), drawn=drawn,
                  initial_sigma_BN=tuple(sigma0.tolist()), initial_omega_BN_B=tuple(omega0.tolist()))


# ----------------------------------------------------------------------------------------- running samples
def _row(campaign: MonteCarloConfig, sample: Sample, out, batch_size: int, wall_s: float) -> dict:
    """One table row: index, seed, drawn parameters, every metric, the criteria, status."""
    cfg = campaign.scenario
    metrics = {k: v for k, v in out.metrics.items() if k not in ("timing", "targets")}
    tau_cmd = out.timeseries["torque_cmd_B"]
    limit = cfg.actuator.torque_limit
    finite = tau_cmd[np.all(np.isfinite(tau_cmd), axis=1)] if tau_cmd.size else tau_cmd
    metrics["peak_commanded_torque_Nm"] = float(np.max(np.abs(finite))) if finite.size else None
    metrics["saturated_time_s"] = float(np.sum(np.any(np.abs(finite) > limit, axis=1)) * cfg.control.period)
    targets = out.metrics["targets"]
    err_T = metrics["pointing_error_at_T_deg"]
    criteria = {
        "funnel_kept": bool(targets["funnel_kept"]["met"]),
        "funnel_margin": bool(targets["funnel_margin"]["met"]),
        "precision_at_T": err_T is not None and err_T <= cfg.precision_deg,
        "precision_after_T": bool(targets["precision_after_T"]["met"]),
        "torque_unsaturated": metrics["peak_commanded_torque_Nm"] is not None
        and metrics["peak_commanded_torque_Nm"] <= limit + 1e-9,
    }
    passed = all(criteria[c] for c in campaign.pass_criteria)
    return jsonable({
        "index": sample.index, "seed": {"entropy": campaign.seed, "spawn_key": [sample.index]},
        "status": out.status, "message": out.message, "pass": passed, "criteria": criteria,
        "params": sample.drawn, "metrics": metrics, "timing": {"batch_size": batch_size, "batch_wall_s": wall_s},
    })


def _simulate(campaign: MonteCarloConfig, samples: Sequence[Sample]) -> list:
    # The controller knows the nominal spacecraft only: J0 = J_locked,nominal · diag(uncertainty.inertia_scale),
    # the same for every sample (products of inertia drawn in the truth are unknown to it).
    from scenarios.attitude_control import locked_inertia_B
    from scenarios.registry import RunContext
    from scenarios.slew import run_attitude_batch

    scale = np.diag(campaign.scenario.uncertainty.inertia_scale)
    J0 = locked_inertia_B(nominal_spacecraft(campaign.scenario)) @ scale
    outs = run_attitude_batch(campaign.scenario, [s.params for s in samples],
                              np.array([s.inertia_scale for s in samples]), RunContext(quiet=True),
                              nominal_inertia=np.repeat(J0[None], len(samples), axis=0),
                              initial_sigma_BN=np.array([s.initial_sigma_BN for s in samples]),
                              initial_omega_BN_B=np.array([s.initial_omega_BN_B for s in samples]))
    if any(o.status == "interrupted" for o in outs):
        raise KeyboardInterrupt
    return outs


def run_sample_batch(campaign: MonteCarloConfig, indices: Sequence[int]) -> list[dict]:
    """Run the samples ``indices`` of ``campaign`` together; one table row per sample, in order.

    The per-batch function of every executor (a pure function of its arguments: no files, no output).
    A sample whose physics diverged in a batch is rerun alone (MuJoCo's divergence stops the whole
    batch model, which would otherwise mark its neighbours as failed).

    Raises
    ------
    KeyboardInterrupt
        The run was interrupted (nothing of this batch is to be kept).
    """
    indices = [int(i) for i in indices]
    nominal = nominal_spacecraft(campaign.scenario)
    samples = [draw_sample(campaign, i, nominal) for i in indices]
    t0 = time.perf_counter()
    outs = _simulate(campaign, samples)
    wall = time.perf_counter() - t0
    rows = []
    for s, o in zip(samples, outs, strict=True):
        if len(samples) > 1 and o.status == "non_finite" and o.message.startswith("physics diverged"):
            t1 = time.perf_counter()
            o = _simulate(campaign, [s])[0]
            rows.append(_row(campaign, s, o, 1, time.perf_counter() - t1))
        else:
            rows.append(_row(campaign, s, o, len(samples), wall))
    return rows


def rerun_sample(campaign: MonteCarloConfig, index: int):
    """Sample ``index`` alone: ``(row, RunOutput)`` -- the output holds the time series and can be recorded."""
    sample = draw_sample(campaign, index)
    t0 = time.perf_counter()
    out = _simulate(campaign, [sample])[0]
    return _row(campaign, sample, out, 1, time.perf_counter() - t0), out


def effective_batch(campaign: MonteCarloConfig, batch: int) -> tuple[int, str]:
    """The batch size actually used, and why it is smaller than asked (empty when it is not)."""
    cfg = campaign.scenario
    steps = round(cfg.t_final / cfg.control.period) + 1
    cap = max(1, int(LOG_BUDGET_BYTES // (8 * LOG_FLOATS_PER_STEP * steps)))
    s = cfg.sensors
    if (s.star_tracker_noise > 0 or s.gyro_noise > 0) and not _sensors_have_stream():
        return 1, ("sensor noise is on and sat_model draws a batch's noise by position in the batch: samples run "
                   "one at a time so that each gives the same result alone (see docs/montecarlo.md)")
    if batch > cap:
        return cap, f"batch capped at {cap}: the logs of {batch} satellites of {steps} steps exceed 1.5 GB"
    return batch, ""


# ----------------------------------------------------------------------------------------- executors
Job = tuple[int, ...]


def _sequential(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None) -> Iterator[list]:
    for job in jobs:
        yield run_sample_batch(campaign, job)


def _processes(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None) -> Iterator[list]:
    # fork: the children need not re-import the caller's __main__ (``python -m scenarios`` has no guard)
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        futures = [pool.submit(run_sample_batch, campaign, job) for job in jobs]
        for fut in concurrent.futures.as_completed(futures):
            yield fut.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None) -> Iterator[list]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(run_sample_batch, campaign, job, pure=False) for job in jobs]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


EXECUTORS: dict[str, Callable[..., Iterator[list]]] = {"local": _processes, "dask": _dask}


def check_executor(executor: str) -> None:
    """Raise CampaignError when the executor is unknown or its engine is not installed."""
    if executor not in EXECUTORS:
        raise CampaignError(f"--executor {executor!r} is not allowed; allowed: {', '.join(EXECUTORS)}")
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise CampaignError("--executor dask needs the optional extra: pip install -e '.[dask]'") from None


# ----------------------------------------------------------------------------------------- the run folder
def read_rows(folder: str | Path) -> tuple[dict[int, dict], int]:
    """The finished rows of ``folder/samples.jsonl`` by index, and the byte length of its complete lines.

    A last line without its newline (a crash while writing) is not a row; any other unreadable line is
    an error (the file was changed by hand).
    """
    path = Path(folder) / ROWS_FILE
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return {}, 0
    rows: dict[int, dict] = {}
    good = 0
    for number, line in enumerate(data.splitlines(keepends=True), start=1):
        if not line.endswith(b"\n"):
            break  # the partial last line of a killed run
        try:
            row = json.loads(line)
            index = row["index"]
        except (json.JSONDecodeError, KeyError, TypeError):
            raise CampaignError(f"{path}: line {number} is not a sample row; the file was changed outside pptc") \
                from None
        rows.setdefault(int(index), row)
        good += len(line)
    return rows, good


def _append_rows(path: Path, rows: list[dict]) -> None:
    text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
    with path.open("ab") as fh:
        fh.write(text.encode())
        fh.flush()
        os.fsync(fh.fileno())


def _differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if a == b else [f"{prefix.rstrip('.')} = {a!r} in the folder, {b!r} now"]


def _identity(campaign: MonteCarloConfig) -> dict:
    d = to_dict(campaign)
    d.pop("samples")  # a campaign may be extended: sample i is the same whatever the sample count
    return d


def check_folder(name: str, campaign: MonteCarloConfig, out: Path) -> None:
    """Refuse a folder that holds another campaign (other scenario, dispersion, seed or base config)."""
    summary_path, config_path = out / "summary.json", out / "config.toml"
    if summary_path.exists():
        try:
            held = json.loads(summary_path.read_text()).get("scenario")
        except json.JSONDecodeError:
            held = None
        if held is not None and held != name:
            raise CampaignError(f"{out} holds a campaign over scenario {held!r}, not {name!r}; use another --out")
    if config_path.exists():
        _bind_scenario_types()
        try:
            stored = load_toml(CAMPAIGN_TYPES[name], config_path)
        except ConfigError as exc:
            raise CampaignError(f"{out} holds a campaign config this version cannot read ({exc}); use another --out") \
                from None
        diff = _differences(_identity(stored), _identity(campaign))
        if diff:
            shown = "; ".join(diff[:5]) + (f"; and {len(diff) - 5} more" if len(diff) > 5 else "")
            raise CampaignError(f"{out} holds a different campaign ({shown}); rerun with the same config to "
                                "resume, or use another --out")
    elif (out / ROWS_FILE).exists():
        raise CampaignError(f"{out} has {ROWS_FILE} but no config.toml: not a campaign folder pptc can resume")


def _versions() -> dict[str, str]:
    from scenarios.cli import _versions as versions

    return versions()


def run_campaign(name: str, campaign: MonteCarloConfig, out: str | Path, *, workers: int = 1,
                 executor: str = "local", batch: int = DEFAULT_BATCH, scheduler: str | None = None,
                 record_worst: bool = False, say: Callable[[str], None] | None = None) -> dict:
    """Run (or resume) a campaign into the folder ``out``; returns the final summary (also on disk).

    Parameters
    ----------
    name : str
        Scenario name, a key of :data:`CAMPAIGN_TYPES`.
    campaign : MonteCarloConfig
        The campaign; ``campaign.samples`` samples are run (those already in the folder are skipped).
    out : path
        Run folder: ``config.toml``, ``samples.jsonl``, ``summary.json`` (and ``worst/``).
    workers : int
        Parallel workers (1: in this process).
    executor : {"local", "dask"}
        ``local``: ``concurrent.futures`` processes; ``dask``: a Dask cluster (``scheduler`` address, or a
        local cluster of ``workers`` processes).
    batch : int
        Samples per :func:`run_sample_batch` call (the results do not depend on it beyond rounding).
    record_worst : bool
        Rerun the worst sample alone and write ``worst/recording.rrd``.
    say : callable, optional
        Progress lines go here (None: silent).

    Raises
    ------
    CampaignError
        Bad executor, a folder holding another campaign, a non-physical draw. Nothing was run.
    """
    say = say or (lambda text: None)
    out = Path(out)
    check_executor(executor)
    if workers < 1 or batch < 1:
        raise CampaignError(f"--workers ({workers}) and --batch ({batch}) must be >= 1")
    check_folder(name, campaign, out)
    rows, good = read_rows(out)
    pending = [i for i in range(campaign.samples) if i not in rows]
    nominal = nominal_spacecraft(campaign.scenario)
    for i in pending:  # every draw is checked before anything runs
        draw_sample(campaign, i, nominal)
    out.mkdir(parents=True, exist_ok=True)
    write_config(out, to_toml(campaign, header=campaign_header(name), comments=True))
    path = out / ROWS_FILE
    if path.exists() and path.stat().st_size != good:
        with path.open("r+b") as fh:  # drop the partial last line of a killed run
            fh.truncate(good)
    b, why = effective_batch(campaign, batch)
    if why:
        say(f"note: {why}")
    if workers > 1:  # every worker gets work while there is enough of it
        b = max(1, min(b, math.ceil(len(pending) / workers)))
    jobs = [tuple(pending[k:k + b]) for k in range(0, len(pending), b)]
    base = dict(scenario=name, kind="montecarlo", seed=campaign.seed, samples=campaign.samples,
                versions=_versions(), parameters=jsonable(to_dict(campaign)),
                execution={"executor": executor if workers > 1 or executor == "dask" else "sequential",
                           "workers": workers, "batch": b, "scheduler": scheduler})
    say(f"{len(rows)} of {campaign.samples} samples already in {path}; running {len(pending)} in {len(jobs)} "
        f"batches of up to {b}")
    run = _sequential if workers == 1 and executor == "local" else EXECUTORS[executor]
    t0 = time.perf_counter()
    done_now, status, message = 0, "running", "the campaign started and has not finished"
    write_summary(out, summarize(campaign, rows, base | dict(status=status, message=message)))
    try:
        if jobs:
            for batch_rows in run(campaign, jobs, workers, scheduler):
                _append_rows(path, batch_rows)
                for r in batch_rows:
                    rows.setdefault(r["index"], r)
                done_now += len(batch_rows)
                elapsed = time.perf_counter() - t0
                rate = done_now / elapsed
                left = len(pending) - done_now
                fails = sum(1 for i, r in rows.items() if i < campaign.samples and not r["pass"])
                say(f"[{len(rows):>6}/{campaign.samples}] {rate:6.2f} samples/s  ETA {left / rate:7.0f} s  "
                    f"failing so far: {fails}")
                write_summary(out, summarize(campaign, rows, base | dict(status=status, message=message,
                                                                         wall_time_s=elapsed)))
        status, message = "completed", f"all {campaign.samples} samples done"
    except KeyboardInterrupt:
        status, message = "interrupted", (f"interrupted by the user after {done_now} new samples; rerun the same "
                                          "command to resume")
    summary = summarize(campaign, rows, base | dict(status=status, message=message,
                                                    wall_time_s=time.perf_counter() - t0))
    write_summary(out, summary)
    chosen = [r for i, r in rows.items() if i < campaign.samples]
    if record_worst and status == "completed" and chosen:
        worst = min(chosen, key=_severity)["index"]
        summary["worst_recording"] = record_sample(name, campaign, worst, out / "worst", stored=rows[worst])
        write_summary(out, summary)
    return summary


def record_sample(name: str, campaign: MonteCarloConfig, index: int, folder: Path, stored: dict | None) -> dict:
    """Rerun sample ``index`` alone into ``folder`` (summary.json, recording.rrd); compare with its stored row."""
    from scenarios.slew import record_attitude

    row, out = rerun_sample(campaign, index)
    info: dict[str, Any] = {"index": index, "folder": str(folder)}
    if stored is not None:
        info["max_relative_difference"] = max_relative_difference(stored["metrics"], row["metrics"])
        info["matches_table"] = info["max_relative_difference"] <= 1e-6
    folder.mkdir(parents=True, exist_ok=True)
    write_summary(folder, {"scenario": name, "kind": "montecarlo-sample", **row, **info,
                           "parameters": jsonable(to_dict(campaign))})
    out.extra["scenario"] = name
    rrd = folder / "recording.rrd"
    record_attitude(out, rrd, f"{name}-montecarlo-sample{index}", False)
    info["recording"] = str(rrd)
    return info


def max_relative_difference(a: dict, b: dict) -> float:
    """Largest |a − b| / max(|a|, |b|) over the numeric entries of two metric dicts (inf when keys or types differ)."""
    if set(a) != set(b):
        return math.inf
    worst = 0.0
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, bool) or isinstance(y, bool) or x is None or y is None:
            if x != y:
                return math.inf
            continue
        if x != y:
            worst = max(worst, abs(x - y) / max(abs(x), abs(y)))
    return worst


# ----------------------------------------------------------------------------------------- statistics
PERCENTILES = (1, 5, 50, 95, 99)


def _stats(values: list) -> dict:
    nums = np.array([v for v in values if v is not None and not isinstance(v, bool)], dtype=float)
    out: dict[str, Any] = {"n": int(nums.size), "null": len(values) - int(nums.size)}
    if nums.size:
        out.update(mean=float(nums.mean()), min=float(nums.min()), max=float(nums.max()))
        for p, v in zip(PERCENTILES, np.percentile(nums, PERCENTILES), strict=True):
            out[f"p{p}"] = float(v)
    return out


def _lower_bound(passes: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper–Pearson lower confidence bound of a pass rate."""
    if n == 0 or passes == 0:
        return 0.0
    from scipy.stats import beta

    return float(beta.ppf(1.0 - confidence, passes, n - passes + 1))


def _rate(passes: int, n: int) -> dict:
    return {"count": passes, "of": n, "rate": passes / n if n else None, "lower_95": _lower_bound(passes, n)}


def _severity(row: dict) -> tuple:
    """Sort key, worst first: failing samples, then the smallest funnel margin, then the largest error after T."""
    m = row["metrics"]
    margin = m.get("funnel_margin_min")
    err = m.get("max_pointing_error_after_T_deg")
    return (row["pass"], -math.inf if margin is None else margin, -(math.inf if err is None else err), row["index"])


def _brief(row: dict) -> dict:
    failed = [c for c, ok in row["criteria"].items() if not ok]
    keys = ("funnel_margin_min", "pointing_error_at_T_deg", "max_pointing_error_after_T_deg",
            "peak_commanded_torque_Nm", "saturated_time_s", "residual_vibration_rad")
    return {"index": row["index"], "pass": row["pass"], "status": row["status"], "message": row["message"],
            "failed_criteria": failed, "metrics": {k: row["metrics"].get(k) for k in keys}, "params": row["params"]}


def summarize(campaign: MonteCarloConfig, rows: dict[int, dict], base: dict) -> dict:
    """The campaign's summary from its rows (samples beyond ``campaign.samples`` are left out)."""
    chosen = [rows[i] for i in sorted(rows) if i < campaign.samples]
    n = len(chosen)
    passes = sum(r["pass"] for r in chosen)
    statuses: dict[str, int] = {}
    for r in chosen:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    metric_names = sorted({k for r in chosen for k in r["metrics"]})
    param_names = sorted({k for r in chosen for k in r["params"]})
    overall = _rate(passes, n) | {"required": campaign.required_pass_rate,
                                  "met": n == campaign.samples and n > 0
                                  and passes / n >= campaign.required_pass_rate}
    ranked = sorted(chosen, key=_severity)
    summary = dict(base)
    summary.update(
        done=n,
        pass_criteria={c: PASS_CRITERIA[c] for c in campaign.pass_criteria},
        pass_rate=overall,
        criteria={c: _rate(sum(r["criteria"][c] for r in chosen), n) for c in PASS_CRITERIA},
        statuses=statuses,
        metrics={k: _stats([r["metrics"].get(k) for r in chosen]) for k in metric_names},
        parameters_drawn={k: _stats([r["params"].get(k) for r in chosen]) for k in param_names},
        failures=[_brief(r) for r in ranked if not r["pass"]],
        worst=[_brief(r) for r in ranked[:campaign.worst_count]],
        sensitivity=_sensitivity(chosen, param_names),
        throughput=_throughput(campaign, chosen, base.get("wall_time_s")),
    )
    return summary


def _sensitivity(rows: list[dict], param_names: list[str]) -> dict:
    """Spearman rank correlation of each drawn parameter with the funnel margin and the error after T."""
    if len(rows) < 3:
        return {}
    from scipy.stats import spearmanr

    out = {}
    for target in ("funnel_margin_min", "max_pointing_error_after_T_deg"):
        y = np.array([r["metrics"].get(target) for r in rows], dtype=float)
        ok = np.isfinite(y)
        corr = {}
        for p in param_names:
            if p == "sensor_noise_seed":
                continue
            x = np.array([r["params"][p] for r in rows], dtype=float)
            if ok.sum() >= 3 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
                corr[p] = float(spearmanr(x[ok], y[ok]).statistic)
        out[target] = dict(sorted(corr.items(), key=lambda kv: -abs(kv[1])))
    return out


def _throughput(campaign: MonteCarloConfig, rows: list[dict], wall: float | None) -> dict:
    cfg = campaign.scenario
    # batch wall time per sample, summed: the compute spent (independent of the number of workers)
    compute = sum(r["timing"]["batch_wall_s"] / r["timing"]["batch_size"] for r in rows)
    steps = sum((r["metrics"].get("sim_time_s") or 0.0) / cfg.physics.timestep for r in rows)
    return {"compute_s": compute, "compute_s_per_sample": compute / len(rows) if rows else None,
            "us_per_satellite_physics_step": 1e6 * compute / steps if steps else None,
            "wall_time_s_this_invocation": wall}


def summary_table(summary: dict) -> str:
    """The few lines printed at the end of a campaign."""
    pr = summary["pass_rate"]
    lines = [f"samples done: {summary['done']} of {summary['samples']}   statuses: {summary['statuses']}"]
    rate = "-" if pr["rate"] is None else f"{100 * pr['rate']:.2f} %"
    lines.append(f"pass ({' and '.join(summary['pass_criteria'])}): {pr['count']}/{pr['of']} = {rate}"
                 f"  (95 % lower bound {100 * pr['lower_95']:.2f} %, required {100 * pr['required']:.2f} %)")
    for c, r in summary["criteria"].items():
        lines.append(f"  {c:<20} {r['count']:>6}/{r['of']}")
    lines.append(f"{'metric':<34} {'p1':>10} {'p50':>10} {'p99':>10} {'worst':>10}")
    for k, low_is_bad in (("funnel_margin_min", True), ("pointing_error_at_T_deg", False),
                          ("max_pointing_error_after_T_deg", False), ("peak_commanded_torque_Nm", False),
                          ("residual_vibration_rad", False)):
        s = summary["metrics"].get(k, {})
        if s.get("n"):
            worst = s["min"] if low_is_bad else s["max"]
            lines.append(f"{k:<34} {s['p1']:>10.4g} {s['p50']:>10.4g} {s['p99']:>10.4g} {worst:>10.4g}")
    for f in summary["failures"][:20]:
        lines.append(f"FAILED sample {f['index']}: {', '.join(f['failed_criteria'])} ({f['status']}: {f['message']})")
    if len(summary["failures"]) > 20:
        lines.append(f"... and {len(summary['failures']) - 20} more failing samples in summary.json")
    t = summary["throughput"]
    if t["compute_s_per_sample"] is not None:
        lines.append(f"compute: {t['compute_s_per_sample']:.3f} s per sample, "
                     f"{t['us_per_satellite_physics_step']:.2f} us per satellite-physics-step")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------- command line
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def add_parser(sub) -> None:
    """Register the ``montecarlo`` subcommand on the CLI's subparsers."""
    sp = sub.add_parser(
        "montecarlo", help="Monte Carlo campaign over dispersed spacecraft (pass rates, percentiles, worst cases)",
        description="Run N closed loops of an attitude scenario with the true spacecraft dispersed (inertia, panels, "
                    "sensors, disturbance) and the controller's nominal model fixed. Writes DIR/config.toml, "
                    "DIR/samples.jsonl (one row per sample, append-only: rerunning the same command resumes) and "
                    "DIR/summary.json. Exit code 0 = the pass rate reaches required_pass_rate, 1 = it does not, "
                    "2 = bad input, 130 = interrupted.")
    sp.add_argument("name", help=f"scenario name: {', '.join(CAMPAIGN_TYPES)}")
    sp.add_argument("--samples", type=int, metavar="N", help="number of samples (default: the config's samples)")
    sp.add_argument("--seed", type=int, metavar="S", help="campaign seed (default: the config's seed)")
    sp.add_argument("--workers", type=int, default=1, metavar="W", help="parallel workers (default 1: this process)")
    sp.add_argument("--executor", default="local", metavar="local|dask",
                    help="local: concurrent.futures processes; dask: a Dask cluster (extra [dask])")
    sp.add_argument("--scheduler", metavar="ADDRESS",
                    help="with --executor dask: the scheduler of a running cluster (default: a local cluster)")
    sp.add_argument("--batch", type=int, default=DEFAULT_BATCH, metavar="B",
                    help=f"samples simulated together in one model (default {DEFAULT_BATCH})")
    sp.add_argument("--out", metavar="DIR", help="campaign folder (default runs/montecarlo-NAME)")
    sp.add_argument("--config", metavar="FILE.toml", help="campaign config file (default: the built-in campaign)")
    sp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                    help="override a campaign value, e.g. scenario.t_final=100.0 or "
                         "dispersion.inertia.principal_pct=[10.0, 10.0, 10.0]")
    sp.add_argument("--record-worst", action="store_true",
                    help="rerun the worst sample alone and write DIR/worst/recording.rrd")
    sp.add_argument("--only", type=int, metavar="INDEX",
                    help="rerun sample INDEX alone into DIR/sample-INDEX/ (summary.json, recording.rrd)")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.set_defaults(func=cmd_montecarlo)


def resolve_campaign(name: str, config_file: str | None, overrides: list[str], samples: int | None,
                     seed: int | None) -> MonteCarloConfig:
    """Defaults (or the file), then --set, then --samples/--seed; ConfigError on any bad key or value."""
    _bind_scenario_types()
    if name not in CAMPAIGN_TYPES:
        raise ConfigError(f"no Monte Carlo campaign for scenario {name!r}; available: {', '.join(CAMPAIGN_TYPES)}")
    cls = CAMPAIGN_TYPES[name]
    cfg = load_toml(cls, config_file) if config_file else cls()
    sets = list(overrides)
    if samples is not None:
        sets.append(f"samples={samples}")
    if seed is not None:
        sets.append(f"seed={seed}")
    return apply_overrides(cfg, sets)


def cmd_montecarlo(args: argparse.Namespace) -> int:
    prefix = f"pptc montecarlo {args.name}"

    def err(text: str) -> None:
        print(f"{prefix}: {text}", file=sys.stderr)

    def say(text: str) -> None:
        if not args.quiet:
            print(text, flush=True)

    try:
        campaign = resolve_campaign(args.name, args.config, args.set or [], args.samples, args.seed)
    except ConfigError as exc:
        err(str(exc))
        return EXIT_BAD_INPUT
    out = Path(args.out or f"runs/montecarlo-{args.name}")
    try:
        if args.only is not None:
            if args.only < 0:
                raise CampaignError(f"--only {args.only}: a sample index is >= 0")
            check_folder(args.name, campaign, out)
            rows, _ = read_rows(out)
            info = record_sample(args.name, campaign, args.only, out / f"sample-{args.only}", rows.get(args.only))
            row = json.loads((out / f"sample-{args.only}" / "summary.json").read_text())
            say(json.dumps({k: row[k] for k in ("index", "status", "pass", "criteria", "metrics")}, indent=1))
            if "matches_table" in info:
                say(f"stored row {'matches' if info['matches_table'] else 'DIFFERS'} "
                    f"(max relative difference {info['max_relative_difference']:.3g})")
            say(f"recording: {info['recording']}")
            return EXIT_OK if row["pass"] else EXIT_FAILED
        summary = run_campaign(args.name, campaign, out, workers=args.workers, executor=args.executor,
                               batch=args.batch, scheduler=args.scheduler, record_worst=args.record_worst, say=say)
    except CampaignError as exc:
        err(str(exc))
        return EXIT_BAD_INPUT
    say(summary_table(summary))
    say(f"status: {summary['status']} ({summary['message']})")
    say(f"campaign folder: {out}")
    if "worst_recording" in summary:
        say(f"worst sample {summary['worst_recording']['index']}: {summary['worst_recording']['recording']}")
    if summary["status"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK if summary["pass_rate"]["met"] else EXIT_FAILED


def write_campaign_file(name: str = "slew") -> Path:
    """(Re)write ``scenarios/configs/montecarlo-NAME.toml`` from the dataclass defaults."""
    path = Path(__file__).parent / "configs" / f"montecarlo-{name}.toml"
    atomic_write_bytes(path, to_toml(CAMPAIGN_TYPES[name](), header=campaign_header(name), comments=True).encode())
    return path
