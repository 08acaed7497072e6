"""Speed of the paper's Example 2 (proposed controller, 20 s): the fast path against the straightforward one.

* straightforward: the closed loop written directly with numpy (:func:`straightforward_rhs` below, the
  plant and the n = 2 law from the paper's equations, every quantity a numpy value) and integrated
  by ``scipy.integrate.solve_ivp(method="RK45", rtol=1e-8)`` (solve_ivp's default atol). It is a
  baseline, not pptc code; its trajectory is checked against the reference like the fast path's.
* fast: exactly what ``pptc run paper-ex2 --controller proposed`` does -- :func:`pptc.simulate` with
  the scenario's default solver (RK45, ``scenarios.paper.ex2.FAST_SOLVER``) and ``engine="auto"``,
  which compiles the loop (:mod:`pptc.compiled`: the law kernel every caller uses, the time-function
  kernel, the scenario's numba plant and chain functions, RK45 steps in compiled code). Timed three ways:
  - **fresh process**: a new Python process that imports pptc, builds the controller and simulates
    (wall clock of the whole process: interpreter start, imports, loading the compiled code from
    numba's disk cache, the run, the output signals); this is what every run after the first costs;
  - **in process**: the same call repeated in this process (nothing left to load);
  - **whole command**: ``pptc run paper-ex2 --controller proposed --out DIR --no-record`` in a new
    process (the run plus imports, metrics and the files it writes), and the same with the Rerun
    recording;
  - **cold cache**: a new process with an empty ``NUMBA_CACHE_DIR``, so everything is compiled (the
    one-off cost of the first run after installing or editing pptc).
* reference: :func:`pptc.simulate` with DOP853 at rtol 1e-10, atol 1e-12.

Accuracy criterion: |e_fast(t) − e_ref(t)| ≤ 0.01 ρ(t) at every output time (1 ms grid). Timings are
wall-clock on a shared machine: noisy; every figure, the straightforward one included, is the best of
``--repeat`` runs (the straightforward solve takes 6-7 s, the whole script about a minute).

Usage::

    .venv/bin/python benchmarks/bench_ex2_speed.py [--repeat 3] [--reference-cache FILE.npz] [--skip-reference]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

# ---------------------------------------------------------------------------------- the straightforward RHS
# Example 2 with the paper's parameters (docs/paper_ex2.md), typed in from the equations with numpy.
T, SIGMA_BAR, VZ, VW, EPS_RATE, UPS_SIGMA, IOTA_G, IOTA_T, RHO_0, RHO_T, UPS_RHO = (
    0.5, 100.0, (5.0, 5.0), 1.0, 0.3, 0.2, 0.1, 0.05, 0.5, 0.02, 1.0)
G_LOW = (1.0, 2.0)


def _mu(t, mu0, muT, ups):
    if t >= T:
        return np.float64(muT), np.float64(0.0)
    a = T - t
    D = a**2 + ups**2 * t**2
    return muT + (mu0 - muT) * a**2 / D, (mu0 - muT) * (-2.0 * ups**2 * T * t * a / D**2)


def closed_loop(t, y):
    """(dy/dt, u, α1) for y = [ξ, x1, x2, α1^c, ϑ̂1, ϑ̂2, γ̂1, r, ∫u²]."""
    xi, x1, x2, ac, th1, th2, ga, r, _ = y
    rho, drho = _mu(t, RHO_0, RHO_T, UPS_RHO)
    s1, _ = _mu(t, 1.0, SIGMA_BAR, UPS_SIGMA)
    eps = np.exp(-EPS_RATE * t)
    s2 = s1 if t < T else SIGMA_BAR * np.exp(-EPS_RATE * (t - T))
    yd = 0.5 * (np.sin(t) + np.sin(0.5 * t))
    dyd = 0.5 * (np.cos(t) + 0.5 * np.cos(0.5 * t))
    # step 1
    z1 = (x1 - yd) / rho
    lam = 1.0 / (1.0 - z1**2)
    k1 = lam / (G_LOW[0] * rho)
    phi1 = x1 * np.exp(-0.5 * x1)
    psi1 = np.sqrt(x1**2 + 0.1) + np.sqrt(r**2 + 0.1)
    Phi1 = phi1**2 + psi1**2 + (z1 / 4) ** 2
    vphi1 = k1 * z1 * Phi1 / np.sqrt((k1 * z1) ** 2 * Phi1 + eps**2)
    abar1 = VZ[0] * s1 * rho * z1 + z1 / (4 * rho) - dyd - drho * z1 + th1 * vphi1
    alpha1 = -k1 * z1 * abar1**2 / (G_LOW[0] * np.sqrt((k1 * z1 * abar1) ** 2 + eps**2))
    w1 = ac - alpha1
    dac = -VW * s1 * w1 - k1 * w1 - ga**2 * w1 / np.sqrt(ga**2 * w1**2 + eps**2)
    # step 2
    z2 = x2 - ac
    k2 = 1.0 / G_LOW[1]
    phi2 = x1 * x2**2
    psi2 = np.sqrt(r**2 + 0.1)
    Phi2 = (k1 / k2 * z1) ** 2 + phi2**2 + psi2**2 + (z2 / 4) ** 2
    vphi2 = k2 * z2 * Phi2 / np.sqrt((k2 * z2) ** 2 * Phi2 + eps**2)
    abar2 = VZ[1] * s1 * z2 + z2 / 4 - dac + th2 * vphi2
    u = -k2 * z2 * abar2**2 / (G_LOW[1] * np.sqrt((k2 * z2 * abar2) ** 2 + eps**2))
    # adaptation, dynamic signal, plant
    dth1 = IOTA_T * (k1 * z1 * vphi1 - 2 * s2 * th1)
    dth2 = IOTA_T * (k2 * z2 * vphi2 - 2 * s2 * th2)
    dga = IOTA_G * (np.abs(w1) - 2 * s2 * ga)
    dr = -r + 2.5 * x1**4 + 0.625
    dxi = -xi + 0.5 * x1**2 * np.sin(x1 * t)
    dx1 = x1 * np.exp(-0.5 * x1) + (1 + x1**2) * x2 + 0.2 * xi * x1 * np.sin(x2 * t)
    dx2 = x1 * x2**2 + (3 - np.cos(x1 * x2)) * u + 0.1 * xi * np.cos(0.5 * x2 * t)
    return np.array([dxi, dx1, dx2, dac, dth1, dth2, dga, dr, u**2]), u, alpha1


def straightforward_rhs(t, y):
    return closed_loop(t, y)[0]


def straightforward_initial_state(x0):
    """α1^c(0) = α1(0), estimates and r at 0 (the scenario's initial state)."""
    y = np.array([*x0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    y[3] = closed_loop(0.0, y)[2]
    return y



def straightforward(x0, t_final, t_eval):
    y0 = straightforward_initial_state(x0)
    wall0 = time.perf_counter()
    sol = solve_ivp(straightforward_rhs, (0.0, t_final), y0, method="RK45", rtol=1e-8, t_eval=t_eval)
    wall = time.perf_counter() - wall0
    assert sol.success, sol.message
    yd = 0.5 * (np.sin(sol.t) + np.sin(0.5 * sol.t))
    u = np.array([closed_loop(tk, yk)[1] for tk, yk in zip(sol.t, sol.y.T, strict=True)])
    return {"wall": wall, "n_rhs": int(sol.nfev), "e": sol.y[1] - yd, "u": u, "energy": float(sol.y[-1, -1]),
            "y0": y0}


# ---------------------------------------------------------------------------------------------- the fast path
_CHILD_CODE = """
import time, numpy as np
t0 = time.perf_counter()
import pptc
from scenarios.paper.ex1 import output_grid
from scenarios.paper.ex2 import Example2Config, Example2Plant, build_controller
cfg = Example2Config(controllers=("proposed",))
t_eval = output_grid(cfg.t_final, cfg.output_dt, (cfg.T,))
t1 = time.perf_counter()
res = pptc.simulate(Example2Plant(), build_controller("proposed", cfg), np.array(cfg.x0), t_eval,
                    solver=cfg.solver.build(), theta_hat0=cfg.theta_hat0, gamma_hat0=cfg.gamma_hat0)
t2 = time.perf_counter()
assert res.success and res.engine == "compiled", (res.status, res.engine)
print(f"{t1 - t0:.6f} {t2 - t1:.6f} {res.n_rhs}")
"""


def fresh_process(env_extra: dict | None = None) -> dict:
    """Wall clock of a whole new Python process running the fast path (and its import / simulate parts)."""
    env = {**os.environ, **(env_extra or {})}
    wall0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _CHILD_CODE], check=True, capture_output=True, text=True, env=env,
                         cwd=Path(__file__).resolve().parents[1])
    wall = time.perf_counter() - wall0
    t_import, t_sim, n_rhs = out.stdout.split()
    return {"wall": wall, "import": float(t_import), "simulate": float(t_sim), "n_rhs": int(n_rhs)}


def whole_command(record: bool) -> dict:
    """Wall clock of ``pptc run paper-ex2 --controller proposed --out DIR [--no-record]``: the run plus
    everything around it (imports, metrics, table, summary.json, timeseries.npz; with ``record`` Rerun's
    import and the .rrd recording)."""
    with tempfile.TemporaryDirectory() as out:
        wall0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "scenarios", "run", "paper-ex2", "--controller", "proposed",
                        "--out", out, *([] if record else ["--no-record"])], check=True, capture_output=True,
                       cwd=Path(__file__).resolve().parents[1])
        return {"wall": time.perf_counter() - wall0}


def in_process(cfg, t_eval, solver, engine="auto") -> dict:
    import pptc
    from scenarios.paper.ex2 import Example2Plant, build_controller

    ctrl = build_controller("proposed", cfg)
    wall0 = time.perf_counter()
    res = pptc.simulate(Example2Plant(), ctrl, np.array(cfg.x0), t_eval, solver=solver,
                        theta_hat0=cfg.theta_hat0, gamma_hat0=cfg.gamma_hat0, engine=engine)
    wall = time.perf_counter() - wall0
    assert res.success, res.message
    return {"wall": wall, "n_rhs": res.n_rhs, "e": res.e[:, 0], "u": res.u[:, 0], "energy": float(res.energy[-1, 0]),
            "rho": res.rho, "engine": res.engine}


def compare(name: str, run: dict, ref: dict, rho: np.ndarray) -> float:
    dev = np.abs(run["e"] - ref["e"]) / rho
    k = int(np.argmax(dev))
    print(f"  {name:<16} max |e - e_ref|/rho = {dev[k]:.2e} (at sample {k});"
          f" int u^2 {run['energy']:.3f} vs {ref['energy']:.3f} ({run['energy'] / ref['energy'] - 1:+.2e});"
          f" max|u| {np.max(np.abs(run['u'])):.3f} vs {np.max(np.abs(ref['u'])):.3f}")
    return float(dev[k])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each timing, the straightforward solve included (best used)")
    ap.add_argument("--reference-cache", type=Path, help="store/load the reference run here (.npz)")
    ap.add_argument("--skip-reference", action="store_true", help="timings only, no accuracy check")
    args = ap.parse_args(argv)
    repeat = max(1, args.repeat)

    import pptc
    from scenarios.paper.ex1 import output_grid
    from scenarios.paper.ex2 import Example2Config, Example2Plant, build_controller

    cfg = Example2Config(controllers=("proposed",))
    t_eval = output_grid(cfg.t_final, cfg.output_dt, (cfg.T,))
    fast_solver = cfg.solver.build()
    print(f"Example 2, proposed controller, 0..{cfg.t_final:g} s, {t_eval.size} output samples; {os.cpu_count()} cores")
    print(f"fast path: pptc.simulate, {cfg.solver.method} rtol={cfg.solver.rtol:g} atol={cfg.solver.atol:g},"
          " engine auto (compiled)")

    # The straightforward loop starts where pptc's does (α1^c(0) = α1(0)).
    ctrl = build_controller("proposed", cfg)
    y0_pptc = ctrl.initial_state(0.0, np.array([cfg.x0[1:]]))
    y0_sf = straightforward_initial_state(cfg.x0)
    assert abs(y0_sf[3] - y0_pptc[0]) <= 1e-12 * abs(y0_pptc[0]), (y0_sf[3], y0_pptc[0])
    # pptc's state order is the same: plant (ξ, x1, x2), controller (α1^c, ϑ̂1, ϑ̂2, γ̂1, r), ∫u²
    # The same equations: at the initial state and at random states with non-zero estimates, α^c and r,
    # before and after T.
    loop = pptc.ClosedLoop(Example2Plant(), ctrl, engine="python")
    rng = np.random.default_rng(1)
    points = [(0.7, y0_sf)] + [(t, y0_sf + rng.uniform(-0.2, 0.2, y0_sf.size) * [1, 1, 1, 1, 1, 1, 1, 5, 0])
                               for t in rng.uniform(0.05, 15.0, 25)]
    for t, y in points:
        d_pptc, d_sf = loop.rhs(t, y), straightforward_rhs(t, y)
        assert np.allclose(d_sf, d_pptc, rtol=1e-12, atol=1e-14), (t, y, d_sf, d_pptc)

    ref = None
    if not args.skip_reference:
        if args.reference_cache is not None and args.reference_cache.exists():
            data = np.load(args.reference_cache)
            ref = {k: data[k] for k in data.files}
            ref["energy"] = float(ref["energy"])
            print(f"reference: loaded from {args.reference_cache} (an earlier run's; delete it after changing"
                  " the law)")
        else:
            print("reference: pptc.simulate, DOP853 rtol=1e-10 atol=1e-12 ...", flush=True)
            ref = in_process(cfg, t_eval, pptc.Adaptive(method="DOP853", rtol=1e-10, atol=1e-12))
            print(f"  {ref['n_rhs']} right-hand sides, {ref['wall']:.1f} s")
            if args.reference_cache is not None:
                args.reference_cache.parent.mkdir(parents=True, exist_ok=True)
                np.savez(args.reference_cache, **{k: v for k, v in ref.items() if k != "engine"})

    print("straightforward: solve_ivp(RK45, rtol=1e-8) on the numpy right-hand side ...", flush=True)
    slows = [straightforward(cfg.x0, cfg.t_final, t_eval) for _ in range(repeat)]
    slow = min(slows, key=lambda r: r["wall"])
    us = slow["wall"] / slow["n_rhs"] * 1e6
    walls = ", ".join(f"{r['wall']:.2f}" for r in slows)
    print(f"  {slow['n_rhs']} right-hand sides, best {slow['wall']:.2f} s of {len(slows)} ({walls}; {us:.1f} us each)")

    fresh = [fresh_process() for _ in range(repeat)]
    best_fresh = min(fresh, key=lambda r: r["wall"])
    for k, r in enumerate(fresh):
        print(f"fast path, fresh process {k + 1}: {r['wall']:.2f} s in all (imports {r['import']:.2f} s,"
              f" simulate {r['simulate']:.2f} s incl. loading the compiled code; {r['n_rhs']} right-hand sides)")
    inproc = [in_process(cfg, t_eval, fast_solver) for _ in range(repeat)]
    best_in = min(inproc, key=lambda r: r["wall"])
    print(f"fast path, in process: best {best_in['wall']:.3f} s of {len(inproc)} ({best_in['n_rhs']} right-hand sides,"
          f" engine {best_in['engine']})")
    bare = min((whole_command(False) for _ in range(repeat)), key=lambda r: r["wall"])
    print(f"whole command `pptc run paper-ex2 --controller proposed --out DIR --no-record`: best {bare['wall']:.2f} s"
          f" of {repeat} (imports, run, metrics, files)")
    command = min((whole_command(True) for _ in range(repeat)), key=lambda r: r["wall"])
    print(f"whole command `pptc run paper-ex2 --controller proposed --out DIR`: best {command['wall']:.2f} s"
          f" of {repeat} (imports, run, metrics, files, recording)")
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_process({"NUMBA_CACHE_DIR": cache})
    print(f"fast path, cold cache (everything compiled): {cold['wall']:.2f} s in all"
          f" (simulate {cold['simulate']:.2f} s)")

    ok = True
    if ref is not None:
        rho = ref["rho"]
        print("accuracy against the reference (criterion: max |e - e_ref|/rho <= 0.01):")
        d_slow = compare("straightforward", slow, ref, rho)
        d_fast = compare("fast path", best_in, ref, rho)
        ok = d_fast <= 0.01
        print(f"  fast path meets the 1 % criterion: {'yes' if ok else 'NO'} (straightforward: {d_slow:.1e})")
    print(f"speed ratio straightforward / fast, fresh process: {slow['wall']:.2f} s / {best_fresh['wall']:.2f} s"
          f" = {slow['wall'] / best_fresh['wall']:.1f}x")
    best_sim = min(r["simulate"] for r in fresh)
    print(f"speed ratio straightforward / fast, fresh process, the simulate call only (loading included):"
          f" {slow['wall']:.2f} s / {best_sim:.2f} s = {slow['wall'] / best_sim:.1f}x")
    print(f"speed ratio straightforward / fast, in process:    {slow['wall']:.2f} s / {best_in['wall']:.3f} s"
          f" = {slow['wall'] / best_in['wall']:.1f}x")
    print(f"speed ratio straightforward / whole command, no recording: {slow['wall']:.2f} s / {bare['wall']:.2f} s"
          f" = {slow['wall'] / bare['wall']:.1f}x  (the command's imports and files counted, the straightforward"
          " solve's imports not)")
    print(f"speed ratio straightforward / whole command:      {slow['wall']:.2f} s / {command['wall']:.2f} s"
          f" = {slow['wall'] / command['wall']:.1f}x  (the command also writes files and a recording)")
    print(f"speed ratio straightforward / fast, cold cache:    {slow['wall']:.2f} s / {cold['wall']:.2f} s"
          f" = {slow['wall'] / cold['wall']:.1f}x  (once, after installing or editing pptc)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
