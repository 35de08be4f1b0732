"""Seed 004 sec. 3.2: the waypoint planner (Fig. 9) and the exact linearisation (eqs. 14-18)."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.control.exact_linearisation import (
    ExactLinearisationController,
    exact_linearisation_input,
    linearising_command_run,
    position_gains,
)
from wheelsim.planning.waypoints import (
    PlannerLimits,
    TrajectoryReference,
    plan_waypoints,
    two_half_accelerations,
    waypoint_directions,
)

WAYPOINTS = [[1.0, 0.5], [2.0, 1.5], [1.5, 2.5], [0.0, 2.0], [-1.0, 1.0], [0.0, 0.0]]
LIMITS = PlannerLimits(2.0, 3.0, 6.0, 30.0)


@pytest.fixture(scope="module")
def plan():
    return plan_waypoints([0.0, 0.0], WAYPOINTS, np.pi / 2, LIMITS)


def test_waypoints_passed_in_order_at_increasing_times(plan):
    times = plan.waypoint_times
    assert np.all(np.diff(times) > 0)
    p, _, _ = plan.sample(times)
    np.testing.assert_allclose(p[:, :2], WAYPOINTS, atol=1e-12)


def test_speed_and_acceleration_limits_respected(plan):
    t = np.linspace(0.0, plan.duration, 40001)
    _, v, a = plan.sample(t)
    assert np.hypot(v[:, 0], v[:, 1]).max() <= LIMITS.max_speed + 1e-9
    assert np.hypot(a[:, 0], a[:, 1]).max() <= LIMITS.max_accel + 1e-9
    assert np.abs(v[:, 2]).max() <= LIMITS.max_angular_speed + 1e-9
    assert np.abs(a[:, 2]).max() <= LIMITS.max_angular_accel + 1e-9
    # C^1: the velocity is continuous (steps of at most a_max dt between samples)
    dt = t[1] - t[0]
    assert np.abs(np.diff(v[:, :2], axis=0)).max() <= LIMITS.max_accel * dt * 1.0001


def test_final_pose_reached_at_rest_with_the_orientation(plan):
    p, v, a = plan.sample([plan.duration, plan.duration + 1.0])
    np.testing.assert_allclose(p[:, :2], [[0.0, 0.0]] * 2, atol=1e-12)
    np.testing.assert_allclose(p[:, 2], np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    # the orientation turns all along the path ("rotate permanently"): monotonic from 0 to pi/2
    _, vel, _ = plan.sample(np.linspace(0.05, plan.duration - 0.05, 500))
    assert np.all(vel[:, 2] > 0)


def test_velocity_direction_rule_at_every_waypoint(plan):
    """At each inner waypoint the planned velocity is orthogonal to the angle bisector of the two segments."""
    pts = plan.points
    _, v, _ = plan.sample(plan.waypoint_times[:-1])
    for i in range(1, len(pts) - 1):
        u_in = (pts[i] - pts[i - 1]) / np.linalg.norm(pts[i] - pts[i - 1])
        u_out = (pts[i + 1] - pts[i]) / np.linalg.norm(pts[i + 1] - pts[i])
        bisector = u_out - u_in  # bisects the angle between -u_in and u_out
        vel = v[i - 1, :2]
        assert np.linalg.norm(vel) > 0.1
        assert abs(np.dot(vel, bisector)) <= 1e-9 * np.linalg.norm(bisector) * np.linalg.norm(vel)
        assert np.dot(vel, u_in + u_out) > 0  # forwards along the path


def test_speed_rules_hold_at_every_waypoint(plan):
    """Step 3 at every waypoint: |v_i| <= v_max sin^2(theta_i / 2) (the turn), and the forward and backward
    passes |v_i|^2 <= |v_(i-1)|^2 + 2 a_max L_i, |v_i|^2 <= |v_(i+1)|^2 + 2 a_max L_(i+1) (neighbours close by);
    at rest at the start and the end."""
    pts = plan.points
    speed = np.linalg.norm(plan.waypoint_velocities, axis=1)
    _, theta = waypoint_directions(pts)
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert speed[0] == 0.0 and speed[-1] == 0.0
    for i in range(1, len(pts) - 1):
        assert speed[i] > 0.1
        assert speed[i] <= LIMITS.max_speed * np.sin(theta[i] / 2) ** 2 + 1e-12
        assert speed[i] ** 2 <= speed[i - 1] ** 2 + 2 * LIMITS.max_accel * lengths[i - 1] + 1e-12
        assert speed[i] ** 2 <= speed[i + 1] ** 2 + 2 * LIMITS.max_accel * lengths[i] + 1e-12
    # the sampled plan has these speeds at the waypoint times
    _, v, _ = plan.sample(plan.waypoint_times[:-1])
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), speed[1:-1], rtol=1e-9)
    # a waypoint next to the last one is limited by the stop: 2 a_max L from rest
    short = plan_waypoints([0.0, 0.0], [[5.0, 0.0], [5.05, 0.0]], 0.0, LIMITS)
    assert np.linalg.norm(short.waypoint_velocities[1]) <= np.sqrt(2 * LIMITS.max_accel * 0.05) + 1e-12


def test_speed_smaller_at_sharper_turns():
    """Turn factor: a straight-on waypoint gets more speed than a 90 deg corner, a hairpin nearly none."""
    long = 10.0
    speeds = []
    for end in ([2 * long, 0.0], [long, long], [0.2, 0.5]):
        tr = plan_waypoints([0.0, 0.0], [[long, 0.0], end], 0.0, LIMITS)
        speeds.append(np.linalg.norm(tr.waypoint_velocities[1]))
    assert speeds[0] == pytest.approx(LIMITS.max_speed, rel=0.02)
    assert speeds[0] > speeds[1] > speeds[2] >= 0.0
    _, theta = waypoint_directions(np.array([[0.0, 0.0], [long, 0.0], [long, long]]))
    assert theta[1] == pytest.approx(np.pi / 2)


def test_two_half_accelerations_meet_the_boundary_conditions():
    rng = np.random.default_rng(2)
    p0, v0, p1, v1 = rng.normal(size=(4, 3))
    T = 0.7
    a1, a2 = two_half_accelerations(p0, v0, p1, v1, T)
    h = T / 2
    pm, vm = p0 + v0 * h + 0.5 * a1 * h * h, v0 + a1 * h
    np.testing.assert_allclose(pm + vm * h + 0.5 * a2 * h * h, p1, rtol=1e-12)
    np.testing.assert_allclose(vm + a2 * h, v1, rtol=1e-12)


def test_repeated_waypoint_is_refused():
    with pytest.raises(ValueError, match="differ"):
        plan_waypoints([0.0, 0.0], [[1.0, 0.0], [1.0, 0.0]], 0.0, LIMITS)


def test_reference_table_same_one_by_one_and_at_once(plan):
    ref = TrajectoryReference(plan, 0.008)
    times = np.arange(0, 800) * 0.008
    whole = ref.kernel_table(times)
    each = np.vstack([ref.kernel_table(np.array([t])) for t in times[::37]])
    np.testing.assert_array_equal(whole[::37], each)


def test_exact_linearisation_makes_the_global_model_a_double_integrator():
    """With u from eq. (18), the robot-frame model v_R' = (u - v_R)/tau gives v_G' = u_bar (eq. 17 inverted)."""
    rng = np.random.default_rng(9)
    tau = 0.025
    for _ in range(10):
        phi = rng.uniform(-np.pi, np.pi)
        vg = rng.normal(size=3)
        ubar = rng.normal(size=3)
        u = exact_linearisation_input(phi, vg, ubar, tau)
        out = np.zeros(3)
        linearising_command_run(phi, vg[0], vg[1], vg[2], ubar[0], ubar[1], ubar[2], tau, out)
        np.testing.assert_allclose(out, u, rtol=1e-12, atol=1e-12)
        c, s = np.cos(phi), np.sin(phi)
        T = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
        Tdot = vg[2] * np.array([[-s, c, 0], [-c, -s, 0], [0, 0, 0.0]])
        vr = T @ vg
        vr_dot = (u - vr) / tau
        vg_dot = np.linalg.solve(T, vr_dot - Tdot @ vg)  # d/dt (T v_G) = T' v_G + T v_G'
        np.testing.assert_allclose(vg_dot, ubar, rtol=1e-10, atol=1e-10)


def test_position_gains_place_the_poles():
    kp, kd = position_gains(5.0, 1.0)
    assert (kp, kd) == pytest.approx((25.0, 10.0))
    np.testing.assert_allclose(np.linalg.eigvals([[0, 1], [-kp, -kd]]), [-5.0, -5.0], rtol=1e-6)


def test_controller_kernel_reads_the_state_or_separate_signals():
    ctrl = ExactLinearisationController(0.008, 0.025, [25.0] * 3, [10.0] * 3, pose="state", velocity="state")
    ctrl.reset(1)
    x = np.zeros((1, 14))
    x[0, :6] = [0.1, -0.2, 0.3, 0.5, 0.1, 0.4]
    ref = np.zeros((1, 9))
    out_state = ctrl.update(0.0, x, {"trajectory": ref})["velocity_command"]
    sep = ExactLinearisationController(0.008, 0.025, [25.0] * 3, [10.0] * 3, pose="pose", velocity="vel")
    sep.reset(1)
    out_sep = sep.update(0.0, None, {"trajectory": ref, "pose": x[:, :3], "vel": x[:, 3:6]})["velocity_command"]
    np.testing.assert_array_equal(out_state, out_sep)
    ubar = -25.0 * x[0, :3] - 10.0 * x[0, 3:6]
    np.testing.assert_allclose(out_sep[0], exact_linearisation_input(0.3, x[0, 3:6], ubar, 0.025), rtol=1e-12)


def test_model_velocity_option_is_eq14_run_on_the_commands_sent():
    """linearise/damp = "model": v_m starts at the measured velocity, follows eq. (14) exactly per period,
    and when the measured velocity IS v_m both options give the same command."""
    tau, period = 0.025, 0.008
    meas = ExactLinearisationController(period, tau, [25.0] * 3, [10.0] * 3, pose="pose", velocity="vel")
    model = ExactLinearisationController(period, tau, [25.0] * 3, [10.0] * 3, pose="pose", velocity="vel",
                                         linearise="model", damp="model")
    meas.reset(1)
    model.reset(1)
    ref = np.array([[1.0, 0.5, 0.2, 0.3, -0.1, 0.5, 1.0, 0.5, 0.0]])
    pose = np.array([[0.9, 0.55, 0.1]])
    vel = np.array([[0.2, 0.0, 0.3]])
    for k in range(5):
        u_meas = meas.update(k * period, None, {"trajectory": ref, "pose": pose, "vel": vel})["velocity_command"]
        vm = model._kstate[0, 3:6].copy() if k else vel[0].copy()
        u_model = model.update(k * period, None, {"trajectory": ref, "pose": pose, "vel": vel})["velocity_command"]
        np.testing.assert_allclose(u_model, u_meas, rtol=1e-12, atol=1e-12)
        c, s = np.cos(pose[0, 2]), np.sin(pose[0, 2])
        u_g = np.array([c * u_model[0, 0] - s * u_model[0, 1], s * u_model[0, 0] + c * u_model[0, 1], u_model[0, 2]])
        expected = u_g + (vm - u_g) * np.exp(-period / tau)
        np.testing.assert_allclose(model._kstate[0, 3:6], expected, rtol=1e-12, atol=1e-12)
        vel = model._kstate[:, 3:6].copy()  # the measurement now agrees with the model
    with pytest.raises(ValueError):
        ExactLinearisationController(period, tau, 1.0, 1.0, linearise="tracker")


def test_capture_moved_on_by_the_model_velocity():
    """capture = [pose at t_c, t_c]: the pose fed back is it plus P_m(t) - P_m(t_c) (P_m linear between ticks)."""
    period = 0.008
    kw = dict(pose="pose", velocity="vel", linearise="model", damp="model")
    aided = ExactLinearisationController(period, 0.025, [25.0] * 3, [10.0] * 3, capture="cap", **kw)
    plain = ExactLinearisationController(period, 0.025, [25.0] * 3, [10.0] * 3, **kw)
    aided.reset(1)
    plain.reset(1)
    ref = np.array([[1.0, 0.5, 0.2, 0.3, -0.1, 0.5, 1.0, 0.5, 0.0]])
    pose, vel = np.array([[0.9, 0.55, 0.1]]), np.array([[0.2, 0.0, 0.3]])
    far = np.array([[0.0, 0.0, 0.0, -10.0]])  # older than the kept ticks: the pose input is used
    p_m = []
    for k in range(6):
        p_m.append(aided._kstate[0, 7:10].copy() if k else np.zeros(3))
        u = aided.update(k * period, None, {"trajectory": ref, "pose": pose, "vel": vel, "cap": far})["velocity_command"]
        np.testing.assert_array_equal(u, plain.update(k * period, None, {"trajectory": ref, "pose": pose,
                                                                          "vel": vel})["velocity_command"])
    k = 6
    p_now = aided._kstate[0, 7:10].copy()
    t_c = 3 * period + 0.003
    w = 0.003 / period
    expected = np.array([1.0, 0.4, 0.05]) + p_now - ((1 - w) * p_m[3] + w * p_m[4])
    plain._kstate[:] = aided._kstate
    u = aided.update(k * period, None, {"trajectory": ref, "pose": pose, "vel": vel,
                                        "cap": np.array([[1.0, 0.4, 0.05, t_c]])})["velocity_command"]
    u_ref = plain.update(k * period, None, {"trajectory": ref, "pose": expected[None], "vel": vel})["velocity_command"]
    np.testing.assert_allclose(u, u_ref, rtol=1e-12, atol=1e-12)
