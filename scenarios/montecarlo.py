"""Monte Carlo campaigns (``pptc montecarlo``): placeholder until the campaign engine lands."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    """Register the ``montecarlo`` subcommand on the CLI's subparsers."""
    sp = sub.add_parser("montecarlo", help="Monte Carlo campaign over dispersed spacecraft (not available yet)",
                        description="Monte Carlo campaigns are not implemented yet.")
    sp.add_argument("name", help="scenario name")
    sp.set_defaults(func=_not_yet)


def _not_yet(args: argparse.Namespace) -> int:
    import sys

    print("pptc montecarlo: not implemented yet", file=sys.stderr)
    return 2
