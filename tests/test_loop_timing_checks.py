"""Every duration and period a loop gives the engine is checked against sim.dt at load time.

The engine counts time in whole plant steps and raises mid-run on anything else
(:func:`wheelsim.sim.steps_of`); each loop's ``check`` must say so while the config is loaded, as a
ConfigError naming the key, so that ``wheelsim validate`` refuses what ``wheelsim run`` would stop on.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from wheelsim.errors import ConfigError
from wheelsim.scenario import load_scenario

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def rejects(name: str, overrides: list[str], key_path: tuple, match: str = "whole multiple", path: Path | None = None):
    with pytest.raises(ConfigError, match=match) as info:
        load_scenario(path or CONFIGS / f"{name}.yaml", overrides)
    assert tuple(info.value.key_path) == key_path
    return info.value


@pytest.mark.parametrize("name", ["seed001_speed_loop_tuning", "seed001_motor_identification", "seed001_signal_filtering",
                                  "seed001_displacement_tests", "seed000_bat_tuning"])
def test_shipped_config_loads(name):
    load_scenario(CONFIGS / f"{name}.yaml")


@pytest.mark.parametrize(
    "override, key_path",
    [
        ("identification_bench.bench.hold=8.0005", ("identification_bench", "bench", "hold")),
        ("identification_bench.bench.hold=8.005", ("identification_bench", "bench", "hold")),  # off the encoder ticks
        ("identification_bench.bench.run_down=4.0005", ("identification_bench", "bench", "run_down")),
        ("verification.duration=3.0005", ("verification", "duration")),
    ],
)
def test_speed_loop_tuning_timing(override, key_path):
    err = rejects("seed001_speed_loop_tuning", [override], key_path)
    assert "--set" in err.file  # the bad value came from the command line


def test_speed_loop_tuning_periods():
    # reference.step_time = 0 so that only the plant-step rule is broken
    rejects("seed001_speed_loop_tuning", ["controller.period=0.0205", "reference.step_time=0"], ("controller", "period"))
    rejects("seed001_speed_loop_tuning", ["verification.period=0.0015", "reference.step_time=0"], ("verification", "period"))
    # the identification bench is not simulated for the model plant: its times do not matter there
    load_scenario(CONFIGS / "seed001_speed_loop_tuning.yaml", ["design.plant=model", "identification_bench.bench.hold=8.0005"])


@pytest.mark.parametrize(
    "override, key_path",
    [
        ("table1.hold=8.0005", ("table1", "hold")),
        ("table1.hold=8.005", ("table1", "hold")),  # on the plant steps, off the encoder ticks
        ("table1.run_down=4.0005", ("table1", "run_down")),
        ("table2_duration=10.0005", ("table2_duration",)),
    ],
)
def test_motor_identification_timing(override, key_path):
    rejects("seed001_motor_identification", [override], key_path)


def test_motor_identification_table1_run_down_needs_only_plant_steps():
    load_scenario(CONFIGS / "seed001_motor_identification.yaml", ["table1.run_down=4.005"])


def test_signal_filtering_timing(tmp_path):
    rejects("seed001_signal_filtering", ["sampling.period=0.0505"], ("sampling", "period"))
    # sim.duration left out: its default 10 s is no whole number of 3 ms steps
    data = yaml.safe_load((CONFIGS / "seed001_signal_filtering.yaml").read_text())
    del data["sim"]["duration"]
    path = tmp_path / "no_duration.yaml"
    path.write_text(yaml.safe_dump(data))
    load_scenario(path)  # 10 s at 1 ms: fine
    rejects("", ["sim.dt=0.003", "sampling.period=0.051"], ("sim", "duration"), path=path)


@pytest.mark.parametrize(
    "override, key_path",
    [
        ("encoder.period=0.0505", ("encoder", "period")),
        ("encoder.latency=0.0005", ("encoder", "latency")),
        ("trajectory_controller.period=0.0505", ("trajectory_controller", "period")),
        ("speed_controller.period=0.0505", ("speed_controller", "period")),
    ],
)
def test_displacement_tests_timing(override, key_path):
    rejects("seed001_displacement_tests", [override], key_path)


def test_displacement_tests_scan_period_is_free():
    # the scanner is sampled from the finished run, not by the engine: any scan period will do
    load_scenario(CONFIGS / "seed001_displacement_tests.yaml", ["lidar.scan_period=0.0271"])


def test_bat_tuning_base_timing_is_checked_when_the_base_loads():
    """The bat tuning has no times of its own; its base scenario's are checked by that loop when run() loads it."""
    from wheelsim.experiments.seed000_bat_tuning import load_base

    path = CONFIGS / "seed000_bat_tuning.yaml"
    scenario = load_scenario(path, ['base.overrides=["sim.duration=10.0005"]'])  # validate does not load the base
    with pytest.raises(ConfigError, match="whole multiple") as info:
        load_base(scenario.config, str(path))
    assert tuple(info.value.key_path[:1]) == ("sim",)
    with pytest.raises(ConfigError, match="whole multiple") as info:
        load_base(load_scenario(path, ['base.overrides=["control_period=0.0105"]']).config, str(path))
    assert tuple(info.value.key_path) == ("control_period",)
