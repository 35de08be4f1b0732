"""Seed 001 sec. 3.4, Figs. 6-7: scalar Kalman filter vs first-order filter on current and speed.

Runs the shipped config and asserts its expect: block, then the patterns behind it: the
steady-state winner is the filter with the smaller steady-state gain (closed form), the lags are
the filters' mean delays, sigma_R^2 is computed from the design tests, and the current ordering
in steady state flips at a 10 ms sample period, which is the assumption the seed's result rests on.
"""

from __future__ import annotations


import numpy as np
import pytest

from conftest import failed_expectations, run_shipped

from wheelsim.scenario import run_scenario



@pytest.fixture(scope="module")
def outcome():
    return run_shipped("seed001_signal_filtering")


def test_every_expectation_holds(outcome):
    assert not failed_expectations(outcome, at_least=8)


def test_steady_state_winner_is_the_filter_with_the_smaller_gain(outcome):
    m = outcome.metrics
    for signal in ("current", "speed"):
        kalman_smoother = m[f"{signal}.kf_steady_gain"][0] < m[f"{signal}.lowpass_gain"][0]
        ratio = m[f"{signal}.steady_kf_rmse_over_lowpass_rmse"]
        assert np.all(ratio < 1) if kalman_smoother else np.all(ratio > 1), signal
    # with the seed's sigma_Q^2 = 0.05 the current filter smooths more; the ML speed filter less
    assert m["current.kf_steady_gain"][0] < m["current.lowpass_gain"][0]
    assert m["speed.kf_steady_gain"][0] > m["speed.lowpass_gain"][0]


def test_lags_are_the_filters_mean_delays(outcome):
    """On the speed ramp the lag added to the raw signal is (1 - g) / g * T_s for gain g."""
    m = outcome.metrics
    ts = outcome.scenario.config.sampling.period
    alpha = m["speed.lowpass_gain"][0]
    assert alpha == pytest.approx(1 - np.exp(-ts / 0.0674), rel=1e-12)
    added = m["speed.lowpass_lag"] - m["speed.raw_lag"]
    assert np.mean(added) == pytest.approx((1 - alpha) / alpha * ts, abs=2e-3)
    k = m["speed.kf_steady_gain"][0]
    assert np.mean(m["speed.kf_lag"] - m["speed.raw_lag"]) == pytest.approx((1 - k) / k * ts, abs=2e-3)
    # the raw encoder speed averages over the past window: about half a sample late
    assert np.mean(m["speed.raw_lag"]) == pytest.approx(ts / 2, abs=5e-3)
    # on the current step the first-order filter trails by its mean delay, the Kalman filter (K_1 ~ 1) hardly
    assert np.mean(m["current.lowpass_lag"]) == pytest.approx((1 - alpha) / alpha * ts, abs=0.012)
    assert abs(np.mean(m["current.kf_lag"])) < 0.012


def test_measurement_variance_is_the_largest_steady_variance_of_the_design_tests(outcome):
    design = outcome.results["filtering"].meta["design"]
    cfg = outcome.scenario.config
    for signal in ("current", "speed"):
        tests = design[signal]["test_variances"]
        assert len(tests) == cfg.design.tests
        assert design[signal]["measurement_variance"] == max(tests)
        assert outcome.metrics[f"{signal}.measurement_variance"][0] == max(tests)
    # current: ripple A^2/2 + noise sigma^2 + quantisation Delta^2/12 on average (0.563 A^2); the
    # 80-sample window catches a part of the aliased ripple's beat, so tests spread around it
    expected = 1.0**2 / 2 + 0.25**2 + (5 / 1024 / 0.066) ** 2 / 12
    assert 0.5 * expected < np.mean(design["current"]["test_variances"]) < 1.5 * expected
    other = run_shipped("seed001_signal_filtering", ["seed=2", "monte_carlo.runs=2"])
    assert other.results["filtering"].meta["design"]["current"]["measurement_variance"] != design["current"]["measurement_variance"]
    # the seed's sigma_Q^2 is used for current; speed takes the maximum-likelihood value
    assert outcome.metrics["current.process_variance"][0] == 0.05
    assert design["speed"]["process_variance_source"] == "max_likelihood"


def test_kalman_learns_fast_with_p0_100(outcome):
    res = outcome.results["filtering"]
    raw, kf = res["current_measured"][..., 0], res["current_kalman"][..., 0]
    r = outcome.metrics["current.measurement_variance"][0]
    k1 = (100 + 0.05) / (100 + 0.05 + r)
    assert k1 > 0.99
    np.testing.assert_allclose(kf[:, 0], k1 * raw[:, 0], rtol=1e-12)
    lowpass = res["current_lowpass"][..., 0]
    assert np.all(np.abs(kf[:, 0] - res["current_measured_true"][:, 0, 0]) < np.abs(lowpass[:, 0] - res["current_measured_true"][:, 0, 0]))


def test_one_run_alone_equals_its_row_of_the_batch(outcome):
    scenario = outcome.scenario
    alone = run_scenario(scenario, run_indices=[5])
    assert alone.results["filtering"].equals(outcome.results["filtering"].select(5))
    for name, values in alone.metrics.items():
        assert values[0] == outcome.metrics[name][5], name


def test_current_ordering_in_steady_state_flips_at_10_ms():
    """At T_s = 10 ms alpha = 0.138 < K_inf: the first-order filter wins in steady state.

    The seed's steady-state result on current therefore needs sigma_R^2 > sigma_Q^2 (1 - alpha) / alpha^2
    (2.3 A^2 at 10 ms, 0.087 A^2 at 50 ms). Over the whole record the Kalman filter still wins
    through its fast start.
    """
    out = run_shipped("seed001_signal_filtering", ["sampling.period=0.01", "monte_carlo.runs=8"])
    m = out.metrics
    q, r, alpha = 0.05, m["current.measurement_variance"][0], m["current.lowpass_gain"][0]
    assert alpha == pytest.approx(1 - np.exp(-0.01 / 0.0674))
    assert r < q * (1 - alpha) / alpha**2
    assert m["current.kf_steady_gain"][0] > alpha
    assert np.all(m["current.steady_kf_rmse_over_lowpass_rmse"] > 1)
    assert np.mean(m["current.kf_rmse_over_lowpass_rmse"]) < 1
    assert out.metrics["current.ripple_alias_predicted"][0] == pytest.approx(9.804, abs=1e-3)
