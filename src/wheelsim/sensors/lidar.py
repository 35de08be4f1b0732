"""A fixed 2-D laser scanner watching a reflective target on the robot (seed 001 sec. 1.2, 3.5).

Seed 001 monitored its robot with a SICK LMS291 standing in the room, not on the robot: a
reflective object fixed on the robot at the height of the scan plane, raw polar scans converted to
Cartesian points, "a filter ... to eliminate the edges of the environment", the mean point of what
is left in each scan taken as the robot's position, and speeds from the scan timestamps. This
module is that chain, on arrays whose leading axes are (run, scan).

Ray casting. Beam j leaves the scanner at ``o`` in the direction d_j = (cos phi_j, sin phi_j),
phi_j = heading - fov/2 + j * resolution. Against a segment a + u (b - a), u in [0, 1], with
cross(p, q) = p_x q_y - p_y q_x and w = a - o (Ericson, *Real-Time Collision Detection*, 2005,
sec. 5.1.9.1):

    t = cross(w, b - a) / cross(d, b - a),     u = cross(w, d) / cross(d, b - a),

a hit when t > 0 and 0 <= u <= 1. Against a circle of centre c and radius R, with q = c - o,

    t = d.q - sqrt((d.q)^2 - |q|^2 + R^2),

a hit when the root is real and t > 0 (the scanner is outside the circle). The measured range is
the nearest hit, plus noise, quantised, and ``max_range`` when nothing is hit ("no echo").

Segmentation. A background scan of the empty room (the mean of several noisy scans taken with the
robot absent) is subtracted: beams at least ``threshold`` closer than the background belong to
something new. Adjacent such beams (gaps of up to ``max_gap`` beams, range jumps below
``max_jump``) form clusters; the largest cluster is the target, and the mean of its Cartesian
points is the fix of that scan (the seed's "average points ... in each scan").

The mean of the points on a cylinder's visible face lies nearer the scanner than the centre: for
beams evenly spread across a circle of radius R seen from far away, the hit points' depth behind
the tangent plane is R - sqrt(R^2 - u^2) with u uniform in [-R, R], so the mean point sits
pi R / 4 in front of the centre along the line of sight. As the robot passes the scanner the line
of sight turns, and so does this offset: the mean-point track is shortened by up to
(pi R / 4) |u_end - u_start| (u the unit lines of sight). :func:`circle_centre_from_mean` adds the
offset back. Both are exposed; which one a caller uses is its choice.

Not modelled: the beam's footprint and mixed pixels at the target's edges, the motion of the target
during one sweep (6.7 ms per 180 deg at 75 Hz: 2 mm at 0.3 m/s), the interlacing of two mirror turns
at 0.5 deg resolution, and the scanner's systematic range error.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import ModelError

__all__ = [
    "Room",
    "LidarScanner",
    "CircleTarget",
    "PlateTarget",
    "ray_segment_ranges",
    "ray_circle_ranges",
    "segment_target",
    "circle_centre_from_mean",
    "window_mean",
    "track_velocity",
    "windowed_speed",
]


def _cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]


def ray_segment_ranges(origin, angles, seg_start, seg_end) -> np.ndarray:
    """Distance along each ray from ``origin`` to each segment, ``inf`` where it misses.

    Parameters
    ----------
    origin : (2,) array
        Start of every ray [m].
    angles : (N,) array
        Ray directions [rad].
    seg_start, seg_end : (..., 2) arrays
        Segment end points (any leading shape, broadcast together).

    Returns
    -------
    (..., N) array
        t of the module docstring where 0 <= u <= 1 and t > 0, else ``inf``.
    """
    origin = np.asarray(origin, dtype=float)
    angles = np.asarray(angles, dtype=float)
    d = np.stack([np.cos(angles), np.sin(angles)], -1)  # (N, 2)
    a = np.asarray(seg_start, dtype=float)[..., None, :]  # (..., 1, 2)
    e = np.asarray(seg_end, dtype=float)[..., None, :] - a
    w = a - origin
    denom = _cross(d, e)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = _cross(w, e) / denom
        u = _cross(w, d) / denom
    hit = (denom != 0) & (t > 0) & (u >= 0) & (u <= 1)
    return np.where(hit, t, np.inf)


def ray_circle_ranges(origin, angles, centres, radius) -> np.ndarray:
    """Distance along each ray from ``origin`` to a circle, ``inf`` where it misses.

    Parameters
    ----------
    origin : (2,) array
        Start of every ray [m], outside the circles.
    angles : (N,) array
        Ray directions [rad].
    centres : (..., 2) array
        Circle centres [m].
    radius : float or (...,) array
        Circle radii [m].

    Returns
    -------
    (..., N) array
        Nearest root t = d.q - sqrt((d.q)^2 - |q|^2 + R^2) when real and positive, else ``inf``.
    """
    origin = np.asarray(origin, dtype=float)
    angles = np.asarray(angles, dtype=float)
    q = np.asarray(centres, dtype=float) - origin  # (..., 2)
    radius = np.asarray(radius, dtype=float)[..., None]
    dq = q[..., None, 0] * np.cos(angles) + q[..., None, 1] * np.sin(angles)  # (..., N)
    disc = dq * dq - np.sum(q * q, axis=-1)[..., None] + radius * radius
    with np.errstate(invalid="ignore"):
        t = dq - np.sqrt(disc)
    return np.where((disc >= 0) & (t > 0), t, np.inf)


@dataclass(frozen=True)
class Room:
    """Rectangular room [x_min, x_max] x [y_min, y_max]: four wall segments [m]."""

    x_min: float = 0.0
    y_min: float = 0.0
    x_max: float = 5.0
    y_max: float = 4.0

    def __post_init__(self) -> None:
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise ModelError("a room needs x_max > x_min and y_max > y_min")

    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """(starts, ends), each (4, 2): bottom, right, top, left walls."""
        c = np.array(
            [[self.x_min, self.y_min], [self.x_max, self.y_min], [self.x_max, self.y_max], [self.x_min, self.y_max]]
        )
        return c, np.roll(c, -1, axis=0)

    def contains(self, point) -> bool:
        x, y = np.asarray(point, dtype=float)
        return bool(self.x_min < x < self.x_max and self.y_min < y < self.y_max)


def _body_to_world(poses: np.ndarray, offset) -> np.ndarray:
    """Point at ``offset`` (robot frame) for poses (..., 3) -> (..., 2)."""
    ox, oy = float(offset[0]), float(offset[1])
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    return np.stack([poses[..., 0] + c * ox - s * oy, poses[..., 1] + s * ox + c * oy], -1)


@dataclass(frozen=True)
class CircleTarget:
    """A reflective cylinder (vertical axis) of ``radius`` at ``offset`` in the robot frame [m]."""

    radius: float = 0.03
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ModelError("target radius must be positive")

    def centre(self, poses: np.ndarray) -> np.ndarray:
        """World position of the target's reference point (its axis) for poses (..., 3)."""
        return _body_to_world(np.asarray(poses, dtype=float), self.offset)

    def ranges(self, origin, angles, poses: np.ndarray) -> np.ndarray:
        """(..., N) ranges of the rays to the target for poses (..., 3)."""
        return ray_circle_ranges(origin, angles, self.centre(poses), self.radius)


@dataclass(frozen=True)
class PlateTarget:
    """A flat reflective plate of ``width`` centred at ``offset``, at ``angle`` to the robot's x axis.

    With ``angle = 0`` the plate lies along the robot's heading (its face looks sideways).
    """

    width: float = 0.1
    offset: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0

    def __post_init__(self) -> None:
        if not self.width > 0:
            raise ModelError("plate width must be positive")

    def centre(self, poses: np.ndarray) -> np.ndarray:
        return _body_to_world(np.asarray(poses, dtype=float), self.offset)

    def ends(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        poses = np.asarray(poses, dtype=float)
        centre = self.centre(poses)
        heading = poses[..., 2] + self.angle
        half = 0.5 * self.width * np.stack([np.cos(heading), np.sin(heading)], -1)
        return centre - half, centre + half

    def ranges(self, origin, angles, poses: np.ndarray) -> np.ndarray:
        a, b = self.ends(poses)
        return ray_segment_ranges(origin, angles, a, b)


@dataclass(frozen=True)
class LidarScanner:
    """A fixed 2-D scanner like the SICK LMS291 of seed 001 sec. 1.2.

    Parameters
    ----------
    position
        Scanner origin in the room [m].
    heading
        Direction of the middle beam [rad].
    field_of_view
        Angle covered, first to last beam [rad] (LMS291: 180 deg or 100 deg).
    angular_resolution
        Angle between beams [rad] (LMS291: 1 deg, 0.5 deg or 0.25 deg).
    scan_period
        Time between scans [s] (LMS291 at 75 Hz mirror speed: 13.3 ms at 1 deg, 26.7 ms at 0.5 deg).
    max_range
        Reported when no surface is hit [m].
    range_noise_std
        Standard deviation of the Gaussian range noise [m].
    range_resolution
        Quantum of the reported range [m]; 0 = none (LMS291: 1 mm in mm mode, 10 mm in cm mode).
    first_scan_time
        Time stamp of the first scan [s].
    """

    position: tuple[float, float] = (0.0, 0.0)
    heading: float = np.pi / 2
    field_of_view: float = np.pi
    angular_resolution: float = np.deg2rad(0.5)
    scan_period: float = 1.0 / 37.5
    max_range: float = 8.0
    range_noise_std: float = 0.01
    range_resolution: float = 0.001
    first_scan_time: float = 0.0

    def __post_init__(self) -> None:
        if not 0 < self.field_of_view <= 2 * np.pi:
            raise ModelError("field_of_view must lie in (0, 2 pi]")
        if not self.angular_resolution > 0 or not self.scan_period > 0 or not self.max_range > 0:
            raise ModelError("angular_resolution, scan_period and max_range must be positive")
        if self.range_noise_std < 0 or self.range_resolution < 0:
            raise ModelError("range_noise_std and range_resolution must be non-negative")
        steps = self.field_of_view / self.angular_resolution
        if abs(steps - round(steps)) > 1e-6:
            raise ModelError("field_of_view must be a whole number of angular_resolution steps")

    @property
    def n_beams(self) -> int:
        return int(round(self.field_of_view / self.angular_resolution)) + 1

    @property
    def angles(self) -> np.ndarray:
        """(N,) beam directions in the room frame [rad]."""
        return self.heading - 0.5 * self.field_of_view + self.angular_resolution * np.arange(self.n_beams)

    def scan_times(self, duration: float) -> np.ndarray:
        """Time stamps of every scan in [first_scan_time, duration]."""
        n = int(np.floor((duration - self.first_scan_time) / self.scan_period + 1e-9)) + 1
        return self.first_scan_time + self.scan_period * np.arange(max(n, 0))

    def ideal_ranges(self, room: Room | None, target=None, poses: np.ndarray | None = None) -> np.ndarray:
        """Noise-free ranges: the nearest of the walls and the target, ``max_range`` if neither.

        ``poses`` (..., 3) places the target; the result is (..., N), or (N,) without a target.
        """
        walls = np.full(self.n_beams, np.inf)
        if room is not None:
            a, b = room.segments()
            walls = ray_segment_ranges(self.position, self.angles, a, b).min(axis=0)
        r = walls
        if target is not None:
            r = np.minimum(walls, target.ranges(self.position, self.angles, poses))
        return np.where(r <= self.max_range, r, self.max_range)

    def measure(self, ideal: np.ndarray, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """Noisy, quantised ranges; ``ideal`` is (B, ..., N), one generator per run.

        r = q(r_ideal + sigma n),  n ~ N(0, 1) from that run's generator, q the rounding to
        ``range_resolution``; beams without an echo stay at ``max_range``.
        """
        ideal = np.asarray(ideal, dtype=float)
        if len(rngs) != ideal.shape[0]:
            raise ValueError("one generator per run is needed")
        noise = np.stack([g.standard_normal(ideal.shape[1:]) for g in rngs])
        r = ideal + self.range_noise_std * noise
        if self.range_resolution > 0:
            r = np.round(r / self.range_resolution) * self.range_resolution
        r = np.clip(r, 0.0, self.max_range)
        return np.where(ideal >= self.max_range, self.max_range, r)

    def points(self, ranges: np.ndarray) -> np.ndarray:
        """Cartesian points in the room frame, (..., N, 2), of ranges (..., N)."""
        ang = self.angles
        return np.stack(
            [self.position[0] + ranges * np.cos(ang), self.position[1] + ranges * np.sin(ang)], -1
        )


@njit(cache=True)
def _segment_rows(ranges, background, cosang, sinang, ox, oy, threshold, max_range, max_gap, max_jump, min_points, out, count):
    n_rows, n_beams = ranges.shape
    for row in range(n_rows):
        best_n = 0
        best_sx = 0.0
        best_sy = 0.0
        cur_n = 0
        cur_sx = 0.0
        cur_sy = 0.0
        last_j = -1000000
        last_r = 0.0
        for j in range(n_beams):
            r = ranges[row, j]
            if not (r < max_range and background[j] - r > threshold):
                continue
            if cur_n > 0 and (j - last_j - 1 > max_gap or abs(r - last_r) > max_jump):
                if cur_n > best_n:
                    best_n, best_sx, best_sy = cur_n, cur_sx, cur_sy
                cur_n, cur_sx, cur_sy = 0, 0.0, 0.0
            cur_n += 1
            cur_sx += ox + r * cosang[j]
            cur_sy += oy + r * sinang[j]
            last_j = j
            last_r = r
        if cur_n > best_n:
            best_n, best_sx, best_sy = cur_n, cur_sx, cur_sy
        count[row] = best_n
        if best_n >= min_points:
            out[row, 0] = best_sx / best_n
            out[row, 1] = best_sy / best_n
        else:
            out[row, 0] = np.nan
            out[row, 1] = np.nan


def segment_target(
    scanner: LidarScanner,
    ranges: np.ndarray,
    background: np.ndarray,
    threshold: float = 0.1,
    max_gap: int = 1,
    max_jump: float = 0.1,
    min_points: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean point of the largest foreground cluster of each scan (module docstring).

    Parameters
    ----------
    scanner
        Gives the beam angles and origin.
    ranges : (..., N) array
        Measured scans.
    background : (N,) array
        Ranges of the empty room.
    threshold
        A beam is foreground when it is at least this much shorter than the background [m].
    max_gap
        Missing beams allowed inside one cluster.
    max_jump
        Largest range step between neighbours of one cluster [m].
    min_points
        Fewer points than this give no fix (NaN).

    Returns
    -------
    fix : (..., 2) array
        Mean Cartesian point of the cluster in the room frame, NaN where no target was found.
    n_points : (...,) int array
        Points in the chosen cluster.
    """
    ranges = np.asarray(ranges, dtype=float)
    lead = ranges.shape[:-1]
    flat = np.ascontiguousarray(ranges.reshape(-1, ranges.shape[-1]))
    out = np.empty((flat.shape[0], 2))
    count = np.empty(flat.shape[0], dtype=np.int64)
    ang = scanner.angles
    _segment_rows(
        flat, np.ascontiguousarray(background, dtype=float), np.cos(ang), np.sin(ang),
        float(scanner.position[0]), float(scanner.position[1]), float(threshold), float(scanner.max_range),
        int(max_gap), float(max_jump), int(min_points), out, count,
    )
    return out.reshape(lead + (2,)), count.reshape(lead)


def circle_centre_from_mean(mean_point: np.ndarray, scanner_position, radius: float) -> np.ndarray:
    """Cylinder centre from the mean of its hit points: c = m + (pi R / 4) (m - o) / |m - o|.

    The depth correction of the module docstring, exact for dense beams and a distant scanner.
    """
    m = np.asarray(mean_point, dtype=float)
    los = m - np.asarray(scanner_position, dtype=float)
    return m + (np.pi * radius / 4.0) * los / np.linalg.norm(los, axis=-1, keepdims=True)


def window_mean(times: np.ndarray, track: np.ndarray, t_start: float, t_end: float) -> np.ndarray:
    """Mean of the valid fixes (..., K, 2) with time stamps in [t_start, t_end] -> (..., 2)."""
    sel = (times >= t_start) & (times <= t_end)
    part = track[..., sel, :]
    return np.nanmean(part, axis=-2)


def track_velocity(times: np.ndarray, track: np.ndarray, t_start: float, t_end: float) -> np.ndarray:
    """Least-squares velocity (..., 2) of the fixes in [t_start, t_end]: slope of p(t) = p0 + v t.

    v = sum (t_k - t_bar)(p_k - p_bar) / sum (t_k - t_bar)^2 over the valid fixes of each run.
    """
    sel = (times >= t_start) & (times <= t_end)
    t = times[sel]
    p = track[..., sel, :]
    valid = np.all(np.isfinite(p), axis=-1)  # (..., K)
    w = valid.astype(float)
    n = w.sum(-1)
    t_bar = (w * t).sum(-1) / n
    p0 = np.where(valid[..., None], p, 0.0)
    p_bar = p0.sum(-2) / n[..., None]
    dt = (t - t_bar[..., None]) * w
    num = np.sum(dt[..., None] * (p0 - p_bar[..., None, :]) * w[..., None], axis=-2)
    den = np.sum(dt * dt, axis=-1)
    return num / den[..., None]


def windowed_speed(times: np.ndarray, track: np.ndarray, n_scans: int) -> tuple[np.ndarray, np.ndarray]:
    """Speed from fixes ``n_scans`` apart: |p[k+n] - p[k]| / (t[k+n] - t[k]), at the mid times.

    The seed's "average time of the acquisition process in a set of scans". Returns (times, speeds
    (..., K - n)).
    """
    if n_scans < 1:
        raise ValueError("n_scans must be at least 1")
    dp = track[..., n_scans:, :] - track[..., :-n_scans, :]
    dt = times[n_scans:] - times[:-n_scans]
    return 0.5 * (times[n_scans:] + times[:-n_scans]), np.linalg.norm(dp, axis=-1) / dt
