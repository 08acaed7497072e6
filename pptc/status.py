"""The one status vocabulary of every run: :func:`pptc.simulate`, the attitude loop, the CLI, Monte Carlo.

A :class:`Status` is a ``str`` (``Status.COMPLETED == "completed"``), so it is written to JSON as its
value and compares equal to it.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Status"]


class Status(StrEnum):
    """Why a run ended (or that it has not yet).

    =================  ==============================================================================
    ``running``        the run started and has not finished (a run folder's summary while it runs)
    ``completed``      the run reached its end time and kept its funnel (and met its targets; a law without a
                       funnel of its own is measured against a yardstick funnel, which it may miss)
    ``target_missed``  the run reached its end time with its funnel kept, but missed a target (a law without
                       a funnel: the precision or the torque limit)
    ``funnel_breached``  |e| reached ρ: the barrier of the law was met; the run stopped there
    ``non_finite``     a state, a command or the physics went non-finite (or MuJoCo reported a bad state)
    ``solver_failed``  the ODE solver could not continue (step size underflow)
    ``interrupted``    Ctrl-C or SIGTERM; everything up to that time is kept
    ``bad_input``      the configuration was refused before anything ran (exit code 2)
    ``internal_error`` an exception that is not the user's input: a bug to report (exit code 1)
    =================  ==============================================================================
    """

    RUNNING = "running"
    COMPLETED = "completed"
    TARGET_MISSED = "target_missed"
    FUNNEL_BREACHED = "funnel_breached"
    NON_FINITE = "non_finite"
    SOLVER_FAILED = "solver_failed"
    INTERRUPTED = "interrupted"
    BAD_INPUT = "bad_input"
    INTERNAL_ERROR = "internal_error"

    @property
    def finished(self) -> bool:
        """Whether the run reached its end time (completed, with or without every target)."""
        return self in (Status.COMPLETED, Status.TARGET_MISSED)
