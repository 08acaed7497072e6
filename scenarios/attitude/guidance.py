r"""Guidance: the reference attitude R(t) of a maneuver, as compiled kernels.

Every guidance object is a frozen dataclass with

* ``kernel(t, p, out)``: a numba function that writes the reference at t into ``out`` (3, 3): rows
  σ_RN, ω_RN_R (rad/s) and ω̇_RN_R (rad/s², the R-frame derivative) -- the only implementation, called
  by the compiled attitude loop and, through ``__call__``, from Python. The built-in profiles share one
  kernel, :func:`reference_kernel`, which evaluates the profile ``p[0]`` names (as
  :func:`pptc.functions.time_signal` does for the time functions), so the loop is compiled once for all;
* ``params``: the float array ``p`` the kernel takes;
* ``target_sigma_RN``: the attitude the pointing error is measured to -- the end of a slew, or None
  when it is the moving reference itself (a scan).

Profiles
--------
* :class:`SmoothEigenaxisSlew`: rest to rest about a fixed axis with the septic shape
  h(s) = 35s⁴ − 84s⁵ + 70s⁶ − 20s⁷ (zero rate, acceleration and jerk at both ends);
* :class:`StepReference`: the target from t = 0 (a regulation problem);
* :class:`GroundScan`: [RN] = M_y(θ) M_z(ψ), ψ = A_z(1 − cos Ω_z t), θ = A_y(1 − cos Ω_y t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["AttitudeReference", "GroundScan", "Guidance", "SmoothEigenaxisSlew", "StepReference", "septic_profile"]

_OPTS = dict(cache=True, inline="always", error_model="numpy")
KIND_SMOOTH, KIND_STEP, KIND_SCAN = range(3)  # p[0] of reference_kernel


@dataclass(frozen=True)
class AttitudeReference:
    """The reference attitude at one time: sigma_RN, omega_RN_R (rad/s) and its derivative (rad/s²)."""

    sigma_RN: np.ndarray
    omega_RN_R: np.ndarray
    domega_RN_R: np.ndarray


@njit(**_OPTS)
def septic(s):
    """(h, h', h'') of the septic rest-to-rest shape at s (clipped to [0, 1]), derivatives with respect to s."""
    s = min(max(s, 0.0), 1.0)
    h = s**4 * (35.0 - 84.0 * s + 70.0 * s**2 - 20.0 * s**3)
    dh = 140.0 * s**3 * (1.0 - s) ** 3
    ddh = 420.0 * s**2 * (1.0 - s) ** 2 * (1.0 - 2.0 * s)
    return h, dh, ddh


def septic_profile(s):
    """(h, h', h'') of the septic shape for an array or a float of s (the kernel :func:`septic`, element-wise)."""
    arr = np.atleast_1d(np.asarray(s, dtype=float))
    out = np.array([septic(float(v)) for v in arr.ravel()]).T.reshape(3, *arr.shape)
    return tuple(float(o[0]) for o in out) if np.ndim(s) == 0 else (out[0], out[1], out[2])


@njit(cache=True, error_model="numpy")
def smooth_slew_kernel(t, p, out):
    """p = (axis x, y, z, angle rad, duration s): θ(t) = angle·h(t/duration) about the fixed axis."""
    angle, duration = p[3], p[4]
    h, dh, ddh = septic(t / duration)
    tq = math.tan(angle * h / 4.0)
    for i in range(3):
        out[0, i] = p[i] * tq
        out[1, i] = p[i] * angle * dh / duration
        out[2, i] = p[i] * angle * ddh / duration**2


@njit(cache=True, error_model="numpy")
def step_kernel(t, p, out):
    """p = (axis x, y, z, angle rad): the target attitude at every t, at rest."""
    tq = math.tan(p[3] / 4.0)
    for i in range(3):
        out[0, i] = p[i] * tq
        out[1, i] = 0.0
        out[2, i] = 0.0


@njit(cache=True, error_model="numpy")
def ground_scan_kernel(t, p, out):
    """p = (A_y, A_z rad, Ω_y, Ω_z rad/s): [RN] = M_y(θ) M_z(ψ).

    q_RN = q_z(ψ) ⊗ q_y(θ) (first ψ about z of N, then θ about the new y); ω_RN_R = M_y(θ) ψ̇ ẑ + θ̇ ŷ and
    ω̇_RN_R = M_y(θ) ψ̈ ẑ − θ̇ ŷ × (M_y(θ) ψ̇ ẑ) + θ̈ ŷ, with M_y(θ) ẑ = (−sin θ, 0, cos θ).
    """
    Ay, Az, wy, wz = p[0], p[1], p[2], p[3]
    th, dth, ddth = Ay * (1.0 - math.cos(wy * t)), Ay * wy * math.sin(wy * t), Ay * wy**2 * math.cos(wy * t)
    ps, dps, ddps = Az * (1.0 - math.cos(wz * t)), Az * wz * math.sin(wz * t), Az * wz**2 * math.cos(wz * t)
    cz, sz = math.cos(0.5 * ps), math.sin(0.5 * ps)
    cy, sy = math.cos(0.5 * th), math.sin(0.5 * th)
    # (cz, 0, 0, sz) ⊗ (cy, 0, sy, 0)
    q0, q1, q2, q3 = cz * cy, -sz * sy, cz * sy, sz * cy
    if q0 < 0.0:
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
    out[0, 0], out[0, 1], out[0, 2] = q1 / (1.0 + q0), q2 / (1.0 + q0), q3 / (1.0 + q0)
    ez0, ez2 = -math.sin(th), math.cos(th)  # M_y(θ) ẑ
    out[1, 0], out[1, 1], out[1, 2] = dps * ez0, dth, dps * ez2
    # ŷ × v = (v_z, 0, −v_x) for v = ψ̇ M_y(θ) ẑ
    out[2, 0] = ddps * ez0 - dth * (dps * ez2)
    out[2, 1] = ddth
    out[2, 2] = ddps * ez2 + dth * (dps * ez0)


@njit(cache=True, error_model="numpy")
def reference_kernel(t, p, out):
    """The built-in profile p[0] (KIND_SMOOTH, KIND_STEP, KIND_SCAN) with its parameters p[1:]."""
    kind = int(p[0])
    if kind == KIND_SMOOTH:
        smooth_slew_kernel(t, p[1:], out)
    elif kind == KIND_STEP:
        step_kernel(t, p[1:], out)
    else:
        ground_scan_kernel(t, p[1:], out)


class Guidance:
    """Common part of the guidance dataclasses: evaluate the kernel from Python."""

    kernel = staticmethod(reference_kernel)

    @property
    def params(self) -> np.ndarray:  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    @property
    def target_sigma_RN(self) -> np.ndarray | None:  # pragma: no cover
        raise NotImplementedError

    def __call__(self, t: float) -> AttitudeReference:
        out = np.empty((3, 3))
        type(self).kernel(float(t), self.params, out)
        return AttitudeReference(sigma_RN=out[0], omega_RN_R=out[1], domega_RN_R=out[2])


def _unit_axis(axis) -> tuple[float, float, float]:
    a = np.asarray(axis, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not np.linalg.norm(a) > 0:
        raise ValueError(f"axis must be a finite non-zero 3-vector, got {axis!r}")
    a = a / np.linalg.norm(a)
    return (float(a[0]), float(a[1]), float(a[2]))


def _finite(name: str, value: float, positive: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or (positive and not v > 0):
        raise ValueError(f"{name} must be finite{' and > 0' if positive else ''}, got {value!r}")
    return v


@dataclass(frozen=True)
class SmoothEigenaxisSlew(Guidance):
    """Rest-to-rest eigen-axis rotation from N by ``angle`` (rad) about ``axis`` over [0, ``duration``] s.

    The rotation axis is fixed in N and in R, so ω_RN_R = axis·θ̇ and ω̇_RN_R = axis·θ̈.
    """

    axis: tuple[float, float, float]
    angle: float  # rad
    duration: float  # s

    def __post_init__(self):
        object.__setattr__(self, "axis", _unit_axis(self.axis))
        object.__setattr__(self, "angle", _finite("angle", self.angle))
        object.__setattr__(self, "duration", _finite("duration", self.duration, positive=True))

    @property
    def params(self) -> np.ndarray:
        return np.array([KIND_SMOOTH, *self.axis, self.angle, self.duration])

    @property
    def target_sigma_RN(self) -> np.ndarray:
        return np.asarray(self.axis) * math.tan(self.angle / 4.0)


@dataclass(frozen=True)
class StepReference(Guidance):
    """The target attitude (``angle`` rad about ``axis``) from t = 0, at rest: a regulation problem."""

    axis: tuple[float, float, float]
    angle: float  # rad

    def __post_init__(self):
        object.__setattr__(self, "axis", _unit_axis(self.axis))
        object.__setattr__(self, "angle", _finite("angle", self.angle))

    @property
    def params(self) -> np.ndarray:
        return np.array([KIND_STEP, *self.axis, self.angle])

    @property
    def target_sigma_RN(self) -> np.ndarray:
        return np.asarray(self.axis) * math.tan(self.angle / 4.0)


@dataclass(frozen=True)
class GroundScan(Guidance):
    """[RN] = M_y(θ) M_z(ψ) with ψ = A_z(1 − cos Ω_z t), θ = A_y(1 − cos Ω_y t): starts at N, at rest.

    The pointing error is measured to the moving reference (``target_sigma_RN`` is None).
    """

    amplitude: tuple[float, float]  # (A_y, A_z) rad
    frequency: tuple[float, float]  # (Ω_y, Ω_z) rad/s

    def __post_init__(self):
        for name in ("amplitude", "frequency"):
            v = tuple(_finite(f"{name}[{i}]", x) for i, x in enumerate(getattr(self, name)))
            if len(v) != 2:
                raise ValueError(f"{name} must have 2 entries (y, z), got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)

    @property
    def params(self) -> np.ndarray:
        return np.array([KIND_SCAN, *self.amplitude, *self.frequency])

    @property
    def target_sigma_RN(self) -> None:
        return None
