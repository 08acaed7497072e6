"""Rerun recordings of finished runs -- the only module of the project that imports rerun.

A :class:`Recording` is a context manager around one ``rr.RecordingStream`` whose file sink writes a
temporary file next to the target; leaving the block normally disconnects the stream, which finalises the
file (footer included), and renames it into place; on an exception (Ctrl-C included) the temporary file is
removed: a recording is complete or absent.
Time series are sent with the columnar API (``send_columns``), one call per entity, on the timeline
``sim_time`` (seconds, stored as a duration).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

__all__ = ["TIMELINE", "Recording", "display_available"]

TIMELINE = "sim_time"
LEVELS = {"info": rr.TextLogLevel.INFO, "warn": rr.TextLogLevel.WARN, "error": rr.TextLogLevel.ERROR}

PALETTE = [
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
]


def display_available() -> bool:
    """A live viewer can only open where there is a display."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Recording:
    """One ``.rrd`` file, written atomically (complete or absent).

    Parameters
    ----------
    path : path of the final ``.rrd``
    application_id : the scenario (groups runs and blueprints in the viewer)
    recording_id : this run
    blueprint : the default layout stored in the file
    spawn : also stream to a live viewer (only when a display exists)
    """

    def __init__(self, path: str | Path, application_id: str, recording_id: str,
                 blueprint: rrb.Blueprint | None = None, spawn: bool = False):
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.name}.tmp")
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self.rec.set_log_time_enabled(False)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.live = bool(spawn and display_available())
        if self.live:
            self.rec.spawn(connect=False, default_blueprint=blueprint)  # start a viewer, then stream to it and the file
            self.rec.set_sinks(rr.GrpcSink(), rr.FileSink(str(self.tmp)))
            if blueprint is not None:
                self.rec.send_blueprint(blueprint, make_active=True, make_default=True)
        else:
            self.rec.save(str(self.tmp), default_blueprint=blueprint)

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            self.rec.flush()
            self.rec.disconnect()
            if exc_type is None and self.tmp.exists():
                os.replace(self.tmp, self.path)
        finally:  # an error or Ctrl-C while recording: no recording rather than part of one
            self.tmp.unlink(missing_ok=True)

    # ------------------------------------------------------------------ logging helpers
    def static(self, entity: str, archetype) -> None:
        self.rec.log(entity, archetype, static=True)

    def series(self, entity: str, t: np.ndarray, values: np.ndarray, names: str | Sequence[str] | None = None,
               colors=None, width: float = 1.5) -> None:
        """A scalar series (N,) or a group of K series (N, K) on one entity, columnar."""
        values = np.asarray(values, dtype=float)
        t = np.asarray(t, dtype=float)
        if values.shape[0] != t.shape[0]:
            raise ValueError(f"series {entity}: {values.shape[0]} values for {t.shape[0]} times")
        k = 1 if values.ndim == 1 else values.shape[1]
        if names is not None:
            names = [names] if isinstance(names, str) else list(names)
            if colors is None:
                colors = [PALETTE[i % len(PALETTE)] for i in range(k)]
            # min-max aggregation: where many samples share a pixel the envelope is drawn, so a chattering
            # signal shows its true extremes (the viewer's default, the average, hides them)
            self.static(entity, rr.SeriesLines(names=names, colors=colors, widths=[width] * k,
                                               aggregation_policy="minmax"))
        if t.size == 0:
            return
        self.rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                              columns=rr.Scalars.columns(scalars=values))

    def funnel(self, entity: str, t: np.ndarray, rho: np.ndarray, name: str = "rho") -> None:
        """±ρ as two grey lines on one entity (put it under the same path as the error it bounds)."""
        self.series(entity, t, np.column_stack([rho, -rho]), names=[f"+{name}", f"-{name}"],
                    colors=[(150, 150, 150)] * 2, width=1.0)

    def event(self, t: float, text: str, level: str = "info", entity: str = "events") -> None:
        self.rec.set_time(TIMELINE, duration=float(t))
        self.rec.log(entity, rr.TextLog(text, level=LEVELS.get(level, level)))

