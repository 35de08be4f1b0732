"""Kalman tracking of late, lossy vision for one robot (seed 004 sec. 2; ER-Force's tracker in REFERENCES.md).

State [x, y, phi, v_x, v_y, omega] (global frame), constant velocity with a white-noise acceleration
of standard deviation sigma_a (x, y) and sigma_phi (phi), q_j = sigma_j^2, F = [[I, dt I], [0, I]]
and, per axis j (Bar-Shalom et al. 2001, sec. 6.2-6.3),

    process_noise="discrete" (default):  Q_j = q_j G G^T, G = [dt^2/2, dt]  (piecewise-constant
        acceleration: ER-Force's own tracker, robotics-erlangen/framework tracking/robotfilter.cpp),
    process_noise="continuous":          Q_j = q_j [[dt^3/3, dt^2/2], [dt^2/2, dt]]  (q_j a spectral
        density; at 8-16 ms steps it puts 60-125x more noise on the velocity),

ER-Force's settings sigma_a = 4 m/s^2, sigma_phi = 10 rad/s^2; measurement z = [x, y, phi] with
R = diag(0.004^2, 0.004^2, 0.01^2) by default and per camera / per packet when the packet carries
its own standard deviations. The angle innovation is wrapped to (-pi, pi].

Packets are fused in CAPTURE-time order: each is predicted to its capture time, then updated
("for each packet, all currently tracked objects are predicted to the time when the packet was
received [captured] ... After prediction, each object is updated"). A packet older than the last
one fused (it arrived late, e.g. from a camera with a longer latency) is, with ``late="refilter"``,
inserted into a kept history of the last H fused measurements and the filter is re-run from the
posterior just before it (so the result is what in-order fusion would have given, as long as the
history reaches back far enough); with ``late="drop"`` it is thrown away (the comparison the
tracking experiment measures). A packet older than the whole history is dropped either way.

The track is created by the first detection (velocity zero, variance ``initial_velocity_std^2``),
keeps predicting through gaps, and is dropped after ``timeout`` (1 s) without a detection.

:class:`VisionTracker` is the stand-alone face (``feed(packet)``, ``estimate(t)``, which never
changes the filter); :class:`VisionTrackerBlock` runs the same compiled functions in a fixed-rate
loop (120 Hz in the paper): on each tick it takes the packets that arrived since the last tick (from
:class:`~wheelsim.sensors.vision.VisionSimulator`'s outbox), sorts them by capture time, feeds them
and writes the estimate predicted to "now".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view

__all__ = ["TrackerSettings", "VisionPacket", "VisionTracker", "VisionTrackerBlock", "cv_predict", "cv_update",
           "tracker_feed", "tracker_estimate", "tracker_state_size", "PACKET_FIELDS"]

#: Fields of one packet row in the vision outbox: sequence number (0: empty slot), camera, capture
#: time, arrival time, x, y, phi, position std, angle std.
PACKET_FIELDS = 9

# tracker state layout
_X, _P, _TF, _TDET, _ALIVE, _NH, _NLATE, _NDROP = 0, 6, 42, 43, 44, 45, 46, 47
_HIST = 48
_ENTRY = 1 + 3 + 3 + 6 + 36  # t, z, r (variances), x, P
# params layout: [q_a, q_phi, timeout, initial velocity var, initial omega var, refilter (1/0), H, discrete Q (1/0)]


def tracker_state_size(history: int) -> int:
    """Floats of one track's state: filter, bookkeeping, ``history`` entries, then 36 of update scratch."""
    return _HIST + history * _ENTRY + 36


@dataclass(frozen=True)
class TrackerSettings:
    """ER-Force's tracker settings (REFERENCES.md, seed 004) and ours for what it does not say."""

    accel_std: float = 4.0
    angular_accel_std: float = 10.0
    position_std: float = 0.004
    angle_std: float = 0.01
    timeout: float = 1.0
    initial_velocity_std: float = 2.0
    initial_angular_velocity_std: float = 10.0
    late: str = "refilter"
    history: int = 24
    process_noise: str = "discrete"

    def __post_init__(self) -> None:
        if self.late not in ("refilter", "drop"):
            raise ValueError(f"late must be 'refilter' or 'drop', not {self.late!r}")
        if self.process_noise not in ("discrete", "continuous"):
            raise ValueError(f"process_noise must be 'discrete' or 'continuous', not {self.process_noise!r}")
        if min(self.accel_std, self.angular_accel_std, self.position_std, self.angle_std, self.timeout) <= 0:
            raise ValueError("tracker noise levels and the timeout must be positive")
        if self.history < 1:
            raise ValueError("history must hold at least one measurement")

    def params(self) -> np.ndarray:
        return np.array([self.accel_std**2, self.angular_accel_std**2, self.timeout, self.initial_velocity_std**2,
                         self.initial_angular_velocity_std**2, 1.0 if self.late == "refilter" else 0.0,
                         float(self.history), 1.0 if self.process_noise == "discrete" else 0.0])


@njit(cache=True, inline="always")
def cv_predict(x, P, dt, qa, qphi, discrete):
    """x <- F x, P <- F P F^T + Q for the constant-velocity model (module docstring), in place.

    ``discrete`` > 0.5: Q = q G G^T, G = [dt^2/2, dt] (piecewise-constant acceleration, ER-Force's
    model); else the continuous white-noise Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]].
    """
    for j in range(3):
        x[j] += dt * x[3 + j]
    # P11 += dt (P12 + P21) + dt^2 P22; P12 += dt P22; P21 += dt P22
    for i in range(3):
        for j in range(3):
            p22 = P[3 + i, 3 + j]
            P[i, j] += dt * (P[i, 3 + j] + P[3 + i, j]) + dt * dt * p22
    for i in range(3):
        for j in range(3):
            p22 = P[3 + i, 3 + j]
            P[i, 3 + j] += dt * p22
            P[3 + i, j] += dt * p22
    for j in range(3):
        q = qa if j < 2 else qphi
        if discrete > 0.5:
            g0 = 0.5 * dt * dt
            P[j, j] += q * g0 * g0
            P[j, 3 + j] += q * g0 * dt
            P[3 + j, j] += q * dt * g0
            P[3 + j, 3 + j] += q * dt * dt
        else:
            P[j, j] += q * dt * dt * dt / 3.0
            P[j, 3 + j] += q * dt * dt / 2.0
            P[3 + j, j] += q * dt * dt / 2.0
            P[3 + j, 3 + j] += q * dt


@njit(cache=True, inline="always")
def cv_update(x, P, z0, z1, z2, r0, r1, r2, scratch):
    """Kalman update with z = [x, y, phi] (H = [I 0]), R = diag(r); the angle innovation wrapped to (-pi, pi].

    ``scratch`` (36,) holds the gain and H P (nothing is allocated).
    """
    y0 = z0 - x[0]
    y1 = z1 - x[1]
    y2 = z2 - x[2]
    y2 = np.pi - (np.pi - y2) % (2.0 * np.pi)
    s00 = P[0, 0] + r0
    s01 = 0.5 * (P[0, 1] + P[1, 0])
    s02 = 0.5 * (P[0, 2] + P[2, 0])
    s11 = P[1, 1] + r1
    s12 = 0.5 * (P[1, 2] + P[2, 1])
    s22 = P[2, 2] + r2
    a00 = s11 * s22 - s12 * s12
    a01 = s02 * s12 - s01 * s22
    a02 = s01 * s12 - s02 * s11
    a11 = s00 * s22 - s02 * s02
    a12 = s01 * s02 - s00 * s12
    a22 = s00 * s11 - s01 * s01
    det = s00 * a00 + s01 * a01 + s02 * a02
    i00, i01, i02, i11, i12, i22 = a00 / det, a01 / det, a02 / det, a11 / det, a12 / det, a22 / det
    # K = P H^T S^-1 (6 x 3); x += K y; P -= K H P
    k = matrix_view(scratch, 0, 6, 3)
    for r in range(6):
        p0, p1, p2 = P[r, 0], P[r, 1], P[r, 2]
        k[r, 0] = p0 * i00 + p1 * i01 + p2 * i02
        k[r, 1] = p0 * i01 + p1 * i11 + p2 * i12
        k[r, 2] = p0 * i02 + p1 * i12 + p2 * i22
    for r in range(6):
        x[r] += k[r, 0] * y0 + k[r, 1] * y1 + k[r, 2] * y2
    hp = matrix_view(scratch, 18, 3, 6)
    for c in range(6):
        hp[0, c] = P[0, c]
        hp[1, c] = P[1, c]
        hp[2, c] = P[2, c]
    for r in range(6):
        for c in range(6):
            P[r, c] -= k[r, 0] * hp[0, c] + k[r, 1] * hp[1, c] + k[r, 2] * hp[2, c]


@njit(cache=True)
def _store(state, slot, t, z0, z1, z2, r0, r1, r2):
    base = _HIST + slot * _ENTRY
    state[base] = t
    state[base + 1] = z0
    state[base + 2] = z1
    state[base + 3] = z2
    state[base + 4] = r0
    state[base + 5] = r1
    state[base + 6] = r2
    for i in range(42):
        state[base + 7 + i] = state[i]


@njit(cache=True)
def tracker_feed(state, params, t, z0, z1, z2, r0, r1, r2):
    """Fuse one detection captured at ``t`` (module docstring); returns 0 fused in order, 1 late re-filtered, 2 dropped."""
    x = vector_view(state, _X, 6)
    P = matrix_view(state, _P, 6, 6)
    H = int(params[6])
    scratch = vector_view(state, _HIST + H * _ENTRY, 36)
    if state[_ALIVE] < 0.5:
        for i in range(6):
            x[i] = 0.0
            for j in range(6):
                P[i, j] = 0.0
        x[0], x[1], x[2] = z0, z1, z2
        P[0, 0], P[1, 1], P[2, 2] = r0, r1, r2
        P[3, 3] = params[3]
        P[4, 4] = params[3]
        P[5, 5] = params[4]
        state[_TF] = t
        state[_TDET] = t
        state[_ALIVE] = 1.0
        state[_NH] = 1.0
        _store(state, 0, t, z0, z1, z2, r0, r1, r2)
        return 0
    if t >= state[_TF]:
        cv_predict(x, P, t - state[_TF], params[0], params[1], params[7])
        cv_update(x, P, z0, z1, z2, r0, r1, r2, scratch)
        state[_TF] = t
        state[_TDET] = max(state[_TDET], t)
        n = int(state[_NH])
        if n == H:  # shift the history by one
            for k in range(1, H):
                for i in range(_ENTRY):
                    state[_HIST + (k - 1) * _ENTRY + i] = state[_HIST + k * _ENTRY + i]
            n -= 1
        _store(state, n, t, z0, z1, z2, r0, r1, r2)
        state[_NH] = n + 1
        return 0
    # a late packet
    n = int(state[_NH])
    before = -1
    for k in range(n):
        if state[_HIST + k * _ENTRY] <= t:
            before = k
    if params[5] < 0.5 or before < 0:
        state[_NDROP] += 1.0
        return 2
    # restore the posterior of entry `before`
    base = _HIST + before * _ENTRY
    for i in range(42):
        state[i] = state[base + 7 + i]
    t_f = state[base]
    # make room after `before` (drop the oldest entry when full)
    first = 0
    if n == H:
        first = 1
    # move entries before+1..n-1 one slot up (or, when full, entries 1..before one slot down)
    if first == 1:
        for k in range(1, before + 1):
            for i in range(_ENTRY):
                state[_HIST + (k - 1) * _ENTRY + i] = state[_HIST + k * _ENTRY + i]
        ins = before
        n_new = n
    else:
        for k in range(n - 1, before, -1):
            for i in range(_ENTRY):
                state[_HIST + (k + 1) * _ENTRY + i] = state[_HIST + k * _ENTRY + i]
        ins = before + 1
        n_new = n + 1
    # fuse the late one, then every later one again, storing their new posteriors
    cv_predict(x, P, t - t_f, params[0], params[1], params[7])
    cv_update(x, P, z0, z1, z2, r0, r1, r2, scratch)
    _store(state, ins, t, z0, z1, z2, r0, r1, r2)
    t_f = t
    for k in range(ins + 1, n_new):
        b = _HIST + k * _ENTRY
        tk = state[b]
        cv_predict(x, P, tk - t_f, params[0], params[1], params[7])
        cv_update(x, P, state[b + 1], state[b + 2], state[b + 3], state[b + 4], state[b + 5], state[b + 6], scratch)
        for i in range(42):
            state[b + 7 + i] = state[i]
        t_f = tk
    state[_TF] = t_f
    state[_NH] = n_new
    state[_NLATE] += 1.0
    return 1


@njit(cache=True)
def tracker_estimate(state, params, t, mean, cov):
    """The track predicted to ``t`` into mean (6,) and cov (6, 6), WITHOUT changing ``state``; False if no track."""
    if state[_ALIVE] < 0.5:
        return False
    for i in range(6):
        mean[i] = state[_X + i]
        for j in range(6):
            cov[i, j] = state[_P + 6 * i + j]
    cv_predict(mean, cov, t - state[_TF], params[0], params[1], params[7])
    return True


@dataclass(frozen=True)
class VisionPacket:
    """One detection of the robot by one camera: capture time [s], pose, and its noise (None: the tracker's default)."""

    t_capture: float
    x: float
    y: float
    phi: float
    camera: int = 0
    position_std: float | None = None
    angle_std: float | None = None


class VisionTracker:
    """The stand-alone tracker of one robot (module docstring): ``feed(packet)`` then ``estimate(t)``."""

    def __init__(self, settings: TrackerSettings = TrackerSettings()) -> None:
        self.settings = settings
        self.params = settings.params()
        self.state = np.zeros(tracker_state_size(settings.history))

    @property
    def alive(self) -> bool:
        return bool(self.state[_ALIVE] > 0.5)

    @property
    def late_refiltered(self) -> int:
        return int(self.state[_NLATE])

    @property
    def dropped(self) -> int:
        return int(self.state[_NDROP])

    def feed(self, packet: VisionPacket) -> str:
        """Fuse one packet; returns "in_order", "refiltered" or "dropped"."""
        s = self.settings
        ps = s.position_std if packet.position_std is None else packet.position_std
        ang = s.angle_std if packet.angle_std is None else packet.angle_std
        if not (ps > 0 and ang > 0):
            raise ValueError("packet noise must be positive")
        code = tracker_feed(self.state, self.params, float(packet.t_capture), float(packet.x), float(packet.y),
                            float(packet.phi), ps * ps, ps * ps, ang * ang)
        return ("in_order", "refiltered", "dropped")[code]

    def expire(self, t: float) -> None:
        """Drop the track when ``t`` is more than ``timeout`` after its last detection."""
        if self.alive and t - self.state[_TDET] > self.settings.timeout:
            self.state[_ALIVE] = 0.0

    def estimate(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(mean (6,), covariance (6, 6)) predicted to ``t``; None without a track. The filter is not changed."""
        mean, cov = np.zeros(6), np.zeros((6, 6))
        if not tracker_estimate(self.state, self.params, float(t), mean, cov):
            return None
        return mean, cov


@njit(cache=True, inline="always")
def vision_tracker_kernel(tick, t, state, params, noise, table, packets, pose, velocity, valid, raw, capture):
    """Kernel of :class:`VisionTrackerBlock`; params = [tracker params (7), default pos var, ang var, capacity K];
    state = [tracker state, last sequence number fused, last raw detection (3), order scratch (K)];
    ``capture`` = the track's pose at its last fused capture and that capture time [x, y, phi, t_c]."""
    k_cap = int(params[10])
    size = state.shape[0] - 4 - k_cap
    tr = vector_view(state, 0, size)
    last_seq = state[size]
    order = vector_view(state, size + 4, k_cap)
    # the packets that arrived since the last tick, sorted by capture time (insertion sort)
    m = 0
    newest = last_seq
    newest_arrival = -1.0
    for k in range(k_cap):
        seq = packets[k * 9]
        if seq > last_seq:
            j = m
            tc = packets[k * 9 + 2]
            while j > 0 and packets[int(order[j - 1]) * 9 + 2] > tc:
                order[j] = order[j - 1]
                j -= 1
            order[j] = k
            m += 1
            if seq > newest:
                newest = seq
            if packets[k * 9 + 3] > newest_arrival:  # the latest ARRIVED detection: the raw baseline
                newest_arrival = packets[k * 9 + 3]
                state[size + 1] = packets[k * 9 + 4]
                state[size + 2] = packets[k * 9 + 5]
                state[size + 3] = packets[k * 9 + 6]
    for i in range(m):
        b = int(order[i]) * 9
        ps = packets[b + 7]
        an = packets[b + 8]
        rp = ps * ps if ps > 0 else params[8]
        ra = an * an if an > 0 else params[9]
        tracker_feed(tr, params, packets[b + 2], packets[b + 4], packets[b + 5], packets[b + 6], rp, rp, ra)
    state[size] = newest
    if tr[_ALIVE] > 0.5 and t - tr[_TDET] > params[2]:
        tr[_ALIVE] = 0.0
    ok = tr[_ALIVE] > 0.5
    if ok:
        # predict a copy to now in the output arrays (pose, velocity) without touching the track
        dt = t - tr[_TF]
        for j in range(3):
            pose[j] = tr[_X + j] + dt * tr[_X + 3 + j]
            velocity[j] = tr[_X + 3 + j]
            capture[j] = tr[_X + j]
        capture[3] = tr[_TF]
    valid[0] = 1.0 if ok else 0.0
    raw[0] = state[size + 1]
    raw[1] = state[size + 2]
    raw[2] = state[size + 3]


class VisionTrackerBlock(KernelBlockMixin):
    """The tracker in a fixed-rate loop (module docstring); writes the pose and velocity predicted to now.

    Parameters
    ----------
    settings
        :class:`TrackerSettings`.
    period
        The tracking loop's period [s] (the paper: 1/120 s).
    capacity
        Size of the vision outbox it reads (:class:`~wheelsim.sensors.vision.VisionSimulator`).
    packets, pose, velocity, valid, raw, capture
        Bus signals: the outbox read; the estimated pose and global velocity at now, 1/0 whether a
        track exists, the latest arrived raw detection (the baseline the tracker is compared with),
        and the track's pose at its last fused capture with that time (held while there is no track).
    """

    kernel = staticmethod(vision_tracker_kernel)

    def __init__(self, settings: TrackerSettings, period: float, capacity: int = 16, packets: str = "vision_packets",
                 pose: str = "pose_estimate", velocity: str = "velocity_global_estimate", valid: str = "track_valid",
                 raw: str = "raw_detection", name: str = "tracker", capture: str = "track_capture") -> None:
        self.settings, self.capacity = settings, int(capacity)
        self.name, self.period, self.latency = name, float(period), 0.0
        self.inputs = (packets,)
        self.input_shapes = {packets: (self.capacity * PACKET_FIELDS,)}
        self.pose, self.velocity, self.valid, self.raw, self.capture = pose, velocity, valid, raw, capture
        self.outputs = {pose: SignalSpec((3,), "m, m, rad", ("x", "y", "phi")),
                        velocity: SignalSpec((3,), "m/s, m/s, rad/s", ("x_dot", "y_dot", "phi_dot")),
                        valid: SignalSpec((1,), "", ("valid",)),
                        raw: SignalSpec((3,), "m, m, rad", ("x", "y", "phi")),
                        capture: SignalSpec((4,), "m, m, rad, s", ("x", "y", "phi", "t_capture"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        s = self.settings
        row = np.concatenate([s.params(), [s.position_std**2, s.angle_std**2, float(self.capacity)]])
        size = tracker_state_size(s.history) + 4 + self.capacity
        outs = {n: np.zeros((batch, 3)) for n in (self.pose, self.velocity, self.raw)}
        outs[self.valid] = np.zeros((batch, 1))
        outs[self.capture] = np.zeros((batch, 4))
        return KernelSetup(np.zeros((batch, size)), np.tile(row, (batch, 1)), outs)
