"""Report of the seed 001 speed-loop experiment: its step-response tables and response figures
(kept apart from the loop and its metrics, :mod:`wheelsim.experiments.speed_loop_tuning`).

``cases`` is the experiment's list of (name, T_c, acceleration) (``Loop.cases``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import plotting
from ..report import table

if TYPE_CHECKING:  # the experiment imports this module
    from .speed_loop_tuning import Config

__all__ = ["tables", "figures"]


def tables(outcome, cases: list[tuple[str, float, float]]) -> list[str]:
    """Per-case metrics of run 0, and the design numbers."""
    cfg: Config = outcome.scenario.config
    m = {k: float(v[0]) for k, v in outcome.metrics.items()}
    rows = []
    for name, tc, a in cases:
        def g(key, fmt="{:.3f}"):
            v = m.get(f"{name}.{key}", float("nan"))
            return fmt.format(v) if np.isfinite(v) else "-"

        rows.append([
            name, f"{tc:g}", "step" if not np.isfinite(a) else f"ramp {a:g}", g("kp"), g("time_constant"),
            g("rise_time"), g("overshoot_pct", "{:.2f}"), g("settling_time"), g("peak_voltage", "{:.2f}"),
            g("final_voltage", "{:.2f}"), g("voltage_peak_ratio", "{:.2f}"), f"{m['design.time_constant_plant'] / tc:.2f}",
        ])
    t1 = table(
        ["case", "T_c [s]", "reference", "K_p [V s/rad]", "63 % time [s]", "rise 10-90 [s]", "overshoot %",
         "settling 2 % [s]", "peak V", "final V", "peak/final", "T/T_c"],
        rows,
    )
    t1 = (
        f"Speed loop of the suspended motor (seed 001 secs. 2.3-2.4): step of {cfg.reference.speed:g} rad/s, "
        f"{cfg.sensor.type} sensor, PI at {cfg.controller.period * 1e3:g} ms, limit {float(cfg.motor.voltage_limit):.2f} V.\n"
        f"Design plant ({cfg.design.plant}): k = {m['design.dc_gain']:.4f} (rad/s)/V, T = T_I = {m['design.time_constant_plant']:.4f} s "
        f"(model: {m['design.model_dc_gain']:.4f}, {m['design.model_time_constant']:.4f}).\n" + t1
    )
    out = [t1]
    if cfg.verification.enabled:
        rows = []
        for tc in cfg.design.closed_loop_time_constants:
            tag = f"ideal_{cfg.design.case_tag(tc)}"
            rows.append([tag, f"{tc:g}", f"{m[f'{tag}.time_constant']:.4f}", f"{m[f'{tag}.time_constant_ratio']:.4f}",
                         f"{m[f'{tag}.first_order_deviation']:.4f}", f"{m[f'{tag}.voltage_kick_ratio']:.4f}"])
        out.append(
            f"Ideal sensor at {cfg.verification.period * 1e3:g} ms, step {cfg.verification.speed:g} rad/s: the design is first order.\n"
            + table(["case", "T_c [s]", "63 % time [s]", "ratio to T_c", "max abs(w/R - (1 - e^(-t/T_c)))", "V at step / (K_p R (1 + T_s/T_I))"], rows)
        )
    return out

def figures(outcome, folder: Path, cases: list[tuple[str, float, float]]) -> list[Path]:
    """Speed and voltage against time for every T_c, with and without the ramp."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    cfg: Config = outcome.scenario.config
    res = outcome.results["closed_loop"]
    cases = cases
    t = res.time
    tcs = cfg.design.closed_loop_time_constants
    fig, axes = plt.subplots(2, len(tcs), sharex=True, figsize=(4.2 * len(tcs), 6.5), squeeze=False)
    limit = float(cfg.motor.voltage_limit)
    for j, tc in enumerate(tcs):
        ax_w, ax_v = axes[0, j], axes[1, j]
        for i, (_name, tc_i, a) in enumerate(cases):
            if tc_i != tc:
                continue
            style = "-" if not np.isfinite(a) else "--"
            label = "step" if not np.isfinite(a) else f"ramp {a:g} rad/s^2"
            ax_w.plot(t, res["speed_reference.motor"][i], color="0.6", ls=style, lw=0.9)
            ax_w.plot(t, res["state.speed"][i], ls=style, lw=1.4, label=f"{label}: speed")
            ax_v.plot(t, res["voltage.motor"][i], ls=style, lw=1.2, label=label)
        R = cfg.reference.speed
        ts = cfg.reference.step_time
        ax_w.plot(t, np.where(t >= ts, R * (1 - np.exp(-(t - ts) / tc)), 0.0), "k:", lw=1.0, label="designed 1 - e^(-t/T_c)")
        ax_v.axhline(limit, color="r", lw=0.8, ls=":", label="voltage limit")
        ax_w.set_title(f"T_c = {tc:g} s (T/T_c = {float(outcome.metrics['design.time_constant_plant'][0]) / tc:.2f})")
        ax_w.set_ylabel("speed [rad/s]")
        ax_v.set_ylabel("voltage [V]")
        ax_v.set_xlabel("time [s]")
        for ax in (ax_w, ax_v):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="x-small", loc="lower right")
    fig.suptitle("suspended motor, PI by direct synthesis: the voltage jump K_p R at a step, removed by a ramp")
    fig.tight_layout()
    return [plotting.save(fig, Path(folder) / "speed_loop_responses.png")]
