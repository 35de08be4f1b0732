"""Seed 000 closed loop on the engine: event plant, sensors, target reference, controller wiring.

The blocks of the omni target-tracking loop (see :mod:`wheelsim.experiments.seed000_target_tracking`
for the experiment, its equations and citations) and :func:`simulate_tracking`, which runs them
on :class:`~wheelsim.sim.Simulator`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numba import cfunc, njit

from ..control.disturbance_rejection import (
    DisturbanceRejectionController,
)
from ..control.lqr import double_integrator_gains, lqr_gains
from ..estimation.eso import ExtendedStateObserver
from ..estimation.cv_kalman import ConstantVelocityKalmanBlock, cv_block_tick
from ..models.omni3 import (
    N_DISTURBANCE_PARAMS,
    N_ROBOT_PARAMS,
    REFERENCE_OMNI3,
    Omni3Disturbance,
    Omni3Params,
    Omni3Plant,
    input_gain,
    omni3_deriv,
    omni3_plant_rhs,
    omni3_rhs,
)
from ..models.signature import DERIV_SIGNATURE
from ..planning.targets import SEED000_START_POSE, WaypointTarget
from ..sim import KernelBlockMixin, KernelSetup, Result, SignalSpec, Simulator
from ..sim.views import vector_view

CHANNELS = ("x", "y", "theta")

#: Most force/torque events one run may carry (columns reserved in the parameter matrix).
MAX_EVENTS = 16
_BASE = N_ROBOT_PARAMS + N_DISTURBANCE_PARAMS  # 31: the Omni3Plant parameter columns
_CONST = N_ROBOT_PARAMS  # 15: first column of Omni3Disturbance.constant in that layout


# ---------------------------------------------------------------------------------------- plant

@dataclass(frozen=True)
class DisturbanceEvent:
    """A force/torque pulse on the robot, world frame, at its centre: on for start <= t < start + duration.

    Parameters
    ----------
    start, duration
        [s]; duration > 0.
    force
        (F_X, F_Y) [N] while on.
    torque
        tau_z [N m] while on.
    """

    start: float
    duration: float
    force: tuple[float, float] = (0.0, 0.0)
    torque: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.start) and self.start >= 0):
            raise ValueError("event start must be finite and >= 0")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError("event duration must be positive")
        if len(self.force) != 2 or not np.all(np.isfinite(self.force)) or not np.isfinite(self.torque):
            raise ValueError("event force must be (F_X, F_Y) and torque a finite number")
        object.__setattr__(self, "force", (float(self.force[0]), float(self.force[1])))

    @property
    def end(self) -> float:
        return self.start + self.duration

    def active(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return (t >= self.start) & (t < self.end)

    def value(self, t) -> np.ndarray:
        """[F_X, F_Y, tau_z] at t, shape ``t.shape + (3,)``."""
        on = self.active(t).astype(float)[..., None]
        return on * np.array([self.force[0], self.force[1], self.torque])


@njit(cache=True, inline="always")
def omni3_event_rhs(t, x, u, p, out):
    """:func:`~wheelsim.models.omni3.omni3_rhs` with force/torque pulses added to its constant disturbance.

    p = [omni3 layout (31) | constant d (3) | number of events | (start, duration, F_X, F_Y, tau_z) x MAX_EVENTS].
    The pulses on at t are summed onto the constant d of columns 31-33 and handed to the unchanged
    omni3 model (its own constant columns 15-17 are not read). Compiled loops call it directly.
    """
    dx = p[_BASE]
    dy = p[_BASE + 1]
    dz = p[_BASE + 2]
    n = int(p[_BASE + 3])
    for j in range(n):
        k = _BASE + 4 + 5 * j
        if t >= p[k] and t < p[k] + p[k + 1]:
            dx += p[k + 2]
            dy += p[k + 3]
            dz += p[k + 4]
    omni3_rhs(t, x, u, p, dx, dy, dz, out)


@cfunc(DERIV_SIGNATURE, cache=True)
def omni3_event_deriv(t, x, u, p, out):
    """The engine's kernel (DERIV_SIGNATURE) for :func:`omni3_event_rhs`; disk-cached like omni3's."""
    omni3_event_rhs(t, x, u, p, out)


class Omni3EventPlant(Omni3Plant):
    """:class:`~wheelsim.models.omni3.Omni3Plant` plus force/torque pulses (:class:`DisturbanceEvent`).

    Without events it is the plain plant (same kernel, same parameter matrix).
    """

    name = "omni3_events"

    def __init__(self, params: Omni3Params = REFERENCE_OMNI3, disturbance: Omni3Disturbance | None = None,
                 events: Sequence[DisturbanceEvent] = (), **kwargs) -> None:
        super().__init__(params, disturbance, **kwargs)
        self.events = tuple(events)
        if len(self.events) > MAX_EVENTS:
            raise ValueError(f"at most {MAX_EVENTS} disturbance events, got {len(self.events)}")
        self.deriv = omni3_event_deriv if self.events else omni3_deriv
        self.rhs = omni3_event_rhs if self.events else omni3_plant_rhs

    def parameter_matrix(self, batch: int) -> np.ndarray:
        """The plain omni3 matrix without events; the :func:`omni3_event_rhs` layout with them."""
        if not self.events:
            return super().parameter_matrix(batch)
        return self.event_parameter_matrix(batch)

    def event_parameter_matrix(self, batch: int) -> np.ndarray:
        """(B, 31 + 4 + 5 MAX_EVENTS) in the :func:`omni3_event_rhs` layout, even with no events."""
        base = super().parameter_matrix(batch)
        extra = np.zeros((batch, 4 + 5 * MAX_EVENTS))
        extra[:, 0:3] = base[:, _CONST:_CONST + 3]
        extra[:, 3] = len(self.events)
        for j, ev in enumerate(self.events):
            extra[:, 4 + 5 * j:9 + 5 * j] = [ev.start, ev.duration, ev.force[0], ev.force[1], ev.torque]
        return np.ascontiguousarray(np.hstack([base, extra]))

    def external_force(self, time, batch: int) -> np.ndarray:
        """d(t) = Omni3Disturbance + events, (B, T, 3) [N, N, N m], world frame."""
        t = np.asarray(time, dtype=float)
        v = self.disturbance.vector(batch)
        on = (t[None, :] >= v[:, 6:7]).astype(float)[..., None]
        d = v[:, None, 0:3] + on * v[:, None, 3:6] + v[:, None, 7:10] * np.sin(
            2.0 * np.pi * v[:, None, 10:13] * t[None, :, None] + v[:, None, 13:16]
        )
        for ev in self.events:
            d = d + ev.value(t)[None]
        return d

    def events_active(self, time) -> np.ndarray:
        """(T,) bool: some event is on at t."""
        t = np.asarray(time, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        for ev in self.events:
            out |= ev.active(t)
        return out


# ---------------------------------------------------------------------------------------- blocks
@njit(cache=True, inline="always")
def noisy_pose_kernel(tick, t, state, params, noise, table, plant_state, pose):
    """Kernel of :class:`NoisyPoseSensor`: pose = q + sigma * n, params = sigma (3), noise n ~ N(0, I_3)."""
    for i in range(3):
        pose[i] = plant_state[i] + params[i] * noise[i]


class NoisyPoseSensor(KernelBlockMixin):
    """Pose sensor: [X, Y, theta] of the plant state plus N(0, diag(sigma_p, sigma_p, sigma_theta)^2).

    Parameters
    ----------
    period
        Sample period [s].
    position_std, heading_std
        sigma_p [m], sigma_theta [rad]; 0 gives the exact pose (the stream is drawn all the same,
        so the other components' numbers do not depend on it).
    """

    inputs = ("state",)
    kernel = staticmethod(noisy_pose_kernel)
    noise_size = 3

    def __init__(self, period: float, position_std: float, heading_std: float, output: str = "pose_measured",
                 name: str = "pose_sensor") -> None:
        if position_std < 0 or heading_std < 0:
            raise ValueError("sensor standard deviations must be non-negative")
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.std = np.array([position_std, position_std, heading_std], dtype=float)
        self.outputs = {output: SignalSpec((3,), "m, m, rad", CHANNELS)}

    def kernel_setup(self, batch: int) -> KernelSetup:
        params = np.ascontiguousarray(np.broadcast_to(self.std, (batch, 3)))
        return KernelSetup(np.zeros((batch, 0)), params, {self.output: np.zeros((batch, 3))})


@njit(cache=True, inline="always")
def target_sensor_kernel(tick, t, state, params, noise, table, measured):
    """Kernel of :class:`TargetSensor`: p_T(t) (the table row) + sigma_T n, params = [sigma_T]."""
    for i in range(2):
        measured[i] = table[i] + params[0] * noise[i]


class TargetSensor(KernelBlockMixin):
    """Measures the true target position p_T(t) plus N(0, sigma_T^2 I) every ``period``."""

    inputs: tuple[str, ...] = ()
    kernel = staticmethod(target_sensor_kernel)
    noise_size = 2
    table_width = 2

    def __init__(self, target: WaypointTarget, period: float, position_std: float, output: str = "target_measured",
                 name: str = "target_sensor") -> None:
        if position_std < 0:
            raise ValueError("target sensor standard deviation must be non-negative")
        self.target = target
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.std = float(position_std)
        self.outputs = {output: SignalSpec((2,), "m", ("x", "y"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.full((batch, 1), self.std), {self.output: np.zeros((batch, 2))})

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """p_T at the tick times, (T, 2)."""
        return self.target.position(np.asarray(times, dtype=float))


@njit(cache=True, inline="always")
def target_reference_filtered_kernel(tick, t, state, params, noise, table, measured, position, velocity, acceleration):
    """Kernel of :class:`TargetReference` in ``"filtered"`` mode: the CV Kalman filter
    (:func:`~wheelsim.estimation.cv_kalman.cv_block_tick`) on the target measurement;
    q_d = [p^, theta_d], q_d' = [v^, 0], q_d'' = 0. params = [theta_d, CV-block parameters]."""
    cv_block_tick(tick, measured, state, vector_view(params, 1, params.shape[0] - 1))
    for a in range(2):
        position[a] = state[2 * a]
        velocity[a] = state[2 * a + 1]
        acceleration[a] = 0.0
    position[2] = params[0]
    velocity[2] = 0.0
    acceleration[2] = 0.0


@njit(cache=True, inline="always")
def target_reference_exact_kernel(tick, t, state, params, noise, table, position, velocity, acceleration):
    """Kernel of :class:`TargetReference` in ``"exact"`` mode: the table row [p_T, p_T', p_T''] (6);
    q_d = [p_T, theta_d], q_d' = [p_T', 0], q_d'' = [p_T'', 0]. params = [theta_d]."""
    for a in range(2):
        position[a] = table[a]
        velocity[a] = table[2 + a]
        acceleration[a] = table[4 + a]
    position[2] = params[0]
    velocity[2] = 0.0
    acceleration[2] = 0.0


class TargetReference(KernelBlockMixin):
    """The reference q_d, q_d', q_d'' (3 channels each) from the target (module docstring, block 3).

    ``mode="filtered"``: a constant-velocity Kalman filter (:class:`ConstantVelocityKalmanBlock`)
    on the target measurements, predicted every ``period`` and corrected every
    ``measurement_period``; q_d = [p^, theta_d], q_d' = [v^, 0], q_d'' = 0.
    ``mode="exact"``: q_d = [p_T(t), theta_d], q_d' = [p_T'(t), 0], q_d'' = [p_T''(t), 0].
    """

    def __init__(self, target: WaypointTarget, period: float, heading: float, mode: str = "filtered",
                 measurement: str = "target_measured", measurement_period: float = 0.02,
                 acceleration_noise=0.5, measurement_std=0.005, noise_model: str = "continuous",
                 initial_velocity_std: float = 1.0, name: str = "target_filter") -> None:
        if mode not in ("filtered", "exact"):
            raise ValueError(f"reference mode must be 'filtered' or 'exact', got {mode!r}")
        self.target = target
        self.mode = mode
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.heading = float(heading)
        if mode == "filtered":
            self.kernel = target_reference_filtered_kernel
            self._kf = ConstantVelocityKalmanBlock(
                measurement, period, acceleration_noise, measurement_std, axes=("x", "y"),
                measurement_period=measurement_period, noise_model=noise_model,
                initial_velocity=0.0, initial_velocity_var=initial_velocity_std**2, output="target_kf", name=name,
            )
            self.inputs = (measurement,)
        else:
            self.kernel = target_reference_exact_kernel
            self.table_width = 6
            self.inputs = ()
        self.outputs = {
            "reference": SignalSpec((3,), "m, m, rad", CHANNELS),
            "reference_velocity": SignalSpec((3,), "m/s, m/s, rad/s", CHANNELS),
            "reference_acceleration": SignalSpec((3,), "m/s^2, m/s^2, rad/s^2", CHANNELS),
        }

    def kernel_setup(self, batch: int) -> KernelSetup:
        """The CV filter's state and parameters behind theta_d (filtered), or theta_d alone (exact)."""
        q = np.zeros((batch, 3))
        q[:, 2] = self.heading
        outputs = {"reference": q, "reference_velocity": np.zeros((batch, 3)), "reference_acceleration": np.zeros((batch, 3))}
        heading = np.full((batch, 1), self.heading)
        if self.mode == "exact":
            return KernelSetup(np.zeros((batch, 0)), heading, outputs)
        kf = self._kf.kernel_setup(batch)
        return KernelSetup(kf.state, np.hstack([heading, kf.params]), outputs)

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """[p_T, p_T', p_T''] at the tick times, (T, 6) (exact mode)."""
        t = np.asarray(times, dtype=float)
        return np.hstack([self.target.position(t), self.target.velocity(t), self.target.acceleration(t)])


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
    """G = M_d^-1 B0 (3, 3): :func:`~wheelsim.models.omni3.input_gain` of the nominal robot at theta_d, mean radius."""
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
            settings.order, settings.bandwidth, g, T, channels=CHANNELS, measurement="pose_measured",
            reference=None, input="voltage", reference_acceleration=None, output="eso", name="observer",
        ))
        blocks.append(DisturbanceRejectionController(
            settings.kp, settings.kd, g, T, limit=limit, channels=CHANNELS, error_source="measured", observer="eso",
            measurement="eso_error", measurement_velocity="eso_error_rate", output="voltage", name="controller",
        ))
    elif settings.kind == "observer":
        # observer of e = q - q_d (seed 000 eq. 28), known acceleration -q_d'' paired with the feed-forward
        blocks.append(ExtendedStateObserver(
            settings.order, settings.bandwidth, g, T, channels=CHANNELS, measurement="pose_measured",
            reference="reference", input="voltage", reference_acceleration="reference_acceleration",
            output="eso", name="observer",
        ))
        blocks.append(DisturbanceRejectionController(
            settings.kp, settings.kd, g, T, limit=limit, channels=CHANNELS, error_source="observer", observer="eso",
            reference_acceleration="reference_acceleration", output="voltage", name="controller",
        ))
    else:
        blocks.append(ConstantVelocityKalmanBlock(
            "pose_measured", T, settings.acceleration_noise, settings.measurement_std, axes=CHANNELS,
            measurement_period=setup.pose_period, noise_model=settings.noise_model, output="lkf", name="observer",
        ))
        blocks.append(DisturbanceRejectionController(
            settings.kp, settings.kd, g, T, limit=limit, channels=CHANNELS, error_source="measured", observer=None,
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
