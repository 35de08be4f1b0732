"""DC motor (seed 001 eqs. 1-10) against its closed-form first-order response."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wheelsim.errors import ModelError
from wheelsim.models.motor import SEED001_LEFT_MOTOR, DCMotorParams, MotorPlant
from wheelsim.sim import Simulator

M = SEED001_LEFT_MOTOR
DT = 1e-3


def closed_form(params, volts, load=0.0):
    """w_ss and T from the raw constants: (J s + B + K_t K_e / R_a) w = K_t V / R_a - tau."""
    ra, kt, ke, b, j = (params.resistance, params.torque_constant, params.back_emf_constant,
                        params.viscous_friction, params.inertia)
    w_ss = (kt * np.asarray(volts) - ra * load) / (ra * b + kt * ke)
    tau = j / (b + kt * ke / ra)
    return w_ss, tau


def run_motor(blocks, params, volts, duration, load=0.0, w0=0.0, record_period=0.01):
    volts = np.atleast_1d(np.asarray(volts, float))
    plant = MotorPlant(params, load_torque=load, initial_speed=w0)
    sim = Simulator(plant, [blocks.Constant("voltage", volts[:, None], period=duration)], dt=DT,
                    duration=duration, record_period=record_period)
    return sim.run(batch=len(volts))


def test_steady_state_speed_closed_form(blocks):
    volts = np.array([1.0, 5.0, -3.0, 10.0])
    w_ss, tau = closed_form(M, volts)
    res = run_motor(blocks, M, volts, duration=round(30 * tau, 1))
    np.testing.assert_allclose(res["state.speed"][:, -1], w_ss, rtol=1e-9)
    # the textbook numbers of seed 001: about 1.87 (rad/s)/V and 0.62 s
    assert w_ss[0] == pytest.approx(1.87, abs=0.01)
    assert tau == pytest.approx(0.626, abs=0.005)


def test_exponential_approach_and_angle(blocks):
    volts = 6.0
    w_ss, tau = closed_form(M, volts)
    res = run_motor(blocks, M, [volts], duration=3.0)
    t = res.time
    np.testing.assert_allclose(res["state.speed"][0], w_ss * (1 - np.exp(-t / tau)), rtol=0, atol=1e-9)
    # phi = int w = w_ss (t - tau (1 - exp(-t / tau)))
    np.testing.assert_allclose(res["state.angle"][0], w_ss * (t - tau * (1 - np.exp(-t / tau))), atol=1e-9)
    # at t = tau the speed is (1 - 1/e) of the way (seed 001 eq. 9's definition of t_m, run-up form)
    idx = [np.argmin(abs(t - s)) for s in (0.2, 0.5, 1.0, 2.0)]
    for i in idx:
        assert res["state.speed"][0, i] == pytest.approx(w_ss * (1 - np.exp(-t[i] / tau)), rel=1e-8)


def test_run_down_from_initial_speed(blocks):
    """V = 0 from w0: J w' + (B + K_t K_e / R_a) w = 0, so w = w0 exp(-t / T)."""
    _, tau = closed_form(M, 0.0)
    res = run_motor(blocks, M, [0.0], duration=2.0, w0=15.0)
    np.testing.assert_allclose(res["state.speed"][0], 15.0 * np.exp(-res.time / tau), atol=1e-9)


def test_load_torque_lowers_steady_state(blocks):
    load = 5e-3
    w_ss, tau = closed_form(M, 8.0, load)
    res = run_motor(blocks, M, [8.0], duration=round(30 * tau, 1), load=load)
    assert res["state.speed"][0, -1] == pytest.approx(w_ss, rel=1e-9)
    assert w_ss < closed_form(M, 8.0)[0]


def test_voltage_beyond_limit_is_clipped(blocks):
    w_lim, tau = closed_form(M, M.voltage_limit)
    res = run_motor(blocks, M, [100.0, -100.0], duration=round(30 * tau, 1))
    np.testing.assert_allclose(res["state.speed"][:, -1], [w_lim, -w_lim], rtol=1e-9)


def test_per_run_parameters(blocks):
    inertia = np.array([1e-3, 2e-3, 4e-3])
    params = dataclasses.replace(M, inertia=inertia)
    res = run_motor(blocks, params, [5.0, 5.0, 5.0], duration=1.0)
    for b, j in enumerate(inertia):
        w_ss, tau = closed_form(dataclasses.replace(M, inertia=float(j)), 5.0)
        np.testing.assert_allclose(res["state.speed"][b], w_ss * (1 - np.exp(-res.time / tau)), atol=1e-9)


def test_derived_properties_match_closed_form():
    w_ss, tau = closed_form(M, 1.0)
    assert M.dc_gain == pytest.approx(w_ss, rel=1e-14)
    assert M.time_constant == pytest.approx(tau, rel=1e-14)
    assert M.steady_state_speed(4.0) == pytest.approx(4.0 * w_ss, rel=1e-14)
    # current from eq. 1: at steady state K_t i = B w (seed 001 eq. 6 rearranged)
    i = M.current(4.0, 4.0 * w_ss)
    assert M.torque_constant * i == pytest.approx(M.viscous_friction * 4.0 * w_ss, rel=1e-12)


def test_seed001_table1_constants():
    """REFERENCES.md: K_t / R_a = 4.634e-3 and K_t K_e / R_a = 1.62e-5 (to the printed digits)."""
    assert M.torque_constant / M.resistance == pytest.approx(4.634e-3, rel=1e-9)
    assert M.torque_constant * M.back_emf_constant / M.resistance == pytest.approx(1.62e-5, rel=2e-3)


def test_from_motor_shaft_conversion():
    """A motor-shaft model and its wheel-side conversion describe the same machine:
    wheel speed = motor speed / n, same time constant."""
    n = 64.0
    ra, kt, ke, b, j = 2.0, 9e-3, 9e-3, 1e-6, 4e-7
    wheel = DCMotorParams.from_motor_shaft(ra, kt, ke, b, j, n)
    motor = DCMotorParams(ra, kt, ke, b, j)
    w_motor, tau_motor = closed_form(motor, 12.0)
    w_wheel, tau_wheel = closed_form(wheel, 12.0)
    assert w_wheel == pytest.approx(w_motor / n, rel=1e-12)
    assert tau_wheel == pytest.approx(tau_motor, rel=1e-12)
    assert wheel.gear_ratio == n


@pytest.mark.parametrize(
    "field, value",
    [("resistance", -1.0), ("resistance", 0.0), ("torque_constant", 0.0), ("back_emf_constant", -1e-3),
     ("viscous_friction", -1e-4), ("inertia", 0.0), ("gear_ratio", -64.0), ("voltage_limit", 0.0),
     ("inertia", np.array([1e-3, -1e-3]))],
)
def test_bad_parameters_raise_model_error(field, value):
    with pytest.raises(ModelError):
        dataclasses.replace(M, **{field: value})


def test_mismatched_batch_sizes_raise_model_error():
    with pytest.raises(ModelError):
        dataclasses.replace(M, inertia=np.ones(3) * 1e-3, resistance=np.ones(2))
    with pytest.raises(ModelError):
        dataclasses.replace(M, inertia=np.ones(3) * 1e-3).vector(4)


@pytest.mark.parametrize("plant_class", ["motor", "bench"])
def test_rhs_is_the_arithmetic_deriv_wraps(plant_class):
    """The fused loop inlines ``rhs``, the engine calls ``deriv``: the same numbers, bit for bit."""
    from numba import njit

    from wheelsim.models.motor import BenchMotorPlant, bench_motor_deriv, bench_motor_rhs, motor_deriv, motor_rhs

    rhs, deriv, plant = ((motor_rhs, motor_deriv, MotorPlant(SEED001_LEFT_MOTOR, load_torque=1e-3)) if plant_class == "motor"
                         else (bench_motor_rhs, bench_motor_deriv, BenchMotorPlant(SEED001_LEFT_MOTOR, load_torque=1e-3)))
    assert plant.rhs is rhs
    call = njit(lambda f, x, u, p, out: f(0.0, x, u, p, out))
    p = plant.parameter_matrix(1)[0]
    rng = np.random.default_rng(4)
    for _ in range(50):
        x = rng.normal(0.0, 10.0, 2)
        u = np.array([rng.normal(0.0, 20.0), float(rng.integers(0, 2))])[: plant.input_size]
        a, b = np.empty(2), np.empty(2)
        rhs(0.0, x, u, p, a)
        call(deriv, x, u, p, b)
        assert np.array_equal(a, b)


@pytest.mark.parametrize("batch", [1, 5])
def test_motor_loop_fuses_and_equals_the_python_engine(batch):
    from wheelsim.planning.setpoints import Setpoint

    params = dataclasses.replace(SEED001_LEFT_MOTOR, inertia=np.linspace(1.2e-3, 1.9e-3, batch))
    voltage = Setpoint([[4.0], [-12.0], [7.5]], 0.01, times=[0.0, 0.4, 0.9], output="voltage", unit="V")
    runs = {path: Simulator(MotorPlant(params, initial_speed=0.5), [voltage], dt=1e-3, duration=1.5, record_period=0.002,
                            path=path).run(batch=batch) for path in ("auto", "python")}
    assert runs["auto"].meta["path"] == "fused" and runs["python"].meta["path"] == "python"
    for name in runs["auto"].signals:
        assert np.array_equal(runs["auto"][name], runs["python"][name]), name
    assert np.all(runs["auto"]["state.speed"][:, 0] == 0.5)
    assert batch == 1 or np.ptp(runs["auto"]["state.speed"][:, -1]) > 0  # the per-run inertias really differ
