"""Seed 004 sec. 3.1: the SSL robot's velocity loop, two-degree-of-freedom against feedback-only.

Both structures run the SAME actuator chain and sensing (Fig. 8 without and with the feed-forward
block), one kernel block each, in this order within a plant step:

1. ``command``: the velocity command v_cmd received by radio (piecewise constant, robot frame);
2. ``encoders``: Hall pulses on the four motor shafts (:class:`~wheelsim.sensors.encoder.HallEncoder`);
3. ``imu``: gyro and accelerometer (:class:`~wheelsim.sensors.imu.SSL4Imu`, the TRUE robot);
4. ``velocity_kalman``: the sensor fusion (:class:`~wheelsim.estimation.ssl4_velocity_kalman.SSL4VelocityKalman`);
5. ``feedforward`` (2DOF only): eq. (3) with limits (:class:`~wheelsim.control.feedforward.FeedForwardReference`);
6. ``state_controller``: per-axis PI state controller (:mod:`wheelsim.control.ssl4_state_controller`)
   on v_d with a_ff added (2DOF) or on v_cmd (feedback-only), both clipped to the same acceleration
   budget and (``voltage_envelope``, the default) held within the same voltage envelope, f U_max on
   the model at the velocity estimate: the envelope the feed-forward plans v_d in, so neither
   structure may drive the motors further than the other;
7. ``acceleration_to_torque``: eqs. (9)-(10) with the rotor-inertia inverse dynamics;
8. ``torque_control``: eq. (13) per motor, writing the voltages.

The feedback gains are the same in both structures: tuned, per axis, to the loop's own 45 deg
phase-margin limit on this sensing (:func:`~wheelsim.control.ssl4_state_controller.tune_bandwidth`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..control.feedforward import FeedForwardReference
from ..control.ssl4_actuation import (
    _FFF,
    _KE,
    _KM,
    _MASS,
    _NMAT,
    _RES,
    _RW,
    _UMAX,
    AccelerationToTorque,
    TorqueControl,
    actuator_row,
    deadbeat_torque_gain,
)
from ..control.ssl4_state_controller import (
    AxisLoop,
    VelocityStateController,
    place_pi_gains,
    rotation_steady_gains,
    tune_bandwidth,
)
from ..estimation.ssl4_velocity_kalman import SSL4VelocityKalman, steady_state_gain
from ..models.ssl4 import SSL4Plant
from ..models.ssl4_params import SSL4Params
from ..planning.setpoints import Setpoint
from ..sensors.encoder import HallEncoder
from ..sensors.imu import SSL4Imu
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["step_commands", "ramp_turn_commands", "random_commands", "sample_hold", "rate_limited",
           "FUSIONS", "LoopSettings", "velocity_blocks", "FeedbackDesign", "design_feedback", "axis_loops", "build_velocity_loop", "STRUCTURES",
           "SequenceCommands", "sequence_kernel",
           "steady_voltages", "inside_envelope"]

STRUCTURES = ("two_dof", "feedback_only")


@njit(cache=True, inline="always")
def sequence_kernel(tick, t, state, params, noise, table, out):
    """Kernel of :class:`SequenceCommands`: out = this run's three columns of the table (params = [3 s])."""
    first = int(params[0])
    for i in range(3):
        out[i] = table[first + i]


@dataclass(frozen=True)
class LoopSettings:
    """Everything both structures share (the config's ``control`` and ``sensing`` sections)."""

    period: float = 1e-3
    accel_limit: tuple[float, float, float] = (4.0, 4.0, 40.0)
    feedforward_gains: tuple[float, float, float] = (40.0, 40.0, 40.0)
    voltage_fraction: float = 0.8
    phase_margin: float = 45.0
    hall_pulses_per_rev: int = 48
    imu_cutoff: float = 98.0
    gyro_std: float = 2e-3
    accel_std: float = 0.1
    kalman_accel_std: float = 0.1
    kalman_angular_accel_std: float = 200.0
    command_period: float = 0.01
    fusion: str = "encoders"
    voltage_envelope: bool = True


@dataclass(frozen=True)
class FeedbackDesign:
    """Per-axis bandwidths [rad/s] at the phase-margin limit, the gains they give, and the filter gains used."""

    bandwidth: tuple[float, float, float]
    kp: tuple[float, float, float]
    ki: tuple[float, float, float]
    kalman_gains: tuple[float, float, float, float]
    torque_gain: float

    def scaled(self, factor: float) -> FeedbackDesign:
        """The same design with every bandwidth times ``factor`` and its PI gains placed anew (> 1: beyond the
        margin limit, for the margin's verification on the simulated loop)."""
        bw = tuple(factor * b for b in self.bandwidth)
        gains = [place_pi_gains(b) for b in bw]
        return FeedbackDesign(bw, tuple(g[0] for g in gains), tuple(g[1] for g in gains), self.kalman_gains,
                              self.torque_gain)


FUSIONS = ("encoders", "encoders_gyro_accel")


def _kalman(model: SSL4Params, s: LoopSettings) -> SSL4VelocityKalman:
    """The velocity filter of ``s.fusion``: encoders only (a random walk whose steps are the acceleration
    budget: the encoders' low-pass), or encoders + gyro + accelerometer (the paper's fusion)."""
    if s.fusion not in FUSIONS:
        raise ValueError(f"fusion must be one of {FUSIONS}, not {s.fusion!r}")
    enc = HallEncoder(s.period, float(model.gear_ratio), s.hall_pulses_per_rev, (10, 11, 12, 13))
    full = s.fusion == "encoders_gyro_accel"
    return SSL4VelocityKalman(model, s.period, float(enc.resolution[0]),
                              accel_std=s.kalman_accel_std if full else s.accel_limit[0],
                              angular_accel_std=s.kalman_angular_accel_std if full else s.accel_limit[2],
                              gyro_std=s.gyro_std, wheel_speed="wheel_speed", gyro="gyro", accel="accel",
                              use_accelerometer=full, use_gyro=full)


def axis_loops(model: SSL4Params, s: LoopSettings) -> tuple[list[AxisLoop], tuple[float, float, float, float]]:
    """The linear sampled models of the x, y and omega loops on the sensing of ``s``, and the filter gains."""
    kf = _kalman(model, s)
    m = model.motor
    kt = deadbeat_torque_gain(model, s.period)
    lag = float(m.inductance) / float(m.resistance)
    norm_gain = kt * float(m.torque_constant) / float(m.resistance)
    kx = steady_state_gain(kf.q_a, float(kf.r_encoder[0]))
    ky = steady_state_gain(kf.q_a, float(kf.r_encoder[1]))
    k_enc, k_gyro = rotation_steady_gains(kf.q_w, float(kf.r_encoder[2]), kf.r_gyro)
    acc = kf.use_accelerometer
    loops = [AxisLoop(s.period, lag, norm_gain, s.imu_cutoff, "translation", kx, accelerometer=acc),
             AxisLoop(s.period, lag, norm_gain, s.imu_cutoff, "translation", ky, accelerometer=acc),
             AxisLoop(s.period, lag, norm_gain, s.imu_cutoff, "rotation", k_enc, k_gyro)]
    return loops, (kx, ky, k_enc, k_gyro)


def design_feedback(model: SSL4Params, s: LoopSettings) -> FeedbackDesign:
    """Tune every axis's bandwidth to ``s.phase_margin`` on the linear loop model (module docstring);
    :meth:`FeedbackDesign.scaled` moves it beyond that limit."""
    loops, kalman_gains = axis_loops(model, s)
    bw = tuple(tune_bandwidth(loop, s.phase_margin) for loop in loops)
    gains = [place_pi_gains(b) for b in bw]
    return FeedbackDesign(bw, tuple(g[0] for g in gains), tuple(g[1] for g in gains), kalman_gains,
                          deadbeat_torque_gain(model, s.period))


def velocity_blocks(truth: SSL4Params, model: SSL4Params, s: LoopSettings, design: FeedbackDesign, structure: str,
                    command: str = "velocity_command") -> list:
    """The on-board blocks 2-8 of the module docstring reading the velocity command ``command``."""
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, not {structure!r}")
    # the same voltage envelope for both structures (s.voltage_envelope): the state controller's output is
    # held within f U_max on the model, the envelope the feed-forward plans v_d in
    envelope = dict(model=model, voltage_fraction=s.voltage_fraction) if s.voltage_envelope else {}
    blocks = [
        HallEncoder(s.period, float(model.gear_ratio), s.hall_pulses_per_rev, (10, 11, 12, 13), name="encoders",
                    output="wheel_speed", labels=("w1", "w2", "w3", "w4")),
        SSL4Imu(truth, s.period, gyro_std=s.gyro_std, accel_std=s.accel_std, cutoff=s.imu_cutoff),
        _kalman(model, s),
    ]
    if structure == "two_dof":
        blocks.append(FeedForwardReference(model, s.period, s.feedforward_gains, s.accel_limit, s.voltage_fraction,
                                           command=command))
        ctrl = VelocityStateController(s.period, design.kp, design.ki, s.accel_limit, reference="velocity_desired",
                                       feedforward="accel_ff", **envelope)
    else:
        ctrl = VelocityStateController(s.period, design.kp, design.ki, s.accel_limit, reference=command,
                                       feedforward=None, **envelope)
    return blocks + [ctrl, AccelerationToTorque(model, s.period), TorqueControl(model, s.period, gain=design.torque_gain)]


class SequenceCommands(KernelBlockMixin):
    """Piecewise-constant velocity commands, one of several sequences per run (a batch of random draws).

    Parameters
    ----------
    sequences
        [(times (K_s,), values (K_s, 3)), ...]: S command sequences (as :func:`random_commands` gives).
    which
        (B,) the sequence index of every run of the batch.
    period
        Tick period [s].
    """

    kernel = staticmethod(sequence_kernel)
    inputs: tuple[str, ...] = ()

    def __init__(self, sequences, which, period: float, output: str = "velocity_command", name: str = "command") -> None:
        self.sequences = [(np.asarray(t, float), np.asarray(v, float)) for t, v in sequences]
        self.which = np.asarray(which, dtype=int)
        if self.which.ndim != 1 or np.any(self.which < 0) or np.any(self.which >= len(self.sequences)):
            raise ValueError(f"which must index the {len(self.sequences)} sequences, one entry per run")
        self.name, self.period, self.latency = name, float(period), 0.0
        self.output = output
        self.outputs = {output: SignalSpec((3,), "m/s, m/s, rad/s", ("v_x", "v_y", "omega"))}
        self.table_width = 3 * len(self.sequences)

    def kernel_setup(self, batch: int) -> KernelSetup:
        if batch != self.which.size:
            raise ValueError(f"SequenceCommands was built for {self.which.size} runs, not {batch}")
        first = np.array([v[0] for _, v in self.sequences])[self.which]
        return KernelSetup(np.zeros((batch, 0)), 3.0 * self.which[:, None].astype(float), {self.output: first})

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """Every sequence's command at ``times``, side by side: (len(times), 3 S)."""
        return np.concatenate([sample_hold(t, v, times) for t, v in self.sequences], axis=1)


def build_velocity_loop(truth: SSL4Params, model: SSL4Params, s: LoopSettings, design: FeedbackDesign,
                        structure: str, command_times, command_values):
    """(plant, blocks) of one structure ("two_dof" or "feedback_only") around the robot ``truth``.

    ``truth`` may hold per-run arrays (model mismatch corners); every controller block uses ``model``.
    """
    command = Setpoint(np.asarray(command_values, float), s.command_period, list(command_times),
                       output="velocity_command", unit="m/s, m/s, rad/s", labels=("v_x", "v_y", "omega"), name="command")
    return SSL4Plant(truth), [command, *velocity_blocks(truth, model, s, design, structure)]


# ---------------------------------------------------------------------------------------- commands
def step_commands(amplitude=(1.5, 2.0, 8.0), hold: float = 0.7, start: float = 0.1):
    """One step per axis from rest and back: y, then x, then omega (times [s], values (K, 3))."""
    ax, ay, aw = amplitude
    times = [0.0, start, start + hold, start + 2 * hold, start + 3 * hold]
    values = [[0, 0, 0], [0, ay, 0], [ax, 0, 0], [0, 0, aw], [0, 0, 0]]
    return np.array(times), np.array(values, dtype=float)


def ramp_turn_commands(speed: float = 2.0, turn: float = 4.0, update_period: float = 0.01):
    """Forward ramp to ``speed`` over 1 s, hold, then a turn ramped to ``turn`` rad/s over 0.5 s, then all
    down to rest over 1 s: 3.5 s of commands updated every ``update_period``."""
    t = np.round(np.arange(0.0, 3.5, update_period), 9)
    vy = np.interp(t, [0, 0.2, 1.2, 2.2, 3.2], [0, 0, speed, speed, 0])
    w = np.interp(t, [0, 1.5, 2.0, 2.2, 3.2], [0, 0, turn, turn, 0])
    vx = np.zeros_like(t)
    return t, np.column_stack([vx, vy, w])


def random_commands(rng: np.random.Generator, duration: float = 4.0, rate=(50.0, 100.0), bandwidth: float = 0.5,
                    scale=(1.0, 1.0, 3.0), limit=(2.5, 2.5, 8.0), dt: float = 1e-3, fade: float = 0.5):
    """An SSL-like command sequence: radio updates at random intervals 1/rate (50-100 Hz, on the dt grid)
    carrying the current value of a smooth random velocity (white noise through two first-order
    low-passes at ``bandwidth`` Hz on the dt grid, scaled to standard deviation ``scale`` per axis,
    clipped to ``limit``, faded in over the first ``fade`` seconds so the robot starts at rest): what a
    position controller following a moving target sends."""
    grid = np.arange(0.0, duration + dt / 2, dt)
    a = np.exp(-2 * np.pi * bandwidth * dt)
    noise = rng.standard_normal((grid.size, 3))
    one = np.zeros(3)
    two = np.zeros(3)
    smooth = np.zeros((grid.size, 3))
    for k in range(grid.size):
        one = a * one + (1 - a) * noise[k]
        two = a * two + (1 - a) * one
        smooth[k] = two
    # the stationary standard deviation of the cascade, for the scaling: sum of its squared impulse response
    h = np.zeros(20000)
    o = t2 = 0.0
    for k in range(h.size):
        o = a * o + (1 - a) * (1.0 if k == 0 else 0.0)
        t2 = a * t2 + (1 - a) * o
        h[k] = t2
    smooth *= np.asarray(scale) / np.sqrt(np.sum(h * h))
    smooth *= np.clip(grid / fade, 0.0, 1.0)[:, None]
    times = [0.0]
    while times[-1] < duration:
        times.append(times[-1] + np.round(1.0 / rng.uniform(*rate) / dt) * dt)
    times = np.round(np.array(times[:-1]), 9)
    values = smooth[np.round(times / dt).astype(int)]
    return times, np.clip(values, -np.asarray(limit), np.asarray(limit))


def steady_voltages(model: SSL4Params, velocity) -> np.ndarray:
    """(N, 4) motor voltages that hold the robot-frame velocities ``velocity`` (N, 3) on ``model`` at zero acceleration.

    U_i = k_EMF n_i + R_A T_i / k_M with n = R_G G v / r_w and T = r_w F_ff Q, Q = m omega [-v_y, v_x, 0]
    (eq. 10 at a = 0: only the Coriolis force), the model the feed-forward plans with.
    """
    row = actuator_row(model)
    v = np.atleast_2d(np.asarray(velocity, float))
    nmat, fff = row[_NMAT:_NMAT + 12].reshape(4, 3), row[_FFF:_FFF + 12].reshape(4, 3)
    rw, mass, ke, res, km = row[_RW], row[_MASS], row[_KE], row[_RES], row[_KM]
    q = np.column_stack([-mass * v[:, 2] * v[:, 1], mass * v[:, 2] * v[:, 0], np.zeros(len(v))])
    return ke * v @ nmat.T + res / km * rw * q @ fff.T


def inside_envelope(values, model: SSL4Params, fraction: float, iterations: int = 50) -> np.ndarray:
    """The velocity commands ``values`` (N, 3), each scaled by the largest s in (0, 1] whose steady voltages
    (:func:`steady_voltages`) stay within ``fraction`` U_max: commands the robot can hold inside the
    voltage envelope both structures get (a command outside it cannot be followed by either). Bisection on s.
    """
    v = np.asarray(values, float)
    limit = fraction * actuator_row(model)[_UMAX]  # the row refuses a per-run batch (one planning robot)
    ok = np.abs(steady_voltages(model, v)).max(axis=1) <= limit
    low, high = np.where(ok, 1.0, 0.0), np.ones(len(v))
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        fits = np.abs(steady_voltages(model, v * mid[:, None])).max(axis=1) <= limit
        low, high = np.where(fits, mid, low), np.where(fits, high, mid)
    return v * low[:, None]


def sample_hold(times, values, t) -> np.ndarray:
    """The piecewise-constant command at the times ``t`` (the value of the last switching time <= t)."""
    idx = np.searchsorted(np.asarray(times), np.asarray(t) + 1e-12, side="right") - 1
    return np.asarray(values)[np.clip(idx, 0, None)]


def rate_limited(command: np.ndarray, dt: float, limit) -> np.ndarray:
    """The command (T, 3) followed at most at the acceleration budget: the best any controller with that budget can do."""
    out = np.zeros_like(command)
    lim = np.asarray(limit, float) * dt
    for k in range(1, command.shape[0]):
        out[k] = out[k - 1] + np.clip(command[k] - out[k - 1], -lim, lim)
    return out
