"""Additive white Gaussian noise on a bus signal: z = x + sigma n, n ~ N(0, I).

A kernel block (:mod:`wheelsim.sim.protocols`): each tick draws one standard normal per component
of the signal from the run's own stream (component = the block's name), so a run's noise does
not depend on its batch. Seed 001 sec. 3.4 finds the measured signals noisy (the PWM of the
H-bridges); the signal-filtering experiment adds this noise to the Hall encoder's speed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["AdditiveNoise", "additive_noise_kernel"]


@njit(cache=True, inline="always")
def additive_noise_kernel(tick, t, state, params, noise, table, signal, noisy):
    """Kernel of :class:`AdditiveNoise`: z_i = x_i + sigma n_i (flattened C-order), params = [sigma]."""
    for i in range(noisy.shape[0]):
        noisy[i] = signal[i] + params[0] * noise[i]


class AdditiveNoise(KernelBlockMixin):
    """z = signal + std * n, n ~ N(0, 1) drawn per run and sample from that run's own generator.

    Parameters
    ----------
    signal, output
        Bus signal read and the noisy copy written.
    std
        sigma, in the signal's unit; 0 passes the signal through (the stream is drawn all the same).
    period
        Sample period [s].
    shape
        Shape of the signal per run; one normal per component and tick.
    unit, name
        Unit of the output and block name (which selects the random stream).
    """

    kernel = staticmethod(additive_noise_kernel)

    def __init__(self, signal: str, output: str, std: float, period: float, shape=(1,), unit: str = "", name: str = "noise") -> None:
        self.signal, self.output = signal, output
        self.std = float(std)
        if not (math.isfinite(self.std) and self.std >= 0):
            raise ValueError("the noise standard deviation must be finite and non-negative")
        self.shape = tuple(shape)
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.inputs = (signal,)
        self.outputs = {output: SignalSpec(self.shape, unit)}
        #: standard normals drawn per tick and run: one per component
        self.noise_size = int(math.prod(self.shape))

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.full((batch, 1), self.std),
                           {self.output: np.zeros((batch,) + self.shape)})
