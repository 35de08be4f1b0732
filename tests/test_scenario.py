"""Scenario layer: schema errors name file, key and line; Monte Carlo is one batch equal to single runs."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from wheelsim.errors import ConfigError
from wheelsim.scenario import load_results, load_scenario, run_scenario, scenario_from_dict, write_outcome

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FLAGSHIP = CONFIGS / "seed001_trajectory_tracking.yaml"


def small_config(**changes) -> dict:
    """The flagship shortened to 3 s so tests run fast."""
    data = yaml.safe_load(FLAGSHIP.read_text())
    data["cases"] = {"line": {"reference": data["cases"]["line"]["reference"], "duration": 3.0}}
    data["expect"] = []
    data.update(changes)
    return data


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(textwrap.dedent(text))
    return path


BASE = """\
name: t
loop: tracking
robot:
  type: differential_drive
  mass: 18.5
cases:
  line:
    reference: {type: line, speed: 0.1}
"""


def test_shipped_configs_validate():
    for path in sorted(CONFIGS.glob("*.yaml")):
        load_scenario(path)


@pytest.mark.parametrize(
    "text, key, line, words",
    [
        (BASE.replace("  mass: 18.5", "  mas: 18.5"), "robot.mas", 5, ["unknown key", "did you mean 'mass'"]),
        (BASE.replace("  mass: 18.5", "  mass: heavy"), "robot.mass", 5, ["number"]),
        (BASE.replace("  mass: 18.5", "  mass: -3"), "robot.mass", 5, ["greater than 0"]),
        (BASE.replace("differential_drive", "diferential_drive"), "robot.type", 4, ["unknown robot", "did you mean 'differential_drive'"]),
        (BASE.replace("type: line", "type: lien"), "cases.line.reference.type", 8, ["unknown path", "did you mean 'line'"]),
        (BASE + "sim: {dt: 0.001, integrater: rk4}\n", "sim.integrater", 9, ["unknown key", "did you mean 'integrator'"]),
        (BASE + "sim: {dt: -1}\n", "sim.dt", 9, ["greater than 0"]),
        (BASE + "sim: {divergence_bound: abc}\n", "sim.divergence_bound", 9, ["expected a number"]),
        (BASE.replace("speed: 0.1", "speed: 0.1, start: [1]"), "cases.line.reference.start[1]", 8, ["too few entries"]),
        (BASE.replace("loop: tracking", "loop: trackin"), "loop", 2, ["unknown loop", "did you mean 'tracking'"]),
        (BASE + "monte_carlo: {runs: 4, perturb: {robot.mas: {dist: normal, std: 0.1}}}\n", "monte_carlo.perturb.robot.mas", 9, ["names no parameter", "did you mean 'mass'"]),
        (BASE + "monte_carlo: {runs: 4, perturb: {robot.mass: {dist: normal}}}\n", "monte_carlo.perturb.robot.mass", 9, ["needs std"]),
        (BASE + "robot: {type: unicycle}\n", "robot", 9, ["appears twice"]),
    ],
)
def test_bad_config_names_file_key_and_line(tmp_path, text, key, line, words):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    err = info.value
    assert err.file == str(path)
    assert err.key == key
    assert err.line == line
    for word in words:
        assert word in str(err)
    assert str(err).startswith(f"{path}:{line}: {key}:")


def test_yaml_syntax_error_has_line(tmp_path):
    path = write(tmp_path, "name: t\nloop: tracking\nrobot: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.line is not None and "not valid YAML" in str(info.value)


def test_override_reaches_the_model_and_bad_override_is_named():
    scenario = load_scenario(FLAGSHIP, ["robot.mass=20", "trajectory_controller.gains=[2, 3]"])
    assert scenario.components[("robot",)].mass == 20.0
    assert scenario.components[("trajectory_controller",)].gains == (2.0, 3.0)
    with pytest.raises(ConfigError) as info:
        load_scenario(FLAGSHIP, ["robot.mass=-1"])
    assert info.value.key == "robot.mass"
    with pytest.raises(ConfigError):
        load_scenario(FLAGSHIP, ["robot.mass"])


def test_resolved_config_fills_the_preset_and_revalidates():
    scenario = scenario_from_dict(small_config())
    resolved = scenario.resolved()
    assert resolved["robot"]["mass"] == 18.5
    assert resolved["robot"]["motor_left"]["gear_ratio"] == 64.0
    assert resolved["speed_controller"]["closed_loop_time_constant"] == 1.0
    again = scenario_from_dict(resolved)
    assert again.resolved() == resolved


def test_same_seed_same_bits_and_run_folder_round_trip(tmp_path):
    scenario = scenario_from_dict(small_config())
    a, b = run_scenario(scenario), run_scenario(scenario)
    assert a.results["line"].equals(b.results["line"])
    folder = write_outcome(a, tmp_path / "run", plots=True)
    names = {p.name for p in folder.iterdir()}
    assert {"config.yaml", "metrics.json", "timeseries.npz", "figures", "report.md"} <= names
    assert len(list((folder / "figures").glob("*.png"))) >= 3
    loaded = load_results(folder / "timeseries.npz")
    assert loaded["line"].equals(a.results["line"])
    metrics = json.loads((folder / "metrics.json").read_text())["metrics"]
    assert metrics["line.rmse_position_error"] == float(a.metrics["line.rmse_position_error"][0])
    # the written config reproduces the run bit for bit
    rerun = run_scenario(load_scenario(folder / "config.yaml"))
    assert rerun.results["line"].equals(a.results["line"])


def test_existing_output_folder_is_not_overwritten(tmp_path):
    scenario = scenario_from_dict(small_config())
    outcome = run_scenario(scenario)
    target = tmp_path / "run"
    target.mkdir()
    (target / "keep.txt").write_text("mine")
    with pytest.raises(ConfigError):
        write_outcome(outcome, target, plots=False)
    assert (target / "keep.txt").read_text() == "mine"


def test_failed_write_leaves_no_folder(tmp_path, monkeypatch):
    scenario = scenario_from_dict(small_config())
    outcome = run_scenario(scenario)

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(scenario.loop, "figures", boom)
    with pytest.raises(RuntimeError):
        write_outcome(outcome, tmp_path / "run", plots=True)
    assert list(tmp_path.iterdir()) == []


def mc_config(runs: int) -> dict:
    return small_config(
        monte_carlo={
            "runs": runs,
            "seed": 11,
            "perturb": {
                "robot.mass": {"dist": "normal", "std": 0.1, "relative": True},
                "robot.wheel_radius_left": {"dist": "uniform", "low": 0.0600, "high": 0.0620},
                "robot.motor_right.inertia": {"dist": "normal", "std": 0.2, "relative": True},
            },
        }
    )


def test_monte_carlo_is_one_batch_equal_to_single_runs():
    scenario = scenario_from_dict(mc_config(64))
    batch = run_scenario(scenario)
    result = batch.results["line"]
    assert result.batch_size == 64
    # the perturbations really differ between runs
    assert np.unique(result["state.x"][:, -1]).size > 32
    singles = [run_scenario(scenario, run_indices=[i]) for i in range(64)]
    for name, values in batch.metrics.items():
        single_values = np.array([s.metrics[name][0] for s in singles])
        np.testing.assert_array_equal(values, single_values)
        assert np.mean(values) == pytest.approx(np.mean(single_values), rel=0, abs=0)
    for i in (0, 17, 63):
        assert result.select(i).equals(singles[i].results["line"])


def test_monte_carlo_draws_follow_their_distribution():
    from wheelsim.scenario.runner import perturbed_components

    scenario = scenario_from_dict(mc_config(4000))
    robot = perturbed_components(scenario, list(range(4000)))[("robot",)]
    mass = np.asarray(robot.mass)
    assert mass.mean() == pytest.approx(18.5, rel=0.01)
    assert mass.std() == pytest.approx(1.85, rel=0.05)
    radius = np.asarray(robot.wheel_radius_left)
    assert radius.min() >= 0.0600 and radius.max() <= 0.0620
    assert np.asarray(robot.motor_right.inertia).std() > 0
    assert np.ndim(robot.motor_left.inertia) == 0  # left motor not perturbed


def test_non_physical_perturbation_is_a_config_error():
    data = small_config(monte_carlo={"runs": 50, "perturb": {"robot.mass": {"dist": "normal", "std": 2.0, "relative": True}}})
    with pytest.raises(ConfigError) as info:
        run_scenario(scenario_from_dict(data))
    assert "not physical" in str(info.value)


def test_expectations_are_evaluated_against_metrics():
    from wheelsim.scenario import check_expectations

    data = small_config(
        expect=[
            {"metric": "line.max_position_error", "value": 10.0, "compare": "at_most"},
            {"metric": "line.max_position_error", "value": 0.0, "tolerance": 1e-12},
        ]
    )
    rows = check_expectations(run_scenario(scenario_from_dict(data)))
    assert [r.passed for r in rows] == [True, False]
    # a misspelt metric is refused at validation, before anything is simulated
    bad = small_config(expect=[{"metric": "line.rmse_position_eror", "value": 1.0, "tolerance": 0.1}])
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(bad)
    assert info.value.key == "expect[0].metric"
    assert "did you mean 'rmse_position_error'" in str(info.value)
    # a metric of the loop under a case that does not exist is only known after the run
    unknown_case = small_config(expect=[{"metric": "lien.rmse_position_error", "value": 1.0, "tolerance": 0.1}])
    with pytest.raises(ConfigError) as info:
        check_expectations(run_scenario(scenario_from_dict(unknown_case)))
    assert info.value.key == "expect[0].metric"


def test_unicycle_needs_the_true_pose():
    data = small_config(robot={"type": "unicycle"})
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data)
    assert info.value.key == "trajectory_controller.pose_source"
    data["trajectory_controller"]["pose_source"] = "truth"
    outcome = run_scenario(scenario_from_dict(data))
    assert outcome.metrics["line.final_position_error"][0] < 0.05


def test_output_section_limits_the_saved_series_not_the_metrics(tmp_path):
    scenario = scenario_from_dict({**mc_config(5), "output": {"timeseries_runs": 2, "timeseries_dtype": "float32"}})
    outcome = run_scenario(scenario)
    folder = write_outcome(outcome, tmp_path / "run", plots=False)
    saved = load_results(folder / "timeseries.npz")["line"]
    assert saved.batch_size == 2 and saved["state"].dtype == np.float32
    np.testing.assert_array_equal(saved["state"], outcome.results["line"]["state"][:2].astype(np.float32))
    doc = json.loads((folder / "metrics.json").read_text())
    assert len(doc["metrics"]["line.rmse_position_error"]["runs"]) == 5
    assert doc["timeseries_runs"] == {"line": 2}
