"""Seed 000's fair comparison, the report: the fronts table, the matched pairs, the tuned gains, front.png.

The procedure, the store and the evaluation are in :mod:`wheelsim.experiments.seed000_fronts`;
this module turns a run's metrics (``front_<method>_<lambda>.*`` and the matched pairs) and its
store into the printed tables and the figure.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .seed000_fronts import front_points, store_point, weight_tag

__all__ = ["evaluation_from_metrics", "fronts_report", "fronts_table", "gains_table", "front_figure"]


def fronts_table(f, evaluation, pairs: dict[str, float], source: str) -> str:
    """The front table at the reference lambda, the matched pairs, and every point."""
    from ..report import table

    iw = f.power_weights.index(f.reference_power_weight)
    ref = f.reference_method
    rows = []
    for name, v in evaluation.items():
        m = f.methods[name]
        what = f"LKF ({m.noise_model})" if m.kind == "lkf" else f"p={m.order} ({m.input})"
        rows.append([name, what, f"{v['rmse_mm'][iw].mean():.3f} ± {v['rmse_mm'][iw].std():.2g}",
                     f"{v['power_w'][iw].mean():.3g} ± {v['power_w'][iw].std():.2g}"])
    t1 = table(["method", "observer", "RMSE [mm]", "power [W]"], rows)
    rows2 = []
    for name in evaluation:
        if name == ref:
            continue
        k = f"{name}_vs_{ref}"
        rows2.append([name, f"{pairs[k + '.rmse_at_equal_power']:.3f}", f"{pairs[k + '.rmse_ratio_at_equal_power']:.3f}",
                      f"{pairs[k + '.power_at_equal_rmse']:.3g}", f"{pairs[k + '.power_ratio_at_equal_rmse']:.3f}"])
    v0 = evaluation[ref]
    head = (f"at {ref}'s power {v0['power_w'][iw].mean():.3g} W and RMSE {v0['rmse_mm'][iw].mean():.3f} mm")
    t2 = table(["method", "RMSE at equal power [mm]", f"{ref} / it", "power at equal RMSE [W]", f"{ref} / it"], rows2)
    rows3 = [[name, f"{w:g}", f"{v['rmse_mm'][i].mean():.3f}", f"{v['power_w'][i].mean():.3g}"]
             for name, v in evaluation.items() for i, w in enumerate(f.power_weights)]
    t3 = table(["method", "lambda [mm/W]", "RMSE [mm]", "power [W]"], rows3)
    return (f"Fair comparison (gains {source}; every method tuned alike: {f.optimiser}, population {f.population}, "
            f"budget {f.budget}, seed {f.seed}; cost RMSE [mm] + lambda x power [W]), evaluated on the "
            f"comparison's robots and noise; reference lambda = {f.reference_power_weight:g} mm/W\n{t1}\n\n"
            f"Matched pairs {head} (each front's non-dominated points joined by straight lines in (log10 power, RMSE); "
            f"nan: outside that front's range)\n{t2}\n\nEvery front point (mean over the robots)\n{t3}")


def front_figure(f, evaluation, folder: Path) -> Path:
    """front.png: tracking RMSE against mean power, one front per method, the reference lambda marked."""
    import matplotlib.pyplot as plt

    from ..plotting import save

    iw = f.power_weights.index(f.reference_power_weight)
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, (name, v) in enumerate(evaluation.items()):
        r, p = v["rmse_mm"].mean(axis=1), v["power_w"].mean(axis=1)
        rf, pf = front_points(r, p)
        ax.plot(pf, rf, "-", color=f"C{k}", alpha=0.7)
        ax.plot(p, r, "o", color=f"C{k}", label=f.methods[name].label or name)
        ax.plot(p[iw], r[iw], "*", color=f"C{k}", ms=14, mec="k")
    ax.set_xscale("log")
    ax.set_xlabel("mean electrical power [W]")
    ax.set_ylabel("tracking RMSE vs target [mm]")
    ax.set_title(f"accuracy-power fronts (one point per lambda; star: lambda = {f.reference_power_weight:g} mm/W)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    return save(fig, Path(folder) / "front.png")


def evaluation_from_metrics(f, metrics) -> dict[str, dict[str, np.ndarray]]:
    """Inverse of :func:`fronts_metrics` for the points: {method: {rmse_mm, power_w}} (W, B)."""
    out = {}
    for name in f.methods:
        tags = [f"front_{name}_{weight_tag(w)}" for w in f.power_weights]
        out[name] = {"rmse_mm": 1e3 * np.array([metrics[f"{t}.tracking_rmse"] for t in tags]),
                     "power_w": np.array([metrics[f"{t}.mean_power"] for t in tags])}
    return out


def fronts_report(outcome, store: dict[str, Any]) -> str:
    """The fronts table of a run (:func:`fronts_table`) with where the gains came from."""
    f = outcome.scenario.config.fronts
    m = outcome.metrics
    pairs = {k: float(v[0]) for k, v in m.items() if "_vs_" in k}
    if store["source"] == "loaded":
        source = f"loaded from {store['path']} (fingerprint {store['fingerprint'][:12]} matches)"
    else:
        source = (f"TUNED by this run (no store with fingerprint {store['fingerprint'][:12]}); "
                  + (f"written to {store['path']}" if store["written"] else
                     f"{store['path']} left unchanged (fronts.yaml in the run folder; --write-tuned to update it)"))
    return fronts_table(f, evaluation_from_metrics(f, m), pairs, source) + "\n\n" + gains_table(f, store)


def gains_table(f, store: dict[str, Any]) -> str:
    """The tuned gains at the reference lambda: K_p, K_d (closed-form LQR) and omega_0 or sigma_a, x/y and theta."""
    from ..control.lqr import double_integrator_gains
    from ..report import table

    rows = []
    for name, m in f.methods.items():
        g = store_point(store, name, f.reference_power_weight)["gains"]
        kp, kd = (np.asarray(v, float).ravel() for v in double_integrator_gains(np.asarray(g["q_p"]), np.asarray(g["q_d"]),
                                                                               np.asarray(g["r"])))
        third = "omega0" if m.kind == "observer" else "acceleration_noise"
        rows.append([name, f"{kp[0]:.4g} / {kd[0]:.4g} / {g[third][0]:.4g}", f"{kp[2]:.4g} / {kd[2]:.4g} / {g[third][2]:.4g}",
                     "omega_0 [rad/s]" if m.kind == "observer" else "sigma_a [m/s^2, rad/s^2]"])
    return (f"Tuned gains at lambda = {f.reference_power_weight:g} mm/W\n"
            + table(["method", "K_p / K_d / third (x, y)", "K_p / K_d / third (theta)", "third"], rows))
