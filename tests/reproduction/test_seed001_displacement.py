"""Seed 001 Table 3 (sec. 3.5): the displacement tests, run from the shipped config.

Asserted: every ``expect:`` entry passes, and the patterns the model gives for reasons that can be
written down: the odometry's x monitoring error is the slip it cannot see, s/(1 - s); the lateral
drift under the controller is the curvature it cannot see, kappa L^2 / 2; the seed's column without
controller is half its manual column while ours is about one.
"""

from __future__ import annotations


import numpy as np
import pytest

from conftest import failed_expectations, metric, run_shipped
from wheelsim.experiments.displacement_report import SEED001_TABLE3

TESTS = ("test1", "test2", "test3", "test4")


@pytest.fixture(scope="module")
def outcome():
    return run_shipped("seed001_displacement_tests")


m = metric


def test_every_expectation_passes(outcome):
    assert not failed_expectations(outcome, at_least=15)


@pytest.mark.parametrize("test", TESTS)
def test_lidar_x_within_two_percent(outcome, test):
    assert m(outcome, f"{test}.lidar.monitoring_error_x") <= 2.0
    # the circle-centre correction only removes the line-of-sight offset: it does not do worse
    assert m(outcome, f"{test}.lidar_centre.monitoring_error_x") < m(outcome, f"{test}.lidar.monitoring_error_x")


@pytest.mark.parametrize("test", TESTS[:3])
def test_controller_x_errors_within_two_percent(outcome, test):
    assert m(outcome, f"{test}.with_controller.tracking_error_x") <= 2.0
    assert m(outcome, f"{test}.with_controller.monitoring_error_x") <= 2.0


@pytest.mark.parametrize("test", TESTS[:3])
def test_odometry_x_error_is_the_unseen_slip(outcome, test):
    """Hall counts follow the wheels: odometry over-reads the ground by 1/(1 - s_mean) on a straight line."""
    robot = outcome.scenario.config.robot
    s = 0.5 * (robot.slip_right + robot.slip_left)
    expected = 100 * s / (1 - s)
    # the manual value is rounded to the tape's resolution
    tol = 0.05 + 100 * outcome.scenario.config.monitoring.tape_resolution / m(outcome, f"{test}.intended.x")
    for mode in ("with_controller", "open_loop"):
        assert m(outcome, f"{test}.{mode}.monitoring_error_x") == pytest.approx(expected, abs=tol)
        assert m(outcome, f"{test}.{mode}.x") > m(outcome, f"{test}.{'open_loop.truth' if mode == 'open_loop' else 'truth'}.x")


@pytest.mark.parametrize("test", TESTS[:3])
def test_lateral_drift_under_the_controller_is_the_unseen_curvature(outcome, test):
    """The odometry assumes equal rolling radii; the true ones (1 - s_i) r_i differ, so the robot the
    controller keeps on the line (in odometry) really follows curvature kappa = d_rho / (rho d):
    y(L) = kappa L^2 / 2."""
    robot = outcome.scenario.config.robot
    rho_r = (1 - robot.slip_right) * robot.wheel_radius_right
    rho_l = (1 - robot.slip_left) * robot.wheel_radius_left
    kappa = (rho_r - rho_l) / (0.5 * (rho_r + rho_l) * robot.track)
    L = m(outcome, f"{test}.intended.x")
    assert m(outcome, f"{test}.truth.y") == pytest.approx(kappa * L**2 / 2, rel=0.1)
    assert abs(m(outcome, f"{test}.with_controller.y")) < 0.005  # the odometry sees itself on the line


def test_seed_column_without_controller_is_half_the_manual_one_ours_is_one(outcome):
    seed_ratio = [SEED001_TABLE3[t]["open_loop"][0] / SEED001_TABLE3[t]["manual"][0] for t in TESTS[:3]]
    np.testing.assert_allclose(seed_ratio, 0.5, atol=0.006)
    for t in TESTS:
        assert m(outcome, f"{t}.open_loop.ratio_x") == pytest.approx(1.0, abs=0.03)
        assert m(outcome, f"{t}.open_loop.monitoring_error_x") < 5.0


def test_test4_never_reaches_its_speed(outcome):
    """0.3333 m/s over 1.456 m with 0.05 m/s^2 ramps is a triangle that peaks at sqrt(a L) = 0.27 m/s."""
    peak = np.sqrt(0.05 * np.hypot(1.4, 0.4))
    assert m(outcome, "test4.truth.speed") < peak + 0.01
    assert m(outcome, "test4.with_controller.tracking_error_speed") > 100 * (1 - (peak + 0.01) / 0.3333)


def test_tables_print_the_seed_layout(outcome):
    text = "\n".join(outcome.scenario.loop.tables(outcome))
    for word in ("Manual verification", "Without trajectory controller", "With trajectory controller", "LIDAR sensor",
                 "TEST1 Displacement in X", "TEST4 Linear speed", "monitoring x [%]", "tracking x [%]"):
        assert word in text


def test_same_seed_same_numbers(outcome):
    again = run_shipped("seed001_displacement_tests")
    for name, values in outcome.metrics.items():
        np.testing.assert_array_equal(values, again.metrics[name], err_msg=name)
