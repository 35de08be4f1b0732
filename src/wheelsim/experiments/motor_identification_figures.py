"""Figures of the seed 001 motor-identification experiment (kept apart from its computations).

Raw bench records, run-downs with their fitted exponential and e^-1 crossing, and B and J per
PWM level against seed 001 Table 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plotting
from ..models.motor_identification import MotorIdentification
from .motor_bench import bench_records
from .motor_identification_schema import SEED001_TABLE1, Config

__all__ = ["figures"]


def _run_down_panel(ax, t, w, ident: MotorIdentification, i: int, label: str, color) -> None:
    """Normalised encoder run-down of step ``i``, its exponential and the e^-1 crossing."""
    t0, w_ss, t_m = ident.run_down_start[i], ident.steady_speed[i], ident.run_down_time[i]
    sel = (t >= t0 - 0.2) & (t <= ident.run_down_end[i])
    ax.step(t[sel] - t0, w[sel] / w_ss, where="post", color=color, lw=0.6, alpha=0.35, label=f"{label}: encoder")
    if np.isfinite(t_m):
        tt = np.linspace(0, t[sel][-1] - t0, 400)
        ax.plot(tt, np.exp(-tt / t_m), color=color, lw=2.0, label=f"{label}: exp(-t/t_m), t_m = {t_m:.3f} s")
        ax.plot([t_m], [np.exp(-1)], "o", color=color, ms=7, mfc="white", mew=2)


def figures(outcome, folder: Path) -> list[Path]:
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    loop = outcome.scenario.loop
    cfg: Config = outcome.scenario.config
    files = []
    bench = outcome.results["bench"]
    levels = np.asarray(bench.meta["pwm_levels"])
    L = levels.size
    t_true = bench.time
    w_true = bench["state.speed"][:L]
    t, v, w = bench_records(bench.select(range(L)), cfg.encoder.period)
    ident = loop.identify(cfg, bench.select(range(L)))

    # 1. raw records: every level's true speed; two levels' encoder speed against the true one
    fig, axes = plt.subplots(2, 1, figsize=(10, 7))
    cmap = plt.get_cmap("viridis")
    for i in range(0, L, max(1, L // 10)):
        axes[0].plot(t_true, w_true[i], color=cmap(i / max(L - 1, 1)), lw=1.0, label=f"PWM {levels[i]:g} ({v[i].max():.2f} V)")
    axes[0].axvline(cfg.bench.hold, color="k", ls=":", lw=0.8)
    axes[0].set_ylabel("true wheel speed [rad/s]")
    axes[0].set_title(f"bench: {L} PWM levels in one batch; voltage removed at {cfg.bench.hold:g} s (armature open)")
    axes[0].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for i, color in ((0, "tab:red"), (L // 2, "tab:blue")):
        axes[1].step(t, w[i], where="post", color=color, lw=0.8, alpha=0.8, label=f"PWM {levels[i]:g}: Hall encoder + noise")
        axes[1].plot(t_true, w_true[i], color="k", lw=1.0, ls="--")
    axes[1].plot([], [], "k--", label="true speed")
    axes[1].set_ylabel("wheel speed [rad/s]")
    axes[1].set_xlabel("time [s]")
    q = 2 * np.pi / (cfg.encoder.pulses_per_rev * float(cfg.motor.gear_ratio) * cfg.encoder.period)
    axes[1].set_title(f"encoder: {cfg.encoder.period * 1e3:g} ms window, quantum {q:.3f} rad/s, noise std {cfg.encoder.speed_noise_std:g} rad/s")
    axes[1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    files.append(plotting.save(fig, folder / "bench_records.png"))

    # 2. run-downs with the e^-1 crossing
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, color in zip((0, L // 4, L // 2, L - 1), ("tab:red", "tab:orange", "tab:blue", "tab:green")):
        _run_down_panel(ax, t, w[i], ident, i, f"PWM {levels[i]:g}", color)
    ax.axhline(np.exp(-1), color="k", ls=":", lw=0.8, label="e^-1")
    ax.set_xlim(-0.2, min(cfg.bench.run_down, 3.0))
    ax.set_xlabel("time after the voltage is removed [s]")
    ax.set_ylabel("speed / steady speed")
    ax.set_title(f"run-downs ({ident.method} method), t_m at the circles; J = t_m B (eq. 9)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    files.append(plotting.save(fig, folder / "bench_run_downs.png"))

    # 3. B and J per level against Table 1
    motor = cfg.motor.motor()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    tab_pwm = [r.pwm for r in SEED001_TABLE1]
    axes[0].plot(levels, 1e3 * ident.viscous_friction, "o-", ms=3, label="identified on the simulated bench (eq. 6)")
    axes[0].axhline(1e3 * float(motor.viscous_friction), color="k", ls="--", lw=1, label="model B (Table 1 average)")
    axes[0].plot(tab_pwm, [1e3 * r.viscous_friction for r in SEED001_TABLE1], "s", color="tab:red", label="seed 001 Table 1")
    axes[0].set_ylabel("B [mN m s/rad]")
    axes[1].plot(levels, 1e3 * ident.inertia, "o-", ms=3, label="identified on the simulated bench (eq. 9)")
    axes[1].axhline(1e3 * float(motor.inertia), color="k", ls="--", lw=1, label="model J (Table 1 average)")
    axes[1].plot(tab_pwm, [1e3 * r.inertia for r in SEED001_TABLE1], "s", color="tab:red", label="seed 001 Table 1")
    axes[1].set_ylabel("J [g m^2]")
    axes[1].set_xlabel("PWM")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[0].set_title("B and J per PWM level: simulated bench vs seed 001 Table 1")
    fig.tight_layout()
    files.append(plotting.save(fig, folder / "coefficients_per_level.png"))

    # 4. Table 1's run-downs simulated with the implied t_m
    rd = outcome.results["table1_run_down"]
    n = len(SEED001_TABLE1)
    t1, v1, w1 = bench_records(rd.select(range(n)), cfg.encoder.period)
    id1 = loop.identify(cfg, rd.select(range(n)))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    implied = rd.meta["implied_run_down_time"]
    for i, (row, color) in enumerate(zip(SEED001_TABLE1, ("tab:red", "tab:orange", "tab:blue", "tab:green"))):
        _run_down_panel(ax, t1, w1[i], id1, i, f"PWM {row.pwm} (implied {implied[i]:.2f} s)", color)
    ax.axhline(np.exp(-1), color="k", ls=":", lw=0.8)
    ax.set_xlim(-0.2, min(cfg.table1.run_down, 3.0))
    ax.set_xlabel("time after the voltage is removed [s]")
    ax.set_ylabel("speed / steady speed")
    ax.set_title("Table 1 rows: run-downs simulated with t_m = J/B of the table, identified back")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    files.append(plotting.save(fig, folder / "table1_run_downs.png"))

    # 5. the H-bridge's PWM -> voltage curve
    fig, ax = plt.subplots(figsize=(6, 4))
    grid = np.linspace(min(cfg.driver.pwm_points), max(cfg.driver.pwm_points), 200)
    ax.plot(grid, cfg.driver.voltage(grid), "-", label=f"{cfg.driver.interpolation} interpolation")
    ax.plot(cfg.driver.pwm_points, cfg.driver.voltage_points, "s", color="tab:red", label="seed 001 multimeter (Tables 1-2)")
    ax.plot(levels, bench.meta["voltages"], ".", ms=4, color="k", label="bench levels")
    vmax = float(cfg.motor.voltage_limit)
    ax.plot([0, cfg.driver.pwm_full_scale], [0, vmax], "k:", lw=0.8, label=f"linear 0-{vmax:.2f} V")
    ax.set_xlabel("PWM")
    ax.set_ylabel("armature voltage [V]")
    ax.set_title("H-bridge: voltage per PWM level")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    files.append(plotting.save(fig, folder / "pwm_voltage.png"))
    return files
