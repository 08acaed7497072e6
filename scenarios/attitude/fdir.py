r"""Fault detection, isolation and recovery of the reaction wheels: a residual per wheel, and the allocation over the
healthy wheels once one is isolated (docs/attitude.md, "Faults").

A healthy wheel obeys its spin equation J_s (Ω̇_w + g_wᵀ ω̇_BN) = u_w (Ω_w its speed relative to the hub from the
tachometer, g_w its spin axis, u_w the motor torque its drive applies). Every control step the detector forms the
residual torque over the last period

    r_w = J_s ((Ω_w(t_k) − Ω_w(t_{k−1})) + g_wᵀ (ω̂(t_k) − ω̂(t_{k−1}))) / Δt − u_w(t_{k−1})

(ω̂ the navigated rate; u_w what the drive reports having applied), low-passes it with time constant τ_r,
r̄_w ← r̄_w + (1 − e^{−Δt/τ_r}) (r_w − r̄_w), and declares wheel w failed when |r̄_w| stays above
``threshold`` × its motor limit for ``confirm_time``. A wheel that is off gives r_w = −u_w, so it is found as soon
as it is asked for torque: for a command held at |u| ≥ 2 × the threshold the delay is at most
τ_r ln 2 + confirm_time + Δt. A wheel asked for less than the threshold cannot be told from a healthy one,
and is found when the attitude error the missing torque causes makes the controller ask for more.

On isolation, the satellite's allocation becomes the pseudo-inverse of the healthy columns of G (the failed
wheel's column zeroed: its row of G⁺ is then zero, and the others are −G_h⁺τ).

Unmodelled bearing friction adds to r_w: the threshold must exceed it (docs/attitude.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["FDIR_WIDTH", "FdirParams", "detect_into", "fdir_report", "fdir_state", "fdir_width"]

# fdir_p: enabled, τ_r, threshold (fraction of the motor limit), confirm_time
FDIR_WIDTH = 4


def fdir_width(W: int) -> int:
    """Per-satellite state: previous Ω (W), r̄ (W), time above (W), isolated at (W, NaN: healthy), previous ω̂ (3),
    started (1), the time the allocation was cut at a motor limit since the first isolation (1), the last time each
    wheel's drive applied more than the threshold (W, −inf: never)."""
    return 5 * W + 5


@dataclass(frozen=True)
class FdirParams:
    """The wheel-failure detector (reaction wheels only; docs/attitude.md, "Faults")."""

    enabled: bool = True  # isolate a wheel whose residual torque stays above the threshold, allocate over the rest
    time_constant: float = 0.05  # s, τ_r of the residual's low-pass
    threshold: float = 0.02  # fraction of each wheel's motor torque limit (flight-grade noise: < 1e-5 of it)
    confirm_time: float = 0.2  # s the filtered residual must stay above the threshold

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise TypeError(f"fdir.enabled must be true or false, got {self.enabled!r}")
        for key in ("time_constant", "threshold", "confirm_time"):
            x = getattr(self, key)
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) or x <= 0:
                raise ValueError(f"fdir.{key} must be a finite number > 0, got {x!r}")
        if self.threshold >= 1.0:
            raise ValueError(f"fdir.threshold must be < 1 (a fraction of the motor limit), got {self.threshold!r}")

    def packed(self) -> np.ndarray:
        return np.array([1.0 if self.enabled else 0.0, self.time_constant, self.threshold, self.confirm_time])

    def delay_bound(self, dt: float) -> float:
        """The detection delay bound of a wheel off commanded at twice the threshold or more, s."""
        return self.time_constant * math.log(2.0) + self.confirm_time + dt


def fdir_state(n: int, W: int) -> np.ndarray:
    s = np.zeros((n, fdir_width(W)))
    s[:, 3 * W : 4 * W] = np.nan
    s[:, 4 * W + 5 :] = -np.inf
    return s


@njit(cache=True, error_model="numpy")
def _isolate(j, w, G, G_pinv, isolated):
    """Allocation over the healthy wheels of satellite j: G⁺ of G with the isolated columns zeroed."""
    Gh = G[j].copy()
    for c in range(G.shape[2]):
        if isolated[c] or c == w:
            for i in range(3):
                Gh[i, c] = 0.0
    G_pinv[j] = np.linalg.pinv(Gh)
    for c in range(G.shape[2]):  # exactly nothing for an isolated wheel (the SVD leaves rounding in its row)
        if isolated[c] or c == w:
            for i in range(3):
                G_pinv[j, c, i] = 0.0


@njit(cache=True, error_model="numpy")
def detect_into(t, dt, wheel_speed, omega_hat, u_applied, clipped, G, spin_inertia, u_limit, fdir_p, fdir_s, G_pinv,
                out):
    """One detector step for N satellites at t (before this step's command): residuals, isolation, reallocation.

    ``wheel_speed`` (N, W) the tachometers, ``omega_hat`` (N, 3) the navigated rate, ``u_applied`` (N, W) the drives'
    torques over the last period, ``clipped`` (N,) whether the last command was cut at a motor limit; ``G_pinv``
    (N, W, 3) is rewritten for a satellite when one of its wheels is isolated. ``out`` (N, 2W): r̄ (N m) and 1 for
    an isolated wheel (else 0), for the log.
    """
    W = wheel_speed.shape[1]
    if W == 0 or fdir_p[0] == 0.0:
        return
    gain = 1.0 - math.exp(-dt / fdir_p[1])
    for j in range(wheel_speed.shape[0]):
        s = fdir_s[j]
        prev_w, started = s[4 * W : 4 * W + 3], s[4 * W + 3] != 0.0
        isolated_any = False
        for w in range(W):
            isolated_any = isolated_any or not math.isnan(s[3 * W + w])
        if isolated_any and clipped[j] != 0:
            s[4 * W + 4] += dt
        for w in range(W):
            healthy = math.isnan(s[3 * W + w])
            if started and healthy:
                hub = 0.0
                for i in range(3):
                    hub += G[j, i, w] * (omega_hat[j, i] - prev_w[i])
                r = spin_inertia[j, w] * (wheel_speed[j, w] - s[w] + hub) / dt - u_applied[j, w]
                s[W + w] += gain * (r - s[W + w])
                s[2 * W + w] = s[2 * W + w] + dt if abs(s[W + w]) > fdir_p[2] * u_limit[j, w] else 0.0
                if s[2 * W + w] >= fdir_p[3] - 1e-9 * dt:
                    isolated = np.zeros(W, dtype=np.bool_)
                    for c in range(W):
                        isolated[c] = not math.isnan(s[3 * W + c])
                    _isolate(j, w, G, G_pinv, isolated)
                    s[3 * W + w] = t
            if abs(u_applied[j, w]) > fdir_p[2] * u_limit[j, w]:
                s[4 * W + 5 + w] = t - dt  # (the torque of the period that ended now)
            s[w] = wheel_speed[j, w]
            out[j, w] = s[W + w]
            out[j, W + w] = 0.0 if math.isnan(s[3 * W + w]) else 1.0
        for i in range(3):
            prev_w[i] = omega_hat[j, i]
        s[4 * W + 3] = 1.0


def fdir_report(state: np.ndarray, G_pinv: np.ndarray, params, fdir: FdirParams, dt: float, t_end: float,
                wheel_names) -> dict:
    """What the detector did in one satellite's run, for summary.json (docs/outputs.md): its set-up, the wheel
    faults scheduled, every isolation (time, delay from the fault's start, or a false alarm), the missed faults
    and the allocation after the isolations."""
    from sat_model.faults import WheelOff, WheelStuck

    W = len(wheel_names)
    faults = [f for f in params.faults if isinstance(f, WheelOff | WheelStuck) and f.start <= t_end]
    at = state[3 * W : 4 * W]
    detections = []
    for w in np.flatnonzero(~np.isnan(at)):
        mine = [f for f in faults if f.wheel == w and f.start <= at[w] + dt]
        f = mine[0] if mine else None
        detections.append({"wheel": int(w), "name": wheel_names[w], "at_s": float(at[w]),
                           "fault": None if f is None else f.kind,
                           "delay_s": None if f is None else float(at[w] - f.start), "false_alarm": f is None})
    asked = state[4 * W + 5 : 5 * W + 5]  # the last time each drive applied more than the threshold
    missed = [{"wheel": f.wheel, "name": wheel_names[f.wheel], "fault": f.kind, "start_s": f.start,
               "asked_after_fault": bool(asked[f.wheel] >= f.start)} for f in faults if np.isnan(at[f.wheel])]
    delays = [d["delay_s"] for d in detections if d["delay_s"] is not None]
    return {
        "enabled": fdir.enabled, "time_constant_s": fdir.time_constant, "threshold_fraction": fdir.threshold,
        "confirm_time_s": fdir.confirm_time, "delay_bound_s": fdir.delay_bound(dt),
        "wheel_faults": [{"wheel": f.wheel, "name": wheel_names[f.wheel], "fault": f.kind, "start_s": f.start,
                          "end_s": None if math.isinf(f.end) else f.end} for f in faults],
        "detections": detections, "missed": missed,
        "false_alarms": sum(d["false_alarm"] for d in detections),
        "detection_delay_s": max(delays) if delays else None,
        "clipped_after_isolation_s": float(state[4 * W + 4]) if detections else None,
        "allocation_after": G_pinv.tolist() if detections else None,
    }
