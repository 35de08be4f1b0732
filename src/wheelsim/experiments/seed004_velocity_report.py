"""Seed 004 sec. 3.1: the tables and figures of ``loop: seed004_velocity_control`` (the loop and metrics
live in :mod:`wheelsim.experiments.seed004_velocity_control`)."""

from __future__ import annotations

from pathlib import Path

from ..plotting import save
from ..report import table
from .seed004_velocity_control import AXES, CORNERS, PROFILES, Config, robot_velocity
from .seed004_velocity_loop import STRUCTURES

__all__ = ["velocity_tables", "sequence_table", "velocity_figures"]


def velocity_tables(cfg: Config, m: dict[str, float]) -> list[str]:
    """Per sensing: the run's table (rise time, overshoot, peak voltage, RMSE per structure, robot and axis)
    and the claims on every random sequence."""
    out = []
    for fusion in cfg.sensing.fusions:
        rows = []
        for structure in STRUCTURES:
            for corner in ("nominal", "worst"):
                for axis in AXES:
                    key = f"{fusion}.{structure}"
                    rows.append([structure, "nominal" if corner == "nominal" else "max of 4 corners", axis,
                                 f"{m[f'{key}.steps.{corner}.rise_time_{axis}'] * 1e3:.0f}",
                                 f"{m[f'{key}.steps.{corner}.overshoot_pct_{axis}']:.1f}",
                                 f"{max(m[f'{key}.{p}.{corner}.peak_voltage'] for p in PROFILES):.1f}",
                                 f"{m[f'{key}.pooled.{corner}.rmse_command_{axis}']:.4f}",
                                 f"{m[f'{key}.pooled.{corner}.rmse_rate_limited_{axis}']:.4f}",
                                 f"{m[f'{key}.random.{corner}.rmse_command_{axis}']:.4f}",
                                 f"{m[f'{key}.random.{corner}.rmse_rate_limited_{axis}']:.4f}",
                                 f"{m[f'{key}.ramp_turn.{corner}.rmse_rate_limited_{axis}']:.4f}"])
        bw = ", ".join(f"{m[f'{fusion}.design.bandwidth_{a}']:.1f}" for a in AXES)
        r = f"{fusion}.run_sequence"
        head = (f"Sensing {fusion}, the run's random sequence (seed {int(m['random.run_seed'])}): feedback "
                f"bandwidths (x, y, omega) at the phase-margin limit {bw} rad/s; "
                f"rotation RMSE reduction {m[f'{r}.rotation_rmse_reduction']:+.2f}, translation "
                f"{m[f'{r}.translation_rmse_reduction']:+.2f}, worst-corner ratio "
                f"{m[f'{r}.worst_corner_ratio']:.2f} at corner "
                f"{CORNERS[int(m[f'{r}.worst_corner'])]} (largest over all corners "
                f"{m[f'{r}.max_corner_ratio']:.2f}). Pooled = ramp-turn and random together (the "
                f"claims' basis); 'max of 4 corners' is each entry's largest over the four corners (not one corner). "
                f"2DOF/FB pooled RMSE against the command per corner (x, y, omega): "
                + "; ".join(f"{c} " + ", ".join(f"{m[f'{fusion}.corner_ratio.{c}.{a}']:.2f}" for a in AXES)
                            for c in CORNERS))
        out.append(head + "\n\n" + table(
            ["structure", "robot", "axis", "rise [ms]", "overshoot [%]", "peak U [V]", "pooled RMSE cmd",
             "pooled RMSE rate-lim.", "random RMSE cmd", "random RMSE rate-lim.", "ramp-turn RMSE rate-lim."], rows))
        out.append(sequence_table(cfg, m, fusion))
    return out

def sequence_table(cfg: Config, m: dict[str, float], fusion: str) -> str:
    """The claims on every random sequence (run's own first), then the worst, which the claims report."""
    names = ("rotation_rmse_reduction", "translation_rmse_reduction", "worst_corner_ratio", "max_corner_ratio")
    rows = [[f"{int(m['random.run_seed'])} (run)"] + [f"{m[f'{fusion}.run_sequence.{k}']:.3f}" for k in names] + ["", ""]]
    for q in cfg.profiles.random_sequences:
        key = f"{fusion}.sequence.{q}"
        if f"{key}.rotation_rmse_reduction" in m:
            rows.append([str(q)] + [f"{m[f'{key}.{k}']:.3f}" for k in names]
                        + [f"{m[f'{key}.{st}.nominal.peak_voltage']:.1f}" for st in STRUCTURES])
    rows.append(["worst"] + [f"{m[f'claims.{fusion}.{k}']:.3f}" for k in names] + ["", ""])
    head = (f"Sensing {fusion}: the claims on each random SSL-like sequence ({int(m[f'claims.{fusion}.sequences'])} "
            f"sequences, each pooled with the ramp-and-turn; reductions 1 - 2DOF/FB, ratios 2DOF/FB); the claims "
            f"are the worst row (largest worst-corner ratio on sequence {int(m[f'claims.{fusion}.worst_sequence'])}).")
    return head + "\n\n" + table(["sequence", "rotation red.", "translation red.", "worst-corner ratio",
                                   "max corner ratio", "peak U 2DOF [V]", "peak U FB [V]"], rows)

def velocity_figures(outcome, folder: Path) -> list[Path]:
    """Per sensing: the random and step profiles, nominal robot, both structures against the command."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    cfg: Config = outcome.scenario.config
    paths = []
    for fusion in cfg.sensing.fusions:
        fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex="col")
        for col, profile in enumerate(("random", "steps")):
            for structure, style in zip(STRUCTURES, ("-", "--")):
                res = outcome.results[f"{fusion}.{structure}.{profile}"]
                v = robot_velocity(res)
                for j, axis in enumerate(AXES):
                    if structure == STRUCTURES[0]:
                        axes[j, col].plot(res.time, res["velocity_command"][0, :, j], color="0.5", lw=0.9, label="command")
                    axes[j, col].plot(res.time, v[0, :, j], ls=style, lw=1.2, label=structure.replace("_", " "))
                    axes[j, col].set_ylabel(f"{axis} [{'rad/s' if axis == 'omega' else 'm/s'}]")
            axes[0, col].set_title(f"{profile}, nominal robot, sensing {fusion}")
            axes[-1, col].set_xlabel("time [s]")
        axes[0, 0].legend(fontsize=8)
        paths.append(save(fig, folder / f"velocity_{fusion}.png"))
    return paths
