"""Discrete PI speed controller with direct-synthesis tuning (seed 001 eqs. 11-16, corrected).

Positional PI, backward-rectangle integral (seed 001 eqs. 12-13 as corrected in REFERENCES.md; the
printed "(e[n] - e[n-1])" is wrong):

    u_p[n] = K_p e[n]
    u_i[n] = u_i[n-1] + K_p T_s e[n] / T_I
    u[n]   = sat(u_p[n] + u_i[n]),   sat(.) = clip to [-V_max, V_max]

Anti-windup by conditional integration: when the unsaturated output is beyond the limit and the
error would drive it further out, the integral is not updated (u_i[n] = u_i[n-1]); Astrom &
Hagglund, *Advanced PID Control* (2006), sec. 3.5.

Direct synthesis for a first-order plant k / (T s + 1) and a desired closed loop 1 / (T_c s + 1)
(seed 001 eqs. 14-16; Seborg et al., *Process Dynamics and Control*, sec. 12.2):

    K_p = T / (k T_c),     T_I = T.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import vector_view

__all__ = ["direct_synthesis", "pi_step", "pi_step_run", "pi_kernel", "PIController"]


def direct_synthesis(gain: float, time_constant: float, closed_loop_time_constant: float) -> tuple[float, float]:
    """PI gains (K_p, T_I) placing a first-order plant's closed loop at T_c (seed 001 eqs. 14-15).

    Parameters
    ----------
    gain
        Plant static gain k (seed 001 eq. 16: output / input), e.g. (rad/s)/V.
    time_constant
        Plant time constant T [s].
    closed_loop_time_constant
        Desired closed-loop time constant T_c [s].
    """
    if not gain > 0 or not time_constant > 0 or not closed_loop_time_constant > 0:
        raise ValueError("direct synthesis needs a positive gain, time constant and closed-loop time constant")
    return time_constant / (gain * closed_loop_time_constant), time_constant


@njit(cache=True, inline="always")
def pi_step_run(reference, measurement, integral, kp, ti, sample_period, limit, output):
    """One PI step for ONE run, every array (C,), in place: per channel (seed 001 eqs. 12-13, corrected)

        e = r - y,   u_i[n] = u_i[n-1] + K_p T_s e / T_I,   u[n] = sat(K_p e + u_i[n]),

    with u_i[n] = u_i[n-1] when the unsaturated output is beyond ``limit`` and e drives it further
    (conditional integration). The batched :func:`pi_step` and the block's :func:`pi_kernel` loop
    over runs calling this, so they all evaluate the same expressions.
    """
    for c in range(reference.shape[0]):
        e = reference[c] - measurement[c]
        up = kp[c] * e
        ui = integral[c] + kp[c] * sample_period * e / ti[c]
        raw = up + ui
        lim = limit[c]
        if (raw > lim and e > 0.0) or (raw < -lim and e < 0.0):
            ui = integral[c]
            raw = up + ui
        integral[c] = ui
        output[c] = min(max(raw, -lim), lim)


@njit(cache=True)
def pi_step(reference, measurement, integral, kp, ti, sample_period, limit, output):
    """One PI step for every run and channel, in place (module docstring equations).

    All arrays are (B, C); ``integral`` holds u_i[n-1] on entry and u_i[n] on exit, ``output``
    receives the saturated u[n].
    """
    for b in range(reference.shape[0]):
        pi_step_run(reference[b], measurement[b], integral[b], kp[b], ti[b], sample_period, limit[b], output[b])


@njit(cache=True, inline="always")
def pi_kernel(tick, t, state, params, noise, table, reference, measurement, output):
    """Kernel of :class:`PIController` for one run (contract: :mod:`wheelsim.sim.protocols`).

    :func:`pi_step_run` with the anti-windup test at ``limit_test`` (V_max, or inf when
    anti-windup is off), then u = sat(u) at V_max (a no-op with anti-windup on).
    params = [T_s, K_p (C), T_I (C), limit_test (C), V_max (C)]; state = [u_i (C)].
    """
    n_chan = output.shape[0]
    kp = vector_view(params, 1, n_chan)
    ti = vector_view(params, 1 + n_chan, n_chan)
    limit_test = vector_view(params, 1 + 2 * n_chan, n_chan)
    limit = vector_view(params, 1 + 3 * n_chan, n_chan)
    pi_step_run(reference, measurement, state, kp, ti, params[0], limit_test, output)
    for c in range(n_chan):
        output[c] = min(max(output[c], -limit[c]), limit[c])


class PIController(KernelBlockMixin):
    """Batched discrete PI on C channels (two wheels by default), one block of the engine.

    Parameters
    ----------
    kp, ti
        K_p and T_I; scalars, per channel (C,), or per run and channel (B, C).
    period
        Sample period T_s [s].
    limit
        Output saturation V_max (same broadcasting).
    reference, measurement, output
        Bus signal names.
    channels
        Channel labels.
    anti_windup
        Conditional integration on (default) or off.

    In a loop it runs its kernel, :func:`pi_kernel`; :meth:`step` runs the same kernel outside one.
    """

    kernel = staticmethod(pi_kernel)

    def __init__(
        self,
        kp,
        ti,
        period: float,
        limit=np.inf,
        reference: str = "wheel_speed_reference",
        measurement: str = "wheel_speed_measured",
        output: str = "voltage",
        channels: tuple[str, ...] = ("right", "left"),
        anti_windup: bool = True,
        name: str = "speed_pi",
        unit: str = "V",
    ) -> None:
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.kp, self.ti, self.limit = kp, ti, limit
        if np.any(np.asarray(ti) <= 0):
            raise ValueError("PI integral time T_I must be positive")
        self.anti_windup = anti_windup
        self.reference, self.measurement, self.output = reference, measurement, output
        self.channels = tuple(channels)
        self.inputs = (reference, measurement)
        self.outputs = {output: SignalSpec((len(channels),), unit, self.channels)}
        #: shape each input signal must have (checked when the loop is built)
        self.input_shapes = {reference: (len(self.channels),), measurement: (len(self.channels),)}

    @property
    def integral(self) -> np.ndarray | None:
        """u_i of every run and channel (B, C), a view of the kernel state (None before :meth:`reset`)."""
        return getattr(self, "_kstate", None)

    def _param(self, value, batch: int) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(value, dtype=float), (batch, len(self.channels))))

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Zero integrals of ``batch`` runs and their gains and limits; the layout of :func:`pi_kernel`."""
        kp, ti, lim = self._param(self.kp, batch), self._param(self.ti, batch), self._param(self.limit, batch)
        # without anti-windup the conditional test never fires: an infinite internal limit
        lim_test = lim if self.anti_windup else np.full_like(lim, np.inf)
        params = np.hstack([np.full((batch, 1), self.period), kp, ti, lim_test, lim])
        n = len(self.channels)
        return KernelSetup(np.zeros((batch, n)), params, {self.output: np.zeros((batch, n))})

    def step(self, reference: np.ndarray, measurement: np.ndarray) -> np.ndarray:
        """Advance one sample with the given (B, C) reference and measurement; return u[n]."""
        return self.update(0.0, None, {self.reference: reference, self.measurement: measurement})[self.output]
