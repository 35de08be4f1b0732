"""The closed-loop engine: multi-rate scheduling, zero-order hold, latency, wiring checks,
divergence reporting, and bitwise reproducibility across batch sizes and seeds."""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest

from wheelsim.control.kinematic import MartinsTanhController, WheelSpeedReference
from wheelsim.control.pi import PIController, direct_synthesis
from wheelsim.errors import SimulationDiverged
from wheelsim.estimation.odometry import Odometry
from wheelsim.models.differential import SEED001_ROBOT, DifferentialDrivePlant
from wheelsim.models.signature import DERIV_SIGNATURE
from wheelsim.planning.paths import Circle, Line
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sim import Simulator, run_generators, steps_of

DT = 1e-3


# ---------------------------------------------------------------- tiny plants
@numba.cfunc(DERIV_SIGNATURE)
def clock_and_integrator(t, x, u, p, out):
    """x0' = 1 (a clock: x0 = t), x1' = u0 (integrates the held input)."""
    out[0] = 1.0
    out[1] = u[0]


@numba.cfunc(DERIV_SIGNATURE)
def growth(t, x, u, p, out):
    """calm' = 0, wild' = p0 * wild (exponential), p1 * wild^2 (finite-time blow-up)."""
    out[0] = 0.0
    out[1] = p[0] * x[1] + p[1] * x[1] * x[1]


class ClockPlant:
    name = "clock"
    state_names = ("clock", "integral")
    state_units = ("s", "")
    input_signal = "u"
    input_size = 1
    deriv = clock_and_integrator

    def parameter_matrix(self, batch):
        return np.zeros((batch, 1))

    def initial_state(self, batch):
        return np.zeros((batch, 2))


class GrowthPlant:
    name = "growth"
    state_names = ("calm", "wild")
    state_units = ("", "")
    input_signal = "u"
    input_size = 1
    deriv = growth

    def __init__(self, rate=0.0, square=0.0, x0=1.0):
        self.rate, self.square, self.x0 = rate, square, x0

    def parameter_matrix(self, batch):
        return np.column_stack([np.broadcast_to(self.rate, (batch,)), np.broadcast_to(self.square, (batch,))]).astype(float)

    def initial_state(self, batch):
        return np.column_stack([np.ones(batch), np.full(batch, self.x0)])


# ---------------------------------------------------------------- scheduling and hold
def test_block_runs_at_exact_multiples_of_its_period(blocks):
    probe = blocks.Probe("clock_sample", [0], period=5 * DT)
    sim = Simulator(ClockPlant(), [blocks.Constant("u", [0.0], 1.0), probe], dt=DT, duration=0.1)
    res = sim.run()
    n_steps = 100
    # blocks also run at the final step, so the last record is a fresh sample of the final state
    assert probe.calls == [k * DT for k in range(0, n_steps + 1, 5)]
    # the held sample at record j (step j) is the clock at the last tick 5 * floor(j / 5)
    j = np.arange(n_steps + 1)
    expected = 5 * (j // 5) * DT
    np.testing.assert_allclose(res["clock_sample"][0, :, 0], expected, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res["state.clock"][0], j * DT, rtol=0, atol=1e-13)


def test_plant_input_is_held_between_controller_ticks(blocks):
    """u = t_tick every 5 dt: integral x1 at step 5n is sum_{i<n} 5 dt * 5 i dt = 25 dt^2 n (n-1) / 2."""
    ramp = blocks.Schedule("u", lambda t: [t], period=5 * DT)
    res = Simulator(ClockPlant(), [ramp], dt=DT, duration=0.2).run()
    k = np.arange(201)
    n, rem = k // 5, k % 5
    expected = 25 * DT**2 * n * (n - 1) / 2 + rem * DT * (5 * n * DT)
    np.testing.assert_allclose(res["state.integral"][0], expected, rtol=1e-12, atol=1e-15)
    # the recorded input signal itself is the staircase
    np.testing.assert_allclose(res["u"][0, :, 0], 5 * n * DT, atol=1e-15)


def test_record_period_not_dividing_block_period_or_duration(blocks):
    """Records every 30 steps of a block ticking every 7: each record holds the last tick <= it."""
    probe = blocks.Probe("s", [0], period=7 * DT)
    res = Simulator(ClockPlant(), [blocks.Constant("u", [0.0], 0.01), probe], dt=DT, duration=0.1,
                    record_period=30 * DT).run()
    np.testing.assert_allclose(res.time, [0.0, 0.03, 0.06, 0.09], atol=1e-15)
    np.testing.assert_allclose(res["state.clock"][0], res.time, atol=1e-13)
    j = np.arange(4) * 30
    np.testing.assert_allclose(res["s"][0, :, 0], 7 * (j // 7) * DT, atol=1e-13)


def test_two_rates_in_one_loop(blocks):
    fast = blocks.Probe("fast", [0], period=2 * DT, name="fast")
    slow = blocks.Probe("slow", [0], period=3 * DT, name="slow")
    Simulator(ClockPlant(), [blocks.Constant("u", [0.0], 0.05), fast, slow], dt=DT, duration=0.03).run()
    assert fast.calls == [k * DT for k in range(0, 31, 2)]
    assert slow.calls == [k * DT for k in range(0, 31, 3)]


@pytest.mark.parametrize("latency_steps", [3, 5, 7])
def test_latency_delivers_each_sample_exactly_later(blocks, latency_steps):
    period_steps = 5
    probe = blocks.Probe("late", [0], period=period_steps * DT, latency=latency_steps * DT)
    res = Simulator(ClockPlant(), [blocks.Constant("u", [0.0], 1.0), probe], dt=DT, duration=0.1).run()
    seen = res["late"][0, :, 0]
    j = np.arange(101)
    m = j - latency_steps  # the newest tick whose output has arrived by step j
    arrived = m >= 0
    assert np.all(np.isnan(seen[~arrived]))  # before the first delivery: the reset value
    expected = period_steps * (m[arrived] // period_steps) * DT
    # the tick at the final step (100) would arrive after the run ends: the last delivery is step 95's
    expected = np.minimum(expected, 95 * DT)
    np.testing.assert_allclose(seen[arrived], expected, rtol=0, atol=1e-13)


def test_encoder_latency_is_a_pure_shift():
    """Two encoders on one robot, one with latency 20 ms: its output is the other's, 20 ms later."""
    ts, lat = 0.01, 0.02
    enc = HallEncoder(ts, name="encoder")
    late = HallEncoder(ts, latency=lat, name="late_encoder", output="late_speed")
    volts = _Volts([6.0, 4.0])
    sim = Simulator(DifferentialDrivePlant(SEED001_ROBOT), [volts, enc, late], dt=DT, duration=0.5, record_period=ts)
    res = sim.run()
    now, delayed = res["wheel_speed_measured"][0], res["late_speed"][0]
    shift = 2
    assert np.any(now != 0)
    np.testing.assert_array_equal(delayed[shift:], now[:-shift])
    np.testing.assert_array_equal(delayed[:shift], 0.0)


class _Volts:
    name = "volts"
    period = 1.0
    latency = 0.0
    inputs = ()

    def __init__(self, v):
        from wheelsim.sim.protocols import SignalSpec

        self.v = np.asarray(v, float)
        self.outputs = {"voltage": SignalSpec((2,), "V", ("right", "left"))}

    def reset(self, batch, rngs=None):
        return {"voltage": np.tile(self.v, (batch, 1))}

    def update(self, t, state, bus):
        return {"voltage": np.tile(self.v, (state.shape[0], 1))}


# ---------------------------------------------------------------- configuration errors
def test_steps_of():
    assert steps_of(0.05, 1e-3, "p") == 50
    with pytest.raises(ValueError, match="p"):
        steps_of(0.0015, 1e-3, "p")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(period=1.5 * DT), "period"),
        (dict(period=5 * DT, latency=0.5 * DT), "latency"),
    ],
)
def test_period_or_latency_not_multiple_of_dt(blocks, kwargs, match):
    probe = blocks.Probe("p", [0], **kwargs)
    with pytest.raises(ValueError, match=match):
        Simulator(ClockPlant(), [blocks.Constant("u", [0.0], 0.01), probe], dt=DT, duration=0.1)


def test_duration_and_record_period_must_be_multiples(blocks):
    const = blocks.Constant("u", [0.0], 0.01)
    with pytest.raises(ValueError, match="duration"):
        Simulator(ClockPlant(), [const], dt=DT, duration=0.1005)
    with pytest.raises(ValueError, match="record_period"):
        Simulator(ClockPlant(), [const], dt=DT, duration=0.1, record_period=2.5 * DT)
    with pytest.raises(ValueError):
        Simulator(ClockPlant(), [const], dt=0.0, duration=0.1)
    with pytest.raises(ValueError):
        Simulator(ClockPlant(), [const], dt=DT, duration=0.1, integrator="leapfrog")


def test_wiring_errors(blocks):
    const = blocks.Constant("u", [0.0], 0.01)

    class Reader:
        name = "reader"
        period = 0.01
        latency = 0.0
        inputs = ("nobody_writes_this",)
        outputs = {}

        def reset(self, batch, rngs=None):
            return {}

        def update(self, t, state, bus):
            return {}

    with pytest.raises(ValueError, match="nobody_writes_this"):
        Simulator(ClockPlant(), [const, Reader()], dt=DT, duration=0.1)
    # nothing writes the plant's input
    with pytest.raises(ValueError, match="'u'"):
        Simulator(ClockPlant(), [blocks.Constant("w", [0.0], 0.01)], dt=DT, duration=0.1)
    # two writers of one signal
    with pytest.raises(ValueError, match="two blocks"):
        Simulator(ClockPlant(), [const, blocks.Constant("u", [1.0], 0.01, name="again")], dt=DT, duration=0.1)
    # plant input of the wrong shape
    with pytest.raises(ValueError, match="shape"):
        Simulator(ClockPlant(), [blocks.Constant("u", [0.0, 1.0], 0.01)], dt=DT, duration=0.1)
    # a bound on a state the plant does not have
    with pytest.raises(ValueError, match="nonexistent"):
        Simulator(ClockPlant(), [const], dt=DT, duration=0.1, divergence_bound={"nonexistent": 1.0})


# ---------------------------------------------------------------- divergence
def test_bound_exceeded_names_time_run_and_state(blocks):
    """wild' = lam wild from 1 crosses 10 at ln(10) / lam; run 1 (lam = 5) crosses first."""
    rates = np.array([1.0, 5.0, 3.0, 1.0])
    sim = Simulator(GrowthPlant(rate=rates), [blocks.Constant("u", [0.0], 1.0)], dt=DT, duration=3.0,
                    divergence_bound={"wild": 10.0})
    with pytest.raises(SimulationDiverged) as info:
        sim.run(batch=4)
    err = info.value
    assert err.batch_index == 1
    assert err.variable == "wild"
    assert err.bound == 10.0
    assert err.value > 10.0
    assert err.time == pytest.approx(np.ceil(np.log(10.0) / 5.0 / DT) * DT, abs=1e-12)
    assert "wild" in str(err) and "run 1" in str(err)


def test_non_finite_state_diverges_near_blowup_time(blocks):
    """wild' = wild^2 from 1 blows up at t = 1; only run 2 has the square term."""
    sim = Simulator(GrowthPlant(square=np.array([0.0, 0.0, 1.0])), [blocks.Constant("u", [0.0], 1.0)],
                    dt=DT, duration=2.0)
    with pytest.raises(SimulationDiverged) as info:
        sim.run(batch=3)
    err = info.value
    assert err.batch_index == 2
    assert err.variable == "wild"
    assert not np.isfinite(err.value) or err.value > 1e100
    assert 0.99 < err.time < 1.02
    assert np.isinf(err.bound)


def test_speed_bound_on_the_robot_triggers_at_the_closed_form_time():
    """Equal voltages V: v(t) = v_ss (1 - exp(-t / tau)), tau = (m + 2 J / r^2) r^2 / (2 D),
    D = B + K_t K_e / R_a; with bound 0.05 m/s it must stop where v crosses 0.05."""
    R = SEED001_ROBOT
    m = R.motor_left
    r = R.wheel_radius_left
    volts = 3.0
    damping = m.viscous_friction + m.torque_constant * m.back_emf_constant / m.resistance
    v_ss = r * m.torque_constant * volts / (m.resistance * m.viscous_friction + m.torque_constant * m.back_emf_constant)
    tau = (R.mass + 2 * m.inertia / r**2) * r**2 / (2 * damping)
    t_cross = -tau * np.log(1 - 0.05 / v_ss)
    sim = Simulator(DifferentialDrivePlant(R), [_Volts([volts, volts])], dt=DT, duration=5.0,
                    divergence_bound={"v": 0.05})
    with pytest.raises(SimulationDiverged) as info:
        sim.run()
    err = info.value
    assert err.variable == "v" and err.batch_index == 0 and err.bound == 0.05
    assert 0.05 < err.value < 0.05 + 1e-3
    assert abs(err.time - t_cross) <= DT + 1e-12


# ---------------------------------------------------------------- reproducibility (seed 001 loop)
def seed001_simulator(robot=SEED001_ROBOT, extra=(), path=None, duration=5.0):
    m = SEED001_ROBOT.motor_left
    r = SEED001_ROBOT.wheel_radius_left
    kp, ti = direct_synthesis(m.dc_gain, (m.inertia + SEED001_ROBOT.mass * r**2 / 2) / m.damping, 1.0)
    ts, a = 0.05, 0.1
    path = Line((a, 0), (2 + a, 0), 0.1, 0.05) if path is None else path
    blocks = [
        HallEncoder(ts),
        Odometry(r, SEED001_ROBOT.track, ts, (0, 0, 0)),
        MartinsTanhController(path, a, (1, 1), (0.1, 0.1), ts),
        WheelSpeedReference(r, SEED001_ROBOT.track, ts),
        PIController(kp, ti, ts, m.voltage_limit),
        *extra,
    ]
    return Simulator(DifferentialDrivePlant(robot), blocks, dt=DT, duration=duration, record_period=0.01)


def test_seed001_loop_moves_the_robot_forward():
    """Sanity of the fixture loop itself: the robot drives along +x, straight, at about 0.1 m/s."""
    res = seed001_simulator().run()
    x, y, theta = res["state.x"][0], res["state.y"][0], res["state.theta"][0]
    assert 0.3 < x[-1] < 0.5
    assert np.all(np.abs(y) < 1e-12) and np.all(np.abs(theta) < 1e-12)


def test_batch_equals_single_runs_bitwise(blocks):
    sim = seed001_simulator(extra=[blocks.Noise(0.05)])
    batch = sim.run(batch=5, seed=7)
    assert batch.batch_size == 5
    for i in range(5):
        single = sim.run(batch=1, seed=7, run_indices=[i])
        assert single.equals(batch.select(i))
        for name in batch.signals:
            np.testing.assert_array_equal(single.signals[name][0], batch.signals[name][i])
    # the noise streams of different runs differ (otherwise the check above proves little)
    noise = batch["noise"][:, -1, 0]
    assert len(set(noise.tolist())) == 5


def test_identical_runs_in_a_batch_are_identical():
    res = seed001_simulator().run(batch=4)
    for i in range(1, 4):
        for name, data in res.signals.items():
            np.testing.assert_array_equal(data[i], data[0], err_msg=name)


@pytest.mark.parametrize("batch", [3, 9, 17])
def test_curved_run_batch_equals_single_bitwise(batch):
    """On a circle the heading varies, so vectorised sin/cos of every batch size are exercised."""
    sim = seed001_simulator(path=Circle((0.1, 0.5), 0.5, 0.1, -np.pi / 2), duration=8.0)
    single = sim.run(batch=1)
    assert np.ptp(single["state.theta"]) > 1.0  # it really turns
    res = sim.run(batch=batch)
    for i in range(batch):
        assert res.select(i).equals(single)


def test_same_seed_same_result_different_seed_different_noise(blocks):
    sim = seed001_simulator(extra=[blocks.Noise(0.05)])
    a = sim.run(batch=2, seed=123)
    b = sim.run(batch=2, seed=123)
    assert a.equals(b)
    c = sim.run(batch=2, seed=124)
    assert not a.equals(c)
    assert not np.array_equal(a["noise"], c["noise"])


def test_run_generators_are_independent_of_batch_composition():
    g_alone = run_generators(5, [3], "encoder")[0].standard_normal(4)
    g_in_batch = run_generators(5, [0, 1, 2, 3], "encoder")[3].standard_normal(4)
    np.testing.assert_array_equal(g_alone, g_in_batch)
    other = run_generators(5, [3], "gyro")[0].standard_normal(4)
    assert not np.array_equal(g_alone, other)


def test_per_run_mass_batch_equals_scalar_runs_bitwise():
    masses = np.array([12.0, 18.5, 25.0])
    batched = seed001_simulator(dataclasses.replace(SEED001_ROBOT, mass=masses)).run(batch=3)
    finals = []
    for i, mass in enumerate(masses):
        single = seed001_simulator(dataclasses.replace(SEED001_ROBOT, mass=float(mass))).run(batch=1)
        assert single.equals(batched.select(i))
        finals.append(single["state.x"][0, -1])
    # the mass matters (the runs are not trivially equal)
    assert len(set(finals)) == 3
