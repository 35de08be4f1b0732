"""Pose sensors of seed 000: the robot's pose and a moving target's position, with Gaussian noise.

Both are kernel blocks (:mod:`wheelsim.sim.protocols`): the noise is drawn per run from the run's
own stream (component = the block's name), ``noise_size`` standard normals per tick, so a run's
measurements do not depend on its batch. Seed 000 sec. 4 measures the pose with noise of
std sigma_p (position) and sigma_theta (heading), and the target's position with std sigma_T.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..planning.targets import WaypointTarget
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["NoisyPoseSensor", "TargetSensor", "noisy_pose_kernel", "target_sensor_kernel", "POSE_CHANNELS"]

#: Labels of a planar pose.
POSE_CHANNELS = ("x", "y", "theta")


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
        self.outputs = {output: SignalSpec((3,), "m, m, rad", POSE_CHANNELS)}
        #: the plant state must have at least [X, Y, theta] (checked when the loop is built)
        self.input_shapes = {"state": (3,)}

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
