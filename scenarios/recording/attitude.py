"""Rerun recording of an attitude run: the spacecraft in 3D, the funnels, the torques, the panels, the events."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pptc.status import Status
from sat_model.attitude import dcm_to_quat, mrp_error, mrp_to_quat
from sat_model.params import SatelliteParams
from scenarios.recording import PALETTE, TIMELINE, Recording
from scenarios.registry import RunOutput

__all__ = ["TABS", "attitude_blueprint", "record_attitude", "spacecraft_extent"]


def _box_half_sizes(mass: float, inertia) -> np.ndarray:
    """Half sizes of the uniform box with this mass and principal inertia (for display only)."""
    I = np.diag(np.asarray(inertia, dtype=float)) if np.ndim(inertia) == 2 else np.asarray(inertia, dtype=float)
    Ix, Iy, Iz = I
    sq = 6.0 / mass * np.array([Iy + Iz - Ix, Ix + Iz - Iy, Ix + Iy - Iz])
    return 0.5 * np.sqrt(np.maximum(sq, 1e-4))


def _quat_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """xyzw quaternions of rotations by angle (N,) about a fixed unit axis."""
    h = 0.5 * np.asarray(angle)
    return np.column_stack([np.outer(np.sin(h), axis), np.cos(h)])


def record_attitude(out: RunOutput, path: Path, recording_id: str, spawn: bool) -> None:
    """The spacecraft in 3D (hub, panels at their true hinge angles, body axes, boresight, the reference
    attitude as ghost axes), every funnel and signal per axis, and the run's events."""
    params: SatelliteParams = out.extra["params"]
    s = out.timeseries
    t = s["t"]
    if t.size == 0:
        return
    app = f"pptc-{out.extra.get('scenario', 'attitude')}"
    blueprint = attitude_blueprint(spacecraft_extent(params), wheels=bool(params.wheels), chain="z_chain" in s)
    with Recording(path, app, recording_id, blueprint=blueprint, spawn=spawn) as rec:
        _spacecraft(rec, params, s, t)
        _signals(rec, out, params, s, t)
        _events(rec, out, s, t)


# The tabs: (name, the origin of its view, or (root, title) for one view per axis, what it needs to have data)
_TAB_VIEWS = (
    ("torque [N m]", "/act/torque", None),
    ("e [deg]", ("/att/err", "e_{a} true and navigated, ±rho [deg]"), None),
    ("pointing [log10 deg]", "/att/pointing", None),
    ("knowledge [arcsec]", ("/nav/knowledge", "knowledge error {a} and the filter's ±3 sigma [arcsec]"), None),
    ("gyro bias [deg/h]", "/nav/bias", None),
    ("star tracker [arcsec]", "/nav/star_tracker", None),
    ("omega [deg/s]", "/att/omega", None),
    ("panels [rad]", "/flex", None),
    ("wheels [rad/s], detector [N m]", [("/act/wheels", "wheel speed relative to the hub [rad/s]; red: an isolated "
                                         "wheel, from its isolation (x) on; diamond: a wheel fault begins"),
                                        ("/act/fdir", "the detector's residual torque per wheel against ±threshold "
                                         "[N m]; red: an isolated wheel (its residual held)")], "wheels"),
    ("estimates", "/ctrl/estimates", "chain"),
    ("sigma1, sigma2", "/ctrl/gains", "chain"),
    ("z_i", "/ctrl/z", "chain"),
    ("omega_1", "/ctrl/omega", "chain"),
    ("u [rad/s^2]", "/ctrl/u", "chain"),
)
TABS = tuple(name for name, _, _ in _TAB_VIEWS)


def _tab_view(name: str, origin, legend: rrb.PlotLegend) -> rrb.TimeSeriesView | rrb.Vertical:
    """One tab: a view of ``origin``, for (root, title) a view per axis, for a list of (origin, title) one view each."""
    if isinstance(origin, str):
        return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=legend)
    if isinstance(origin, list):
        return rrb.Vertical(*[rrb.TimeSeriesView(origin=o, name=title, plot_legend=legend) for o, title in origin],
                            name=name)
    root, title = origin
    return rrb.Vertical(*[rrb.TimeSeriesView(origin=f"{root}/{a}", name=title.format(a=a), plot_legend=legend)
                          for a in "xyz"], name=name)


def attitude_blueprint(extent: float = 5.0, wheels: bool = False, chain: bool = True,
                       active_tab: str | None = None) -> rrb.Blueprint:
    """The layout: the 3D view and the events; the funnels as e/ρ per axis and as |e| against ρ on a log
    scale; the other signals in tabs (``active_tab``: one of :data:`TABS`, the first by default; the wheel tab,
    speeds and the detector's residuals, only with ``wheels``, the chain controllers' tabs only with ``chain``).

    ``extent`` is the spacecraft's largest distance from its centre [m]: the camera stands at about 2.0
    times that, so the spacecraft fills its view.
    """
    axes = "xyz"
    legend = rrb.PlotLegend(corner="RightBottom", visible=True)
    # no legends over the funnels: the names say what the colours are
    norm = [rrb.TimeSeriesView(origin=f"/att/norm/{a}", name=f"e_{a}/rho_{a}: true (blue), navigated (orange), ±1 "
                               "nominal funnel (grey), bent funnel (red)", axis_y=rrb.ScalarAxis(range=(-1.2, 1.2)),
                               plot_legend=rrb.PlotLegend(visible=False)) for a in axes]
    log = rrb.TimeSeriesView(origin="/att/log", name="log10 |e| per axis and log10 rho [deg]",
                             plot_legend=rrb.PlotLegend(corner="RightTop", visible=True))
    has = {None: True, "wheels": wheels, "chain": chain}
    tabs = {n: _tab_view(n, o, legend) for n, o, needs in _TAB_VIEWS if has[needs]}
    if active_tab is not None and active_tab not in tabs:
        raise ValueError(f"active_tab must be one of {tuple(tabs)}, got {active_tab!r}")
    d = 2.0 * extent
    eye = rrb.EyeControls3D(position=(0.55 * d, -0.7 * d, 0.45 * d), look_target=(0, 0, 0), eye_up=(0, 0, 1))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="/world", name="spacecraft (body axes RGB, reference axes gold)",
                                           eye_controls=eye),
                         rrb.TextLogView(origin="/events", name="events"), row_shares=[3, 1]),
            rrb.Vertical(*norm, log, row_shares=[1, 1, 1, 1.4]),
            rrb.Tabs(*tabs.values(), active_tab=list(tabs).index(active_tab) if active_tab else 0),
            column_shares=[2, 2, 2],
        ),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
        collapse_panels=True,
    )


def spacecraft_extent(params: SatelliteParams) -> float:
    """The largest distance of the drawn spacecraft from the body origin [m] (hub corner or panel tip)."""
    hub = float(np.linalg.norm(_box_half_sizes(params.hub.mass, params.hub.inertia_B)))
    tips = [float(np.linalg.norm(p.hinge_point_B)) + p.cm_distance + float(np.max(_box_half_sizes(p.mass, p.inertia_S)))
            for p in params.panels]
    return max([hub, 4.0, *tips])


def _wheel_arrow(w, color, label: str | None = None) -> rr.Arrows3D:
    """A wheel's spin axis, drawn at the wheel."""
    return rr.Arrows3D(vectors=[np.asarray(w.spin_axis_B) * 0.3], origins=[w.position_B], colors=[color],
                       labels=None if label is None else [label])


def _spacecraft(rec: Recording, params: SatelliteParams, s: dict, t: np.ndarray) -> None:
    """The static geometry, the body and reference attitudes, the panels at their true hinge angles."""
    rec.static("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    rec.static("/world/sc", rr.TransformAxes3D(2.0))
    rec.static("/world/sc/hub", rr.Boxes3D(half_sizes=[_box_half_sizes(params.hub.mass, params.hub.inertia_B)],
                                           colors=[(190, 190, 200)], fill_mode="solid"))
    rec.static("/world/sc/boresight", rr.Arrows3D(vectors=[[4.0, 0, 0]], origins=[[0, 0, 0]],
                                                  colors=[(255, 60, 0)], radii=0.04, labels=["boresight +x_B"]))
    isolated = _isolations(s)
    for j, w in enumerate(params.wheels):
        if j not in isolated:
            rec.static(f"/world/sc/wheels/{w.name}", _wheel_arrow(w, (80, 80, 255)))
            continue
        # an isolated wheel turns red at its isolation (logged on the timeline: static data would hide the change)
        k = isolated[j]
        for when, a in ((t[0], _wheel_arrow(w, (80, 80, 255))),
                        (t[k], _wheel_arrow(w, _FAILED, f"{w.name} isolated at {t[k]:g} s"))):
            rec.rec.set_time(TIMELINE, duration=float(when))
            rec.rec.log(f"/world/sc/wheels/{w.name}", a)
    # the reference: one colour (gold) apart from the RGB body axes and longer than them; no labels, which
    # Rerun draws at the arrows' middles, on top of the boresight's once the axes align (the view's name says)
    rec.static("/world/ref", rr.Arrows3D(vectors=np.eye(3) * 2.8, origins=np.zeros((3, 3)), colors=[(230, 180, 0)] * 3,
                                         radii=0.025))
    T_col = rr.TimeColumn("sim_time", duration=t)
    q_xyzw = s["q_BN"][:, [1, 2, 3, 0]]  # scalar-first q_BN → Rerun's xyzw; child (B) → parent (N)
    rec.rec.send_columns("/world/sc", indexes=[T_col], columns=rr.Transform3D.columns(quaternion=q_xyzw))
    q_RN = mrp_to_quat(s["sigma_RN"])[:, [1, 2, 3, 0]]
    rec.rec.send_columns("/world/ref", indexes=[T_col], columns=rr.Transform3D.columns(quaternion=q_RN))
    for j, p in enumerate(params.panels):
        base = f"/world/sc/{p.name}"
        R = p.dcm_BS
        half = _box_half_sizes(p.mass, p.inertia_S)
        # hinge frame: at the hinge point, axes (s1, s2, s3); the plate sits at d along s1
        q0 = dcm_to_quat(R.T)  # [S→B] rotation as q (scalar first) of [SB] = R^T
        rec.static(base, rr.Transform3D(translation=p.hinge_point_B,
                                        quaternion=rr.Quaternion(xyzw=q0[[1, 2, 3, 0]])))
        rec.static(f"{base}/flex/plate", rr.Boxes3D(centers=[[p.cm_distance, 0, 0]], half_sizes=[half],
                                                    colors=[(40, 60, 160)], fill_mode="solid"))
        # the true hinge angle: a right-handed rotation about s2 (the hinge frame's y axis)
        qf = _quat_about(np.array([0.0, 1.0, 0.0]), s["panel_angle"][:, j])
        rec.rec.send_columns(f"{base}/flex", indexes=[T_col], columns=rr.Transform3D.columns(quaternion=qf))


def _signals(rec: Recording, out: RunOutput, params: SatelliteParams, s: dict, t: np.ndarray) -> float | None:
    """Every time series; returns the ideal torque limit (None with wheels)."""
    cfg = out.extra["config"]
    axes = "xyz"
    pptc_run = "z_chain" in s  # a chain controller (pptc, dsc, ppc-exp) logged its signals
    deg = 180.0 / np.pi
    for i, a in enumerate(axes):
        rec.series(f"/att/err/{a}/e", t, s["e"][:, i] * deg, names=f"e_{a} true")
        rec.series(f"/att/err/{a}/e_nav", t, s["e_nav"][:, i] * deg, names=f"e_{a} navigated (the law's)",
                   colors=[(255, 170, 60)], width=1.0)
        rec.funnel(f"/att/err/{a}/funnel", t, s["rho"][:, i] * deg)
        if np.any(s["funnel_relaxation"][:, i] > 0):
            rec.series(f"/att/err/{a}/bent", t, _bent(s)[:, i : i + 1] * np.array([1.0, -1.0]) * deg,
                       names=["+rho bent", "-rho bent"], colors=[_BENT] * 2, width=1.0)
    _funnel_views(rec, s, t)
    _navigation(rec, s, t)
    rec.series("/att/pointing_deg", t, s["pointing_error_deg"], names="pointing error [deg]")
    rec.series("/att/pointing/log10_error", t, np.log10(np.maximum(s["pointing_error_deg"], 1e-9)),
               names="log10(pointing error / deg)")
    rec.series("/att/pointing/log10_target", t, np.full_like(t, np.log10(cfg.precision_deg)),
               names="log10(precision target)", colors=[(150, 150, 150)], width=1.0)
    lim = float(max(params.actuator.torque_limit)) if not params.wheels else None
    rec.series("/act/torque/applied", t, s["torque_B"], names=["tau_x", "tau_y", "tau_z"])
    if lim is not None:
        rec.series("/act/torque/limits", t, np.column_stack([np.full_like(t, lim), np.full_like(t, -lim)]),
                   names=["+limit", "-limit"], colors=[(150, 150, 150)] * 2, width=1.0)
    rec.series("/att/omega/body", t, s["omega_BN_B"] * deg, names=["wx", "wy", "wz"])
    rec.series("/att/omega/reference", t, s["omega_RN_B"] * deg, names=["wr_x", "wr_y", "wr_z"],
               colors=[(255, 160, 160), (160, 255, 160), (160, 160, 255)], width=1.0)
    rec.series("/flex/panel_angle", t, s["panel_angle"], names=[p.name for p in params.panels])
    if params.wheels:
        _wheels(rec, out.metrics.get("fdir"), params, s, t)
    if pptc_run:  # the chain controllers' signals (each logs its own)
        rec.series("/ctrl/z/z1", t, s["z_chain"][:, :, 0], names=["z1_x", "z1_y", "z1_z"])
        rec.series("/ctrl/z/z2", t, s["z_chain"][:, :, 1], names=["z2_x", "z2_y", "z2_z"])
        rec.series("/ctrl/omega/w1", t, s["omega_chain"][:, :, 0], names=["w1_x", "w1_y", "w1_z"])
        rec.series("/ctrl/u/u", t, s["u_chain"], names=["u_x", "u_y", "u_z"])
        if "sigma1" in s:
            rec.series("/ctrl/gains/sigma", t, np.column_stack([s["sigma1"], s["sigma2"]]),
                       names=["sigma1", "sigma2"])
        for k in range(2):
            rec.series(f"/ctrl/estimates/theta_hat{k + 1}", t, s["theta_hat_chain"][:, :, k],
                       names=[f"theta_hat{k + 1}_{a}" for a in axes])
        if "gamma_hat_chain" in s:
            rec.series("/ctrl/estimates/gamma_hat1", t, s["gamma_hat_chain"][:, :, 0],
                       names=[f"gamma_hat1_{a}" for a in axes])
        rec.series("/ctrl/estimates/r", t, s["r_chain"], names=[f"r_{a}" for a in axes])
    return lim


_BENT = (230, 60, 60)  # the bent funnel's colour
_FAILED = (255, 0, 0)  # an isolated wheel, from its isolation on
_FAULT = (255, 190, 0)  # where a wheel fault begins
_WHEEL_COLORS = [c for c in PALETTE if c != (214, 39, 40)]  # no red among the wheels: red marks the failed one


def _isolations(s: dict) -> dict[int, int]:
    """The first sample at which each wheel the detector isolated is isolated (wheel index → sample index)."""
    iso = s.get("wheel_isolated")
    if iso is None or iso.size == 0:
        return {}
    return {int(w): int(np.argmax(iso[:, w] > 0)) for w in np.flatnonzero(np.any(iso > 0, axis=0))}


def _mark(rec: Recording, entity: str, t: float, y: float, name: str, color, marker: str) -> None:
    """One named marker on a time-series plot."""
    rec.static(entity, rr.SeriesPoints(names=name, colors=[color], markers=marker, marker_sizes=6.0))
    rec.rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=[float(t)])],
                         columns=rr.Scalars.columns(scalars=[float(y)]))


def _wheels(rec: Recording, fdir: dict | None, params: SatelliteParams, s: dict, t: np.ndarray) -> None:
    """The wheel tab: each wheel's speed and the detector's residual against ±threshold × its motor limit; an isolated
    wheel red from its isolation on (a cross at it), a diamond where each wheel fault of the run begins."""
    names = [w.name for w in params.wheels]
    colors = [_WHEEL_COLORS[i % len(_WHEEL_COLORS)] for i in range(len(names))]
    rec.series("/act/wheels/speed", t, s["wheel_speed"], names=names, colors=colors)
    w_lim = np.array([w.speed_limit for w in params.wheels])
    hit = np.flatnonzero(np.any(np.abs(s["wheel_speed"]) >= 0.999 * w_lim, axis=1))
    if hit.size:
        rec.event(t[hit[0]], "wheel speed saturation", "warn")
    plots = {"/act/wheels": s["wheel_speed"]}
    if fdir is not None and s.get("fdir_residual") is not None:
        off = "" if fdir.get("enabled", True) else " (detector off)"
        rec.series("/act/fdir/residual", t, s["fdir_residual"], names=[f"{n}{off}" for n in names], colors=colors)
        thr = fdir["threshold_fraction"] * np.array([w.torque_limit for w in params.wheels])
        same = bool(np.all(thr == thr[0]))  # one pair of lines when every motor has the same limit
        thr, who = (thr[:1], [""]) if same else (thr, [f" {n}" for n in names])
        rec.series("/act/fdir/threshold", t, np.tile(np.column_stack([thr, -thr]).ravel(), (t.size, 1)),
                   names=[f"{sign}threshold{n}" for n in who for sign in "+-"],
                   colors=[(150, 150, 150)] * 2 * thr.size, width=1.0)
        plots["/act/fdir"] = s["fdir_residual"]
    _failed_wheels(rec, params, s, t, plots)


def _failed_wheels(rec: Recording, params: SatelliteParams, s: dict, t: np.ndarray, plots: dict) -> None:
    """On each plot (its root → its (N, W) values): an isolated wheel's line in red from its isolation on, a cross at
    the isolation, a diamond where each wheel fault of the run begins."""
    names = [w.name for w in params.wheels]
    for w, k in _isolations(s).items():
        for root, y in plots.items():
            rec.series(f"{root}/isolated/{names[w]}", t[k:], y[k:, w], names=f"{names[w]} isolated ({t[k]:g} s on)",
                       colors=[_FAILED], width=3.5)
            _mark(rec, f"{root}/isolation/{names[w]}", t[k], y[k, w], f"{names[w]} isolated at {t[k]:g} s", _FAILED,
                  "cross")
    for i, f in enumerate(params.faults):
        if getattr(f, "wheel", None) is None or f.start > t[-1]:
            continue
        k = min(int(np.searchsorted(t, f.start)), t.size - 1)
        for root, y in plots.items():
            _mark(rec, f"{root}/fault/{i}_{names[f.wheel]}", t[k], y[k, f.wheel],
                  f"{names[f.wheel]}: {f.kind} from {f.start:g} s", _FAULT, "diamond")


def _bent(s: dict) -> np.ndarray:
    """The funnel each axis was kept in (N, 3), rad: the nominal one plus its relaxation."""
    return s["rho"] + s["funnel_relaxation"]


def _funnel_views(rec: Recording, s: dict, t: np.ndarray) -> None:
    """The funnel readable at every t: e/ρ per axis inside ±1 (and ±ρ_bent/ρ where the funnel bent), and log10 |e|
    against log10 ρ and log10 ρ_bent (in degrees; |e| below a hundredth of the smallest ρ is drawn at that floor, so
    zero crossings do not plunge to −∞)."""
    deg = 180.0 / np.pi
    bent = _bent(s)
    for i, a in enumerate("xyz"):
        rec.series(f"/att/norm/{a}/e", t, s["e"][:, i] / s["rho"][:, i], names=f"e_{a}/rho_{a} true")
        rec.series(f"/att/norm/{a}/e_nav", t, s["e_nav"][:, i] / s["rho"][:, i],
                   names=f"e_{a}/rho_{a} navigated", colors=[(255, 170, 60)], width=1.0)
        rec.series(f"/att/norm/{a}/bounds", t, np.column_stack([np.ones_like(t), -np.ones_like(t)]),
                   names=["+1", "-1"], colors=[(150, 150, 150)] * 2, width=1.0)
        if np.any(s["funnel_relaxation"][:, i] > 0):
            r = bent[:, i] / s["rho"][:, i]
            rec.series(f"/att/norm/{a}/bent", t, np.column_stack([r, -r]), names=["+rho bent/rho", "-rho bent/rho"],
                       colors=[_BENT] * 2, width=1.0)
    rho = s["rho"] * deg
    floor = 0.01 * float(np.min(rho))
    log_e = np.log10(np.maximum(np.abs(s["e"]) * deg, floor))
    rec.series("/att/log/e", t, log_e, names=[f"log10 |e_{a}|" for a in "xyz"])
    same = bool(np.all(rho == rho[:, :1]))  # one line when the three funnels are equal
    rec.series("/att/log/rho", t, np.log10(rho[:, :1] if same else rho),
               names="log10 rho" if same else [f"log10 rho_{a}" for a in "xyz"],
               colors=[(120, 120, 120)] * (1 if same else 3), width=2.0)
    axes = [i for i in range(3) if np.any(s["funnel_relaxation"][:, i] > 0)]
    if axes:
        rec.series("/att/log/rho_bent", t, np.log10(bent[:, axes] * deg), names=[f"log10 rho_bent_{'xyz'[i]}"
                                                                                for i in axes],
                   colors=[_BENT] * len(axes), width=1.0)


def _navigation(rec: Recording, s: dict, t: np.ndarray) -> None:
    """The knowledge error (true − estimated attitude) against the filter's 3σ, the bias estimate, and each
    star-tracker sample's error against the true attitude at its time stamp."""
    arcsec = 180.0 / np.pi * 3600.0
    for i, a in enumerate("xyz"):
        rec.series(f"/nav/knowledge/{a}/error", t, s["knowledge_error_B"][:, i] * arcsec, names=f"knowledge error {a}")
        rec.funnel(f"/nav/knowledge/{a}/3sigma", t, s["attitude_3sigma_B"][:, i] * arcsec, name="3 sigma")
    deg_h = 180.0 / np.pi * 3600.0
    rec.series("/nav/bias/estimate", t, s["bias_hat_B"] * deg_h, names=["bias_x", "bias_y", "bias_z"])
    rec.series("/nav/bias/3sigma", t, s["bias_3sigma_B"] * deg_h, names=["3s_x", "3s_y", "3s_z"],
               colors=[(150, 150, 150)] * 3, width=1.0)
    stamp = s["star_tracker_time"]
    got = np.flatnonzero(np.isfinite(stamp))
    if got.size:
        dt = t[1] - t[0] if t.size > 1 else 1.0
        taken = np.clip(np.round(stamp[got] / dt).astype(int), 0, t.size - 1)
        err = 4.0 * mrp_error(s["star_tracker_sigma_BN"][got], s["sigma_BN"][taken])  # ≈ the rotation vector
        rec.series("/nav/star_tracker/error", t[taken], err * arcsec, names=["st_x", "st_y", "st_z"])


def _intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2], edges[1::2] - 1, strict=True))


def _saturation_events(rec: Recording, s: dict, t: np.ndarray) -> None:
    """Each interval in which the actuator cut the command (the deficit it reported), with its axes."""
    cut = s["torque_deficit_B"] != 0.0
    for a, b in _intervals(np.any(cut, axis=1)):
        axes = ", ".join("xyz"[i] for i in range(3) if np.any(cut[a : b + 1, i]))
        rec.event(t[a], f"actuator at its limit on {axes}: the command is cut (until {t[b]:.6g} s)", "warn")
        rec.event(t[b], f"actuator off its limit again (cut from {t[a]:.6g} s)")


def _bending_events(rec: Recording, s: dict, t: np.ndarray) -> None:
    """Where the funnel of each axis starts to bend, where its return to the nominal funnel begins and ends, and the
    re-initialisations (the error beyond even the bent funnel between two samples)."""
    phase, events = s["funnel_phase"], s["funnel_events"].astype(np.int64)
    for i, a in enumerate("xyz"):
        for k in np.flatnonzero(np.diff(phase[:, i]) != 0) + 1:
            what = {1.0: "bends (the schedule paused at the limit, or the error at the trigger)",
                    2.0: "starts its return to the nominal funnel", 0.0: "is nominal again"}[float(phase[k, i])]
            rec.event(t[k], f"funnel {a} {what}; wider by {s['funnel_relaxation'][k, i] * 180 / np.pi:.3g} deg",
                      "warn" if phase[k, i] == 1.0 else "info")
        for k in np.flatnonzero(events[:, i] & 4):
            rec.event(t[k], f"funnel {a} re-initialised: the error had left even the bent funnel", "warn")


def _events(rec: Recording, out: RunOutput, s: dict, t: np.ndarray) -> None:
    """T reached, a low funnel margin, the actuator at its limit, the funnel bending and returning, the faults and the
    detector, the end of the run and its status."""
    cfg = out.extra["config"]
    T = cfg.controller.T
    if t[-1] >= T:
        rec.event(T, f"prescribed time T = {T:g} s reached: pointing error "
                     f"{out.metrics.get('pointing_error_at_T_deg')} deg")
    margin = 1.0 - np.abs(s["e"]) / s["rho"]
    low = np.flatnonzero(np.min(margin, axis=1) < 0.05)
    if low.size:
        rec.event(t[low[0]], f"funnel margin below 5 % ({np.min(margin[low[0]]):.3f})", "warn")
    _saturation_events(rec, s, t)
    _bending_events(rec, s, t)
    _fault_events(rec, out, out.extra["params"], t)
    level = {Status.COMPLETED: "info", Status.TARGET_MISSED: "warn"}.get(out.status, "error")
    if out.status == Status.FUNNEL_BREACHED:
        rec.event(t[-1], f"funnel breached: {out.message}", "error")
    if out.status == Status.NON_FINITE:
        rec.event(t[-1], f"non-finite state: {out.message}", "error")
    rec.event(t[-1], f"run finished: status {out.status} ({out.message})", level)


_DEG_H = 180.0 / np.pi * 3600.0  # rad/s → deg/h


def _fault_text(f, params: SatelliteParams) -> str:
    """What a scheduled fault does, in words."""
    if f.kind in ("wheel_off", "wheel_stuck"):
        wheel = params.wheels[f.wheel].name
        if f.kind == "wheel_off":
            return f"wheel {wheel} off (its motor gives no torque)"
        return f"wheel {wheel} stuck (its bearing seized, time constant {f.time_constant:g} s)"
    if f.kind == "torque_drop":
        return f"torque drop: every actuator limit at {f.factor:g} × its value"
    if f.kind == "gyro_bias_step":
        return "gyro bias step of [" + ", ".join(f"{b * _DEG_H:.3g}" for b in f.bias_B) + "] deg/h (B axes)"
    if f.kind == "star_tracker_outage":
        return "star-tracker outage (no samples)"
    return f.kind


def _fault_events(rec: Recording, out: RunOutput, params: SatelliteParams, t: np.ndarray) -> None:
    """Every scheduled fault (and star-tracker outage window) at its start and its end, the detector's isolations
    (the delay from the fault's start, or a false alarm), the reallocation and the feasibility after it, and the wheel
    faults it missed, at the run's end."""
    t_end = float(t[-1])
    windows = [(f"fault: {_fault_text(f, params)}", f.start, f.end) for f in params.faults]
    windows += [("fault: star-tracker outage (no samples; a sensors.star_tracker.outages window)", a, b)
                for a, b in params.sensors.star_tracker.outages]
    for what, a, b in sorted(windows, key=lambda w: w[1]):
        if a > t_end:
            rec.event(t_end, f"{what}, scheduled from {a:g} s: after the run's end, never applied")
            continue
        span = f"for {b - a:g} s (until {b:g} s)" if math.isfinite(b) else "to the end of the run"
        rec.event(a, f"{what} from {a:g} s, {span}", "warn")
        if b <= t_end:
            rec.event(b, f"{what}: over after {b - a:g} s (from {a:g} s)")
    fdir = out.metrics.get("fdir")
    if fdir:
        _detector_events(rec, fdir, params, t_end)


def _detector_events(rec: Recording, fdir: dict, params: SatelliteParams, t_end: float) -> None:
    """The isolations, each followed by the allocation over the wheels left; the feasibility after the last; the
    missed wheel faults at ``t_end``."""
    names = [w.name for w in params.wheels]
    out_of_use = []
    detections = sorted(fdir["detections"], key=lambda d: d["at_s"])
    for d in detections:
        at = d["at_s"]
        if d["false_alarm"]:
            rec.event(at, f"detector: wheel {d['name']} isolated at {at:g} s: a false alarm (no fault of this wheel)",
                      "warn")
        else:
            rec.event(at, f"detector: wheel {d['name']} isolated at {at:g} s, {d['delay_s']:.3g} s after its fault "
                          f"({d['fault']}) began", "warn")
        out_of_use.append(d["name"])
        rec.event(at, f"reallocation: allocation over wheels {', '.join(n for n in names if n not in out_of_use)} "
                      f"({', '.join(out_of_use)} isolated)")
    if detections and fdir.get("feasibility_after"):
        rec.event(detections[-1]["at_s"], f"feasibility with the wheels left: {fdir['feasibility_after']}",
                  "info" if fdir.get("feasible_after") else "warn")
    for m in fdir["missed"]:
        rec.event(t_end, f"detector: missed the fault of wheel {m['name']} ({m['fault']} from {m['start_s']:g} s): "
                         "never isolated", "error")
