"""Simulated LIDAR: ray casting against closed forms, noise statistics, segmentation, tracks of known motions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wheelsim.errors import ModelError
from wheelsim.experiments.displacement_monitoring import interpolate_poses, lidar_track
from wheelsim.sensors.lidar import (
    CircleTarget,
    LidarScanner,
    PlateTarget,
    Room,
    circle_centre_from_mean,
    ray_circle_ranges,
    ray_segment_ranges,
    segment_target,
    track_velocity,
    window_mean,
    windowed_speed,
)
from wheelsim.sim import run_generators

DEG = np.pi / 180


def test_range_to_a_wall_at_a_known_angle():
    """Wall x = 2 seen from the origin: range 2 / cos(phi), a miss beyond the wall's ends."""
    angles = np.linspace(-80, 80, 161) * DEG
    t = ray_segment_ranges((0.0, 0.0), angles, np.array([[2.0, -5.0]]), np.array([[2.0, 5.0]]))[0]
    inside = np.abs(np.tan(angles)) * 2.0 <= 5.0
    np.testing.assert_allclose(t[inside], 2.0 / np.cos(angles[inside]), rtol=1e-12)
    assert np.all(np.isinf(t[~inside]))
    # pointing away from the wall: no hit
    assert np.isinf(ray_segment_ranges((0.0, 0.0), [np.pi], [[2.0, -5.0]], [[2.0, 5.0]])).all()


@settings(max_examples=100, deadline=None)
@given(st.floats(0.2, 4.8), st.floats(0.2, 3.8), st.floats(-np.pi, np.pi))
def test_range_inside_a_rectangular_room_matches_the_slab_formula(ox, oy, phi):
    """From inside [0, 5] x [0, 4] the ray leaves through the nearest of the four wall lines."""
    room = Room(0.0, 0.0, 5.0, 4.0)
    a, b = room.segments()
    t = ray_segment_ranges((ox, oy), [phi], a, b).min(axis=0)[0]
    c, s = np.cos(phi), np.sin(phi)
    candidates = []
    if abs(c) > 1e-12:
        candidates.append(((5.0 if c > 0 else 0.0) - ox) / c)
    if abs(s) > 1e-12:
        candidates.append(((4.0 if s > 0 else 0.0) - oy) / s)
    assert t == pytest.approx(min(candidates), rel=1e-9)


def test_range_to_a_circle_closed_form():
    """Circle of radius R at distance D on the x axis: t = D cos a - sqrt(R^2 - D^2 sin^2 a)."""
    D, R = 3.0, 0.1
    angles = np.linspace(-3, 3, 601) * DEG
    t = ray_circle_ranges((0.0, 0.0), angles, np.array([D, 0.0]), R)
    hit = np.abs(D * np.sin(angles)) <= R
    expect = D * np.cos(angles[hit]) - np.sqrt(R**2 - (D * np.sin(angles[hit])) ** 2)
    np.testing.assert_allclose(t[hit], expect, rtol=1e-12)
    assert np.all(np.isinf(t[~hit]))
    assert t[300] == pytest.approx(D - R)
    # every hit point lies on the circle
    pts = np.stack([t[hit] * np.cos(angles[hit]), t[hit] * np.sin(angles[hit])], -1)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - D, pts[:, 1]), R, rtol=1e-9)
    # a circle behind the scanner is not seen
    assert np.all(np.isinf(ray_circle_ranges((0.0, 0.0), angles, np.array([-D, 0.0]), R)))


def test_plate_target_range_and_occlusion_of_the_wall():
    """A plate 1 m ahead, facing the scanner: beams through it read 1 / cos(phi), the others the wall."""
    scanner = LidarScanner(position=(0.0, 0.0), heading=0.0, field_of_view=40 * DEG, angular_resolution=1 * DEG,
                           range_noise_std=0.0, range_resolution=0.0)
    room = Room(-1.0, -3.0, 3.0, 3.0)
    plate = PlateTarget(width=0.4, angle=np.pi / 2)  # across the robot's heading
    r = scanner.ideal_ranges(room, plate, np.array([1.0, 0.0, 0.0]))
    on_plate = np.abs(np.tan(scanner.angles)) <= 0.2
    np.testing.assert_allclose(r[on_plate], 1.0 / np.cos(scanner.angles[on_plate]), rtol=1e-12)
    np.testing.assert_allclose(r[~on_plate], 3.0 / np.cos(scanner.angles[~on_plate]), rtol=1e-12)


def test_no_echo_reports_max_range():
    scanner = LidarScanner(position=(0.0, 0.0), heading=0.0, max_range=2.0, range_noise_std=0.01)
    room = Room(-1.0, -1.0, 5.0, 1.0)
    ideal = scanner.ideal_ranges(room)
    assert ideal.max() == 2.0 and ideal.min() == pytest.approx(1.0)
    meas = scanner.measure(np.tile(ideal, (2, 1)), run_generators(0, [0, 1], "lidar"))
    np.testing.assert_array_equal(meas[:, ideal == 2.0], 2.0)


def test_range_noise_has_the_stated_statistics_and_resolution():
    sigma = 0.01
    scanner = LidarScanner(range_noise_std=sigma, range_resolution=0.001)
    ideal = np.full((1, 2000, scanner.n_beams), 2.5)
    meas = scanner.measure(ideal, run_generators(3, [0], "lidar"))
    err = (meas - ideal).ravel()
    n = err.size
    assert abs(err.mean()) < 4 * sigma / np.sqrt(n)
    # sample variance of n normals: relative standard error sqrt(2 / n); quantisation adds 1 mm^2 / 12
    var = sigma**2 + 0.001**2 / 12
    assert abs(err.var() / var - 1) < 5 * np.sqrt(2 / n)
    np.testing.assert_allclose(meas * 1000, np.round(meas * 1000), atol=1e-6)


def test_each_run_draws_its_own_noise_whatever_the_batch():
    scanner = LidarScanner()
    ideal = np.full((3, 5, scanner.n_beams), 2.0)
    batch = scanner.measure(ideal, run_generators(7, [0, 1, 2], "lidar"))
    alone = scanner.measure(ideal[1:2], run_generators(7, [1], "lidar"))
    np.testing.assert_array_equal(batch[1], alone[0])
    assert not np.array_equal(batch[0], batch[1])


def test_scanner_geometry_of_the_lms291_settings():
    half_deg = LidarScanner(angular_resolution=0.5 * DEG)
    one_deg = LidarScanner(angular_resolution=1 * DEG)
    assert half_deg.n_beams == 361 and one_deg.n_beams == 181
    np.testing.assert_allclose(half_deg.angles[[0, 180, 360]], [0.0, np.pi / 2, np.pi], atol=1e-12)
    with pytest.raises(ModelError):
        LidarScanner(angular_resolution=0.7 * DEG)
    with pytest.raises(ModelError):
        LidarScanner(range_noise_std=-1.0)
    with pytest.raises(ModelError):
        CircleTarget(radius=0.0)


def test_mean_point_of_a_cylinder_lies_pi_r_over_4_in_front_of_its_axis():
    """Dense beams, no noise: the hit points' mean is pi R / 4 nearer than the axis along the line of sight.

    The formula is the far-field limit; at distance D the visible arc and the angular spacing of the
    beams change it by a relative O(R / D), here 0.8 % of 39 mm.
    """
    R, centre = 0.05, np.array([1.0, 6.0])
    scanner = LidarScanner(position=(0.0, 0.0), heading=np.pi / 2, angular_resolution=0.005 * DEG, max_range=20.0,
                           range_noise_std=0.0, range_resolution=0.0)
    room = Room(-10.0, -1.0, 10.0, 15.0)
    background = scanner.ideal_ranges(room)
    ranges = scanner.ideal_ranges(room, CircleTarget(R), np.array([[centre[0], centre[1], 0.0]]))
    fix, n = segment_target(scanner, ranges, background)
    assert n[0] > 50
    los = centre / np.linalg.norm(centre)
    tol = np.pi * R / 4 * (R / np.linalg.norm(centre))
    np.testing.assert_allclose(fix[0], centre - np.pi * R / 4 * los, atol=tol)
    np.testing.assert_allclose(circle_centre_from_mean(fix, scanner.position, R)[0], centre, atol=tol)
    # and it is not the centre itself
    assert np.linalg.norm(fix[0] - centre) > 0.9 * np.pi * R / 4


def test_segmentation_keeps_the_largest_cluster_and_ignores_the_background():
    scanner = LidarScanner(position=(2.0, 0.2), range_noise_std=0.0, range_resolution=0.0)
    room = Room(0.0, 0.0, 4.0, 4.0)
    background = scanner.ideal_ranges(room)
    small = CircleTarget(0.02).ranges(scanner.position, scanner.angles, np.array([1.0, 2.0, 0.0]))
    big = CircleTarget(0.08).ranges(scanner.position, scanner.angles, np.array([3.0, 2.5, 0.0]))
    ranges = np.minimum(background, np.minimum(small, big))
    fix, n = segment_target(scanner, ranges[None], background)
    assert np.linalg.norm(fix[0] - [3.0, 2.5]) < 0.08  # the big one wins
    _, none = segment_target(scanner, background[None], background)
    assert none[0] == 0
    fix_none, _ = segment_target(scanner, background[None], background)
    assert np.all(np.isnan(fix_none))


def test_noisy_fixes_of_a_still_target_average_to_its_centre_within_the_noise():
    """Static target, sigma = 1 cm, 0.5 deg beams, 400 scans: the corrected centre is found to a few mm.

    What remains is the beam-sampling bias of a 6 cm cylinder seen by ~3 beams, bounded by half the
    beam spacing (2.2 m x 0.5 deg / 2 = 9.6 mm); the noise of the mean is ~0.3 mm.
    """
    scanner = LidarScanner(position=(2.3, 0.3))
    room = Room()
    target = CircleTarget(0.03)
    poses = np.tile([2.0, 2.5, 0.0], (1, 400, 1))
    times = np.arange(400) * scanner.scan_period
    data = lidar_track(scanner, room, target, times, poses, run_generators(0, [0], "lidar"), 50, 0.1, 1, 0.1)
    centre = circle_centre_from_mean(window_mean(times, data["fix"], 0.0, times[-1]), scanner.position, 0.03)[0]
    spacing = np.hypot(2.0 - 2.3, 2.5 - 0.3) * scanner.angular_resolution
    assert np.linalg.norm(centre - [2.0, 2.5]) < spacing / 2
    assert np.all(data["n_points"] >= 2)


def test_lidar_displacement_and_speed_of_a_known_straight_line_motion():
    """Rest 1 s, 2 m along x at 0.2 m/s, rest 1 s: displacement from the rest windows, speed from the fit."""
    scanner = LidarScanner(position=(2.0, 0.3))
    room = Room()
    times_rec = np.arange(0.0, 12.0 + 1e-9, 0.01)
    x = 1.0 + np.clip(0.2 * (times_rec - 1.0), 0.0, 2.0)
    poses = np.stack([x, np.full_like(x, 2.5), np.zeros_like(x)], -1)[None]
    times = scanner.scan_times(12.0)
    at_scans = interpolate_poses(times_rec, poses, times)
    np.testing.assert_allclose(at_scans[0, :, 0], 1.0 + np.clip(0.2 * (times - 1.0), 0.0, 2.0), atol=1e-12)
    data = lidar_track(scanner, room, CircleTarget(0.03), times, at_scans, run_generators(5, [0], "lidar"), 50, 0.1, 1, 0.1)
    fix_c = circle_centre_from_mean(data["fix"], scanner.position, 0.03)
    d = window_mean(times, fix_c, 11.0, 12.0) - window_mean(times, fix_c, 0.0, 1.0)
    assert d[0, 0] == pytest.approx(2.0, abs=0.02)  # within 1 %: beam sampling at both ends
    assert abs(d[0, 1]) < 0.01
    v = track_velocity(times, fix_c, 2.0, 10.0)[0]
    assert v[0] == pytest.approx(0.2, rel=0.02)
    # the uncorrected mean point turns with the line of sight: shorter by about (pi R / 4) |u_end - u_start|
    raw = window_mean(times, data["fix"], 11.0, 12.0) - window_mean(times, data["fix"], 0.0, 1.0)
    u0 = np.array([1.0 - 2.0, 2.2]) / np.hypot(1.0, 2.2)
    u1 = np.array([3.0 - 2.0, 2.2]) / np.hypot(1.0, 2.2)
    assert raw[0, 0] == pytest.approx(2.0 - np.pi * 0.03 / 4 * (u1 - u0)[0], abs=0.02)
    assert raw[0, 0] < d[0, 0]


def test_track_velocity_is_the_least_squares_slope():
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 3.0, 50)
    p = np.stack([0.3 + 0.25 * t, -0.1 * t], -1) + 0.01 * rng.standard_normal((50, 2))
    p[7] = np.nan  # a scan without a fix is skipped
    v = track_velocity(t, p[None], 0.0, 3.0)[0]
    ok = np.isfinite(p[:, 0])
    np.testing.assert_allclose(v, [np.polyfit(t[ok], p[ok, i], 1)[0] for i in range(2)], rtol=1e-10)


def test_windowed_speed_of_uniform_motion():
    t = np.arange(100) * 0.02
    p = np.stack([0.3 * t, 0.4 * t], -1)
    tm, v = windowed_speed(t, p, 10)
    np.testing.assert_allclose(v, 0.5, rtol=1e-12)
    np.testing.assert_allclose(tm, t[:-10] + 0.1, rtol=1e-12)
