"""Bat tuning of the seed 000 proposed controller (loop seed000_bat_tuning), on a tiny config: 4 bats x 3
iterations, a 1 s horizon. The shipped 30 x 60 run is tests/reproduction/test_seed000_bat_tuning.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelsim.control.lqr import double_integrator_gains
import pytest

from wheelsim.experiments.seed000_bat_tuning import load_base
from wheelsim.experiments.seed000_tuning_problem import (
    TuningProblem,
    gains_from_z,
    hand_chosen_gains,
    table_from_z,
    z_from_gains,
)
from wheelsim.experiments.seed000_closed_loop import lqr_from_weights
from wheelsim.experiments.seed000_target_tracking import load_gains_file
from wheelsim.scenario import load_scenario, run_scenario
from wheelsim.scenario.runner import allow_external_writes

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "seed000_bat_tuning.yaml"
TINY = ["tuning.n_bats=4", "tuning.n_iterations=3", "base.overrides=[sim.duration=1, monte_carlo.seed=1000, seed=1000]"]


def tiny(tmp_path, *extra):
    return load_scenario(CONFIG, TINY + [f"tuning.gains_output={tmp_path / 'gains.yaml'}", *extra])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bat")
    with allow_external_writes():
        return tmp, run_scenario(tiny(tmp))


def test_parameterisation_round_trips_and_closed_form_lqr_matches_python_control():
    z = np.array([5.5, 2.5, 1.6, 6.0, 1.0, 2.0])
    g = gains_from_z(z)
    np.testing.assert_allclose(z_from_gains(**g), z, rtol=0, atol=1e-12)
    t = table_from_z(z[None])
    assert t.shape == (1, 12) and t[0, 0] == t[0, 1] and np.all(t[0, 6:9] == 1.0)
    q = np.array([[390625.0, 350.0, 1.0], [1e3, 1.0, 2.0], [1e7, 1e4, 0.5]])
    for a, b in zip(double_integrator_gains(*q.T), lqr_from_weights(*q.T)):
        np.testing.assert_allclose(a, b, rtol=1e-10)


def test_objective_gets_the_whole_population_once_per_iteration(tiny_run):
    """n_iterations + 1 calls, each with the (n_bats, 6) population, each ONE simulated batch of n_bats * S runs."""
    _, outcome = tiny_run
    m = outcome.metrics
    assert m["tuning.objective_calls"][0] == 4 == m["tuning.iterations"][0] + 1
    assert m["tuning.evaluations"][0] == 16 == m["tuning.simulated_runs"][0]


def test_problem_counts_calls_and_batches_robust(tmp_path):
    scenario = tiny(tmp_path)
    base = load_base(scenario.config, scenario.file)
    problem = TuningProblem(base, "proposed_hand", robots_per_bat=2, kappa=1.0, effort_weights={"mean_power": 0.02})
    from wheelsim.tuning.bat import bat_optimize

    res = bat_optimize(problem, np.array([5.0, 2.0, 1.4] * 2), np.array([6.0, 3.0, 1.8] * 2), rng=1, n_bats=3, n_iterations=2)
    assert problem.calls == res.n_calls == 3
    assert problem.batch_shapes == [(3, 6)] * 3
    assert problem.run_counts == [6] * 3  # 3 bats x 2 robots in one simulation per call
    # the robust robots differ (perturbed), and bat i's robot s is run s of the base scenario
    robot = problem.robot(3)
    assert robot.batch_size == 6 and robot.mass[0] == robot.mass[2] != robot.mass[1]


def test_same_seed_same_history(tmp_path, tiny_run):
    _, first = tiny_run
    again = run_scenario(tiny(tmp_path))
    a, b = first.results["tuning"], again.results["tuning"]
    for k in ("best_cost", "mean_loudness", "mean_pulse_rate", "n_accepted"):
        np.testing.assert_array_equal(a[k], b[k])
    assert a.meta["tuned_z"] == b.meta["tuned_z"]
    other = run_scenario(tiny(tmp_path, "seed=5"))
    assert other.results["tuning"].meta["initial_positions"] != a.meta["initial_positions"]


def test_tuned_gains_file_round_trips(tiny_run):
    tmp, outcome = tiny_run
    gains = load_gains_file(tmp / "gains.yaml")
    want = outcome.results["tuning"].meta["tuned_gains"]
    for k in ("q_p", "q_d", "r", "omega0"):
        np.testing.assert_array_equal(gains[k], want[k])
    text = (tmp / "gains.yaml").read_text()
    assert text.startswith("# seed 000 bat-tuned gains") and "bat seed 0" in text and "date " in text and "command:" in text


def test_gains_file_left_alone_and_said_so_when_the_gains_are_the_same(tmp_path):
    scenario = tiny(tmp_path)
    loop = scenario.loop
    with allow_external_writes():
        first = run_scenario(scenario)
    text = (tmp_path / "gains.yaml").read_text()
    assert first.results["tuning"].meta["gains_file_changed"] is True
    assert "tuned gains written to" in loop.tables(first)[-1]
    with allow_external_writes():
        second = run_scenario(tiny(tmp_path))
    assert second.results["tuning"].meta["gains_file_changed"] is False
    assert "left unchanged" in loop.tables(second)[-1]
    assert (tmp_path / "gains.yaml").read_text() == text  # header (date, command) not rewritten


def test_gains_output_not_written_unless_external_writes_are_allowed(tmp_path):
    """No run rewrites a tracked file unless asked (issue 9): without allow_external_writes the
    gains_output file is neither created nor changed, and the table says so."""
    outcome = run_scenario(tiny(tmp_path))
    assert not (tmp_path / "gains.yaml").exists()
    meta = outcome.results["tuning"].meta
    assert meta["gains_file"] is None and meta["gains_file_not_written"] == str(tmp_path / "gains.yaml")
    assert "NOT rewritten" in outcome.scenario.loop.tables(outcome)[-1]
    (tmp_path / "gains.yaml").write_text("sentinel")
    run_scenario(tiny(tmp_path))
    assert (tmp_path / "gains.yaml").read_text() == "sentinel"


def test_tuned_cost_not_above_hand_chosen_on_same_robots(tmp_path, tiny_run):
    """The hand-chosen cost is recomputed here from the comparison config's own controller section."""
    _, outcome = tiny_run
    scenario = tiny(tmp_path)
    base = load_base(scenario.config, scenario.file)
    hand = hand_chosen_gains(base, "proposed_hand")
    spec = base.config.controllers["proposed_hand"]
    np.testing.assert_array_equal(hand["q_p"], spec.lqr.q_p)
    np.testing.assert_array_equal(hand["omega0"], spec.observer.bandwidth)
    t = scenario.config.tuning
    problem = TuningProblem(base, "proposed_hand", t.robots_per_bat, t.kappa, t.effort_weights)
    tuned = np.array(outcome.results["tuning"].meta["tuned_z"])
    costs = problem.components(np.vstack([z_from_gains(**hand), tuned]), python_control=True)["cost"]
    assert costs[1] <= costs[0]
    assert outcome.metrics["hand.cost"][0] == pytest.approx(costs[0], rel=1e-12)
    assert outcome.metrics["tuned.cost"][0] == pytest.approx(costs[1], rel=1e-12)


def test_cli_writes_convergence_plot_and_gains_in_run_folder(tmp_path, capsys):
    from wheelsim.cli import main

    out = tmp_path / "run"
    args = ["run", str(CONFIG), "--check", "--out", str(out), "--set", f"tuning.gains_output={tmp_path / 'g.yaml'}"]
    for o in TINY:
        args += ["--set", o]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "87.03" in printed and "wall time" in printed
    assert (out / "figures" / "convergence.png").stat().st_size > 5000
    assert load_gains_file(out / "tuned_gains.yaml")["q_p"].shape == (3,)
    assert not (tmp_path / "g.yaml").exists()  # without --write-tuned the run folder only
