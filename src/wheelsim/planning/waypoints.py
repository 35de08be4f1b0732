"""The ER-Force waypoint trajectory planner (seed 004 sec. 3.2, "Trajectory Planning", Fig. 9).

Given the start pose, the waypoints from the path finding, the final orientation and the limits,
the planner follows the paper's steps:

1. All points (start, waypoints) are connected by straight segments of lengths L_i.
2. The velocity direction at an inner waypoint is orthogonal to the angle bisector of the two
   segments meeting there: d_i = (u_in + u_out) / |u_in + u_out| (u the unit segment directions;
   the bisector of the angle between -u_in and u_out is along u_out - u_in, orthogonal to d_i).
3. Its magnitude is limited by three factors: the turn, |v_i| <= v_max sin^2(theta_i / 2) with
   theta_i the angle between the two segments (pi: straight on, full speed; towards 0: a hairpin,
   towards rest); a previous waypoint close by (the acceleration is limited: a forward pass
   |v_i|^2 <= |v_{i-1}|^2 + 2 a_max L_i); and the last waypoint close by (a backward pass
   |v_i|^2 <= |v_{i+1}|^2 + 2 a_max L_{i+1}, the final velocity zero).
4. "The robot shall rotate permanently and reach its final rotational orientation and its final
   position at the same time": each waypoint gets the orientation phi_0 + Delta phi s_i / s (s_i the
   path length up to it, Delta phi the final turn wrapped to (-pi, pi]), and the rotation rate of the
   whole move, Delta phi / T (zero at start and end).
5. Each segment is divided into two parts of the same duration T_i / 2 with a constant
   acceleration in each, per dimension (x, y, phi) independently; with the boundary conditions
   (position and velocity at both waypoints) the two accelerations are determined
   (:func:`two_half_accelerations`).

   T_i starts from the segment length over the mean waypoint speed and is raised until the
   accelerations and the mid-segment speed respect the limits (the paper: "the time needed ... is
   estimated on the basis of the length of these segments").
6. The result is a C^1 piecewise-quadratic spline through the waypoints (Fig. 9's splines).

Interpretation (stated): the paper's "two parts with the same length" is read as two halves of
equal DURATION; with equal lengths of the straight connection the per-dimension accelerations are
not determined by the boundary conditions alone (a fourth condition per dimension appears).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["TrajectoryReference", "trajectory_reference_kernel", "PlannerLimits", "Segment", "WaypointTrajectory", "plan_waypoints", "two_half_accelerations",
           "waypoint_directions"]


@dataclass(frozen=True)
class PlannerLimits:
    """Speed and acceleration limits of the planner (translation and rotation)."""

    max_speed: float = 2.0
    max_accel: float = 3.0
    max_angular_speed: float = 6.0
    max_angular_accel: float = 30.0

    def __post_init__(self) -> None:
        if min(self.max_speed, self.max_accel, self.max_angular_speed, self.max_angular_accel) <= 0:
            raise ValueError("planner limits must be positive")


@dataclass(frozen=True)
class Segment:
    """One segment: start time, duration, start state and the accelerations of its two halves, each (3,) [x, y, phi]."""

    start: float
    duration: float
    position: np.ndarray
    velocity: np.ndarray
    accel_first: np.ndarray
    accel_second: np.ndarray


def two_half_accelerations(p0, v0, p1, v1, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """(a_1, a_2) of two constant-acceleration halves of equal duration h = T/2 from (p0, v0) to (p1, v1).

    v1 = v0 + h (a_1 + a_2) and p1 = p0 + 2 h v0 + h^2 (3 a_1 + a_2) / 2, solved for a_1, a_2.
    """
    h = 0.5 * duration
    p0, v0, p1, v1 = (np.asarray(a, dtype=float) for a in (p0, v0, p1, v1))
    s = (v1 - v0) / h  # a_1 + a_2
    q = 2.0 * (p1 - p0 - 2.0 * h * v0) / (h * h)  # 3 a_1 + a_2
    a1 = 0.5 * (q - s)
    return a1, s - a1


def _wrap(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    return float(np.pi - (np.pi - angle) % (2.0 * np.pi))


def waypoint_directions(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit directions d_i (n, 2), turn angles theta_i (n,)) at every point; the ends get the segment direction and theta = 0."""
    seg = np.diff(points, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    if np.any(lengths <= 0):
        raise ValueError("consecutive waypoints must differ")
    unit = seg / lengths[:, None]
    n = points.shape[0]
    dirs = np.zeros((n, 2))
    theta = np.zeros(n)
    dirs[0], dirs[-1] = unit[0], unit[-1]
    for i in range(1, n - 1):
        s = unit[i - 1] + unit[i]
        norm = np.linalg.norm(s)
        dirs[i] = s / norm if norm > 1e-12 else np.array([-unit[i][1], unit[i][0]])
        theta[i] = np.arccos(np.clip(np.dot(-unit[i - 1], unit[i]), -1.0, 1.0))  # pi: straight on
    return dirs, theta


class WaypointTrajectory:
    """A planned trajectory: a C^1 piecewise-quadratic spline in (x, y, phi) (module docstring)."""

    def __init__(self, segments: list[Segment], points: np.ndarray, orientations: np.ndarray,
                 waypoint_velocities: np.ndarray) -> None:
        self.segments = segments
        self.points = points
        self.orientations = orientations
        self.waypoint_velocities = waypoint_velocities
        self._starts = np.array([s.start for s in segments])
        self._dur = np.array([s.duration for s in segments])
        self._p = np.array([s.position for s in segments])
        self._v = np.array([s.velocity for s in segments])
        self._a1 = np.array([s.accel_first for s in segments])
        self._a2 = np.array([s.accel_second for s in segments])

    @property
    def duration(self) -> float:
        return float(self._starts[-1] + self._dur[-1])

    @property
    def waypoint_times(self) -> np.ndarray:
        """Times at which the trajectory is at each waypoint (the segment ends) [s]."""
        return self._starts + self._dur

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration), each (len(t), 3) [x, y, phi], at the times ``t``; held after the end.

        Evaluated element-wise on arrays only (the same expressions for one time or many).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self.segments) - 1)
        tau = np.clip(t - self._starts[k], 0.0, self._dur[k])[:, None]
        h = 0.5 * self._dur[k][:, None]
        p0, v0, a1, a2 = self._p[k], self._v[k], self._a1[k], self._a2[k]
        first = tau <= h
        tf = np.where(first, tau, h)
        ts = np.where(first, 0.0, tau - h)
        pm = p0 + v0 * tf + 0.5 * a1 * tf * tf
        vm = v0 + a1 * tf
        pos = pm + vm * ts + 0.5 * a2 * ts * ts
        vel = vm + a2 * ts
        acc = np.where(first, a1, a2)
        after = (t >= self.duration)[:, None]
        acc = np.where(after, 0.0, acc)
        vel = np.where(after, 0.0 * vel, vel)
        return pos, vel, acc


def plan_waypoints(start, waypoints, final_orientation: float, limits: PlannerLimits = PlannerLimits(),
                   start_orientation: float = 0.0) -> WaypointTrajectory:
    """Plan the trajectory of the module docstring from rest at ``start`` (x, y) through ``waypoints`` (n, 2) to rest.

    ``start_orientation`` and ``final_orientation`` in [rad]. Raises ValueError for repeated points.
    """
    pts = np.vstack([np.asarray(start, dtype=float).reshape(1, 2), np.asarray(waypoints, dtype=float).reshape(-1, 2)])
    if pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("plan_waypoints needs a finite start and at least one waypoint")
    dirs, theta = waypoint_directions(pts)
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    n = pts.shape[0]
    vmax, amax = limits.max_speed, limits.max_accel
    speed = vmax * np.sin(theta / 2.0) ** 2  # turn factor; zero at both ends (theta = 0 there)
    speed[0] = speed[-1] = 0.0
    for i in range(1, n):  # a previous waypoint close by
        speed[i] = min(speed[i], np.sqrt(speed[i - 1] ** 2 + 2 * amax * lengths[i - 1]))
    for i in range(n - 2, -1, -1):  # the last waypoint close by
        speed[i] = min(speed[i], np.sqrt(speed[i + 1] ** 2 + 2 * amax * lengths[i]))
    # orientation along the path length
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    turn = _wrap(final_orientation - start_orientation)
    phis = start_orientation + turn * s / s[-1]
    for _ in range(60):  # shrink the waypoint speeds until every segment fits its limits
        segments, ok = _segments(pts, dirs * speed[:, None], phis, turn, lengths, limits)
        if ok:
            break
        speed[1:-1] *= 0.9
    else:
        raise ValueError("no feasible timing found for these waypoints and limits")
    return WaypointTrajectory(segments, pts, phis, dirs * speed[:, None])


def _segments(pts, vel, phis, turn, lengths, limits: PlannerLimits):
    n = pts.shape[0]
    # a first estimate of the rotation rate: the whole turn over the time at the mean speed
    mean = [max(0.5 * (np.linalg.norm(vel[i]) + np.linalg.norm(vel[i + 1])), 1e-3) for i in range(n - 1)]
    total = 0.0
    for _ in range(3):  # the rotation rate depends on the total time, which the rate changes little
        rate = turn / total if total > 0 else 0.0
        omega = np.full(n, rate)
        omega[0] = omega[-1] = 0.0
        segments, t0, ok = [], 0.0, True
        for i in range(n - 1):
            p0 = np.array([*pts[i], phis[i]])
            p1 = np.array([*pts[i + 1], phis[i + 1]])
            v0 = np.array([*vel[i], omega[i]])
            v1 = np.array([*vel[i + 1], omega[i + 1]])
            T = _segment_time(p0, v0, p1, v1, lengths[i] / mean[i], limits)
            if T is None:
                ok = False
                T = lengths[i] / mean[i]
            a1, a2 = two_half_accelerations(p0, v0, p1, v1, T)
            segments.append(Segment(t0, T, p0, v0, a1, a2))
            t0 += T
        total = t0
    return segments, ok


def _fits(p0, v0, p1, v1, T, limits: PlannerLimits) -> bool:
    a1, a2 = two_half_accelerations(p0, v0, p1, v1, T)
    vm = v0 + 0.5 * T * a1
    eps = 1e-9
    return (np.hypot(a1[0], a1[1]) <= limits.max_accel + eps and np.hypot(a2[0], a2[1]) <= limits.max_accel + eps
            and abs(a1[2]) <= limits.max_angular_accel + eps and abs(a2[2]) <= limits.max_angular_accel + eps
            and np.hypot(vm[0], vm[1]) <= limits.max_speed + eps and abs(vm[2]) <= limits.max_angular_speed + eps)


def _segment_time(p0, v0, p1, v1, estimate: float, limits: PlannerLimits) -> float | None:
    """The shortest T on a fine grid from estimate / 4 to 20 estimate at which the segment fits its limits."""
    grid = estimate * np.geomspace(0.25, 20.0, 600)
    for T in grid:
        if _fits(p0, v0, p1, v1, T, limits):
            return float(T)
    return None


@njit(cache=True, inline="always")
def trajectory_reference_kernel(tick, t, state, params, noise, table, reference):
    """Kernel of :class:`TrajectoryReference`: the tick's table row [p (3), v (3), a (3)] onto the bus."""
    for j in range(9):
        reference[j] = table[j]


class TrajectoryReference(KernelBlockMixin):
    """A planned :class:`WaypointTrajectory` as a reference block: writes [p_ref, v_ref, a_ref] (9,), global frame.

    The trajectory is a known function of time, shared by every run: the block's table.
    """

    kernel = staticmethod(trajectory_reference_kernel)
    inputs: tuple[str, ...] = ()
    table_width = 9

    def __init__(self, trajectory: WaypointTrajectory, period: float, output: str = "trajectory",
                 name: str = "trajectory") -> None:
        self.trajectory = trajectory
        self.name, self.period, self.latency = name, float(period), 0.0
        self.output = output
        labels = ("x", "y", "phi", "x_dot", "y_dot", "phi_dot", "x_ddot", "y_ddot", "phi_ddot")
        self.outputs = {output: SignalSpec((9,), "m, m, rad, m/s, m/s, rad/s, m/s^2, m/s^2, rad/s^2", labels)}

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        p, v, a = self.trajectory.sample(np.asarray(times, dtype=float))
        return np.ascontiguousarray(np.hstack([p, v, a]))

    def kernel_setup(self, batch: int) -> KernelSetup:
        first = self.kernel_table(np.array([0.0]))
        return KernelSetup(np.zeros((batch, 0)), np.zeros((batch, 0)), {self.output: np.repeat(first, batch, axis=0)})
