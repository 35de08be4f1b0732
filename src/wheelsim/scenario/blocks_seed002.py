"""YAML names of seed 002's plant and blocks for ``loop: closed_loop`` (see :mod:`.blocks`).

``seed002_robot``: the differential drive of :mod:`wheelsim.models.differential` with seed 002's
numbers (:data:`~wheelsim.models.differential.SEED002_ROBOT`), input the two wheel torque commands.
Blocks: ``disturbance_profile`` (smooth steps and sines added to a command), ``bounded_noise_sensor``
(plant states with uniform bounded noise), ``interval_observer`` (the four designs of
:mod:`wheelsim.estimation.interval`), ``kanayama`` and ``compensated_velocity`` (seed 002 eqs. 10
and 15). The builders construct library blocks; nothing here computes anything.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..models import differential as dd
from ..models._params import replace
from ..planning.disturbance_profile import DisturbanceProfile
from ..sensors.bounded_noise import BoundedNoiseSensor
from .blocks import BLOCKS, PLANTS, BlockBase, Matrix, _input, _output
from .schema import Strict

__all__ = ["Seed002RobotConfig", "DisturbanceProfileBlock", "BoundedNoiseSensorBlock", "IntervalObserverBlock",
           "KanayamaBlock", "CompensatedVelocityBlock"]


_LAYOUT = dd.DIFFDRIVE_LAYOUT


class Seed002RobotConfig(Strict):
    """``type: seed002_robot``: seed 002's robot (Table 1); keys left out keep SEED002_ROBOT's values."""

    mass: float = Field(50.0, **_LAYOUT.schema("mass", "M of Table 1"))
    yaw_inertia: float = Field(float(dd.SEED002_ROBOT.yaw_inertia), **_LAYOUT.schema("yaw_inertia", "I_v (assumed)"))
    wheel_radius: float = Field(0.125, **_LAYOUT.schema("wheel_radius_right", "r of both wheels"))
    track: float = Field(0.5, **_LAYOUT.schema("track", "2b"))
    wheel_inertia: float = Field(float(dd.SEED002_WHEEL_DRIVE.inertia), **_LAYOUT.schema("motor_right.inertia", "I_w (assumed)"))
    damping: float = Field(1.0, **_LAYOUT.schema("motor_right.viscous_friction", "c (eq. 29 reads c = 1)"))
    motor_gain: float = Field(1.0, **_LAYOUT.schema("motor_right.torque_constant", "k, per unit command"))
    command_limit: float = Field(20.0, **_LAYOUT.schema("motor_right.voltage_limit", "|u| limit"))
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    input_signal: str = Field("wheel_torque", description="bus signal the plant reads")

    def params(self) -> dd.DifferentialDriveParams:
        drive = replace(dd.SEED002_WHEEL_DRIVE, torque_constant=self.motor_gain, viscous_friction=self.damping,
                        inertia=self.wheel_inertia, voltage_limit=self.command_limit)
        return replace(dd.SEED002_ROBOT, mass=self.mass, yaw_inertia=self.yaw_inertia, wheel_radius_right=self.wheel_radius,
                       wheel_radius_left=self.wheel_radius, track=self.track, motor_right=drive, motor_left=drive,
                       source="seed 002 config")


@PLANTS.register("seed002_robot", Seed002RobotConfig)
def build_seed002_robot(cfg: Seed002RobotConfig) -> dd.DifferentialDrivePlant:
    """Seed 002's robot: the differential drive with torque-commanded wheels (eqs. 27-31)."""
    return dd.DifferentialDrivePlant(cfg.params(), initial_pose=cfg.initial_pose, input_signal=cfg.input_signal)


class DisturbanceProfileBlock(BlockBase):
    """``type: disturbance_profile``: u + d(t) (:class:`~wheelsim.planning.disturbance_profile.DisturbanceProfile`)."""

    steps: list[tuple[float, float, list[float]]] = Field([], description="(time, rise time, amplitudes per channel)")
    sines: list[tuple[float, float, list[float]]] = Field([], description="(frequency Hz, phase rad, amplitudes)")
    channels: list[str] = Field(["right", "left"], min_length=1)
    unit: str = ""
    command: str = _input(..., "the command u")
    output: str = _output("wheel_torque", "u + d; also <output>_disturbance")


@BLOCKS.register("disturbance_profile", DisturbanceProfileBlock)
def build_disturbance_profile(cfg: DisturbanceProfileBlock) -> DisturbanceProfile:
    """A known disturbance (smooth steps, sines) added to a command."""
    return DisturbanceProfile(cfg.period, cfg.steps, cfg.sines, tuple(cfg.channels), command=cfg.command,
                              output=cfg.output, name=cfg.name or "disturbance", unit=cfg.unit)


class BoundedNoiseSensorBlock(BlockBase):
    """``type: bounded_noise_sensor``: states with uniform noise (:class:`~wheelsim.sensors.bounded_noise.BoundedNoiseSensor`)."""

    states: list[int] = Field([3, 4], min_length=1, description="plant state indices")
    bound: float | list[float] = Field(..., description="noise bound per reading (>= 0)")
    labels: list[str] | None = None
    unit: str = ""
    output: str = _output("velocity_measured", "the readings")


@BLOCKS.register("bounded_noise_sensor", BoundedNoiseSensorBlock)
def build_bounded_noise_sensor(cfg: BoundedNoiseSensorBlock) -> BoundedNoiseSensor:
    """Plant states with noise uniform in (-bound, bound)."""
    return BoundedNoiseSensor(cfg.period, cfg.states, cfg.bound, output=cfg.output, labels=cfg.labels, unit=cfg.unit,
                              name=cfg.name or "bounded_noise_sensor")


class IntervalObserverBlock(BlockBase):
    """``type: interval_observer``: one design of :mod:`wheelsim.estimation.interval`, sampled at ``period``.

    The model is ``model: seed002_extended`` (eq. 13 for seed 002's robot, x = [v, omega, d], d' and
    w_omega bounded, continuous time), ``seed002_sampled`` (the same robot with its torques and
    disturbances held over each sample: the exact discrete model of
    :func:`~wheelsim.models.differential.seed002_sampled_model`, w_bound still [|w_omega|, |d'|],
    the latter turned into the per-sample step bound |d'| T, and continuous ``poles`` mapped by
    z = e^{s T}), or the matrices A, B, C, D with ``time`` saying whether they are continuous or
    discrete.
    """

    design: Literal["cooperative", "transformation", "tnl", "bank"]
    model: Literal["seed002_extended", "seed002_sampled", "matrices"] = "seed002_extended"
    robot: Seed002RobotConfig = Field(default_factory=Seed002RobotConfig, description="the model's robot (seed002_extended)")
    A: Matrix | None = None
    B: Matrix | None = None
    C: Matrix | None = None
    D: Matrix | None = None
    time: Literal["continuous", "discrete"] = "continuous"
    w_bound: list[float] = Field(..., description="|w_i| <= w_bound[i]")
    v_bound: list[float] = Field(..., description="|v_i| <= v_bound[i]")
    x0_box: list[list[float]] = Field(..., description="[[lo...], [hi...]]")
    poles: list[float] | None = Field(None, description="eig(A - L C) (transformation, bank start) or eig(T A - L C) (tnl)")
    gain: list[list[float]] | None = Field(None, description="L (cooperative/transformation) instead of the LP / poles")
    output_weight: float = Field(0.5, description="tnl: N = output_weight pinv(C)")
    search_iterations: int = Field(300, ge=1, description="bank: Nelder-Mead iterations per gain entry")
    labels: list[str] | None = None
    input: str = _input(..., "the applied input u")
    measurement: str = _input(..., "the measurement y")
    output: str = _output("interval", "prefix: <output>_lower, <output>_upper", prefix=True)

    def matrices(self):
        if self.model == "seed002_extended":
            return dd.seed002_extended_model(self.robot.params())
        if self.model == "seed002_sampled":
            return dd.seed002_sampled_model(self.robot.params(), self.period)
        if any(m is None for m in (self.A, self.B, self.C, self.D)):
            raise ValueError("interval_observer with model: matrices needs A, B, C and D")
        return tuple(np.atleast_2d(np.asarray(m, float)) for m in (self.A, self.B, self.C, self.D))


@BLOCKS.register("interval_observer", IntervalObserverBlock)
def build_interval_observer(cfg: IntervalObserverBlock):
    """A guaranteed interval observer (seed 002; designs 1-4 of :mod:`wheelsim.estimation.interval`)."""
    from ..estimation import interval as iv

    A, B, C, D = cfg.matrices()
    w_bound, time, poles = np.array(cfg.w_bound, dtype=float), cfg.time, cfg.poles
    if cfg.model == "seed002_sampled":
        w_bound, time = w_bound * np.array([1.0, cfg.period]), "discrete"
        poles = None if poles is None else list(np.exp(np.asarray(poles, dtype=float) * cfg.period))
    args = (A, B, C, D, w_bound, np.array(cfg.v_bound), np.array(cfg.x0_box), cfg.period, time)
    labels = tuple(cfg.labels) if cfg.labels else (("v", "omega", "d") if cfg.model != "matrices" else None)
    block = {"input": cfg.input, "measurement": cfg.measurement, "output": cfg.output,
             "name": cfg.name or f"interval_{cfg.design}", "state_labels": labels}
    gain = None if cfg.gain is None else np.array(cfg.gain)
    if cfg.design == "cooperative":
        return iv.cooperative_observer(*args, gain=gain, **block)
    if cfg.design == "transformation":
        return iv.transformation_observer(*args, gain=gain, poles=poles, **block)
    if cfg.design == "tnl":
        return iv.tnl_observer(*args, poles=poles, output_weight=cfg.output_weight, **block)
    return iv.bank_observer(*args, poles=poles, search_iterations=cfg.search_iterations, **block)


class KanayamaBlock(BlockBase):
    """``type: kanayama``: seed 002 eq. (10) on a reference (:class:`~wheelsim.control.kanayama.KanayamaController`)."""

    k1: float = Field(..., gt=0)
    k2: float = Field(..., gt=0)
    k3: float | None = Field(None, gt=0, description="default 2 sqrt(k2): critically damped")
    reference: Literal["circle", "figure_eight"] = "circle"
    size: float = Field(2.0, gt=0, description="circle radius or figure-eight half width [m]")
    trajectory_period: float = Field(25.0, gt=0, description="time of one lap [s]")
    output: str = _output("velocity_command", "Theta_c; also <output>_rate and <output>_error")


@BLOCKS.register("kanayama", KanayamaBlock)
def build_kanayama(cfg: KanayamaBlock):
    """Kanayama's tracking law (seed 002 eqs. 8-10, corrected)."""
    from ..control.kanayama import KanayamaController

    return KanayamaController(cfg.k1, cfg.k2, cfg.k3, cfg.period, kind=cfg.reference, size=cfg.size,
                              trajectory_period=cfg.trajectory_period, output=cfg.output, name=cfg.name or "kanayama")


class CompensatedVelocityBlock(BlockBase):
    """``type: compensated_velocity``: seed 002 eq. (15) (:class:`~wheelsim.control.velocity_compensation.CompensatedVelocityController`)."""

    robot: Seed002RobotConfig = Field(default_factory=Seed002RobotConfig, description="the nominal model (eq. 31)")
    kx: float | list[float] = Field(..., description="K_x")
    compensation: float = Field(..., ge=0, le=1, description="K_d: 1 compensates the ESO's estimate, 0 does not")
    limit: float = Field(float("inf"), gt=0)
    command: str = _input("velocity_command", "Theta_c (and <command>_rate)")
    velocity: str = _input("eso_error_rate", "Theta^")
    lumped: str = _input("eso_disturbance", "f^ = A Theta + D")
    output: str = _output("torque_command", "the torque command")


@BLOCKS.register("compensated_velocity", CompensatedVelocityBlock)
def build_compensated_velocity(cfg: CompensatedVelocityBlock):
    """The velocity law of seed 002 eq. (15) with or without disturbance compensation."""
    from ..control.velocity_compensation import CompensatedVelocityController

    A, B = dd.seed002_velocity_model(cfg.robot.params())
    return CompensatedVelocityController(A, B, cfg.kx, cfg.compensation, cfg.period, limit=cfg.limit, command=cfg.command,
                                         velocity=cfg.velocity, lumped=cfg.lumped, output=cfg.output,
                                         name=cfg.name or "velocity_controller")
