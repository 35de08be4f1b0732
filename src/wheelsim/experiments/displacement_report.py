"""Seed 001 Table 3 and Figs. 8-9 of the displacement tests (kept apart from the loop and its metrics).

:func:`tables` puts the run's metrics beside Table 3 as printed (:data:`SEED001_TABLE3`), and
:func:`figures` draws the monitored paths and speeds; the experiment is
:mod:`wheelsim.experiments.displacement_tests`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import plotting
from ..report import table
from ..sensors.lidar import windowed_speed
from .displacement_monitoring import TestTimeline, percent_error

__all__ = ["SEED001_TABLE3", "tables", "figures"]

#: Seed 001 Table 3 as printed: per test and mode, (x [m], y [m], linear speed [m/s]); None where
#: the seed has no value. Modes: manual verification, odometry without the trajectory controller,
#: with it, and the LIDAR.
SEED001_TABLE3: dict[str, dict[str, tuple[float, float, float | None]]] = {
    "test1": {"manual": (1.35, -0.05, 0.0675), "open_loop": (0.6817, -0.0833, None),
              "with_controller": (1.358, -0.1963, 0.0569), "lidar": (1.338, 0.15, 0.0554)},
    "test2": {"manual": (2.26, 0.0, 0.1883), "open_loop": (1.127, 0.0685, None),
              "with_controller": (2.243, 0.1376, 0.1379), "lidar": (2.23, 0.04, 0.19)},
    "test3": {"manual": (2.96, 0.0, 0.296), "open_loop": (1.471, 0.0039, None),
              "with_controller": (2.914, 0.2456, 0.2934), "lidar": (2.91, 0.111, 0.2861)},
    "test4": {"manual": (1.4, 0.4, 0.3333), "open_loop": (0.5561, 0.09082, None),
              "with_controller": (1.035, 0.3827, 0.3914), "lidar": (1.3835, 0.43, 0.24)},
}


def tables(outcome) -> list[str]:
    """Table 3 in the seed's layout, the two kinds of error, and the seed beside ours (run 0)."""
    m = {k: float(v[0]) for k, v in outcome.metrics.items()}
    tests = list(outcome.scenario.config.tests)

    def cell(value, ref, unit="m", digits=4):
        if ref is not None and abs(ref) >= 0.02:
            return f"{value:.{digits}f} {unit} ({float(percent_error(value, ref)):+.2f} %)"
        return f"{value:.{digits}f} {unit}"

    rows = []
    for t in tests:
        for q, label, unit in (("x", "Displacement in X", "m"), ("y", "Displacement in Y", "m"), ("speed", "Linear speed", "m/s")):
            truth = m[f"{t}.truth.{q}"]
            rows.append([
                f"{t.upper()} {label}",
                f"{truth:.4f} {unit}",
                cell(m[f"{t}.open_loop.{q}"], m[f"{t}.open_loop.truth.{q}"], unit),
                cell(m[f"{t}.with_controller.{q}"], truth, unit),
                cell(m[f"{t}.lidar.{q}"], truth, unit),
                f"{m[f'{t}.open_loop.truth.{q}']:.4f} {unit}",
            ])
    table3 = table(["Table 3 (ours, run 0)", "Manual verification", "Without trajectory controller",
                    "With trajectory controller", "LIDAR sensor", "Manual, run without controller"], rows)
    table3 += ("\n\nSigned errors in parentheses: 100 (manual - measured) / manual, as in the seed; "
               "the run without controller is a separate run, compared with its own manual value.")

    rows = []
    for t in tests:
        for mode, label in (("open_loop", "odometry, no trajectory controller"),
                            ("with_controller", "odometry, trajectory controller"),
                            ("lidar", "LIDAR, mean point"), ("lidar_centre", "LIDAR, circle centre")):
            if f"{t}.{mode}.x" not in m:
                continue
            trk = (lambda q: f"{m[f'{t}.{mode}.tracking_error_{q}']:.3f}") if mode in ("open_loop", "with_controller") else (lambda q: "")
            rows.append([t, label, f"{m[f'{t}.{mode}.monitoring_error_x']:.3f}", f"{100 * m[f'{t}.{mode}.monitoring_error_y']:.2f}",
                         f"{m[f'{t}.{mode}.monitoring_error_speed']:.2f}", trk("x"),
                         f"{100 * m[f'{t}.{mode}.tracking_error_y']:.2f}" if trk("x") else "",
                         trk("speed")])
    errors = table(["test", "mode", "monitoring x [%]", "monitoring y [cm]", "monitoring speed [%]",
                    "tracking x [%]", "tracking y [cm]", "tracking speed [%]"], rows)

    rows = []
    for t in tests:
        seed = SEED001_TABLE3.get(t)
        if seed is None:
            continue
        man = seed["manual"]
        for mode, label in (("open_loop", "without controller"), ("with_controller", "with controller"), ("lidar", "LIDAR")):
            sv = seed[mode]
            ours_truth = "open_loop.truth" if mode == "open_loop" else "truth"
            x_seed = f"{sv[0]:.4f} ({float(percent_error(sv[0], man[0])):+.1f} %)"
            x_ours = f"{m[f'{t}.{mode}.x']:.4f} ({float(percent_error(m[f'{t}.{mode}.x'], m[f'{t}.{ours_truth}.x'])):+.2f} %)"
            v_seed = "-" if sv[2] is None else f"{sv[2]:.4f} ({float(percent_error(sv[2], man[2])):+.1f} %)"
            v_ours = f"{m[f'{t}.{mode}.speed']:.4f} ({float(percent_error(m[f'{t}.{mode}.speed'], m[f'{t}.{ours_truth}.speed'])):+.2f} %)"
            rows.append([t, label, x_seed, x_ours, f"{sv[1]:.4f}", f"{m[f'{t}.{mode}.y']:.4f}", v_seed, v_ours])
        rows.append([t, "ratio without / manual x", f"{seed['open_loop'][0] / man[0]:.4f}",
                     f"{m[f'{t}.open_loop.ratio_x']:.4f}", "", "", "", ""])
    paper = table(["test", "mode", "x seed [m]", "x ours [m]", "y seed [m]", "y ours [m]", "speed seed [m/s]",
                   "speed ours [m/s]"], rows)
    return [table3, errors, paper]

def figures(outcome, folder: Path, timeline: Callable[[str], TestTimeline]) -> list[Path]:
    """Seed Fig. 8 (paths of the four modes, test 1), Fig. 9 (speeds, test 1), all paths."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    tests = list(outcome.scenario.config.tests)
    files = []
    first = tests[0]
    files.append(plotting.save(_paths_figure(outcome, first, f"{first}: monitored paths (seed Fig. 8)"),
                               folder / f"{first}_fig8_paths.png"))
    files.append(plotting.save(_speed_figure(outcome, first, timeline), folder / f"{first}_fig9_speeds.png"))
    fig, axes = plt.subplots(len(tests), 1, figsize=(11, 2.6 * len(tests)), squeeze=False)
    for ax, t in zip(axes[:, 0], tests):
        _draw_paths(ax, outcome, t)
        ax.set_title(f"{t} (y axis stretched)", fontsize="small")
    axes[0, 0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")
    fig.tight_layout()
    files.append(plotting.save(fig, folder / "all_tests_paths.png"))
    return files

def _draw_paths(ax, outcome, t: str) -> None:
    closed, opened, scans = outcome.results[t], outcome.results[f"{t}_open_loop"], outcome.results[f"{t}_lidar"]
    n = outcome.scenario.config.lidar.speed_scans
    x0 = closed["state"][0, 0, :2]
    ax.plot(*(closed["reference"][0] - closed["reference"][0, 0] + x0).T, "k--", lw=1.0, label="intended")
    ax.plot(*closed["state"][0, :, :2].T, "k-", lw=1.6, label="true (manual)")
    ax.plot(*closed["pose_estimate"][0, :, :2].T, "b-", lw=1.0, label="odometry, trajectory controller")
    ax.plot(*opened["pose_estimate"][0, :, :2].T, "r-", lw=1.0, label="odometry, no trajectory controller")
    ax.plot(*opened["state"][0, :, :2].T, "r:", lw=1.0, label="true, run without trajectory controller")
    fix = scans["fix"][0]
    ax.plot(*fix.T, ".", color="goldenrod", ms=1.5, alpha=0.5)
    ok = np.all(np.isfinite(fix), axis=-1)
    smooth = np.stack([np.convolve(fix[ok, i], np.ones(n) / n, mode="valid") for i in range(2)], -1)
    ax.plot(*smooth.T, "-", color="goldenrod", lw=1.4, label=f"LIDAR mean point ({n}-scan average; dots: each scan)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)

def _paths_figure(outcome, t: str, title: str):
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    fig, ax = plt.subplots(figsize=(11, 4))
    _draw_paths(ax, outcome, t)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    ax.set_title(title + " (y axis stretched)")
    fig.tight_layout()
    return fig

def _speed_figure(outcome, t: str, timeline: Callable[[str], TestTimeline]):
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    closed, scans = outcome.results[t], outcome.results[f"{t}_lidar"]
    cfg = outcome.scenario.config
    tl = timeline(t)
    time = closed.time
    v_true = np.hypot(*np.gradient(closed["state"][0, :, :2], time, axis=0).T)
    t_l, v_l = windowed_speed(scans.time, scans["fix"][0], cfg.lidar.speed_scans)
    ref_speed = np.hypot(*np.gradient(closed["reference"][0], time, axis=0).T)
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(time, ref_speed, "k--", lw=1.0, label="reference (point h)")
    ax.plot(time, closed["speed_estimate"][0], "r-", lw=0.8, label="robot (Hall speeds, eq. 18)")
    ax.plot(t_l, v_l, "b-", lw=1.0, label=f"LIDAR ({cfg.lidar.speed_scans} scans apart)")
    ax.plot(time, v_true, "g-", lw=1.0, label="true")
    ax.axvspan(*tl.speed_window, color="0.9", label="speed window")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("linear speed [m/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    ax.set_title(f"{t}: monitored speeds (seed Fig. 9, run 0)")
    fig.tight_layout()
    return fig
