"""The ``pptc`` command line.

Exit codes: 0 the run completed and met its funnel/targets; 1 it completed but breached its funnel,
went non-finite or missed a target; 2 bad input (nothing was run); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import platform
import sys
import time
from pathlib import Path

from scenarios.config import ConfigError, apply_overrides, load_toml, to_toml
from scenarios.registry import RunContext, RunOutput, get_scenario, scenario_names
from scenarios.runfolder import write_config, write_summary, write_timeseries

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("pptc", "numpy", "scipy", "mujoco", "rerun-sdk"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


class Progress:
    """A one-line progress bar on stderr (sim time, real-time factor, ETA); silent unless a terminal."""

    def __init__(self, enabled: bool, delay: float = 2.0):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.delay, self.last, self.shown = delay, 0.0, False

    def __call__(self, t: float, t_final: float) -> None:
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
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _exit_code(status: str) -> int:
    if status == "completed":
        return EXIT_OK
    if status == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_FAILED


def cmd_list(args) -> int:
    for name in scenario_names():
        try:
            print(f"{name:<12} {get_scenario(name).summary}")
        except ImportError as exc:  # an optional scenario whose module is not available
            print(f"{name:<12} (unavailable: {exc})")
    return EXIT_OK


def cmd_run(args) -> int:
    try:
        scenario = get_scenario(args.name)
    except KeyError as exc:
        print(f"pptc run: {exc.args[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        cfg = load_toml(scenario.config_type, args.config) if args.config else scenario.config_type()
        cfg = apply_overrides(cfg, args.set or [])
    except ConfigError as exc:
        print(f"pptc run {args.name}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    out = Path(args.out or f"runs/{args.name}")
    summary = {
        "scenario": args.name,
        "seed": args.seed,
        "versions": _versions(),
        "parameters": json.loads(json.dumps(_plain(cfg))),
        "status": "running",
        "message": "the run started and has not finished",
        "metrics": {},
    }
    write_config(out, to_toml(cfg, header=f"pptc run {args.name}: fully resolved config"))
    write_summary(out, summary)

    progress = Progress(enabled=not args.quiet)
    ctx = RunContext(quiet=args.quiet, seed=args.seed, progress=progress)
    wall0 = time.perf_counter()
    try:
        result = scenario.run(cfg, ctx)
    except KeyboardInterrupt:
        result = RunOutput(status="interrupted", message="interrupted by the user", metrics={}, timeseries={})
    except (ValueError, TypeError) as exc:  # bad input found when the scenario builds its objects
        progress.close()
        summary.update(status="bad_input", message=str(exc))
        write_summary(out, summary)
        print(f"pptc run {args.name}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    progress.close()
    wall = time.perf_counter() - wall0

    if result.timeseries:
        write_timeseries(out, result.timeseries)
    t_series = result.timeseries.get("t")
    summary.update(
        status=result.status,
        message=result.message,
        metrics=result.metrics,
        wall_time_s=wall,
        sim_time_s=float(t_series[-1]) if t_series is not None and len(t_series) else None,
    )
    if scenario.record is not None and not args.no_record:
        rrd = out / "recording.rrd"
        result.extra.setdefault("scenario", args.name)
        try:
            scenario.record(result, rrd, f"{out.name}-seed{args.seed}", args.spawn)
            summary["recording"] = str(rrd.name)
        except KeyboardInterrupt:
            summary.update(status="interrupted", message=result.message + "; interrupted while writing the recording")
        if args.spawn and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            print("pptc: no display found: not opening a live viewer; the recording is in the run folder",
                  file=sys.stderr)
    write_summary(out, summary)
    if not args.quiet:
        if result.table:
            print(result.table)
        print(f"status: {summary['status']} ({summary['message']})")
        print(f"run folder: {out}")
        if "recording" in summary:
            print(f"recording: {out / summary['recording']}  (open it with: rerun {out / summary['recording']}"
                  f"  or  pptc view {out})")
    return _exit_code(summary["status"])


def _plain(cfg):
    from scenarios.config import to_dict

    return to_dict(cfg)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pptc",
        description="Practical prescribed-time prescribed-performance control: scenarios, paper examples, runs.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sp = sub.add_parser("list", help="list the scenarios",
                        description="List the scenarios with a one-line description.")
    sp.set_defaults(func=cmd_list)

    sp = sub.add_parser("run", help="run a scenario and write a run folder",
                        description="Run a named scenario and write DIR/config.toml, DIR/summary.json and "
                                    "DIR/timeseries.npz. Exit code 0 = completed and funnel kept, 1 = funnel "
                                    "breached / non-finite / target missed, 2 = bad input, 130 = interrupted.")
    sp.add_argument("name", help="scenario name (see `pptc list`)")
    sp.add_argument("--out", metavar="DIR", help="run folder (default runs/NAME)")
    sp.add_argument("--config", metavar="FILE.toml", help="scenario config file (default: the scenario's defaults)")
    sp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                    help="override a config value; VALUE is TOML (30.0, [0.0, 0.0, 1.0], \"pptc\"), else a string")
    sp.add_argument("--seed", type=int, default=0, help="random seed (sensor noise, dispersions)")
    sp.add_argument("--no-record", action="store_true", help="do not write a Rerun recording")
    sp.add_argument("--spawn", action="store_true", help="also open a live Rerun viewer (only where a display exists)")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.set_defaults(func=cmd_run)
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
