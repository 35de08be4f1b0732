"""The report folder of ``wheelsim identify``: report.md, fit.png and results.json.

The figure draws the identified model over the data: in every run-down the global model
w(t) = sgn(w_ss) max(0, a exp(-(t - t0)/t_m) - c), with t_m = J/(B + D_e) and
c = T_f/(B + D_e) from the identified values and only the starting amplitude a fitted per
run-down (it absorbs the delay of the speed samples); in every steady window the speed the model
predicts, (K_t V/R_a - T_f sgn w)/(B + K_t K_e/R_a), or (K_t i - T_f sgn w)/B from the current;
and the residuals (data - model) of both. The folder is written by
:func:`wheelsim.scenario.rundir.write_run_folder`, atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..scenario.rundir import write_json, write_run_folder
from .recording import Recording
from .robust import RecordingIdentification

__all__ = ["model_run_downs", "model_steady_speeds", "write_report"]


def model_steady_speeds(result: RecordingIdentification) -> np.ndarray:
    """Steady speed of every step predicted by the identified B and T_f [rad/s]."""
    s = result.steps
    B, Tf = result.viscous_friction.value, result.dry_friction.value
    sign = np.sign(s.speed)
    kt = result.constants["torque_constant"]
    if result.torque_from == "current":
        return (kt * s.current - Tf * sign) / B
    ke, r = result.constants["back_emf_constant"], result.constants["resistance"]
    return (kt * s.voltage / r - Tf * sign) / (B + kt * ke / r)


def model_run_downs(result: RecordingIdentification, time, speed) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per run-down: (sample indices of the run-down, model speed there, fitted-part mask)."""
    time = np.asarray(time, dtype=float)
    speed = np.asarray(speed, dtype=float)
    rd = result.run_downs
    damping = result.viscous_friction.value + result.electrical_damping
    tau = result.inertia.value / damping
    out = []
    for k in range(rd.step.size):
        if not np.isfinite(tau):
            break
        idx = np.flatnonzero((time > rd.start[k]) & (time <= rd.end[k]))
        w_ss = rd.steady_speed[k]
        c = result.dry_friction.value / damping / abs(w_ss)  # as a fraction of |w_ss|
        t = time[idx] - rd.start[k]
        e = np.exp(-t / tau)
        fitted = time[idx] <= rd.fit_end[k]
        y = speed[idx] / w_ss
        a = float((e[fitted] @ (y[fitted] + c)) / (e[fitted] @ e[fitted])) if fitted.any() else 1.0 + c
        out.append((idx, w_ss * np.maximum(0.0, a * e - c), fitted))
    return out


def _figure(path: Path, result: RecordingIdentification, rec: Recording) -> None:
    import matplotlib.pyplot as plt

    s, rd = result.steps, result.run_downs
    fig = plt.figure(figsize=(12, 8), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=(2.2, 1), height_ratios=(1, 2, 1))
    ax_v = fig.add_subplot(grid[0, 0])
    ax_w = fig.add_subplot(grid[1, 0], sharex=ax_v)
    ax_r = fig.add_subplot(grid[2, 0], sharex=ax_v)
    ax_q = fig.add_subplot(grid[0:2, 1])
    ax_t = fig.add_subplot(grid[2, 1])

    ax_v.plot(rec.time, rec.voltage, color="0.6", lw=0.6, label="logged")
    for p in result.plateaus:
        ax_v.plot(rec.time[[p.start, p.stop - 1]], [p.level, p.level], color="C0", lw=2)
    ax_v.plot([], [], color="C0", lw=2, label="plateaus found")
    ax_v.set_ylabel("voltage $V$ [V]")
    ax_v.legend(loc="upper left", fontsize=8, ncols=2)

    ax_w.plot(rec.time, rec.speed, color="0.55", lw=0.6, label="measured")
    model_ss = model_steady_speeds(result)
    for n, k in enumerate(np.flatnonzero(s.used)):  # the steps in the fit
        ax_w.plot([s.window_start[k], s.end[k]], [model_ss[k]] * 2, color="C2", lw=2.5,
                  label="model, steady state" if n == 0 else None)
        ax_r.plot(0.5 * (s.window_start[k] + s.end[k]), s.speed[k] - model_ss[k], "s", color="C2", ms=5,
                  label="steady state (window mean)" if n == 0 else None)
    for n, (idx, model, fitted) in enumerate(model_run_downs(result, rec.time, rec.speed)):
        ax_w.plot(rec.time[idx], model, color="C3", lw=1.5, label="model, run-down" if n == 0 else None)
        ax_r.plot(rec.time[idx][fitted], (rec.speed[idx] - model)[fitted], ".", color="C3", ms=2,
                  label="run-down (fitted part)" if n == 0 else None)
    ax_w.set_ylabel(r"speed $\omega$ [rad/s]")
    ax_w.legend(loc="upper left", fontsize=8)
    ax_r.axhline(0.0, color="k", lw=0.6)
    ax_r.set_ylabel(r"data $-$ model [rad/s]")
    ax_r.set_xlabel("time $t$ [s]")
    ax_r.legend(loc="upper left", fontsize=8, ncols=2)

    B, Tf = result.viscous_friction, result.dry_friction
    used = s.used
    ax_q.plot(s.speed[used], s.torque[used] * 1e3, "o", color="C0", label="steps")
    if (~used).any():
        ax_q.plot(s.speed[~used], s.torque[~used] * 1e3, "x", color="0.5", label="excluded (stalled)")
    w = np.linspace(min(0.0, s.speed.min()), max(0.0, s.speed.max()), 200)
    ax_q.plot(w, (B.value * w + Tf.value * np.sign(w)) * 1e3, color="C3",
              label=rf"$B\omega + T_f\,\mathrm{{sgn}}\,\omega$, $B$ = {B.value:.4g}")
    what = "K_t i" if result.torque_from == "current" else r"K_t (V - K_e \omega)/R_a"
    ax_q.set_xlabel(r"steady speed $\omega$ [rad/s]")
    ax_q.set_ylabel(rf"motor torque ${what}$ [mN m]")
    ax_q.legend(loc="upper left", fontsize=8)

    ok = np.isfinite(rd.time_constant)
    ax_t.plot(rd.steady_speed[ok], rd.time_constant[ok], "o", color="C1", label="run-downs")
    if np.isfinite(result.inertia.value):
        ax_t.axhline(result.inertia.value / (B.value + result.electrical_damping), color="C3", lw=1,
                     label=r"$J/(B + D_e)$")
    ax_t.set_xlabel(r"speed before the run-down $\omega_{ss}$ [rad/s]")
    ax_t.set_ylabel("$t_m$ [s]")
    ax_t.legend(loc="best", fontsize=8)
    level = f"{100 * result.confidence:g} %"
    fig.suptitle(f"{Path(rec.source).name}: B = {B.value:.4g} [{B.low:.4g}, {B.high:.4g}] N m s/rad, "
                 f"J = {result.inertia.value:.4g} [{result.inertia.low:.4g}, {result.inertia.high:.4g}] kg m$^2$ "
                 f"({level} intervals)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _g(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.5g}"


def _markdown(result: RecordingIdentification, rec: Recording) -> str:
    B, J, Tf = result.viscous_friction, result.inertia, result.dry_friction
    s, rd = result.steps, result.run_downs
    level = f"{100 * result.confidence:g} %"
    c = result.constants
    lines = [
        f"# Motor identification: {Path(rec.source).name}",
        "",
        f"| quantity | value | {level} low | {level} high | unit |",
        "|---|---|---|---|---|",
        f"| viscous friction B | {_g(B.value)} | {_g(B.low)} | {_g(B.high)} | N m s/rad |",
        f"| inertia J | {_g(J.value)} | {_g(J.low)} | {_g(J.high)} | kg m² |",
    ]
    if result.friction == "coulomb":
        lines.append(f"| dry friction T_f | {_g(Tf.value)} | {_g(Tf.low)} | {_g(Tf.high)} | N m |")
    lines += [
        "",
        "## How",
        "",
        f"* Recording: `{rec.source}`, {rec.time.size} samples over {rec.time[-1] - rec.time[0]:.4g} s; columns "
        + ", ".join(f"{q} ← `{n}`" for q, n in rec.columns.items()) + ".",
        f"* Voltage log noise (robust std of the differences): {result.voltage_noise * 1e3:.3g} mV; "
        f"{len(result.plateaus)} plateaus, {int(s.used.sum())} steps used, "
        f"{int(np.isfinite(rd.time_constant).sum())} run-downs fitted.",
        f"* Torque from the {'measured current, K_t i' if result.torque_from == 'current' else 'voltage, K_t (V - K_e w)/R_a (seed 001 eq. 6)'}"
        f"; K_t = {_g(c['torque_constant'])} N m/A, K_e = {_g(c['back_emf_constant'])} V s/rad, "
        f"R_a = {_g(c['resistance'])} Ω.",
        *([f"* Cross-check: the voltage (eq. 6, K_e and R_a) gives B = {_g(result.voltage_check)} N m s/rad, "
           f"{100 * (result.voltage_check / B.value - 1):+.2g} % from the current's (a difference beyond the interval "
           "points at K_e, R_a or the voltage scale)."] if np.isfinite(result.voltage_check) else []),
        f"* Friction model: {'B w + T_f sgn w fitted over the steps' if result.friction == 'coulomb' else 'viscous only, B = mean of eq. (6) over the steps'}; "
        f"run-downs with the armature {'open (J = t_m B)' if result.armature_open else 'shorted (J = t_m (B + K_t K_e/R_a))'}.",
        f"* Intervals: expanded percentile bootstrap (Hesterberg 2015), {result.bootstrap} replicates over the steps "
        f"and the run-downs, seed {result.seed}.",
        "* Method, equations and limitations: docs/identify.md.",
        "",
        "![fit](fit.png)",
        "",
        "## Steps",
        "",
        "| # | start [s] | V [V] | w [rad/s] | i [A] | torque [N m] | torque/w [N m s/rad] | used |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k in range(s.start.size):
        lines.append(f"| {k} | {s.start[k]:.4g} | {s.voltage[k]:.5g} | {s.speed[k]:.5g} | {_g(s.current[k])} | "
                     f"{_g(s.torque[k])} | {_g(s.apparent_B[k])} | {'yes' if s.used[k] else 'no'} |")
    lines += ["", "## Run-downs", "",
              "| # | after step | t0 [s] | w_ss [rad/s] | t_m [s] | c w_ss [rad/s] | samples |",
              "|---|---|---|---|---|---|---|"]
    for k in range(rd.step.size):
        lines.append(f"| {k} | {rd.step[k]} | {rd.start[k]:.4g} | {rd.steady_speed[k]:.5g} | "
                     f"{_g(rd.time_constant[k])} | {_g(rd.offset[k] * abs(rd.steady_speed[k]))} | {rd.samples[k]} |")
    if result.notes:
        lines += ["", "## Notes", ""] + [f"* {n}" for n in result.notes]
    return "\n".join(lines) + "\n"


def write_report(folder: str | Path, result: RecordingIdentification, rec: Recording, plots: bool = True) -> Path:
    """Write report.md, fit.png (unless ``plots`` is False) and results.json to a new ``folder``, atomically."""

    def fill(tmp: Path) -> None:
        doc = {"recording": rec.source, "columns": rec.columns, "samples": int(rec.time.size),
               "column_map": rec.map.model_dump(mode="json"), **result.to_dict()}
        write_json(tmp / "results.json", doc)
        if plots:
            _figure(tmp / "fit.png", result, rec)
        text = _markdown(result, rec)
        (tmp / "report.md").write_text(text if plots else text.replace("![fit](fit.png)\n\n", ""))

    return write_run_folder(folder, fill)
