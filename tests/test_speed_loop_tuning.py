"""PI speed loop by direct synthesis (seed 001 eqs. 10-16): closed forms and python-control."""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from wheelsim.control.pi import direct_synthesis
from wheelsim.experiments.speed_loop_tuning import first_order_plant, simulate_speed_loop
from wheelsim.models.motor import SEED001_LEFT_MOTOR, DCMotorParams
from wheelsim.planning.speed_reference import SpeedReference
from wheelsim.step_response import step_response_metrics

OTHER = DCMotorParams(resistance=0.8, torque_constant=0.05, back_emf_constant=0.045, viscous_friction=4e-3,
                      inertia=2e-3, gear_ratio=20.0, voltage_limit=np.inf)


def plant_of(m):
    """k, T of eq. (10) from the raw constants: (J s + B + K_t K_e / R_a) w = K_t V / R_a."""
    damping = m.viscous_friction + m.torque_constant * m.back_emf_constant / m.resistance
    return (m.torque_constant / m.resistance) / damping, m.inertia / damping


def test_first_order_plant_closed_form():
    for m in (SEED001_LEFT_MOTOR, OTHER):
        k, T = first_order_plant(m.viscous_friction, m.inertia, m.torque_constant, m.back_emf_constant, m.resistance)
        assert (k, T) == pytest.approx(plant_of(m), rel=1e-14)
    k, T = plant_of(SEED001_LEFT_MOTOR)  # seed 001: k about 1.87 (rad/s)/V, T about 0.62 s
    assert k == pytest.approx(1.87, abs=0.005) and T == pytest.approx(0.622, abs=0.002)


@pytest.mark.parametrize("motor", [SEED001_LEFT_MOTOR, OTHER], ids=["seed001", "other"])
@pytest.mark.parametrize("tc", [0.1, 0.3, 1.0])
def test_direct_synthesis_closed_loop_is_first_order_with_time_constant_tc(motor, tc):
    """Continuous first-order plant, DS-PI sampled at 1 ms, ideal sensor: w/R = 1 - exp(-t/T_c) within 2 %."""
    k, T = plant_of(motor)
    kp, ti = direct_synthesis(k, T, tc)
    R, ts = 1.0, 0.05
    unclipped = dataclasses.replace(motor, voltage_limit=np.inf)
    res = simulate_speed_loop(unclipped, kp, ti, 1e-3, R, np.inf, ts, ts + 6 * tc, sensor="ideal", dt=1e-3, record_period=1e-3)
    t, w = res.time, res["state.speed"][0]
    after = t >= ts
    np.testing.assert_allclose(w[after] / R, 1 - np.exp(-(t[after] - ts) / tc), rtol=0, atol=0.02)
    m = step_response_metrics(t, res["state.speed"], res["voltage.motor"], R, ts, tc)
    assert m["time_constant"][0] == pytest.approx(tc, rel=0.02)
    # the voltage at the step is K_p R (1 + T_s / T_I): proportional kick plus the first integral update
    assert m["step_voltage"][0] == pytest.approx(kp * R * (1 + 1e-3 / ti), rel=1e-12)


def test_sampled_loop_equals_python_control_discrete_loop():
    """At T_s = 20 ms the engine's loop equals the z-domain loop C(z) G(z) built with python-control.

    G(z): zero-order-hold discretisation of k / (T s + 1); C(z) = K_p + (K_p T_s / T_I) z / (z - 1) (eq. 13,
    backward rectangle); the ideal sensor samples w at each tick, the voltage is held until the next.
    """
    motor = OTHER
    k, T = plant_of(motor)
    Ts, tc = 0.02, 0.15
    kp, ti = direct_synthesis(k, T, tc)
    res = simulate_speed_loop(motor, kp, ti, Ts, 2.0, np.inf, 0.0, 2.0, sensor="ideal", dt=1e-3, record_period=Ts)
    G = control.sample_system(control.tf([k], [T, 1.0]), Ts, method="zoh")
    C = control.tf([kp * (1 + Ts / ti), -kp], [1.0, -1.0], Ts)
    loop = control.feedback(C * G, 1)
    n = np.arange(res.time.size)
    ref = control.step_response(2.0 * loop, T=n * Ts)
    np.testing.assert_allclose(res["state.speed"][0], np.squeeze(ref.outputs), rtol=0, atol=1e-9)


def test_ramp_lowers_the_peak_voltage_to_its_closed_form():
    """Ramp a t up to R: u = (T s + 1) / (k (T_c s + 1)) r peaks at (R + a (T - T_c)(1 - e^{-R/(a T_c)})) / k."""
    motor = OTHER
    k, T = plant_of(motor)
    tc, R, a, ts = 0.1, 4.0, 8.0, 0.1
    kp, ti = direct_synthesis(k, T, tc)
    res = simulate_speed_loop(motor, [kp, kp], [ti, ti], 1e-3, R, [np.inf, a], ts, 3.0, sensor="ideal", dt=1e-3)
    m = step_response_metrics(res.time, res["state.speed"], res["voltage.motor"], R, ts)
    step_peak, ramp_peak = m["peak_voltage"]
    assert step_peak == pytest.approx(kp * R * (1 + 1e-3 / ti), rel=1e-9)
    assert ramp_peak == pytest.approx((R + a * (T - tc) * (1 - np.exp(-R / (a * tc)))) / k, rel=0.01)
    assert ramp_peak < 0.5 * step_peak
    assert m["final_voltage"] == pytest.approx(R / k, rel=1e-3)


def test_ramp_lowers_the_peak_voltage_with_the_hall_encoder():
    """The seed 001 loop (Hall encoder at 20 ms, voltage limit): the ramp lowers the peak for T_c < T."""
    motor = SEED001_LEFT_MOTOR
    k, T = plant_of(motor)
    kp, ti = direct_synthesis(k, T, 0.3)
    res = simulate_speed_loop(motor, kp, ti, 0.02, 10.0, [np.inf, 10.0], 0.1, 4.0, sensor="hall", dt=1e-3)
    peak = np.abs(res["voltage.motor"]).max(axis=1)
    assert peak[1] < 0.8 * peak[0]
    assert np.all(peak <= motor.voltage_limit + 1e-12)


def test_step_response_metrics_on_closed_forms():
    t = np.linspace(0, 10, 100001)
    ts, tau = 1.0, 0.5
    first = np.where(t >= ts, 1 - np.exp(-(t - ts) / tau), 0.0)
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    s = np.clip(t - ts, 0, None)
    second = 1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * s))
    volts = np.vstack([first, second])
    m = step_response_metrics(t, np.vstack([first, second]), volts, 1.0, ts, [tau, tau])
    assert m["time_constant"][0] == pytest.approx(tau, rel=1e-6)
    assert m["rise_time"][0] == pytest.approx(tau * np.log(9), rel=1e-5)
    assert m["settling_time"][0] == pytest.approx(tau * np.log(50), abs=2e-4)
    assert m["overshoot_pct"][0] == 0.0
    assert m["first_order_deviation"][0] < 1e-6
    assert m["overshoot_pct"][1] == pytest.approx(100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)), rel=1e-4)


def test_speed_reference_step_and_ramp():
    ref = SpeedReference([3.0, 3.0], [np.inf, 2.0], step_time=0.5, period=0.1)
    assert ref.value(4, 2).ravel().tolist() == [0.0, 0.0]
    assert ref.value(5, 2).ravel().tolist() == [3.0, 0.0]
    np.testing.assert_allclose(ref.value(10, 2).ravel(), [3.0, 1.0])
    np.testing.assert_allclose(ref.value(40, 2).ravel(), [3.0, 3.0])
    with pytest.raises(ValueError):
        SpeedReference(1.0, 0.0, 0.5, 0.1)
    with pytest.raises(ValueError):
        SpeedReference(1.0, np.inf, 0.55, 0.1)


def test_scenario_run_alone_equals_its_row_and_resolved_config_revalidates():
    from wheelsim.scenario import run_scenario, scenario_from_dict

    data = {"name": "sl", "loop": "speed_loop_tuning", "seed": 2, "monte_carlo": {"runs": 2},
            "sim": {"duration": 1.0, "record_period": 0.01},
            "identification_bench": {"bench": {"pwm_step": 50, "hold": 4.0, "run_down": 3.0},
                                     "identification": {"steady_window": 1.5}},
            "design": {"closed_loop_time_constants": [0.3]}, "verification": {"duration": 1.0}}
    scenario = scenario_from_dict(data)
    batch = run_scenario(scenario)
    alone = run_scenario(scenario, run_indices=[1])
    for name, values in batch.metrics.items():
        np.testing.assert_array_equal(alone.metrics[name], values[1:2], err_msg=name)
    assert batch.metrics["tc300ms_step.kp"][0] != batch.metrics["tc300ms_step.kp"][1]  # each run identifies its own plant
    assert scenario_from_dict(scenario.resolved()).resolved() == scenario.resolved()
