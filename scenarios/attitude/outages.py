r"""What a star-tracker outage does to the knowledge error, before the run: the warning of docs/attitude.md, "Faults".

Per body axis the attitude filter is the two-state filter of a gyro and an angle sensor (Farrenkopf's model):
x = (δθ, δβ), propagated over the sensor's period Δt by F = [[1, −Δt], [0, 1]] with the gyro's process noise

    Q = [[σ_v² Δt + σ_u² Δt³/3, −σ_u² Δt²/2], [−σ_u² Δt²/2, σ_u² Δt]],

and updated by an angle measurement of variance σ_n². Its steady-state prior covariance P⁻ solves the discrete
algebraic Riccati equation (scipy's ``solve_discrete_are``; its θθ entry is Farrenkopf's closed form, which
:func:`scenarios.attitude.navigation.farrenkopf` computes, a check of one against the other). Through an outage of
D seconds the filter only propagates, from the steady-state posterior P⁺: P(D) = F_D P⁺ F_Dᵀ + Q_D. That is the
growth of the knowledge error the funnel's design rule (3σ_k ≤ ρ_T/2, docs/attitude.md) is checked against.

The steady state is the filter's after convergence, which takes long for the bias (with σ_u = 1e-9 rad/s^(3/2),
hours): an outage early in a run starts from the covariance the filter has then. :func:`outage_growth` runs the
recursion from the filter's start (P_θθ = σ_n² from its first sample, P_ββ = its bias prior) through the samples
before the outage, then through the outage.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_discrete_are

__all__ = ["outage_growth", "steady_state"]

_MAX_SAMPLES = 100_000  # beyond this many samples before the outage, the filter is taken at its steady state


def _propagation(dt: float, sigma_v: float, sigma_u: float) -> tuple[np.ndarray, np.ndarray]:
    F = np.array([[1.0, -dt], [0.0, 1.0]])
    Q = np.array([[sigma_v**2 * dt + sigma_u**2 * dt**3 / 3.0, -0.5 * sigma_u**2 * dt**2],
                  [-0.5 * sigma_u**2 * dt**2, sigma_u**2 * dt]])
    return F, Q


def steady_state(sigma_n: float, sigma_v: float, sigma_u: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The single-axis filter's steady-state covariances (prior P⁻, posterior P⁺), 2 × 2, of (δθ rad, δβ rad/s)."""
    F, Q = _propagation(dt, sigma_v, sigma_u)
    if sigma_u == 0.0:  # without a bias random walk the bias is eventually known exactly: keep the DARE solvable
        Q = Q + np.diag([0.0, 1e-30])
    H = np.array([[1.0, 0.0]])
    prior = solve_discrete_are(F.T, H.T, Q, np.array([[sigma_n**2]]))
    gain = prior @ H.T / (prior[0, 0] + sigma_n**2)
    return prior, (np.eye(2) - gain @ H) @ prior


def outage_growth(sigma_n: float, sigma_v: float, sigma_u: float, dt: float, start: float, duration: float,
                  bias_std: float) -> float:
    """The 1σ attitude knowledge error (rad) at the end of an outage of ``duration`` s that begins ``start`` s after
    the filter started from its first sample with the bias prior ``bias_std`` (rad/s)."""
    F, Q = _propagation(dt, sigma_v, sigma_u)
    n = math.floor(start / dt + 1e-9) + 1  # the samples at 0, dt, … before the outage
    if n > _MAX_SAMPLES:
        P = steady_state(sigma_n, sigma_v, sigma_u, dt)[1]
    else:
        P = np.diag([sigma_n**2, bias_std**2])  # after the first sample
        for _ in range(n - 1):
            P = F @ P @ F.T + Q
            P = P - np.outer(P[:, 0], P[0, :]) / (P[0, 0] + sigma_n**2)  # the angle update
    F, Q = _propagation(duration + (start - (n - 1) * dt), sigma_v, sigma_u)
    return math.sqrt(float((F @ P @ F.T + Q)[0, 0]))
