"""Reference trajectories y_d(t) with their first derivative (Assumption 1), vectorised over chains."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ConstantReference", "FunctionReference", "Reference"]


@runtime_checkable
class Reference(Protocol):
    """y_d(t) and ẏ_d(t) for m chains: ``evaluate(t) -> (y_d, dy_d)``, each of shape (m,)."""

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class ConstantReference:
    """A constant set point per chain (regulation: ẏ_d = 0)."""

    values: tuple[float, ...]

    def __post_init__(self):
        vals = np.atleast_1d(np.asarray(self.values, dtype=float))
        if vals.ndim != 1 or not np.all(np.isfinite(vals)):
            raise ValueError(f"values must be a finite 1-D sequence, got {self.values!r}")
        object.__setattr__(self, "values", tuple(vals.tolist()))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        v = np.asarray(self.values)
        return v, np.zeros_like(v)


@dataclass(frozen=True)
class FunctionReference:
    """y_d(t) and ẏ_d(t) from two callables of t returning arrays of shape (m,)."""

    y_d: Callable[[float], np.ndarray]
    dy_d: Callable[[float], np.ndarray]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.atleast_1d(self.y_d(t)), np.atleast_1d(self.dy_d(t))
