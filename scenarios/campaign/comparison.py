"""A comparison campaign (``pptc compare NAME --samples N --stress FAMILY``): every attitude controller over the
same dispersed samples, one table (docs/comparison.md).

Each controller runs the same campaign (same scenario, stress family, seed and samples: sample i of seed S is
drawn from ``SeedSequence(S, spawn_key=(i, group))`` whatever the controller) into its own campaign folder
``DIR/CONTROLLER/`` (config.toml, the append-only samples.jsonl, summary.json), so a comparison resumes like a
campaign. ``DIR/comparison.json`` holds what the table shows, per controller, computed from the rows:

* the pass rate with its one-sided 95 % Clopper–Pearson lower bound;
* the navigated funnel margin (the one the funnel laws keep) at its worst and at p1, and the true one at its worst;
* the true pointing error after T at p99 and at its worst; the time to stay below the precision at p50 and p99;
* the applied peak torque (p50, worst), the largest commanded one, the fraction of the run at the torque limit
  (mean, worst), the torque's total variation (p50, p99);
* the recovery: the samples ``recovered`` (back within the precision by the end, with the funnel law's own funnel
  nominal again) with its 95 % lower bound, the recovery time at p99 (an unrecovered sample counts as infinite),
  the samples whose funnel had to bend, and those the feasibility check found infeasible before they ran.
* the faults (``faults``, :func:`~scenarios.campaign.statistics.fault_summary`): the wheel-failure detector's
  detections, misses, false alarms and delays, the filter's consistency (``knowledge_within_3sigma``) and its
  variance after a star-tracker outage.

A sample whose run stopped before its end (a funnel law stops at its breach: the barrier has no value outside
the funnel, so the law has no output to go on with; or the state went non-finite) counts as an infinite error
after T and an infinite settle time, so a percentile over it says so instead of being computed over the
survivors only. comparison.json is strict JSON, so an infinite value is written there as null (the table shows
it as inf).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pptc.status import Status
from scenarios.campaign.config import CAMPAIGN_TYPES, CampaignError, MonteCarloConfig, resolve_campaign
from scenarios.campaign.folder import check_campaign, check_folder, read_rows, run_campaign
from scenarios.campaign.statistics import (
    by_status,
    fault_lines,
    fault_summary,
    finished,
    lower_bound,
    percentile,
    percents,
    sample_value,
    status_note,
)
from scenarios.config import ConfigError
from scenarios.runfolder import atomic_write_bytes, jsonable
from scenarios.signals import INTERRUPTS
from scenarios.tables import Column, render, wrap

__all__ = ["CONTROLLERS", "STRESS_DIR", "VERDICT_METRICS", "ComparisonPlan", "check_resume", "comparison_table",
           "families", "family_file", "plan_comparison", "run_comparison", "summarize_comparison", "verdicts"]

STRESS_DIR = Path(__file__).resolve().parents[1] / "configs" / "stress"
CONTROLLERS = ("pptc", "mrp-feedback", "dsc", "ppc-exp")  # the attitude controllers, in the table's order
KIND = "compare-montecarlo"
FILE = "comparison.json"


def families() -> list[str]:
    """The stress families: the files of ``scenarios/configs/stress`` (``FAMILY.toml``, or ``FAMILY-NAME.toml``
    for a family whose values depend on the scenario NAME)."""
    names = set()
    for path in STRESS_DIR.glob("*.toml"):
        stem = path.stem
        for scenario in CAMPAIGN_TYPES:
            if stem.endswith(f"-{scenario}"):
                stem = stem.removesuffix(f"-{scenario}")
                break
        names.add(stem)
    return sorted(names)


def family_file(family: str, name: str) -> Path:
    """The campaign file of stress family ``family`` on scenario ``name`` (ConfigError naming what exists)."""
    known = families()
    if family not in known:  # (also keeps a path such as ../slew from reaching the file system)
        raise ConfigError(f"--stress {family!r} is not a stress family; available: {', '.join(known)}")
    for path in (STRESS_DIR / f"{family}-{name}.toml", STRESS_DIR / f"{family}.toml"):
        if path.is_file():
            return path
    have = sorted(p.stem.removeprefix(f"{family}-") for p in STRESS_DIR.glob(f"{family}-*.toml"))
    raise ConfigError(f"--stress {family!r} has no file for scenario {name!r} (it has one for: {', '.join(have)})")


@dataclass(frozen=True)
class ComparisonPlan:
    """What a comparison runs: one campaign per controller (identical but for ``scenario.controller.kind``), and
    the controllers whose checks refused the campaign, with why."""

    name: str
    family: str  # the stress family, or "file" for a --config campaign file
    source: str  # the campaign file the campaigns were read from
    campaigns: dict[str, MonteCarloConfig]
    refused: dict[str, str]

    @property
    def samples(self) -> int:
        return next(iter(self.campaigns.values())).samples

    @property
    def seed(self) -> int:
        return next(iter(self.campaigns.values())).seed


def plan_comparison(name: str, family: str | None, config_file: str | None, overrides: list[str],
                    samples: int | None, seed: int | None, *, workers: int = 1, batch: int = 50) -> ComparisonPlan:
    """Resolve and check every controller's campaign before anything is written (ConfigError: bad input for every
    controller; a controller whose own checks refuse it is listed in ``refused``)."""
    if family is not None and config_file is not None:
        raise ConfigError("--stress and --config both name the campaign: give one of them")
    for item in overrides:
        if item.split("=", 1)[0].strip() == "scenario.controller.kind":
            raise ConfigError(f"--set {item!r}: a comparison runs every controller ({', '.join(CONTROLLERS)}); the "
                              "kind is not a --set here (one controller's campaign: pptc montecarlo NAME)")
    source = Path(config_file) if config_file is not None else family_file(family or "nominal", name)
    campaigns, refused = {}, {}
    for kind in CONTROLLERS:
        try:
            c = resolve_campaign(name, str(source), [f'scenario.controller.kind="{kind}"', *overrides], samples, seed)
            check_campaign(c, workers=workers, batch=batch)
        except (CampaignError, ConfigError) as exc:  # a controller's own check (its funnel, its design rule)
            refused[kind] = str(exc)
            continue
        campaigns[kind] = c
    if not campaigns:
        reasons = set(refused.values())
        if len(reasons) == 1:  # the same for every controller: the input itself
            raise ConfigError(reasons.pop())
        raise ConfigError("every controller refuses this campaign: "
                          + "; ".join(f"{k}: {m}" for k, m in refused.items()))
    return ComparisonPlan(name, "file" if config_file is not None else family or "nominal", str(source), campaigns,
                          refused)


def _identity(plan: ComparisonPlan) -> dict:
    return {"kind": KIND, "scenario": plan.name, "family": plan.family, "seed": plan.seed,
            "controllers": list(plan.campaigns), "refused": plan.refused}


def check_resume(plan: ComparisonPlan, out: Path) -> None:
    """Refuse a folder holding another comparison, or a controller folder holding another campaign, before any
    controller runs (a mismatch found after the first controller had run would leave a mixed comparison)."""
    path = out / FILE
    if path.exists():
        try:
            held = json.loads(path.read_bytes())
        except (OSError, ValueError):
            raise CampaignError(f"{path} cannot be read; use another --out, or --force to start afresh") from None
        mine = _identity(plan)
        diff = [k for k in mine if k != "refused" and held.get(k) != mine[k]]
        if diff:
            shown = "; ".join(f"{k}: {held.get(k)!r} there, {mine[k]!r} here" for k in diff)
            raise CampaignError(f"{out} holds another comparison ({shown}); rerun the same command to resume, or use "
                                "another --out")
    for kind, c in plan.campaigns.items():
        check_folder(plan.name, c, out / kind)


def _write(out: Path, comparison: dict) -> None:
    with INTERRUPTS.held(reraise=False):
        atomic_write_bytes(out / FILE, (json.dumps(jsonable(comparison), indent=2) + "\n").encode())


def run_comparison(plan: ComparisonPlan, out: Path, *, workers: int = 1, batch: int = 50,
                   say: Callable[[str], None] | None = None, command: str = "", progress: bool = False) -> dict:
    """Run (or resume) every controller's campaign into ``out/CONTROLLER`` and write ``out/comparison.json``;
    returns the comparison (also on disk). An interrupt stops after the running controller's last whole batch.
    ``progress``: each campaign's progress and compile notice on stderr (:func:`run_campaign`)."""
    say = say or (lambda text: None)
    check_resume(plan, out)
    out.mkdir(parents=True, exist_ok=True)
    base = _identity(plan) | {"source": plan.source, "samples": plan.samples, "command": command}
    _write(out, base | {"status": Status.RUNNING, "message": "the comparison started and has not finished",
                        "controllers_done": [], "metrics": {}})
    statuses = _run_each(plan, out, workers, batch, say, command, progress)
    done = all(statuses.get(k) == Status.COMPLETED for k in plan.campaigns)
    status = Status.COMPLETED if done else Status.INTERRUPTED
    message = (f"every controller ran all {plan.samples} samples" if done else
               f"interrupted by {INTERRUPTS.name or 'the user'}; rerun the same command to resume")
    comparison = base | {"status": status, "message": message, "controllers_done": [k for k, st in statuses.items()
                                                                                      if st == Status.COMPLETED]}
    with INTERRUPTS.held(reraise=False):  # the final comparison is always written, from the rows themselves
        comparison |= summarize_comparison(plan, out)
        comparison["table"] = comparison_table(comparison)
        _write(out, comparison)
    return comparison


def _run_each(plan: ComparisonPlan, out: Path, workers: int, batch: int, say: Callable[[str], None],
              command: str, progress: bool = False) -> dict[str, str]:
    """Each controller's campaign in turn; their statuses (an interrupt, inside a campaign's batches or between
    them, ends the loop: what is in the rows is kept)."""
    statuses: dict[str, str] = {}
    try:
        for kind, campaign in plan.campaigns.items():
            say(f"{kind}: {plan.name}, stress {plan.family}, {plan.samples} samples")
            s = run_campaign(plan.name, campaign, out / kind, workers=workers, batch=batch, command=command,
                             say=lambda text, k=kind: say(f"  {k} {text}"), checked=True, progress=progress,
                             label=f"  {kind}")
            statuses[kind] = s["status"]
            if s["status"] == Status.INTERRUPTED or INTERRUPTS.received is not None:
                break
    except KeyboardInterrupt:
        pass  # outside a campaign's batches (its config or first summary being written): the rows say the rest
    return statuses


# ----------------------------------------------------------------------------------------- statistics
def _values(rows: list[dict], key: str, fill: float = math.inf) -> np.ndarray:
    """A metric of every sample as every report counts it (:func:`~scenarios.campaign.statistics.sample_value`: the
    bad end for a run that stopped before what the metric speaks of); one still missing as ``fill``."""
    values = [sample_value(r, key) for r in rows]
    return np.array([fill if v is None else float(v) for v in values], dtype=float)


def _controller_stats(rows: list[dict]) -> dict[str, Any]:
    n = len(rows)
    passes = sum(r["pass"] for r in rows)
    margin, true_margin = _values(rows, "funnel_margin_min", -math.inf), _values(rows, "true_funnel_margin_min",
                                                                                 -math.inf)
    ran = [finished(r) for r in rows]  # reached the end time (completed or target_missed)
    err, settle = _values(rows, "max_pointing_error_after_T_deg"), _values(rows, "time_below_0p01deg_s")
    peak, tv = _values(rows, "peak_torque_Nm"), _values(rows, "torque_total_variation")
    cmd, recovery = _values(rows, "peak_commanded_torque_Nm"), _values(rows, "recovery_time_s")
    at_limit = np.array([(r["metrics"].get("saturated_time_s") or 0.0) / t if (t := r["metrics"].get("sim_time_s"))
                         else 0.0 for r in rows], dtype=float)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    recovered = [r["index"] for r in rows if r["metrics"].get("recovered")]
    return {
        "samples": n, "passed": passes, "pass_rate": passes / n if n else None,
        "pass_rate_lower_95": lower_bound(passes, n) if n else None, "statuses": statuses,
        "by_status": by_status(rows),
        "failed_samples": sorted(r["index"] for r in rows if not r["pass"]),
        "stopped": len(ran) - sum(ran),
        "funnel_margin_min": float(margin.min()) if n else None, "funnel_margin_p1": percentile(margin, 1),
        "true_funnel_margin_min": float(true_margin.min()) if n else None,
        "error_after_T_p99_deg": percentile(err, 99), "error_after_T_max_deg": float(err.max()) if n else None,
        "settle_0p01deg_p50_s": percentile(settle, 50), "settle_0p01deg_p99_s": percentile(settle, 99),
        "peak_torque_p50_Nm": percentile(peak, 50), "peak_torque_max_Nm": float(peak.max()) if n else None,
        "peak_commanded_torque_max_Nm": float(cmd.max()) if n else None,
        "time_at_limit_mean": float(at_limit.mean()) if n else None,
        "time_at_limit_max": float(at_limit.max()) if n else None,
        "torque_tv_p50_Nm": percentile(tv, 50), "torque_tv_p99_Nm": percentile(tv, 99),
        "recovered": len(recovered), "recovered_rate": len(recovered) / n if n else None,
        "recovered_lower_95": lower_bound(len(recovered), n) if n else None,
        "unrecovered_samples": sorted(set(r["index"] for r in rows) - set(recovered)),
        "recovery_time_p50_s": percentile(recovery, 50), "recovery_time_p99_s": percentile(recovery, 99),
        "funnel_bent": sum(1 for r in rows if (r["metrics"].get("funnel_relaxed_time_s") or 0.0) > 0.0),
        "infeasible": sum(1 for r in rows if r["metrics"].get("feasible") is False),
        "faults": fault_summary(rows),
    }


def summarize_comparison(plan: ComparisonPlan, out: Path) -> dict:
    """Per controller, the statistics of its rows in ``out/CONTROLLER`` (samples < ``plan.samples``), and whether
    every controller's sample i drew the same parameters (``same_samples``)."""
    metrics, drawn = {}, {}
    for kind in plan.campaigns:
        rows, _ = read_rows(out / kind)
        chosen = [rows[i] for i in sorted(rows) if i < plan.samples]
        metrics[kind] = _controller_stats(chosen) | {"pass_criteria": list(plan.campaigns[kind].pass_criteria)}
        drawn[kind] = {r["index"]: r["params"] for r in chosen}
    first = next(iter(drawn.values()))
    same = all(d.get(i) == p for d in drawn.values() for i, p in first.items() if i in d)
    return {"metrics": metrics, "same_samples": same}


# ----------------------------------------------------------------------------------------- table
COLUMNS = (  # (key in the controller's metrics, column name, unit, format; "%": a rate shown in percent)
    ("pass_rate", "pass", "%", "%"), ("pass_rate_lower_95", "lower95", "%", "%"),
    ("funnel_margin_min", "margin min", "-", ".3f"), ("funnel_margin_p1", "margin p1", "-", ".3f"),
    ("error_after_T_p99_deg", "err>T p99", "deg", ".2e"), ("error_after_T_max_deg", "err>T max", "deg", ".2e"),
    ("settle_0p01deg_p50_s", "settle p50", "s", ".2f"), ("settle_0p01deg_p99_s", "settle p99", "s", ".2f"),
    ("peak_torque_p50_Nm", "peak τ p50", "N m", ".2f"), ("peak_torque_max_Nm", "peak τ max", "N m", ".2f"),
    ("time_at_limit_mean", "at limit", "%", "%"), ("torque_tv_p50_Nm", "TV(τ) p50", "N m", ".0f"),
    ("torque_tv_p99_Nm", "TV(τ) p99", "N m", ".0f"), ("recovered_rate", "recovered", "%", "%"),
    ("recovered_lower_95", "rec lower95", "%", "%"), ("recovery_time_p99_s", "recovery p99", "s", ".2f"),
)
INFINITE_AS_NULL = {  # what a null in comparison.json stands for (strict JSON has no infinity)
    **dict.fromkeys(("error_after_T_p99_deg", "error_after_T_max_deg", "settle_0p01deg_p50_s", "settle_0p01deg_p99_s",
                     "peak_torque_p50_Nm", "peak_torque_max_Nm", "torque_tv_p50_Nm", "torque_tv_p99_Nm",
                     "recovery_time_p50_s", "recovery_time_p99_s"), math.inf),
    **dict.fromkeys(("funnel_margin_min", "funnel_margin_p1"), -math.inf)}
LEGEND = ("pass = the campaign's criteria (the funnel kept: the PPC's own, the pptc funnel for pptc and for the laws "
          "without one; and the precision held after T); "
          "lower95: the one-sided 95 % Clopper–Pearson lower bound of the pass rate; margin: 1 − |ê|/ρ at its worst "
          "(ê the navigated error; below 0: outside the funnel); err>T: the true pointing error after T; settle: "
          "the time from which the error stays below 0.01°; at limit: the share of the run with a torque axis at its "
          "limit; TV(τ): the torque's total variation; recovered: the samples back within the precision by the end, "
          "with a funnel law's own funnel nominal again (rec lower95: its 95 % lower bound); recovery: from the end "
          "of the last cut of the command or torque pulse (or T, if later) to the time from which the error stays "
          "within the precision (an unrecovered sample: inf). A sample whose run stopped before its end (a funnel "
          "law without the bending funnel stops at its breach) counts as an infinite error and settle time (inf; "
          "null in comparison.json), as it does in each controller's campaign summary. Below the table, per "
          "controller: how its runs ended (status), how many of each passed, and the targets they missed (* a pass "
          "criterion; completed: every target the law is held to met; a law without a funnel is not held to the "
          "yardstick funnel's).")


# ----------------------------------------------------------------------------------------- verdicts
# (key, what it is, better: "higher"|"lower", tolerance: relative "rel" or absolute "abs", its size): two controllers
# are level on a metric when they differ by no more than the tolerance; the pass rate by McNemar's exact test instead
# (the same samples for both: a paired test).
VERDICT_METRICS = (
    ("pass_rate", "pass rate", "higher", "paired", 0.05),
    ("recovered_rate", "recovered", "higher", "paired", 0.05),
    ("recovery_time_p99_s", "p99 recovery time", "lower", "rel", 0.10),
    ("funnel_margin_min", "worst margin", "higher", "abs", 0.05),
    ("error_after_T_p99_deg", "p99 error after T", "lower", "rel", 0.10),
    ("settle_0p01deg_p99_s", "p99 settle time", "lower", "rel", 0.10),
    ("peak_torque_max_Nm", "peak torque", "lower", "rel", 0.10),
    ("time_at_limit_mean", "time at the limit", "lower", "abs", 0.005),
    ("torque_tv_p50_Nm", "median TV(τ)", "lower", "rel", 0.10),
)


def _stored(s: dict, key: str) -> float | None:
    """A controller's metric as it was computed: comparison.json is strict JSON, so a null there (for a controller
    with samples) is the infinity of :data:`INFINITE_AS_NULL`."""
    v = s.get(key)
    return INFINITE_AS_NULL[key] if v is None and key in INFINITE_AS_NULL and s["samples"] else v


def _compare(a: float, b: float, better: str, rule: str, size: float) -> str:
    """'ahead' when a is better than b beyond the tolerance, 'behind' when worse, else 'level'."""
    if a == b:
        return "level"
    if math.isinf(a) or math.isinf(b):
        diff = math.inf if a > b else -math.inf
    else:
        diff = (a - b) / max(abs(a), abs(b)) if rule == "rel" else a - b
        if abs(diff) <= size:
            return "level"
    return "ahead" if (diff > 0) == (better == "higher") else "behind"


PAIRED = {"pass_rate": "failed_samples", "recovered_rate": "unrecovered_samples"}  # the samples each rate misses


def _paired(a: dict, b: dict, key: str, size: float) -> str:
    """A rate of two controllers over the same samples (the pass rate, the recovered share): McNemar's exact test
    (the binomial test of the samples only one of them has, two-sided at ``size``); n/a when they did not run the
    same number of samples (or a comparison.json of an older pptc lacks the samples)."""
    from scipy.stats import binomtest

    if a["samples"] != b["samples"] or PAIRED[key] not in a or PAIRED[key] not in b:
        return "n/a"
    fa, fb = set(a[PAIRED[key]]), set(b[PAIRED[key]])
    only_a, only_b = len(fb - fa), len(fa - fb)  # a passed and b failed; b passed and a failed
    if only_a + only_b == 0 or binomtest(only_a, only_a + only_b, 0.5).pvalue >= size:
        return "level"
    return "ahead" if only_a > only_b else "behind"


def verdicts(comparison: dict, subject: str = "pptc") -> dict[str, dict[str, str]]:
    """For every other controller, whether ``subject`` is ahead, level or behind on each of :data:`VERDICT_METRICS`
    (computed from the comparison's numbers; empty when the subject did not run)."""
    metrics = comparison["metrics"]
    if subject not in metrics or not metrics[subject]["samples"]:
        return {}
    me, out = metrics[subject], {}
    for other, s in metrics.items():
        if other == subject or not s["samples"]:
            continue
        out[other] = {key: "n/a" if key in ACCUMULATED and (_mostly_stopped(me) or _mostly_stopped(s)) else
                      _paired(me, s, key, size) if rule == "paired" else
                      "n/a" if key not in me or key not in s else
                      _compare(float(_stored(me, key)), float(_stored(s, key)), better, rule, size)
                      for key, _, better, rule, size in VERDICT_METRICS}
    return out


ACCUMULATED = ("time_at_limit_mean", "torque_tv_p50_Nm")  # sums over the run: a run cut short has less of them


def _mostly_stopped(s: dict) -> bool:
    """More than half the runs stopped before their end: their accumulated metrics compare shorter runs."""
    return 2 * s.get("stopped", 0) > s["samples"]


VERDICT_NOTE = ("(level: within 10 % (margin 0.05, time at the limit 0.5 % of the run); the pass rate by McNemar's "
                "exact test at 5 % (the same samples); n/a: TV and time at the limit of runs of which more than half "
                "stopped early)")


def verdict_lines(comparison: dict, subject: str = "pptc") -> list[str]:
    names = {key: what for key, what, *_ in VERDICT_METRICS}
    lines = []
    for other, v in verdicts(comparison, subject).items():
        parts = [f"{names[k]} {word}" for k, word in v.items()]
        lines.append(wrap(f"{subject} against {other}: " + ", ".join(parts), indent="    "))
    if lines:
        lines.append(wrap(VERDICT_NOTE, indent=" "))
    return lines


def _percent(value: float | None) -> str | None:
    return None if value is None else percents(value)[0].removesuffix(" %")


def comparison_table(comparison: dict) -> str:
    """The comparison as one table (also rebuilt by ``pptc show`` from comparison.json)."""
    head = (f"comparison of {comparison['scenario']}, stress {comparison['family']} ({comparison['samples']} samples, "
            f"seed {comparison['seed']}, the same samples for every controller: "
            f"{'yes' if comparison.get('same_samples', True) else 'NO'})")
    columns = [Column("controller"), *(Column(name, unit, "" if fmt == "%" else fmt) for _, name, unit, fmt in COLUMNS)]
    rows, notes = [], []
    for kind, s in comparison["metrics"].items():
        row = [kind]
        for key, _, _, fmt in COLUMNS:
            v = _stored(s, key)
            row.append(_percent(v) if fmt == "%" else v)
        rows.append(row)
        statuses = (status_note(s["by_status"], s.get("pass_criteria", ()))
                    if "by_status" in s else ", ".join(f"{k} {v}" for k, v in s["statuses"].items()))
        done = f"{s['samples']} of {comparison['samples']} samples" if s["samples"] < comparison["samples"] else ""
        cmd, applied = s.get("peak_commanded_torque_max_Nm") or 0.0, s.get("peak_torque_max_Nm") or 0.0
        bent = f"; the funnel bent in {s['funnel_bent']}" if s.get("funnel_bent") else ""
        infeasible = f"; infeasible before the run: {s['infeasible']}" if s.get("infeasible") else ""
        faults = "".join(f"; {line}" for line in fault_lines(s.get("faults", {})))
        notes.append(f"{kind}: {statuses}" + (f"; {done}" if done else "") + bent + infeasible + faults +
                     (f"; largest commanded torque {cmd:.3g} N m" if cmd > 1.5 * applied else ""))
    notes += [f"{k}: refused: {m}" for k, m in comparison.get("refused", {}).items()]
    return "\n".join([wrap(head), render(columns, rows, LEGEND, notes), *verdict_lines(comparison),
                      wrap(f"status: {comparison['status']} ({comparison['message']})")])
