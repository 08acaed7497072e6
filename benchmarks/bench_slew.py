"""Speed of the main job, side by side with Basilisk: the 100 s flexible-spacecraft slew, whole processes.

Run by hand (machine quiet, one process at a time)::

    .venv/bin/python benchmarks/bench_slew.py [--repeat 3] [--basilisk-python /path/to/venv-with-bsk/bin/python]

Measured in one run, each the best of ``--repeat`` fresh processes (numba's cache warm: a first run
compiles first):

1. ``pptc run slew --set t_final=100.0 --set control.period=0.001 --no-record`` (RK4 1 ms physics, 1 ms
   control): the whole process; the same with the recording on; at 10 ms control; and the same maneuver
   and controller as Basilisk's (MRP feedback K = 150, P = 400 on the 60° step: ``--controller
   mrp-feedback --set reference.profile="step"``);
2. Basilisk's closed-loop flexible slew (``benchmarks/basilisk_slew.py``: hub + 2 hinged panels, mrpFeedback,
   RK4 1 ms, 100 s) as a whole process, when a Python with ``bsk`` is given (``pip install bsk`` in a venv of
   its own);
3. per control step, one satellite, in process: the time outside ``mj_step`` (the compiled loop and
   Python's part of it) and inside, from ``AttitudeLoop.run(profile=True)``.

Then the ratios, with the targets of the project (README, "Speed").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PPTC = str(Path(sys.executable).with_name("pptc"))
SLEW_1MS = ["--set", "t_final=100.0", "--set", "control.period=0.001"]
SLEW_10MS = ["--set", "t_final=100.0", "--set", "control.period=0.01"]
# the same as Basilisk's: its simpleNav gives the exact state, so the ideal navigation
AS_BASILISK = ["--controller", "mrp-feedback", "--set", 'reference.profile="step"', "--set", 'navigation.kind="ideal"']


def best_process(cmd: list[str], repeat: int) -> float:
    """The best wall time of ``repeat`` runs of a whole process (s); fails loudly if one fails."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
        best = min(best, wall)
    return best


def basilisk(python: str, period: float, repeat: int) -> dict | None:
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        p = subprocess.run([python, str(HERE / "basilisk_slew.py"), "--t-final", "100", "--period", str(period)],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            raise SystemExit(f"basilisk_slew.py failed:\n{p.stderr[-2000:]}")
        line = next(x for x in p.stdout.splitlines() if x.startswith("BASILISK_JSON "))
        info = json.loads(line.split(" ", 1)[1]) | {"wall_s": wall}
        if best is None or wall < best["wall_s"]:
            best = info
    return best


def per_step_us() -> dict:
    """µs per control step outside and inside mj_step, one satellite, 1 ms control, 100 s, in process."""
    from scenarios.attitude.scenarios import SlewConfig, check_attitude
    from scenarios.config import apply_overrides

    cfg = apply_overrides(SlewConfig(), ["t_final=100.0", "control.period=0.001"])
    loop = check_attitude(cfg, 0).loop(log=True)
    loop.run()  # loads (or compiles) the machine code
    best = None
    for _ in range(3):
        loop.run(profile=True)
        if best is None or loop.timing.step_us < best.step_us:
            best = loop.timing
    return {"outside_mj_step_us": best.step_us, "mj_step_us": best.physics_us}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--basilisk-python", default=os.environ.get("BSK_PYTHON"),
                    help="a Python with bsk installed (default: $BSK_PYTHON; none: Basilisk is not run)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = ["--out", str(Path(tmp) / "run"), "--quiet"]
        subprocess.run([PPTC, "run", "slew", *SLEW_1MS, *out, "--no-record"], capture_output=True)  # warm caches
        rows = {
            "pptc 1 ms control, no recording": best_process([PPTC, "run", "slew", *SLEW_1MS, *out, "--no-record"],
                                                            a.repeat),
            "pptc 1 ms control, with recording": best_process([PPTC, "run", "slew", *SLEW_1MS, *out], a.repeat),
            "pptc 10 ms control, no recording": best_process([PPTC, "run", "slew", *SLEW_10MS, *out, "--no-record"],
                                                             a.repeat),
            "MRP feedback, step, 1 ms, no recording": best_process(
                [PPTC, "run", "slew", *SLEW_1MS, *AS_BASILISK, *out, "--no-record"], a.repeat),
        }
    bsk = basilisk(a.basilisk_python, 0.001, a.repeat) if a.basilisk_python else None
    step = per_step_us()
    print(f"cores: {os.cpu_count()}; 100 s slew of the flexible spacecraft, RK4 1 ms physics; best of {a.repeat} "
          "whole processes")
    for name, wall in rows.items():
        print(f"  {name:<38} {wall:6.2f} s")
    base = rows["pptc 1 ms control, no recording"]
    if bsk is not None:
        print(f"  {'Basilisk 1 ms control (mrpFeedback)':<38} {bsk['wall_s']:6.2f} s   (import "
              f"{bsk['import_s']:.2f} s, set-up {bsk['setup_s']:.2f} s, simulation {bsk['simulate_s']:.2f} s; final "
              f"error {bsk['final_error_deg']:.2g} deg)")
        print(f"  ratio pptc / Basilisk at 1 ms control: {base / bsk['wall_s']:.2f}   (target: pptc <= 3.0 s, "
              "Basilisk 3.8 s in the issue's measurement)")
        same = rows["MRP feedback, step, 1 ms, no recording"]
        print(f"  the same maneuver and controller as Basilisk (MRP feedback, step): {same / bsk['wall_s']:.2f}")
    else:
        print("  Basilisk: not run (give --basilisk-python or $BSK_PYTHON: a Python with `pip install bsk`)")
    print(f"  recording on / off: {rows['pptc 1 ms control, with recording'] / base:.2f}   (target <= 2)")
    print(f"  10 ms control: {rows['pptc 10 ms control, no recording']:.2f} s   (target <= 2.0 s)")
    print(f"per control step, one satellite, 1 ms control: {step['outside_mj_step_us']:.2f} us outside mj_step "
          f"(target <= 10 us), {step['mj_step_us']:.2f} us in mj_step; ratio outside/inside "
          f"{step['outside_mj_step_us'] / step['mj_step_us']:.2f}")


if __name__ == "__main__":
    main()
