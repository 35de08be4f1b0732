"""Kinematic trajectory controllers for differential-drive robots.

Martins tanh controller, seed 001 eq. (20) (Martins, Celeste, Carelli, Sarcinelli-Filho &
Bastos-Filho, 2008). The controlled point h is at distance a ahead of the axle centre,
h = (x + a cos theta, y + a sin theta), with kinematics h' = A(theta) [v, Omega] (eq. 19). The law

    [v_ref  ]   [ cos theta        sin theta      ] [x_d' + l_x tanh(k_x x~ / l_x)]
    [Omega_ref] = [-sin theta / a   cos theta / a ] [y_d' + l_y tanh(k_y y~ / l_y)],   h~ = h_d - h,

inverts eq. (19), so with velocities followed exactly the error obeys
h~' = -L tanh(K L^-1 h~), L = diag(l_x, l_y), K = diag(k_x, k_y): each component decays
monotonically, at most at speed l (REFERENCES.md).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numba import njit

from ..models.differential import wheel_speeds
from ..planning.paths import Path
from ..sim.protocols import SignalSpec

__all__ = ["martins_tanh", "MartinsTanhController", "WheelSpeedReference"]


@njit(cache=True)
def martins_tanh(pose, h_ref, v_ref_d, handle, kx, ky, lx, ly, out):
    """Seed 001 eq. (20) for every run: pose (B, 3), h_ref and its velocity (2,), out (B, 2)."""
    for b in range(pose.shape[0]):
        c = np.cos(pose[b, 2])
        s = np.sin(pose[b, 2])
        hx = pose[b, 0] + handle[b] * c
        hy = pose[b, 1] + handle[b] * s
        ux = v_ref_d[0] + lx[b] * np.tanh(kx[b] * (h_ref[0] - hx) / lx[b])
        uy = v_ref_d[1] + ly[b] * np.tanh(ky[b] * (h_ref[1] - hy) / ly[b])
        out[b, 0] = c * ux + s * uy
        out[b, 1] = (-s * ux + c * uy) / handle[b]


class MartinsTanhController:
    """Block running seed 001 eq. (20) against a reference path.

    Parameters
    ----------
    path
        Reference for the point h (analytic position and velocity).
    handle_distance
        a [m], distance of h ahead of the axle; non-zero.
    gains
        (k_x, k_y) [1/s].
    saturation
        (l_x, l_y) [m/s].
    period
        Sample period [s].
    pose
        Bus signal with the pose estimate [x, y, theta] the controller uses.
    output
        Bus signal for [v_ref, Omega_ref].
    """

    def __init__(
        self,
        path: Path,
        handle_distance: float,
        gains=(1.0, 1.0),
        saturation=(0.2, 0.2),
        period: float = 0.05,
        pose: str = "pose_estimate",
        output: str = "velocity_command",
        name: str = "trajectory_controller",
    ) -> None:
        if np.any(np.asarray(handle_distance) == 0):
            raise ValueError("handle_distance a must be non-zero: eq. (19) is singular at a = 0")
        if np.any(np.asarray(saturation) <= 0) or np.any(np.asarray(gains) <= 0):
            raise ValueError("gains k and saturations l must be positive")
        self.name = name
        self.path = path
        self.period = float(period)
        self.latency = 0.0
        self.handle_distance = handle_distance
        self.gains = gains
        self.saturation = saturation
        self.pose, self.output = pose, output
        self.inputs = (pose,)
        self.outputs = {
            output: SignalSpec((2,), "m/s, rad/s", ("v", "omega")),
            "handle_reference": SignalSpec((2,), "m", ("x", "y")),
        }

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        def per_run(v):
            return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), (batch,)))

        self._a = per_run(self.handle_distance)
        gains = np.broadcast_to(np.asarray(self.gains, dtype=float), (2,))
        sat = np.broadcast_to(np.asarray(self.saturation, dtype=float), (2,))
        self._kx, self._ky = per_run(gains[0]), per_run(gains[1])
        self._lx, self._ly = per_run(sat[0]), per_run(sat[1])
        self._out = np.zeros((batch, 2))
        h0 = np.broadcast_to(self.path.position(0.0), (batch, 2)).copy()
        return {self.output: self._out.copy(), "handle_reference": h0}

    def command(self, t: float, pose: np.ndarray) -> np.ndarray:
        """[v_ref, Omega_ref] (B, 2) for pose estimates (B, 3) at time t."""
        return self._command(pose, *self.path.sample(t))

    def _command(self, pose: np.ndarray, h_ref: np.ndarray, h_dot: np.ndarray) -> np.ndarray:
        martins_tanh(
            np.ascontiguousarray(pose, dtype=float),
            np.ascontiguousarray(h_ref, dtype=float),
            np.ascontiguousarray(h_dot, dtype=float),
            self._a, self._kx, self._ky, self._lx, self._ly, self._out,
        )
        return self._out.copy()

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        h_ref, h_dot = self.path.sample(t)
        cmd = self._command(bus[self.pose], h_ref, h_dot)
        return {self.output: cmd, "handle_reference": np.broadcast_to(h_ref, cmd.shape).copy()}


class WheelSpeedReference:
    """Body velocity command -> wheel speed references, inverse of seed 001 eq. (18) (Fig. 5, block 3).

    Uses the controller's nominal wheel radius and track (not the plant's true, possibly perturbed,
    values).
    """

    def __init__(
        self,
        wheel_radius: float,
        track: float,
        period: float,
        command: str = "velocity_command",
        output: str = "wheel_speed_reference",
        name: str = "wheel_reference",
    ) -> None:
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.wheel_radius, self.track = wheel_radius, track
        self.command, self.output = command, output
        self.inputs = (command,)
        self.outputs = {output: SignalSpec((2,), "rad/s", ("right", "left"))}

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        return {self.output: np.zeros((batch, 2))}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        cmd = bus[self.command]
        w_r, w_l = wheel_speeds(cmd[:, 0], cmd[:, 1], self.wheel_radius, self.wheel_radius, self.track)
        return {self.output: np.column_stack([w_r, w_l])}
