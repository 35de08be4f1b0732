"""Seed 001's printed tables and the YAML schema of loop ``motor_identification``.

Seed 001 Tables 1 and 2 (left motor) as printed, the sensor-vs-tachometer percentage of Table 1
(:func:`sensor_error_pct`) and the H-bridge's PWM -> voltage curve through the voltages the seed
measured (:func:`pwm_to_voltage`); then the scenario file's sections, each a strict pydantic model
(an unknown key is an error), and :class:`Config`, the whole file. The schema comes with the data
because :class:`DriverSection` evaluates :func:`pwm_to_voltage`. The loop is in
:mod:`wheelsim.experiments.motor_identification`; the names defined here are imported from this
module.

See Also
--------
wheelsim.experiments.motor_identification : the experiment's loop.
configs/seed001_motor_identification.yaml : the shipped scenario.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..models.motor import SEED001_LEFT_MOTOR, DCMotorParams
from ..models.motor_identification import RUN_DOWN_METHODS
from ..scenario.components import MotorConfig
from ..scenario.schema import CommonConfig, Strict

__all__ = [
    "Table1Row",
    "Table2Row",
    "SEED001_TABLE1",
    "SEED001_TABLE1_AVERAGES",
    "SEED001_TABLE2",
    "pwm_to_voltage",
    "sensor_error_pct",
    "MotorSection",
    "DriverSection",
    "BenchSection",
    "EncoderSection",
    "IdentificationSection",
    "Config",
]


# ---------------------------------------------------------------------------------------- the paper's data
@dataclass(frozen=True)
class Table1Row:
    """One row of seed 001 Table 1 (left motor), in SI units (the table prints B, J in milli-units)."""

    pwm: int
    pwm_pct: float
    voltage: float  # multimeter [V]
    sensor_speed: float  # mean Hall-sensor speed [rad/s]
    tachometer_speed: float  # [rad/s]
    sensor_error_pct: float  # printed in parentheses [%]
    viscous_friction: float  # B [N m s/rad]
    inertia: float  # J [kg m^2] (the table's unit "(N m/rad/s) s")


@dataclass(frozen=True)
class Table2Row:
    """One row of seed 001 Table 2 (left motor)."""

    pwm: int
    pwm_pct: float
    voltage: float  # measured [V]
    measured_speed: float  # average measured speed [rad/s]
    simulated_speed: float  # the paper's Simulink result [rad/s]
    printed_error_pct: float  # in parentheses [%]


#: Seed 001 Table 1 as printed.
SEED001_TABLE1: tuple[Table1Row, ...] = (
    Table1Row(25, 10, 0.810, 1.0965, 0.8897, -23.24, 3.4070e-3, 0.2380e-3),
    Table1Row(75, 30, 4.845, 8.8625, 8.9599, 1.08, 2.5172e-3, 1.1050e-3),
    Table1Row(150, 60, 8.430, 15.9928, 16.5583, 3.40, 2.4264e-3, 1.6990e-3),
    Table1Row(225, 90, 10.300, 19.2081, 19.9076, 3.51, 2.4687e-3, 1.9000e-3),
)
#: Table 1's "average of values" (B, J): over ALL the PWM levels measured, not the four rows shown.
SEED001_TABLE1_AVERAGES = (2.46275e-3, 1.54223e-3)
#: Seed 001 Table 2 as printed (row 3's -2.97 % is a typo: its own numbers give 0.30 %).
SEED001_TABLE2: tuple[Table2Row, ...] = (
    Table2Row(25, 10, 0.81, 1.0960, 1.525, 39.14),
    Table2Row(75, 30, 4.84, 8.8625, 9.116, -2.86),
    Table2Row(100, 40, 6.45, 12.1040, 12.140, -2.97),
    Table2Row(200, 80, 9.80, 18.2140, 18.450, -1.29),
)


def sensor_error_pct(sensor_speed, tachometer_speed):
    """Seed 001 Table 1's percentage in parentheses: 100 (w_tacho - w_sensor) / w_tacho.

    This is the sign convention that reproduces the printed column (-23.24 % where the sensor reads
    HIGH at PWM 25); the usual "error of the sensor", (w_sensor - w_tacho) / w_tacho, is its negative.
    """
    tacho = np.asarray(tachometer_speed, dtype=float)
    return 100.0 * (tacho - np.asarray(sensor_speed, dtype=float)) / tacho


def pwm_to_voltage(pwm, pwm_points: Sequence[float], voltage_points: Sequence[float], interpolation: str = "pchip"):
    """Armature voltage of the H-bridge at a PWM duty value, interpolated through measured points.

    The seed's multimeter readings (Table 1: 0.810, 4.845, 8.430, 10.300 V at PWM 25, 75, 150, 225;
    Table 2 adds 6.45 V at 100 and 9.80 V at 200) show the bridge is far from linear in the duty.
    ``interpolation`` is ``"pchip"`` (shape-preserving cubic, monotone between monotone data;
    Fritsch & Carlson 1980, via :class:`scipy.interpolate.PchipInterpolator`) or ``"linear"``.
    PWM values outside the measured range raise ValueError (no extrapolation).
    """
    x = np.asarray(pwm_points, dtype=float)
    y = np.asarray(voltage_points, dtype=float)
    order = np.argsort(x)
    x, y = x[order], y[order]
    pwm = np.asarray(pwm, dtype=float)
    if np.any(pwm < x[0] - 1e-9) or np.any(pwm > x[-1] + 1e-9):
        raise ValueError(f"PWM values must lie within the measured range [{x[0]:g}, {x[-1]:g}]")
    if interpolation == "linear":
        return np.interp(pwm, x, y)
    if interpolation == "pchip":
        from scipy.interpolate import PchipInterpolator  # here for speed: validating imports this module (issue 12)

        return PchipInterpolator(x, y)(pwm)
    raise ValueError(f"interpolation must be 'pchip' or 'linear', got {interpolation!r}")


# ---------------------------------------------------------------------------------------- schema
class MotorSection(MotorConfig):
    """The bench motor (constants at the wheel shaft); keys left out come from ``preset``."""

    preset: Literal["seed001_left"] = Field("seed001_left", description="seed 001's left motor (REFERENCES.md constants)")

    @model_validator(mode="after")
    def _fill(self):
        for name, value in self.filled_from(SEED001_LEFT_MOTOR).model_dump().items():
            object.__setattr__(self, name, value)
        return self

    def motor(self) -> DCMotorParams:
        return self.params(f"config, preset {self.preset}")


class DriverSection(Strict):
    """The H-bridge: measured PWM -> armature voltage points, interpolated between."""

    pwm_points: list[float] = Field([25, 75, 100, 150, 200, 225], min_length=2, description="PWM duty values (0-255)")
    voltage_points: list[float] = Field(
        [0.810, 4.845, 6.45, 8.430, 9.80, 10.300], min_length=2, description="multimeter voltage at each PWM point [V]"
    )
    interpolation: Literal["pchip", "linear"] = "pchip"
    pwm_full_scale: float = Field(255.0, gt=0, description="PWM value of 100 % duty")

    @model_validator(mode="after")
    def _check(self):
        if len(self.pwm_points) != len(self.voltage_points):
            raise ValueError("pwm_points and voltage_points need the same length")
        if len(set(self.pwm_points)) != len(self.pwm_points):
            raise ValueError("pwm_points must be distinct")
        return self

    def voltage(self, pwm) -> np.ndarray:
        return pwm_to_voltage(pwm, self.pwm_points, self.voltage_points, self.interpolation)


class BenchSection(Strict):
    """The open-loop step sequence of seed 001 sec. 3.2, one batch row per PWM level."""

    pwm_start: float = Field(25, gt=0, description="first PWM level (10 % of 255)")
    pwm_stop: float = Field(225, gt=0, description="last PWM level (90 %)")
    pwm_step: float = Field(5, gt=0, description="PWM spacing (5/255 = 1.96 %, the seed's 'about 2 %')")
    hold: float = Field(8.0, gt=0, description="time the voltage is held [s]; several T for a steady state")
    run_down: float = Field(4.0, gt=0, description="time after the voltage is removed [s]")
    armature_open: bool = Field(True, description="the run-down coasts with the armature open (eq. 7)")

    @model_validator(mode="after")
    def _check(self):
        if self.pwm_stop < self.pwm_start:
            raise ValueError("pwm_stop must not be below pwm_start")
        return self

    def levels(self) -> np.ndarray:
        n = int(np.floor((self.pwm_stop - self.pwm_start) / self.pwm_step + 1e-9)) + 1
        return self.pwm_start + self.pwm_step * np.arange(n)


class EncoderSection(Strict):
    """The Hall-pulse encoder that measures the bench speed."""

    period: float = Field(0.01, gt=0, description="sample period = counting window [s]")
    pulses_per_rev: int = Field(6, ge=1, description="pulses per MOTOR revolution (seed 001 sec. 1.1)")
    speed_noise_std: float = Field(0.2, ge=0, description="Gaussian noise on the reported speed [rad/s]")


class IdentificationSection(Strict):
    """Settings of :func:`~wheelsim.models.motor_identification.identify_motor`."""

    steady_window: float = Field(3.0, gt=0, description="averaging window at the end of each step [s]")
    run_down_method: Literal[RUN_DOWN_METHODS] = "fit"  # type: ignore[valid-type]
    smoothing: int = Field(5, ge=1, description="moving-average width of the 'crossing' method [samples]")


class Table1Section(Strict):
    """The run-down round trip of Table 1's J column."""

    hold: float = Field(8.0, gt=0, description="step length before the run-down [s]")
    run_down: float = Field(4.0, gt=0, description="run-down length [s]")


class Config(CommonConfig):
    """Schema of a ``loop: motor_identification`` scenario (seed 001 Tables 1 and 2)."""

    motor: MotorSection = Field(default_factory=MotorSection)
    driver: DriverSection = Field(default_factory=DriverSection)
    bench: BenchSection = Field(default_factory=BenchSection)
    encoder: EncoderSection = Field(default_factory=EncoderSection)
    identification: IdentificationSection = Field(default_factory=IdentificationSection)
    table1: Table1Section = Field(default_factory=Table1Section)
    table2_duration: float = Field(10.0, gt=0, description="open-loop simulation time of Table 2 [s]")

    @model_validator(mode="after")
    def _bench_duration(self):
        """sim.duration is the bench's hold + run-down: filled in, or checked when given."""
        total = self.bench.hold + self.bench.run_down
        if "duration" in self.sim.model_fields_set and abs(self.sim.duration - total) > 1e-9:
            raise ValueError(f"sim.duration must be bench.hold + bench.run_down = {total:g} s (or left out)")
        object.__setattr__(self.sim, "duration", total)
        return self
