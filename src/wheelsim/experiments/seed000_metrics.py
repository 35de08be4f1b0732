"""Table 1 metrics of the seed 000 target-tracking runs, and the true lumped disturbance (Fig. 6).

Seed 000 reports MSE 0.64, PSNR 9.93 dB, SNR 56.06 dB, accuracy 96 %, sensitivity 80.08 %,
specificity 80.07 % and 56.2 mW without defining any of them. The definitions used here (also in
docs/seed000_experiments.md), for one run with recorded samples k = 1..N (every
``sim.record_period``), robot position p_k = [X, Y], true target p_T,k, reference q_d,k:

* tracking error e_k = p_k - p_T,k; ``tracking_rmse`` = sqrt(mean_k |e_k|^2) [m],
  ``tracking_max_error`` = max_k |e_k| [m]; the same against the reference:
  ``reference_rmse``, ``reference_max_error``; the reference's own error
  ``target_estimate_rmse`` = sqrt(mean_k |q_d,k[0:2] - p_T,k|^2); ``heading_rmse`` [rad];
* ``mse`` = mean_k |e_k|^2 [m^2] (= tracking_rmse^2);
* ``psnr`` = 10 log10(P^2 / mse) [dB], P = max_k |p_T,k| the peak distance of the target from the
  world origin (the centre of the path);
* ``snr`` = 10 log10(sum_k |p_T,k|^2 / sum_k |e_k|^2) [dB] (so snr <= psnr always);
* ``accuracy`` = 100 * #{k : |e_k| <= threshold} / N [%];
* ``mean_power`` = mean_k sum_i u_i,k i_i,k [W], u the applied (clipped) voltages and
  i = (u - K_e phi') / R_a the armature currents of the TRUE (perturbed) motors. The samples
  estimate the time mean only if they see every phase of the loop's periodic events: take a
  record period coprime (in steps) with the target sensor's (the configs use 19 and 11 ms);
  a 10 or 20 ms record samples the voltage right at the 20 ms corrections and biases the mean;
* event detection: the observer's estimate of the external force and torque (below), averaged
  over a causal window of ``window`` seconds of recorded samples (a residual evaluation that keeps
  the 1 kHz sensor noise from flagging), flags a sample when |d^_xy| > force threshold or
  |d^_theta| > torque threshold; the truth is "some event is on". Samples within ``margin`` after an event's start or end are not scored (the
  observer needs a few 1/omega_0 to react). ``sensitivity`` = 100 TP / (TP + FN),
  ``specificity`` = 100 TN / (TN + FP) [%]; NaN for a controller without a disturbance estimate
  (the LKF) or a run without events.

True lumped disturbance (what the observer should see). The observer models q'' = f + G u with
G = M_d^-1 B0 the nominal gain, so the plant-side f at a sample is f_k = q''(x_k, u_k, t_k) - G u_k,
with q'' evaluated by the PLANT's own kernel at the recorded state and the voltage held over the
next step (:func:`lumped_disturbance`).

Observer's external-force estimate. The nominal model without contact switching reads
M0 q'' + C0 q' = B0 u + R^T d (seed 000 eq. (10)), M0 = M1_0 R^T, so
f = (M0^-1 B0 - G) u - M0^-1 C0 q' + R M1_0^-1 R^T d and

    d^ = R M1_0 R^T (f^ + M0^-1 C0 q'^ - (M0^-1 B0 - G) u)        [N, N, N m]

with the observer's f^, its pose and velocity estimates and the nominal M1_0, C0, B0 at its heading
(:func:`external_force_estimate`). For the true robot, d^ also holds the model mismatch
(parametric error, switching radius), which is what limits the specificity.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numba import njit

from ..models.omni3_matrices import (
    body_mass_matrix,
    coriolis_matrix,
    input_gain,
    motor_currents,
    rotation_matrix,
)
from ..models.omni3_params import Omni3Params
from ..plotting import save
from ..report import table
from ..sim import Result

__all__ = [
    "METRIC_UNITS",
    "run_params",
    "plant_accelerations",
    "lumped_disturbance",
    "observer_estimates",
    "external_force_estimate",
    "causal_mean",
    "detection_scores",
    "mean_power",
    "tracking_metrics",
    "SEED_TABLE1",
    "comparison_table",
    "case_figures",
    "comparison_figure",
]

#: unit of each per-run metric of a case
METRIC_UNITS = {
    "tracking_rmse": "m",
    "tracking_max_error": "m",
    "reference_rmse": "m",
    "reference_max_error": "m",
    "target_estimate_rmse": "m",
    "heading_rmse": "rad",
    "mse": "m^2",
    "psnr": "dB",
    "snr": "dB",
    "accuracy": "%",
    "sensitivity": "%",
    "specificity": "%",
    "mean_power": "W",
    "saturation": "%",
    "disturbance_estimate_rmse": "m/s^2, rad/s^2",
    "torque_estimate_rmse": "N m",
}


def _row_mean(x) -> np.ndarray:
    """Mean of each run's row, row by row (independent of the batch size)."""
    return np.array([np.mean(row) for row in np.asarray(x, dtype=float)])


def _row_max(x) -> np.ndarray:
    return np.array([np.max(row) for row in np.asarray(x, dtype=float)])


def _row_sum(x) -> np.ndarray:
    return np.array([np.sum(row) for row in np.asarray(x, dtype=float)])


def run_params(params: Omni3Params, run: int) -> Omni3Params:
    """The scalar parameters of run ``run`` of a (possibly per-run) parameter set."""
    def pick(v):
        return float(np.asarray(v)[run]) if np.ndim(v) == 1 else v

    motor = params.motor
    motor = dataclasses.replace(motor, **{f.name: pick(getattr(motor, f.name)) for f in dataclasses.fields(motor) if f.name != "source"})
    fields = {f.name: pick(getattr(params, f.name)) for f in dataclasses.fields(params) if f.name not in ("motor", "source", "contact_switching")}
    return dataclasses.replace(params, motor=motor, **fields)


@njit(cache=True)
def _rates(deriv, states, inputs, params, times, out):
    n_batch, n_time, n = states.shape
    m = inputs.shape[2]
    x = np.empty(n)
    u = np.empty(m)
    p = np.empty(params.shape[1])
    buf = np.empty(n)
    for b in range(n_batch):
        for k in range(n_time):
            for j in range(params.shape[1]):
                p[j] = params[b, j]
            for i in range(n):
                x[i] = states[b, k, i]
            for i in range(m):
                u[i] = inputs[b, k, i]
            deriv(times[k], x, u, p, buf)
            for i in range(n):
                out[b, k, i] = buf[i]


def plant_accelerations(plant, result: Result, voltage: str = "voltage") -> np.ndarray:
    """q'' (B, T, 3) of the plant's own kernel at every recorded state and held voltage."""
    states = np.ascontiguousarray(result["state"], dtype=float)
    inputs = np.ascontiguousarray(result[voltage], dtype=float)
    params = np.ascontiguousarray(plant.parameter_matrix(states.shape[0]), dtype=float)
    out = np.empty_like(states)
    _rates(plant.deriv, states, inputs, params, np.ascontiguousarray(result.time, dtype=float), out)
    return out[..., 3:6]


def lumped_disturbance(plant, result: Result, gain: np.ndarray) -> np.ndarray:
    """True plant-side f_k = q''(x_k, u_k, t_k) - G u_k, (B, T, 3) (module docstring)."""
    acc = plant_accelerations(plant, result)
    return acc - np.einsum("ij,btj->bti", gain, result["voltage"])


def observer_estimates(result: Result) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(q^, q'^, f^) each (B, T, 3) of an ESO/GPI run, whatever its input (pose or error); None for the LKF."""
    if "eso_disturbance" not in result:
        return None
    if result.meta.get("observer_input", "pose") == "pose":
        q, dq = result["eso_error"], result["eso_error_rate"]
    else:
        q, dq = result["eso_error"] + result["reference"], result["eso_error_rate"] + result["reference_velocity"]
    return q, dq, result["eso_disturbance"]


def external_force_estimate(result: Result, nominal: Omni3Params, gain: np.ndarray) -> np.ndarray | None:
    """d^ (B, T, 3) [N, N, N m] from the observer's estimates and the nominal model (module docstring)."""
    est = observer_estimates(result)
    if est is None:
        return None
    q, dq, fhat = est
    heading = q[..., 2]
    m1 = body_mass_matrix(nominal)  # (3, 3) at the mean radius
    c0 = coriolis_matrix(nominal, heading, dq[..., 2])  # (B, T, 3, 3)
    rot = rotation_matrix(heading)
    inv_m0 = rot @ np.linalg.inv(m1)  # M0^-1 = R M1^-1
    g_true = input_gain(nominal, heading)  # M0^-1 B0 at the observer's heading
    u = result["voltage"]
    inner = fhat + np.einsum("btij,btj->bti", inv_m0 @ c0, dq) - np.einsum("btij,btj->bti", g_true - gain, u)
    world_inertia = rot @ m1 @ np.swapaxes(rot, -1, -2)
    return np.einsum("btij,btj->bti", world_inertia, inner)


def causal_mean(x: np.ndarray, samples: int) -> np.ndarray:
    """Mean of the last ``samples`` samples along axis 1 (fewer at the start), run by run."""
    n = max(int(samples), 1)
    out = np.empty_like(np.asarray(x, dtype=float))
    for b, row in enumerate(np.asarray(x, dtype=float)):
        c = np.cumsum(row, axis=0)
        shifted = np.zeros_like(c)
        shifted[n:] = c[:-n]
        count = np.minimum(np.arange(1, row.shape[0] + 1), n).reshape((-1,) + (1,) * (row.ndim - 1))
        out[b] = (c - shifted) / count
    return out


def detection_scores(flags: np.ndarray, truth: np.ndarray, time: np.ndarray, edges, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-run sensitivity and specificity [%] of sample flags (B, T) against truth (T,).

    Samples in [edge, edge + margin) of any event start or end are not scored.
    """
    scored = np.ones(time.shape, dtype=bool)
    for edge in edges:
        scored &= ~((time >= edge - 1e-12) & (time < edge + margin - 1e-12))
    truth = np.asarray(truth, dtype=bool)
    pos, neg = scored & truth, scored & ~truth
    sens = np.full(flags.shape[0], np.nan)
    spec = np.full(flags.shape[0], np.nan)
    for b, row in enumerate(np.asarray(flags, dtype=bool)):
        if pos.any():
            sens[b] = 100.0 * np.count_nonzero(row & pos) / np.count_nonzero(pos)
        if neg.any():
            spec[b] = 100.0 * np.count_nonzero(~row & neg) / np.count_nonzero(neg)
    return sens, spec


def mean_power(params: Omni3Params, result: Result) -> np.ndarray:
    """mean_k sum_i u_i,k i_i,k [W] per run, true motors (module docstring)."""
    state, volts = result["state"], result["voltage"]
    out = np.empty(state.shape[0])
    for b in range(state.shape[0]):
        p = run_params(params, b) if params.batch_size is not None else params
        vmax = float(p.motor.voltage_limit)
        u = np.clip(volts[b], -vmax, vmax)
        i = motor_currents(p, state[b], u)
        out[b] = np.mean(np.sum(u * i, axis=-1))
    return out


def tracking_metrics(result: Result, plant, params: Omni3Params, nominal: Omni3Params, gain: np.ndarray, *,
                     accuracy_threshold: float, force_threshold: float, torque_threshold: float,
                     detection_margin: float, detection_window: float = 0.0) -> dict[str, np.ndarray]:
    """Every per-run metric of the module docstring for one case's result."""
    t = result.time
    pos = result["state"][..., 0:2]
    target = result["target_position"]
    ref = result["reference"]
    err = np.linalg.norm(pos - target, axis=-1)
    err_ref = np.linalg.norm(pos - ref[..., 0:2], axis=-1)
    out: dict[str, np.ndarray] = {}
    mse = _row_mean(err**2)
    out["tracking_rmse"] = np.sqrt(mse)
    out["tracking_max_error"] = _row_max(err)
    out["reference_rmse"] = np.sqrt(_row_mean(err_ref**2))
    out["reference_max_error"] = _row_max(err_ref)
    out["target_estimate_rmse"] = np.sqrt(_row_mean(np.sum((ref[..., 0:2] - target) ** 2, axis=-1)))
    out["heading_rmse"] = np.sqrt(_row_mean((result["state"][..., 2] - ref[..., 2]) ** 2))
    out["mse"] = mse
    signal = np.sum(target**2, axis=-1)
    peak = np.sqrt(_row_max(signal))
    out["psnr"] = 10.0 * np.log10(peak**2 / mse)
    out["snr"] = 10.0 * np.log10(_row_sum(signal) / _row_sum(err**2))
    out["accuracy"] = 100.0 * _row_mean(err <= accuracy_threshold)
    vmax = float(nominal.motor.voltage_limit)
    out["saturation"] = 100.0 * _row_mean(np.any(np.abs(result["voltage"]) >= vmax * (1.0 - 1e-12), axis=-1))
    out["mean_power"] = mean_power(params, result)
    f_true = lumped_disturbance(plant, result, gain)
    result.signals["lumped_disturbance"] = f_true
    result.units["lumped_disturbance"] = "m/s^2, m/s^2, rad/s^2"
    result.labels["lumped_disturbance"] = ("x", "y", "theta")
    dhat = external_force_estimate(result, nominal, gain)
    batch = pos.shape[0]
    if dhat is None:
        for name in ("sensitivity", "specificity", "disturbance_estimate_rmse", "torque_estimate_rmse"):
            out[name] = np.full(batch, np.nan)
        return out
    result.signals["external_force_estimate"] = dhat
    result.units["external_force_estimate"] = "N, N, N m"
    result.labels["external_force_estimate"] = ("F_x", "F_y", "tau_z")
    fhat = result["eso_disturbance"]
    out["disturbance_estimate_rmse"] = np.sqrt(_row_mean(np.sum((fhat[..., 0:2] - f_true[..., 0:2]) ** 2, axis=-1)))
    out["torque_estimate_rmse"] = np.sqrt(_row_mean((dhat[..., 2] - result["external_force"][..., 2]) ** 2))
    dt_rec = float(t[1] - t[0]) if t.size > 1 else 1.0
    stat = causal_mean(dhat, round(detection_window / dt_rec)) if detection_window > 0 else dhat
    result.signals["detection_statistic"] = stat
    result.units["detection_statistic"] = "N, N, N m"
    result.labels["detection_statistic"] = ("F_x", "F_y", "tau_z")
    flags = (np.linalg.norm(stat[..., 0:2], axis=-1) > force_threshold) | (np.abs(stat[..., 2]) > torque_threshold)
    events = getattr(plant, "events", ())
    truth = plant.events_active(t) if events else np.zeros(t.shape, dtype=bool)
    edges = [e for ev in events for e in (ev.start, ev.end)]
    out["sensitivity"], out["specificity"] = detection_scores(flags, truth, t, edges, detection_margin)
    return out


# ---------------------------------------------------------------------------------------- report
#: Seed 000 Table 1 as printed (units and definitions not given by the seed).
SEED_TABLE1 = {"mse": 0.64, "psnr": 9.931, "snr": 56.0618, "accuracy": 96.0, "sensitivity": 80.08, "specificity": 80.07, "mean_power": 0.0562045}


def _cell(values, scale: float = 1.0, digits: int = 3) -> str:
    v = np.asarray(values, dtype=float) * scale
    if np.all(np.isnan(v)):
        return "n/a"
    if v.size == 1:
        return f"{v[0]:.{digits}g}"
    return f"{np.nanmean(v):.{digits}g} ± {np.nanstd(v):.2g}"


#: Seed 000 Table 2 as printed: LITERATURE (other authors' methods on their own experiments), not simulated here.
SEED_TABLE2 = (("Hujic, Damir, et al., 1998 [16]", 87.00), ("Wang, Zhiyuan, et al., 2018 [15]", 92.00),
               ("Proposed Method (seed 000)", 96.00))


def literature_table(outcome) -> str:
    """Seed 000 Table 2 as printed (literature), beside our accuracy per case, each row labelled by its origin."""
    cfg = outcome.scenario.config
    rows = [[ref, f"{acc:.2f}", "literature (seed 000 Table 2, as printed; undefined metric, other experiments)"]
            for ref, acc in SEED_TABLE2]
    rows += [[f"ours: case {name}", _cell(outcome.metrics[f"{name}.accuracy"]),
              f"this run (share of samples within {cfg.metrics.accuracy_threshold * 1e3:g} mm of the target)"]
             for name in cfg.cases]
    return ("Seed 000 Table 2 (LITERATURE rows as the seed prints them: not reproduced, not comparable with ours; "
            "our accuracy below them for orientation only)\n" + table(["method", "accuracy [%]", "origin"], rows))


def comparison_table(outcome) -> str:
    """The per-case tracking table (controller, uncertainties, errors), the Table 1 metrics and the per-run ratios."""

    cfg = outcome.scenario.config
    m = outcome.metrics
    runs = len(outcome.run_indices)
    rows1, rows2 = [], []
    for name, case in cfg.cases.items():
        spec = cfg.controllers[case.controller]
        kind = f"p={spec.observer.order} ({spec.observer.input})" if spec.kind == "observer" else "LKF"
        unc = "".join(flag for flag, on in (("P", case.parametric_uncertainty), ("N", case.sensor_noise), ("D", case.disturbance)) if on) or "-"
        rows1.append([name, case.controller, kind, unc, _cell(m[f"{name}.tracking_rmse"], 1e3), _cell(m[f"{name}.tracking_max_error"], 1e3),
                      _cell(m[f"{name}.reference_rmse"], 1e3), _cell(m[f"{name}.target_estimate_rmse"], 1e3),
                      _cell(m[f"{name}.heading_rmse"], 1e3), _cell(m[f"{name}.saturation"])])
        rows2.append([name, _cell(m[f"{name}.mse"], 1e6), _cell(m[f"{name}.psnr"]), _cell(m[f"{name}.snr"]), _cell(m[f"{name}.accuracy"]),
                      _cell(m[f"{name}.sensitivity"]), _cell(m[f"{name}.specificity"]), _cell(m[f"{name}.mean_power"])])
    s = SEED_TABLE1
    rows2.append(["seed 000 Table 1", f"{s['mse']} (unit?)", f"{s['psnr']}", f"{s['snr']}", f"{s['accuracy']}", f"{s['sensitivity']}",
                  f"{s['specificity']}", f"{s['mean_power']}"])
    head1 = ["case", "controller", "observer", "uncert.", "RMSE vs target [mm]", "max error [mm]", "RMSE vs q_d [mm]",
             "q_d vs target [mm]", "heading RMSE [mrad]", "saturated [%]"]
    head2 = ["case", "MSE [mm^2]", "PSNR [dB]", "SNR [dB]", "accuracy [%]", "sensitivity [%]", "specificity [%]", "power [W]"]
    text = (f"Tracking per case, mean ± std over {runs} run(s) (uncertainties: P parametric, N sensor noise, D disturbance)\n"
            + table(head1, rows1)
            + f"\n\nTable 1 metrics (definitions: docs/seed000_experiments.md; accuracy threshold {cfg.metrics.accuracy_threshold * 1e3:g} mm)\n"
            + table(head2, rows2))
    ratios = [k for k in m if k.endswith("_ratio")]
    if ratios:
        rows3 = [[k, _cell(m[k], digits=4), f"{np.mean(m[k] <= 1.0) * 100:.0f} %"] for k in ratios]
        text += "\n\nPer-run ratios (same robots, same noise)\n" + table(["ratio", "mean ± std", "runs <= 1"], rows3)
    return text


def _shade_events(ax, events) -> None:
    for i, ev in enumerate(events):
        ax.axvspan(ev["start"], ev["start"] + ev["duration"], color="0.85", zorder=0, label="event" if i == 0 else None)


def case_figures(result: Result, case: str, folder) -> list:
    """xy paths (Figs. 1-4), errors over time, and the disturbance estimate (Fig. 6) of one case."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    files = []
    t = result.time
    pos = result["state"][..., 0:2]
    target = result["target_position"][0]
    ref = result["reference"][0]
    fig, ax = plt.subplots(figsize=(6.2, 5.6))
    ax.plot(target[:, 0], target[:, 1], "k-", lw=2.2, alpha=0.35, label="target (true)")
    ax.plot(ref[:, 0], ref[:, 1], "C1:", lw=1.0, label="reference q_d (target filter), run 0")
    for b in range(min(4, pos.shape[0])):
        ax.plot(pos[b, :, 0], pos[b, :, 1], lw=0.9, color=f"C{0 if b == 0 else 2 + b}", label="robot" if b == 0 else None)
    wp = np.asarray(result.meta.get("waypoints", np.zeros((0, 2))), dtype=float)
    if wp.size:
        ax.plot(wp[:, 0], wp[:, 1], "k*", ms=9, label=f"the {len(wp)} targets")
    ax.plot(pos[0, 0, 0], pos[0, 0, 1], "go", ms=7, label="start (1, 0)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center", fontsize="small")
    ax.set_title(f"{case}: robot chasing the target")
    fig.tight_layout()
    files.append(save(fig, folder / f"{case}_xy.png"))

    events = result.meta.get("events", [])
    err_t = np.linalg.norm(pos[0] - target, axis=-1)
    err_r = np.linalg.norm(pos[0] - ref[:, 0:2], axis=-1)
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.2))
    _shade_events(axes[0], events)
    axes[0].plot(t, 1e3 * err_t, lw=0.9, label="|p - p_target|")
    axes[0].plot(t, 1e3 * err_r, lw=0.9, alpha=0.8, label="|p - q_d|")
    axes[0].set_ylabel("position error [mm]")
    axes[0].legend(fontsize="small")
    axes[0].grid(True, alpha=0.3)
    axes[1].plot(t, 1e3 * (result["state"][0, :, 2] - ref[:, 2]), lw=0.9, color="C2")
    _shade_events(axes[1], events)
    axes[1].set_ylabel("heading error [mrad]")
    axes[1].set_xlabel("time [s]")
    axes[1].grid(True, alpha=0.3)
    axes[0].set_title(f"{case}: tracking errors (run 0)")
    fig.tight_layout()
    files.append(save(fig, folder / f"{case}_errors.png"))

    if "external_force_estimate" in result:
        f_true, fhat = result["lumped_disturbance"][0], result["eso_disturbance"][0]
        d_true, dhat = result["external_force"][0], result["external_force_estimate"][0]
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7.5, 7.4))
        axes[0].plot(t, f_true[:, 2], "k-", lw=1.2, label="true lumped f_theta (model)")
        axes[0].plot(t, fhat[:, 2], "C3-", lw=0.8, alpha=0.8, label="observer f^_theta")
        axes[0].set_ylabel("f_theta [rad/s^2]")
        axes[1].plot(t, d_true[:, 2], "k-", lw=1.2, label="injected torque tau_z")
        axes[1].plot(t, dhat[:, 2], "C3-", lw=0.6, alpha=0.5, label="estimated torque")
        axes[1].plot(t, result["detection_statistic"][0, :, 2], "C0-", lw=1.0, label="window mean (detection)")
        axes[1].set_ylabel("torque [N m]")
        axes[2].plot(t, np.linalg.norm(d_true[:, 0:2], axis=-1), "k-", lw=1.2, label="injected |F_xy|")
        axes[2].plot(t, np.linalg.norm(dhat[:, 0:2], axis=-1), "C3-", lw=0.6, alpha=0.5, label="estimated |F_xy|")
        axes[2].plot(t, np.linalg.norm(result["detection_statistic"][0, :, 0:2], axis=-1), "C0-", lw=1.0, label="window mean (detection)")
        axes[2].set_ylabel("force [N]")
        axes[2].set_xlabel("time [s]")
        for ax in axes:
            _shade_events(ax, events)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="small", loc="upper right")
        axes[0].set_title(f"{case}: disturbance estimate against the truth (run 0; seed Fig. 6)")
        fig.tight_layout()
        files.append(save(fig, folder / f"{case}_disturbance.png"))
    return files


def comparison_figure(outcome, folder):
    """Fig. 5: tracking error of every case over time (run 0) and the per-run RMSE of each case."""
    import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
    names = list(outcome.results)
    fig, axes = plt.subplots(2, 1, figsize=(8, 7))
    for i, name in enumerate(names):
        res = outcome.results[name]
        err = np.linalg.norm(res["state"][0, :, 0:2] - res["target_position"][0], axis=-1)
        axes[0].plot(res.time, 1e3 * err, lw=0.8, color=f"C{i}", label=name)
    _shade_events(axes[0], outcome.results[names[0]].meta.get("events", []))
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("|p - p_target| [mm]")
    axes[0].legend(fontsize="small")
    axes[0].grid(True, alpha=0.3)
    axes[0].set_title("tracking error, run 0 (seed Fig. 5)")
    data = [1e3 * outcome.metrics[f"{n}.tracking_rmse"] for n in names]
    axes[1].boxplot(data, showmeans=True)
    axes[1].set_xticks(range(1, len(names) + 1), names, rotation=20, fontsize="small")
    axes[1].set_ylabel("tracking RMSE per run [mm]")
    axes[1].grid(True, alpha=0.3)
    axes[1].set_title(f"{len(outcome.run_indices)} runs, same robots and noise for every case")
    fig.tight_layout()
    return save(fig, folder / "comparison.png")
