r"""The paper's benchmark plants and runners.

Example 1 (``eq:first-order sys``)::

    ẋ = g(t) u + θ(t) φ(x),  g(t) = 1 − 0.5 cos(t x),  θ(t) = 1 + 0.5 sin t,  φ(x) = x sin x,  x(0) = 2,

controlled to zero with T = 0.5, υ_σ = 0.4, ρ₀ = 3, ρ_T = 0.2, υ_ρ = 1, ς_z = 1, ε = exp(−0.1 t),
ι_ϑ = 0.1 for σ̄ ∈ {20, 30, 50, 100}. Choices the paper does not state (documented, parameters):
g̲ = 0.5 (the lower bound of g), ϑ̂(0) = 0, horizon 10 s, energy = ∫₀¹⁰ u² dt.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

import pptc
from pptc import Status
from scenarios.config import ConfigError
from scenarios.paper.report import Claim, ratio_range, relation, render_claims
from scenarios.registry import RunContext, RunOutput, Scenario
from scenarios.resources import check_memory
from scenarios.tables import Column, render

__all__ = ["EX1", "Example1Config", "Example1Plant", "SolverConfig", "example1_controller", "run_example1"]

PAPER_TABLE1_ENERGY = {20.0: 1066.0, 30.0: 1128.0, 50.0: 1231.0, 100.0: 1422.0}


@dataclass(frozen=True)
class SolverConfig:
    """Integration of the closed loop: an adaptive scipy method, or fixed-step ``rk4`` with step ``dt``."""

    method: Literal["RK45", "RK23", "DOP853", "LSODA", "Radau", "BDF", "rk4"] = "RK45"  # scipy method, or rk4
    rtol: float = 1e-8  # adaptive methods only
    atol: float = 1e-10  # adaptive methods only
    dt: float = 1e-4  # rk4 only [s]
    engine: Literal["auto", "compiled", "python"] = "auto"  # the loop's right-hand side: compiled when it can be

    def build(self) -> pptc.Adaptive | pptc.FixedStep:
        if self.method == "rk4":
            return pptc.FixedStep(dt=self.dt)
        return pptc.Adaptive(method=self.method, rtol=self.rtol, atol=self.atol)

    def __post_init__(self):
        self.build()  # validates the numbers
        if self.engine not in ("auto", "compiled", "python"):
            raise ValueError(f"solver.engine must be 'auto', 'compiled' or 'python', got {self.engine!r}")


class Example1Plant:
    """ẋ = g(t)u + θ(t)φ(x) of ``eq:first-order sys``; the chain state is x itself (m = 1, n = 1)."""

    state_size = 1

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        g = 1.0 - 0.5 * np.cos(t * x[0])
        theta = 1.0 + 0.5 * np.sin(t)
        return np.array([g * u[0] + theta * x[0] * np.sin(x[0])])

    def chain_state(self, t: float, x: np.ndarray) -> np.ndarray:
        return x.reshape(1, 1)


def _ex1_regressor(xbar: np.ndarray, t: float) -> np.ndarray:
    return xbar * np.sin(xbar)  # φ(x) = x sin x


@dataclass(frozen=True)
class Example1Config:
    """Example 1 of the paper. Units: seconds; x is dimensionless."""

    sigma_bars: tuple[float, ...] = (20.0, 30.0, 50.0, 100.0)  # σ̄ of each run (> 1)
    T: float = 0.5  # prescribed time [s]
    upsilon_sigma: float = 0.4  # υ_σ, shape of σ(t)
    rho_0: float = 3.0  # ρ(0), units of x
    rho_T: float = 0.2  # ρ(t ≥ T), units of x
    upsilon_rho: float = 1.0  # υ_ρ, shape of ρ(t)
    varsigma_z: float = 1.0  # ς_z > 1/2, 1/s
    iota_theta: float = 0.1  # ι_ϑ, adaptation gain
    epsilon_rate: float = 0.1  # ε(t) = exp(−a t)
    g_lower: float = 0.5  # unstated in the paper: min of 1 − 0.5 cos(t x)
    x0: float = 2.0  # x(0)
    theta_hat0: float = 0.0  # unstated in the paper
    t_final: float = 10.0  # horizon [s], unstated in the paper
    output_dt: float = 1e-3  # sampling of the saved series [s]
    solver: SolverConfig = field(default_factory=SolverConfig)

    def __post_init__(self):
        if len(self.sigma_bars) == 0:
            raise ValueError("sigma_bars must list at least one sigma_bar")
        for k, sb in enumerate(self.sigma_bars):
            if not sb > 1.0:
                raise ValueError(f"sigma_bars[{k}] must be > 1, got {sb}")
        for name in ("T", "t_final", "output_dt"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.t_final > self.T:
            raise ValueError(f"t_final must be > T = {self.T}, got {self.t_final}")


def example1_controller(cfg: Example1Config, sigma_bar: float) -> pptc.PPTCController:
    """The proposed controller for Example 1 with rate-function level σ̄."""
    chain = pptc.StrictFeedbackChain(
        order=1, g_lower=(cfg.g_lower,), regressors=(_ex1_regressor,), regressor_sizes=(1,)
    )
    design = pptc.PPTCDesign.paper(
        T=cfg.T,
        rho_0=cfg.rho_0,
        rho_T=cfg.rho_T,
        sigma_bar=sigma_bar,
        upsilon_sigma=cfg.upsilon_sigma,
        upsilon_rho=cfg.upsilon_rho,
        epsilon=pptc.ExponentialEpsilon(rate=cfg.epsilon_rate),
        varsigma_z=cfg.varsigma_z,
        iota_theta=cfg.iota_theta,
    )
    return pptc.PPTCController(chain, design, pptc.ConstantReference((0.0,)))


def output_grid(t_final: float, dt: float, must_include: tuple[float, ...] = ()) -> np.ndarray:
    """0, dt, 2dt, ..., t_final, plus the listed times (e.g. T), sorted and unique."""
    n = max(2, round(t_final / dt) + 1)
    grid = np.linspace(0.0, t_final, n)
    return np.unique(np.concatenate([grid, [t for t in must_include if 0 < t < t_final]]))


def check_output_size(cfg, state_sizes: list[int]) -> None:
    """The saved series of every run (plant and controller state plus ~16 derived signals per output time, held
    twice: the solver's result and the series written) must fit in memory (ConfigError in the user's keys)."""
    n = round(cfg.t_final / cfg.output_dt) + 1
    need = 2 * 8 * n * sum(size + 16 for size in state_sizes)
    check_memory(need, f"t_final = {cfg.t_final:g} s at output_dt = {cfg.output_dt:g} s saves {n:.3g} samples "
                       f"of {len(state_sizes)} run(s)", "shorten t_final or raise output_dt")


def check_example1(cfg: Example1Config, seed: int) -> None:
    """Every check that can be made before the run: each design, x(0) inside its funnel, the output's size
    (ConfigError)."""
    check_output_size(cfg, [Example1Plant.state_size + example1_controller(cfg, sb).layout.size
                            for sb in cfg.sigma_bars])
    for sb in cfg.sigma_bars:
        ctrl = example1_controller(cfg, sb)
        try:
            ctrl.check(0.0, np.array([[cfg.x0]]))
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"sigma_bar = {sb:g}: {exc}") from None
        reason = pptc.compile_reason(Example1Plant(), ctrl)
        if cfg.solver.engine == "compiled" and reason is not None:
            raise ConfigError(f'solver.engine = "compiled" is refused: this closed loop cannot be compiled: {reason}')


def run_example1(cfg: Example1Config, ctx: RunContext) -> RunOutput:
    t_eval = output_grid(cfg.t_final, cfg.output_dt, (cfg.T,))
    solver = cfg.solver.build()
    controllers = {sb: example1_controller(cfg, sb) for sb in cfg.sigma_bars}  # validates before running
    metrics, series, statuses = {}, {}, []
    for sb, ctrl in controllers.items():
        key = f"{sb:g}"
        res = pptc.simulate(
            Example1Plant(), ctrl, np.array([cfg.x0]), t_eval, solver=solver, theta_hat0=cfg.theta_hat0,
            engine=cfg.solver.engine,
            progress=(lambda t, _sb=sb: ctx.progress(t, cfg.t_final)) if ctx.progress else None,
        )
        x = res.chain_state[:, 0, 0]
        i_T = int(np.flatnonzero(res.t == cfg.T)[0]) if np.any(res.t == cfg.T) else None
        metrics[key] = {
            "x_T": float(x[i_T]) if i_T is not None else None,
            "max_ratio": float(np.max(np.abs(res.z[:, 0, 0]))),
            "x_10": float(x[-1]) if res.success else None,
            "u_0": float(res.u[0, 0]),
            "u_max": float(np.max(np.abs(res.u[:, 0]))),
            "energy": float(res.energy[-1, 0]) if res.success else None,
            "paper_energy": PAPER_TABLE1_ENERGY.get(sb),  # the paper's Table 1 (None for a σ̄ it does not list)
            "theta_final": float(res.theta_hat[-1, 0, 0]),
            "theta_max": float(np.max(res.theta_hat[:, 0, 0])),
            "status": res.status,
            "n_rhs": res.n_rhs,
        }
        statuses.append((key, res.status, res.message))
        for name, arr in (
            ("t", res.t), ("x", x), ("u", res.u[:, 0]), ("rho", res.rho), ("theta_hat", res.theta_hat[:, 0, 0]),
            ("energy", res.energy[:, 0]), ("sigma1", res.sigma1), ("sigma2", res.sigma2),
        ):
            series[f"{key}/{name}"] = arr
        if res.status == Status.INTERRUPTED:
            break
    status = first_failure(statuses)
    message = "; ".join(f"sigma_bar={k}: {m}" for k, _, m in statuses)
    comparison = _ex1_comparison(metrics, cfg)
    return RunOutput(status=status, message=message, metrics=metrics, timeseries=series,
                     table=_ex1_table(metrics, cfg) + "\n\n" + comparison, claims=comparison, extra={"T": cfg.T})


def first_failure(statuses: list[tuple]) -> Status:
    """The status of a run of several cases ``(name, status, message)``: the first that did not complete."""
    bad = [s for s in statuses if s[1] != Status.COMPLETED]
    return bad[0][1] if bad else Status.COMPLETED


def _ex1_table(metrics: dict, cfg: Example1Config) -> str:
    h = f"{cfg.t_final:g} s"
    columns = [Column("sigma_bar", "-"), Column("x(T)", "-", ".4e"), Column("max|x|/rho", "-", ".4f"),
               Column(f"x({h})", "-", ".4e"), Column("u(0)", "-", ".4f"), Column("max|u|", "-", ".3f"),
               Column("int u^2 dt", "s", ".2f"), Column("paper Table 1", "?", ".0f"),
               Column(f"theta_hat({h})", "-", ".3e")]
    rows = [[f"{sb:g}", m["x_T"], m["max_ratio"], m["x_10"], m["u_0"], m["u_max"], m["energy"],
             PAPER_TABLE1_ENERGY.get(sb), m["theta_final"]]
            for sb in cfg.sigma_bars if (m := metrics.get(f"{sb:g}")) is not None]
    legend = (f"x and u are dimensionless (the paper gives no units: [-]), so int u^2 dt is in s · rho: the funnel"
              f" rho(t) of eq:mu · int u^2 dt over [0, {h}] · paper Table 1: the paper's energy (its definition,"
              f" horizon and unit unstated: [?]) · theta_hat: the estimate of eq:theta1 · -: not reached by the run")
    return f"Example 1 (T = {cfg.T:g} s, horizon {h})\n" + render(columns, rows, legend)


def _ex1_claims(metrics: dict, cfg: Example1Config) -> list[Claim]:
    """The paper's claims for Example 1 against this run, each verdict chosen by the run's numbers."""
    rows = [(sb, metrics[f"{sb:g}"]) for sb in cfg.sigma_bars if f"{sb:g}" in metrics]
    sbs = ", ".join(f"{sb:g}" for sb, _ in rows)
    ratio = max(m["max_ratio"] for _, m in rows)
    start = abs(cfg.x0) / cfg.rho_0
    at_start = " (the initial |x(0)|/rho_0)" if ratio <= start * (1 + 1e-9) else ""
    claims = [Claim("the trajectory x(t) evolves within the prescribed boundary rho(t).",
                    f"max |x|/rho = {ratio:.4f}{at_start} over sigma_bar = {sbs}.",
                    "reproduced" if ratio < 1 else "NOT reproduced")]
    xT = [abs(m["x_T"]) for _, m in rows]
    dec = all(a > b for a, b in itertools.pairwise(xT))
    within = ("all <= rho_T = {:g} (by construction, from the funnel)" if max(xT) <= cfg.rho_T else
              "not all <= rho_T = {:g}").format(cfg.rho_T)
    claims.append(Claim("a larger sigma_bar gives a smaller error at T.",
                        f"|x(T)| = {', '.join(f'{v:.3e}' for v in xT)} for sigma_bar = {sbs}, {within};"
                        f" decreasing in sigma_bar: {_yes(dec)}.", "reproduced" if dec else "NOT reproduced"))
    u0 = [m["u_0"] for _, m in rows]
    spread = max(u0) - min(u0)
    same = spread <= 1e-12 * max(1.0, max(abs(v) for v in u0))
    claims.append(Claim("the initial control is the same for every sigma_bar (sigma(t) starts at 1).",
                        (f"u(0) = {u0[0]:.6g} for every sigma_bar" if same else
                         f"u(0) = {min(u0):.6g} to {max(u0):.6g} (spread {spread:.3g})") + "; sigma(0) = 1, rho(0),"
                        " theta_hat(0) and x(0) do not depend on sigma_bar.",
                        "holds by construction" if same else "NOT reproduced"))
    return claims + _ex1_energy_claims(rows, sbs, cfg)


def _ex1_energy_claims(rows: list, sbs: str, cfg: Example1Config) -> list[Claim]:
    """Energy increasing in σ̄, the estimate's size, and the energies against the paper's Table 1."""
    en = [m["energy"] for _, m in rows]
    inc = all(a < b for a, b in itertools.pairwise(en))
    th = max(m["theta_max"] for _, m in rows)
    claims = [Claim("a larger sigma_bar requires more energy (Table 1).",
                    f"int_0^{cfg.t_final:g} u^2 dt = {', '.join(f'{v:.4g}' for v in en)} s for sigma_bar = {sbs};"
                    f" increasing in sigma_bar: {_yes(inc)}.", "reproduced" if inc else "NOT reproduced"),
              Claim("the control and the estimate remain bounded.",
                    f"max |u| = {max(m['u_max'] for _, m in rows):.4g}, max theta_hat = {th:.3g} over"
                    f" {cfg.t_final:g} s (a finite run shows sizes, not a bound).", "consistent")]
    paired = [(sb, m["energy"], PAPER_TABLE1_ENERGY[sb]) for sb, m in rows if sb in PAPER_TABLE1_ENERGY]
    if paired:
        ratios = [o / p for _, o, p in paired]
        words = {relation(r) for r in ratios}
        claims.append(Claim(
            "Table 1's energies (1066, 1128, 1231, 1422 for sigma_bar = 20, 30, 50, 100).",
            f"int_0^{cfg.t_final:g} u^2 dt against Table 1: "
            + ", ".join(f"{o:.1f} vs {p:.0f} (sigma_bar = {sb:g})" for sb, o, p in paired)
            + f"; {ratio_range(ratios)}. The paper states neither its energy definition nor its horizon; we do"
            " not fit to it.",
            "reproduced" if words == {"agrees"} else "partly" if "agrees" in words else "NOT reproduced"))
    return claims


def _ex1_comparison(metrics: dict, cfg: Example1Config) -> str:
    """The claims paragraph (one claim per line), computed from this run."""
    rows = [metrics[f"{sb:g}"] for sb in cfg.sigma_bars if f"{sb:g}" in metrics]
    if any(m["energy"] is None or m["x_T"] is None for m in rows):
        return "Comparison with the paper skipped: not every sigma_bar run completed."
    return "Paper's claims for Example 1, against this run:\n" + render_claims(_ex1_claims(metrics, cfg))


def _yes(flag: bool) -> str:
    return "yes" if flag else "NO"


EX1 = Scenario(
    name="paper-ex1",
    summary="The paper's Example 1: first-order plant, proposed controller for sigma_bar in {20, 30, 50, 100}",
    config_type=Example1Config,
    run=run_example1,
    record="scenarios.recording.paper:record_example1",
    check=check_example1,
)
