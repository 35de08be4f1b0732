"""Figures of runs, and the conventions every wheelsim figure follows.

- A Monte Carlo batch is drawn as its spread, not as a handful of its runs: the mean and a band
  (mean ± k·std, k = 2 by default, or the 5-95 % percentiles) in one legend entry; the axis is
  scaled to the band (:func:`band`).
- Legends stand outside the axes, so they cover no trace (:func:`legend_outside`).
- Many cases get distinguishable colours (:func:`colours`: tab10, then tab20).
- Units and symbols are rendered as maths (:func:`axis_label`: ``m/s^2`` -> m/s²).
- Every panel's axes are labelled.

The library never chooses a matplotlib backend (a notebook keeps its inline one); the command
line selects Agg, so it runs without a screen. pyplot is imported by the functions that draw, not
by importing this module.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["xy_figure", "series_figure", "save", "band", "colours", "axis_label", "legend_outside"]

#: Half-width of a Monte Carlo band in standard deviations.
BAND_K = 2.0


def colours(n: int) -> list:
    """``n`` distinguishable colours: matplotlib's tab10 up to 10, tab20 up to 20, then a spaced turbo."""
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [colormaps["tab20"](i) for i in range(n)]
    return [colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, n)]


def axis_label(name: str, unit: str = "") -> str:
    """``name [unit]`` with the unit's powers as maths (``m/s^2`` -> ``m/s$^{2}$``, ``V^2 s``).

    A name already holding ``$...$`` maths is kept as written.
    """
    if not unit:
        return name
    pretty = re.sub(r"\^(-?\d+)", r"$^{\1}$", unit)
    return f"{name} [{pretty}]"


def legend_outside(ax, **kwargs) -> None:
    """A legend to the right of the axes (never over a trace); nothing when nothing is labelled."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize="small", **kwargs)


def band(ax, time: np.ndarray, runs: np.ndarray, label: str, colour=None, k: float = BAND_K,
         percentiles: tuple[float, float] | None = None) -> None:
    """Draw a batch ``runs`` of shape (B, T) as its mean and spread, with one legend entry.

    The band is mean ± ``k`` std, or the given ``percentiles`` (e.g. ``(5, 95)``); one run is a
    plain line. The y axis is scaled to the band, so a small spread is visible.
    """
    runs = np.atleast_2d(np.asarray(runs, dtype=float))
    if runs.shape[0] == 1:
        ax.plot(time, runs[0], color=colour, lw=1.2, label=label)
        return
    mean = np.nanmean(runs, axis=0)
    if percentiles is not None:
        lo, hi = np.nanpercentile(runs, percentiles, axis=0)
        what = f"{percentiles[0]:g}-{percentiles[1]:g} %"
    else:
        std = np.nanstd(runs, axis=0)
        lo, hi = mean - k * std, mean + k * std
        what = f"mean ± {k:g} std"
    (line,) = ax.plot(time, mean, color=colour, lw=1.2, label=f"{label}: {what} of {runs.shape[0]} runs")
    ax.fill_between(time, lo, hi, color=line.get_color(), alpha=0.25, lw=0)
    finite = np.isfinite(lo) & np.isfinite(hi)
    if finite.any():
        low, high = float(np.min(lo[finite])), float(np.max(hi[finite]))
        pad = 0.05 * (high - low) if high > low else max(abs(high), 1e-12) * 0.05
        ax.set_ylim(low - pad, high + pad)


def xy_figure(position: np.ndarray, reference: np.ndarray, title: str, runs: int = 8):
    """Paths in the plane: reference dashed; run 0 solid, the other runs of a batch as thin grey lines.

    ``position`` is (B, T, 2); up to ``runs`` paths besides run 0 are drawn, under one legend entry.
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.2, 5))
    ax.plot(reference[:, 0], reference[:, 1], "k--", lw=1.5, label="reference")
    others = range(1, min(position.shape[0], runs + 1))
    for i, b in enumerate(others):
        ax.plot(position[b, :, 0], position[b, :, 1], color="0.6", lw=0.6, alpha=0.7,
                label=f"runs 1-{others[-1]} of {position.shape[0]}" if i == 0 else None)
    ax.plot(position[0, :, 0], position[0, :, 1], color="C0", lw=1.2, label="robot (point h), run 0")
    ax.plot(position[0, 0, 0], position[0, 0, 1], "go", label="start")
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def series_figure(time: np.ndarray, panels: Sequence[tuple[str, str, Sequence[tuple[str, np.ndarray, str]]]], title: str):
    """Stacked time plots, one panel per (y label, unit, series), each axis labelled.

    A series is (legend, values, style): values of shape (T,) are one line in that style; of
    shape (B, T) a Monte Carlo band (:func:`band`). Lines without a colour in their style get
    distinguishable colours within the panel.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8.2, 2.5 * len(panels)), squeeze=False)
    for ax, (label, unit, series) in zip(axes[:, 0], panels):
        palette = colours(max(1, len(series)))
        for i, (name, values, style) in enumerate(series):
            values = np.asarray(values)
            if values.ndim == 2:
                band(ax, time, values, name, colour=palette[i])
            elif any(c in (style or "") for c in "bgrcmykw") or "C" in (style or ""):
                ax.plot(time, values, style, lw=1.0, label=name)
            else:
                ax.plot(time, values, style or "-", lw=1.0, label=name, color=palette[i])
        ax.set_ylabel(axis_label(label, unit))
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    axes[0, 0].set_title(title)
    fig.tight_layout()
    return fig


def save(fig, path: Path) -> Path:
    """Write a figure as PNG (legends outside the axes included) and close it."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
