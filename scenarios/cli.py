"""The ``pptc`` command line (``python -m scenarios`` is the same).

Exit codes: 0 the run completed and met its funnel/targets; 1 it completed but breached its funnel,
went non-finite or missed a target; 2 bad input (nothing was run); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path

from pptc.status import Status
from scenarios.config import ConfigError, apply_overrides, load_toml, to_dict, to_toml
from scenarios.registry import RunContext, RunOutput, Scenario, get_scenario, scenario_names
from scenarios.runfolder import atomic_write_bytes, jsonable, versions, write_config, write_summary, write_timeseries

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
CONFIG_DIR = Path(__file__).parent / "configs"
DEFAULT_BATCH = 50  # the campaign's default --batch (scenarios.campaign.batch.DEFAULT_BATCH; a test checks they agree)


def _display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


COMPILE_NOTICE = ("pptc: compiling the run's kernels with numba (the first run after installing or editing pptc; "
                  "about a minute on 2 cores; later runs load them from numba's cache in a fraction of a second)...")


class Progress:
    """A one-line progress bar on stderr (sim time, real-time factor, ETA) when stderr is a terminal; and, on
    stderr in any case, a notice when the run has not reported progress ``notice_after`` seconds after it started:
    numba is compiling the kernels (the first run after installing)."""

    def __init__(self, enabled: bool, delay: float = 2.0, notice_after: float = 3.0):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.delay, self.last, self.shown = delay, 0.0, False
        self._notice = threading.Timer(notice_after, self._say_compiling) if enabled else None
        self._reported = False
        if self._notice is not None:
            self._notice.daemon = True
            self._notice.start()

    def _say_compiling(self) -> None:
        if not self._reported:
            sys.stderr.write(COMPILE_NOTICE + "\n")
            sys.stderr.flush()

    def __call__(self, t: float, t_final: float) -> None:
        if not self._reported:
            self._reported = True
            if self._notice is not None:
                self._notice.cancel()
        if not self.enabled:
            return
        now = time.perf_counter()
        wall = now - self.start
        if wall < self.delay or now - self.last < 0.2:
            return
        self.last, self.shown = now, True
        frac = min(max(t / t_final, 0.0), 1.0) if t_final > 0 else 1.0
        rtf = t / wall if wall > 0 else 0.0
        eta = wall * (1 - frac) / frac if frac > 0 else float("inf")
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] t = {t:8.3f}/{t_final:g} s  x{rtf:6.2f} real time  ETA {eta:6.1f} s ")
        sys.stderr.flush()

    def close(self) -> None:
        self._reported = True
        if self._notice is not None:
            self._notice.cancel()
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _exit_code(status: str) -> int:
    """0 completed, 130 interrupted, 2 bad input, 1 anything else (a breach, non-finite, a missed target, a bug)."""
    return {Status.COMPLETED: EXIT_OK, Status.INTERRUPTED: EXIT_INTERRUPTED,
            Status.BAD_INPUT: EXIT_BAD_INPUT}.get(Status(status), EXIT_FAILED)


def _err(prefix: str, text: str) -> None:
    print(f"{prefix}: {text}", file=sys.stderr)


# ----------------------------------------------------------------------------------------- building a run
def resolve_config(scenario: Scenario, config_file: str | None, overrides: list[str], controller: str | None):
    """Defaults (or the file), then --controller, then --set; ConfigError on any bad key or value."""
    cfg = load_toml(scenario.config_type, config_file) if config_file else scenario.config_type()
    sets = list(overrides)
    if controller is not None:
        if scenario.select_controller is None:
            raise ConfigError(f"scenario {scenario.name!r} has no --controller choice")
        if scenario.controllers and controller not in scenario.controllers:
            raise ConfigError(f"--controller {controller!r} is not allowed; allowed: {', '.join(scenario.controllers)}")
        sets = scenario.select_controller(controller) + sets
    return apply_overrides(cfg, sets)


def _controller_of(cfg) -> str | None:
    d = to_dict(cfg)
    if isinstance(d.get("controller"), dict):
        return d["controller"].get("kind")
    if "controllers" in d:
        return ",".join(d["controllers"])
    return None


def execute(scenario: Scenario, cfg, out: Path, *, seed: int, record: bool, spawn: bool, quiet: bool) -> dict:
    """Run one scenario into the run folder ``out``; returns the final summary (also on disk).

    The scenario's checks run first: a ConfigError they raise is bad input and leaves ``out`` untouched
    (the summary returned has status ``bad_input`` and nothing is written). An exception of the run
    itself is an internal error (status ``internal_error``, its traceback in the summary), never bad input.
    """
    summary = {
        "scenario": scenario.name,
        "controller": _controller_of(cfg),
        "seed": seed,
        "versions": versions(),
        "parameters": jsonable(to_dict(cfg)),
        "status": Status.RUNNING,
        "message": "the run started and has not finished",
        "metrics": {},
    }
    try:
        if scenario.check is not None:
            scenario.check(cfg, seed)
    except ConfigError as exc:
        return summary | {"status": Status.BAD_INPUT, "message": str(exc)}
    write_config(out, to_toml(cfg, header=f"pptc run {scenario.name}: fully resolved config (--config repeats it)",
                              comments=True))
    write_summary(out, summary)
    progress = Progress(enabled=not quiet)
    ctx = RunContext(quiet=quiet, seed=seed, progress=progress)
    wall0 = time.perf_counter()
    try:
        result = scenario.run(cfg, ctx)
    except KeyboardInterrupt:
        result = RunOutput(status=Status.INTERRUPTED, message="interrupted by the user", metrics={}, timeseries={})
    except ConfigError as exc:  # a check only the run could make: still the user's input
        result = RunOutput(status=Status.BAD_INPUT, message=str(exc), metrics={}, timeseries={})
    except Exception as exc:  # a bug: say so, keep the traceback
        result = RunOutput(status=Status.INTERNAL_ERROR, message=f"internal error: {type(exc).__name__}: {exc}",
                           metrics={}, timeseries={})
        summary["traceback"] = traceback.format_exc()
    progress.close()
    summary["wall_time_s"] = time.perf_counter() - wall0
    if result.timeseries:
        write_timeseries(out, result.timeseries)
    t_series = result.timeseries.get("t")
    summary.update(status=result.status, message=result.message, metrics=result.metrics, table=result.table,
                   sim_time_s=float(t_series[-1]) if t_series is not None and len(t_series) else None)
    if result.claims:
        summary["claims"] = result.claims
    write_summary(out, summary)
    recorder = scenario.recorder() if record and result.timeseries else None  # nothing to record if stopped in setup
    if recorder is not None:
        rrd = out / "recording.rrd"
        result.extra.setdefault("scenario", scenario.name)
        try:
            recorder(result, rrd, f"{out.name}-seed{seed}", spawn)
            summary["recording"] = rrd.name
        except KeyboardInterrupt:
            summary.update(status=Status.INTERRUPTED,
                           message=result.message + "; interrupted while writing the recording")
        if spawn and not _display():
            _err("pptc", "no display found: not opening a live viewer; the recording is in the run folder")
        write_summary(out, summary)
    return summary


def _report(summary: dict, out: Path, quiet: bool) -> None:
    if quiet:
        return
    if summary.get("table"):
        print(summary["table"])
    print(f"status: {summary['status']} ({summary['message']})")
    print(f"run folder: {out}")
    if "recording" in summary:
        rrd = out / summary["recording"]
        here = Path(sys.executable).parent
        pptc = "pptc" if shutil.which("pptc") else str(here / "pptc")
        rerun = "rerun" if shutil.which("rerun") else str(here / "rerun")
        print(f"recording: {rrd}  (open it with: {pptc} view {out}   or   {rerun} {rrd};"
              f" without a display: {rerun} --serve-web {rrd})")


# ----------------------------------------------------------------------------------------- commands
def cmd_list(args) -> int:
    for name in scenario_names():
        try:
            print(f"{name:<10} {get_scenario(name).summary}")
        except ImportError as exc:  # an optional scenario whose module is not available
            print(f"{name:<10} (unavailable: {exc})")
    return EXIT_OK


def _scenario_or_error(name: str, prefix: str) -> Scenario | None:
    try:
        return get_scenario(name)
    except KeyError as exc:
        _err(prefix, exc.args[0])
        return None


def cmd_run(args) -> int:
    prefix = f"pptc run {args.name}"
    scenario = _scenario_or_error(args.name, prefix)
    if scenario is None:
        return EXIT_BAD_INPUT
    try:
        cfg = resolve_config(scenario, args.config, args.set or [], args.controller)
    except ConfigError as exc:
        _err(prefix, str(exc))
        return EXIT_BAD_INPUT
    out = Path(args.out or f"runs/{args.name}")
    summary = execute(scenario, cfg, out, seed=args.seed, record=not args.no_record, spawn=args.spawn,
                      quiet=args.quiet)
    if summary["status"] in (Status.BAD_INPUT, Status.INTERNAL_ERROR):
        _err(prefix, summary["message"])
    else:
        _report(summary, out, args.quiet)
    return _exit_code(summary["status"])


def cmd_compare(args) -> int:
    prefix = f"pptc compare {args.name}"
    scenario = _scenario_or_error(args.name, prefix)
    if scenario is None:
        return EXIT_BAD_INPUT
    if not scenario.controllers:
        _err(prefix, "this scenario has no controllers to compare")
        return EXIT_BAD_INPUT
    out = Path(args.out or f"runs/compare-{args.name}")
    try:
        cfgs = {c: resolve_config(scenario, args.config, args.set or [], c) for c in scenario.controllers}
    except ConfigError as exc:
        _err(prefix, str(exc))
        return EXIT_BAD_INPUT
    rows, statuses = {}, {}
    for name, cfg in cfgs.items():
        if not args.quiet:
            print(f"running {name} ...", flush=True)
        s = execute(scenario, cfg, out / name, seed=args.seed, record=not args.no_record, spawn=False,
                    quiet=True)
        rows[name], statuses[name] = s["metrics"], s["status"]
        if not args.quiet and s["status"] != Status.COMPLETED:
            print(f"  {name}: {s['status']} ({s['message']})", flush=True)
        if s["status"] == Status.INTERRUPTED:
            break
    table = _comparison_table(scenario, rows)
    comparison = {"scenario": scenario.name, "seed": args.seed, "status": statuses, "metrics": rows,
                  "table": table}
    atomic_write_bytes(out / "comparison.json", (json.dumps(jsonable(comparison), indent=2) + "\n").encode())
    if not args.quiet:
        print(table)
        print(f"comparison: {out / 'comparison.json'}")
    if Status.INTERRUPTED in statuses.values():
        return EXIT_INTERRUPTED
    if all(st == Status.BAD_INPUT for st in statuses.values()):
        return EXIT_BAD_INPUT
    return EXIT_OK if all(Status(st).finished for st in statuses.values()) else EXIT_FAILED


def _comparison_table(scenario: Scenario, rows: dict) -> str:
    from scenarios.attitude.metrics import attitude_table

    done = {k: m for k, m in rows.items() if "pointing_error_at_T_deg" in m}
    if done:
        skipped = [k for k in rows if k not in done]
        return attitude_table(done) + "".join(f"\n{k:<14} (no metrics: the run did not start)" for k in skipped)
    return json.dumps(jsonable(rows), indent=1)


def cmd_paper(args) -> int:
    out = Path(args.out or "runs/paper")
    codes = []
    for name in ("paper-ex1", "paper-ex2"):
        scenario = _scenario_or_error(name, "pptc paper")
        if scenario is None:
            return EXIT_BAD_INPUT
        s = execute(scenario, scenario.config_type(), out / name, seed=0, record=not args.no_record,
                    spawn=False, quiet=args.quiet)
        _report(s, out / name, args.quiet)
        codes.append(_exit_code(s["status"]))
        if codes[-1] == EXIT_INTERRUPTED:
            return EXIT_INTERRUPTED
    return max(codes)


def _load_summary(folder: str) -> dict | None:
    path = Path(folder) / "summary.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        _err("pptc", f"no run folder at {folder} (missing {path})")
    except json.JSONDecodeError as exc:
        _err("pptc", f"{path} is not valid JSON: {exc}")
    return None


def cmd_show(args) -> int:
    s = _load_summary(args.dir)
    if s is None:
        return EXIT_BAD_INPUT
    print(f"scenario: {s.get('scenario')}   controller: {s.get('controller')}   seed: {s.get('seed')}")
    print(f"status: {s.get('status')} ({s.get('message')})")
    if s.get("wall_time_s") is not None:
        print(f"sim time: {s.get('sim_time_s')} s   wall time: {s['wall_time_s']:.2f} s")
    if s.get("table"):
        print(s["table"])
    else:
        print(json.dumps(s.get("metrics", {}), indent=2))
    if "recording" in s:
        print(f"recording: {Path(args.dir) / s['recording']}")
    return EXIT_OK


def cmd_view(args) -> int:
    rrd = Path(args.dir) / "recording.rrd"
    if not rrd.exists():
        _err("pptc view", f"no recording at {rrd} (was the run made with --no-record?)")
        return EXIT_BAD_INPUT
    viewer = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not _display():
        _err("pptc view", f"no display found. Serve it to a browser instead: {viewer} --serve-web {rrd}")
        return EXIT_FAILED
    return subprocess.call([viewer, str(rrd)])


# ----------------------------------------------------------------------------------------- campaigns
def add_montecarlo_parser(sub) -> None:
    """The ``montecarlo`` subcommand (the campaign code is imported only when it runs)."""
    sp = sub.add_parser(
        "montecarlo", help="Monte Carlo campaign over dispersed spacecraft (pass rates, percentiles, worst cases)",
        description="Run N closed loops of an attitude scenario with the true spacecraft dispersed (inertia, panels, "
                    "sensors, disturbance) and the controller's nominal model fixed. Writes DIR/config.toml, "
                    "DIR/samples.jsonl (one row per sample, append-only: rerunning the same command resumes) and "
                    "DIR/summary.json. Exit code 0 = the pass rate reaches required_pass_rate, 1 = it does not, "
                    "2 = bad input, 130 = interrupted.")
    sp.add_argument("name", help="scenario name: slew, slew3d, track")
    sp.add_argument("--samples", type=int, metavar="N", help="number of samples (default: the config's samples)")
    sp.add_argument("--seed", type=int, metavar="S", help="campaign seed (default: the config's seed)")
    sp.add_argument("--workers", type=int, default=1, metavar="W", help="parallel workers (default 1: this process)")
    sp.add_argument("--executor", default="local", metavar="local|dask",
                    help="local: concurrent.futures processes; dask: a Dask cluster (extra [dask])")
    sp.add_argument("--scheduler", metavar="ADDRESS",
                    help="with --executor dask: the scheduler of a running cluster (default: a local cluster)")
    sp.add_argument("--batch", type=int, default=DEFAULT_BATCH, metavar="B",
                    help=f"samples simulated together in one model (default {DEFAULT_BATCH})")
    sp.add_argument("--out", metavar="DIR", help="campaign folder (default runs/montecarlo-NAME)")
    sp.add_argument("--config", metavar="FILE.toml", help="campaign config file (default: the built-in campaign)")
    sp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                    help="override a campaign value, e.g. scenario.t_final=100.0 or "
                         "dispersion.inertia.principal_pct=[10.0, 10.0, 10.0]")
    sp.add_argument("--record-worst", action="store_true",
                    help="rerun the worst sample alone and write DIR/worst/recording.rrd")
    sp.add_argument("--only", type=int, metavar="INDEX",
                    help="rerun sample INDEX alone into DIR/sample-INDEX/ (summary.json, recording.rrd)")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.set_defaults(func=cmd_montecarlo)


def _rerun_only(args, campaign, out: Path, say) -> int:
    from scenarios.campaign import CampaignError, check_folder, read_rows, record_sample

    if args.only < 0:
        raise CampaignError(f"--only {args.only}: a sample index is >= 0")
    check_folder(args.name, campaign, out)
    rows, _ = read_rows(out)
    info = record_sample(args.name, campaign, args.only, out / f"sample-{args.only}", rows.get(args.only))
    row = json.loads((out / f"sample-{args.only}" / "summary.json").read_text())
    say(json.dumps({k: row[k] for k in ("index", "status", "pass", "criteria", "metrics")}, indent=1))
    if "matches_table" in info:
        say(f"stored row {'matches' if info['matches_table'] else 'DIFFERS'} "
            f"(max relative difference {info['max_relative_difference']:.3g})")
    say(f"recording: {info['recording']}")
    return EXIT_OK if row["pass"] else EXIT_FAILED


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from scenarios.campaign import CampaignError, resolve_campaign, run_campaign, summary_table

    prefix = f"pptc montecarlo {args.name}"

    def say(text: str) -> None:
        if not args.quiet:
            print(text, flush=True)

    try:
        campaign = resolve_campaign(args.name, args.config, args.set or [], args.samples, args.seed)
    except ConfigError as exc:
        _err(prefix, str(exc))
        return EXIT_BAD_INPUT
    out = Path(args.out or f"runs/montecarlo-{args.name}")
    try:
        if args.only is not None:
            return _rerun_only(args, campaign, out, say)
        summary = run_campaign(args.name, campaign, out, workers=args.workers, executor=args.executor,
                               batch=args.batch, scheduler=args.scheduler, record_worst=args.record_worst, say=say)
    except CampaignError as exc:
        _err(prefix, str(exc))
        return EXIT_BAD_INPUT
    say(summary_table(summary))
    say(f"status: {summary['status']} ({summary['message']})")
    say(f"campaign folder: {out}")
    if "worst_recording" in summary:
        say(f"worst sample {summary['worst_recording']['index']}: {summary['worst_recording']['recording']}")
    if summary["status"] == Status.INTERRUPTED:
        return EXIT_INTERRUPTED
    return EXIT_OK if summary["pass_rate"]["met"] else EXIT_FAILED


def cmd_config(args) -> int:
    scenario = _scenario_or_error(args.name, "pptc config")
    if scenario is None:
        return EXIT_BAD_INPUT
    print(to_toml(scenario.config_type(), header=scenario_config_header(scenario), comments=True), end="")
    return EXIT_OK


def scenario_config_header(scenario: Scenario) -> str:
    return (f"Scenario {scenario.name!r}: {scenario.summary}.\n"
            f"Every parameter, with its default. Run it with: pptc run {scenario.name} --config THIS_FILE\n"
            "Override one value with --set key.path=value (same dotted paths as here).")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pptc",
        description="Practical prescribed-time prescribed-performance control: scenarios, paper examples, runs. "
                    "Exit codes: 0 completed and funnel/targets met, 1 funnel breached / non-finite / target missed, "
                    "2 bad input, 130 interrupted.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sp = sub.add_parser("list", help="list the scenarios", description="List the scenarios with a one-line summary.")
    sp.set_defaults(func=cmd_list)

    def run_options(sp, single: bool):
        sp.add_argument("--config", metavar="FILE.toml", help="scenario config file (default: the scenario's defaults)")
        sp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                        help="override a config value; VALUE is TOML (30.0, [0.0, 0.0, 1.0], \"pptc\"), else a string")
        if single:
            sp.add_argument("--controller", metavar="NAME", help="run this controller (see `pptc compare --help`)")
        sp.add_argument("--out", metavar="DIR", help="output folder")
        sp.add_argument("--seed", type=int, default=0, help="random seed (sensor noise, dispersions)")
        sp.add_argument("--no-record", action="store_true", help="do not write a Rerun recording")
        if single:
            sp.add_argument("--spawn", action="store_true",
                            help="also open a live Rerun viewer (only where a display exists)")
        sp.add_argument("--quiet", action="store_true", help="print nothing but errors")

    sp = sub.add_parser("run", help="run a scenario and write a run folder",
                        description="Run a named scenario and write DIR/config.toml, DIR/summary.json, "
                                    "DIR/timeseries.npz and DIR/recording.rrd. Exit code 0 = completed and funnel "
                                    "kept, 1 = funnel breached / non-finite / target missed, 2 = bad input, "
                                    "130 = interrupted.")
    sp.add_argument("name", help="scenario name (see `pptc list`)")
    run_options(sp, single=True)
    sp.set_defaults(func=cmd_run)

    sp = sub.add_parser("compare", help="run every controller on one scenario, one table",
                        description="Run every controller of a scenario (attitude scenarios: pptc, mrp-feedback) "
                                    "with the same config; write DIR/<controller>/ run folders and "
                                    "DIR/comparison.json, print one table.")
    sp.add_argument("name", help="scenario name")
    run_options(sp, single=False)
    sp.set_defaults(func=cmd_compare)

    sp = sub.add_parser("paper", help="run both paper examples and print their tables",
                        description="Run the paper's Example 1 and Example 2 into DIR/paper-ex1 and DIR/paper-ex2.")
    sp.add_argument("--out", metavar="DIR", help="output folder (default runs/paper)")
    sp.add_argument("--no-record", action="store_true", help="do not write Rerun recordings")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.set_defaults(func=cmd_paper)

    sp = sub.add_parser("show", help="print a finished run's summary", description="Print DIR/summary.json readably.")
    sp.add_argument("dir", help="run folder")
    sp.set_defaults(func=cmd_show)

    sp = sub.add_parser("view", help="open a run's recording in the Rerun viewer",
                        description="Open DIR/recording.rrd in the Rerun viewer (needs a display).")
    sp.add_argument("dir", help="run folder")
    sp.set_defaults(func=cmd_view)

    add_montecarlo_parser(sub)

    sp = sub.add_parser("config", help="print a scenario's full config file with comments",
                        description="Print every parameter of a scenario with its default and unit, as TOML.")
    sp.add_argument("name", help="scenario name")
    sp.set_defaults(func=cmd_config)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
