"""Monte Carlo throughput (run by hand: ``python benchmarks/bench_montecarlo.py``).

Measured in one run, on dispersed spacecraft of the default campaign (inertia ±20 %, products 5 %,
panels ±30 %), RK4 at 1 ms:

1. bare physics: ``SatelliteBatch.step(n)`` of B satellites, no controller (µs per satellite-step);
2. closed loop one at a time: ``run_attitude_batch`` with one satellite, proposed controller at 1 ms;
3. batch path: the same with B satellites in one model and one controller of 3B chains;

then the speed-up ratios, and (4) the campaign throughput of the default slew (60 s, 10 ms control)
with ``run_sample_batch``: seconds per sample and the projected time of 1000 samples.

Sections 1-3 use a short maneuver (1° in 4 s, T = 5 s, 6 s simulated) so that the loop cost per step
is measured without hours of simulation; the cost per step does not depend on the maneuver.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scenarios.montecarlo import draw_sample, nominal_spacecraft, resolve_campaign, run_sample_batch
from scenarios.slew import run_attitude_batch

from sat_model import PhysicsOptions, SatelliteBatch
from scenarios.registry import RunContext

SHORT = ["scenario.t_final=6.0", "scenario.controller.T=5.0", "scenario.reference.duration=4.0",
         "scenario.reference.angle_deg=1.0", "scenario.control.period=0.001"]


def closed_loop_us(campaign, samples) -> tuple[float, list[str]]:
    """Wall µs per satellite-physics-step of run_attitude_batch on these samples, and their statuses."""
    cfg = campaign.scenario
    t0 = time.perf_counter()
    outs = run_attitude_batch(cfg, [s.params for s in samples], np.array([s.inertia_scale for s in samples]),
                              RunContext())
    wall = time.perf_counter() - t0
    steps = round(cfg.t_final / cfg.physics.timestep)
    return 1e6 * wall / (len(samples) * steps), [o.status for o in outs]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=200, help="satellites in the batch (sections 1 and 3)")
    ap.add_argument("--campaign-batch", type=int, default=50, help="samples of the default slew (section 4; 0: skip)")
    args = ap.parse_args()

    campaign = resolve_campaign("slew", None, SHORT, None, None)
    nominal = nominal_spacecraft(campaign.scenario)
    samples = [draw_sample(campaign, i, nominal) for i in range(args.batch)]
    cfg = campaign.scenario
    print(f"RK4, physics {1e3 * cfg.physics.timestep:g} ms, control {1e3 * cfg.control.period:g} ms, "
          f"{cfg.t_final:g} s simulated, batch of {args.batch}")

    batch = SatelliteBatch([s.params for s in samples], options=PhysicsOptions("RK4", cfg.physics.timestep))
    batch.reset(omega_BN_B=np.random.default_rng(0).normal(0.0, 0.01, (args.batch, 3)))
    batch.set_torque(np.tile([1.0, 2.0, 5.0], (args.batch, 1)))
    n = 2000
    t0 = time.perf_counter()
    batch.step(n)
    bare = 1e6 * (time.perf_counter() - t0) / (n * args.batch)
    print(f"  bare physics, {args.batch} satellites, step(n)        {bare:8.2f} us/satellite-step")

    one, st1 = closed_loop_us(campaign, samples[:1])
    print(f"  closed loop, one at a time                    {one:8.2f} us/satellite-step  ({st1[0]})")
    many, stn = closed_loop_us(campaign, samples)
    counts = {st: stn.count(st) for st in sorted(set(stn))}
    print(f"  closed loop, batch of {args.batch:<5}                   {many:8.2f} us/satellite-step  {counts}")
    print(f"  batch / bare physics = {many / bare:.2f}x   one at a time / batch = {one / many:.1f}x   "
          f"one at a time / bare physics = {one / bare:.1f}x")

    if args.campaign_batch:
        default = resolve_campaign("slew", None, [], None, None)
        t0 = time.perf_counter()
        rows = run_sample_batch(default, range(args.campaign_batch))
        wall = time.perf_counter() - t0
        per = wall / args.campaign_batch
        steps = round(default.scenario.t_final / default.scenario.physics.timestep)
        passed = sum(r["pass"] for r in rows)
        print(f"default slew campaign ({default.scenario.t_final:g} s, control "
              f"{1e3 * default.scenario.control.period:g} ms), batch of {args.campaign_batch}: {per:.3f} s/sample = "
              f"{1e6 * per / steps:.2f} us/satellite-step; 1000 samples = {1000 * per / 60:.1f} min on one core "
              f"({passed}/{len(rows)} passed)")


if __name__ == "__main__":
    main()
