"""Spacecraft the sat_model tests share: the packaged default, and a pyramid reaction-wheel variant of it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from sat_model import ReactionWheels, SatelliteParams, Sensors, load_satellite_params

DEFAULT_TOML = Path(__file__).resolve().parents[1] / "scenarios" / "configs" / "default_spacecraft.toml"
DEFAULT = load_satellite_params(DEFAULT_TOML)
DEFAULT_IDEAL = dataclasses.replace(DEFAULT, sensors=Sensors())  # noise-free sensors


def pyramid_wheel_spacecraft(speed_limit: float = 1000.0) -> SatelliteParams:
    """The default hub and panels with four pyramid wheels (half angle acos(1/√3))."""
    rw = ReactionWheels.pyramid(
        half_angle=0.9553166181245093,
        mass=5.0,
        spin_inertia=0.1,
        transverse_inertia=0.06,
        torque_limit=0.5,
        speed_limit=speed_limit,
        offset=0.3,
    )
    return SatelliteParams(hub=DEFAULT.hub, actuator=rw, panels=DEFAULT.panels)
