"""Seed 001 secs. 2.3-2.4: PI speed loop by direct synthesis, run from the shipped config.

Asserted: every ``expect:`` entry passes, and the patterns of the design: the identified plant's T
is the PI's T_I; the voltage at a step is K_p R, so its ratio to the final voltage is T/T_c when
not clipped; the closed loop slows with T_c; the ramp lowers the peak only where T_c < T.
"""

from __future__ import annotations


import numpy as np
import pytest

from conftest import failed_expectations, metric, run_shipped



@pytest.fixture(scope="module")
def outcome():
    return run_shipped("seed001_speed_loop_tuning")


m = metric


def test_every_expectation_passes(outcome):
    assert not failed_expectations(outcome, at_least=15)


def test_gains_follow_direct_synthesis_of_the_identified_plant(outcome):
    k, T = m(outcome, "design.dc_gain"), m(outcome, "design.time_constant_plant")
    for tc in (100, 300, 1000):
        assert m(outcome, f"tc{tc}ms_step.kp") == pytest.approx(T / (k * tc / 1000), rel=1e-12)
        assert m(outcome, f"tc{tc}ms_step.ti") == pytest.approx(T, rel=1e-12)


def test_unclipped_voltage_overshoot_is_T_over_Tc(outcome):
    """V at the step / final V = (T/T_c)(1 + T_s/T): K_p R against R/k (the final value has quantisation chatter)."""
    T = m(outcome, "design.time_constant_plant")
    Ts = outcome.scenario.config.controller.period
    ratio = m(outcome, "tc300ms_step.step_voltage") / m(outcome, "tc300ms_step.final_voltage")
    assert ratio == pytest.approx(T / 0.3 * (1 + Ts / T), rel=0.02)
    # the 0.1 s design would need 6.2 times the final voltage: it is clipped at the limit
    limit = float(outcome.scenario.config.motor.voltage_limit)
    assert m(outcome, "tc100ms_step.peak_voltage") == pytest.approx(limit, rel=1e-12)


def test_slower_design_is_slower_and_ramp_helps_only_below_T(outcome):
    rise = [m(outcome, f"tc{tc}ms_step.rise_time") for tc in (100, 300, 1000)]
    assert rise == sorted(rise)
    ratios = [m(outcome, f"tc{tc}ms.peak_voltage_ramp_to_step") for tc in (100, 300, 1000)]
    assert ratios[1] < ratios[2] and ratios[0] < ratios[2]
    assert np.isclose(ratios[2], 1.0, atol=0.05)
