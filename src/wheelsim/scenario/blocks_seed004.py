"""YAML names of seed 004's plant and blocks for ``loop: closed_loop`` (see :mod:`.blocks`).

``ssl4``: the ER-Force four-wheel SSL robot (:mod:`wheelsim.models.ssl4`), input the four motor
voltages. Blocks: ``ssl4_imu``, ``ssl4_velocity_kalman``, ``ssl4_feedforward`` (eq. 3),
``ssl4_state_controller``, ``ssl4_acceleration_to_torque`` (eqs. 9-10), ``ssl4_torque_control``
(eq. 13), ``waypoint_trajectory`` (Fig. 9), ``exact_linearisation`` (eqs. 14-18), ``ssl_vision`` and
``vision_tracker`` (sec. 2). Blocks that need the robot's model take a ``robot:`` section (default:
ER-Force's robot); the IMU's must be the simulated robot's (it measures the truth). The builders
construct library blocks; nothing here computes anything.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydantic import Field

from ..control.exact_linearisation import ExactLinearisationController, position_gains
from ..control.feedforward import FeedForwardReference
from ..control.ssl4_actuation import AccelerationToTorque, TorqueControl
from ..control.ssl4_state_controller import VelocityStateController, place_pi_gains
from ..estimation.ssl4_velocity_kalman import SSL4VelocityKalman
from ..estimation.vision_tracker import TrackerSettings, VisionTrackerBlock
from ..models.ssl4 import SSL4Plant
from ..models.ssl4_params import ERFORCE_ROBOT, SSL4_LAYOUT, SSL4Motor, SSL4Params
from ..planning.waypoints import PlannerLimits, TrajectoryReference, plan_waypoints
from ..sensors.encoder import HallEncoder
from ..sensors.imu import SSL4Imu
from ..sensors.vision import Camera, VisionSimulator
from .blocks import BLOCKS, PLANTS, BlockBase, _input, _output
from .schema import Strict

__all__ = ["SSL4MotorSection", "SSL4RobotSection", "SSL4PlantConfig", "SSL4ImuBlock", "SSL4VelocityKalmanBlock",
           "SSL4FeedForwardBlock", "SSL4StateControllerBlock", "SSL4AccelerationToTorqueBlock", "SSL4TorqueControlBlock",
           "WaypointTrajectoryBlock", "ExactLinearisationBlock", "SSLVisionBlock", "VisionTrackerBlockConfig", "CameraSpec"]

Vec3 = tuple[float, float, float]
_M = ("resistance", "inductance", "torque_constant", "back_emf_constant", "rotor_inertia",
                    "viscous_friction", "voltage_limit", "current_limit")


class SSL4MotorSection(Strict):
    """``motor:``: one of the four drive motors (motor shaft); default Maxon EC45 flat 50 W (REFERENCES.md)."""

    resistance: float = Field(0.464, **SSL4_LAYOUT.schema("motor.resistance"))
    inductance: float = Field(0.322e-3, **SSL4_LAYOUT.schema("motor.inductance"))
    torque_constant: float = Field(25.1e-3, **SSL4_LAYOUT.schema("motor.torque_constant"))
    back_emf_constant: float = Field(float(ERFORCE_ROBOT.motor.back_emf_constant), **SSL4_LAYOUT.schema("motor.back_emf_constant"))
    rotor_inertia: float = Field(135e-7, **SSL4_LAYOUT.schema("motor.rotor_inertia"))
    viscous_friction: float = Field(0.0, **SSL4_LAYOUT.schema("motor.viscous_friction"))
    voltage_limit: float = Field(24.0, **SSL4_LAYOUT.schema("motor.voltage_limit"))
    current_limit: float = Field(10.0, **SSL4_LAYOUT.schema("motor.current_limit"))


class SSL4RobotSection(Strict):
    """The four-wheel robot's numbers (:class:`~wheelsim.models.ssl4_params.SSL4Params`); angles in degrees."""

    mass: float = Field(1.5, **SSL4_LAYOUT.schema("mass"))
    yaw_inertia: float = Field(float(ERFORCE_ROBOT.yaw_inertia), **SSL4_LAYOUT.schema("yaw_inertia"))
    lever_arm: float = Field(0.070, **SSL4_LAYOUT.schema("lever_arm"))
    wheel_radius: float = Field(0.0255, **SSL4_LAYOUT.schema("wheel_radius"))
    gear_ratio: float = Field(7.5, **SSL4_LAYOUT.schema("gear_ratio"))
    front_angle: float = Field(35.0, gt=0, lt=90, description="a_f, front wheels' angle from the lateral axis [deg]")
    rear_angle: float = Field(45.0, gt=0, lt=90, description="a_r, rear wheels' angle from the lateral axis [deg]")
    motor: SSL4MotorSection = Field(default_factory=SSL4MotorSection)

    def params(self) -> SSL4Params:
        motor = SSL4Motor(**{f: getattr(self.motor, f) for f in _M}, source="YAML")
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(SSL4Params)
                  if f.name not in ("motor", "source", "front_angle", "rear_angle")}
        return SSL4Params(**fields, front_angle=np.deg2rad(self.front_angle), rear_angle=np.deg2rad(self.rear_angle),
                          motor=motor, source="YAML")


class SSL4PlantConfig(SSL4RobotSection):
    """``plant: {type: ssl4}``: the robot (keys of :class:`SSL4RobotSection`) and where it starts."""

    initial_pose: Vec3 = Field((0.0, 0.0, 0.0), description="(X, Y, phi) [m, m, rad]")
    initial_velocity: Vec3 = Field((0.0, 0.0, 0.0), description="(X', Y', phi') global [m/s, m/s, rad/s]")


@PLANTS.register("ssl4", SSL4PlantConfig)
def build_ssl4_plant(cfg: SSL4PlantConfig) -> SSL4Plant:
    """ER-Force's four-wheel SSL robot; input: the four motor voltages; states 10-13 the wheel angles."""
    return SSL4Plant(cfg.params(), initial_pose=cfg.initial_pose, initial_velocity=cfg.initial_velocity)


class _WithRobot(BlockBase):
    robot: SSL4RobotSection = Field(default_factory=SSL4RobotSection, description="the robot (model or truth)")


class SSL4ImuBlock(_WithRobot):
    """``type: ssl4_imu``: gyro + accelerometer (:class:`~wheelsim.sensors.imu.SSL4Imu`); ``robot`` = the simulated one."""

    gyro_std: float = Field(2e-3, ge=0, description="[rad/s] per sample")
    accel_std: float = Field(0.1, ge=0, description="[m/s^2] per sample")
    cutoff: float = Field(98.0, gt=0, description="low-pass cutoff [Hz]")
    gyro: str = _output("gyro", "yaw rate (1,)")
    accel: str = _output("accel", "accelerations (2,)")


@BLOCKS.register("ssl4_imu", SSL4ImuBlock)
def build_ssl4_imu(cfg: SSL4ImuBlock) -> SSL4Imu:
    """Gyro and two-axis accelerometer reading the SSL robot's state."""
    return SSL4Imu(cfg.robot.params(), cfg.period, cfg.gyro_std, cfg.accel_std, cfg.cutoff, cfg.gyro, cfg.accel,
                   name=cfg.name or "imu")


class SSL4VelocityKalmanBlock(_WithRobot):
    """``type: ssl4_velocity_kalman``: encoders + gyro + accelerometer (:class:`~wheelsim.estimation.ssl4_velocity_kalman.SSL4VelocityKalman`)."""

    hall_pulses_per_rev: int = Field(48, ge=1, description="Hall edges per motor revolution (sets the speed quantum)")
    accel_std: float = Field(0.1, gt=0, description="sigma_a [m/s^2] (without the accelerometer: the largest acceleration)")
    angular_accel_std: float = Field(200.0, gt=0, description="[rad/s^2]")
    gyro_std: float = Field(2e-3, gt=0, description="[rad/s]")
    use_accelerometer: bool = True
    use_gyro: bool = True
    wheel_speed: str = _input("wheel_speed", "the four wheel speeds [rad/s]")
    gyro: str = _input("gyro", "yaw rate")
    accel: str = _input("accel", "accelerations")
    output: str = _output("velocity_estimate", "[v_x, v_y, omega] robot frame")


@BLOCKS.register("ssl4_velocity_kalman", SSL4VelocityKalmanBlock)
def build_ssl4_velocity_kalman(cfg: SSL4VelocityKalmanBlock) -> SSL4VelocityKalman:
    """The robot-frame velocity from the sensors, one scalar Kalman filter per axis."""
    model = cfg.robot.params()
    quantum = float(HallEncoder(cfg.period, float(model.gear_ratio), cfg.hall_pulses_per_rev).resolution[0])
    return SSL4VelocityKalman(model, cfg.period, quantum, cfg.accel_std, cfg.angular_accel_std, cfg.gyro_std,
                              wheel_speed=cfg.wheel_speed, gyro=cfg.gyro, accel=cfg.accel, output=cfg.output,
                              name=cfg.name or "velocity_kalman", use_accelerometer=cfg.use_accelerometer,
                              use_gyro=cfg.use_gyro)


class SSL4FeedForwardBlock(_WithRobot):
    """``type: ssl4_feedforward``: eq. (3) with the actuator limits (:class:`~wheelsim.control.feedforward.FeedForwardReference`)."""

    gains: Vec3 = Field((40.0, 40.0, 40.0), description="K_ff [1/s]")
    accel_limit: Vec3 = Field((4.0, 4.0, 40.0), description="budget [m/s^2, m/s^2, rad/s^2]")
    voltage_fraction: float = Field(0.8, gt=0, le=1)
    command: str = _input("velocity_command", "v_cmd")
    desired: str = _output("velocity_desired", "v_d")
    accel_ff: str = _output("accel_ff", "a_ff")


@BLOCKS.register("ssl4_feedforward", SSL4FeedForwardBlock)
def build_ssl4_feedforward(cfg: SSL4FeedForwardBlock) -> FeedForwardReference:
    """The model-based feed-forward of seed 004 eq. (3)."""
    return FeedForwardReference(cfg.robot.params(), cfg.period, cfg.gains, cfg.accel_limit, cfg.voltage_fraction,
                                command=cfg.command, desired=cfg.desired, accel_ff=cfg.accel_ff,
                                name=cfg.name or "feedforward")


class SSL4StateControllerBlock(BlockBase):
    """``type: ssl4_state_controller``: PI per axis, poles placed at -bandwidth (double)."""

    bandwidth: Vec3 = Field(..., description="omega_b per axis [rad/s] (place_pi_gains)")
    accel_limit: Vec3 = Field((4.0, 4.0, 40.0), description="budget")
    reference: str = _input("velocity_desired", "the velocity reference")
    estimate: str = _input("velocity_estimate", "the velocity estimate")
    feedforward: str | None = _input("accel_ff", "a_ff (null: feedback only)")
    output: str = _output("accel_command", "the acceleration command")


@BLOCKS.register("ssl4_state_controller", SSL4StateControllerBlock)
def build_ssl4_state_controller(cfg: SSL4StateControllerBlock) -> VelocityStateController:
    """The velocity state controller of seed 004 sec. 3.1."""
    gains = [place_pi_gains(b) for b in cfg.bandwidth]
    return VelocityStateController(cfg.period, [g[0] for g in gains], [g[1] for g in gains], cfg.accel_limit,
                                   reference=cfg.reference, estimate=cfg.estimate, feedforward=cfg.feedforward,
                                   output=cfg.output, name=cfg.name or "state_controller")


class SSL4AccelerationToTorqueBlock(_WithRobot):
    """``type: ssl4_acceleration_to_torque``: eqs. (9)-(10) with the rotor inertia."""

    accel: str = _input("accel_command", "the acceleration command")
    velocity: str | None = _input("velocity_estimate", "velocity for the Coriolis term (null: none)")
    output: str = _output("torque_set", "the four torques")


@BLOCKS.register("ssl4_acceleration_to_torque", SSL4AccelerationToTorqueBlock)
def build_ssl4_acceleration_to_torque(cfg: SSL4AccelerationToTorqueBlock) -> AccelerationToTorque:
    """Acceleration to four torques through the inverse dynamics (seed 004 eqs. 9-10)."""
    return AccelerationToTorque(cfg.robot.params(), cfg.period, cfg.accel, cfg.velocity, cfg.output,
                                name=cfg.name or "acceleration_to_torque")


class SSL4TorqueControlBlock(_WithRobot):
    """``type: ssl4_torque_control``: eq. (13) per motor (plus the integral); reads the currents from the state."""

    gain: float | None = Field(None, ge=0, description="k_T [V/(N m)]; default deadbeat")
    integral: bool = True
    torque_set: str = _input("torque_set", "the four torque setpoints")
    velocity: str = _input("velocity_estimate", "velocity estimate for the back-EMF term")
    output: str = _output("voltage", "the four voltages")


@BLOCKS.register("ssl4_torque_control", SSL4TorqueControlBlock)
def build_ssl4_torque_control(cfg: SSL4TorqueControlBlock) -> TorqueControl:
    """Per-motor torque control of seed 004 eq. (13)."""
    return TorqueControl(cfg.robot.params(), cfg.period, cfg.gain, torque_set=cfg.torque_set, velocity=cfg.velocity,
                         output=cfg.output, name=cfg.name or "torque_control", integral=cfg.integral)


class WaypointTrajectoryBlock(BlockBase):
    """``type: waypoint_trajectory``: the Fig. 9 planner's trajectory as a reference [p, v, a] (9,)."""

    start: tuple[float, float] = (0.0, 0.0)
    start_orientation: float = Field(0.0, description="[rad]")
    waypoints: list[tuple[float, float]] = Field(..., min_length=1)
    final_orientation: float = Field(..., description="[rad]")
    max_speed: float = Field(2.0, gt=0)
    max_accel: float = Field(3.0, gt=0)
    max_angular_speed: float = Field(6.0, gt=0)
    max_angular_accel: float = Field(30.0, gt=0)
    output: str = _output("trajectory", "[p (3), v (3), a (3)] global")


@BLOCKS.register("waypoint_trajectory", WaypointTrajectoryBlock)
def build_waypoint_trajectory(cfg: WaypointTrajectoryBlock) -> TrajectoryReference:
    """The ER-Force waypoint planner (seed 004 sec. 3.2, Fig. 9)."""
    limits = PlannerLimits(cfg.max_speed, cfg.max_accel, cfg.max_angular_speed, cfg.max_angular_accel)
    plan = plan_waypoints(cfg.start, cfg.waypoints, cfg.final_orientation, limits, cfg.start_orientation)
    return TrajectoryReference(plan, cfg.period, cfg.output, name=cfg.name or "trajectory")


class ExactLinearisationBlock(BlockBase):
    """``type: exact_linearisation``: position control on the linearised robot (seed 004 eqs. 14-18)."""

    tau: float = Field(0.025, gt=0, description="velocity-loop time constant [s]")
    bandwidth: Vec3 = Field((5.0, 5.0, 5.0), description="omega per global axis [rad/s]")
    damping: float = Field(1.0, gt=0)
    command_limit: Vec3 = Field((3.0, 3.0, 10.0))
    linearise: str = Field("measured", pattern="^(measured|model)$",
                           description="velocity in eq. (18): the measured input, or eq. (14)'s state run on the commands sent")
    damp: str = Field("measured", pattern="^(measured|model)$", description="velocity in the k_d term: likewise")
    reference: str = _input("trajectory", "[p, v, a] (9,)")
    pose: str = _input("state", "[x, y, phi] (or the plant state)")
    velocity: str = _input("state", "[x', y', phi'] global (or the plant state)")
    capture: str | None = _input(None, "the tracker's pose at its last capture [x, y, phi, t_c] (null: feed back `pose`)")
    output: str = _output("velocity_command", "robot-frame velocity command")


@BLOCKS.register("exact_linearisation", ExactLinearisationBlock)
def build_exact_linearisation(cfg: ExactLinearisationBlock) -> ExactLinearisationController:
    """Eq. (18) around a pole-placed linear position controller."""
    gains = [position_gains(w, cfg.damping) for w in cfg.bandwidth]
    return ExactLinearisationController(cfg.period, cfg.tau, [g[0] for g in gains], [g[1] for g in gains],
                                        cfg.command_limit, cfg.reference, cfg.pose, cfg.velocity, cfg.output,
                                        name=cfg.name or "position_controller", linearise=cfg.linearise, damp=cfg.damp,
                                        capture=cfg.capture)


class CameraSpec(Strict):
    """One camera (:class:`~wheelsim.sensors.vision.Camera`) of ``ssl_vision`` and of seed004_tracking's ``vision``."""

    period: float = Field(0.017, gt=0, description="[s], whole plant steps")
    phase: float = Field(0.0, ge=0, description="[s]")
    latency: float = Field(0.03, ge=0, description="base latency [s]")
    jitter: float = Field(0.01, ge=0, description="uniform extra latency up to this [s]")
    position_std: float = Field(0.004, gt=0, description="[m]")
    angle_std: float = Field(0.01, gt=0, description="[rad]")
    drop: float = Field(0.05, ge=0, lt=1, description="probability a detection is lost")


class SSLVisionBlock(BlockBase):
    """``type: ssl_vision``: cameras watching the robot (:class:`~wheelsim.sensors.vision.VisionSimulator`); period = sim.dt."""

    cameras: list[CameraSpec] = Field(..., min_length=1, max_length=4)
    occlusions: list[tuple[float, float]] = Field(default_factory=list)
    capacity: int = Field(16, ge=1)
    output: str = _output("vision_packets", "the outbox (K x 9)")


@BLOCKS.register("ssl_vision", SSLVisionBlock)
def build_ssl_vision(cfg: SSLVisionBlock) -> VisionSimulator:
    """SSL-Vision-like detections: unsynchronised cameras, latency with jitter, losses, occlusions."""
    return VisionSimulator([Camera(**c.model_dump()) for c in cfg.cameras], cfg.period, cfg.occlusions, cfg.capacity,
                           cfg.output, name=cfg.name or "vision")


class VisionTrackerBlockConfig(BlockBase):
    """``type: vision_tracker``: ER-Force's Kalman tracker (:class:`~wheelsim.estimation.vision_tracker.VisionTrackerBlock`)."""

    accel_std: float = Field(4.0, gt=0)
    angular_accel_std: float = Field(10.0, gt=0)
    position_std: float = Field(0.004, gt=0)
    angle_std: float = Field(0.01, gt=0)
    timeout: float = Field(1.0, gt=0)
    late: str = Field("refilter", pattern="^(refilter|drop)$")
    history: int = Field(24, ge=1)
    process_noise: str = Field("discrete", pattern="^(discrete|continuous)$",
                               description="Q from sigma: ER-Force's G G^T (discrete) or continuous white noise")
    capacity: int = Field(16, ge=1, description="the vision outbox size")
    packets: str = _input("vision_packets", "the vision outbox")
    pose: str = _output("pose_estimate", "pose at now")
    velocity: str = _output("velocity_global_estimate", "global velocity at now")
    valid: str = _output("track_valid", "1 while a track exists")
    raw: str = _output("raw_detection", "latest arrived detection")
    capture: str = _output("track_capture", "pose at the last fused capture and its time")


@BLOCKS.register("vision_tracker", VisionTrackerBlockConfig)
def build_vision_tracker(cfg: VisionTrackerBlockConfig) -> VisionTrackerBlock:
    """The tracker of late, lossy vision in a fixed-rate loop (seed 004 sec. 2)."""
    settings = TrackerSettings(cfg.accel_std, cfg.angular_accel_std, cfg.position_std, cfg.angle_std, cfg.timeout,
                               late=cfg.late, history=cfg.history, process_noise=cfg.process_noise)
    return VisionTrackerBlock(settings, cfg.period, cfg.capacity, cfg.packets, cfg.pose, cfg.velocity, cfg.valid,
                              cfg.raw, name=cfg.name or "tracker", capture=cfg.capture)
