"""Validation helpers for the parameter dataclasses: every error names the field and its value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

UNIT_TOL = 1e-6  # accepted deviation of |v| from 1 (values are then normalised exactly)
ORTHO_TOL = 1e-6  # accepted |cos| between two axes that must be perpendicular


def real(name: str, value: Any) -> float:
    """Finite real number as float."""
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value: Any) -> float:
    v = real(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def nonnegative(name: str, value: Any) -> float:
    v = real(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    return int(value)


def vector(name: str, value: Any, n: int = 3) -> tuple[float, ...]:
    """Tuple of ``n`` finite floats."""
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of {n} numbers, got {value!r}") from None
    if len(items) != n:
        raise ValueError(f"{name} must have {n} entries, got {len(items)}: {value!r}")
    return tuple(real(f"{name}[{i}]", x) for i, x in enumerate(items))


def unit_vector(name: str, value: Any) -> tuple[float, float, float]:
    """A 3-vector of norm 1 (within UNIT_TOL), returned exactly normalised."""
    v = np.array(vector(name, value))
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > UNIT_TOL:
        raise ValueError(
            f"{name} must be a unit vector (|v| = 1 within {UNIT_TOL:g}), got {value!r} (|v| = {norm!r})"
        )
    v = v / norm
    return (float(v[0]), float(v[1]), float(v[2]))


def inertia(name: str, value: Any) -> tuple[tuple[float, float, float], ...]:
    """A physically realisable inertia matrix (kg m²) as a 3×3 tuple.

    Accepts three principal moments (a diagonal matrix) or a full 3×3 matrix. The matrix must be
    symmetric, positive definite and its principal moments must satisfy the triangle inequality
    ``I_a + I_b >= I_c``.
    """
    try:
        arr = np.array(value, dtype=object)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be 3 principal moments or a 3x3 matrix, got {value!r}") from None
    if arr.shape == (3,):
        m = np.diag(vector(name, value))
    elif arr.shape == (3, 3):
        m = np.array([vector(f"{name}[{i}]", row) for i, row in enumerate(value)])
    else:
        raise ValueError(f"{name} must be 3 principal moments or a 3x3 matrix, got {value!r}")
    scale = float(np.max(np.abs(m)))
    if scale == 0.0:
        raise ValueError(f"{name} must be positive definite, got {value!r}")
    if np.max(np.abs(m - m.T)) > 1e-9 * scale:
        raise ValueError(f"{name} must be symmetric, got {value!r}")
    m = 0.5 * (m + m.T)
    eig = np.linalg.eigvalsh(m)
    if eig[0] <= 1e-12 * scale:
        raise ValueError(
            f"{name} must be positive definite, got {value!r} (principal moments {eig.tolist()})"
        )
    a, b, c = (float(x) for x in eig)  # ascending: only a + b >= c can fail
    if a + b < c * (1.0 - 1e-12):
        raise ValueError(
            f"{name} breaks the triangle inequality of a rigid body: principal moments {eig.tolist()} "
            f"have {a!r} + {b!r} < {c!r}; got {value!r}"
        )
    return tuple((float(r[0]), float(r[1]), float(r[2])) for r in m)  # type: ignore[return-value]


def choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def name_str(name: str, value: Any) -> str:
    """A non-empty element name without characters that MJCF names cannot carry well."""
    if not isinstance(value, str) or not value or any(ch in value for ch in " /\"'<>&\t\n"):
        raise ValueError(
            f"{name} must be a non-empty name without spaces, '/', quotes or markup; got {value!r}"
        )
    return value
