"""Navigation: what the controllers believe about the attitude, from the sensors' measurements.

A navigation object has

* ``kernel(t, dt, meas, p, state, est)``: a numba function that turns this sample's measurements
  ``meas`` = (q_BN (N, 4), ω_BN_B (N, 3), wheel speeds (N, W)) into the estimate ``est`` =
  (σ̂_BN (N, 3), ω̂_BN_B (N, 3), wheel speeds (N, W)) and advances its own state;
* ``params`` (a tuple of arrays) and ``initial_state(n_sat)`` (a float array).

Every controller gets the same estimate, so comparisons stay fair. :class:`PassThrough` believes
the measurements as they are.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from sat_model.attitude_kernels import quat_to_mrp_into

__all__ = ["Estimate", "PassThrough", "pass_through_kernel"]


class Estimate(NamedTuple):
    """The navigation output for N satellites (also the controllers' input)."""

    sigma_BN: np.ndarray  # (N, 3) short-set MRP
    omega_BN_B: np.ndarray  # (N, 3) rad/s
    wheel_speed: np.ndarray  # (N, W) rad/s, relative to the hub

    @classmethod
    def empty(cls, n_sat: int, n_wheels: int) -> Estimate:
        return cls(np.zeros((n_sat, 3)), np.zeros((n_sat, 3)), np.zeros((n_sat, n_wheels)))


@njit(cache=True, error_model="numpy")
def pass_through_kernel(t, dt, meas, p, state, est):
    """σ̂_BN = the short-set MRP of the measured quaternion; ω̂ and the wheel speeds as measured."""
    q, w, ws = meas
    s_out, w_out, ws_out = est
    for j in range(q.shape[0]):
        quat_to_mrp_into(q[j], s_out[j])
        for i in range(3):
            w_out[j, i] = w[j, i]
        for i in range(ws.shape[1]):
            ws_out[j, i] = ws[j, i]


class PassThrough:
    """The estimate is the measurement (no filter): the navigation of an ideal-sensor study."""

    name = "pass-through"
    kernel = staticmethod(pass_through_kernel)

    @property
    def params(self) -> tuple:
        return (np.zeros(0),)

    def initial_state(self, n_sat: int) -> np.ndarray:
        return np.zeros(0)
