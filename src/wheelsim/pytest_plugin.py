"""A pytest plugin: your scenario files' ``expect:`` blocks as your regression suite.

    pytest --wheelsim-configs my_scenarios/            # every YAML with an expect: block
    pytest --wheelsim-configs my_scenarios/ --wheelsim-set sim.dt=0.002

Every YAML file under a ``--wheelsim-configs`` folder that holds an ``expect:`` block becomes one
test file, and each of its expectations one test item (``file.yaml::expect[0] line.rmse``). The
scenario runs once per file, the first time one of its items runs (as ``wheelsim run --check``
would: one batch of all its Monte Carlo runs), and each item passes or fails on its own
expectation; a failure shows the paper | ours | error | basis row of ``--check``. An item's name
ends with its row's ``basis`` (``[paper]``, ``[closed form]``, ``[second method]``, ``[invariant]``,
``[consistency check]``), so a self-check is never read as a reproduction. A file that does not
validate is one failing item with the one-line error. Files without ``expect:`` are not tests.

The plugin is registered through the ``pytest11`` entry point of wheelsim, so it is there in any
environment where wheelsim is installed; the options do nothing unless given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

__all__ = ["ScenarioFile", "ExpectationItem", "ScenarioInvalid"]


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("wheelsim", "wheelsim scenarios as tests")
    group.addoption("--wheelsim-configs", action="append", default=[], metavar="DIR",
                    help="collect the YAML scenarios with an expect: block under DIR, one test per expectation")
    group.addoption("--wheelsim-set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a config value of every collected scenario (YAML syntax), repeatable")


def _folders(config: pytest.Config) -> list[Path]:
    return [Path(d).resolve() for d in config.getoption("wheelsim_configs") or []]


def pytest_configure(config: pytest.Config) -> None:
    for folder in _folders(config):
        if not folder.is_dir():
            raise pytest.UsageError(f"--wheelsim-configs {folder}: no such folder")
        if not any(Path(a.split("::")[0]).resolve() in (folder, *folder.parents) for a in config.args):
            config.args.append(str(folder))  # collect it even when pytest was given other paths


def pytest_collect_file(file_path: Path, parent: pytest.Collector):
    if file_path.suffix not in (".yaml", ".yml"):
        return None
    folders = _folders(parent.config)
    if not folders or not any(f in file_path.resolve().parents for f in folders):
        return None
    try:
        import yaml

        data = yaml.safe_load(file_path.read_text())
    except Exception:  # not YAML at all: the scenario item reports it
        data = {"expect": [None]}
    if not isinstance(data, dict) or not data.get("expect"):
        return None
    return ScenarioFile.from_parent(parent, path=file_path)


class ScenarioInvalid(Exception):
    """The scenario file does not validate (the message is wheelsim's one-line error)."""


class ExpectationFailed(Exception):
    """One expectation does not hold; the message is its paper | ours | error table."""


class ScenarioFile(pytest.File):
    """One scenario file: validated at collection, run once for all its expectation items."""

    _outcome: Any = None
    _rows: Any = None
    _error: BaseException | None = None

    def collect(self):
        from .errors import WheelsimError
        from .scenario import load_scenario

        try:
            self.scenario = load_scenario(self.path, list(self.config.getoption("wheelsim_set") or []))
        except WheelsimError as exc:
            yield ExpectationItem.from_parent(self, name="validate", index=None)
            self._error = ScenarioInvalid(str(exc))
            return
        for i, exp in enumerate(self.scenario.config.expect):
            statistic = "" if exp.statistic == "mean" else f" ({exp.statistic})"
            basis = getattr(exp, "basis", None)
            # what the row compares WITH, in the item's name: [paper], [closed form], ..., [consistency check]
            tag = "" if basis is None else f" [{'consistency check' if basis == 'consistency' else basis.replace('_', ' ')}]"
            yield ExpectationItem.from_parent(self, name=f"expect[{i}] {exp.metric}{statistic}{tag}", index=i)

    def rows(self):
        """The evaluated expectations, running the scenario the first time they are asked for."""
        if self._error is not None:
            raise self._error
        if self._rows is None:
            import matplotlib

            from .errors import WheelsimError
            from .scenario import check_expectations, run_scenario

            matplotlib.use("Agg")
            try:
                self._rows = check_expectations(run_scenario(self.scenario))
            except WheelsimError as exc:
                self._error = ScenarioInvalid(str(exc))
                raise self._error from None
            except Exception as exc:  # a bug: every item of the file shows it, the scenario runs once
                self._error = exc
                raise
        return self._rows


class ExpectationItem(pytest.Item):
    """One expectation of a scenario file."""

    def __init__(self, *, index: int | None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.index = index

    def runtest(self) -> None:
        from .report import check_table

        rows = self.parent.rows()
        if self.index is None:
            return
        row = rows[self.index]
        if not row.passed:
            raise ExpectationFailed(check_table([row]))

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, (ExpectationFailed, ScenarioInvalid)):
            return f"{self.path.name}: {self.name}\n{excinfo.value}"
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, None, f"{self.path.name}::{self.name}"
