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

from collections.abc import Mapping

import numpy as np
from numba import njit

from ..sim.protocols import SignalSpec

__all__ = ["direct_synthesis", "pi_step", "PIController"]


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


@njit(cache=True)
def pi_step(reference, measurement, integral, kp, ti, sample_period, limit, output):
    """One PI step for every run and channel, in place (module docstring equations).

    All arrays are (B, C); ``integral`` holds u_i[n-1] on entry and u_i[n] on exit, ``output``
    receives the saturated u[n].
    """
    n_batch, n_chan = reference.shape
    for b in range(n_batch):
        for c in range(n_chan):
            e = reference[b, c] - measurement[b, c]
            up = kp[b, c] * e
            ui = integral[b, c] + kp[b, c] * sample_period * e / ti[b, c]
            raw = up + ui
            lim = limit[b, c]
            if (raw > lim and e > 0.0) or (raw < -lim and e < 0.0):
                ui = integral[b, c]
                raw = up + ui
            integral[b, c] = ui
            output[b, c] = min(max(raw, -lim), lim)


class PIController:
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
    """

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
        self.integral = None

    def _param(self, value, batch: int) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(value, dtype=float), (batch, len(self.channels))))

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        self.integral = np.zeros((batch, len(self.channels)))
        self._kp = self._param(self.kp, batch)
        self._ti = self._param(self.ti, batch)
        lim = self._param(self.limit, batch)
        # without anti-windup the conditional test never fires: an infinite internal limit
        self._lim_test = lim if self.anti_windup else np.full_like(lim, np.inf)
        self._lim = lim
        self._out = np.zeros((batch, len(self.channels)))
        return {self.output: self._out.copy()}

    def step(self, reference: np.ndarray, measurement: np.ndarray) -> np.ndarray:
        """Advance one sample with the given (B, C) reference and measurement; return u[n]."""
        ref = np.ascontiguousarray(reference, dtype=float)
        meas = np.ascontiguousarray(measurement, dtype=float)
        pi_step(ref, meas, self.integral, self._kp, self._ti, self.period, self._lim_test, self._out)
        if not self.anti_windup:
            np.clip(self._out, -self._lim, self._lim, out=self._out)
        return self._out.copy()

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {self.output: self.step(bus[self.reference], bus[self.measurement])}
