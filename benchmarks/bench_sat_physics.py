"""Physics speed of the MuJoCo satellite (run by hand: ``python benchmarks/bench_sat_physics.py``).

Prints microseconds per physics step for one default spacecraft and per satellite-step for a model
holding many, with RK4 at 1 ms, plus the cost of the alternatives that the design avoided (site
torque actuators) or pays for (per-step Python work for reaction wheels).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import mujoco
import numpy as np

from sat_model import (
    PhysicsOptions,
    ReactionWheels,
    Satellite,
    SatelliteBatch,
    build_mjcf,
    load_satellite_params,
)

DEFAULT_TOML = Path(__file__).resolve().parents[1] / "scenarios" / "configs" / "default_spacecraft.toml"


def _best(fn, steps: int, repeat: int) -> float:
    """Best wall time per step over ``repeat`` runs of ``fn(steps)``, in microseconds."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(steps)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "--steps", type=int, default=20000, help="physics steps per timing run (single satellite)"
    )
    ap.add_argument("--batch", type=int, default=100, help="satellites in the batch model")
    ap.add_argument("--repeat", type=int, default=5, help="timing runs; the best is reported")
    args = ap.parse_args()

    params = load_satellite_params(DEFAULT_TOML)
    opts = PhysicsOptions("RK4", 1e-3)
    print(
        f"mujoco {mujoco.__version__}, RK4, dt = 1 ms, default spacecraft (2 panels), best of {args.repeat}"
    )

    sat = Satellite(params, options=opts)
    sat.reset(omega_BN_B=(0.01, 0.02, 0.03))
    sat.set_torque((0.0, 0.0, 10.0))
    one = _best(sat.step, args.steps, args.repeat)
    print(f"  1 satellite, step(n)                    {one:8.2f} us/step")

    def loop(n: int) -> None:
        for _ in range(n):
            sat.set_torque((0.0, 0.0, 10.0))
            sat.step(1)

    print(f"  1 satellite, set_torque + step(1) loop  {_best(loop, args.steps, args.repeat):8.2f} us/step")

    def loop_read(n: int) -> None:
        for _ in range(n):
            sat.step(1)
            _ = sat.sigma_BN, sat.omega_BN_B, sat.H_N

    print(
        f"  1 satellite, step(1) + sigma/omega/H_N  {_best(loop_read, args.steps // 2, args.repeat):8.2f}"
        " us/step"
    )

    nb = args.batch
    batch = SatelliteBatch.copies(params, nb, options=opts)
    batch.reset(omega_BN_B=np.random.default_rng(0).normal(0.0, 0.02, (nb, 3)))
    batch.set_torque(np.tile([0.0, 0.0, 10.0], (nb, 1)))
    bsteps = max(200, args.steps // nb * 5)
    per_step = _best(batch.step, bsteps, args.repeat)
    print(
        f"  {nb} satellites, step(n)                 {per_step:8.2f} us/step = {per_step / nb:6.2f}"
        " us/satellite-step"
    )

    # Avoided alternative: body torque through site motors (one transmission per axis and satellite).
    m = mujoco.MjModel.from_xml_string(build_mjcf([params] * nb, options=opts, torque_actuators=True))
    d = mujoco.MjData(m)
    d.qpos[:] = batch.data.qpos
    d.qvel[:] = batch.data.qvel
    d.ctrl[:] = np.tile([0.0, 0.0, 10.0], nb)
    site = _best(lambda n: mujoco.mj_step(m, d, n), bsteps, args.repeat)
    print(
        f"  {nb} satellites, site torque actuators    {site:8.2f} us/step = {site / nb:6.2f}"
        " us/satellite-step"
    )

    rw = ReactionWheels.pyramid(
        half_angle=0.9553166181245093,
        mass=5.0,
        spin_inertia=0.1,
        transverse_inertia=0.06,
        torque_limit=0.5,
        speed_limit=600.0,
        offset=0.3,
    )
    rw_sat = Satellite(dataclasses.replace(params, actuator=rw), options=opts)
    rw_sat.set_torque((0.0, 0.0, 0.2))
    print(
        f"  1 satellite, 4 reaction wheels, step(n) {_best(rw_sat.step, args.steps, args.repeat):8.2f}"
        " us/step"
    )
    rw_batch = SatelliteBatch.copies(dataclasses.replace(params, actuator=rw), nb, options=opts)
    rw_batch.set_torque((0.0, 0.0, 0.2))
    rwb = _best(rw_batch.step, bsteps, args.repeat)
    print(
        f"  {nb} satellites, 4 wheels each, step(n)   {rwb:8.2f} us/step = {rwb / nb:6.2f} us/satellite-step"
    )


if __name__ == "__main__":
    main()
