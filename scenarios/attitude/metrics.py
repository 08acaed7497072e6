r"""Metrics of an attitude run, accumulated at every control step in compiled code (the table that prints them
is :mod:`scenarios.attitude.table`).

The loop calls :func:`accumulate` for every satellite and control step (the true attitude, the
navigated and true funnel ratios, the knowledge error, the torques, the panels and wheels), so a Monte
Carlo batch needs no time series at all;
:func:`finalize` turns the accumulators into the metrics of ``summary.json`` (``docs/attitude.md``,
"Metrics"). The tests compute every metric again from the logged series with numpy.

Samples are the control steps k = 0, 1, … at t_k = k·dt up to the last one kept (the step at which a
satellite stopped is kept). "After T" means t_k ≥ T − 1e-9; "at T" is the sample nearest T.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from scenarios.attitude.targets import judge

__all__ = ["MetricsSetup", "accumulate", "accumulate_funnel", "accumulate_navigation", "finalize", "new_accumulators"]

# Columns of the accumulators (N, N_ACC).
(ERR_AT_T, MAX_ERR_AFTER_T, FINAL_ERR, LAST_ABOVE_1, LAST_ABOVE_0P1, LAST_ABOVE_0P01, MIN_MARGIN, BREACHED, PEAK_TAU,
 PEAK_TAU_CMD, TAU_SQ, TV, PREV_X, PREV_Y, PREV_Z, PEAK_PANEL, RESIDUAL_PANEL, PEAK_WHEEL, PEAK_CMD_FINITE,
 CLIPPED_STEPS, N_KEPT, ERR_SQ_AFTER_T, N_AFTER_T, MAX_KNOW_AFTER_T, KNOW_SQ_AFTER_T, MIN_TRUE_MARGIN,
 CLIPPED_AFTER_T) = range(27)
# The bending funnel and the actuator's cuts (accumulate_funnel): steps with a relaxation, its largest value (rad),
# re-initialisations, the first widening (step, cause 1 = the actuator cut the command / 2 = the error at the
# trigger, axis), the last step relaxed, the relaxation at the last step (rad), the first and last step the
# actuator cut a command (and the first one's axis), the effective funnel's smallest margin, the last step above
# the precision target.
(RELAXED_STEPS, MAX_RELAX, REINITS, FIRST_WIDEN_K, FIRST_WIDEN_CAUSE, FIRST_WIDEN_AXIS, LAST_RELAXED_K, FINAL_RELAX,
 FIRST_CUT_K, FIRST_CUT_AXIS, LAST_CUT_K, MIN_EFF_MARGIN, LAST_ABOVE_PRECISION) = range(27, 40)
# The navigation (accumulate_navigation): control steps with the knowledge error within the filter's 3σ on every
# axis, steps with a filter's 3σ, the step and the largest attitude variance (3σ)² at the last star-tracker
# delivery, the variance when the last outage began, the step at which to compare with it, the worst ratio.
# Then the filter's bias resets so far and the step of the first.
(KNOW_IN_3SIGMA, KNOW_3SIGMA_STEPS, LAST_ST_K, LAST_ST_VAR, PRE_OUTAGE_VAR, OUTAGE_CHECK_K,
 WORST_OUTAGE_RATIO, BIAS_RESETS, FIRST_RESET_K) = range(40, 49)
N_ACC = 49
OUTAGE_GAP_S = 1.0  # s without a star-tracker sample that count as an outage
OUTAGE_CHECK_S = 10.0  # s after an outage at which the filter's variance is compared with its value before it
EV_SATURATED, EV_NEAR, EV_REINIT = 1, 2, 4  # the event bits of pptc.FunnelRecovery (pptc._recovery)
_LEVELS = (1.0, 0.1, 0.01)  # deg, the "time below" levels (columns LAST_ABOVE_*)
_DEG = math.pi / 180.0


def new_accumulators(n_sat: int) -> np.ndarray:
    acc = np.zeros((n_sat, N_ACC))
    acc[:, ERR_AT_T] = math.nan
    acc[:, MAX_ERR_AFTER_T] = -math.inf
    acc[:, (LAST_ABOVE_1, LAST_ABOVE_0P1, LAST_ABOVE_0P01)] = -1.0
    acc[:, MIN_MARGIN] = math.inf
    acc[:, MIN_TRUE_MARGIN] = math.inf
    acc[:, MAX_KNOW_AFTER_T] = -math.inf
    acc[:, RESIDUAL_PANEL] = -math.inf
    acc[:, (FIRST_WIDEN_K, LAST_RELAXED_K, FIRST_CUT_K, LAST_CUT_K, LAST_ABOVE_PRECISION)] = -1.0
    acc[:, MIN_EFF_MARGIN] = math.inf
    acc[:, (LAST_ST_K, OUTAGE_CHECK_K, WORST_OUTAGE_RATIO, FIRST_RESET_K)] = -1.0
    return acc


@njit(cache=True, inline="always", error_model="numpy")
def _nanmax(a, v):
    """max that keeps NaN once seen (as numpy's max over an array with a NaN)."""
    if math.isnan(a) or math.isnan(v):
        return math.nan
    return max(a, v)


@njit(cache=True, error_model="numpy")
def accumulate(acc, k, k_at_T, k_after_T, err_deg, ratio_max, ratio_true, know_deg, tau, tau_cmd, clipped,
               panel_angle, wheel_speed):
    """Add control step k of one satellite: true pointing error (deg), max_i |e_i|/ρ of the navigated error (the
    controller's funnel) and of the true error, the knowledge error (deg), the applied and commanded torques
    (3,), whether a limit cut the command, hinge angles (P,), wheel speeds (W,)."""
    if k == k_at_T:
        acc[ERR_AT_T] = err_deg
    after = k >= k_after_T
    if after:
        acc[MAX_ERR_AFTER_T] = max(acc[MAX_ERR_AFTER_T], err_deg)
        acc[ERR_SQ_AFTER_T] += err_deg * err_deg
        acc[MAX_KNOW_AFTER_T] = max(acc[MAX_KNOW_AFTER_T], know_deg)
        acc[KNOW_SQ_AFTER_T] += know_deg * know_deg
        acc[N_AFTER_T] += 1.0
    acc[MIN_TRUE_MARGIN] = min(acc[MIN_TRUE_MARGIN], 1.0 - ratio_true)
    acc[FINAL_ERR] = err_deg
    for c, level in ((LAST_ABOVE_1, 1.0), (LAST_ABOVE_0P1, 0.1), (LAST_ABOVE_0P01, 0.01)):
        if err_deg >= level:
            acc[c] = k
    acc[MIN_MARGIN] = min(acc[MIN_MARGIN], 1.0 - ratio_max)
    if ratio_max >= 1.0:
        acc[BREACHED] = 1.0
    finite = True
    sq = 0.0
    for i in range(3):
        acc[PEAK_TAU] = max(acc[PEAK_TAU], abs(tau[i]))
        acc[PEAK_TAU_CMD] = _nanmax(acc[PEAK_TAU_CMD], abs(tau_cmd[i]))
        finite = finite and math.isfinite(tau_cmd[i])
        sq += tau[i] * tau[i]
        if k > 0:
            acc[TV] += abs(tau[i] - acc[PREV_X + i])
        acc[PREV_X + i] = tau[i]
    acc[TAU_SQ] += sq
    if finite:
        for i in range(3):
            acc[PEAK_CMD_FINITE] = max(acc[PEAK_CMD_FINITE], abs(tau_cmd[i]))
        if clipped:
            acc[CLIPPED_STEPS] += 1.0
            if after:
                acc[CLIPPED_AFTER_T] += 1.0
    for i in range(panel_angle.size):
        a = abs(panel_angle[i])
        acc[PEAK_PANEL] = max(acc[PEAK_PANEL], a)
        if after:
            acc[RESIDUAL_PANEL] = max(acc[RESIDUAL_PANEL], a)
    for i in range(wheel_speed.size):
        acc[PEAK_WHEEL] = max(acc[PEAK_WHEEL], abs(wheel_speed[i]))
    acc[N_KEPT] = k + 1


@njit(cache=True, error_model="numpy")
def accumulate_funnel(acc, k, err_deg, precision_deg, ratio_eff, rho_a, events, deficit):
    """Add control step k of one satellite for the bending funnel: the true pointing error (deg) against the
    precision, max_i |e_i|/ρ_eff,i of the navigated error, the relaxation ρ_a (3,) (rad) and events (3,) of its
    controller's funnel, and the actuator's deficit (3,) (N m, 0 where nothing was cut)."""
    if err_deg > precision_deg:
        acc[LAST_ABOVE_PRECISION] = k
    acc[MIN_EFF_MARGIN] = min(acc[MIN_EFF_MARGIN], 1.0 - ratio_eff)
    worst, axis, reinit = 0.0, 0, False
    for i in range(3):
        if rho_a[i] > worst:
            worst, axis = rho_a[i], i
        reinit = reinit or (int(events[i]) & EV_REINIT) != 0
        if deficit[i] != 0.0:
            if acc[FIRST_CUT_K] < 0:
                acc[FIRST_CUT_K], acc[FIRST_CUT_AXIS] = k, i
            acc[LAST_CUT_K] = k
    if reinit:
        acc[REINITS] += 1.0
    acc[FINAL_RELAX] = worst
    if worst > 0.0:
        acc[RELAXED_STEPS] += 1.0
        acc[MAX_RELAX] = max(acc[MAX_RELAX], worst)
        acc[LAST_RELAXED_K] = k
        if acc[FIRST_WIDEN_K] < 0:
            acc[FIRST_WIDEN_K], acc[FIRST_WIDEN_AXIS] = k, axis
            acc[FIRST_WIDEN_CAUSE] = 1.0 if (int(events[axis]) & EV_SATURATED) != 0 else 2.0


@njit(cache=True, error_model="numpy")
def accumulate_navigation(acc, k, dt, knowledge_B, sigma3_B, delivered, resets):
    """Add control step k of one satellite for the navigation: the knowledge error (3,) (rad, B) against the
    filter's 3σ (3,) (rad; 0 without a filter), and whether a star-tracker sample was delivered at this step. A gap
    of more than OUTAGE_GAP_S between deliveries is an outage; OUTAGE_CHECK_S after it ends, the largest axis's
    variance at the last delivery is compared with its value at the last delivery before the outage. ``resets``:
    the filter's bias resets so far."""
    if resets > acc[BIAS_RESETS]:
        if acc[FIRST_RESET_K] < 0:
            acc[FIRST_RESET_K] = k
        acc[BIAS_RESETS] = resets
    var = 0.0
    if sigma3_B[0] > 0.0:
        inside = True
        for i in range(3):
            inside = inside and abs(knowledge_B[i]) <= sigma3_B[i]
            var = max(var, sigma3_B[i] * sigma3_B[i])
        acc[KNOW_3SIGMA_STEPS] += 1.0
        if inside:
            acc[KNOW_IN_3SIGMA] += 1.0
    if delivered and sigma3_B[0] > 0.0:
        if acc[LAST_ST_K] >= 0 and (k - acc[LAST_ST_K]) * dt > OUTAGE_GAP_S:
            acc[PRE_OUTAGE_VAR] = acc[LAST_ST_VAR]
            acc[OUTAGE_CHECK_K] = k + round(OUTAGE_CHECK_S / dt)
        acc[LAST_ST_K], acc[LAST_ST_VAR] = k, var
    if acc[OUTAGE_CHECK_K] >= 0 and k >= acc[OUTAGE_CHECK_K]:
        acc[WORST_OUTAGE_RATIO] = max(acc[WORST_OUTAGE_RATIO], acc[LAST_ST_VAR] / acc[PRE_OUTAGE_VAR])
        acc[OUTAGE_CHECK_K] = -1.0


class MetricsSetup:
    """What :func:`finalize` needs of the run: the control period, T, the sample indices at and after T, the
    targets and the actuator's size (panels, wheels)."""

    def __init__(self, dt: float, T: float, n_steps: int, precision_deg: float, margin_target: float,
                 torque_limit: float, n_panels: int, n_wheels: int):
        self.dt, self.T, self.n_steps = float(dt), float(T), int(n_steps)
        self.k_at_T = _nearest_step(self.T, self.dt, n_steps)
        self.k_after_T = _first_step_from(self.T - 1e-9, self.dt, n_steps)
        self.precision_deg, self.margin_target = float(precision_deg), float(margin_target)
        self.torque_limit = float(torque_limit)
        self.n_panels, self.n_wheels = int(n_panels), int(n_wheels)


def _nearest_step(t: float, dt: float, n_steps: int) -> int:
    """The step k in [0, n_steps) whose time k·dt is nearest t (the first of a tie)."""
    k = min(max(round(t / dt), 0), n_steps - 1)
    for c in (k - 1, k + 1):  # round() of the quotient can be one off the nearest product
        if 0 <= c < n_steps and (abs(c * dt - t) < abs(k * dt - t) or (abs(c * dt - t) == abs(k * dt - t) and c < k)):
            k = c
    return k


def _first_step_from(t: float, dt: float, n_steps: int) -> int:
    """The first step k with k·dt >= t (n_steps when none)."""
    k = min(max(math.ceil(t / dt), 0), n_steps)
    while k > 0 and (k - 1) * dt >= t:
        k -= 1
    while k < n_steps and k * dt < t:
        k += 1
    return k


def _time_below(last_above: float, n_kept: int, dt: float) -> float | None:
    """First time after which the error stays below a level (None if it never settles, or nothing was kept)."""
    if n_kept == 0 or last_above == n_kept - 1:
        return None
    return 0.0 if last_above < 0 else (int(last_above) + 1) * dt


def _num(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


def _funnel_metrics(acc: np.ndarray, setup: MetricsSetup, disturbance_end: float) -> dict:
    """The bending funnel's metrics and the recovery (docs/attitude.md, "Metrics")."""
    n, dt = int(acc[N_KEPT]), setup.dt
    relaxed = acc[RELAXED_STEPS] > 0
    cut_end = (acc[LAST_CUT_K] + 1) * dt if acc[LAST_CUT_K] >= 0 else 0.0
    events_end = max(disturbance_end, cut_end)
    whole = n == setup.n_steps  # the run reached t_final
    above = acc[LAST_ABOVE_PRECISION]
    back = None if not whole or above == n - 1 else (0.0 if above < 0 else (above + 1) * dt)
    recovery = None if back is None else max(0.0, back - max(setup.T, events_end))
    regained = (acc[LAST_RELAXED_K] + 1) * dt if relaxed and acc[FINAL_RELAX] == 0 else None
    first = {1.0: "the actuator cut the command", 2.0: "the error at the trigger"}.get(float(acc[FIRST_WIDEN_CAUSE]))
    return {
        "funnel_relaxed_time_s": float(acc[RELAXED_STEPS] * dt),
        "max_funnel_relaxation_deg": float(acc[MAX_RELAX] / _DEG),
        "funnel_reinitialisations": int(acc[REINITS]),
        "effective_funnel_margin_min": float(acc[MIN_EFF_MARGIN]) if n else None,
        "funnel_widened_at_s": float(acc[FIRST_WIDEN_K] * dt) if relaxed else None,
        "funnel_widened_by": None if not relaxed else f"{first} on {'xyz'[int(acc[FIRST_WIDEN_AXIS])]}",
        "funnel_regained_at_s": regained,
        "final_funnel_relaxation_deg": float(acc[FINAL_RELAX] / _DEG) if n else None,
        "actuator_cut_from_s": float(acc[FIRST_CUT_K] * dt) if acc[FIRST_CUT_K] >= 0 else None,
        "actuator_cut_axis": "xyz"[int(acc[FIRST_CUT_AXIS])] if acc[FIRST_CUT_K] >= 0 else None,
        "events_end_s": float(events_end),
        "precision_from_s": back,
        "recovery_time_s": recovery,
        "recovered": bool(recovery is not None and acc[FINAL_RELAX] == 0),
    }


def finalize(acc: np.ndarray, setup: MetricsSetup, disturbance_end: float = 0.0) -> dict:
    """The metrics of one satellite from its accumulators (``summary.json`` → ``metrics``); ``disturbance_end``:
    when the last torque pulse of its disturbance ended (0 without one), for the recovery time."""
    n = int(acc[N_KEPT])
    dt = setup.dt
    reached = n > 0 and (n - 1) * dt >= setup.T - 1e-9
    after = n > setup.k_after_T
    m = {
        "pointing_error_at_T_deg": float(acc[ERR_AT_T]) if reached else None,
        "max_pointing_error_after_T_deg": float(acc[MAX_ERR_AFTER_T]) if after else None,
        "final_pointing_error_deg": float(acc[FINAL_ERR]) if n else None,
        "time_below_1deg_s": _time_below(acc[LAST_ABOVE_1], n, dt),
        "time_below_0p1deg_s": _time_below(acc[LAST_ABOVE_0P1], n, dt),
        "time_below_0p01deg_s": _time_below(acc[LAST_ABOVE_0P01], n, dt),
        "rms_pointing_error_after_T_deg": math.sqrt(acc[ERR_SQ_AFTER_T] / acc[N_AFTER_T]) if after else None,
        "max_knowledge_error_after_T_deg": float(acc[MAX_KNOW_AFTER_T]) if after else None,
        "rms_knowledge_error_after_T_deg": math.sqrt(acc[KNOW_SQ_AFTER_T] / acc[N_AFTER_T]) if after else None,
        "funnel_margin_min": float(acc[MIN_MARGIN]) if n else None,
        "true_funnel_margin_min": float(acc[MIN_TRUE_MARGIN]) if n else None,
        "funnel_breached": bool(acc[BREACHED]),
        "peak_torque_Nm": float(acc[PEAK_TAU]) if n else None,
        "peak_torque_cmd_Nm": float(acc[PEAK_TAU_CMD]) if n else None,
        "torque_energy": float(acc[TAU_SQ] * dt),  # ∫‖τ‖² dt, exact for a zero-order hold
        "torque_total_variation": float(acc[TV]),
        "peak_panel_deflection_rad": float(acc[PEAK_PANEL]),
        "residual_vibration_rad": float(acc[RESIDUAL_PANEL]) if after and setup.n_panels else None,
        "peak_wheel_speed_rad_s": float(acc[PEAK_WHEEL]) if n and setup.n_wheels else None,
        "peak_commanded_torque_Nm": float(acc[PEAK_CMD_FINITE]) if n else None,
        "saturated_time_s": float(acc[CLIPPED_STEPS] * dt),
        "saturated_time_after_T_s": float(acc[CLIPPED_AFTER_T] * dt),
        "sim_time_s": (n - 1) * dt if n else 0.0,
        "knowledge_within_3sigma": (float(acc[KNOW_IN_3SIGMA] / acc[KNOW_3SIGMA_STEPS]) if acc[KNOW_3SIGMA_STEPS]
                                    else None),
        "outage_variance_ratio": float(acc[WORST_OUTAGE_RATIO]) if acc[WORST_OUTAGE_RATIO] >= 0 else None,
        "bias_resets": int(acc[BIAS_RESETS]),
        "first_bias_reset_s": float(acc[FIRST_RESET_K] * dt) if acc[FIRST_RESET_K] >= 0 else None,
    }
    if m["peak_torque_cmd_Nm"] is not None and math.isnan(m["peak_torque_cmd_Nm"]):
        m["peak_torque_cmd_Nm"] = None
    m.update(_funnel_metrics(acc, setup, disturbance_end))
    m["targets"] = judge(m, whole=n == setup.n_steps, reached_T=reached, precision_deg=setup.precision_deg,
                         margin_target=setup.margin_target, torque_limit=setup.torque_limit,
                         unsaturated=n > 0 and acc[CLIPPED_STEPS] == 0)
    return m
