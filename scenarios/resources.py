"""What a run will need of the machine, checked before it starts: a run whose logs cannot fit in memory is bad
input, said in the keys the user typed, not a MemoryError an hour later."""

from __future__ import annotations

import os

from scenarios.config import ConfigError

__all__ = ["MEMORY_FRACTION", "available_memory", "check_memory", "human_bytes"]

MEMORY_FRACTION = 0.5  # a run may plan to use at most this share of the memory available when it starts


def available_memory() -> int:
    """Bytes of memory available now (Linux: MemAvailable; elsewhere the physical memory)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 62  # unknown: do not refuse


def human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{n:.0f} B"
        n /= 1024
    raise AssertionError


def check_memory(need: float, what: str, fix: str) -> None:
    """ConfigError when ``need`` bytes exceed :data:`MEMORY_FRACTION` of the available memory.

    ``what`` says where the bytes come from in the user's keys ("t_final = 1e9 s at control.period = 0.01 s
    logs 1e11 control steps"), ``fix`` what to change.
    """
    avail = available_memory()
    if need > MEMORY_FRACTION * avail:
        raise ConfigError(f"{what}: that needs about {human_bytes(need)} of memory, and this machine has "
                          f"{human_bytes(avail)} available; {fix}")
