"""The actuators of the satellite as compiled kernels: ideal body torque or reaction wheels, and the disturbance.

The only implementation of the actuator physics (:meth:`sat_model.SatelliteBatch.set_torque` and
``step`` call these kernels, and so does the compiled attitude loop):

* :func:`command_into` turns a body-torque command into what the actuator is asked to do: ideal torque
  saturated per body axis; or wheel motor torques u = −G⁺τ, each saturated at its motor limit;
* :func:`apply_into` writes the inputs of the physics step that starts at t into MuJoCo's arrays: the
  disturbance at the step's midpoint (harmonic part and torque pulses), the actuator faults on then
  (:mod:`sat_model.faults`), and for wheels the speed limit (a wheel at its speed limit gets no torque that would
  speed it up further).
"""

from __future__ import annotations

import math

from numba import njit

from sat_model.faults import ACTUATOR_FAULT_WIDTH as FW
from sat_model.faults import NO_FAULT, TORQUE_DROP, WHEEL_OFF, WHEEL_STUCK

__all__ = ["applied_torque_into", "apply_into", "command_into"]


@njit(cache=True, error_model="numpy")
def command_into(tau_B, torque_limit, G_pinv, u_limit, tau_cmd, u_cmd, clipped):
    """Saturated commands of N satellites for body torques ``tau_B`` (N, 3), N m.

    Ideal torque (no wheels, W = 0): ``tau_cmd`` = τ clipped to ±``torque_limit`` (N, 3). Wheels:
    ``u_cmd`` (N, W) = −G⁺τ clipped to ±``u_limit``. ``clipped`` (N,) says whether a limit cut the command.
    """
    W = u_cmd.shape[1]
    for j in range(tau_B.shape[0]):
        cut = False
        if W == 0:
            for i in range(3):
                lim = torque_limit[j, i]
                cut = cut or abs(tau_B[j, i]) > lim
                tau_cmd[j, i] = min(max(tau_B[j, i], -lim), lim)
        else:
            for w in range(W):
                acc = 0.0
                for i in range(3):
                    acc += G_pinv[j, w, i] * tau_B[j, i]
                lim = u_limit[j, w]
                cut = cut or abs(acc) > lim
                u_cmd[j, w] = min(max(-acc, -lim), lim)
        clipped[j] = cut


@njit(cache=True, inline="always", error_model="numpy")
def _disturbance(j, i, tm, dist_const, dist_amp, dist_freq, dist_phase, dist_varies, dist_pulses):
    d = dist_const[j, i]
    if dist_varies:
        d = dist_const[j, i] + dist_amp[j, i] * math.sin(dist_freq[j] * tm + dist_phase[j, i])
    for p in range(dist_pulses.shape[1] // 5):
        if dist_pulses[j, 5 * p + 3] <= tm < dist_pulses[j, 5 * p + 4]:
            d += dist_pulses[j, 5 * p + i]
    return d


@njit(cache=True, inline="always", error_model="numpy")
def _limit_scale(j, tm, faults):
    """The product of the factors of the torque drops on at tm (1 without one)."""
    scale = 1.0
    for f in range(faults.shape[1] // FW):
        if faults[j, FW * f] == TORQUE_DROP and faults[j, FW * f + 3] <= tm < faults[j, FW * f + 4]:
            scale *= faults[j, FW * f + 2]
    return scale


@njit(cache=True, inline="always", error_model="numpy")
def _wheel_fault(j, w, tm, faults):
    """(code, value) of the fault on wheel w at tm: (NO_FAULT, 0) when it is healthy."""
    for f in range(faults.shape[1] // FW):
        c = faults[j, FW * f]
        if (c == WHEEL_OFF or c == WHEEL_STUCK) and faults[j, FW * f + 1] == w and (
                faults[j, FW * f + 3] <= tm < faults[j, FW * f + 4]):
            return c, faults[j, FW * f + 2]
    return NO_FAULT, 0.0


@njit(cache=True, error_model="numpy")
def apply_into(t, h, tau_cmd, u_cmd, qvel, iv_rot, iv_wheel, ia_wheel, torque_limit, u_limit, speed_limit,
               spin_inertia, dist_const, dist_amp, dist_freq, dist_phase, dist_varies, dist_pulses, faults,
               qfrc_applied, ctrl, tau_out, u_applied, u_motor):
    """Write the inputs of the physics step [t, t + h] into ``qfrc_applied`` and ``ctrl`` (MuJoCo's arrays).

    The disturbance ``const + amp ⊙ sin(freq t_m + phase) + Σ τ_p`` is held at the step's midpoint
    t_m = t + h/2, the sum over the pulses p on at t_m (start_p <= t_m < end_p). ``dist_pulses`` (N, 5M) holds
    M pulses per satellite, each (τ_x, τ_y, τ_z, start, end) (a satellite with fewer pads with zero-torque
    pulses). ``faults`` (N, 5F) the actuator faults (:func:`sat_model.faults.pack_actuator_faults`), on at t_m
    like the pulses: a torque drop scales every limit, a wheel off gives no motor torque, a stuck wheel gets
    its bearing's drag −J_s Ω/τ_s on the wheel's dof.

    Ideal torque: ``tau_out`` (N, 3) = τ_cmd cut at the (dropped) limit, qfrc_applied at the hub's rotational dofs
    = τ_out + disturbance. Wheels: ``u_applied`` (N, W) is what the drives apply: the command cut at the (dropped)
    motor limit, and 0 for a wheel at its speed limit whose command would speed it up; ``u_motor`` (N, W) what
    the motors give (``u_applied``, or 0 for a wheel that is off), written to ``ctrl``.
    """
    W = u_cmd.shape[1]
    tm = t + 0.5 * h
    for j in range(tau_cmd.shape[0]):
        scale = _limit_scale(j, tm, faults)
        for i in range(3):
            d = _disturbance(j, i, tm, dist_const, dist_amp, dist_freq, dist_phase, dist_varies, dist_pulses)
            if W == 0:
                lim = scale * torque_limit[j, i]
                tau_out[j, i] = min(max(tau_cmd[j, i], -lim), lim) if scale != 1.0 else tau_cmd[j, i]
                qfrc_applied[iv_rot[j, i]] = tau_out[j, i] + d
            else:
                qfrc_applied[iv_rot[j, i]] = d
        for w in range(W):
            speed = qvel[iv_wheel[j, w]]
            u = u_cmd[j, w]
            if scale != 1.0:
                lim = scale * u_limit[j, w]
                u = min(max(u, -lim), lim)
            blocked = abs(speed) >= speed_limit[j, w] and u * speed > 0.0
            u_applied[j, w] = 0.0 if blocked else u
            code, value = _wheel_fault(j, w, tm, faults)
            u_motor[j, w] = 0.0 if code == WHEEL_OFF else u_applied[j, w]
            ctrl[ia_wheel[j, w]] = u_motor[j, w]
            qfrc_applied[iv_wheel[j, w]] = -spin_inertia[j, w] * speed / value if code == WHEEL_STUCK else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def applied_torque_into(tau_cmd, G, u_applied, out):
    """The actuator torque on the hub, B frame (N, 3): ``tau_cmd`` for ideal torque, −G ``u_applied`` for wheels."""
    W = u_applied.shape[1]
    for j in range(tau_cmd.shape[0]):
        for i in range(3):
            if W == 0:
                out[j, i] = tau_cmd[j, i]
            else:
                acc = 0.0
                for w in range(W):
                    acc += G[j, i, w] * u_applied[j, w]
                out[j, i] = -acc
