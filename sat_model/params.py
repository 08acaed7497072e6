"""Satellite parameters: hub, hinged rigid panels, actuators, sensors, disturbance; TOML loading.

Frames and conventions
----------------------
* B is the hub body frame. Its origin is the hub's centre of mass (not the system's: the system
  centre of mass moves when panels deflect). Every ``*_B`` vector is in B components, in metres.
* A panel's frame S has axes ``s1`` (unit direction from the hinge point to the panel's centre of
  mass at zero hinge angle), ``s2`` (the hinge axis) and ``s3 = s1 × s2``; its origin is the hinge
  point. The panel's centre of mass is at ``d s1`` from the hinge. A positive hinge angle ``theta``
  is a right-handed rotation of the panel about ``s2``, so the centre of mass moves towards ``-s3``.
* Inertia matrices are about the body's own centre of mass: ``J_B`` (hub, B axes) and ``I_S``
  (panel, S axes). Three numbers mean principal moments on the diagonal.

All numbers are SI: kg, m, kg m², N m/rad, N m s/rad, rad, rad/s, N m, s.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sat_model import _validate as v
from sat_model.faults import FAULT_KINDS, check_faults, fault_class

__all__ = [
    "Disturbance",
    "Gyro",
    "Hub",
    "IdealTorque",
    "Panel",
    "ReactionWheel",
    "ReactionWheels",
    "SatelliteParams",
    "Sensors",
    "StarTracker",
    "TorquePulse",
    "load_satellite_params",
]

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Hub:
    """The rigid hub.

    Parameters
    ----------
    mass : float
        Hub mass, kg (panels and wheels excluded).
    inertia_B : 3 numbers or 3×3
        ``J_hub_B``: hub inertia about the hub centre of mass in B axes, kg m².
    """

    mass: float
    inertia_B: Mat3

    def __post_init__(self) -> None:
        _set(self, "mass", v.positive("hub.mass", self.mass))
        _set(self, "inertia_B", v.inertia("hub.inertia_B", self.inertia_B))


@dataclass(frozen=True)
class Panel:
    """A rigid panel on a 1-DOF torsional hinge (spring ``stiffness``, damper ``damping``).

    Parameters
    ----------
    name : str
        Element name (used in the MJCF: ``sat0/<name>``).
    hinge_point_B : 3 floats
        Hinge location relative to the hub centre of mass, B frame, m.
    hinge_axis_B : 3 floats
        Unit hinge axis ``s2`` in B.
    cm_direction_B : 3 floats
        Unit direction ``s1`` from the hinge to the panel centre of mass at zero angle, in B;
        perpendicular to the hinge axis.
    cm_distance : float
        ``d``, distance from the hinge to the panel centre of mass, m (> 0).
    mass : float
        Panel mass, kg.
    inertia_S : 3 numbers or 3×3
        Inertia about the panel centre of mass in (s1, s2, s3) axes, kg m².
    stiffness, damping : float
        Torsional spring ``k`` (N m/rad) and damper ``c`` (N m s/rad) of the hinge, >= 0.
    initial_angle, initial_rate : float
        Hinge angle (rad) and rate (rad/s) applied by ``Satellite.reset``.
    """

    name: str
    hinge_point_B: Vec3
    hinge_axis_B: Vec3
    cm_direction_B: Vec3
    cm_distance: float
    mass: float
    inertia_S: Mat3
    stiffness: float
    damping: float
    initial_angle: float = 0.0
    initial_rate: float = 0.0

    def __post_init__(self) -> None:
        p = f"panel {self.name!r}: "
        _set(self, "name", v.name_str("panel name", self.name))
        _set(self, "hinge_point_B", v.vector(p + "hinge_point_B", self.hinge_point_B))
        axis = v.unit_vector(p + "hinge_axis_B", self.hinge_axis_B)
        s1 = v.unit_vector(p + "cm_direction_B", self.cm_direction_B)
        cos = float(np.dot(axis, s1))
        if abs(cos) > 1.0 - 1e-9:
            raise ValueError(
                f"{p}hinge_axis_B {self.hinge_axis_B!r} is parallel to cm_direction_B "
                f"{self.cm_direction_B!r}; "
                "the hinge axis must be perpendicular to the hinge-to-centre-of-mass direction"
            )
        if abs(cos) > v.ORTHO_TOL:
            raise ValueError(
                f"{p}cm_direction_B {self.cm_direction_B!r} must be perpendicular to hinge_axis_B "
                f"{self.hinge_axis_B!r} (|cos| <= {v.ORTHO_TOL:g}), got cos = {cos!r}"
            )
        # Remove the tolerated non-orthogonality so that (s1, s2, s3) is exactly orthonormal.
        s1a = np.asarray(s1) - cos * np.asarray(axis)
        s1a /= np.linalg.norm(s1a)
        _set(self, "hinge_axis_B", axis)
        _set(self, "cm_direction_B", (float(s1a[0]), float(s1a[1]), float(s1a[2])))
        _set(self, "cm_distance", v.positive(p + "cm_distance", self.cm_distance))
        _set(self, "mass", v.positive(p + "mass", self.mass))
        _set(self, "inertia_S", v.inertia(p + "inertia_S", self.inertia_S))
        _set(self, "stiffness", v.nonnegative(p + "stiffness", self.stiffness))
        _set(self, "damping", v.nonnegative(p + "damping", self.damping))
        _set(self, "initial_angle", v.real(p + "initial_angle", self.initial_angle))
        _set(self, "initial_rate", v.real(p + "initial_rate", self.initial_rate))

    @property
    def dcm_BS(self) -> np.ndarray:
        """``[BS]`` at zero hinge angle: columns ``s1, s2, s3`` in B (maps S components to B)."""
        s1 = np.array(self.cm_direction_B)
        s2 = np.array(self.hinge_axis_B)
        return np.column_stack([s1, s2, np.cross(s1, s2)])

    @property
    def hinge_inertia(self) -> float:
        """Inertia about the hinge axis, ``I_s2 + m d²`` (kg m²): the clamped-panel mode inertia."""
        return self.inertia_S[1][1] + self.mass * self.cm_distance**2


@dataclass(frozen=True)
class IdealTorque:
    """Ideal body-frame torque actuator; commands saturate at ``±torque_limit`` per body axis (N m)."""

    torque_limit: Vec3

    def __post_init__(self) -> None:
        lim = v.vector("actuator.torque_limit", self.torque_limit)
        for i, x in enumerate(lim):
            v.positive(f"actuator.torque_limit[{i}]", x)
        _set(self, "torque_limit", lim)


@dataclass(frozen=True)
class ReactionWheel:
    """One reaction wheel: a symmetric rotor spinning about ``spin_axis_B`` relative to the hub.

    Parameters
    ----------
    name : str
        Element name.
    spin_axis_B : 3 floats
        Unit spin axis in B. A positive motor torque accelerates the wheel positively about it
        and pushes the hub the other way.
    position_B : 3 floats
        Wheel centre of mass relative to the hub centre of mass, B frame, m.
    mass : float
        Wheel mass, kg.
    spin_inertia, transverse_inertia : float
        Moments about the spin axis and about any perpendicular axis through the wheel centre, kg m².
    torque_limit : float
        Motor torque limit, N m (commands saturate).
    speed_limit : float
        Wheel speed limit relative to the hub, rad/s; at the limit, torque that would speed the
        wheel up further is not applied.
    initial_speed : float
        Wheel speed relative to the hub applied by ``Satellite.reset``, rad/s.
    coulomb_friction : float
        Dry (Coulomb) friction torque of the bearing, N m: opposes the wheel's spin relative to the hub with this
        magnitude while it turns (MuJoCo's joint ``frictionloss``, a soft constraint). 0: none.
    viscous_friction : float
        Viscous friction coefficient of the bearing, N m s/rad: a torque −b·Ω on the wheel's relative spin Ω
        (MuJoCo's joint ``damping``). 0: none. Both act between wheel and hub, so they dissipate energy and leave
        the total angular momentum unchanged.
    """

    name: str
    spin_axis_B: Vec3
    position_B: Vec3
    mass: float
    spin_inertia: float
    transverse_inertia: float
    torque_limit: float
    speed_limit: float
    initial_speed: float = 0.0
    coulomb_friction: float = 0.0
    viscous_friction: float = 0.0

    def __post_init__(self) -> None:
        p = f"wheel {self.name!r}: "
        _set(self, "name", v.name_str("wheel name", self.name))
        _set(self, "spin_axis_B", v.unit_vector(p + "spin_axis_B", self.spin_axis_B))
        _set(self, "position_B", v.vector(p + "position_B", self.position_B))
        _set(self, "mass", v.positive(p + "mass", self.mass))
        js = v.positive(p + "spin_inertia", self.spin_inertia)
        jt = v.positive(p + "transverse_inertia", self.transverse_inertia)
        v.inertia(p + "(transverse_inertia, transverse_inertia, spin_inertia)", (jt, jt, js))
        _set(self, "spin_inertia", js)
        _set(self, "transverse_inertia", jt)
        _set(self, "torque_limit", v.positive(p + "torque_limit", self.torque_limit))
        _set(self, "speed_limit", v.positive(p + "speed_limit", self.speed_limit))
        _set(self, "initial_speed", v.real(p + "initial_speed", self.initial_speed))
        _set(self, "coulomb_friction", v.nonnegative(p + "coulomb_friction", self.coulomb_friction))
        _set(self, "viscous_friction", v.nonnegative(p + "viscous_friction", self.viscous_friction))
        if self.coulomb_friction >= self.torque_limit:
            raise ValueError(f"{p}coulomb_friction {self.coulomb_friction!r} N m must be below torque_limit "
                             f"{self.torque_limit!r} N m (the motor could not turn the wheel)")
        if abs(self.initial_speed) > self.speed_limit:
            raise ValueError(
                f"{p}initial_speed {self.initial_speed!r} exceeds speed_limit {self.speed_limit!r}"
            )


@dataclass(frozen=True)
class ReactionWheels:
    """A set of reaction wheels. Build the usual layouts with :meth:`orthogonal` / :meth:`pyramid`."""

    wheels: tuple[ReactionWheel, ...]

    def __post_init__(self) -> None:
        wheels = tuple(self.wheels)
        if not wheels:
            raise ValueError("actuator.wheels must hold at least one wheel, got ()")
        for w in wheels:
            if not isinstance(w, ReactionWheel):
                raise TypeError(f"actuator.wheels entries must be ReactionWheel, got {w!r}")
        names = [w.name for w in wheels]
        if len(set(names)) != len(names):
            raise ValueError(f"actuator.wheels names must be unique, got {names!r}")
        _set(self, "wheels", wheels)

    @property
    def axes_B(self) -> np.ndarray:
        """``G``: spin axes as columns, shape (3, n_wheels)."""
        return np.array([w.spin_axis_B for w in self.wheels]).T

    @classmethod
    def orthogonal(
        cls,
        *,
        mass: float,
        spin_inertia: float,
        transverse_inertia: float,
        torque_limit: float,
        speed_limit: float,
        offset: float = 0.0,
        initial_speed: tuple[float, ...] = (0.0, 0.0, 0.0),
        coulomb_friction: float = 0.0,
        viscous_friction: float = 0.0,
    ) -> ReactionWheels:
        """Three wheels along +x, +y, +z of B, each centred ``offset`` m along its own axis."""
        common = dict(mass=mass, spin_inertia=spin_inertia, transverse_inertia=transverse_inertia,
                      torque_limit=torque_limit, speed_limit=speed_limit, coulomb_friction=coulomb_friction,
                      viscous_friction=viscous_friction)  # fmt: skip
        return cls._layout(np.eye(3), common, offset, initial_speed)

    @classmethod
    def pyramid(
        cls,
        *,
        half_angle: float,
        mass: float,
        spin_inertia: float,
        transverse_inertia: float,
        torque_limit: float,
        speed_limit: float,
        offset: float = 0.0,
        initial_speed: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0),
        coulomb_friction: float = 0.0,
        viscous_friction: float = 0.0,
    ) -> ReactionWheels:
        """Four wheels in a pyramid about +z of B.

        Wheel ``i`` (i = 0..3) has spin axis ``(sin β cos φ_i, sin β sin φ_i, cos β)`` with
        ``β = half_angle`` (rad, in (0, π/2)) and azimuth ``φ_i = i · 90°``. ``β = acos(1/√3)``
        gives the same torque capability on the three body axes.
        """
        beta = v.real("actuator.pyramid_half_angle", half_angle)
        if not 0.0 < beta < 0.5 * math.pi:
            raise ValueError(f"actuator.pyramid_half_angle must be in (0, pi/2) rad, got {half_angle!r}")
        phi = 0.5 * math.pi * np.arange(4)
        axes = np.column_stack(
            [math.sin(beta) * np.cos(phi), math.sin(beta) * np.sin(phi), np.full(4, math.cos(beta))]
        )
        common = dict(mass=mass, spin_inertia=spin_inertia, transverse_inertia=transverse_inertia,
                      torque_limit=torque_limit, speed_limit=speed_limit, coulomb_friction=coulomb_friction,
                      viscous_friction=viscous_friction)  # fmt: skip
        return cls._layout(axes, common, offset, initial_speed)

    @classmethod
    def _layout(
        cls, axes: np.ndarray, common: dict[str, float], offset: float, initial_speed: tuple[float, ...]
    ) -> ReactionWheels:
        """Identical wheels with spin axes = rows of ``axes``, named ``wheel0``, ``wheel1``, ..."""
        n = axes.shape[0]
        speeds = v.vector("actuator.initial_speed", initial_speed, n)
        off = v.real("actuator.offset", offset)
        return cls(
            tuple(
                ReactionWheel(
                    name=f"wheel{i}",
                    spin_axis_B=tuple(axes[i]),
                    position_B=tuple(off * axes[i]),
                    initial_speed=speeds[i],
                    **common,
                )
                for i in range(n)
            )
        )


@dataclass(frozen=True)
class StarTracker:
    """Attitude sensor, sampled every ``period`` s (at t = 0, period, 2·period, …).

    A sample is the true attitude rotated by a white-noise rotation vector in B,
    δφ = σ_c (n₁ e₁ + n₂ e₂) + σ_a n₃ b (b the boresight, e₁ ⟂ e₂ ⟂ b, n standard normal), so its
    covariance is R = σ_c² (I − b bᵀ) + σ_a² b bᵀ. The sample is delivered ``latency`` s after it was
    taken, with its time stamp; no sample is taken at a time inside an outage window [start, end).
    """

    boresight_B: Vec3 = (1.0, 0.0, 0.0)  # unit, B frame
    cross_boresight_std: float = 0.0  # rad, σ_c, 1σ about each axis across the boresight
    about_boresight_std: float = 0.0  # rad, σ_a, 1σ about the boresight (roll)
    period: float = 0.1  # s, time between samples
    latency: float = 0.0  # s, delivery delay (< period)
    outages: tuple[tuple[float, float], ...] = ()  # s, (start, end) windows without samples

    def __post_init__(self) -> None:
        _set(self, "boresight_B", v.unit_vector("sensors.star_tracker.boresight_B", self.boresight_B))
        for name in ("cross_boresight_std", "about_boresight_std", "latency"):
            _set(self, name, v.nonnegative(f"sensors.star_tracker.{name}", getattr(self, name)))
        _set(self, "period", v.positive("sensors.star_tracker.period", self.period))
        if not self.latency < self.period:
            raise ValueError(f"sensors.star_tracker.latency must be < period = {self.period:g} s (one sample in "
                             f"flight at a time), got {self.latency:g} s")
        windows = []
        for i, w in enumerate(self.outages):
            a, b = v.vector(f"sensors.star_tracker.outages[{i}]", w, 2)
            if not 0.0 <= a < b:
                raise ValueError(f"sensors.star_tracker.outages[{i}] must be [start, end] with 0 <= start < end "
                                 f"(s), got {[a, b]}")
            windows.append((a, b))
        _set(self, "outages", tuple(windows))

    @property
    def noisy(self) -> bool:
        return self.cross_boresight_std > 0.0 or self.about_boresight_std > 0.0

    @property
    def sqrt_covariance_B(self) -> np.ndarray:
        """√R = σ_c (I − bbᵀ) + σ_a bbᵀ (3, 3), rad: δφ = √R n for standard normal n."""
        b = np.outer(self.boresight_B, self.boresight_B)
        return self.cross_boresight_std * (np.eye(3) - b) + self.about_boresight_std * b

    @property
    def covariance_B(self) -> np.ndarray:
        """R = σ_c² (I − bbᵀ) + σ_a² bbᵀ (3, 3), rad²: the noise covariance in B."""
        b = np.outer(self.boresight_B, self.boresight_B)
        return self.cross_boresight_std ** 2 * (np.eye(3) - b) + self.about_boresight_std ** 2 * b


@dataclass(frozen=True)
class Gyro:
    """Rate-integrating gyro (Farrenkopf's model): over each sample interval Δt it reports the mean rate
    plus bias and noise, ω̃ = Δθ/Δt + (β_k + β_{k+1})/2 + (σ_v²/Δt + σ_u²Δt/12)^{1/2} n_v, with the bias
    a random walk β_{k+1} = β_k + σ_u Δt^{1/2} n_u that starts at β₀ = ``bias_B`` + a draw per satellite,
    uniform in ±``initial_bias_max`` per axis."""

    angle_random_walk: float = 0.0  # rad/√s, σ_v
    rate_random_walk: float = 0.0  # rad/s^(3/2), σ_u, of the bias
    bias_B: Vec3 = (0.0, 0.0, 0.0)  # rad/s, the fixed part of the initial bias, B frame
    initial_bias_max: float = 0.0  # rad/s, per axis: the drawn part of the initial bias is uniform in ±this

    def __post_init__(self) -> None:
        for name in ("angle_random_walk", "rate_random_walk", "initial_bias_max"):
            _set(self, name, v.nonnegative(f"sensors.gyro.{name}", getattr(self, name)))
        _set(self, "bias_B", v.vector("sensors.gyro.bias_B", self.bias_B))

    @property
    def noisy(self) -> bool:
        return self.angle_random_walk > 0.0 or self.rate_random_walk > 0.0 or self.initial_bias_max > 0.0


@dataclass(frozen=True)
class Sensors:
    """Star tracker and gyro; ``seed`` seeds the noise.

    ``stream`` picks the noise stream of ``SeedSequence(seed, spawn_key=(stream,))``; None: satellite
    ``i`` of a batch uses stream ``i`` (so a Monte Carlo sample can pin its noise to itself, not to
    its position in a batch).
    """

    star_tracker: StarTracker = field(default_factory=StarTracker)
    gyro: Gyro = field(default_factory=Gyro)
    seed: int = 0
    stream: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.star_tracker, StarTracker):
            raise TypeError(f"sensors.star_tracker must be a StarTracker, got {self.star_tracker!r}")
        if not isinstance(self.gyro, Gyro):
            raise TypeError(f"sensors.gyro must be a Gyro, got {self.gyro!r}")
        seed = v.integer("sensors.seed", self.seed)
        if seed < 0:
            raise ValueError(f"sensors.seed must be >= 0, got {self.seed!r}")
        _set(self, "seed", seed)
        if self.stream is not None:
            stream = v.integer("sensors.stream", self.stream)
            if stream < 0:
                raise ValueError(f"sensors.stream must be >= 0, got {self.stream!r}")
            _set(self, "stream", stream)


@dataclass(frozen=True)
class TorquePulse:
    """A body-frame torque ``torque_B`` (N m) applied over [start, start + duration) s, as a thruster misfire
    gives: on at ``start``, off at ``start + duration``."""

    torque_B: Vec3
    start: float  # s, >= 0
    duration: float  # s, > 0

    def __post_init__(self) -> None:
        _set(self, "torque_B", v.vector("pulse.torque_B", self.torque_B))
        _set(self, "start", v.nonnegative("pulse.start", self.start))
        _set(self, "duration", v.positive("pulse.duration", self.duration))
        if not math.isfinite(self.start + self.duration):
            raise ValueError(f"pulse.start + pulse.duration must be finite, got {self.start!r} + {self.duration!r}")

    @property
    def end(self) -> float:
        """``start + duration``, s: the pulse is on for start <= t < end."""
        return self.start + self.duration

    def active(self, t: float) -> bool:
        """Whether the pulse is on at time ``t`` (s)."""
        return self.start <= t < self.end


@dataclass(frozen=True)
class Disturbance:
    """Body-frame disturbance torque ``constant_B + amplitude_B ⊙ sin(frequency t + phase)`` plus the torque
    ``torque_B`` of every pulse on at t (``start <= t < start + duration``), N m.

    ``frequency`` is in rad/s and ``phase`` in rad, per body axis; ``pulses`` is a tuple of
    :class:`TorquePulse` (default none; pulses may overlap, their torques add). The simulator holds the
    torque constant over each physics step at its value at the step's midpoint.
    """

    constant_B: Vec3 = (0.0, 0.0, 0.0)
    amplitude_B: Vec3 = (0.0, 0.0, 0.0)
    frequency: float = 0.0
    phase: Vec3 = (0.0, 0.0, 0.0)
    pulses: tuple[TorquePulse, ...] = ()

    def __post_init__(self) -> None:
        _set(self, "constant_B", v.vector("disturbance.constant_B", self.constant_B))
        _set(self, "amplitude_B", v.vector("disturbance.amplitude_B", self.amplitude_B))
        _set(self, "frequency", v.nonnegative("disturbance.frequency", self.frequency))
        _set(self, "phase", v.vector("disturbance.phase", self.phase))
        if isinstance(self.pulses, str | bytes | Mapping) or not isinstance(self.pulses, Sequence):
            raise TypeError(f"disturbance.pulses must be a sequence of TorquePulse, got {self.pulses!r}")
        for i, pulse in enumerate(self.pulses):
            if not isinstance(pulse, TorquePulse):
                raise TypeError(f"disturbance.pulses[{i}] must be a TorquePulse, got {pulse!r}")
        _set(self, "pulses", tuple(self.pulses))

    @property
    def is_constant(self) -> bool:
        return not any(self.amplitude_B) and not self.pulses

    def torque_B(self, t: float) -> np.ndarray:
        """Disturbance torque at time ``t`` (s), B frame, N m."""
        tau = np.asarray(self.constant_B) + np.asarray(self.amplitude_B) * np.sin(
            self.frequency * t + np.asarray(self.phase)
        )
        for pulse in self.pulses:
            if pulse.active(t):
                tau = tau + np.asarray(pulse.torque_B)
        return tau


Actuator = IdealTorque | ReactionWheels


@dataclass(frozen=True)
class SatelliteParams:
    """A flexible satellite: hub, hinged panels, actuator, sensors and disturbance.

    Load one from TOML with :meth:`from_toml` (see ``scenarios/configs/default_spacecraft.toml``).
    """

    hub: Hub
    actuator: IdealTorque | ReactionWheels
    panels: tuple[Panel, ...] = ()
    sensors: Sensors = field(default_factory=Sensors)
    disturbance: Disturbance = field(default_factory=Disturbance)
    faults: tuple = ()  # scheduled faults (sat_model.faults): wheel_off, wheel_stuck, torque_drop, …

    def __post_init__(self) -> None:
        if not isinstance(self.hub, Hub):
            raise TypeError(f"hub must be a Hub, got {self.hub!r}")
        if not isinstance(self.actuator, IdealTorque | ReactionWheels):
            raise TypeError(f"actuator must be IdealTorque or ReactionWheels, got {self.actuator!r}")
        panels = tuple(self.panels)
        for p in panels:
            if not isinstance(p, Panel):
                raise TypeError(f"panels entries must be Panel, got {p!r}")
        names = [p.name for p in panels] + [w.name for w in self.wheels]
        if len(set(names)) != len(names) or "hub" in names:
            raise ValueError(f"panel and wheel names must be unique and not 'hub', got {names!r}")
        _set(self, "panels", panels)
        if not isinstance(self.sensors, Sensors):
            raise TypeError(f"sensors must be a Sensors, got {self.sensors!r}")
        if not isinstance(self.disturbance, Disturbance):
            raise TypeError(f"disturbance must be a Disturbance, got {self.disturbance!r}")
        if isinstance(self.faults, str | bytes | Mapping) or not isinstance(self.faults, Sequence):
            raise TypeError(f"faults must be a sequence of faults ({', '.join(FAULT_KINDS)}), got {self.faults!r}")
        _set(self, "faults", tuple(self.faults))
        check_faults(self.faults, len(self.wheels))

    @property
    def wheels(self) -> tuple[ReactionWheel, ...]:
        return self.actuator.wheels if isinstance(self.actuator, ReactionWheels) else ()

    @property
    def total_mass(self) -> float:
        """Hub + panels + wheels, kg."""
        return self.hub.mass + sum(p.mass for p in self.panels) + sum(w.mass for w in self.wheels)

    @property
    def locked_inertia_B(self) -> np.ndarray:
        """Inertia of the whole spacecraft with the panels locked at zero angle (and the wheels locked), about
        the system centre of mass, B axes, kg m²."""
        bodies = [(self.hub.mass, np.zeros(3), np.asarray(self.hub.inertia_B, dtype=float))]
        for p in self.panels:
            r = np.asarray(p.hinge_point_B) + p.cm_distance * np.asarray(p.cm_direction_B)
            R = p.dcm_BS
            bodies.append((p.mass, r, R @ np.asarray(p.inertia_S, dtype=float) @ R.T))
        for w in self.wheels:
            a = np.asarray(w.spin_axis_B, dtype=float)
            I = w.transverse_inertia * (np.eye(3) - np.outer(a, a)) + w.spin_inertia * np.outer(a, a)
            bodies.append((w.mass, np.asarray(w.position_B, dtype=float), I))
        M = sum(m for m, _, _ in bodies)
        rc = sum(m * r for m, r, _ in bodies) / M
        J = np.zeros((3, 3))
        for m, r, I in bodies:
            d = r - rc
            J += I + m * ((d @ d) * np.eye(3) - np.outer(d, d))
        return J

    @property
    def layout(self) -> tuple[str, int, int]:
        """(actuator kind, panel count, wheel count): satellites in one batch must share it."""
        kind = "reaction_wheels" if self.wheels else "ideal_torque"
        return (kind, len(self.panels), len(self.wheels))

    @classmethod
    def from_toml(cls, path: str | Path) -> SatelliteParams:
        """Load and validate a spacecraft TOML file (unknown keys are errors)."""
        return load_satellite_params(path)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<mapping>") -> SatelliteParams:
        """Build from the nested mapping of a parsed spacecraft TOML (same keys as the file)."""
        return _from_mapping(data, source)


# ----------------------------------------------------------------------------------------------------------
# TOML
# ----------------------------------------------------------------------------------------------------------


def load_satellite_params(path: str | Path, overrides: Sequence[str] = ()) -> SatelliteParams:
    """Read a spacecraft TOML file; errors name the file, the table and the offending key/value.

    ``overrides`` replace keys of the file before it is validated, each ``"table.key = TOML value"``
    (``"actuator.torque_limit = [20.0, 20.0, 20.0]"``, ``"sensors.gyro.noise_std = 1e-5"``; a panel is
    ``panels[i]``: ``"panels[0].stiffness = 5000.0"``); an error names the override.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise FileNotFoundError(f"spacecraft file not found: {str(path)!r}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (TOML is UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    for i, item in enumerate(overrides):
        where = f"spacecraft override [{i}] {item!r}"
        _apply_override(data, item, where)
        try:
            _from_mapping(data, f"{path} with {where}")
        except (TypeError, ValueError) as exc:
            raise ValueError(str(exc)) from None
    return _from_mapping(data, str(path))


def _apply_override(data: dict[str, Any], item: str, where: str) -> None:
    """Set one ``table.key = value`` in the parsed file (tables are created where the file has none)."""
    if not isinstance(item, str) or "=" not in item:
        raise ValueError(f"{where}: expected 'table.key = TOML value'")
    key, text = (part.strip() for part in item.split("=", 1))
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        raise ValueError(f"{where}: the value {text!r} is not valid TOML (strings need quotes)") from None
    parts = key.split(".")
    if not key or not all(parts):
        raise ValueError(f"{where}: {key!r} is not a dotted key path")
    node: Any = data
    for part in parts[:-1]:
        m = re.fullmatch(r"([A-Za-z_]\w*)\[(\d+)\]", part)
        if m:
            seq = node.get(m.group(1)) if isinstance(node, dict) else None
            k = int(m.group(2))
            if not isinstance(seq, list) or k >= len(seq):
                n = len(seq) if isinstance(seq, list) else 0
                raise ValueError(f"{where}: {m.group(1)}[{k}] does not exist (the file has {n})")
            node = seq[k]
        else:
            node = node.setdefault(part, {}) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            raise ValueError(f"{where}: {part!r} is not a table")
    node[parts[-1]] = value


def _table(data: Any, where: str, allowed: set[str], required: set[str]) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise TypeError(f"{where} must be a table, got {data!r}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown!r}; allowed: {sorted(allowed)!r}")
    missing = sorted(required - set(data))
    if missing:
        raise ValueError(f"{where}: missing required key(s) {missing!r}")
    return dict(data)


def _fields(cls: type) -> tuple[set[str], set[str]]:
    from dataclasses import MISSING, fields

    fs = fields(cls)
    return {f.name for f in fs}, {f.name for f in fs if f.default is MISSING and f.default_factory is MISSING}


def _build(cls: type, data: Any, where: str) -> Any:
    allowed, required = _fields(cls)
    table = _table(data, where, allowed, required)
    try:
        return cls(**table)
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{where}: {exc}") from None


_WHEEL_COMMON = {"mass", "spin_inertia", "transverse_inertia", "torque_limit", "speed_limit"}
_WHEEL_OPTIONAL = {"offset", "initial_speed", "coulomb_friction", "viscous_friction"}


def _actuator(data: Any, where: str) -> IdealTorque | ReactionWheels:
    if not isinstance(data, Mapping) or "type" not in data:
        raise ValueError(
            f"{where} must be a table with type = 'ideal_torque' or 'reaction_wheels', got {data!r}"
        )
    kind = data["type"]
    rest = {k: x for k, x in data.items() if k != "type"}
    if kind == "ideal_torque":
        return _build(IdealTorque, rest, where)
    if kind != "reaction_wheels":
        raise ValueError(f"{where}.type must be 'ideal_torque' or 'reaction_wheels', got {kind!r}")
    layout = rest.pop("layout", None)
    if layout == "orthogonal":
        allowed = _WHEEL_COMMON | _WHEEL_OPTIONAL
        table = _table(rest, where, allowed, _WHEEL_COMMON)
        maker = ReactionWheels.orthogonal
    elif layout == "pyramid":
        allowed = _WHEEL_COMMON | _WHEEL_OPTIONAL | {"pyramid_half_angle"}
        table = _table(rest, where, allowed, _WHEEL_COMMON | {"pyramid_half_angle"})
        table["half_angle"] = table.pop("pyramid_half_angle")
        maker = ReactionWheels.pyramid
    else:
        raise ValueError(f"{where}.layout must be 'orthogonal' or 'pyramid', got {layout!r}")
    try:
        return maker(**table)
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{where}: {exc}") from None


def _from_mapping(data: Mapping[str, Any], source: str) -> SatelliteParams:
    top = _table(data, source, {"hub", "panels", "actuator", "sensors", "disturbance", "faults"}, {"hub", "actuator"})
    hub = _build(Hub, top["hub"], f"{source} [hub]")
    raw_panels = top.get("panels", [])
    if not isinstance(raw_panels, list):
        raise TypeError(f"{source}: panels must be an array of tables ([[panels]]), got {raw_panels!r}")
    panels = tuple(_build(Panel, p, f"{source} [[panels]] #{i}") for i, p in enumerate(raw_panels))
    actuator = _actuator(top["actuator"], f"{source} [actuator]")
    sensors = Sensors()
    if "sensors" in top:
        st = _table(top["sensors"], f"{source} [sensors]", {"star_tracker", "gyro", "seed", "stream"}, set())
        kw: dict[str, Any] = {}
        if "star_tracker" in st:
            kw["star_tracker"] = _build(StarTracker, st["star_tracker"], f"{source} [sensors.star_tracker]")
        if "gyro" in st:
            kw["gyro"] = _build(Gyro, st["gyro"], f"{source} [sensors.gyro]")
        for key in ("seed", "stream"):
            if key in st:
                kw[key] = st[key]
        try:
            sensors = Sensors(**kw)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{source} [sensors]: {exc}") from None
    disturbance = _disturbance(top["disturbance"], source) if "disturbance" in top else Disturbance()
    raw_faults = top.get("faults", [])
    if not isinstance(raw_faults, list):
        raise TypeError(f"{source}: faults must be an array of tables ([[faults]]), got {raw_faults!r}")
    faults = tuple(_fault(f, f"faults[{i}]", source) for i, f in enumerate(raw_faults))
    try:
        return SatelliteParams(
            hub=hub, actuator=actuator, panels=panels, sensors=sensors, disturbance=disturbance, faults=faults
        )
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{source}: {exc}") from None


def _fault(data: Any, where: str, source: str) -> Any:
    """One ``[[faults]]`` table: ``kind`` and that kind's keys; errors name the file, ``faults[i]`` and the key."""
    if not isinstance(data, Mapping):
        raise TypeError(f"{source}: {where} must be a table with a kind, got {data!r}")
    try:
        cls = fault_class(data.get("kind"))
    except ValueError as exc:
        raise ValueError(f"{source}: {where}.{exc}") from None
    kind = data["kind"]
    table = _table({k: x for k, x in data.items() if k != "kind"}, f"{source}: {where} ({kind})", *_fields(cls))
    try:
        return cls(**table)
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{source}: {str(exc).replace('fault.', f'{where}.')} ({kind})") from None


def _disturbance(data: Any, source: str) -> Disturbance:
    """The [disturbance] table; its pulses are an array of tables ``[[disturbance.pulses]]``."""
    where = f"{source} [disturbance]"
    table = _table(data, where, _fields(Disturbance)[0], set())
    raw = table.pop("pulses", [])
    if not isinstance(raw, list):
        raise TypeError(f"{where}: pulses must be an array of tables ([[disturbance.pulses]]), got {raw!r}")
    pulses = tuple(_build(TorquePulse, p, f"{source} [[disturbance.pulses]] #{i}") for i, p in enumerate(raw))
    return _build(Disturbance, table | {"pulses": pulses}, where)
