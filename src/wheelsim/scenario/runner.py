"""Load a scenario file, run it (Monte Carlo as one batch), check its expectations.

    scenario = load_scenario("configs/seed001_trajectory_tracking.yaml", overrides=["seed=3"])
    outcome = run_scenario(scenario)            # every case, every Monte Carlo run
    outcome.metrics["line.rmse_position_error"] # (B,) array
    single = run_scenario(scenario, run_indices=[5])  # run 5 alone: bitwise equal to row 5
"""

from __future__ import annotations

import contextlib
import contextvars
import copy
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..errors import ConfigError, ModelError
from ..models._params import ParameterBoundError
from ..sim import Result, run_generators
from . import components  # noqa: F401  (registers the components)
from . import tracking  # noqa: F401  (registers the tracking loop)
from . import closed_loop  # noqa: F401  (registers the closed_loop loop, its plants and blocks)
from . import blocks_seed000  # noqa: F401  (registers seed 000's plant and blocks)
from . import blocks_seed001  # noqa: F401  (registers seed 001's blocks)
from . import blocks_seed002  # noqa: F401  (registers seed 002's plant and blocks)
from . import blocks_seed004  # noqa: F401  (registers seed 004's plant and blocks)
from .registry import did_you_mean, registry
from .schema import CommonConfig, Expectation, Perturbation, expectation_problems, validate_section
from .yamlio import LineMap, apply_override, load_yaml, parse_override

__all__ = [
    "external_writes_allowed",
    "allow_external_writes",
    "Scenario",
    "Outcome",
    "CheckRow",
    "Loop",
    "load_scenario",
    "scenario_from_dict",
    "run_scenario",
    "perturbed_components",
    "PerturbedComponent",
    "check_expectations",
    "metric_statistics",
]


class Loop(Protocol):
    """What a registered loop (``loop:`` in the YAML) provides to the runner.

    A loop is the wiring of one kind of scenario: the seed 001 tracking loop, or an experiment of
    :mod:`wheelsim.experiments` (motor identification, signal filtering, ...).
    """

    #: unit of each metric name (without the case prefix)
    metric_units: dict[str, str]
    #: top-level sections whose numeric keys ``monte_carlo.perturb`` may name
    perturbable: tuple[str, ...]

    def component_specs(self, cfg: Any) -> dict[tuple, tuple[str, Any]]:
        """Key path -> (registry kind, ComponentSpec) of each registry-typed section."""

    def check(self, cfg: Any, comps: dict[tuple, Any]) -> list[tuple[tuple, str]]:
        """Cross-section problems as (key path, message)."""

    def run(self, scenario: "Scenario", comps: dict[tuple, Any], run_indices: list[int], seed: int):
        """Simulate; return ({case: Result}, {metric name: (B,) values})."""

    def figures(self, outcome: "Outcome", folder: Path) -> list[Path]:
        """Write the figures of an outcome into ``folder``; return their paths."""

    def tables(self, outcome: "Outcome") -> list[str]:
        """Extra text tables (the paper's layout) printed by the CLI and put in report.md."""

    # Optional: ``artifacts(outcome, folder) -> list[Path]`` writes files other than figures into
    # the run folder (always, also with --no-plots), e.g. the bat tuning's tuned gains.
    # Optional: ``external_outputs(scenario) -> {key path: Path}`` names the files a run writes
    # OUTSIDE its run folder (the bat tuning's gains_output); a sweep refuses to run such points.


@dataclass
class Scenario:
    """A validated scenario: the typed config, its components, and where it came from."""

    config: CommonConfig
    components: dict[tuple, Any]
    loop: Any
    file: str | None
    raw: dict[str, Any]
    lines: LineMap = field(default_factory=LineMap)

    @property
    def name(self) -> str:
        return self.config.name

    def resolved(self) -> dict[str, Any]:
        """The config as simulated: every default filled, presets expanded, overrides applied."""
        out = self.config.model_dump(mode="json")
        for path, comp in self.components.items():
            node = out
            for part in path[:-1]:
                node = node[part]
            node[path[-1]] = {"type": node[path[-1]]["type"], **comp.model_dump(mode="json")}
        return out


@dataclass
class Outcome:
    """Results and per-run metrics of every case of a scenario run."""

    scenario: Scenario
    results: dict[str, Result]
    metrics: dict[str, np.ndarray]
    run_indices: list[int]
    seed: int


@dataclass
class CheckRow:
    """One evaluated expectation: paper (or required) value, ours, and whether it holds."""

    expectation: Expectation
    ours: float
    passed: bool

    @property
    def error(self) -> float:
        return self.ours - self.expectation.value


_EXTERNAL_WRITES: contextvars.ContextVar[bool] = contextvars.ContextVar("wheelsim_external_writes", default=False)


def external_writes_allowed() -> bool:
    """True only inside :func:`allow_external_writes`: may a run write outside its run folder?

    No run rewrites a tracked file (``configs/tuned/*.yaml``) unless asked to: a loop with a
    file to write outside its run folder writes it only when this says so (the command line's
    ``--write-tuned``), and always keeps its own copy in the run folder.
    """
    return _EXTERNAL_WRITES.get()


@contextlib.contextmanager
def allow_external_writes(allowed: bool = True) -> Iterator[None]:
    """Within the block, :func:`external_writes_allowed` is ``allowed``."""
    token = _EXTERNAL_WRITES.set(bool(allowed))
    try:
        yield
    finally:
        _EXTERNAL_WRITES.reset(token)


def load_scenario(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read, override (``key.path=value`` strings) and validate a scenario file."""
    data, lines = load_yaml(path)
    applied = []
    for text in overrides or []:
        parts, value = parse_override(text)
        apply_override(data, parts, value)
        applied.append((parts, text))
    try:
        return scenario_from_dict(data, file=str(path), lines=lines)
    except ConfigError as err:
        # an error under an overridden key comes from the command line, not from the file
        for parts, text in reversed(applied):
            if tuple(err.key_path[: len(parts)]) == parts:
                raise ConfigError(err.message, file=f"{path} (--set {text})", key_path=err.key_path) from None
        raise


def scenario_from_dict(data: dict[str, Any], file: str | None = None, lines: LineMap | None = None) -> Scenario:
    """Validate a config held in a dict (what :func:`load_scenario` does after reading YAML)."""
    lines = lines or LineMap()
    data = copy.deepcopy(data)
    if "loop" not in data:
        raise ConfigError(f"required key is missing; one of: {', '.join(registry('loop').names())}", file=file, key_path=("loop",), line=1)
    loop_entry = registry("loop").get(data["loop"], file=file, key_path=("loop",), line=lines.line(("loop",)))
    cfg = validate_section(loop_entry.params, data, file=file, lines=lines)
    loop = loop_entry.build()
    comps: dict[tuple, Any] = {}
    for path, (kind, spec) in loop.component_specs(cfg).items():
        entry = registry(kind).get(spec.type, file=file, key_path=path + ("type",), line=lines.line(path + ("type",)))
        comps[path] = validate_section(entry.params, spec.model_extra or {}, path=path, file=file, lines=lines)
    try:
        problems = [*loop.check(cfg, comps), *expectation_problems(cfg.expect, loop.metric_units)]
    except (ValueError, TypeError, ArithmeticError, IndexError, KeyError, MemoryError) as exc:  # a check not written for this input
        raise ConfigError(f"the {cfg.loop} loop cannot check this config: {type(exc).__name__}: {exc}", file=file) from None
    for path, message in problems:
        raise ConfigError(message, file=file, key_path=path, line=lines.line(path))
    scenario = Scenario(cfg, comps, loop, file, data, lines)
    if cfg.monte_carlo is not None:
        for key in cfg.monte_carlo.perturb:
            _perturbed_leaf(scenario, key)  # validate the key paths now
    return scenario


# ---------------------------------------------------------------------------------------- Monte Carlo
def _perturbed_leaf(scenario: Scenario, key: str) -> tuple[tuple, tuple[str, ...], float]:
    """(component path, field path, nominal value) of ``monte_carlo.perturb`` key, or ConfigError."""
    where = ("monte_carlo", "perturb", key)
    err = dict(file=scenario.file, key_path=where, line=scenario.lines.line(where))
    parts = tuple(key.split("."))
    section = parts[:1]
    if section[0] not in scenario.loop.perturbable:
        raise ConfigError(f"only parameters of {', '.join(scenario.loop.perturbable)} can be perturbed, not {key!r}", **err)
    node: Any = scenario.components[section]
    if not callable(getattr(node, "params", None)):
        raise ConfigError(f"{section[0]} of this type has no parameters to perturb, not {key!r}", **err)
    for part in parts[1:]:
        fields = getattr(type(node), "model_fields", {})
        if part not in fields:
            raise ConfigError(f"{key!r} names no parameter{did_you_mean(part, fields)}; here: {', '.join(fields)}", **err)
        node = getattr(node, part)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError(f"{key!r} is not a number and cannot be perturbed", **err)
    return section, parts[1:], float(node)


def _draw(p: Perturbation, nominal: float, rngs: list[np.random.Generator]) -> np.ndarray:
    """One draw per run from that run's own generator."""
    if p.dist == "normal":
        centre = 0.0 if p.relative else (nominal if p.mean is None else p.mean)
        values = np.array([centre + p.std * g.standard_normal() for g in rngs])
    else:
        values = np.array([g.uniform(p.low, p.high) for g in rngs])
    return nominal * (1.0 + values) if p.relative else values


class PerturbedComponent:
    """A component whose parameters differ per run: its validated parameter set and its config.

    ``params()`` returns the model's parameter dataclass built by the config's own
    ``params(per_run)`` from the drawn (B,) arrays, so it passed the model's validation (the
    layout's bounds) exactly as a YAML value would. Attribute access reads a perturbed field (or
    the sub-model holding one, e.g. ``motor_right``) from those parameters, anything else
    (``initial_pose``, ...) from the nominal config: the loops use it where they used the config.

    Parameters
    ----------
    config
        The nominal, validated config of the section.
    per_run
        Dotted field path (as in the perturb key, without the section) -> (B,) values.
    params
        ``config.params(per_run)``.
    """

    def __init__(self, config: Any, per_run: dict[str, np.ndarray], params: Any) -> None:
        self.config = config
        self.per_run = dict(per_run)
        self._params = params

    def params(self) -> Any:
        """The validated parameter set with per-run arrays."""
        return self._params

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("config", "per_run", "_params"):
            raise AttributeError(name)  # not yet set (unpickling): never recurse
        if any(path == name or path.startswith(f"{name}.") for path in self.per_run):
            return getattr(self._params, name)
        return getattr(self.config, name)

    def __repr__(self) -> str:
        return f"PerturbedComponent({type(self.config).__name__}, per run: {', '.join(self.per_run)})"


def perturbed_components(scenario: Scenario, run_indices: list[int]) -> dict[tuple, Any]:
    """The components with every ``monte_carlo.perturb`` parameter as a per-run (B,) array.

    Each run draws from its own stream, so run i gets the same values in any batch. A perturbed
    section becomes a :class:`PerturbedComponent` whose parameters were built and validated by
    the section's own ``params(per_run)``; a drawn value that violates a bound of the model's
    layout (a negative mass) is a ConfigError naming ``monte_carlo.perturb.<key>`` and the run.
    """
    comps = dict(scenario.components)
    mc = scenario.config.monte_carlo
    if mc is None or not mc.perturb:
        return comps
    seed = scenario.config.seed if mc.seed is None else mc.seed
    draws: dict[tuple, dict[str, tuple[str, np.ndarray]]] = {}
    for key, pert in mc.perturb.items():
        section, fields, nominal = _perturbed_leaf(scenario, key)
        values = _draw(pert, nominal, run_generators(seed, run_indices, f"monte_carlo/{key}"))
        draws.setdefault(section, {})[".".join(fields)] = (key, values)
    for section, leaves in draws.items():
        per_run = {path: values for path, (_, values) in leaves.items()}
        try:
            params = comps[section].params(per_run)
        except ModelError as exc:
            raise _not_physical(exc, scenario, leaves, run_indices) from None
        comps[section] = PerturbedComponent(comps[section], per_run, params)
    return comps


def _not_physical(exc: ModelError, scenario: Scenario, leaves: dict[str, tuple[str, np.ndarray]],
                  run_indices: list[int]) -> ConfigError:
    """The ConfigError for a perturbed parameter set the model refused, at the key that caused it."""
    keys = [key for key, _ in leaves.values()]
    if isinstance(exc, ParameterBoundError) and exc.field in leaves:
        keys = [leaves[exc.field][0]]
    where = ("monte_carlo", "perturb", keys[0]) if len(keys) == 1 else ("monte_carlo", "perturb")
    if isinstance(exc, ParameterBoundError):
        run = "" if exc.run is None else f"in run {run_indices[exc.run]}, "
        unit = f" {exc.unit}" if exc.unit and exc.unit != "1" else ""
        what = f"{run}{exc.field} = {exc.value:g}{unit}, but {exc.field} must be {exc.bound}"
    else:
        what = str(exc)
    if len(keys) > 1:
        what += f" (perturbed: {', '.join(keys)})"
    return ConfigError(f"a perturbed run is not physical: {what}", file=scenario.file, key_path=where,
                       line=scenario.lines.line(where))


# ---------------------------------------------------------------------------------------- running
def run_scenario(scenario: Scenario, run_indices: list[int] | None = None, seed: int | None = None) -> Outcome:
    """Run the scenario's loop; a Monte Carlo block runs as ONE batch of all its runs.

    Parameters
    ----------
    run_indices
        Which Monte Carlo runs to simulate (default all, or ``[0]`` without Monte Carlo).
    seed
        Overrides the scenario seed of the random streams.
    """
    cfg = scenario.config
    n_runs = cfg.monte_carlo.runs if cfg.monte_carlo is not None else 1
    if run_indices is None:
        run_indices = list(range(n_runs))
    run_indices = [int(r) for r in run_indices]
    if any(r < 0 or r >= n_runs for r in run_indices):
        raise ValueError(f"run indices must lie in 0..{n_runs - 1}")
    seed = cfg.seed if seed is None else int(seed)
    comps = perturbed_components(scenario, run_indices)
    results, metrics = scenario.loop.run(scenario, comps, run_indices, seed)
    metrics = {name: np.asarray(values, dtype=float).reshape(-1) for name, values in metrics.items()}
    return Outcome(scenario, results, metrics, run_indices, seed)


def metric_statistics(values: np.ndarray) -> dict[str, float]:
    """mean, std (population), min and max of one metric over the runs."""
    return {
        "mean": float(np.mean(values)),
        "std": float(np.std(values)),
        "min": float(np.min(values)),
        "max": float(np.max(values)),
    }


def check_expectations(outcome: Outcome) -> list[CheckRow]:
    """Evaluate the scenario's ``expect:`` block against the outcome's metrics."""
    rows = []
    scenario = outcome.scenario
    for i, exp in enumerate(scenario.config.expect):
        if exp.metric not in outcome.metrics:
            where = ("expect", i, "metric")

            raise ConfigError(
                f"no metric {exp.metric!r}{did_you_mean(exp.metric, outcome.metrics)}; metrics: {', '.join(outcome.metrics)}",
                file=scenario.file,
                key_path=where,
                line=scenario.lines.line(where),
            )
        ours = metric_statistics(outcome.metrics[exp.metric])[exp.statistic]
        if exp.compare == "at_most":
            passed = ours <= exp.value
        elif exp.compare == "at_least":
            passed = ours >= exp.value
        else:
            tol = max(exp.tolerance or 0.0, (exp.rel_tolerance or 0.0) * abs(exp.value))
            passed = abs(ours - exp.value) <= tol
        rows.append(CheckRow(exp, ours, bool(passed)))
    return rows
