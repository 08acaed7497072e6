r"""The sensors of the satellite as compiled kernels: star tracker, rate-integrating gyro, wheel tachometers.

:func:`sense_into` reads the measurements of N satellites straight out of MuJoCo's ``qpos``/``qvel`` at
sample k (time t_k = k·Δt, Δt the sampling period of the caller's loop); it is the only implementation
(:meth:`sat_model.SatelliteBatch.read_sensors` calls it too). :class:`SensorSuite` holds the per-satellite
parameters packed for it, the sensors' own state (the gyro's bias random walk and last attitude, the star
tracker's sample in flight) and the noise streams: every satellite draws its deviates from its own seeded
stream, a block of samples at a time, in the order one sample at a time would draw them.

Models (per satellite, parameters in :class:`sat_model.params.StarTracker` and ``Gyro``):

* star tracker: every ``period`` (a whole number of samples) it takes q_meas = q_BN ⊗ q(δφ), δφ the B-frame
  noise rotation with covariance R = σ_c² (I − b bᵀ) + σ_a² b bᵀ; the sample is delivered at the first
  sample at or after ``latency`` later, with its time stamp, and none is taken inside an outage window; the
  first sample (t = 0) is delivered at once, the acquisition a navigation filter starts from;
* gyro (Farrenkopf's model, as Crassidis and Junkins simulate it): ω̃_k = φ_k/Δt + (β_{k−1} + β_k)/2
  + (σ_v²/Δt + σ_u²Δt/12)^{1/2} n_v with φ_k the rotation vector of q_BN(t_{k−1})⁻¹ ⊗ q_BN(t_k) (the
  angle the body turned through over the sample, as an integrating gyro measures it) and
  β_k = β_{k−1} + σ_u Δt^{1/2} n_u; at k = 0 it reports the instantaneous rate plus β₀;
* wheel tachometers: the wheel speeds relative to the hub, exact.

The ideal sensors (what the paper assumes: the exact attitude and rate at every sample) are delivered
alongside, for the navigation that uses them (``q_true``, ``omega_true``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from sat_model.attitude_kernels import (
    quat_conj_multiply_into,
    quat_multiply_into,
    quat_to_rotation_vector_into,
    rotation_vector_to_quat_into,
)
from sat_model.faults import outage_windows, pack_bias_steps

__all__ = ["NOISE_PER_SAMPLE", "SENSOR_STATE", "SensorSuite", "latency_steps", "period_steps", "sense_into"]

NOISE_PER_SAMPLE = 9  # standard normal deviates per satellite and sample: δφ (3), the gyro's n_v (3), n_u (3)
# the sensors' state per satellite: β (3), q_BN at the previous sample (4), the star-tracker sample in flight
# (4), the sample k at which it was taken, whether one is in flight
SENSOR_STATE = 13
_BIAS, _Q_PREV, _Q_FLY, _K_FLY, _FLYING = 0, 3, 7, 11, 12


@njit(cache=True, inline="always", error_model="numpy")
def _in_outage(t, windows):
    for i in range(windows.shape[0] // 2):
        if windows[2 * i] <= t < windows[2 * i + 1]:
            return True
    return False


@njit(cache=True, error_model="numpy")
def _star_tracker(k, dt, j, q, st_f, st_i, outages, noise, state, q_st, st_info):
    """Deliver the sample in flight when its latency is over, then take this sample's, if one is due."""
    period, latency = st_i[j, 0], st_i[j, 1]
    s = state[j]
    st_info[j, 0], st_info[j, 1] = 0.0, math.nan
    if s[_FLYING] != 0.0 and k >= s[_K_FLY] + latency:
        for i in range(4):
            q_st[j, i] = s[_Q_FLY + i]
        st_info[j, 0], st_info[j, 1] = 1.0, s[_K_FLY] * dt
        s[_FLYING] = 0.0
    if k % period != 0 or _in_outage(k * dt, outages[j]):
        return
    dphi, dq, qm = np.empty(3), np.empty(4), np.empty(4)
    for r in range(3):  # δφ = √R n
        dphi[r] = st_f[j, 3 * r] * noise[j, 0] + st_f[j, 3 * r + 1] * noise[j, 1] + st_f[j, 3 * r + 2] * noise[j, 2]
    rotation_vector_to_quat_into(dphi, dq)
    quat_multiply_into(q, dq, qm)
    sign = -1.0 if qm[0] < 0.0 else 1.0  # the same attitude with q0 >= 0
    if latency == 0 or k == 0:  # the first sample is delivered at once: the navigation's acquisition
        for i in range(4):
            q_st[j, i] = sign * qm[i]
        st_info[j, 0], st_info[j, 1] = 1.0, k * dt
    else:
        for i in range(4):
            s[_Q_FLY + i] = sign * qm[i]
        s[_K_FLY] = k
        s[_FLYING] = 1.0


@njit(cache=True, inline="always", error_model="numpy")
def _bias_step(j, t, bias_steps, i):
    """Axis i of the bias steps (rows b (3), start, end) of satellite j on at time t."""
    acc = 0.0
    for g in range(bias_steps.shape[1] // 5):
        if bias_steps[j, 5 * g + 3] <= t < bias_steps[j, 5 * g + 4]:
            acc += bias_steps[j, 5 * g + i]
    return acc


@njit(cache=True, error_model="numpy")
def _gyro(k, dt, j, q, w_true, gyro_f, bias_steps, noise, state, omega_out):
    """This sample's integrated rate plus bias and noise; the bias takes its random-walk step. A bias step on at the
    sample time adds its bias (``bias_steps`` (N, 5G): rows b (3), start, end)."""
    s = state[j]
    sv, su = gyro_f[j, 0], gyro_f[j, 1]
    t = k * dt
    phi, dq = np.empty(3), np.empty(4)
    if k > 0:
        quat_conj_multiply_into(s[_Q_PREV : _Q_PREV + 4], q, dq)
        quat_to_rotation_vector_into(dq, phi)
        white = math.sqrt(sv * sv / dt + su * su * dt / 12.0)
        for i in range(3):
            b_old = s[_BIAS + i]
            b_new = b_old + su * math.sqrt(dt) * noise[j, 6 + i]
            omega_out[j, i] = (phi[i] / dt + 0.5 * (b_old + b_new) + white * noise[j, 3 + i]
                               + _bias_step(j, t, bias_steps, i))
            s[_BIAS + i] = b_new
    else:
        for i in range(3):
            omega_out[j, i] = (w_true[j, i] + s[_BIAS + i] + sv / math.sqrt(dt) * noise[j, 3 + i]
                               + _bias_step(j, t, bias_steps, i))
    for i in range(4):
        s[_Q_PREV + i] = q[i]


@njit(cache=True, error_model="numpy")
def sense_into(k, dt, qpos, qvel, iq_quat, iv_rot, iv_wheel, st_f, st_i, outages, gyro_f, bias_steps, noise, state,
               q_st, st_info, omega_out, wheel_out, q_true, omega_true):
    """The measurements of N satellites at sample k (time k·dt).

    Parameters (per satellite j): ``st_f`` (N, 9) √R row by row; ``st_i`` (N, 2) the star tracker's period and
    latency in samples; ``outages`` (N, 2M) its outage windows (start, end) in s (empty windows pad);
    ``gyro_f`` (N, 2) σ_v, σ_u; ``bias_steps`` (N, 5G) the gyro's bias steps (b (3), start, end; zero rows pad);
    ``noise`` (N, 9) this sample's standard normal deviates; ``state`` (N, 13) the
    sensors' state (:meth:`SensorSuite.initial_state`), advanced here.

    Outputs: ``q_st`` (N, 4) the star-tracker sample delivered now (unchanged when none is), ``st_info``
    (N, 2) = (1 if one was delivered now else 0, its time stamp in s or NaN); ``omega_out`` (N, 3) the gyro,
    rad/s; ``wheel_out`` (N, W) the wheel speeds; ``q_true`` (N, 4), ``omega_true`` (N, 3) the ideal sensors.
    """
    q = np.empty(4)
    for j in range(iq_quat.shape[0]):
        n = 0.0
        for i in range(4):
            q[i] = qpos[iq_quat[j, i]]
            n += q[i] * q[i]
        n = math.sqrt(n)
        sign = -1.0 if q[0] < 0.0 else 1.0
        for i in range(4):
            q[i] = sign * q[i] / n
            q_true[j, i] = q[i]
        for i in range(3):
            omega_true[j, i] = qvel[iv_rot[j, i]]
        _star_tracker(k, dt, j, q, st_f, st_i, outages, noise, state, q_st, st_info)
        _gyro(k, dt, j, q, omega_true, gyro_f, bias_steps, noise, state, omega_out)
        for i in range(iv_wheel.shape[1]):
            wheel_out[j, i] = qvel[iv_wheel[j, i]]


def period_steps(period: float, dt: float) -> int:
    """A star tracker's period in whole samples of ``dt``; ValueError when it is not a whole multiple of dt."""
    x = period / dt
    if abs(x - round(x)) > 1e-9 * max(1.0, x) or round(x) < 1:
        raise ValueError(f"sensors.star_tracker.period = {period:g} s must be a whole multiple of the sampling period "
                         f"{dt:g} s")
    return round(x)


def latency_steps(latency: float, dt: float) -> int:
    """A latency in whole samples of ``dt``, rounded up: a sample waits for the first read after its delivery."""
    return math.ceil(latency / dt - 1e-9)


class SensorSuite:
    """The star trackers and gyros of N satellites: packed parameters, noise streams and the sensors' state.

    Satellite j draws its deviates from ``SeedSequence(seeds[j], spawn_key=(streams[j],))`` (9 per sample, in
    the order :func:`sense_into` uses them) and its initial bias from ``spawn_key=(streams[j], 1)``; a block of
    n samples holds exactly what n single samples would draw. Satellites without noise draw nothing.

    Parameters
    ----------
    sensors : sequence of sat_model.params.Sensors
        One per satellite.
    streams : sequence of int
        Per satellite: the stream of its noise ``SeedSequence``.
    faults : sequence of tuple, optional
        Per satellite: its scheduled faults (:mod:`sat_model.faults`); the star-tracker outages and gyro bias
        steps among them are the sensors'.
    """

    def __init__(self, sensors: Sequence, streams: Sequence[int], faults: Sequence = ()):
        self.sensors = list(sensors)
        faults = list(faults) or [()] * len(self.sensors)
        self.streams = [int(k) for k in streams]
        st = [s.star_tracker for s in self.sensors]
        gy = [s.gyro for s in self.sensors]
        self.st_f = np.ascontiguousarray(np.stack([x.sqrt_covariance_B.ravel() for x in st]))
        self.gyro_f = np.array([[g.angle_random_walk, g.rate_random_walk] for g in gy], dtype=float)
        windows = [x.outages + outage_windows(f) for x, f in zip(st, faults, strict=True)]
        m = max(1, max(len(w) for w in windows))
        self.outages = np.zeros((len(st), 2 * m))
        for j, w in enumerate(windows):
            for i, (a, b) in enumerate(w):
                self.outages[j, 2 * i : 2 * i + 2] = (a, b)
        self.bias_steps = pack_bias_steps(faults)
        self.noisy = np.array([x.noisy or g.angle_random_walk > 0 or g.rate_random_walk > 0 for x, g in zip(st, gy,
                                                                                                            strict=True)])
        self.any = bool(self.noisy.any())
        self.reset()

    @property
    def n(self) -> int:
        return len(self.sensors)

    def reset(self) -> None:
        """Back to the seeds: the noise streams restart, the initial biases are drawn again."""
        self._rngs = [np.random.default_rng(np.random.SeedSequence(s.seed, spawn_key=(k,)))
                      for s, k in zip(self.sensors, self.streams, strict=True)]
        bias = np.array([s.gyro.bias_B for s in self.sensors], dtype=float).reshape(self.n, 3)
        for j, s in enumerate(self.sensors):
            top = s.gyro.initial_bias_max
            if top > 0.0:
                rng = np.random.default_rng(np.random.SeedSequence(s.seed, spawn_key=(self.streams[j], 1)))
                bias[j] += rng.uniform(-top, top, 3)
        self.initial_bias = bias

    def schedule(self, dt: float) -> np.ndarray:
        """(N, 2) int: each star tracker's period in samples of ``dt`` (a whole multiple of it), and its latency
        rounded up to whole samples (a sample waits for the first read at or after its delivery time)."""
        out = np.zeros((self.n, 2), dtype=np.int64)
        for j, s in enumerate(self.sensors):
            st = s.star_tracker
            out[j] = period_steps(st.period, dt), latency_steps(st.latency, dt)
        return out

    def initial_state(self) -> np.ndarray:
        """(N, 13): the sensors' state at the first sample (the initial biases; nothing in flight)."""
        s = np.zeros((self.n, SENSOR_STATE))
        s[:, _BIAS : _BIAS + 3] = self.initial_bias
        s[:, _Q_PREV] = 1.0
        return s

    def block(self, n_samples: int) -> np.ndarray:
        """The next ``n_samples`` samples of every satellite, shape (n_samples, N, 9) (zeros without noise)."""
        out = np.zeros((n_samples, self.n, NOISE_PER_SAMPLE))
        for j in np.flatnonzero(self.noisy):
            out[:, j, :] = self._rngs[j].standard_normal((n_samples, NOISE_PER_SAMPLE))
        return out
