"""The ``pptc`` console entry point: the interrupt handler first, then the (heavy) imports.

Importing the command line loads numpy, numba and the project; a Ctrl-C or SIGTERM during those imports
must end as exit 130 with one line, not a traceback, so this module imports nothing heavy itself.
"""

from __future__ import annotations

import signal
import sys


def main() -> int:
    from scenarios.signals import INTERRUPTS

    INTERRUPTS.install()
    try:
        from scenarios.cli import main as cli_main
    except KeyboardInterrupt:
        sys.stderr.write(f"pptc: interrupted by {INTERRUPTS.name or 'the user'} while starting; nothing was written\n")
        return 130
    code = cli_main()
    # The command has written everything: ignore further interrupts, or one arriving while the interpreter shuts
    # down (a few tenths of a second of library teardown, with Python's default handlers back) would kill the
    # process by the signal instead of letting it exit with its code.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    return code
