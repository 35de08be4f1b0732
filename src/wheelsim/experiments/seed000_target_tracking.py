"""Seed 000 sec. 4: the three-wheel omni robot chases a moving target (Figs. 1-6, Tables 1-2).

The closed loop (every rate stated; DESIGN.md principle 3)
---------------------------------------------------------
Plant: :class:`Omni3EventPlant`, the Ren & Ma model of :mod:`wheelsim.models.omni3` (switching
contact radius of eq. (7) on unless a case turns it off) integrated with RK4 at dt = 1 ms, plus
external force/torque EVENTS (pulses) on top of :class:`~wheelsim.models.omni3.Omni3Disturbance`.
Blocks, in the order they run at a tick:

1. ``pose_sensor`` (1 kHz): the true pose [X, Y, theta] plus white Gaussian noise
   (sigma_p on X and Y, sigma_theta on theta), from the run's own stream.
2. ``target_sensor`` (50 Hz): the TRUE target position p_T(t) (:mod:`wheelsim.planning.targets`)
   plus white noise sigma_T.
3. ``target_filter`` (1 kHz): the constant-velocity Kalman filter of
   :mod:`wheelsim.estimation.kalman` on the target measurements: it predicts every millisecond and
   corrects at 50 Hz. Its estimate is the reference: q_d = [p^_T, theta_d], q_d' = [v^_T, 0],
   q_d'' = 0 (the CV model has no acceleration). theta_d is constant (the start heading pi/2 by
   default): an omni robot need not turn to translate. A case may use the ``exact`` reference
   instead (p_T, p_T', p_T'' analytic) to look at the controller alone.
4. ``observer`` (1 kHz): (a), (b) the ESO / GPI observer of :mod:`wheelsim.estimation.eso`
   (order p = 2 "proposed", p = 1 "LESO") on the measured pose q, or on e = q - q_d (below);
   (c) the constant-velocity Kalman filter on the measured pose ("LKF").
5. ``controller`` (1 kHz): the compensated law of :mod:`wheelsim.control.disturbance_rejection`,
   u = G^-1 (q_d'' - f^ - K_p e - K_d e') clipped at the nominal V_max, with e, e' from the
   observer's (or the LKF's) estimates; for (c) f^ = 0.

Controllers know only the NOMINAL robot: G = M_d^-1 B0 = :func:`~wheelsim.models.omni3.input_gain`
of the nominal parameters at the desired heading theta_d (seed 000 eq. (18): M_d = M(q_d)), at the
mean contact radius. K_p, K_d come from the double-integrator LQR (:func:`wheelsim.control.lqr.lqr_gains`).

What the observer watches (``observer.input``). ``"pose"`` (default): the observer of q,
q'' = f + G u (known acceleration 0, ``reference=None`` in
:class:`~wheelsim.estimation.eso.ExtendedStateObserver`); the controller forms e = q^ - q_d,
e' = q'^ - q_d' itself (``error_source="measured"`` reading the observer's q^, q'^). The reference
comes from a Kalman filter corrected at 50 Hz, so q_d jumps a little at every correction; an
observer of q is blind to the jumps. ``"error"``: the observer of e = q - q_d as seed 000 eq. (28)
prints it, with the known acceleration -q_d'' paired with the feed-forward (the library's default
pairing); it reads each jump of q_d as an impulse of its lumped disturbance, but it also
estimates the target's acceleration, which q_d'' = 0 leaves out. For a smooth reference with its
acceleration fed forward the two are the same estimator. Both estimate the plant-side
f = q'' - G u, which Fig. 6 compares with the model's (seed000_metrics). Which one wins depends on
the observer order (docs/seed000_experiments.md, "Findings").

Uncertainty. Parametric: the robot section's numbers perturbed by ``monte_carlo.perturb`` (mass,
inertia, motor constants, ...; the Loop's ``perturbable``); the controllers keep the nominal ones.
Non-parametric: sensor noise, force/torque events, a constant force, and the switching contact
radius. Each case switches them on or off.

Random streams: only the two sensors draw (components ``pose_sensor`` and ``target_sensor``),
from :func:`~wheelsim.sim.engine.run_generators`; every controller variant gives its blocks the
same names, so the three controllers of a comparison see the same noise, and run i of a batch
equals run i alone, bitwise.

Fast path for tuners. :func:`simulate` runs B robots with B gain sets (every gain may be per run,
:func:`settings_from_table` builds them from a population) in ONE batch and returns per-run
costs; by default through :func:`simulate_compiled`, one numba loop over steps that calls the same
kernels in the same order as the engine (bitwise equal, tested) and runs the batch on all cores.

Metrics (Table 1), the tables and the figures are in :mod:`wheelsim.experiments.seed000_metrics`;
the definitions in docs/seed000_experiments.md.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numba import cfunc, njit, prange
from pydantic import Field, model_validator

from ..control.disturbance_rejection import (
    DisturbanceRejectionController,
    compensated_law,
)
from ..control.lqr import lqr_gains
from ..estimation.eso import ExtendedStateObserver, eso_step
from ..estimation.kalman import (
    ConstantVelocityKalmanBlock,
    cv_kalman_predict,
    cv_kalman_update,
)
from ..models.motor import DCMotorParams
from ..models.omni3 import (
    N_DISTURBANCE_PARAMS,
    N_ROBOT_PARAMS,
    REFERENCE_OMNI3,
    REFERENCE_OMNI3_WITH_FRICTION,
    Omni3Disturbance,
    Omni3Params,
    Omni3Plant,
    input_gain,
    omni3_deriv,
)
from ..models.signature import DERIV_SIGNATURE
from ..planning.targets import SEED000_START_POSE, WaypointTarget, ten_targets
from ..scenario.registry import did_you_mean, registry
from ..scenario.schema import CommonConfig, Strict
from ..scenario.tracking import ComponentSpec
from ..sim import Result, SignalSpec, Simulator
from ..sim.integrators import integrate_span

__all__ = [
    "MAX_EVENTS",
    "CHANNELS",
    "DisturbanceEvent",
    "Omni3EventPlant",
    "omni3_event_deriv",
    "NoisyPoseSensor",
    "TargetSensor",
    "TargetReference",
    "ControllerSettings",
    "TrackingSetup",
    "nominal_input_gain",
    "lqr_from_weights",
    "bryson_weights",
    "settings_from_table",
    "build_blocks",
    "simulate_tracking",
    "simulate",
    "simulate_compiled",
    "CompiledRun",
    "tracking_rmse",
    "load_gains_file",
    "write_gains_file",
    "case_inputs",
    "controller_settings",
    "tracking_setup",
    "Omni3MotorSection",
    "Omni3RobotConfig",
    "Config",
    "Loop",
]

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


def _event_deriv_source(t, x, u, p, out):
    """:func:`~wheelsim.models.omni3.omni3_deriv` with force/torque pulses added to its constant disturbance.

    p = [omni3 layout (31) | constant d (3) | number of events | (start, duration, F_X, F_Y, tau_z) x MAX_EVENTS].
    The constant columns 15-17 of the omni3 layout are a scratch area: every call rewrites them with
    constant + the events on at t, then evaluates the unchanged omni3 model.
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
    p[_CONST] = dx
    p[_CONST + 1] = dy
    p[_CONST + 2] = dz
    omni3_deriv(t, x, u, p[:_BASE], out)


@lru_cache(maxsize=None)
def omni3_event_deriv():
    """The compiled kernel of :func:`_event_deriv_source` (a numba cfunc with DERIV_SIGNATURE).

    Compiled on first use, not at import (it calls the omni3 cfunc, so numba cannot cache it on disk).
    """
    return cfunc(DERIV_SIGNATURE)(_event_deriv_source)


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
        self.deriv = omni3_event_deriv() if self.events else omni3_deriv

    def parameter_matrix(self, batch: int) -> np.ndarray:
        base = super().parameter_matrix(batch)
        if not self.events:
            return base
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
class _ChunkedNormal:
    """Standard normals (shape per draw ``shape``) for every run, from its own Generator, drawn
    ``chunk`` samples at a time. Chunk boundaries do not depend on the batch, so run i draws the
    same numbers alone or in any batch."""

    def __init__(self, rngs, shape: tuple[int, ...], chunk: int = 1000) -> None:
        self.rngs = list(rngs)
        self.shape = tuple(shape)
        self.chunk = int(chunk)
        self._buf = None
        self._i = self.chunk

    def next(self) -> np.ndarray:
        if self._i >= self.chunk:
            self._buf = np.stack([g.standard_normal((self.chunk,) + self.shape) for g in self.rngs], axis=1)
            self._i = 0
        out = self._buf[self._i]
        self._i += 1
        return out


class NoisyPoseSensor:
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

    def reset(self, batch: int, rngs) -> dict[str, np.ndarray]:
        self._noise = _ChunkedNormal(rngs, (3,))
        return {self.output: np.zeros((batch, 3))}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {self.output: state[:, 0:3] + self.std * self._noise.next()}


class TargetSensor:
    """Measures the true target position p_T(t) plus N(0, sigma_T^2 I) every ``period``."""

    inputs: tuple[str, ...] = ()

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

    def reset(self, batch: int, rngs) -> dict[str, np.ndarray]:
        self._noise = _ChunkedNormal(rngs, (2,), chunk=250)
        self._batch = batch
        return {self.output: np.zeros((batch, 2))}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {self.output: self.target.position(t)[None, :] + self.std * self._noise.next()}


class TargetReference:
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
            self._kf = ConstantVelocityKalmanBlock(
                measurement, period, acceleration_noise, measurement_std, axes=("x", "y"),
                measurement_period=measurement_period, noise_model=noise_model,
                initial_velocity=0.0, initial_velocity_var=initial_velocity_std**2, output="target_kf", name=name,
            )
            self.inputs = (measurement,)
        else:
            self.inputs = ()
        self.outputs = {
            "reference": SignalSpec((3,), "m, m, rad", CHANNELS),
            "reference_velocity": SignalSpec((3,), "m/s, m/s, rad/s", CHANNELS),
            "reference_acceleration": SignalSpec((3,), "m/s^2, m/s^2, rad/s^2", CHANNELS),
        }

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        self._q = np.zeros((batch, 3))
        self._v = np.zeros((batch, 3))
        self._a = np.zeros((batch, 3))
        self._q[:, 2] = self.heading
        if self.mode == "filtered":
            self._kf.reset(batch)
        return self._outputs()

    def _outputs(self) -> dict[str, np.ndarray]:
        return {"reference": self._q.copy(), "reference_velocity": self._v.copy(), "reference_acceleration": self._a.copy()}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.mode == "filtered":
            out = self._kf.update(t, state, bus)
            self._q[:, 0:2] = out["target_kf_position"]
            self._v[:, 0:2] = out["target_kf_velocity"]
        else:
            self._q[:, 0:2] = self.target.position(t)
            self._v[:, 0:2] = self.target.velocity(t)
            self._a[:, 0:2] = self.target.acceleration(t)
        return self._outputs()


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


def settings_from_table(table, order: int = 2, observer_input: str = "pose", label: str = "") -> ControllerSettings:
    """Per-run observer settings from a (B, 12) table [q_p (3), q_d (3), r (3), omega_0 (3)] (a tuner's population)."""
    table = np.atleast_2d(np.asarray(table, dtype=float))
    if table.shape[1] != 12:
        raise ValueError(f"gain table must have 12 columns [q_p, q_d, r, omega0] x 3 channels, got {table.shape}")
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
                      run_indices: Sequence[int] | None = None, seed: int = 0, batch: int | None = None) -> Result:
    """Run the closed loop for a batch of robots (fields of ``robot`` may be (B,)) and controller gains.

    The batch size is ``len(run_indices)`` (default ``batch`` or the robot's/gains' batch size, else 1).
    The result carries the plant state, every bus signal, and ``target_position``,
    ``target_velocity`` (B, T, 2) (the true target) and ``external_force`` (B, T, 3).
    """
    if run_indices is None:
        sizes = {s for s in (batch, robot.batch_size, _rows(settings.kp), _rows(settings.bandwidth)) if s}
        if len(sizes) > 1:
            raise ValueError(f"batch sizes disagree: {sorted(sizes)}")
        run_indices = list(range(sizes.pop() if sizes else 1))
    run_indices = [int(r) for r in run_indices]
    plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    sim = Simulator(plant, build_blocks(setup, settings), dt=setup.dt, duration=setup.duration,
                    record_period=setup.record_period, divergence_bound=setup.divergence_bound)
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


def simulate(params: Omni3Params, controller_settings_per_run: ControllerSettings, setup: TrackingSetup,
             run_indices: Sequence[int] | None = None, seed: int = 0, cost: str = "target",
             method: str = "compiled") -> np.ndarray:
    """B robots with B gain sets in ONE batched run; returns each run's tracking RMSE [m] (the tuner's cost).

    ``cost``: ``"target"`` (RMSE against the true target) or ``"reference"`` (against q_d).
    ``method``: ``"compiled"`` (default, :func:`simulate_compiled`) or ``"engine"``
    (:func:`simulate_tracking`); both give bitwise the same costs. Build per-run settings from a
    tuner population with :func:`settings_from_table`.
    """
    if method == "compiled":
        result = simulate_compiled(params, controller_settings_per_run, setup, run_indices, seed)
    elif method == "engine":
        result = simulate_tracking(params, controller_settings_per_run, setup, run_indices, seed)
    else:
        raise ValueError(f"method must be 'compiled' or 'engine', got {method!r}")
    return tracking_rmse(result, cost)


# ---------------------------------------------------------------------------------------- compiled loop
@dataclass(frozen=True)
class CompiledRun:
    """What :func:`simulate_compiled` records: time (T,), state (B, T, 9), reference and voltage (B, T, 3)."""

    time: np.ndarray
    state: np.ndarray
    reference: np.ndarray
    voltage: np.ndarray
    target_position: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return getattr(self, name)


def _predraw(rngs, shape: tuple[int, ...], chunk: int, n_draws: int) -> np.ndarray:
    """(B, n_draws, *shape) standard normals drawn exactly as :class:`_ChunkedNormal` draws them."""
    n_chunks = -(-n_draws // chunk)
    out = np.empty((len(rngs), n_chunks * chunk) + tuple(shape))
    for b, g in enumerate(rngs):
        for c in range(n_chunks):
            out[b, c * chunk:(c + 1) * chunk] = g.standard_normal((chunk,) + tuple(shape))
    return np.ascontiguousarray(out[:, :n_draws])


@njit(cache=True, parallel=True)
def _fused_loop(deriv, method, x0, params, n_steps, dt, bound, every,
                pose_every, pose_noise, pose_std, tgt_every, tgt_pos, tgt_noise, tgt_std,
                ctrl_every, ctrl_period, ref_mode, heading, ref_pos, ref_vel, ref_acc,
                kf_every, kf_q, kf_r, kf_p0, kind, phi, gamma, eso_gain, gain, kp, kd, limit,
                lkf_every, lkf_q, lkf_r, lkf_p0, state_rec, ref_rec, volt_rec, fail):
    """The five blocks of :func:`build_blocks` and the RK4 plant for every run, run by run (in parallel).

    Each run repeats exactly the operations of the engine path (same kernels: integrate_span,
    cv_kalman_*, eso_step, compensated_law; same order at a tick), so its numbers are bitwise those
    of :func:`simulate_tracking`. kind: 0 observer on the pose, 1 observer on the error, 2 LKF.
    """
    n_batch = x0.shape[0]
    n_obs = phi.shape[0]
    for b in prange(n_batch):
        x = x0[b:b + 1].copy()
        p = params[b:b + 1].copy()
        fb = fail[b:b + 1]
        rec = state_rec[b:b + 1]
        volt = np.zeros((1, 3))
        cmd = np.zeros((1, 3))
        pose = np.zeros((1, 3))
        tgt = np.zeros((1, 2))
        rq = np.zeros((1, 3))
        rq[0, 2] = heading
        rv = np.zeros((1, 3))
        ra = np.zeros((1, 3))
        kf_s = np.zeros((1, 2, 2))
        kf_c = np.zeros((1, 2, 3))
        kf_g = np.zeros((1, 2, 2))
        for a in range(2):
            kf_c[0, a, 0] = kf_p0[b, a, 0]
            kf_c[0, a, 2] = kf_p0[b, a, 1]
        eso = np.zeros((1, 3, n_obs))
        prev_acc = np.zeros((1, 3))
        lk_s = np.zeros((1, 3, 2))
        lk_c = np.zeros((1, 3, 3))
        lk_g = np.zeros((1, 3, 2))
        for a in range(3):
            lk_c[0, a, 0] = lkf_p0[b, a, 0]
            lk_c[0, a, 2] = lkf_p0[b, a, 1]
        e = np.zeros((1, 3))
        de = np.zeros((1, 3))
        fh = np.zeros((1, 3))
        pose_tick = 0
        tgt_tick = 0
        tick = 0
        k = 0
        while True:
            if k % pose_every == 0:
                for i in range(3):
                    pose[0, i] = x[0, i] + pose_std[i] * pose_noise[b, pose_tick, i]
                pose_tick += 1
            if k % tgt_every == 0:
                for i in range(2):
                    tgt[0, i] = tgt_pos[tgt_tick, i] + tgt_std * tgt_noise[b, tgt_tick, i]
                tgt_tick += 1
            if k % ctrl_every == 0:
                # target filter -> reference
                if ref_mode == 0:
                    if tick == 0:
                        for a in range(2):
                            kf_s[0, a, 0] = tgt[0, a]
                            kf_c[0, a, 0] = kf_r[b, a]
                            kf_c[0, a, 1] = 0.0
                    else:
                        cv_kalman_predict(kf_s, kf_c, ctrl_period, kf_q[b:b + 1])
                        if tick % kf_every == 0:
                            cv_kalman_update(tgt, kf_s, kf_c, kf_r[b:b + 1], kf_g)
                    for a in range(2):
                        rq[0, a] = kf_s[0, a, 0]
                        rv[0, a] = kf_s[0, a, 1]
                else:
                    for a in range(2):
                        rq[0, a] = ref_pos[tick, a]
                        rv[0, a] = ref_vel[tick, a]
                        ra[0, a] = ref_acc[tick, a]
                # observer and controller
                if kind == 2:
                    if tick == 0:
                        for a in range(3):
                            lk_s[0, a, 0] = pose[0, a]
                            lk_c[0, a, 0] = lkf_r[b, a]
                            lk_c[0, a, 1] = 0.0
                    else:
                        cv_kalman_predict(lk_s, lk_c, ctrl_period, lkf_q[b:b + 1])
                        if tick % lkf_every == 0:
                            cv_kalman_update(pose, lk_s, lk_c, lkf_r[b:b + 1], lk_g)
                    for a in range(3):
                        e[0, a] = lk_s[0, a, 0] - rq[0, a]
                        de[0, a] = lk_s[0, a, 1] - rv[0, a]
                        fh[0, a] = 0.0
                else:
                    for a in range(3):
                        e[0, a] = pose[0, a] if kind == 0 else pose[0, a] - rq[0, a]
                    if tick == 0:
                        for a in range(3):
                            eso[0, a, 0] = e[0, a]
                        eso_step(eso, e, volt, prev_acc, gain[b:b + 1], phi, gamma, eso_gain[b:b + 1], False)
                    else:
                        eso_step(eso, e, volt, prev_acc, gain[b:b + 1], phi, gamma, eso_gain[b:b + 1], True)
                    if kind == 1:
                        for a in range(3):
                            prev_acc[0, a] = -ra[0, a]
                    for a in range(3):
                        if kind == 0:
                            e[0, a] = eso[0, a, 0] - rq[0, a]
                            de[0, a] = eso[0, a, 1] - rv[0, a]
                        else:
                            e[0, a] = eso[0, a, 0]
                            de[0, a] = eso[0, a, 1]
                        fh[0, a] = eso[0, a, 2]
                compensated_law(e, de, fh, ra, kp[b:b + 1], kd[b:b + 1], gain[b:b + 1], limit[b:b + 1], cmd, volt)
                tick += 1
            if k % every == 0:
                r = k // every
                for i in range(3):
                    ref_rec[b, r, i] = rq[0, i]
                    volt_rec[b, r, i] = volt[0, i]
            if k >= n_steps:
                break
            integrate_span(deriv, method, x, volt, p, k, 1, dt, bound, rec, every, fb)
            if fb[0] >= 0:
                break
            k += 1


def simulate_compiled(robot: Omni3Params, settings: ControllerSettings, setup: TrackingSetup,
                      run_indices: Sequence[int] | None = None, seed: int = 0) -> CompiledRun:
    """:func:`simulate_tracking` as ONE compiled loop over steps (numba, runs in parallel).

    The blocks are built and reset exactly as for the engine (their gains, noise streams and
    initial states are read from the reset blocks), then :func:`_fused_loop` repeats the engine's
    operations step by step; the recorded state, reference and voltage are bitwise the engine's
    (tests/test_seed000_loop.py). It records only those three signals: use it where only costs are
    needed (a tuner's population), and :func:`simulate_tracking` for figures and metrics.
    """
    from ..errors import SimulationDiverged
    from ..sim import run_generators, steps_of
    from ..sim.integrators import METHODS

    if run_indices is None:
        sizes = {s for s in (robot.batch_size, _rows(settings.kp), _rows(settings.bandwidth)) if s}
        if len(sizes) > 1:
            raise ValueError(f"batch sizes disagree: {sorted(sizes)}")
        run_indices = list(range(sizes.pop() if sizes else 1))
    run_indices = [int(r) for r in run_indices]
    B = len(run_indices)
    plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    blocks = build_blocks(setup, settings)
    dt = setup.dt
    n_steps = steps_of(setup.duration, dt, "duration")
    every = steps_of(setup.record_period, dt, "record_period")
    periods = [steps_of(bl.period, dt, f"{bl.name}.period") for bl in blocks]
    pose_b, tgt_b, ref_b, obs_b, ctl_b = blocks
    if not (periods[2] == periods[3] == periods[4]):
        raise ValueError("the compiled loop runs the target filter, observer and controller at one period")
    for bl in blocks:
        bl.reset(B, run_generators(seed, run_indices, bl.name))
    n_pose = n_steps // periods[0] + 1
    n_tgt = n_steps // periods[1] + 1
    n_ctrl = n_steps // periods[2] + 1
    pose_noise = _predraw(run_generators(seed, run_indices, pose_b.name), (3,), pose_b._noise.chunk, n_pose)
    tgt_noise = _predraw(run_generators(seed, run_indices, tgt_b.name), (2,), tgt_b._noise.chunk, n_tgt)
    tgt_pos = np.ascontiguousarray(setup.target.position(np.arange(n_tgt) * periods[1] * dt))
    tc = np.arange(n_ctrl) * periods[2] * dt
    if setup.reference_mode == "exact":
        ref_pos, ref_vel, ref_acc = (np.ascontiguousarray(f(tc)) for f in (setup.target.position, setup.target.velocity, setup.target.acceleration))
        kf = None
    else:
        ref_pos = ref_vel = ref_acc = np.zeros((1, 2))
        kf = ref_b._kf
    z2 = np.zeros((B, 2, 3))
    kf_q = z2 if kf is None else kf.filter._q
    kf_r = np.zeros((B, 2)) if kf is None else kf.filter._r
    kf_p0 = np.zeros((B, 2, 2)) if kf is None else np.ascontiguousarray(kf.filter.covariance[:, :, [0, 2]])
    kf_every = 1 if kf is None else kf.measurement_every
    if settings.kind == "lkf":
        kind = 2
        lk = obs_b.filter
        lkf_q, lkf_r, lkf_p0, lkf_every = lk._q, lk._r, np.ascontiguousarray(lk.covariance[:, :, [0, 2]]), obs_b.measurement_every
        phi, gamma, eso_gain = np.eye(3), np.zeros(3), np.zeros((B, 3, 3))
        gain = ctl_b._gain
    else:
        kind = 0 if settings.observer_input == "pose" else 1
        lkf_q, lkf_r, lkf_p0, lkf_every = np.zeros((B, 3, 3)), np.zeros((B, 3)), np.zeros((B, 3, 2)), 1
        phi, gamma, eso_gain = obs_b._phi, obs_b._gamma, obs_b._gain
        gain = obs_b._input_gain
        if not np.array_equal(gain, ctl_b._gain):
            raise ValueError("observer and controller must use the same input gain")
    x0 = np.ascontiguousarray(plant.initial_state(B), dtype=float)
    params = np.ascontiguousarray(plant.parameter_matrix(B), dtype=float)
    n_rec = n_steps // every + 1
    state_rec = np.full((B, n_rec, 9), np.nan)
    state_rec[:, 0] = x0
    ref_rec = np.full((B, n_rec, 3), np.nan)
    volt_rec = np.full((B, n_rec, 3), np.nan)
    fail = np.full(B, -1, dtype=np.int64)
    bound = np.full(9, float(setup.divergence_bound)) if np.ndim(setup.divergence_bound) == 0 else None
    if bound is None:
        raise ValueError("the compiled loop takes one divergence bound for all states")
    def w(a):  # contiguous, writable float arrays: one compiled signature for every variant
        return np.require(np.asarray(a, dtype=float), requirements=["C", "W"])

    _fused_loop(plant.deriv, METHODS["rk4"], x0, params, n_steps, dt, bound, every,
                periods[0], pose_noise, w(pose_b.std), periods[1], tgt_pos, tgt_noise, float(tgt_b.std),
                periods[2], float(setup.control_period), 0 if setup.reference_mode == "filtered" else 1,
                float(setup.heading_reference), w(ref_pos), w(ref_vel), w(ref_acc),
                int(kf_every), w(kf_q), w(kf_r), w(kf_p0), kind, w(phi), w(gamma),
                w(eso_gain), w(gain), w(ctl_b._kp), w(ctl_b._kd), w(ctl_b._lim),
                int(lkf_every), w(lkf_q), w(lkf_r), w(lkf_p0), state_rec, ref_rec, volt_rec, fail)
    if (fail >= 0).any():
        failed = np.flatnonzero(fail >= 0)
        b = int(failed[np.argmin(fail[failed])])
        raise SimulationDiverged(time=float(fail[b] * dt), batch_index=b, variable="state", value=float("nan"), bound=float(bound[0]))
    time = np.arange(n_rec) * (every * dt)
    target = setup.target.position(time)
    return CompiledRun(time, state_rec, ref_rec, volt_rec, np.broadcast_to(target, (B,) + target.shape).copy())


# ---------------------------------------------------------------------------------------- schema
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
_ROBOT_PRESETS = {"reference": REFERENCE_OMNI3, "reference_with_friction": REFERENCE_OMNI3_WITH_FRICTION}
_ROBOT_FIELDS = ("mass", "yaw_inertia", "wheel_radius", "contact_radius_inner", "contact_radius_outer",
                 "wheel_viscous_friction", "wheel_coulomb_friction", "coulomb_smoothing")
_MOTOR_FIELDS = ("resistance", "torque_constant", "viscous_friction", "inertia", "gear_ratio", "voltage_limit")


class Omni3MotorSection(Strict):
    """``robot.motor:``: the drive motor, constants at the WHEEL shaft (:class:`DCMotorParams`); null = preset."""

    resistance: float | None = Field(None, gt=0, description="armature resistance R_a [ohm]")
    torque_constant: float | None = Field(None, gt=0, description="K_t = n k_t at the wheel [N m/A]")
    back_emf_constant: float | None = Field(
        None, gt=0, description="K_e = n k_b at the wheel [V s/rad]; null: equal to torque_constant (an SI-ideal motor, "
        "as the preset's), so a perturbed K_t perturbs K_e with it")
    viscous_friction: float | None = Field(None, ge=0, description="B = n^2 b0 [N m s/rad]")
    inertia: float | None = Field(None, gt=0, description="J = n^2 I0 [kg m^2]")
    gear_ratio: float | None = Field(None, gt=0, description="n (informational; the constants are at the wheel)")
    voltage_limit: float | None = Field(None, gt=0, description="V_max [V]")


class Omni3RobotConfig(Strict):
    """``robot: {type: omni3}``: the seed 000 robot; numbers left out come from ``preset``."""

    preset: Literal["reference", "reference_with_friction"] = Field(
        "reference", description="REFERENCE_OMNI3 (an assumed 10 kg robot, docs/omni3_model.md) or the same with wheel friction")
    mass: float | None = Field(None, gt=0, description="m [kg]")
    yaw_inertia: float | None = Field(None, gt=0, description="I_v [kg m^2], rotors excluded")
    wheel_radius: float | None = Field(None, gt=0, description="r [m]")
    contact_radius_inner: float | None = Field(None, gt=0, description="D_in [m] (seed 000 eq. 7)")
    contact_radius_outer: float | None = Field(None, gt=0, description="D_out [m]")
    contact_switching: bool | None = Field(None, description="eq. (7) switching on (null: preset, on)")
    wheel_viscous_friction: float | None = Field(None, ge=0, description="b_w [N m s/rad]")
    wheel_coulomb_friction: float | None = Field(None, ge=0, description="tau_c [N m]")
    coulomb_smoothing: float | None = Field(None, gt=0, description="eps [rad/s]")
    motor: Omni3MotorSection = Field(default_factory=Omni3MotorSection)
    initial_pose: Vec3 = Field(SEED000_START_POSE, description="start pose [m, m, rad]; seed 000: q = [1; 0; pi/2]")

    @model_validator(mode="after")
    def _fill_from_preset(self):
        base = _ROBOT_PRESETS[self.preset]
        for name in _ROBOT_FIELDS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, float(getattr(base, name)))
        if self.contact_switching is None:
            object.__setattr__(self, "contact_switching", bool(base.contact_switching))
        motor = self.motor
        for name in _MOTOR_FIELDS:
            if getattr(motor, name) is None:
                object.__setattr__(motor, name, float(getattr(base.motor, name)))
        return self

    def params(self) -> Omni3Params:
        """The robot as an :class:`Omni3Params` (fields may be per-run arrays after a perturbation)."""
        m = self.motor
        kt = m.torque_constant
        motor = DCMotorParams(resistance=m.resistance, torque_constant=kt,
                              back_emf_constant=kt if m.back_emf_constant is None else m.back_emf_constant,
                              viscous_friction=m.viscous_friction, inertia=m.inertia, gear_ratio=m.gear_ratio,
                              voltage_limit=m.voltage_limit, source=f"config, preset {self.preset}")
        return Omni3Params(**{n: getattr(self, n) for n in _ROBOT_FIELDS}, motor=motor,
                           contact_switching=bool(self.contact_switching), source=f"config, preset {self.preset}")


@registry("robot").register("omni3", Omni3RobotConfig)
def build_omni3(cfg: Omni3RobotConfig) -> Omni3Params:
    """Three-wheel omni robot of seed 000 (Ren & Ma model); used by loop seed000_target_tracking."""
    return cfg.params()


class TargetSection(Strict):
    """``target:``: the ten targets (:func:`wheelsim.planning.targets.ten_targets`)."""

    center: Vec2 = (0.0, 0.0)
    radius: float = Field(1.0, gt=0, description="distance of the even waypoints from the centre [m]")
    zigzag: float = Field(0.2, ge=0, description="odd waypoints sit this much closer to the centre [m]")
    leg_time: float = Field(2.0, gt=0, description="time between consecutive waypoints [s]")
    start_angle: float = Field(0.0, description="polar angle of waypoint 0 [rad]")
    count: int = Field(10, ge=4, description="number of targets (even); seed 000: 10")

    def build(self) -> WaypointTarget:
        return ten_targets(tuple(self.center), self.radius, self.zigzag, self.leg_time, self.start_angle, self.count)


class PoseSensorSection(Strict):
    """``pose_sensor:``: noisy pose measurement."""

    period: float = Field(0.001, gt=0, description="[s]")
    position_std: float = Field(5e-4, ge=0, description="sigma_p on X and Y [m]")
    heading_std: float = Field(1e-3, ge=0, description="sigma_theta [rad]")


class TargetSensorSection(Strict):
    """``target_sensor:``: noisy target position measurement."""

    period: float = Field(0.02, gt=0, description="[s]; 50 Hz")
    position_std: float = Field(0.002, gt=0, description="sigma_T [m]")


class TargetFilterSection(Strict):
    """``target_filter:``: the constant-velocity Kalman filter that makes the reference."""

    acceleration_noise: float = Field(0.1, gt=0, description="sigma_a (continuous: q = sigma_a^2 [m^2/s^3])")
    noise_model: Literal["continuous", "discrete"] = "continuous"
    initial_velocity_std: float = Field(1.0, gt=0, description="prior std of the target velocity [m/s]")


class EventSection(Strict):
    """One force/torque pulse (:class:`DisturbanceEvent`)."""

    start: float = Field(..., ge=0, description="[s]")
    duration: float = Field(..., gt=0, description="[s]")
    force: Vec2 = Field((0.0, 0.0), description="(F_X, F_Y) world frame [N]")
    torque: float = Field(0.0, description="tau_z [N m]")


class DisturbanceSection(Strict):
    """``disturbance:``: external force/torque, world frame (Omni3Disturbance + events)."""

    constant: Vec3 = (0.0, 0.0, 0.0)
    sine_amplitude: Vec3 = (0.0, 0.0, 0.0)
    sine_frequency: Vec3 = Field((0.0, 0.0, 0.0), description="[Hz]")
    sine_phase: Vec3 = (0.0, 0.0, 0.0)
    events: list[EventSection] = Field(default_factory=list)

    def build(self) -> tuple[Omni3Disturbance, tuple[DisturbanceEvent, ...]]:
        dist = Omni3Disturbance(constant=self.constant, sine_amplitude=self.sine_amplitude,
                                sine_frequency=self.sine_frequency, sine_phase=self.sine_phase)
        return dist, tuple(DisturbanceEvent(e.start, e.duration, tuple(e.force), e.torque) for e in self.events)


class LQRSection(Strict):
    """``lqr:``: the weights of the per-channel double-integrator LQR (seed 000 eqs. 23-24)."""

    method: Literal["weights", "bryson"] = "weights"
    q_p: Vec3 | None = Field(None, description="position weights (x, y, theta)")
    q_d: Vec3 | None = Field(None, description="velocity weights")
    r: Vec3 | None = Field(None, description="input (acceleration) weights")
    max_error: Vec3 | None = Field(None, description="Bryson: largest acceptable error [m, m, rad]")
    max_rate: Vec3 | None = Field(None, description="Bryson: largest acceptable error rate [m/s, m/s, rad/s]")
    max_acceleration: Vec3 | None = Field(None, description="Bryson: largest acceptable v = e'' [m/s^2, m/s^2, rad/s^2]")

    @model_validator(mode="after")
    def _check(self):
        direct = (self.q_p, self.q_d, self.r)
        bryson = (self.max_error, self.max_rate, self.max_acceleration)
        if self.method == "weights":
            if any(v is None for v in direct) or any(v is not None for v in bryson):
                raise ValueError("method: weights takes q_p, q_d and r (and no Bryson maxima)")
            if min(self.q_p) <= 0 or min(self.r) <= 0 or min(self.q_d) < 0:
                raise ValueError("need q_p > 0, q_d >= 0, r > 0")
        else:
            if any(v is None for v in bryson) or any(v is not None for v in direct):
                raise ValueError("method: bryson takes max_error, max_rate and max_acceleration (and no weights)")
            if min(min(v) for v in bryson) <= 0:
                raise ValueError("Bryson maxima must be positive")
        return self

    def weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.method == "weights":
            return np.asarray(self.q_p, float), np.asarray(self.q_d, float), np.asarray(self.r, float)
        return bryson_weights(self.max_error, self.max_rate, self.max_acceleration)


class ObserverSection(Strict):
    """``observer:``: the ESO/GPI (seed 000 eqs. 27-31)."""

    order: int = Field(..., ge=1, le=6, description="p: 1 LESO, 2 GPI (proposed)")
    bandwidth: Vec3 | None = Field(None, description="omega_0 per channel [rad/s]")
    bandwidth_factor: float | None = Field(None, gt=0, description="omega_0 = factor * sqrt(K_p) per channel (the 3-5x rule)")
    input: Literal["pose", "error"] = Field("pose", description="what the observer watches: q (default) or e = q - q_d (eq. 28)")

    @model_validator(mode="after")
    def _check(self):
        if (self.bandwidth is None) == (self.bandwidth_factor is None):
            raise ValueError("give exactly one of bandwidth and bandwidth_factor")
        if self.bandwidth is not None and min(self.bandwidth) <= 0:
            raise ValueError("observer bandwidths must be positive")
        return self


class KalmanSection(Strict):
    """``kalman:``: the LKF baseline's constant-velocity filter on the measured pose."""

    acceleration_noise: Vec3 = Field(..., description="sigma_a per channel (discrete model: std of the acceleration)")
    noise_model: Literal["continuous", "discrete"] = "discrete"
    measurement_std: Vec3 | None = Field(None, description="sigma_z per channel; null: the pose sensor's stds")


class ControllerSection(Strict):
    """One controller variant under ``controllers:``."""

    kind: Literal["observer", "lkf"]
    lqr: LQRSection
    observer: ObserverSection | None = None
    kalman: KalmanSection | None = None
    gains_file: str | None = Field(
        None, description="YAML with q_p, q_d, r, omega0 per channel (e.g. written by the bat tuning); overrides lqr "
        "and observer.bandwidth. Relative paths are relative to this config file's folder")
    note: str = ""

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "observer" and (self.observer is None or self.kalman is not None):
            raise ValueError("kind: observer needs an observer section (and no kalman section)")
        if self.kind == "lkf" and (self.kalman is None or self.observer is not None or self.gains_file is not None):
            raise ValueError("kind: lkf needs a kalman section (and no observer section or gains_file)")
        return self


class CaseSection(Strict):
    """One case under ``cases:``: a controller and which uncertainties are on."""

    controller: str = Field(..., description="a key of controllers:")
    parametric_uncertainty: bool = Field(True, description="use the monte_carlo-perturbed robot (else the nominal one)")
    sensor_noise: bool = Field(True, description="noise on the pose and target sensors")
    disturbance: bool = Field(True, description="the disturbance section (constant, sine, events) is applied")
    contact_switching: bool | None = Field(None, description="override the robot's eq. (7) switching (null: the robot's)")
    reference: Literal["filtered", "exact"] = "filtered"
    duration: float | None = Field(None, gt=0, description="overrides sim.duration [s]")


class DetectionSection(Strict):
    """``detection:``: thresholds for detecting the disturbance events from the observer's estimate."""

    force_threshold: float = Field(5.0, gt=0, description="|d^_xy| threshold [N]")
    torque_threshold: float = Field(0.25, gt=0, description="|d^_theta| threshold [N m]")
    margin: float = Field(0.15, ge=0, description="samples this long after an event edge are not scored [s]")
    window: float = Field(0.1, ge=0, description="causal averaging window of the estimate before thresholding [s]; 0: none")


class MetricsSection(Strict):
    """``metrics:``: the accuracy threshold."""

    accuracy_threshold: float = Field(0.005, gt=0, description="|e| at or below this counts as accurate [m]")


class FiguresSection(Strict):
    """``figures:``: which cases get their own xy / error / disturbance figures (the comparison figure is always drawn)."""

    cases: list[str] | None = Field(None, description="case names; null: every case")


class RatioSection(Strict):
    """One per-run ratio metric ``<numerator>_over_<denominator>.<metric>_ratio``."""

    numerator: str
    denominator: str
    metric: str = "tracking_rmse"


class Config(CommonConfig):
    """Schema of a ``loop: seed000_target_tracking`` scenario."""

    robot: ComponentSpec = Field(default_factory=lambda: ComponentSpec(type="omni3"))
    heading_reference: float | None = Field(None, description="theta_d [rad]; null: the start heading")
    control_period: float = Field(0.001, gt=0, description="observer, controller and target-filter period [s]")
    target: TargetSection = Field(default_factory=TargetSection)
    pose_sensor: PoseSensorSection = Field(default_factory=PoseSensorSection)
    target_sensor: TargetSensorSection = Field(default_factory=TargetSensorSection)
    target_filter: TargetFilterSection = Field(default_factory=TargetFilterSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    controllers: dict[str, ControllerSection] = Field(..., min_length=1)
    cases: dict[str, CaseSection] = Field(..., min_length=1)
    detection: DetectionSection = Field(default_factory=DetectionSection)
    metrics: MetricsSection = Field(default_factory=MetricsSection)
    ratios: list[RatioSection] = Field(default_factory=list)
    figures: FiguresSection = Field(default_factory=FiguresSection)


# ---------------------------------------------------------------------------------------- config -> library
GAINS_KEYS = ("q_p", "q_d", "r", "omega0")


def load_gains_file(path: str | Path) -> dict[str, np.ndarray]:
    """Read a gains YAML: ``{q_p: [x, y, theta], q_d: [...], r: [...], omega0: [...]}`` or, per channel,
    ``{x: {q_p, q_d, r, omega0}, y: {...}, theta: {...}}``. Returns each key as a (3,) array.

    Raises ConfigError (naming the file and key) on a missing file, an unknown key or a bad value.
    """
    import yaml

    from ..errors import ConfigError

    path = Path(path)
    if not path.is_file():
        raise ConfigError("gains_file does not exist", file=str(path))
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ConfigError("a gains file holds a mapping", file=str(path))
    if set(data) <= set(CHANNELS) and data:
        if set(data) != set(CHANNELS):
            raise ConfigError(f"per-channel gains need all of {', '.join(CHANNELS)}", file=str(path))
        for ch in CHANNELS:
            if not isinstance(data[ch], dict) or set(data[ch]) != set(GAINS_KEYS):
                raise ConfigError(f"channel {ch!r} needs exactly {', '.join(GAINS_KEYS)}", file=str(path), key_path=(ch,))
        table = {k: [data[ch][k] for ch in CHANNELS] for k in GAINS_KEYS}
    else:
        unknown = set(data) - set(GAINS_KEYS)
        missing = set(GAINS_KEYS) - set(data)
        if unknown or missing:
            raise ConfigError(f"a gains file needs exactly {', '.join(GAINS_KEYS)} (unknown: {sorted(unknown)}, missing: {sorted(missing)})",
                              file=str(path))
        table = {k: data[k] for k in GAINS_KEYS}
    out = {}
    for k, v in table.items():
        arr = np.asarray(v, dtype=float) if not isinstance(v, str) else np.array([np.nan])
        if arr.shape != (3,) or not np.all(np.isfinite(arr)) or (k != "q_d" and np.any(arr <= 0)) or np.any(arr < 0):
            raise ConfigError(f"{k} must be three positive numbers (q_d may be 0)", file=str(path), key_path=(k,))
        out[k] = arr
    return out


def write_gains_file(path: str | Path, q_p, q_d, r, omega0, comment: str = "") -> Path:
    """Write {q_p, q_d, r, omega0} (each 3 values: x, y, theta) in the format :func:`load_gains_file` reads."""
    import yaml

    path = Path(path)
    data = {k: [float(v) for v in np.broadcast_to(np.asarray(val, dtype=float), (3,))]
            for k, val in zip(GAINS_KEYS, (q_p, q_d, r, omega0))}
    text = "".join(f"# {line}\n" for line in comment.splitlines()) + yaml.safe_dump(data, sort_keys=False)
    path.write_text(text)
    load_gains_file(path)  # validates what was written
    return path


def _resolve_gains_path(name: str, config_file: str | None) -> Path:
    p = Path(name)
    if not p.is_absolute() and config_file is not None:
        p = Path(config_file).resolve().parent / p
    return p


def controller_settings(spec: ControllerSection, cfg: Config, config_file: str | None = None, label: str = "") -> ControllerSettings:
    """:class:`ControllerSettings` of one ``controllers:`` entry (LQR via python-control)."""
    if spec.gains_file is not None:
        gains = load_gains_file(_resolve_gains_path(spec.gains_file, config_file))
        q_p, q_d, r = gains["q_p"], gains["q_d"], gains["r"]
    else:
        q_p, q_d, r = spec.lqr.weights()
    kp, kd = lqr_from_weights(q_p, q_d, r)
    if spec.kind == "observer":
        obs = spec.observer
        if spec.gains_file is not None:
            bandwidth = gains["omega0"]
        elif obs.bandwidth is not None:
            bandwidth = np.asarray(obs.bandwidth, float)
        else:
            bandwidth = obs.bandwidth_factor * np.sqrt(kp)
        return ControllerSettings("observer", kp, kd, order=obs.order, bandwidth=bandwidth, observer_input=obs.input, label=label)
    k = spec.kalman
    ps = cfg.pose_sensor
    std = k.measurement_std if k.measurement_std is not None else (ps.position_std, ps.position_std, ps.heading_std)
    return ControllerSettings("lkf", kp, kd, acceleration_noise=np.asarray(k.acceleration_noise, float),
                              measurement_std=np.asarray(std, float), noise_model=k.noise_model, label=label)


def tracking_setup(cfg: Config, case: CaseSection, nominal: Omni3Params, initial_pose) -> TrackingSetup:
    """The :class:`TrackingSetup` of one case."""
    noise = case.sensor_noise
    dist, events = cfg.disturbance.build() if case.disturbance else (None, ())
    heading = float(initial_pose[2]) if cfg.heading_reference is None else float(cfg.heading_reference)
    return TrackingSetup(
        target=cfg.target.build(), nominal=nominal, dt=cfg.sim.dt, duration=case.duration or cfg.sim.duration,
        record_period=cfg.sim.record_period or cfg.sim.dt, control_period=cfg.control_period,
        pose_period=cfg.pose_sensor.period,
        pose_position_std=cfg.pose_sensor.position_std if noise else 0.0,
        pose_heading_std=cfg.pose_sensor.heading_std if noise else 0.0,
        target_period=cfg.target_sensor.period,
        target_std=cfg.target_sensor.position_std if noise else 0.0,
        target_filter_std=cfg.target_sensor.position_std,
        target_acceleration_noise=cfg.target_filter.acceleration_noise,
        target_noise_model=cfg.target_filter.noise_model,
        target_initial_velocity_std=cfg.target_filter.initial_velocity_std,
        reference_mode=case.reference, heading_reference=heading, initial_pose=tuple(initial_pose),
        disturbance=dist, events=events, divergence_bound=cfg.sim.divergence_bound,
    )


def case_inputs(scenario, case: str, run_indices: Sequence[int] | None = None):
    """(robot, setup, settings) of one case of a loaded scenario, for :func:`simulate` (e.g. a tuner).

    ``robot`` carries the Monte Carlo perturbation of ``run_indices`` when the case has parametric
    uncertainty (the same draws the scenario run uses), else the nominal robot.
    """
    from ..scenario.runner import perturbed_components

    cfg: Config = scenario.config
    c = cfg.cases[case]
    nominal_cfg = scenario.components[("robot",)]
    nominal = nominal_cfg.params()
    n_runs = cfg.monte_carlo.runs if cfg.monte_carlo is not None else 1
    runs = list(range(n_runs)) if run_indices is None else [int(r) for r in run_indices]
    robot = perturbed_components(scenario, runs)[("robot",)].params() if c.parametric_uncertainty else nominal
    if c.contact_switching is not None:
        robot = dataclasses.replace(robot, contact_switching=c.contact_switching)
    setup = tracking_setup(cfg, c, nominal, nominal_cfg.initial_pose)
    settings = controller_settings(cfg.controllers[c.controller], cfg, scenario.file, c.controller)
    return robot, setup, settings


#: Bus signals the loop does not keep in its results (simulate_tracking has them): the observer's full
#: extended state (its first three components are kept as eso_error, eso_error_rate, eso_disturbance),
#: the unsaturated command, the LKF's position std and the target's velocity.
_DROPPED_SIGNALS = ("eso_state", "voltage_command", "lkf_position_std", "target_velocity")


# ---------------------------------------------------------------------------------------- loop
class Loop:
    """Target tracking by the seed 000 omni robot: every case one batch (Figs. 1-6, Tables 1-2)."""

    perturbable: tuple[str, ...] = ("robot",)

    def __init__(self) -> None:
        from .seed000_metrics import METRIC_UNITS

        self.metric_units = {**METRIC_UNITS, "tracking_rmse_ratio": "1", "reference_rmse_ratio": "1",
                             "tracking_max_error_ratio": "1", "mse_ratio": "1"}

    def component_specs(self, cfg: Config) -> dict:
        return {("robot",): ("robot", cfg.robot)}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        from ..sim import steps_of

        problems: list[tuple[tuple, str]] = []
        if cfg.robot.type != "omni3":
            problems.append((("robot", "type"), f"this loop simulates the omni3 robot, not {cfg.robot.type!r}"))
            return problems
        dt = cfg.sim.dt
        for path, value in ((("control_period",), cfg.control_period), (("pose_sensor", "period"), cfg.pose_sensor.period),
                            (("target_sensor", "period"), cfg.target_sensor.period)):
            try:
                steps_of(value, dt, ".".join(path))
            except ValueError as exc:
                problems.append((path, str(exc)))
        if not problems:
            for path, value in ((("target_sensor", "period"), cfg.target_sensor.period), (("pose_sensor", "period"), cfg.pose_sensor.period)):
                if abs(round(value / cfg.control_period) * cfg.control_period - value) > 1e-9 * value or value < cfg.control_period:
                    problems.append((path, f"must be a whole multiple of control_period = {cfg.control_period} s"))
        if len(cfg.disturbance.events) > MAX_EVENTS:
            problems.append((("disturbance", "events"), f"at most {MAX_EVENTS} events"))
        for name, case in cfg.cases.items():
            if case.controller not in cfg.controllers:
                hint = did_you_mean(case.controller, cfg.controllers)
                message = f"no controller {case.controller!r}{hint}; controllers: {', '.join(cfg.controllers)}"
                problems.append((("cases", name, "controller"), message))
        for i, case in enumerate(cfg.figures.cases or []):
            if case not in cfg.cases:
                problems.append((("figures", "cases", i), f"no case {case!r}{did_you_mean(case, cfg.cases)}; cases: {', '.join(cfg.cases)}"))
        for i, ratio in enumerate(cfg.ratios):
            for key in ("numerator", "denominator"):
                if getattr(ratio, key) not in cfg.cases:
                    problems.append((("ratios", i, key), f"no case {getattr(ratio, key)!r}; cases: {', '.join(cfg.cases)}"))
            if ratio.metric not in ("tracking_rmse", "reference_rmse", "tracking_max_error", "mse"):
                problems.append((("ratios", i, "metric"), "ratio metric must be tracking_rmse, reference_rmse, tracking_max_error or mse"))
        return problems

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        """Every case as one batch; the perturbed robot is shared by all cases with parametric uncertainty."""
        from .seed000_metrics import tracking_metrics

        cfg: Config = scenario.config
        nominal_cfg: Omni3RobotConfig = scenario.components[("robot",)]
        nominal = nominal_cfg.params()
        perturbed = comps[("robot",)].params()
        results, metrics = {}, {}
        settings_cache: dict[str, ControllerSettings] = {}
        for name, case in cfg.cases.items():
            if case.controller not in settings_cache:
                settings_cache[case.controller] = controller_settings(cfg.controllers[case.controller], cfg, scenario.file, case.controller)
            settings = settings_cache[case.controller]
            robot = perturbed if case.parametric_uncertainty else nominal
            if case.contact_switching is not None:
                robot = dataclasses.replace(robot, contact_switching=case.contact_switching)
            setup = tracking_setup(cfg, case, nominal, nominal_cfg.initial_pose)
            result = simulate_tracking(robot, settings, setup, run_indices, seed)
            result.meta.update(case=name, controller_name=case.controller, kp=np.asarray(settings.kp).tolist(),
                               kd=np.asarray(settings.kd).tolist(),
                               bandwidth=None if settings.bandwidth is None else np.asarray(settings.bandwidth).tolist(),
                               events=[dataclasses.asdict(e) for e in setup.events])
            plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
            gain = nominal_input_gain(nominal, setup.heading_reference)
            values = tracking_metrics(result, plant, robot, nominal, gain, accuracy_threshold=cfg.metrics.accuracy_threshold,
                                      force_threshold=cfg.detection.force_threshold, torque_threshold=cfg.detection.torque_threshold,
                                      detection_margin=cfg.detection.margin, detection_window=cfg.detection.window)
            for bulky in _DROPPED_SIGNALS:  # redundant for the figures and metrics; keeps the run folder small
                result.signals.pop(bulky, None)
                result.units.pop(bulky, None)
                result.labels.pop(bulky, None)
            results[name] = result
            for metric, v in values.items():
                metrics[f"{name}.{metric}"] = v
        for ratio in cfg.ratios:
            key = f"{ratio.numerator}_over_{ratio.denominator}.{ratio.metric}_ratio"
            metrics[key] = metrics[f"{ratio.numerator}.{ratio.metric}"] / metrics[f"{ratio.denominator}.{ratio.metric}"]
        return results, metrics

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:
        from .seed000_metrics import comparison_table

        return [comparison_table(outcome)]

    def figures(self, outcome, folder: Path) -> list[Path]:
        from .seed000_metrics import case_figures, comparison_figure

        files = []
        wanted = outcome.scenario.config.figures.cases
        for case, result in outcome.results.items():
            if wanted is None or case in wanted:
                files += case_figures(result, case, folder)
        if len(outcome.results) > 1:
            files.append(comparison_figure(outcome, folder))
        return files
