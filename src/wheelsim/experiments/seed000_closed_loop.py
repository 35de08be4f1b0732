"""Seed 000's target-tracking loop: controller settings, the loop's blocks, and its runs.

What is specific to the paper's experiment (see :mod:`wheelsim.experiments.seed000_target_tracking`
for the experiment, its equations and citations): the three controller variants
(:class:`ControllerSettings`), the set-up of a run (:class:`TrackingSetup`), which blocks make the
loop (:func:`build_blocks`: :mod:`wheelsim.sensors.pose`, :mod:`wheelsim.planning.target_reference`,
:mod:`wheelsim.estimation.eso` or :mod:`wheelsim.estimation.cv_kalman`,
:mod:`wheelsim.control.disturbance_rejection`, on :class:`~wheelsim.models.omni3.Omni3EventPlant`),
and :func:`simulate_tracking`, which runs them as one fused loop on :class:`~wheelsim.sim.Simulator`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..control.disturbance_rejection import DisturbanceRejectionController
from ..control.lqr import double_integrator_gains, lqr_gains
from ..estimation.cv_kalman import ConstantVelocityKalmanBlock
from ..estimation.eso import ExtendedStateObserver
from ..models.omni3 import DisturbanceEvent, Omni3EventPlant
from ..models.omni3_matrices import input_gain
from ..models.omni3_params import REFERENCE_OMNI3, Omni3Disturbance, Omni3Params
from ..planning.target_reference import TargetReference
from ..planning.targets import SEED000_START_POSE, WaypointTarget
from ..sensors.pose import POSE_CHANNELS
from ..sensors.pose import NoisyPoseSensor, TargetSensor
from ..sim import Result, Simulator

__all__ = [
    "ControllerSettings",
    "TrackingSetup",
    "lqr_from_weights",
    "bryson_weights",
    "settings_from_table",
    "nominal_input_gain",
    "build_blocks",
    "simulate_tracking",
    "tracking_costs",
    "tracking_rmse",
]


# ---------------------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class ControllerSettings:
    """One controller variant, every gain scalar-per-channel (3,) or per run (B, 3).

    kind ``"observer"``: ESO/GPI of ``order`` p with ``bandwidth`` omega_0 + the compensated law
    (variants (a) p = 2 and (b) p = 1); ``observer_input`` ``"pose"`` (default: the observer
    watches q, module docstring) or ``"error"`` (it watches e = q - q_d, seed 000 eq. (28)
    literally; the reference acceleration is then its known input, as the library's default
    pairing). kind ``"lkf"``: the constant-velocity Kalman filter on the
    measured pose (``acceleration_noise``, ``measurement_std``, ``noise_model``) + the law with
    f^ = 0 (variant (c)).
    """

    kind: Literal["observer", "lkf"]
    kp: Any
    kd: Any
    order: int = 2
    bandwidth: Any = None
    acceleration_noise: Any = None
    measurement_std: Any = None
    noise_model: str = "discrete"
    observer_input: Literal["pose", "error"] = "pose"
    label: str = ""

    def __post_init__(self) -> None:
        if self.observer_input not in ("pose", "error"):
            raise ValueError(f"observer_input must be 'pose' or 'error', got {self.observer_input!r}")
        if self.kind == "observer":
            if self.bandwidth is None:
                raise ValueError("an observer controller needs a bandwidth omega_0")
        elif self.kind == "lkf":
            if self.acceleration_noise is None or self.measurement_std is None:
                raise ValueError("an lkf controller needs acceleration_noise and measurement_std")
        else:
            raise ValueError(f"controller kind must be 'observer' or 'lkf', got {self.kind!r}")


def lqr_from_weights(q_p, q_d, r) -> tuple[np.ndarray, np.ndarray]:
    """(K_p, K_d) per channel (or per run and channel) from LQR weights via python-control.

    Each distinct (q_p, q_d, r) triple is solved once with :func:`~wheelsim.control.lqr.lqr_gains`
    (seed 000 eqs. 23-24), so a tuner population of B gain sets costs at most 3 B Riccati solves.
    """
    qp, qd, rr = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (q_p, q_d, r)))
    triples = np.stack([qp.ravel(), qd.ravel(), rr.ravel()], axis=-1)
    unique, inverse = np.unique(triples, axis=0, return_inverse=True)
    kp_u, kd_u = lqr_gains(unique[:, 0], unique[:, 1], unique[:, 2])
    inverse = np.asarray(inverse).ravel()
    return np.asarray(kp_u)[inverse].reshape(qp.shape), np.asarray(kd_u)[inverse].reshape(qp.shape)


def bryson_weights(max_error, max_rate, max_acceleration) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bryson's rule (Bryson & Ho 1975; Franklin, Powell & Emami-Naeini sec. 7.6): q_p = 1/e_max^2,
    q_d = 1/e'_max^2, r = 1/a_max^2 for the largest acceptable error, error rate and acceleration."""
    e, de, a = (np.asarray(v, dtype=float) for v in (max_error, max_rate, max_acceleration))
    if np.any(e <= 0) or np.any(de <= 0) or np.any(a <= 0):
        raise ValueError("Bryson's rule needs positive maxima")
    return 1.0 / e**2, 1.0 / de**2, 1.0 / a**2


def settings_from_table(table, order: int = 2, observer_input: str = "pose", label: str = "",
                        closed_form: bool = False) -> ControllerSettings:
    """Per-run observer settings from a (B, 12) table [q_p (3), q_d (3), r (3), omega_0 (3)] (a tuner's population).

    ``closed_form=True`` takes the LQR gains from :func:`wheelsim.control.lqr.double_integrator_gains`
    (equal to python-control's to rounding, tested) instead of one Riccati solve per element: the
    tuner's per-call path, where python-control's solves cost more than the simulation.
    """
    table = np.atleast_2d(np.asarray(table, dtype=float))
    if table.shape[1] != 12:
        raise ValueError(f"gain table must have 12 columns [q_p, q_d, r, omega0] x 3 channels, got {table.shape}")
    if closed_form:
        kp, kd = double_integrator_gains(table[:, 0:3], table[:, 3:6], table[:, 6:9])
    else:
        kp, kd = lqr_from_weights(table[:, 0:3], table[:, 3:6], table[:, 6:9])
    return ControllerSettings("observer", kp, kd, order=order, bandwidth=table[:, 9:12].copy(),
                              observer_input=observer_input, label=label)


def nominal_input_gain(nominal: Omni3Params, heading: float) -> np.ndarray:
    """G = M_d^-1 B0 (3, 3): :func:`~wheelsim.models.omni3_matrices.input_gain` of the nominal robot at theta_d, mean radius."""
    if nominal.batch_size is not None:
        raise ValueError("the nominal robot must have scalar parameters")
    return np.asarray(input_gain(nominal, heading), dtype=float)


@dataclass(frozen=True)
class TrackingSetup:
    """Everything of one tracking run but the robot and the controller (module docstring).

    Parameters
    ----------
    target
        The moving target.
    nominal
        The robot the controllers believe in (G = M_d^-1 B0, V_max).
    dt, duration, record_period
        Plant step, horizon, recording period [s].
    control_period
        Period of the observer, the controller and the target filter's predictions [s].
    pose_period, pose_position_std, pose_heading_std
        The pose sensor.
    target_period, target_std
        The target sensor (target_std = 0: exact measurements).
    target_filter_std, target_acceleration_noise, target_noise_model, target_initial_velocity_std
        The target filter's DESIGN: the measurement std it assumes (the sensor's, also in the cases
        where the sensor is made exact) and its white-acceleration model (continuous by default).
    reference_mode
        ``"filtered"`` or ``"exact"`` (:class:`TargetReference`).
    heading_reference
        theta_d [rad].
    initial_pose
        Start pose of the robot.
    disturbance, events
        External force/torque (:class:`Omni3Disturbance`) and pulses (:class:`DisturbanceEvent`).
    """

    target: WaypointTarget
    nominal: Omni3Params = REFERENCE_OMNI3
    dt: float = 0.001
    duration: float = 20.0
    record_period: float = 0.01
    control_period: float = 0.001
    pose_period: float = 0.001
    pose_position_std: float = 5e-4
    pose_heading_std: float = 1e-3
    target_period: float = 0.02
    target_std: float = 0.002
    target_filter_std: float = 0.002
    target_acceleration_noise: float = 0.1
    target_noise_model: str = "continuous"
    target_initial_velocity_std: float = 1.0
    reference_mode: str = "filtered"
    heading_reference: float = SEED000_START_POSE[2]
    initial_pose: tuple[float, float, float] = SEED000_START_POSE
    disturbance: Omni3Disturbance | None = None
    events: tuple[DisturbanceEvent, ...] = ()
    divergence_bound: Any = 1.0e6

    def replace(self, **changes) -> TrackingSetup:
        return dataclasses.replace(self, **changes)


def build_blocks(setup: TrackingSetup, settings: ControllerSettings) -> list:
    """The five blocks of the loop (module docstring) for one controller variant."""
    g = nominal_input_gain(setup.nominal, setup.heading_reference)
    T = setup.control_period
    blocks: list[Any] = [
        NoisyPoseSensor(setup.pose_period, setup.pose_position_std, setup.pose_heading_std),
        TargetSensor(setup.target, setup.target_period, setup.target_std),
        TargetReference(
            setup.target, T, setup.heading_reference, setup.reference_mode, measurement_period=setup.target_period,
            acceleration_noise=setup.target_acceleration_noise, measurement_std=setup.target_filter_std,
            noise_model=setup.target_noise_model, initial_velocity_std=setup.target_initial_velocity_std,
        ),
    ]
    limit = float(setup.nominal.motor.voltage_limit)
    if settings.kind == "observer" and settings.observer_input == "pose":
        # observer of q: q'' = f + G u (known acceleration 0); the controller forms e = q^ - q_d itself
        blocks.append(ExtendedStateObserver(
            settings.order, settings.bandwidth, g, T, channels=POSE_CHANNELS, measurement="pose_measured",
            reference=None, input="voltage", reference_acceleration=None, output="eso", name="observer",
        ))
        blocks.append(DisturbanceRejectionController(
            settings.kp, settings.kd, g, T, limit=limit, channels=POSE_CHANNELS, error_source="measured", observer="eso",
            measurement="eso_error", measurement_velocity="eso_error_rate", output="voltage", name="controller",
        ))
    elif settings.kind == "observer":
        # observer of e = q - q_d (seed 000 eq. 28), known acceleration -q_d'' paired with the feed-forward
        blocks.append(ExtendedStateObserver(
            settings.order, settings.bandwidth, g, T, channels=POSE_CHANNELS, measurement="pose_measured",
            reference="reference", input="voltage", reference_acceleration="reference_acceleration",
            output="eso", name="observer",
        ))
        blocks.append(DisturbanceRejectionController(
            settings.kp, settings.kd, g, T, limit=limit, channels=POSE_CHANNELS, error_source="observer", observer="eso",
            reference_acceleration="reference_acceleration", output="voltage", name="controller",
        ))
    else:
        blocks.append(ConstantVelocityKalmanBlock(
            "pose_measured", T, settings.acceleration_noise, settings.measurement_std, axes=POSE_CHANNELS,
            measurement_period=setup.pose_period, noise_model=settings.noise_model, output="lkf", name="observer",
        ))
        blocks.append(DisturbanceRejectionController(
            settings.kp, settings.kd, g, T, limit=limit, channels=POSE_CHANNELS, error_source="measured", observer=None,
            measurement="lkf_position", measurement_velocity="lkf_velocity", output="voltage", name="controller",
        ))
    return blocks


def simulate_tracking(robot: Omni3Params, settings: ControllerSettings, setup: TrackingSetup,
                      run_indices: Sequence[int] | None = None, seed: int = 0, batch: int | None = None,
                      path: str = "auto", record: Sequence[str] | None = None) -> Result:
    """Run the closed loop for a batch of robots (fields of ``robot`` may be (B,)) and controller gains.

    The batch size is ``len(run_indices)`` (default ``batch`` or the robot's/gains' batch size, else 1).
    The result carries the plant state, every bus signal (or those in ``record``), and
    ``target_position``, ``target_velocity`` (B, T, 2) (the true target) and ``external_force``
    (B, T, 3). ``path`` is the :class:`~wheelsim.sim.Simulator`'s: the fused loop by default.
    """
    if run_indices is None:
        sizes = {s for s in (batch, robot.batch_size, _rows(settings.kp), _rows(settings.bandwidth)) if s}
        if len(sizes) > 1:
            raise ValueError(f"batch sizes disagree: {sorted(sizes)}")
        run_indices = list(range(sizes.pop() if sizes else 1))
    run_indices = [int(r) for r in run_indices]
    plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    sim = Simulator(plant, build_blocks(setup, settings), dt=setup.dt, duration=setup.duration,
                    record_period=setup.record_period, divergence_bound=setup.divergence_bound, path=path, record=record)
    result = sim.run(batch=len(run_indices), seed=seed, run_indices=run_indices)
    B = len(run_indices)
    t = result.time
    for name, values, unit in (("target_position", setup.target.position(t), "m"), ("target_velocity", setup.target.velocity(t), "m/s")):
        result.signals[name] = np.broadcast_to(values, (B,) + values.shape).copy()
        result.units[name] = unit
        result.labels[name] = ("x", "y")
    result.signals["external_force"] = plant.external_force(t, B)
    result.units["external_force"] = "N, N, N m"
    result.labels["external_force"] = ("F_x", "F_y", "tau_z")
    observer = settings.kind == "observer"
    result.meta.update(controller=settings.kind, observer_order=settings.order if observer else None,
                       observer_input=settings.observer_input if observer else None,
                       reference_mode=setup.reference_mode, heading_reference=setup.heading_reference,
                       waypoints=[list(w) for w in setup.target.waypoints], lap_time=setup.target.lap_time)
    return result


def tracking_costs(robot: Omni3Params, settings: ControllerSettings, setup: TrackingSetup,
                   run_indices: Sequence[int] | None = None, seed: int = 0, cost: str = "target") -> np.ndarray:
    """B robots with B gain sets in ONE fused batch; each run's tracking RMSE [m] (a tuner's cost).

    ``cost``: ``"target"`` (against the true target) or ``"reference"`` (against q_d). Only the
    signals the cost needs are recorded. Per-run settings from a population: :func:`settings_from_table`.
    """
    result = simulate_tracking(robot, settings, setup, run_indices, seed, record=("reference",))
    return tracking_rmse(result, cost)


def _rows(value) -> int | None:
    if value is None:
        return None
    arr = np.asarray(value)
    return int(arr.shape[0]) if arr.ndim == 2 else None


def _row_mean(x: np.ndarray) -> np.ndarray:
    """Mean of each run's row, row by row (a run's value does not depend on the batch)."""
    return np.array([np.mean(row) for row in np.asarray(x, dtype=float)])


def tracking_rmse(result, against: str = "target") -> np.ndarray:
    """sqrt(mean_k |p_k - p_ref,k|^2) per run [m]: ``against`` the true ``"target"`` or the ``"reference"``."""
    pos = result["state"][..., 0:2]
    ref = result["target_position"] if against == "target" else result["reference"][..., 0:2]
    return np.sqrt(_row_mean(np.sum((pos - ref) ** 2, axis=-1)))
