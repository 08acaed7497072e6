"""A second implementation of the paper's law for Example 1, written differently on purpose.

Plain Python floats and ``math``, the paper's formulas typed in directly from the text (μ in the
paper's own form with the denominator (υ²+1)t² + T² − 2Tt and its derivative by the quotient rule),
integrated with scipy's ``solve_ivp`` (DOP853) at tight tolerance. It shares no code with ``pptc``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def mu(t, mu0, muT, T, ups):
    """Return (μ, μ̇) in the paper's form of eq:mu."""
    if t >= T:
        return muT, 0.0
    num = (mu0 - muT) * (T - t) ** 2
    den = (ups**2 + 1.0) * t**2 + T**2 - 2.0 * T * t
    dnum = -2.0 * (mu0 - muT) * (T - t)
    dden = 2.0 * (ups**2 + 1.0) * t - 2.0 * T
    return muT + num / den, (dnum * den - num * dden) / den**2


def sigma2(t, sigma_bar, p):
    """σ₂ of the text below eq:gamma1: σ(t) for t < T, σ̄ ε(t − T) for t ≥ T."""
    if t < p["T"]:
        return mu(t, 1.0, sigma_bar, p["T"], p["upsilon_sigma"])[0]
    return sigma_bar * math.exp(-p["epsilon_rate"] * (t - p["T"]))


def example1_law(t, x, theta_hat, sigma_bar, p):
    """u and dϑ̂/dt of the proposed law for Example 1 (n = 1, Φ = [φ, 0, z/4])."""
    rho, drho = mu(t, p["rho_0"], p["rho_T"], p["T"], p["upsilon_rho"])
    sig, _ = mu(t, 1.0, sigma_bar, p["T"], p["upsilon_sigma"])
    eps = math.exp(-p["epsilon_rate"] * t)
    sig2 = sigma2(t, sigma_bar, p)
    gl = p["g_lower"]
    z = x / rho
    lam = 1.0 / (1.0 - z * z)
    kap = lam / (gl * rho)
    zeta = z / (4.0 * rho) - 0.0 - drho * z
    phi = x * math.sin(x)
    PP = phi * phi + (z / 4.0) ** 2
    vphi = kap * z * PP / math.sqrt((kap * z) ** 2 * PP + eps**2)
    abar = p["varsigma_z"] * sig * rho * z + zeta + theta_hat * vphi
    u = -kap * z * abar**2 / (gl * math.sqrt((kap * z * abar) ** 2 + eps**2))
    dth = p["iota_theta"] * kap * z * vphi - 2.0 * p["iota_theta"] * sig2 * theta_hat
    return u, dth


def simulate_example1(sigma_bar, p, t_final=10.0, rtol=1e-10, atol=1e-12, theta_hat0=0.0, t_eval=None):
    """Integrate Example 1 with the independent law.

    Returns x(T), x(t_final), the energy and ϑ̂(t_final) (keys ``x_T``, ``x_10``, ``energy``,
    ``theta_final``) and, at ``t_eval`` (default: 0, T, t_final), the series ``t``, ``x``, ``theta_hat``,
    ``energy_t`` and ``u``.
    """

    def rhs(t, y):
        x, th, _ = y
        u, dth = example1_law(t, x, th, sigma_bar, p)
        g = 1.0 - 0.5 * math.cos(t * x)
        theta = 1.0 + 0.5 * math.sin(t)
        return [g * u + theta * x * math.sin(x), dth, u * u]

    t_out = np.unique(np.concatenate([[0.0, p["T"], t_final], [] if t_eval is None else t_eval]))
    sol = solve_ivp(rhs, (0.0, t_final), [p["x0"], theta_hat0, 0.0], method="DOP853", rtol=rtol, atol=atol,
                    t_eval=t_out)
    assert sol.success, sol.message
    i_T = int(np.flatnonzero(sol.t == p["T"])[0])
    u = np.array([example1_law(t, x, th, sigma_bar, p)[0] for t, x, th in zip(sol.t, sol.y[0], sol.y[1],
                                                                               strict=True)])
    return {"x_T": sol.y[0, i_T], "x_10": sol.y[0, -1], "energy": sol.y[2, -1], "theta_final": sol.y[1, -1],
            "t": sol.t, "x": sol.y[0], "theta_hat": sol.y[1], "energy_t": sol.y[2], "u": u}
