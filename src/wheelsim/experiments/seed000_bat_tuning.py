"""Seed 000 sec. 4: bat-algorithm tuning of the proposed controller (LQR weights + GPI bandwidth).

What is tuned (the parameterisation)
------------------------------------
Six numbers, log10-scaled inside the tuner (the box is given in natural units in the config):

    z = [log10 q_p,xy, log10 q_d,xy, log10 omega0,xy, log10 q_p,th, log10 q_d,th, log10 omega0,th]

x and y share one set (the robot is symmetric in the plane; the target moves in both), theta has
its own. r = 1 is fixed: the double-integrator LQR gain depends only on Q / r, so tuning r beside
q_p and q_d would add a direction of zero effect. The gains file written holds the full
``{q_p, q_d, r, omega0}`` per channel (x, y, theta), the form ``load_gains_file`` reads.

The objective (one batched compiled run per call)
-------------------------------------------------
The bats are scored on the case ``base.case`` of the scenario ``base.config`` (the comparison,
with ``base.overrides``, e.g. a 10 s horizon and other Monte Carlo / noise seeds so that the
robots tuned on are not the robots of the comparison). With S = ``robots_per_bat``:

* S = 1: every bat flies the NOMINAL robot (the fast case), with sensor noise, pulses and contact
  switching as in the case;
* S > 1: every bat flies the same S perturbed robots, the base scenario's Monte Carlo runs
  0..S-1 (robust tuning).

Every bat sees the same noise (run index s of the base scenario for its robot s: common random
numbers). Per run (robot s of bat i)

    J_is = 1000 * tracking_rmse [mm] + w_P * mean_power [W] + w_S * saturation [%]

(tracking RMSE against the TRUE target, mean electrical power of the true motors, share of the
recorded samples with a voltage at the limit; definitions in docs/seed000_experiments.md), and the
bat's cost is mean_s J_is + kappa * std_s J_is (population std; 0 for S = 1). ``w_P`` and ``w_S``
(``effort_weights``) stop the tuner from raising the gains until the 1 kHz pose noise, driven
through a fast observer, saturates the motors. The n_bats x S runs of one call are ONE
:func:`~wheelsim.experiments.seed000_closed_loop.simulate_tracking` batch, the generated fused
loop recording only the state, the reference and the voltages (the effort terms need the voltages).

Bat 0 starts at the hand-chosen gains of the base case's controller (``seed_hand_chosen``), so
the tuned cost can only be lower or equal; the comparison with the hand-chosen gains is computed
in a separate run of the same robots and noise (bitwise the same runs).
"""
from __future__ import annotations

import sys
import time
from datetime import date
from pathlib import Path

import numpy as np
from pydantic import Field, model_validator

from ..errors import ConfigError
from ..plotting import save
from ..report import table
from ..scenario.registry import registry
from ..scenario.runner import external_writes_allowed, load_scenario
from ..scenario.schema import CommonConfig, Strict
from ..sensors.pose import POSE_CHANNELS
from ..sim import Result
from ..tuning.bat import bat_optimize
from .seed000_closed_loop import (
    lqr_from_weights,
)
from .seed000_target_tracking import load_gains_file, write_gains_file
from .seed000_tuning_problem import PARAM_NAMES, TuningProblem, gains_from_z, hand_chosen_gains, z_from_gains

__all__ = [
    "SEED_MATLAB_WALL_TIME",
    "BaseSection",
    "Config",
    "Loop",
    "TuningSection",
    "run_tuning",
]

#: Wall time of the seed's whole MATLAB experiment [s] (seed 000, sec. 4).
SEED_MATLAB_WALL_TIME = 87.03
Range = tuple[float, float]


# ---------------------------------------------------------------------------------------- schema
class BaseSection(Strict):
    """``base:``: the scenario and case the bats fly (robot, target, sensors, pulses, horizon)."""

    config: str = Field("seed000_comparison.yaml", description="loop: seed000_target_tracking YAML; relative to this file's folder")
    case: str = Field("proposed_hand", description="case of the base config: its uncertainty switches and its controller's observer order/input")
    overrides: list[str] = Field(default_factory=list, description="--set style overrides of the base config (horizon, seeds)")


class TuningSection(Strict):
    """``tuning:``: the bat algorithm, the search box, the objective."""

    n_bats: int = Field(30, ge=1)
    n_iterations: int = Field(60, ge=0)
    robots_per_bat: int = Field(1, ge=1, description="1: the nominal robot; S > 1: the base's Monte Carlo runs 0..S-1")
    kappa: float = Field(1.0, ge=0, description="cost = mean + kappa * std over the robots")
    effort_weights: dict[str, float] = Field(
        default_factory=lambda: {"mean_power": 0.02, "saturation": 0.05},
        description="w_P [mm/W] on the mean electrical power, w_S [mm/%] on the saturated share")
    q_p: Range = Field((1.0e3, 1.0e7), description="box of q_p (r = 1), log-scaled")
    q_d: Range = Field((1.0, 1.0e4), description="box of q_d, log-scaled")
    omega0: Range = Field((10.0, 300.0), description="box of the observer bandwidth [rad/s], log-scaled")
    seed_hand_chosen: bool = Field(True, description="bat 0 starts at the base controller's hand-chosen gains")
    bounds: str = Field("clip", pattern="^(clip|reflect)$")
    f_range: Range = (0.0, 2.0)
    alpha: float = Field(0.9, gt=0, le=1)
    gamma: float = Field(0.9, ge=0)
    walk_scale: float = Field(0.01, gt=0)
    gains_output: str | None = Field("tuned/seed000_gains.yaml", description="tracked file the tuned gains go to, only with "
                                     "--write-tuned (always also tuned_gains.yaml in the run folder); relative to this file's folder")

    @model_validator(mode="after")
    def _check(self):
        for name in ("q_p", "q_d", "omega0"):
            lo, hi = getattr(self, name)
            if not 0 < lo < hi:
                raise ValueError(f"{name}: need 0 < low < high")
        unknown = set(self.effort_weights) - {"mean_power", "saturation"}
        if unknown or any(v < 0 for v in self.effort_weights.values()):
            raise ValueError("effort_weights takes mean_power and saturation, each >= 0")
        return self


class Config(CommonConfig):
    """Schema of a ``loop: seed000_bat_tuning`` scenario; ``seed`` seeds the bat algorithm."""

    base: BaseSection = Field(default_factory=BaseSection)
    tuning: TuningSection = Field(default_factory=TuningSection)


def _resolve(name: str, config_file: str | None) -> Path:
    p = Path(name)
    if not p.is_absolute() and config_file is not None:
        p = Path(config_file).resolve().parent / p
    return p


def load_base(cfg: Config, config_file: str | None):
    """The base scenario (the comparison with the tuning's overrides)."""
    path = _resolve(cfg.base.config, config_file)
    if not path.is_file():
        raise ConfigError("base config does not exist", file=config_file, key_path=("base", "config"))
    base = load_scenario(path, list(cfg.base.overrides))
    if base.config.loop != "seed000_target_tracking":
        raise ConfigError("base config must be a loop: seed000_target_tracking scenario", file=config_file, key_path=("base", "config"))
    if cfg.base.case not in base.config.cases:
        raise ConfigError(f"no case {cfg.base.case!r} in the base config; cases: {', '.join(base.config.cases)}",
                          file=config_file, key_path=("base", "case"))
    return base


def run_tuning(cfg: Config, config_file: str | None, seed: int):
    """Tune; returns (problem, BatResult, hand-chosen gains, initial positions, wall time [s])."""

    t = cfg.tuning
    base = load_base(cfg, config_file)
    problem = TuningProblem(base, cfg.base.case, t.robots_per_bat, t.kappa, t.effort_weights)
    lower = np.log10([t.q_p[0], t.q_d[0], t.omega0[0]] * 2)
    upper = np.log10([t.q_p[1], t.q_d[1], t.omega0[1]] * 2)
    hand = hand_chosen_gains(base, cfg.base.case)
    gen = np.random.default_rng(seed)
    start = time.perf_counter()
    x0 = lower + (upper - lower) * gen.random((t.n_bats, 6))
    if t.seed_hand_chosen:
        x0[0] = np.clip(z_from_gains(**hand), lower, upper)
    res = bat_optimize(problem, lower, upper, rng=gen, n_bats=t.n_bats, n_iterations=t.n_iterations,
                       f_min=t.f_range[0], f_max=t.f_range[1], alpha=t.alpha, gamma=t.gamma,
                       walk_scale=t.walk_scale, bounds=t.bounds, initial_positions=x0)
    wall = time.perf_counter() - start
    return problem, res, hand, x0, wall


#: Robots of the held-out check (the base config's own Monte Carlo runs 0..N-1).
HELDOUT_ROBOTS = 8


def heldout_problem(cfg: Config, config_file: str | None, problem: TuningProblem) -> TuningProblem:
    """The tuning's objective on the base config's OWN robots and noise (its seeds, not the overrides'), the
    tuning's horizon, :data:`HELDOUT_ROBOTS` perturbed robots: a check the tuner cannot have fitted."""
    keep = [o for o in cfg.base.overrides if o.split("=", 1)[0].strip() not in ("seed", "monte_carlo.seed")]
    base = load_scenario(_resolve(cfg.base.config, config_file), keep)
    if base.config.seed == problem.seed:
        raise ConfigError("the held-out check needs the base config's own noise seed to differ from the tuning's",
                          file=config_file, key_path=("base", "overrides"))
    t = cfg.tuning
    return TuningProblem(base, cfg.base.case, HELDOUT_ROBOTS, t.kappa, t.effort_weights)


def _command(config_file: str | None) -> str:
    if sys.argv and Path(sys.argv[0]).name == "wheelsim":
        return " ".join(["wheelsim", *sys.argv[1:]])
    return f"wheelsim run {config_file}"


def write_tuned_gains(path: Path, gains: dict[str, np.ndarray], header: str) -> bool:
    """Write the gains file unless it already holds exactly these gains (keeps a committed file stable); True if written."""

    path = Path(path)

    if path.is_file():
        try:
            old = load_gains_file(path)
        except ConfigError:  # an unreadable file is replaced
            old = None
        if old is not None and all(np.array_equal(old[k], np.asarray(gains[k], dtype=float)) for k in old):
            return False
    path.parent.mkdir(parents=True, exist_ok=True)
    write_gains_file(path, gains["q_p"], gains["q_d"], gains["r"], gains["omega0"], comment=header)
    return True


# ---------------------------------------------------------------------------------------- loop
@registry("loop").register("seed000_bat_tuning", Config)
class Loop:
    """Bat tuning of the seed 000 proposed controller: one 'tuning' case holding the convergence history."""

    perturbable: tuple[str, ...] = ()

    def __init__(self) -> None:
        self.metric_units = {"cost": "mm", "best_cost": "mm", "tracking_rmse_mean": "mm", "tracking_rmse_std": "mm", "mean_power": "W",
                             "saturation": "%", "effort_penalty": "mm", "cost_ratio": "1", "tracking_rmse_ratio": "1",
                             "evaluations": "1", "objective_calls": "1", "hand_cost": "mm", "tuned_cost": "mm", "simulated_runs": "1", "wall_time": "s",
                             "simulation_time": "s", "per_run_step": "us", "iterations": "1", "n_bats": "1",
                             "robots_per_bat": "1", "matlab_wall_time": "s", "speedup_vs_matlab": "1",
                             "kp_xy": "1/s^2", "kd_xy": "1/s", "kp_theta": "1/s^2", "kd_theta": "1/s",
                             "omega0_xy": "rad/s", "omega0_theta": "rad/s", "q_p_xy": "1", "q_d_xy": "1",
                             "q_p_theta": "1", "q_d_theta": "1"}

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        return []

    def run(self, scenario, comps, run_indices: list[int], seed: int):

        cfg: Config = scenario.config
        problem, res, hand, x0, wall = run_tuning(cfg, scenario.file, seed)
        tuned_z = res.x
        tuned = gains_from_z(tuned_z)
        # the two gain sets on the same robots and noise, one batched run (row 0 hand, row 1 tuned)
        pair = problem.components(np.vstack([z_from_gains(**hand), tuned_z]), python_control=True)
        parts = {"hand": {k: v[0] for k, v in pair.items()}, "tuned": {k: v[1] for k, v in pair.items()}}
        metrics: dict[str, float] = {}
        w = cfg.tuning.effort_weights
        for name, p in parts.items():
            metrics[f"{name}.cost"] = float(p["cost"])
            metrics[f"{name}.tracking_rmse_mean"] = float(np.mean(p["tracking_rmse"]))
            metrics[f"{name}.tracking_rmse_std"] = float(np.std(p["tracking_rmse"]))
            metrics[f"{name}.mean_power"] = float(np.mean(p["mean_power"]))
            metrics[f"{name}.saturation"] = float(np.mean(p["saturation"]))
            metrics[f"{name}.effort_penalty"] = float(np.mean(w.get("mean_power", 0) * p["mean_power"] + w.get("saturation", 0) * p["saturation"]))
        for name, g in (("hand", hand), ("tuned", tuned)):
            kp, kd = lqr_from_weights(g["q_p"], g["q_d"], g["r"])
            kp, kd = np.asarray(kp, float).reshape(-1), np.asarray(kd, float).reshape(-1)
            metrics.update({f"{name}.q_p_xy": float(g["q_p"][0] / g["r"][0]), f"{name}.q_d_xy": float(g["q_d"][0] / g["r"][0]),
                            f"{name}.q_p_theta": float(g["q_p"][2] / g["r"][2]), f"{name}.q_d_theta": float(g["q_d"][2] / g["r"][2]),
                            f"{name}.kp_xy": float(kp[0]), f"{name}.kd_xy": float(kd[0]), f"{name}.kp_theta": float(kp[2]),
                            f"{name}.kd_theta": float(kd[2]), f"{name}.omega0_xy": float(g["omega0"][0]),
                            f"{name}.omega0_theta": float(g["omega0"][2])})
        metrics["tuned_over_hand.cost_ratio"] = metrics["tuned.cost"] / metrics["hand.cost"]
        # held out: the same two gain sets on robots and noise the tuner never saw (the base config's own
        # Monte Carlo runs 0..7 and noise seed, the tuning's horizon): bat 0 started at the hand gains, so
        # on the tuning robot tuned <= hand holds by construction; here it can fail
        held = heldout_problem(cfg, scenario.file, problem)
        hp = held.components(np.vstack([z_from_gains(**hand), tuned_z]), python_control=True)
        metrics["heldout.hand_cost"], metrics["heldout.tuned_cost"] = float(hp["cost"][0]), float(hp["cost"][1])
        metrics["heldout_tuned_over_hand.cost_ratio"] = float(hp["cost"][1] / hp["cost"][0])
        metrics["heldout_tuned_over_hand.tracking_rmse_ratio"] = float(np.mean(hp["tracking_rmse"][1]) / np.mean(hp["tracking_rmse"][0]))
        metrics["tuned_over_hand.tracking_rmse_ratio"] = metrics["tuned.tracking_rmse_mean"] / metrics["hand.tracking_rmse_mean"]
        n_steps = round(problem.setup.duration / problem.setup.dt)
        runs_simulated = int(sum(problem.run_counts[: res.n_calls]))
        metrics.update({
            "tuning.best_cost": float(res.cost), "tuning.evaluations": float(res.n_evaluations),
            "tuning.objective_calls": float(problem.calls), "tuning.simulated_runs": float(runs_simulated),
            "tuning.n_bats": float(cfg.tuning.n_bats), "tuning.iterations": float(cfg.tuning.n_iterations),
            "tuning.robots_per_bat": float(problem.S), "tuning.wall_time": wall,
            "tuning.simulation_time": problem.sim_time,
            "tuning.per_run_step": 1e6 * wall / max(runs_simulated * n_steps, 1),
            "tuning.matlab_wall_time": SEED_MATLAB_WALL_TIME, "tuning.speedup_vs_matlab": SEED_MATLAB_WALL_TIME / wall,
        })
        gains_written = None
        gains_changed = False
        header = (f"seed 000 bat-tuned gains (loop seed000_bat_tuning, config {scenario.name}, bat seed {seed})\n"
                  f"{cfg.tuning.n_bats} bats x {cfg.tuning.n_iterations} iterations, {problem.S} robot(s) per bat, "
                  f"kappa {cfg.tuning.kappa:g}, effort weights {dict(w)}\n"
                  f"tuned cost {res.cost:.6g} mm (hand-chosen {metrics['hand.cost']:.6g} mm); tracking RMSE "
                  f"{metrics['tuned.tracking_rmse_mean']:.4g} mm, power {metrics['tuned.mean_power']:.4g} W "
                  f"on case {cfg.base.case!r} of {cfg.base.config} with {list(cfg.base.overrides)}\n"
                  f"date {date.today().isoformat()}; command: {_command(scenario.file)}")
        gains_refused = None
        if cfg.tuning.gains_output is not None:
            target = _resolve(cfg.tuning.gains_output, scenario.file)
            if external_writes_allowed():  # a tracked file is rewritten only when asked (--write-tuned)
                gains_written = target
                gains_changed = write_tuned_gains(gains_written, tuned, header)
            else:
                gains_refused = str(target)
        T = res.n_calls
        result = Result(
            time=np.arange(T, dtype=float),
            signals={"best_cost": res.best_cost_history[None, :], "mean_loudness": res.mean_loudness_history[None, :],
                     "mean_pulse_rate": res.mean_pulse_rate_history[None, :],
                     "n_accepted": res.n_accepted_history[None, :].astype(float)},
            units={"best_cost": "mm", "mean_loudness": "1", "mean_pulse_rate": "1", "n_accepted": "1"},
            meta={"time_is": "iteration", "tuned_z": tuned_z.tolist(), "param_names": list(PARAM_NAMES),
                  "initial_positions": x0.tolist(), "tuned_gains": {k: v.tolist() for k, v in tuned.items()},
                  "hand_gains": {k: np.asarray(v).tolist() for k, v in hand.items()},
                  "gains_header": header, "gains_file": None if gains_written is None else str(gains_written),
                  "gains_file_changed": gains_changed, "gains_file_not_written": gains_refused,
                  "channels": list(POSE_CHANNELS)},
        )
        return {"tuning": result}, {k: np.array([v]) for k, v in metrics.items()}

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:

        m = {k: float(v[0]) for k, v in outcome.metrics.items()}
        rows = [[name, f"{m[f'{name}.cost']:.4g}", f"{m[f'{name}.tracking_rmse_mean']:.4g} ± {m[f'{name}.tracking_rmse_std']:.2g}",
                 f"{m[f'{name}.mean_power']:.3g}", f"{m[f'{name}.saturation']:.3g}",
                 f"{m[f'{name}.kp_xy']:.4g} / {m[f'{name}.kd_xy']:.4g} / {m[f'{name}.omega0_xy']:.4g}",
                 f"{m[f'{name}.kp_theta']:.4g} / {m[f'{name}.kd_theta']:.4g} / {m[f'{name}.omega0_theta']:.4g}"]
                for name in ("hand", "tuned")]
        t1 = table(["gains", "cost [mm]", "RMSE [mm]", "power [W]", "saturated [%]", "K_p / K_d / omega0 (x, y)",
                    "K_p / K_d / omega0 (theta)"], rows)
        wall = m["tuning.wall_time"]
        t2 = table(["run", "bats x iterations", "robots/bat", "evaluations", "wall time [s]", "per run-step [us]"],
                   [["ours (Python, compiled loop)", f"{m['tuning.n_bats']:.0f} x {m['tuning.iterations']:.0f}",
                     f"{m['tuning.robots_per_bat']:.0f}", f"{m['tuning.evaluations']:.0f}", f"{wall:.2f}",
                     f"{m['tuning.per_run_step']:.3g}"],
                    ["seed 000 (MATLAB, whole experiment)", "?", "?", "?", f"{SEED_MATLAB_WALL_TIME:.2f}", "?"]])
        meta = outcome.results["tuning"].meta
        gfile = meta.get("gains_file")
        if gfile:
            gfile = (f"\n\ntuned gains written to {gfile}" if meta.get("gains_file_changed", True)
                     else f"\n\n{gfile} already holds these gains: left unchanged")
        elif meta.get("gains_file_not_written"):
            gfile = (f"\n\n{meta['gains_file_not_written']} NOT rewritten (tuned_gains.yaml in the run folder); "
                     "--write-tuned updates it")
        return [f"Tuned against hand-chosen gains (same robots, same noise)\n{t1}",
                f"Wall time of the tuning beside the seed's MATLAB run (ours / MATLAB = {wall / SEED_MATLAB_WALL_TIME:.3g})\n{t2}"
                + (gfile or "")]

    def figures(self, outcome, folder: Path) -> list[Path]:
        import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)
        res = outcome.results["tuning"]
        it = res.time
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        axes[0].plot(it, res["best_cost"][0], color="C0")
        axes[0].axhline(float(outcome.metrics["hand.cost"][0]), color="0.5", ls="--", label="hand-chosen gains")
        axes[0].set_ylabel("best cost [mm]")
        axes[0].legend(fontsize="small")
        axes[1].plot(it, res["mean_loudness"][0], color="C1")
        axes[1].set_ylabel("mean loudness A")
        axes[2].plot(it, res["mean_pulse_rate"][0], color="C2")
        axes[2].set_ylabel("mean pulse rate r")
        axes[2].set_xlabel("iteration")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        axes[0].set_title("bat tuning: convergence")
        fig.tight_layout()
        return [save(fig, folder / "convergence.png")]

    def external_outputs(self, scenario) -> dict[tuple, Path]:
        """``tuning.gains_output``: the gains file this run writes outside its run folder (if set)."""
        out = scenario.config.tuning.gains_output
        return {} if out is None else {("tuning", "gains_output"): _resolve(out, scenario.file)}

    def artifacts(self, outcome, folder: Path) -> list[Path]:
        """The tuned gains, in the run folder, in the format ``gains_file:`` reads."""

        res = outcome.results["tuning"]
        g = res.meta["tuned_gains"]
        path = folder / "tuned_gains.yaml"
        write_gains_file(path, g["q_p"], g["q_d"], g["r"], g["omega0"], comment=res.meta["gains_header"])
        return [path]
