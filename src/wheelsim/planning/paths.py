"""Reference paths with analytic position and velocity.

Each path maps time t [s] (scalar or array) to the reference position p_d(t) and its velocity
p_d'(t), both of shape ``t.shape + (2,)``, for the trajectory controllers (seed 001 eq. 20 needs
x_d', y_d').

A loop that samples a path at many known times ahead of the run (the per-tick table of a kernel
block, :mod:`wheelsim.sim.protocols`) calls :meth:`Path.sample_each`: the same numbers, row by row,
as ``sample(t)`` at each of those times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Path", "Line", "Circle", "FigureEight"]


class Path:
    """Interface: ``position(t)`` and ``velocity(t)``, each ``t.shape + (2,)``."""

    def position(self, t) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def velocity(self, t) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def sample(self, t) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) at t; paths override it to share the work of the two."""
        return self.position(t), self.velocity(t)

    def sample_each(self, times) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) at each of ``times`` (T,), each (T, 2), row i bitwise equal to
        ``sample(float(times[i]))``.

        numpy does not always compute an array the way it computes each of its elements as a
        scalar (a float64 scalar's ``x ** 2`` is libm's ``pow``, an array's a multiplication), so
        this default samples one time at a time; paths whose array evaluation is elementwise equal
        override it with one vectorised call.
        """
        rows = [self.sample(float(t)) for t in np.asarray(times, dtype=float).reshape(-1)]
        if not rows:
            return np.zeros((0, 2)), np.zeros((0, 2))
        pos = np.array([np.broadcast_to(p, (2,)) for p, _ in rows], dtype=float)
        vel = np.array([np.broadcast_to(v, (2,)) for _, v in rows], dtype=float)
        return pos, vel


@dataclass(frozen=True)
class Line(Path):
    """Straight segment from ``start`` to ``end`` at cruise ``speed``, trapezoidal speed profile.

    With ``acceleration = inf`` the speed steps to ``speed`` at t = 0 and back to zero at the end.
    Otherwise it ramps at +-``acceleration``; a segment too short to reach ``speed`` gets a
    triangular profile with peak sqrt(acceleration * length).
    """

    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] = (2.0, 0.0)
    speed: float = 0.1
    acceleration: float = np.inf

    def __post_init__(self) -> None:
        if not self.speed > 0:
            raise ValueError("line speed must be positive")
        if not self.acceleration > 0:
            raise ValueError("line acceleration must be positive")
        if self.length == 0:
            raise ValueError("line start and end must differ")

    @property
    def length(self) -> float:
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    @property
    def direction(self) -> np.ndarray:
        return (np.asarray(self.end, float) - np.asarray(self.start, float)) / self.length

    def _profile(self, t, each: bool = False):
        """Arc length s(t) and speed s'(t) of the trapezoid.

        ``each``: ``t`` is an array of separate times and every element is computed as the scalar
        ``t`` would be (:meth:`Path.sample_each`): numpy squares a float64 scalar with libm's
        ``pow`` and an array with a multiplication, which differ in the last bit about once in a
        thousand; :func:`_square_each` squares each element as a scalar.
        """
        t = np.asarray(t, dtype=float)
        square = _square_each if each else _square
        L, a = self.length, self.acceleration
        if np.isinf(a):
            t_end = L / self.speed
            s = np.clip(self.speed * t, 0.0, L)
            ds = np.where((t >= 0) & (t < t_end), self.speed, 0.0)
            return s, ds
        v = min(self.speed, np.sqrt(a * L))
        t_ramp = v / a
        t_cruise = (L - v * t_ramp) / v
        t1, t2, t3 = t_ramp, t_ramp + t_cruise, 2 * t_ramp + t_cruise
        tc = np.clip(t, 0.0, t3)
        s = np.where(
            tc < t1,
            0.5 * a * square(tc),
            np.where(tc < t2, 0.5 * a * t1**2 + v * (tc - t1), L - 0.5 * a * square(t3 - tc)),
        )
        ds = np.where(tc < t1, a * tc, np.where(tc < t2, v, a * (t3 - tc)))
        ds = np.where((t > 0) & (t < t3), ds, 0.0)
        return s, ds

    def position(self, t) -> np.ndarray:
        s, _ = self._profile(t)
        return np.asarray(self.start, float) + s[..., None] * self.direction

    def velocity(self, t) -> np.ndarray:
        _, ds = self._profile(t)
        return ds[..., None] * self.direction

    def sample(self, t) -> tuple[np.ndarray, np.ndarray]:
        s, ds = self._profile(t)
        return np.asarray(self.start, float) + s[..., None] * self.direction, ds[..., None] * self.direction

    def sample_each(self, times) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Path.sample_each` in one vectorised pass (squares taken as for a scalar)."""
        s, ds = self._profile(np.asarray(times, dtype=float).reshape(-1), each=True)
        return np.asarray(self.start, float) + s[..., None] * self.direction, ds[..., None] * self.direction


@dataclass(frozen=True)
class Circle(Path):
    """Circle of ``radius`` about ``center`` at constant ``speed`` [m/s] (negative: clockwise).

    p_d(t) = c + R [cos(phi0 + w t), sin(phi0 + w t)],  w = speed / R.
    """

    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.5
    speed: float = 0.1
    phase: float = 0.0

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError("circle radius must be positive")

    def _angle(self, t):
        return self.phase + self.speed / self.radius * np.asarray(t, dtype=float)

    def position(self, t) -> np.ndarray:
        ang = self._angle(t)
        return np.asarray(self.center, float) + self.radius * np.stack([np.cos(ang), np.sin(ang)], -1)

    def velocity(self, t) -> np.ndarray:
        ang = self._angle(t)
        w = self.speed / self.radius
        return self.radius * w * np.stack([-np.sin(ang), np.cos(ang)], -1)

    def sample_each(self, times) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Path.sample_each` in one vectorised call (elementwise the scalar arithmetic)."""
        return self.sample(np.asarray(times, dtype=float).reshape(-1))


@dataclass(frozen=True)
class FigureEight(Path):
    """Lemniscate of Gerono: p_d(t) = c + [A sin(w t), (A/2) sin(2 w t)], w = 2 pi / period."""

    center: tuple[float, float] = (0.0, 0.0)
    amplitude: float = 1.0
    period: float = 60.0

    def __post_init__(self) -> None:
        if not self.amplitude > 0 or not self.period > 0:
            raise ValueError("figure-eight amplitude and period must be positive")

    def position(self, t) -> np.ndarray:
        w = 2 * np.pi / self.period
        t = np.asarray(t, dtype=float)
        A = self.amplitude
        return np.asarray(self.center, float) + np.stack([A * np.sin(w * t), 0.5 * A * np.sin(2 * w * t)], -1)

    def velocity(self, t) -> np.ndarray:
        w = 2 * np.pi / self.period
        t = np.asarray(t, dtype=float)
        A = self.amplitude
        return np.stack([A * w * np.cos(w * t), A * w * np.cos(2 * w * t)], -1)

    def sample_each(self, times) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Path.sample_each` in one vectorised call (elementwise the scalar arithmetic)."""
        return self.sample(np.asarray(times, dtype=float).reshape(-1))


def _square(x):
    """x ** 2 as numpy computes it for x (``pow`` for a scalar, a multiplication for an array)."""
    return x**2


def _square_each(x: np.ndarray) -> np.ndarray:
    """x ** 2 of every element as for a float64 scalar (libm ``pow``, which Python's float uses too)."""
    return np.array([v**2 for v in x.tolist()], dtype=float).reshape(x.shape)
