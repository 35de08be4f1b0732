"""A scenario's ``tuning:`` section as a batched objective: one population, one batched run.

A candidate is a set of overrides of the tuned config keys (``tuning.parameters``): a key with
``scale: log`` is searched in log10 of its value, a list-valued key gives one coordinate per
element, an integer key is rounded. :meth:`ScenarioTuning.evaluate` applies each candidate's
overrides to the config (after the command line's ``--set``), validates it like any scenario
file and scores it on the robots:

    cost_run(c, j)  = sum_m  w_m * metric_m(c, j)             (``tuning.cost``: metric -> w_m)
    cost(c)         = mean_j cost_run(c, j) + k * std_j cost_run(c, j)   (``tuning.robustness``)

over j = the first N Monte Carlo runs (``robustness.robots``; N = 1 without Monte Carlo). Every
candidate runs the same run indices, so candidate c and robot j use Monte Carlo run j's drawn
parameters and noise streams: common random numbers, so two candidates differ by their gains
alone (std: the population standard deviation).

When the loop has ``run_population`` (``closed_loop`` and ``tracking``), the P candidates x N
robots of a generation run as ONE fused batch (:func:`wheelsim.sim.stacking.run_stacked`),
bitwise equal to each candidate's own run. Any other loop, or candidates whose loops differ in
structure (the reason is kept in :attr:`ScenarioTuning.mode`), runs candidate by candidate, each
batched over its robots.

A run that diverges makes its candidate's cost +inf (counted in ``n_diverged``); a candidate
whose overrides fail validation (a negative gain) scores +inf too, counted in ``n_invalid`` with
the reason. Neither stops the search (:func:`wheelsim.tuning.optimisers.minimise`).
"""

from __future__ import annotations

import copy
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError, ModelError, SimulationDiverged
from ..scenario.registry import did_you_mean
from ..scenario.runner import Scenario, run_scenario, scenario_from_dict
from ..scenario.yamlio import apply_override
from ..sim.stacking import StackingError
from .optimisers import cma_available, options_problem

__all__ = ["TunedKey", "Evaluation", "ScenarioTuning", "resolved_value", "has_key"]

_MISSING = object()


def resolved_value(scenario: Scenario, parts: tuple[str, ...]) -> Any:
    """The value of a dotted key in the scenario as simulated (defaults and presets filled), or a sentinel."""
    node: Any = scenario.resolved()
    for part in parts:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node):
            node = node[int(part)]
        else:
            return _MISSING
    return node


def has_key(scenario: Scenario, parts: tuple[str, ...]) -> bool:
    """Whether the scenario as simulated has the dotted key ``parts``."""
    return resolved_value(scenario, parts) is not _MISSING


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True)
class TunedKey:
    """One tuned key: where it is, how many coordinates it takes and its box in search coordinates."""

    key: str
    size: int | None  # None: a scalar; n: a list of n numbers
    integer: bool
    log: bool
    low: np.ndarray  # search coordinates (log10 for a log key), one per element
    high: np.ndarray
    config: np.ndarray  # the config's own value, search coordinates
    config_value: tuple = ()  # the config's own value as written, one entry per element

    @property
    def parts(self) -> tuple[str, ...]:
        return tuple(self.key.split("."))

    @property
    def width(self) -> int:
        return 1 if self.size is None else self.size

    def value(self, x: np.ndarray) -> float | int | list:
        """The config value of search coordinates ``x`` (this key's slice).

        An element within rounding (8 ulps of the box's magnitude) of the config's own coordinate
        is the config's own value as written: ``10 ** log10(v)`` is not ``v`` for most ``v``, and
        differential evolution returns its first member through a unit-cube round trip, so
        without this ``start: config`` would score a neighbour of the config's values.
        """
        x = np.asarray(x, dtype=float)
        v = 10.0 ** x if self.log else x
        vals = [int(round(float(e))) if self.integer else float(e) for e in v]
        if self.config_value:
            tol = 8.0 * np.finfo(float).eps * np.maximum(np.abs(self.low), np.abs(self.high))
            at_config = np.abs(x - self.config) <= tol  # False where config is NaN
            vals = [c if hit else e for e, c, hit in zip(vals, self.config_value, at_config)]
        return vals[0] if self.size is None else vals


def tuned_keys(scenario: Scenario) -> list[TunedKey]:
    """The validated ``tuning.parameters`` of a loaded scenario, or ConfigError naming the key path."""
    spec = scenario.config.tuning
    keys = []
    for key, par in spec.parameters.items():
        where = ("tuning", "parameters", key)
        err = dict(file=scenario.file, key_path=where, line=scenario.lines.line(where))
        parts = tuple(key.split("."))
        if parts[0] == "tuning" or not all(parts):
            raise ConfigError(f"{key!r} cannot be tuned (a config key path such as speed_controller.kp)", **err)
        value = resolved_value(scenario, parts)
        if value is _MISSING:
            raise ConfigError(f"the config has no key {key!r}; give the dotted path of a numeric key", **err)
        if _is_number(value):
            size, elems = None, [value]
        elif isinstance(value, (list, tuple)) and value and all(_is_number(v) for v in value):
            size, elems = len(value), list(value)
        else:
            raise ConfigError(f"{key!r} is {value!r}, not a number or a list of numbers: it cannot be tuned", **err)
        bounds = []
        for name in ("low", "high"):
            b = getattr(par, name)
            if isinstance(b, list):
                if size is None:
                    raise ConfigError(f"{name} is a list but {key!r} is a single number", **{**err, "key_path": where + (name,)})
                if len(b) != size:
                    raise ConfigError(f"{name} has {len(b)} entries, {key!r} has {size}: give one per element (or one number)",
                                      **{**err, "key_path": where + (name,)})
            bounds.append(np.broadcast_to(np.asarray(b, dtype=float), (size or 1,)).copy())
        low, high = bounds
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
            raise ConfigError(f"needs finite bounds with low < high, got low {par.low!r} and high {par.high!r}", **err)
        log = par.scale == "log"
        cfg_val = np.asarray(elems, dtype=float)
        if log:
            if np.any(low <= 0):
                raise ConfigError(f"scale: log needs low > 0, got {par.low!r}", **{**err, "key_path": where + ("low",)})
            low, high = np.log10(low), np.log10(high)
            cfg_val = np.log10(cfg_val) if np.all(cfg_val > 0) else np.full(cfg_val.shape, np.nan)
        integer = all(isinstance(v, int) for v in elems)
        keys.append(TunedKey(key, size, integer, log, low, high, cfg_val, tuple(elems)))
    return keys


def check_cost(scenario: Scenario) -> None:
    """ConfigError for a cost metric the loop does not compute, settings the optimiser cannot run, or more robots than runs."""
    spec = scenario.config.tuning
    units = scenario.loop.metric_units
    for metric, weight in spec.cost.items():
        where = ("tuning", "cost", metric)
        parts = metric.split(".")
        if not any(".".join(parts[k:]) in units for k in range(len(parts))):
            known = ", ".join(sorted(units)) or "none"
            raise ConfigError(f"no metric {metric!r}{did_you_mean(parts[-1], units)}; metrics of this loop "
                              f"(after a case prefix): {known}", file=scenario.file, key_path=where, line=scenario.lines.line(where))
        if not np.isfinite(weight):
            raise ConfigError(f"the weight must be finite, got {weight!r}", file=scenario.file, key_path=where)
    if spec.optimiser == "differential_evolution" and spec.population < 5:
        where = ("tuning", "population")
        raise ConfigError(f"differential evolution needs a population of at least 5, got {spec.population}",
                          file=scenario.file, key_path=where, line=scenario.lines.line(where))
    if spec.budget < spec.population:
        where = ("tuning", "budget")
        raise ConfigError(f"a budget of {spec.budget} evaluations is less than one generation of {spec.population}",
                          file=scenario.file, key_path=where, line=scenario.lines.line(where))
    if spec.optimiser == "cmaes" and not cma_available():
        where = ("tuning", "optimiser")
        raise ConfigError("CMA-ES needs the optional 'cma' package: pip install 'wheelsim[cma]' (or pip install cma)",
                          file=scenario.file, key_path=where, line=scenario.lines.line(where))
    bad = options_problem(spec.optimiser, spec.options)
    if bad:
        where = ("tuning", "options", bad[0])
        raise ConfigError(f"{bad[0]!r} {bad[1]}", file=scenario.file, key_path=where, line=scenario.lines.line(where))
    mc = scenario.config.monte_carlo
    runs = mc.runs if mc is not None else 1
    if spec.robustness.robots > runs:
        where = ("tuning", "robustness", "robots")
        raise ConfigError(f"{spec.robustness.robots} robots, but the config has {runs} Monte Carlo run(s); "
                          "robots are the first N runs (raise monte_carlo.runs)", file=scenario.file, key_path=where,
                          line=scenario.lines.line(where))


@dataclass
class Evaluation:
    """Scores of one population: cost (P,), each cost metric's robot mean (P,), and what failed."""

    cost: np.ndarray
    metrics: dict[str, np.ndarray]
    diverged: np.ndarray  # (P,) bool: some robot's run diverged
    invalid: list[str | None]  # per candidate: why its overrides are not a valid config (None: valid)
    per_robot: np.ndarray  # (P, N) cost per robot


@dataclass
class ScenarioTuning:
    """The batched objective of a scenario's ``tuning:`` section (module docstring).

    Parameters
    ----------
    scenario
        The loaded scenario (its ``--set`` overrides applied); its ``tuning`` section is used.
    """

    scenario: Scenario
    keys: list[TunedKey] = field(init=False)
    mode: str = field(init=False)
    n_diverged: int = field(default=0, init=False)
    n_invalid: int = field(default=0, init=False)
    invalid_reasons: Counter = field(default_factory=Counter, init=False)
    n_batches: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.scenario.config.tuning is None:
            raise ConfigError("this config has no tuning: section (see docs/tuning.md)", file=self.scenario.file,
                              key_path=("tuning",))
        self.keys = tuned_keys(self.scenario)
        check_cost(self.scenario)
        if self.scenario.config.tuning.optimiser == "cmaes" and sum(k.width for k in self.keys) < 2:
            raise ConfigError("CMA-ES needs at least two tuned coordinates (the cma package refuses one); "
                              "use bat or differential_evolution", file=self.scenario.file, key_path=("tuning", "optimiser"))
        self.spec = self.scenario.config.tuning
        self.robots = list(range(self.spec.robustness.robots))
        has = callable(getattr(self.scenario.loop, "run_population", None))
        self.mode = "stacked" if has else (f"candidate by candidate: the {self.scenario.config.loop} loop has no "
                                           "run_population (each candidate batched over its robots)")

    # ------------------------------------------------------------------ coordinates
    @property
    def lower(self) -> np.ndarray:
        return np.concatenate([k.low for k in self.keys])

    @property
    def upper(self) -> np.ndarray:
        return np.concatenate([k.high for k in self.keys])

    @property
    def x_config(self) -> np.ndarray:
        """The config's own values in search coordinates (NaN for a log key whose value is not positive)."""
        return np.concatenate([k.config for k in self.keys])

    def labels(self) -> list[str]:
        """One name per coordinate: ``key`` or ``key[i]``, ``log10(...)`` for a log key."""
        out = []
        for k in self.keys:
            names = [k.key] if k.size is None else [f"{k.key}[{i}]" for i in range(k.size)]
            out += [f"log10({n})" if k.log else n for n in names]
        return out

    def overrides(self, x: np.ndarray) -> dict[str, Any]:
        """key -> config value of one candidate's search coordinates."""
        out, at = {}, 0
        for k in self.keys:
            out[k.key] = k.value(np.asarray(x[at:at + k.width], dtype=float))
            at += k.width
        return out

    def candidate(self, values: dict[str, Any]) -> Scenario:
        """The scenario with these overrides applied (ConfigError when they are not a valid config)."""
        data = copy.deepcopy(self.scenario.raw)
        for key, value in values.items():
            apply_override(data, tuple(key.split(".")), value, source=f"{self.scenario.file} (tuning.parameters.{key})")
        return scenario_from_dict(data, file=self.scenario.file, lines=self.scenario.lines)

    # ------------------------------------------------------------------ scoring
    def evaluate_values(self, candidates: list[dict[str, Any]]) -> Evaluation:
        """Score candidates given as override mappings (module docstring's cost)."""
        P, N = len(candidates), len(self.robots)
        seed = self.scenario.config.seed
        scenarios: list[Scenario | None] = []
        invalid: list[str | None] = []
        for values in candidates:
            try:
                scenarios.append(self.candidate(values))
                invalid.append(None)
            except (ConfigError, ModelError) as exc:
                scenarios.append(None)
                invalid.append(exc.message if isinstance(exc, ConfigError) else str(exc))
        metric_runs: list[dict[str, np.ndarray] | None] = [None] * P
        diverged = np.zeros(P, dtype=bool)
        valid = [i for i in range(P) if scenarios[i] is not None]
        done = False
        if valid and self.mode == "stacked":
            try:
                out = self.scenario.loop.run_population([scenarios[i] for i in valid], self.robots, seed)
                for i, (_, metrics, div) in zip(valid, out):
                    metric_runs[i], diverged[i] = metrics, bool(np.any(div))
                done = True
            except StackingError as exc:
                self.mode = f"candidate by candidate: the candidates' loops cannot be stacked ({exc})"
            except (ConfigError, ModelError, ValueError):
                pass  # some candidate's loop cannot be built: this population one by one, which isolates it
            self.n_batches += done
        if not done:
            for i in valid:
                try:
                    outcome = run_scenario(scenarios[i], run_indices=self.robots, seed=seed)
                    metric_runs[i] = outcome.metrics
                except SimulationDiverged:
                    diverged[i] = True
                except (ConfigError, ModelError, ValueError) as exc:
                    invalid[i] = exc.message if isinstance(exc, ConfigError) else str(exc)
                self.n_batches += 1
        per_robot = np.full((P, N), np.inf)
        means = {m: np.full(P, np.nan) for m in self.spec.cost}
        for i, metrics in enumerate(metric_runs):
            if metrics is None:
                continue
            total = np.zeros(N)
            for m, w in self.spec.cost.items():
                if m not in metrics:
                    raise ConfigError(f"the loop computed no metric {m!r}{did_you_mean(m, metrics)}; metrics: "
                                      f"{', '.join(metrics)}", file=self.scenario.file, key_path=("tuning", "cost", m))
                values = np.asarray(metrics[m], dtype=float).reshape(N)
                means[m][i] = float(np.mean(values))
                total = total + w * values
            per_robot[i] = total
        with np.errstate(invalid="ignore"):  # a candidate scored +inf: its std is NaN, its cost +inf below
            cost = np.mean(per_robot, axis=1) + self.spec.robustness.k * np.std(per_robot, axis=1)
        bad = ~np.isfinite(cost) | diverged
        cost = np.where(bad, np.inf, cost)
        return Evaluation(cost, means, diverged, invalid, per_robot)

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Score a population (P, d) of search coordinates."""
        return self.evaluate_values([self.overrides(x) for x in np.atleast_2d(X)])

    def objective(self, X: np.ndarray) -> np.ndarray:
        """The batched objective for :func:`~wheelsim.tuning.optimisers.minimise`: (P,) costs, counting failures."""
        ev = self.evaluate(X)
        self.n_diverged += int(ev.diverged.sum())
        for reason in ev.invalid:
            if reason is not None:
                self.n_invalid += 1
                self.invalid_reasons[reason] += 1
        return ev.cost
