"""Differential drive: eq. 18 kinematics, motor-driven dynamics against closed forms, validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wheelsim.errors import ModelError
from wheelsim.models.differential import (
    SEED001_ROBOT,
    DifferentialDrivePlant,
    UnicyclePlant,
    body_velocity,
    point_velocity,
    wheel_speeds,
)
from wheelsim.sim import Simulator
from wheelsim.sim.protocols import SignalSpec

R = SEED001_ROBOT
M = R.motor_left
r = R.wheel_radius_left
DT = 1e-3

finite = st.floats(-50, 50, allow_nan=False)
positive = st.floats(0.01, 1.0)


@settings(max_examples=200, deadline=None)
@given(finite, finite, positive, positive, positive)
def test_wheel_speeds_and_body_velocity_round_trip(v, omega, r_r, r_l, track):
    w_r, w_l = wheel_speeds(v, omega, r_r, r_l, track)
    v2, omega2 = body_velocity(w_r, w_l, r_r, r_l, track)
    assert v2 == pytest.approx(v, abs=1e-9 * (1 + abs(v) + abs(omega)))
    assert omega2 == pytest.approx(omega, abs=1e-9 * (1 + abs(omega) + abs(v) / track))


def test_eq18_by_hand():
    # right wheel 10 rad/s on r = 0.06, left 4 rad/s on r = 0.05, track 0.5
    v, omega = body_velocity(10.0, 4.0, 0.06, 0.05, 0.5)
    assert v == pytest.approx((0.6 + 0.2) / 2)
    assert omega == pytest.approx((0.6 - 0.2) / 0.5)
    # rolling contact: each wheel's ground speed is v +- omega d / 2
    w_r, w_l = wheel_speeds(1.0, 2.0, 0.1, 0.1, 0.6)
    assert w_r * 0.1 == pytest.approx(1.0 + 2.0 * 0.3)
    assert w_l * 0.1 == pytest.approx(1.0 - 2.0 * 0.3)


def test_point_velocity_is_derivative_of_handle_point():
    """h = (x + a cos th, y + a sin th): h' by finite differences along a unicycle motion."""
    a, v, omega, theta = 0.2, 0.3, 0.7, 0.4
    eps = 1e-6

    def h(s):  # pose after time s under constant (v, omega) from (0, 0, theta)
        th = theta + omega * s
        x = v / omega * (np.sin(th) - np.sin(theta))
        y = -v / omega * (np.cos(th) - np.cos(theta))
        return np.array([x + a * np.cos(th), y + a * np.sin(th)])

    numeric = (h(eps) - h(-eps)) / (2 * eps)
    np.testing.assert_allclose(point_velocity(theta, v, omega, a), numeric, rtol=1e-7)


class Volts:
    name = "volts"
    latency = 0.0
    inputs = ()

    def __init__(self, v, period=1.0):
        self.v = np.asarray(v, float)
        self.period = period
        self.outputs = {"voltage": SignalSpec((2,), "V", ("right", "left"))}

    def _full(self, batch):
        return np.array(np.broadcast_to(self.v, (batch, 2)))

    def reset(self, batch, rngs=None):
        return {"voltage": self._full(batch)}

    def update(self, t, state, bus):
        return {"voltage": self._full(state.shape[0])}


def run(volts, duration, params=R, batch=1, pose=(0.0, 0.0, 0.0), record_period=0.01, dt=DT):
    sim = Simulator(DifferentialDrivePlant(params, initial_pose=pose), [Volts(volts, duration)], dt=dt,
                    duration=duration, record_period=record_period)
    return sim.run(batch=batch)


def wheel_closed_form(volts):
    """Wheel-level steady state K_t V / (R_a B + K_t K_e): zero net motor torque."""
    return M.torque_constant * volts / (M.resistance * M.viscous_friction + M.torque_constant * M.back_emf_constant)


DAMPING = M.viscous_friction + M.torque_constant * M.back_emf_constant / M.resistance


def tau_v(mass=R.mass):
    """Translation: m11 v' = (2 / r)(K_t V / R_a - D v / r), m11 = m + 2 J / r^2, so tau = m11 r^2 / (2 D)."""
    return (mass + 2 * M.inertia / r**2) * r**2 / (2 * DAMPING)


def tau_omega():
    """Rotation: m22 W' = (d / r)(K_t V / R_a - D W d / (2 r)), m22 = I + d^2 J / (2 r^2): tau = 2 m22 r^2 / (d^2 D)."""
    m22 = R.yaw_inertia + R.track**2 * M.inertia / (2 * r**2)
    return 2 * m22 * r**2 / (R.track**2 * DAMPING)


def test_time_constants_are_long_for_this_heavy_robot():
    # the seed-001 loop's PI design uses T = (J + m r^2 / 2) / D for the wheel: the same number
    assert tau_v() == pytest.approx((M.inertia + R.mass * r**2 / 2) / M.damping, rel=1e-12)
    assert 10 < tau_v() < 20


def test_equal_voltages_drive_straight_at_closed_form_speed():
    volts = 4.0
    res = run([volts, volts], duration=round(30 * tau_v()), record_period=1.0, dt=0.01)
    assert np.all(res["state.theta"] == 0.0)
    assert np.all(res["state.y"] == 0.0)
    assert np.all(res["state.omega"] == 0.0)
    v_ss = r * wheel_closed_form(volts)
    assert res["state.v"][0, -1] == pytest.approx(v_ss, rel=1e-9)
    # no slip: x = r phi for both wheels
    np.testing.assert_allclose(res["state.x"][0], r * res["state.phi_right"][0], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(res["state.phi_left"][0], res["state.phi_right"][0])


def test_speed_transient_closed_form():
    volts = 6.0
    tau = tau_v()
    v_ss = r * wheel_closed_form(volts)
    res = run([volts, volts], duration=10.0)
    np.testing.assert_allclose(res["state.v"][0], v_ss * (1 - np.exp(-res.time / tau)), atol=1e-10)
    np.testing.assert_allclose(res["state.x"][0], v_ss * (res.time - tau * (1 - np.exp(-res.time / tau))), atol=1e-10)


def test_steady_speed_does_not_depend_on_mass():
    masses = np.array([5.0, 18.5, 60.0])
    res = run([5.0, 5.0], duration=round(30 * tau_v(60.0)), params=dataclasses.replace(R, mass=masses), batch=3,
              record_period=1.0, dt=0.01)
    np.testing.assert_allclose(res["state.v"][:, -1], r * wheel_closed_form(5.0), rtol=1e-9)
    # ... but the transient does: at t = 5 s each follows its own time constant
    for b, mass in enumerate(masses):
        expected = r * wheel_closed_form(5.0) * (1 - np.exp(-5.0 / tau_v(mass)))
        assert res["state.v"][b, 5] == pytest.approx(expected, rel=1e-9)


def test_opposite_voltages_turn_in_place():
    volts = 5.0
    tau = tau_omega()
    res = run([volts, -volts], duration=round(30 * tau), record_period=0.5, dt=0.01)
    assert np.max(np.abs(res["state.v"])) < 1e-12
    assert np.max(np.hypot(res["state.x"], res["state.y"])) < 1e-12
    w_ss = wheel_closed_form(volts)
    # Omega = (r w_R - r w_L) / d = 2 r w / d; the right wheel forward means counter-clockwise
    omega_ss = 2 * r * w_ss / R.track
    assert res["state.omega"][0, -1] == pytest.approx(omega_ss, rel=1e-9)
    # the transient: Omega = Omega_ss (1 - exp(-t / tau))
    np.testing.assert_allclose(res["state.omega"][0], omega_ss * (1 - np.exp(-res.time / tau)), atol=1e-9)
    np.testing.assert_array_equal(res["state.phi_left"][0], -res["state.phi_right"][0])


def test_unequal_wheel_radii_curve_with_eq18_rate():
    """Equal motors, equal voltages: at steady state both motor torques vanish, so both wheels turn
    at w_ss and eq. 18 gives v = (r_R + r_L) w_ss / 2, Omega = (r_R - r_L) w_ss / d."""
    r_r, r_l = 0.062, 0.060
    params = dataclasses.replace(R, wheel_radius_right=r_r, wheel_radius_left=r_l)
    res = run([5.0, 5.0], duration=round(30 * max(tau_v(), tau_omega())), params=params, record_period=1.0, dt=0.01)
    w = wheel_closed_form(5.0)
    assert res["state.v"][0, -1] == pytest.approx((r_r + r_l) * w / 2, rel=1e-9)
    assert res["state.omega"][0, -1] == pytest.approx((r_r - r_l) * w / R.track, rel=1e-7)
    assert res["state.omega"][0, -1] > 0  # larger right wheel turns left


def test_initial_pose_and_heading():
    """Start at (1, 2) heading 90 deg with equal voltages: the robot moves along +y only."""
    res = run([4.0, 4.0], duration=2.0, pose=(1.0, 2.0, np.pi / 2))
    np.testing.assert_allclose(res["state.x"][0], 1.0, atol=1e-12)
    dist = r * res["state.phi_right"][0]
    np.testing.assert_allclose(res["state.y"][0] - 2.0, dist, rtol=1e-12, atol=1e-12)


def test_unicycle_follows_commands_exactly():
    """Kinematic plant with constant (v, Omega): a circle of radius v / Omega."""

    class Cmd:
        name, period, latency, inputs = "cmd", 10.0, 0.0, ()
        outputs = {"velocity_command": SignalSpec((2,), "", ("v", "omega"))}

        def reset(self, batch, rngs=None):
            return {"velocity_command": np.tile([0.5, 0.25], (batch, 1))}

        def update(self, t, state, bus):
            return {"velocity_command": np.tile([0.5, 0.25], (state.shape[0], 1))}

    res = Simulator(UnicyclePlant(), [Cmd()], dt=0.01, duration=10.0, record_period=0.1).run()
    t = res.time
    th = 0.25 * t
    np.testing.assert_allclose(res["state.theta"][0], th, atol=1e-12)
    np.testing.assert_allclose(res["state.x"][0], 2.0 * np.sin(th), atol=1e-9)
    np.testing.assert_allclose(res["state.y"][0], 2.0 * (1 - np.cos(th)), atol=1e-9)


@pytest.mark.parametrize(
    "change",
    [dict(mass=-1.0), dict(mass=0.0), dict(yaw_inertia=0.0), dict(wheel_radius_left=-0.06),
     dict(wheel_radius_right=0.0), dict(track=0.0), dict(mass=np.array([18.5, -1.0])),
     dict(mass=np.ones(2), track=np.ones(3))],
)
def test_bad_parameters_raise_model_error(change):
    with pytest.raises(ModelError):
        dataclasses.replace(R, **change)


def test_per_run_parameter_of_wrong_length_raises():
    params = dataclasses.replace(R, mass=np.array([10.0, 20.0]))
    assert params.batch_size == 2
    with pytest.raises(ModelError):
        params.vector(3)
    assert SEED001_ROBOT.batch_size is None
