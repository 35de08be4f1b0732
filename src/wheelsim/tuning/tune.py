"""``wheelsim tune``'s work: run a scenario's ``tuning:`` section and write its run folder.

:func:`tune_scenario` scores the config's own values (the start), runs
:func:`~wheelsim.tuning.optimisers.minimise` on the batched objective of
:class:`~wheelsim.tuning.scenario_problem.ScenarioTuning` and scores the tuned values again on
their own (a one-candidate batch, which must give the optimiser's best cost bit for bit).
:func:`write_tuning_folder` writes the atomic run folder (:mod:`wheelsim.scenario.rundir`):

- ``tuned.yaml``: a flat mapping ``key: value`` of the tuned overrides, under a comment header
  (config, optimiser, budget, seed, start and tuned cost, command, date); usable directly as
  ``wheelsim run CONFIG --set-file tuned.yaml``;
- ``tuning.json``: the settings, one row per generation (evaluations, best, median, non-finite),
  the start and tuned values, costs and cost terms, the counts of diverged and invalid candidates;
- ``convergence.png``: best and median cost against evaluations;
- ``report.md``: the start-versus-tuned table (:func:`comparison_table`) and the counts.

The start evaluation is not part of the budget (it scores the config as written, whatever the
optimiser's ``start``).
"""

from __future__ import annotations

import datetime
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..report import table
from ..scenario.rundir import write_json, write_run_folder, write_yaml
from ..scenario.runner import Scenario
from .optimisers import OptimiseResult, minimise
from .scenario_problem import Evaluation, ScenarioTuning, resolved_value

__all__ = ["TuneOutcome", "tune_scenario", "tuned_yaml", "comparison_table", "write_tuning_folder"]


@dataclass
class TuneOutcome:
    """What :func:`tune_scenario` found, with the start beside it."""

    tuning: ScenarioTuning
    result: OptimiseResult
    start_values: dict[str, Any]
    tuned_values: dict[str, Any]
    start: Evaluation
    tuned: Evaluation
    wall_time: float

    @property
    def start_cost(self) -> float:
        return float(self.start.cost[0])

    @property
    def tuned_cost(self) -> float:
        return float(self.tuned.cost[0])

    @property
    def reproduced(self) -> bool:
        """The tuned values scored alone give the optimiser's best cost, bit for bit."""
        return self.tuned_cost == self.result.cost or (math.isinf(self.tuned_cost) and math.isinf(self.result.cost))


def tune_scenario(scenario: Scenario) -> TuneOutcome:
    """Tune a loaded scenario by its ``tuning:`` section (ConfigError when it has none or it is wrong)."""
    problem = ScenarioTuning(scenario)
    spec = problem.spec
    start_values = {k.key: resolved_value(scenario, k.parts) for k in problem.keys}
    start_values = {k: list(v) if isinstance(v, tuple) else v for k, v in start_values.items()}
    t0 = time.perf_counter()
    start = problem.evaluate_values([start_values])
    # a log key's value <= 0 has no log10 (NaN): -inf, which minimise clips to the key's low bound
    x0 = np.where(np.isnan(problem.x_config), -np.inf, problem.x_config) if spec.start == "config" else None
    result = minimise(problem.objective, problem.lower, problem.upper, method=spec.optimiser, budget=spec.budget,
                      population=spec.population, seed=spec.seed, x0=x0, options=spec.options,
                      label=f"tuning {scenario.name}")
    tuned_values = problem.overrides(result.x) if np.all(np.isfinite(result.x)) else dict(start_values)
    tuned = problem.evaluate_values([tuned_values])
    return TuneOutcome(problem, result, start_values, tuned_values, start, tuned, time.perf_counter() - t0)


def _terms(problem: ScenarioTuning, ev: Evaluation, plain: bool = False) -> dict[str, dict[str, Any]]:
    """Each cost metric's weight, robot mean and weighted term; ``plain``: non-finite as text (for JSON)."""
    f = _num if plain else float
    return {m: {"weight": w, "mean": f(float(ev.metrics[m][0])), "term": f(float(w * ev.metrics[m][0]))}
            for m, w in problem.spec.cost.items()}


def _plain(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return [_plain(e) for e in v]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _num(v: float) -> float | str:
    return v if math.isfinite(v) else str(v)  # JSON has no inf or NaN


def tuned_yaml(outcome: TuneOutcome, command: str = "", date: str | None = None) -> str:
    """The text of ``tuned.yaml``: the comment header and the flat ``key: value`` mapping."""
    sc, spec, res = outcome.tuning.scenario, outcome.tuning.spec, outcome.result
    date = date or datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    head = [
        f"Tuned overrides of {sc.file} ({sc.name}), by wheelsim tune.",
        f"optimiser: {res.method}, budget: {spec.budget} evaluations ({res.n_evaluations} used), "
        f"population: {spec.population}, seed: {spec.seed}, start: {spec.start}",
        f"start cost: {outcome.start_cost!r}  tuned cost: {outcome.tuned_cost!r}",
        f"command: {command}" if command else "",
        f"date: {date}",
        f"use: wheelsim run {sc.file} --set-file tuned.yaml",
    ]
    body = yaml.safe_dump({k: _plain(v) for k, v in outcome.tuned_values.items()}, sort_keys=False,
                          default_flow_style=None, width=1000)
    return "".join(f"# {line}\n" for line in head if line) + body


def comparison_table(outcome: TuneOutcome) -> str:
    """Start against tuned: the cost and each weighted metric term (robot means)."""
    problem = outcome.tuning
    start, tuned = _terms(problem, outcome.start), _terms(problem, outcome.tuned)
    rows = [["cost", "", f"{outcome.start_cost:.6g}", f"{outcome.tuned_cost:.6g}", "", ""]]
    for m in problem.spec.cost:
        rows.append([m, f"{start[m]['weight']:g}", f"{start[m]['term']:.6g}", f"{tuned[m]['term']:.6g}",
                     f"{start[m]['mean']:.6g}", f"{tuned[m]['mean']:.6g}"])
    for key in outcome.tuned_values:
        rows.append([key, "(value)", str(_plain(outcome.start_values[key])), str(_plain(outcome.tuned_values[key])), "", ""])
    return table(["", "weight", "start", "tuned", "metric start", "metric tuned"], rows)


def summary_lines(outcome: TuneOutcome) -> list[str]:
    """The counts and the mode, as printed and in report.md."""
    p, res = outcome.tuning, outcome.result
    lines = [f"{res.method}: {res.n_evaluations} evaluations in {len(res.history)} generations, "
             f"{outcome.wall_time:.2f} s; {res.n_nonfinite} scored +inf "
             f"({p.n_diverged} diverged, {p.n_invalid} invalid overrides)",
             f"batches: {p.mode}"]
    for reason, n in p.invalid_reasons.most_common(5):
        lines.append(f"  invalid x{n}: {reason}")
    if not outcome.reproduced:
        lines.append(f"warning: the tuned values alone score {outcome.tuned_cost!r}, the search scored {res.cost!r}")
    if not outcome.tuned_cost < outcome.start_cost:
        lines.append("note: the search found no cost below the start's (tuned.yaml holds its best)")
    return lines


def _history(res: OptimiseResult) -> list[dict]:
    return [{"generation": g.index, "evaluations": g.n_evaluations, "best": _num(g.best), "median": _num(g.median),
             "non_finite": g.n_nonfinite, "elapsed": g.elapsed} for g in res.history]


def _convergence_figure(res: OptimiseResult, start_cost: float, title: str, path: Path) -> Path:
    import matplotlib.pyplot as plt

    from ..plotting import save

    fig, ax = plt.subplots(figsize=(6, 3.6))
    ev, best, med = res.evaluations, res.best_history, res.median_history
    ax.plot(ev, np.where(np.isfinite(best), best, np.nan), "o-", label="best so far")
    ax.plot(ev, np.where(np.isfinite(med), med, np.nan), ".--", label="generation median")
    if math.isfinite(start_cost):
        ax.axhline(start_cost, color="k", lw=0.8, ls=":", label="start (config values)")
    finite = np.concatenate([best[np.isfinite(best)], med[np.isfinite(med)]])
    if finite.size and np.all(finite > 0):
        ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("cost")
    ax.set_title(title)
    ax.legend()
    return save(fig, path)


def write_tuning_folder(outcome: TuneOutcome, folder: str | Path, command: str = "", plots: bool = True) -> Path:
    """The atomic run folder of one tuning (module docstring); returns it."""
    problem, res = outcome.tuning, outcome.result
    sc = problem.scenario
    text = tuned_yaml(outcome, command)
    doc = {
        "scenario": sc.name, "config": sc.file, "command": command,
        "settings": {**problem.spec.model_dump(mode="json"), "robots": problem.robots, "scenario_seed": sc.config.seed},
        "coordinates": problem.labels(),
        "lower": problem.lower.tolist(), "upper": problem.upper.tolist(),
        "batches": problem.mode,
        "history": _history(res),
        "n_evaluations": res.n_evaluations, "n_nonfinite": res.n_nonfinite,
        "n_diverged": problem.n_diverged, "n_invalid": problem.n_invalid,
        "invalid_reasons": dict(problem.invalid_reasons),
        "wall_time": outcome.wall_time,
        "start": {"values": {k: _plain(v) for k, v in outcome.start_values.items()}, "cost": _num(outcome.start_cost),
                  "terms": _terms(problem, outcome.start, plain=True)},
        "tuned": {"values": {k: _plain(v) for k, v in outcome.tuned_values.items()}, "cost": _num(outcome.tuned_cost),
                  "search_cost": _num(res.cost), "reproduced": outcome.reproduced, "x": [_num(v) for v in res.x.tolist()],
                  "terms": _terms(problem, outcome.tuned, plain=True)},
    }

    def fill(tmp: Path) -> None:
        (tmp / "tuned.yaml").write_text(text)
        write_json(tmp / "tuning.json", doc)
        write_yaml(tmp / "config.yaml", sc.resolved())
        files = []
        if plots:
            files.append(_convergence_figure(res, outcome.start_cost, f"{sc.name}: {res.method}", tmp / "convergence.png"))
        report = [f"# {sc.name}: tuning", "", comparison_table(outcome), "", *summary_lines(outcome), ""]
        report += [f"![{f.stem}]({f.name})" for f in files]
        (tmp / "report.md").write_text("\n".join(report) + "\n")

    return write_run_folder(folder, fill)
