"""Step-response metrics of batched runs: rise time, overshoot, settling, the 63 % time and the voltage.

Used by seed 001's speed-loop experiment (:mod:`wheelsim.experiments.speed_loop_tuning`); the
definitions are in :func:`step_response_metrics`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["first_crossing", "step_response_metrics"]


def first_crossing(time: np.ndarray, y: np.ndarray, level: float, start: float) -> float:
    """First time >= start at which y reaches ``level`` (linear interpolation), NaN if never."""
    idx = np.flatnonzero((time >= start) & (y >= level))
    if idx.size == 0:
        return float("nan")
    j = int(idx[0])
    if j == 0 or time[j - 1] < start or y[j - 1] >= level:
        return float(time[j])
    return float(time[j - 1] + (level - y[j - 1]) / (y[j] - y[j - 1]) * (time[j] - time[j - 1]))


def step_response_metrics(
    time: np.ndarray,
    speed: np.ndarray,
    voltage: np.ndarray,
    final_value,
    step_time: float,
    closed_loop_time_constant=None,
    band: float = 0.02,
    final_window: float = 0.5,
) -> dict[str, np.ndarray]:
    """Step-response metrics of every run, each (B,), from the speed and voltage (B, T).

    With R = ``final_value`` and t_s = ``step_time``:

    - ``rise_time``: t(0.9 R) - t(0.1 R), first crossings, linear interpolation [s];
    - ``overshoot_pct``: 100 max(0, max w - R) / R [%];
    - ``settling_time``: from t_s until w stays within +-``band`` R of R (2 %); NaN if the record
      ends outside the band [s];
    - ``time_constant``: t((1 - e^-1) R) - t_s, the 63.2 % time [s];
    - ``peak_voltage``: max |V| [V]; ``final_voltage``: mean V over the last ``final_window`` s [V];
    - ``step_voltage``: V at the first sample at or after t_s, the controller's answer to the step
      (K_p R (1 + T_s / T_I) for an unclipped PI of eq. 13 starting from rest) [V];
    - ``voltage_peak_ratio``: peak / final voltage (T / T_c for an unclipped direct-synthesis step);
    - with ``closed_loop_time_constant`` T_c: ``time_constant_ratio`` = time_constant / T_c and
      ``first_order_deviation`` = max over t >= t_s of |w / R - (1 - exp(-(t - t_s) / T_c))|.
    """
    time = np.asarray(time, dtype=float)
    speed = np.atleast_2d(speed)
    voltage = np.atleast_2d(voltage)
    B = speed.shape[0]
    R = np.broadcast_to(np.asarray(final_value, dtype=float), (B,))
    out = {k: np.full(B, np.nan) for k in ("rise_time", "overshoot_pct", "settling_time", "time_constant")}
    for b in range(B):
        w = speed[b] / R[b]
        t10 = first_crossing(time, w, 0.1, step_time)
        t90 = first_crossing(time, w, 0.9, step_time)
        out["rise_time"][b] = t90 - t10
        out["overshoot_pct"][b] = 100 * max(0.0, float(np.max(w[time >= step_time])) - 1.0)
        outside = np.flatnonzero((np.abs(w - 1.0) > band) & (time >= step_time))
        if outside.size == 0:
            out["settling_time"][b] = 0.0
        elif outside[-1] + 1 < time.size:
            out["settling_time"][b] = time[outside[-1] + 1] - step_time
        out["time_constant"][b] = first_crossing(time, w, 1 - np.exp(-1.0), step_time) - step_time
    out["peak_voltage"] = np.max(np.abs(voltage), axis=1)
    out["step_voltage"] = voltage[:, int(np.flatnonzero(time >= step_time - 1e-12)[0])]
    out["final_voltage"] = np.mean(voltage[:, time >= time[-1] - final_window], axis=1)
    out["voltage_peak_ratio"] = out["peak_voltage"] / np.abs(out["final_voltage"])
    if closed_loop_time_constant is not None:
        tc = np.broadcast_to(np.asarray(closed_loop_time_constant, dtype=float), (B,))
        out["time_constant_ratio"] = out["time_constant"] / tc
        sel = time >= step_time
        ideal = 1 - np.exp(-(time[sel][None, :] - step_time) / tc[:, None])
        out["first_order_deviation"] = np.max(np.abs(speed[:, sel] / R[:, None] - ideal), axis=1)
    return out
