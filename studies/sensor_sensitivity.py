"""Sensitivity of the default ``slew`` design to the star tracker's noise (run by hand; docs/attitude.md).

    .venv/bin/python studies/sensor_sensitivity.py [--samples 100] [--workers 2] [--out DIR]

For each cross-boresight 1σ in ``--arcsec`` (about-boresight 8× that) and each controller, a campaign of the
default dispersions (``pptc montecarlo slew``) with that star tracker, the MEKF, and the default design left as
it is (the design rule switched off, so that the runs show what happens beyond it). Prints one Markdown
table: the fraction of samples keeping the pptc funnel (for MRP feedback: staying inside it as a yardstick),
the 99th percentile of the true pointing error after T, the median torque total variation, and whether the
design rule would have accepted the design; then the largest noise the default design survives (every
sample keeps the funnel and meets 0.01° after T).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from scenarios.attitude.scenarios import SlewConfig, check_design_rule, spacecraft_params
from scenarios.campaign import read_rows, resolve_campaign, run_campaign
from scenarios.config import ConfigError, apply_overrides

ARCSEC = math.pi / 180.0 / 3600.0


def _overrides(cross_arcsec: float) -> list[str]:
    c, a = cross_arcsec * ARCSEC, 8.0 * cross_arcsec * ARCSEC
    return [f'scenario.spacecraft.overrides=["sensors.star_tracker.cross_boresight_std = {c!r}", '
            f'"sensors.star_tracker.about_boresight_std = {a!r}"]', "scenario.navigation.design_check=false"]


def _rule(cross_arcsec: float) -> str:
    """What the design rule says of the default design with this star tracker."""
    sets = [s.removeprefix("scenario.") for s in _overrides(cross_arcsec)[:1]]
    cfg = apply_overrides(SlewConfig(), sets)
    try:
        check_design_rule(cfg, spacecraft_params(cfg, 0))
    except ConfigError:
        return "refused"
    return "ok"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--arcsec", type=float, nargs="+", default=[1.0, 2.0, 5.0, 10.0, 20.0])
    ap.add_argument("--controllers", nargs="+", default=["pptc", "mrp-feedback"])
    ap.add_argument("--out", type=Path, default=None, help="keep the campaign folders here (default: a temp dir)")
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="pptc-sensitivity-"))
    print("| star tracker 1σ (cross / about) | design rule | controller | funnel kept | p99 true error after T [deg] "
          "| median TV [N m] |")
    print("|---|---|---|---|---|---|")
    survived = []
    for x in args.arcsec:
        rule = _rule(x)
        for kind in args.controllers:
            sets = [*_overrides(x), f'scenario.controller.kind="{kind}"']
            campaign = resolve_campaign("slew", None, sets, args.samples, None)
            folder = root / f"{kind}-{x:g}arcsec"
            run_campaign("slew", campaign, folder, workers=args.workers)
            rows, _ = read_rows(folder)
            kept = np.mean([r["criteria"]["funnel_kept"] for r in rows.values()])
            err = [r["metrics"]["max_pointing_error_after_T_deg"] for r in rows.values()]
            err = np.array([np.inf if e is None else e for e in err])
            tv = np.median([r["metrics"]["torque_total_variation"] for r in rows.values()])
            p99 = float(np.percentile(err, 99))
            print(f"| {x:g}″ / {8 * x:g}″ | {rule} | {kind} | {100 * kept:.0f} % | {p99:.3g} | {tv:.0f} |",
                  flush=True)
            if kind == "pptc" and kept == 1.0 and np.all(err <= 0.01):
                survived.append(x)
    best = max(survived) if survived else None
    print(f"\nlargest cross-boresight noise the default pptc design survives in every sample: "
          f"{'none' if best is None else f'{best:g}″ (about the boresight {8 * best:g}″)'}; folders in {root}")


if __name__ == "__main__":
    main()
