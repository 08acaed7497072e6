"""The MuJoCo flexible satellite behind named quantities: one satellite or a batch of N in one model.

:class:`SatelliteBatch` holds ``N`` independent satellites (free bodies that never touch) in one
MuJoCo model and returns every quantity as an array with leading axis ``N``; :class:`Satellite` is
the same for a single satellite, without the leading axis.

Actuation
---------
* Ideal torque: ``set_torque(tau_B)`` saturates per body axis and writes the torque into
  ``qfrc_applied`` at the free joint's rotational dofs. Those dofs are the hub's angular velocity in
  B, so their generalized force is a pure couple in B components (checked by the tests); no site
  transmission is evaluated, which keeps a batch of many satellites cheap.
* Reaction wheels: wheels are hinged bodies inside the hub with joint motors. ``set_wheel_torque(u)``
  saturates each motor; ``set_torque(tau_B)`` maps a body torque to ``u = -G⁺ tau_B`` (G = spin axes
  as columns). At a wheel's speed limit, torque that would speed it up further is dropped; the limit
  is enforced once per physics step.
* The disturbance torque is added to ``qfrc_applied``; a harmonic one, and torque pulses, are held
  constant over each step at their value at the step midpoint (a pulse counts in the steps whose
  midpoint it covers).

Commands persist until changed. State getters (attitude, rates, hinge angles, wheel speeds) read
``qpos``/``qvel`` directly; derived quantities (``H_N``, energies, centre of mass) need MuJoCo's
kinematics of the current state and run ``mj_forward`` lazily, at most once per new state. MuJoCo's
own instability handling (which silently resets the data) is turned into :class:`SimulationDiverged`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from sat_model.actuators import applied_torque_into, apply_into, command_into
from sat_model.attitude import mrp_to_quat, quat_to_dcm, quat_to_mrp
from sat_model.faults import pack_actuator_faults
from sat_model.mjcf import PhysicsOptions, build_mjcf, prefix
from sat_model.params import SatelliteParams
from sat_model.sensors import SensorSuite, sense_into

__all__ = ["BatchArrays", "Satellite", "SatelliteBatch", "SensorReadings", "SimulationDiverged", "read_state_into"]


class SimulationDiverged(RuntimeError):
    """MuJoCo reported a non-finite or huge state or acceleration (it would silently reset)."""


class BatchArrays(NamedTuple):
    """What compiled code needs to read and drive a :class:`SatelliteBatch` (see :meth:`SatelliteBatch.arrays`).

    MuJoCo's arrays are live views of ``mjData``: writing ``qfrc_applied``/``ctrl`` drives the next
    ``mj_step``. Index arrays are (N, ·) int64 addresses into ``qpos``/``qvel``/``ctrl``; the rest are the
    actuator, disturbance and sensor parameters of each satellite (SI units).
    """

    qpos: np.ndarray
    qvel: np.ndarray
    qfrc_applied: np.ndarray
    ctrl: np.ndarray
    warnings: np.ndarray  # mjData.warning.number: counts of MuJoCo's warnings (bad qacc/qvel/qpos among them)
    iq_quat: np.ndarray  # (N, 4) hub attitude quaternion
    iv_rot: np.ndarray  # (N, 3) hub angular velocity (B frame)
    iq_panel: np.ndarray  # (N, P) hinge angles
    iv_panel: np.ndarray  # (N, P) hinge rates
    iv_wheel: np.ndarray  # (N, W) wheel speeds
    ia_wheel: np.ndarray  # (N, W) wheel motors (ctrl)
    torque_limit: np.ndarray  # (N, 3) ideal torque per body axis (zeros with wheels)
    G: np.ndarray  # (N, 3, W) wheel spin axes as columns
    G_pinv: np.ndarray  # (N, W, 3)
    wheel_torque_limit: np.ndarray  # (N, W)
    wheel_speed_limit: np.ndarray  # (N, W)
    wheel_spin_inertia: np.ndarray  # (N, W)
    dist_const: np.ndarray  # (N, 3)
    dist_amp: np.ndarray  # (N, 3)
    dist_freq: np.ndarray  # (N,)
    dist_phase: np.ndarray  # (N, 3)
    dist_varies: bool
    dist_pulses: np.ndarray  # (N, 5M): M torque pulses per satellite, each (τ_x, τ_y, τ_z, start, end); zero padded
    faults: np.ndarray  # (N, 5F): the actuator faults (sat_model.faults.pack_actuator_faults)
    sensors: SensorSuite  # the star trackers' and gyros' parameters, state and noise


@dataclass(frozen=True)
class SensorReadings:
    """One sample of the star tracker and gyro.

    ``q_BN`` (scalar first: the last star-tracker sample delivered) and ``omega_BN_B`` (rad/s: the gyro) have
    shape ``(N, 4)`` / ``(N, 3)`` for a batch and ``(4,)`` / ``(3,)`` for a single satellite; ``t`` is the
    simulation time (s); ``star_tracker_time`` (s) is the time stamp of a star-tracker sample delivered with
    this one, NaN when none was.
    """

    t: float
    q_BN: np.ndarray
    omega_BN_B: np.ndarray
    star_tracker_time: np.ndarray | float

    @property
    def sigma_BN(self) -> np.ndarray:
        """Measured attitude as a short-set MRP."""
        return quat_to_mrp(self.q_BN)


@njit(cache=True, error_model="numpy")
def read_state_into(qpos, qvel, iq_quat, iv_rot, iq_panel, iv_panel, iv_wheel, q_out, omega_out, panel_angle_out,
                    panel_rate_out, wheel_speed_out):
    """The true state of N satellites out of MuJoCo's arrays: q_BN (unit, either sign), ω_BN_B, hinge angles and
    rates, wheel speeds (what the getters of :class:`SatelliteBatch` return, for compiled code)."""
    for j in range(iq_quat.shape[0]):
        n = 0.0
        for i in range(4):
            n += qpos[iq_quat[j, i]] * qpos[iq_quat[j, i]]
        n = np.sqrt(n)
        for i in range(4):
            q_out[j, i] = qpos[iq_quat[j, i]] / n
        for i in range(3):
            omega_out[j, i] = qvel[iv_rot[j, i]]
        for i in range(iq_panel.shape[1]):
            panel_angle_out[j, i] = qpos[iq_panel[j, i]]
            panel_rate_out[j, i] = qvel[iv_panel[j, i]]
        for i in range(iv_wheel.shape[1]):
            wheel_speed_out[j, i] = qvel[iv_wheel[j, i]]


def _broadcast(name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    a = np.array(value, dtype=float)  # a copy: callers may keep it
    if a.shape != shape:
        try:
            a = np.broadcast_to(a, shape).copy()
        except ValueError:
            raise ValueError(f"{name} must broadcast to shape {shape}, got shape {a.shape}") from None
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {value!r}")
    return a


_BAD_STATE_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
    ]
)


class SatelliteBatch:
    """``N`` independent flexible satellites in one MuJoCo model; getters return ``(N, ...)`` arrays.

    Parameters
    ----------
    params : sequence of SatelliteParams
        One entry per satellite. Entries may differ (e.g. dispersed masses) but must share the
        layout: actuator kind, number of panels and number of wheels.
    options : PhysicsOptions, optional
        Integrator and time step (default RK4, 1 ms).
    spacing : float
        Distance between the satellites' initial hub positions along x, m (visual only).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The underlying MuJoCo objects (for advanced use; everything common has a named getter).
    mjcf : str
        The generated MJCF text.
    """

    def __init__(
        self,
        params: Sequence[SatelliteParams],
        *,
        options: PhysicsOptions | None = None,
        spacing: float = 20.0,
    ) -> None:
        plist = tuple(params) if not isinstance(params, SatelliteParams) else (params,)
        if not plist:
            raise ValueError("params must hold at least one SatelliteParams")
        for k, p in enumerate(plist):
            if not isinstance(p, SatelliteParams):
                raise TypeError(f"params[{k}] must be SatelliteParams, got {p!r}")
        layouts = {p.layout for p in plist}
        if len(layouts) != 1:
            raise ValueError(
                f"all satellites of a batch must share one layout (actuator, panels, wheels); got {layouts}"
            )
        self.params: tuple[SatelliteParams, ...] = plist
        self.options = PhysicsOptions() if options is None else options
        self.mjcf = build_mjcf(plist, options=self.options, spacing=spacing)
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self._spacing = float(spacing)
        self._index()
        self._dirty = True
        self.reset()

    @classmethod
    def copies(
        cls, params: SatelliteParams, n: int, *, options: PhysicsOptions | None = None, spacing: float = 20.0
    ) -> SatelliteBatch:
        """A batch of ``n`` identical satellites."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        return cls([params] * int(n), options=options, spacing=spacing)

    # ------------------------------------------------------------------------------------------------------
    # set-up

    def _index(self) -> None:
        m = self.model
        n = len(self.params)
        p0 = self.params[0]
        obj = mujoco.mjtObj

        def jid(name: str) -> int:
            i = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, name)
            if i < 0:
                raise RuntimeError(f"generated model lacks joint {name!r}")
            return i

        self._hub_id = np.array([mujoco.mj_name2id(m, obj.mjOBJ_BODY, prefix(i) + "hub") for i in range(n)])
        free = np.array([jid(prefix(i) + "hub/free") for i in range(n)])
        qa = m.jnt_qposadr[free]
        da = m.jnt_dofadr[free]
        self._iq_pos = qa[:, None] + np.arange(3)
        self._iq_quat = qa[:, None] + np.arange(3, 7)
        self._iv_lin = da[:, None] + np.arange(3)
        self._iv_rot = da[:, None] + np.arange(3, 6)
        pj = np.array(
            [[jid(prefix(i) + pn.name + "/hinge") for pn in p.panels] for i, p in enumerate(self.params)],
            dtype=int,
        )
        pj = pj.reshape(n, len(p0.panels))
        self._iq_panel = m.jnt_qposadr[pj].reshape(pj.shape)
        self._iv_panel = m.jnt_dofadr[pj].reshape(pj.shape)
        wj = np.array(
            [[jid(prefix(i) + w.name + "/spin") for w in p.wheels] for i, p in enumerate(self.params)],
            dtype=int,
        )
        wj = wj.reshape(n, len(p0.wheels))
        self._iq_wheel = m.jnt_qposadr[wj].reshape(wj.shape)
        self._iv_wheel = m.jnt_dofadr[wj].reshape(wj.shape)
        self._ia_wheel = np.array(
            [
                [mujoco.mj_name2id(m, obj.mjOBJ_ACTUATOR, prefix(i) + w.name + "/motor") for w in p.wheels]
                for i, p in enumerate(self.params)
            ],
            dtype=int,
        ).reshape(wj.shape)
        # Each satellite's dofs are one contiguous block (its own tree): energies sum per block.
        nv_sat = 6 + len(p0.panels) + len(p0.wheels)
        if m.nv != n * nv_sat or not np.array_equal(da, nv_sat * np.arange(n)):
            raise RuntimeError("generated model does not have one contiguous dof block per satellite")
        self._dof_start = da
        for name in ("_iq_pos", "_iq_quat", "_iv_lin", "_iv_rot", "_iq_panel", "_iv_panel", "_iq_wheel", "_iv_wheel",
                     "_ia_wheel"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.int64))
        self._read_parameters(pj.shape, wj.shape)

    def _read_parameters(self, panel_shape: tuple[int, int], wheel_shape: tuple[int, int]) -> None:
        """Per-satellite arrays of the panels, wheels, actuator, disturbance and sensors, for the kernels."""
        n, p0 = len(self.params), self.params[0]

        def per_panel(attr):
            return np.array([[getattr(pn, attr) for pn in p.panels] for p in self.params]).reshape(panel_shape)

        def per_wheel(attr):
            return np.array([[getattr(w, attr) for w in p.wheels] for p in self.params]).reshape(wheel_shape)

        self._stiffness, self._panel_angle0, self._panel_rate0 = (per_panel(a) for a in ("stiffness", "initial_angle",
                                                                                           "initial_rate"))
        self._wheel_speed0, self._wheel_torque_limit, self._wheel_speed_limit, self._wheel_spin_inertia = (
            per_wheel(a) for a in ("initial_speed", "torque_limit", "speed_limit", "spin_inertia"))
        self._has_wheels = len(p0.wheels) > 0
        if self._has_wheels:
            self._G = np.stack([p.actuator.axes_B for p in self.params])  # (N, 3, W)
            self._G_pinv = np.ascontiguousarray(np.linalg.pinv(self._G))  # (N, W, 3)
            self._torque_limit = np.zeros((n, 3))
        else:
            self._G, self._G_pinv = np.zeros((n, 3, 0)), np.zeros((n, 0, 3))
            self._torque_limit = np.array([p.actuator.torque_limit for p in self.params])  # type: ignore[union-attr]
        dist = [p.disturbance for p in self.params]
        self._dist_const = np.array([d.constant_B for d in dist])
        self._dist_amp = np.array([d.amplitude_B for d in dist])
        self._dist_freq = np.array([d.frequency for d in dist])
        self._dist_phase = np.array([d.phase for d in dist])
        self._dist_varies = bool(np.any(self._dist_amp != 0.0))
        self._dist_pulses = _pack_pulses(dist)
        self._faults = pack_actuator_faults([p.faults for p in self.params])
        self._per_step = (self._has_wheels or self._dist_varies or self._dist_pulses.shape[1] > 0
                          or self._faults.shape[1] > 0)
        self.sensors = SensorSuite([p.sensors for p in self.params],
                                   streams=[i if p.sensors.stream is None else p.sensors.stream
                                            for i, p in enumerate(self.params)],
                                   faults=[p.faults for p in self.params])
        self._mq = np.zeros(self.model.nv)

    # ------------------------------------------------------------------------------------------------------
    # sizes and time

    @property
    def n(self) -> int:
        """Number of satellites in the model."""
        return len(self.params)

    @property
    def n_panels(self) -> int:
        return len(self.params[0].panels)

    @property
    def n_wheels(self) -> int:
        return len(self.params[0].wheels)

    @property
    def timestep(self) -> float:
        """Physics time step, s."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self.data.time)

    # ------------------------------------------------------------------------------------------------------
    # state

    def reset(
        self,
        *,
        sigma_BN: ArrayLike = (0.0, 0.0, 0.0),
        omega_BN_B: ArrayLike = (0.0, 0.0, 0.0),
        panel_angle: ArrayLike | None = None,
        panel_rate: ArrayLike | None = None,
        wheel_speed: ArrayLike | None = None,
        v_BN_N: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        """Reset time to 0, commands to 0, sensor noise streams to their seeds, and set the state.

        Parameters
        ----------
        sigma_BN : (3,) or (N, 3)
            Hub attitude MRP.
        omega_BN_B : (3,) or (N, 3)
            Hub angular velocity relative to N, B frame, rad/s.
        panel_angle, panel_rate : (P,) or (N, P), optional
            Hinge angles (rad) and rates (rad/s); the parameters' initial values when omitted.
        wheel_speed : (W,) or (N, W), optional
            Wheel speeds relative to the hub, rad/s; the parameters' initial values when omitted.
        v_BN_N : (3,) or (N, 3)
            Hub centre-of-mass velocity in N, m/s. The hub of satellite ``i`` starts at
            ``(spacing * i, 0, 0)`` m.
        """
        n, p, w = self.n, self.n_panels, self.n_wheels
        sig = _broadcast("sigma_BN", sigma_BN, (n, 3))
        om = _broadcast("omega_BN_B", omega_BN_B, (n, 3))
        th = self._panel_angle0 if panel_angle is None else _broadcast("panel_angle", panel_angle, (n, p))
        thd = self._panel_rate0 if panel_rate is None else _broadcast("panel_rate", panel_rate, (n, p))
        ws = self._wheel_speed0 if wheel_speed is None else _broadcast("wheel_speed", wheel_speed, (n, w))
        vel = _broadcast("v_BN_N", v_BN_N, (n, 3))
        if w and np.any(np.abs(ws) > self._wheel_speed_limit):
            raise ValueError(f"wheel_speed must be within the wheel speed limits, got {ws.tolist()!r}")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._iq_pos] = np.column_stack([self._spacing * np.arange(n), np.zeros(n), np.zeros(n)])
        d.qpos[self._iq_quat] = mrp_to_quat(sig)
        d.qpos[self._iq_panel] = th
        d.qvel[self._iv_lin] = vel
        d.qvel[self._iv_rot] = om
        d.qvel[self._iv_panel] = thd
        d.qvel[self._iv_wheel] = ws
        self._tau_cmd = np.zeros((n, 3))
        self._u_cmd = np.zeros((n, w))
        self._u_applied = np.zeros((n, w))
        self._u_motor = np.zeros((n, w))
        self._tau_out = np.zeros((n, 3))
        self.sensors.reset()
        self._sensor_k, self._sensor_state, self._sensor_q = 0, self.sensors.initial_state(), np.zeros((n, 4))
        self._warnings0 = d.warning.number[_BAD_STATE_WARNINGS].tobytes()
        self._apply(d.time)
        self._dirty = True

    @property
    def q_BN(self) -> np.ndarray:
        """Hub attitude quaternion (scalar first, unit, either sign), shape (N, 4)."""
        q = self.data.qpos[self._iq_quat]
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    @property
    def sigma_BN(self) -> np.ndarray:
        """Hub attitude MRP, short set ``|sigma| <= 1``, shape (N, 3)."""
        q = self.q_BN
        q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)  # same attitude, q0 >= 0 gives |sigma| <= 1
        return q[:, 1:] / (1.0 + q[:, :1])

    @property
    def dcm_BN(self) -> np.ndarray:
        """``[BN]``, shape (N, 3, 3)."""
        return quat_to_dcm(self.q_BN)

    @property
    def omega_BN_B(self) -> np.ndarray:
        """Hub angular velocity relative to N in B components, rad/s, shape (N, 3)."""
        return self.data.qvel[self._iv_rot].copy()

    @property
    def r_BN_N(self) -> np.ndarray:
        """Hub centre-of-mass position in N, m, shape (N, 3)."""
        return self.data.qpos[self._iq_pos].copy()

    @property
    def v_BN_N(self) -> np.ndarray:
        """Hub centre-of-mass velocity in N, m/s, shape (N, 3)."""
        return self.data.qvel[self._iv_lin].copy()

    @property
    def panel_angle(self) -> np.ndarray:
        """Hinge angles, rad, shape (N, P) (right-handed about each hinge axis)."""
        return self.data.qpos[self._iq_panel].copy()

    @property
    def panel_rate(self) -> np.ndarray:
        """Hinge rates, rad/s, shape (N, P)."""
        return self.data.qvel[self._iv_panel].copy()

    @property
    def wheel_speed(self) -> np.ndarray:
        """Wheel speeds relative to the hub about their spin axes, rad/s, shape (N, W)."""
        return self.data.qvel[self._iv_wheel].copy()

    def _sync(self) -> None:
        if self._dirty:
            mujoco.mj_forward(self.model, self.data)
            mujoco.mj_subtreeVel(self.model, self.data)
            self._dirty = False

    @property
    def r_CN_N(self) -> np.ndarray:
        """System (hub + panels + wheels) centre of mass in N, m, shape (N, 3)."""
        self._sync()
        return self.data.subtree_com[self._hub_id].copy()

    @property
    def H_N(self) -> np.ndarray:
        """Total angular momentum about the system centre of mass, N components, N m s, shape (N, 3)."""
        self._sync()
        return self.data.subtree_angmom[self._hub_id].copy()

    @property
    def kinetic_energy(self) -> np.ndarray:
        """Kinetic energy (translation and rotation of every body), J, shape (N,)."""
        self._sync()
        mujoco.mj_mulM(self.model, self.data, self._mq, self.data.qvel)
        return 0.5 * np.add.reduceat(self.data.qvel * self._mq, self._dof_start)

    @property
    def potential_energy(self) -> np.ndarray:
        """Hinge spring energy ``Σ ½ k θ²``, J, shape (N,)."""
        return 0.5 * np.sum(self._stiffness * self.panel_angle**2, axis=-1)

    @property
    def energy(self) -> np.ndarray:
        """Total energy, kinetic + panel spring potential, J, shape (N,)."""
        return self.kinetic_energy + self.potential_energy

    @property
    def torque_B(self) -> np.ndarray:
        """Actuator torque on the hub in B (after saturation and the faults on; for wheels ``-G u`` with u what the
        motors give), N m, shape (N, 3)."""
        out = np.empty((self.n, 3))
        applied_torque_into(self._tau_out, self._G, self._u_motor, out)
        return out

    @property
    def wheel_torque(self) -> np.ndarray:
        """Wheel motor torques (after torque and speed limits and the faults on: 0 for a wheel that is off), N m,
        shape (N, W)."""
        return self._u_motor.copy()

    def conserved_quantities(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``H_N`` (K, N, 3) and ``energy`` (K, N) at K states (rows of the whole model's qpos, qvel), from
        MuJoCo's kinematics; the batch's own state is restored."""
        d = self.data
        keep_q, keep_v = d.qpos.copy(), d.qvel.copy()
        H, E = np.empty((len(qpos), self.n, 3)), np.empty((len(qpos), self.n))
        try:
            for k, (q, v) in enumerate(zip(qpos, qvel, strict=True)):
                d.qpos[:], d.qvel[:] = q, v
                self._dirty = True
                H[k], E[k] = self.H_N, self.energy
        finally:
            d.qpos[:], d.qvel[:] = keep_q, keep_v
            self._dirty = True
        return H, E

    def disturbance_torque_B(self, t: float) -> np.ndarray:
        """Disturbance torque of every satellite at time ``t`` (s), B frame, N m, shape (N, 3)."""
        tau = self._dist_const + self._dist_amp * np.sin(self._dist_freq[:, None] * t + self._dist_phase)
        pulses = self._dist_pulses.reshape(self.n, -1, 5)
        on = (pulses[:, :, 3] <= t) & (t < pulses[:, :, 4])
        return tau + np.sum(pulses[:, :, :3] * on[:, :, None], axis=1)

    # ------------------------------------------------------------------------------------------------------
    # commands and stepping

    def set_torque(self, tau_B: ArrayLike) -> None:
        """Command a body-frame torque (N m), shape (3,) or (N, 3).

        Ideal-torque satellites saturate each axis at its limit. Reaction-wheel satellites get
        ``u = -G⁺ tau_B``, then each wheel saturates (see :meth:`set_wheel_torque`).
        """
        tau = _broadcast("tau_B", tau_B, (self.n, 3))
        command_into(tau, self._torque_limit, self._G_pinv, self._wheel_torque_limit, self._tau_cmd, self._u_cmd,
                     np.empty(self.n, dtype=np.bool_))
        self._apply(self.data.time)

    def set_wheel_torque(self, u: ArrayLike) -> None:
        """Command wheel motor torques (N m), shape (W,) or (N, W); each saturates at its limit."""
        if not self._has_wheels:
            raise ValueError("set_wheel_torque needs reaction-wheel satellites; these use ideal torque")
        uu = _broadcast("u", u, (self.n, self.n_wheels))
        self._u_cmd = np.minimum(np.maximum(uu, -self._wheel_torque_limit), self._wheel_torque_limit)
        self._apply(self.data.time)

    def _apply(self, t: float) -> None:
        """Write actuator and disturbance inputs for the step that starts at ``t``."""
        d = self.data
        apply_into(float(t), float(self.model.opt.timestep), self._tau_cmd, self._u_cmd, d.qvel, self._iv_rot,
                   self._iv_wheel, self._ia_wheel, self._torque_limit, self._wheel_torque_limit,
                   self._wheel_speed_limit, self._wheel_spin_inertia, self._dist_const, self._dist_amp,
                   self._dist_freq, self._dist_phase, self._dist_varies, self._dist_pulses, self._faults,
                   d.qfrc_applied, d.ctrl, self._tau_out, self._u_applied, self._u_motor)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (``n * timestep`` seconds) with the current commands."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise ValueError(f"n must be an integer >= 0, got {n!r}")
        m, d = self.model, self.data
        if self._per_step:
            for _ in range(int(n)):
                self._apply(d.time)
                mujoco.mj_step(m, d)
        elif n == 1:
            mujoco.mj_step(m, d)
        elif n:
            mujoco.mj_step(m, d, int(n))
        self._dirty = True
        now = d.warning.number[_BAD_STATE_WARNINGS].tobytes()
        if now != self._warnings0:
            self._warnings0 = now
            raise SimulationDiverged(
                f"MuJoCo reported a bad state or acceleration by t = {d.time!r} s "
                "(non-finite or huge values; reduce the time step or the commands)"
            )

    # ------------------------------------------------------------------------------------------------------
    # sensors and files

    def read_sensors(self, dt: float) -> SensorReadings:
        """The sensors' next sample, the k-th call since :meth:`reset` being sample k of period ``dt`` s (the gyro
        integrates over the time since the previous call, which should be ``dt``; the star tracker's period and
        latency must be whole multiples of ``dt``)."""
        n = self.n
        om, ws, qt, wt, info = (np.empty((n, 3)), np.empty((n, self.n_wheels)), np.empty((n, 4)), np.empty((n, 3)),
                                np.empty((n, 2)))
        d = self.data
        sense_into(self._sensor_k, float(dt), d.qpos, d.qvel, self._iq_quat, self._iv_rot, self._iv_wheel,
                   self.sensors.st_f, self.sensors.schedule(dt), self.sensors.outages, self.sensors.gyro_f,
                   self.sensors.bias_steps,
                   self.sensors.block(1)[0], self._sensor_state, self._sensor_q, info, om, ws, qt, wt)
        self._sensor_k += 1
        stamp = np.where(info[:, 0] > 0, info[:, 1], np.nan)
        return SensorReadings(t=self.time, q_BN=self._sensor_q.copy(), omega_BN_B=om, star_tracker_time=stamp)

    def arrays(self) -> BatchArrays:
        """MuJoCo's arrays, the satellites' addresses in them and their parameters, for compiled code."""
        d = self.data
        return BatchArrays(
            qpos=d.qpos, qvel=d.qvel, qfrc_applied=d.qfrc_applied, ctrl=d.ctrl, warnings=d.warning.number,
            iq_quat=self._iq_quat, iv_rot=self._iv_rot, iq_panel=self._iq_panel, iv_panel=self._iv_panel,
            iv_wheel=self._iv_wheel, ia_wheel=self._ia_wheel, torque_limit=self._torque_limit, G=self._G,
            G_pinv=self._G_pinv, wheel_torque_limit=self._wheel_torque_limit, wheel_speed_limit=self._wheel_speed_limit,
            wheel_spin_inertia=self._wheel_spin_inertia, dist_const=self._dist_const, dist_amp=self._dist_amp,
            dist_freq=self._dist_freq, dist_phase=self._dist_phase, dist_varies=self._dist_varies,
            dist_pulses=self._dist_pulses, faults=self._faults,
            sensors=self.sensors,
        )

    @property
    def applies_per_step(self) -> bool:
        """Whether the inputs change within a control period (wheels' speed limit, a harmonic disturbance, torque
        pulses), so that :func:`sat_model.actuators.apply_into` must run before every physics step."""
        return self._per_step

    def write_mjcf(self, path: str | Path) -> Path:
        """Write the model's MJCF to ``path`` (open it with ``python -m mujoco.viewer --mjcf PATH``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.mjcf, encoding="utf-8")
        return path


def _pack_pulses(dist) -> np.ndarray:
    """(N, 5M) rows (τ_x, τ_y, τ_z, start, end) per pulse, M the most pulses of any satellite; the others are
    padded with zero-torque pulses over the empty window [0, 0)."""
    m = max(len(d.pulses) for d in dist)
    out = np.zeros((len(dist), m, 5))
    for j, d in enumerate(dist):
        for k, p in enumerate(d.pulses):
            out[j, k] = (*p.torque_B, p.start, p.end)
    return np.ascontiguousarray(out.reshape(len(dist), 5 * m))


def _single(name: str) -> property:
    def get(self: Satellite) -> np.ndarray:
        return getattr(self.batch, name)[0]

    # Same text as the batch getter, without the leading satellite axis.
    doc = getattr(SatelliteBatch, name).__doc__ or ""
    doc = re.sub(r", shape \(N,\)", " (a float)", doc)
    doc = re.sub(r"shape \(N, ([^),]*)\)", r"shape (\1,)", doc)
    doc = re.sub(r"shape \(N, ([^)]*,[^)]*)\)", r"shape (\1)", doc)
    return property(get, doc=doc)


class Satellite:
    """One flexible satellite (a :class:`SatelliteBatch` of one without the leading axis).

    Parameters
    ----------
    params : SatelliteParams
    options : PhysicsOptions, optional
        Integrator and time step (default RK4, 1 ms).

    Examples
    --------
    >>> sat = Satellite(SatelliteParams.from_toml("scenarios/configs/default_spacecraft.toml"))
    >>> sat.reset(omega_BN_B=(0.0, 0.0, 0.01))
    >>> sat.set_torque((0.0, 0.0, 10.0)); sat.step(1000)
    >>> sat.sigma_BN, sat.H_N, sat.energy
    """

    def __init__(self, params: SatelliteParams, *, options: PhysicsOptions | None = None) -> None:
        if not isinstance(params, SatelliteParams):
            raise TypeError(f"params must be SatelliteParams, got {params!r}")
        self.batch = SatelliteBatch([params], options=options)
        self.params = params

    @property
    def model(self) -> mujoco.MjModel:
        return self.batch.model

    @property
    def data(self) -> mujoco.MjData:
        return self.batch.data

    @property
    def mjcf(self) -> str:
        return self.batch.mjcf

    @property
    def options(self) -> PhysicsOptions:
        return self.batch.options

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return self.batch.time

    @property
    def timestep(self) -> float:
        """Physics time step, s."""
        return self.batch.timestep

    @property
    def n_panels(self) -> int:
        return self.batch.n_panels

    @property
    def n_wheels(self) -> int:
        return self.batch.n_wheels

    q_BN = _single("q_BN")
    sigma_BN = _single("sigma_BN")
    dcm_BN = _single("dcm_BN")
    omega_BN_B = _single("omega_BN_B")
    r_BN_N = _single("r_BN_N")
    v_BN_N = _single("v_BN_N")
    r_CN_N = _single("r_CN_N")
    panel_angle = _single("panel_angle")
    panel_rate = _single("panel_rate")
    wheel_speed = _single("wheel_speed")
    H_N = _single("H_N")
    kinetic_energy = _single("kinetic_energy")
    potential_energy = _single("potential_energy")
    energy = _single("energy")
    torque_B = _single("torque_B")
    wheel_torque = _single("wheel_torque")

    def disturbance_torque_B(self, t: float) -> np.ndarray:
        """Disturbance torque at time ``t`` (s), B frame, N m."""
        return self.batch.disturbance_torque_B(t)[0]

    def reset(
        self,
        *,
        sigma_BN: ArrayLike = (0.0, 0.0, 0.0),
        omega_BN_B: ArrayLike = (0.0, 0.0, 0.0),
        panel_angle: ArrayLike | None = None,
        panel_rate: ArrayLike | None = None,
        wheel_speed: ArrayLike | None = None,
        v_BN_N: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        """Reset (see :meth:`SatelliteBatch.reset`); omitted panel/wheel values come from the parameters."""
        self.batch.reset(
            sigma_BN=sigma_BN,
            omega_BN_B=omega_BN_B,
            panel_angle=panel_angle,
            panel_rate=panel_rate,
            wheel_speed=wheel_speed,
            v_BN_N=v_BN_N,
        )

    def set_torque(self, tau_B: ArrayLike) -> None:
        """Command a body-frame torque (N m), shape (3,); see :meth:`SatelliteBatch.set_torque`."""
        self.batch.set_torque(_broadcast("tau_B", tau_B, (3,))[None, :])

    def set_wheel_torque(self, u: ArrayLike) -> None:
        """Command wheel motor torques (N m), shape (W,)."""
        self.batch.set_wheel_torque(_broadcast("u", u, (self.n_wheels,))[None, :])

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps."""
        self.batch.step(n)

    def read_sensors(self, dt: float) -> SensorReadings:
        """The sensors' next sample (see :meth:`SatelliteBatch.read_sensors`)."""
        r = self.batch.read_sensors(dt)
        return SensorReadings(t=r.t, q_BN=r.q_BN[0], omega_BN_B=r.omega_BN_B[0],
                              star_tracker_time=r.star_tracker_time[0])

    def write_mjcf(self, path: str | Path) -> Path:
        """Write the MJCF to ``path``."""
        return self.batch.write_mjcf(path)
