"""Pieces both benchmark scripts share: the table, the versions, the atomic JSON write.

Standard library only at module level: the scripts' child mode times the heavy imports itself.
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
from pathlib import Path


def table(headers: list[str], rows: list[list[str]]) -> str:
    """A fixed-width text table (wheelsim.report.table, imported when first needed)."""
    from wheelsim.report import table as _table

    return _table(headers, rows)


def versions() -> dict:
    """Python and the numerical packages' versions (None for one that is not installed)."""
    out = {"python": platform.python_version()}
    for name in ("numpy", "numba", "scipy", "control"):
        try:
            out[name] = __import__(name).__version__
        except ImportError:  # pragma: no cover
            out[name] = None
    return out


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` through a temporary file and os.replace (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(data, fh, indent=2)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
