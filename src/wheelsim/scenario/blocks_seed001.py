"""Seed 001's YAML blocks for ``loop: closed_loop``: the pose sensor and odometry, the Martins tanh
controller and the open-loop command along a registered path, and the wheel-speed references.

Schemas and builders only, as in :mod:`wheelsim.scenario.blocks`.
"""

from __future__ import annotations

from pydantic import Field, field_validator, model_validator

from ..control.kinematic import MartinsTanhController, WheelSpeedReference
from ..control.open_loop import OpenLoopVelocity
from ..errors import ConfigError
from ..estimation.odometry import Odometry, PoseSensor
from ..planning.delayed import Delayed
from ..planning.paths import Path as ReferencePath
from .blocks import BLOCKS, BlockBase, Positive, Vec3, _input, _output
from .component_spec import ComponentSpec
from .registry import registry
from .schema import validate_section

__all__ = ["PoseSensorBlock", "OdometryBlock", "MartinsTanhBlock", "OpenLoopVelocityBlock", "WheelSpeedReferenceBlock"]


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
