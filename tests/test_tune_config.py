"""Bad tuning: sections are ConfigErrors that name the file and the key path under tuning."""

from __future__ import annotations

import numpy as np
import pytest

from test_tune_scenario import toy
from wheelsim.errors import ConfigError
from wheelsim.scenario import scenario_from_dict
from wheelsim.tuning.scenario_problem import ScenarioTuning

OK = {"low": -3.0, "high": -0.2}


@pytest.mark.parametrize(
    "tuning, key_path, words",
    [
        ({"parameters": {"blocks.1.gian.0.0": OK}}, ("tuning", "parameters", "blocks.1.gian.0.0"), "has no key"),
        ({"parameters": {"blocks.1.input": OK}}, ("tuning", "parameters", "blocks.1.input"), "not a number"),
        ({"parameters": {"blocks.1.gain.0.0": {"low": 1.0, "high": 1.0}}}, ("tuning", "parameters", "blocks.1.gain.0.0"),
         "low < high"),
        ({"parameters": {"blocks.0.position_std": {"low": 0.0, "high": 0.1, "scale": "log"}}},
         ("tuning", "parameters", "blocks.0.position_std", "low"), "low > 0"),
        ({"cost": {"x_rmsee": 1.0}}, ("tuning", "cost", "x_rmsee"), "did you mean 'x_rmse'"),
        ({"robustness": {"robots": 5}}, ("tuning", "robustness", "robots"), "4 Monte Carlo run"),
        ({"parameters": {"blocks.1.offset": {"low": [0.0, 0.0, 0.0], "high": 1.0}}},
         ("tuning", "parameters", "blocks.1.offset", "low"), "has 3 entries"),
        ({"parameters": {"blocks.1.gain.0.0": {"low": [-3.0], "high": -0.2}}},
         ("tuning", "parameters", "blocks.1.gain.0.0", "low"), "a single number"),
        ({"population": 4}, ("tuning", "population"), "at least 5"),
        ({"budget": 3}, ("tuning", "budget"), "less than one generation"),
        ({"parameters": {"tuning.budget": OK}}, ("tuning", "parameters", "tuning.budget"), "cannot be tuned"),
        ({"options": {"mutaton": 0.5}}, ("tuning", "options", "mutaton"), "expected one of mutation, recombination"),
        ({"optimiser": "bat", "options": {"mutation": 0.5}}, ("tuning", "options", "mutation"), "not a setting of bat"),
    ],
)
def test_bad_tuning_sections_name_the_key(tuning, key_path, words):
    scenario = scenario_from_dict(toy(**tuning), file="toy.yaml")
    with pytest.raises(ConfigError) as err:
        ScenarioTuning(scenario)
    assert err.value.key_path == key_path
    assert err.value.file == "toy.yaml"
    assert words in err.value.message


def test_a_config_without_tuning_section_is_refused():
    data = toy()
    del data["tuning"]
    with pytest.raises(ConfigError, match="no tuning: section"):
        ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))


def test_list_keys_take_one_coordinate_per_element_and_log_keys_log10():
    problem = ScenarioTuning(scenario_from_dict(toy(parameters={
        "blocks.1.offset": {"low": [-0.1, -0.2], "high": 0.3},
        "blocks.0.position_std": {"low": 0.001, "high": 0.1, "scale": "log"}}), file="toy.yaml"))
    assert problem.labels() == ["blocks.1.offset[0]", "blocks.1.offset[1]", "log10(blocks.0.position_std)"]
    assert problem.lower.tolist() == [-0.1, -0.2, -3.0] and problem.upper.tolist() == [0.3, 0.3, -1.0]
    assert problem.x_config.tolist() == [0.0, 0.0, -2.0]
    assert problem.overrides([0.05, -0.1, -2.5]) == {"blocks.1.offset": [0.05, -0.1], "blocks.0.position_std": 10.0 ** -2.5}


@pytest.mark.parametrize("method", ["bat", "differential_evolution", "cmaes"])
def test_start_config_scores_the_configs_own_values_exactly(method):
    """start: config: the first candidate is the file's values bit for bit, not 10 ** log10(v) or a unit-cube round trip."""
    from wheelsim.tuning.optimisers import minimise

    if method == "cmaes":
        pytest.importorskip("cma")

    data = toy(parameters={"blocks.0.position_std": {"low": 0.001, "high": 0.1, "scale": "log"},
                           "blocks.1.gain.0.0": {"low": -3.0, "high": -0.2}})
    data["blocks"][0]["position_std"] = 0.011
    data["blocks"][1]["gain"][0][0] = -1.3
    assert 10.0 ** np.log10(0.011) != 0.011  # the round trip alone would miss the config's value
    problem = ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))
    firsts = []

    def record(X):
        firsts.append(problem.overrides(X[0]))
        return np.zeros(len(X))

    minimise(record, problem.lower, problem.upper, method=method, budget=10, population=5, seed=0, x0=problem.x_config)
    assert firsts[0] == {"blocks.0.position_std": 0.011, "blocks.1.gain.0.0": -1.3}
    # a point off the config's coordinates is not snapped to it
    assert problem.overrides(problem.x_config + 1e-9)["blocks.1.gain.0.0"] != -1.3


def test_start_config_with_a_log_key_at_zero_starts_at_its_low_bound(monkeypatch):
    """A log key whose config value is 0 has no log10: the start clips it to low, the other keys keep the config's."""
    import wheelsim.tuning.tune as tune_mod

    seen = {}
    real = tune_mod.minimise

    def spy(*args, **kwargs):
        seen["x0"] = kwargs["x0"]
        return real(*args, **kwargs)

    monkeypatch.setattr(tune_mod, "minimise", spy)
    data = toy(parameters={"blocks.0.position_std": {"low": 0.001, "high": 0.1, "scale": "log"},
                           "blocks.1.gain.0.0": {"low": -3.0, "high": -0.2}}, optimiser="bat", budget=5)
    data["blocks"][0]["position_std"] = 0.0
    data["blocks"][1]["gain"][0][0] = -1.3
    outcome = tune_mod.tune_scenario(scenario_from_dict(data, file="toy.yaml"))
    assert outcome.start_values == {"blocks.0.position_std": 0.0, "blocks.1.gain.0.0": -1.3}
    x0 = np.clip(seen["x0"], outcome.tuning.lower, outcome.tuning.upper)
    assert outcome.tuning.overrides(x0) == {"blocks.0.position_std": 0.001, "blocks.1.gain.0.0": -1.3}
