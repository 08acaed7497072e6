"""Rerun recordings of the paper examples (Example 1: Fig. 1; Example 2: Figs. 2-4 with the baselines)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun.blueprint as rrb

from pptc.status import Status
from scenarios.recording import PALETTE, Recording
from scenarios.registry import RunOutput

__all__ = ["record_example1", "record_example2"]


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


def record_example2(out: RunOutput, path: Path, recording_id: str, spawn: bool) -> None:
    """The signals of the paper's Figs. 2-4 for every controller in one recording, baselines beside the
    proposed law: e with ρ, x₁ with y_d, x₂, u, ξ and r, ω₁, the estimates, σ₁ and σ₂; events."""
    names = [k.split("/")[0] for k in out.timeseries if k.endswith("/t") and "/" in k]
    views = [("/e", "e(t) and the paper's ±rho(t)"), ("/x1", "x1(t) and y_d(t)"), ("/x2", "x2(t)"),
             ("/u", "control u(t)"), ("/dyn", "xi(t) and dynamic signal r(t)"), ("/w1", "filter error omega_1(t)"),
             ("/estimates", "estimates theta_hat_1, theta_hat_2, gamma_hat_1"), ("/gains", "sigma1(t), sigma2(t)")]
    tsv = [rrb.TimeSeriesView(origin=o, name=n, plot_legend=rrb.PlotLegend(visible=True)) for o, n in views]
    bp = rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*tsv[:4]),
                       rrb.Vertical(*tsv[4:], rrb.TextLogView(origin="/events", name="events"))),
        rrb.TimePanel(timeline="sim_time"), collapse_panels=True,
    )
    with Recording(path, "pptc-paper-ex2", recording_id, blueprint=bp, spawn=spawn) as rec:
        for j, name in enumerate(names):
            ts = {k.split("/", 1)[1]: v for k, v in out.timeseries.items() if k.startswith(name + "/")}
            t = ts["t"]
            col = [PALETTE[j % len(PALETTE)]]
            rec.series(f"/e/{name}", t, ts["e"], names=f"e, {name}", colors=col)
            rec.series(f"/x1/{name}", t, ts["x1"], names=f"x1, {name}", colors=col)
            rec.series(f"/x2/{name}", t, ts["x2"], names=f"x2, {name}", colors=col)
            rec.series(f"/u/{name}", t, ts["u"], names=f"u, {name}", colors=col)
            rec.series(f"/dyn/r/{name}", t, ts["r"], names=f"r, {name}", colors=col)
            rec.series(f"/dyn/xi/{name}", t, ts["xi"], names=f"xi, {name}", colors=col, width=1.0)
            rec.series(f"/w1/{name}", t, ts["w1"], names=f"omega_1, {name}", colors=col)
            for est in ("theta_hat1", "theta_hat2", "gamma_hat1"):
                if est in ts:
                    rec.series(f"/estimates/{name}/{est}", t, ts[est], names=f"{est}, {name}", colors=col)
            if "sigma1" in ts:
                rec.series(f"/gains/{name}", t, np.column_stack([ts["sigma1"], ts["sigma2"]]),
                           names=[f"sigma1, {name}", f"sigma2, {name}"], colors=col * 2)
            m = out.metrics.get(name, {})
            level = "info" if m.get("status") == Status.COMPLETED else "error"
            rec.event(t[-1], f"{name}: run finished, status {m.get('status')}", level)
            if name == "proposed":
                rec.funnel("/e/funnel", t, ts["rho"])
                rec.series("/x1/y_d", t, 0.5 * (np.sin(t) + np.sin(0.5 * t)), names="y_d", colors=[(0, 0, 0)])
                margin = 1.0 - np.abs(ts["e"]) / ts["rho"]
                low = np.flatnonzero(margin < 0.05)
                if low.size:
                    rec.event(t[low[0]], f"{name}: funnel margin below 5 %", "warn")
        T = out.extra.get("T")
        if T is not None:
            rec.event(T, f"prescribed time T = {T:g} s reached")
