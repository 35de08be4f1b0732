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

from ..models.differential import body_velocity
from ..sim.protocols import SignalSpec

__all__ = ["Odometry", "PoseSensor"]


class Odometry:
    """Odometry block writing the pose estimate [x, y, theta].

    Parameters
    ----------
    wheel_radius, track
        Nominal geometry the robot's firmware uses [m].
    period
        Sample period [s]; the measured speeds are taken as constant over it.
    initial_pose
        Pose the estimate starts from.
    """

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
        self.outputs = {output: SignalSpec((3,), "m, m, rad", ("x", "y", "theta"))}

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        self._pose = np.array(np.broadcast_to(self.initial_pose, (batch, 3)), dtype=float)
        return {self.output: self._pose.copy()}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        w = bus[self.measurement]
        v, omega = body_velocity(w[:, 0], w[:, 1], self.wheel_radius, self.wheel_radius, self.track)
        dtheta = omega * self.period
        heading = self._pose[:, 2] + 0.5 * dtheta
        self._pose[:, 0] += v * self.period * np.cos(heading)
        self._pose[:, 1] += v * self.period * np.sin(heading)
        self._pose[:, 2] += dtheta
        return {self.output: self._pose.copy()}


class PoseSensor:
    """Ideal pose measurement: copies the plant's true [x, y, theta] to the bus."""

    inputs = ("state",)

    def __init__(self, period: float, output: str = "pose_estimate", name: str = "pose_sensor", pose_states=(0, 1, 2)):
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.pose_states = list(pose_states)
        self.outputs = {output: SignalSpec((3,), "m, m, rad", ("x", "y", "theta"))}

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        self._batch = batch
        return {self.output: np.zeros((batch, 3))}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {self.output: state[:, self.pose_states].copy()}
