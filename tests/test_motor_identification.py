"""Motor identification (seed 001 eqs. 6-9): closed forms, synthetic exponentials, the simulated bench."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.control.open_loop import BenchCommand
from wheelsim.experiments.motor_bench import bench_records, identify_records, simulate_bench
from wheelsim.experiments.motor_identification import bench_batch
from wheelsim.experiments.motor_identification_schema import (
    SEED001_TABLE1,
    EncoderSection,
    pwm_to_voltage,
    sensor_error_pct,
)
from wheelsim.models.motor import SEED001_LEFT_MOTOR, BenchMotorPlant, DCMotorParams
from wheelsim.models.motor_identification import (
    identify_motor,
    inertia_from_run_down,
    run_down_time_constant,
    viscous_friction_from_steady_state,
    voltage_segments,
)
from wheelsim.scenario import run_scenario, scenario_from_dict
from wheelsim.scenario.schema import SimSettings
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sim import Simulator

#: a motor unlike seed 001's, so nothing below leans on its particular numbers
OTHER = DCMotorParams(resistance=0.8, torque_constant=0.05, back_emf_constant=0.045, viscous_friction=4e-3,
                      inertia=2e-3, gear_ratio=20.0, voltage_limit=24.0)


def exact_speed(params, volts, t_on, t_off, time):
    """Closed-form speed of a step (0 -> V at t_on) and an open-armature run-down from t_off."""
    k = float(params.dc_gain)
    T = float(params.time_constant)
    w = np.where(time >= t_on, k * volts * (1 - np.exp(-(time - t_on) / T)), 0.0)
    w_off = k * volts * (1 - np.exp(-(t_off - t_on) / T))
    tau_open = float(params.inertia / params.viscous_friction)
    return np.where(time >= t_off, w_off * np.exp(-(time - t_off) / tau_open), w), tau_open


# ---------------------------------------------------------------------------------------- eqs. (6), (9)
def test_eq6_returns_the_viscous_friction_of_an_exact_steady_state():
    volts = np.array([0.5, 3.0, 12.0, -6.0])
    w_ss = OTHER.dc_gain * volts  # K_t V / (R_a B + K_t K_e)
    B = viscous_friction_from_steady_state(volts, w_ss, OTHER.torque_constant, OTHER.back_emf_constant, OTHER.resistance)
    np.testing.assert_allclose(B, OTHER.viscous_friction, rtol=1e-12)


def test_eq9_open_and_shorted_armature():
    B, J = 4e-3, 2e-3
    b = OTHER.torque_constant * OTHER.back_emf_constant / OTHER.resistance
    assert inertia_from_run_down(J / B, B) == pytest.approx(J, rel=1e-15)
    assert inertia_from_run_down(J / (B + b), B, electrical_damping=b) == pytest.approx(J, rel=1e-15)


def test_voltage_segments_split_on_changes():
    v = np.array([0, 0, 2, 2, 2, 0, 0, 5, 5.01, 5])
    assert voltage_segments(v, 0.05) == [(0, 2, 0.0), (2, 5, 2.0), (5, 7, 0.0), (7, 10, pytest.approx(5.0033, abs=1e-3))]


# ---------------------------------------------------------------------------------------- t_m on exact curves
@pytest.mark.parametrize("tau", [0.07, 0.62, 2.0])
def test_fit_and_crossing_recover_an_exact_exponential(tau):
    h = 1e-3
    t = np.arange(0, 1.0 + 20 * tau, h)
    t0, w0 = 1.0, 7.3
    w = np.where(t < t0, w0, w0 * np.exp(-(t - t0) / tau))
    assert run_down_time_constant(t, w, t0, w0, "fit") == pytest.approx(tau, rel=1e-6)
    # linear interpolation of a sampled exponential: error of order (h / tau)^2
    assert run_down_time_constant(t, w, t0, w0, "crossing", smoothing=1) == pytest.approx(tau, rel=max(1e-5, (h / tau) ** 2))


@pytest.mark.parametrize("tau", [0.07, 0.62])
def test_area_and_fit_on_counting_window_averages(tau):
    """Samples that are means over the window before their time stamp, as a pulse counter gives.

    Mean of w0 exp(-(s - t0)/tau) over [t - h, t] (t - h >= t0) = w0 tau (e^{h/tau} - 1)/h exp(-(t - t0)/tau):
    still an exponential of time constant tau, and its backward-rectangle sum is the exact area w0 tau.
    """
    h = 0.01
    t0, w0 = 0.5, 4.0
    t = np.round(np.arange(0, t0 + 30 * tau, h), 12)
    after = t > t0
    w = np.full(t.shape, w0)
    w[after] = w0 * tau * (np.exp(h / tau) - 1) / h * np.exp(-(t[after] - t0) / tau)
    assert run_down_time_constant(t, w, t0, w0, "area") == pytest.approx(tau, rel=1e-9)
    assert run_down_time_constant(t, w, t0, w0, "fit") == pytest.approx(tau, rel=1e-6)


def test_run_down_rejects_bad_input():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError):
        run_down_time_constant(t, t, 0.5, 1.0, "log")
    with pytest.raises(ValueError):
        run_down_time_constant(t, t, 0.5, 0.0)
    assert np.isnan(run_down_time_constant(t, t, 0.95, 1.0))  # a single sample after t0


def test_identify_motor_on_an_exact_record_with_two_steps():
    """One record as a real bench logs it: step, run-down, step, run-down; closed-form speeds."""
    h = 1e-3
    t = np.round(np.arange(0, 24.0, h), 9)
    T = float(OTHER.time_constant)
    v = np.zeros_like(t)
    v[(t >= 0) & (t < 8)] = 6.0
    v[(t >= 12) & (t < 20)] = 15.0
    w1, tau = exact_speed(OTHER, 6.0, 0.0, 8.0, t)
    w2, _ = exact_speed(OTHER, 15.0, 12.0, 20.0, t)
    w = np.where(t < 12.0, w1, w2)
    ident = identify_motor(t, v, w, OTHER.torque_constant, OTHER.back_emf_constant, OTHER.resistance, steady_window=1.0)
    assert ident.voltage == pytest.approx([6.0, 15.0])
    # 7 s after the step (the start of the 1 s window) the speed is steady to exp(-7/T)
    np.testing.assert_allclose(ident.viscous_friction, OTHER.viscous_friction, rtol=3 * np.exp(-7 / T))
    np.testing.assert_allclose(ident.run_down_time, tau, rtol=1e-6)
    np.testing.assert_allclose(ident.inertia, OTHER.inertia, rtol=1e-6 + 3 * np.exp(-7 / T))
    assert ident.run_down_start == pytest.approx([8.0, 20.0])


def test_a_noisy_voltage_log_needs_plateaus_not_neighbour_differences():
    """20 mV of log noise: identify_motor's segments break every step (issue 12); identify_recording's
    plateaus find the two steps and their run-downs, and B and J come back as from the exact record."""
    from wheelsim.identification.robust import identify_recording

    h = 1e-3
    t = np.round(np.arange(0, 24.0, h), 9)
    v = np.zeros_like(t)
    v[(t >= 0) & (t < 8)] = 6.0
    v[(t >= 12) & (t < 20)] = 15.0
    w = np.where(t < 12.0, exact_speed(OTHER, 6.0, 0.0, 8.0, t)[0], exact_speed(OTHER, 15.0, 12.0, 20.0, t)[0])
    noisy = v + np.random.default_rng(0).normal(0.0, 0.02, t.size)
    constants = (OTHER.torque_constant, OTHER.back_emf_constant, OTHER.resistance)
    with pytest.raises(ValueError, match="identify_recording"):  # a one-sample segment has no second half
        identify_motor(t, noisy, w, *constants)
    assert identify_motor(t, noisy, w, *constants, steady_window=1.0).voltage.size > 100  # pieces, not 2 steps
    found = identify_recording(t, noisy, w, *constants, friction="viscous")
    assert found.steps.start == pytest.approx([0.0, 12.0]) and found.run_downs.start == pytest.approx([8.0, 20.0])
    # B through eq. (6) sees the mean logged voltage, off by its noise: 0.02 V / sqrt(8000) ~ 2e-4 V
    np.testing.assert_allclose(found.steps.apparent_B, OTHER.viscous_friction, rtol=2e-3)
    assert found.inertia.value == pytest.approx(OTHER.inertia, rel=3e-3)


def test_identify_motor_step_without_run_down_gives_B_only():
    t = np.arange(0, 4.0, 0.01)
    v = np.where(t < 2.0, 3.0, 6.0)
    w = OTHER.dc_gain * v
    ident = identify_motor(t, v, w, OTHER.torque_constant, OTHER.back_emf_constant, OTHER.resistance)
    np.testing.assert_allclose(ident.viscous_friction, OTHER.viscous_friction, rtol=1e-12)
    assert np.all(np.isnan(ident.inertia))
    with pytest.raises(ValueError):
        identify_motor(t, np.zeros_like(t), w, 1.0, 1.0, 1.0)


# ---------------------------------------------------------------------------------------- the bench plant
def test_bench_plant_coasts_open_and_brakes_shorted(blocks):
    """Open armature: w0 exp(-t B / J) (eq. 8). Shorted (V = 0, connected): w0 exp(-t (B + K_t K_e/R_a) / J)."""
    w0 = 10.0
    plant = BenchMotorPlant(OTHER, initial_speed=w0)
    command = blocks.Constant("bench_command", [[0.0, 0.0], [0.0, 1.0]], period=3.0)
    res = Simulator(plant, [command], dt=1e-3, duration=3.0, record_period=0.01).run(batch=2)
    t = res.time
    b = OTHER.torque_constant * OTHER.back_emf_constant / OTHER.resistance
    np.testing.assert_allclose(res["state.speed"][0], w0 * np.exp(-t * OTHER.viscous_friction / OTHER.inertia), rtol=1e-9)
    np.testing.assert_allclose(res["state.speed"][1], w0 * np.exp(-t * (OTHER.viscous_friction + b) / OTHER.inertia), rtol=1e-9)


def test_bench_command_needs_whole_periods():
    with pytest.raises(ValueError):
        BenchCommand([1.0], 0.0, 1.005, 0.01)
    with pytest.raises(ValueError):
        BenchCommand([1.0], 1.0, 1.0, 0.01)


def test_simulated_bench_follows_the_closed_form():
    """No encoder noise: the true speed of the bench run is the analytic step and open-armature run-down."""
    res = simulate_bench(OTHER, [6.0, 15.0], hold=3.0, run_down=2.0, encoder_period=0.01, dt=1e-3)
    t = res.time
    for i, volts in enumerate((6.0, 15.0)):
        w, _ = exact_speed(OTHER, volts, 0.0, 3.0, t)
        np.testing.assert_allclose(res["state.speed"][i], w, atol=1e-8)


# ---------------------------------------------------------------------------------------- the real test
@pytest.mark.parametrize("armature_open", [True, False])
def test_bench_identification_recovers_true_B_and_J(armature_open):
    """Noisy, quantised Hall records of 41 PWM levels identify the model's B and J within 2 %."""
    motor = SEED001_LEFT_MOTOR
    volts = pwm_to_voltage(np.arange(25, 226, 5), [25, 75, 150, 225], [0.810, 4.845, 8.430, 10.300])
    enc = EncoderSection(period=0.01, pulses_per_rev=6, speed_noise_std=0.2)
    res = bench_batch(motor, volts, 8.0, 4.0, enc, armature_open, SimSettings(dt=1e-3), [0], seed=11)
    ident = identify_records(res, motor, enc.period, steady_window=3.0, armature_open=armature_open)
    assert ident.viscous_friction_mean == pytest.approx(motor.viscous_friction, rel=0.02)
    assert ident.inertia_mean == pytest.approx(motor.inertia, rel=0.02)
    k, T = ident.motor(motor).dc_gain, ident.motor(motor).time_constant
    assert k == pytest.approx(motor.dc_gain, rel=0.01) and T == pytest.approx(motor.time_constant, rel=0.02)


def test_shorted_run_down_read_as_open_underestimates_J_by_the_electrical_damping():
    """J = t_m B on a shorted run-down gives J B / (B + K_t K_e / R_a): low by the back-EMF share (here 41 %)."""
    motor = OTHER
    b = motor.torque_constant * motor.back_emf_constant / motor.resistance
    enc = EncoderSection(period=0.01, pulses_per_rev=6, speed_noise_std=0.0)
    res = bench_batch(motor, [12.0, 20.0], 4.0, 3.0, enc, False, SimSettings(dt=1e-3), [0], seed=0)
    wrong = identify_records(res, motor, enc.period, steady_window=1.0, armature_open=True)
    right = identify_records(res, motor, enc.period, steady_window=1.0, armature_open=False)
    ratio = motor.viscous_friction / (motor.viscous_friction + b)
    np.testing.assert_allclose(wrong.inertia, motor.inertia * ratio, rtol=0.01)
    np.testing.assert_allclose(right.inertia, motor.inertia, rtol=0.01)


# ---------------------------------------------------------------------------------------- PWM map, Table 1 sign
def test_pwm_to_voltage_passes_through_the_measured_points_and_is_monotone():
    pwm = [25, 75, 100, 150, 200, 225]
    volts = [0.810, 4.845, 6.45, 8.430, 9.80, 10.300]
    np.testing.assert_allclose(pwm_to_voltage(pwm, pwm, volts), volts, rtol=1e-12)
    grid = np.linspace(25, 225, 401)
    assert np.all(np.diff(pwm_to_voltage(grid, pwm, volts)) > 0)
    np.testing.assert_allclose(pwm_to_voltage(grid, pwm, volts, "linear"), np.interp(grid, pwm, volts))
    with pytest.raises(ValueError):
        pwm_to_voltage(10, pwm, volts)
    with pytest.raises(ValueError):
        pwm_to_voltage(50, pwm, volts, "cubic")


def test_sensor_error_sign_is_tachometer_minus_sensor():
    row = SEED001_TABLE1[0]  # sensor 1.0965 reads above the tachometer's 0.8897: printed -23.24 %
    assert sensor_error_pct(row.sensor_speed, row.tachometer_speed) == pytest.approx(-23.24, abs=0.005)
    assert sensor_error_pct(2.0, 1.0) == -100.0


# ---------------------------------------------------------------------------------------- encoder noise
def _encoder_run(blocks, std, batch=3, seed=5, run_indices=None):
    """Wheels turning at constant speeds (motor at equilibrium) read through a Hall encoder."""
    plant = BenchMotorPlant(OTHER, initial_speed=[3.0, 8.0, 15.0][:batch] if run_indices is None else 8.0)
    # connected at the no-load speed's voltage: the speed stays constant
    volts = np.array([3.0, 8.0, 15.0][:batch]) / OTHER.dc_gain if run_indices is None else np.array([8.0 / OTHER.dc_gain])
    cmd = blocks.Constant("bench_command", np.column_stack([volts, np.ones_like(volts)]), period=0.01)
    enc = HallEncoder(0.01, gear_ratio=OTHER.gear_ratio, angle_states=(1,), output="w", labels=("m",), speed_noise_std=std)
    sim = Simulator(plant, [cmd, enc], dt=1e-3, duration=20.0, record_period=0.01)
    return sim.run(batch=len(volts), seed=seed, run_indices=run_indices)


def test_encoder_noise_statistics_and_default_silence(blocks):
    clean = _encoder_run(blocks, 0.0)
    noisy = _encoder_run(blocks, 0.3)
    np.testing.assert_array_equal(clean["w_counts"], noisy["w_counts"])  # the count is untouched
    resid = (noisy["w"] - clean["w"])[:, 1:].ravel()
    n = resid.size
    assert abs(resid.mean()) < 4 * 0.3 / np.sqrt(n)
    assert resid.std() == pytest.approx(0.3, rel=4 / np.sqrt(2 * n))
    # noiseless output is the pulse count: a multiple of the quantum
    q = 2 * np.pi / (6 * OTHER.gear_ratio * 0.01)
    np.testing.assert_allclose(clean["w"] / q, np.round(clean["w"] / q), atol=1e-9)


def test_encoder_noise_is_reproducible_and_per_run(blocks):
    a, b = _encoder_run(blocks, 0.3, seed=5), _encoder_run(blocks, 0.3, seed=5)
    assert a.equals(b)
    assert not a.equals(_encoder_run(blocks, 0.3, seed=6))
    alone = _encoder_run(blocks, 0.3, seed=5, run_indices=[1])
    np.testing.assert_array_equal(alone["w"][0], a["w"][1])
    with pytest.raises(ValueError):
        HallEncoder(0.01, speed_noise_std=-1.0)
    with pytest.raises(ValueError):
        HallEncoder(0.01, speed_noise_std=0.1).reset(2, None)


# ---------------------------------------------------------------------------------------- the scenario
def test_scenario_run_alone_equals_its_row_in_a_batch():
    data = {"name": "mi", "loop": "motor_identification", "seed": 3, "monte_carlo": {"runs": 3},
            "bench": {"pwm_start": 25, "pwm_stop": 225, "pwm_step": 50, "hold": 4.0, "run_down": 3.0},
            "identification": {"steady_window": 1.5}, "table1": {"hold": 4.0, "run_down": 3.0}}
    scenario = scenario_from_dict(data)
    batch = run_scenario(scenario)
    alone = run_scenario(scenario, run_indices=[2])
    for name, values in batch.metrics.items():
        np.testing.assert_array_equal(alone.metrics[name], values[2:3], err_msg=name)
    # the noise differs between runs, so the identified B differs
    assert len(set(batch.metrics["identification.B_mean"])) == 3


def test_scenario_rejects_a_duration_and_off_grid_times():
    from wheelsim.errors import ConfigError

    base = {"name": "mi", "loop": "motor_identification"}
    with pytest.raises(ConfigError, match="duration"):
        scenario_from_dict({**base, "sim": {"duration": 5.0}})
    # the resolved config (duration filled in) validates again
    scenario = scenario_from_dict(base)
    assert scenario.config.sim.duration == 12.0
    assert scenario_from_dict(scenario.resolved()).resolved() == scenario.resolved()
    with pytest.raises(ConfigError, match="multiple"):
        scenario_from_dict({**base, "bench": {"hold": 8.005}})
    with pytest.raises(ConfigError, match="driver"):
        scenario_from_dict({**base, "bench": {"pwm_start": 10}})


def test_recording_identification_on_the_seed001_bench_log():
    """The simulated seed 001 bench, logged as one recording (steps and run-downs in sequence, 20 mV on
    the voltage log, 6-pulse Hall encoder with 0.2 rad/s noise): identify_recording's intervals hold the
    model's B and J, the dry friction it finds is nil, and eq. (6) averaged agrees."""
    from wheelsim.identification.robust import identify_recording

    motor = SEED001_LEFT_MOTOR
    volts = pwm_to_voltage(np.arange(45, 226, 36), [25, 75, 150, 225], [0.810, 4.845, 8.430, 10.300])
    enc = EncoderSection(period=0.01, pulses_per_rev=6, speed_noise_std=0.2)
    res = bench_batch(motor, volts, 8.0, 4.0, enc, True, SimSettings(dt=1e-3), [0], seed=3)
    _, v, w = bench_records(res, enc.period)
    t = np.arange(v.size) * enc.period
    v = v.ravel() + np.random.default_rng(0).normal(0.0, 0.02, v.size)
    constants = (float(motor.torque_constant), float(motor.back_emf_constant), float(motor.resistance))
    ident = identify_recording(t, v, w.ravel(), *constants)
    assert ident.steps.used.sum() == volts.size and np.isfinite(ident.run_downs.time_constant).sum() == volts.size
    assert ident.viscous_friction.low <= motor.viscous_friction <= ident.viscous_friction.high
    assert ident.inertia.low <= motor.inertia <= ident.inertia.high
    assert ident.dry_friction.low <= 0.0 <= ident.dry_friction.high
    viscous = identify_recording(t, v, w.ravel(), *constants, friction="viscous")
    assert viscous.viscous_friction.value == pytest.approx(motor.viscous_friction, rel=0.01)
