"""Progress: lines when not a terminal, a bar on one, nothing when off; shown progress changes no bit."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from wheelsim import progress
from wheelsim.scenario import load_scenario, run_scenario

ROOT = Path(__file__).resolve().parents[1]
MC = ROOT / "configs" / "seed001_monte_carlo.yaml"


def test_lines_mode_prints_plain_lines_with_rate_and_time_left():
    stream = io.StringIO()
    reporter = progress.Reporter("lines", stream=stream, interval=0.0)
    with progress.use(reporter):
        with progress.task("tuning", total=4, unit="generation") as t:
            for _ in range(4):
                t.update()
    lines = stream.getvalue().splitlines()
    assert lines and all("\r" not in line for line in lines)
    assert "tuning: 1/4 generation" in lines[0] and "left" in lines[0]
    assert lines[-1].startswith("tuning: 4/4 generations in")


def test_auto_is_lines_off_a_terminal_and_off_is_silent():
    stream = io.StringIO()
    assert progress.Reporter("auto", stream=stream).mode == "lines"
    with progress.use(progress.Reporter("off", stream=stream)):
        with progress.task("x", total=3) as t:
            t.update(3)
    assert stream.getvalue() == ""
    with progress.task("no reporter", total=2) as t:  # a library caller: nothing shown, nothing fails
        t.update(2)


def test_bar_mode_draws_a_tqdm_bar_with_rate():
    stream = io.StringIO()
    with progress.use(progress.Reporter("bar", stream=stream)):
        with progress.task("sweep", total=5, unit="point") as t:
            t.update(5)
    out = stream.getvalue()
    assert "sweep" in out and "5/5" in out and "point/s" in out


def test_a_finished_simulation_advances_the_task_counting_simulations():
    stream = io.StringIO()
    reporter = progress.Reporter("lines", stream=stream, interval=3600.0)
    with progress.use(reporter):
        with progress.task("scenario", unit="simulation", counts_simulations=True) as outer:
            with progress.simulation(batch=4, n_steps=10) as sim:
                sim.update(40)
            assert outer.n == 1


def test_shown_progress_changes_no_bit_of_a_monte_carlo_batch():
    # with a reporter the fused loop runs in ~20 chunks of runs instead of one call
    scenario = load_scenario(MC, ["monte_carlo.runs=40", "cases.line.duration=2.0"])
    plain = run_scenario(scenario)
    with progress.use(progress.Reporter("lines", stream=io.StringIO(), interval=3600.0)):
        shown = run_scenario(scenario)
    for case in plain.results:
        assert plain.results[case].equals(shown.results[case])
    for name in plain.metrics:
        np.testing.assert_array_equal(plain.metrics[name], shown.metrics[name])
