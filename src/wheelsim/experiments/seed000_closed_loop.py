"""Seed 000's target-tracking loop: controller settings, the loop's composition, and its runs.

What is specific to the paper's experiment (see :mod:`wheelsim.experiments.seed000_target_tracking`
for the experiment, its equations and citations): the three controller variants
(:class:`ControllerSettings`), the set-up of a run (:class:`TrackingSetup`), and how they become a
``closed_loop`` composition (:func:`tracking_composition`: the blocks by their YAML types,
``noisy_pose_sensor``, ``target_sensor``, ``target_reference``, ``eso`` or ``cv_kalman``,
``disturbance_rejection``, on the ``omni3`` plant with the set-up's disturbance and pulses;
validated and wired by :func:`wheelsim.scenario.closed_loop.compose` as a YAML file would be).
:func:`simulate_tracking` runs that composition as one fused loop, the robots' own (possibly
per-run) parameters handed to its plant.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..control.lqr import double_integrator_gains, lqr_gains
from ..models.omni3 import DisturbanceEvent
from ..models.omni3_matrices import input_gain
from ..models.omni3_params import (
    NO_DISTURBANCE,
    REFERENCE_OMNI3,
    Omni3Disturbance,
    Omni3Params,
)
from ..planning.targets import SEED000_START_POSE, WaypointTarget
from ..scenario.closed_loop import Composition, compose
from ..scenario.runner import PerturbedComponent
from ..sensors.pose import POSE_CHANNELS
from ..sim import Result

__all__ = [
    "ControllerSettings",
    "TrackingSetup",
    "lqr_from_weights",
    "bryson_weights",
    "settings_from_table",
    "nominal_input_gain",
    "tracking_composition",
    "build_blocks",
    "tracking_plant",
    "simulate_tracking",
    "tracking_costs",
    "tracking_rmse",
]


#: Omni3Params fields of the ``plant: {type: omni3}`` section, and of its motor
_ROBOT_FIELDS = ("mass", "yaw_inertia", "wheel_radius", "contact_radius_inner", "contact_radius_outer",
                 "wheel_viscous_friction", "wheel_coulomb_friction", "coulomb_smoothing")
_MOTOR_FIELDS = ("resistance", "torque_constant", "back_emf_constant", "viscous_friction", "inertia", "gear_ratio",
                 "voltage_limit")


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


def _plain_list(value) -> Any:
    """A gain as YAML-ready numbers: a float, or (nested) lists of floats."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def _plant_section(robot: Omni3Params, setup: TrackingSetup) -> dict[str, Any]:
    """``plant: {type: omni3}`` of a run set-up: ``robot`` if it has scalar parameters (else the nominal
    robot stands in: the runs' own parameters are handed to the plant when it is built), its start
    pose, the disturbance and the pulses."""
    shown = robot if robot.batch_size is None else setup.nominal
    motor = shown.motor
    dist = setup.disturbance if setup.disturbance is not None else NO_DISTURBANCE
    vec = {k: [float(x) for x in np.broadcast_to(np.asarray(getattr(dist, k), dtype=float), (3,))]
           for k in ("constant", "step", "sine_amplitude", "sine_frequency", "sine_phase")}
    return {
        "type": "omni3",
        **{f: float(getattr(shown, f)) for f in _ROBOT_FIELDS},
        "contact_switching": bool(shown.contact_switching),
        "motor": {f: float(getattr(motor, f)) for f in _MOTOR_FIELDS},
        "initial_pose": [float(v) for v in setup.initial_pose],
        "disturbance": {**vec, "step_time": float(dist.step_time),
                        "events": [{"start": e.start, "duration": e.duration, "force": list(e.force), "torque": e.torque}
                                   for e in setup.events]},
    }


def tracking_composition(setup: TrackingSetup, settings: ControllerSettings, robot: Omni3Params | None = None,
                         path: str = "auto", record: Sequence[str] | None = None,
                         name: str = "seed000_tracking") -> Composition:
    """The loop of one set-up and controller variant as a ``closed_loop`` composition (module docstring).

    Blocks by their YAML types: ``noisy_pose_sensor``, ``target_sensor``, ``target_reference``, then
    ``eso`` + ``disturbance_rejection`` (observer of q or of e) or ``cv_kalman`` +
    ``disturbance_rejection`` with f^ = 0 (the LKF baseline); the plant is ``omni3`` with the
    set-up's disturbance and pulses (``robot``'s parameters when they are scalars, else the nominal
    robot's: :func:`simulate_tracking` hands the runs' own to the plant). Every block is named as in
    every variant, so the variants see the same noise streams. Its :meth:`~Composition.yaml` is a
    runnable ``loop: closed_loop`` file.
    """
    g = nominal_input_gain(setup.nominal, setup.heading_reference).tolist()
    T = setup.control_period
    target = {"waypoints": [list(p) for p in setup.target.waypoints], "leg_time": setup.target.leg_time}
    law = {"type": "disturbance_rejection", "name": "controller", "period": T, "kp": _plain_list(settings.kp),
           "kd": _plain_list(settings.kd), "input_gain": g, "limit": float(setup.nominal.motor.voltage_limit),
           "channels": list(POSE_CHANNELS), "output": "voltage"}
    observer = {"type": "eso", "name": "observer", "period": T, "channels": list(POSE_CHANNELS), "measurement": "pose_measured"}
    if settings.kind == "observer":
        observer.update(order=settings.order, bandwidth=_plain_list(settings.bandwidth), input_gain=g,
                        input="voltage", output="eso")
        if settings.observer_input == "pose":
            # observer of q: q'' = f + G u (known acceleration 0); the controller forms e = q^ - q_d itself
            observer.update(reference=None, reference_acceleration=None)
            law.update(error_source="measured", observer="eso", measurement="eso_error", measurement_velocity="eso_error_rate")
        else:
            # observer of e = q - q_d (seed 000 eq. 28), known acceleration -q_d'' paired with the feed-forward
            observer.update(reference="reference", reference_acceleration="reference_acceleration")
            law.update(error_source="observer", observer="eso", reference_acceleration="reference_acceleration")
    else:
        observer = {"type": "cv_kalman", "name": "observer", "period": T, "measurement": "pose_measured",
                    "acceleration_noise": _plain_list(_first_row(settings.acceleration_noise)),
                    "measurement_std": _plain_list(settings.measurement_std), "axes": list(POSE_CHANNELS),
                    "measurement_period": setup.pose_period, "noise_model": settings.noise_model, "output": "lkf"}
        law.update(error_source="measured", observer=None, measurement="lkf_position", measurement_velocity="lkf_velocity")
    blocks = [
        {"type": "noisy_pose_sensor", "name": "pose_sensor", "period": setup.pose_period,
         "position_std": setup.pose_position_std, "heading_std": setup.pose_heading_std, "output": "pose_measured"},
        {"type": "target_sensor", "name": "target_sensor", "period": setup.target_period, "target": target,
         "position_std": setup.target_std, "output": "target_measured"},
        {"type": "target_reference", "name": "target_filter", "period": T, "target": target,
         "heading": setup.heading_reference, "mode": setup.reference_mode, "measurement_period": setup.target_period,
         "acceleration_noise": setup.target_acceleration_noise, "measurement_std": setup.target_filter_std,
         "noise_model": setup.target_noise_model, "initial_velocity_std": setup.target_initial_velocity_std,
         "measurement": "target_measured"},
        observer,
        law,
    ]
    sim = {"dt": setup.dt, "duration": setup.duration, "record_period": setup.record_period,
           "divergence_bound": setup.divergence_bound}
    document = {"name": name, "sim": sim, "plant": _plant_section(setup.nominal if robot is None else robot, setup),
                "blocks": blocks, "path": path, "record": None if record is None else list(record)}
    return compose(document, file="seed000 tracking loop")


def build_blocks(setup: TrackingSetup, settings: ControllerSettings) -> list:
    """The five blocks of the loop (module docstring) for one controller variant: those of :func:`tracking_composition`."""
    return tracking_composition(setup, settings).build()[1]


def tracking_plant(composition: Composition, robot: Omni3Params):
    """The composition's plant with the parameters of ``robot`` (fields may be (B,) arrays)."""
    return composition.build(plant=PerturbedComponent(composition.components[("plant",)], {}, robot))[0]


def simulate_tracking(robot: Omni3Params, settings: ControllerSettings, setup: TrackingSetup,
                      run_indices: Sequence[int] | None = None, seed: int = 0, batch: int | None = None,
                      path: str = "auto", record: Sequence[str] | None = None) -> Result:
    """Run the closed loop for a batch of robots (fields of ``robot`` may be (B,)) and controller gains.

    The loop is :func:`tracking_composition`'s. The batch size is ``len(run_indices)`` (default
    ``batch`` or the robot's/gains' batch size, else 1). The result carries the plant state, every
    bus signal (or those in ``record``), and ``target_position``, ``target_velocity`` (B, T, 2)
    (the true target) and ``external_force`` (B, T, 3). ``path`` is the
    :class:`~wheelsim.sim.Simulator`'s: the fused loop by default.
    """
    if run_indices is None:
        sizes = {s for s in (batch, robot.batch_size, _rows(settings.kp), _rows(settings.bandwidth)) if s}
        if len(sizes) > 1:
            raise ValueError(f"batch sizes disagree: {sorted(sizes)}")
        run_indices = list(range(sizes.pop() if sizes else 1))
    run_indices = [int(r) for r in run_indices]
    composition = tracking_composition(setup, settings, robot, path=path, record=record)
    sim = composition.simulator(plant=PerturbedComponent(composition.components[("plant",)], {}, robot))
    if settings.kind == "lkf" and np.ndim(settings.acceleration_noise) == 2:
        # per-run sigma_a (a tuner's population): the cv_kalman YAML block takes one value per axis,
        # the filter itself any (B, A) array; the composition shows run 0's, the filter gets every run's
        _lkf_block(sim).filter.acceleration_noise = np.asarray(settings.acceleration_noise, dtype=float)
    result = sim.run(batch=len(run_indices), seed=seed, run_indices=run_indices)
    B = len(run_indices)
    t = result.time
    for name, values, unit in (("target_position", setup.target.position(t), "m"), ("target_velocity", setup.target.velocity(t), "m/s")):
        result.signals[name] = np.broadcast_to(values, (B,) + values.shape).copy()
        result.units[name] = unit
        result.labels[name] = ("x", "y")
    result.signals["external_force"] = sim.plant.external_force(t, B)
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


def _first_row(value):
    """A per-run (B, A) parameter's first row (the value a per-axis YAML field can hold); others unchanged."""
    arr = np.asarray(value, dtype=float)
    return arr[0] if arr.ndim == 2 else arr


def _lkf_block(sim):
    from ..estimation.cv_kalman import ConstantVelocityKalmanBlock

    blocks = [b for b in sim.blocks if isinstance(b, ConstantVelocityKalmanBlock) and b.name == "observer"]
    if len(blocks) != 1:
        raise RuntimeError("the LKF loop has no cv_kalman block named 'observer'")
    return blocks[0]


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
