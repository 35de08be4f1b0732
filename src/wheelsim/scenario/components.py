"""Registered components: the YAML names of robots, sensors, controllers and paths.

Each ``*Config`` model is the schema of one component's keys; the decorated function builds the
library object from it. Robot models fill every parameter left out from their ``preset``, so the
resolved config written to a run folder shows the numbers actually simulated.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, model_validator

from ..control.pi import direct_synthesis
from ..models.differential import (
    DIFFDRIVE_LAYOUT,
    SEED001_ROBOT,
    DifferentialDriveParams,
    DifferentialDrivePlant,
    UnicyclePlant,
)
from ..models.motor import MOTOR_LAYOUT, DCMotorParams
from ..models.omni3_params import OMNI3_ROBOT_LAYOUT, REFERENCE_OMNI3, REFERENCE_OMNI3_WITH_FRICTION, Omni3Params
from ..planning.paths import Circle, FigureEight, Line
from ..planning.targets import SEED000_START_POSE
from .registry import registry
from .schema import Strict

__all__ = [
    "MotorConfig",
    "DifferentialDriveConfig",
    "UnicycleConfig",
    "Omni3MotorSection",
    "Omni3RobotConfig",
    "HallEncoderConfig",
    "PIConfig",
    "MartinsTanhConfig",
    "LineConfig",
    "CircleConfig",
    "FigureEightConfig",
    "ROBOT_PRESETS",
    "pi_gains",
    "build_hall",
    "build_pi",
    "build_martins",
    "wheel_speed_loop",
]

ROBOTS = registry("robot")
SENSORS = registry("sensor")
SPEED_CONTROLLERS = registry("speed_controller")
TRAJECTORY_CONTROLLERS = registry("trajectory_controller")
PATHS = registry("path")

#: Named parameter sets a robot section may start from.
ROBOT_PRESETS: dict[str, DifferentialDriveParams] = {"seed001": SEED001_ROBOT}

_MOTOR_FIELDS = ("resistance", "torque_constant", "back_emf_constant", "viscous_friction", "inertia", "gear_ratio", "voltage_limit")


# ---------------------------------------------------------------------------------------- robots
def _reader(cfg: Any, per_run: Mapping[str, Any] | None):
    """``value(path)``: the per-run value of a dotted field path if given, else the config's own."""
    per_run = per_run or {}

    def value(path: str):
        if path in per_run:
            return per_run[path]
        node = cfg
        for part in path.split("."):
            node = getattr(node, part)
        return node

    return value


_DIFF = DIFFDRIVE_LAYOUT.schema  # bounds, unit and description of a field, from the model's layout
_MOTOR = MOTOR_LAYOUT.schema


class MotorConfig(Strict):
    """A DC motor, constants at the wheel shaft (see :mod:`wheelsim.models.motor`).

    Bounds and units come from :data:`~wheelsim.models.motor.MOTOR_LAYOUT`.
    """

    resistance: float | None = Field(None, **_MOTOR("resistance"))
    torque_constant: float | None = Field(None, **_MOTOR("torque_constant"))
    back_emf_constant: float | None = Field(None, **_MOTOR("back_emf_constant"))
    viscous_friction: float | None = Field(None, **_MOTOR("viscous_friction"))
    inertia: float | None = Field(None, **_MOTOR("inertia"))
    gear_ratio: float | None = Field(None, **_MOTOR("gear_ratio"))
    voltage_limit: float | None = Field(None, **_MOTOR("voltage_limit"))

    def filled_from(self, base: DCMotorParams) -> MotorConfig:
        values = {f: getattr(self, f) if getattr(self, f) is not None else float(getattr(base, f)) for f in _MOTOR_FIELDS}
        return MotorConfig(**values)

    def params(self, source: str) -> DCMotorParams:
        return DCMotorParams(**{f: getattr(self, f) for f in _MOTOR_FIELDS}, source=source)


class DifferentialDriveConfig(Strict):
    """Motor-driven differential drive; keys left out come from ``preset``.

    Bounds and units come from :data:`~wheelsim.models.differential.DIFFDRIVE_LAYOUT`.
    """

    preset: Literal["seed001"] = "seed001"
    mass: float | None = Field(None, **_DIFF("mass"))
    yaw_inertia: float | None = Field(None, **_DIFF("yaw_inertia"))
    wheel_radius_right: float | None = Field(None, **_DIFF("wheel_radius_right"))
    wheel_radius_left: float | None = Field(None, **_DIFF("wheel_radius_left"))
    track: float | None = Field(None, **_DIFF("track"))
    motor_right: MotorConfig = Field(default_factory=MotorConfig)
    motor_left: MotorConfig = Field(default_factory=MotorConfig)
    slip_right: float = Field(0.0, **_DIFF("slip_right"))
    slip_left: float = Field(0.0, **_DIFF("slip_left"))
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _fill_from_preset(self):
        base = ROBOT_PRESETS[self.preset]
        for name in ("mass", "yaw_inertia", "wheel_radius_right", "wheel_radius_left", "track"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, float(getattr(base, name)))
        object.__setattr__(self, "motor_right", self.motor_right.filled_from(base.motor_right))
        object.__setattr__(self, "motor_left", self.motor_left.filled_from(base.motor_left))
        return self

    def params(self, per_run: Mapping[str, Any] | None = None) -> DifferentialDriveParams:
        """The robot as a validated :class:`DifferentialDriveParams`.

        ``per_run`` maps dotted field paths of this section (``"mass"``, ``"motor_right.inertia"``)
        to (B,) arrays that replace the config's value (a Monte Carlo perturbation); they are checked
        against :data:`DIFFDRIVE_LAYOUT`'s bounds first, so an error names the field.
        """
        DIFFDRIVE_LAYOUT.validate(dict(per_run or {}))
        value = _reader(self, per_run)

        def motor(side: str, label: str) -> DCMotorParams:
            return DCMotorParams(**{f: value(f"{side}.{f}") for f in _MOTOR_FIELDS}, source=f"preset {self.preset}, {label}")

        return DifferentialDriveParams(
            mass=value("mass"),
            yaw_inertia=value("yaw_inertia"),
            wheel_radius_right=value("wheel_radius_right"),
            wheel_radius_left=value("wheel_radius_left"),
            track=value("track"),
            motor_right=motor("motor_right", "right motor"),
            motor_left=motor("motor_left", "left motor"),
            source=f"config, preset {self.preset}",
            slip_right=value("slip_right"),
            slip_left=value("slip_left"),
        )

    @property
    def nominal_wheel_radius(self) -> float:
        """The radius the robot's firmware assumes: the mean of the two."""
        return 0.5 * (float(self.wheel_radius_right) + float(self.wheel_radius_left))


@ROBOTS.register("differential_drive", DifferentialDriveConfig)
def build_differential_drive(cfg: DifferentialDriveConfig) -> DifferentialDrivePlant:
    """Two DC motors driving a differential-drive body (seed 001)."""
    return DifferentialDrivePlant(cfg.params(), initial_pose=cfg.initial_pose)


class UnicycleConfig(Strict):
    """Ideal kinematic robot: velocity commands are followed exactly."""

    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


@ROBOTS.register("unicycle", UnicycleConfig)
def build_unicycle(cfg: UnicycleConfig) -> UnicyclePlant:
    """Kinematic unicycle (no dynamics), for testing trajectory controllers."""
    return UnicyclePlant(initial_pose=cfg.initial_pose)


_OMNI3_PRESETS = {"reference": REFERENCE_OMNI3, "reference_with_friction": REFERENCE_OMNI3_WITH_FRICTION}
_OMNI3_FIELDS = ("mass", "yaw_inertia", "wheel_radius", "contact_radius_inner", "contact_radius_outer",
                 "wheel_viscous_friction", "wheel_coulomb_friction", "coulomb_smoothing")
_OMNI3_MOTOR_FIELDS = ("resistance", "torque_constant", "viscous_friction", "inertia", "gear_ratio", "voltage_limit")


_OMNI3 = OMNI3_ROBOT_LAYOUT.schema  # bounds, unit and description of a field, from the model's layout


class Omni3MotorSection(MotorConfig):
    """``robot.motor:``: the drive motor, constants at the WHEEL shaft (:class:`DCMotorParams`); null = preset.

    Bounds and units come from :data:`~wheelsim.models.motor.MOTOR_LAYOUT`, as for every motor;
    only K_e's default differs.
    """

    back_emf_constant: float | None = Field(None, **_MOTOR(
        "back_emf_constant", note="null: equal to torque_constant (an SI-ideal motor, as the preset's), so a "
        "perturbed K_t perturbs K_e with it"))


class Omni3RobotConfig(Strict):
    """``robot: {type: omni3}``: the seed 000 robot; numbers left out come from ``preset``.

    Bounds and units come from :data:`~wheelsim.models.omni3_params.OMNI3_ROBOT_LAYOUT`.
    """

    preset: Literal["reference", "reference_with_friction"] = Field(
        "reference", description="REFERENCE_OMNI3 (an assumed 10 kg robot, docs/omni3_model.md) or the same with wheel friction")
    mass: float | None = Field(None, **_OMNI3("mass"))
    yaw_inertia: float | None = Field(None, **_OMNI3("yaw_inertia"))
    wheel_radius: float | None = Field(None, **_OMNI3("wheel_radius"))
    contact_radius_inner: float | None = Field(None, **_OMNI3("contact_radius_inner"))
    contact_radius_outer: float | None = Field(None, **_OMNI3("contact_radius_outer"))
    contact_switching: bool | None = Field(None, description="eq. (7) switching on (null: preset, on)")
    wheel_viscous_friction: float | None = Field(None, **_OMNI3("wheel_viscous_friction"))
    wheel_coulomb_friction: float | None = Field(None, **_OMNI3("wheel_coulomb_friction"))
    coulomb_smoothing: float | None = Field(None, **_OMNI3("coulomb_smoothing"))
    motor: Omni3MotorSection = Field(default_factory=Omni3MotorSection)
    initial_pose: tuple[float, float, float] = Field(SEED000_START_POSE, description="start pose [m, m, rad]; seed 000: q = [1; 0; pi/2]")

    @model_validator(mode="after")
    def _fill_from_preset(self):
        base = _OMNI3_PRESETS[self.preset]
        for name in _OMNI3_FIELDS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, float(getattr(base, name)))
        if self.contact_switching is None:
            object.__setattr__(self, "contact_switching", bool(base.contact_switching))
        motor = self.motor
        for name in _OMNI3_MOTOR_FIELDS:
            if getattr(motor, name) is None:
                object.__setattr__(motor, name, float(getattr(base.motor, name)))
        return self

    def params(self, per_run: Mapping[str, Any] | None = None) -> Omni3Params:
        """The robot as a validated :class:`Omni3Params`.

        ``per_run`` maps dotted field paths of this section (``"mass"``, ``"motor.torque_constant"``)
        to (B,) arrays that replace the config's value (a Monte Carlo perturbation); they are checked
        against :data:`OMNI3_ROBOT_LAYOUT`'s bounds first, so an error names the field.
        """
        OMNI3_ROBOT_LAYOUT.validate(dict(per_run or {}))
        value = _reader(self, per_run)
        kt = value("motor.torque_constant")
        ke = value("motor.back_emf_constant")
        motor = DCMotorParams(resistance=value("motor.resistance"), torque_constant=kt,
                              back_emf_constant=kt if ke is None else ke,
                              viscous_friction=value("motor.viscous_friction"), inertia=value("motor.inertia"),
                              gear_ratio=value("motor.gear_ratio"), voltage_limit=value("motor.voltage_limit"),
                              source=f"config, preset {self.preset}")
        return Omni3Params(**{n: value(n) for n in _OMNI3_FIELDS}, motor=motor,
                           contact_switching=bool(self.contact_switching), source=f"config, preset {self.preset}")


@ROBOTS.register("omni3", Omni3RobotConfig)
def build_omni3(cfg: Omni3RobotConfig) -> Omni3Params:
    """Three-wheel omni robot of seed 000 (Ren & Ma model); used by loop seed000_target_tracking."""
    return cfg.params()


# ---------------------------------------------------------------------------------------- sensors
class HallEncoderConfig(Strict):
    period: float = Field(0.05, gt=0, description="sample period = counting window [s]")
    pulses_per_rev: int = Field(6, ge=1, description="pulses per MOTOR revolution")
    latency: float = Field(0.0, ge=0, description="[s]")
    speed_noise_std: float = Field(0.0, ge=0, description="white noise added to each speed reading [rad/s]")


@SENSORS.register("hall", HallEncoderConfig)
def build_hall(cfg: HallEncoderConfig, robot: DifferentialDriveConfig, output: str = "wheel_speed_measured") -> dict:
    """The ``closed_loop`` entry of Hall-pulse encoders on both motor shafts (block ``hall_encoder``),
    speed from the pulses counted per sample, each motor's gear ratio from ``robot``."""
    return {"type": "hall_encoder", "name": "encoder", "period": cfg.period,
            "gear_ratio": [robot.motor_right.gear_ratio, robot.motor_left.gear_ratio], "pulses_per_rev": cfg.pulses_per_rev,
            "latency": cfg.latency, "speed_noise_std": cfg.speed_noise_std, "output": output}


# ---------------------------------------------------------------------------------------- speed control
class PIConfig(Strict):
    """Discrete PI per wheel; gains by direct synthesis (seed 001 eqs. 14-16) or given."""

    period: float = Field(0.05, gt=0, description="sample period [s]")
    tuning: Literal["direct_synthesis", "manual"] = "direct_synthesis"
    closed_loop_time_constant: float = Field(1.0, gt=0, description="T_c of direct synthesis [s]")
    tuning_plant: Literal["loaded", "suspended"] = Field(
        "loaded",
        description="first-order plant the synthesis uses: the wheel with its share of the robot's mass "
        "(loaded) or the suspended motor of seed 001's bench test",
    )
    kp: float | None = Field(None, gt=0, description="K_p [V/(rad/s)] for tuning: manual")
    ti: float | None = Field(None, gt=0, description="T_I [s] for tuning: manual")
    anti_windup: bool = True

    @model_validator(mode="after")
    def _check(self):
        if self.tuning == "manual" and (self.kp is None or self.ti is None):
            raise ValueError("tuning: manual needs kp and ti")
        if self.tuning == "direct_synthesis" and (self.kp is not None or self.ti is not None):
            raise ValueError("kp and ti are computed by direct synthesis; set tuning: manual to give them")
        return self


def pi_gains(cfg: PIConfig, robot: DifferentialDriveConfig) -> tuple[float, float, float, float]:
    """(K_p, T_I, k, T) for the nominal robot: the plant gain k and time constant T used.

    Loaded plant (straight-line motion): one wheel carries half the body mass, so its inertia is
    J + m r^2 / 2 while the damping B + K_t K_e / R_a and the gain are the motor's (eq. 10).
    """
    motor = robot.motor_right.params("nominal")
    k = float(motor.dc_gain)
    inertia = float(motor.inertia)
    if cfg.tuning_plant == "loaded":
        inertia += float(robot.mass) * robot.nominal_wheel_radius**2 / 2.0
    T = inertia / float(motor.damping)
    if cfg.tuning == "manual":
        return float(cfg.kp), float(cfg.ti), k, T
    kp, ti = direct_synthesis(k, T, cfg.closed_loop_time_constant)
    return kp, ti, k, T


@SPEED_CONTROLLERS.register("pi", PIConfig)
def build_pi(cfg: PIConfig, robot: DifferentialDriveConfig, reference: str = "wheel_speed_reference",
             measurement: str = "wheel_speed_measured", output: str = "voltage") -> dict:
    """The ``closed_loop`` entry of a discrete PI per wheel with anti-windup (block ``pi``; seed 001
    eqs. 11-13, corrected), gains from :func:`pi_gains` on the nominal ``robot``, limited to its motors' supply."""
    kp, ti, _, _ = pi_gains(cfg, robot)
    return {"type": "pi", "name": "speed_pi", "period": cfg.period, "kp": kp, "ti": ti,
            "limit": [robot.motor_right.voltage_limit, robot.motor_left.voltage_limit], "anti_windup": cfg.anti_windup,
            "reference": reference, "measurement": measurement, "output": output}


def wheel_speed_loop(robot: DifferentialDriveConfig, encoder: dict, speed_controller: dict, command: dict,
                     period: float, pose: dict | None = None, initial_pose=None) -> list[dict]:
    """Seed 001's loop around a body-velocity command, as ``closed_loop`` entries, in the order they run.

    Hall encoders (``encoder``, from :func:`build_hall`) -> odometry on the nominal wheel radius and
    track, from ``initial_pose`` (default ``robot.initial_pose``), or instead ``pose`` (e.g. a
    ``pose_sensor`` entry for the true pose) -> ``command`` (writes ``velocity_command``) ->
    wheel-speed references by inverse kinematics at ``period`` -> PI per wheel
    (``speed_controller``, from :func:`build_pi`) -> the plant's voltage. Every controller sees
    the robot's nominal geometry.
    """
    r_nom, track = robot.nominal_wheel_radius, float(robot.track)
    if pose is None:
        pose = {"type": "odometry", "name": "odometry", "period": encoder["period"], "wheel_radius": r_nom, "track": track,
                "initial_pose": robot.initial_pose if initial_pose is None else initial_pose,
                "measurement": encoder["output"], "output": "pose_estimate"}
    reference = {"type": "wheel_speed_reference", "name": "wheel_reference", "period": period, "wheel_radius": r_nom,
                 "track": track, "command": "velocity_command", "output": "wheel_speed_reference"}
    return [encoder, pose, {**command, "output": "velocity_command"}, reference, speed_controller]


# ---------------------------------------------------------------------------------------- trajectory control
class MartinsTanhConfig(Strict):
    """Seed 001 eq. (20)."""

    period: float = Field(0.05, gt=0, description="sample period [s]")
    handle_distance: float = Field(0.1, description="a: distance of the controlled point ahead of the axle [m]")
    gains: tuple[float, float] = Field((1.0, 1.0), description="(k_x, k_y) [1/s]")
    saturation: tuple[float, float] = Field((0.1, 0.1), description="(l_x, l_y) [m/s]")
    pose_source: Literal["odometry", "truth"] = Field(
        "odometry", description="pose the controller sees: the robot's odometry (as in seed 001) or the true pose"
    )

    @model_validator(mode="after")
    def _check(self):
        if self.handle_distance == 0:
            raise ValueError("handle_distance must be non-zero (eq. 19 is singular at a = 0)")
        if min(self.gains) <= 0 or min(self.saturation) <= 0:
            raise ValueError("gains and saturation must be positive")
        return self


@TRAJECTORY_CONTROLLERS.register("martins_tanh", MartinsTanhConfig)
def build_martins(cfg: MartinsTanhConfig, path: dict, pose: str = "pose_estimate",
                  output: str = "velocity_command") -> dict:
    """The ``closed_loop`` entry of Martins et al.'s tanh-saturated kinematic controller of the point h
    (block ``martins_tanh``; seed 001 eq. 20) following ``path`` (a registered path's YAML entry)."""
    return {"type": "martins_tanh", "name": "trajectory_controller", "period": cfg.period,
            "handle_distance": cfg.handle_distance, "gains": cfg.gains, "saturation": cfg.saturation,
            "path": path, "pose": pose, "output": output}


# ---------------------------------------------------------------------------------------- paths
class LineConfig(Strict):
    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] = (2.0, 0.0)
    speed: float = Field(0.1, gt=0, description="cruise speed [m/s]")
    acceleration: float = Field(math.inf, gt=0, description="ramp acceleration [m/s^2]; inf = speed step")

    @model_validator(mode="after")
    def _check(self):
        if tuple(self.start) == tuple(self.end):
            raise ValueError("line start and end must differ")
        return self


@PATHS.register("line", LineConfig)
def build_line(cfg: LineConfig) -> Line:
    """Straight segment with a trapezoidal speed profile."""
    return Line(tuple(cfg.start), tuple(cfg.end), cfg.speed, cfg.acceleration)


class CircleConfig(Strict):
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = Field(0.5, gt=0, description="[m]")
    speed: float = Field(0.1, description="tangential speed [m/s]; negative = clockwise")
    phase: float = Field(0.0, description="angle of the start point about the centre [rad]")


@PATHS.register("circle", CircleConfig)
def build_circle(cfg: CircleConfig) -> Circle:
    """Circle at constant speed."""
    return Circle(tuple(cfg.center), cfg.radius, cfg.speed, cfg.phase)


class FigureEightConfig(Strict):
    center: tuple[float, float] = (0.0, 0.0)
    amplitude: float = Field(1.0, gt=0, description="half-width A [m]")
    period: float = Field(60.0, gt=0, description="time for one figure eight [s]")


@PATHS.register("figure_eight", FigureEightConfig)
def build_figure_eight(cfg: FigureEightConfig) -> FigureEight:
    """Lemniscate of Gerono."""
    return FigureEight(tuple(cfg.center), cfg.amplitude, cfg.period)
