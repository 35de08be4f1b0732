"""YAML names of plants and blocks for ``loop: closed_loop`` (:mod:`wheelsim.scenario.closed_loop`).

Each ``*Block`` model is the schema of one block type's keys: its timing (``period``, and
``latency`` where the block supports one), its parameters, and the names of the bus signals it
reads and writes. A field that names a signal is marked ``signal="input"`` or ``"output"`` (and
an output prefix ``"output_prefix"``) in its schema, so the loop can check the wiring key by key.
The builders construct the library's own blocks; nothing here computes anything.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, field_validator, model_validator

from ..control.disturbance_rejection import DisturbanceRejectionController
from ..control.kinematic import MartinsTanhController, WheelSpeedReference
from ..control.open_loop import OpenLoopVelocity
from ..control.pi import PIController
from ..control.static_gain import StaticGain
from ..errors import ConfigError
from ..estimation.cv_kalman import ConstantVelocityKalmanBlock
from ..estimation.eso import ExtendedStateObserver
from ..estimation.odometry import Odometry, PoseSensor
from ..models.differential import DifferentialDrivePlant, UnicyclePlant
from ..models.omni3 import MAX_EVENTS, DisturbanceEvent, Omni3EventPlant
from ..models.omni3_params import Omni3Disturbance
from ..planning.delayed import Delayed
from ..planning.paths import Path as ReferencePath
from ..planning.setpoints import Setpoint
from ..planning.target_reference import TargetReference
from ..planning.targets import SEED000_START_POSE, WaypointTarget, ten_targets
from ..sensors.encoder import HallEncoder
from ..sensors.pose import NoisyPoseSensor, TargetSensor
from .component_spec import ComponentSpec
from .components import DifferentialDriveConfig, Omni3RobotConfig, UnicycleConfig
from .registry import registry
from .schema import Strict, validate_section

__all__ = [
    "EventSection",
    "DisturbanceSection",
    "Omni3PlantConfig",
    "TargetSection",
    "BlockBase",
    "SetpointBlock",
    "StaticGainBlock",
    "HallEncoderBlock",
    "NoisyPoseSensorBlock",
    "ExtendedStateObserverBlock",
    "ConstantVelocityKalmanBlockConfig",
    "PIBlock",
    "DisturbanceRejectionBlock",
    "TargetSensorBlock",
    "TargetReferenceBlock",
    "PoseSensorBlock",
    "OdometryBlock",
    "MartinsTanhBlock",
    "OpenLoopVelocityBlock",
    "WheelSpeedReferenceBlock",
    "signal_fields",
]

PLANTS = registry("plant")
BLOCKS = registry("block")

Matrix = float | list[float] | list[list[float]]
Positive = PositiveFloat  # > 0 (infinity allowed: an unbounded limit)
NonNegative = NonNegativeFloat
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
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class EventSection(Strict):
    """One force/torque pulse on the robot (:class:`~wheelsim.models.omni3.DisturbanceEvent`)."""

    start: float = Field(..., ge=0, description="[s]")
    duration: float = Field(..., gt=0, description="[s]")
    force: Vec2 = Field((0.0, 0.0), description="(F_X, F_Y) world frame [N]")
    torque: float = Field(0.0, description="tau_z [N m]")


class DisturbanceSection(Strict):
    """``disturbance:``: external force/torque on the omni robot, world frame [N, N, N m].

    d(t) = constant + step [t >= step_time] + sine_amplitude sin(2 pi sine_frequency t + sine_phase)
    + the pulses of ``events`` that are on at t (:class:`~wheelsim.models.omni3_params.Omni3Disturbance` and
    :class:`~wheelsim.models.omni3.DisturbanceEvent`).
    """

    constant: Vec3 = (0.0, 0.0, 0.0)
    step: Vec3 = Field((0.0, 0.0, 0.0), description="added from step_time on")
    step_time: float = Field(0.0, ge=0, description="[s]")
    sine_amplitude: Vec3 = (0.0, 0.0, 0.0)
    sine_frequency: Vec3 = Field((0.0, 0.0, 0.0), description="[Hz]")
    sine_phase: Vec3 = Field((0.0, 0.0, 0.0), description="[rad]")
    events: list[EventSection] = Field(default_factory=list, max_length=MAX_EVENTS,
                                       description=f"force/torque pulses, at most {MAX_EVENTS}")

    def build(self) -> tuple[Omni3Disturbance, tuple[DisturbanceEvent, ...]]:
        dist = Omni3Disturbance(constant=self.constant, step=self.step, step_time=self.step_time,
                                sine_amplitude=self.sine_amplitude, sine_frequency=self.sine_frequency,
                                sine_phase=self.sine_phase)
        return dist, tuple(DisturbanceEvent(e.start, e.duration, tuple(e.force), e.torque) for e in self.events)


class Omni3PlantConfig(Omni3RobotConfig):
    """``plant: {type: omni3}``: the seed 000 robot (the keys of ``robot: {type: omni3}``) and the
    external disturbance acting on it (``disturbance:``, pulses included)."""

    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)


@PLANTS.register("omni3", Omni3PlantConfig)
def build_omni3_plant(cfg: Omni3PlantConfig) -> Omni3EventPlant:
    """Seed 000's three-wheel omni robot (Ren & Ma model) under force/torque pulses; input: the three motor voltages."""
    dist, events = cfg.disturbance.build()
    return Omni3EventPlant(cfg.params(), dist, events, initial_pose=cfg.initial_pose)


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


# ---------------------------------------------------------------------------------------- targets (seed 000)
class TargetSection(Strict):
    """``target:``: a target through waypoints, one every ``leg_time``, on a closed periodic cubic spline
    (:class:`~wheelsim.planning.targets.WaypointTarget`).

    The waypoints are either given (``waypoints:``) or laid on a zig-zag
    (:func:`~wheelsim.planning.targets.ten_targets`): the even ones ``radius`` from ``center``, the
    odd ones ``zigzag`` closer, spread evenly in angle from ``start_angle``.
    """

    waypoints: list[Vec2] | None = Field(None, min_length=3, description="explicit waypoints [m]; "
                                         "then leave center, radius, zigzag, start_angle and count out")

    center: Vec2 = Field((0.0, 0.0), description="[m]")
    radius: float = Field(1.0, gt=0, description="distance of the even waypoints from the centre [m]")
    zigzag: float = Field(0.2, ge=0, description="odd waypoints sit this much closer to the centre [m]")
    leg_time: float = Field(2.0, gt=0, description="time between consecutive waypoints [s]")
    start_angle: float = Field(0.0, description="polar angle of waypoint 0 [rad]")
    count: int = Field(10, ge=4, description="number of waypoints (even); seed 000: 10")

    @model_validator(mode="after")
    def _one_way(self):
        zigzag = {"center", "radius", "zigzag", "start_angle", "count"} & self.model_fields_set
        if self.waypoints is not None and zigzag:
            raise ValueError(f"give waypoints or the zig-zag ({', '.join(sorted(zigzag))}), not both")
        return self

    def build(self) -> WaypointTarget:
        if self.waypoints is not None:
            return WaypointTarget(tuple(tuple(p) for p in self.waypoints), self.leg_time)
        return ten_targets(tuple(self.center), self.radius, self.zigzag, self.leg_time, self.start_angle, self.count)


class TargetSensorBlock(BlockBase):
    """``type: target_sensor``: the target's true position p_T(t) + N(0, sigma_T^2 I) (:class:`~wheelsim.sensors.pose.TargetSensor`)."""

    target: TargetSection = Field(default_factory=TargetSection, description="the target's motion")
    position_std: float = Field(0.002, ge=0, description="sigma_T [m]; 0: exact (the stream is drawn all the same)")
    output: str = _output("target_measured", "[x, y] [m]")


@BLOCKS.register("target_sensor", TargetSensorBlock)
def build_target_sensor(cfg: TargetSensorBlock) -> TargetSensor:
    """Noisy measurement of a moving target's position (seed 000 sec. 4)."""
    return TargetSensor(cfg.target.build(), cfg.period, cfg.position_std, output=cfg.output, name=cfg.name or "target_sensor")


class TargetReferenceBlock(BlockBase):
    """``type: target_reference``: q_d, q_d', q_d'' from a target (:class:`~wheelsim.planning.target_reference.TargetReference`).

    ``mode: filtered``: a constant-velocity Kalman filter on the target measurements, predicted
    every ``period`` and corrected every ``measurement_period``: q_d = [p^_T, theta_d],
    q_d' = [v^_T, 0], q_d'' = 0. ``mode: exact``: p_T, p_T', p_T'' of ``target`` itself (reads no
    signal). Writes ``reference``, ``reference_velocity``, ``reference_acceleration`` (3 each).
    """

    target: TargetSection = Field(default_factory=TargetSection, description="the target's motion (mode exact)")
    heading: float = Field(SEED000_START_POSE[2], description="theta_d, held [rad]")
    mode: Literal["filtered", "exact"] = "filtered"
    measurement_period: float = Field(0.02, gt=0, description="correction period of the filter [s], a whole number of periods")
    acceleration_noise: float = Field(0.5, gt=0, description="sigma_a of the white-acceleration model")
    measurement_std: float = Field(0.005, gt=0, description="sigma_z the filter assumes [m]")
    noise_model: Literal["continuous", "discrete"] = "continuous"
    initial_velocity_std: float = Field(1.0, gt=0, description="prior std of the target velocity [m/s]")
    measurement: str = _input("target_measured", "the target measurements [x, y] (mode filtered)")


@BLOCKS.register("target_reference", TargetReferenceBlock)
def build_target_reference(cfg: TargetReferenceBlock) -> TargetReference:
    """Reference q_d, q_d', q_d'' from a target: Kalman-filtered or exact (seed 000 sec. 4)."""
    block = TargetReference(cfg.target.build(), cfg.period, cfg.heading, cfg.mode, measurement=cfg.measurement,
                            measurement_period=cfg.measurement_period, acceleration_noise=cfg.acceleration_noise,
                            measurement_std=cfg.measurement_std, noise_model=cfg.noise_model,
                            initial_velocity_std=cfg.initial_velocity_std, name=cfg.name or "target_filter")
    # the filter reads [x, y]; the class (kernel code, planning/target_reference.py) does not declare it yet
    block.input_shapes = {name: (2,) for name in block.inputs}
    return block


# ---------------------------------------------------------------------------------------- pose, odometry (seed 001)
class PoseSensorBlock(BlockBase):
    """``type: pose_sensor``: the plant's true pose, exactly (:class:`~wheelsim.estimation.odometry.PoseSensor`)."""

    pose_states: list[int] = Field([0, 1, 2], min_length=3, max_length=3, description="indices of x, y, theta in the plant state")
    output: str = _output("pose_estimate", "[x, y, theta] [m, m, rad]")


@BLOCKS.register("pose_sensor", PoseSensorBlock)
def build_pose_sensor(cfg: PoseSensorBlock) -> PoseSensor:
    """Ideal pose measurement (the controller sees the true pose)."""
    return PoseSensor(cfg.period, output=cfg.output, name=cfg.name or "pose_sensor", pose_states=tuple(cfg.pose_states))


class OdometryBlock(BlockBase):
    """``type: odometry``: dead reckoning from the measured wheel speeds (:class:`~wheelsim.estimation.odometry.Odometry`).

    With the speeds w_R, w_L held over a period T: v = r (w_R + w_L) / 2, Omega = r (w_R - w_L) / d
    (seed 001 eq. 18), the pose advanced by the midpoint rule. ``wheel_radius`` and ``track`` are
    the robot's firmware numbers (the nominal ones, not the plant's true ones).
    """

    wheel_radius: float = Field(..., gt=0, description="r the firmware assumes [m]")
    track: float = Field(..., gt=0, description="d, distance between the wheels [m]")
    initial_pose: Vec3 = Field((0.0, 0.0, 0.0), description="pose the estimate starts from [m, m, rad]")
    measurement: str = _input("wheel_speed_measured", "[w_R, w_L] [rad/s]")
    output: str = _output("pose_estimate", "[x, y, theta] [m, m, rad]")


@BLOCKS.register("odometry", OdometryBlock)
def build_odometry(cfg: OdometryBlock) -> Odometry:
    """Odometry of a differential drive from its wheel speeds (seed 001 Fig. 5, blocks 5-8)."""
    return Odometry(cfg.wheel_radius, cfg.track, cfg.period, initial_pose=cfg.initial_pose, measurement=cfg.measurement,
                    output=cfg.output, name=cfg.name or "odometry")


# ---------------------------------------------------------------------------------------- along a path (seed 001)
class _PathBlock(BlockBase):
    """A block following a registered reference path (``path: {type: line | circle | figure_eight, ...}``)."""

    path: ComponentSpec = Field(..., description="the reference path: a registered path type and its keys")
    start_delay: float = Field(0.0, ge=0, description="the path starts this late, held at its start point before [s]")

    @model_validator(mode="after")
    def _check_path(self):
        try:
            entry = registry("path").get(self.path.type, key_path=("path", "type"))
            validate_section(entry.params, self.path.model_extra or {}, path=("path",))
        except ConfigError as exc:  # reported under this block's key
            raise ValueError(f"{'.'.join(map(str, exc.key_path))}: {exc.message}") from None
        return self

    def reference_path(self) -> ReferencePath:
        """The path object, delayed by ``start_delay`` when that is not 0."""
        entry = registry("path").get(self.path.type)
        path = entry.build(validate_section(entry.params, self.path.model_extra or {}, path=("path",)))
        return Delayed(path, self.start_delay) if self.start_delay else path


class MartinsTanhBlock(_PathBlock):
    """``type: martins_tanh``: the tanh-saturated kinematic controller of the point h (:class:`~wheelsim.control.kinematic.MartinsTanhController`).

    seed 001 eq. (20): [v, Omega] = A^-1 (p_d' + [l_x tanh(k_x e_x / l_x), l_y tanh(k_y e_y / l_y)]),
    e = p_d - h, h = [x + a cos theta, y + a sin theta]. Also writes ``handle_reference`` p_d(t).
    """

    handle_distance: float = Field(0.1, description="a, h ahead of the axle [m]; non-zero (eq. 19 is singular at a = 0)")
    gains: tuple[Positive, Positive] = Field((1.0, 1.0), description="(k_x, k_y) [1/s]")
    saturation: tuple[Positive, Positive] = Field((0.1, 0.1), description="(l_x, l_y) [m/s]")
    pose: str = _input("pose_estimate", "[x, y, theta] the controller believes")
    output: str = _output("velocity_command", "[v, Omega] [m/s, rad/s]")

    @field_validator("handle_distance")
    @classmethod
    def _non_zero(cls, value: float) -> float:
        if value == 0:
            raise ValueError("must be non-zero: eq. (19) is singular at a = 0")
        return value


@BLOCKS.register("martins_tanh", MartinsTanhBlock)
def build_martins_tanh(cfg: MartinsTanhBlock) -> MartinsTanhController:
    """Martins et al. tanh-saturated trajectory controller of the point h (seed 001 eq. 20)."""
    return MartinsTanhController(cfg.reference_path(), cfg.handle_distance, cfg.gains, cfg.saturation, cfg.period,
                                 pose=cfg.pose, output=cfg.output, name=cfg.name or "trajectory_controller")


class OpenLoopVelocityBlock(_PathBlock):
    """``type: open_loop_velocity``: [v, Omega] = [|p_d'(t)|, 0] along the path, no feedback (:class:`~wheelsim.control.open_loop.OpenLoopVelocity`)."""

    output: str = _output("velocity_command", "[v, Omega] [m/s, rad/s]")


@BLOCKS.register("open_loop_velocity", OpenLoopVelocityBlock)
def build_open_loop_velocity(cfg: OpenLoopVelocityBlock) -> OpenLoopVelocity:
    """The path's speed as a straight-ahead command, no position feedback (seed 001 Table 3, mode 2)."""
    return OpenLoopVelocity(cfg.reference_path(), cfg.period, output=cfg.output, name=cfg.name or "open_loop_command")


class WheelSpeedReferenceBlock(BlockBase):
    """``type: wheel_speed_reference``: [v, Omega] -> wheel speeds (:class:`~wheelsim.control.kinematic.WheelSpeedReference`).

    Inverse of seed 001 eq. (18): w_R = (v + Omega d / 2) / r, w_L = (v - Omega d / 2) / r, with
    the controller's nominal r and d.
    """

    wheel_radius: float = Field(..., gt=0, description="r the controller assumes [m]")
    track: float = Field(..., gt=0, description="d the controller assumes [m]")
    command: str = _input("velocity_command", "[v, Omega] [m/s, rad/s]")
    output: str = _output("wheel_speed_reference", "[w_R, w_L] [rad/s]")


@BLOCKS.register("wheel_speed_reference", WheelSpeedReferenceBlock)
def build_wheel_speed_reference(cfg: WheelSpeedReferenceBlock) -> WheelSpeedReference:
    """Body velocity command to wheel-speed references (inverse seed 001 eq. 18)."""
    return WheelSpeedReference(cfg.wheel_radius, cfg.track, cfg.period, command=cfg.command, output=cfg.output,
                               name=cfg.name or "wheel_reference")
