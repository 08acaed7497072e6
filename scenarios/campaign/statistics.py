"""A campaign's statistics: pass rates with a one-sided 95 % Clopper–Pearson lower bound, percentiles, the
failing and the worst samples, rank correlations of the drawn parameters, throughput; the printed table."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from scenarios.campaign.config import PASS_CRITERIA, MonteCarloConfig

__all__ = ["severity", "summarize", "summary_table"]

PERCENTILES = (1, 5, 50, 95, 99)


def _stats(values: list) -> dict:
    nums = np.array([v for v in values if v is not None and not isinstance(v, bool)], dtype=float)
    out: dict[str, Any] = {"n": int(nums.size), "null": len(values) - int(nums.size)}
    if nums.size:
        out.update(mean=float(nums.mean()), min=float(nums.min()), max=float(nums.max()))
        for p, v in zip(PERCENTILES, np.percentile(nums, PERCENTILES), strict=True):
            out[f"p{p}"] = float(v)
    return out


def _lower_bound(passes: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper–Pearson lower confidence bound of a pass rate."""
    if n == 0 or passes == 0:
        return 0.0
    from scipy.stats import beta

    return float(beta.ppf(1.0 - confidence, passes, n - passes + 1))


def _rate(passes: int, n: int) -> dict:
    return {"count": passes, "of": n, "rate": passes / n if n else None, "lower_95": _lower_bound(passes, n)}


def severity(row: dict) -> tuple:
    """Sort key, worst first: failing samples, then the smallest funnel margin, then the largest error after T."""
    m = row["metrics"]
    margin = m.get("funnel_margin_min")
    err = m.get("max_pointing_error_after_T_deg")
    return (row["pass"], -math.inf if margin is None else margin, -(math.inf if err is None else err), row["index"])


def _brief(row: dict) -> dict:
    failed = [c for c, ok in row["criteria"].items() if not ok]
    keys = ("funnel_margin_min", "pointing_error_at_T_deg", "max_pointing_error_after_T_deg",
            "max_knowledge_error_after_T_deg", "peak_commanded_torque_Nm", "saturated_time_s", "residual_vibration_rad")
    return {"index": row["index"], "pass": row["pass"], "status": row["status"], "message": row["message"],
            "failed_criteria": failed, "metrics": {k: row["metrics"].get(k) for k in keys}, "params": row["params"]}


def summarize(campaign: MonteCarloConfig, rows: dict[int, dict], base: dict) -> dict:
    """The campaign's summary from its rows (samples beyond ``campaign.samples`` are left out)."""
    chosen = [rows[i] for i in sorted(rows) if i < campaign.samples]
    n = len(chosen)
    passes = sum(r["pass"] for r in chosen)
    statuses: dict[str, int] = {}
    for r in chosen:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    metric_names = sorted({k for r in chosen for k in r["metrics"]})
    param_names = sorted({k for r in chosen for k in r["params"]})
    overall = _rate(passes, n) | {"required": campaign.required_pass_rate,
                                  "met": n == campaign.samples and n > 0
                                  and passes / n >= campaign.required_pass_rate}
    ranked = sorted(chosen, key=severity)
    summary = dict(base)
    summary.update(
        done=n,
        pass_criteria={c: PASS_CRITERIA[c] for c in campaign.pass_criteria},
        pass_rate=overall,
        criteria={c: _rate(sum(r["criteria"][c] for r in chosen), n) for c in PASS_CRITERIA},
        statuses=statuses,
        metrics={k: _stats([r["metrics"].get(k) for r in chosen]) for k in metric_names},
        parameters_drawn={k: _stats([r["params"].get(k) for r in chosen]) for k in param_names},
        failures=[_brief(r) for r in ranked if not r["pass"]],
        worst=[_brief(r) for r in ranked[:campaign.worst_count]],
        sensitivity=_sensitivity(chosen, param_names),
        throughput=_throughput(campaign, chosen, base.get("wall_time_s")),
    )
    return summary


def _sensitivity(rows: list[dict], param_names: list[str]) -> dict:
    """Spearman rank correlation of each drawn parameter with the funnel margin and the error after T."""
    if len(rows) < 3:
        return {}
    from scipy.stats import spearmanr

    out = {}
    for target in ("funnel_margin_min", "max_pointing_error_after_T_deg"):
        y = np.array([r["metrics"].get(target) for r in rows], dtype=float)
        ok = np.isfinite(y)
        corr = {}
        for p in param_names:
            if p == "sensor_noise_seed":
                continue
            x = np.array([r["params"][p] for r in rows], dtype=float)
            if ok.sum() >= 3 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
                corr[p] = float(spearmanr(x[ok], y[ok]).statistic)
        out[target] = dict(sorted(corr.items(), key=lambda kv: -abs(kv[1])))
    return out


def _throughput(campaign: MonteCarloConfig, rows: list[dict], wall: float | None) -> dict:
    cfg = campaign.scenario
    # batch wall time per sample, summed: the compute spent (independent of the number of workers)
    compute = sum(r["timing"]["batch_wall_s"] / r["timing"]["batch_size"] for r in rows)
    steps = sum((r["metrics"].get("sim_time_s") or 0.0) / cfg.physics.timestep for r in rows)
    return {"compute_s": compute, "compute_s_per_sample": compute / len(rows) if rows else None,
            "us_per_satellite_physics_step": 1e6 * compute / steps if steps else None,
            "wall_time_s_this_invocation": wall}


def summary_table(summary: dict) -> str:
    """The few lines printed at the end of a campaign."""
    pr = summary["pass_rate"]
    lines = [f"samples done: {summary['done']} of {summary['samples']}   statuses: {summary['statuses']}"]
    rate = "-" if pr["rate"] is None else f"{100 * pr['rate']:.2f} %"
    lines.append(f"pass ({' and '.join(summary['pass_criteria'])}): {pr['count']}/{pr['of']} = {rate}"
                 f"  (95 % lower bound {100 * pr['lower_95']:.2f} %, required {100 * pr['required']:.2f} %)")
    for c, r in summary["criteria"].items():
        lines.append(f"  {c:<20} {r['count']:>6}/{r['of']}")
    lines.append(f"{'metric':<34} {'p1':>10} {'p50':>10} {'p99':>10} {'worst':>10}")
    for k, low_is_bad in (("funnel_margin_min", True), ("true_funnel_margin_min", True),
                          ("pointing_error_at_T_deg", False), ("max_pointing_error_after_T_deg", False),
                          ("max_knowledge_error_after_T_deg", False), ("peak_commanded_torque_Nm", False),
                          ("torque_total_variation", False), ("residual_vibration_rad", False)):
        s = summary["metrics"].get(k, {})
        if s.get("n"):
            worst = s["min"] if low_is_bad else s["max"]
            lines.append(f"{k:<34} {s['p1']:>10.4g} {s['p50']:>10.4g} {s['p99']:>10.4g} {worst:>10.4g}")
    for f in summary["failures"][:20]:
        lines.append(f"FAILED sample {f['index']}: {', '.join(f['failed_criteria'])} ({f['status']}: {f['message']})")
    if len(summary["failures"]) > 20:
        lines.append(f"... and {len(summary['failures']) - 20} more failing samples in summary.json")
    t = summary["throughput"]
    if t["compute_s_per_sample"] is not None:
        lines.append(f"compute: {t['compute_s_per_sample']:.3f} s per sample, "
                     f"{t['us_per_satellite_physics_step']:.2f} us per satellite-physics-step")
    return "\n".join(lines)
