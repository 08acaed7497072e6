"""A campaign's statistics: pass rates with a one-sided 95 % Clopper–Pearson lower bound, percentiles, the
failing and the worst samples, rank correlations of the drawn parameters, throughput; the printed table."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from scenarios.campaign.config import PASS_CRITERIA, MonteCarloConfig
from scenarios.tables import Column, render, wrap

__all__ = ["CONFIDENCE", "fault_lines", "fault_summary", "finished", "lower_bound", "percentile", "requirement",
           "sample_table", "sample_value", "samples_needed", "severity", "status_note", "status_table", "summarize",
           "summary_table"]

PERCENTILES = (1, 5, 50, 95, 99)
CONFIDENCE = 0.95  # of the one-sided lower bound on which a campaign's requirement is judged


# Metrics "for all t >= T" or "until t_final": a run that stopped before t_final did not show them, so it counts at
# the bad end (as an unsettled run counts for a settle time), in a campaign's summary and in a comparison alike.
WORST_IF_STOPPED: dict[str, float] = dict.fromkeys(
    ("max_pointing_error_after_T_deg", "rms_pointing_error_after_T_deg", "max_knowledge_error_after_T_deg",
     "rms_knowledge_error_after_T_deg", "time_below_1deg_s", "time_below_0p1deg_s", "time_below_0p01deg_s"), math.inf)
NEVER_IS_WORST = ("time_below_1deg_s", "time_below_0p1deg_s", "time_below_0p01deg_s")  # null: it never settled
WORST_IF_NULL = {"funnel_margin_min": -math.inf, "true_funnel_margin_min": -math.inf}  # null: no step was kept


def finished(row: dict) -> bool:
    """Whether a sample's run reached t_final (status completed or target_missed)."""
    return row["status"] in ("completed", "target_missed")


def sample_value(row: dict, key: str) -> float | None:
    """A sample's metric as every report counts it: the bad end (±inf) for a run that stopped before what the metric
    speaks of (:data:`WORST_IF_STOPPED`, :data:`WORST_IF_NULL`), else the value (None: no value, left out)."""
    v = row["metrics"].get(key)
    if key == "recovery_time_s" and "recovered" in row["metrics"]:  # an unrecovered sample: never back
        return v if row["metrics"]["recovered"] else math.inf
    if key in WORST_IF_STOPPED and (not finished(row) or (v is None and key in NEVER_IS_WORST)):
        return WORST_IF_STOPPED[key]
    if v is None and key in WORST_IF_NULL:
        return WORST_IF_NULL[key]
    return v


def percentile(x: np.ndarray, q: float) -> float | None:
    """The q-th percentile as an observed value, read on the tail's side: for q ≥ 50 the least value that at least
    q % of the samples do not exceed, below 50 the largest that at least (100 − q) % reach (p99 of 100 samples is
    the 99th smallest, p1 the 2nd smallest). An infinite value is said as inf, not as an interpolation's nan."""
    if not x.size:
        return None
    if q >= 50:
        return float(np.percentile(x, q, method="inverted_cdf"))
    return -float(np.percentile(-x, 100 - q, method="inverted_cdf"))


def _stats(values: list) -> dict:
    """n, mean, min, max and the percentiles of :data:`PERCENTILES` (:func:`percentile`) of the numbers among
    ``values``; ``inf``: how many of them are infinite (strict JSON writes those statistics as null)."""
    nums = np.array([v for v in values if isinstance(v, int | float) and not isinstance(v, bool)], dtype=float)
    out: dict[str, Any] = {"n": int(nums.size), "null": len(values) - int(nums.size),
                           "inf": int(np.isinf(nums).sum())}
    if nums.size:
        out.update(mean=float(nums.mean()), min=float(nums.min()), max=float(nums.max()))
        for p in PERCENTILES:
            out[f"p{p}"] = percentile(nums, p)
    return out


def lower_bound(passes: int, n: int, confidence: float = CONFIDENCE) -> float:
    """One-sided Clopper–Pearson lower confidence bound of a pass rate (0 for no pass; (1 − confidence)^(1/n) for
    n passes out of n)."""
    if n == 0 or passes == 0:
        return 0.0
    from scipy.stats import beta

    return float(beta.ppf(1.0 - confidence, passes, n - passes + 1))


def samples_needed(required: float, failures: int = 0, confidence: float = CONFIDENCE) -> int | None:
    """The smallest sample count n whose lower bound with n − ``failures`` passes reaches ``required``: how many
    samples show the requirement if no sample fails beyond ``failures`` (None for ``required`` >= 1, which no
    finite campaign shows).

    With no failure the bound is (1 − confidence)^(1/n), so n = ⌈ln(1 − confidence) / ln(required)⌉ (2995 for
    99.9 %); the search below starts there and uses :func:`lower_bound` itself, so the count agrees with the
    verdict to the last bit.
    """
    if required >= 1.0:
        return None
    if required <= 0.0:
        return max(failures, 1)

    def shows(n: int) -> bool:
        return lower_bound(n - failures, n, confidence) >= required

    n_min = max(failures, 1)
    n = max(n_min, math.ceil(math.log(1.0 - confidence) / math.log(required)) - 2)  # the closed form, less a margin
    if shows(n):
        while n > n_min and shows(n - 1):
            n -= 1
        return n
    lo, hi = n, 2 * n
    while not shows(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1:  # shows(hi) and not shows(lo)
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if shows(mid) else (mid, hi)
    return hi


def _rate(passes: int, n: int) -> dict:
    return {"count": passes, "of": n, "rate": passes / n if n else None, "lower_95": lower_bound(passes, n)}


def requirement(pass_rate: dict, done: int, samples: int) -> dict:
    """The campaign's verdict from its counts: met when every sample is done and the 95 % lower bound of the
    pass rate reaches the required rate (the point rate alone shows nothing: 20/20 is 100 %, and its lower bound
    86 %); with the sample counts that would show it (``samples_needed``: if no further sample fails;
    ``samples_needed_without_failure``: a campaign without any failure)."""
    passes, n, required = pass_rate["count"], pass_rate["of"], pass_rate["required"]
    return {"confidence": CONFIDENCE, "met": bool(done == samples and n > 0 and lower_bound(passes, n) >= required),
            "samples_needed": samples_needed(required, n - passes),
            "samples_needed_without_failure": samples_needed(required)}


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


def row_missed(row: dict) -> list[str]:
    """The targets a sample missed (its row's ``missed``; a row of an older pptc: from its criteria)."""
    return row["missed"] if "missed" in row else [c for c, ok in row["criteria"].items() if not ok]


def by_status(rows: list[dict]) -> dict[str, dict]:
    """Per status (how the runs ended): the samples, how many passed, and the samples that missed each target."""
    out: dict[str, dict] = {}
    for r in rows:
        s = out.setdefault(r["status"], {"samples": 0, "passed": 0, "missed": {}})
        s["samples"] += 1
        s["passed"] += bool(r["pass"])
        for name in row_missed(r):
            s["missed"][name] = s["missed"].get(name, 0) + 1
    for s in out.values():
        s["missed"] = dict(sorted(s["missed"].items(), key=lambda kv: (-kv[1], list(PASS_CRITERIA).index(kv[0])
                                                                          if kv[0] in PASS_CRITERIA else 99)))
    return out


STATUS_LEGEND = ("status: how the run ended (completed: it reached t_final and met every target it is held to; "
                 "target_missed: it reached t_final and missed one; a law without a funnel of its own is not held to "
                 "the yardstick funnel's funnel_kept and funnel_margin, which it may still miss; the others stopped "
                 "early and cannot meet a target over the whole run) · passed: it met the pass criteria, which need "
                 "not be all of its targets · missed: the samples that missed each target")


def _missed_text(s: dict, pass_criteria) -> str:
    return ", ".join(f"{name}{'*' if name in pass_criteria else ''} {k}" for name, k in s["missed"].items())


def status_table(statuses: dict[str, dict], pass_criteria: list[str] | tuple[str, ...]) -> str:
    """The statuses beside the pass criteria: per status, the samples, those that passed, and (below) the targets
    they missed (a pass criterion marked *)."""
    body = [[status, s["samples"], s["passed"]] for status, s in statuses.items()]
    notes = [f"{status} missed: {_missed_text(s, pass_criteria)}" for status, s in statuses.items() if s["missed"]]
    return render([Column("status"), Column("samples", "", "d"), Column("passed", "", "d")], body,
                  STATUS_LEGEND + f" · *: a pass criterion (pass = {' and '.join(pass_criteria)})", notes)


def status_note(statuses: dict[str, dict], pass_criteria: list[str] | tuple[str, ...]) -> str:
    """The same on one line: ``completed 12 (12 passed), target_missed 7 (4 passed; missed torque_unsaturated 7)``."""
    return ", ".join(f"{status} {s['samples']} ({s['passed']} passed"
                     + (f"; missed {_missed_text(s, pass_criteria)}" if s["missed"] else "") + ")"
                     for status, s in statuses.items())


# A consistent filter's error is within its 3σ on one axis 99.73 % of the time, on all three at once about 99.2 %:
# a share of the steps below 0.99 says the filter is too sure of itself.
KNOWLEDGE_FLOOR = 0.99
# The attitude variance 10 s after an outage more than 10 % above its value when the outage began: the filter has not
# come back yet.
VARIANCE_CEILING = 1.1


def _fdir_counts(reports: list[dict]) -> dict:
    """The wheel-failure detector over the samples that ran it (their ``metrics["fdir"]``). A sample with a wheel fault
    is detected when its faulted wheel was isolated after the fault began (none missed); a missed one counts as an
    infinite detection delay, so the p99 says so instead of being read on the detected samples only."""
    faulted = [f for f in reports if f["wheel_faults"]]
    delays = np.array([math.inf if f["missed"] or f.get("detection_delay_s") is None else f["detection_delay_s"]
                       for f in faulted], dtype=float)
    return {"samples": len(reports), "with_wheel_fault": len(faulted), "detected": int(np.isfinite(delays).sum()),
            "missed": sum(bool(f["missed"]) for f in faulted),
            # a missed wheel that was never asked for more than the threshold after its fault: no residual could show
            "missed_unasked": sum(bool(f["missed"]) and not any(m.get("asked_after_fault", True) for m in f["missed"])
                                  for f in faulted),
            "false_alarms": sum(int(f["false_alarms"]) for f in reports),
            "false_alarm_samples": sum(f["false_alarms"] > 0 for f in reports),
            "detection_delay_p50_s": percentile(delays, 50), "detection_delay_p99_s": percentile(delays, 99),
            "clipped_after_isolation": sum((f.get("clipped_after_isolation_s") or 0.0) > 0.0 for f in reports),
            "infeasible_after_isolation": sum(f.get("feasible_after") is False for f in reports)}


def fault_summary(rows: list[dict]) -> dict:
    """What the faults did over a campaign's rows (summary.json → ``faults``; comparison.json, per controller):
    ``samples_with_fault`` (a drawn fault, or a wheel fault the detector was told of), and where the rows have them:
    ``fdir`` (:func:`_fdir_counts`), ``knowledge_within_3sigma`` (n, min, ``below_0p99``: the samples below
    :data:`KNOWLEDGE_FLOOR`) and ``outage_variance_ratio`` (n, max, ``above_1p1``: above :data:`VARIANCE_CEILING`)."""
    reports = [r["metrics"]["fdir"] for r in rows if isinstance(r["metrics"].get("fdir"), dict)]
    faulted = ["fault_start_s" in r.get("params", {}) or bool((r["metrics"].get("fdir") or {}).get("wheel_faults"))
               for r in rows]
    out: dict[str, Any] = {"samples_with_fault": sum(faulted)}
    if reports:
        out["fdir"] = _fdir_counts(reports)
    know = [v for r in rows if (v := sample_value(r, "knowledge_within_3sigma")) is not None]
    if know:
        out["knowledge_within_3sigma"] = {"n": len(know), "min": min(know),
                                          "below_0p99": sum(v < KNOWLEDGE_FLOOR for v in know)}
    ratio = [v for r in rows if (v := sample_value(r, "outage_variance_ratio")) is not None]
    if ratio:
        out["outage_variance_ratio"] = {"n": len(ratio), "max": max(ratio),
                                        "above_1p1": sum(v > VARIANCE_CEILING for v in ratio)}
    return out


def _seconds(value: float | None) -> str:
    """A detection delay of summary.json (of samples with a wheel fault): null is a missed sample's infinity."""
    return "inf" if value is None or math.isinf(value) else f"{value:.3g} s"


def _samples(k: int) -> str:
    return f"{k} sample{'' if k == 1 else 's'}"


def fault_lines(faults: dict) -> list[str]:
    """The faults' statistics in short phrases (a campaign's summary prints one per line, a comparison's note joins
    them); none for a campaign without faults, whose filter and detector have nothing to show."""
    fd, know, ratio = faults.get("fdir"), faults.get("knowledge_within_3sigma"), faults.get("outage_variance_ratio")
    if not (faults.get("samples_with_fault") or ratio or (fd and fd["false_alarms"])):
        return []
    lines = []
    if fd and (fd["with_wheel_fault"] or fd["false_alarms"]):
        alarms = f" ({_samples(fd['false_alarm_samples'])})" if fd["false_alarms"] else ""
        unasked = (f" ({fd['missed_unasked']} never asked for more than the threshold after the fault)"
                   if fd.get("missed_unasked") else "")
        text = (f"wheel faults {fd['with_wheel_fault']}: detected {fd['detected']}, missed {fd['missed']}{unasked}, "
                f"false alarms {fd['false_alarms']}{alarms}")
        if fd["with_wheel_fault"]:
            text += (f"; delay p50 {_seconds(fd['detection_delay_p50_s'])}, "
                     f"p99 {_seconds(fd['detection_delay_p99_s'])}")
        lines.append(text + f"; cut after isolation {fd['clipped_after_isolation']}, infeasible after it "
                            f"{fd['infeasible_after_isolation']}")
    if know:
        lines.append(f"knowledge within 3σ: min {know['min']:.4g}, {_samples(know['below_0p99'])} below "
                     f"{KNOWLEDGE_FLOOR:g}")
    if ratio:
        lines.append(f"outage variance ratio 10 s after: max {ratio['max']:.3g}, {_samples(ratio['above_1p1'])} above "
                     f"{VARIANCE_CEILING:g}")
    return lines


def summarize(campaign: MonteCarloConfig, rows: dict[int, dict], base: dict) -> dict:
    """The campaign's summary from its rows (samples beyond ``campaign.samples`` are left out)."""
    chosen = [rows[i] for i in sorted(rows) if i < campaign.samples]
    n = len(chosen)
    passes = sum(r["pass"] for r in chosen)
    statuses: dict[str, int] = {}
    for r in chosen:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    metric_names = sorted({k for r in chosen for k, v in r["metrics"].items() if not isinstance(v, str | dict)})
    param_names = sorted({k for r in chosen for k in r["params"]})
    overall = _rate(passes, n) | {"required": campaign.required_pass_rate}
    overall |= requirement(overall, n, campaign.samples)
    ranked = sorted(chosen, key=severity)
    summary = dict(base)
    summary.update(
        done=n,
        pass_criteria={c: PASS_CRITERIA[c] for c in campaign.pass_criteria},
        pass_rate=overall,
        criteria={c: _rate(sum(r["criteria"][c] for r in chosen), n) for c in PASS_CRITERIA},
        statuses=statuses,
        by_status=by_status(chosen),
        bending=_bending(chosen),
        faults=fault_summary(chosen),
        metrics={k: _stats([sample_value(r, k) for r in chosen]) for k in metric_names},
        parameters_drawn={k: _stats([r["params"].get(k) for r in chosen]) for k in param_names},
        failures=[_brief(r) for r in ranked if not r["pass"]],
        worst=[_brief(r) for r in ranked[:campaign.worst_count]],
        sensitivity=_sensitivity(chosen, param_names),
        throughput=_throughput(campaign, chosen, base.get("wall_time_s")),
    )
    return summary


def _bending(rows: list[dict]) -> dict:
    """How many samples the feasibility check found infeasible before they ran, whose funnel bent, and recovered."""
    n = len(rows)
    recovered = sum(bool(r["metrics"].get("recovered")) for r in rows)
    return {"infeasible": sum(r["metrics"].get("feasible") is False for r in rows),
            "funnel_bent": sum((r["metrics"].get("funnel_relaxed_time_s") or 0.0) > 0.0 for r in rows),
            "recovered": _rate(recovered, n)}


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


# ----------------------------------------------------------------------------------------- the printed tables
RATE_LEGEND = ("passed: samples that meet the criterion (pass: all of the pass criteria; each criterion is one of "
               "the run's targets, as summary.json → metrics → targets judges it) · missed: those that do not · "
               "rate: passed / of · lower 95 %: one-sided 95 % Clopper–Pearson lower confidence bound of the rate; "
               "the requirement is judged on it")
METRIC_ROWS = (  # (summary.json key, label, unit, the worst is the smallest)
    ("funnel_margin_min", "funnel margin", "-", True),
    ("true_funnel_margin_min", "true funnel margin", "-", True),
    ("pointing_error_at_T_deg", "err@T", "deg", False),
    ("max_pointing_error_after_T_deg", "max err>T", "deg", False),
    ("max_knowledge_error_after_T_deg", "know>T", "deg", False),
    ("peak_commanded_torque_Nm", "peak τ cmd", "N m", False),
    ("saturated_time_s", "saturated", "s", False),
    ("torque_total_variation", "TV(τ)", "N m", False),
    ("residual_vibration_rad", "resid", "rad", False),
    ("funnel_relaxed_time_s", "funnel bent", "s", False),
    ("max_funnel_relaxation_deg", "max bend", "deg", False),
    ("recovery_time_s", "recovery", "s", False),
)
METRIC_LEGEND = ("p1, p50, p99: percentiles over the samples · worst: the smallest margin, the largest of the others "
                 "· funnel margin: smallest 1 − max_i |e_i|/ρ_i, e the navigated error (true: the true error) · "
                 "err@T: pointing error at T · max err>T, know>T: largest true pointing and knowledge errors after T "
                 "(inf: a run that stopped before t_final) "
                 "· peak τ cmd: largest commanded torque component · saturated: time at the torque limit · TV(τ): "
                 "total variation of the torque · resid: largest panel deflection after T · funnel bent: time the "
                 "funnel was wider than the nominal one, max bend: by how much at most (degrees of x₁) · recovery: "
                 "from the end of the last cut of the command or torque pulse (or T) until the error stays within the "
                 "precision (inf: not recovered)")


def percents(*rates: float) -> list[str]:
    """Rates as percentages with the fewest decimals (at least 2) that keep different rates apart and show no rate
    below 1 as 100 %: 99.8999 % is not printed as the 99.90 % it fails to reach."""
    for d in range(2, 12):
        texts = [f"{100 * r:.{d}f}" for r in rates]
        apart = all((a == b) == (x == y) for a, x in zip(texts, rates, strict=True)
                    for b, y in zip(texts, rates, strict=True))
        if apart and all(r == 1.0 or float(t) < 100.0 for t, r in zip(texts, rates, strict=True)):
            break
    return [f"{t} %" for t in texts]


def verdict(summary: dict) -> str:
    """The requirement's verdict in words, computed from the pass counts (a summary written by an older pptc, which
    judged the point rate, is judged again here)."""
    pr = summary["pass_rate"]
    passes, n, required = pr["count"], pr["of"], pr["required"]
    verdict_ = requirement(pr, summary["done"], summary["samples"])
    lower = lower_bound(passes, n)
    rate_t, lower_t, req_t = percents(passes / n if n else 0.0, lower, required)
    if n == 0:
        return "requirement: not judged: no sample done"
    if summary["done"] < summary["samples"]:
        return (f"requirement: not judged: {summary['done']} of {summary['samples']} samples done (rerun the same "
                "command to resume)")
    if verdict_["met"]:
        return f"requirement: MET ({passes}/{n} passed; 95 % lower bound {lower_t} >= required {req_t})"
    head = f"requirement: NOT MET ({passes}/{n} passed; 95 % lower bound {lower_t} < required {req_t})"
    need, need0 = verdict_["samples_needed"], verdict_["samples_needed_without_failure"]
    if need is None:
        return head + f"\n  no finite campaign shows a required rate of {req_t}"
    failures = n - passes
    if passes / n < required:
        why = f"the pass rate itself ({rate_t}) is below it"
    else:
        why = f"too few samples: {n} passes out of {n} cannot show more than {lower_t}" if not failures else \
            f"too few samples for {failures} failure{'s' if failures > 1 else ''}"
    more = f"{need0} samples without a failure would show it" if not failures else \
        f"{need} samples in all would show it if none of the others failed ({need0} without any failure)"
    why = f"{why}; {more} (--samples {need} extends this campaign, keeping the {n} done)"
    return "\n".join([head, wrap("  " + why, indent="")])


def summary_table(summary: dict) -> str:
    """What a campaign prints at its end (and ``pptc show``): the counts, the pass rates with their lower bounds and
    the verdict, the metrics' percentiles, the failing samples, the compute."""
    statuses = ", ".join(f"{k} {v}" for k, v in summary["statuses"].items()) or "none"
    required = percents(summary["pass_rate"]["required"])[0]
    bend = summary.get("bending", {})
    bent = (f"   infeasible before the run: {bend['infeasible']}   funnel bent: {bend['funnel_bent']}   recovered: "
            f"{bend['recovered']['count']}") if bend else ""
    grouped = summary.get("by_status")  # a summary of an older pptc has the counts only
    statuses = "" if grouped else f"   statuses: {statuses}"
    lines = [wrap(f"samples: {summary['done']} of {summary['samples']} done{statuses}{bent}"),
             wrap(f"pass = {' and '.join(summary['pass_criteria'])}; required: pass rate >= {required}, shown by its "
                  "95 % lower bound")]
    rates = [("pass", summary["pass_rate"]), *summary["criteria"].items()]
    body = []
    for name, r in rates:
        rate_t, lower_t = percents(r["rate"] or 0.0, r["lower_95"]) if r["of"] else ("-", "-")
        body.append([name, r["count"], r["of"] - r["count"], r["of"], rate_t.removesuffix(" %"),
                     lower_t.removesuffix(" %")])
    lines.append(render([Column("criterion"), Column("passed", "samples"), Column("missed", "samples"),
                         Column("of", "samples"), Column("rate", "%"), Column("lower 95 %", "%")], body, RATE_LEGEND))
    lines.append(verdict(summary))
    if grouped:
        lines.append(status_table(grouped, list(summary["pass_criteria"])))
    body = []
    for key, label, unit, low_is_bad in METRIC_ROWS:
        s = summary["metrics"].get(key, {})
        if s.get("n"):
            shown = [_stat(s, k, low_is_bad) for k in ("p1", "p50", "p99", "min" if low_is_bad else "max")]
            body.append([label, f"[{unit}]", *shown])
    if body:
        lines.append(render([Column("metric"), Column("unit"), *(Column(c, "", ".4g") for c in ("p1", "p50", "p99",
                                                                                                "worst"))],
                            body, METRIC_LEGEND))
    lines += [wrap(line) for line in fault_lines(summary.get("faults", {}))]
    lines += _failures(summary["failures"])
    t = summary["throughput"]
    if t["compute_s_per_sample"] is not None:
        lines.append(f"compute: {t['compute_s_per_sample']:.3f} s per sample, "
                     f"{t['us_per_satellite_physics_step']:.2f} µs per satellite-physics-step")
    return "\n".join(lines)


def _stat(s: dict, key: str, low_is_bad: bool) -> float | None:
    """A statistic of summary.json → metrics: a null among samples of which some are infinite is the bad end."""
    v = s.get(key)
    return (-math.inf if low_is_bad else math.inf) if v is None and s.get("inf") else v


def _failures(failures: list[dict]) -> list[str]:
    lines = [wrap(f"FAILED sample {f['index']}: {', '.join(f['failed_criteria']) or 'no criterion failed'} "
                  f"({f['status']}: {f['message']})") for f in failures[:20]]
    if len(failures) > 20:
        lines.append(f"... and {len(failures) - 20} more failing samples in summary.json")
    return lines


def sample_table(row: dict, label: str = "sample") -> str:
    """One sample (``--only``, ``pptc show`` of a sample's or the worst sample's folder): its verdict, its attitude
    table, its drawn parameters."""
    from scenarios.attitude.table import attitude_table

    criteria = ", ".join(f"{c} {'yes' if ok else 'no'}" for c, ok in row["criteria"].items())
    lines = [wrap(f"{label} {row['index']}: {'PASS' if row['pass'] else 'FAIL'}   status: {row['status']} "
                  f"({row['message']})"), wrap(f"criteria: {criteria}"),
             attitude_table({f"{label} {row['index']}": row["metrics"]}, label=label)]
    params = sorted(row["params"].items())
    if params:
        lines.append(render([Column("drawn parameter"), Column("value", "", ".6g")], [list(p) for p in params],
                            "the unit is the name's last part (kgm2: kg m², Nm_rad: N m/rad, Nms_rad: N m s/rad, "
                            "rad_s: rad/s, deg: degrees, deg_h: deg/h, s: seconds; no unit part: dimensionless)"))
    return "\n".join(lines)
