"""SSL-Vision-like detections of one robot: several unsynchronised cameras, late and lossy (seed 004 sec. 2).

Camera c captures every ``period_c`` seconds from its own ``phase_c`` (both whole plant steps; 60 Hz
is not, so a "60 Hz" camera here captures every 17 ms or 16 ms, stated in the config). A capture at
t sees the TRUE pose with Gaussian noise (sigma_p,c per position axis, sigma_phi,c on the angle;
the angle reported wrapped to (-pi, pi]); it is lost with probability ``drop_c`` and always during
an occlusion window [start, end). A detection reaches the computer after

    latency = base_c + jitter_c u,     u ~ U(0, 1) per packet

("a small, non-constant delay"); cameras with different latencies deliver out of capture order.
The packet carries its capture time (the paper's receive time minus the SSL-Vision runtime) and the
camera's noise levels, so the tracker can weight it per camera and per packet.

Block outputs: the outbox, the last K packets to ARRIVE, each [seq, camera, t_capture, t_arrival, x,
y, phi, sigma_p, sigma_phi] (seq > 0 counts arrivals; 0 marks an empty slot), newest last. A
tracker ticking slower than the cameras reads the ones whose seq it has not seen
(:class:`~wheelsim.estimation.vision_tracker.VisionTrackerBlock`). The block runs at the plant step
(it has to capture at the cameras' instants).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view

__all__ = ["Camera", "VisionSimulator", "vision_kernel", "MAX_WINDOWS", "DelayedTruth", "delayed_truth_kernel"]

MAX_WINDOWS = 8
_FIELDS = 9
_CAM = 8  # per camera: period ticks, phase ticks, base latency, jitter, sigma_p, sigma_phi, drop prob, spare


@dataclass(frozen=True)
class Camera:
    """One camera: capture period and phase [s], latency base and jitter [s], noise, loss probability."""

    period: float = 0.017
    phase: float = 0.0
    latency: float = 0.03
    jitter: float = 0.01
    position_std: float = 0.004
    angle_std: float = 0.01
    drop: float = 0.05

    def __post_init__(self) -> None:
        if not (self.period > 0 and self.phase >= 0 and self.latency >= 0 and self.jitter >= 0):
            raise ValueError("camera period must be > 0, phase, latency and jitter >= 0")
        if not (self.position_std > 0 and self.angle_std > 0 and 0 <= self.drop < 1):
            raise ValueError("camera noise must be > 0 and drop in [0, 1)")


@njit(cache=True, inline="always")
def _uniform(n):
    return 0.5 * (1.0 + math.erf(n / math.sqrt(2.0)))


@njit(cache=True, inline="always")
def vision_kernel(tick, t, state, params, noise, table, x, outbox):
    """Kernel of :class:`VisionSimulator` (module docstring); one tick per plant step.

    params = [n cameras, K, pending capacity, dt, n windows, windows (2 x MAX_WINDOWS), cameras (8 each)];
    state = [arrivals so far, pending count, pending (capacity x 9), outbox ring (K x 9)].
    noise = 5 per camera: the angle's and positions' normals, the loss draw, the jitter draw.
    """
    n_cam, k_out, cap, dt, n_win = int(params[0]), int(params[1]), int(params[2]), params[3], int(params[4])
    cams = matrix_view(params, 5 + 2 * MAX_WINDOWS, n_cam, _CAM)
    pending = matrix_view(state, 2, cap, _FIELDS)
    ring = matrix_view(state, 2 + cap * _FIELDS, k_out, _FIELDS)
    occluded = False
    for w in range(n_win):
        if params[5 + 2 * w] <= t < params[6 + 2 * w]:
            occluded = True
    for c in range(n_cam):
        period, phase = int(cams[c, 0]), int(cams[c, 1])
        if tick >= phase and (tick - phase) % period == 0:
            lost = _uniform(noise[5 * c + 3]) < cams[c, 6]
            n_p = int(state[1])
            if not occluded and not lost and n_p < cap:
                sp, sa = cams[c, 4], cams[c, 5]
                ang = x[2] + sa * noise[5 * c + 2]
                pending[n_p, 0] = 0.0
                pending[n_p, 1] = c
                pending[n_p, 2] = t
                pending[n_p, 3] = t + cams[c, 2] + cams[c, 3] * _uniform(noise[5 * c + 4])
                pending[n_p, 4] = x[0] + sp * noise[5 * c]
                pending[n_p, 5] = x[1] + sp * noise[5 * c + 1]
                pending[n_p, 6] = np.pi - (np.pi - ang) % (2.0 * np.pi)
                pending[n_p, 7] = sp
                pending[n_p, 8] = sa
                state[1] = n_p + 1
    # deliver what has arrived by now, in arrival order (arrival times within one tick keep capture order)
    while True:
        n_p = int(state[1])
        best = -1
        for i in range(n_p):
            if pending[i, 3] <= t + 0.5 * dt and (best < 0 or pending[i, 3] < pending[best, 3]):
                best = i
        if best < 0:
            break
        for r in range(k_out - 1):
            for f in range(_FIELDS):
                ring[r, f] = ring[r + 1, f]
        state[0] += 1.0
        for f in range(_FIELDS):
            ring[k_out - 1, f] = pending[best, f]
        ring[k_out - 1, 0] = state[0]
        for f in range(_FIELDS):
            pending[best, f] = pending[n_p - 1, f]
        state[1] = n_p - 1
    for r in range(k_out):
        for f in range(_FIELDS):
            outbox[r * _FIELDS + f] = ring[r, f]


class VisionSimulator(KernelBlockMixin):
    """Cameras watching one robot (module docstring); reads the plant state's pose (states 0-2).

    Parameters
    ----------
    cameras
        The cameras (at most 4).
    dt
        The plant step [s]: the block's period, and the grid capture periods and phases must lie on.
    occlusions
        (start, end) windows [s] in which no camera sees the robot (at most ``MAX_WINDOWS``).
    capacity
        K, packets kept in the outbox.
    output
        Bus signal of the outbox (K x 9, flattened).
    """

    kernel = staticmethod(vision_kernel)
    inputs = ("state",)

    def __init__(self, cameras: list[Camera], dt: float, occlusions=(), capacity: int = 16,
                 output: str = "vision_packets", name: str = "vision") -> None:
        if not 1 <= len(cameras) <= 4:
            raise ValueError("vision: 1 to 4 cameras")
        windows = [tuple(map(float, w)) for w in occlusions]
        if len(windows) > MAX_WINDOWS or any(not (0 <= a < b) for a, b in windows):
            raise ValueError(f"vision: at most {MAX_WINDOWS} occlusion windows (start, end) with 0 <= start < end")
        rows = []
        for i, cam in enumerate(cameras):
            per, ph = cam.period / dt, cam.phase / dt
            if abs(per - round(per)) > 1e-9 or abs(ph - round(ph)) > 1e-9:
                raise ValueError(f"vision camera {i}: period and phase must be whole plant steps of {dt} s")
            rows.append([round(per), round(ph), cam.latency, cam.jitter, cam.position_std, cam.angle_std, cam.drop, 0.0])
        self.cameras, self.windows, self.capacity, self.dt = list(cameras), windows, int(capacity), float(dt)
        self.pending_capacity = 4 * len(cameras) * (1 + int(max(c.latency + c.jitter for c in cameras)
                                                           / min(c.period for c in cameras)))
        self._rows = np.asarray(rows, float)
        self.name, self.period, self.latency = name, float(dt), 0.0
        self.output = output
        self.outputs = {output: SignalSpec((self.capacity * _FIELDS,), "", ())}
        self.input_shapes = {"state": (3,)}
        self.noise_size = 5 * len(cameras)

    def kernel_setup(self, batch: int) -> KernelSetup:
        win = np.zeros(2 * MAX_WINDOWS)
        for i, (a, b) in enumerate(self.windows):
            win[2 * i], win[2 * i + 1] = a, b
        row = np.concatenate([[len(self.cameras), self.capacity, self.pending_capacity, self.dt, len(self.windows)],
                              win, self._rows.ravel()])
        size = 2 + (self.pending_capacity + self.capacity) * _FIELDS
        return KernelSetup(np.zeros((batch, size)), np.tile(row, (batch, 1)),
                           {self.output: np.zeros((batch, self.capacity * _FIELDS))})


@njit(cache=True, inline="always")
def delayed_truth_kernel(tick, t, state, params, noise, table, x, pose, velocity, capture):
    """Kernel of :class:`DelayedTruth`: pose = p + h v, velocity = v from the TRUE state (x, y, phi, rates),
    capture = [p, t] (the "last capture" a tracker would report).

    params = [h]: the constant-velocity prediction horizon [s]; the block's latency delays what the
    bus sees, so with h = latency the output is the truth of ``latency`` ago predicted to now at
    constant velocity: what a noise-free, loss-free tracker of vision that late would deliver.
    """
    h = params[0]
    for j in range(3):
        pose[j] = x[j] + h * x[3 + j]
        velocity[j] = x[3 + j]
        capture[j] = x[j]
    capture[3] = t


class DelayedTruth(KernelBlockMixin):
    """A diagnostic stand-in for vision + tracker: the true pose and velocity, ``latency`` late, predicted ``horizon``.

    Writes the tracker's signals (``pose_estimate``, ``velocity_global_estimate``, ``track_capture``); with
    ``horizon = latency`` it is an ideal constant-velocity tracker of perfect but late detections,
    with ``latency = 0`` the true state itself. Not in the paper: the seed 004 tracking experiment
    uses it to split the closed loop's path error into what the latency costs and what the noise,
    losses and occlusions add (docs/seed004_tracking.md).
    """

    kernel = staticmethod(delayed_truth_kernel)
    inputs = ("state",)

    def __init__(self, dt: float, latency: float, horizon: float | None = None, pose: str = "pose_estimate",
                 velocity: str = "velocity_global_estimate", name: str = "delayed_truth",
                 capture: str = "track_capture") -> None:
        if latency < 0:
            raise ValueError("latency must be >= 0")
        self.name, self.period, self.latency = name, float(dt), float(latency)
        self.horizon = float(latency if horizon is None else horizon)
        self.pose, self.velocity, self.capture = pose, velocity, capture
        self.input_shapes = {"state": (6,)}
        self.outputs = {pose: SignalSpec((3,), "m, m, rad", ("x", "y", "phi")),
                        velocity: SignalSpec((3,), "m/s, m/s, rad/s", ("x_dot", "y_dot", "phi_dot")),
                        capture: SignalSpec((4,), "m, m, rad, s", ("x", "y", "phi", "t_capture"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.full((batch, 1), self.horizon),
                           {self.pose: np.zeros((batch, 3)), self.velocity: np.zeros((batch, 3)),
                            self.capture: np.zeros((batch, 4))})
