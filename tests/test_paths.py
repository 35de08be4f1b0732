"""Reference paths: analytic velocity against the numerical derivative of position; Line's profile."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.planning.paths import Circle, FigureEight, Line

H = 1e-6


def central_difference(path, t):
    return (path.position(t + H) - path.position(t - H)) / (2 * H)


def assert_velocity_is_derivative(path, t, atol):
    np.testing.assert_allclose(path.velocity(t), central_difference(path, t), rtol=0, atol=atol)


def test_line_without_acceleration_limit():
    path = Line((1.0, -1.0), (4.0, 3.0), speed=0.5)  # length 5, 10 s
    t = np.linspace(0.01, 9.99, 777)
    assert_velocity_is_derivative(path, t, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(path.velocity(t), axis=-1), 0.5, rtol=1e-12)
    # stops at the end, on the end
    t_after = np.array([10.0 + 1e-9, 11.0, 100.0])
    np.testing.assert_allclose(path.position(t_after), np.tile([4.0, 3.0], (3, 1)), atol=1e-12)
    np.testing.assert_array_equal(path.velocity(t_after), 0.0)
    assert_velocity_is_derivative(path, np.array([10.5, 50.0]), atol=1e-9)
    # before the start it waits at the start
    np.testing.assert_allclose(path.position(-1.0), [1.0, -1.0])
    np.testing.assert_array_equal(path.velocity(-1.0), 0.0)


def test_line_with_trapezoidal_profile():
    accel, speed = 0.2, 0.4
    path = Line((0.0, 0.0), (0.0, 3.0), speed=speed, acceleration=accel)
    t_ramp = speed / accel  # 2 s
    t_end = t_ramp + 3.0 / speed  # ramps of 2 s (0.4 m each) + 2.2 m cruise in 5.5 s = 9.5 s
    t = np.linspace(0.0, t_end + 2.0, 2001)
    # position is C^1: central differences agree everywhere to O(a H)
    assert_velocity_is_derivative(path, t, atol=2 * accel * H)
    sdot = np.linalg.norm(path.velocity(t), axis=-1)
    assert np.max(sdot) == pytest.approx(speed, rel=1e-12)
    assert np.max(np.abs(np.diff(sdot)) / np.diff(t)) <= accel * (1 + 1e-9)  # respects the acceleration
    # closed-form arc length at a few instants
    s = lambda tt: path.position(tt)[1]
    assert s(1.0) == pytest.approx(0.5 * accel * 1.0**2, rel=1e-12)
    assert s(5.0) == pytest.approx(0.5 * accel * t_ramp**2 + speed * (5.0 - t_ramp), rel=1e-12)
    assert s(t_end - 1.0) == pytest.approx(3.0 - 0.5 * accel * 1.0**2, rel=1e-12)
    # ends at end and stops
    np.testing.assert_allclose(path.position(t_end), [0.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(path.position(t_end + 5.0), [0.0, 3.0], atol=1e-12)
    assert np.all(path.velocity(np.array([t_end, t_end + 0.1, t_end + 5.0])) == 0.0)
    assert path.position(t_end - 0.01)[1] < 3.0


def test_line_triangular_profile_when_too_short():
    accel = 0.1
    path = Line((0.0, 0.0), (0.4, 0.0), speed=1.0, acceleration=accel)
    peak = np.sqrt(accel * 0.4)
    t_half = peak / accel
    assert np.linalg.norm(path.velocity(t_half)) == pytest.approx(peak, rel=1e-9)
    assert path.position(t_half)[0] == pytest.approx(0.2, rel=1e-12)
    np.testing.assert_allclose(path.position(2 * t_half), [0.4, 0.0], atol=1e-12)
    t = np.linspace(0.0, 2 * t_half + 1.0, 501)
    assert_velocity_is_derivative(path, t, atol=2 * accel * H)


def test_seed001_line():
    """The seed-001 reference: 2 m at 0.1 m/s with 0.05 m/s^2 ramps takes 2 + 20 = 22 s."""
    path = Line((0.1, 0.0), (2.1, 0.0), 0.1, 0.05)
    assert path.position(22.0)[0] == pytest.approx(2.1, abs=1e-12)
    assert path.position(21.9)[0] < 2.1
    assert path.velocity(10.0)[0] == pytest.approx(0.1)


@pytest.mark.parametrize("speed", [0.3, -0.2])
def test_circle(speed):
    path = Circle((1.0, -2.0), 0.8, speed, phase=0.3)
    t = np.linspace(0.0, 40.0, 999)
    assert_velocity_is_derivative(path, t, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(path.position(t) - [1.0, -2.0], axis=-1), 0.8, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(path.velocity(t), axis=-1), abs(speed), rtol=1e-12)
    np.testing.assert_allclose(path.position(0.0), [1.0 + 0.8 * np.cos(0.3), -2.0 + 0.8 * np.sin(0.3)])
    # sign of speed picks the direction: z of p x p' (about the centre) has the sign of speed
    rel = path.position(t) - [1.0, -2.0]
    vel = path.velocity(t)
    assert np.all(np.sign(rel[:, 0] * vel[:, 1] - rel[:, 1] * vel[:, 0]) == np.sign(speed))


def test_figure_eight():
    path = FigureEight((0.5, 0.5), amplitude=1.5, period=30.0)
    t = np.linspace(0.0, 60.0, 1201)
    assert_velocity_is_derivative(path, t, atol=1e-7)
    # periodic, passes through its centre twice per period, and closed-form extents
    np.testing.assert_allclose(path.position(t + 30.0), path.position(t), atol=1e-12)
    np.testing.assert_allclose(path.position(15.0), [0.5, 0.5], atol=1e-12)
    pos = path.position(t)
    assert np.max(pos[:, 0]) == pytest.approx(2.0, abs=1e-6)
    assert np.max(pos[:, 1]) == pytest.approx(0.5 + 0.75, abs=1e-4)


def test_shapes():
    path = Circle()
    assert path.position(1.0).shape == (2,)
    assert path.velocity(np.zeros((3, 4))).shape == (3, 4, 2)
    assert Line().position(np.zeros(5)).shape == (5, 2)
    assert FigureEight().velocity(np.zeros(7)).shape == (7, 2)


@pytest.mark.parametrize(
    "make",
    [lambda: Line(speed=0.0), lambda: Line(acceleration=0.0), lambda: Line((1, 1), (1, 1)),
     lambda: Circle(radius=0.0), lambda: FigureEight(amplitude=-1.0), lambda: FigureEight(period=0.0)],
)
def test_invalid_paths_raise(make):
    with pytest.raises(ValueError):
        make()
