"""Scenarios: YAML schema, component registries, runner, Monte Carlo, run folders.

The registries hold what the packages defining components registered; an experiment package is
found through its ``wheelsim.components`` entry point on the first lookup
(:mod:`wheelsim.scenario.registry`), so nothing here imports an experiment.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .registry import REGISTRIES, registry
from .rundir import default_run_folder, load_results, save_results, write_outcome
from .runner import (
    Outcome,
    Scenario,
    check_expectations,
    load_scenario,
    metric_statistics,
    run_scenario,
    scenario_from_dict,
)
from .sweep import parse_grid, run_sweep

__all__ = [
    "REGISTRIES",
    "registry",
    "Scenario",
    "Outcome",
    "load_scenario",
    "scenario_from_dict",
    "run_scenario",
    "check_expectations",
    "metric_statistics",
    "write_outcome",
    "default_run_folder",
    "save_results",
    "load_results",
    "parse_grid",
    "run_sweep",
    "shipped_configs",
    "shipped_configs_dirs",
    "resolve_config_path",
]


def shipped_configs_dirs() -> list[Path]:
    """Where shipped configs are looked for: ./configs, then those installed with the package.

    The package's ``wheelsim/configs`` is the repository's ``configs/`` (a link in a checkout,
    package data in an installed wheel), so a config is found by name from any folder.
    """
    package = Path(__file__).resolve().parents[1] / "configs"
    dirs = [Path.cwd() / "configs", package]
    seen, out = set(), []
    for d in dirs:
        if d.is_dir() and d.resolve() not in seen:
            seen.add(d.resolve())
            out.append(d)
    return out


def shipped_configs() -> list[Path]:
    """The YAML files of the project's ``configs/`` folder."""
    return [p for d in shipped_configs_dirs() for p in sorted(d.glob("*.yaml"))]


def resolve_config_path(name: str) -> Path:
    """A path as given, or the shipped config of that name (with or without ``.yaml``)."""
    path = Path(name)
    if path.exists():
        return path
    for d in shipped_configs_dirs():
        for candidate in (d / name, d / f"{name}.yaml"):
            if candidate.exists():
                return candidate
    raise ConfigError("no such file, and no shipped config of that name (see `wheelsim list`)", file=name)
