"""An ideal speed sensor: one plant state read exactly at each tick (no quantisation, noise or delay).

The reference against which the Hall encoder (:mod:`wheelsim.sensors.encoder`) is judged: with it
seed 001's speed loop (secs. 2.3-2.4) is the first-order design exactly. A kernel block
(:mod:`wheelsim.sim.protocols`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["IdealSpeedSensor", "ideal_speed_kernel"]


@njit(cache=True, inline="always")
def ideal_speed_kernel(tick, t, state, params, noise, table, x, speed):
    """Kernel of :class:`IdealSpeedSensor`: speed = x[i], params = [i] (the state index)."""
    speed[0] = x[int(params[0])]


class IdealSpeedSensor(KernelBlockMixin):
    """Reads the plant's speed state exactly at each tick (no quantisation, no delay)."""

    inputs = ("state",)
    kernel = staticmethod(ideal_speed_kernel)

    def __init__(self, period: float, speed_state: int = 0, name: str = "ideal_speed_sensor",
                 output: str = "speed_measured") -> None:
        self.period = float(period)
        self.latency = 0.0
        self.name = name
        self.output = output
        self.speed_state = int(speed_state)
        self.outputs = {output: SignalSpec((1,), "rad/s", ("motor",))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.full((batch, 1), float(self.speed_state)),
                           {self.output: np.zeros((batch, 1))})
