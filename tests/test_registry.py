"""Registries: filled by the packages that define components, found through entry points.

``wheelsim.scenario`` imports no experiment; the experiments package is the ``experiments`` entry
point of the ``wheelsim.components`` group, imported on the first registry lookup.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import textwrap
from importlib.metadata import entry_points

import pytest

from wheelsim.cli import main
from wheelsim.errors import ConfigError, PluginError
from wheelsim.scenario import registry

# the module itself: the attribute ``wheelsim.scenario.registry`` is the function of that name
reg = importlib.import_module("wheelsim.scenario.registry")

EXPERIMENT_LOOPS = {
    "displacement_tests",
    "motor_identification",
    "seed000_bat_tuning",
    "seed000_target_tracking",
    "signal_filtering",
    "speed_loop_tuning",
}


class FakeEntryPoint:
    """What the registry uses of an ``importlib.metadata.EntryPoint``: name, value, load()."""

    def __init__(self, name, value, load):
        self.name, self.value, self.group = name, value, reg.PLUGIN_GROUP
        self._load = load
        self.loads = 0

    def load(self):
        self.loads += 1
        return self._load()


@pytest.fixture
def fresh_plugins(monkeypatch):
    """Plugins not loaded yet, and ``set_entry_points([...])`` to choose what metadata declares."""
    monkeypatch.setattr(reg, "_plugins", reg._Plugins())

    def set_entry_points(eps):
        def fake(*, group):
            assert group == reg.PLUGIN_GROUP
            return list(eps)

        monkeypatch.setattr(reg, "entry_points", fake)

    return set_entry_points


def test_installed_metadata_declares_the_experiments_package():
    eps = {ep.name: ep.value for ep in entry_points(group=reg.PLUGIN_GROUP)}
    assert eps.get("experiments") == "wheelsim.experiments", (
        "the wheelsim.components entry points are missing from the installed metadata: pip install -e ."
    )


def test_loop_registry_lists_the_experiment_loops_and_the_tracking_loop():
    names = set(registry("loop").names())
    assert EXPERIMENT_LOOPS | {"tracking"} <= names
    entries = {e.name: e for e in registry("loop").entries()}
    assert entries["motor_identification"].build.__module__ == "wheelsim.experiments.motor_identification"
    assert entries["motor_identification"].summary.startswith("Seed 001 motor identification")


def test_unknown_loop_names_the_key_and_suggests_the_closest():
    with pytest.raises(ConfigError) as info:
        registry("loop").get("motor_identificaton", file="x.yaml", key_path=("loop",), line=2)
    text = str(info.value)
    assert text.startswith("x.yaml:2: loop: unknown loop 'motor_identificaton'")
    assert "did you mean 'motor_identification'" in text
    assert "speed_loop_tuning" in text  # the known names are listed


def test_scenario_imports_no_experiment_until_a_registry_is_read():
    code = textwrap.dedent(
        """
        import sys
        import wheelsim.scenario
        from wheelsim.scenario import load_scenario, registry
        assert not [m for m in sys.modules if m.startswith("wheelsim.experiments")], "imported too early"
        registry("robot").get("omni3")
        assert "wheelsim.experiments.motor_identification" in sys.modules
        """
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_plugins_are_loaded_once_on_the_first_lookup(fresh_plugins):
    ep = FakeEntryPoint("experiments", "wheelsim.experiments", lambda: None)
    fresh_plugins([ep])
    assert ep.loads == 0
    registry("loop").get("tracking")
    registry("robot").names()
    registry("path").entries()
    assert ep.loads == 1


def test_a_plugin_that_fails_to_import_is_a_clear_error_every_time(fresh_plugins):
    def broken():
        raise ModuleNotFoundError("No module named 'wheelsim_extra.missing'")

    good = FakeEntryPoint("experiments", "wheelsim.experiments", lambda: None)
    bad = FakeEntryPoint("extra", "wheelsim_extra.loops", broken)
    fresh_plugins([good, bad])
    for _ in range(2):  # not skipped on a later lookup either
        with pytest.raises(PluginError) as info:
            registry("loop").get("tracking")
        text = str(info.value)
        assert "'wheelsim.components' entry point 'extra' (wheelsim_extra.loops) failed to import" in text
        assert "ModuleNotFoundError: No module named 'wheelsim_extra.missing'" in text
        assert isinstance(info.value.__cause__, ModuleNotFoundError)
    with pytest.raises(PluginError):
        registry("robot").names()
    assert bad.loads == 1  # the failure is remembered, not re-imported half-way


def test_cli_reports_a_broken_plugin_in_one_line(fresh_plugins, capsys):
    fresh_plugins([FakeEntryPoint("extra", "wheelsim_extra", lambda: 1 / 0)])
    assert main(["list"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("error: the 'wheelsim.components' entry point 'extra' (wheelsim_extra) failed to import: "
                   "ZeroDivisionError: division by zero")


def test_without_entry_points_an_unknown_name_says_to_reinstall(fresh_plugins):
    fresh_plugins([])
    with pytest.raises(ConfigError, match="no package declares the 'wheelsim.components' entry points"):
        registry("loop").get("no_such_loop")
