"""The seed 000 moving target: through its ten waypoints, C^2-periodic, analytic derivatives."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.planning.targets import SEED000_START_POSE, WaypointTarget, ten_targets


def test_passes_through_the_ten_targets_at_their_visit_times():
    target = ten_targets()
    assert target.count == 10 and target.lap_time == pytest.approx(20.0)
    np.testing.assert_allclose(target.position(target.visit_times), np.asarray(target.waypoints), atol=1e-12)
    # the zig-zag: even waypoints at radius 1, odd ones at 0.8, ten equal angles, first at the robot's start
    rho = np.linalg.norm(np.asarray(target.waypoints), axis=1)
    np.testing.assert_allclose(rho, [1.0, 0.8] * 5, atol=1e-12)
    np.testing.assert_allclose(target.position(0.0), SEED000_START_POSE[:2], atol=1e-12)
    np.testing.assert_allclose(target.position(target.lap_time), SEED000_START_POSE[:2], atol=1e-12)


def test_velocity_and_acceleration_are_the_numerical_derivatives():
    target = ten_targets(leg_time=1.7, center=(0.3, -0.2))
    t = np.linspace(-3.0, 40.0, 997)
    h = 1e-5
    dp = (target.position(t + h) - target.position(t - h)) / (2 * h)
    dv = (target.velocity(t + h) - target.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(target.velocity(t), dp, atol=1e-8)
    np.testing.assert_allclose(target.acceleration(t), dv, atol=1e-7)


def test_periodic_and_c2_across_the_lap_and_at_the_knots():
    target = ten_targets()
    T = target.lap_time
    for f in (target.position, target.velocity, target.acceleration):
        np.testing.assert_allclose(f(T - 1e-9), f(1e-9), atol=1e-7)
        np.testing.assert_allclose(f(3.3 + 2 * T), f(3.3), atol=1e-12)
    knots = target.visit_times[1:]
    eps = 1e-9
    np.testing.assert_allclose(target.acceleration(knots - eps), target.acceleration(knots + eps), atol=1e-6)


def test_speed_stays_moderate_for_the_reference_robot():
    lo, hi = ten_targets().speed_range()
    assert 0.15 < lo < hi < 0.5  # the reference robot's no-load rim speed is 1.65 m/s
    assert ten_targets().peak_distance() == pytest.approx(1.0, abs=1e-3)


def test_rejects_bad_geometry():
    with pytest.raises(ValueError, match="even"):
        ten_targets(count=9)
    with pytest.raises(ValueError, match="zigzag"):
        ten_targets(zigzag=1.5)
    with pytest.raises(ValueError, match="differ"):
        WaypointTarget(((0.0, 0.0), (0.0, 0.0), (1.0, 1.0)))
    with pytest.raises(ValueError, match="shape"):
        WaypointTarget(((0.0, 0.0), (1.0, 0.0)))
    with pytest.raises(ValueError, match="leg_time"):
        WaypointTarget(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0)), leg_time=0.0)
