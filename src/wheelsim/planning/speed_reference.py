"""A speed step with an optional acceleration ramp: the reference of seed 001's speed loop (secs. 2.3-2.4).

    w_ref(t) = 0                          for t < t_s,
    w_ref(t) = min(R, a (t - t_s))        for t >= t_s,

per run (amplitude R and acceleration a may differ between runs); a = inf is the plain step.
A kernel block (:mod:`wheelsim.sim.protocols`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin, batched_stepper
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["SpeedReference", "speed_reference_kernel"]


@njit(cache=True, inline="always")
def speed_reference_kernel(tick, t, state, params, noise, table, reference):
    """Kernel of :class:`SpeedReference` for one run (module docstring).

    elapsed = (tick - n_s) T; 0 before the step, else min(R, a elapsed) (a elapsed = inf when a is
    infinite; min as numpy's: NaN propagates, a tie gives the second argument).
    params = [R, a, n_s, T].
    """
    elapsed = (tick - params[2]) * params[3]
    if elapsed < 0:
        reference[0] = 0.0
        return
    amplitude = params[0]
    acceleration = params[1]
    ramp = acceleration * elapsed if math.isfinite(acceleration) else math.inf
    reference[0] = amplitude if (amplitude < ramp or amplitude != amplitude) else ramp


class SpeedReference(KernelBlockMixin):
    """Speed reference of every run: 0 before ``step_time``, then min(R, a (t - step_time)).

    ``acceleration`` a = inf gives the plain step. Per-run ``amplitude`` R and ``acceleration``
    are (B,) arrays (or scalars). ``step_time`` must be a whole number of periods.

    In a loop it runs its kernel, :func:`speed_reference_kernel`; :meth:`value` evaluates the same
    kernel at any tick.
    """

    inputs: tuple[str, ...] = ()
    kernel = staticmethod(speed_reference_kernel)

    def __init__(self, amplitude, acceleration, step_time: float, period: float, name: str = "speed_reference",
                 output: str = "speed_reference") -> None:
        self.amplitude = np.atleast_1d(np.asarray(amplitude, dtype=float))
        self.acceleration = np.atleast_1d(np.asarray(acceleration, dtype=float))
        if np.any(self.acceleration <= 0):
            raise ValueError("the reference acceleration must be positive (inf for a step)")
        self.period = float(period)
        self.latency = 0.0
        self.name = name
        self.output = output
        n = round(step_time / self.period)
        if n < 0 or abs(n * self.period - step_time) > 1e-9 * max(1.0, step_time):
            raise ValueError(f"step_time = {step_time!r} s is not a whole multiple of the period {period!r} s")
        self.step_tick = n
        self.outputs = {output: SignalSpec((1,), "rad/s", ("motor",))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        """R, a, the step's tick and T of ``batch`` runs (:func:`speed_reference_kernel`); 0 before the first tick."""
        params = np.column_stack([np.broadcast_to(self.amplitude, (batch,)), np.broadcast_to(self.acceleration, (batch,)),
                                  np.full(batch, float(self.step_tick)), np.full(batch, self.period)])
        return KernelSetup(np.zeros((batch, 0)), np.ascontiguousarray(params), {self.output: np.zeros((batch, 1))})

    def value(self, tick: int, batch: int) -> np.ndarray:
        """The reference at an integer tick, (B, 1): the kernel evaluated there."""
        setup = self.kernel_setup(batch)
        out = np.zeros((batch, 1))
        step = batched_stepper(self.kernel, 0, 1)
        step(int(tick), float(tick) * self.period, setup.state, setup.params, np.zeros((batch, 0)), np.zeros(0), out)
        return out
