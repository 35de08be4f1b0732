"""YAML names of plants and blocks for ``loop: closed_loop`` (:mod:`wheelsim.scenario.closed_loop`).

Each ``*Block`` model is the schema of one block type's keys: its timing (``period``, and
``latency`` where the block supports one), its parameters, and the names of the bus signals it
reads and writes. A field that names a signal is marked ``signal="input"`` or ``"output"`` (and
an output prefix ``"output_prefix"``) in its schema, so the loop can check the wiring key by key.
The builders construct the library's own blocks; nothing here computes anything.

This module holds the shared machinery (:class:`BlockBase`, the signal-field markers) and the
generic plants and blocks; the paper-specific ones register from ``blocks_seed000`` ... ``blocks_seed004``.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field, NonNegativeFloat, PositiveFloat

from ..control.disturbance_rejection import DisturbanceRejectionController
from ..control.pi import PIController
from ..control.static_gain import StaticGain
from ..estimation.cv_kalman import ConstantVelocityKalmanBlock
from ..estimation.eso import ExtendedStateObserver
from ..models.differential import DifferentialDrivePlant, UnicyclePlant
from ..planning.setpoints import Setpoint
from ..sensors.encoder import HallEncoder
from ..sensors.pose import NoisyPoseSensor
from .components import DifferentialDriveConfig, UnicycleConfig
from .registry import registry
from .schema import Strict

__all__ = [
        "BlockBase",
    "SetpointBlock",
    "StaticGainBlock",
    "HallEncoderBlock",
    "NoisyPoseSensorBlock",
    "ExtendedStateObserverBlock",
    "ConstantVelocityKalmanBlockConfig",
    "PIBlock",
    "DisturbanceRejectionBlock",
    "signal_fields",
]

PLANTS = registry("plant")
BLOCKS = registry("block")

Matrix = float | list[float] | list[list[float]]
Positive = PositiveFloat  # > 0 (infinity allowed: an unbounded limit)
NonNegative = NonNegativeFloat
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
#: a gain per channel: one for all, (C,) or per run and channel (B, C) (a tuner's population)
PerRun = float | list[float] | list[list[float]]


def _input(default: str | None, description: str) -> Any:
    return Field(default, description=f"bus signal read: {description}", json_schema_extra={"signal": "input"})


def _output(default: str, description: str, prefix: bool = False) -> Any:
    role = "output_prefix" if prefix else "output"
    return Field(default, description=f"bus signal written: {description}", json_schema_extra={"signal": role})


def signal_fields(model: type[Strict]) -> dict[str, str]:
    """Field name -> "input" / "output" / "output_prefix" for the fields of ``model`` that name signals."""
    out = {}
    for name, info in model.model_fields.items():
        extra = info.json_schema_extra
        if isinstance(extra, dict) and "signal" in extra:
            out[name] = str(extra["signal"])
    return out



# ---------------------------------------------------------------------------------------- plants
@PLANTS.register("differential_drive", DifferentialDriveConfig)
def build_differential_drive_plant(cfg: DifferentialDriveConfig) -> DifferentialDrivePlant:
    """Seed 001's motor-driven differential drive; input: the two motor voltages."""
    return DifferentialDrivePlant(cfg.params(), initial_pose=cfg.initial_pose)


@PLANTS.register("unicycle", UnicycleConfig)
def build_unicycle_plant(cfg: UnicycleConfig) -> UnicyclePlant:
    """Kinematic unicycle; input: the velocity command [v, Omega]."""
    return UnicyclePlant(initial_pose=cfg.initial_pose)


# ---------------------------------------------------------------------------------------- blocks
class BlockBase(Strict):
    """Keys every block has: its name (also its random stream's) and its sample period."""

    name: str | None = Field(None, description="unique block name; default: the block's type")
    period: float = Field(..., gt=0, description="sample period [s], a whole number of plant steps")


class SetpointBlock(BlockBase):
    """``type: setpoint``: a piecewise-constant reference (:class:`~wheelsim.planning.setpoints.Setpoint`)."""

    values: list[float] | list[list[float]] = Field(..., description="levels: (C,) constant, or (K, C) one row per time")
    times: list[float] = Field([0.0], description="switching times [s], from 0, increasing")
    unit: str = ""
    output: str = _output("setpoint", "the reference")


@BLOCKS.register("setpoint", SetpointBlock)
def build_setpoint(cfg: SetpointBlock) -> Setpoint:
    """Piecewise-constant reference: steps, staircases, constants."""
    return Setpoint(cfg.values, cfg.period, cfg.times, output=cfg.output, unit=cfg.unit, name=cfg.name or "setpoint")


class StaticGainBlock(BlockBase):
    """``type: static_gain``: y = K x + c (:class:`~wheelsim.control.static_gain.StaticGain`)."""

    gain: Matrix = Field(..., description="K: scalar (with size), (n,) diagonal or (m, n)")
    size: int | None = Field(None, ge=1, description="input size n (needed for a scalar gain)")
    offset: float | list[float] = Field(0.0, description="c")
    unit: str = ""
    input: str = _input(..., "x")
    output: str = _output(..., "y")


@BLOCKS.register("static_gain", StaticGainBlock)
def build_static_gain(cfg: StaticGainBlock) -> StaticGain:
    """Static linear map y = K x + c (unit conversion, scaling, mixing)."""
    return StaticGain(cfg.gain, cfg.period, cfg.input, cfg.output, size=cfg.size, offset=cfg.offset, unit=cfg.unit,
                      name=cfg.name or "static_gain")


class HallEncoderBlock(BlockBase):
    """``type: hall_encoder``: Hall pulses on motor shafts (:class:`~wheelsim.sensors.encoder.HallEncoder`)."""

    gear_ratio: Positive | list[Positive] = Field(64.0, description="motor revolutions per wheel revolution")
    pulses_per_rev: int = Field(6, ge=1, description="pulses per MOTOR revolution")
    angle_states: list[int] = Field([5, 6], min_length=1, description="indices of the wheel angles in the plant state")
    latency: float = Field(0.0, ge=0, description="[s]")
    speed_noise_std: float = Field(0.0, ge=0, description="white noise added to each speed reading [rad/s]")
    output: str = _output("wheel_speed_measured", "speeds [rad/s]; also <output>_counts (cumulative pulses)")


@BLOCKS.register("hall_encoder", HallEncoderBlock)
def build_hall_encoder(cfg: HallEncoderBlock) -> HallEncoder:
    """Hall-pulse encoders: speed from the pulses counted in each sample (seed 001 sec. 3.1)."""
    return HallEncoder(cfg.period, cfg.gear_ratio, cfg.pulses_per_rev, tuple(cfg.angle_states), latency=cfg.latency,
                       name=cfg.name or "hall_encoder", output=cfg.output, speed_noise_std=cfg.speed_noise_std)


class NoisyPoseSensorBlock(BlockBase):
    """``type: noisy_pose_sensor``: pose + Gaussian noise (:class:`~wheelsim.sensors.pose.NoisyPoseSensor`)."""

    position_std: float = Field(5e-4, ge=0, description="sigma_p [m]")
    heading_std: float = Field(1e-3, ge=0, description="sigma_theta [rad]")
    output: str = _output("pose_measured", "[X, Y, theta]")


@BLOCKS.register("noisy_pose_sensor", NoisyPoseSensorBlock)
def build_noisy_pose_sensor(cfg: NoisyPoseSensorBlock) -> NoisyPoseSensor:
    """The plant's pose (state 0:3) with Gaussian noise (seed 000 sec. 4)."""
    return NoisyPoseSensor(cfg.period, cfg.position_std, cfg.heading_std, output=cfg.output, name=cfg.name or "noisy_pose_sensor")


class ExtendedStateObserverBlock(BlockBase):
    """``type: eso``: ESO/GPI of order p (:class:`~wheelsim.estimation.eso.ExtendedStateObserver`)."""

    order: int = Field(2, ge=1, description="p: 1 LESO, >= 2 GPI")
    bandwidth: PerRun = Field(..., description="omega_0 [rad/s] > 0: one, per channel (C,) or per run (B, C)")
    input_gain: Matrix = Field(..., description="nominal G: scalar, (C,) diagonal or (C, m)")
    channels: list[str] = Field(..., min_length=1, description="channel labels (their number is C)")
    initialize_from_measurement: bool = True
    unit: str = ""
    measurement: str = _input(..., "q (or e itself without a reference)")
    reference: str | None = _input(None, "q_d; the observer then watches e = q - q_d")
    input: str = _input(..., "the applied input u")
    reference_acceleration: str | None = _input(None, "q_d'' (known acceleration -q_d'')")
    output: str = _output("eso", "prefix: <output>_error, _error_rate, _disturbance, _state", prefix=True)


@BLOCKS.register("eso", ExtendedStateObserverBlock)
def build_eso(cfg: ExtendedStateObserverBlock) -> ExtendedStateObserver:
    """Extended-state (GPI/LESO) observer of e'' = f + G u (seed 000 eqs. 27-29)."""
    return ExtendedStateObserver(cfg.order, cfg.bandwidth, cfg.input_gain, cfg.period, channels=tuple(cfg.channels),
                                 measurement=cfg.measurement, reference=cfg.reference, input=cfg.input,
                                 reference_acceleration=cfg.reference_acceleration, output=cfg.output,
                                 name=cfg.name or "eso", unit=cfg.unit,
                                 initialize_from_measurement=cfg.initialize_from_measurement)


class ConstantVelocityKalmanBlockConfig(BlockBase):
    """``type: cv_kalman``: constant-velocity Kalman filter (:class:`~wheelsim.estimation.cv_kalman.ConstantVelocityKalmanBlock`)."""

    acceleration_noise: NonNegative | list[NonNegative] = Field(..., description="sigma_a")
    measurement_std: Positive | list[Positive] = Field(..., description="sigma_z")
    axes: list[str] = Field(["x", "y", "theta"], min_length=1, description="axis labels")
    measurement_period: float | None = Field(None, gt=0, description="correction period [s]; default the period")
    noise_model: str = Field("continuous", description="continuous or discrete white acceleration")
    unit: str = ""
    measurement: str = _input(..., "the measured positions (A,)")
    output: str = _output("cv_kalman", "prefix: <output>_position, _velocity, _position_std", prefix=True)


@BLOCKS.register("cv_kalman", ConstantVelocityKalmanBlockConfig)
def build_cv_kalman(cfg: ConstantVelocityKalmanBlockConfig) -> ConstantVelocityKalmanBlock:
    """Constant-velocity Kalman filter per axis (Bar-Shalom et al. 2001, sec. 6.2-6.3)."""
    return ConstantVelocityKalmanBlock(cfg.measurement, cfg.period, cfg.acceleration_noise, cfg.measurement_std,
                                       axes=tuple(cfg.axes), measurement_period=cfg.measurement_period,
                                       noise_model=cfg.noise_model, output=cfg.output, unit=cfg.unit,
                                       name=cfg.name or "cv_kalman")


class PIBlock(BlockBase):
    """``type: pi``: discrete PI per channel (:class:`~wheelsim.control.pi.PIController`)."""

    kp: Positive | list[Positive] = Field(..., description="K_p")
    ti: Positive | list[Positive] = Field(..., description="T_I [s]")
    limit: Positive | list[Positive] = Field(float("inf"), description="output saturation")
    channels: list[str] = Field(["right", "left"], min_length=1, description="channel labels")
    anti_windup: bool = True
    unit: str = "V"
    reference: str = _input("wheel_speed_reference", "the setpoints")
    measurement: str = _input("wheel_speed_measured", "the measured values")
    output: str = _output("voltage", "the saturated command")


@BLOCKS.register("pi", PIBlock)
def build_pi_block(cfg: PIBlock) -> PIController:
    """Discrete PI with conditional-integration anti-windup (seed 001 eqs. 11-13)."""
    return PIController(cfg.kp, cfg.ti, cfg.period, limit=cfg.limit, reference=cfg.reference, measurement=cfg.measurement,
                        output=cfg.output, channels=tuple(cfg.channels), anti_windup=cfg.anti_windup,
                        name=cfg.name or "pi", unit=cfg.unit)


class DisturbanceRejectionBlock(BlockBase):
    """``type: disturbance_rejection``: the compensated LQR law (:class:`~wheelsim.control.disturbance_rejection.DisturbanceRejectionController`)."""

    kp: PerRun = Field(..., description="K_p > 0: one, per channel (C,) or per run (B, C)")
    kd: PerRun = Field(..., description="K_d > 0: one, per channel (C,) or per run (B, C)")
    input_gain: Matrix = Field(..., description="nominal G (C x C)")
    limit: Positive | list[Positive] = Field(float("inf"), description="voltage limit")
    channels: list[str] = Field(["x", "y", "theta"], min_length=1)
    error_source: str = Field("observer", description="observer (e^, e'^ from the observer) or measured")
    observer: str | None = Field("eso", description="the observer's output prefix; null: no compensation")
    reference: str = _input("reference", "q_d")
    reference_velocity: str = _input("reference_velocity", "q_d'")
    reference_acceleration: str | None = _input("reference_acceleration", "q_d'' fed forward")
    measurement: str = _input("pose_measured", "q (error_source: measured)")
    measurement_velocity: str = _input("velocity_measured", "q' (error_source: measured)")
    output: str = _output("voltage", "the applied voltage; also <output>_command")


@BLOCKS.register("disturbance_rejection", DisturbanceRejectionBlock)
def build_disturbance_rejection(cfg: DisturbanceRejectionBlock) -> DisturbanceRejectionController:
    """u = G^-1 (q_d'' - f^ - K_p e - K_d e'), clipped (seed 000 eq. 25)."""
    return DisturbanceRejectionController(cfg.kp, cfg.kd, cfg.input_gain, cfg.period, limit=cfg.limit,
                                          channels=tuple(cfg.channels), error_source=cfg.error_source,
                                          observer=cfg.observer, reference=cfg.reference,
                                          reference_velocity=cfg.reference_velocity,
                                          reference_acceleration=cfg.reference_acceleration,
                                          measurement=cfg.measurement, measurement_velocity=cfg.measurement_velocity,
                                          output=cfg.output, name=cfg.name or "disturbance_rejection")
