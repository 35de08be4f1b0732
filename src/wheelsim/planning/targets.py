"""A moving target that visits a list of waypoints on a closed, C^2-smooth trajectory (seed 000 sec. 4).

Seed 000 (sec. 4) has the robot chase "ten targets on the path" from the start pose
q = [1; 0; pi/2]; it gives neither the targets' coordinates nor their timing. This module makes
that target concrete:

* :class:`WaypointTarget` — a target that passes through waypoints P_0, ..., P_{N-1} at the times
  t_k = k T_leg and returns to P_0 at t_N = N T_leg, then repeats (period T_lap = N T_leg). Each
  coordinate is a PERIODIC cubic spline in time through (t_k, P_k), k = 0..N with P_N = P_0
  (:class:`scipy.interpolate.CubicSpline` with ``bc_type="periodic"``): position, velocity and
  acceleration are continuous everywhere, including across the lap (C^2), and all three are
  analytic (piecewise cubic, quadratic, linear in t).
* :func:`ten_targets` — the geometry used by the seed 000 configs (an ASSUMPTION, stated there):
  ten waypoints at the polar angles alpha_k = alpha_0 + 2 pi k / N about ``center``, at
  alternating distances from it, rho_k = ``radius`` for even k and ``radius`` - ``zigzag`` for odd
  k. With the defaults (center (0, 0), radius 1 m, zigzag 0.2 m, alpha_0 = 0) waypoint 0 is
  (1, 0): the robot's start, so the run starts on the target and the error is the tracking error
  rather than an initial offset. The target goes counter-clockwise.

Times before 0 or after the first lap continue the periodic motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

__all__ = ["WaypointTarget", "ten_targets", "SEED000_START_POSE"]

#: Start pose of the robot in seed 000 sec. 4: q = [1; 0; pi/2] (x [m], y [m], heading [rad]).
SEED000_START_POSE = (1.0, 0.0, float(np.pi / 2))


@dataclass(frozen=True)
class WaypointTarget:
    """Target through ``waypoints`` (N, 2) at t_k = k * ``leg_time``, closed and periodic (module docstring).

    Parameters
    ----------
    waypoints
        (N, 2) positions [m], N >= 3, consecutive points distinct.
    leg_time
        T_leg [s]: time from one waypoint to the next; one lap takes N T_leg.
    """

    waypoints: tuple[tuple[float, float], ...]
    leg_time: float = 2.0
    _spline: CubicSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise ValueError(f"waypoints must have shape (N, 2) with N >= 3, got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("waypoints must be finite")
        if np.any(np.all(pts == np.roll(pts, -1, axis=0), axis=1)):
            raise ValueError("consecutive waypoints (and the last and first) must differ")
        if not (np.isfinite(self.leg_time) and self.leg_time > 0):
            raise ValueError("leg_time must be positive")
        object.__setattr__(self, "waypoints", tuple(map(tuple, pts.tolist())))
        knots = self.leg_time * np.arange(pts.shape[0] + 1)
        closed = np.vstack([pts, pts[:1]])
        # imported here for speed: scipy.interpolate takes ~0.2-0.4 s and validating a config imports
        # this module for SEED000_START_POSE (issue 12)
        from scipy.interpolate import CubicSpline

        object.__setattr__(self, "_spline", CubicSpline(knots, closed, axis=0, bc_type="periodic"))

    @property
    def count(self) -> int:
        """Number of waypoints N."""
        return len(self.waypoints)

    @property
    def lap_time(self) -> float:
        """T_lap = N T_leg [s]."""
        return self.count * self.leg_time

    @property
    def visit_times(self) -> np.ndarray:
        """t_k = k T_leg, k = 0..N-1 [s]: when the target is at waypoint k on its first lap."""
        return self.leg_time * np.arange(self.count)

    def _wrapped(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.mod(t, self.lap_time)

    def position(self, t) -> np.ndarray:
        """p_T(t) [m], shape ``t.shape + (2,)``."""
        return self._spline(self._wrapped(t))

    def velocity(self, t) -> np.ndarray:
        """p_T'(t) [m/s], shape ``t.shape + (2,)`` (the spline's derivative)."""
        return self._spline(self._wrapped(t), 1)

    def acceleration(self, t) -> np.ndarray:
        """p_T''(t) [m/s^2], shape ``t.shape + (2,)`` (continuous: the spline is C^2)."""
        return self._spline(self._wrapped(t), 2)

    def sample(self, t) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) at t (the :class:`wheelsim.planning.paths.Path` interface)."""
        return self.position(t), self.velocity(t)

    def peak_distance(self, center=(0.0, 0.0), samples: int = 4000) -> float:
        """max_t |p_T(t) - center| over one lap, on a fine grid [m]."""
        t = np.linspace(0.0, self.lap_time, samples, endpoint=False)
        return float(np.max(np.linalg.norm(self.position(t) - np.asarray(center, float), axis=-1)))

    def speed_range(self, samples: int = 4000) -> tuple[float, float]:
        """(min, max) speed |p_T'| over one lap [m/s]."""
        t = np.linspace(0.0, self.lap_time, samples, endpoint=False)
        s = np.linalg.norm(self.velocity(t), axis=-1)
        return float(s.min()), float(s.max())


def ten_targets(
    center=(0.0, 0.0),
    radius: float = 1.0,
    zigzag: float = 0.2,
    leg_time: float = 2.0,
    start_angle: float = 0.0,
    count: int = 10,
) -> WaypointTarget:
    """The seed 000 target (module docstring): ``count`` waypoints on a zig-zag about ``center``.

    Waypoint k is center + rho_k [cos alpha_k, sin alpha_k], alpha_k = start_angle + 2 pi k / count,
    rho_k = radius (k even) or radius - zigzag (k odd). ``count`` must be even so the zig-zag closes.
    """
    if count < 4 or count % 2:
        raise ValueError("count must be an even number >= 4 (the zig-zag alternates)")
    if not 0 <= zigzag < radius:
        raise ValueError("need 0 <= zigzag < radius")
    k = np.arange(count)
    alpha = start_angle + 2.0 * np.pi * k / count
    rho = np.where(k % 2 == 0, radius, radius - zigzag)
    pts = np.asarray(center, float) + rho[:, None] * np.stack([np.cos(alpha), np.sin(alpha)], -1)
    return WaypointTarget(tuple(map(tuple, pts)), leg_time)
