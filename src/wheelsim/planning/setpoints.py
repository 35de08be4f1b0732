"""Piecewise-constant setpoints: a reference that holds a value and steps at given times.

``Setpoint(values, times)`` writes r(t) = values[k] for times[k] <= t < times[k+1] (values[0]
before times[1]; times[0] must be 0), the same in every run: a step test, a staircase, a constant.
A kernel block (:mod:`wheelsim.sim.protocols`) whose per-tick table is r at the tick times.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["Setpoint", "setpoint_kernel"]


@njit(cache=True, inline="always")
def setpoint_kernel(tick, t, state, params, noise, table, out):
    """Kernel of :class:`Setpoint`: out = the table row (r at this tick)."""
    for i in range(out.shape[0]):
        out[i] = table[i]


class Setpoint(KernelBlockMixin):
    """A piecewise-constant reference (module docstring).

    Parameters
    ----------
    values
        (K, C) levels, or (C,) for a constant.
    times
        (K,) switching times [s], increasing, times[0] = 0; default [0] (a constant).
    period
        Sample period [s].
    output, unit, labels
        The bus signal written, its unit and its channel labels.
    """

    kernel = staticmethod(setpoint_kernel)
    inputs: tuple[str, ...] = ()

    def __init__(self, values, period: float, times: Sequence[float] = (0.0,), output: str = "setpoint",
                 unit: str = "", labels: Sequence[str] = (), name: str = "setpoint") -> None:
        levels = np.asarray(values, dtype=float)
        if levels.ndim == 1:
            levels = levels[None, :]
        t = np.asarray(times, dtype=float)
        if levels.ndim != 2 or t.ndim != 1 or t.shape[0] != levels.shape[0]:
            raise ValueError(f"values must be (K, C) with one row per switching time; got {levels.shape} and {t.shape} times")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(levels)):
            raise ValueError("times must start at 0 and increase, and every value must be finite")
        if labels and len(labels) != levels.shape[1]:
            raise ValueError("one label per setpoint channel")
        self.levels, self.times = levels, t
        self.name, self.period, self.latency = name, float(period), 0.0
        self.output = output
        self.outputs = {output: SignalSpec((levels.shape[1],), unit, tuple(labels))}
        self.table_width = levels.shape[1]

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.zeros((batch, 0)),
                           {self.output: np.broadcast_to(self.levels[0], (batch, self.levels.shape[1])).copy()})

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """r at ``times``: the level of the last switching time <= t."""
        k = np.searchsorted(self.times, np.asarray(times, dtype=float), side="right") - 1
        return self.levels[np.clip(k, 0, None)]
