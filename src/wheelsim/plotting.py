"""Figures of tracking runs.

The library never chooses a matplotlib backend (a notebook keeps its inline one); the command
line selects Agg, so it runs without a screen.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["xy_figure", "series_figure", "save"]


def xy_figure(position: np.ndarray, reference: np.ndarray, title: str, runs: int = 8):
    """Paths in the plane: reference dashed, up to ``runs`` simulated paths solid."""
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(reference[:, 0], reference[:, 1], "k--", lw=1.5, label="reference")
    for b in range(min(runs, position.shape[0])):
        ax.plot(position[b, :, 0], position[b, :, 1], lw=1.0, label="robot (point h)" if b == 0 else None)
    ax.plot(position[0, 0, 0], position[0, 0, 1], "go", label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def series_figure(time: np.ndarray, panels: list[tuple[str, str, list[tuple[str, np.ndarray, str]]]], title: str):
    """Stacked time plots. ``panels``: (y label, unit, [(legend, (T,) series, style), ...])."""
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(7, 2.4 * len(panels)), squeeze=False)
    for ax, (label, unit, series) in zip(axes[:, 0], panels):
        for name, values, style in series:
            ax.plot(time, values, style, lw=1.0, label=name)
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(title)
    fig.tight_layout()
    return fig


def save(fig, path: Path) -> Path:
    """Write a figure as PNG and close it."""
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
