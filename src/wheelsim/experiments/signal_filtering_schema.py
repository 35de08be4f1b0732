"""YAML schema of loop ``signal_filtering``: the sections of its scenario file.

Each section is a strict pydantic model (an unknown key is an error); :class:`Config` is the whole
file; :data:`SIGNALS` and :func:`recorded_series` name and read the signals a run records (for
the experiment and its figures alike). The experiment (design tests, evaluation runs, metrics
and the loop) is in :mod:`wheelsim.experiments.signal_filtering`; the names defined here are
imported from this module.

See Also
--------
configs/seed001_signal_filtering.yaml : the shipped scenario.
docs/seed001_signal_filtering.md : what each setting means for the seed's comparison.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from ..models.motor import SEED001_LEFT_MOTOR, DCMotorParams
from ..scenario.schema import CommonConfig, Strict
from ..sensors.current import ARDUINO_MEGA_PWM_FREQUENCY, CurrentSensorParams

__all__ = [
    "MotorSection",
    "SamplingSection",
    "CurrentSensorSection",
    "SpeedSensorSection",
    "FiltersSection",
    "DesignSection",
    "AnalysisSection",
    "Config",
    "SIGNALS",
    "recorded_series",
]

PositiveFloat = Annotated[float, Field(gt=0)]


class MotorSection(Strict):
    """``motor:``: which motor and the applied voltage."""

    preset: Literal["seed001_left"] = Field("seed001_left", description="SEED001_LEFT_MOTOR (effective constants of Table 1)")
    voltage: float = Field(10.30, gt=0, description="armature voltage applied at t = 0 [V]; 10.30 V is PWM 225 in seed 001 Table 1")
    pwm: int = Field(225, ge=0, le=255, description="PWM command the voltage corresponds to (informational)")

    def params(self) -> DCMotorParams:
        return SEED001_LEFT_MOTOR


class SamplingSection(Strict):
    """``sampling:``: the microcontroller's sample period for both sensors and filters."""

    period: float = Field(0.05, gt=0, description="sample period T_s [s] of the ADC, the Hall count window and the filters")


class CurrentSensorSection(Strict):
    """``current_sensor:``: ACS712-30A-like sensor, 10-bit ADC, PWM interference."""

    sensitivity: float = Field(0.066, gt=0, description="S [V/A]")
    zero_current_output: float = Field(2.5, gt=0, description="output at zero current [V]")
    rated_current: float = Field(30.0, gt=0, description="rated range +-I [A]")
    adc_bits: int = Field(10, ge=1, le=24)
    adc_reference: float = Field(5.0, gt=0, description="ADC reference [V]")
    ripple_frequency: float = Field(ARDUINO_MEGA_PWM_FREQUENCY, gt=0, description="PWM frequency of the ripple [Hz]")
    ripple_amplitude: float = Field(1.0, ge=0, description="ripple amplitude, equivalent input current [A]")
    noise_std: float = Field(0.25, ge=0, description="white interference noise, equivalent input current [A]")

    def params(self) -> CurrentSensorParams:
        return CurrentSensorParams(**self.model_dump())


class SpeedSensorSection(Strict):
    """``speed_sensor:``: Hall encoder on the motor shaft plus additive white noise."""

    pulses_per_rev: int = Field(6, ge=1, description="Hall pulses per motor revolution")
    noise_std: float = Field(0.3, ge=0, description="white noise added to the encoder speed [rad/s]")


class FiltersSection(Strict):
    """``filters:``: the scalar Kalman filter (both signals) and the first-order filter."""

    current_process_variance: PositiveFloat | Literal["max_likelihood"] = Field(0.05, description="sigma_Q^2 for current [A^2]")
    speed_process_variance: PositiveFloat | Literal["max_likelihood"] = Field("max_likelihood", description="sigma_Q^2 for speed [(rad/s)^2]")
    initial_covariance: float = Field(100.0, gt=0, description="P0, both signals")
    initial_estimate: float = Field(0.0, description="x0, both signals (the motor is at rest)")
    lowpass_time_constant: float = Field(0.0674, gt=0, description="tau of the first-order filter [s]")
    lowpass_initial_output: float = Field(0.0, description="y_{-1} of the first-order filter")


class DesignSection(Strict):
    """``design:``: the records sigma_R^2 (and a maximum-likelihood sigma_Q^2) are taken from."""

    tests: int = Field(4, ge=1, le=1000, description="number of design records (the seed's 'tests')")
    grid_low: float = Field(1.0e-4, gt=0, description="smallest sigma_Q^2 of the likelihood grid")
    grid_high: float = Field(1.0e2, gt=0, description="largest sigma_Q^2 of the likelihood grid")
    grid_points: int = Field(121, ge=2, le=100_000, description="log-spaced grid points")


class AnalysisSection(Strict):
    """``analysis:``: the steady-state window t >= steady_state_start (to the end of the record)."""

    steady_state_start: float = Field(4.0, gt=0, description="start of the steady-state window [s]")


class Config(CommonConfig):
    """Schema of a ``loop: signal_filtering`` scenario."""

    motor: MotorSection = Field(default_factory=MotorSection)
    sampling: SamplingSection = Field(default_factory=SamplingSection)
    current_sensor: CurrentSensorSection = Field(default_factory=CurrentSensorSection)
    speed_sensor: SpeedSensorSection = Field(default_factory=SpeedSensorSection)
    filters: FiltersSection = Field(default_factory=FiltersSection)
    design: DesignSection = Field(default_factory=DesignSection)
    analysis: AnalysisSection = Field(default_factory=AnalysisSection)


# ---------------------------------------------------------------------------------------- recorded signals
#: the two filtered signals: name -> (raw bus signal, unit)
SIGNALS = {"current": ("current_measured", "A"), "speed": ("speed_measured", "rad/s")}


def recorded_series(result, name: str):
    """A (B, T) series of a run's :class:`~wheelsim.sim.Result`: a (1,)-shaped bus signal or the plant's speed."""
    if name == "speed_true":
        return result["state.speed"]
    if name == "current_true":
        return result["current_measured_true"][..., 0]
    return result[name][..., 0]
