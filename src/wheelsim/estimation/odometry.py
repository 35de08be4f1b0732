"""Dead-reckoning odometry from measured wheel speeds (seed 001 Fig. 5, blocks 5-8).

Each sample T_s: wheel speeds -> (v, Omega) by eq. (18) with the nominal radius and track; the
heading integrates Omega; the position integrates v along the heading taken at mid-step,

    theta[n+1] = theta[n] + Omega T_s,
    p[n+1]     = p[n] + v T_s [cos, sin](theta[n] + Omega T_s / 2),

which is exact for a constant-curvature arc to second order in Omega T_s.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numba import njit

from ..models.differential import body_velocity_run
from ..models._params import as_batch
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["Odometry", "PoseSensor", "odometry_kernel", "pose_sensor_kernel"]



@njit(cache=True, inline="always")
def odometry_kernel(tick, t, state, params, noise, table, wheel_speed, pose):
    """Kernel of :class:`Odometry` for one run (contract: :mod:`wheelsim.sim.protocols`).

    (v, Omega) from the measured wheel speeds by seed 001 eq. (18), then the module docstring's
    midpoint update. params = [wheel radius, track, T_s]; state = [x, y, theta] (the estimate).
    """
    radius, track, period = params[0], params[1], params[2]
    v, omega = body_velocity_run(wheel_speed[0], wheel_speed[1], radius, radius, track)
    dtheta = omega * period
    heading = state[2] + 0.5 * dtheta
    state[0] += v * period * np.cos(heading)
    state[1] += v * period * np.sin(heading)
    state[2] += dtheta
    for i in range(3):
        pose[i] = state[i]


class Odometry(KernelBlockMixin):
    """Odometry block writing the pose estimate [x, y, theta].

    Parameters
    ----------
    wheel_radius, track
        Nominal geometry the robot's firmware uses [m]; scalars or one per run (B,).
    period
        Sample period [s]; the measured speeds are taken as constant over it.
    initial_pose
        Pose the estimate starts from, (3,) or one per run (B, 3).

    In a loop it runs its kernel, :func:`odometry_kernel`.
    """

    kernel = staticmethod(odometry_kernel)

    def __init__(
        self,
        wheel_radius: float,
        track: float,
        period: float,
        initial_pose=(0.0, 0.0, 0.0),
        measurement: str = "wheel_speed_measured",
        output: str = "pose_estimate",
        name: str = "odometry",
    ) -> None:
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.wheel_radius, self.track = wheel_radius, track
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.measurement, self.output = measurement, output
        self.inputs = (measurement,)
        self.input_shapes = {measurement: (2,)}  # [w_R, w_L]
        self.outputs = {output: SignalSpec((3,), "m, m, rad", ("x", "y", "theta"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        """The initial pose of ``batch`` runs and their geometry; the layout of :func:`odometry_kernel`."""
        pose = np.broadcast_to(self.initial_pose, (batch, 3)).astype(float, order="C")
        params = np.column_stack([as_batch(self.wheel_radius, batch, "wheel_radius"), as_batch(self.track, batch, "track"),
                                  np.full(batch, self.period)])
        return KernelSetup(pose, params, {self.output: pose.copy()})


@njit(cache=True, inline="always")
def pose_sensor_kernel(tick, t, state, params, noise, table, x, pose):
    """Kernel of :class:`PoseSensor` for one run: pose = x[i] for the 3 indices in ``params``."""
    for i in range(3):
        pose[i] = x[int(params[i])]


class PoseSensor(KernelBlockMixin):
    """Ideal pose measurement: copies the plant's true [x, y, theta] to the bus.

    In a loop it runs its kernel, :func:`pose_sensor_kernel`.
    """

    kernel = staticmethod(pose_sensor_kernel)
    inputs = ("state",)

    def __init__(self, period: float, output: str = "pose_estimate", name: str = "pose_sensor", pose_states=(0, 1, 2)):
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.pose_states = list(pose_states)
        if len(self.pose_states) != 3:
            raise ValueError(f"pose_states names the 3 states x, y, theta; got {pose_states!r}")
        self.outputs = {output: SignalSpec((3,), "m, m, rad", ("x", "y", "theta"))}
        self.input_shapes = {"state": (max(self.pose_states) + 1,)}  # the plant has at least these states

    def kernel_setup(self, batch: int) -> KernelSetup:
        """No state; the state indices as the parameter row; zeros held before the first sample."""
        params = np.tile(np.asarray(self.pose_states, dtype=float), (batch, 1))
        return KernelSetup(np.zeros((batch, 0)), params, {self.output: np.zeros((batch, 3))})

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The kernel over the batch; without a :meth:`reset` (a stateless block) the batch is the state's."""
        if getattr(self, "_kbatch", None) != np.shape(state)[0]:
            self.reset(np.shape(state)[0])
        return KernelBlockMixin.update(self, t, state, bus)
