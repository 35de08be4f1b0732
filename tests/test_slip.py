"""Wheel slip in the differential drive: closed forms, the encoder's view, and the rolling model kept bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numba import cfunc

from wheelsim.errors import ModelError
from wheelsim.estimation.odometry import Odometry
from wheelsim.models.differential import SEED001_ROBOT, DifferentialDrivePlant
from wheelsim.models.signature import DERIV_SIGNATURE
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sim import Simulator
from wheelsim.sim.protocols import SignalSpec

R = SEED001_ROBOT
M = R.motor_left
r = R.wheel_radius_left
DAMPING = M.viscous_friction + M.torque_constant * M.back_emf_constant / M.resistance
W_PER_VOLT = M.torque_constant / (M.resistance * DAMPING)  # wheel steady state per volt, no load


@cfunc(DERIV_SIGNATURE, cache=False)
def rolling_deriv_before_slip(t, x, u, p, out):
    """The differential-drive kernel as it was before slip existed (17 parameters), kept verbatim
    as the reference the slip model must reproduce at s = 0."""
    mass, inertia, r_r, r_l, track = p[0], p[1], p[2], p[3], p[4]
    theta, v, omega = x[2], x[3], x[4]
    w_r = (v + 0.5 * track * omega) / r_r
    w_l = (v - 0.5 * track * omega) / r_l
    volts_r = min(max(u[0], -p[10]), p[10])
    tau_r = p[6] * (volts_r - p[7] * w_r) / p[5] - p[8] * w_r
    volts_l = min(max(u[1], -p[16]), p[16])
    tau_l = p[12] * (volts_l - p[13] * w_l) / p[11] - p[14] * w_l
    jr = p[9] / (r_r * r_r)
    jl = p[15] / (r_l * r_l)
    m11 = mass + jr + jl
    m12 = 0.5 * track * (jr - jl)
    m22 = inertia + 0.25 * track * track * (jr + jl)
    f_v = tau_r / r_r + tau_l / r_l
    f_w = 0.5 * track * (tau_r / r_r - tau_l / r_l)
    det = m11 * m22 - m12 * m12
    out[0] = v * np.cos(theta)
    out[1] = v * np.sin(theta)
    out[2] = omega
    out[3] = (m22 * f_v - m12 * f_w) / det
    out[4] = (m11 * f_w - m12 * f_v) / det
    out[5] = w_r
    out[6] = w_l


class RollingPlantBeforeSlip(DifferentialDrivePlant):
    """The old kernel on the old 17-column parameter layout, built by hand from the fields."""

    deriv = rolling_deriv_before_slip

    def parameter_matrix(self, batch):
        p = self.params
        body = np.column_stack([np.full(batch, float(v)) for v in (p.mass, p.yaw_inertia, p.wheel_radius_right,
                                                                    p.wheel_radius_left, p.track)])
        return np.hstack([body, p.motor_right.vector(batch), p.motor_left.vector(batch)])


class Schedule:
    """Piecewise-constant wheel voltages that change every ``period``: turns, stops, reversals."""

    name, latency, inputs = "volts", 0.0, ()

    def __init__(self, period=0.25):
        self.period = period
        self.outputs = {"voltage": SignalSpec((2,), "V", ("right", "left"))}

    def _at(self, t, batch):
        k = int(round(t / self.period))
        v = np.array([6.0 * np.sin(0.7 * k) + 3.0, 5.0 * np.cos(0.3 * k)])
        return np.tile(v, (batch, 1))

    def reset(self, batch, rngs=None):
        return {"voltage": self._at(0.0, batch)}

    def update(self, t, state, bus):
        return {"voltage": self._at(t, state.shape[0])}


def run(params, duration, blocks=None, plant_cls=DifferentialDrivePlant, dt=1e-3, record_period=0.01, pose=(0.0, 0.0, 0.0)):
    sim = Simulator(plant_cls(params, initial_pose=pose), blocks or [Schedule()], dt=dt, duration=duration,
                    record_period=record_period)
    return sim.run()


def test_zero_slip_reproduces_the_rolling_model_bit_for_bit():
    robot = dataclasses.replace(R, wheel_radius_right=0.0613, wheel_radius_left=0.0607)  # asymmetric, so omega != 0
    new = run(robot, 8.0)
    old = run(robot, 8.0, plant_cls=RollingPlantBeforeSlip)
    assert np.abs(new["state.theta"]).max() > 0.1  # the schedule turns the robot: every term is exercised
    assert np.array_equal(new["state"], old["state"])


def test_parameter_layout_appends_slip_after_the_old_columns():
    robot = dataclasses.replace(R, slip_right=0.02, slip_left=np.array([0.0, 0.05]))
    p = robot.vector(2)
    assert p.shape == (2, 19)
    old = RollingPlantBeforeSlip(R).parameter_matrix(2)
    np.testing.assert_array_equal(p[:, :17], old)
    np.testing.assert_array_equal(p[:, 17], [0.02, 0.02])
    np.testing.assert_array_equal(p[:, 18], [0.0, 0.05])
    assert robot.batch_size == 2


@pytest.mark.parametrize("slip", [0.0, 0.02, 0.1])
def test_equal_slip_transient_and_steady_state_closed_form(slip):
    """m11 v' = (2/r)(K_t V/R_a - D w), w = v/rho, rho = (1 - s) r, m11 = m + 2 J/(rho r):
    v = v_ss (1 - exp(-t/tau)), v_ss = rho K_t V/(R_a D), tau = (m rho r + 2 J)/(2 D)."""
    volts = 6.0
    robot = dataclasses.replace(R, slip_right=slip, slip_left=slip)
    rho = (1 - slip) * r
    tau = (R.mass * rho * r + 2 * M.inertia) / (2 * DAMPING)
    v_ss = rho * W_PER_VOLT * volts

    class Const(Schedule):
        def _at(self, t, batch):
            return np.full((batch, 2), volts)

    res = run(robot, 10.0, blocks=[Const()])
    np.testing.assert_allclose(res["state.v"][0], v_ss * (1 - np.exp(-res.time / tau)), atol=1e-10)
    # the wheel (and its encoder) turns at v / rho: ground covered is (1 - s) r phi
    np.testing.assert_allclose(res["state.x"][0], rho * res["state.phi_right"][0], rtol=1e-12, atol=1e-15)


def test_slip_lowers_ground_speed_not_wheel_speed():
    """At steady state the motor torque vanishes whatever the slip: w = w_ss, v = (1 - s) r w_ss."""
    volts = 5.0

    class Const(Schedule):
        def _at(self, t, batch):
            return np.full((batch, 2), volts)

    slips = np.array([0.0, 0.05, 0.2])
    robot = dataclasses.replace(R, slip_right=slips, slip_left=slips)
    sim = Simulator(DifferentialDrivePlant(robot), [Const(period=1000.0)], dt=0.01, duration=400.0, record_period=1.0)
    res = sim.run(batch=3)
    w_end = np.gradient(res["state.phi_right"], res.time, axis=1)[:, -1]
    np.testing.assert_allclose(w_end, W_PER_VOLT * volts, rtol=1e-8)
    np.testing.assert_allclose(res["state.v"][:, -1], (1 - slips) * r * W_PER_VOLT * volts, rtol=1e-9)


def test_unequal_slip_turns_at_the_rolling_radius_difference():
    """Equal motors and voltages, slips s_R < s_L: Omega = (rho_R - rho_L) w_ss / d > 0 at steady state."""
    volts = 5.0
    s_r, s_l = 0.01, 0.04
    robot = dataclasses.replace(R, slip_right=s_r, slip_left=s_l)

    class Const(Schedule):
        def _at(self, t, batch):
            return np.full((batch, 2), volts)

    sim = Simulator(DifferentialDrivePlant(robot), [Const(period=1000.0)], dt=0.01, duration=400.0, record_period=1.0)
    res = sim.run()
    w = W_PER_VOLT * volts
    assert res["state.omega"][0, -1] == pytest.approx((s_l - s_r) * r * w / R.track, rel=1e-7)
    assert res["state.v"][0, -1] == pytest.approx((2 - s_r - s_l) * r * w / 2, rel=1e-9)


def test_odometry_reads_the_wheels_so_it_overestimates_by_one_over_one_minus_s():
    """Hall counts follow the wheel angle, so odometry reports x / (1 - s) (to one pulse)."""
    slip = 0.03
    robot = dataclasses.replace(R, slip_right=slip, slip_left=slip)

    class Const(Schedule):
        def _at(self, t, batch):
            return np.full((batch, 2), 6.0)

    blocks = [Const(period=0.05), HallEncoder(0.05, gear_ratio=64.0), Odometry(r, R.track, 0.05)]
    res = run(robot, 20.0, blocks=blocks, record_period=0.05)
    x_true, x_odo = res["state.x"][0, -1], res["pose_estimate"][0, -1, 0]
    pulse = 2 * np.pi * r / (6 * 64)  # one count of ground-free wheel travel
    assert abs(x_odo - x_true / (1 - slip)) <= pulse


@pytest.mark.parametrize("bad", [dict(slip_right=1.0), dict(slip_left=-0.01), dict(slip_left=np.array([0.1, 1.2]))])
def test_bad_slip_raises_model_error(bad):
    with pytest.raises(ModelError):
        dataclasses.replace(R, **bad)
