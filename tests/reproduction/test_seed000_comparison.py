"""Seed 000 sec. 4: Fig. 5 / Tables 1-2 (three controllers on one 50-robot Monte Carlo batch) and
Figs. 1-4, 6 (the proposed controller with and without uncertainty).

The seed's numbers are not reproducible (it defines neither the metrics nor the path); what is
asserted is the shipped configs' expect: blocks (the ordering of the controllers and bounds of ours),
and the facts the comparison rests on: every controller saw the same robots and the same noise, the
LKF has the LESO's LQR, and the ablations place the difference where the config's notes say.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import failed_expectations, run_shipped

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def comparison():
    return run_shipped("seed000_comparison")


def test_every_comparison_expectation_holds(comparison):
    assert not failed_expectations(comparison, at_least=5)


def test_ordering_of_mean_tracking_rmse(comparison):
    m = comparison.metrics
    mean = {c: float(np.mean(m[f"{c}.tracking_rmse"])) for c in ("proposed", "leso", "lkf")}
    assert mean["proposed"] < mean["leso"] < mean["lkf"], mean
    assert len(m["proposed.tracking_rmse"]) == 50


def test_same_robots_same_noise_same_lqr(comparison):
    res = comparison.results
    cases = list(res)
    noise0 = res[cases[0]]["pose_measured"] - res[cases[0]]["state"][..., 0:3]
    for c in cases[1:]:
        np.testing.assert_allclose(res[c]["pose_measured"] - res[c]["state"][..., 0:3], noise0, atol=1e-14)
        np.testing.assert_array_equal(res[c]["target_measured"] - res[c]["target_position"], res[cases[0]]["target_measured"] - res[cases[0]]["target_position"])
    assert res["lkf_textbook"].meta["kp"] == res["leso_textbook"].meta["kp"]
    assert res["lkf_textbook"].meta["kd"] == res["leso_textbook"].meta["kd"]


def test_tuned_cases_are_the_front_points_and_tuning_matters_more_than_the_order(comparison):
    """The five tuned cases are the fronts' points at the reference lambda, which the run takes from
    the cases instead of simulating them twice: here the batched front evaluation recomputes those
    points (python-control's LQR, the same robots and noise) and must give the cases' numbers. And
    tuning the LESO moves its RMSE far more (textbook 3.7 mm -> tuned 2.5 mm) than changing the
    order does (2.5 -> 2.46)."""
    from wheelsim.experiments.seed000_fronts import evaluate_fronts, weight_tag

    m = comparison.metrics
    f = comparison.scenario.config.fronts
    store = comparison.results["proposed"].meta["fronts_store"]
    known = {(k, w): (1e3 * m[f"front_{k}_{weight_tag(w)}.tracking_rmse"], m[f"front_{k}_{weight_tag(w)}.mean_power"])
             for k in f.methods for w in f.power_weights if w != f.reference_power_weight}
    ev = evaluate_fronts(comparison.scenario, store, comparison.run_indices, comparison.seed, known)
    iw = f.power_weights.index(f.reference_power_weight)
    for method in f.methods:
        np.testing.assert_allclose(ev[method]["rmse_mm"][iw], 1e3 * m[f"{method}.tracking_rmse"], rtol=1e-9)
        np.testing.assert_allclose(ev[method]["power_w"][iw], m[f"{method}.mean_power"], rtol=1e-9)
    leso, gpi, textbook = (float(np.mean(m[f"{c}.tracking_rmse"])) for c in ("leso", "proposed", "leso_textbook"))
    assert textbook / leso > 1.3 > 1.05 > leso / gpi


def test_figures_config_expectations_hold():
    outcome = run_shipped("seed000_target_tracking")
    assert not failed_expectations(outcome, at_least=6)
    m = outcome.metrics
    # no uncertainty: the exact-measurement reference is the filter's lag only
    assert np.mean(m["nominal.target_estimate_rmse"]) < np.mean(m["both.target_estimate_rmse"])
    # the true lumped disturbance of Fig. 6 is in the result, beside the observer's estimate
    res = outcome.results["both"]
    assert res["lumped_disturbance"].shape == res["eso_disturbance"].shape
