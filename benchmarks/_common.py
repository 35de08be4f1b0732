"""Pieces the benchmark scripts share: the table, the versions, the atomic JSON write, the child runs.

Standard library only at module level: the scripts' child mode times the heavy imports itself.
"""

from __future__ import annotations

import argparse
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


def git_state(root: Path) -> dict:
    """The commit measured and the files of src/ that differ from it (others edit while we measure)."""
    import subprocess

    def git(*args):
        proc = subprocess.run(["git", *args], cwd=str(root), capture_output=True, text=True, check=False)
        return proc.stdout.rstrip() if proc.returncode == 0 else None

    dirty = git("status", "--porcelain", "--", "src")
    commit = git("rev-parse", "--short", "HEAD")
    return {"commit": commit and commit.strip(),
            "src_modified": [] if not dirty else [line[3:] for line in dirty.splitlines()]}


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


def median_time(fn, repeats: int) -> tuple[float, list[float]]:
    """Median wall time of ``repeats`` calls of ``fn`` (garbage collected before each), and all times."""
    import gc
    import statistics
    import time

    times = []
    for _ in range(repeats):
        gc.collect()
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def fresh_cache_env(root: str) -> dict:
    """The environment with both of wheelsim's compile caches redirected under ``root``.

    ``NUMBA_CACHE_DIR`` holds numba's compiled functions; ``WHEELSIM_CACHE_DIR`` the generated
    source of the fused loops and batched steppers (numba caches a function only next to a module
    it can import, so an emptied numba cache alone would still find the generated files). A cold
    compile needs both empty.
    """
    return dict(os.environ, NUMBA_CACHE_DIR=os.path.join(root, "numba"), WHEELSIM_CACHE_DIR=os.path.join(root, "wheelsim"))


def count_files(root: str) -> int:
    return sum(len(files) for _, _, files in os.walk(root))


def timed_calls(fn, repeats: int) -> tuple[list[float], list[float]]:
    """Wall and CPU time (this process, every thread) of ``repeats`` calls of ``fn``, garbage
    collected before each. CPU / wall near the number of threads the call runs on means it had
    the cores; well below, it waited for them (a shared machine)."""
    import gc
    import time

    walls, cpus = [], []
    for _ in range(repeats):
        gc.collect()
        start, cpu = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return walls, cpus


def run_child_twice(script: Path, repeats: int, cwd: Path | None = None) -> dict:
    """Run ``script --child`` with empty compile caches ("cold"), then again on them ("cached").

    Each child prints one JSON line of its own timings; this adds its process wall time, the load
    average when it started and, at the end, how many cache files the first run wrote. The
    temporary caches (numba's and wheelsim's generated modules, :func:`fresh_cache_env`) are
    removed afterwards.
    """
    import shutil
    import subprocess
    import sys
    import time

    cache = tempfile.mkdtemp(prefix="wheelsim-bench-cache-")
    env = fresh_cache_env(cache)
    out: dict = {}
    try:
        for label in ("cold", "cached"):
            load = os.getloadavg()[0]
            start = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, str(script), "--child", "--child-repeats", str(repeats)],
                env=env, capture_output=True, text=True, check=False, cwd=None if cwd is None else str(cwd),
            )
            wall = time.perf_counter() - start
            if proc.returncode != 0:
                raise RuntimeError(f"{label} child failed:\n{proc.stderr}")
            out[label] = {**json.loads(proc.stdout.strip().splitlines()[-1]), "process_wall_s": wall,
                          "load_average_1min": load}
            if label == "cold":
                out["cache_files"] = count_files(cache)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    return out


def benchmark_parser(description: str, quick_help: str, default_output: Path, child_repeats: int) -> argparse.ArgumentParser:
    """The options every benchmark script takes: --quick, --output, --skip-compile, and the hidden
    --child / --child-repeats with which it starts itself to time a cold and a cached first call."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--output", type=Path, default=default_output, help="JSON file (default: %(default)s)")
    parser.add_argument("--skip-compile", action="store_true", help="skip the two compile-time child processes")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--child-repeats", type=int, default=child_repeats, help=argparse.SUPPRESS)
    return parser
