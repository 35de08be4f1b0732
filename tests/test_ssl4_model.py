"""The ER-Force four-wheel robot (seed 004): force coupling, the eq. (9) split, kinematics, the rhs."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.models._params import ParameterBoundError
from wheelsim.models.ssl4 import SSL4Plant, ssl4_rhs
from wheelsim.models.ssl4_params import (
    ERFORCE_ROBOT,
    SSL4_LAYOUT,
    SSL4Motor,
    SSL4Params,
    coupling_matrix,
    effective_mass_matrix,
    force_feedforward_matrix,
    global_to_robot,
    robot_to_global,
    wheel_angles,
    wheel_jacobian,
)
from wheelsim.planning.setpoints import Setpoint
from wheelsim.sim import Simulator

ROBOTS = [ERFORCE_ROBOT, SSL4Params(front_angle=np.deg2rad(30.0), rear_angle=np.deg2rad(50.0), lever_arm=0.08)]


def rhs(params: SSL4Params, x, u) -> np.ndarray:
    out = np.zeros(14)
    ssl4_rhs(0.0, np.asarray(x, float), np.asarray(u, float), params.vector(1)[0], out)
    return out


@pytest.mark.parametrize("params", ROBOTS)
def test_coupling_times_feedforward_is_identity(params):
    np.testing.assert_allclose(coupling_matrix(params) @ force_feedforward_matrix(params), np.eye(3), atol=1e-12)


@pytest.mark.parametrize("params", ROBOTS)
def test_feedforward_x_y_columns_are_eq9_as_printed_and_torques_equal(params):
    """Eq. (9)'s x and y columns with signed sin/cos of alpha_i and eqs. (7)-(8); |T_i| equal for pure x, pure y."""
    a = wheel_angles(params.front_angle, params.rear_angle)
    s, c = np.sin(a), np.cos(a)
    xt = s[0] / (abs(s[1]) + s[0])  # eq. (7)
    yt = c[3] / (c[3] + c[2])  # eq. (8)
    col_x = -np.array([xt / (2 * s[0]), (1 - xt) / (2 * s[1]), (1 - xt) / (2 * s[2]), xt / (2 * s[3])])
    col_y = np.array([yt / (2 * c[0]), (1 - yt) / (2 * c[1]), (1 - yt) / (2 * c[2]), yt / (2 * c[3])])
    ff = force_feedforward_matrix(params) * params.gear_ratio
    np.testing.assert_allclose(ff[:, 0], col_x, rtol=1e-12)
    np.testing.assert_allclose(ff[:, 1], col_y, rtol=1e-12)
    for axis in (0, 1):
        torques = force_feedforward_matrix(params) @ np.eye(3)[axis]
        np.testing.assert_allclose(np.abs(torques), np.abs(torques[0]), rtol=1e-12)


@pytest.mark.parametrize("params", ROBOTS)
def test_feedforward_rotation_column_follows_the_stated_conditions(params):
    """Pure rotation: mirror pairs 1-4 and 2-3 equal; it is eq. (9)'s column read as 1/(2r(1 - sin a1/sin a2))."""
    col = force_feedforward_matrix(params)[:, 2] * params.gear_ratio
    assert col[0] == pytest.approx(col[3]) and col[1] == pytest.approx(col[2])
    a = wheel_angles(params.front_angle, params.rear_angle)
    r = params.lever_arm
    assert col[0] == pytest.approx(1 / (2 * r * (1 - np.sin(a[0]) / np.sin(a[1]))))
    assert col[1] == pytest.approx(1 / (2 * r * (1 - np.sin(a[1]) / np.sin(a[0]))))


@pytest.mark.parametrize("params", ROBOTS)
def test_feedforward_torques_produce_the_desired_acceleration_under_the_model(params):
    """T = r_w F_ff (M_eff a - Coriolis), currents T / k_M: the rhs gives v_R' = a (at rest and while turning)."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        a = rng.normal(size=3) * [3.0, 3.0, 20.0]
        v = rng.normal(size=3) * [1.0, 1.0, 5.0]
        phi = rng.uniform(-np.pi, np.pi)
        coriolis = params.mass * v[2] * np.array([-v[1], v[0], 0.0])
        q = effective_mass_matrix(params) @ a + coriolis
        torque = params.wheel_radius * force_feedforward_matrix(params) @ q
        x = np.zeros(14)
        x[2] = phi
        x[3:6] = robot_to_global(phi) @ v
        x[6:10] = torque / params.motor.torque_constant
        out = rhs(params, x, np.zeros(4))
        # robot-frame acceleration from the global one: v_R' = T (V' ) - omega x v_R
        acc = global_to_robot(phi) @ out[3:6] - v[2] * np.array([-v[1], v[0], 0.0])
        np.testing.assert_allclose(acc, a, rtol=1e-10, atol=1e-10)


def test_effective_inertia_is_dominated_by_the_rotors():
    """REFERENCES.md: about 1.2 kg reflected per wheel, about 4.2 kg effective translational inertia."""
    assert ERFORCE_ROBOT.rotor_reflected_mass == pytest.approx(1.17, abs=0.02)
    m = effective_mass_matrix(ERFORCE_ROBOT)
    assert m[1, 1] == pytest.approx(4.2, abs=0.1)
    assert m[0, 0] > 2 * ERFORCE_ROBOT.mass


@pytest.mark.parametrize("params", ROBOTS)
def test_kinematic_consistency(params):
    """Wheel speeds in the rhs are G v_R / r_w; G's pseudo-inverse recovers the body velocity; pure spin -> r omega."""
    g = wheel_jacobian(params)
    v = np.array([0.7, -1.3, 2.1])
    phi = 0.9
    x = np.zeros(14)
    x[2] = phi
    x[3:6] = robot_to_global(phi) @ v
    out = rhs(params, x, np.zeros(4))
    np.testing.assert_allclose(out[10:14], g @ v / params.wheel_radius, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.pinv(g) @ (out[10:14] * params.wheel_radius), v, rtol=1e-12)
    np.testing.assert_allclose(g @ [0, 0, 1.0], params.lever_arm)
    np.testing.assert_allclose(out[0:3], x[3:6])


def test_frame_transform_eq16():
    phi = 0.4
    t = global_to_robot(phi)
    np.testing.assert_allclose(t @ robot_to_global(phi), np.eye(3), atol=1e-15)
    # the robot's forward axis (y_R) in the global frame at heading phi
    np.testing.assert_allclose(robot_to_global(phi) @ [0, 1, 0], [-np.sin(phi), np.cos(phi), 0])


def test_rhs_against_a_numpy_reference():
    """Currents and voltages at random: rhs equals the model written with numpy matrices (np.linalg.solve)."""
    p = ERFORCE_ROBOT
    rng = np.random.default_rng(7)
    g, mot = wheel_jacobian(p), p.motor
    for _ in range(5):
        x = rng.normal(size=14)
        u = rng.uniform(-30, 30, size=4)
        phi, w = x[2], x[5]
        v = global_to_robot(phi) @ x[3:6]
        n = p.gear_ratio * g @ v / p.wheel_radius
        di = (np.clip(u, -24, 24) - mot.resistance * x[6:10] - mot.back_emf_constant * n) / mot.inductance
        tau = mot.torque_constant * x[6:10]
        q = coupling_matrix(p) @ tau / p.wheel_radius - p.mass * w * np.array([-v[1], v[0], 0])
        acc = np.linalg.solve(effective_mass_matrix(p), q)
        glob = robot_to_global(phi) @ (acc + w * np.array([-v[1], v[0], 0]))
        out = rhs(p, x, u)
        np.testing.assert_allclose(out[6:10], di, rtol=1e-10)
        np.testing.assert_allclose(out[3:6], glob, rtol=1e-10, atol=1e-12)


def test_power_balance_without_friction():
    """Electrical input = copper loss + d/dt (kinetic energy of body and rotors + magnetic energy).

    Only for k_EMF = k_M in SI units: the datasheet's 380 rpm/V and 25.1 mN m/A differ by 0.1 %.
    """
    p = SSL4Params(motor=SSL4Motor(back_emf_constant=25.1e-3))
    rng = np.random.default_rng(11)
    x = rng.normal(size=14)
    u = rng.uniform(-10, 10, size=4)
    out = rhs(p, x, u)
    m = effective_mass_matrix(p)
    v = global_to_robot(x[2]) @ x[3:6]
    acc = global_to_robot(x[2]) @ out[3:6] - x[5] * np.array([-v[1], v[0], 0])
    mot = p.motor
    kinetic_rate = v @ m @ acc  # the Coriolis term does no work
    magnetic_rate = mot.inductance * x[6:10] @ out[6:10]
    power_in = u @ x[6:10]
    loss = mot.resistance * x[6:10] @ x[6:10]
    assert power_in == pytest.approx(loss + kinetic_rate + magnetic_rate, rel=1e-9)


def _voltage_loop(params, volts, duration, path):
    source = Setpoint([list(volts)], 0.01, [0.0], output="voltage", unit="V")
    return Simulator(SSL4Plant(params), [source], dt=5e-4, duration=duration, path=path).run(1)


def test_step_response_top_speed_matches_references():
    """24 V on every motor in the forward sense settles near 4 m/s (REFERENCES.md), limited by the rear wheels."""
    p = ERFORCE_ROBOT
    res = _voltage_loop(p, np.sign(force_feedforward_matrix(p)[:, 1]) * 24.0, 3.0, "fused")
    speed = res["state"][0, -1, 4]
    # no-load speed of a rear motor, as surface speed over the rear wheels' share of forward motion
    no_load = 24.0 / p.motor.back_emf_constant / p.gear_ratio * p.wheel_radius / np.cos(p.rear_angle)
    assert 3.5 < speed < no_load


def test_fused_loop_equals_python_path_bitwise():
    volts = [5.0, -3.0, 2.0, 7.0]
    a = _voltage_loop(ERFORCE_ROBOT, volts, 0.5, "fused")
    b = _voltage_loop(ERFORCE_ROBOT, volts, 0.5, "python")
    np.testing.assert_array_equal(a["state"], b["state"])
    assert np.abs(a["state"][0, -1, 5]) > 0.1


def test_layout_and_bounds():
    assert SSL4_LAYOUT.size == ERFORCE_ROBOT.vector(3).shape[1]
    with pytest.raises(ParameterBoundError, match="front_angle"):
        SSL4Params(front_angle=2.0)
    with pytest.raises(ParameterBoundError, match="motor.inductance"):
        SSL4Params(motor=SSL4Motor(inductance=0.0))
    batch = SSL4Params(mass=np.array([1.2, 1.5, 1.8]))
    assert batch.vector(3)[:, SSL4_LAYOUT.index("mass")].tolist() == [1.2, 1.5, 1.8]
