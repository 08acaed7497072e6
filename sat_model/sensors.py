"""The sensors of the satellite as compiled kernels: star tracker, gyro and wheel tachometers.

:func:`sense_into` reads the measurements of N satellites straight out of MuJoCo's ``qpos``/``qvel``;
it is the only implementation (:meth:`sat_model.SatelliteBatch.read_sensors` calls it too).
:class:`SensorNoise` draws the noise deviates of every satellite from its own seeded stream, a block
of samples at a time, in the order one sample at a time would draw them.

Models (per satellite, parameters in :class:`sat_model.params.Sensors`):

* star tracker: the measured frame B' is B rotated by a white-noise rotation vector δφ of 1σ
  ``star_tracker.noise_std`` rad per body axis: q_meas = q_BN ⊗ q(δφ);
* gyro: ω_meas = ω_BN_B + ``gyro.bias_B`` + white noise of 1σ ``gyro.noise_std`` rad/s per axis;
* wheel tachometers: the wheel speeds relative to the hub, exact.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from sat_model.attitude_kernels import quat_multiply_into, rotation_vector_to_quat_into

__all__ = ["NOISE_PER_SAMPLE", "SensorNoise", "sense_into"]

NOISE_PER_SAMPLE = 6  # standard normal deviates per satellite and sample: δφ (3), then the gyro's (3)


@njit(cache=True, inline="always", error_model="numpy")
def sense_into(qpos, qvel, iq_quat, iv_rot, iv_wheel, gyro_bias, st_std, gyro_std, noise, q_out, omega_out,
               wheel_out):
    """Measurements of N satellites now: q_BN (N, 4) unit, ω_BN_B (N, 3) rad/s, wheel speeds (N, W) rad/s.

    ``noise`` (N, 6) holds this sample's standard normal deviates (δφ, then the gyro's); a satellite
    with both noise levels zero ignores them and reports its normalised attitude quaternion as is.
    """
    dq = np.empty(4)
    q = np.empty(4)
    dphi = np.empty(3)
    for j in range(iq_quat.shape[0]):
        n = 0.0
        for i in range(4):
            q[i] = qpos[iq_quat[j, i]]
            n += q[i] * q[i]
        n = np.sqrt(n)
        for i in range(4):
            q[i] = q[i] / n
        noisy = st_std[j] > 0.0 or gyro_std[j] > 0.0
        if noisy:
            for i in range(3):
                dphi[i] = noise[j, i] * st_std[j]
            rotation_vector_to_quat_into(dphi, dq)
            quat_multiply_into(q, dq, q_out[j])
            if q_out[j, 0] < 0.0:  # the same attitude with q0 >= 0
                for i in range(4):
                    q_out[j, i] = -q_out[j, i]
        else:
            for i in range(4):
                q_out[j, i] = q[i]
        for i in range(3):
            w = qvel[iv_rot[j, i]] + gyro_bias[j, i]
            if noisy:
                w = w + noise[j, 3 + i] * gyro_std[j]
            omega_out[j, i] = w
        for i in range(iv_wheel.shape[1]):
            wheel_out[j, i] = qvel[iv_wheel[j, i]]


class SensorNoise:
    """The noise deviates of N satellites, each from ``SeedSequence(seed, spawn_key=(stream,))``.

    ``block(n)`` returns the next ``n`` samples as an (n, N, 6) array. Every satellite draws 6
    deviates per sample from its own generator, in the order :func:`sense_into` uses them, so a
    block of n samples holds exactly what n single samples would draw. Satellites without noise
    draw nothing.

    Parameters
    ----------
    seeds, streams : sequences of int
        Per satellite: the noise seed and the stream of its ``SeedSequence``.
    noisy : sequence of bool
        Per satellite: whether it has any sensor noise.
    """

    def __init__(self, seeds: Sequence[int], streams: Sequence[int], noisy: Sequence[bool]):
        self.noisy = np.asarray(noisy, dtype=bool)
        self.any = bool(self.noisy.any())
        self._rngs = [np.random.default_rng(np.random.SeedSequence(int(s), spawn_key=(int(k),)))
                      for s, k in zip(seeds, streams, strict=True)]

    @property
    def n(self) -> int:
        return len(self._rngs)

    def block(self, n_samples: int) -> np.ndarray:
        """The next ``n_samples`` samples of every satellite, shape (n_samples, N, 6) (zeros without noise)."""
        out = np.zeros((n_samples, self.n, NOISE_PER_SAMPLE))
        for j in np.flatnonzero(self.noisy):
            out[:, j, :] = self._rngs[j].standard_normal((n_samples, NOISE_PER_SAMPLE))
        return out
