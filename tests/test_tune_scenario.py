"""The tuner's objective (tuning/scenario_problem.py): a stacked population scores exactly what each
candidate's own run scores, with common random numbers; diverging and invalid candidates score +inf.

The independent path is :func:`run_scenario` on the candidate's config built from its overrides
(the config a user would run), its metrics combined by hand into the cost of the docstring.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from wheelsim.errors import SimulationDiverged
from wheelsim.scenario import load_scenario, run_scenario, scenario_from_dict
from wheelsim.tuning.scenario_problem import ScenarioTuning
from wheelsim.tuning.tune import tune_scenario

#: A cheap loop: a kinematic unicycle whose x is fed back through a noisy pose sensor, v = k x_measured
#: (k < 0 stable, x ~ exp(k t); k > ln(5) / 2 = 0.8 leaves the divergence bound 5 within the 2 s).
#: Its four Monte Carlo runs differ in their sensor noise only.
TOY = """
name: tune_toy
loop: closed_loop
seed: 3
sim: {dt: 0.01, duration: 2.0, record_period: 0.01, divergence_bound: 5.0}
monte_carlo: {runs: 4}
plant: {type: unicycle, initial_pose: [1.0, 0.0, 0.0]}
blocks:
  - {type: noisy_pose_sensor, name: pose_noise, period: 0.01, position_std: 0.01, heading_std: 0.0, output: pose_measured}
  - {type: static_gain, name: law, period: 0.01, gain: [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], offset: [0.0, 0.0],
     input: pose_measured, output: velocity_command}
metrics:
  - {name: x_rmse, kind: rmse, signal: "state[0]"}
  - {name: effort, kind: rmse, signal: velocity_command}
tuning:
  parameters:
    blocks.1.gain.0.0: {low: -3.0, high: -0.2}
  cost: {x_rmse: 1.0, effort: 0.1}
  robustness: {robots: 3, k: 1.0}
  optimiser: differential_evolution
  budget: 15
  population: 5
"""


def toy(**tuning) -> dict:
    data = yaml.safe_load(TOY)
    data["tuning"].update(tuning)
    return data


def _by_hand(data: dict, k_gain: float, robots: int, weights: dict, k: float) -> float:
    """mean + k std over the robots of sum w * metric, from run_scenario on the edited config."""
    data = copy.deepcopy(data)
    data["blocks"][1]["gain"][0][0] = k_gain
    out = run_scenario(scenario_from_dict(data, file="toy.yaml"), run_indices=list(range(robots)))
    per_robot = sum(w * out.metrics[m] for m, w in weights.items())
    return float(np.mean(per_robot) + k * np.std(per_robot))


def test_stacked_population_equals_each_candidate_alone_bitwise():
    data = toy()
    problem = ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))
    gains = [-1.0, -0.3, -2.5, -1.7]
    ev = problem.evaluate(np.array([[g] for g in gains]))
    assert problem.mode == "stacked" and problem.n_batches == 1
    for g, cost in zip(gains, ev.cost):
        assert cost == _by_hand(data, g, 3, {"x_rmse": 1.0, "effort": 0.1}, 1.0)
    # the robots differ (their noise), so the std term is not zero
    assert np.all(np.std(ev.per_robot, axis=1) > 0)


def test_candidates_share_each_robots_noise():
    """Common random numbers: candidate c on robot j sees Monte Carlo run j's noise, whatever c."""
    data = toy()
    sc = scenario_from_dict(data, file="toy.yaml")
    problem = ScenarioTuning(sc)
    cands = [problem.candidate({"blocks.1.gain.0.0": g}) for g in (-1.0, -2.0)]
    out = sc.loop.run_population(cands, [0, 1, 2], sc.config.seed)
    noise = [res["loop"]["pose_measured"][..., 0] - res["loop"]["state"][..., 0] for res, _, _ in out]
    np.testing.assert_allclose(noise[0], noise[1], rtol=0, atol=1e-12)
    assert not np.allclose(noise[0][0], noise[0][1])  # two robots, two noise streams
    assert not np.array_equal(out[0][0]["loop"]["state"], out[1][0]["loop"]["state"])


def test_tracking_population_equals_run_scenario_bitwise():
    """The seed 001 flagship's tracking loop, stacked per case, against each candidate's own run."""
    sc = load_scenario("configs/seed001_trajectory_tracking.yaml",
                       ["cases.line.duration=2.0", "cases.circle.duration=2.0"])
    problem = ScenarioTuning(sc)
    values = [{"speed_controller.closed_loop_time_constant": tc, "trajectory_controller.gains": [g, 1.0],
               "trajectory_controller.saturation": [0.1, s]} for tc, g, s in [(1.0, 1.0, 0.1), (0.4, 3.0, 0.2), (2.5, 0.5, 0.06)]]
    cands = [problem.candidate(v) for v in values]
    stacked = sc.loop.run_population(cands, [0], sc.config.seed)
    for cand, (_, metrics, div) in zip(cands, stacked):
        alone = run_scenario(cand)
        assert metrics.keys() == alone.metrics.keys() and not div.any()
        for name in metrics:
            assert np.array_equal(metrics[name], alone.metrics[name]), name
    assert stacked[0][1]["line.rmse_position_error"] != stacked[1][1]["line.rmse_position_error"]


def test_tracking_population_on_perturbed_robots_equals_run_scenario_bitwise():
    """Common random numbers with a Monte Carlo block: every candidate on the same perturbed robots."""
    sc = load_scenario("configs/seed001_monte_carlo.yaml", ["sim.duration=1.5"])
    data = copy.deepcopy(sc.raw)
    cands = []
    for tc in (1.0, 0.5):
        data["speed_controller"]["closed_loop_time_constant"] = tc
        cands.append(scenario_from_dict(copy.deepcopy(data), file=sc.file))
    runs = [0, 1, 2]
    stacked = sc.loop.run_population(cands, runs, sc.config.seed)
    for cand, (results, metrics, _) in zip(cands, stacked):
        alone = run_scenario(cand, run_indices=runs)
        for name in metrics:
            assert np.array_equal(metrics[name], alone.metrics[name]), name
        for case in results:
            assert np.array_equal(results[case]["state"], alone.results[case]["state"], equal_nan=True)
    name = next(iter(stacked[0][1]))
    assert len(set(stacked[0][1][name].tolist())) == 3  # three different robots


def test_the_fallback_scores_the_same_bits():
    data = toy()
    stacked = ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))
    fallback = ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))
    fallback.mode = "candidate by candidate (forced by the test)"
    X = np.array([[-1.0], [-0.5], [-2.9]])
    assert np.array_equal(stacked.evaluate(X).cost, fallback.evaluate(X).cost)
    assert stacked.n_batches == 1 and fallback.n_batches == 3


def test_diverging_candidates_score_inf_are_counted_and_tuning_completes():
    data = toy(parameters={"blocks.1.gain.0.0": {"low": -3.0, "high": 3.0}}, optimiser="bat", budget=30, population=10)
    with pytest.raises(SimulationDiverged):  # the independent path: alone, k = +2 diverges
        _by_hand(data, 2.0, 3, {"x_rmse": 1.0}, 0.0)
    problem = ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))
    ev = problem.evaluate(np.array([[2.0], [-1.0]]))
    assert ev.cost[0] == np.inf and ev.diverged.tolist() == [True, False] and np.isfinite(ev.cost[1])
    outcome = tune_scenario(scenario_from_dict(data, file="toy.yaml"))
    assert outcome.tuning.n_diverged > 0 and outcome.result.n_nonfinite >= outcome.tuning.n_diverged
    assert outcome.result.n_evaluations == 30 and np.isfinite(outcome.tuned_cost)
    assert outcome.tuned_values["blocks.1.gain.0.0"] < 0.8


def test_invalid_overrides_score_inf_with_their_reason():
    data = toy(parameters={"blocks.0.position_std": {"low": -0.01, "high": 0.02}})
    problem = ScenarioTuning(scenario_from_dict(data, file="toy.yaml"))
    costs = problem.objective(np.array([[-0.005], [0.01]]))
    assert costs[0] == np.inf and np.isfinite(costs[1])
    assert problem.n_invalid == 1 and problem.n_diverged == 0
    (reason,) = problem.invalid_reasons
    assert "greater than or equal to 0" in reason


@pytest.mark.parametrize("method", ["bat", "differential_evolution", "cmaes"])
def test_same_seed_same_tuned_result_bitwise(method):
    if method == "cmaes":
        pytest.importorskip("cma")
    two = {"blocks.1.gain.0.0": {"low": -3.0, "high": -0.2}, "blocks.1.offset.0": {"low": -0.2, "high": 0.2}}
    data = toy(optimiser=method, seed=5, parameters=two)  # CMA-ES needs two coordinates at least
    a = tune_scenario(scenario_from_dict(data, file="toy.yaml"))
    b = tune_scenario(scenario_from_dict(data, file="toy.yaml"))
    assert np.array_equal(a.result.x, b.result.x) and a.tuned_values == b.tuned_values
    assert a.result.best_history.tolist() == b.result.best_history.tolist()
    assert a.reproduced and a.tuned_cost == a.result.cost
    other = tune_scenario(scenario_from_dict(toy(optimiser=method, seed=6, parameters=two), file="toy.yaml"))
    assert not np.array_equal(other.result.x, a.result.x)  # the seed matters: the check above can fail
