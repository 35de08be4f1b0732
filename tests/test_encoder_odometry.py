"""Hall encoder quantisation and dead-reckoning odometry."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from wheelsim.estimation.odometry import Odometry, PoseSensor
from wheelsim.models.differential import SEED001_ROBOT, DifferentialDrivePlant
from wheelsim.models.signature import DERIV_SIGNATURE
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sim import Simulator
from wheelsim.sim.protocols import SignalSpec

DT = 1e-3


@numba.cfunc(DERIV_SIGNATURE)
def two_wheels(t, x, u, p, out):
    """phi_R' = u0, phi_L' = u1: wheels turning at exactly the commanded rate."""
    out[0] = u[0]
    out[1] = u[1]


class WheelsPlant:
    name = "wheels"
    state_names = ("phi_right", "phi_left")
    state_units = ("rad", "rad")
    input_signal = "rate"
    input_size = 2
    deriv = two_wheels

    def parameter_matrix(self, batch):
        return np.zeros((batch, 1))

    def initial_state(self, batch):
        return np.zeros((batch, 2))


def encoder_run(blocks, rates, ts=0.05, duration=20.0, **encoder_kw):
    enc = HallEncoder(ts, angle_states=(0, 1), **encoder_kw)
    sim = Simulator(WheelsPlant(), [blocks.Constant("rate", rates, duration), enc], dt=DT, duration=duration,
                    record_period=ts)
    return enc, sim.run()


def test_resolution_closed_form():
    enc = HallEncoder(0.05, gear_ratio=(64.0, 32.0), pulses_per_rev=6)
    np.testing.assert_allclose(enc.resolution, [2 * np.pi / (6 * 64 * 0.05), 2 * np.pi / (6 * 32 * 0.05)], rtol=1e-15)
    with pytest.raises(ValueError):
        HallEncoder(0.05, pulses_per_rev=0)


@pytest.mark.parametrize("rates", [(3.3, -1.7), (0.05, 12.345)])
def test_measured_speed_is_a_multiple_of_resolution_and_averages_to_truth(blocks, rates):
    enc, res = encoder_run(blocks, rates)
    meas = res["wheel_speed_measured"][0]
    quanta = meas / enc.resolution
    np.testing.assert_allclose(quanta, np.round(quanta), rtol=0, atol=1e-9)
    # each window's count is floor-of-difference: at most one quantum from the true speed
    samples = meas[1:]  # the first sample has no window yet and reads 0
    assert np.all(meas[0] == 0)
    assert np.all(np.abs(samples - np.asarray(rates)) < enc.resolution + 1e-12)
    # the counts telescope: the mean over n windows is within one quantum / n of the true speed
    n = len(samples)
    np.testing.assert_array_less(np.abs(samples.mean(axis=0) - np.asarray(rates)), enc.resolution / n + 1e-12)
    # and a slow wheel (below one quantum) is mostly read as zero, not as its true speed
    if abs(rates[0]) < enc.resolution[0]:
        assert np.mean(samples[:, 0] == 0) > 0.5


def test_counts_are_floor_of_pulses(blocks):
    """N = floor(phi * pulses per wheel rev / 2 pi) at each sample time, phi = w t in closed form."""
    rates = (2.0, -0.9)
    enc, res = encoder_run(blocks, rates, ts=0.01, duration=2.0)
    counts = res["wheel_speed_measured_counts"][0]
    t = res.time[:, None]
    expected = np.floor(np.asarray(rates) * t * 384 / (2 * np.pi))
    # away from exact pulse edges the floor is unambiguous
    frac = np.asarray(rates) * t * 384 / (2 * np.pi) - expected
    clear = (frac > 1e-6) & (frac < 1 - 1e-6)
    np.testing.assert_array_equal(counts[clear], expected[clear])
    # signed counts: monotone in the direction of rotation
    assert np.all(np.diff(counts[:, 0]) >= 0) and np.all(np.diff(counts[:, 1]) <= 0)


class Volts:
    name, latency, inputs = "volts", 0.0, ()

    def __init__(self, v, period):
        self.v, self.period = np.asarray(v, float), period
        self.outputs = {"voltage": SignalSpec((2,), "V", ("right", "left"))}

    def reset(self, batch, rngs=None):
        return {"voltage": np.tile(self.v, (batch, 1))}

    def update(self, t, state, bus):
        return {"voltage": np.tile(self.v, (state.shape[0], 1))}


def test_odometry_from_encoder_matches_true_distance_within_one_pulse():
    """Straight run: odometry x is r times the quantised wheel angle, true x is r times the angle,
    so they differ by less than one pulse's travel 2 pi r / (pulses per wheel rev)."""
    R = SEED001_ROBOT
    r = R.wheel_radius_left
    ts = 0.05
    enc = HallEncoder(ts)
    odo = Odometry(r, R.track, ts, (0.0, 0.0, 0.0))
    sim = Simulator(DifferentialDrivePlant(R), [Volts([5.0, 5.0], 40.0), enc, odo], dt=DT, duration=40.0,
                    record_period=ts)
    res = sim.run()
    pulse_travel = 2 * np.pi * r / (6 * 64)
    err = res["pose_estimate"][0, :, 0] - res["state.x"][0]
    assert np.max(np.abs(err)) < pulse_travel
    assert res["state.x"][0, -1] > 50 * pulse_travel  # a real distance, many pulses
    np.testing.assert_array_equal(res["pose_estimate"][0, :, 1:], 0.0)  # straight: no y, no heading


def test_odometry_integrates_an_arc_exactly_to_second_order():
    """Constant measured wheel speeds -> constant (v, Omega): the midpoint-heading update lands on
    the circle p = (v / W)(sin W t, 1 - cos W t) with error O((W T_s)^2) per unit length."""

    class Speeds:
        name, period, latency, inputs = "speeds", 0.02, 0.0, ()
        outputs = {"wheel_speed_measured": SignalSpec((2,), "rad/s", ("right", "left"))}

        def reset(self, batch, rngs=None):
            return {"wheel_speed_measured": np.tile([6.0, 4.0], (batch, 1))}

        def update(self, t, state, bus):
            return {"wheel_speed_measured": np.tile([6.0, 4.0], (state.shape[0], 1))}

    r, d, ts = 0.05, 0.4, 0.02
    odo = Odometry(r, d, ts)
    sim = Simulator(WheelsPlant(), [Speeds(), odo, _ZeroRate()], dt=ts, duration=10.0, record_period=ts)
    res = sim.run()
    v, w = r * (6 + 4) / 2, r * (6 - 4) / d
    # odometry's sample n (time n ts) has integrated n + 1 windows (its first tick integrates at t = 0)
    t = (np.arange(len(res.time)) + 1) * ts
    pose = res["pose_estimate"][0]
    np.testing.assert_allclose(pose[:, 2], w * t, rtol=1e-12)
    # chord of each step is 2 (v/w) sin(w ts / 2) instead of v ts: relative error (w ts)^2 / 24
    np.testing.assert_allclose(pose[:, 0], v / w * np.sin(w * t), atol=v * t.max() * (w * ts) ** 2 / 20)
    np.testing.assert_allclose(pose[:, 1], v / w * (1 - np.cos(w * t)), atol=v * t.max() * (w * ts) ** 2 / 20)


class _ZeroRate:
    name, period, latency, inputs = "zero_rate", 10.0, 0.0, ()
    outputs = {"rate": SignalSpec((2,), "", ())}

    def reset(self, batch, rngs=None):
        return {"rate": np.zeros((batch, 2))}

    def update(self, t, state, bus):
        return {"rate": np.zeros((state.shape[0], 2))}


def test_pose_sensor_copies_true_pose():
    R = SEED001_ROBOT
    sim = Simulator(DifferentialDrivePlant(R, initial_pose=(0.3, -0.2, 0.1)), [Volts([5.0, 3.0], 2.0), PoseSensor(0.01)],
                    dt=DT, duration=2.0, record_period=0.01)
    res = sim.run()
    np.testing.assert_array_equal(res["pose_estimate"][0, :-1], res["state"][0, :-1, :3])
