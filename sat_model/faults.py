r"""Faults as scheduled events of the spacecraft: the ``[[faults]]`` tables of a spacecraft file.

Each fault has a ``kind``, a ``start`` and an optional ``end`` (s; without one it lasts to the end of the run)
and the parameters of its kind. The compiled kernels apply them, so every caller sees the same faults:

* the actuator kernel (:func:`sat_model.actuators.apply_into`) applies ``wheel_off``, ``wheel_stuck`` and
  ``torque_drop`` to every physics step whose midpoint t + h/2 lies in [start, end), as it applies torque pulses,
  so a fault that begins inside a control period acts from the physics step where it begins;
* the sensor kernel (:func:`sat_model.sensors.sense_into`) applies ``star_tracker_outage`` (no sample is taken at
  a sample time in [start, end)) and ``gyro_bias_step`` (the gyro's output carries the extra bias at every sample
  time in [start, end)).

Kinds:

``wheel_off`` (``wheel``)
    The wheel's motor gives no torque (a drive or motor failure). The drive electronics still report the command
    they were given, so only the wheel's speed tells that it failed; the wheel spins down under its bearing
    friction.
``wheel_stuck`` (``wheel``, ``time_constant``)
    The bearing seizes: a drag −J_s Ω/``time_constant`` on the wheel's spin (Ω its speed relative to the hub) brings
    it to the hub's rate, its momentum going into the hub. It is the other failure a wheel has in flight, and the
    violent one: the stored momentum becomes a disturbance torque on the hub.
``torque_drop`` (``factor``)
    Every actuator limit (ideal torque per axis, wheel motor torque) is scaled by ``factor`` in (0, 1] (a
    power-saving mode, a thermal limit). The drives know it: what they apply is cut at the lowered limit, and the
    cut is reported like any saturation.
``star_tracker_outage``
    No star-tracker sample is taken (the Sun or the Moon in the field of view, a blinded sensor). The same as
    ``sensors.star_tracker.outages`` windows, which keep working.
``gyro_bias_step`` (``bias_B``, rad/s)
    The gyro's bias jumps by ``bias_B`` (a thermal shock, a radiation hit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sat_model import _validate as v

__all__ = [
    "ACTUATOR_FAULT_WIDTH",
    "BIAS_STEP_WIDTH",
    "FAULT_KINDS",
    "Fault",
    "GyroBiasStep",
    "StarTrackerOutage",
    "TorqueDrop",
    "WheelOff",
    "WheelStuck",
    "fault_class",
    "pack_actuator_faults",
    "pack_bias_steps",
]

# codes of the actuator faults in the packed rows (code, wheel, value, start, end) of pack_actuator_faults
NO_FAULT, WHEEL_OFF, WHEEL_STUCK, TORQUE_DROP = 0, 1, 2, 3
ACTUATOR_FAULT_WIDTH = 5
BIAS_STEP_WIDTH = 5  # (b_x, b_y, b_z, start, end) of pack_bias_steps


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _window(self, where: str) -> None:
    _set(self, "start", v.nonnegative(f"{where}.start", self.start))
    end = self.end if isinstance(self.end, float) and self.end == math.inf else v.real(f"{where}.end", self.end)
    if not end > self.start:
        raise ValueError(f"{where}.end must be > start = {self.start:g} s (omit it for a fault that lasts), "
                         f"got {self.end!r} s")
    _set(self, "end", end)


def _wheel_index(where: str, value: Any) -> int:
    k = v.integer(f"{where}.wheel", value)
    if k < 0:
        raise ValueError(f"{where}.wheel must be a wheel index >= 0, got {value!r}")
    return k


@dataclass(frozen=True)
class WheelOff:
    """Wheel ``wheel`` (its index in the actuator's list) gives no motor torque over [start, end) s."""

    wheel: int
    start: float
    end: float = math.inf
    kind = "wheel_off"

    def __post_init__(self) -> None:
        _set(self, "wheel", _wheel_index("fault", self.wheel))
        _window(self, "fault")


@dataclass(frozen=True)
class WheelStuck:
    """Wheel ``wheel``'s bearing seizes over [start, end) s: a drag −J_s Ω/``time_constant`` (N m) on its spin."""

    wheel: int
    start: float
    end: float = math.inf
    time_constant: float = 0.5  # s: the seizure stops the wheel relative to the hub at this rate
    kind = "wheel_stuck"

    def __post_init__(self) -> None:
        _set(self, "wheel", _wheel_index("fault", self.wheel))
        _window(self, "fault")
        _set(self, "time_constant", v.positive("fault.time_constant", self.time_constant))


@dataclass(frozen=True)
class TorqueDrop:
    """Every actuator limit is ``factor`` × its value over [start, end) s."""

    factor: float
    start: float
    end: float = math.inf
    kind = "torque_drop"

    def __post_init__(self) -> None:
        f = v.real("fault.factor", self.factor)
        if not 0.0 < f <= 1.0:
            raise ValueError(f"fault.factor must be in (0, 1] (the fraction of the limit left), got {self.factor!r}")
        _set(self, "factor", f)
        _window(self, "fault")


@dataclass(frozen=True)
class StarTrackerOutage:
    """No star-tracker sample over [start, end) s."""

    start: float
    end: float = math.inf
    kind = "star_tracker_outage"

    def __post_init__(self) -> None:
        _window(self, "fault")


@dataclass(frozen=True)
class GyroBiasStep:
    """The gyro bias is ``bias_B`` (rad/s, B frame) more over [start, end) s."""

    bias_B: tuple[float, float, float]
    start: float
    end: float = math.inf
    kind = "gyro_bias_step"

    def __post_init__(self) -> None:
        _set(self, "bias_B", v.vector("fault.bias_B", self.bias_B))
        _window(self, "fault")


Fault = WheelOff | WheelStuck | TorqueDrop | StarTrackerOutage | GyroBiasStep
_KINDS: dict[str, type] = {c.kind: c for c in (WheelOff, WheelStuck, TorqueDrop, StarTrackerOutage, GyroBiasStep)}
FAULT_KINDS = tuple(_KINDS)
_WHEEL_FAULTS = (WheelOff, WheelStuck)


def fault_class(kind: Any) -> type:
    """The dataclass of a fault ``kind`` (ValueError naming the kinds there are)."""
    if kind not in _KINDS:
        raise ValueError(f"kind must be one of {', '.join(FAULT_KINDS)}, got {kind!r}")
    return _KINDS[kind]


def check_faults(faults: tuple, n_wheels: int) -> None:
    """Faults that fit the spacecraft: a wheel fault names one of its wheels, and one wheel has one fault at a time."""
    for i, f in enumerate(faults):
        if not isinstance(f, (*_KINDS.values(),)):
            raise TypeError(f"faults[{i}] must be a fault ({', '.join(FAULT_KINDS)}), got {f!r}")
        if isinstance(f, _WHEEL_FAULTS) and f.wheel >= n_wheels:
            has = f"wheels 0..{n_wheels - 1}" if n_wheels else "no reaction wheels"
            raise ValueError(f"faults[{i}].wheel = {f.wheel} ({f.kind}): the spacecraft has {has}")
    for i, a in enumerate(faults):
        for k in range(i):
            b = faults[k]
            if isinstance(a, _WHEEL_FAULTS) and isinstance(b, _WHEEL_FAULTS) and a.wheel == b.wheel and (
                    a.start < b.end and b.start < a.end):
                raise ValueError(f"faults[{i}] ({a.kind} of wheel {a.wheel} over [{a.start:g}, {a.end:g}) s) overlaps "
                                 f"faults[{k}] ({b.kind} over [{b.start:g}, {b.end:g}) s): one fault per wheel at a "
                                 "time")


def as_mapping(f: Fault) -> dict:
    """The fault as its ``[[faults]]`` table (an unending fault has no ``end``)."""
    from dataclasses import asdict

    out = {"kind": f.kind, **asdict(f)}
    if math.isinf(out["end"]):
        del out["end"]
    if "bias_B" in out:
        out["bias_B"] = list(out["bias_B"])
    return out


def pack_actuator_faults(faults_per_sat) -> np.ndarray:
    """(N, 5F) rows (code, wheel, value, start, end) per actuator fault (value: factor, or the seizure's time
    constant), F the most actuator faults of any satellite; shorter lists pad with NO_FAULT rows."""
    rows = []
    for faults in faults_per_sat:
        mine = []
        for f in faults:
            if isinstance(f, WheelOff):
                mine.append((WHEEL_OFF, f.wheel, 0.0, f.start, f.end))
            elif isinstance(f, WheelStuck):
                mine.append((WHEEL_STUCK, f.wheel, f.time_constant, f.start, f.end))
            elif isinstance(f, TorqueDrop):
                mine.append((TORQUE_DROP, 0, f.factor, f.start, f.end))
        rows.append(mine)
    m = max((len(r) for r in rows), default=0)
    out = np.zeros((len(rows), m, ACTUATOR_FAULT_WIDTH))
    for j, r in enumerate(rows):
        for k, row in enumerate(r):
            out[j, k] = row
    return np.ascontiguousarray(out.reshape(len(rows), ACTUATOR_FAULT_WIDTH * m))


def pack_bias_steps(faults_per_sat) -> np.ndarray:
    """(N, 5G) rows (b_x, b_y, b_z, start, end) per gyro bias step; at least one row (zero bias pads)."""
    rows = [[(*f.bias_B, f.start, f.end) for f in faults if isinstance(f, GyroBiasStep)] for faults in faults_per_sat]
    m = max(1, max((len(r) for r in rows), default=0))
    out = np.zeros((len(rows), m, BIAS_STEP_WIDTH))
    for j, r in enumerate(rows):
        for k, row in enumerate(r):
            out[j, k] = row
    return np.ascontiguousarray(out.reshape(len(rows), BIAS_STEP_WIDTH * m))


def outage_windows(faults) -> tuple[tuple[float, float], ...]:
    """The star-tracker outages of one satellite's faults, as (start, end) windows."""
    return tuple((f.start, f.end) for f in faults if isinstance(f, StarTrackerOutage))
