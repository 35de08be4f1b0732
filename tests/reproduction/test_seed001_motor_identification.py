"""Seed 001 Tables 1 and 2 (secs. 2.1, 3.2, 3.3): motor identification, run from the shipped config.

Asserted: every ``expect:`` entry passes, and the patterns behind the numbers: one pair of effective
constants gives all four B of Table 1 (to 0.01 %, far inside the 0.5 % tolerance); the identified B
and J are flat over the PWM levels, as a linear motor must give, while the seed's are not; the
paper's Table 2 speeds are one gain times the voltage, ours a constant 0.7 % below it.
"""

from __future__ import annotations


import numpy as np
import pytest

from conftest import failed_expectations, metric, run_shipped

TABLE1 = ("pwm25", "pwm75", "pwm150", "pwm225")
TABLE2 = ("pwm25", "pwm75", "pwm100", "pwm200")


@pytest.fixture(scope="module")
def outcome():
    return run_shipped("seed001_motor_identification")


m = metric


def test_every_expectation_passes(outcome):
    assert not failed_expectations(outcome, at_least=19)


def test_one_constant_pair_reproduces_table1_B_far_inside_the_tolerance(outcome):
    from wheelsim.experiments.motor_identification_schema import SEED001_TABLE1

    for tag, row in zip(TABLE1, SEED001_TABLE1):
        assert m(outcome, f"table1.B.{tag}") == pytest.approx(row.viscous_friction, rel=1e-4)


def test_identified_coefficients_are_flat_over_the_levels(outcome):
    """The model is linear: every level gives the same B (and J) up to sensor noise; Table 1's B at PWM 25 is 38 % high."""
    loop = outcome.scenario.loop
    cfg = outcome.scenario.config
    bench = outcome.results["bench"]
    ident = loop.identify(cfg, bench)
    B = ident.viscous_friction
    assert np.std(B) / np.mean(B) < 0.01
    assert np.std(ident.inertia) / np.mean(ident.inertia) < 0.03
    assert m(outcome, "table1.B.pwm25") > 1.3 * m(outcome, "table1.B.pwm225")


def test_round_trip_run_down_times_are_the_implied_ones(outcome):
    implied = outcome.results["table1_run_down"].meta["implied_run_down_time"]
    for tag, t_m in zip(TABLE1[1:], implied[1:]):
        assert m(outcome, f"table1.run_down_time.{tag}") == pytest.approx(t_m, rel=0.03)


def test_table2_is_one_gain_and_ours_is_a_constant_fraction_below(outcome):
    from wheelsim.experiments.motor_identification_schema import SEED001_TABLE2

    ratios = np.array([m(outcome, f"table2.speed.{tag}") / row.simulated_speed for tag, row in zip(TABLE2, SEED001_TABLE2)])
    gains = np.array([row.simulated_speed / row.voltage for row in SEED001_TABLE2])
    assert np.ptp(gains) / gains.mean() < 1e-3  # the paper's simulated column is w = 1.8827 V to its rounding
    assert np.ptp(ratios) < 1e-3  # ours sits a constant factor below ...
    assert ratios.mean() == pytest.approx(m(outcome, "table2.dc_gain") / m(outcome, "table2.paper_dc_gain"), rel=1e-3)
    assert 0.99 < ratios.mean() < 0.995  # ... of about 0.7 %


# The seed's printed percentages against its own printed columns: no model output, so these are not
# expect: rows (issue 9 audit: no model or config could fail them); they pin our reading of the columns.
SENSOR_PCT = {"pwm25": (-23.24, 0.01), "pwm75": (1.08, 0.01), "pwm150": (3.40, 0.02), "pwm225": (3.51, 0.01)}
PAPER_PCT = {"pwm25": 39.14, "pwm75": 2.86, "pwm100": 0.30, "pwm200": 1.29}


def test_the_seeds_percentages_follow_from_its_own_columns(outcome):
    for tag, (printed, tol) in SENSOR_PCT.items():  # 100 (tacho - sensor) / tacho; pwm150 printed 3.40 for 3.415
        assert m(outcome, f"table1.sensor_error_pct.{tag}") == pytest.approx(printed, abs=tol)
    for tag, value in PAPER_PCT.items():  # 100 (sim - measured) / measured; printed signs are the seed's slips
        assert m(outcome, f"table2.paper_error_pct.{tag}") == pytest.approx(value, abs=0.01)
    assert m(outcome, "table1.run_down_pulses.pwm25") < 10  # why J at PWM 25 is not identifiable
