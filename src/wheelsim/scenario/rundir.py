"""Atomic run folders (DESIGN.md principle 8).

Everything is written into a hidden temporary folder beside the target, which is renamed into
place only when complete: an interrupted or failed run leaves no half-written folder.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml

from ..errors import ConfigError
from ..report import check_table, metric_unit, metrics_table
from ..sim import Result
from .runner import metric_statistics

__all__ = ["default_run_folder", "write_run_folder", "write_outcome", "save_results", "load_results"]


def default_run_folder(name: str, root: str | Path = "runs") -> Path:
    """``runs/<name>``, or ``runs/<name>-2``, ``-3``, ... if taken: nothing is overwritten."""
    root = Path(root)
    candidate = root / name
    n = 2
    while candidate.exists():
        candidate = root / f"{name}-{n}"
        n += 1
    return candidate


def save_results(path: Path, results: Mapping[str, Result]) -> Path:
    """All cases in one ``.npz``, each case's arrays under ``<case>/``."""
    arrays = {}
    for case, res in results.items():
        arrays.update(res.to_arrays(prefix=f"{case}/"))
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


def load_results(path: str | Path) -> dict[str, Result]:
    """Read the cases written by :func:`save_results` (a run folder, or its ``timeseries.npz``)."""
    return Result.load_cases(path)


def write_run_folder(folder: str | Path, writers) -> Path:
    """Create ``folder`` atomically; ``writers(tmp)`` fills the temporary folder.

    The folder must not exist yet (or be empty): a previous run is never overwritten.
    """
    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise ConfigError(f"output folder {str(folder)!r} exists and is not empty; choose another --out", file="--out")
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".tmp", dir=folder.parent))
    except OSError as exc:
        raise ConfigError(f"cannot create the run folder {str(folder)!r}: {exc.strerror or exc}", file="--out") from None
    try:
        writers(tmp)
        if folder.exists():
            folder.rmdir()
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def write_yaml(path: Path, data) -> None:
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


def _kept_series(results: Mapping[str, Result], output) -> dict[str, Result]:
    """The results as the ``output:`` section asks them saved (first N runs, float32)."""
    kept = {}
    for case, res in results.items():
        if output.timeseries_runs is not None:
            res = res.select(range(min(output.timeseries_runs, res.batch_size)))
            res.meta = {**res.meta, "run_indices": res.meta.get("run_indices", [])[: output.timeseries_runs]}
        if output.timeseries_dtype == "float32":
            res = Result(res.time, {k: v.astype(np.float32) for k, v in res.signals.items()}, res.units, res.labels, res.meta)
        kept[case] = res
    return kept


def write_outcome(outcome, folder: str | Path, plots: bool = True, csv: bool = False, check_rows=None) -> Path:
    """The run folder of one scenario run: resolved config, metrics, time series, figures, report."""
    scenario = outcome.scenario
    units = scenario.loop.metric_units

    def fill(tmp: Path) -> None:
        resolved = scenario.resolved()
        resolved["seed"] = outcome.seed
        write_yaml(tmp / "config.yaml", resolved)
        metrics = {
            name: (float(v[0]) if len(v) == 1 else {**metric_statistics(v), "runs": [float(x) for x in v]})
            for name, v in outcome.metrics.items()
        }
        doc = {"scenario": scenario.name, "seed": outcome.seed, "runs": len(outcome.run_indices), "metrics": metrics,
               "units": {k: metric_unit(k, units) for k in outcome.metrics}}
        if check_rows is not None:
            doc["checks"] = [
                {"metric": r.expectation.metric, "expected": r.expectation.value, "ours": r.ours, "passed": r.passed,
                 "source": r.expectation.source}
                for r in check_rows
            ]
        kept = _kept_series(outcome.results, scenario.config.output)
        doc["timeseries_runs"] = {case: res.batch_size for case, res in kept.items()}
        write_json(tmp / "metrics.json", doc)
        save_results(tmp / "timeseries.npz", kept)
        if csv:
            for case, res in kept.items():
                res.to_csv(tmp / f"timeseries_{case}.csv")
        artifacts = getattr(scenario.loop, "artifacts", None)
        if artifacts is not None:  # files a loop produces besides figures (tuned gains, ...)
            artifacts(outcome, tmp)
        figures = []
        if plots:
            (tmp / "figures").mkdir()
            figures = scenario.loop.figures(outcome, tmp / "figures")
        report = [f"# {scenario.name}", "", scenario.config.description.strip(), "", "## Metrics", "",
                  metrics_table(outcome.metrics, units), ""]
        for extra in scenario.loop.tables(outcome):
            report += [extra, ""]
        if check_rows:
            report += ["## Paper vs ours", "", check_table(check_rows), ""]
        if figures:
            report += ["## Figures", ""] + [f"![{f.stem}](figures/{f.name})" for f in figures] + [""]
        (tmp / "report.md").write_text("\n".join(report))

    return write_run_folder(folder, fill)
