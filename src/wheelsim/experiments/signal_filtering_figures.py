"""Figures of the seed 001 signal-filtering experiment (kept apart from its computations).

Seed 001 Figs. 6 and 7 (raw, Kalman, first-order and true current and speed), the raw current's
periodogram with both filters' steady-state responses, and the per-run errors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plotting
from .signal_filtering_schema import SIGNALS, Config, recorded_series

__all__ = ["figures"]


def figures(outcome, folder: Path) -> list[Path]:
    """Figs. 6 and 7 of the seed (run 0), the current's spectrum, and the per-run errors."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    result = outcome.results["filtering"]
    cfg: Config = outcome.scenario.config
    t = result.time
    files = []
    start = cfg.analysis.steady_state_start
    windows = {  # (x range, panel title) of each panel
        "current": [((0, t[-1]), None), ((0, 1.0), "start of the record")],
        "speed": [((0, t[-1]), None), ((0, 2.5), "start of the record"),
                  ((start, min(t[-1], start + 2.0)), "steady state")],
    }
    titles = {"current": f"Fig. 6: motor current at {cfg.motor.voltage:.2f} V (PWM {cfg.motor.pwm}), run 0",
              "speed": f"Fig. 7: wheel speed at {cfg.motor.voltage:.2f} V (PWM {cfg.motor.pwm}), run 0"}
    for number, (signal, (raw, unit)) in zip((6, 7), SIGNALS.items()):
        panels = windows[signal]
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 3.1 * len(panels)))
        series = [(recorded_series(result, raw)[0], dict(color="tab:blue", lw=0.8, label="measured (raw)")),
                  (recorded_series(result, f"{signal}_kalman")[0], dict(color="tab:red", lw=1.4, label="scalar Kalman")),
                  (recorded_series(result, f"{signal}_lowpass")[0], dict(color="goldenrod", lw=1.4, label=f"first order, tau = {cfg.filters.lowpass_time_constant} s")),
                  (recorded_series(result, f"{signal}_true")[0], dict(color="black", lw=1.0, ls="--", label="true"))]
        for ax, ((lo, hi), subtitle) in zip(axes, panels):
            inside = (t >= lo - 1e-9) & (t <= hi + 1e-9)
            for values, style in series:
                ax.plot(t[inside], values[inside], **style)
            ax.set_xlim(lo, hi)
            ax.set_ylabel(f"{signal} [{unit}]")
            ax.grid(True, alpha=0.3)
            if subtitle:
                ax.set_title(subtitle, fontsize="small")
        axes[0].axvspan(start, t[-1], color="0.9", zorder=-1, label="steady-state window")
        axes[0].legend(loc="lower right", fontsize="small", ncol=2)
        axes[0].set_title(titles[signal])
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        files.append(plotting.save(fig, folder / f"fig{number}_{signal}.png"))
    files.append(plotting.save(_spectrum_figure(outcome), folder / "current_spectrum.png"))
    files.append(plotting.save(_runs_figure(outcome), folder / "monte_carlo_errors.png"))
    return files

def _spectrum_figure(outcome):
    """Periodogram of the raw steady-state current and both filters' steady-state gains."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    result = outcome.results["filtering"]
    cfg: Config = outcome.scenario.config
    m = outcome.metrics
    ts = cfg.sampling.period
    steady = result.time >= cfg.analysis.steady_state_start - 1e-12
    z = recorded_series(result, "current_measured")[0, steady]
    x = (z - z.mean()) * np.hanning(z.size)
    n = 64 * z.size
    freqs = np.fft.rfftfreq(n, d=ts)
    amp = 2 * np.abs(np.fft.rfft(x, n=n)) / np.sum(np.hanning(z.size))
    omega = 2 * np.pi * freqs * ts
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.6))
    a1.plot(freqs, amp, color="tab:blue", lw=1.0)
    alias = m["current.ripple_alias_predicted"][0]
    a1.axvline(alias, color="tab:red", ls="--", lw=1.0, label=f"predicted alias {alias:.3f} Hz")
    a1.set_ylabel("amplitude [A]")
    a1.set_title(f"raw current, steady state, run 0 ({cfg.current_sensor.ripple_frequency:.1f} Hz ripple sampled at {1 / ts:g} Hz)")
    a1.legend(fontsize="small")
    a1.grid(True, alpha=0.3)
    for gain, label, color in ((m["current.kf_steady_gain"][0], "Kalman (steady state)", "tab:red"),
                               (m["current.lowpass_gain"][0], "first order", "goldenrod")):
        h = np.abs(gain / (1 - (1 - gain) * np.exp(-1j * omega)))
        a2.plot(freqs, h, color=color, lw=1.4, label=f"{label}, g = {gain:.3f}")
    a2.axvline(alias, color="tab:red", ls="--", lw=1.0)
    a2.set_ylabel("|H|")
    a2.set_xlabel("frequency [Hz]")
    a2.set_ylim(0, 1.05)
    a2.legend(fontsize="small")
    a2.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig

def _runs_figure(outcome):
    """Per-run RMSE of the Kalman filter against the first-order filter, both signals."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    m = outcome.metrics
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2))
    for ax, (signal, (_, unit)) in zip(axes, SIGNALS.items()):
        for prefix, marker, label in (("", "o", "whole record"), ("steady_", "s", "steady state")):
            ax.plot(m[f"{signal}.{prefix}lowpass_rmse"], m[f"{signal}.{prefix}kf_rmse"], marker, ls="none", ms=5, alpha=0.7, label=label)
        hi = 1.1 * max(np.max(m[f"{signal}.{p}{f}_rmse"]) for p in ("", "steady_") for f in ("kf", "lowpass"))
        ax.plot([0, hi], [0, hi], "k--", lw=0.8, label="equal")
        ax.set_xlim(0, hi)
        ax.set_ylim(0, hi)
        ax.set_aspect("equal")
        ax.set_xlabel(f"first-order RMSE [{unit}]")
        ax.set_ylabel(f"Kalman RMSE [{unit}]")
        ax.set_title(f"{signal}: {len(m[f'{signal}.kf_rmse'])} runs")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.tight_layout()
    return fig
