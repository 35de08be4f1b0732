"""Scenarios: YAML schema, component registries, runner, Monte Carlo, run folders.

The public names are loaded on first use (PEP 562), after the runner has registered every
component and loop. So ``wheelsim.experiments.<x>`` can import ``wheelsim.scenario.schema``
without pulling in the runner half-way through its own import.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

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

_WHERE = {
    "REGISTRIES": "registry",
    "registry": "registry",
    "Scenario": "runner",
    "Outcome": "runner",
    "load_scenario": "runner",
    "scenario_from_dict": "runner",
    "run_scenario": "runner",
    "check_expectations": "runner",
    "metric_statistics": "runner",
    "write_outcome": "rundir",
    "default_run_folder": "rundir",
    "save_results": "rundir",
    "load_results": "rundir",
    "parse_grid": "sweep",
    "run_sweep": "sweep",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        importlib.import_module(".runner", __name__)  # registers components and loops
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def shipped_configs_dirs() -> list[Path]:
    """Where shipped configs are looked for: ./configs, then the source checkout's configs/."""
    here = Path(__file__).resolve().parents[3] / "configs"
    dirs = [Path.cwd() / "configs", here]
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
    from ..errors import ConfigError

    path = Path(name)
    if path.exists():
        return path
    for d in shipped_configs_dirs():
        for candidate in (d / name, d / f"{name}.yaml"):
            if candidate.exists():
                return candidate
    raise ConfigError("no such file, and no shipped config of that name (see `wheelsim list`)", file=name)
