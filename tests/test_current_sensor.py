"""Current sensor: ADC resolution and quantisation from the datasheet values, aliasing of the PWM
ripple (numpy FFT), noise statistics, torque balance of the true current, same-seed determinism."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.models.motor import SEED001_LEFT_MOTOR, MotorPlant
from wheelsim.sensors.current import (
    ARDUINO_MEGA_PWM_FREQUENCY,
    CurrentSensor,
    CurrentSensorParams,
    adc_code,
    aliased_frequency,
    current_from_code,
)
from wheelsim.sim import SignalSpec, Simulator


class Volts:
    """Constant motor voltage (1,)."""

    inputs: tuple[str, ...] = ()
    latency = 0.0

    def __init__(self, volts, period):
        self.volts, self.name, self.period = volts, "volts", period
        self.outputs = {"voltage": SignalSpec((1,), "V")}

    def reset(self, batch, rngs):
        return {"voltage": np.full((batch, 1), self.volts)}

    def update(self, t, state, bus):
        return {"voltage": np.full((state.shape[0], 1), self.volts)}


def simulate(params, period=0.05, duration=6.0, batch=2, seed=0, run_indices=None, volts=10.30):
    sensor = CurrentSensor(params, SEED001_LEFT_MOTOR, period)
    sim = Simulator(MotorPlant(SEED001_LEFT_MOTOR), [Volts(volts, period), sensor], dt=0.001, duration=duration, record_period=period)
    return sim.run(batch=batch, seed=seed, run_indices=run_indices)


def test_resolution_follows_from_sensitivity_and_adc():
    p = CurrentSensorParams()
    # 5 V / 1024 codes = 4.8828 mV per code; at 66 mV/A that is 0.07398 A per code
    assert p.lsb_voltage == pytest.approx(0.0048828125, rel=1e-15)
    assert p.resolution == pytest.approx(0.0739820075757, rel=1e-12)
    assert p.zero_code == pytest.approx(512.0)
    lo, hi = p.adc_range
    assert lo == pytest.approx(-2.5 / 0.066) and hi == pytest.approx(2.5 / 0.066)
    assert hi > p.rated_current  # the ADC span covers the rated +-30 A


def test_quantisation_error_is_within_half_a_count_and_unbiased():
    p = CurrentSensorParams()
    currents = np.linspace(-29.0, 29.0, 200_001)
    code = adc_code(p.zero_current_output + p.sensitivity * currents, p)
    assert np.all(code == np.round(code))
    err = current_from_code(code, p) - currents
    assert np.max(np.abs(err)) <= p.resolution / 2 * (1 + 1e-9)
    assert abs(np.mean(err)) < 1e-3 * p.resolution
    # 5.0 A: 2.5 + 0.33 = 2.83 V -> code floor(579.58) = 579 -> (579.5 - 512) * 0.07398 A
    assert adc_code(2.83, p) == 579
    assert current_from_code(579, p) == pytest.approx(67.5 * 5.0 / 1024 / 0.066)
    # beyond the ADC span the code saturates
    assert adc_code(-1.0, p) == 0 and adc_code(6.0, p) == 1023


@pytest.mark.parametrize(
    "f, fs, expected",
    [
        (ARDUINO_MEGA_PWM_FREQUENCY, 20.0, 500.0 - ARDUINO_MEGA_PWM_FREQUENCY),
        (ARDUINO_MEGA_PWM_FREQUENCY, 100.0, 500.0 - ARDUINO_MEGA_PWM_FREQUENCY),
        (ARDUINO_MEGA_PWM_FREQUENCY, 200.0, ARDUINO_MEGA_PWM_FREQUENCY - 400.0),
        (60.0, 50.0, 10.0),
        (30.0, 100.0, 30.0),
        (75.0, 100.0, 25.0),
        (100.0, 100.0, 0.0),
    ],
)
def test_aliased_frequency_closed_form(f, fs, expected):
    assert aliased_frequency(f, fs) == pytest.approx(expected, abs=1e-9)
    assert 0.0 <= aliased_frequency(f, fs) <= fs / 2


def test_sampled_ripple_appears_at_the_alias():
    """The sampled sensor output's spectrum peaks where the closed form says (numpy FFT)."""
    ts = 0.01
    params = CurrentSensorParams(ripple_amplitude=3.0, noise_std=0.0)
    res = simulate(params, period=ts, duration=20.48 - ts, batch=1)
    z = res["current_measured"][0, 600:, 0]  # after the 0.62 s transient
    spectrum = np.abs(np.fft.rfft((z - z.mean()) * np.hanning(z.size), n=1 << 16))
    peak = np.fft.rfftfreq(1 << 16, ts)[np.argmax(spectrum)]
    assert ARDUINO_MEGA_PWM_FREQUENCY == pytest.approx(490.196, abs=1e-3)
    assert peak == pytest.approx(params.alias(ts), abs=0.02)
    assert params.alias(ts) == pytest.approx(9.804, abs=1e-3)


def test_noise_and_ripple_statistics():
    """Sampled ripple variance A^2/2, noise variance sigma^2, plus the quantisation's Delta^2/12."""
    p_noise = CurrentSensorParams(ripple_amplitude=0.0, noise_std=0.4)
    res = simulate(p_noise, period=0.01, duration=40.0, batch=1)
    err = (res["current_measured"] - res["current_measured_true"])[0, 100:, 0]
    n = err.size
    expected = 0.4**2 + p_noise.resolution**2 / 12
    assert np.var(err, ddof=1) == pytest.approx(expected, rel=5 * np.sqrt(2 / n))  # five standard errors
    p_ripple = CurrentSensorParams(ripple_amplitude=1.2, noise_std=0.0)
    # f_pwm = 25000/51 Hz and T_s = 13 ms: the ripple's phase steps by 19/51 of a turn, visiting 51 equally spaced phases
    res = simulate(p_ripple, period=0.013, duration=0.013 * 51 * 70, batch=1)
    err = (res["current_measured"] - res["current_measured_true"])[0, 100:, 0]
    assert np.var(err) == pytest.approx(1.2**2 / 2 + p_ripple.resolution**2 / 12, rel=0.02)


def test_true_current_satisfies_the_steady_torque_balance():
    """K_t i = B w in steady state (seed 001 eqs. 3-4): independent of the sensor's own formula."""
    res = simulate(CurrentSensorParams(), duration=12.0, batch=1)  # 19 time constants
    i_true = res["current_measured_true"][0, -1, 0]
    speed = res["state.speed"][0, -1]
    m = SEED001_LEFT_MOTOR
    assert m.torque_constant * i_true == pytest.approx(m.viscous_friction * speed, rel=1e-6)
    # at t = 0 the motor is at rest: the current is V / R_a
    assert res["current_measured_true"][0, 0, 0] == pytest.approx(10.30 / m.resistance, rel=1e-12)


def test_same_seed_same_samples_and_run_independent_of_batch():
    p = CurrentSensorParams()
    a = simulate(p, batch=3, seed=5, duration=1.0)
    b = simulate(p, batch=3, seed=5, duration=1.0)
    assert a.equals(b)
    alone = simulate(p, batch=1, seed=5, run_indices=[2], duration=1.0)
    np.testing.assert_array_equal(alone["current_measured"][0], a["current_measured"][2])
    assert not np.array_equal(a["current_measured"][0], a["current_measured"][1])


def test_invalid_parameters_are_refused():
    with pytest.raises(ValueError):
        CurrentSensorParams(sensitivity=0.0)
    with pytest.raises(ValueError):
        CurrentSensorParams(zero_current_output=6.0)
    with pytest.raises(ValueError):
        CurrentSensorParams(adc_bits=10.5)


def test_kernel_equals_the_numpy_model_with_the_same_streams():
    """The kernel block against the module's numpy formulas, written out: i from the recorded speed,
    the ripple at t_k with the phase drawn first from run i's stream, then one normal per sample
    from the same stream, then adc_code and current_from_code: bit for bit."""
    from wheelsim.sim import run_generators

    p, period, runs = CurrentSensorParams(), 0.05, [4, 9]
    res = simulate(p, period=period, duration=2.0, batch=2, seed=3, run_indices=runs)
    n = res.time.shape[0]
    m = SEED001_LEFT_MOTOR
    speed = res["state"][:, :, 0]
    current = (np.clip(10.30, -m.voltage_limit, m.voltage_limit) - m.back_emf_constant * speed) / m.resistance
    for b, g in enumerate(run_generators(3, runs, "current_sensor")):
        phase = g.uniform(0.0, 2.0 * np.pi)
        noise = np.array([g.standard_normal() for _ in range(n)])
        t = np.arange(n) * period
        sensed = current[b] + p.ripple_amplitude * np.sin(2.0 * np.pi * p.ripple_frequency * t + phase) + p.noise_std * noise
        code = adc_code(p.zero_current_output + p.sensitivity * sensed, p)
        assert np.array_equal(res["current_measured_code"][b, :, 0], code)
        assert np.array_equal(res["current_measured"][b, :, 0], current_from_code(code, p))
        assert np.array_equal(res["current_measured_true"][b, :, 0], current[b])
