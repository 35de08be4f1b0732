"""Sweeps: one scenario run over a grid of config values, one run folder per grid point.

A sweep takes a scenario file and one or more grids ``key.path=[v1, v2, ...]`` (the ``--set``
syntax with a YAML list as the value). Its points are every combination of the grids' values
(or, with ``zip``, the i-th value of every grid together). Each point is the scenario with those
values set, validated before anything runs, and simulated as ONE batched run of its Monte Carlo
block (DESIGN.md principle 1), written to its own atomic run folder ``<out>/<label>/`` by
:func:`~wheelsim.scenario.rundir.write_outcome`.

Scale (DESIGN.md "Scale"): an executor runs the tasks. :class:`LocalExecutor` runs them in this
process, one after another; :class:`DaskExecutor` sends them to a Dask distributed cluster. With
``chunk_runs`` a point's Monte Carlo runs are split into chunks of that many runs, one task each,
and the chunks are concatenated along the batch axis. Results do not depend on the executor or
the chunking: run i of a Monte Carlo block draws from its own streams, so it is bitwise the same
alone or in any batch (tested).

Resuming (DESIGN.md principle 8): ``<out>/sweep.json`` records the sweep (config, a hash of its
contents, overrides, grids, points) before anything runs; a point's folder appears only when
complete. Running the same sweep again into the same ``out`` skips the points whose folders
exist and runs the rest; a different sweep there (or the same file edited since) is an error.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import progress
from ..errors import ConfigError, SimulationDiverged
from ..sim import Result
from .rundir import write_outcome
from .runner import Outcome, Scenario, load_scenario, metric_statistics, run_scenario
from .yamlio import parse_override

__all__ = [
    "Grid",
    "SweepPoint",
    "SweepOutcome",
    "LocalExecutor",
    "DaskExecutor",
    "parse_grid",
    "sweep_points",
    "run_chunk",
    "merge_chunks",
    "run_sweep",
]

SWEEP_INDEX = "sweep.json"


@dataclass(frozen=True)
class Grid:
    """One swept key and its values, as given on the command line (``text``)."""

    key: str
    values: tuple[Any, ...]
    text: str


@dataclass(frozen=True)
class SweepPoint:
    """One point of the sweep: its label (the folder name) and the ``--set`` overrides it applies."""

    index: int
    label: str
    values: dict[str, Any]
    overrides: tuple[str, ...]


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did: the points, their run folders and mean metrics, and which it skipped."""

    folder: Path
    points: list[SweepPoint]
    folders: dict[str, Path]
    metrics: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------------------- grid
def parse_grid(text: str) -> Grid:
    """``key.path=[v1, v2, ...]`` -> :class:`Grid`; the values are YAML, as for ``--set``."""
    parts, value = parse_override(text)
    key = ".".join(parts)
    if not isinstance(value, list) or not value:
        raise ConfigError(f"--grid expects key.path=[v1, v2, ...] (a non-empty YAML list), got {text!r}",
                          file="--grid", key_path=parts)
    return Grid(key, tuple(value), text)


def _dump(value: Any) -> str:
    """A value as ``--set`` reads it back: YAML flow style on one line (floats by repr, exact)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf"))
    return text[:-5] if text.endswith("\n...\n") else text.rstrip("\n")


def _json(value: Any) -> Any:
    """``value`` as JSON would store it (dates and other YAML scalars as strings)."""
    return json.loads(json.dumps(value, default=str))


def _label(index: int, n_points: int) -> str:
    """``p000``, ``p001``, ...: the folder names sort in point order."""
    return f"p{index:0{max(3, len(str(n_points - 1)))}d}"


def sweep_points(grids: Sequence[Grid], zip_grids: bool = False) -> list[SweepPoint]:
    """Every combination of the grids' values (or their i-th values together with ``zip_grids``)."""
    if not grids:
        raise ConfigError("a sweep needs at least one --grid key.path=[v1, v2, ...]", file="--grid")
    keys = [g.key for g in grids]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ConfigError(f"--grid names {', '.join(dup)} more than once", file="--grid")
    for g in grids:
        dumped = [_dump(v) for v in g.values]
        if len(set(dumped)) != len(dumped):
            raise ConfigError(f"--grid {g.key} lists a value twice: {g.text!r}", file="--grid", key_path=tuple(g.key.split(".")))
    if zip_grids:
        lengths = {g.key: len(g.values) for g in grids}
        if len(set(lengths.values())) > 1:
            raise ConfigError(f"--zip needs grids of one length, got {lengths}", file="--grid")
        combos = list(zip(*(g.values for g in grids), strict=True))
    else:
        combos = list(itertools.product(*(g.values for g in grids)))
    points = []
    for i, combo in enumerate(combos):
        values = dict(zip(keys, combo, strict=True))
        overrides = tuple(f"{k}={_dump(v)}" for k, v in values.items())
        points.append(SweepPoint(i, _label(i, len(combos)), values, overrides))
    return points


# ---------------------------------------------------------------------------------------- tasks
def run_chunk(config: str, overrides: Sequence[str], run_indices: Sequence[int] | None, label: str = "",
              ) -> tuple[dict[str, Result], dict[str, np.ndarray], list[int], int]:
    """Load and run one point on some of its Monte Carlo runs (a task: module-level, picklable).

    Returns the results, the per-run metrics, the run indices simulated and the seed. A
    divergence names the Monte Carlo run index (not the position in the chunk) and the point;
    a config error found while running (an unphysical perturbed robot) names the point.
    """
    where = f"sweep point {label}" if label else "sweep point"
    scenario = load_scenario(config, list(overrides))
    try:
        outcome = run_scenario(scenario, None if run_indices is None else list(run_indices))
    except SimulationDiverged as err:
        run = err.batch_index if run_indices is None else list(run_indices)[err.batch_index]
        raise SimulationDiverged(err.time, run, err.variable, err.value, err.bound,
                                 context=f"{where} ({', '.join(overrides)})") from None
    except ConfigError as err:
        raise ConfigError(f"at {where}: {err.message}", file=err.file, key_path=err.key_path, line=err.line) from None
    return outcome.results, outcome.metrics, outcome.run_indices, outcome.seed


def _concatenate(parts: Sequence[Result], case: str) -> Result:
    first = parts[0]
    for p in parts[1:]:
        if set(p.signals) != set(first.signals) or not np.array_equal(p.time, first.time):
            raise ValueError(f"case {case!r}: chunks recorded different signals or times")
    meta = dict(first.meta)
    if "run_indices" in meta:
        meta["run_indices"] = [r for p in parts for r in p.meta.get("run_indices", [])]
    return Result(first.time, {k: np.concatenate([p.signals[k] for p in parts]) for k in first.signals},
                  dict(first.units), dict(first.labels), meta)


def merge_chunks(chunks: Sequence[tuple[dict[str, Result], dict[str, np.ndarray], list[int], int]]
                 ) -> tuple[dict[str, Result], dict[str, np.ndarray], list[int]]:
    """Concatenate the chunks of one point along the batch axis, in run order.

    Only results and metrics with one row per run can be split: anything else (a loop whose
    result is not per run, such as a tuner's history) raises and must be swept unchunked.
    """
    if len(chunks) == 1:
        results, metrics, runs, _ = chunks[0]
        return results, metrics, runs
    for results, metrics, runs, _ in chunks:
        for case, res in results.items():
            if res.batch_size != len(runs):
                raise ConfigError(f"case {case!r} records {res.batch_size} rows for {len(runs)} runs: this loop's "
                                  "results are not one row per run; sweep it without --chunk-runs", file="--chunk-runs")
        for name, v in metrics.items():
            if len(v) != len(runs):
                raise ConfigError(f"metric {name!r} has {len(v)} values for {len(runs)} runs; sweep this loop "
                                  "without --chunk-runs", file="--chunk-runs")
    cases = list(chunks[0][0])
    results = {c: _concatenate([ch[0][c] for ch in chunks], c) for c in cases}
    metrics = {m: np.concatenate([ch[1][m] for ch in chunks]) for m in chunks[0][1]}
    runs = [r for ch in chunks for r in ch[2]]
    return results, metrics, runs


def _run_chunks(n_runs: int, chunk_runs: int | None) -> list[list[int] | None]:
    if chunk_runs is None or chunk_runs >= n_runs:
        return [None]
    return [list(range(a, min(a + chunk_runs, n_runs))) for a in range(0, n_runs, chunk_runs)]


# ---------------------------------------------------------------------------------------- executors
class LocalExecutor:
    """Runs the tasks in this process, one after another, in the order given."""

    name = "local"

    def run(self, fn: Callable, tasks: Sequence[tuple[Any, tuple]]) -> Iterator[tuple[Any, Any]]:
        """Yield ``(key, fn(*args))`` for each ``(key, args)`` task."""
        for key, args in tasks:
            yield key, fn(*args)

    def close(self) -> None:
        pass


class DaskExecutor:
    """Runs the tasks on a Dask distributed cluster: the one at ``scheduler``, or a local one.

    Parameters
    ----------
    scheduler
        Address of a running scheduler (``tcp://host:8786``); ``None`` starts a
        :class:`distributed.LocalCluster` of ``n_workers`` single-threaded worker processes.
    n_workers
        Workers of the local cluster (default: the number of CPUs).
    """

    name = "dask"

    def __init__(self, scheduler: str | None = None, n_workers: int | None = None) -> None:
        try:  # dask is an optional dependency (wheelsim[dask]): imported only when this executor is chosen
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - depends on the installation
            raise ConfigError("the dask executor needs dask.distributed: pip install 'wheelsim[dask]'",
                              file="--executor") from None
        if n_workers is not None and n_workers < 1:
            raise ConfigError(f"must be at least 1, got {n_workers}", file="--workers")
        if n_workers is not None and scheduler is not None:
            raise ConfigError("the workers of a running scheduler are its own; --workers is for the local cluster",
                              file="--workers")
        self._cluster = None
        if scheduler is None:
            self._cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                                         processes=True, host="127.0.0.1", dashboard_address=None,
                                         silence_logs=logging.ERROR)
            try:
                self.client = Client(self._cluster)
            except BaseException:
                self._cluster.close()
                raise
        else:
            try:
                self.client = Client(scheduler, timeout=10)
            except Exception as err:  # OSError, TimeoutError, ValueError (bad address), a non-Dask peer...
                raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {type(err).__name__}: {err}",
                                  file="--scheduler") from None

    def run(self, fn: Callable, tasks: Sequence[tuple[Any, tuple]]) -> Iterator[tuple[Any, Any]]:
        """Submit every task at once; yield ``(key, result)`` as they complete."""
        from distributed import as_completed  # optional dependency, present once __init__ succeeded

        futures = {self.client.submit(fn, *args, pure=False): key for key, args in tasks}
        try:
            for fut in as_completed(list(futures)):
                key = futures.pop(fut)  # dropping the last reference frees the result on the worker
                yield key, fut.result()
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


# ---------------------------------------------------------------------------------------- the sweep
def _index_doc(config: str, scenario: Scenario, base_overrides: Sequence[str], grids: Sequence[Grid],
               zip_grids: bool, points: Sequence[SweepPoint]) -> dict[str, Any]:
    contents = json.dumps(scenario.raw, sort_keys=True, default=str).encode()
    return _json({
        "scenario": scenario.name,
        "config": str(config),
        "config_sha256": hashlib.sha256(contents).hexdigest(),
        "base_overrides": list(base_overrides),
        "grids": [{"key": g.key, "values": list(g.values)} for g in grids],
        "zip": bool(zip_grids),
        "points": [{"label": p.label, "values": p.values, "overrides": list(p.overrides)} for p in points],
    })


def _same_sweep(old: dict[str, Any], new: dict[str, Any]) -> bool:
    keys = ("scenario", "config_sha256", "base_overrides", "grids", "zip", "points")
    return all(old.get(k) == new.get(k) for k in keys)


def _write_index(folder: Path, doc: dict[str, Any]) -> None:
    tmp = folder / f".{SWEEP_INDEX}.tmp"
    tmp.write_text(json.dumps(doc, indent=2) + "\n")
    os.replace(tmp, folder / SWEEP_INDEX)


def _mean_metrics(metrics: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    return {name: metric_statistics(v) for name, v in metrics.items()}


def _metrics_from_folder(folder: Path) -> dict[str, dict[str, float]]:
    doc = json.loads((folder / "metrics.json").read_text())
    out = {}
    for name, v in doc["metrics"].items():
        out[name] = ({k: float(v[k]) for k in ("mean", "std", "min", "max")} if isinstance(v, dict)
                     else {"mean": float(v), "std": 0.0, "min": float(v), "max": float(v)})
    return out


def run_sweep(config: str | Path, grids: Sequence[Grid], out: str | Path, *, base_overrides: Sequence[str] = (),
              zip_grids: bool = False, chunk_runs: int | None = None, executor=None, plots: bool = True,
              csv: bool = False, on_point: Callable[[SweepPoint, Path, bool], None] | None = None) -> SweepOutcome:
    """Run the scenario at every grid point; one atomic run folder per point under ``out``.

    Parameters
    ----------
    config
        Scenario file (the tasks get its absolute path: remote workers must see the same file).
    grids
        The swept keys (:func:`parse_grid`).
    out
        Sweep folder; created, or resumed if it holds the same sweep.
    base_overrides
        ``--set`` overrides applied to every point before its own values.
    zip_grids
        Pair the grids' values instead of taking every combination.
    chunk_runs
        Split each point's Monte Carlo runs into tasks of this many runs.
    executor
        :class:`LocalExecutor` (default), :class:`DaskExecutor`, or a function that makes one: it is
        called only if some point is left to run, and the executor it makes is closed at the end.
    plots, csv
        As for ``wheelsim run``.
    on_point
        Called with (point, folder, skipped) after each point is written or found complete.

    Everything that can be checked before running is: every point's config, ``chunk_runs``, files
    a point would write outside its folder, the state of ``out``. Errors that only show while
    running (an unphysical perturbed robot, a divergence) stop the sweep, name the point and keep
    the points finished so far.
    """
    config = str(Path(config).resolve())
    out = Path(out)
    if chunk_runs is not None and chunk_runs < 1:
        raise ConfigError(f"--chunk-runs must be a positive number of runs, got {chunk_runs}", file="--chunk-runs")
    points = sweep_points(grids, zip_grids)
    base = load_scenario(config, list(base_overrides))
    scenarios: dict[str, Scenario] = {}
    for p in points:  # validate every point before anything runs
        try:
            scenarios[p.label] = load_scenario(config, [*base_overrides, *p.overrides])
        except ConfigError as err:
            raise ConfigError(f"at sweep point {p.label} ({', '.join(p.overrides)}): {err.message}",
                              file=err.file, key_path=err.key_path, line=err.line) from None
        external = getattr(scenarios[p.label].loop, "external_outputs", None)
        for key, path in (external(scenarios[p.label]) if external is not None else {}).items():
            dotted = ".".join(map(str, key))
            raise ConfigError(f"every sweep point would write {str(path)!r} outside its run folder (the last one "
                              f"wins); add --set {dotted}=null: each point's folder keeps its own copy",
                              file=config, key_path=key, line=scenarios[p.label].lines.line(key))
    doc = _index_doc(config, base, base_overrides, grids, zip_grids, points)
    if out.exists():
        index = out / SWEEP_INDEX
        if not out.is_dir() or (not index.is_file() and any(out.iterdir())):
            raise ConfigError(f"output folder {str(out)!r} exists and holds no sweep; choose another --out", file="--out")
        if index.is_file():
            try:
                old = json.loads(index.read_text())
            except (OSError, ValueError) as err:
                raise ConfigError(f"{str(index)!r} is not a readable sweep index ({err}); choose another --out",
                                  file="--out") from None
            if not _same_sweep(old, doc):
                raise ConfigError(f"output folder {str(out)!r} holds a different sweep (another config or config "
                                  "contents, grids or overrides); choose another --out", file="--out")
    result = SweepOutcome(out, points, {})
    todo: list[SweepPoint] = []
    for p in points:
        folder = out / p.label
        if (folder / "metrics.json").is_file():
            result.folders[p.label] = folder
            result.metrics[p.label] = _metrics_from_folder(folder)
            result.skipped.append(p.label)
        elif folder.exists():
            raise ConfigError(f"{str(folder)!r} is not a complete run folder (no metrics.json); delete it to run "
                              f"point {p.label} again", file="--out")
        else:
            todo.append(p)
    tasks, n_chunks = [], {}
    for p in todo:
        cfg = scenarios[p.label].config
        n_runs = cfg.monte_carlo.runs if cfg.monte_carlo is not None else 1
        chunks = _run_chunks(n_runs, chunk_runs)
        n_chunks[p.label] = len(chunks)
        overrides = (*base_overrides, *p.overrides)
        tasks += [((p.label, i), (config, overrides, chunk, p.label)) for i, chunk in enumerate(chunks)]
    # a factory (a class, or a function) is called only if some point is left to run, and before
    # anything is written, so an unreachable scheduler leaves no folder behind
    owned = executor is not None and (isinstance(executor, type) or not hasattr(executor, "run"))
    if owned:
        executor = executor() if tasks else None
    executor = executor or LocalExecutor()
    try:
        out.mkdir(parents=True, exist_ok=True)
        _write_index(out, doc)
    except BaseException:
        if owned:
            executor.close()
        raise
    by_label = {p.label: p for p in points}
    if on_point is not None:
        for label in result.skipped:
            on_point(by_label[label], result.folders[label], True)
    pending: dict[str, dict[int, Any]] = {p.label: {} for p in todo}
    bar = progress.task(f"{base.name} sweep", total=len(tasks), unit="task")
    try:
        for (label, i), value in executor.run(run_chunk, tasks):
            bar.update()
            pending[label][i] = value
            if len(pending[label]) < n_chunks[label]:
                continue
            done = pending.pop(label)
            results, metrics, runs = merge_chunks([done[j] for j in range(n_chunks[label])])
            outcome = Outcome(scenarios[label], results, metrics, runs, done[0][3])
            folder = write_outcome(outcome, out / label, plots=plots, csv=csv)
            result.folders[label] = folder
            result.metrics[label] = _mean_metrics(metrics)
            if on_point is not None:
                on_point(by_label[label], folder, False)
    finally:
        bar.close()
        if owned:
            executor.close()
    return result


def summary_rows(outcome: SweepOutcome, metrics: Iterable[str] | None = None) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the sweep's summary table: point, swept values, mean of each metric.

    The columns are every metric of any point (in point order); a point without it shows ``-``.
    """
    keys = list(outcome.points[0].values) if outcome.points else []
    all_names: list[str] = []
    for p in outcome.points:
        all_names += [n for n in outcome.metrics.get(p.label, {}) if n not in all_names]
    names = list(metrics) if metrics else all_names
    unknown = [n for n in names if n not in all_names]
    if unknown:
        raise ConfigError(f"no metric {', '.join(unknown)} at any point; the points have: {', '.join(all_names)} "
                          "(the points are written: run the same sweep again to print the table)", file="--metric")
    rows = []
    for p in outcome.points:
        m = outcome.metrics.get(p.label, {})
        rows.append([p.label, *(_dump(p.values[k]) for k in keys),
                     *(f"{m[n]['mean']:.6g}" if n in m else "-" for n in names)])
    return ["point", *keys, *names], rows
