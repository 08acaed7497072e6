"""Monte Carlo throughput (run by hand: ``.venv/bin/python benchmarks/bench_montecarlo.py``), measured in one run.

1. Batch at 1 ms control, N satellites (``--batch``, default 200) of the default campaign's dispersed
   spacecraft: bare physics (``mj_step`` of the batch model, no controller) against the closed loop
   (``scenarios.campaign.batch.run_sample_batch``, metrics only), µs per satellite-physics-step and the ratio.
   A short maneuver (1° in 4 s, T = 5 s, 6 s simulated) keeps this section short; the cost per step does not
   depend on the maneuver.
2. A campaign at Basilisk's fidelity (RK4 1 ms physics, 1 ms control, 100 s slews): ``--fidelity-samples``
   samples (default 20) on ``--workers`` processes (default 2, this machine's cores), seconds per sample and
   samples per Basilisk run (``--basilisk-s``: Basilisk's whole-process time of one 100 s slew, default the
   issue's 3.8 s; ``benchmarks/bench_slew.py`` measures it).
3. The default campaign (``pptc montecarlo slew``: 60 s slews, 10 ms control) on one worker, ``--samples``
   samples (default 1000; 0 skips it): its wall time against the bare physics of its satellite-steps.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from sat_model import PhysicsOptions, SatelliteBatch
from scenarios.campaign import draw_sample, nominal_spacecraft, resolve_campaign, run_campaign, run_sample_batch

SHORT = ["scenario.t_final=6.0", "scenario.controller.T=5.0", "scenario.reference.duration=4.0",
         "scenario.reference.angle_deg=1.0", "scenario.control.period=0.001"]
FIDELITY = ["scenario.t_final=100.0", "scenario.control.period=0.001"]


def bare_us(campaign, n: int, steps: int = 2000) -> float:
    """µs per satellite-step of mj_step on the batch model of the campaign's first n samples (best of 3)."""
    nominal = nominal_spacecraft(campaign.scenario)
    params = [draw_sample(campaign, i, nominal).params for i in range(n)]
    b = SatelliteBatch(params, options=PhysicsOptions("RK4", campaign.scenario.physics.timestep), spacing=0.0)
    b.reset(omega_BN_B=np.random.default_rng(0).normal(0.0, 0.01, (n, 3)))
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        mujoco.mj_step(b.model, b.data, steps)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / (steps * n)


def section_batch(n: int) -> None:
    c = resolve_campaign("slew", None, SHORT, n, None)
    run_sample_batch(c, [0, 1])  # load the machine code
    bare = bare_us(c, n)
    t0 = time.perf_counter()
    rows = run_sample_batch(c, range(n))
    wall = time.perf_counter() - t0
    steps = round(c.scenario.t_final / c.scenario.physics.timestep)
    loop = 1e6 * wall / (steps * n)
    passed = sum(r["pass"] for r in rows)
    print(f"1. batch of {n}, 1 ms control: bare physics {bare:.2f} us/satellite-step, closed loop {loop:.2f}: "
          f"{loop / bare:.2f}x bare physics (target <= 1.5x); {passed}/{n} passed")


def section_fidelity(samples: int, workers: int, basilisk_s: float) -> None:
    c = resolve_campaign("slew", None, FIDELITY, samples, None)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = run_campaign("slew", c, Path(tmp) / "c", workers=workers, batch=max(1, samples // workers))
        wall = time.perf_counter() - t0
    per = wall / samples
    print(f"2. {samples} samples of 100 s at 1 ms control and RK4 1 ms on {workers} workers: {wall:.1f} s, "
          f"{per:.3f} s per sample = {basilisk_s / per:.1f} samples per Basilisk run of {basilisk_s:g} s "
          f"(target >= 10); pass {s['pass_rate']['count']}/{s['pass_rate']['of']}")


def section_default(samples: int) -> None:
    c = resolve_campaign("slew", None, [], samples, None)
    bare = bare_us(c, 50)  # the default batch
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = run_campaign("slew", c, Path(tmp) / "c")
        wall = time.perf_counter() - t0
    steps = samples * round(c.scenario.t_final / c.scenario.physics.timestep)
    physics = bare * 1e-6 * steps
    print(f"3. default campaign, {samples} samples on one worker: {wall:.1f} s; the bare physics of its "
          f"{steps:.3g} satellite-steps {physics:.1f} s: {wall / physics:.2f}x (target <= 1.2x); pass "
          f"{s['pass_rate']['count']}/{s['pass_rate']['of']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=200)
    ap.add_argument("--fidelity-samples", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--basilisk-s", type=float, default=3.8)
    ap.add_argument("--samples", type=int, default=1000)
    a = ap.parse_args()
    section_batch(a.batch)
    if a.fidelity_samples:
        section_fidelity(a.fidelity_samples, a.workers, a.basilisk_s)
    if a.samples:
        section_default(a.samples)


if __name__ == "__main__":
    main()
