"""How much memory the machine can give, and the up-front refusal of work that cannot fit.

A batch is allocated at once (DESIGN.md principle 1), so a Monte Carlo block of a million runs
would otherwise fail inside numpy after minutes of set-up, or push the machine into swap. The
engine estimates the bytes of what it will hold and calls :func:`require_memory` first.
"""

from __future__ import annotations

import os

from .errors import ResourceError

__all__ = ["available_memory", "require_memory", "format_bytes"]


def format_bytes(n: float) -> str:
    """``1.5 GiB``-style rendering of a byte count."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} TiB"  # pragma: no cover


def available_memory() -> int | None:
    """Bytes the system can give now (``MemAvailable`` of /proc/meminfo), else physical memory, else None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def require_memory(needed: float, what: str) -> None:
    """Raise :class:`~wheelsim.errors.ResourceError` when ``needed`` bytes exceed what is available.

    ``what`` names the allocation in the message (e.g. "the time series of 1000000 runs").
    """
    available = available_memory()
    if available is not None and needed > available:
        raise ResourceError(f"{what} need {format_bytes(needed)} of memory, more than the "
                            f"{format_bytes(available)} available", needed=int(needed), available=int(available))
