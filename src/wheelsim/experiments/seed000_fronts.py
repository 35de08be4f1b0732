"""Seed 000's fair comparison: every method tuned alike, per power weight, and its accuracy-power front.

The procedure (``fronts:`` of configs/seed000_comparison.yaml)
--------------------------------------------------------------
For every method m of ``fronts.methods`` (GPI p = 2 and LESO p = 1 on the pose, the same two on
the tracking error e = q - q_d of seed 000 eq. (28), the LKF) and every power weight lambda of
``fronts.power_weights`` the same optimiser (:func:`wheelsim.tuning.minimise`: ``optimiser``,
``population``, ``budget``, ``seed``, ``options``) minimises, on the same tuning scenario (the
comparison with ``tuning_overrides``: 10 s, robots and noise of seed 1000, not the comparison's),

    J = 1000 * tracking_rmse [mm] + lambda * mean_power [W]                                   (1)

per run (tracking RMSE against the true target, mean electrical power of the true motors;
docs/seed000_experiments.md), mean + kappa * std over ``robots_per_candidate`` robots (1: the
nominal robot). Six numbers are searched in log10 inside ``bounds`` (x and y share one set):
q_p, q_d (r = 1) and omega_0 for an observer, q_p, q_d and the Kalman filter's sigma_a for the
LKF (:class:`~wheelsim.experiments.seed000_tuning_problem.TuningProblem`, one batched run per
generation). No method gets a starting point: every search starts from the same random
population (same seed).

Each tuned gain set is then evaluated on the comparison's own 50 robots and noise (seed 2024 /
7, 20 s): a method's points (mean RMSE, mean power) over lambda form its front. Matched pairs
(:func:`interpolate_front`): the front's non-dominated points, sorted by power, joined by straight
lines in (log10 power, RMSE); "RMSE at equal power" reads a front at another method's power,
"power at equal RMSE" the inverse, and both only inside the front's own range (else NaN).

Tune or load
------------
The tuned gains live in a tracked store (``fronts.store``, configs/tuned/seed000_fronts.yaml) with
a fingerprint: the SHA-256 of the procedure (:func:`procedure`: optimiser, budget, population,
seed, options, cost, power weights, methods, bounds, robots, kappa, the tuning overrides and the
tuning scenario's robot, sensors, target, disturbance, horizon and Monte Carlo sections as written).
A run loads the store when its fingerprint matches and tunes otherwise; the tuned store always goes
into the run folder (``fronts.yaml``) and into the tracked file only when
:func:`wheelsim.scenario.runner.external_writes_allowed` (``wheelsim run ... --write-tuned``).
The tables and front.png: :mod:`wheelsim.experiments.seed000_fronts_report`.
"""
from __future__ import annotations

import hashlib
import json
import sys
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ConfigError
from ..scenario.runner import scenario_from_dict
from ..scenario.yamlio import apply_override, parse_override
from .seed000_closed_loop import ControllerSettings, lqr_from_weights
from .seed000_target_tracking import _resolve_gains_path
from .seed000_tuning_problem import TuningProblem, gains_from_z

__all__ = ["PROCEDURE_VERSION", "procedure", "fingerprint", "tuning_scenario", "method_problem", "tune_fronts",
           "load_store", "write_store", "store_point", "tune_or_load", "evaluate_fronts", "front_points",
           "interpolate_front", "matched_pairs", "fronts_problems", "tuned_point", "tuned_settings", "weight_tag",
           "fronts_metrics", "write_run_store", "store_path", "case_points"]

#: Bumped whenever the code changes what a tuning computes (cost, parameterisation, objective).
PROCEDURE_VERSION = 1
COST = "1000 * tracking_rmse[m] + power_weight * mean_power[W] per run; mean + kappa * std over the robots"
#: Sections of the tuning scenario the tuned gains depend on (as written in the file, after the overrides).
SCENARIO_KEYS = ("robot", "sim", "control_period", "heading_reference", "target", "pose_sensor", "target_sensor",
                 "target_filter", "disturbance", "monte_carlo", "seed")


def fronts_problems(cfg) -> list[tuple[tuple, str]]:
    """(key path, message) for a ``fronts:`` section that names what the config does not have."""
    f, problems = cfg.fronts, []
    if f.case not in cfg.cases:
        problems.append((("fronts", "case"), f"no case {f.case!r}; cases: {', '.join(cfg.cases)}"))
    if f.optimiser == "bat" and f.budget // f.population < 1:
        problems.append((("fronts", "budget"), "the budget must hold at least one population"))
    for name, spec in cfg.controllers.items():
        if spec.tuned is not None and spec.tuned.store is None and spec.tuned.method not in f.methods:
            problems.append((("controllers", name, "tuned", "method"), f"no method {spec.tuned.method!r} in fronts.methods; "
                             f"methods: {', '.join(f.methods)}"))
        if spec.tuned is not None and spec.tuned.store is None and spec.tuned.power_weight is not None \
                and spec.tuned.power_weight not in f.power_weights:
            problems.append((("controllers", name, "tuned", "power_weight"), "must be one of fronts.power_weights"))
    return problems


def weight_tag(w: float) -> str:
    """A metric-name-safe tag of a power weight: 0.05 -> '0p05'."""
    return f"{w:g}".replace(".", "p").replace("-", "m").replace("+", "")


def tuning_scenario(scenario):
    """The comparison with ``fronts.tuning_overrides`` applied (the scenario the candidates fly)."""
    data = json.loads(json.dumps(scenario.raw))
    for text in scenario.config.fronts.tuning_overrides:
        parts, value = parse_override(text)
        apply_override(data, parts, value)
    return scenario_from_dict(data, file=scenario.file)


def procedure(scenario) -> dict[str, Any]:
    """Everything the tuned gains depend on, as plain data (the fingerprint hashes it)."""
    f = scenario.config.fronts
    base = tuning_scenario(scenario)
    case = scenario.config.cases[f.case]
    proc = {
        "version": PROCEDURE_VERSION, "optimiser": f.optimiser, "budget": f.budget, "population": f.population,
        "seed": f.seed, "options": f.options, "cost": COST, "power_weights": list(f.power_weights),
        "methods": {k: m.model_dump(mode="json", exclude={"label"}) for k, m in f.methods.items()},
        "bounds": f.bounds.model_dump(mode="json"), "robots_per_candidate": f.robots_per_candidate, "kappa": f.kappa,
        "tuning_overrides": list(f.tuning_overrides),
        "case": case.model_dump(mode="json", exclude={"controller"}),
        "scenario": {k: base.raw.get(k) for k in SCENARIO_KEYS},
    }
    if f.robots_per_candidate == 1:  # the nominal robot: the Monte Carlo draws do not enter
        proc["scenario"]["monte_carlo"] = None
    else:  # only the draws of the robots flown, not how many runs the comparison has
        mc = dict(base.raw.get("monte_carlo") or {})
        mc.pop("runs", None)
        proc["scenario"]["monte_carlo"] = mc
    return proc


def fingerprint(proc: dict[str, Any]) -> str:
    """SHA-256 of the procedure's canonical JSON."""
    return hashlib.sha256(json.dumps(proc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _box(f, kind: str) -> tuple[np.ndarray, np.ndarray]:
    b = f.bounds
    third = b.omega0 if kind == "observer" else b.acceleration_noise
    lo = np.log10([b.q_p[0], b.q_d[0], third[0]] * 2)
    hi = np.log10([b.q_p[1], b.q_d[1], third[1]] * 2)
    return lo, hi


def method_problem(base, f, method: str, power_weight: float, runs=None, seed: int | None = None) -> TuningProblem:
    """The batched objective (1) of one method on scenario ``base``: the procedure's robots, or ``base``'s own
    ``runs`` (their robots and noise, with noise seed ``seed``)."""
    m = f.methods[method]
    return TuningProblem(base, f.case, f.robots_per_candidate, f.kappa, {"mean_power": float(power_weight)},
                         kind=m.kind, order=m.order, observer_input=m.input, noise_model=m.noise_model, runs=runs, seed=seed)


def _gains(kind: str, z) -> dict[str, list[float]]:
    """:func:`gains_from_z` as plain lists, the third entry named sigma_a (``acceleration_noise``) for the LKF."""
    g = {k: v.tolist() for k, v in gains_from_z(z).items()}
    if kind != "observer":
        g["acceleration_noise"] = g.pop("omega0")
    return g


def tune_fronts(scenario) -> dict[str, Any]:
    """Run the whole procedure: every method x power weight; returns the store (plain data)."""
    from ..tuning.optimisers import minimise

    f = scenario.config.fronts
    base = tuning_scenario(scenario)
    proc = procedure(scenario)
    fronts: dict[str, Any] = {}
    for name, m in f.methods.items():
        lo, hi = _box(f, m.kind)
        points = []
        for w in f.power_weights:
            problem = method_problem(base, f, name, w)
            res = minimise(problem, lo, hi, method=f.optimiser, budget=f.budget, population=f.population, seed=f.seed,
                           options=f.options, label=f"{name} lambda={w:g}")
            parts = problem.components(res.x[None, :])
            points.append({"power_weight": float(w), "cost": float(res.cost), "evaluations": int(res.n_evaluations),
                           "diverged": int(res.n_nonfinite), "wall_time": round(float(res.wall_time), 2),
                           "tuning_rmse_mm": float(np.mean(parts["tracking_rmse"])),
                           "tuning_power_w": float(np.mean(parts["mean_power"])),
                           "z": [float(v) for v in res.x], "gains": _gains(m.kind, res.x)})
        fronts[name] = {**m.model_dump(mode="json"), "points": points}
    return {"fingerprint": fingerprint(proc), "procedure": proc, "fronts": fronts}


def load_store(path: str | Path) -> dict[str, Any]:
    """Read a fronts store; ConfigError naming the file on a missing file or a bad layout."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("the fronts store does not exist (run the comparison to tune it)", file=str(path))
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or not {"fingerprint", "procedure", "fronts"} <= set(data):
        raise ConfigError("a fronts store holds fingerprint, procedure and fronts", file=str(path))
    if fingerprint(data["procedure"]) != data["fingerprint"]:
        raise ConfigError("the store's fingerprint is not the hash of its own procedure (edited by hand?)", file=str(path),
                          key_path=("fingerprint",))
    return data


def write_store(path: str | Path, store: dict[str, Any], command: str) -> Path:
    """Write a store with a header naming the command that produced it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    head = ("# seed 000 fair comparison: tuned gains of every method per power weight (experiments/seed000_fronts.py)\n"
            f"# produced by: {command}\n# date {date.today().isoformat()}; loaded when 'fingerprint' matches the config's procedure\n")
    path.write_text(head + yaml.safe_dump(store, sort_keys=False, width=120))
    return path


def store_point(store: dict[str, Any], method: str, power_weight: float, where: str = "store") -> dict[str, Any]:
    """The point of ``method`` at ``power_weight`` (ConfigError if absent)."""
    fronts = store["fronts"]
    if method not in fronts:
        raise ConfigError(f"no method {method!r} in the fronts store; methods: {', '.join(fronts)}", file=where)
    for p in fronts[method]["points"]:
        if abs(p["power_weight"] - power_weight) <= 1e-12 * max(1.0, abs(power_weight)):
            return {**p, "kind": fronts[method]["kind"], "order": fronts[method].get("order"),
                    "input": fronts[method].get("input", "pose"), "noise_model": fronts[method].get("noise_model", "discrete")}
    raise ConfigError(f"method {method!r} has no point at power_weight {power_weight:g}", file=where)


def tuned_point(spec, cfg, config_file: str | None = None, store: dict | None = None) -> dict:
    """The fronts-store point a ``tuned:`` controller names (seed000_fronts; ``store``: this run's own)."""
    t = spec.tuned
    w = t.power_weight
    if w is None:
        if cfg.fronts is None:
            raise ConfigError("tuned.power_weight is needed without a fronts section", file=config_file)
        w = cfg.fronts.reference_power_weight
    if t.store is None:
        if store is None:  # this config's own fronts, not tuned or loaded yet: its tracked store
            if cfg.fronts is None:
                raise ConfigError("tuned.store is needed without a fronts section", file=config_file)
            store = load_store(_resolve_gains_path(cfg.fronts.store, config_file))
    else:
        store = load_store(_resolve_gains_path(t.store, config_file))
    point = store_point(store, t.method, float(w), where=str(config_file))
    point["tuning_pose_sensor"] = (store.get("procedure", {}).get("scenario") or {}).get("pose_sensor")
    if point["kind"] != spec.kind:
        raise ConfigError(f"tuned method {t.method!r} is an {point['kind']} method, the controller is {spec.kind}",
                          file=config_file)
    if spec.kind == "lkf" and point["noise_model"] != spec.kalman.noise_model:
        raise ConfigError(f"tuned method {t.method!r} was tuned with the {point['noise_model']} noise model, the controller "
                          f"uses {spec.kalman.noise_model}", file=config_file)
    if spec.kind == "observer" and (point["order"] != spec.observer.order or point["input"] != spec.observer.input):
        raise ConfigError(f"tuned method {t.method!r} was tuned with order {point['order']} on the {point['input']}, "
                          f"the controller has order {spec.observer.order} on the {spec.observer.input}", file=config_file)
    return point


def tuned_settings(spec, cfg, config_file: str | None = None, label: str = "", store: dict | None = None) -> ControllerSettings:
    """:class:`ControllerSettings` of a ``tuned:`` controller: the store point's LQR weights (python-control) and omega_0 / sigma_a."""
    point = tuned_point(spec, cfg, config_file, store)
    gains = point["gains"]
    kp, kd = lqr_from_weights(gains["q_p"], gains["q_d"], gains["r"])
    if spec.kind == "observer":
        return ControllerSettings("observer", kp, kd, order=spec.observer.order, bandwidth=np.asarray(gains["omega0"], float),
                                  observer_input=spec.observer.input, label=label)
    k, ps = spec.kalman, cfg.pose_sensor
    std = k.measurement_std if k.measurement_std is not None else (ps.position_std, ps.position_std, ps.heading_std)
    tuned_ps = point.get("tuning_pose_sensor") or {}
    if {"position_std", "heading_std"} <= set(tuned_ps):  # sigma_a was tuned for the tuning scenario's sigma_z
        tuned_std = (tuned_ps["position_std"], tuned_ps["position_std"], tuned_ps["heading_std"])
        if not np.allclose(np.asarray(std, float), np.asarray(tuned_std, float), rtol=1e-12, atol=0.0):
            raise ConfigError(f"tuned method {spec.tuned.method!r}'s sigma_a was tuned with sigma_z = {list(tuned_std)} (the "
                              f"tuning scenario's pose sensor), this controller's Kalman filter has {list(std)}; set "
                              "kalman.measurement_std to null or to those values", file=config_file,
                              key_path=("controllers", label, "kalman", "measurement_std") if label else ())
    return ControllerSettings("lkf", kp, kd, acceleration_noise=np.asarray(gains["acceleration_noise"], float),
                              measurement_std=np.asarray(std, float), noise_model=k.noise_model, label=label)


def _command(scenario) -> str:
    if sys.argv and Path(sys.argv[0]).name == "wheelsim":
        return " ".join(["wheelsim", *sys.argv[1:]])
    name = scenario.file
    try:
        name = str(Path(scenario.file).resolve().relative_to(Path.cwd()))
    except (TypeError, ValueError):
        pass
    return f"wheelsim run {name} --check --write-tuned"


def store_path(scenario) -> Path:
    p = Path(scenario.config.fronts.store)
    if not p.is_absolute() and scenario.file is not None:
        p = Path(scenario.file).resolve().parent / p
    return p


def tune_or_load(scenario) -> dict[str, Any]:
    """The store of the config's procedure: loaded if the tracked file's fingerprint matches, else tuned.

    A tuned store is written to the tracked file only when external writes are allowed; the
    returned dict carries ``source`` ("loaded" / "tuned"), ``written`` and ``command``.
    """
    from ..scenario import runner

    path = store_path(scenario)
    want = fingerprint(procedure(scenario))
    if path.is_file():
        try:
            store = load_store(path)
        except ConfigError:
            store = None
        if store is not None and store["fingerprint"] == want:
            return {**store, "source": "loaded", "path": str(path), "written": False}
    store = tune_fronts(scenario)
    command = _command(scenario)
    written = False
    if runner.external_writes_allowed():
        write_store(path, store, command)
        written = True
    return {**store, "source": "tuned", "path": str(path), "written": written, "command": command}


def evaluate_fronts(scenario, store: dict[str, Any], run_indices, seed: int,
                    known: dict[tuple[str, float], tuple[np.ndarray, np.ndarray]] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Every tuned gain set on the scenario's own robots and noise: {method: {rmse_mm, power_w}} (W, B) each.

    One batched run per method (every power weight x every robot; the same run indices, so the
    same robots and noise for every point and method). ``known`` maps (method, lambda) to the
    per-run (RMSE [mm], power [W]) of a point already simulated on these runs (a tuned case of the
    config, :func:`case_points`): it is taken, not run again.
    """
    f = scenario.config.fronts
    runs = [int(r) for r in run_indices]
    known = known or {}
    out = {}
    for name in f.methods:
        todo = [w for w in f.power_weights if (name, w) not in known]
        rmse, power = np.empty((len(f.power_weights), len(runs))), np.empty((len(f.power_weights), len(runs)))
        if todo:
            # the scenario's own robots and noise of these runs (also for one run: not the nominal robot)
            problem = method_problem(scenario, f, name, 0.0, runs=runs, seed=seed)
            parts = problem.components(np.array([store_point(store, name, w)["z"] for w in todo]), python_control=True)
            for k, w in enumerate(todo):
                i = f.power_weights.index(w)
                rmse[i], power[i] = parts["tracking_rmse"][k], parts["mean_power"][k]
        for (m, w), (r, p) in known.items():
            if m == name:
                i = f.power_weights.index(w)
                rmse[i], power[i] = r, p
        out[name] = {"rmse_mm": rmse, "power_w": power}
    return out


def case_points(cfg, metrics) -> dict[tuple[str, float], tuple[np.ndarray, np.ndarray]]:
    """The front points a run's cases already simulated: cases whose controller is ``tuned`` from this
    config's fronts and whose uncertainty switches are ``fronts.case``'s (same robots, noise, horizon)."""
    f = cfg.fronts
    ref = cfg.cases[f.case].model_dump(exclude={"controller"})
    out = {}
    for name, case in cfg.cases.items():
        t = cfg.controllers[case.controller].tuned
        if t is None or t.store is not None or case.model_dump(exclude={"controller"}) != ref:
            continue
        w = f.reference_power_weight if t.power_weight is None else t.power_weight
        out[(t.method, w)] = (1e3 * np.asarray(metrics[f"{name}.tracking_rmse"]), np.asarray(metrics[f"{name}.mean_power"]))
    return out


def front_points(rmse, power) -> tuple[np.ndarray, np.ndarray]:
    """The non-dominated points of a front (means over robots), sorted by increasing power."""
    r, p = np.asarray(rmse, float), np.asarray(power, float)
    keep = [i for i in range(len(r)) if np.isfinite(r[i]) and np.isfinite(p[i])
            and not np.any((r <= r[i]) & (p <= p[i]) & ((r < r[i]) | (p < p[i])))]
    order = sorted(keep, key=lambda i: p[i])
    return r[order], p[order]


def interpolate_front(rmse, power, *, at_power: float | None = None, at_rmse: float | None = None) -> float:
    """RMSE at a power, or power at an RMSE, along the front (straight lines in log10 power; NaN outside)."""
    r, p = front_points(rmse, power)
    if len(r) == 0:
        return float("nan")
    lp = np.log10(p)
    if at_power is not None:
        x = np.log10(at_power)
        if not lp[0] - 1e-12 <= x <= lp[-1] + 1e-12:
            return float("nan")
        return float(np.interp(x, lp, r)) if len(r) > 1 else float(r[0])
    if not r[-1] - 1e-12 <= at_rmse <= r[0] + 1e-12:
        return float("nan")
    return float(10 ** np.interp(at_rmse, r[::-1], lp[::-1])) if len(r) > 1 else float(p[0])


def matched_pairs(f, evaluation) -> dict[str, float]:
    """Metrics: each method's RMSE at the reference method's power, and power at its RMSE (reference lambda)."""
    ref = f.reference_method
    iw = f.power_weights.index(f.reference_power_weight)
    means = {k: (v["rmse_mm"].mean(axis=1), v["power_w"].mean(axis=1)) for k, v in evaluation.items()}
    r0, p0 = means[ref][0][iw], means[ref][1][iw]
    out = {}
    for name, (r, p) in means.items():
        if name == ref:
            continue
        key = f"{name}_vs_{ref}"
        rm, pm = interpolate_front(r, p, at_power=p0), interpolate_front(r, p, at_rmse=r0)
        out[f"{key}.rmse_at_equal_power"] = rm
        out[f"{key}.power_at_equal_rmse"] = pm
        out[f"{key}.rmse_ratio_at_equal_power"] = r0 / rm  # reference / method: < 1 means the reference is better
        out[f"{key}.power_ratio_at_equal_rmse"] = p0 / pm
    return out


# ---------------------------------------------------------------------------------------- the loop's hooks
def fronts_metrics(scenario, store: dict[str, Any], run_indices, seed: int, case_metrics=None) -> dict[str, np.ndarray]:
    """Per-run metrics of every front point (``front_<method>_<lambda>.tracking_rmse`` [m], ``.mean_power`` [W])
    and the matched pairs (one value each); points the cases ran (``case_metrics``) are not run again."""
    f = scenario.config.fronts
    known = case_points(scenario.config, case_metrics) if case_metrics is not None else None
    evaluation = evaluate_fronts(scenario, store, run_indices, seed, known)
    out: dict[str, np.ndarray] = {}
    for name, v in evaluation.items():
        for i, w in enumerate(f.power_weights):
            tag = f"front_{name}_{weight_tag(w)}"
            out[f"{tag}.tracking_rmse"] = 1e-3 * v["rmse_mm"][i]
            out[f"{tag}.mean_power"] = v["power_w"][i]
    out.update({k: np.array([v]) for k, v in matched_pairs(f, evaluation).items()})
    return out


def write_run_store(store: dict[str, Any], folder: Path) -> Path:
    """fronts.yaml in the run folder: the store this run used (loaded or tuned), in the tracked file's format."""
    clean = {k: store[k] for k in ("fingerprint", "procedure", "fronts")}
    return write_store(Path(folder) / "fronts.yaml", clean, store.get("command") or f"(loaded from {store['path']})")
