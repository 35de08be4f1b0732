"""Three-wheel omni robot (seed 000 eqs. 1-10, 16): each test checks the model against something
derived independently here (Newton-Euler per wheel, energy balances, closed-form steady states,
the eq. (7) intervals written out)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wheelsim.errors import ModelError
from wheelsim.models.motor import DCMotorParams
from wheelsim.models.omni3 import Omni3Plant, omni3_deriv
from wheelsim.models.omni3_lumped import Omni3LumpedPlant, lumped_coefficients, omni3_lumped_deriv
from wheelsim.models.omni3_matrices import (
    body_coriolis_matrix,
    body_input_matrix,
    body_mass_matrix,
    contact_radii,
    contact_radius,
    coriolis_matrix,
    input_gain,
    input_matrix,
    kinetic_energy,
    mass_matrix,
    motor_currents,
    rotation_matrix,
    wheel_speeds,
)
from wheelsim.models.omni3_params import REFERENCE_OMNI3, REFERENCE_OMNI3_WITH_FRICTION, Omni3Disturbance, Omni3Params
from wheelsim.sim import SignalSpec, Simulator
from wheelsim.sim.integrators import METHODS, integrate_span

# ------------------------------------------------------------------ independent ingredients
#: wheel centres at 30, 150, 270 deg; each drives along the counter-clockwise tangent
ALPHA = np.radians([30.0, 150.0, 270.0])


def z_cross(vec):
    """z x (a, b) = (-b, a)."""
    return np.array([-vec[1], vec[0]])


def radius_eq7(phi, d_in, d_out):
    """Seed 000 eq. (7) by scanning the intervals over k."""
    for k in range(-40, 41):
        if np.pi / 8 + k * np.pi / 2 < phi <= 3 * np.pi / 8 + k * np.pi / 2:
            return d_in
        if -np.pi / 8 + k * np.pi / 2 < phi <= np.pi / 8 + k * np.pi / 2:
            return d_out
    raise AssertionError("angle outside the scanned range")


def radii_eq7(phis, d_in, d_out):
    """:func:`radius_eq7` on an array, interval by interval."""
    phis = np.asarray(phis, float)
    out = np.full(phis.shape, np.nan)
    for k in range(-40, 41):
        out[(np.pi / 8 + k * np.pi / 2 < phis) & (phis <= 3 * np.pi / 8 + k * np.pi / 2)] = d_in
        out[(-np.pi / 8 + k * np.pi / 2 < phis) & (phis <= np.pi / 8 + k * np.pi / 2)] = d_out
    assert not np.isnan(out).any()
    return out


def random_robot(rng, switching=True, equal_radii=False, friction=True, kt_equals_kb=False):
    """Random physical parameters (motor-shaft constants kept for the independent derivation)."""
    raw = dict(
        m=rng.uniform(3, 30), inertia=rng.uniform(0.05, 1.5), r=rng.uniform(0.02, 0.1),
        n=rng.uniform(5, 60), ra=rng.uniform(0.5, 8), kt=rng.uniform(0.005, 0.05),
        b0=rng.uniform(0, 2e-5), i0=rng.uniform(1e-7, 1e-5), vmax=rng.uniform(6, 24),
        bw=rng.uniform(0, 5e-3) if friction else 0.0, tc=rng.uniform(0, 0.1) if friction else 0.0,
        eps=rng.uniform(0.01, 1.0),
    )
    raw["kb"] = raw["kt"] if kt_equals_kb else raw["kt"] * rng.uniform(0.7, 1.3)
    base = rng.uniform(0.1, 0.3)
    half = 0.0 if equal_radii else rng.uniform(0.001, 0.01)
    raw["d_in"], raw["d_out"] = base - half, base + half
    motor = DCMotorParams.from_motor_shaft(
        resistance=raw["ra"], torque_constant=raw["kt"], back_emf_constant=raw["kb"], viscous_friction=raw["b0"],
        inertia=raw["i0"], gear_ratio=raw["n"], voltage_limit=raw["vmax"],
    )
    params = Omni3Params(
        mass=raw["m"], yaw_inertia=raw["inertia"], wheel_radius=raw["r"], contact_radius_inner=raw["d_in"],
        contact_radius_outer=raw["d_out"], motor=motor, contact_switching=switching,
        wheel_viscous_friction=raw["bw"], wheel_coulomb_friction=raw["tc"], coulomb_smoothing=raw["eps"],
    )
    return params, raw


def world_disturbance(t, const, step, t0, amp, freq, phase):
    return np.asarray(const) + (t >= t0) * np.asarray(step) + np.asarray(amp) * np.sin(2 * np.pi * np.asarray(freq) * t + np.asarray(phase))


def newton_euler(raw, x, u, radii, dist):
    """World accelerations and wheel speeds from per-wheel Newton-Euler in the body frame.

    Unknowns: body-component derivatives (v_x', v_y', w') and the traction forces f_i.
    Body:   m (v' + w z x v) = sum f_i d_i + F_b,   I w' = sum (p_i x f_i d_i)_z + tau.
    Wheel i (massless, torque balance at its axle): r f_i + tau_f,i = n tau_in, and the rotor
    I0 w_m' = k_t i - b0 w_m - tau_in with w_m = n w_i, w_i = d_i . (v + w z x p_i) / r.
    """
    c, s = np.cos(x[2]), np.sin(x[2])
    rot = np.array([[c, -s], [s, c]])
    v = rot.T @ x[3:5]
    w = x[5]
    m, inertia, r, n = raw["m"], raw["inertia"], raw["r"], raw["n"]
    a = np.zeros((6, 6))
    rhs = np.zeros(6)
    force_b = rot.T @ dist[:2]
    a[0, 0] = a[1, 1] = m
    a[2, 2] = inertia
    rhs[0] = force_b[0] + m * w * v[1]
    rhs[1] = force_b[1] - m * w * v[0]
    rhs[2] = dist[2]
    omega = np.zeros(3)
    for i in range(3):
        p_i = radii[i] * np.array([np.cos(ALPHA[i]), np.sin(ALPHA[i])])
        d_i = z_cross(p_i / np.linalg.norm(p_i))
        lever = d_i @ z_cross(p_i)  # d_i . (z x p_i)
        omega[i] = d_i @ (v + w * z_cross(p_i)) / r
        volts = np.clip(u[i], -raw["vmax"], raw["vmax"])
        current = (volts - raw["kb"] * n * omega[i]) / raw["ra"]
        tau_f = raw["bw"] * omega[i] + raw["tc"] * np.tanh(omega[i] / raw["eps"])
        a[0, 3 + i] = -d_i[0]
        a[1, 3 + i] = -d_i[1]
        a[2, 3 + i] = -(p_i[0] * d_i[1] - p_i[1] * d_i[0])
        a[3 + i, 0:2] = n**2 * raw["i0"] * d_i / r
        a[3 + i, 2] = n**2 * raw["i0"] * lever / r
        a[3 + i, 3 + i] = r
        rhs[3 + i] = n * raw["kt"] * current - n**2 * raw["b0"] * omega[i] - tau_f
    sol = np.linalg.solve(a, rhs)
    accel_body = np.array([sol[0] - w * v[1], sol[1] + w * v[0]])
    return np.concatenate([rot @ accel_body, [sol[2]]]), omega


def kinetic_energy_direct(raw, x, radii):
    """1/2 m |q'|^2 + 1/2 I theta'^2 + sum 1/2 I0 (n w_i)^2, wheel speeds from the contact points."""
    c, s = np.cos(x[..., 2]), np.sin(x[..., 2])
    vx = c * x[..., 3] + s * x[..., 4]
    vy = -s * x[..., 3] + c * x[..., 4]
    w = x[..., 5]
    omega = []
    for i in range(3):
        d = np.array([-np.sin(ALPHA[i]), np.cos(ALPHA[i])])
        omega.append((d[0] * vx + d[1] * vy + radii[..., i] * w) / raw["r"])  # d . (z x p) = L
    omega = np.stack(omega, -1)
    t = 0.5 * raw["m"] * (x[..., 3] ** 2 + x[..., 4] ** 2) + 0.5 * raw["inertia"] * w**2
    return t + 0.5 * raw["i0"] * raw["n"] ** 2 * np.sum(omega**2, -1), omega


def call_deriv(plant, t, x, u, fn=None):
    p = np.ascontiguousarray(plant.parameter_matrix(1)[0])
    out = np.zeros(9)
    (fn or plant.deriv)(float(t), np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), p, out)
    return out


def random_state(rng, scale=1.0):
    x = np.zeros(9)
    x[0:2] = rng.uniform(-3, 3, 2)
    x[2] = rng.uniform(-np.pi, np.pi)
    x[3:5] = rng.uniform(-1.5, 1.5, 2) * scale
    x[5] = rng.uniform(-4, 4) * scale
    x[6:9] = rng.uniform(-20, 20, 3)
    return x


# ------------------------------------------------------------------ Newton-Euler
@pytest.mark.parametrize("switching", [False, True])
def test_model_equals_newton_euler_in_body_frame(switching):
    """D_in = D_out (no switching) or switching on with the radii of eq. (7) written out here;
    random parameters, states, voltages (some beyond the limit), friction and disturbances."""
    rng = np.random.default_rng(7 + switching)
    for _ in range(60):
        params, raw = random_robot(rng, switching=switching, equal_radii=not switching)
        dist = dict(const=rng.normal(0, 5, 3), step=rng.normal(0, 5, 3), t0=rng.uniform(0, 2),
                    amp=rng.normal(0, 3, 3), freq=rng.uniform(0, 3, 3), phase=rng.uniform(-3, 3, 3))
        disturbance = Omni3Disturbance(constant=dist["const"], step=dist["step"], step_time=dist["t0"],
                                       sine_amplitude=dist["amp"], sine_frequency=dist["freq"],
                                       sine_phase=dist["phase"])
        plant = Omni3Plant(params, disturbance)
        x = random_state(rng)
        u = rng.uniform(-1.3, 1.3, 3) * raw["vmax"]
        t = rng.uniform(0, 3)
        radii = np.array([radius_eq7(phi, raw["d_in"], raw["d_out"]) for phi in x[6:9]])
        if not switching:
            assert np.all(radii == raw["d_in"])
        accel, omega = newton_euler(raw, x, u, radii, world_disturbance(t, **dist))
        out = call_deriv(plant, t, x, u)
        np.testing.assert_array_equal(out[0:3], x[3:6])
        scale = 1e-9 * (1.0 + np.max(np.abs(accel)))
        np.testing.assert_allclose(out[3:6], accel, rtol=1e-9, atol=scale)
        np.testing.assert_allclose(out[6:9], omega, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(wheel_speeds(params, x), omega, rtol=1e-10, atol=1e-10)


def test_matrix_helpers_reproduce_the_kernel():
    """q'' = M^-1 (B u - C q') with the numpy M, C, B equals the compiled derivative; M^-1 B = input_gain."""
    rng = np.random.default_rng(11)
    for _ in range(30):
        params, raw = random_robot(rng, switching=True, friction=False)
        x = random_state(rng)
        u = rng.uniform(-1, 1, 3) * raw["vmax"]
        out = call_deriv(Omni3Plant(params), 0.0, x, u)
        m = mass_matrix(params, x[2], x[6:9])
        c = coriolis_matrix(params, x[2], x[5], x[6:9])
        b = input_matrix(params, x[6:9])
        np.testing.assert_allclose(np.linalg.solve(m, b @ u - c @ x[3:6]), out[3:6], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(input_gain(params, x[2], x[6:9]), np.linalg.solve(m, b), rtol=1e-10, atol=1e-14)


def test_helpers_are_vectorised_over_the_batch():
    rng = np.random.default_rng(3)
    heading = rng.uniform(-3, 3, 5)
    rate = rng.uniform(-3, 3, 5)
    phis = rng.uniform(-9, 9, (5, 3))
    masses = rng.uniform(5, 15, 5)
    batched = dataclasses.replace(REFERENCE_OMNI3, mass=masses)
    m_all = mass_matrix(batched, heading, phis)
    c_all = coriolis_matrix(batched, heading, rate, phis)
    g_all = input_gain(batched, heading)
    assert m_all.shape == c_all.shape == g_all.shape == (5, 3, 3)
    for b in range(5):
        single = dataclasses.replace(REFERENCE_OMNI3, mass=masses[b])
        np.testing.assert_allclose(m_all[b], mass_matrix(single, heading[b], phis[b]), rtol=1e-14)
        np.testing.assert_allclose(c_all[b], coriolis_matrix(single, heading[b], rate[b], phis[b]), rtol=1e-14)
        np.testing.assert_allclose(g_all[b], input_gain(single, heading[b]), rtol=1e-13)
    # scalar parameters and a scalar heading give one matrix
    assert mass_matrix(REFERENCE_OMNI3, 0.3).shape == (3, 3)
    assert input_matrix(REFERENCE_OMNI3).shape == (3, 3)


# ------------------------------------------------------------------ structure of M, C, B
def test_mass_matrix_symmetric_positive_definite_and_energy():
    """M1 is SPD and is the Hessian of the kinetic energy; M = M1 R^T is not symmetric, but
    M R = M1 and the world inertia R M1 R^T = R M are; det M = det M1."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        params, raw = random_robot(rng, switching=True)
        phis = rng.uniform(-10, 10, 3)
        heading = rng.uniform(-np.pi, np.pi)
        m1 = body_mass_matrix(params, phis)
        np.testing.assert_array_equal(m1, m1.T)
        assert np.linalg.eigvalsh(m1).min() > 0
        m = mass_matrix(params, heading, phis)
        rot = rotation_matrix(heading)
        np.testing.assert_allclose(m @ rot, m1, rtol=1e-12, atol=1e-14)
        world = rot @ m
        np.testing.assert_allclose(world, world.T, rtol=1e-12, atol=1e-14)
        assert np.linalg.eigvalsh(0.5 * (world + world.T)).min() > 0
        assert np.linalg.det(m) == pytest.approx(np.linalg.det(m1), rel=1e-10)
        # 1/2 V^T M1 V is the kinetic energy of body plus rotors
        x = random_state(rng)
        x[6:9] = phis
        radii = np.array([radius_eq7(phi, raw["d_in"], raw["d_out"]) for phi in phis])
        t_direct, _ = kinetic_energy_direct(raw, x, radii)
        assert kinetic_energy(params, x) == pytest.approx(t_direct, rel=1e-12)
        # C1's Coriolis part does no work; the rest dissipates (b0 + k_t k_b / R_a) sum w_m^2
        v = np.array([np.cos(x[2]) * x[3] + np.sin(x[2]) * x[4], -np.sin(x[2]) * x[3] + np.cos(x[2]) * x[4], x[5]])
        _, omega = kinetic_energy_direct(raw, x, radii)
        loss = (raw["b0"] + raw["kt"] * raw["kb"] / raw["ra"]) * np.sum((raw["n"] * omega) ** 2)
        assert v @ body_coriolis_matrix(params, x[5], phis) @ v == pytest.approx(loss, rel=1e-10)
    # M is not symmetric at a general heading
    m = mass_matrix(REFERENCE_OMNI3, 0.7)
    assert np.max(np.abs(m - m.T)) > 1.0


def test_body_input_matrix_is_beta2_gamma_transpose():
    """B1 u is the generalised force of rim forces beta2 u_i along d_i with moment arms L_i."""
    params = REFERENCE_OMNI3
    phis = np.array([0.0, 0.5, 1.3])  # D_out, D_in, D_out
    radii = contact_radii(params, phis)
    np.testing.assert_array_equal(radii, [0.205, 0.195, 0.205])
    u = np.array([1.0, -2.0, 0.5])
    force = np.zeros(2)
    torque = 0.0
    for i in range(3):
        d = np.array([-np.sin(ALPHA[i]), np.cos(ALPHA[i])])
        force += params.beta2 * u[i] * d
        torque += params.beta2 * u[i] * radii[i]
    np.testing.assert_allclose(body_input_matrix(params, phis) @ u, [*force, torque], rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------ closed loops against closed forms
class Volts:
    name = "volts"
    latency = 0.0
    inputs = ()

    def __init__(self, v, period):
        self.v = np.asarray(v, float)
        self.period = period
        self.outputs = {"voltage": SignalSpec((3,), "V", ("u1", "u2", "u3"))}

    def reset(self, batch, rngs=None):
        return {"voltage": np.array(np.broadcast_to(self.v, (batch, 3)))}

    def update(self, t, state, bus):
        return self.reset(state.shape[0])


def simulate(plant, volts, duration, dt=1e-3, record_period=0.01, batch=1):
    sim = Simulator(plant, [Volts(volts, duration)], dt=dt, duration=duration, record_period=record_period)
    return sim.run(batch=batch)


@pytest.mark.parametrize("switching", [False, True])
def test_equal_voltages_spin_in_place(switching):
    """Equal voltages on a symmetric robot: no translation; theta' is first order with
    tau = (I_v + 3 L^2 beta0)/(3 L^2 beta1) and steady rate beta2 u / (beta1 L). With switching on
    and equal wheel angles every wheel sees the same radius at all times, so the robot stays symmetric."""
    params = dataclasses.replace(REFERENCE_OMNI3, contact_switching=switching)
    volts = 6.0
    res = simulate(Omni3Plant(params, initial_pose=(1.0, 0.0, 0.3)), [volts] * 3, duration=1.0)
    assert np.max(np.abs(res["state.x"] - 1.0)) < 1e-13
    assert np.max(np.abs(res["state.y"])) < 1e-13
    assert np.max(np.abs(res["state.x_dot"])) + np.max(np.abs(res["state.y_dot"])) < 1e-13
    if not switching:
        ell = params.base_radius
        tau = (params.yaw_inertia + 3 * ell**2 * params.beta0) / (3 * ell**2 * params.beta1)
        rate = params.beta2 * volts / (params.beta1 * ell)
        np.testing.assert_allclose(res["state.theta_dot"][0], rate * (1 - np.exp(-res.time / tau)), atol=1e-9)


def test_switching_breaks_symmetry_when_wheels_are_out_of_phase():
    res = simulate(Omni3Plant(REFERENCE_OMNI3, initial_wheel_angles=(0.0, 0.5, 1.0)), [6.0] * 3, duration=1.0)
    assert np.max(np.hypot(res["state.x"], res["state.y"])) > 1e-4


def test_constant_world_force_drifts_at_closed_form_speed():
    """Zero voltage (motors short-circuited) and a constant world force at the centre: the robot
    slides along the force at |F| / (1.5 beta1') whatever its heading, and does not turn."""
    params = dataclasses.replace(REFERENCE_OMNI3, contact_switching=False, wheel_viscous_friction=1e-3)
    force = np.array([3.0, -4.0, 0.0])
    plant = Omni3Plant(params, Omni3Disturbance(constant=force), initial_pose=(0.0, 0.0, np.pi / 3))
    res = simulate(plant, [0.0] * 3, duration=6.0, record_period=0.5)
    beta1 = params.beta1 + params.wheel_viscous_friction / params.wheel_radius**2
    np.testing.assert_allclose(res["state.x_dot"][0, -1], force[0] / (1.5 * beta1), rtol=1e-6)
    np.testing.assert_allclose(res["state.y_dot"][0, -1], force[1] / (1.5 * beta1), rtol=1e-6)
    assert np.max(np.abs(res["state.theta"] - np.pi / 3)) < 1e-12


def test_disturbance_shapes_enter_as_world_forces():
    """Acceleration with minus without the disturbance is R M1^-1 R^T d(t), for a step at t0 and a sinusoid."""
    params = dataclasses.replace(REFERENCE_OMNI3_WITH_FRICTION, contact_switching=True)
    spec = dict(const=[0.5, 0.0, 0.1], step=[2.0, -1.0, 0.3], t0=0.25, amp=[1.0, 2.0, 0.2],
                freq=[1.0, 0.5, 3.0], phase=[0.0, 1.0, -0.5])
    disturbance = Omni3Disturbance(constant=spec["const"], step=spec["step"], step_time=spec["t0"],
                                   sine_amplitude=spec["amp"], sine_frequency=spec["freq"], sine_phase=spec["phase"])
    rng = np.random.default_rng(2)
    x = random_state(rng)
    u = np.array([3.0, -2.0, 5.0])
    for t in [0.0, 0.2499, 0.25, 0.4, 1.7]:
        d = world_disturbance(t, **spec)
        np.testing.assert_allclose(disturbance.evaluate(t)[0], d, rtol=1e-14)
        with_d = call_deriv(Omni3Plant(params, disturbance), t, x, u)
        without = call_deriv(Omni3Plant(params), t, x, u)
        rot = rotation_matrix(x[2])
        expected = rot @ np.linalg.solve(body_mass_matrix(params, x[6:9]), rot.T @ d)
        np.testing.assert_allclose(with_d[3:6] - without[3:6], expected, rtol=1e-8, atol=1e-12)
    # the step is on from t0 (inclusive)
    assert disturbance.evaluate(0.25)[0, 0] - disturbance.evaluate(0.2499999)[0, 0] == pytest.approx(2.0, abs=1e-5)


def test_voltages_are_clipped_to_the_motor_limit():
    rng = np.random.default_rng(4)
    x = random_state(rng)
    plant = Omni3Plant(REFERENCE_OMNI3)
    np.testing.assert_array_equal(call_deriv(plant, 0, x, [30.0, -50.0, 3.0]), call_deriv(plant, 0, x, [12.0, -12.0, 3.0]))


# ------------------------------------------------------------------ energy
def integrate_piecewise(plant, voltages, span_steps, dt):
    """Integrate with the engine's integrate_span, the input held over each span; record every step."""
    x = np.ascontiguousarray(plant.initial_state(1))
    p = np.ascontiguousarray(plant.parameter_matrix(1))
    n = span_steps * len(voltages)
    rec = np.full((1, n + 1, 9), np.nan)
    rec[:, 0] = x
    fail = np.full(1, -1, dtype=np.int64)
    bound = np.full(9, np.inf)
    for j, volts in enumerate(voltages):
        u = np.ascontiguousarray(np.asarray(volts, float)[None, :])
        integrate_span(plant.deriv, METHODS["rk4"], x, u, p, j * span_steps, span_steps, dt, bound, rec, 1, fail)
    assert fail[0] == -1
    inputs = np.repeat(np.asarray(voltages, float), span_steps, axis=0)
    inputs = np.vstack([inputs, inputs[-1:]])  # the input held at each recorded sample
    return rec[0], inputs


ENERGY_DIST = dict(const=[1.0, -2.0, 0.05], step=[3.0, 1.0, -0.2], t0=0.5, amp=[4.0, 2.0, 0.3],
                   freq=[2.0, 1.3, 0.7], phase=[0.3, 0.0, 1.0])
ENERGY_VOLTS = [[6.0, -3.0, 4.0], [-5.0, 8.0, 2.0], [2.0, 2.0, 9.0], [-7.0, -1.0, -4.0]]


def energy_run(kt_equals_kb, switching):
    rng = np.random.default_rng(21)
    params, raw = random_robot(rng, switching=switching, kt_equals_kb=kt_equals_kb)
    params = dataclasses.replace(params, motor=dataclasses.replace(params.motor, voltage_limit=np.inf))
    dist = Omni3Disturbance(constant=ENERGY_DIST["const"], step=ENERGY_DIST["step"], step_time=ENERGY_DIST["t0"],
                            sine_amplitude=ENERGY_DIST["amp"], sine_frequency=ENERGY_DIST["freq"],
                            sine_phase=ENERGY_DIST["phase"])
    plant = Omni3Plant(params, dist, initial_velocity=(0.3, -0.2, 1.0), initial_wheel_angles=(0.1, 0.9, -0.4))
    dt, span = 1e-4, 2500
    states, inputs = integrate_piecewise(plant, ENERGY_VOLTS, span, dt)
    t = np.arange(states.shape[0]) * dt
    if switching:
        radii = radii_eq7(states[:, 6:9], raw["d_in"], raw["d_out"])
    else:
        radii = np.full((len(t), 3), 0.5 * (raw["d_in"] + raw["d_out"]))
    energy, omega = kinetic_energy_direct(raw, states, radii)
    w_m = raw["n"] * omega
    current = (inputs - raw["kb"] * w_m) / raw["ra"]
    friction_loss = np.sum(raw["bw"] * omega**2 + raw["tc"] * np.tanh(omega / raw["eps"]) * omega, -1)
    d = np.array([world_disturbance(tk, **ENERGY_DIST) for tk in t])
    external = d[:, 0] * states[:, 3] + d[:, 1] * states[:, 4] + d[:, 2] * states[:, 5]
    k = np.arange(1, len(t) - 1)
    keep = np.ones(len(k), bool)
    for j in range(1, len(ENERGY_VOLTS)):  # input changes
        keep &= np.abs(k - j * span) > 1
    keep &= np.abs(t[k] - ENERGY_DIST["t0"]) > 2 * dt  # disturbance step
    if switching:  # T jumps where a contact radius switches; the balance holds between switches
        same = np.all(radii[k - 1] == radii[k + 1], -1) & np.all(radii[k] == radii[k + 1], -1)
        assert (~same).sum() > 4  # there are switches in this run
        keep &= same
    k = k[keep]
    dtdt = (energy[k + 1] - energy[k - 1]) / (2 * dt)
    return dict(params=params, raw=raw, states=states, inputs=inputs, k=k, dtdt=dtdt, w_m=w_m, current=current,
                friction_loss=friction_loss, external=external, energy=energy, radii=radii)


@pytest.mark.parametrize("switching", [False, True])
def test_mechanical_energy_balance_along_trajectory(switching):
    """dT/dt = sum (k_t i w_m - b0 w_m^2) - wheel friction losses + disturbance power, any k_t, k_b."""
    e = energy_run(kt_equals_kb=False, switching=switching)
    raw, k = e["raw"], e["k"]
    assert raw["kt"] != raw["kb"]
    power = (np.sum(raw["kt"] * e["current"] * e["w_m"] - raw["b0"] * e["w_m"] ** 2, -1)
             - e["friction_loss"] + e["external"])
    scale = np.max(np.abs(power[k]))
    assert scale > 1.0
    np.testing.assert_allclose(e["dtdt"], power[k], atol=2e-6 * scale)
    # the helper's energy and currents agree with the independent ones
    np.testing.assert_allclose(kinetic_energy(e["params"], e["states"]), e["energy"], rtol=1e-12)
    np.testing.assert_allclose(motor_currents(e["params"], e["states"], e["inputs"]), e["current"], rtol=1e-10, atol=1e-12)


def test_electrical_energy_balance_needs_kt_equal_kb():
    """sum u i = sum R_a i^2 + losses + dT/dt holds for k_t = k_b; otherwise it is off by (k_t - k_b) sum i w_m."""
    for equal in (True, False):
        e = energy_run(kt_equals_kb=equal, switching=False)
        raw, k = e["raw"], e["k"]
        electrical = np.sum(e["inputs"] * e["current"], -1)
        losses = (np.sum(raw["ra"] * e["current"] ** 2 + raw["b0"] * e["w_m"] ** 2, -1)
                  + e["friction_loss"] - e["external"])
        residual = electrical[k] - losses[k] - e["dtdt"]
        scale = np.max(np.abs(electrical[k]))
        expected = (raw["kb"] - raw["kt"]) * np.sum(e["current"] * e["w_m"], -1)[k]
        if equal:
            assert np.max(np.abs(residual)) < 2e-6 * scale
        else:
            assert np.max(np.abs(expected)) > 1e-2 * scale
            np.testing.assert_allclose(residual, expected, atol=2e-6 * scale)


# ------------------------------------------------------------------ eq. (7)
def test_switching_radius_follows_eq7_on_a_sweep():
    d_in, d_out = 0.195, 0.205
    phis = np.linspace(-4 * np.pi, 4 * np.pi, 4001) + 1e-7  # off the interval ends
    expected = np.array([radius_eq7(phi, d_in, d_out) for phi in phis])
    np.testing.assert_array_equal(contact_radius(phis, d_in, d_out), expected)
    # both rows are used, each on half the angles
    assert abs(np.mean(expected == d_in) - 0.5) < 0.01
    # on either side of the interval ends
    for k in range(-3, 4):
        base = k * np.pi / 2
        for end, left, right in [(np.pi / 8, d_out, d_in), (3 * np.pi / 8, d_in, d_out)]:
            assert contact_radius(base + end - 1e-9, d_in, d_out) == left
            assert contact_radius(base + end + 1e-9, d_in, d_out) == right
    # the compiled kernel switches with the wheel angle too: with V = (0, 0, 1), r phi_i' = L_i
    plant = Omni3Plant(REFERENCE_OMNI3)
    rng = np.random.default_rng(8)
    for _ in range(200):
        x = np.zeros(9)
        x[5] = 1.0
        x[6:9] = rng.uniform(-30, 30, 3)
        out = call_deriv(plant, 0.0, x, np.zeros(3))
        want = [radius_eq7(phi, d_in, d_out) for phi in x[6:9]]
        np.testing.assert_allclose(out[6:9] * REFERENCE_OMNI3.wheel_radius, want, rtol=1e-14)
        np.testing.assert_allclose(contact_radii(REFERENCE_OMNI3, x[6:9]), want, rtol=0)


def test_switching_off_gives_the_mean_radius():
    params = dataclasses.replace(REFERENCE_OMNI3, contact_switching=False)
    phis = np.random.default_rng(1).uniform(-10, 10, (50, 3))
    np.testing.assert_allclose(contact_radii(params, phis), 0.2, rtol=1e-15)
    plant = Omni3Plant(params)
    for row in phis[:10]:
        x = np.zeros(9)
        x[5] = 1.0
        x[6:9] = row
        np.testing.assert_allclose(call_deriv(plant, 0.0, x, np.zeros(3))[6:9] * 0.05, 0.2, rtol=1e-14)
    # switching with D_in = D_out is the same model, bit for bit
    same = dataclasses.replace(REFERENCE_OMNI3, contact_radius_inner=0.2, contact_radius_outer=0.2)
    x = random_state(np.random.default_rng(9))
    np.testing.assert_array_equal(call_deriv(Omni3Plant(same), 0.3, x, [1.0, 2.0, 3.0]),
                                  call_deriv(plant, 0.3, x, [1.0, 2.0, 3.0]))


# ------------------------------------------------------------------ batches
def test_batch_equals_single_runs_bitwise():
    batch = 4
    rng = np.random.default_rng(12)
    mass = rng.uniform(8, 12, batch)
    inertia = rng.uniform(0.2, 0.3, batch)
    resistance = rng.uniform(2.2, 2.8, batch)
    d_in = rng.uniform(0.19, 0.199, batch)
    const = rng.normal(0, 2, (batch, 3))
    t0 = rng.uniform(0.1, 0.5, batch)
    phis = rng.uniform(-1, 1, (batch, 3))
    volts = rng.uniform(-10, 10, (batch, 3))
    pose = rng.uniform(-1, 1, (batch, 3))

    def build(sel):
        params = dataclasses.replace(
            REFERENCE_OMNI3_WITH_FRICTION, mass=mass[sel], yaw_inertia=inertia[sel], contact_radius_inner=d_in[sel],
            motor=dataclasses.replace(REFERENCE_OMNI3.motor, resistance=resistance[sel]),
        )
        dist = Omni3Disturbance(constant=const[sel], step=(1.0, 0.0, 0.1), step_time=t0[sel],
                                sine_amplitude=(0.5, 0.5, 0.0), sine_frequency=(2.0, 1.0, 0.0))
        return Omni3Plant(params, dist, initial_pose=pose[sel], initial_wheel_angles=phis[sel])

    everything = slice(None)
    res = simulate(build(everything), volts, duration=1.0, record_period=0.05, batch=batch)
    for b in range(batch):
        single = simulate(build(b), volts[b], duration=1.0, record_period=0.05)
        np.testing.assert_array_equal(res["state"][b], single["state"][0])


def test_per_run_sizes_must_agree():
    with pytest.raises(ModelError):
        dataclasses.replace(REFERENCE_OMNI3, mass=np.ones(2), yaw_inertia=np.ones(3))
    with pytest.raises(ModelError):
        Omni3Disturbance(constant=np.zeros((2, 3)), step_time=np.zeros(3))
    params = dataclasses.replace(REFERENCE_OMNI3, mass=np.array([9.0, 11.0]))
    assert params.batch_size == 2 and REFERENCE_OMNI3.batch_size is None
    with pytest.raises(ModelError):
        params.vector(3)
    with pytest.raises(ModelError):
        Omni3Disturbance(constant=np.zeros((2, 3))).vector(3)


@pytest.mark.parametrize(
    "change",
    [dict(mass=0.0), dict(mass=-1.0), dict(yaw_inertia=0.0), dict(wheel_radius=-0.05),
     dict(contact_radius_inner=0.0), dict(contact_radius_inner=0.21), dict(wheel_coulomb_friction=-0.1),
     dict(wheel_viscous_friction=-1.0), dict(coulomb_smoothing=0.0), dict(mass=np.array([10.0, -1.0])),
     dict(contact_switching="yes"), dict(mass=np.nan)],
)
def test_bad_parameters_raise_model_error(change):
    with pytest.raises(ModelError):
        dataclasses.replace(REFERENCE_OMNI3, **change)


@pytest.mark.parametrize(
    "kwargs",
    [dict(constant=(1.0, 2.0)), dict(step=np.zeros((2, 2))), dict(sine_frequency=(-1.0, 0.0, 0.0)),
     dict(step_time=np.zeros((2, 2))), dict(sine_amplitude=(np.inf, 0.0, 0.0))],
)
def test_bad_disturbance_raises_model_error(kwargs):
    with pytest.raises(ModelError):
        Omni3Disturbance(**kwargs)


# ------------------------------------------------------------------ eq. (16)
def test_reference_robot_numbers():
    """The documented derived numbers of REFERENCE_OMNI3 (docs/omni3_model.md)."""
    p = REFERENCE_OMNI3
    assert p.beta0 == pytest.approx(19**2 * 3.8e-6 / 0.05**2)
    assert p.beta1 == pytest.approx(19**2 * (4.4e-6 + 0.0185**2 / 2.5) / 0.05**2)
    assert p.beta2 == pytest.approx(19 * 0.0185 / (0.05 * 2.5))
    assert (p.mass + 1.5 * p.beta0) / (1.5 * p.beta1) == pytest.approx(0.354, abs=1e-3)
    assert p.base_radius == pytest.approx(0.2)


def test_lumped_model_differs_from_full_by_the_rotor_coupling_term():
    """Without switching and Coulomb friction, full - eq. (16) = (1.5 beta0 / (m + 1.5 beta0)) theta' J q'_xy
    in the translation rows and 0 in the rotation row, at any state."""
    rng = np.random.default_rng(14)
    for _ in range(40):
        params, raw = random_robot(rng, switching=False, friction=False)
        params = dataclasses.replace(params, wheel_viscous_friction=raw["bw"] + 1e-3)
        x = random_state(rng)
        u = rng.uniform(-1, 1, 3) * raw["vmax"]
        full = call_deriv(Omni3Plant(params), 0.0, x, u)
        lumped = call_deriv(Omni3LumpedPlant(params), 0.0, x, u)
        coupling = 1.5 * params.beta0 / (params.mass + 1.5 * params.beta0) * x[5] * np.array([-x[4], x[3]])
        scale = 1e-9 * (1 + np.max(np.abs(full)))
        np.testing.assert_allclose(full[3:5] - lumped[3:5], coupling, atol=scale)
        np.testing.assert_allclose(full[5], lumped[5], atol=scale)
        np.testing.assert_allclose(full[6:9], lumped[6:9], atol=1e-12 * (1 + np.max(np.abs(full[6:9]))))
        np.testing.assert_array_equal(full[0:3], lumped[0:3])


def test_lumped_coefficients_by_hand():
    p = dataclasses.replace(REFERENCE_OMNI3, contact_switching=False)
    co = lumped_coefficients(p)
    m_t = p.mass + 1.5 * p.beta0
    assert co.a1 == co.a2 == pytest.approx(-1.5 * p.beta1 / m_t)
    assert co.b1 == co.b2 == pytest.approx(p.beta2 / (2 * m_t))
    i_t = p.yaw_inertia + 3 * 0.2**2 * p.beta0
    assert co.a3 == pytest.approx(-3 * 0.2**2 * p.beta1 / i_t)
    assert co.b3 == pytest.approx(p.beta2 * 0.2 / i_t)
    # the seed numbers the wheels as its eq. (13) (wheel 1 along body x): our u = (u2, u3, u1) of the seed.
    # Its corrected Y row, 2 sin u1 + (-sin + sqrt3 cos) u2 + (-sin - sqrt3 cos) u3, with our ordering:
    th = 0.4
    seed_u = np.array([1.0, -2.0, 0.5])
    ours = seed_u[[1, 2, 0]]
    x = np.zeros(9)
    x[2] = th
    got = call_deriv(Omni3LumpedPlant(p), 0.0, x, ours)
    s, c = np.sin(th), np.cos(th)
    seed_y = co.b2 * (2 * s * seed_u[0] + (-s + np.sqrt(3) * c) * seed_u[1] + (-s - np.sqrt(3) * c) * seed_u[2])
    seed_x = co.b1 * (2 * c * seed_u[0] + (-c - np.sqrt(3) * s) * seed_u[1] + (-c + np.sqrt(3) * s) * seed_u[2])
    assert got[4] == pytest.approx(seed_y, rel=1e-12)
    assert got[3] == pytest.approx(seed_x, rel=1e-12)


def test_lumped_model_tracks_full_model_in_its_regime():
    """Trajectories: identical (to rounding) in pure translation (sum u = 0, theta' = 0), close at a
    slow turn, and the gap scales with the rotor inertia beta0 (the neglected coupling)."""
    params = dataclasses.replace(REFERENCE_OMNI3, contact_switching=False)
    kw = dict(initial_pose=(1.0, 0.0, 0.7), initial_velocity=(0.2, -0.1, 0.0))
    translate = [4.0, -6.0, 2.0]
    full = simulate(Omni3Plant(params, **kw), translate, duration=2.0)
    lumped = simulate(Omni3LumpedPlant(params, **kw), translate, duration=2.0)
    assert np.max(np.abs(full["state"] - lumped["state"])) < 1e-11
    assert np.all(full["state.theta"] == 0.7)
    # slow turn: sum u small
    turn = [4.0, -5.5, 2.0]

    def gap(p):
        f = simulate(Omni3Plant(p, **kw), turn, duration=2.0)
        g = simulate(Omni3LumpedPlant(p, **kw), turn, duration=2.0)
        travel = np.max(np.hypot(f["state.x"] - 1.0, f["state.y"]))
        np.testing.assert_allclose(f["state.theta"], g["state.theta"], atol=1e-11)
        assert np.max(np.abs(f["state.theta_dot"])) < 0.5
        return np.max(np.hypot(f["state.x"] - g["state.x"], f["state.y"] - g["state.y"])) / travel

    ref = gap(params)
    assert 1e-5 < ref < 0.01
    light = dataclasses.replace(params, motor=dataclasses.replace(params.motor, inertia=params.motor.inertia / 10))
    assert gap(light) == pytest.approx(ref / 10, rel=0.15)


def test_lumped_plant_is_the_registered_kernel():
    assert Omni3LumpedPlant.deriv is omni3_lumped_deriv
    assert Omni3Plant.deriv is omni3_deriv
    plant = Omni3Plant()
    assert plant.parameter_matrix(3).shape == (3, 31)
    assert len(plant.state_names) == len(plant.state_units) == plant.initial_state(2).shape[1] == 9


def test_coulomb_friction_holds_a_small_force_and_yields_to_a_large_one():
    """Smoothed Coulomb friction at dt = 1 ms (stable, see the docs' step bound): a 1 N push along
    body x stays below the breakaway force 2 tau_c / r = 2 N (wheel 3 along x, wheels 1 and 2 at
    half its lever), so the robot only creeps; a 5 N push makes it slide."""
    params = dataclasses.replace(REFERENCE_OMNI3_WITH_FRICTION, contact_switching=False)
    speeds = {}
    for push in (1.0, 5.0):
        res = simulate(Omni3Plant(params, Omni3Disturbance(constant=(push, 0.0, 0.0))), [0.0] * 3, duration=3.0)
        speeds[push] = np.hypot(res["state.x_dot"][0], res["state.y_dot"][0])
        assert np.all(np.isfinite(res["state"]))
    assert speeds[1.0].max() < 1e-3
    assert speeds[5.0][-1] > 0.05


def test_lumped_plant_fuses_and_equals_the_python_path_bitwise():
    """The lumped plant is a compiled plant too: with a kernel-block voltage source the loop
    compiler inlines omni3_lumped_rhs, and the result equals the engine's cfunc path bitwise."""
    from wheelsim.planning.setpoints import Setpoint

    results = {}
    for path in ("fused", "python"):
        volts = Setpoint([[4.0, -5.5, 2.0], [6.0, 6.0, 6.0], [-3.0, 1.0, 9.0]], period=0.01, times=[0.0, 0.2, 0.35],
                         output="voltage", unit="V")
        sim = Simulator(Omni3LumpedPlant(REFERENCE_OMNI3, initial_pose=(0.2, -0.1, 0.3)), [volts],
                        dt=1e-3, duration=0.5, record_period=0.01, path=path)
        results[path] = sim.run(batch=2)
        assert results[path].meta["path"] == path
    fused, python = results["fused"], results["python"]
    assert set(fused.signals) == set(python.signals)
    for key in fused.signals:
        assert np.array_equal(fused.signals[key], python.signals[key]), key
    assert np.ptp(fused["state.theta_dot"]) > 0.1  # the voltages moved the robot


def test_lumped_coefficients_are_checked_against_their_layout():
    from wheelsim.models._params import ParameterBoundError

    co = lumped_coefficients(REFERENCE_OMNI3)
    with pytest.raises(ParameterBoundError, match="omni3_lumped b3 must be finite and > 0"):
        dataclasses.replace(co, b3=-np.asarray(co.b3))
    with pytest.raises(ParameterBoundError, match="a1 must be finite and <= 0"):
        dataclasses.replace(co, a1=np.abs(co.a1) + 1.0)
