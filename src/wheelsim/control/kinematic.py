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

from ..models.differential import wheel_speeds_run
from ..models._params import as_batch
from ..planning.paths import Path
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = [
    "martins_tanh",
    "martins_tanh_run",
    "martins_tanh_kernel",
    "wheel_speed_reference_kernel",
    "MartinsTanhController",
    "WheelSpeedReference",
]



def _pair(value, what: str) -> np.ndarray:
    """(k_x, k_y) or (l_x, l_y): a scalar for both, or two entries, each a scalar or (B,)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(2, float(arr))
    if arr.shape[0] != 2:
        raise ValueError(f"{what} has shape {arr.shape}; expected a scalar or two entries (x, y)")
    return arr


@njit(cache=True, inline="always")
def martins_tanh_run(pose, x_d, y_d, vx_d, vy_d, handle, kx, ky, lx, ly, out):
    """Seed 001 eq. (20) for ONE run: pose (3,), reference h_d = (x_d, y_d) and its velocity
    (vx_d, vy_d), out (2,) = [v_ref, Omega_ref]. The batched :func:`martins_tanh` and the block's
    :func:`martins_tanh_kernel` call this, so they evaluate the same expressions."""
    c = np.cos(pose[2])
    s = np.sin(pose[2])
    hx = pose[0] + handle * c
    hy = pose[1] + handle * s
    ux = vx_d + lx * np.tanh(kx * (x_d - hx) / lx)
    uy = vy_d + ly * np.tanh(ky * (y_d - hy) / ly)
    out[0] = c * ux + s * uy
    out[1] = (-s * ux + c * uy) / handle


@njit(cache=True)
def martins_tanh(pose, h_ref, v_ref_d, handle, kx, ky, lx, ly, out):
    """Seed 001 eq. (20) for every run: pose (B, 3), h_ref and its velocity (2,), the gains (B,), out (B, 2)."""
    for b in range(pose.shape[0]):
        martins_tanh_run(pose[b], h_ref[0], h_ref[1], v_ref_d[0], v_ref_d[1], handle[b], kx[b], ky[b], lx[b], ly[b], out[b])


@njit(cache=True, inline="always")
def martins_tanh_kernel(tick, t, state, params, noise, table, pose, command, handle_reference):
    """Kernel of :class:`MartinsTanhController` for one run (contract: :mod:`wheelsim.sim.protocols`).

    :func:`martins_tanh_run` against the reference at this tick, table = [x_d, y_d, x_d', y_d'](t).
    params = [a, k_x, k_y, l_x, l_y]; no state.
    """
    martins_tanh_run(pose, table[0], table[1], table[2], table[3], params[0], params[1], params[2], params[3], params[4],
                     command)
    handle_reference[0] = table[0]
    handle_reference[1] = table[1]


class MartinsTanhController(KernelBlockMixin):
    """Block running seed 001 eq. (20) against a reference path.

    Parameters
    ----------
    path
        Reference for the point h (analytic position and velocity).
    handle_distance
        a [m], distance of h ahead of the axle; non-zero; scalar or one per run (B,).
    gains
        (k_x, k_y) [1/s]; each a scalar or one per run (B,).
    saturation
        (l_x, l_y) [m/s]; each a scalar or one per run (B,).
    period
        Sample period [s].
    pose
        Bus signal with the pose estimate [x, y, theta] the controller uses.
    output
        Bus signal for [v_ref, Omega_ref].

    In a loop it runs its kernel, :func:`martins_tanh_kernel`, with the path sampled at its ticks
    in the shared table (:meth:`kernel_table`); it also writes ``handle_reference``, p_d(t).
    """

    kernel = staticmethod(martins_tanh_kernel)
    table_width = 4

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
        self.input_shapes = {pose: (3,)}  # [x, y, theta]
        self.outputs = {
            output: SignalSpec((2,), "m/s, rad/s", ("v", "omega")),
            "handle_reference": SignalSpec((2,), "m", ("x", "y")),
        }

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Gains of ``batch`` runs and p_d(0) held before the first sample; the layout of
        :func:`martins_tanh_kernel`."""
        gains, sat = _pair(self.gains, "gains"), _pair(self.saturation, "saturation")
        params = np.column_stack([
            as_batch(self.handle_distance, batch, "handle_distance"),
            as_batch(gains[0], batch, "k_x"), as_batch(gains[1], batch, "k_y"),
            as_batch(sat[0], batch, "l_x"), as_batch(sat[1], batch, "l_y"),
        ])
        h0 = np.broadcast_to(self.path.position(0.0), (batch, 2)).copy()
        return KernelSetup(np.zeros((batch, 0)), params, {self.output: np.zeros((batch, 2)), "handle_reference": h0})

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """[x_d, y_d, x_d', y_d'] at each of ``times``, (T, 4): :meth:`Path.sample_each`."""
        position, velocity = self.path.sample_each(times)
        return np.hstack([position, velocity])

    def command(self, t: float, pose: np.ndarray) -> np.ndarray:
        """[v_ref, Omega_ref] (B, 2) for pose estimates (B, 3) at time t (after :meth:`reset`)."""
        return self.update(t, None, {self.pose: pose})[self.output]


@njit(cache=True, inline="always")
def wheel_speed_reference_kernel(tick, t, state, params, noise, table, command, wheel_speed):
    """Kernel of :class:`WheelSpeedReference` for one run: inverse seed 001 eq. (18),

        w_R = (v + Omega d / 2) / r,   w_L = (v - Omega d / 2) / r,

    command = [v, Omega]; params = [r, d]; no state.
    """
    w_r, w_l = wheel_speeds_run(command[0], command[1], params[0], params[0], params[1])
    wheel_speed[0] = w_r
    wheel_speed[1] = w_l


class WheelSpeedReference(KernelBlockMixin):
    """Body velocity command -> wheel speed references, inverse of seed 001 eq. (18) (Fig. 5, block 3).

    Uses the controller's nominal wheel radius and track (not the plant's true, possibly perturbed,
    values); each a scalar or one per run (B,). In a loop it runs its kernel,
    :func:`wheel_speed_reference_kernel`.
    """

    kernel = staticmethod(wheel_speed_reference_kernel)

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
        self.input_shapes = {command: (2,)}  # [v, Omega]
        self.outputs = {output: SignalSpec((2,), "rad/s", ("right", "left"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        """The nominal geometry of ``batch`` runs; zeros held before the first sample."""
        params = np.column_stack([as_batch(self.wheel_radius, batch, "wheel_radius"), as_batch(self.track, batch, "track")])
        return KernelSetup(np.zeros((batch, 0)), params, {self.output: np.zeros((batch, 2))})

    def update(self, t: float, state, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The kernel over the batch; without a :meth:`reset` (a stateless block) the batch is the
        command's."""
        batch = np.shape(bus[self.command])[0]
        if getattr(self, "_kbatch", None) != batch:
            self.reset(batch)
        return KernelBlockMixin.update(self, t, state, bus)
