"""Scenario registry: a name maps to a config dataclass and a run function.

A scenario module defines one module-level ``SCENARIO = Scenario(...)``. The registry imports
scenario modules lazily, so ``pptc list`` and ``--help`` stay fast and a broken optional scenario
cannot break the others.

Contract of a run function: ``run(config, context) -> RunOutput``. It must not write files (the
run folder is written by :mod:`scenarios.runfolder`), must not print unless ``context.quiet`` is
False, and returns whatever it has when interrupted (``status = "interrupted"``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SCENARIOS", "RunContext", "RunOutput", "Scenario", "get_scenario", "scenario_names"]

# name -> "module:attribute"; imported on first use.
SCENARIOS: dict[str, str] = {
    "paper-ex1": "scenarios.paper:EX1",
    "paper-ex2": "scenarios.paper_ex2:EX2",
    "open-loop": "scenarios.open_loop:SCENARIO",
    "slew": "scenarios.slew:SLEW",
    "slew3d": "scenarios.slew:SLEW3D",
    "track": "scenarios.slew:TRACK",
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

    ``status`` is ``"completed"`` for a run that finished and met its funnel/targets; anything else
    (``"funnel_breached"``, ``"non_finite"``, ``"target_missed"``, ``"interrupted"``, ``"failed"``)
    says why not. ``metrics`` holds one entry per compared case (controller, σ̄, ...) where a scenario
    compares several. ``timeseries`` holds named arrays in SI units. ``table`` is the human-readable
    results table printed at the end of a run. ``claims`` is the claim-by-claim comparison with the
    paper, computed from the metrics (summary.json ``claims``), for the paper scenarios. ``extra`` is
    for the recording only (not written to summary.json).
    """

    status: str
    message: str
    metrics: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    table: str = ""
    claims: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == "completed"


@dataclass(frozen=True)
class Scenario:
    """A named scenario: its config dataclass (defaults = the documented scenario) and run function."""

    name: str
    summary: str
    config_type: type
    run: Callable[[Any, RunContext], RunOutput]
    # record(output, path, recording_id, spawn) writes the run's Rerun recording; None: nothing to record yet
    record: Callable[[RunOutput, Path, str, bool], None] | None = None
    # the controllers `pptc compare` runs, and the --set overrides that select one (`--controller NAME`)
    controllers: tuple[str, ...] = ()
    select_controller: Callable[[str], list[str]] | None = None


def scenario_names() -> list[str]:
    return list(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; available: {', '.join(SCENARIOS)}")
    module, attr = SCENARIOS[name].split(":")
    return getattr(importlib.import_module(module), attr)
