"""Seed 004 velocity control blocks: feed-forward (eq. 3), actuator chain (eqs. 9-10, 13), state controller, filter."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from wheelsim.control.feedforward import FeedForwardReference
from wheelsim.control.ssl4_actuation import (
    AccelerationToTorque,
    TorqueControl,
    deadbeat_torque_gain,
    torque_integral_time,
)
from wheelsim.control.ssl4_state_controller import (
    AxisLoop,
    closed_loop_poles,
    phase_margin,
    place_pi_gains,
    tune_bandwidth,
)
from wheelsim.estimation.ssl4_velocity_kalman import SSL4VelocityKalman, steady_state_gain
from wheelsim.experiments.seed004_velocity_loop import (
    FeedbackDesign,
    LoopSettings,
    build_velocity_loop,
    rate_limited,
    sample_hold,
)
from wheelsim.models.ssl4_params import (
    ERFORCE_ROBOT,
    coupling_matrix,
    effective_mass_matrix,
    force_feedforward_matrix,
    global_to_robot,
    wheel_jacobian,
)
from wheelsim.sim import Simulator

P = ERFORCE_ROBOT
T = 1e-3


def test_pole_placement_gains_place_the_double_pole():
    kp, ki = place_pi_gains(30.0)
    assert (kp, ki) == pytest.approx((60.0, 900.0))
    # closed loop of v' = a, z' = r - v with a = kp (r - v) + ki z: eigenvalues of [[-kp, ki], [-1, 0]]
    np.testing.assert_allclose(np.linalg.eigvals([[-kp, ki], [-1.0, 0.0]]), [-30.0, -30.0], rtol=1e-6)


def test_steady_state_gain_matches_filterpy_converged():
    q, r = 1e-4, 2e-2
    kf = KalmanFilter(dim_x=1, dim_z=1)
    kf.F[:] = 1.0
    kf.H[:] = 1.0
    kf.Q[:] = q
    kf.R[:] = r
    kf.P[:] = 1.0
    for _ in range(5000):
        kf.predict()
        kf.update(np.array([0.0]))
    assert steady_state_gain(q, r) == pytest.approx(float(kf.K[0, 0]), rel=1e-9)


def test_velocity_kalman_matches_filterpy_on_each_axis():
    """The kernel's x axis (accelerometer-driven prediction, at omega = 0) and omega axis (two updates) against filterpy."""
    block = SSL4VelocityKalman(P, T, encoder_resolution=17.45, accel_std=0.3, angular_accel_std=150.0, gyro_std=3e-3)
    rng = np.random.default_rng(5)
    n = 200
    # wheel speeds of pure x motion (the pseudo-inverse maps them back to (v_x, 0, 0)) and a zero gyro
    # keep the filter's omega and v_y at 0, so the Coriolis term of the prediction is zero
    wheel = rng.normal(size=(n, 1)) * wheel_jacobian(P)[:, 0][None, :] / P.wheel_radius
    accel = np.column_stack([rng.normal(size=n), np.zeros(n)])
    gyro = rng.normal(size=(n, 1))
    block.reset(1)
    est = []
    for k in range(n):
        out = block.update(k * T, None, {"wheel_speed": wheel[k:k + 1], "gyro": np.zeros((1, 1)), "accel": accel[k:k + 1]})
        est.append(out["velocity_estimate"][0])
    est = np.array(est)
    z = wheel @ block.matrix.T
    fx = KalmanFilter(dim_x=1, dim_z=1, dim_u=1)
    fx.F[:], fx.H[:], fx.Q[:], fx.R[:], fx.P[:] = 1.0, 1.0, block.q_a, block.r_encoder[0], block.p0
    fx.B = np.array([[T]])
    fx.x[:] = 0.0
    ref = []
    for k in range(n):
        if k:
            fx.predict(u=np.array([[accel[k - 1, 0]]]))
        fx.update(np.array([[z[k, 0]]]))
        ref.append(float(fx.x[0, 0]))
    np.testing.assert_allclose(est[:, 0], ref, rtol=1e-9, atol=1e-12)
    # rotation: encoders then gyro
    block.reset(1)
    wheel = rng.normal(size=(n, 4)) * 30.0
    z = wheel @ block.matrix.T
    est = np.array([block.update(k * T, None, {"wheel_speed": wheel[k:k + 1], "gyro": gyro[k:k + 1],
                                                "accel": np.zeros((1, 2))})["velocity_estimate"][0] for k in range(n)])
    fw = KalmanFilter(dim_x=1, dim_z=2)
    fw.F[:], fw.Q[:], fw.P[:] = 1.0, block.q_w, block.p0
    fw.H = np.ones((2, 1))
    fw.R = np.diag([block.r_encoder[2], block.r_gyro])
    fw.x[:] = 0.0
    ref = []
    for k in range(n):
        if k:
            fw.predict()
        fw.update(np.array([[z[k, 2]], [gyro[k, 0]]]))
        ref.append(float(fw.x[0, 0]))
    np.testing.assert_allclose(est[:, 2], ref, rtol=1e-9, atol=1e-12)


def test_acceleration_to_torque_is_the_inverse_dynamics():
    block = AccelerationToTorque(P, T)
    block.reset(1)
    a = np.array([[1.5, -2.0, 12.0]])
    v = np.array([[0.5, 1.0, 3.0]])
    tau = block.update(0.0, None, {"accel_command": a, "velocity_estimate": v})["torque_set"][0]
    # the force the motors then produce, F_c tau / r_w, is M_eff a minus the body's Coriolis term
    q = coupling_matrix(P) @ tau / P.wheel_radius
    expected = effective_mass_matrix(P) @ a[0] + P.mass * v[0, 2] * np.array([-v[0, 1], v[0, 0], 0.0])
    np.testing.assert_allclose(q, expected, rtol=1e-12)
    # a demand beyond the current limit is scaled as a whole: same direction, largest torque at k_M I_max
    big = block.update(0.0, None, {"accel_command": a * 50, "velocity_estimate": v * 0})["torque_set"][0]
    limit = P.motor.torque_constant * P.motor.current_limit
    assert np.abs(big).max() == pytest.approx(limit)
    direct = force_feedforward_matrix(P) @ effective_mass_matrix(P) @ (a[0] * 50) * P.wheel_radius
    np.testing.assert_allclose(big / np.abs(big).max(), direct / np.abs(direct).max(), rtol=1e-12)


def test_torque_control_deadbeat_and_integral_poles():
    """Eq. (13) at the deadbeat k_T: from rest at zero speed the sampled armature reaches T_set / k_M in one step."""
    m = P.motor
    kt = deadbeat_torque_gain(P, T)
    block = TorqueControl(P, T, integral=False)
    assert block.gain == pytest.approx(kt)
    block.reset(1)
    x = np.zeros((1, 14))
    x[0, 6:10] = [1.0, -2.0, 0.5, 3.0]
    tset = np.array([[0.05, 0.1, -0.08, 0.0]])
    volts = block.update(0.0, x, {"torque_set": tset, "velocity_estimate": np.zeros((1, 3))})["voltage"][0]
    a = np.exp(-m.resistance * T / m.inductance)  # exact ZOH of L i' = U - R i
    i_next = a * x[0, 6:10] + (1 - a) * volts / m.resistance
    np.testing.assert_allclose(i_next * m.torque_constant, tset[0], rtol=1e-12, atol=1e-15)
    # with the integral: characteristic polynomial z^2 - z + a T / T_I has the double root 1/2
    assert np.roots([1.0, -1.0, a * T / torque_integral_time(P, T)]) == pytest.approx([0.5, 0.5], abs=1e-6)


def test_feedforward_respects_voltage_and_current_limits():
    """Near top speed eq. (3)'s acceleration is cut so every motor's voltage stays within f U_max."""
    ff = FeedForwardReference(P, T, gains=(40.0, 40.0, 40.0), accel_limit=(4.0, 4.0, 40.0), voltage_fraction=0.8)
    ff.reset(1)
    ff._kstate[0, 1] = 3.12  # v_d forward, close to the 3.17 m/s that 0.8 U_max allows the front wheels
    out = ff.update(0.0, None, {"velocity_command": np.array([[0.0, 4.5, 0.0]])})
    a = out["accel_ff"][0]
    assert 0 < a[1] < 4.0
    # the voltage the model needs for that acceleration at v_d
    tau = P.wheel_radius * force_feedforward_matrix(P) @ effective_mass_matrix(P) @ a
    speed = P.gear_ratio * wheel_jacobian(P) @ [0.0, 3.12, 0.0] / P.wheel_radius
    volts = P.motor.back_emf_constant * speed + P.motor.resistance * tau / P.motor.torque_constant
    assert np.abs(volts).max() == pytest.approx(0.8 * 24.0, rel=1e-9)
    # far from the limits it is eq. (3) clipped to the budget
    ff.reset(1)
    out = ff.update(0.0, None, {"velocity_command": np.array([[0.01, -0.02, 0.05]])})
    np.testing.assert_allclose(out["accel_ff"][0], [0.4, -0.8, 2.0], rtol=1e-12)
    np.testing.assert_allclose(out["velocity_desired"][0], 0.0)


def test_axis_loop_model_integrates_and_tunes_to_the_margin():
    a = np.exp(-P.motor.resistance * T / P.motor.inductance)
    loop = AxisLoop(T, P.motor.inductance / P.motor.resistance, a / (1 - a), 98.0, "translation", 0.04,
                    accelerometer=False)
    sys = loop.state_space()
    # (z - 1) P(z) at z -> 1 is T: a constant acceleration a raises the estimate by a T per step
    zs = 1 + 1e-7
    val = (zs - 1) * (np.asarray(sys.C) @ np.linalg.solve(zs * np.eye(5) - np.asarray(sys.A), np.asarray(sys.B)))
    assert float(val[0, 0]) == pytest.approx(T, rel=1e-4)
    wb = tune_bandwidth(loop, 45.0)
    assert phase_margin(loop, wb) == pytest.approx(45.0, abs=0.05)
    assert np.all(np.abs(closed_loop_poles(loop, wb)) < 1)
    assert phase_margin(loop, 1.5 * wb) < 40.0


def test_rate_limit_and_sample_hold():
    t = np.arange(0, 0.5, T)
    cmd = sample_hold([0.0, 0.1], [[0, 0, 0], [1.0, -1.0, 10.0]], t)
    assert cmd[99, 0] == 0 and cmd[100, 0] == 1.0
    out = rate_limited(cmd, T, (4.0, 4.0, 40.0))
    assert np.all(np.abs(np.diff(out, axis=0)) <= np.array([4.0, 4.0, 40.0]) * T + 1e-15)
    assert out[-1] == pytest.approx([1.0, -1.0, 10.0])


@pytest.mark.slow
def test_feedforward_alone_drives_the_exact_model_along_v_d():
    """Fig. 4's remark: with no feedback (k_p = k_i = 0) a_ff alone makes the nominal robot follow v_d.

    With the fused (lag-free) velocity estimate, which the back-EMF compensation reads; what remains
    is the torque loop's sample of lag and the estimate's noise."""
    s = LoopSettings(fusion="encoders_gyro_accel")
    zero = FeedbackDesign((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 4, deadbeat_torque_gain(P, T))
    plant, blocks = build_velocity_loop(P, P, s, zero, "two_dof", [0.0, 0.2, 0.8], [[0, 0, 0], [0.8, 1.5, 5.0], [0, 0, 0]])
    res = Simulator(plant, blocks, dt=T, duration=1.4).run(1)
    x = res["state"][0]
    v = np.einsum("tij,tj->ti", global_to_robot(x[:, 2]), x[:, 3:6])
    err = np.abs(v - res["velocity_desired"][0]).max(axis=0)
    # a few samples of torque-loop lag at 4 m/s^2 and 40 rad/s^2
    assert err[0] < 0.02 and err[1] < 0.02 and err[2] < 0.1
    assert np.abs(res["velocity_desired"][0, -1]).max() < 0.05 and np.abs(v[-1]).max() < 0.05
