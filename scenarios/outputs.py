r"""The legend of ``timeseries.npz``: every array a run writes, with its shape, unit, frame and meaning.

One table (:data:`ARRAYS`) for every kind of run; ``docs/outputs.md`` shows it and ``tests/test_outputs.py``
checks the document, this table and what a run writes against one another. :func:`legend` picks the entries of
one run's arrays, which :func:`scenarios.runfolder.write_timeseries` stores in the npz itself as the entry
:data:`UNITS_ENTRY` (a 0-d string array holding JSON, ``{name: {"unit", "frame", "shape", "description"}}``)::

    z = np.load("runs/slew/timeseries.npz")            # allow_pickle=False works: the entry is a string
    legend = json.loads(z["_units"][()])
    legend["omega_chain"]["unit"]                       # 'su/s'

This module holds data only and imports nothing of the scenarios: no compiled kernel depends on it, so editing it
recompiles nothing.

Shapes use K (samples: control steps of an attitude run, output samples of the others), P (panels), W (reaction
wheels). Units: SI (``s``, ``rad``, ``rad/s``, ``rad/s^2``, ``N m``, ``N m s``, ``J``, ``1/s``), ``deg`` where the
name says so, ``1`` for a pure number (an MRP, a quaternion, a ratio), and two units of the attitude chains:

* ``su`` -- the chain's state unit, ``controller.state_unit_deg`` degrees (default 0.005°): the pptc law acts on
  the scaled chain x̃ = s·x with s = 1/(state_unit_deg·π/180) per rad, so a value v in su/s is
  v·state_unit_deg·π/180 rad/s;
* ``chain`` -- a number of a law that has no physical unit (the adaptive estimates: the law's Young's terms mix the
  units of its states; docs/attitude.md, "State scale"), comparable only between runs with the same state scale.

A unit in brackets, ``[1, su/s]``, is per entry of the last axis. ``code`` and ``bits`` are integers stored as
floats (their values are in the description).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

__all__ = ["ARRAYS", "KIND_OF_SCENARIO", "UNITS_ENTRY", "Array", "find", "legend"]

UNITS_ENTRY = "_units"  # the npz entry holding the legend (JSON); every other entry is an array of the run


@dataclass(frozen=True)
class Array:
    """One array of ``timeseries.npz``.

    Parameters
    ----------
    name : str
        Its name in the npz; ``<case>/x`` for the paper examples' per-case arrays (``<case>`` a σ̄ or a controller).
    shape : str
        Its shape in the symbols of the module docstring, e.g. ``(K, 3)``.
    unit, frame : str
        Its unit (module docstring) and the frame its components are in (``B``, ``N``), or for an attitude which
        frame relative to which (``B/N``); ``B axes``: one value per body axis (one chain per axis); ``-``: none.
    description : str
        What it is.
    written_by : tuple of str, optional
        The controllers (attitude runs) or cases (paper examples) whose runs write it; empty: every run of its kind.
    """

    name: str
    shape: str
    unit: str
    frame: str
    description: str
    written_by: tuple[str, ...] = ()

    def writes(self, case: str | None) -> bool:
        """Whether a run of this case (a controller kind, a paper example's case) writes the array."""
        return not self.written_by or case in self.written_by

    def entry(self) -> dict[str, str]:
        """The array's entry in the npz's legend."""
        return {"unit": self.unit, "frame": self.frame, "shape": self.shape, "description": self.description}


CHAIN_LAWS = ("pptc", "dsc", "ppc-exp")  # the attitude controllers that act on the chains (and log their signals)
PPTC_LAWS = ("proposed", "ablation-constant-leakage", "ablation-exp-funnel", "ablation-constant-rate")  # paper-ex2
_SU = "su/s = state_unit_deg·π/180 rad/s"

_ATTITUDE = (
    Array("t", "(K,)", "s", "-", "time of control step k, t_k = k·dt (K = round(t_final/dt) + 1, fewer when the run "
          "stopped early; every array of the run has K rows)"),
    Array("sigma_RN", "(K, 3)", "1", "R/N", "the reference attitude R (MRP) at t_k"),
    Array("rho", "(K, 3)", "rad", "B axes", "the nominal funnel ρ(t) of each axis's x₁ = 4σ_BR,i (the same on every "
          "axis): the controller's own (pptc, ppc-exp) or, for a law without one (mrp-feedback, dsc), the pptc "
          "design's as a yardstick"),
    Array("q_BN", "(K, 4)", "1", "B/N", "the true attitude, quaternion, scalar first (q0, q1, q2, q3)"),
    Array("omega_BN_B", "(K, 3)", "rad/s", "B", "the true body rate ω_BN"),
    Array("omega_RN_B", "(K, 3)", "rad/s", "B", "the reference rate ω_RN, in B: [BR] ω_RN_R"),
    Array("torque_B", "(K, 3)", "N m", "B", "the torque the actuator applied to the hub from t_k on (zero-order "
          "hold): the command after the torque limit (and a torque drop), or the reaction of what the wheel motors "
          "gave (a wheel that is off gives none); the disturbance is not included"),
    Array("torque_cmd_B", "(K, 3)", "N m", "B", "the controller's torque command at t_k, before the actuator's "
          "limits (not finite where the law's output was not)"),
    Array("e", "(K, 3)", "rad", "B axes", "x₁ of the true attitude, 4σ_BR: the rotation angle about each body axis "
          "to third order (4 tan(φ/4) ≈ φ)"),
    Array("sigma_BR", "(K, 3)", "1", "B/R", "the true attitude error (MRP, short set)"),
    Array("panel_angle", "(K, P)", "rad", "-", "each panel's true hinge angle, in the order of the spacecraft file's "
          "panels"),
    Array("panel_rate", "(K, P)", "rad/s", "-", "each panel's true hinge rate"),
    Array("wheel_speed", "(K, W)", "rad/s", "-", "each reaction wheel's true spin speed relative to the hub (W = 0 "
          "without wheels)"),
    Array("pointing_error_deg", "(K,)", "deg", "-", "principal angle from the true attitude to the target: a slew's "
          "final attitude, the moving reference of a scan (track)"),
    Array("sigma_hat_BN", "(K, 3)", "1", "B̂/N", "the navigation's attitude estimate (MRP)"),
    Array("omega_hat_BN_B", "(K, 3)", "rad/s", "B", "the navigation's rate estimate (the gyro less the bias "
          "estimate)"),
    Array("e_nav", "(K, 3)", "rad", "B axes", "x₁ of the estimate, 4σ_B̂R: the error the controller sees and keeps "
          "in its funnel"),
    Array("knowledge_error_B", "(K, 3)", "rad", "B", "4σ_BB̂, true attitude relative to the estimate: about the "
          "rotation vector from B̂ to B"),
    Array("knowledge_error_deg", "(K,)", "deg", "-", "principal angle between the true and the estimated attitude"),
    Array("bias_hat_B", "(K, 3)", "rad/s", "B", "the gyro bias estimate (0 for a navigation without one)"),
    Array("attitude_3sigma_B", "(K, 3)", "rad", "B", "3σ of the attitude error from the filter's covariance, per "
          "axis (0 for a navigation without one)"),
    Array("bias_3sigma_B", "(K, 3)", "rad/s", "B", "3σ of the bias error from the filter's covariance (0 without "
          "one)"),
    Array("star_tracker_sigma_BN", "(K, 3)", "1", "B/N", "the star-tracker sample delivered at this step (MRP), NaN "
          "at steps without one"),
    Array("star_tracker_time", "(K,)", "s", "-", "the time stamp of that sample: when it was taken (it arrives the "
          "tracker's latency later), NaN at steps without one"),
    Array("bias_resets", "(K,)", "count", "-", "how many times the filter's bias monitor has reset its bias "
          "covariance so far (a gyro bias step found; 0 without a filter)"),
    Array("torque_deficit_B", "(K, 3)", "N m", "B", "the torque commanded minus the torque applied where the "
          "actuator cut the command (a torque limit, a wheel at its speed limit); exactly 0 elsewhere"),
    Array("funnel_relaxation", "(K, 3)", "rad", "B axes", "how much wider than ρ(t) the bound each axis's error is "
          "kept in is (|ξ| + ρ_eff − ρ of the bending funnel); 0 when nothing is bent and for a law without the "
          "bending funnel"),
    Array("funnel_phase", "(K, 3)", "code", "B axes", "the bending funnel's phase per axis: 0 nominal, 1 widened, 2 "
          "returning to the nominal funnel"),
    Array("funnel_events", "(K, 3)", "bits", "B axes", "the bending funnel's events per axis, a sum of: 1 the "
          "actuator cut the axis's command, 2 the error near the trigger, 4 re-initialised (the error beyond even "
          "the bent bound), 8 return started, 16 nominal again, 32 the cut is the reference's own"),
    Array("fdir_residual", "(K, W)", "N m", "-", "the wheel-failure detector's low-passed residual torque per wheel "
          "(J_s(Ω̇ + gᵀω̇) − u: about 0 for a healthy wheel, −u for one that is off; docs/attitude.md, \"Faults\")"),
    Array("wheel_isolated", "(K, W)", "1", "-", "1 from the control step at which the detector isolated the wheel "
          "(the allocation is then over the others), else 0"),
    Array("sigma_BN", "(K, 3)", "1", "B/N", "the true attitude (MRP, short set; from q_BN)"),
    Array("z_chain", "(K, 3, 2)", "[1, su/s]", "B axes", "the law's errors per axis: z₁ = (x₁ − ξ)/ρ_eff (x₁ = "
          "e_nav, ξ the bending funnel's shift, 0 when nothing bends, ρ_eff the funnel the axis is kept in; |z₁| < 1 "
          f"inside it) and z₂ = s·(x₂ − ξ̇) − α^c₁ in su/s ({_SU})", ("pptc",)),
    Array("z_chain", "(K, 3, 2)", "[rad, rad/s]", "B axes", "the law's errors per axis (s = 1; no funnel, nothing "
          "bends): z₁ = x₁ = e_nav and z₂ = x₂ − α^c₁", ("dsc",)),
    Array("z_chain", "(K, 3, 2)", "[1, rad/s]", "B axes", "the law's errors per axis (s = 1): z₁ = (x₁ − ξ)/ρ_eff "
          "(its own exponential funnel, bent or not) and z₂ = x₂ − ξ̇ − α^c₁", ("ppc-exp",)),
    Array("omega_chain", "(K, 3, 1)", "su/s", "B axes", f"the first filter's error ω₁ = α^c₁ − α₁ (eq:w), {_SU}",
          ("pptc",)),
    Array("omega_chain", "(K, 3, 1)", "rad/s", "B axes", "the first filter's error ω₁ = α^c₁ − α₁ (s = 1)",
          ("dsc", "ppc-exp")),
    Array("theta_hat_chain", "(K, 3, 2)", "chain", "B axes", "the law's adaptive estimates ϑ̂₁, ϑ̂₂ (pptc: "
          "eq:theta1, eq:thetan; dsc, ppc-exp: pptc.baselines)", CHAIN_LAWS),
    Array("gamma_hat_chain", "(K, 3, 1)", "chain", "B axes", "the estimate γ̂₁ of the filter's robust term "
          "(eq:gamma1)", ("pptc",)),
    Array("r_chain", "(K, 3)", "1", "B axes", "the dynamic signal of Lemma 1 per axis, ṙ = −c̄ r + r_gain·x₁² + "
          "r_offset (x₁ in rad, not scaled)", CHAIN_LAWS),
    Array("u_chain", "(K, 3)", "rad/s^2", "B axes", "the chain's input: the commanded ẍ₁ of each axis (eq:u; not "
          "scaled); torque_cmd_B is the torque that realises it with J₀", CHAIN_LAWS),
    Array("sigma1", "(K,)", "1/s", "-", "the rate function σ₁ (eq:mu) at the schedule of axis x (the bending funnel "
          "pauses it per axis)", ("pptc",)),
    Array("sigma2", "(K,)", "1/s", "-", "the leakage gain σ₂ at the schedule of axis x", ("pptc",)),
)

_OPEN_LOOP = (
    Array("t", "(K,)", "s", "-", "output time k·output.dt (K = t_final/output.dt + 1)"),
    Array("sigma_BN", "(K, 3)", "1", "B/N", "the attitude (MRP, short set)"),
    Array("q_BN", "(K, 4)", "1", "B/N", "the attitude, quaternion, scalar first"),
    Array("omega_BN_B", "(K, 3)", "rad/s", "B", "the body rate ω_BN"),
    Array("panel_angle", "(K, P)", "rad", "-", "each panel's hinge angle"),
    Array("panel_rate", "(K, P)", "rad/s", "-", "each panel's hinge rate"),
    Array("wheel_speed", "(K, W)", "rad/s", "-", "each reaction wheel's spin speed relative to the hub"),
    Array("torque_B", "(K, 3)", "N m", "B", "the torque applied over the physics step from t_k: the schedule at its "
          "middle, after the actuator's limits"),
    Array("H_N", "(K, 3)", "N m s", "N", "the total angular momentum about the system's centre of mass (MuJoCo)"),
    Array("energy", "(K,)", "J", "-", "kinetic energy of every body plus the panels' hinge-spring energy"),
)

_EX1 = (
    Array("<sigma_bar>/t", "(K,)", "s", "-", "output time of the case σ̄ (`20/t` for σ̄ = 20)"),
    Array("<sigma_bar>/x", "(K,)", "1", "-", "the plant state x (= y, regulated to 0)"),
    Array("<sigma_bar>/u", "(K,)", "1", "-", "the control input u (eq:u)"),
    Array("<sigma_bar>/rho", "(K,)", "1", "-", "the funnel ρ(t) (eq:mu)"),
    Array("<sigma_bar>/theta_hat", "(K,)", "1", "-", "the estimate ϑ̂₁ (eq:theta1)"),
    Array("<sigma_bar>/energy", "(K,)", "s", "-", "∫₀ᵗ u² ds, integrated with the loop"),
    Array("<sigma_bar>/sigma1", "(K,)", "1/s", "-", "the rate function σ₁ (eq:mu)"),
    Array("<sigma_bar>/sigma2", "(K,)", "1/s", "-", "the leakage gain σ₂"),
)

_EX2 = (
    Array("t", "(K,)", "s", "-", "the output grid every controller is sampled on"),
    Array("<controller>/t", "(K,)", "s", "-", "the controller's output times (the grid, up to where its run stopped)"),
    Array("<controller>/e", "(K,)", "1", "-", "the tracking error e = x₁ − y_d"),
    Array("<controller>/rho", "(K,)", "1", "-", "the controller's own funnel (dsc: the paper's ρ, as a yardstick)"),
    Array("<controller>/u", "(K,)", "1", "-", "the control input u"),
    Array("<controller>/xi", "(K,)", "1", "-", "the unmodeled dynamics ξ"),
    Array("<controller>/x1", "(K,)", "1", "-", "the plant state x₁"),
    Array("<controller>/x2", "(K,)", "1", "-", "the plant state x₂"),
    Array("<controller>/w1", "(K,)", "1", "-", "the first filter's error ω₁ = α^c₁ − α₁ (eq:w)"),
    Array("<controller>/energy", "(K,)", "s", "-", "∫₀ᵗ u² ds, integrated with the loop"),
    Array("<controller>/r", "(K,)", "1", "-", "the dynamic signal r of Lemma 1"),
    Array("<controller>/theta_hat1", "(K,)", "1", "-", "the estimate ϑ̂₁"),
    Array("<controller>/theta_hat2", "(K,)", "1", "-", "the estimate ϑ̂₂"),
    Array("<controller>/gamma_hat1", "(K,)", "1", "-", "the estimate γ̂₁ (eq:gamma1)", PPTC_LAWS),
    Array("<controller>/sigma1", "(K,)", "1/s", "-", "the rate function σ₁ (eq:mu)", PPTC_LAWS),
    Array("<controller>/sigma2", "(K,)", "1/s", "-", "the leakage gain σ₂", PPTC_LAWS),
)

ARRAYS: dict[str, tuple[Array, ...]] = {"attitude": _ATTITUDE, "open-loop": _OPEN_LOOP, "paper-ex1": _EX1,
                                        "paper-ex2": _EX2}
KIND_OF_SCENARIO = {"slew": "attitude", "slew3d": "attitude", "slew-rw": "attitude", "track": "attitude",
                    "open-loop": "open-loop",
                    "paper-ex1": "paper-ex1", "paper-ex2": "paper-ex2"}


def find(kind: str, name: str, controller: str | None = None) -> Array | None:
    """The entry of array ``name`` in a run of ``kind`` (a key of :data:`ARRAYS`) with this controller (attitude
    runs); a paper example's ``CASE/x`` is the entry ``<case>/x`` written by CASE. None: not in the table."""
    case, pattern = controller, name
    if "/" in name:
        case, rest = name.split("/", 1)
        pattern = next((a.name for a in ARRAYS.get(kind, ()) if a.name.startswith("<")
                        and a.name.split("/", 1)[1] == rest), name)
    return next((a for a in ARRAYS.get(kind, ()) if a.name == pattern and a.writes(case)), None)


def legend(scenario: str, names: Iterable[str], controller: str | None = None) -> dict[str, dict[str, str | None]]:
    """``{name: {"unit", "frame", "shape", "description"}}`` of the arrays ``names`` of a run of ``scenario`` with
    ``controller`` (an attitude run's ``controller.kind``); an array the table lacks gets nulls (a test keeps the
    table complete)."""
    kind = KIND_OF_SCENARIO.get(scenario, scenario)
    out: dict[str, dict[str, str | None]] = {}
    for name in names:
        a = find(kind, name, controller)
        out[name] = a.entry() if a is not None else {"unit": None, "frame": None, "shape": None,
                                                      "description": "not in scenarios/outputs.py"}
    return out
