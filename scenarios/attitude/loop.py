r"""The attitude loop: one owner of the GNC cycle for N satellites, compiled but for ``mj_step``.

One control step (period dt, zero-order hold), every box a compiled kernel::

    MuJoCo qpos/qvel ─► sense (sat_model.sensors) ─► navigate (σ̂_BN, ω̂_BN, wheel speeds)
        ─► guide (σ_RN, ω_RN_R, ω̇_RN_R at t) ─► control (torque command, signals, state → t + dt)
        ─► actuate (sat_model.actuators: limits, wheels → qfrc_applied / ctrl)
        ─► watch (true attitude, funnel, metrics, stop rules, the log row)
    ─► mj_step × (dt / physics step)   [Python: the only call per step]

The loop is a compiled generator (:func:`compose` binds the navigation's, the guidance's and the
controller's kernels into it, a :func:`pptc.compiled.instantiate` template disk-cached under a name
that hashes what was bound and the kernel files): it runs a control step, yields the number of
physics steps to take, and Python calls ``mj_step`` and resumes it. Resuming costs about 0.1 µs, so
nothing but MuJoCo runs in Python between control steps. Its data lives in a few flat buffers
(:class:`_Buffers`), because every array handed to compiled code costs time.

Stop rules: a satellite stops when its funnel is breached (if its controller has a funnel of its
own) or its command is not finite; it keeps its data up to that step and gets zero torque from then
on; the others go on. MuJoCo's bad-state warnings stop every satellite (``non_finite``: the physics
diverged). Ctrl-C stops the run with ``interrupted``; everything up to that step is kept.
"""

# ruff: noqa: F821 -- NAVIGATE, GUIDE, CONTROL, ESTIMATE, COMMAND: the free names of the templates, bound by compose
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numba import njit

import pptc
from pptc import Status
from pptc._templates import instantiate
from pptc.functions import time_signal
from sat_model.actuators import applied_torque_into, apply_into, command_into
from sat_model.attitude import quat_to_mrp
from sat_model.attitude_kernels import mrp_subtract_into, mrp_to_dcm_into, principal_angle3, quat_to_mrp_into
from sat_model.satellite import SatelliteBatch, read_state_into
from sat_model.sensors import sense_into
from scenarios.attitude.control import FUNNEL_WIDTH, AttitudeController
from scenarios.attitude.fdir import FdirParams, detect_into, fdir_report, fdir_state
from scenarios.attitude.guidance import Guidance
from scenarios.attitude.metrics import (
    N_KEPT,
    MetricsSetup,
    accumulate,
    accumulate_funnel,
    accumulate_navigation,
    finalize,
    new_accumulators,
)
from scenarios.attitude.navigation import NAV_SIGNALS, Estimate

__all__ = ["AttitudeLoop", "AttitudeResult", "LoopTiming", "compose", "truth_layout"]

DEG = math.pi / 180.0
NOISE_BLOCK = 1024  # control steps of sensor noise drawn at a time
YARDSTICK = ("funnel_kept", "funnel_margin")  # the targets a law without a funnel is only measured against
RUNNING, BREACHED, NONFINITE = 0, 1, 2  # stop codes per satellite
ALIVE, CLIPPED, STOP_CODE, STOP_K = range(4)  # columns of the int64 flags (N, 4)
# What the loop yields besides a number of physics steps (n > 0): set the controller's initial state from
# this estimate, draw the next block of sensor noise, or stop (the physics diverged).
RESET, REFILL, DIVERGED = -1, -2, -3
BOX_K, BOX_STOPPED, BOX_WARN = 0, 1, 2  # the int64 box: the control step, satellites stopped at it, MuJoCo's
# warning counts at the start (from BOX_WARN on)
W_KIND, W_STOPS, W_K_AT_T, W_K_AFTER_T, W_TARGET, W_LOG = range(6)  # the watch's int64 parameters
W_PRECISION, W_DT = 11, 12  # watch_f: the funnel's spec (8), the slew's target σ (3), the precision target (deg), dt
SHARED_COLUMNS = 5  # the shared log: t, σ_RN (3), ρ; then qpos, qvel of the whole model with keep_state


def truth_layout(n_panels: int, n_wheels: int) -> pptc.StateLayout:
    """The per-satellite columns the loop logs at every control step (SI units, B frame)."""
    return pptc.StateLayout(fields=(
        ("q_BN", (4,)), ("omega_BN_B", (3,)), ("omega_RN_B", (3,)), ("torque_B", (3,)), ("torque_cmd_B", (3,)),
        ("e", (3,)), ("sigma_BR", (3,)), ("panel_angle", (n_panels,)), ("panel_rate", (n_panels,)),
        ("wheel_speed", (n_wheels,)), ("pointing_error_deg", ()),
        ("sigma_hat_BN", (3,)), ("omega_hat_BN_B", (3,)), ("e_nav", (3,)), ("knowledge_error_B", (3,)),
        ("knowledge_error_deg", ()), *NAV_SIGNALS.fields,
        ("torque_deficit_B", (3,)), ("funnel_relaxation", (3,)), ("funnel_phase", (3,)), ("funnel_events", (3,)),
        ("fdir_residual", (n_wheels,)), ("wheel_isolated", (n_wheels,)),
    ))


# ----------------------------------------------------------------------------------------- flat buffers
# sat_i columns: quaternion (4), rotational dofs (3), hinge angles (P), hinge rates (P), wheel speeds (W),
# wheel motors (W). sat_f columns: torque limit (3), wheel torque limit (W), wheel speed limit (W), wheel spin
# inertia (W), disturbance constant (3), amplitude (3), frequency, phase (3), torque pulses (5M: M pulses, each
# τ (3), start, end; see sat_model.actuators.apply_into). The sensors' parameters are the tuple
# sens_p = (√R (N, 9), star-tracker period and latency in control steps (N, 2), outages (N, 2M), gyro σ_v, σ_u
# (N, 2), gyro bias steps (N, 5G)) and their state sens_s (N, 13) (sat_model.sensors). The actuator faults are
# fault_f (N, 5F) (sat_model.faults.pack_actuator_faults); the wheel-failure detector's parameters fdir_p (4,) and
# state fdir_s (N, ·) (scenarios.attitude.fdir).
@njit(cache=True, inline="always", error_model="numpy")
def _addresses(sat_i, P, W):
    """(iq_quat, iv_rot, iq_panel, iv_panel, iv_wheel, ia_wheel): column views of sat_i."""
    return (sat_i[:, 0:4], sat_i[:, 4:7], sat_i[:, 7 : 7 + P], sat_i[:, 7 + P : 7 + 2 * P],
            sat_i[:, 7 + 2 * P : 7 + 2 * P + W], sat_i[:, 7 + 2 * P + W : 7 + 2 * P + 2 * W])


@njit(cache=True, inline="always", error_model="numpy")
def _constants(sat_f, W):
    """(torque_limit, u_limit, speed_limit, spin_inertia, d_const, d_amp, d_freq, d_phase, d_pulses)."""
    o = 3 + 3 * W
    return (sat_f[:, 0:3], sat_f[:, 3 : 3 + W], sat_f[:, 3 + W : 3 + 2 * W], sat_f[:, 3 + 2 * W : o],
            sat_f[:, o : o + 3], sat_f[:, o + 3 : o + 6], sat_f[:, o + 6], sat_f[:, o + 7 : o + 10], sat_f[:, o + 10 :])


N_NAV = NAV_SIGNALS.size
NAV_3SIGMA = NAV_SIGNALS.slices["attitude_3sigma_B"][0].start  # columns of nav_sig the watch reads
NAV_ST_TIME = NAV_SIGNALS.slices["star_tracker_time"][0].start
NAV_RESETS = NAV_SIGNALS.slices["bias_resets"][0].start
MEAS_WIDTH = 4 + 2 + 3 + 4 + 3  # per satellite, besides the wheels: q_st, st_info, ω̃, q_true, ω_true


def _bus_size(n: int, W: int, n_sig: int) -> int:
    return n * (MEAS_WIDTH + W + 3 + 3 + W + 3 + 3 + 3 + W + W + 3 + n_sig + N_NAV + 3 + FUNNEL_WIDTH + 3 + W + 3
                + 2 * W) + 9


@njit(cache=True, error_model="numpy")
def _bus(bus, n, W, n_sig):
    """Views of the per-step signals: (meas, est, ref, cmd, tau_in, tau_cmd, u_cmd, u_applied, tau_applied, sig,
    nav_sig, deficit, funnel); meas = (star-tracker q_BN, its delivery (N, 2), gyro ω̃, wheel speeds, ideal q_BN,
    ideal ω_BN_B), est = (σ̂_BN, ω̂_BN_B, wheel speeds); deficit (N, 3) the torque the actuator did not apply
    (0 where it cut nothing), funnel (N, FUNNEL_WIDTH) the controller's funnel output; truth = (τ_out (N, 3) the
    ideal actuator's torque, u_motor (N, W) what the motors give, τ_true (N, 3) the actuator torque on the hub,
    fdir (N, 2W) the detector's residuals and isolated flags)."""
    ref = bus[0:9].reshape((3, 3))
    o = 9
    q = bus[o : o + 4 * n].reshape((n, 4))
    o += 4 * n
    st = bus[o : o + 2 * n].reshape((n, 2))
    o += 2 * n
    w = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    ws = bus[o : o + W * n].reshape((n, W))
    o += W * n
    qt = bus[o : o + 4 * n].reshape((n, 4))
    o += 4 * n
    wt = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    es = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    ew = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    ews = bus[o : o + W * n].reshape((n, W))
    o += W * n
    cmd = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    tau_in = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    tau_cmd = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    u_cmd = bus[o : o + W * n].reshape((n, W))
    o += W * n
    u_applied = bus[o : o + W * n].reshape((n, W))
    o += W * n
    tau_applied = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    sig = bus[o : o + n_sig * n].reshape((n, n_sig))
    o += n_sig * n
    nav_sig = bus[o : o + N_NAV * n].reshape((n, N_NAV))
    o += N_NAV * n
    deficit = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    funnel = bus[o : o + FUNNEL_WIDTH * n].reshape((n, FUNNEL_WIDTH))
    o += FUNNEL_WIDTH * n
    tau_out = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    u_motor = bus[o : o + W * n].reshape((n, W))
    o += W * n
    tau_true = bus[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    fdir = bus[o : o + 2 * W * n].reshape((n, 2 * W))
    return ((q, st, w, ws, qt, wt), (es, ew, ews), ref, cmd, tau_in, tau_cmd, u_cmd, u_applied, tau_applied, sig,
            nav_sig, deficit, funnel, (tau_out, u_motor, tau_true, fdir))


# ----------------------------------------------------------------------------------------- the phases
@njit(cache=True, inline="always", error_model="numpy")
def _sense(k, dt, qpos, qvel, sat_i, sens_p, sens_s, noise, meas, P, W):
    """The measurements of every satellite at control step k (this step's noise row)."""
    iq_quat, iv_rot, _, _, iv_wheel, _ = _addresses(sat_i, P, W)
    st_f, st_i, outages, gyro_f, bias_steps = sens_p
    sense_into(k, dt, qpos, qvel, iq_quat, iv_rot, iv_wheel, st_f, st_i, outages, gyro_f, bias_steps,
               noise[k % noise.shape[0]], sens_s, meas[0], meas[1], meas[2], meas[3], meas[4], meas[5])


def _actuate_t(t_phys, h, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, flags, bus, first, P, W, n_sig):
    """Limits and wheels (command_into, when ``first``), then the inputs of the physics step at t_phys (the faults
    on then included); a stopped satellite, or a non-finite command, gets zero torque. With ``first``, also what the
    actuator did not apply of the command (the controller's report at the next step: what the drives know, so a
    wheel that is off is not in it) and the torque on the hub."""
    n = sat_i.shape[0]
    _, iv_rot, _, _, iv_wheel, ia_wheel = _addresses(sat_i, P, W)
    torque_limit, u_limit, speed_limit, spin, d_const, d_amp, d_freq, d_phase, d_pulses = _constants(sat_f, W)
    _, _, _, cmd, tau_in, tau_cmd, u_cmd, u_applied, tau_applied, _, _, deficit, _, truth = _bus(bus, n, W, n_sig)
    tau_out, u_motor, tau_true, _ = truth
    varies = False
    for j in range(n):
        for i in range(3):
            v = cmd[j, i]
            tau_in[j, i] = v if flags[j, ALIVE] and math.isfinite(v) else 0.0
            varies = varies or d_amp[j, i] != 0.0
    if first:
        command_into(tau_in, torque_limit, G_pinv, u_limit, tau_cmd, u_cmd, flags[:, CLIPPED])
    apply_into(t_phys, h, tau_cmd, u_cmd, qvel, iv_rot, iv_wheel, ia_wheel, torque_limit, u_limit, speed_limit, spin,
               d_const, d_amp, d_freq, d_phase, varies, d_pulses, fault_f, qfrc, ctrl, tau_out, u_applied, u_motor)
    if first:
        applied_torque_into(tau_out, G, u_applied, tau_applied)
        applied_torque_into(tau_out, G, u_motor, tau_true)
        _deficit_into(tau_in, tau_applied, tau_cmd, u_cmd, u_applied, flags, deficit)


@njit(cache=True, inline="always", error_model="numpy")
def _deficit_into(tau_in, tau_applied, tau_cmd, u_cmd, u_applied, flags, deficit):
    """τ asked − τ applied (N, 3) where a limit cut the command (a dropped limit too) or a wheel at its speed limit
    was held, else exactly 0 (with wheels, τ asked and τ applied differ by rounding even when nothing was cut)."""
    for j in range(tau_in.shape[0]):
        cut = flags[j, CLIPPED] != 0
        dropped = False  # a torque drop cut the command: it counts as a limit's cut (saturated_time_s, …)
        if u_cmd.shape[1] == 0:
            for i in range(3):
                dropped = dropped or tau_applied[j, i] != tau_cmd[j, i]
        for w in range(u_cmd.shape[1]):
            cut = cut or u_applied[j, w] != u_cmd[j, w]
            dropped = dropped or (u_applied[j, w] != u_cmd[j, w] and u_applied[j, w] != 0.0)  # (0: a speed limit)
        if dropped:
            flags[j, CLIPPED] = 1
        cut = cut or dropped
        for i in range(3):
            deficit[j, i] = tau_in[j, i] - tau_applied[j, i] if cut else 0.0


# _actuate, apply_step and _watch are compiled once and called, not inlined into every controller's command
# step (a second controller compiles in less time)
_actuate = instantiate(_actuate_t)


def _apply_step_t(t_phys, h, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, flags, bus, P, W, n_sig):
    """The inputs of one physics step within a period: the command held, the wheels' speed limits, the faults and
    the disturbance at this step."""
    _actuate(t_phys, h, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, flags, bus, False, P, W, n_sig)


apply_step = instantiate(_apply_step_t)


@njit(cache=True, inline="always", error_model="numpy")
def _log_shared(k, t, qpos, qvel, ref, rho, shared):
    shared[k, 0] = t
    for i in range(3):
        shared[k, 1 + i] = ref[0, i]
    shared[k, 4] = rho
    if shared.shape[1] > SHARED_COLUMNS:  # the whole model's state, when the loop keeps it
        for i in range(qpos.size):
            shared[k, SHARED_COLUMNS + i] = qpos[i]
        for i in range(qvel.size):
            shared[k, SHARED_COLUMNS + qpos.size + i] = qvel[i]


@njit(cache=True, error_model="numpy")
def _log_row(row, q, w, ref, s_br, tau, cmd, pa, pr, ws, err_deg, s_hat, w_hat, s_hr, s_kn, know_deg, nav_sig, deficit,
             funnel, fdir, P, W):
    """One satellite's log row (the columns of :func:`truth_layout`)."""
    dcm = np.empty((3, 3))
    for i in range(4):
        row[i] = q[i]
    mrp_to_dcm_into(s_br, dcm)
    for i in range(3):
        row[4 + i] = w[i]
        row[7 + i] = dcm[i, 0] * ref[1, 0] + dcm[i, 1] * ref[1, 1] + dcm[i, 2] * ref[1, 2]  # ω_RN_B
        row[10 + i] = tau[i]
        row[13 + i] = cmd[i]
        row[16 + i] = 4.0 * s_br[i]  # e = x₁ of the true attitude
        row[19 + i] = s_br[i]
    for i in range(P):
        row[22 + i] = pa[i]
        row[22 + P + i] = pr[i]
    for i in range(W):
        row[22 + 2 * P + i] = ws[i]
    o = 22 + 2 * P + W
    row[o] = err_deg
    for i in range(3):
        row[o + 1 + i] = s_hat[i]
        row[o + 4 + i] = w_hat[i]
        row[o + 7 + i] = 4.0 * s_hr[i]  # e of the estimate: what the controller keeps in its funnel
        row[o + 10 + i] = 4.0 * s_kn[i]  # the knowledge error, ≈ the rotation vector from B̂ to B
    row[o + 13] = know_deg
    for i in range(nav_sig.size):
        row[o + 14 + i] = nav_sig[i]
    o += 14 + nav_sig.size
    for i in range(3):
        row[o + i] = deficit[i]
    for i in range(funnel.size):  # funnel_relaxation, funnel_phase, funnel_events
        row[o + 3 + i] = funnel[i]
    o += 3 + funnel.size
    for i in range(2 * W):  # fdir_residual, wheel_isolated
        row[o + i] = fdir[i]


@njit(cache=True, inline="always", error_model="numpy")
def _ratio(s, rho):
    """max_i |4 s_i| / ρ and its axis."""
    ratio, worst = 0.0, 0
    for i in range(3):
        r_i = abs(4.0 * s[i]) / rho
        if r_i > ratio:
            ratio, worst = r_i, i
    return ratio, worst


@njit(cache=True, inline="always", error_model="numpy")
def _ratio_bent(s, rho, rho_a):
    """max_i |4 s_i| / (ρ + ρ_a,i): against the funnel each axis is kept in."""
    ratio = 0.0
    for i in range(3):
        ratio = max(ratio, abs(4.0 * s[i]) / (rho + rho_a[i]))
    return ratio


def _watch_t(k, t, qpos, qvel, sat_i, flags, bus, watch_f, watch_i, acc, stop_info, shared, truth, sig_log, P, W,
           n_sig):
    """True and navigated attitude errors, funnel ratios, metrics, stop rules and the log row of every satellite;
    returns how many satellites stopped at this step. The funnel the stop rule watches is the controller's: the
    error of the estimate (what the law sees); the true error against ρ is a metric."""
    n = sat_i.shape[0]
    iq_quat, iv_rot, iq_panel, iv_panel, iv_wheel, _ = _addresses(sat_i, P, W)
    _, est, ref, cmd, _, _, _, _, _, sig, nav_sig, deficit, funnel, truth_sig = _bus(bus, n, W, n_sig)
    tau_true, fdir = truth_sig[2], truth_sig[3]
    q, w = np.empty((n, 4)), np.empty((n, 3))
    pa, pr, ws = np.empty((n, P)), np.empty((n, P)), np.empty((n, W))
    read_state_into(qpos, qvel, iq_quat, iv_rot, iq_panel, iv_panel, iv_wheel, q, w, pa, pr, ws)
    rho, _ = time_signal(watch_i[W_KIND], watch_f[0:8], t)
    target = watch_f[8:11]
    do_log = watch_i[W_LOG] != 0
    s_bn, s_br, s_bt, s_hr, s_kn, phi_kn = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    stopped = 0
    if do_log:
        _log_shared(k, t, qpos, qvel, ref, rho, shared)
    for j in range(n):
        quat_to_mrp_into(q[j], s_bn)
        mrp_subtract_into(s_bn, ref[0], s_br)
        mrp_subtract_into(est[0][j], ref[0], s_hr)
        mrp_subtract_into(s_bn, est[0][j], s_kn)
        if watch_i[W_TARGET]:  # the pointing error to the end of a slew, else to the moving reference
            mrp_subtract_into(s_bn, target, s_bt)
            err_deg = principal_angle3(s_bt) / DEG
        else:
            err_deg = principal_angle3(s_br) / DEG
        know_deg = principal_angle3(s_kn) / DEG
        ratio, worst = _ratio(s_hr, rho)
        ratio_true, _ = _ratio(s_br, rho)
        if flags[j, ALIVE]:
            accumulate(acc[j], k, watch_i[W_K_AT_T], watch_i[W_K_AFTER_T], err_deg, ratio, ratio_true, know_deg,
                       tau_true[j], cmd[j], flags[j, CLIPPED] != 0, pa[j], ws[j])
            accumulate_funnel(acc[j], k, err_deg, watch_f[W_PRECISION], _ratio_bent(s_hr, rho, funnel[j, 0:3]),
                              funnel[j, 0:3], funnel[j, 6:9], deficit[j])
            for i in range(3):
                phi_kn[i] = 4.0 * s_kn[i]  # the knowledge error ≈ the rotation vector from B̂ to B (rad)
            accumulate_navigation(acc[j], k, watch_f[W_DT], phi_kn, nav_sig[j, NAV_3SIGMA : NAV_3SIGMA + 3],
                                  not math.isnan(nav_sig[j, NAV_ST_TIME]), nav_sig[j, NAV_RESETS])
            finite = math.isfinite(cmd[j, 0]) and math.isfinite(cmd[j, 1]) and math.isfinite(cmd[j, 2])
            breach = watch_i[W_STOPS] != 0 and ratio >= 1.0
            if breach or not finite:  # the funnel first: at the barrier the law itself goes non-finite
                flags[j, ALIVE] = 0
                flags[j, STOP_CODE] = BREACHED if breach else NONFINITE
                flags[j, STOP_K] = k
                stop_info[j, 0], stop_info[j, 1], stop_info[j, 2] = worst, abs(4.0 * s_hr[worst]), rho
                stopped += 1
        if do_log:
            _log_row(truth[k, j], q[j], w[j], ref, s_br, tau_true[j], cmd[j], pa[j], pr[j], ws[j], err_deg,
                     est[0][j], est[1][j], s_hr, s_kn, know_deg, nav_sig[j], deficit[j], funnel[j], fdir[j], P, W)
            for i in range(n_sig):
                sig_log[k, j, i] = sig[j, i]
    return stopped


_watch = instantiate(_watch_t)


# ----------------------------------------------------------------------------------------- the composed loop
def _estimate_t(k, t, dt, qpos, qvel, sat_i, sens_p, sens_s, noise, bus, nav_p, nav_s, guide_p, P, W, n_sig):
    """sense → navigate → guide (NAVIGATE and GUIDE are bound by :func:`compose`)."""
    views = _bus(bus, sat_i.shape[0], W, n_sig)
    meas, est, ref = views[:3]
    _sense(k, dt, qpos, qvel, sat_i, sens_p, sens_s, noise, meas, P, W)
    NAVIGATE(t, dt, meas, nav_p, nav_s, est, views[10])
    GUIDE(t, guide_p, ref)


def _command_t(k, t, dt, t_phys, h, qpos, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, bus, flags, model,
               design, ctrl_s, fdir_p, fdir_s, watch_f, watch_i, acc, stop_info, shared, truth, sig_log, P, W, n_sig):
    """detect → control → actuate → watch (CONTROL is bound by :func:`compose`); returns the satellites stopped."""
    _, est, ref, cmd, _, _, _, u_applied, _, sig, _, deficit, funnel, truth_sig = _bus(bus, sat_i.shape[0], W, n_sig)
    _, u_limit, _, spin, _, _, _, _, _ = _constants(sat_f, W)
    detect_into(t, dt, est[2], est[1], u_applied, flags[:, CLIPPED], G, spin, u_limit, fdir_p, fdir_s, G_pinv,
                truth_sig[3])
    CONTROL(t, dt, est, ref, deficit, model, design, ctrl_s, cmd, funnel, sig)
    _actuate(t_phys, h, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, flags, bus, True, P, W, n_sig)
    return _watch(k, t, qpos, qvel, sat_i, flags, bus, watch_f, watch_i, acc, stop_info, shared, truth, sig_log, P,
                  W, n_sig)


def _run_t(n_steps, dt, h, n_sub, per_step, P, W, n_sig, qpos, qvel, qfrc, ctrl, warnings, sat_i, sat_f, fault_f, G,
           G_pinv, sens_p, sens_s, noise, bus, flags, nav_p, nav_s, guide_p, model, design, ctrl_s, fdir_p, fdir_s,
           watch_f, watch_i, acc, stop_info, shared, truth, sig_log, box):
    """The loop as a compiled generator (ESTIMATE and COMMAND are bound by :func:`compose`).

    Every control step k: sense → navigate → guide → control → actuate → watch, then it yields the
    number of physics steps Python must take (``mj_step``) before it resumes; with inputs that change
    within a period (wheels' speed limits, a harmonic disturbance, torque pulses) it yields 1 and applies the inputs
    before each physics step. ``box`` holds the control step being run (for progress reports). The
    physics time advances by h per physics step, as MuJoCo's ``data.time`` does.
    """
    t_phys = 0.0
    k = 0 * n_steps  # int64 as in the loop below, not Literal[int](0): ESTIMATE compiles once, not twice
    ESTIMATE(k, 0.0, dt, qpos, qvel, sat_i, sens_p, sens_s, noise, bus, nav_p, nav_s, guide_p, P, W, n_sig)
    yield RESET  # Python sets the controller's state from the first estimate and reference
    for k in range(n_steps):
        box[BOX_K] = k
        diverged = False
        for i in range(warnings.size):
            diverged = diverged or warnings[i] != box[BOX_WARN + i]
        if diverged:
            yield DIVERGED
            return
        if k > 0 and k % noise.shape[0] == 0:
            yield REFILL  # (once every NOISE_BLOCK steps)
        t = k * dt
        if k > 0:
            ESTIMATE(k, t, dt, qpos, qvel, sat_i, sens_p, sens_s, noise, bus, nav_p, nav_s, guide_p, P, W, n_sig)
        box[BOX_STOPPED] = COMMAND(k, t, dt, t_phys, h, qpos, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, bus,
                                   flags, model, design, ctrl_s, fdir_p, fdir_s, watch_f, watch_i, acc, stop_info,
                                   shared, truth, sig_log, P, W, n_sig)
        alive = False
        for j in range(flags.shape[0]):
            alive = alive or flags[j, ALIVE] != 0
        if k == n_steps - 1 or not alive:
            return
        if per_step:
            for i in range(n_sub):
                if i > 0:
                    apply_step(t_phys, h, qvel, qfrc, ctrl, sat_i, sat_f, fault_f, G, G_pinv, flags, bus, P, W,
                               n_sig)
                yield 1
                t_phys += h
        else:
            yield n_sub
            for _ in range(n_sub):
                t_phys += h


def compose(navigation_kernel, guidance_kernel, controller_kernel):
    """The compiled loop for these kernels (compiled on first use, then loaded from numba's cache)."""
    estimate = instantiate(_estimate_t, NAVIGATE=navigation_kernel, GUIDE=guidance_kernel)
    command = instantiate(_command_t, CONTROL=controller_kernel)
    return instantiate(_run_t, ESTIMATE=estimate, COMMAND=command)


# ----------------------------------------------------------------------------------------- the loop owner
@dataclass
class LoopTiming:
    """Wall time of a run; with ``profile``, per control step: everything but MuJoCo (the compiled loop and
    Python's part), and MuJoCo's ``mj_step``, in µs."""

    wall_s: float = 0.0
    steps: int = 0
    step_us: float | None = None
    physics_us: float | None = None

    def as_dict(self, n_sat: int) -> dict:
        return {"loop_wall_s": self.wall_s, "control_steps": self.steps, "satellites": n_sat,
                "control_step_us_per_step": self.step_us, "physics_us_per_step": self.physics_us}


@dataclass
class AttitudeResult:
    """One satellite's run: status, message, metrics and (when logged) the named time series (units:
    docs/outputs.md)."""

    status: Status
    message: str
    metrics: dict
    timeseries: dict[str, np.ndarray] = field(default_factory=dict)


def _pack_satellites(A) -> tuple[np.ndarray, np.ndarray]:
    """sat_i and sat_f (see the column lists above) of a batch's :class:`sat_model.satellite.BatchArrays`."""
    sat_i = np.ascontiguousarray(np.concatenate([A.iq_quat, A.iv_rot, A.iq_panel, A.iv_panel, A.iv_wheel, A.ia_wheel],
                                                axis=1), dtype=np.int64)
    sat_f = np.ascontiguousarray(np.concatenate(
        [A.torque_limit, A.wheel_torque_limit,
         A.wheel_speed_limit, A.wheel_spin_inertia, A.dist_const, A.dist_amp, A.dist_freq[:, None], A.dist_phase,
         A.dist_pulses], axis=1),
        dtype=float)
    return sat_i, sat_f


class AttitudeLoop:
    """The loop owner: N satellites in one MuJoCo model, one navigation, guidance and controller for all.

    Parameters
    ----------
    batch : SatelliteBatch
        The true spacecraft (reset by :meth:`run` to the initial state).
    navigation, guidance, controller
        The GNC boxes (see :mod:`scenarios.attitude.navigation`, ``.guidance``, ``.control``).
    period : float
        Control period dt, s: a whole multiple of the batch's physics step.
    t_final : float
        Simulated time, s (the last control step is at round(t_final/dt)·dt).
    yardstick : TimeFunction
        The funnel the margins are measured against when the controller has none of its own.
    metrics : MetricsSetup
        T, the targets and the sizes for :func:`scenarios.attitude.metrics.finalize`.
    log : bool
        Keep the time series of every control step (False: the metrics only, as a Monte Carlo batch needs).
    keep_state : bool
        With ``log``, also keep the whole model's ``qpos`` and ``qvel`` at every control step (``AttitudeResult``
        series ``qpos``, ``qvel``), for quantities MuJoCo derives from the state (energy, momentum).
    fdir : FdirParams, optional
        The wheel-failure detector (default: on, :class:`scenarios.attitude.fdir.FdirParams`'s defaults).
    """

    def __init__(self, batch: SatelliteBatch, navigation, guidance: Guidance, controller: AttitudeController, *,
                 period: float, t_final: float, yardstick: pptc.TimeFunction, metrics: MetricsSetup, log: bool = True,
                 keep_state: bool = False, fdir: FdirParams | None = None):
        if not isinstance(controller, AttitudeController):
            raise TypeError(f"controller must follow the AttitudeController protocol, got {controller!r}")
        if controller.n_sat != batch.n:
            raise ValueError(f"the controller knows {controller.n_sat} spacecraft, the batch holds {batch.n}")
        self.batch, self.navigation, self.guidance, self.controller = batch, navigation, guidance, controller
        h = batch.timestep
        self.n_sub = round(period / h)
        if self.n_sub < 1 or abs(period / h - self.n_sub) > 1e-9:
            raise ValueError(f"period {period} must be a whole multiple of the physics step {h}")
        self.dt, self.h = float(period), float(h)
        self.n_steps = round(t_final / period) + 1
        self.funnel = controller.funnel if controller.funnel is not None else yardstick
        self.setup = metrics
        self.log = bool(log)
        self.keep_state = bool(keep_state) and self.log
        self.fdir = FdirParams() if fdir is None else fdir
        self._run = compose(type(navigation).kernel, type(guidance).kernel, type(controller).kernel)
        self.timing = LoopTiming()

    def run(self, *, initial_sigma_BN=None, initial_omega_BN_B=None, progress=None,
            profile: bool = False) -> list[AttitudeResult]:
        """Run every satellite to t_final (or until it stops); Ctrl-C ends the run with ``interrupted``.

        ``initial_sigma_BN`` and ``initial_omega_BN_B`` (N, 3) set the initial hub state (default: at rest at N);
        ``progress(t, t_final)`` is called every few hundred control steps. With ``profile`` the time spent in
        ``mj_step`` is measured apart (two clock reads per call: about 0.1 µs).
        """
        b = self.batch
        n = b.n
        b.reset(sigma_BN=np.zeros((n, 3)) if initial_sigma_BN is None else initial_sigma_BN,
                omega_BN_B=np.zeros((n, 3)) if initial_omega_BN_B is None else initial_omega_BN_B)
        buf = _Buffers(self, b.sensors.block(NOISE_BLOCK))  # zeros for a batch without sensor noise
        status, message = self._loop(buf, progress, profile)
        return [self._result(buf, j, status, message) for j in range(n)]

    def _loop(self, buf: _Buffers, progress, profile: bool) -> tuple[Status, str]:
        b = self.batch
        m, d = b.model, b.data
        gen = self._run(*buf.arguments(self))
        step = mujoco.mj_step
        t_final = (self.n_steps - 1) * self.dt
        clock = time.perf_counter
        status, message = Status.COMPLETED, ""
        wall0, physics, count = clock(), 0.0, 0
        try:
            for code in gen:
                if code > 0:
                    if profile:
                        t0 = clock()
                    if code == 1:
                        step(m, d)
                    else:
                        step(m, d, code)
                    if profile:
                        physics += clock() - t0
                elif code == RESET:
                    buf.ctrl_s[:] = self.controller.reset(0.0, buf.estimate(), self.guidance(0.0))
                elif code == REFILL and b.sensors.any:
                    buf.noise[:] = b.sensors.block(buf.noise.shape[0])
                elif code == DIVERGED:
                    status, message = Status.NON_FINITE, (
                        f"physics diverged: MuJoCo reported a bad state or acceleration by t = {d.time!r} s "
                        "(non-finite or huge values; reduce the time step or the commands)")
                count += 1
                if progress is not None and count % 256 == 0:
                    progress(int(buf.box[BOX_K]) * self.dt, t_final)
        except KeyboardInterrupt:
            t_now = int(buf.box[BOX_K]) * self.dt
            status, message = Status.INTERRUPTED, f"interrupted by the user at t = {t_now:.6g} s"
        steps = int(buf.box[BOX_K]) + 1
        wall = clock() - wall0
        self.timing = LoopTiming(wall_s=wall, steps=steps, physics_us=1e6 * physics / steps if profile else None,
                                 step_us=1e6 * (wall - physics) / steps if profile else None)
        return status, message

    def _result(self, buf: _Buffers, j: int, status: Status, message: str) -> AttitudeResult:
        code = int(buf.flags[j, STOP_CODE])
        t_stop = int(buf.flags[j, STOP_K]) * self.dt
        if code == BREACHED:
            axis, e, rho = buf.stop_info[j]
            status, message = Status.FUNNEL_BREACHED, (f"funnel breached at t = {t_stop:.6g} s on axis "
                                                       f"{'xyz'[int(axis)]}: |e| = {e / DEG:.5g}° >= rho = "
                                                       f"{rho / DEG:.5g}° (degrees of x₁ = 4σ_BR)")
        elif code == NONFINITE:
            status, message = Status.NON_FINITE, f"non-finite torque command at t = {t_stop:.6g} s"
        metrics = finalize(buf.acc[j], self.setup, _pulses_end(buf.A.dist_pulses[j], (self.n_steps - 1) * self.dt))
        metrics["timing"] = self.timing.as_dict(self.batch.n)
        if self.batch.n_wheels:
            p = self.batch.params[j]
            metrics["fdir"] = fdir_report(buf.fdir_s[j], buf.G_pinv[j], p, self.fdir, self.dt,
                                          int(buf.flags[j, STOP_K]) * self.dt if code else (self.n_steps - 1) * self.dt,
                                          [w.name for w in p.wheels])
        if status == Status.COMPLETED:
            missed = [name for name, tgt in metrics["targets"].items() if not tgt["met"]]
            message = "completed: all targets met" if not missed else f"completed; targets missed: {', '.join(missed)}"
            if metrics["funnel_relaxed_time_s"] > 0:
                message = f"{bent_funnel_message(metrics, self.setup)}; targets missed: {', '.join(missed)}"
            # a law without a funnel is only measured against the pptc funnel (a yardstick): missing it is said in
            # the message; missing the precision or the torque limit is a missed target for every law
            counted = missed if self.controller.funnel is not None else [m for m in missed if m not in YARDSTICK]
            if counted:
                status = Status.TARGET_MISSED
        series = buf.series(j, self.controller.signals) if self.log else {}
        return AttitudeResult(status=status, message=message, metrics=metrics, timeseries=series)


def _pulses_end(pulses: np.ndarray, t_final: float) -> float:
    """When the last torque pulse (rows τ (3), start, end of ``pulses`` (5M,)) that acts before t_final ends."""
    ends = [min(p[4], t_final) for p in pulses.reshape(-1, 5) if np.any(p[:3] != 0) and p[3] < t_final]
    return float(max(ends, default=0.0))


def bent_funnel_message(m: dict, setup: MetricsSetup) -> str:
    """What a run whose funnel was widened says: how long, why, and when the nominal funnel and the precision came
    back (or that they did not)."""
    if m["funnel_widened_by"].startswith("the actuator") and m["actuator_cut_from_s"] is not None:
        cause = f"torque at its limit on {m['actuator_cut_axis']} from {m['actuator_cut_from_s']:.4g} s"
    else:
        cause = f"{m['funnel_widened_by'].removeprefix('the ')} at {m['funnel_widened_at_s']:.4g} s"
    text = f"funnel widened for {m['funnel_relaxed_time_s']:.4g} s ({cause})"
    n = m["funnel_reinitialisations"]
    if n:
        text += f", {n} re-initialisation{'s' if n > 1 else ''}"
    funnel = (f"nominal funnel regained at {m['funnel_regained_at_s']:.4g} s" if m["funnel_regained_at_s"] is not None
              else f"nominal funnel not regained by the end ({m['final_funnel_relaxation_deg']:.3g}° wider)")
    prec = f"{setup.precision_deg:g}°"
    if m["recovery_time_s"] is None:
        return f"{text}; {funnel}, {prec} not regained by the end"
    if m["precision_from_s"] <= m["events_end_s"]:  # within the precision before the last cut or pulse ended
        return f"{text}; {funnel}; the true error within {prec} from {m['precision_from_s']:.4g} s on"
    return f"{text}; {funnel} and {prec} at {m['precision_from_s']:.4g} s"


class _Buffers:
    """Every array of one run, in the few flat buffers the compiled loop takes (see the column lists above)."""

    def __init__(self, loop: AttitudeLoop, noise: np.ndarray):
        b, ctrl = loop.batch, loop.controller
        A = b.arrays()
        n, self.P, self.W = b.n, b.n_panels, b.n_wheels
        self.n_sig = ctrl.signals.size
        self.A = A
        self.sat_i, self.sat_f = _pack_satellites(A)
        self.noise = noise
        sens = b.sensors
        self.sens_p = (sens.st_f, sens.schedule(loop.dt), sens.outages, sens.gyro_f, sens.bias_steps)
        self.G_pinv = A.G_pinv.copy()  # the allocation: the detector rewrites a satellite's on isolating a wheel
        self.fdir_p = loop.fdir.packed()
        self.fdir_s = fdir_state(n, self.W)
        self.sens_s = sens.initial_state()
        self.bus = np.zeros(_bus_size(n, self.W, self.n_sig))
        self.flags = np.zeros((n, 4), dtype=np.int64)
        self.flags[:, ALIVE] = 1
        self.box = np.zeros(BOX_WARN + A.warnings.size, dtype=np.int64)
        self.box[BOX_WARN:] = A.warnings
        self.nav_s = loop.navigation.initial_state(n)
        self.ctrl_s = np.zeros(ctrl.state_layout.size)
        kind, spec = loop.funnel.spec
        target = loop.guidance.target_sigma_RN
        s = loop.setup
        self.watch_f = np.concatenate([spec, np.zeros(3) if target is None else np.asarray(target, dtype=float),
                                       [s.precision_deg, loop.dt]])
        stops = ctrl.funnel is not None and ctrl.recovery is None  # a bent funnel never stops the run
        self.watch_i = np.array([kind, stops, s.k_at_T, s.k_after_T, target is not None, loop.log], dtype=np.int64)
        self.acc = new_accumulators(n)
        self.stop_info = np.zeros((n, 3))
        rows = loop.n_steps if loop.log else 0
        self.truth_layout = truth_layout(self.P, self.W)
        n_state = b.model.nq + b.model.nv if loop.keep_state else 0
        self.nq = b.model.nq
        self.shared = np.full((rows, SHARED_COLUMNS + n_state), np.nan)
        self.truth = np.full((rows, n, self.truth_layout.size), np.nan)
        self.sig_log = np.full((rows, n, self.n_sig), np.nan)

    def arguments(self, loop: AttitudeLoop) -> tuple:
        A = self.A
        model, design = loop.controller.params
        return (loop.n_steps, loop.dt, loop.h, loop.n_sub, loop.batch.applies_per_step, self.P, self.W, self.n_sig,
                A.qpos, A.qvel, A.qfrc_applied, A.ctrl, A.warnings, self.sat_i, self.sat_f, A.faults, A.G,
                self.G_pinv, self.sens_p, self.sens_s, self.noise,
                self.bus, self.flags, loop.navigation.params, self.nav_s, loop.guidance.params, model, design,
                self.ctrl_s, self.fdir_p, self.fdir_s, self.watch_f, self.watch_i, self.acc, self.stop_info,
                self.shared, self.truth, self.sig_log, self.box)

    def estimate(self) -> Estimate:
        """The navigation estimate now (views into the bus)."""
        n, W = self.flags.shape[0], self.W
        o = 9 + n * (MEAS_WIDTH + W)
        s, w, ws = (self.bus[o : o + 3 * n], self.bus[o + 3 * n : o + 6 * n], self.bus[o + 6 * n : o + (6 + W) * n])
        return Estimate(s.reshape(n, 3), w.reshape(n, 3), ws.reshape(n, W))

    def series(self, j: int, signals: pptc.StateLayout) -> dict[str, np.ndarray]:
        """Satellite j's time series, up to the last step it kept."""
        keep = int(self.acc[j, N_KEPT])
        shared = self.shared[:keep]
        s = {"t": shared[:, 0], "sigma_RN": shared[:, 1:4], "rho": np.repeat(shared[:, 4:5], 3, axis=1)}
        s.update(zip(self.truth_layout.names, self.truth_layout.unpack(self.truth[:keep, j]), strict=True))
        s.update(zip(signals.names, signals.unpack(self.sig_log[:keep, j]), strict=True))
        s["sigma_BN"] = quat_to_mrp(s["q_BN"]) if keep else np.zeros((0, 3))
        if self.shared.shape[1] > SHARED_COLUMNS:
            s["qpos"] = shared[:, SHARED_COLUMNS : SHARED_COLUMNS + self.nq]
            s["qvel"] = shared[:, SHARED_COLUMNS + self.nq :]
        return s
