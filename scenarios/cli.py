"""The ``pptc`` command line (``python -m scenarios`` is the same).

Exit codes: 0 the run completed and met its funnel/targets; 1 it completed but breached its funnel,
went non-finite or missed a target; 2 bad input (nothing was run); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import traceback
from pathlib import Path

from pptc.status import Status
from scenarios.config import ConfigError, apply_overrides, load_toml, to_toml
from scenarios.folders import FolderError, folder_kind, read_json, run_folder, target_path
from scenarios.registry import Scenario, get_scenario, scenario_names
from scenarios.runfolder import atomic_write_bytes, jsonable
from scenarios.runner import execute
from scenarios.signals import INTERRUPTS

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
CONFIG_DIR = Path(__file__).parent / "configs"
DEFAULT_BATCH = 50  # the campaign's default --batch (scenarios.campaign.batch.DEFAULT_BATCH; a test checks they agree)


def _display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _exit_code(status: str) -> int:
    """0 completed, 130 interrupted, 2 bad input, 1 anything else (a breach, non-finite, a missed target, a bug)."""
    return {Status.COMPLETED: EXIT_OK, Status.INTERRUPTED: EXIT_INTERRUPTED,
            Status.BAD_INPUT: EXIT_BAD_INPUT}.get(Status(status), EXIT_FAILED)


def _err(prefix: str, text: str) -> None:
    print(f"{prefix}: {text}", file=sys.stderr)


# ----------------------------------------------------------------------------------------- building a run
def seed_argument(text: str) -> int:
    """``--seed``: an integer in [0, 2**63) (numpy's SeedSequence entropy; the sensors' noise streams)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"{value} must be in [0, 2**63)")
    return value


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


def check_run(scenario: Scenario, cfg, seed: int) -> None:
    """Every check of the run that can be made from its inputs (ConfigError), before anything is written."""
    if scenario.check is not None:
        scenario.check(cfg, seed)


def _default_out(args, default: str) -> str:
    return default if args.out is None else args.out


def _serve_hint(rrd: Path) -> str:
    """How to look at a recording without a display, privately: the web viewer on this machine only."""
    rerun = _tool("rerun")
    return (f"{rerun} --serve-web --bind 127.0.0.1 {rrd}   (serves on this machine only: "
            "open http://127.0.0.1:9090; from another machine, tunnel both ports first: "
            "ssh -L 9090:127.0.0.1:9090 -L 9876:127.0.0.1:9876 THIS_HOST)")


def _tool(name: str) -> str:
    return name if shutil.which(name) else str(Path(sys.executable).parent / name)


def _report(summary: dict, out: Path, quiet: bool) -> None:
    if quiet:
        return
    if summary.get("table"):
        print(summary["table"])
    print(f"status: {summary['status']} ({summary['message']})")
    print(f"run folder: {out}")
    if "recording" in summary:
        rrd = out / summary["recording"]
        print(f"recording: {rrd}  (open it with: {_tool('pptc')} view {out}   or   {_tool('rerun')} {rrd};"
              f" without a display: {_serve_hint(rrd)})")


# ----------------------------------------------------------------------------------------- commands
def cmd_list(args) -> int:
    for name in scenario_names():
        try:
            print(f"{name:<10} {get_scenario(name).summary}")
        except ImportError as exc:  # an optional scenario whose module is not available
            print(f"{name:<10} (unavailable: {exc})")
    return EXIT_OK


def _scenario(name: str) -> Scenario:
    try:
        return get_scenario(name)
    except KeyError as exc:
        raise ConfigError(exc.args[0]) from None


def cmd_run(args) -> int:
    scenario = _scenario(args.name)
    cfg = resolve_config(scenario, args.config, args.set or [], args.controller)
    check_run(scenario, cfg, args.seed)
    out = _default_out(args, f"runs/{args.name}")
    path = target_path(out)
    with run_folder(out, "run", force=args.force, command=args.command_line) as folder:
        summary = execute(scenario, cfg, folder, label=path.name, seed=args.seed,
                          record=not args.no_record, spawn=args.spawn, quiet=args.quiet)
    if summary["status"] in (Status.BAD_INPUT, Status.INTERNAL_ERROR):
        _err(args.prefix, summary["message"] + (f" (details in {Path(out) / 'summary.json'})"
                                                 if summary["status"] == Status.INTERNAL_ERROR else ""))
    else:
        _report(summary, path, args.quiet)
    return _exit_code(summary["status"])


def cmd_compare(args) -> int:
    scenario = _scenario(args.name)
    if not scenario.controllers:
        raise ConfigError("this scenario has no controllers to compare")
    cfgs = {c: resolve_config(scenario, args.config, args.set or [], c) for c in scenario.controllers}
    refused = {}
    for name, cfg in cfgs.items():  # every check first: a refused controller is listed, the others run
        try:
            check_run(scenario, cfg, args.seed)
        except ConfigError as exc:
            refused[name] = str(exc)
    if len(refused) == len(cfgs):
        raise ConfigError("every controller refuses this config: " + "; ".join(f"{k}: {m}" for k, m in refused.items()))
    out = _default_out(args, f"runs/compare-{args.name}")
    folder_out = target_path(out)
    with run_folder(out, "compare", force=args.force, command=args.command_line) as folder:
        rows, statuses = _run_controllers(args, scenario, {k: c for k, c in cfgs.items() if k not in refused}, folder)
        statuses |= dict.fromkeys(refused, Status.BAD_INPUT)
        table = _comparison_table(rows, refused)
        comparison = {"kind": "compare", "scenario": scenario.name, "seed": args.seed, "status": statuses,
                      "refused": refused, "metrics": rows, "table": table}
        with INTERRUPTS.held(reraise=False):
            atomic_write_bytes(folder / "comparison.json", (json.dumps(jsonable(comparison), indent=2) + "\n").encode())
    if not args.quiet:
        print(table)
        print(f"comparison: {folder_out / 'comparison.json'}")
    if Status.INTERRUPTED in statuses.values():
        return EXIT_INTERRUPTED
    return EXIT_OK if all(Status(st).finished for k, st in statuses.items() if k not in refused) else EXIT_FAILED


def _run_controllers(args, scenario: Scenario, cfgs: dict, folder: Path) -> tuple[dict, dict]:
    rows, statuses = {}, {}
    for name, cfg in cfgs.items():
        if not args.quiet:
            print(f"running {name} ...", flush=True)
        (folder / name).mkdir()
        s = execute(scenario, cfg, folder / name, label=name, seed=args.seed, record=not args.no_record,
                    spawn=False, quiet=True)
        rows[name], statuses[name] = s["metrics"], s["status"]
        if not args.quiet and s["status"] != Status.COMPLETED:
            print(f"  {name}: {s['status']} ({s['message']})", flush=True)
        if s["status"] == Status.INTERRUPTED or INTERRUPTS.received is not None:
            break
    return rows, statuses


def _comparison_table(rows: dict, refused: dict) -> str:
    from scenarios.attitude.metrics import attitude_table

    done = {k: m for k, m in rows.items() if "pointing_error_at_T_deg" in m}
    lines = [attitude_table(done)] if done else []
    lines += [f"{k:<14} (no metrics: the run did not start)" for k in rows if k not in done]
    lines += [f"{k:<14} refused: {m}" for k, m in refused.items()]
    return "\n".join(lines)


def cmd_paper(args) -> int:
    out = Path(_default_out(args, "runs/paper"))
    runs = []
    for name in ("paper-ex1", "paper-ex2"):
        scenario = _scenario(name)
        cfg = scenario.config_type()
        check_run(scenario, cfg, 0)
        runs.append((scenario, cfg, out / name))
    codes = []
    for scenario, cfg, folder_out in runs:
        with run_folder(str(folder_out), "run", force=args.force, command=args.command_line) as folder:
            s = execute(scenario, cfg, folder, label=scenario.name, seed=0, record=not args.no_record, spawn=False,
                        quiet=args.quiet)
        _report(s, target_path(str(folder_out)), args.quiet)
        codes.append(_exit_code(s["status"]))
        if codes[-1] == EXIT_INTERRUPTED or INTERRUPTS.received is not None:
            return EXIT_INTERRUPTED
    return max(codes)


def cmd_show(args) -> int:
    path = Path(args.dir)
    kind, why = folder_kind(path)
    if kind in ("absent", "empty"):
        what = "it does not exist" if kind == "absent" else "it is empty"
        raise FolderError(f"no pptc folder at {args.dir} ({what})")
    if kind == "foreign":
        raise FolderError(f"{args.dir} is not a pptc folder ({why})")
    if kind == "compare":
        c = _mapping(path / "comparison.json")
        print(f"comparison of {c.get('scenario')!s} (seed {c.get('seed')!s}): {_statuses(c.get('status'))}")
        print(c.get("table") or json.dumps(c.get("metrics"), indent=1))
        return EXIT_OK
    s = _mapping(path / "summary.json")
    if kind == "montecarlo":
        from scenarios.campaign import summary_table

        try:
            print(summary_table(s))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise FolderError(f"cannot read {path / 'summary.json'}: not a complete campaign summary ({exc!r})") \
                from None
        print(f"status: {s.get('status')!s} ({s.get('message')!s})")
        return EXIT_OK
    _show_run(s, path)
    return EXIT_OK


def _mapping(path: Path) -> dict:
    value = read_json(path)
    if not isinstance(value, dict):
        raise FolderError(f"cannot read {path}: not a pptc summary (a JSON {type(value).__name__}, not an object)")
    return value


def _statuses(v) -> str:
    return ", ".join(f"{k}: {x}" for k, x in v.items()) if isinstance(v, dict) else str(v)


def _number(v, fmt: str) -> str:
    return format(v, fmt) if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def _show_run(s: dict, path: Path) -> None:
    print(f"scenario: {s.get('scenario')!s}   controller: {s.get('controller')!s}   seed: {s.get('seed')!s}")
    print(f"status: {s.get('status')!s} ({s.get('message')!s})")
    if s.get("wall_time_s") is not None:
        print(f"sim time: {_number(s.get('sim_time_s'), 'g')} s   wall time: {_number(s['wall_time_s'], '.2f')} s")
    if isinstance(s.get("table"), str) and s["table"]:
        print(s["table"])
    else:
        print(json.dumps(s.get("metrics", {}), indent=2))
    if isinstance(s.get("recording"), str):
        print(f"recording: {path / s['recording']}")


def cmd_view(args) -> int:
    rrd = Path(args.dir) / "recording.rrd"
    if not rrd.is_file():
        raise FolderError(f"no recording at {rrd} (was the run made with --no-record?)")
    if not _display():
        _err("pptc view", f"no display found. Serve it to a browser instead: {_serve_hint(rrd)}")
        return EXIT_FAILED
    return subprocess.call([_tool("rerun"), str(rrd)])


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
    sp.add_argument("--seed", type=seed_argument, metavar="S", help="campaign seed (default: the config's seed)")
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
    sp.add_argument("--force", action="store_true",
                    help="replace the output folder even if it is not a pptc campaign folder, or holds another "
                         "campaign (which is then deleted)")
    sp.set_defaults(func=cmd_montecarlo)


def _check_only(args, campaign) -> None:
    from scenarios.campaign import CampaignError
    from scenarios.campaign.batch import check_rerun

    if args.only < 0:
        raise CampaignError(f"--only {args.only}: a sample index is >= 0")
    if args.only >= campaign.samples:
        raise CampaignError(f"--only {args.only}: the campaign has samples 0 to {campaign.samples - 1}")
    check_rerun(campaign)


def _rerun_only(args, campaign, out: Path, say) -> int:
    from scenarios.campaign import check_folder, read_rows, record_sample

    check_folder(args.name, campaign, out)
    rows, _ = read_rows(out)
    info = record_sample(args.name, campaign, args.only, out / f"sample-{args.only}", rows.get(args.only),
                         command=args.command_line)
    row = info["row"]
    say(json.dumps({k: row[k] for k in ("index", "status", "pass", "criteria", "metrics")}, indent=1))
    if "matches_table" in info:
        say(f"stored row {'matches' if info['matches_table'] else 'DIFFERS'} "
            f"(max relative difference {info['max_relative_difference']:.3g})")
    if "recording" in info:
        say(f"recording: {info['recording']}")
    return EXIT_INTERRUPTED if INTERRUPTS.received is not None else EXIT_OK if row["pass"] else EXIT_FAILED


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from scenarios.campaign import (
        CampaignError,
        check_campaign,
        check_folder,
        resolve_campaign,
        run_campaign,
        summary_table,
    )
    from scenarios.folders import campaign_folder, replace_with_empty

    def say(text: str) -> None:
        if not args.quiet:
            print(text, flush=True)

    try:
        campaign = resolve_campaign(args.name, args.config, args.set or [], args.samples, args.seed)
        if args.only is not None:
            _check_only(args, campaign)
        else:
            check_campaign(campaign, workers=args.workers, executor=args.executor, batch=args.batch,
                           scheduler=args.scheduler, record_worst=args.record_worst)
        with campaign_folder(_default_out(args, f"runs/montecarlo-{args.name}"), force=args.force,
                             command=args.command_line) as out:
            if args.force:
                try:
                    check_folder(args.name, campaign, out)
                except CampaignError:  # another campaign: --force starts this one afresh
                    replace_with_empty(out)
            if args.only is not None:
                return _rerun_only(args, campaign, out, say)
            summary = run_campaign(args.name, campaign, out, workers=args.workers, executor=args.executor,
                                   batch=args.batch, scheduler=args.scheduler, record_worst=args.record_worst,
                                   say=say, command=args.command_line, checked=True)
    except CampaignError as exc:
        raise ConfigError(str(exc)) from None
    say(summary_table(summary))
    say(f"status: {summary['status']} ({summary['message']})")
    say(f"campaign folder: {out}")
    if "worst_recording" in summary:
        say(f"worst sample {summary['worst_recording']['index']}: {summary['worst_recording']['recording']}")
    if summary["status"] == Status.INTERRUPTED or INTERRUPTS.received is not None:
        return EXIT_INTERRUPTED
    return EXIT_OK if summary["pass_rate"]["met"] else EXIT_FAILED


def cmd_config(args) -> int:
    scenario = _scenario(args.name)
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
        sp.add_argument("--seed", type=seed_argument, default=0, help="random seed (sensor noise, dispersions)")
        sp.add_argument("--no-record", action="store_true", help="do not write a Rerun recording")
        if single:
            sp.add_argument("--spawn", action="store_true",
                            help="also open a live Rerun viewer (only where a display exists)")
        sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
        sp.add_argument("--force", action="store_true",
                        help="replace the output folder even if it is not a pptc folder of this kind")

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
    sp.add_argument("--force", action="store_true",
                    help="replace the output folder even if it is not a pptc folder of this kind")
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
    """The command line; returns the exit code (0, 1, 2 or 130: see the module docstring)."""
    INTERRUPTS.reset()
    with INTERRUPTS.installed():
        try:
            args = build_parser().parse_args(argv)
            args.command_line = shlex.join(["pptc", *(sys.argv[1:] if argv is None else argv)])
            args.prefix = f"pptc {args.command}" + (f" {args.name}" if getattr(args, "name", None) else "")
            code = _dispatch(args)
        except KeyboardInterrupt:  # before a run folder was set up, or while its staging copy was dropped
            _err("pptc", f"interrupted by {INTERRUPTS.name or 'the user'} before the run started; its folder is as "
                         "it was")
            return EXIT_INTERRUPTED
    if INTERRUPTS.received is not None and code != EXIT_INTERRUPTED:
        _err("pptc", f"interrupted by {INTERRUPTS.name} after the command had finished writing (exit code "
                     f"{code} without it)")
        return EXIT_INTERRUPTED
    return code


def _dispatch(args) -> int:
    try:
        return args.func(args)
    except (ConfigError, FolderError) as exc:
        _err(args.prefix, str(exc))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        if INTERRUPTS.received is not None:  # the interrupt, surfacing inside a library as another error
            _err("pptc", f"interrupted by {INTERRUPTS.name} (inside {type(exc).__name__})")
            return EXIT_INTERRUPTED
        _err(args.prefix, f"internal error (a bug in pptc; please report it with this traceback):\n"
                          f"{traceback.format_exc()}")
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
