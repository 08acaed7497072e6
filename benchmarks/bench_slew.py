"""Speed of the main job: the 100 s `slew` with 1 ms control and 1 ms RK4 physics, one process.

Prints wall time and µs per control step split into sense + control, physics and logging, for the
proposed controller and for MRP feedback, measured side by side in one run.

    .venv/bin/python benchmarks/bench_slew.py [--t-final 100] [--period 0.001]
"""

from __future__ import annotations

import argparse
import os
import time

from scenarios.slew import SlewConfig, run_attitude

from scenarios.config import apply_overrides
from scenarios.registry import RunContext


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--t-final", type=float, default=100.0)
    ap.add_argument("--period", type=float, default=0.001)
    a = ap.parse_args()
    print(f"cores: {os.cpu_count()}, slew t_final = {a.t_final} s, control period = {a.period} s, RK4 1 ms physics")
    rows = {}
    for kind in ("pptc", "mrp-feedback"):
        cfg = apply_overrides(SlewConfig(), [f"t_final={a.t_final}", f"control.period={a.period}",
                                             f'controller.kind="{kind}"'])
        w = time.perf_counter()
        out = run_attitude(cfg, RunContext())
        rows[kind] = (time.perf_counter() - w, out.metrics["timing"], out.status)
    print(f"{'controller':<14} {'wall [s]':>9} {'sense+ctrl':>11} {'physics':>9} {'logging':>9}  [µs per control step]")
    for kind, (wall, tm, status) in rows.items():
        print(f"{kind:<14} {wall:>9.2f} {tm['sense_control_us_per_step']:>11.1f} {tm['physics_us_per_step']:>9.1f}"
              f" {tm['logging_us_per_step']:>9.1f}  ({status})")
    print(f"ratio pptc / mrp-feedback wall time: {rows['pptc'][0] / rows['mrp-feedback'][0]:.2f}")


if __name__ == "__main__":
    main()
