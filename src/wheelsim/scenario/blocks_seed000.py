"""Seed 000's YAML plant and blocks for ``loop: closed_loop``: the omni robot under a disturbance
with force/torque pulses, and the moving target (its sensor and the reference that follows it).

Schemas and builders only, as in :mod:`wheelsim.scenario.blocks`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ..models.omni3 import MAX_EVENTS, DisturbanceEvent, Omni3EventPlant
from ..models.omni3_params import Omni3Disturbance
from ..planning.target_reference import TargetReference
from ..planning.targets import SEED000_START_POSE, WaypointTarget, ten_targets
from ..sensors.pose import TargetSensor
from .blocks import BLOCKS, PLANTS, BlockBase, Vec2, Vec3, _input, _output
from .components import Omni3RobotConfig
from .schema import Strict

__all__ = ["EventSection", "DisturbanceSection", "Omni3PlantConfig", "TargetSection", "TargetSensorBlock",
           "TargetReferenceBlock"]


# ---------------------------------------------------------------------------------------- plant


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
