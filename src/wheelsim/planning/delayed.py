"""A reference path started late: p(t) = inner.p(t - delay), the start point before.

The straight-line tests of seed 001 (Table 3) hold the robot at rest before the reference moves, so
a scanner sees it standing; a block given ``start_delay`` follows its path through this wrapper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .paths import Path as ReferencePath

__all__ = ["Delayed"]


@dataclass(frozen=True)
class Delayed(ReferencePath):
    """A path started ``delay`` seconds late: p(t) = inner.p(t - delay) (the start point before)."""

    inner: ReferencePath
    delay: float

    def position(self, t) -> np.ndarray:
        return self.inner.position(np.asarray(t, dtype=float) - self.delay)

    def velocity(self, t) -> np.ndarray:
        return self.inner.velocity(np.asarray(t, dtype=float) - self.delay)

    def sample(self, t):
        return self.inner.sample(np.asarray(t, dtype=float) - self.delay)

    def sample_each(self, times):
        """The inner path's :meth:`~wheelsim.planning.paths.Path.sample_each` at ``times - delay``
        (a subtraction, elementwise the same on an array as on each scalar)."""
        return self.inner.sample_each(np.asarray(times, dtype=float).reshape(-1) - self.delay)
