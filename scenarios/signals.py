"""Ctrl-C and SIGTERM as one thing: a :class:`KeyboardInterrupt` wherever Python is, remembered, and held back
around the few writes that must finish (a run folder's final summary and its swap into place).

The command line installs :data:`INTERRUPTS` before it imports anything heavy, so an interrupt at any
instant -- during the imports, numba's cache load, the run, the writes -- ends as exit 130 with no
traceback. Code that catches a broad ``Exception`` asks :attr:`Interrupts.received` whether the error was
really the interrupt arriving inside a library (numba turns it into a ``SystemError`` while loading its
cache, for example).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["INTERRUPTS", "Interrupts"]

NAMES = {signal.SIGINT: "Ctrl-C (SIGINT)", signal.SIGTERM: "SIGTERM"}


class Interrupts:
    """The process's SIGINT/SIGTERM handler (see the module docstring)."""

    def __init__(self) -> None:
        self.received: int | None = None  # the first signal received, if any
        self._held = 0
        self._pending = False

    def install(self) -> None:
        """Route SIGINT and SIGTERM here (main thread only; a no-op elsewhere)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    @contextlib.contextmanager
    def installed(self) -> Iterator[None]:
        """Route SIGINT and SIGTERM here for the block, then restore the handlers found (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
        self.install()
        try:
            yield
        finally:
            for sig, handler in before.items():
                if handler is not None:
                    signal.signal(sig, handler)

    def reset(self) -> None:
        """Forget a received signal (tests that run several commands in one process)."""
        self.received, self._pending = None, False

    @property
    def name(self) -> str:
        """The received signal as the user knows it ('' when none)."""
        return NAMES.get(self.received, f"signal {self.received}") if self.received is not None else ""

    def _handle(self, signum: int, frame) -> None:
        if self.received is None:
            self.received = signum
        if self._held:
            self._pending = True
            return
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def held(self, reraise: bool = True) -> Iterator[None]:
        """Hold interrupts back for the block; at its end, raise the held one (``reraise``) or keep it only in
        :attr:`received` (the last writes of a command, after which it exits 130 anyway)."""
        self._held += 1
        try:
            yield
        finally:
            self._held -= 1
            if not self._held and self._pending:
                self._pending = False
                if reraise:
                    raise KeyboardInterrupt


INTERRUPTS = Interrupts()
