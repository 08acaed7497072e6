r"""The paper's Example 2: a second-order plant with unmodeled dynamics, the proposed controller, baselines, ablations.

Plant (the paper's Example 2, taken by the paper from Zhang et al. 2017)::

    ξ̇  = −ξ + 0.5 x₁² sin(x₁ t)
    ẋ₁ = x₁ exp(−0.5 x₁) + (1 + x₁²) x₂ + δ₁,   δ₁ = 0.2 ξ x₁ sin(x₂ t)
    ẋ₂ = x₁ x₂² + (3 − cos(x₁ x₂)) u + δ₂,      δ₂ = 0.1 ξ cos(0.5 x₂ t)
    y  = x₁,  y_d = 0.5 (sin t + sin 0.5t),  (ξ, x₁, x₂)(0) = (0.1, 0.2, 0.1)

What the controller is told (the paper): φ₁ = x₁ exp(−0.5x₁) (θ₁ = 1), φ₂ = x₁x₂² (θ₂ = 1),
ψ̂₁₁ = √(x₁² + 0.1), ψ̂₂₁ = 0, ψ̂₁₂ = ψ̂₂₂ = √(r² + 0.1), ṙ = −r + 2.5x₁⁴ + 0.625; T = 0.5, σ̄ = 100,
ς_z1 = ς_z2 = 5, ς_ω = 1, ε = exp(−0.3t), υ_σ = 0.2, ι_γ = 0.1, ι_ϑ = 0.05, ρ₀ = 0.5, ρ_T = 0.02.

Choices the paper does not state (config fields, documented in docs/paper_ex2.md): g̲₁ = 1
(1 + x₁² ≥ 1), g̲₂ = 2 (3 − cos ≥ 2), υ_ρ = 1, r(0) = 0, all estimates start at 0, horizon 20 s.

Controllers (``controllers`` selects them, by name):

* ``proposed`` -- the paper's law (:class:`pptc.PPTCController` with :meth:`pptc.PPTCDesign.paper`);
* ``dsc`` -- a conventional adaptive DSC of the class the paper compares with (:mod:`pptc.baselines`);
* ``ppc-exp`` -- a classic prescribed-performance DSC with an exponential funnel (:mod:`pptc.baselines`);
* ``ablation-constant-leakage`` -- the proposed law with σ₂ = σ₁ (the leakage never vanishes);
* ``ablation-exp-funnel`` -- the proposed law with the exponential funnel instead of μ(t);
* ``ablation-constant-rate`` -- the proposed law with σ₁ ≡ σ̄ from t = 0 (σ₂ as in the paper).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

import pptc
from pptc import Status
from pptc.baselines import AdaptiveDSC, DSCDesign
from scenarios.config import ConfigError
from scenarios.paper.ex1 import SolverConfig, check_output_size, first_failure, output_grid
from scenarios.paper.report import Claim, relation, render_claims, trend, wrap
from scenarios.registry import RunContext, RunOutput, Scenario
from scenarios.tables import Column, render

__all__ = [
    "CONTROLLERS",
    "EX2",
    "BaselineConfig",
    "Example2Config",
    "Example2Plant",
    "build_controller",
    "claims_example2",
    "example2_chain",
    "example2_reference",
    "run_example2",
]

CONTROLLERS = (
    "proposed",
    "dsc",
    "ppc-exp",
    "ablation-constant-leakage",
    "ablation-exp-funnel",
    "ablation-constant-rate",
)

# The fast path (see docs/paper_ex2.md, "Speed"): RK45 at rtol 1e-6 meets |e − e_ref| ≤ 1 % ρ(t).
FAST_SOLVER = SolverConfig(method="RK45", rtol=1e-6, atol=1e-8)


@njit(cache=True)
def example2_derivative(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(ξ̇, ẋ₁, ẋ₂) of the plant (compiled; :meth:`Example2Plant.derivative` calls it)."""
    xi, x1, x2 = x[0], x[1], x[2]
    uu = u[0]
    d_xi = -xi + 0.5 * x1 * x1 * math.sin(x1 * t)
    delta1 = 0.2 * xi * x1 * math.sin(x2 * t)
    delta2 = 0.1 * xi * math.cos(0.5 * x2 * t)
    d_x1 = x1 * math.exp(-0.5 * x1) + (1.0 + x1 * x1) * x2 + delta1
    d_x2 = x1 * x2 * x2 + (3.0 - math.cos(x1 * x2)) * uu + delta2
    return np.array([d_xi, d_x1, d_x2])


@njit(cache=True)
def example2_chain_state(t: float, x: np.ndarray) -> np.ndarray:
    """The chain states (x₁, x₂), shape (1, 2)."""
    out = np.empty((1, 2))
    out[0, 0] = x[1]
    out[0, 1] = x[2]
    return out


class Example2Plant(pptc.KernelPlant):
    """The plant of Example 2; state (ξ, x₁, x₂), chain state (x₁, x₂) (m = 1, n = 2).

    The dynamics are numba functions, so that :func:`pptc.simulate` can compile the whole loop
    (:mod:`pptc.compiled`); the inherited methods call them.
    """

    state_size = 3
    derivative_kernel = staticmethod(example2_derivative)
    chain_state_kernel = staticmethod(example2_chain_state)


# What the controller is told, as numba functions (callable from Python with (m, i) arrays, and compiled).
@njit(cache=True)
def _phi1(xbar: np.ndarray, t: float) -> np.ndarray:
    x1 = xbar[:, 0]
    return (x1 * np.exp(-0.5 * x1)).reshape(-1, 1)  # φ₁ = x₁ exp(−0.5 x₁)


@njit(cache=True)
def _phi2(xbar: np.ndarray, t: float) -> np.ndarray:
    return (xbar[:, 0] * xbar[:, 1] ** 2).reshape(-1, 1)  # φ₂ = x₁ x₂²


@njit(cache=True)
def _psi11(xbar: np.ndarray, r: np.ndarray, t: float) -> np.ndarray:
    return np.sqrt(xbar[:, 0] ** 2 + 0.1)  # ψ̂₁₁ = √(x₁² + 0.1)


@njit(cache=True)
def _psi_r(xbar: np.ndarray, r: np.ndarray, t: float) -> np.ndarray:
    return np.sqrt(r**2 + 0.1)  # ψ̂₁₂ = ψ̂₂₂ = √(r² + 0.1)


@functools.cache
def upsilon_bar(coefficient: float):
    """Ῡ(x₁) = c x₁⁴ of the dynamic signal, a numba function (one per coefficient)."""
    c = float(coefficient)

    @njit(cache=True)  # cache=True: the compiled loop that binds it may then be cached too (pptc.compiled)
    def upsilon(x1: np.ndarray) -> np.ndarray:
        return c * x1**4

    return upsilon


@dataclass(frozen=True)
class BaselineConfig:
    """Gains of the two baselines (``dsc`` and ``ppc-exp`` share them). Our choice: the paper does not give them.

    k, a, iota, sigma and eta have one entry per step (n = 2); tau is the filter time constant [s].
    """

    k: tuple[float, ...] = (10.0, 10.0)  # constant feedback gains k_i [1/s]
    a: tuple[float, ...] = (1.0, 1.0)  # Young's constants a_i of the adaptive bound
    tau: float = 0.02  # s, linear filter time constant τ
    iota: tuple[float, ...] = (0.5, 0.5)  # adaptation gains ι_i
    sigma: tuple[float, ...] = (0.1, 0.1)  # standard (constant) σ-modification gains
    eta: tuple[float, ...] = (0.1, 0.1)  # η_i of the robust terms ν tanh(κ s ν/η)

    def __post_init__(self):
        for name in ("k", "a", "iota", "sigma", "eta"):
            v = getattr(self, name)
            if len(v) != 2:
                raise ValueError(f"baseline.{name} must have 2 entries (one per step), got {list(v)}")
            for j, g in enumerate(v):
                if not (math.isfinite(g) and g > 0):
                    raise ValueError(f"baseline.{name}[{j}] must be finite and > 0, got {g}")
        if not (math.isfinite(self.tau) and self.tau > 0):
            raise ValueError(f"baseline.tau must be finite and > 0, got {self.tau}")


@dataclass(frozen=True)
class Example2Config:
    """Example 2 of the paper. Units: seconds; states dimensionless."""

    controllers: tuple[str, ...] = CONTROLLERS  # which of the six controllers to run
    # --- the paper's controller parameters
    T: float = 0.5  # prescribed time [s]
    sigma_bar: float = 100.0  # σ̄, final value of the rate function
    varsigma_z: tuple[float, ...] = (5.0, 5.0)  # ς_z1, ς_z2
    varsigma_omega: float = 1.0  # ς_ω, filter gain
    epsilon_rate: float = 0.3  # ε(t) = exp(−0.3 t)
    upsilon_sigma: float = 0.2  # υ_σ, shape of σ(t)
    iota_gamma: float = 0.1  # ι_γ, adaptation gain
    iota_theta: float = 0.05  # ι_ϑ, adaptation gain
    rho_0: float = 0.5  # ρ(0)
    rho_T: float = 0.02  # ρ(t ≥ T)
    # --- choices the paper does not state
    upsilon_rho: float = 1.0  # υ_ρ, shape of ρ(t) (unstated in the paper)
    g_lower: tuple[float, ...] = (1.0, 2.0)  # 1 + x1² ≥ 1, 3 − cos(x1 x2) ≥ 2
    r0: float = 0.0  # r(0) (unstated)
    theta_hat0: float = 0.0  # ϑ̂_i(0) (unstated)
    gamma_hat0: float = 0.0  # γ̂_1(0) (unstated)
    t_final: float = 20.0  # horizon [s]
    # --- the plant and its dynamic signal (the paper)
    x0: tuple[float, ...] = (0.1, 0.2, 0.1)  # (ξ, x1, x2)(0)
    dynamic_c_bar: float = 1.0  # ṙ = −c̄ r + Ῡ(x1) + d
    dynamic_upsilon: float = 2.5  # Ῡ(x1) = 2.5 x1⁴
    dynamic_d: float = 0.625  # d of the dynamic signal
    # --- exponential funnel of ppc-exp and ablation-exp-funnel: ρ = (ρ0 − ρT) e^{−lt} + ρT with
    #     l = −ln(exp_funnel_residual)/T, i.e. that fraction of the drop ρ0 − ρT is left at t = T
    exp_funnel_residual: float = 0.01  # fraction of ρ0 − ρT left at T by the exponential funnels
    baseline: BaselineConfig = field(default_factory=BaselineConfig)
    output_dt: float = 1e-3  # sampling of the saved series [s]
    solver: SolverConfig = field(default_factory=lambda: FAST_SOLVER)

    def __post_init__(self):
        if len(self.controllers) == 0:
            raise ValueError("controllers must list at least one controller")
        for j, name in enumerate(self.controllers):
            if name not in CONTROLLERS:
                raise ValueError(f"controllers[{j}] = {name!r} is not one of {', '.join(CONTROLLERS)}")
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"controllers must not repeat a name, got {list(self.controllers)}")
        for name in ("T", "varsigma_omega", "epsilon_rate", "upsilon_sigma", "iota_gamma", "iota_theta", "rho_0",
                     "rho_T", "upsilon_rho", "t_final", "output_dt", "dynamic_c_bar"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        for name in ("r0", "theta_hat0", "gamma_hat0", "dynamic_upsilon", "dynamic_d"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not self.sigma_bar > 1.0:
            raise ValueError(f"sigma_bar must be > 1, got {self.sigma_bar}")
        if not self.rho_T < self.rho_0:
            raise ValueError(f"rho_T must be < rho_0 = {self.rho_0}, got {self.rho_T}")
        for name, size in (("varsigma_z", 2), ("g_lower", 2), ("x0", 3)):
            v = getattr(self, name)
            if len(v) != size:
                raise ValueError(f"{name} must have {size} entries, got {list(v)}")
        if not self.varsigma_z[0] > 0.5 or not self.varsigma_z[1] > 0:
            raise ValueError(f"varsigma_z must be > (1/2, 0), got {list(self.varsigma_z)}")
        for j, g in enumerate(self.g_lower):
            if not (math.isfinite(g) and g > 0):
                raise ValueError(f"g_lower[{j}] must be finite and > 0, got {g}")
        if not all(math.isfinite(v) for v in self.x0):
            raise ValueError(f"x0 must be finite, got {list(self.x0)}")
        if not 0.0 < self.exp_funnel_residual < 1.0:
            raise ValueError(f"exp_funnel_residual must be in (0, 1), got {self.exp_funnel_residual}")
        if not self.t_final > self.T:
            raise ValueError(f"t_final must be > T = {self.T}, got {self.t_final}")

    @property
    def exp_funnel_rate(self) -> float:
        """l of the exponential funnel: (ρ0 − ρT) e^{−lT} = exp_funnel_residual · (ρ0 − ρT)."""
        return -math.log(self.exp_funnel_residual) / self.T


def example2_chain(cfg: Example2Config) -> pptc.StrictFeedbackChain:
    """What every controller knows of the plant (the same object for the proposed law and the baselines)."""
    return pptc.StrictFeedbackChain(
        order=2,
        g_lower=cfg.g_lower,
        regressors=(_phi1, _phi2),
        regressor_sizes=(1, 1),
        psi_state=(_psi11, pptc.zero_bound),  # ψ̂₂₁ = 0
        psi_dynamic=(_psi_r, _psi_r),
        dynamic_signal=pptc.DynamicSignal(
            c_bar=cfg.dynamic_c_bar, upsilon_bar=upsilon_bar(cfg.dynamic_upsilon), d=cfg.dynamic_d, r0=cfg.r0
        ),
    )


@njit(cache=True)
def _yd(t: float) -> np.ndarray:
    return np.array([0.5 * (math.sin(t) + math.sin(0.5 * t))])  # y_d = 0.5(sin t + sin 0.5t)


@njit(cache=True)
def _dyd(t: float) -> np.ndarray:
    return np.array([0.5 * (math.cos(t) + 0.5 * math.cos(0.5 * t))])


def example2_reference() -> pptc.FunctionReference:
    return pptc.FunctionReference(_yd, _dyd)


def paper_design(cfg: Example2Config) -> pptc.PPTCDesign:
    """The paper's design for Example 2."""
    return pptc.PPTCDesign.paper(
        T=cfg.T, rho_0=cfg.rho_0, rho_T=cfg.rho_T, sigma_bar=cfg.sigma_bar, upsilon_sigma=cfg.upsilon_sigma,
        upsilon_rho=cfg.upsilon_rho, epsilon=pptc.ExponentialEpsilon(rate=cfg.epsilon_rate),
        varsigma_z=cfg.varsigma_z, varsigma_omega=cfg.varsigma_omega, iota_theta=cfg.iota_theta,
        iota_gamma=cfg.iota_gamma,
    )


def exponential_funnel(cfg: Example2Config) -> pptc.ExponentialFunnel:
    return pptc.ExponentialFunnel(rho_0=cfg.rho_0, rho_inf=cfg.rho_T, rate=cfg.exp_funnel_rate)


def build_controller(name: str, cfg: Example2Config):
    """The controller ``name`` (one of :data:`CONTROLLERS`) for Example 2."""
    chain, ref, paper = example2_chain(cfg), example2_reference(), paper_design(cfg)
    if name == "proposed":
        return pptc.PPTCController(chain, paper, ref)
    if name == "ablation-constant-leakage":  # σ₂ = σ₁: the standard, non-vanishing leakage
        return pptc.PPTCController(chain, pptc.PPTCDesign(**{**_fields(paper), "leakage": paper.rate}), ref)
    if name == "ablation-exp-funnel":  # ρ(t) exponential (non-zero initial slope), σ₁, σ₂ as in the paper
        return pptc.PPTCController(chain, pptc.PPTCDesign(**{**_fields(paper), "funnel": exponential_funnel(cfg)}),
                                   ref)
    if name == "ablation-constant-rate":  # σ₁ ≡ σ̄ from t = 0 (the leakage σ₂ as in the paper)
        return pptc.PPTCController(chain, pptc.PPTCDesign(**{**_fields(paper),
                                                              "rate": pptc.Constant(cfg.sigma_bar)}), ref)
    b = cfg.baseline
    gains = dict(k=b.k, a=b.a, tau=b.tau, iota=b.iota, sigma=b.sigma, eta=b.eta)
    if name == "dsc":
        return AdaptiveDSC(chain, DSCDesign(**gains, funnel=None, report_funnel=paper.funnel), ref)
    if name == "ppc-exp":
        return AdaptiveDSC(chain, DSCDesign(**gains, funnel=exponential_funnel(cfg)), ref)
    raise ValueError(f"unknown controller {name!r}; one of {', '.join(CONTROLLERS)}")


def _fields(design: pptc.PPTCDesign) -> dict:
    names = ("funnel", "rate", "leakage", "epsilon", "varsigma_z", "varsigma_omega", "iota_theta", "iota_gamma",
             "state_scale")
    return {k: getattr(design, k) for k in names}


# ---------------------------------------------------------------------------------------------- metrics
METRIC_KEYS = ("e_T", "max_ratio", "max_e_after_T", "max_e_15_20", "max_w1_15_20", "u_0", "u_max", "energy")


def _windows(cfg: Example2Config) -> tuple[tuple[float, float], ...]:
    """The windows after T in which the claims paragraph follows e and ω₁: [T, 5], [5, 10], [10, 15], [15, 20]."""
    return ((cfg.T, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, 20.0))


def _window_max(t: np.ndarray, v: np.ndarray, lo: float, hi: float) -> float | None:
    sel = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    return float(np.max(np.abs(v[sel]))) if np.any(sel) and t[-1] >= hi - 1e-9 else None


def _metrics(res: pptc.SimulationResult, cfg: Example2Config, paper_rho: np.ndarray) -> dict:
    t = res.t
    e, u = res.e[:, 0], res.u[:, 0]
    w1 = res.omega[:, 0, 0]
    i_T = np.flatnonzero(t == cfg.T)
    done = res.success
    own_rho = res.rho if np.all(np.isfinite(res.rho)) else paper_rho[: t.size]
    windows = {f"max_e_{a:g}_{b:g}": _window_max(t, e, a, b)
               for a, b in _windows(cfg) if b <= cfg.t_final}
    w_windows = {f"max_w1_{a:g}_{b:g}": _window_max(t, w1, a, b)
                 for a, b in _windows(cfg) if b <= cfg.t_final}
    est = np.concatenate([res.theta_hat[:, 0, :], res.gamma_hat[:, 0, :]], axis=1)
    return {
        "e_T": float(e[i_T[0]]) if i_T.size else None,
        "max_ratio": float(np.max(np.abs(e) / own_rho)),  # against the controller's own funnel (dsc: the paper's ρ)
        "max_ratio_paper_funnel": float(np.max(np.abs(e) / paper_rho[: t.size])),
        "max_e_after_T": _window_max(t, e, cfg.T, cfg.t_final),
        "max_e_15_20": _window_max(t, e, 15.0, 20.0),
        "max_w1_15_20": _window_max(t, w1, 15.0, 20.0),
        "max_w1_before_T": _window_max(t, w1, 0.0, cfg.T),
        "w1_T": float(w1[i_T[0]]) if i_T.size else None,
        "u_0": float(abs(u[0])),
        "u_max": float(np.max(np.abs(u))),
        "energy": float(res.energy[-1, 0]) if done else None,
        **windows,
        **w_windows,
        "estimates_max": float(np.max(np.abs(est))) if est.size else 0.0,
        "estimates_final": [float(v) for v in est[-1]],
        "max_abs_states": {"xi": float(np.max(np.abs(res.plant_state[:, 0]))),
                           "x1": float(np.max(np.abs(res.plant_state[:, 1]))),
                           "x2": float(np.max(np.abs(res.plant_state[:, 2]))),
                           "r": float(np.max(np.abs(res.r))) if res.r.size else None},
        **_gain_checks(res, i_T),
        "status": res.status,
        "message": res.message,
        "n_rhs": res.n_rhs,
        "engine": res.engine,
    }


def _gain_checks(res: pptc.SimulationResult, i_T: np.ndarray) -> dict:
    """σ₁, σ₂ at 0, at T (sample index ``i_T[0]``) and at the end (the paper's Fig. 4(c) claim); empty for
    the baselines (their σ₁ is NaN)."""
    s1, s2 = np.asarray(res.sigma1, dtype=float), np.asarray(res.sigma2, dtype=float)
    if s1.size != res.t.size or not np.all(np.isfinite(s1)) or not i_T.size:
        return {}
    k = int(i_T[0])
    return {"sigma1_0": float(s1[0]), "sigma2_0": float(s2[0]), "sigma1_T": float(s1[k]), "sigma2_T": float(s2[k]),
            "sigma1_min_after_T": float(np.min(s1[k:])), "sigma2_final": float(s2[-1])}


def check_example2(cfg: Example2Config, seed: int) -> None:
    """Every check that can be made before the run: each controller's design, x(0) inside its funnel, the
    output's size."""
    plant = Example2Plant()
    x0 = np.array(cfg.x0)
    check_output_size(cfg, [plant.state_size + build_controller(name, cfg).layout.size for name in cfg.controllers])
    for name in cfg.controllers:
        ctrl = build_controller(name, cfg)
        try:
            ctrl.check(0.0, plant.chain_state(0.0, x0))
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"controller {name!r}: {exc}") from None
        reason = pptc.compile_reason(plant, ctrl)
        if cfg.solver.engine == "compiled" and reason is not None:
            raise ConfigError(f'solver.engine = "compiled" is refused for controller {name!r}: this closed loop '
                              f"cannot be compiled: {reason}")


def run_example2(cfg: Example2Config, ctx: RunContext) -> RunOutput:
    t_eval = output_grid(cfg.t_final, cfg.output_dt, (cfg.T, 5.0, 10.0, 15.0))
    solver = cfg.solver.build()
    controllers = {name: build_controller(name, cfg) for name in cfg.controllers}  # validates before running
    paper_rho = np.asarray(paper_design(cfg).funnel.value(t_eval))
    metrics: dict = {}
    series: dict = {"t": t_eval}
    statuses = []
    x0 = np.array(cfg.x0)
    for k, (name, ctrl) in enumerate(controllers.items()):
        ctx.say(f"[{k + 1}/{len(controllers)}] {name} ...")
        wall0 = time.perf_counter()
        res = pptc.simulate(
            Example2Plant(), ctrl, x0, t_eval, solver=solver, theta_hat0=cfg.theta_hat0, gamma_hat0=cfg.gamma_hat0,
            engine=cfg.solver.engine, progress=(lambda t: ctx.progress(t, cfg.t_final)) if ctx.progress else None,
        )
        metrics[name] = _metrics(res, cfg, paper_rho)
        metrics[name]["wall_s"] = time.perf_counter() - wall0
        statuses.append((name, res.status, res.message))
        columns = {
            "t": res.t, "e": res.e[:, 0], "rho": res.rho if np.all(np.isfinite(res.rho)) else paper_rho[: res.t.size],
            "u": res.u[:, 0], "xi": res.plant_state[:, 0], "x1": res.plant_state[:, 1], "x2": res.plant_state[:, 2],
            "w1": res.omega[:, 0, 0], "energy": res.energy[:, 0], "r": res.r[:, 0, 0],
            "theta_hat1": res.theta_hat[:, 0, 0], "theta_hat2": res.theta_hat[:, 0, 1],
        }
        if isinstance(ctrl, pptc.PPTCController):
            columns.update(gamma_hat1=res.gamma_hat[:, 0, 0], sigma1=res.sigma1, sigma2=res.sigma2)
        for col, arr in columns.items():
            series[f"{name}/{col}"] = np.asarray(arr)
        if res.status == Status.INTERRUPTED:
            break
    status = first_failure(statuses)
    message = "; ".join(f"{n}: {m}" for n, _, m in statuses)
    claims = comparison_paragraph(metrics, cfg)  # T, rho_T and the solver are in summary.json "parameters"
    return RunOutput(status=status, message=message, metrics=metrics, timeseries=series,
                     table=comparison_table(metrics, cfg) + "\n\n" + claims, claims=claims, extra={"T": cfg.T})


def comparison_table(metrics: dict, cfg: Example2Config) -> str:
    """The comparison table, one row per controller that ran; columns as wide as their values."""
    columns = [Column("controller"), Column("e(T)", "-", ".3e"), Column("max|e|/rho", "-", ".4f"),
               Column("max|e|, t>=T", "-", ".3e"), Column("max|e|, 15-20 s", "-", ".3e"),
               Column("max|w1|, 15-20 s", "-", ".3e"), Column("|u(0)|", "-", ".4f"), Column("max|u|", "-", ".3f"),
               Column("int u^2 dt", "s", ".2f"), Column("status")]
    rows = [[name, m["e_T"], m["max_ratio"], m["max_e_after_T"], m["max_e_15_20"], m["max_w1_15_20"], m["u_0"],
             m["u_max"], m["energy"], str(m["status"])]
            for name in CONTROLLERS if (m := metrics.get(name)) is not None]
    legend = ("e = x1 - y_d, the tracking error · w1 = alpha1^c - alpha1, the filter error (eq:w) · states, e, w1"
              " and u are dimensionless (the paper gives no units: [-]), so int u^2 dt is in s · max|e|/rho: against"
              " each controller's own funnel (dsc has none: the paper's rho(t), for reference only) · t>=T and"
              f" 15-20 s: the windows of the max · |u(0)|, max|u|, int u^2 dt over [0, {cfg.t_final:g} s]"
              " · -: not reached by the run")
    title = (f"Example 2 (T = {cfg.T:g} s, horizon {cfg.t_final:g} s, rho_T = {cfg.rho_T:g}; solver"
             f" {cfg.solver.method} rtol={cfg.solver.rtol:g})")
    return title + "\n" + render(columns, rows, legend)


def _yes(flag: bool) -> str:
    return "yes" if flag else "NO"


def comparison_paragraph(metrics: dict, cfg: Example2Config) -> str:
    """What the paper claims and what this run shows, one claim per line, computed from the metrics."""
    p = metrics.get("proposed")
    if p is None:
        return "Paper claims not checked: the proposed controller was not run."
    if p["status"] != Status.COMPLETED:
        return f"Paper claims not checked: the proposed controller did not complete ({p['message']})."
    text = "Paper's claims for Example 2, against this run:\n" + render_claims(claims_example2(metrics, cfg))
    if p["max_e_15_20"] is not None:
        text += "".join("\n" + line for line in _ablations(metrics, p))
    return text


def claims_example2(metrics: dict, cfg: Example2Config) -> list[Claim]:
    """The claims as :class:`Claim` objects (the verdicts the paragraph prints)."""
    p, d = metrics["proposed"], metrics.get("dsc")
    if d is not None and (d["status"] != Status.COMPLETED or d.get("max_e_15_20") is None):
        d = None  # the claims against the DSC need its whole run
    return [*_claims_error(p, cfg), *_claim_filter(p, d, cfg), *_claims_against_dsc(p, d),
            *_claims_bounded(p, d, cfg)]


def _win_labels(cfg: Example2Config) -> list[str]:
    return [f"[{a:g},{b:g}]" for a, b in _windows(cfg)]


def _claims_error(p: dict, cfg: Example2Config) -> list[Claim]:
    """(1) the funnel, (2) |e(T)| ≤ ρ_T (by construction once the funnel holds), (3) e window by window."""
    eT, ratio = abs(p["e_T"]), p["max_ratio"]
    inside = ratio < 1
    claims = [Claim("e(t) stays in the funnel, |e| < rho(t).", f"max |e|/rho = {ratio:.3f}.",
                    "reproduced" if inside else "NOT reproduced")]
    by_funnel = " It follows from the funnel holding, since rho(T) = rho_T." if inside else ""
    claims.append(Claim(
        "e(t) reaches the prescribed region |e| <= rho_T within T.",
        f"|e(T)| = {eT:.3g} {'<=' if eT <= cfg.rho_T else '>'} rho_T = {cfg.rho_T:g} ({eT / cfg.rho_T:.1%} of"
        f" rho_T).{by_funnel}",
        "NOT reproduced" if eT > cfg.rho_T else "holds by construction" if inside else "reproduced"))
    wins = [p.get(f"max_e_{a:g}_{b:g}") for a, b in _windows(cfg)]
    if all(w is not None for w in wins):
        phrase, verdict = trend(wins, _win_labels(cfg))
        claims.append(Claim(
            "e(t) then converges asymptotically to zero.",
            f"max |e| on {', '.join(_win_labels(cfg))} s = {', '.join(f'{w:.2e}' for w in wins)}: {phrase}; the"
            f" last window is {wins[-1] / cfg.rho_T:.1%} of rho_T. A {cfg.t_final:g} s run cannot show a limit.",
            "consistent" if verdict == "reproduced" else verdict))
    return claims


def _claim_filter(p: dict, d: dict | None, cfg: Example2Config) -> list[Claim]:
    """(4) the filter error ω₁ within T and after, against the DSC's; every word from the windows."""
    ww = [p.get(f"max_w1_{a:g}_{b:g}") for a, b in _windows(cfg)]
    if not all(w is not None for w in ww):
        return []
    phrase, verdict = trend(ww, _win_labels(cfg))
    ours = (f"max |w1| on [0,T] = {p['max_w1_before_T']:.3g}, |w1(T)| = {abs(p['w1_T']):.3g} (the paper gives no"
            f" size for 'small'); max |w1| on {', '.join(_win_labels(cfg))} s = {', '.join(f'{w:.3g}' for w in ww)}:"
            f" {phrase}.")
    smaller = True
    if d is not None and d.get("max_w1_15_20"):
        r = ww[-1] / d["max_w1_15_20"]
        word = relation(r)
        smaller = word == "smaller"
        ours += (f" On [15,20] s: {ww[-1]:.3g} (proposed) vs {d['max_w1_15_20']:.3g} (dsc), proposed/dsc ="
                 f" {r:.3g}: " + ("about the same as the dsc's" if word == "agrees" else f"{word} than the dsc's")
                 + ".")
    ours += (f" docs/paper_ex2.md, Sensitivity, measures how the filter gain varsigma_omega (here"
             f" {cfg.varsigma_omega:g}) sets w1.")
    if verdict == "reproduced":
        verdict = "consistent" if smaller else "partly"
    elif verdict == "partly" or not smaller:
        verdict = "partly" if verdict == "partly" else "NOT reproduced"
    return [Claim("the filter error w1 is driven to a small region within T and converges to zero; under the"
                  " DSC it does not vanish.", ours, verdict)]


def _claims_against_dsc(p: dict, d: dict | None) -> list[Claim]:
    """(5) the DSC's persistent error, (6) the initial control effort (against our DSC baseline)."""
    if d is None or not p["max_e_15_20"]:
        return []
    r = d["max_e_15_20"] / p["max_e_15_20"]
    word = relation(r)
    r0 = p["u_0"] / d["u_0"]
    word0 = relation(r0)
    gains = " (our DSC gains: the paper does not give Zhang's)"
    return [
        Claim("the DSC baseline keeps a persistent tracking error.",
              f"max |e| on [15,20] s = {d['max_e_15_20']:.2e} (dsc) vs {p['max_e_15_20']:.2e} (proposed),"
              f" dsc/proposed = {r:.3g}: the dsc's is {'about the same' if word == 'agrees' else word}{gains};"
              f" dsc |e(T)| = {abs(d['e_T']):.3g}.", "reproduced" if word == "larger" else "NOT reproduced"),
        Claim("the proposed law needs less initial control effort.",
              f"|u(0)| = {p['u_0']:.3g} (proposed) vs {d['u_0']:.3g} (dsc), proposed/dsc = {r0:.3g}:"
              f" {'about the same' if word0 == 'agrees' else word0}{gains}. After t = 0 (not stated by the paper):"
              f" max |u| {p['u_max']:.3g} vs {d['u_max']:.3g}, int u^2 dt {p['energy']:.4g} vs {d['energy']:.4g} s"
              f" (proposed/dsc = {p['energy'] / d['energy']:.3g}).",
              "reproduced" if word0 == "smaller" else "NOT reproduced"),
    ]


def _claims_bounded(p: dict, d: dict | None, cfg: Example2Config) -> list[Claim]:
    """(7) the estimates, (8) the states, ξ and r stay bounded, (9) σ₁ and σ₂ (by construction)."""
    claims = [Claim("the estimates remain bounded.",
                    f"max |estimate| = {p['estimates_max']:.3g}, final (theta1, theta2, gamma1) ="
                    f" ({', '.join(f'{v:.3g}' for v in p['estimates_final'])}) (a finite run shows sizes, not a"
                    " bound).", "consistent" if math.isfinite(p["estimates_max"]) else "NOT reproduced")]
    ms = p["max_abs_states"]
    text = f"max |xi| = {ms['xi']:.3g}, |x1| = {ms['x1']:.3g}, |x2| = {ms['x2']:.3g}, r = {ms['r']:.3g} (proposed)"
    if d is not None:
        md = d["max_abs_states"]
        text += (f"; {md['xi']:.3g}, {md['x1']:.3g}, {md['x2']:.3g}, {md['r']:.3g} (dsc; it tracks y_d too, with"
                 f" max |e| after T {d['max_e_after_T']:.2g})")
    claims.append(Claim(f"states, xi and r stay bounded{' under both controllers' if d is not None else ''}.",
                        text + ".", "consistent" if math.isfinite(max(ms.values())) else "NOT reproduced"))
    if "sigma1_T" in p:
        ok = (p["sigma1_0"] == p["sigma2_0"] == 1.0 and p["sigma1_T"] == p["sigma2_T"] == cfg.sigma_bar
              and p["sigma1_min_after_T"] == cfg.sigma_bar and p["sigma2_final"] < p["sigma2_T"])
        claims.append(Claim(
            "sigma1 and sigma2 start at 1 and reach sigma_bar within T; then sigma1 stays and sigma2 vanishes.",
            f"sigma1(0) = {p['sigma1_0']:g}, sigma2(0) = {p['sigma2_0']:g}, sigma1(T) = {p['sigma1_T']:g},"
            f" sigma2(T) = {p['sigma2_T']:g}, min sigma1 after T = {p['sigma1_min_after_T']:g}, sigma2 at the end"
            f" = {p['sigma2_final']:.3g} (the design's functions of time, checked on the run's own series).",
            "holds by construction" if ok else "NOT reproduced"))
    return claims


def _ablations(metrics: dict, p: dict) -> list[str]:
    """Each ablation against the proposed law, one wrapped line each."""
    lines = []
    for name, what in (("ablation-constant-leakage", "constant leakage (sigma2 = sigma1)"),
                       ("ablation-exp-funnel", "exponential funnel"),
                       ("ablation-constant-rate", "constant rate (sigma1 = sigma_bar)")):
        a = metrics.get(name)
        if a is None:
            continue
        if a["status"] != Status.COMPLETED:
            lines.append(wrap(f"{what}: did not complete ({a['status']}).", "- "))
            continue
        lines.append(wrap(f"{what}: |e(T)| {abs(a['e_T']):.3g}, max |e| on [15,20] s {a['max_e_15_20']:.2e}"
                          f" ({a['max_e_15_20'] / p['max_e_15_20']:.3g} x proposed), |u(0)| {a['u_0']:.3g}"
                          f" ({a['u_0'] / p['u_0']:.3g} x), max |u| {a['u_max']:.3g}, int u^2 dt {a['energy']:.4g} s"
                          f" ({a['energy'] / p['energy']:.3g} x).", "- "))
    if not lines:
        return []
    return [wrap(f"Ablations, against the proposed law (|e(T)| {abs(p['e_T']):.3g}, max |e| on [15,20] s"
                 f" {p['max_e_15_20']:.2e}, |u(0)| {p['u_0']:.3g}, max |u| {p['u_max']:.3g}, int u^2 dt"
                 f" {p['energy']:.4g} s):"), *lines]


EX2 = Scenario(
    name="paper-ex2",
    summary="The paper's Example 2 (unmodeled dynamics): proposed controller, DSC and PPC baselines, ablations",
    config_type=Example2Config,
    run=run_example2,
    record="scenarios.recording.paper:record_example2",
    check=check_example2,
    controllers=CONTROLLERS,
    select_controller=lambda name: [f'controllers=["{name}"]'],
)
