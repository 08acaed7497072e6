"""Speed of the paper's Example 2 (proposed controller, 20 s): the fast path against the straightforward one.

* straightforward: the closed-loop right-hand side of :class:`pptc.simulate.ClosedLoop` with the law
  evaluated on numpy arrays (``PPTCController._array_lanes = True``: the law as first written, every
  per-chain quantity an array of shape (1,), no memo of the time functions), integrated by
  ``scipy.integrate.solve_ivp(method="RK45", rtol=1e-8)`` (solve_ivp's default atol);
* fast: exactly what ``pptc run paper-ex2`` does for the proposed controller -- :func:`pptc.simulate`
  with the scenario's default solver (``scenarios.paper_ex2.FAST_SOLVER``), the law on Python floats
  (m = 1) and the time functions prefetched at the Runge–Kutta stage times;
* reference: :func:`pptc.simulate` with DOP853 at rtol 1e-10, atol 1e-12. ``--check-reference`` also
  runs RK45 at rtol 1e-8, atol 1e-10 (another method, tight) and prints its distance to the reference:
  the evidence that the reference is converged (measured: 2e-4 ρ, against the 1e-2 ρ criterion).
  Note that the straightforward run is *not* such evidence: solve_ivp's default atol = 1e-6
  dominates rtol = 1e-8 for states of size ≲ 1, so it is a loose solver (measured: 6e-3 ρ).

Accuracy criterion: |e_fast(t) − e_ref(t)| ≤ 0.01 ρ(t) at every output time (1 ms grid). Timings are
wall-clock on a shared machine: noisy. Both paths run in this one process, one after the other; the
fast path is repeated and its best time is used (the straightforward one is too slow to repeat).

Usage::

    .venv/bin/python benchmarks/bench_ex2_speed.py [--repeat 3] [--reference-cache FILE.npz] [--skip-reference]
                                                   [--check-reference]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import pptc
from pptc.simulate import ClosedLoop
from scenarios.paper import output_grid
from scenarios.paper_ex2 import Example2Config, Example2Plant, build_controller


def straightforward(cfg: Example2Config, t_eval: np.ndarray) -> dict:
    ctrl = build_controller("proposed", cfg)
    ctrl._array_lanes = True  # the law on (1,)-arrays, time functions evaluated at every call
    loop = ClosedLoop(Example2Plant(), ctrl)
    y0 = loop.initial_state(0.0, np.array(cfg.x0))
    wall0 = time.perf_counter()
    sol = solve_ivp(loop.rhs, (0.0, cfg.t_final), y0, method="RK45", rtol=1e-8, t_eval=t_eval)
    wall = time.perf_counter() - wall0
    assert sol.success, sol.message
    e = np.array([loop.signals(tk, yk).e[0] for tk, yk in zip(sol.t, sol.y.T, strict=True)])
    u = np.array([loop.signals(tk, yk).u[0] for tk, yk in zip(sol.t, sol.y.T, strict=True)])
    return {"wall": wall, "n_rhs": int(sol.nfev), "e": e, "u": u, "energy": float(sol.y[-1, -1])}


def with_pptc(cfg: Example2Config, t_eval: np.ndarray, solver) -> dict:
    ctrl = build_controller("proposed", cfg)
    wall0 = time.perf_counter()
    res = pptc.simulate(Example2Plant(), ctrl, np.array(cfg.x0), t_eval, solver=solver,
                        theta_hat0=cfg.theta_hat0, gamma_hat0=cfg.gamma_hat0)
    wall = time.perf_counter() - wall0
    assert res.success, res.message
    return {"wall": wall, "n_rhs": res.n_rhs, "e": res.e[:, 0], "u": res.u[:, 0], "energy": float(res.energy[-1, 0]),
            "rho": res.rho}


def compare(name: str, run: dict, ref: dict, rho: np.ndarray) -> float:
    dev = np.abs(run["e"] - ref["e"]) / rho
    k = int(np.argmax(dev))
    print(f"  {name:<16} max |e - e_ref|/rho = {dev[k]:.2e} (at sample {k});"
          f" int u^2 {run['energy']:.3f} vs {ref['energy']:.3f} ({run['energy'] / ref['energy'] - 1:+.2e});"
          f" max|u| {np.max(np.abs(run['u'])):.3f} vs {np.max(np.abs(ref['u'])):.3f}")
    return float(dev[k])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of the fast path (best time used)")
    ap.add_argument("--reference-cache", type=Path, help="store/load the reference run here (.npz)")
    ap.add_argument("--skip-reference", action="store_true", help="timings only, no accuracy check")
    ap.add_argument("--check-reference", action="store_true",
                    help="also run RK45 rtol 1e-8 atol 1e-10 to show that the reference is converged (~1 min)")
    args = ap.parse_args(argv)

    cfg = Example2Config(controllers=("proposed",))
    t_eval = output_grid(cfg.t_final, cfg.output_dt, (cfg.T,))
    fast_solver = cfg.solver.build()
    print(f"Example 2, proposed controller, 0..{cfg.t_final:g} s, {t_eval.size} output samples")
    print(f"fast path: pptc.simulate, {cfg.solver.method} rtol={cfg.solver.rtol:g} atol={cfg.solver.atol:g}")

    ref = None
    if not args.skip_reference:
        if args.reference_cache is not None and args.reference_cache.exists():
            data = np.load(args.reference_cache)
            ref = {k: data[k] for k in data.files}
            ref["energy"] = float(ref["energy"])
            print(f"reference: loaded from {args.reference_cache}")
        else:
            print("reference: pptc.simulate, DOP853 rtol=1e-10 atol=1e-12 (a few minutes) ...", flush=True)
            ref = with_pptc(cfg, t_eval, pptc.Adaptive(method="DOP853", rtol=1e-10, atol=1e-12))
            print(f"  {ref['n_rhs']} right-hand sides, {ref['wall']:.1f} s")
            if args.reference_cache is not None:
                args.reference_cache.parent.mkdir(parents=True, exist_ok=True)
                np.savez(args.reference_cache, **ref)

    print("straightforward: solve_ivp(RK45, rtol=1e-8) on the numpy right-hand side ...", flush=True)
    slow = straightforward(cfg, t_eval)
    us_slow = slow["wall"] / slow["n_rhs"] * 1e6
    print(f"  {slow['n_rhs']} right-hand sides, {slow['wall']:.2f} s ({us_slow:.1f} us each)")
    fast_runs = []
    for k in range(max(1, args.repeat)):
        fast = with_pptc(cfg, t_eval, fast_solver)
        fast_runs.append(fast)
        print(f"fast path run {k + 1}: {fast['n_rhs']} right-hand sides, {fast['wall']:.2f} s"
              f" ({fast['wall'] / fast['n_rhs'] * 1e6:.1f} us each, incl. sampling the outputs)", flush=True)
    best = min(fast_runs, key=lambda r: r["wall"])

    ok = True
    if ref is not None:
        rho = ref["rho"]
        print("accuracy against the reference (criterion: max |e - e_ref|/rho <= 0.01):")
        d_slow = compare("straightforward", slow, ref, rho)
        d_fast = compare("fast path", best, ref, rho)
        ok = d_fast <= 0.01
        print(f"  fast path meets the 1 % criterion: {'yes' if ok else 'NO'} (straightforward: {d_slow:.1e})")
        if args.check_reference:
            tight = with_pptc(cfg, t_eval, pptc.Adaptive(method="RK45", rtol=1e-8, atol=1e-10))
            compare("RK45 1e-8/1e-10", tight, ref, rho)
            print("  (the reference is converged if this is far below the 1e-2 criterion)")
    ratio = slow["wall"] / best["wall"]
    us_fast = best["wall"] / best["n_rhs"] * 1e6
    print(f"speed ratio straightforward / fast = {slow['wall']:.2f} s / {best['wall']:.2f} s = {ratio:.2f}x"
          f"  (right-hand sides {slow['n_rhs']} vs {best['n_rhs']}: {slow['n_rhs'] / best['n_rhs']:.2f}x;"
          f" cost per right-hand side {us_slow:.1f} vs {us_fast:.1f} us: {us_slow / us_fast:.2f}x)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
