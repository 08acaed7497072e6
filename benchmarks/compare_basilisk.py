"""Compare our flexible-spacecraft simulator with Basilisk, sample by sample, on two runs.

What is compared (the default spacecraft: hub + two hinged panels, RK4 at 1 ms in both):

(a) closed loop: the 60 deg step about +z_B under MRP feedback (K = 150 N m, P = 400 N m s, no
    integral term), control period 1 ms, 100 s. Basilisk: ``benchmarks/basilisk_slew.py`` with
    ``mrpFeedback``. Ours: the ``slew`` scenario with ``controller.kind = "mrp-feedback"`` and
    ``reference.profile = "step"``, run twice: with the spacecraft file's 40 N m per-axis torque
    limit (which clips the first ~8 ms; Basilisk applies no limit) and with the limit raised to
    1000 N m (never reached), which is the like-for-like comparison.
(b) open loop: a constant body torque (5, -3, 10) N m for 10 s, then none, 20 s in total. Basilisk:
    ``basilisk_slew.py --open-loop 5 -3 10 10``. Ours: the ``open-loop`` scenario with
    ``open_loop.torque_schedule = [[10, 5, -3, 10]]``, sampled every 1 ms.

For each, over the samples common to both (aligned on the k * 1 ms grid) it prints the largest
attitude difference (principal angle of the MRP difference, rad), rate difference (|omega_ours -
omega_bsk|, rad/s) and panel-angle difference (over both panels, rad; Basilisk's theta is our hinge
angle, same sign, with the frames of basilisk_slew.py), and the final pointing error of each (deg;
for the open loop, which has no target, the final principal angle from the initial attitude). The
last line is ``COMPARE_JSON {...}`` with those numbers.

How to run it (from the project root, with the project's venv)::

    .venv/bin/python benchmarks/compare_basilisk.py --basilisk-python /path/to/bsk-venv/bin/python

Basilisk lives in its own venv (``python -m venv bsk-venv && bsk-venv/bin/pip install bsk``): it is
not a project dependency, so ``basilisk_slew.py`` runs as a subprocess of that interpreter and hands
its series over in npz files (in a temporary directory). Our side runs in this process. This is a
check run by hand, not a test.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from sat_model.attitude import mrp_error, principal_angle  # noqa: E402
from scenarios.attitude.open_loop import OpenLoopConfig  # noqa: E402
from scenarios.attitude.open_loop import run as run_open_loop  # noqa: E402
from scenarios.attitude.scenarios import SlewConfig, run_attitude  # noqa: E402
from scenarios.config import apply_overrides  # noqa: E402
from scenarios.registry import RunContext  # noqa: E402

BASILISK_SCRIPT = ROOT / "benchmarks" / "basilisk_slew.py"
DT = 0.001  # s, the common sample grid (control period / output interval)
SIGMA_TARGET = np.array([0.0, 0.0, math.tan(math.radians(60.0) / 4.0)])  # the 60 deg step about +z

# Basilisk's simpleNav hands the controller the exact state: our ideal navigation
CLOSED_LOOP = ["t_final=100.0", "control.period=0.001", 'controller.kind="mrp-feedback"', 'reference.profile="step"',
               'navigation.kind="ideal"']
NO_LIMIT = 'spacecraft.overrides=["actuator.torque_limit = [1000.0, 1000.0, 1000.0]"]'
OPEN_LOOP = ["t_final=20.0", "output.dt=0.001", "open_loop.torque_schedule=[[10.0, 5.0, -3.0, 10.0]]"]
BSK_CLOSED = ["--t-final", "100", "--period", "0.001"]
BSK_OPEN = ["--open-loop", "5", "-3", "10", "10", "--t-final", "20", "--period", "0.001"]


def run_basilisk(python: str, args: list[str], npz: Path) -> tuple[dict, dict]:
    """Run basilisk_slew.py under the Basilisk interpreter; its JSON line and saved series."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    cmd = [python, str(BASILISK_SCRIPT), *args, "--save", str(npz)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=npz.parent, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("BASILISK_JSON ")]
    if not lines:
        raise RuntimeError(f"no BASILISK_JSON line from {' '.join(cmd)}:\n{proc.stdout}\n{proc.stderr}")
    with np.load(npz) as data:
        series = {k: np.asarray(data[k], dtype=float) for k in ("t", "sigma_BN", "omega_BN_B", "panel_angle")}
    return json.loads(lines[-1][len("BASILISK_JSON "):]), series


def ours(timeseries: dict) -> dict:
    return {k: np.asarray(timeseries[k], dtype=float) for k in ("t", "sigma_BN", "omega_BN_B", "panel_angle")}


def align(a: dict, b: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices into a and b of the samples at the same k * DT, and those k."""
    ka = np.rint(a["t"] / DT).astype(np.int64)
    kb = np.rint(b["t"] / DT).astype(np.int64)
    for name, t, k in (("ours", a["t"], ka), ("basilisk", b["t"], kb)):
        off = float(np.max(np.abs(t - k * DT)))
        if off > 1e-9:
            raise RuntimeError(f"{name}: samples off the {DT} s grid by up to {off:.3g} s")
        if np.any(np.diff(k) <= 0):
            raise RuntimeError(f"{name}: sample times not strictly increasing")
    common, ia, ib = np.intersect1d(ka, kb, assume_unique=True, return_indices=True)
    return ia, ib, common


def compare(name: str, mine: dict, bsk: dict, target: np.ndarray | None) -> dict:
    ia, ib, common = align(mine, bsk)
    att = principal_angle(mrp_error(mine["sigma_BN"][ia], bsk["sigma_BN"][ib]))
    rate = np.linalg.norm(mine["omega_BN_B"][ia] - bsk["omega_BN_B"][ib], axis=-1)
    panel = np.max(np.abs(mine["panel_angle"][ia] - bsk["panel_angle"][ib]), axis=-1)
    ref = np.zeros(3) if target is None else target

    def final_deg(series: dict) -> float:
        return float(np.degrees(principal_angle(mrp_error(series["sigma_BN"][-1], ref))))

    t = common * DT
    result = {
        "samples_ours": int(mine["t"].size),
        "samples_basilisk": int(bsk["t"].size),
        "samples_common": int(common.size),
        "t_common": [float(t[0]), float(t[-1])],
        "max_attitude_diff_rad": float(np.max(att)),
        "t_max_attitude_diff": float(t[np.argmax(att)]),
        "max_rate_diff_rad_s": float(np.max(rate)),
        "t_max_rate_diff": float(t[np.argmax(rate)]),
        "max_panel_angle_diff_rad": float(np.max(panel)),
        "t_max_panel_angle_diff": float(t[np.argmax(panel)]),
        "max_abs_panel_angle_ours_rad": float(np.max(np.abs(mine["panel_angle"]))),
        "max_abs_panel_angle_basilisk_rad": float(np.max(np.abs(bsk["panel_angle"]))),
        "final_error_ours_deg": final_deg(mine),
        "final_error_basilisk_deg": final_deg(bsk),
    }
    kind = "pointing error" if target is not None else "angle from the initial attitude (no target)"
    print(f"\n== {name}")
    print(f"samples: ours {result['samples_ours']}, basilisk {result['samples_basilisk']}, "
          f"common {result['samples_common']} (t = {t[0]:g} .. {t[-1]:g} s)")
    print(f"max attitude difference     {result['max_attitude_diff_rad']:.3e} rad"
          f"   (at t = {result['t_max_attitude_diff']:g} s)")
    print(f"max rate difference         {result['max_rate_diff_rad_s']:.3e} rad/s"
          f" (at t = {result['t_max_rate_diff']:g} s)")
    print(f"max panel-angle difference  {result['max_panel_angle_diff_rad']:.3e} rad"
          f"   (at t = {result['t_max_panel_angle_diff']:g} s; max |angle| ours "
          f"{result['max_abs_panel_angle_ours_rad']:.3e}, basilisk {result['max_abs_panel_angle_basilisk_rad']:.3e})")
    print(f"final {kind}: ours {result['final_error_ours_deg']:.6e} deg, "
          f"basilisk {result['final_error_basilisk_deg']:.6e} deg")
    return result


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--basilisk-python", required=True, help="the Python interpreter of the venv with Basilisk")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="compare_basilisk_") as tmp:
        print("running Basilisk: closed loop ...", flush=True)
        bsk_a_json, bsk_a = run_basilisk(args.basilisk_python, BSK_CLOSED, Path(tmp) / "tmp.npz")
        print("running Basilisk: open loop ...", flush=True)
        bsk_b_json, bsk_b = run_basilisk(args.basilisk_python, BSK_OPEN, Path(tmp) / "tmp2.npz")

    ctx = RunContext()
    print("running ours: closed loop, 40 N m limit ...", flush=True)
    a_lim = ours(run_attitude(apply_overrides(SlewConfig(), CLOSED_LOOP), ctx).timeseries)
    print("running ours: closed loop, no effective limit ...", flush=True)
    a_free = ours(run_attitude(apply_overrides(SlewConfig(), [*CLOSED_LOOP, NO_LIMIT]), ctx).timeseries)
    print("running ours: open loop ...", flush=True)
    b = ours(run_open_loop(apply_overrides(OpenLoopConfig(), OPEN_LOOP), ctx).timeseries)

    results = {
        "closed_loop_limit_40Nm": compare("(a) closed loop, ours with the 40 N m limit", a_lim, bsk_a, SIGMA_TARGET),
        "closed_loop_no_limit": compare("(a) closed loop, ours without an effective limit", a_free, bsk_a,
                                        SIGMA_TARGET),
        "open_loop": compare("(b) open loop, (5, -3, 10) N m for 10 s", b, bsk_b, None),
        "basilisk_json": {"closed_loop": bsk_a_json, "open_loop": bsk_b_json},
    }
    print("COMPARE_JSON " + json.dumps(results), flush=True)


if __name__ == "__main__":
    main()
