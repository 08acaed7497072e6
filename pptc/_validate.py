"""Small validation helpers shared by the parameter dataclasses of :mod:`pptc`.

Every error names the parameter and the offending value, so that bad input is
rejected before any simulation starts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not a finite real number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not finite and > 0."""
    v = finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def nonnegative(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not finite and >= 0."""
    v = finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def per_step(name: str, value: float | Sequence[float], count: int, *, strictly_positive: bool = True) -> tuple:
    """Broadcast a scalar or a sequence of ``count`` gains to a tuple of floats, each validated."""
    if np.ndim(value) == 0:
        values = [value] * count
    else:
        values = list(value)
        if len(values) != count:
            raise ValueError(f"{name} must have {count} entries (one per step), got {len(values)}: {value!r}")
    check = positive if strictly_positive else finite
    return tuple(check(f"{name}[{k}]", v) for k, v in enumerate(values))
