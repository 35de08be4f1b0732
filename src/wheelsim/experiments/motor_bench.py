"""Seed 001's simulated motor test bench (sec. 3.2): voltage steps, run-downs, identification.

The suspended, unloaded motor (:class:`~wheelsim.models.motor.BenchMotorPlant`) is driven open
loop by the bench driver (:class:`~wheelsim.control.open_loop.BenchCommand`), one batch row per
voltage. Each run's voltage is held until the speed is steady, then
removed: the armature opens and the motor coasts (eq. 7). The speed is what the Hall-pulse
encoder reports (6 pulses per motor revolution, 1:64 gear), with Gaussian noise.
:func:`wheelsim.models.motor_identification.identify_motor` then finds B of every level by
eq. (6), t_m of every run-down and J = t_m B by eq. (9). :func:`steady_speeds` is the open-loop
simulation of Table 2 (sec. 3.3).

See Also
--------
wheelsim.experiments.motor_identification : the experiment's loop.
wheelsim.experiments.motor_identification_schema : the paper's tables and the YAML schema.
wheelsim.models.motor_identification : the identification routine, usable on real records.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..control.open_loop import BenchCommand, ConstantVoltage
from ..models.motor import BenchMotorPlant, DCMotorParams, MotorPlant
from ..models.motor_identification import MotorIdentification, identify_motor
from ..sensors.encoder import HallEncoder
from ..sim import Result, Simulator

__all__ = [
    "simulate_bench",
    "bench_records",
    "steady_speeds",
    "identify_records",
]


def simulate_bench(
    motor: DCMotorParams,
    voltage,
    hold: float,
    run_down: float,
    encoder_period: float,
    pulses_per_rev: int = 6,
    speed_noise_std: float = 0.0,
    armature_open: bool = True,
    dt: float = 1e-3,
    record_period: float | None = None,
    seed: int = 0,
    run_indices: Sequence[int] | None = None,
    encoder_name: str = "encoder",
    integrator: str = "rk4",
) -> Result:
    """Simulate the seed 001 bench test (sec. 3.2): step at t = 0, held ``hold`` s, then ``run_down`` s.

    One batch row per voltage; ``motor`` fields may be per-row arrays (Table 1's rows). The Hall
    encoder (``speed_measured``, seed 001 sec. 1.1) reads the output shaft through the gear; the
    driver runs at the encoder period, so the step and removal fall on encoder ticks.

    Returns
    -------
    Result with ``state`` (speed, angle), ``bench_command`` (voltage, connected) and
    ``speed_measured`` (the encoder's speed, channel ``motor``).
    """
    voltage = np.asarray(voltage, dtype=float).reshape(-1)
    plant = BenchMotorPlant(motor)
    driver = BenchCommand(voltage, 0.0, hold, encoder_period, armature_open=armature_open)
    encoder = HallEncoder(
        encoder_period,
        gear_ratio=float(np.asarray(motor.gear_ratio)),
        pulses_per_rev=pulses_per_rev,
        angle_states=(1,),
        name=encoder_name,
        output="speed_measured",
        labels=("motor",),
        speed_noise_std=speed_noise_std,
    )
    sim = Simulator(
        plant, [driver, encoder], dt=dt, duration=hold + run_down, integrator=integrator,
        record_period=record_period if record_period is not None else encoder_period,
    )
    return sim.run(batch=voltage.size, seed=seed, run_indices=run_indices)


def bench_records(result: Result, encoder_period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, voltage, speed) as the robot would log them: the samples at the encoder ticks.

    ``time`` is (T,), ``voltage`` and ``speed`` (B, T) (commanded voltage, encoder speed).
    """
    every = round(encoder_period / float(result.meta["record_period"]))
    if every < 1 or abs(every * float(result.meta["record_period"]) - encoder_period) > 1e-9:
        raise ValueError("the encoder period must be a whole multiple of the record period")
    sl = slice(0, None, every)
    return result.time[sl], result["bench_command.voltage"][:, sl], result["speed_measured.motor"][:, sl]


def steady_speeds(motor: DCMotorParams, voltage, duration: float, dt: float = 1e-3) -> np.ndarray:
    """Speed of the connected motor ``duration`` s after a voltage step from rest, one per voltage.

    The open-loop simulation of seed 001 sec. 3.3 (Table 2); for ``duration`` >> T it is the
    steady state K_t V / (R_a B + K_t K_e) of eq. (10).
    """
    voltage = np.asarray(voltage, dtype=float).reshape(-1)
    hold = ConstantVoltage(voltage, duration, labels=("motor",))
    sim = Simulator(MotorPlant(motor), [hold], dt=dt, duration=duration, record_period=duration)
    return sim.run(batch=voltage.size)["state.speed"][:, -1]


def identify_records(
    result: Result,
    motor: DCMotorParams,
    encoder_period: float,
    steady_window: float,
    run_down_method: str = "fit",
    armature_open: bool = True,
    smoothing: int = 5,
) -> MotorIdentification:
    """Run :func:`~wheelsim.models.motor_identification.identify_motor` on a :func:`simulate_bench` result.

    Only what the robot would log is used (:func:`bench_records`); the motor's K_t, K_e and R_a
    are taken as known (seed 001 sec. 2.1: from the datasheet). ``"crossing"`` subtracts half the
    counting window as the delay of the encoder's samples.
    """
    t, v, w = bench_records(result, encoder_period)
    return identify_motor(
        t, v, w, float(motor.torque_constant), float(motor.back_emf_constant), float(motor.resistance),
        steady_window=steady_window, run_down_method=run_down_method, armature_open=armature_open,
        smoothing=smoothing, sample_delay=0.5 * encoder_period,
    )

