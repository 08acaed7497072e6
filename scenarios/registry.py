"""Scenario registry: a name maps to a config dataclass and a run function.

A scenario module defines one module-level ``SCENARIO = Scenario(...)``. The registry imports
scenario modules lazily, so ``pptc list`` and ``--help`` stay fast and a broken optional scenario
cannot break the others.

Contract of a run function: ``run(config, context) -> RunOutput``. It must not write files (the
run folder is written by :mod:`scenarios.runfolder`), must not print unless ``context.quiet`` is
False, and returns whatever it has when interrupted (``status = Status.INTERRUPTED``). A scenario's
``check(config, seed)`` makes every check that can be made from the inputs before anything is written
or run, and raises :class:`scenarios.config.ConfigError` naming the key the user typed; an exception of
the run itself is an internal error, never bad input.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pptc.status import Status

__all__ = ["SCENARIOS", "RunContext", "RunOutput", "Scenario", "get_scenario", "scenario_names"]

# name -> "module:attribute"; imported on first use.
SCENARIOS: dict[str, str] = {
    "paper-ex1": "scenarios.paper.ex1:EX1",
    "paper-ex2": "scenarios.paper.ex2:EX2",
    "open-loop": "scenarios.attitude.open_loop:SCENARIO",
    "slew": "scenarios.attitude.scenarios:SLEW",
    "slew3d": "scenarios.attitude.scenarios:SLEW3D",
    "slew-rw": "scenarios.attitude.scenarios:SLEW_RW",
    "track": "scenarios.attitude.scenarios:TRACK",
}


@dataclass
class RunContext:
    """What the command line hands to a run: output verbosity, progress reporting, the seed."""

    quiet: bool = True
    seed: int = 0
    progress: Callable[[float, float], None] | None = None  # (sim time, final time)

    def say(self, text: str) -> None:
        if not self.quiet:
            print(text, flush=True)


@dataclass
class RunOutput:
    """The result of one scenario run, before it is written to a run folder.

    ``status`` (a :class:`pptc.Status`) is ``completed`` for a run that finished and met its funnel/targets;
    anything else (``funnel_breached``, ``non_finite``, ``target_missed``, ``interrupted``, ...) says why not.
    ``metrics`` holds one entry per compared case (controller, σ̄, ...) where a scenario compares several.
    ``timeseries`` holds named arrays, each with its unit and frame in :data:`scenarios.outputs.ARRAYS`
    (docs/outputs.md; the chain's scaled variables end in ``_chain``). ``table`` is the human-readable
    results table printed at the end of a run. ``claims`` is the claim-by-claim comparison with the paper,
    computed from the metrics (summary.json ``claims``), for the paper scenarios. ``extra`` is for the
    recording only (not written to summary.json).
    """

    status: Status
    message: str
    metrics: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    table: str = ""
    claims: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)  # more entries of summary.json (an attitude run's feasibility)

    @property
    def success(self) -> bool:
        return self.status == Status.COMPLETED


@dataclass(frozen=True)
class Scenario:
    """A named scenario: its config dataclass (defaults = the documented scenario) and run function."""

    name: str
    summary: str
    config_type: type
    run: Callable[[Any, RunContext], RunOutput]
    # "module:function" of record(output, path, recording_id, spawn), which writes the run's Rerun recording
    # (imported only when a recording is made: rerun is not loaded otherwise); None: nothing to record
    record: str | None = None
    # the controllers `pptc compare` runs, and the --set overrides that select one (`--controller NAME`)
    controllers: tuple[str, ...] = ()
    select_controller: Callable[[str], list[str]] | None = None
    # check(config, seed): every check that can be made from the inputs, before anything is written (ConfigError);
    # returns the warnings the user should read before the run starts (may be empty)
    check: Callable[[Any, int], list[str]] | None = None
    # feasibility(config, seed): the maneuver against the actuator (`pptc check`), for the attitude scenarios
    feasibility: Callable[[Any, int], Any] | None = None

    def recorder(self) -> Callable[[RunOutput, Path, str, bool], None] | None:
        """The recording function (its module imported now), or None."""
        if self.record is None:
            return None
        module, attr = self.record.split(":")
        return getattr(importlib.import_module(module), attr)


def scenario_names() -> list[str]:
    return list(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; available: {', '.join(SCENARIOS)}")
    module, attr = SCENARIOS[name].split(":")
    return getattr(importlib.import_module(module), attr)
