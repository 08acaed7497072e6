"""The ``pptc`` command line (``python -m scenarios`` is the same).

Exit codes: 0 the run completed and met its funnel/targets; 1 it completed but breached its funnel,
went non-finite or missed a target; 2 bad input (nothing was run); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import traceback
import warnings
from pathlib import Path

from pptc.simulate import EngineNotice
from pptc.status import Status
from scenarios.config import ConfigError, apply_overrides, load_toml, to_toml
from scenarios.folders import FolderError, folder_kind, read_json, run_folder, target_path
from scenarios.registry import Scenario, get_scenario, scenario_names
from scenarios.runfolder import atomic_write_bytes, jsonable
from scenarios.runner import execute
from scenarios.signals import INTERRUPTS
from scenarios.tables import wrap

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
CONFIG_DIR = Path(__file__).parent / "configs"
DEFAULT_BATCH = 50  # the campaign's default --batch (scenarios.campaign.batch.DEFAULT_BATCH; a test checks they agree)
# the built-in campaign's samples and required_pass_rate, for its help text (a test checks them against the config)
DEFAULT_SAMPLES, DEFAULT_REQUIRED = 3000, 0.999


def _display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _exit_code(status: str) -> int:
    """0 completed, 130 interrupted, 2 bad input, 1 anything else (a breach, non-finite, a missed target, a bug)."""
    return {Status.COMPLETED: EXIT_OK, Status.INTERRUPTED: EXIT_INTERRUPTED,
            Status.BAD_INPUT: EXIT_BAD_INPUT}.get(Status(status), EXIT_FAILED)


def _err(prefix: str, text: str) -> None:
    """``prefix: text`` on stderr, on one line (an error or a warning is kept whole, for grep and for the tests that
    match it; advice to read is wrapped: :func:`_advise`)."""
    print(f"{prefix}: {text}", file=sys.stderr)


def _advise(prefix: str, text: str) -> None:
    """``prefix: text`` on stderr, wrapped to the terminal (advice to read, not an error to match)."""
    print(wrap(f"{prefix}: {text}", stream=sys.stderr), file=sys.stderr)


def _say(text: str) -> None:
    """A prose line (a status, a message, a path) on stdout, wrapped to the terminal (tables are printed as
    they are)."""
    print(wrap(text), flush=True)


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
    if config_file:
        cfg = _paths_from(cfg, Path(config_file).parent)
    sets = list(overrides)
    if controller is not None:
        if scenario.select_controller is None:
            raise ConfigError(f"scenario {scenario.name!r} has no --controller choice")
        if scenario.controllers and controller not in scenario.controllers:
            raise ConfigError(f"--controller {controller!r} is not allowed; allowed: {', '.join(scenario.controllers)}")
        sets = scenario.select_controller(controller) + sets
    return apply_overrides(cfg, sets)


def _paths_from(cfg, folder: Path):
    """A config file's relative ``spacecraft.file``, read from the file's own folder when it is there (a run
    folder's config.toml names the spacecraft.toml kept beside it), not from the current directory."""
    craft = getattr(cfg, "spacecraft", None)
    if craft is None or Path(craft.file).expanduser().is_absolute() or not (folder / craft.file).is_file():
        return cfg
    return dataclasses.replace(cfg, spacecraft=dataclasses.replace(craft, file=str((folder / craft.file).resolve())))


def check_run(scenario: Scenario, cfg, seed: int, prefix: str | None = None) -> list[str]:
    """Every check of the run that can be made from its inputs (ConfigError), before anything is written; its
    warnings (printed on stderr after ``prefix``, when given)."""
    warnings = (scenario.check(cfg, seed) if scenario.check is not None else None) or []
    for text in warnings if prefix is not None else ():
        _err(prefix, f"warning: {text}")
    return warnings


def _default_out(args, default: str) -> str:
    return default if args.out is None else args.out


def _serve_hint(folder: Path) -> str:
    """How to look at a recording without a display, privately: the web viewer on this machine only."""
    return (f"{_tool('pptc')} view {folder} --serve   (the web viewer bound to 127.0.0.1, this machine only; it "
            "prints the URL to open and the ssh tunnel for another machine; Ctrl-C stops it)")


def _tool(name: str) -> str:
    return name if shutil.which(name) else str(Path(sys.executable).parent / name)


def _report(summary: dict, out: Path, quiet: bool) -> None:
    if quiet:
        return
    if summary.get("table"):
        print(summary["table"])
    _say(f"status: {summary['status']} ({summary['message']})")
    _say(f"run folder: {out}")
    if "recording" in summary:
        rrd = out / summary["recording"]
        _say(f"recording: {rrd}  (open it with: {_tool('pptc')} view {out}   or   {_tool('rerun')} {rrd}; without a "
             f"display: {_serve_hint(out)})")


# ----------------------------------------------------------------------------------------- commands
def cmd_list(args) -> int:
    for name in scenario_names():
        try:
            print(wrap(f"{name:<10} {get_scenario(name).summary}", indent=" " * 11))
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
    warnings = check_run(scenario, cfg, args.seed, args.prefix)
    out = _default_out(args, f"runs/{args.name}")
    path = target_path(out)
    with run_folder(out, "run", force=args.force, command=args.command_line) as folder:
        summary = execute(scenario, cfg, folder, label=path.name, seed=args.seed,
                          record=not args.no_record, spawn=args.spawn, quiet=args.quiet, warnings=tuple(warnings))
    if summary["status"] in (Status.BAD_INPUT, Status.INTERNAL_ERROR):
        _err(args.prefix, summary["message"] + (f" (details in {Path(out) / 'summary.json'})"
                                                 if summary["status"] == Status.INTERNAL_ERROR else ""))
    else:
        _report(summary, path, args.quiet)
    return _exit_code(summary["status"])


def cmd_check(args) -> int:
    """``pptc check NAME``: the run's checks and its feasibility report; runs and writes nothing."""
    scenario = _scenario(args.name)
    cfg = resolve_config(scenario, args.config, args.set or [], args.controller)
    warnings = check_run(scenario, cfg, args.seed)
    if scenario.feasibility is None:
        print(f"{args.name}: every check passed (this scenario has no actuator to check the maneuver against)")
        return EXIT_OK
    from scenarios.attitude.table import feasibility_table

    report = scenario.feasibility(cfg, args.seed)
    for text in warnings:  # what the table does not say (a star-tracker outage the funnel is not designed for)
        if report.message not in text:
            _err(args.prefix, f"warning: {text}")
    print(feasibility_table(report))
    return EXIT_OK if report.feasible else EXIT_FAILED


def cmd_compare(args) -> int:
    if args.samples is not None:
        return cmd_compare_campaign(args)
    for option, value in (("--stress", args.stress), ("--workers", args.workers), ("--batch", args.batch)):
        if value is not None:
            raise ConfigError(f"{option} needs --samples N: it belongs to a comparison over N dispersed samples")
    args.seed = 0 if args.seed is None else args.seed
    scenario = _scenario(args.name)
    if not scenario.controllers:
        raise ConfigError("this scenario has no controllers to compare")
    cfgs = {c: resolve_config(scenario, args.config, args.set or [], c) for c in scenario.controllers}
    refused = {}
    for name, cfg in cfgs.items():  # every check first: a refused controller is listed, the others run
        try:
            check_run(scenario, cfg, args.seed, args.prefix if name == scenario.controllers[0] else None)
        except ConfigError as exc:
            refused[name] = str(exc)
    if len(refused) == len(cfgs):
        raise ConfigError("every controller refuses this config: " + "; ".join(f"{k}: {m}" for k, m in refused.items()))
    out = _default_out(args, f"runs/compare-{args.name}")
    folder_out = target_path(out)
    with run_folder(out, "compare", force=args.force, command=args.command_line) as folder:
        rows, statuses = _run_controllers(args, scenario, {k: c for k, c in cfgs.items() if k not in refused}, folder)
        statuses |= dict.fromkeys(refused, Status.BAD_INPUT)
        table = _comparison_table(scenario, rows, refused, statuses, next(iter(cfgs.values())))
        comparison = {"kind": "compare", "scenario": scenario.name, "seed": args.seed, "status": statuses,
                      "refused": refused, "metrics": rows, "table": table}
        with INTERRUPTS.held(reraise=False):
            atomic_write_bytes(folder / "comparison.json", (json.dumps(jsonable(comparison), indent=2) + "\n").encode())
    if not args.quiet:
        print(table)
        _say(f"comparison: {folder_out / 'comparison.json'}")
        _say(f"run folders: {', '.join(str(folder_out / k) for k in rows)}")
    if Status.INTERRUPTED in statuses.values():
        return EXIT_INTERRUPTED
    return EXIT_OK if all(Status(st).finished for k, st in statuses.items() if k not in refused) else EXIT_FAILED


def cmd_compare_campaign(args) -> int:
    """``pptc compare NAME --samples N [--stress FAMILY]``: every controller over the same N dispersed samples."""
    from scenarios.campaign import CampaignError
    from scenarios.campaign.comparison import check_resume, plan_comparison, run_comparison
    from scenarios.folders import campaign_folder, replace_with_empty

    if args.no_record:
        raise ConfigError("--no-record: a comparison over dispersed samples writes no recording; one sample's "
                          "recording: pptc montecarlo NAME --config SOURCE --set "
                          "scenario.controller.kind='\"CONTROLLER\"' [the comparison's --set ...] --out "
                          "DIR/CONTROLLER --only INDEX, SOURCE the family's file (comparison.json: source)")
    workers = 1 if args.workers is None else args.workers
    batch = DEFAULT_BATCH if args.batch is None else args.batch
    for option, value in (("--samples", args.samples), ("--workers", workers), ("--batch", batch)):
        if value < 1:
            raise ConfigError(f"{option} {value}: must be an integer >= 1")
    say = (lambda text: None) if args.quiet else _say
    try:
        plan = plan_comparison(args.name, args.stress, args.config, args.set or [], args.samples,
                               args.seed, workers=workers, batch=batch)
        for kind, why in plan.refused.items():
            say(f"{kind}: refused: {why}")
        out = _default_out(args, f"runs/compare-{args.name}-{plan.family}")
        with campaign_folder(out, force=args.force, command=args.command_line, kind="compare-montecarlo") as path:
            if args.force:
                try:
                    check_resume(plan, path)
                except CampaignError:  # another comparison: --force starts this one afresh
                    replace_with_empty(path)
            comparison = run_comparison(plan, path, workers=workers, batch=batch, say=say, command=args.command_line,
                                        progress=not args.quiet)
    except CampaignError as exc:
        raise ConfigError(str(exc)) from None
    if not args.quiet:
        print(comparison["table"], flush=True)
    say(f"comparison: {path / 'comparison.json'}")
    say(f"campaign folders: {', '.join(str(path / k) for k in plan.campaigns)}")
    if comparison["status"] == Status.INTERRUPTED or INTERRUPTS.received is not None:
        return EXIT_INTERRUPTED
    return EXIT_OK


def _run_controllers(args, scenario: Scenario, cfgs: dict, folder: Path) -> tuple[dict, dict]:
    rows, statuses = {}, {}
    for name, cfg in cfgs.items():
        if not args.quiet:
            print(f"running {name} ...", flush=True)
        (folder / name).mkdir()
        s = execute(scenario, cfg, folder / name, label=name, seed=args.seed, record=not args.no_record,
                    spawn=False, quiet=True, progress=not args.quiet)  # the bar and the compile notice
        rows[name], statuses[name] = s["metrics"], s["status"]
        if not args.quiet and s["status"] != Status.COMPLETED:
            _say(f"  {name}: {s['status']} ({s['message']})")
        if s["status"] == Status.INTERRUPTED or INTERRUPTS.received is not None:
            break
    return rows, statuses


def _comparison_table(scenario: Scenario, rows: dict, refused: dict, statuses: dict, cfg) -> str:
    """The compare table: the attitude table with a status column (a refused controller or one that did not start
    has its row of ``-`` and a line saying why), or for a paper example its own comparison table."""
    if scenario.name == "paper-ex2":
        from scenarios.paper.ex2 import comparison_table

        merged = {k: m[k] for k, m in rows.items() if isinstance(m, dict) and isinstance(m.get(k), dict)}
        notes = [f"{k}: refused: {m}" for k, m in refused.items()]
        return "\n".join([comparison_table(merged, cfg), *notes])
    return attitude_comparison(rows, refused, statuses)


def attitude_comparison(rows: dict, refused: dict, statuses: dict) -> str:
    """The attitude compare table (also rebuilt by ``pptc show`` from comparison.json)."""
    from scenarios.attitude.table import attitude_table

    def has_metrics(m) -> bool:
        return isinstance(m, dict) and "pointing_error_at_T_deg" in m

    table = {k: m if has_metrics(m) else {} for k, m in rows.items()} | {k: {} for k in refused}
    shown = {k: "refused" if k in refused else statuses.get(k) for k in table}
    notes = [f"{k}: no metrics (the run stopped before its first sample)" for k, m in rows.items()
             if not has_metrics(m)]
    notes += [f"{k}: refused: {m}" for k, m in refused.items()]
    return attitude_table(table, notes=notes, statuses=shown)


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


def _pptc_folder(folder: str, command: str) -> tuple[Path, str]:
    """The path and kind of the pptc folder ``folder`` that ``pptc COMMAND`` reads; FolderError for one that does not
    exist, is empty or is not a pptc folder."""
    path = Path(folder)
    kind, why = folder_kind(path)
    if kind in ("absent", "empty"):
        what = "it does not exist" if kind == "absent" else "it is empty"
        raise FolderError(f"no pptc folder at {folder} ({what})")
    if kind == "foreign":
        raise FolderError(f"{folder} is not a pptc folder ({why}); `pptc {command}` reads run, compare and campaign "
                          "folders")
    return path, kind


def cmd_show(args) -> int:
    """Print a folder's tables, rebuilt from its summary (run, compare, campaign, a campaign's sample)."""
    path, kind = _pptc_folder(args.dir, "show")
    file = path / ("comparison.json" if kind.startswith("compare") else "sweep.json" if kind == "sweep" else
                   "summary.json")
    summary = _mapping(file)
    show = {"run": _show_run, "compare": _show_compare, "compare-montecarlo": _show_compare_campaign,
            "montecarlo": _show_campaign, "montecarlo-sample": _show_sample, "sweep": _show_sweep}[kind]
    try:
        text = show(summary, path)  # whole before anything is printed
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise FolderError(f"cannot read {file}: not a complete pptc {kind} summary ({type(exc).__name__}: {exc})") \
            from None
    try:
        print(text, flush=True)
    except BrokenPipeError:  # the reader stopped reading (`pptc show DIR | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # Python's flush at exit would fail again
    return EXIT_OK


def _mapping(path: Path) -> dict:
    value = read_json(path)
    if not isinstance(value, dict):
        raise FolderError(f"cannot read {path}: not a pptc summary (a JSON {type(value).__name__}, not an object)")
    return value


def _statuses(v) -> str:
    return ", ".join(f"{k} {x}" for k, x in v.items()) if isinstance(v, dict) else str(v)


def _number(v, fmt: str) -> str:
    return format(v, fmt) if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def _fields(s: dict, keys: tuple[str, ...]) -> str:
    """``key: value`` for the keys the summary has (a field it does not have is left out, never ``None``)."""
    return "   ".join(f"{k}: {s[k]}" for k in keys if s.get(k) is not None)


def _show_run(s: dict, path: Path) -> str:
    lines = [_fields(s, ("scenario", "controller", "seed")), wrap(f"status: {s['status']} ({s.get('message', '')})")]
    times = [f"{what}: {_number(s[k], fmt)} s" for what, k, fmt in (("sim time", "sim_time_s", "g"),
                                                                    ("wall time", "wall_time_s", ".2f"))
             if s.get(k) is not None]
    if times:
        lines.append("   ".join(times))
    m = s.get("metrics")
    if isinstance(m, dict) and "pointing_error_at_T_deg" in m:  # an attitude run: its table rebuilt
        from scenarios.attitude.table import attitude_table

        lines.append(attitude_table({str(s.get("controller") or s["scenario"]): m}))
    elif isinstance(s.get("table"), str) and s["table"]:
        lines.append(s["table"])  # the table the run printed (the paper examples, the open loop)
    else:
        lines.append("no metrics: the run stopped before it had any")
    lines.append(f"run folder: {path.resolve()}")
    if isinstance(s.get("recording"), str):
        lines.append(f"recording: {path.resolve() / s['recording']}")
    return "\n".join(lines)


def _show_compare(c: dict, path: Path) -> str:
    lines = [wrap(f"comparison of {c['scenario']} (seed {c.get('seed')}): {_statuses(c['status'])}")]
    metrics, refused = c.get("metrics") or {}, c.get("refused") or {}
    attitude = any(isinstance(m, dict) and "pointing_error_at_T_deg" in m for m in metrics.values())
    if attitude or not isinstance(c.get("table"), str):
        lines.append(attitude_comparison(metrics, refused, c["status"]))
    else:
        lines.append(c["table"])  # a paper example's own table, as the compare printed it
    lines.append(wrap(f"run folders: {', '.join(str(path.resolve() / k) for k in metrics)}"))
    return "\n".join(lines)


def _show_compare_campaign(c: dict, path: Path) -> str:
    from scenarios.campaign.comparison import comparison_table

    folders = ", ".join(str(path.resolve() / k) for k in c["metrics"])
    return "\n".join([comparison_table(c), wrap(f"campaign folders: {folders}")])


def _show_campaign(s: dict, path: Path) -> str:
    from scenarios.campaign import summary_table

    return "\n".join([f"campaign over {s['scenario']} (seed {s.get('seed')})", summary_table(s),
                      wrap(f"status: {s['status']} ({s.get('message', '')})"), f"campaign folder: {path.resolve()}"])


def _show_sample(s: dict, path: Path) -> str:
    from scenarios.campaign.statistics import sample_table

    lines = [f"campaign over {s['scenario']}, one sample rerun alone", sample_table(s)]
    if "matches_table" in s:
        lines.append(f"stored row {'matches' if s['matches_table'] else 'DIFFERS'} (max relative difference "
                     f"{_number(s.get('max_relative_difference'), '.3g')})")
    if isinstance(s.get("recording"), str):
        lines.append(f"recording: {path.resolve() / s['recording']}")
    return "\n".join(lines)


def cmd_view(args) -> int:
    rrd = Path(args.dir) / "recording.rrd"
    if not Path(args.dir).is_dir():
        raise FolderError(f"no such folder: {args.dir}")
    if not rrd.is_file():
        inside = sorted(str(p.parent) for p in Path(args.dir).glob("*/recording.rrd"))  # a comparison, a campaign
        hint = f"; the folder holds recordings in: {', '.join(inside)} (pptc view one of them)" if inside else \
            " (was the run made with --no-record?)"
        raise FolderError(f"no recording at {rrd}{hint}")
    if args.serve:
        from scenarios.viewer import GRPC_PORT, WEB_PORT, serve

        return serve(rrd, args.web_port or WEB_PORT, args.grpc_port or GRPC_PORT, say=_say)
    for option, value in (("--web-port", args.web_port), ("--grpc-port", args.grpc_port)):
        if value is not None:
            raise ConfigError(f"{option} needs --serve: it is a port of the web viewer")
    if not _display():
        _advise("pptc view", f"no display found. Serve it to a browser instead: {_serve_hint(Path(args.dir))}")
        return EXIT_FAILED
    return subprocess.call([_tool("rerun"), str(rrd)])


def _add_view_parser(sub) -> None:
    sp = sub.add_parser("view", help="open a run's recording in the Rerun viewer",
                        description="Open DIR/recording.rrd in the Rerun viewer (needs a display; without one it "
                                    "prints how to serve it to a browser on this machine and exits 1), or with "
                                    "--serve serve it to a browser. A comparison has one recording per controller: "
                                    "pptc view DIR/CONTROLLER; a campaign's worst sample: pptc view DIR/worst.")
    sp.add_argument("dir", help="run folder (holding recording.rrd)")
    sp.add_argument("--serve", action="store_true",
                    help="serve it to a browser instead, from this machine only (127.0.0.1): prints the page to open "
                         "and the ssh tunnel for another machine; Ctrl-C (or SIGTERM) stops the whole viewer and "
                         "frees its ports (exit code 130)")
    sp.add_argument("--web-port", type=port_argument, metavar="PORT",
                    help="with --serve: the web page's port (default 9090)")
    sp.add_argument("--grpc-port", type=port_argument, metavar="PORT",
                    help="with --serve: the port of the gRPC server the page reads the recording from (default 9876)")
    sp.set_defaults(func=cmd_view)


def port_argument(text: str) -> int:
    """``--web-port``, ``--grpc-port``: a TCP port, 1 to 65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a TCP port (1 to 65535)")
    return value


def cmd_plot(args) -> int:
    """``pptc plot DIR``: the figures of a run, a comparison or a campaign (matplotlib is imported only here)."""
    from scenarios.plots import PlotError, check_options, plot_folder

    try:
        check_options(args.what, args.format)
        out = target_path(args.out) if args.out is not None else None
        path, kind = _pptc_folder(args.dir, "plot")
        try:
            written = plot_folder(path, kind, args.what, args.format, out)
        except (KeyError, TypeError, AttributeError, IndexError) as exc:  # a file changed outside pptc
            raise FolderError(f"cannot plot {args.dir}: not a complete pptc {kind} folder ({type(exc).__name__}: "
                              f"{exc})") from None
    except PlotError as exc:
        raise ConfigError(str(exc)) from None
    for p in written:
        print(f"{p.what}: {p.path.resolve()}")
    return EXIT_OK


def _add_plot_parser(sub) -> None:
    sp = sub.add_parser("plot", help="write report figures (PNG or PDF) of a run, a comparison or a campaign",
                        description="Draw static figures from a folder and write DIR/plots/WHAT.FORMAT (or "
                                    "OUTDIR/WHAT.FORMAT), each written whole: a run (funnel: e/rho per body axis "
                                    "inside its funnel, and |e| against rho on a log scale, in degrees of x1 = "
                                    "4 sigma_BR; torque: applied and "
                                    "commanded against the limit; attitude: the pointing error against the precision "
                                    "target, T marked), a comparison of runs (the controllers over each other), a "
                                    "campaign or a comparison over dispersed samples (the distribution of each metric "
                                    "per controller, every sample passed or failed). Prints the paths written. Exit "
                                    "code 0, or 2 for bad input (nothing written): a folder that is missing or not a "
                                    "pptc folder, a run without a time series, an unknown --what or --format.")
    sp.add_argument("dir", metavar="DIR", help="run, compare or campaign folder")
    sp.add_argument("--what", default="all", metavar="funnel|torque|attitude|all",
                    help="the figure to draw (default all: every one the folder has)")
    sp.add_argument("--format", default="png", metavar="png|pdf", help="file format (default png, 150 dpi)")
    sp.add_argument("--out", metavar="OUTDIR", help="folder for the figures (default DIR/plots)")
    sp.set_defaults(func=cmd_plot)


# ----------------------------------------------------------------------------------------- campaigns
def _zero_failure_samples(required: float) -> int:
    """Samples without a failure whose 95 % lower bound, 0.05^(1/n), reaches ``required`` (the help text's figure;
    scenarios.campaign.statistics.samples_needed is the exact search, a test checks they agree)."""
    return math.ceil(math.log(0.05) / math.log(required))


def add_montecarlo_parser(sub) -> None:
    """The ``montecarlo`` subcommand (the campaign code is imported only when it runs)."""
    sp = sub.add_parser(
        "montecarlo", help="Monte Carlo campaign over dispersed spacecraft (pass rates, percentiles, worst cases)",
        description="Run N closed loops of an attitude scenario with the true spacecraft dispersed (inertia, panels, "
                    "sensors, disturbance) and the controller's nominal model fixed. Writes DIR/config.toml, "
                    "DIR/samples.jsonl (one row per sample, append-only: rerunning the same command resumes) and "
                    "DIR/summary.json (DIR defaults to runs/montecarlo-NAME); print the pass rates, the verdict "
                    "and the percentiles. Exit code 0 = every sample done and the requirement shown: the one-sided "
                    f"95 % lower bound (Clopper–Pearson) of the pass rate reaches required_pass_rate (default "
                    f"{DEFAULT_REQUIRED}: {_zero_failure_samples(DEFAULT_REQUIRED)} samples without a failure); "
                    "1 = not shown (failures, or too few samples: the table says how many would do); 2 = bad input; "
                    "130 = interrupted.")
    sp.add_argument("name", help="scenario name: slew, slew3d, slew-rw or track")
    sp.add_argument("--samples", type=int, metavar="N",
                    help=f"number of samples (default: the config's, {DEFAULT_SAMPLES} built in); a larger N extends "
                         "a campaign")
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
                    help="override a campaign value, e.g. dispersion.inertia.principal_pct=[10.0, 10.0, 10.0], "
                         "or a scenario value as in pptc run: controller.T=35.0 (= scenario.controller.T=35.0)")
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
    from scenarios.campaign.statistics import sample_table

    check_folder(args.name, campaign, out)
    rows, _ = read_rows(out)
    info = record_sample(args.name, campaign, args.only, out / f"sample-{args.only}", rows.get(args.only),
                         command=args.command_line, progress=not args.quiet)
    row = info["row"]
    say(sample_table(row), table=True)
    if "matches_table" in info:
        say(f"stored row {'matches' if info['matches_table'] else 'DIFFERS'} "
            f"(max relative difference {info['max_relative_difference']:.3g})")
    if "recording" in info:
        say(f"recording: {info['recording']}")
    return EXIT_INTERRUPTED if INTERRUPTS.received is not None else EXIT_OK if row["pass"] else EXIT_FAILED


def _too_few_note(campaign) -> str:
    """A note, before it runs, when the campaign is too small to show its requirement even without a failure."""
    from scenarios.campaign.statistics import lower_bound, percents, samples_needed

    n, required = campaign.samples, campaign.required_pass_rate
    if lower_bound(n, n) >= required:
        return ""
    best, req = percents(lower_bound(n, n), required)
    return (f"note: {n} samples cannot show required_pass_rate = {req}: without any failure their 95 % lower bound "
            f"is {best}; it takes {samples_needed(required)} samples (the verdict will be NOT MET, exit code 1)")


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

    def say(text: str, table: bool = False) -> None:
        if text and not args.quiet and table:
            print(text, flush=True)
        elif text and not args.quiet:
            _say(text)

    try:
        campaign = resolve_campaign(args.name, args.config, args.set or [], args.samples, args.seed)
        if args.only is not None:
            _check_only(args, campaign)
        else:
            check_campaign(campaign, workers=args.workers, executor=args.executor, batch=args.batch,
                           scheduler=args.scheduler, record_worst=args.record_worst)
            say(_too_few_note(campaign))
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
                                   say=say, command=args.command_line, checked=True, progress=not args.quiet)
    except CampaignError as exc:
        raise ConfigError(str(exc)) from None
    say(summary_table(summary), table=True)
    say(f"status: {summary['status']} ({summary['message']})")
    say(f"campaign folder: {out}")
    if "worst_recording" in summary:
        say(f"worst sample {summary['worst_recording']['index']}: {summary['worst_recording']['recording']}")
    if summary["status"] == Status.INTERRUPTED or INTERRUPTS.received is not None:
        return EXIT_INTERRUPTED
    return EXIT_OK if summary["pass_rate"]["met"] else EXIT_FAILED


def cmd_sweep(args) -> int:
    """``pptc sweep NAME --set KEY=V1,V2,…``: the grid, one run folder per point in one resumable sweep folder."""
    from scenarios.folders import campaign_folder
    from scenarios.sweep import check_sweep_folder, plan_sweep, run_sweep

    scenario = _scenario(args.name)
    plan = plan_sweep(args.name, args.set or [],
                      resolve=lambda sets: resolve_config(scenario, args.config, sets, args.controller),
                      check=lambda cfg: check_run(scenario, cfg, args.seed))
    out = _default_out(args, f"runs/sweep-{args.name}")
    for i, said in enumerate(plan.warnings):
        for text in said:
            _err(args.prefix, f"warning: sweep point {plan.label(i)}: {text}")

    def fly(i: int, folder: Path) -> dict:
        return execute(scenario, plan.configs[i], folder, label=f"{i:03d}", seed=args.seed, record=args.record,
                       spawn=False, quiet=True, warnings=plan.warnings[i], progress=not args.quiet)

    with campaign_folder(out, force=args.force, command=args.command_line, kind="sweep") as path:
        check_sweep_folder(plan, path, args.force)
        doc = run_sweep(plan, path, fly, command=args.command_line,
                        say=(lambda text: None) if args.quiet else (lambda text: _err(args.prefix, text)))
    if not args.quiet:
        print(doc["table"])
        _say(f"status: {doc['status']} ({doc['message']})")
        _say(f"sweep folder: {target_path(out)}")
    if doc["status"] == Status.INTERRUPTED:
        return EXIT_INTERRUPTED
    return EXIT_OK if all(p["status"] == Status.COMPLETED for p in doc["points"]) else EXIT_FAILED


def _show_sweep(s: dict, path: Path) -> str:
    from scenarios.sweep import sweep_tables

    return "\n".join([sweep_tables(s), wrap(f"status: {s['status']} ({s.get('message', '')})")])


def cmd_config(args) -> int:
    scenario = _scenario(args.name)
    print(to_toml(scenario.config_type(), header=scenario_config_header(scenario), comments=True), end="")
    return EXIT_OK


def scenario_config_header(scenario: Scenario) -> str:
    return (f"Scenario {scenario.name!r}: {scenario.summary}.\n"
            f"Every parameter, with its default. Run it with: pptc run {scenario.name} --config THIS_FILE\n"
            "Override one value with --set key.path=value (same dotted paths as here).")


# What `pptc compare` runs, by scenario (the help text says it without importing the scenarios; a test checks it
# against each scenario's `controllers`).
COMPARE_CONTROLLERS = {
    ("slew", "slew3d", "slew-rw", "track"): ("pptc", "mrp-feedback", "dsc", "ppc-exp"),
    ("paper-ex2",): ("proposed", "dsc", "ppc-exp", "ablation-constant-leakage", "ablation-exp-funnel",
                     "ablation-constant-rate"),
}
RUN_EXIT = ("Exit code 0 = completed: reached the end time, funnel kept, every target met (MRP feedback and the "
            "DSC have no funnel: the pptc funnel is their yardstick, and missing it is said in the message only); "
            "1 = funnel breached, non-finite, a target missed or an internal error; 2 = bad input (nothing run, "
            "nothing written); 130 = interrupted (the folder is complete up to then).")


# The stress families (the help text says them without importing the campaign code; a test checks them against
# scenarios.campaign.comparison.families()).
STRESS_FAMILIES = ("gyro-bias-step", "inertia", "initial", "nominal", "pulses", "sensors-2x", "star-tracker-outage",
                   "torque-drop", "torque-limit", "wheel-failure")


def _compare_description() -> str:
    runs = "; ".join(f"{', '.join(names)}: {', '.join(ctrls)}" for names, ctrls in COMPARE_CONTROLLERS.items())
    return ("Run every controller of a scenario one after the other, with the same config and seed (" + runs +
            "; paper-ex1 and open-loop have no controllers to compare). A controller that refuses the config is "
            "listed and skipped. Writes DIR/CONTROLLER/ (a run folder each: config.toml, summary.json, "
            "timeseries.npz, recording.rrd) and DIR/comparison.json, and prints one table (DIR defaults to "
            "runs/compare-NAME). Exit code 0 = every controller that ran reached its end time (a missed target "
            "shows in the table), 1 = one of them breached its funnel, went non-finite or failed, 2 = bad input "
            "(nothing run: also when every controller refuses), 130 = interrupted. With --samples N: every controller"
            " over the same N dispersed samples (the campaign of `pptc montecarlo NAME`, or a stress family: "
            "--stress), one table of pass rates with their 95 % lower bounds, margins, errors after T, settle times "
            "and torques; exit code 0 = every controller that was not refused ran every sample (failing samples are "
            "the result, not an error), 2 = bad input, 130 = interrupted (rerun the same command to resume).")


def _run_options(sp, single: bool) -> None:
    """The options of ``run`` (single) and ``compare``."""
    sp.add_argument("--config", metavar="FILE.toml", help="scenario config file (default: the scenario's defaults; "
                    "`pptc config NAME` prints them)" + ("" if single else "; with --samples a campaign file, "
                                                          "instead of --stress"))
    sp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                    help="override a config value, repeatable; VALUE is TOML (30.0, [0.0, 0.0, 1.0], \"pptc\"), "
                         "else a string")
    if single:
        sp.add_argument("--controller", metavar="NAME",
                        help="run this controller (default: the config's; the choices are in `pptc compare --help`)")
    default = "runs/NAME" if single else "runs/compare-NAME"
    sp.add_argument("--out", metavar="DIR", help=f"output folder (default {default}; replaced whole at the end)")
    if single:
        sp.add_argument("--seed", type=seed_argument, default=0, help="random seed of the sensor noise (default 0)")
    else:
        sp.add_argument("--seed", type=seed_argument, default=None,
                        help="random seed of the sensor noise (default 0); with --samples the campaign seed (default: "
                             "the campaign's, 0)")
    sp.add_argument("--no-record", action="store_true", help="do not write the Rerun recording(s)")
    if single:
        sp.add_argument("--spawn", action="store_true",
                        help="also open a live Rerun viewer (only where a display exists)")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.add_argument("--force", action="store_true",
                    help="replace the output folder even if it is not a pptc folder of this kind")


def _add_check_parser(sub) -> None:
    sp = sub.add_parser("check", help="check a run and report whether the actuator can fly its maneuver",
                        description="Make every check of `pptc run NAME` with these options and print the "
                                    "feasibility report: the torque (and, with reaction wheels, the wheel speed) the "
                                    "maneuver needs at this design against the actuator's limits, and what would fit. "
                                    "Runs and writes nothing. Exit code 0 feasible, 1 infeasible, 2 bad input.")
    sp.add_argument("name", help="scenario name (see `pptc list`)")
    sp.add_argument("--config", metavar="FILE.toml", help="scenario config file (default: the scenario's defaults)")
    sp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                    help="override a config value, repeatable (as for `pptc run`)")
    sp.add_argument("--controller", metavar="NAME", help="check this controller (default: the config's)")
    sp.add_argument("--seed", type=seed_argument, default=0, help="random seed of the sensor noise (default 0)")
    sp.set_defaults(func=cmd_check)


def _add_sweep_parser(sub) -> None:
    sp = sub.add_parser("sweep", help="fly a grid of parameter values, one table per swept value",
                        description="Fly scenario NAME at every point of the grid of the swept keys (--set "
                                    "KEY=V1,V2,…; a --set with one value is fixed for every point) and print one table "
                                    "per value of the first swept key. Writes DIR/sweep.json and one run folder per "
                                    "point, DIR/000, DIR/001, … (DIR defaults to runs/sweep-NAME); a rerun of the same "
                                    "command flies only the points not yet flown. Every point is checked before the "
                                    "first flies. Exit code 0 every point completed, 1 some point missed a target, "
                                    "breached or failed, 2 bad input (nothing flown), 130 interrupted.")
    sp.add_argument("name", help="scenario name (see `pptc list`)")
    sp.add_argument("--config", metavar="FILE.toml", help="scenario config file (default: the scenario's defaults)")
    sp.add_argument("--set", action="append", metavar="KEY.PATH=V1,V2,…",
                    help="a swept key and its values (TOML, comma-separated; commas inside [...] stay), or a fixed "
                         "KEY=VALUE; repeatable, the grid is every combination")
    sp.add_argument("--controller", metavar="NAME", help="fly this controller (default: the config's)")
    sp.add_argument("--seed", type=seed_argument, default=0, help="random seed of the sensor noise (default 0)")
    sp.add_argument("--out", metavar="DIR", help="sweep folder (default runs/sweep-NAME; grows in place)")
    sp.add_argument("--record", action="store_true", help="also write each point's Rerun recording")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.add_argument("--force", action="store_true", help="start afresh in a folder that holds another sweep or "
                                                         "something else")
    sp.set_defaults(func=cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pptc",
        description="Practical prescribed-time prescribed-performance control: scenarios, paper examples, runs, "
                    "Monte Carlo campaigns. Exit codes: 0 completed and funnel/targets met (montecarlo: the "
                    "requirement shown by the 95 % lower bound), 1 funnel breached / non-finite / target missed / "
                    "requirement not shown, 2 bad input, 130 interrupted. `pptc COMMAND --help` says more.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sp = sub.add_parser("list", help="list the scenarios", description="List the scenarios with a one-line summary.")
    sp.set_defaults(func=cmd_list)

    sp = sub.add_parser("run", help="run a scenario and write a run folder",
                        description="Run a named scenario with one controller and write DIR/config.toml, "
                                    "DIR/summary.json, DIR/timeseries.npz and DIR/recording.rrd (DIR defaults to "
                                    "runs/NAME); print its table. " + RUN_EXIT)
    sp.add_argument("name", help="scenario name (see `pptc list`)")
    _run_options(sp, single=True)
    sp.set_defaults(func=cmd_run)

    _add_check_parser(sub)

    sp = sub.add_parser("compare", help="run every controller of a scenario, one table",
                        description=_compare_description())
    sp.add_argument("name", help="scenario name: slew, slew3d, slew-rw, track or paper-ex2")
    _run_options(sp, single=False)
    sp.add_argument("--samples", type=int, metavar="N",
                    help="compare over N dispersed samples instead of one run: every controller runs the same "
                         "campaign (`pptc montecarlo`) into DIR/CONTROLLER/, DIR/comparison.json holds the table; "
                         "rerunning the same command resumes, a larger N extends (slew, slew3d, slew-rw, track; DIR "
                         "defaults "
                         "to runs/compare-NAME-FAMILY; --set then takes campaign keys and the scenario's: "
                         "controller.K=...)")
    sp.add_argument("--stress", metavar="FAMILY",
                    help="with --samples: the stress family, a campaign file of scenarios/configs/stress/ (default "
                         "nominal; docs/comparison.md describes each: " + ", ".join(STRESS_FAMILIES) + ")")
    sp.add_argument("--workers", type=int, metavar="W", help="with --samples: parallel worker processes (default 1)")
    sp.add_argument("--batch", type=int, metavar="B",
                    help=f"with --samples: samples simulated together in one model (default {DEFAULT_BATCH})")
    sp.set_defaults(func=cmd_compare)

    sp = sub.add_parser("paper", help="run both paper examples and print their tables",
                        description="Run the paper's Example 1 and Example 2 with their default configs and seed 0 "
                                    "into DIR/paper-ex1 and DIR/paper-ex2 (DIR defaults to runs/paper); print their "
                                    "tables and the claim-by-claim comparison with the paper. Exit code: the larger of "
                                    "the two runs' exit codes, as for `pptc run` (an interrupt stops at once: 130).")
    sp.add_argument("--out", metavar="DIR", help="output folder (default runs/paper)")
    sp.add_argument("--no-record", action="store_true", help="do not write Rerun recordings")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.add_argument("--force", action="store_true",
                    help="replace the output folders even if they are not pptc run folders")
    sp.set_defaults(func=cmd_paper)

    sp = sub.add_parser("show", help="print the tables of a run, a comparison or a campaign",
                        description="Print the tables of a finished (or interrupted) folder, rebuilt from what it "
                                    "holds: a run (DIR/summary.json), a comparison (DIR/comparison.json), a Monte "
                                    "Carlo campaign (DIR/summary.json beside DIR/samples.jsonl), or one of its samples "
                                    "(DIR/worst/, DIR/sample-INDEX/). Writes nothing. Exit code 0, or 2 for a folder "
                                    "that is none of these.")
    sp.add_argument("dir", help="run, compare or campaign folder")
    sp.set_defaults(func=cmd_show)

    _add_view_parser(sub)

    _add_plot_parser(sub)
    add_montecarlo_parser(sub)

    _add_sweep_parser(sub)

    sp = sub.add_parser("config", help="print a scenario's full config file with comments",
                        description="Print every parameter of a scenario with its default and unit, as TOML (a file "
                                    "for --config). Writes nothing.")
    sp.add_argument("name", help="scenario name (see `pptc list`)")
    sp.set_defaults(func=cmd_config)
    return p


def main(argv: list[str] | None = None) -> int:
    """The command line; returns the exit code (0, 1, 2 or 130: see the module docstring)."""
    INTERRUPTS.reset()
    with INTERRUPTS.installed():
        try:
            bare = _set_without_value(sys.argv[1:] if argv is None else argv)
            if bare:
                _err("pptc", bare)
                return EXIT_BAD_INPUT
            args = build_parser().parse_args(argv)
            args.command_line = shlex.join(["pptc", *(sys.argv[1:] if argv is None else argv)])
            args.prefix = f"pptc {args.command}" + (f" {args.name}" if getattr(args, "name", None) else "")
            with warnings.catch_warnings():  # a scenario picks its engine on purpose; its summary says which
                warnings.simplefilter("ignore", EngineNotice)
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


def _set_without_value(argv: list[str]) -> str | None:
    """The message for ``--set KEY VALUE`` (a space where the = goes), which argparse would answer with the
    top-level usage; None when every --set has its =."""
    for i, word in enumerate(argv[:-1]):
        key = argv[i + 1]
        if word == "--set" and "=" not in key:
            after = argv[i + 2] if i + 2 < len(argv) and not argv[i + 2].startswith("-") else "VALUE"
            return f"--set {key}: expected key.path=value; write --set {key}={after}"
    return None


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
