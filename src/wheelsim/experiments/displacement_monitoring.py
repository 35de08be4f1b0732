"""Odometry-vs-LIDAR displacement monitoring: the reusable parts of seed 001's Table 3 tests.

A straight-line test's timeline and measurement windows, the scanner's view of a moving target,
and the two errors of the tests (the test's reference starts late through
:class:`wheelsim.planning.delayed.Delayed`). :mod:`wheelsim.experiments.displacement_tests` builds the seed's experiment on them.

Notes
-----
Two errors are kept apart (REFERENCES.md, seed 001):

* MONITORING error: what a mode measured against the true displacement (or speed) of the same run,
  e_mon,x = 100 |x_meas - x_true| / |x_true| [%];
* TRACKING error: the true displacement against the intended one,
  e_trk,x = 100 |x_true - x_intended| / |x_intended| [%].

The seed's table prints signed errors (manual - measured) / manual; :func:`percent_error` gives
those for the text table.

See Also
--------
wheelsim.experiments.displacement_tests : the experiment (schema, loop, tables and figures).
wheelsim.sensors.lidar : the simulated scanner and its segmentation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..planning.paths import Line
from ..sensors.lidar import LidarScanner, Room, segment_target

__all__ = [
    "TestTimeline",
    "percent_error",
    "monitoring_error",
    "tracking_error",
    "interpolate_poses",
    "lidar_track",
]


@dataclass(frozen=True)
class TestTimeline:
    """When a test's reference moves and which windows the measurements use [s].

    The reference starts at ``start`` and ends at ``stop``; its speed plateau is
    [``cruise_start``, ``cruise_end``] (empty for a triangular profile). The speed window is the
    plateau minus ``delay`` at its start (the speed loop's transient); when that leaves less than
    ``min_window``, it is the ``min_window`` centred on the reference's speed peak instead.
    """

    start: float
    stop: float
    cruise_start: float
    cruise_end: float
    duration: float
    delay: float
    min_window: float
    rest_window: float

    @classmethod
    def of(cls, line: Line, rest_before: float, rest_after: float, delay: float, min_window: float,
           rest_window: float, dt: float) -> "TestTimeline":
        v = min(line.speed, math.sqrt(line.acceleration * line.length)) if math.isfinite(line.acceleration) else line.speed
        ramp = v / line.acceleration if math.isfinite(line.acceleration) else 0.0
        cruise = (line.length - v * ramp) / v
        start = rest_before
        total = rest_before + 2 * ramp + cruise + rest_after
        steps = math.ceil(total / dt - 1e-9)
        return cls(start, start + 2 * ramp + cruise, start + ramp, start + ramp + cruise, steps * dt, delay,
                   min_window, rest_window)

    @property
    def speed_window(self) -> tuple[float, float]:
        t0, t1 = self.cruise_start + self.delay, self.cruise_end
        if t1 - t0 >= self.min_window:
            return t0, t1
        mid = 0.5 * (self.cruise_start + self.cruise_end)
        return mid - 0.5 * self.min_window, mid + 0.5 * self.min_window

    @property
    def initial_rest(self) -> tuple[float, float]:
        """Window before the motion in which the scanner fixes are averaged."""
        return max(0.0, self.start - self.rest_window), self.start

    @property
    def final_rest(self) -> tuple[float, float]:
        """Last ``rest_window`` seconds of the run."""
        return self.duration - self.rest_window, self.duration


def percent_error(measured, reference):
    """Seed 001 Table 3's signed error 100 (reference - measured) / reference [%]."""
    reference = np.asarray(reference, dtype=float)
    return 100.0 * (reference - np.asarray(measured, dtype=float)) / reference


def monitoring_error(measured, truth):
    """100 |measured - truth| / |truth| [%]: how well a mode measured what really happened."""
    return np.abs(percent_error(measured, truth))


def tracking_error(truth, intended):
    """100 |truth - intended| / |intended| [%]: how well the robot did what it was asked."""
    return np.abs(percent_error(truth, intended))


def interpolate_poses(time: np.ndarray, poses: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Linear interpolation of recorded poses (B, T, k) at times ``at`` (K,) -> (B, K, k)."""
    idx = np.clip(np.searchsorted(time, at, side="right") - 1, 0, len(time) - 2)
    w = ((at - time[idx]) / (time[idx + 1] - time[idx]))[None, :, None]
    return poses[:, idx] * (1.0 - w) + poses[:, idx + 1] * w


def lidar_track(scanner: LidarScanner, room: Room, target, times: np.ndarray, poses: np.ndarray,
                rngs, background_scans: int, threshold: float, max_gap: int, max_jump: float,
                chunk: int = 256) -> dict[str, np.ndarray]:
    """Scan a moving target and segment it: the scanner's view of one batch of runs.

    Parameters
    ----------
    scanner, room, target
        Geometry (:mod:`wheelsim.sensors.lidar`).
    times : (K,) array
        Scan time stamps [s].
    poses : (B, K, 3) array
        True robot poses at those times.
    rngs
        One generator per run; each draws its background scans first, then its scans in order.
    background_scans
        Empty-room scans averaged into the background.

    Returns
    -------
    dict with ``fix`` (B, K, 2) mean target point per scan (NaN: not found), ``n_points`` (B, K),
    ``target`` (B, K, 2) true target reference point, ``background`` (B, N).
    """
    batch, n_scans = poses.shape[:2]
    empty = scanner.ideal_ranges(room)
    background = np.stack([
        scanner.measure(np.broadcast_to(empty, (background_scans, scanner.n_beams))[None], [g])[0].mean(axis=0)
        for g in rngs
    ])
    fix = np.empty((batch, n_scans, 2))
    count = np.empty((batch, n_scans), dtype=np.int64)
    for b, g in enumerate(rngs):
        for k0 in range(0, n_scans, chunk):
            sl = slice(k0, min(k0 + chunk, n_scans))
            ideal = scanner.ideal_ranges(room, target, poses[b, sl])
            ranges = scanner.measure(ideal[None], [g])[0]
            fix[b, sl], count[b, sl] = segment_target(scanner, ranges, background[b], threshold, max_gap, max_jump)
    return {"fix": fix, "n_points": count, "target": target.centre(poses), "background": background}

