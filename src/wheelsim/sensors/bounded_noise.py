"""A sensor of plant states with BOUNDED noise, for guaranteed (interval) estimation (seed 002).

Interval observers need |v| <= v̄ with a known v̄; Gaussian noise has no bound. Each reading is
y_i = x_{s_i} + v̄_i erf(n_i / √2) with n_i a standard normal of the run's stream: erf(n/√2) =
2 Φ(n) - 1 is uniform on (-1, 1), so the noise is uniform on (-v̄_i, v̄_i) and never leaves it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["BoundedNoiseSensor", "bounded_noise_kernel"]


@njit(cache=True, inline="always")
def bounded_noise_kernel(tick, t, state, params, noise, table, plant_state, measured):
    """y_i = x[s_i] + b_i erf(n_i/√2); params = [s (k), b (k)], noise n ~ N(0, I_k)."""
    k = measured.shape[0]
    for i in range(k):
        measured[i] = plant_state[int(params[i])] + params[k + i] * math.erf(noise[i] / math.sqrt(2.0))


class BoundedNoiseSensor(KernelBlockMixin):
    """Reads plant states ``states`` with uniform noise in (-bound, bound).

    Parameters
    ----------
    period
        Sample period [s].
    states
        Indices of the plant states read (e.g. [3, 4]: v and omega of the differential drive).
    bound
        Noise bound per reading (scalar or one per state).
    output, labels, unit, name
        Bus signal written and its description.
    """

    inputs = ("state",)
    kernel = staticmethod(bounded_noise_kernel)

    def __init__(self, period: float, states, bound, output: str = "velocity_measured", labels=None, unit: str = "",
                 name: str = "velocity_sensor") -> None:
        self.states = [int(s) for s in states]
        if not self.states or min(self.states) < 0:
            raise ValueError(f"bounded-noise sensor {name!r}: states must be nonnegative indices; got {states}")
        k = len(self.states)
        self.bound = np.broadcast_to(np.asarray(bound, dtype=float), (k,)).copy()
        if np.any(self.bound < 0) or not np.all(np.isfinite(self.bound)):
            raise ValueError(f"bounded-noise sensor {name!r}: bound must be finite and >= 0; got {bound}")
        self.name, self.period, self.latency, self.output = name, float(period), 0.0, output
        self.noise_size = k
        self.outputs = {output: SignalSpec((k,), unit, tuple(labels) if labels else tuple(f"s{s}" for s in self.states))}
        self.input_shapes = {"state": (max(self.states) + 1,)}

    def kernel_setup(self, batch: int) -> KernelSetup:
        params = np.broadcast_to(np.concatenate([np.array(self.states, float), self.bound]), (batch, 2 * len(self.states)))
        return KernelSetup(np.zeros((batch, 0)), np.ascontiguousarray(params), {self.output: np.zeros((batch, len(self.states)))})
