"""A known-in-advance disturbance added to a command: smooth steps and sines (seed 002's lumped disturbance).

d_c(t) = Σ_j a_jc S((t - t_j)/T_j) + Σ_k b_kc sin(2π f_k t + φ_k) per channel c, with the smooth
step S(s) = 0 (s <= 0), (1 - cos(π s))/2 (0 < s < 1), 1 (s >= 1), a step when T_j = 0. The block
outputs u + d (the plant's input) and d. Because the profile is a function of time only, it is
tabulated once for all runs (the kernel-block table). Its largest rate,
max|d_c'| <= Σ_j |a_jc| π/(2 T_j) + Σ_k 2π f_k |b_kc|, is :meth:`DisturbanceProfile.rate_bound`
(infinite with a sharp step): what a guaranteed observer of the disturbance must be told.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["DisturbanceProfile", "disturbance_profile_kernel"]


@njit(cache=True, inline="always")
def disturbance_profile_kernel(tick, t, state, params, noise, table, command, applied, disturbance):
    """applied = command + d(t), disturbance = d(t); d(t) is this tick's table row."""
    for c in range(applied.shape[0]):
        disturbance[c] = table[c]
        applied[c] = command[c] + table[c]


class DisturbanceProfile(KernelBlockMixin):
    """u + d(t) with d a sum of smooth steps and sines (module docstring), on C channels.

    Parameters
    ----------
    period
        Sample period [s].
    steps
        List of (time, rise_time, amplitudes (C,)).
    sines
        List of (frequency [Hz], phase [rad], amplitudes (C,)).
    channels
        Channel labels (their number is C).
    command, output, name, unit
        Bus signals: the command read, the sum written as ``output``, d as ``<output>_disturbance``.
    """

    kernel = staticmethod(disturbance_profile_kernel)

    def __init__(self, period: float, steps=(), sines=(), channels=("right", "left"), command: str = "torque_command",
                 output: str = "wheel_torque", name: str = "disturbance", unit: str = "") -> None:
        self.channels = tuple(channels)
        c = len(self.channels)
        self.steps = [(float(t0), float(rise), np.broadcast_to(np.asarray(a, float), (c,)).copy()) for t0, rise, a in steps]
        self.sines = [(float(f), float(ph), np.broadcast_to(np.asarray(a, float), (c,)).copy()) for f, ph, a in sines]
        if any(rise < 0 for _, rise, _ in self.steps):
            raise ValueError(f"disturbance {name!r}: a step's rise time must be >= 0")
        self.name, self.period, self.latency = name, float(period), 0.0
        self.command, self.output = command, output
        self.inputs = (command,)
        self.table_width = c
        self.outputs = {output: SignalSpec((c,), unit, self.channels),
                        f"{output}_disturbance": SignalSpec((c,), unit, self.channels)}
        self.input_shapes = {command: (c,)}

    def value(self, times: np.ndarray) -> np.ndarray:
        """d(t) at ``times``, (T, C)."""
        t = np.asarray(times, dtype=float)[:, None]
        out = np.zeros((t.shape[0], len(self.channels)))
        for t0, rise, a in self.steps:
            s = (t - t0) / rise if rise > 0 else np.where(t >= t0, 1.0, 0.0)
            shape = np.where(s <= 0, 0.0, np.where(s >= 1, 1.0, 0.5 * (1.0 - np.cos(np.pi * np.clip(s, 0, 1)))))
            out += a[None] * shape
        for f, ph, a in self.sines:
            out += a[None] * np.sin(2 * np.pi * f * t + ph)
        return out

    def rate_bound(self) -> np.ndarray:
        """Upper bound of |d_c'(t)| per channel (module docstring); inf with a sharp step."""
        out = np.zeros(len(self.channels))
        for _, rise, a in self.steps:
            out += np.abs(a) * np.pi / (2 * rise) if rise > 0 else np.where(a != 0, np.inf, 0.0)
        for f, _, a in self.sines:
            out += 2 * np.pi * f * np.abs(a)
        return out

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(self.value(times))

    def kernel_setup(self, batch: int) -> KernelSetup:
        c = len(self.channels)
        d0 = self.value(np.array([0.0]))[0]
        return KernelSetup(np.zeros((batch, 0)), np.zeros((batch, 0)),
                           {self.output: np.broadcast_to(d0, (batch, c)).copy(),
                            f"{self.output}_disturbance": np.broadcast_to(d0, (batch, c)).copy()})
