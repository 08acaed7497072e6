"""Basilisk version of the flexible-spacecraft step slew, for timing side by side with ours.

Run it with the interpreter of the Basilisk venv (the project's own venv has no Basilisk)::

    python -m venv bsk-venv && bsk-venv/bin/pip install bsk    # once, apart from the project's venv
    bsk-venv/bin/python benchmarks/basilisk_slew.py [--t-final 100] [--period 0.001] [--save PATH.npz]
    bsk-venv/bin/python benchmarks/basilisk_slew.py --open-loop TX TY TZ TEND [--t-final 20] [--save PATH.npz]

It imports only Basilisk and numpy (nothing from pptc, sat_model or scenarios), so another
benchmark can run it as a subprocess. The last line it prints is::

    BASILISK_JSON {"t_final": ..., "period": ..., "import_s": ..., "setup_s": ..., "simulate_s": ...,
                   "process_s": ..., "final_error_deg": ..., "samples": ...}

What is modelled (the default spacecraft of scenarios/configs/default_spacecraft.toml):

* Hub: ``spacecraft.Spacecraft``, 750 kg, inertia diag(900, 800, 600) kg m^2 about the hub centre
  of mass, which is the origin of B (``r_BcB_B = 0``). Free space: no gravity body, no orbit. It
  starts at rest with sigma_BN = 0.
* Two rigid panels, ``hingedRigidBodyStateEffector``: 50 kg each, hinged at (0, +-1, 0) m, centre
  of mass 2 m from the hinge along +-y_B, hinge axis +z_B, inertia (16.677, 66.68, 83.33) kg m^2 in
  the panel frame, k = 6740 N m/rad, c = 53.6 N m s/rad.
  The frames follow docs/sat_model.md, "Comparing with another simulator (e.g. Basilisk)". Our panel
  frame has s1 = hinge -> CM, s2 = hinge axis, s3 = s1 x s2. Basilisk puts the CM at -d h1, so
  dcm_HB has the rows (-s1, s2, -s3), IPntS_S is our inertia with I12 and I23 negated (zero here),
  and k, c and the angles keep their sign.
* Dynamics: RK4 (``svIntegrators.svIntegratorRK4``) at a 1 ms dynamics task period.
* Flight software, at the ``--period`` task period: ``simpleNav`` without noise, ``inertial3D``
  with sigma_R0N = (0, 0, tan(60 deg / 4)) (a 60 deg step about +z), ``attTrackingError`` and
  ``mrpFeedback`` (K = 150 N m, P = 400 N m s, Ki = -1, so no integral term). Its vehicle
  configuration holds the locked-panel inertia about the system CM,
  diag(1966.66, 833.354, 1633.36) kg m^2. The torque reaches the hub through ``extForceTorque``
  (``cmdTorqueInMsg``) and is held until the next FSW update. No actuator saturation is modelled
  (the default spacecraft's 40 N m per-axis limit is not applied here).
* Recording: a recorder on ``scStateOutMsg`` in the FSW task, i.e. one attitude sample per control
  step (t = 0, period, ..., t_final). With ``--save`` there is also one on each panel's
  ``hingedRigidBodyOutMsg`` (theta, thetaDot), at the same period (not there otherwise, so that the
  timings stay those of the attitude loop alone).

Options:

* ``--save PATH.npz`` writes the recorded series with ``np.savez``: ``t`` (s, shape (N,)),
  ``sigma_BN`` (N, 3), ``omega_BN_B`` (N, 3, rad/s, B frame), ``panel_angle`` (N, 2, rad; columns
  panel_pos_y, panel_neg_y) and ``panel_rate`` (N, 2, rad/s). The panel angles are Basilisk's
  theta, which with the frames above is already our hinge angle (same sign, docs/sat_model.md), so
  no conversion is applied.
* ``--open-loop TX TY TZ TEND`` replaces the flight software by a constant body torque
  (TX, TY, TZ) N m about the hub origin (``extForceTorque.extTorquePntB_B``), applied from t = 0 to
  TEND s and zero after. The simulation runs in two segments (to TEND, then to ``--t-final``), the
  torque being zeroed in between, so the RK4 step ending at TEND still has the torque and the next
  one has none. TEND must be a whole multiple of the 1 ms dynamics step. The FSW task then holds
  only the recorders; ``final_error_deg`` is the principal angle of the last sigma_BN (from the
  initial attitude, there being no target) and the JSON line also has ``"open_loop": [TX, TY, TZ, TEND]``.

Timings: ``import_s`` covers the Basilisk imports, ``setup_s`` the building and
InitializeSimulation, ``simulate_s`` ExecuteSimulation alone and ``process_s`` everything since the
first line of this script. ``final_error_deg`` is the principal angle between the last recorded
sigma_BN and sigma_R0N.
"""

import time

_T_START = time.perf_counter()

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402

import numpy as np  # noqa: E402
from Basilisk.architecture import messaging  # noqa: E402
from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback  # noqa: E402
from Basilisk.simulation import (  # noqa: E402
    extForceTorque,
    hingedRigidBodyStateEffector,
    simpleNav,
    spacecraft,
    svIntegrators,
)
from Basilisk.utilities import SimulationBaseClass, macros  # noqa: E402

_T_IMPORTED = time.perf_counter()

DYN_STEP = 0.001  # s, dynamics task period (RK4 step)

HUB_MASS = 750.0
HUB_INERTIA = np.diag([900.0, 800.0, 600.0])

PANEL_MASS = 50.0
PANEL_D = 2.0
PANEL_INERTIA_S = np.diag([16.677, 66.68, 83.33])  # ours, (s1, s2, s3) axes
PANEL_K = 6740.0
PANEL_C = 53.6

K_GAIN = 150.0
P_GAIN = 400.0
LOCKED_INERTIA = np.diag([1966.66, 833.354, 1633.36])  # about the system CM, panels locked at zero
SIGMA_TARGET = np.array([0.0, 0.0, math.tan(math.radians(60.0) / 4.0)])


def panel_to_basilisk(hinge_point_B, s1_B, s2_B, inertia_S):
    """Map one of our panels to Basilisk's (r_HB_B, dcm_HB, IPntS_S), as in docs/sat_model.md."""
    s1 = np.asarray(s1_B, dtype=float)
    s2 = np.asarray(s2_B, dtype=float)
    s3 = np.cross(s1, s2)
    dcm_HB = np.vstack([-s1, s2, -s3])
    flip = np.diag([-1.0, 1.0, -1.0])  # axes (-s1, s2, -s3): flips the signs of I12 and I23
    inertia_H = flip @ np.asarray(inertia_S, dtype=float) @ flip
    r_HB_B = np.asarray(hinge_point_B, dtype=float).reshape(3, 1)
    return r_HB_B, dcm_HB, inertia_H


def make_panel(tag, hinge_point_B, s1_B, s2_B):
    r_HB_B, dcm_HB, inertia_H = panel_to_basilisk(hinge_point_B, s1_B, s2_B, PANEL_INERTIA_S)
    panel = hingedRigidBodyStateEffector.HingedRigidBodyStateEffector()
    panel.ModelTag = tag
    panel.mass = PANEL_MASS
    panel.d = PANEL_D
    panel.k = PANEL_K
    panel.c = PANEL_C
    panel.IPntS_S = inertia_H.tolist()
    panel.r_HB_B = r_HB_B.tolist()
    panel.dcm_HB = dcm_HB.tolist()
    panel.thetaInit = 0.0
    panel.thetaDotInit = 0.0
    return panel


def mrp_to_quat(sigma):
    """Short or long MRP set(s) -> scalar-first unit quaternion(s)."""
    sigma = np.asarray(sigma, dtype=float)
    s2 = np.sum(sigma * sigma, axis=-1, keepdims=True)
    return np.concatenate([1.0 - s2, 2.0 * sigma], axis=-1) / (1.0 + s2)


def principal_angle_deg(sigma_a, sigma_b):
    """Principal rotation angle between two attitudes given as MRPs, in degrees."""
    qa = mrp_to_quat(sigma_a)
    qb = mrp_to_quat(sigma_b)
    # relative quaternion q_b^-1 * q_a: scalar part and vector part
    w = qb[0] * qa[0] + np.dot(qb[1:], qa[1:])
    v = qb[0] * qa[1:] - qa[0] * qb[1:] - np.cross(qb[1:], qa[1:])
    return math.degrees(2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w))))


def build(t_final, period, open_loop=None, record_hinges=False):
    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("slewProcess")
    dyn_task, fsw_task = "dynTask", "fswTask"
    # the dynamics task runs first at every shared time, so the FSW sees the freshly integrated state
    proc.addTask(sim.CreateNewTask(dyn_task, macros.sec2nano(DYN_STEP)), 20)
    proc.addTask(sim.CreateNewTask(fsw_task, macros.sec2nano(period)), 10)

    # --- dynamics: hub, panels, external torque, RK4 ---
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "flexSat"
    sc.hub.mHub = HUB_MASS
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = HUB_INERTIA.tolist()
    sc.hub.sigma_BNInit = [[0.0], [0.0], [0.0]]
    sc.hub.omega_BN_BInit = [[0.0], [0.0], [0.0]]
    sc.hub.r_CN_NInit = [[0.0], [0.0], [0.0]]
    sc.hub.v_CN_NInit = [[0.0], [0.0], [0.0]]
    integrator = svIntegrators.svIntegratorRK4(sc)
    sc.setIntegrator(integrator)

    panels = [
        make_panel("panel_pos_y", (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
        make_panel("panel_neg_y", (0.0, -1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    ]
    for panel in panels:
        sc.addStateEffector(panel)

    ext = extForceTorque.ExtForceTorque()
    ext.ModelTag = "controlTorque"
    if open_loop is not None:
        ext.extTorquePntB_B = [[float(open_loop[0])], [float(open_loop[1])], [float(open_loop[2])]]
    sc.addDynamicEffector(ext)

    # within the dynamics task: read the latest command first, then integrate up to the task time
    sim.AddModelToTask(dyn_task, ext, ModelPriority=300)
    for panel in panels:
        sim.AddModelToTask(dyn_task, panel, ModelPriority=200)
    sim.AddModelToTask(dyn_task, sc, ModelPriority=100)

    # --- flight software: nav -> reference -> tracking error -> control (closed loop only) ---
    fsw_models = ()
    if open_loop is None:
        nav = simpleNav.SimpleNav()
        nav.ModelTag = "simpleNav"  # no noise matrix set: perfect navigation

        ref = inertial3D.inertial3D()
        ref.ModelTag = "inertial3D"
        ref.sigma_R0N = SIGMA_TARGET.tolist()

        err = attTrackingError.attTrackingError()
        err.ModelTag = "attTrackingError"

        ctrl = mrpFeedback.mrpFeedback()
        ctrl.ModelTag = "mrpFeedback"
        ctrl.K = K_GAIN
        ctrl.P = P_GAIN
        ctrl.Ki = -1.0  # negative: integral feedback off

        veh = messaging.VehicleConfigMsgPayload()
        veh.ISCPntB_B = LOCKED_INERTIA.flatten().tolist()
        veh_msg = messaging.VehicleConfigMsg().write(veh)

        for prio, model in zip((400, 300, 200, 100), (nav, ref, err, ctrl), strict=True):
            sim.AddModelToTask(fsw_task, model, ModelPriority=prio)

        nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
        err.attNavInMsg.subscribeTo(nav.attOutMsg)
        err.attRefInMsg.subscribeTo(ref.attRefOutMsg)
        ctrl.guidInMsg.subscribeTo(err.attGuidOutMsg)
        ctrl.vehConfigInMsg.subscribeTo(veh_msg)
        ext.cmdTorqueInMsg.subscribeTo(ctrl.cmdTorqueOutMsg)
        fsw_models = (nav, ref, err, ctrl, veh, veh_msg)

    # one attitude sample per control step (and, for --save only, one hinge sample per panel)
    rec = sc.scStateOutMsg.recorder(macros.sec2nano(period))
    sim.AddModelToTask(fsw_task, rec, ModelPriority=0)
    hinge_recs = []
    if record_hinges:
        hinge_recs = [panel.hingedRigidBodyOutMsg.recorder(macros.sec2nano(period)) for panel in panels]
    for hrec in hinge_recs:
        sim.AddModelToTask(fsw_task, hrec, ModelPriority=0)

    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(t_final))
    # keep Python references to everything the C++ side points at
    keep = (sc, integrator, panels, ext, fsw_models, hinge_recs)
    return sim, rec, hinge_recs, ext, keep


def execute(sim, ext, t_final, open_loop):
    """Run to t_final; open loop: to TEND with the torque, zero it, then on to t_final."""
    if open_loop is not None and 0.0 < open_loop[3] < t_final:
        sim.ConfigureStopTime(macros.sec2nano(open_loop[3]))
        sim.ExecuteSimulation()
        ext.extTorquePntB_B = [[0.0], [0.0], [0.0]]
        sim.ConfigureStopTime(macros.sec2nano(t_final))
    sim.ExecuteSimulation()


def save_series(path, rec, hinge_recs):
    """The recorded series (one row per control step) into an npz; panel angles in our convention."""
    t = np.asarray(rec.times(), dtype=float) * macros.NANO2SEC
    panel_angle = np.column_stack([np.asarray(h.theta, dtype=float) for h in hinge_recs])
    panel_rate = np.column_stack([np.asarray(h.thetaDot, dtype=float) for h in hinge_recs])
    np.savez(
        path,
        t=t,
        sigma_BN=np.asarray(rec.sigma_BN, dtype=float),
        omega_BN_B=np.asarray(rec.omega_BN_B, dtype=float),
        panel_angle=panel_angle,
        panel_rate=panel_rate,
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-final", type=float, default=100.0, help="simulated time, s (default 100)")
    parser.add_argument("--period", type=float, default=0.001, help="FSW task period, s (default 0.001)")
    parser.add_argument("--save", metavar="PATH.npz", help="save t, sigma_BN, omega_BN_B, panel_angle (np.savez)")
    parser.add_argument(
        "--open-loop",
        nargs=4,
        type=float,
        metavar=("TX", "TY", "TZ", "TEND"),
        help="no FSW: constant body torque (TX, TY, TZ) N m from t = 0 to TEND s, zero after",
    )
    args = parser.parse_args(argv)
    if args.period < DYN_STEP or abs(args.period / DYN_STEP - round(args.period / DYN_STEP)) > 1e-9:
        parser.error(f"--period must be a whole multiple of the {DYN_STEP} s dynamics step")
    open_loop = args.open_loop
    if open_loop is not None:
        t_end = open_loop[3]
        if t_end < 0.0 or abs(t_end / DYN_STEP - round(t_end / DYN_STEP)) > 1e-9:
            parser.error(f"--open-loop TEND must be >= 0 and a whole multiple of the {DYN_STEP} s dynamics step")

    t0 = time.perf_counter()
    sim, rec, hinge_recs, ext, keep = build(args.t_final, args.period, open_loop, record_hinges=bool(args.save))
    t1 = time.perf_counter()
    execute(sim, ext, args.t_final, open_loop)
    t2 = time.perf_counter()

    sigma = np.asarray(rec.sigma_BN)
    target = SIGMA_TARGET if open_loop is None else np.zeros(3)
    final_error = principal_angle_deg(sigma[-1], target)
    if args.save:
        save_series(args.save, rec, hinge_recs)
    del keep

    result = {
        "t_final": args.t_final,
        "period": args.period,
        "import_s": _T_IMPORTED - _T_START,
        "setup_s": t1 - t0,
        "simulate_s": t2 - t1,
        "process_s": time.perf_counter() - _T_START,
        "final_error_deg": final_error,
        "samples": int(sigma.shape[0]),
    }
    if open_loop is not None:
        result["open_loop"] = [float(x) for x in open_loop]
    print("BASILISK_JSON " + json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
