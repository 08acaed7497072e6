"""Rerun recordings of the paper examples (Example 1: Fig. 1; Example 2: Figs. 2-4 with the baselines)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun.blueprint as rrb
import rerun.encodings as enc

from pptc.status import Status
from scenarios.recording import PALETTE, Recording
from scenarios.registry import RunOutput

__all__ = ["EX2_TABS", "example2_blueprint", "example2_series", "record_example1", "record_example2"]


def record_example1(out: RunOutput, path: Path, recording_id: str, spawn: bool) -> None:
    """The signals of the paper's Fig. 1 for every σ̄ in one recording: x with ±ρ, u, ϑ̂; σ₁, σ₂; events."""
    keys = [k.split("/")[0] for k in out.timeseries if k.endswith("/t")]
    bp = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/x", name="x(t) inside ±rho(t)"),
                rrb.TimeSeriesView(origin="/u", name="control u(t)"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/theta_hat", name="estimate theta_hat(t)"),
                rrb.TimeSeriesView(origin="/gains", name="sigma1(t), sigma2(t)"),
                rrb.TextLogView(origin="/events", name="events"),
                row_shares=[2, 2, 1],
            ),
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )
    with Recording(path, "pptc-paper-ex1", recording_id, blueprint=bp, spawn=spawn) as rec:
        for j, key in enumerate(keys):
            ts = {name: out.timeseries[f"{key}/{name}"] for name in ("t", "x", "u", "rho", "theta_hat", "sigma1",
                                                                     "sigma2")}
            t = ts["t"]
            color = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40)][j % 4]
            rec.series(f"/x/sigma_bar_{key}", t, ts["x"], names=f"x, sigma_bar={key}", colors=[color])
            rec.series(f"/u/sigma_bar_{key}", t, ts["u"], names=f"u, sigma_bar={key}", colors=[color])
            rec.series(f"/theta_hat/sigma_bar_{key}", t, ts["theta_hat"], names=f"theta_hat, sigma_bar={key}",
                       colors=[color])
            rec.series(f"/gains/sigma_bar_{key}", t, np.column_stack([ts["sigma1"], ts["sigma2"]]),
                       names=[f"sigma1, sigma_bar={key}", f"sigma2, sigma_bar={key}"], colors=[color, color])
            if j == 0:
                rec.funnel("/x/funnel", t, ts["rho"])
            margin = 1.0 - np.abs(ts["x"]) / ts["rho"]
            low = np.flatnonzero(margin < 0.05)
            if low.size:
                rec.event(t[low[0]], f"sigma_bar={key}: funnel margin below 5 % ({margin[low[0]]:.3f})", "warn")
            m = out.metrics.get(key, {})
            level = "info" if m.get("status") == Status.COMPLETED else "error"
            rec.event(t[-1], f"sigma_bar={key}: run finished, status {m.get('status')}", level)
        T = out.extra.get("T")
        if T is not None:
            rec.event(T, f"prescribed time T = {T:g} s reached")


EX2_TABS = ("Fig. 2: e, x1, x2", "Fig. 3: u, xi, r", "Fig. 4: omega_1, estimates, sigma", "baselines and ablations",
            "events")
COMPARED = ("proposed", "dsc")  # the paper's figures: the proposed law against the adaptive DSC


def _y_range(ts: dict[str, dict], names, key: str, t_from: float = 0.0, also=(), top: float = 0.1
             ) -> tuple[float, float]:
    """The y range that holds ``key`` of the controllers ``names`` for t ≥ ``t_from`` (and the values
    ``also``), with 10 % room below and ``top`` above; the rest is a drag away in the viewer."""
    vals = [np.asarray(ts[n][key])[ts[n]["t"] >= t_from] for n in names if n in ts and key in ts[n]]
    vals = [v[np.isfinite(v)] for v in vals] + [np.asarray(also, dtype=float)]
    v = np.concatenate([x.ravel() for x in vals])
    if v.size == 0:
        return (-1.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    return (lo - 0.1 * span, hi + top * span)


def _view(origin: str, name: str, contents=None, y=None, legend: str | None = "RightTop", x=None) -> rrb.TimeSeriesView:
    """A time-series view; ``contents`` limits it to some entities, ``y`` fixes its y range, ``x`` its time
    span, ``legend`` is the legend's corner (None: no legend)."""
    kw = {} if contents is None else {"contents": contents}
    if x is not None:
        kw["axis_x"] = rrb.TimeAxis(view_range=rr_time_range(*x))
    return rrb.TimeSeriesView(origin=origin, name=name, axis_y=None if y is None else rrb.ScalarAxis(range=y),
                              plot_legend=rrb.PlotLegend(corner=legend or "RightTop", visible=legend is not None), **kw)


def rr_time_range(t0: float, t1: float) -> enc.TimeRange:
    """The time span [t0, t1] s of a view's x axis."""
    return enc.TimeRange(start=enc.TimeRangeBoundary.absolute(seconds=t0),
                         end=enc.TimeRangeBoundary.absolute(seconds=t1))


def _select(root: str, names, *extra: str) -> list[str]:
    """View contents: the controllers ``names`` under ``root`` and the single entities ``extra`` there."""
    return [f"+ {root}/{n}/**" for n in names] + [f"+ {root}/{e}" for e in extra]


def example2_blueprint(ts: dict[str, dict], T: float, rho_T: float, active_tab: str | None = None) -> rrb.Blueprint:
    """One tab per figure of the paper (the proposed law against the DSC), one for the other controllers,
    one for the events. The y ranges are set from the run (:func:`_y_range`) so that no t = 0 transient flattens
    a plot; the funnel's first 2T has its own view."""
    cmp_ = [n for n in COMPARED if n in ts]
    others = [n for n in ts if n not in COMPARED] + (["proposed"] if "proposed" in ts else [])
    e_late = _y_range(ts, cmp_, "e", T, also=(rho_T, -rho_T))
    fig2 = rrb.Horizontal(
        rrb.Vertical(
            _view("/e", f"e and ±rho, first {2 * T:g} s", _select("/e", cmp_, "funnel"), x=(0.0, 2 * T)),
            _view("/e", "e and ±rho, whole run (y: after T; colours as above)", _select("/e", cmp_, "funnel"), y=e_late,
                  legend=None)),
        rrb.Vertical(
            _view("/x1", "x1 and y_d", _select("/x1", cmp_, "y_d"), legend="LeftBottom"),
            _view("/x2", "x2", _select("/x2", cmp_), legend="RightBottom")),
        name=EX2_TABS[0])
    fig3 = rrb.Vertical(
        _view("/u", "control u", _select("/u", cmp_), legend="RightBottom"),
        _view("/dyn", "unmodeled dynamics xi and dynamic signal r", _select("/dyn/r", cmp_) + _select("/dyn/xi", cmp_),
              legend="RightBottom"),
        name=EX2_TABS[1])
    fig4 = rrb.Vertical(
        _view("/w1", "filter error omega_1", _select("/w1", cmp_), legend="RightBottom",
              y=_y_range(ts, cmp_, "w1", 0.1 * T)),
        _view("/estimates", "estimates of the proposed law: gamma_hat_1, theta_hat_1, theta_hat_2",
              ["+ /estimates/proposed/**"], legend="LeftTop"),
        _view("/gains", "sigma1 and sigma2 of the proposed law", ["+ /gains/proposed"], legend="RightTop",
              y=_y_range(ts, ["proposed"], "sigma1", top=0.3)),  # room for the legend above sigma_bar
        name=EX2_TABS[2])
    t_end = max(float(v["t"][-1]) for v in ts.values())
    room = (0.0, 1.3 * t_end)  # empty time on the right, where the legend of many controllers goes
    rest = rrb.Grid(
        _view("/norm", f"e/rho, each in its own funnel (±1), first {2 * T:g} s", _select("/norm", others, "bounds"),
              y=(-1.2, 1.2), x=(0.0, 2 * T), legend=None),
        _view("/norm", "e/rho, whole run", _select("/norm", others, "bounds"), y=(-1.2, 1.2), x=room),
        _view("/u", "control u (y: after T)", _select("/u", others), y=_y_range(ts, others, "u", T), x=room),
        _view("/w1", "filter error omega_1 (y: after T)", _select("/w1", others), y=_y_range(ts, others, "w1", T),
              x=room),
        grid_columns=2, name=EX2_TABS[3])
    if active_tab is not None and active_tab not in EX2_TABS:
        raise ValueError(f"active_tab must be one of {EX2_TABS}, got {active_tab!r}")
    return rrb.Blueprint(
        rrb.Tabs(fig2, fig3, fig4, rest, rrb.TextLogView(origin="/events", name=EX2_TABS[4]),
                 active_tab=EX2_TABS.index(active_tab) if active_tab else 0),
        rrb.TimePanel(timeline="sim_time", state="collapsed"), collapse_panels=True,
    )


def example2_series(timeseries: dict) -> dict[str, dict]:
    """Each controller's signals (``"name/signal"`` keys of a run's time series), by name, in run order."""
    names = [k.split("/")[0] for k in timeseries if k.endswith("/t") and "/" in k]
    return {n: {k.split("/", 1)[1]: v for k, v in timeseries.items() if k.startswith(n + "/")} for n in names}


def record_example2(out: RunOutput, path: Path, recording_id: str, spawn: bool) -> None:
    """The signals of the paper's Figs. 2-4 for every controller in one recording, baselines beside the
    proposed law: e with ρ (and e/ρ), x₁ with y_d, x₂, u, ξ and r, ω₁, the estimates, σ₁ and σ₂; events."""
    ts = example2_series(out.timeseries)
    T = float(out.extra.get("T", 0.5))
    rho_T = float(ts["proposed"]["rho"][-1]) if "proposed" in ts else 0.0
    with Recording(path, "pptc-paper-ex2", recording_id, blueprint=example2_blueprint(ts, T, rho_T),
                   spawn=spawn) as rec:
        for j, (name, s) in enumerate(ts.items()):
            _example2_controller(rec, name, s, [PALETTE[j % len(PALETTE)]], out.metrics.get(name, {}))
        if ts:
            t = next(iter(ts.values()))["t"]
            rec.series("/norm/bounds", t, np.column_stack([np.ones_like(t), -np.ones_like(t)]), names=["+1", "-1"],
                       colors=[(150, 150, 150)] * 2, width=1.0)
        rec.event(T, f"prescribed time T = {T:g} s reached")


def _example2_controller(rec: Recording, name: str, ts: dict, col: list, metrics: dict) -> None:
    """One controller's series and events."""
    t = ts["t"]
    rec.series(f"/e/{name}", t, ts["e"], names=name, colors=col)
    rec.series(f"/norm/{name}", t, ts["e"] / ts["rho"], names=name, colors=col)
    rec.series(f"/x1/{name}", t, ts["x1"], names=name, colors=col)
    rec.series(f"/x2/{name}", t, ts["x2"], names=name, colors=col)
    rec.series(f"/u/{name}", t, ts["u"], names=name, colors=col)
    rec.series(f"/dyn/r/{name}", t, ts["r"], names=f"r, {name}", colors=col)
    rec.series(f"/dyn/xi/{name}", t, ts["xi"], names=f"xi, {name}", colors=[tuple(c // 2 + 100 for c in col[0])],
               width=1.0)
    rec.series(f"/w1/{name}", t, ts["w1"], names=name, colors=col)
    for k, est in enumerate(("gamma_hat1", "theta_hat1", "theta_hat2")):
        if est in ts:
            rec.series(f"/estimates/{name}/{est}", t, ts[est], names=f"{est}, {name}", colors=[PALETTE[k]])
    if "sigma1" in ts:
        rec.series(f"/gains/{name}", t, np.column_stack([ts["sigma1"], ts["sigma2"]]),
                   names=[f"sigma1, {name}", f"sigma2, {name}"], colors=[PALETTE[0], PALETTE[1]])
    margin = 1.0 - np.abs(ts["e"]) / ts["rho"]
    low = np.flatnonzero(margin < 0.05)
    if low.size:
        rec.event(t[low[0]], f"{name}: funnel margin below 5 % ({margin[low[0]]:.3f})", "warn")
    if name == "proposed":
        rec.funnel("/e/funnel", t, ts["rho"])
        rec.series("/x1/y_d", t, 0.5 * (np.sin(t) + np.sin(0.5 * t)), names="y_d", colors=[(0, 0, 0)])
    level = "info" if metrics.get("status") == Status.COMPLETED else "error"
    rec.event(t[-1], f"{name}: run finished, status {metrics.get('status')}", level)
