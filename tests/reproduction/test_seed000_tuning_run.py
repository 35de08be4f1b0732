"""Seed 000 sec. 4: the bat tuning as shipped (30 bats x 60 iterations, nominal robot, 10 s at 1 kHz).

Asserts the config's expect: block (tuned against hand-chosen cost on held-out robots and noise) and that
the run is the one whose gains are committed in configs/tuned/seed000_gains.yaml. Wall time is not
asserted (it is reported). The gains are written to a temporary file, not over the committed one: a run
writes outside its run folder only when allowed (``--write-tuned``), so the fixture allows it.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS, failed_expectations, run_shipped

from wheelsim.experiments.seed000_target_tracking import load_gains_file
from wheelsim.scenario.runner import allow_external_writes

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def tuning(tmp_path_factory):
    out = tmp_path_factory.mktemp("bat") / "gains.yaml"
    with allow_external_writes():
        return out, run_shipped("seed000_bat_tuning", [f"tuning.gains_output={out}"])


def test_expectations_hold(tuning):
    _, outcome = tuning
    assert not failed_expectations(outcome, at_least=1)


def test_tuned_beats_hand_chosen_and_converges(tuning):
    _, outcome = tuning
    m = {k: float(v[0]) for k, v in outcome.metrics.items()}
    assert m["tuned.cost"] <= m["hand.cost"]
    assert m["tuning.evaluations"] == 30 * 61
    hist = outcome.results["tuning"]["best_cost"][0]
    assert np.all(np.diff(hist) <= 0) and hist[-1] == pytest.approx(m["tuning.best_cost"])


def test_committed_gains_are_this_run(tuning):
    path, _ = tuning
    committed = load_gains_file(CONFIGS / "tuned" / "seed000_gains.yaml")
    fresh = load_gains_file(path)
    for k in committed:
        np.testing.assert_allclose(fresh[k], committed[k], rtol=1e-12)
