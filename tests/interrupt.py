"""A Ctrl-C at a chosen moment of a campaign: right after its n-th batch reached samples.jsonl (before the
campaign counted it). Used by the campaign and the comparison tests."""

import os
import signal

from scenarios.campaign import folder


def interrupt_after_batches(monkeypatch, n: int = 2) -> None:
    """Send SIGINT to this process right after the ``n``-th batch of rows is appended (``monkeypatch.undo()``
    restores the real append)."""
    real, calls = folder._append_rows, [0]

    def append_then_signal(path, rows):
        real(path, rows)
        calls[0] += 1
        if calls[0] == n:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(folder, "_append_rows", append_then_signal)
