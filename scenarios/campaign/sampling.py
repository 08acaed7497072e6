"""Drawing the samples of a campaign: sample i of a campaign with seed S draws from numpy
``SeedSequence(S, spawn_key=(i, group))`` only (one stream per dispersion group), so any sample can be
drawn, and rerun, alone; switching one group on or off never changes what the others draw."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sat_model.faults import GyroBiasStep, StarTrackerOutage, TorqueDrop, WheelOff
from sat_model.params import Disturbance, Hub, Panel, SatelliteParams, TorquePulse
from scenarios.attitude.scenarios import SlewConfig, spacecraft_params
from scenarios.campaign.config import TRUNCATION_SIGMA, CampaignError, MonteCarloConfig

__all__ = ["Sample", "draw_sample", "nominal_spacecraft"]

# Stream numbers of the per-sample SeedSequence(S, spawn_key=(index, stream)): one per dispersion group (pulse k
# of the pulses group: spawn_key=(index, _STREAM_PULSES, k)). A new group takes a new number, so that no existing
# draw changes.
_STREAM_INERTIA, _STREAM_PANELS, _STREAM_INITIAL, _STREAM_SENSORS, _STREAM_DISTURBANCE, _STREAM_NOISE_SEED = range(6)
_STREAM_PULSES = 6
_STREAM_FAULTS = 7


@dataclass(frozen=True)
class Sample:
    """One drawn sample: the true spacecraft and what the controller assumes.

    ``inertia_scale`` is the per-axis ratio diag(J0)/diag(J_locked,true) of the sample (the inertia error
    the controller does not know); ``drawn`` holds the drawn values by name (SI units) for the table.
    """

    index: int
    params: SatelliteParams  # the true spacecraft
    inertia_scale: tuple[float, float, float]
    drawn: dict[str, float]
    initial_sigma_BN: tuple[float, float, float] = (0.0, 0.0, 0.0)  # MRP of the initial attitude error
    initial_omega_BN_B: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s


def _rng(seed: int, index: int, stream: int, *sub: int) -> np.random.Generator:
    """The generator of sample ``index``'s stream: SeedSequence(S, spawn_key=(index, stream, *sub))."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, stream, *sub)))


def _deviates(rng: np.random.Generator, distribution: str, size: int) -> np.ndarray:
    """``size`` unit deviates: uniform on [−1, 1], or standard normal truncated at ±3 (redrawn beyond)."""
    if distribution == "uniform":
        return rng.uniform(-1.0, 1.0, size)
    z = rng.standard_normal(size)
    while np.any(bad := np.abs(z) > TRUNCATION_SIGMA):
        z[bad] = rng.standard_normal(int(bad.sum()))
    return z


def nominal_spacecraft(cfg: SlewConfig) -> SatelliteParams:
    """The nominal true spacecraft of a scenario config (the file with its overrides)."""
    return spacecraft_params(cfg, 0)


MAX_REDRAWS = 1000  # non_physical = "redraw": draws of one sample's hub before the campaign is refused


def _hub_from(nominal: SatelliteParams, inert, dev: np.ndarray) -> tuple[np.ndarray, Hub | None, str]:
    """The dispersed hub inertia of deviates ``dev`` (6), and its Hub (None and why when it is no rigid body)."""
    J = np.array(nominal.hub.inertia_B, dtype=float)
    J_small = float(np.min(np.linalg.eigvalsh(J)))
    for i in range(3):
        J[i, i] *= 1.0 + dev[i] * inert.principal_pct[i] / 100.0
    for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        J[i, j] = J[j, i] = J[i, j] + dev[3 + k] * inert.products_pct / 100.0 * J_small
    try:
        return J, Hub(mass=nominal.hub.mass, inertia_B=tuple(tuple(float(x) for x in row) for row in J)), ""
    except ValueError as exc:
        return J, None, str(exc)


def _draw_hub(campaign: MonteCarloConfig, index: int, nominal: SatelliteParams, drawn: dict) -> Hub:
    """Hub inertia: the principal moments scaled by (1 + δ), the products added (a share of the smallest moment).

    A draw that is no rigid body (not positive definite, triangle inequality broken) refuses the campaign, or
    with ``non_physical = "redraw"`` is drawn again from the same stream until it is one: the sample is then
    drawn from the dispersion restricted to rigid bodies (``hub_redraws`` says how many draws were refused)."""
    inert = campaign.dispersion.inertia
    rng = _rng(campaign.seed, index, _STREAM_INERTIA)
    redraws = 0
    J, hub, why = _hub_from(nominal, inert, _deviates(rng, inert.distribution, 6))
    while hub is None and inert.non_physical == "redraw" and redraws < MAX_REDRAWS - 1:
        redraws += 1
        J, hub, why = _hub_from(nominal, inert, _deviates(rng, inert.distribution, 6))
    if hub is None:
        tried = f" in {MAX_REDRAWS} draws" if inert.non_physical == "redraw" else ""
        raise CampaignError(
            f"dispersion.inertia (principal_pct = {list(inert.principal_pct)}, products_pct = {inert.products_pct},"
            f" {inert.distribution}): sample {index} draws a non-physical hub{tried}: {why}")
    for (i, j), name in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), ("xx", "yy", "zz", "xy", "xz", "yz"),
                            strict=True):
        drawn[f"hub_J{name}_kgm2"] = float(J[i, j])
    if inert.non_physical == "redraw":
        drawn["hub_redraws"] = float(redraws)
    return hub


def _draw_panels(campaign: MonteCarloConfig, index: int, nominal: SatelliteParams, drawn: dict) -> tuple[Panel, ...]:
    """Stiffness and damping of each panel's hinge, scaled by (1 + δ)."""
    pd = campaign.dispersion.panels
    dev = _deviates(_rng(campaign.seed, index, _STREAM_PANELS), pd.distribution, 2 * len(nominal.panels))
    panels = []
    for k, p in enumerate(nominal.panels):
        stiffness = p.stiffness * (1.0 + dev[2 * k] * pd.stiffness_pct / 100.0)
        damping = p.damping * (1.0 + dev[2 * k + 1] * pd.damping_pct / 100.0)
        panels.append(dataclasses.replace(p, stiffness=stiffness, damping=damping))
        drawn[f"{p.name}_stiffness_Nm_rad"] = stiffness
        drawn[f"{p.name}_damping_Nms_rad"] = damping
    return tuple(panels)


def _draw_sensors(campaign: MonteCarloConfig, index: int, nominal: SatelliteParams, drawn: dict):
    """The gyro bias and the noise seed of the sample (the noise levels are the spacecraft's)."""
    S = campaign.seed
    sd = campaign.dispersion.sensors
    dev = _deviates(_rng(S, index, _STREAM_SENSORS), sd.distribution, 3)
    bias = np.asarray(nominal.sensors.gyro.bias_B) + dev * sd.gyro_bias
    noise_seed = int(np.random.SeedSequence(S, spawn_key=(index, _STREAM_NOISE_SEED)).generate_state(1, np.uint64)[0]
                     >> np.uint64(1))
    for a, b in zip("xyz", bias, strict=True):
        drawn[f"gyro_bias_{a}_rad_s"] = float(b)
    drawn["sensor_noise_seed"] = noise_seed
    # the noise is pinned to the sample (stream 0 of its own seed), not to its position in a batch
    # (the gyro's initial_bias_max draw, if any, comes from the sample's own noise seed, on top of this)
    gyro = dataclasses.replace(nominal.sensors.gyro, bias_B=tuple(bias.tolist()))
    return dataclasses.replace(nominal.sensors, gyro=gyro, seed=noise_seed, stream=0)


def _draw_disturbance(campaign: MonteCarloConfig, index: int, nominal: SatelliteParams, drawn: dict) -> Disturbance:
    """The disturbance's amplitude scaled by (1 + δ), and its harmonic phase drawn when asked."""
    dd = campaign.dispersion.disturbance
    rng = _rng(campaign.seed, index, _STREAM_DISTURBANCE)
    scale = 1.0 + float(_deviates(rng, dd.distribution, 1)[0]) * dd.amplitude_pct / 100.0
    phase = rng.uniform(0.0, 2.0 * math.pi, 3) if dd.random_phase else np.asarray(nominal.disturbance.phase)
    dist = nominal.disturbance
    drawn["disturbance_scale"] = scale
    for a, ph in zip("xyz", phase, strict=True):
        drawn[f"disturbance_phase_{a}_rad"] = float(ph)
    return dataclasses.replace(dist, constant_B=tuple((np.asarray(dist.constant_B) * scale).tolist()),
                               amplitude_B=tuple((np.asarray(dist.amplitude_B) * scale).tolist()),
                               phase=tuple(phase.tolist()))


def _on_sphere(rng: np.random.Generator) -> np.ndarray:
    """A unit vector uniform on the sphere (a normalised standard normal triple)."""
    v = rng.standard_normal(3)
    while not np.linalg.norm(v) > 1e-9:  # (measure zero)
        v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def _draw_pulses(campaign: MonteCarloConfig, index: int, drawn: dict) -> tuple[TorquePulse, ...]:
    """``count`` torque pulses, pulse k from its own stream (S, (index, pulses, k)): |τ|, duration, start (uniform
    in the window: [T or 0, t_final − settle − duration]) and the direction (on the sphere, or ± a body axis)."""
    pd, cfg = campaign.dispersion.pulses, campaign.scenario
    earliest = pd.earliest_start(cfg.controller.T)
    pulses = []
    for k in range(pd.count):
        rng = _rng(campaign.seed, index, _STREAM_PULSES, k)
        size = float(rng.uniform(*pd.torque))
        duration = float(rng.uniform(*pd.duration))
        start = float(rng.uniform(earliest, cfg.t_final - pd.settle - duration))
        if pd.direction == "sphere":
            direction = _on_sphere(rng)
        else:
            a = int(rng.integers(6))
            direction = np.zeros(3)
            direction[a % 3] = 1.0 if a < 3 else -1.0
        torque = size * direction
        pulses.append(TorquePulse(tuple(torque.tolist()), start, duration))
        drawn[f"pulse{k}_start_s"], drawn[f"pulse{k}_duration_s"], drawn[f"pulse{k}_torque_Nm"] = start, duration, size
        for a, x in zip("xyz", torque, strict=True):
            drawn[f"pulse{k}_torque_{a}_Nm"] = float(x)
    return tuple(pulses)


def _draw_fault(campaign: MonteCarloConfig, index: int, nominal: SatelliteParams, drawn: dict) -> tuple:
    """The sample's fault (none, or one of ``dispersion.faults.kind``) from its own stream (S, (index, faults)): the
    start uniform in ``start``, then the kind's own draws (a wheel uniform over the spacecraft's; a duration; a
    factor; a bias size and an axis uniform on the sphere)."""
    fd = campaign.dispersion.faults
    if fd.kind == "none":
        return ()
    rng = _rng(campaign.seed, index, _STREAM_FAULTS)
    start = float(rng.uniform(*fd.start))
    drawn["fault_start_s"] = start
    if fd.kind == "wheel_off":
        if not nominal.wheels:
            raise CampaignError(f"dispersion.faults.kind = 'wheel_off' needs reaction wheels: the spacecraft "
                                f"(scenario.spacecraft.file = {campaign.scenario.spacecraft.file!r}) has none")
        wheel = int(rng.integers(len(nominal.wheels)))
        drawn["fault_wheel"] = wheel
        return (WheelOff(wheel, start),)
    if fd.lasts:
        duration = float(rng.uniform(*fd.duration))
        drawn["fault_duration_s"] = duration
        if fd.kind == "star_tracker_outage":
            return (StarTrackerOutage(start, start + duration),)
        factor = float(rng.uniform(*fd.factor))
        drawn["fault_factor"] = factor
        return (TorqueDrop(factor, start, start + duration),)
    size = float(rng.uniform(*fd.bias_deg_h))
    bias = _on_sphere(rng) * math.radians(size) / 3600.0  # deg/h -> rad/s
    drawn["fault_bias_deg_h"] = size
    for a, b in zip("xyz", bias, strict=True):
        drawn[f"fault_bias_{a}_rad_s"] = float(b)
    return (GyroBiasStep(tuple(bias.tolist()), start),)


def _with_faults(true: SatelliteParams, faults: tuple, index: int) -> SatelliteParams:
    """The true spacecraft with the drawn fault after the file's own (CampaignError when they clash)."""
    if not faults:
        return true
    try:
        return dataclasses.replace(true, faults=true.faults + faults)
    except ValueError as exc:
        raise CampaignError(f"dispersion.faults: sample {index} draws a fault the spacecraft's own faults refuse: "
                            f"{exc}") from None


def _draw_initial(campaign: MonteCarloConfig, index: int, drawn: dict) -> tuple[np.ndarray, np.ndarray]:
    """The initial attitude (a rotation vector, per axis, as an MRP) and rate errors; the reference starts at N."""
    ini = campaign.dispersion.initial
    dev = _deviates(_rng(campaign.seed, index, _STREAM_INITIAL), ini.distribution, 6)
    phi = dev[:3] * math.radians(ini.attitude_deg)
    omega0 = dev[3:] * math.radians(ini.rate_deg_s)
    angle = float(np.linalg.norm(phi))
    sigma0 = phi / angle * math.tan(angle / 4.0) if angle > 0 else np.zeros(3)
    for a, ph, w in zip("xyz", phi, omega0, strict=True):
        drawn[f"initial_attitude_{a}_rad"] = float(ph)
        drawn[f"initial_rate_{a}_rad_s"] = float(w)
    return sigma0, omega0


def draw_sample(campaign: MonteCarloConfig, index: int, nominal: SatelliteParams | None = None) -> Sample:
    """Draw sample ``index`` of ``campaign`` from its own seed: the same (S, index) always gives the same sample.

    ``inertia_scale`` records the per-axis ratio diag(J0)/diag(J_locked,true) of the sample (the inertia
    error the controller does not know); the run itself gives the controller the nominal J0, so the drawn
    products of inertia are unknown to it.

    Raises
    ------
    CampaignError
        The draw gives a non-physical hub (not positive definite, triangle inequality broken), or a fault the
        spacecraft cannot have (a wheel off without wheels, a wheel fault clashing with the file's own).
    """
    if nominal is None:
        nominal = nominal_spacecraft(campaign.scenario)
    drawn: dict[str, float] = {}
    hub, panels = _draw_hub(campaign, index, nominal, drawn), _draw_panels(campaign, index, nominal, drawn)
    sensors = _draw_sensors(campaign, index, nominal, drawn)
    dist = _draw_disturbance(campaign, index, nominal, drawn)  # (the drawn names keep this order)
    dist = dataclasses.replace(dist, pulses=dist.pulses + _draw_pulses(campaign, index, drawn))
    true = dataclasses.replace(nominal, hub=hub, panels=panels, sensors=sensors, disturbance=dist)
    J_nom = np.diag(nominal.locked_inertia_B) * np.asarray(campaign.scenario.uncertainty.inertia_scale)
    J_true = np.diag(true.locked_inertia_B)
    for a, jt, jn in zip("xyz", J_true, J_nom, strict=True):
        drawn[f"inertia_error_{a}"] = float(jt / jn - 1.0)  # truth relative to the controller's model
    sigma0, omega0 = _draw_initial(campaign, index, drawn)
    true = _with_faults(true, _draw_fault(campaign, index, nominal, drawn), index)  # (after the others: their order)
    return Sample(index=index, params=true, inertia_scale=tuple((J_nom / J_true).tolist()), drawn=drawn,
                  initial_sigma_BN=tuple(sigma0.tolist()), initial_omega_BN_B=tuple(omega0.tolist()))
