"""Which optimiser, measured: the bat algorithm, differential evolution and CMA-ES at equal budgets.

Usage::

    python benchmarks/tuners.py                # full: 41 min under load, ~25 min quiet (estimate)
    python benchmarks/tuners.py --quick        # smoke run: 2 s horizon, 30 x 11 evaluations, few seeds (~40 s)
    python benchmarks/tuners.py --speed-only   # the C-peer speed target alone (~6 min)

Every method runs through :func:`wheelsim.tuning.minimise` with the same population (30), the same
budget of objective evaluations (30 x 61 = 1830, the bat tuning's 30 bats x (60 + 1) calls) and
method seeds 0..n-1, on

- **seed 000's tuning problem**, built as ``configs/seed000_bat_tuning.yaml`` builds it
  (:func:`wheelsim.experiments.seed000_bat_tuning.run_tuning`): its base scenario and case, the
  log10 box of (q_p, q_d, omega_0) per channel, the cost (1000 x RMSE + 0.02 x power + 0.05 x
  saturation, mean + kappa std), every method started at the hand-chosen gains (``x0``: bat 0,
  DE's first member, CMA-ES's mean; the config's ``seed_hand_chosen``) and the bat at the
  config's settings. ``nominal``: ``robots_per_bat = 1``; ``robust``: 8 robots per candidate
  (runs 0-7 of the base's Monte Carlo batch, common random numbers). The robust problem is 8x
  dearer, so it runs on fewer seeds (``--robust-seeds``; the table and JSON say how many).
- **four standard functions** (sphere, Rosenbrock, Rastrigin, Ackley; dimension 6 like the gain
  problem, and 10), each shifted so that its known minimum, 0, lies at a point o drawn per seed
  in the central 80 % of the usual box (a minimum at the box centre would hand CMA-ES, which
  starts there, the answer); no ``x0``.

The table: best cost over seeds (median, min, max), the evaluations to reach the bat's median
best (median over seeds; never reached counts as never), and whether that is at most half the
budget. ``benchmarks/figures/tuners_<problem>.png``: best so far against evaluations.

Speed target (issue 9): bat tuning 30 x 60 (61 objective calls) on the nominal robot and robust
(x 8 robots), numba on ONE thread (``numba.set_num_threads(1)``: the fused loop's chunks run on
``numba.get_num_threads()`` threads), wall time <= 1.5x the C peer's (``seed000_c_peer.py``) time
for the same run-steps: the C loop replays the very populations the bat asked for, at the same
batch sizes (30 and 240 runs of 10 000 steps per call), after the bat run in the same process.
Writes ``benchmarks/results_tuners.json``.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _common import git_state, table, versions, write_json  # noqa: E402

CONFIG = ROOT / "configs" / "seed000_bat_tuning.yaml"
DEFAULT_OUTPUT = HERE / "results_tuners.json"
FIGURES = HERE / "figures"
METHODS = ("bat", "differential_evolution", "cmaes")
SHORT = {"bat": "bat", "differential_evolution": "DE", "cmaes": "CMA-ES"}
TARGET_RATIO = 1.5
POPULATION = 30


# ------------------------------------------------------------------------------ standard functions
def sphere(X: np.ndarray) -> np.ndarray:
    """f(z) = sum z_i^2; minimum 0 at z = 0."""
    return np.sum(X**2, axis=1)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    """f(z) = sum 100 (z_{i+1} - z_i^2)^2 + (1 - z_i)^2 (Rosenbrock 1960); minimum 0 at z = 1."""
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def rastrigin(X: np.ndarray) -> np.ndarray:
    """f(z) = 10 d + sum z_i^2 - 10 cos(2 pi z_i) (Rastrigin 1974); minimum 0 at z = 0."""
    return 10.0 * X.shape[1] + np.sum(X**2 - 10.0 * np.cos(2.0 * np.pi * X), axis=1)


def ackley(X: np.ndarray) -> np.ndarray:
    """f(z) = -20 exp(-0.2 sqrt(mean z^2)) - exp(mean cos 2 pi z) + 20 + e (Ackley 1987); minimum 0 at z = 0."""
    a = -20.0 * np.exp(-0.2 * np.sqrt(np.mean(X**2, axis=1)))
    return a - np.exp(np.mean(np.cos(2.0 * np.pi * X), axis=1)) + 20.0 + np.e


#: name -> (function, its minimiser z*, half-width or box (lo, hi) per coordinate), the usual boxes.
FUNCTIONS = {
    "sphere": (sphere, 0.0, (-5.12, 5.12)),
    "rosenbrock": (rosenbrock, 1.0, (-5.0, 10.0)),
    "rastrigin": (rastrigin, 0.0, (-5.12, 5.12)),
    "ackley": (ackley, 0.0, (-32.768, 32.768)),
}


def shifted(name: str, dim: int, seed: int):
    """(objective, lower, upper, minimiser) of function ``name`` shifted so its minimum 0 lies at o:
    f_o(x) = f(x - o + z*), o uniform in the central 80 % of the box (drawn from seed alone)."""
    fn, zstar, (lo, hi) = FUNCTIONS[name]
    width = hi - lo
    o = np.random.default_rng([2024, dim, seed]).uniform(lo + 0.1 * width, hi - 0.1 * width, dim)
    return (lambda X: fn(np.asarray(X) - o + zstar)), np.full(dim, lo), np.full(dim, hi), o


# ------------------------------------------------------------------------------ seed 000's problem
def seed000_problem(robots: int, duration: float | None = None):
    """(TuningProblem, lower, upper, hand-chosen z, bat options, config) as ``run_tuning`` builds them."""
    from wheelsim.experiments.seed000_bat_tuning import load_base
    from wheelsim.experiments.seed000_tuning_problem import TuningProblem, hand_chosen_gains, z_from_gains
    from wheelsim.scenario import load_scenario

    overrides = [f"tuning.robots_per_bat={robots}"]
    scenario = load_scenario(str(CONFIG), overrides)
    cfg = scenario.config
    if duration is not None:  # --quick: a shorter horizon of the base scenario
        cfg.base.overrides[:] = [o for o in cfg.base.overrides if not o.startswith("sim.duration=")] + [f"sim.duration={duration:g}"]
    t = cfg.tuning
    base = load_base(cfg, scenario.file)
    problem = TuningProblem(base, cfg.base.case, t.robots_per_bat, t.kappa, t.effort_weights)
    lower = np.log10([t.q_p[0], t.q_d[0], t.omega0[0]] * 2)
    upper = np.log10([t.q_p[1], t.q_d[1], t.omega0[1]] * 2)
    x0 = np.clip(z_from_gains(**hand_chosen_gains(base, cfg.base.case)), lower, upper) if t.seed_hand_chosen else None
    bat = {"f_min": t.f_range[0], "f_max": t.f_range[1], "alpha": t.alpha, "gamma": t.gamma,
           "walk_scale": t.walk_scale, "bounds": t.bounds}
    return problem, lower, upper, x0, bat, cfg


# ------------------------------------------------------------------------------ the comparison
def _run(objective, lower, upper, method, budget, seed, x0=None, bat_options=None):
    from wheelsim.tuning import minimise

    opts = dict(bat_options or {}) if method == "bat" else {}
    res = minimise(objective, lower, upper, method=method, budget=budget, population=POPULATION, seed=seed, x0=x0,
                   options=opts)
    return {"seed": seed, "best": res.cost, "x": res.x.tolist(), "n_evaluations": res.n_evaluations,
            "n_nonfinite": res.n_nonfinite, "wall_s": res.wall_time,
            "evaluations": res.evaluations.tolist(), "best_history": res.best_history.tolist()}


def _reach(run: dict, target: float) -> int | None:
    for n, b in zip(run["evaluations"], run["best_history"]):
        if b <= target:
            return n
    return None


def _median_reach(values: list[int | None]) -> float | None:
    """Median with None as +inf; None when the median itself is never (more than half never reach)."""
    med = float(np.median([np.inf if v is None else v for v in values]))
    return None if not np.isfinite(med) else med


def summarise(runs: dict[str, list[dict]], budget: int) -> dict:
    """Per method: best over seeds, evaluations to the bat's median best, the half-budget verdict."""
    target = statistics.median(r["best"] for r in runs["bat"])
    out = {"bat_median_best": target, "methods": {}}
    for method, rs in runs.items():
        best = [r["best"] for r in rs]
        reach = [_reach(r, target) for r in rs]
        med = _median_reach(reach)
        out["methods"][method] = {
            "seeds": len(rs), "median_best": statistics.median(best), "min_best": min(best), "max_best": max(best),
            "evaluations_to_bat_median_best": reach, "median_evaluations_to_bat_median_best": med,
            "seeds_reaching_within_half_budget": sum(v is not None and v <= budget / 2 for v in reach),
            "reaches_in_at_most_half_budget": None if method == "bat" else (med is not None and med <= budget / 2),
            "n_nonfinite": sum(r["n_nonfinite"] for r in rs), "median_wall_s": statistics.median(r["wall_s"] for r in rs)}
    return out


def compare(name, make, seeds, budget, log) -> dict:
    """Every method on ``make(seed) -> (objective, lower, upper, x0, bat options)`` for each seed."""
    runs: dict[str, list[dict]] = {m: [] for m in METHODS}
    load = os.getloadavg()
    for method in METHODS:
        for seed in seeds:
            objective, lower, upper, x0, bat = make(seed)
            runs[method].append(_run(objective, lower, upper, method, budget, seed, x0, bat))
        log(f"  {name}: {SHORT[method]} done, median best {statistics.median(r['best'] for r in runs[method]):.6g} "
            f"(load {os.getloadavg()[0]:.2f})")
    return {"problem": name, "budget": budget, "population": POPULATION, "seeds": list(seeds), "runs": runs,
            "load_average_start": list(load), "load_average_end": list(os.getloadavg()), **summarise(runs, budget)}


# ------------------------------------------------------------------------------ speed target
def speed_target(robots: int, duration: float | None, iterations: int, repeats: int, log) -> dict:
    """Bat tuning on ONE numba thread, then the C peer on the populations it asked for (same run-steps)."""
    import numba

    from seed000_c_peer import CPeerLoop, _Breakdown, _with_threads, build_library
    from wheelsim.control.lqr import double_integrator_gains
    from wheelsim.experiments.seed000_closed_loop import ControllerSettings, simulate_tracking
    from wheelsim.experiments.seed000_tuning_problem import table_from_z

    problem, lower, upper, x0, bat, cfg = seed000_problem(robots, duration)
    t = cfg.tuning
    build_library()
    populations: list[np.ndarray] = []

    def objective(Z):
        populations.append(np.array(Z, copy=True))
        return problem(Z)

    def c_inputs(Z):  # as TuningProblem.components builds one batch (the closed-form LQR gains)
        table_ = np.repeat(table_from_z(Z), problem.S, axis=0)
        kp, kd = double_integrator_gains(table_[:, 0:3], table_[:, 3:6], table_[:, 6:9])
        settings = ControllerSettings("observer", kp, kd, order=problem.order, bandwidth=table_[:, 9:12].copy(),
                                      observer_input=problem.observer_input, label="bat")
        n = Z.shape[0]
        return problem.robot(n), settings, problem.setup, problem.run_indices(n), problem.seed

    budget = t.n_bats * (iterations + 1)
    warm = lower + (upper - lower) * np.random.default_rng(99).random((t.n_bats, lower.size))
    _with_threads(1, lambda: problem(warm))  # warm-up: fused loop, then C
    CPeerLoop(*c_inputs(warm)).run()
    load0 = os.getloadavg()
    best: dict = {"bat_wall_all_s": [], "c_run_loop_all_s": []}
    for _ in range(repeats):  # each repeat: the bat run, then the C loop on its populations; minima kept
        populations.clear()
        sim0 = problem.sim_time
        with _Breakdown() as split:
            start, cpu = time.perf_counter(), time.process_time()
            res = _with_threads(1, lambda: _run(objective, lower, upper, "bat", budget, cfg.seed, x0, bat))
            wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        load1 = os.getloadavg()
        c_run = c_setup = c_cpu = 0.0
        for Z in populations:
            s0 = time.perf_counter()
            loop = CPeerLoop(*c_inputs(Z))
            s1, p1 = time.perf_counter(), time.process_time()
            last = loop.run()
            c_run += time.perf_counter() - s1
            c_cpu += time.process_time() - p1
            c_setup += s1 - s0
        best["bat_wall_all_s"].append(wall)
        best["c_run_loop_all_s"].append(c_run)
        if wall <= min(best["bat_wall_all_s"]):
            best.update(bat_wall_s=wall, bat_cpu_over_wall=cpu / wall, bat_simulation_s=problem.sim_time - sim0,
                        bat_fused_loop_run_s=split.spent["fused_loop_run"], bat_draw_normals_s=split.spent["draw_normals"],
                        bat_simulator_run_s=split.spent["simulator_run"], bat_best=res["best"], load_average_after_bat=list(load1))
        if c_run <= min(best["c_run_loop_all_s"]):
            best.update(c_run_loop_s=c_run, c_cpu_over_wall=c_cpu / c_run, c_python_setup_s=c_setup)
    load2 = os.getloadavg()
    # the same trajectory: the last population once more through wheelsim, against the C loop's
    out = _with_threads(1, lambda: simulate_tracking(*c_inputs(populations[-1]), record=("reference", "voltage")))
    diff = float(np.max(np.abs(np.asarray(out["state"]) - last.state)))
    run_steps = sum(Z.shape[0] * problem.S for Z in populations) * (problem.setup.duration / problem.setup.dt)
    wall, c_run, c_setup = best["bat_wall_s"], best["c_run_loop_s"], best["c_python_setup_s"]
    ratio = wall / c_run
    log(f"  speed, {robots} robot(s) per bat: bat {wall:.2f} s (simulation {best['bat_simulation_s']:.2f} s), C {c_run:.2f} s "
        f"(+ set-up {c_setup:.2f} s): ratio {ratio:.3g} (load {load0[0]:.2f} -> {load2[0]:.2f})")
    return {"robots_per_bat": robots, "n_bats": t.n_bats, "objective_calls": len(populations), "repeats": repeats,
            "batch_runs_per_call": t.n_bats * problem.S, "steps_per_run": round(problem.setup.duration / problem.setup.dt),
            "run_steps": int(round(run_steps)), "numba_threads": 1, "numba_threads_available": numba.config.NUMBA_NUM_THREADS,
            **best, "bat_outside_simulation_s": wall - best["bat_simulation_s"],
            # the bat run split: the generated function, the noise, the Simulator around them, the rest
            # (simulate_tracking's composition, the cost's metrics, the optimiser itself)
            "bat_simulator_setup_s": best["bat_simulator_run_s"] - best["bat_fused_loop_run_s"] - best["bat_draw_normals_s"],
            "bat_rest_s": wall - best["bat_simulator_run_s"],
            "ratio_to_c_run_loop": ratio, "ratio_to_c_with_setup": wall / (c_run + c_setup),
            "fused_loop_run_over_c_run_loop": best["bat_fused_loop_run_s"] / c_run,
            "us_per_run_step_bat": wall / run_steps * 1e6, "us_per_run_step_c": c_run / run_steps * 1e6,
            "target": TARGET_RATIO, "met": ratio <= TARGET_RATIO, "max_abs_state_difference_to_c": diff,
            "load_average_before_bat": list(load0), "load_average_after_c": list(load2)}


# ------------------------------------------------------------------------------ report
def _fmt(v) -> str:
    return "never" if v is None else f"{v:.0f}"


def table_rows(results: list[dict]) -> list[list[str]]:
    rows = []
    for r in results:
        for method, s in r["methods"].items():
            verdict = "-" if s["reaches_in_at_most_half_budget"] is None else ("yes" if s["reaches_in_at_most_half_budget"] else "NO")
            rows.append([r["problem"], SHORT[method], str(s["seeds"]), str(r["budget"]), f"{s['median_best']:.4g}",
                         f"{s['min_best']:.4g}", f"{s['max_best']:.4g}", _fmt(s["median_evaluations_to_bat_median_best"]),
                         f"{s['seeds_reaching_within_half_budget']}/{s['seeds']}", verdict, f"{s['median_wall_s']:.2f}"])
    return rows


def plot(result: dict, folder: Path) -> Path:
    """Best cost so far against evaluations: median over seeds and the min-max band, per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    floor = 1e-12
    for method, runs in result["runs"].items():
        grid = np.unique(np.concatenate([r["evaluations"] for r in runs]))
        curves = np.array([[min([b for n, b in zip(r["evaluations"], r["best_history"]) if n <= g] or [np.inf])
                            for g in grid] for r in runs])
        curves = np.maximum(curves, floor)
        line, = ax.plot(grid, np.median(curves, axis=0), label=f"{SHORT[method]} (median of {len(runs)})")
        ax.fill_between(grid, curves.min(axis=0), curves.max(axis=0), color=line.get_color(), alpha=0.2, lw=0)
    ax.axhline(result["bat_median_best"], color="0.4", ls=":", lw=1, label="bat's median best")
    if not result["problem"].startswith("seed000"):  # distance to the known minimum 0, over decades
        ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("best cost so far" + (" [mm]" if result["problem"].startswith("seed000") else " (minimum 0)"))
    ax.set_title(f"{result['problem']}: population {result['population']}, budget {result['budget']}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"tuners_{result['problem']}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 2 s horizon, 30 x 11 evaluations, 3 seeds (1 robust), dimension 6 only")
    parser.add_argument("--functions-only", action="store_true", help="the standard functions only (no seed 000, no speed)")
    parser.add_argument("--seeds", type=int, default=None, help="method seeds 0..n-1 (default 10, quick 3)")
    parser.add_argument("--robust-seeds", type=int, default=None, help="seeds of the robust problem (default 5, quick 1)")
    parser.add_argument("--speed-repeats", type=int, default=None,
                        help="bat run + C replay this many times, minima kept (default 2, quick 1)")
    parser.add_argument("--speed-only", action="store_true", help="only the speed target against the C peer")
    parser.add_argument("--skip-speed", action="store_true", help="skip the speed target against the C peer")
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help="JSON file (default: %(default)s)")
    parser.add_argument("--figures", type=Path, default=FIGURES, help="folder of the figures (default: %(default)s)")
    args = parser.parse_args(argv)
    quick = args.quick
    seeds = range(args.seeds if args.seeds is not None else (3 if quick else 10))
    robust_seeds = range(args.robust_seeds if args.robust_seeds is not None else (1 if quick else 5))
    iterations = 10 if quick else 60
    budget = POPULATION * (iterations + 1)
    duration = 2.0 if quick else None
    dims = (6,) if quick else (6, 10)
    started, load_start = time.perf_counter(), os.getloadavg()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - started:6.0f} s] {msg}", flush=True)

    from wheelsim.tuning import cma_available

    if not cma_available():
        print("tuners: CMA-ES needs the optional 'cma' package (pip install 'wheelsim[cma]'); it is required here.")
        return 2
    import cma

    results, figures, speed = [], [], []

    def save(complete: bool) -> None:  # after every problem too: a long run interrupted keeps what it measured
        write_json(args.output, {
            "mode": "quick" if quick else "full", "complete": complete,
            "command": " ".join(["python", "benchmarks/tuners.py", *(sys.argv[1:] if argv is None else argv)]),
            "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
            "load_average_start": list(load_start), "load_average_end": list(os.getloadavg()),
            "versions": {**versions(), "cma": cma.__version__}, "git": git_state(ROOT),
            "settings": {"population": POPULATION, "budget": budget, "seeds": list(seeds), "robust_seeds": list(robust_seeds),
                         "dimensions": list(dims), "seed000_duration_s": duration or "config (10 s)",
                         "half_budget_rule": "median over seeds of the evaluations to reach the bat's median best cost "
                                             "<= budget / 2 (a seed that never reaches it counts as never)",
                         "standard_functions": "f(x - o + z*), o uniform in the central 80 % of the box, drawn per seed; "
                                               "minimum 0"},
            "results": results, "speed_target": speed, "figures": figures, "total_s": time.perf_counter() - started,
        })

    if not args.speed_only:
        for dim in dims:
            for name in FUNCTIONS:
                def make(seed, name=name, dim=dim):
                    objective, lo, hi, _ = shifted(name, dim, seed)
                    return objective, lo, hi, None, None
                results.append(compare(f"{name}_{dim}d", make, seeds, budget, log))
        save(False)
    if not args.functions_only and not args.speed_only:
        for label, robots, sds in (("seed000_nominal", 1, seeds), ("seed000_robust", 8, robust_seeds)):
            log(f"{label}: building the problem ...")
            problem, lower, upper, x0, bat, _ = seed000_problem(robots, duration)
            problem(np.tile(x0, (POPULATION, 1)))  # compile or load the fused loop before the first method
            results.append(compare(label, lambda seed, p=problem, lo=lower, hi=upper, z=x0, b=bat: (p, lo, hi, z, b),
                                   sds, budget, log))
            results[-1]["robots_per_bat"], results[-1]["x0"] = robots, x0.tolist()
            save(False)
    if not args.functions_only and not args.skip_speed:
        log("speed target: bat on one thread against the C peer ...")
        for robots in (1, 8):
            speed.append(speed_target(robots, duration, iterations, args.speed_repeats or (1 if quick else 2), log))
            save(False)
    for r in results:
        figures.append(str(plot(r, args.figures)))
    load_end = os.getloadavg()
    total = time.perf_counter() - started

    if results:
        print()
        print(table(["problem", "method", "seeds", "budget", "median best", "min best", "max best",
                     "evals to bat's median best (median)", "seeds within half budget", "<= half budget?", "wall/run [s]"],
                    table_rows(results)))
    if speed:
        print()
        print(table(["bat tuning, ONE thread", "run-steps", "bat wall [s]", "of it generated fn [s]", "C run_loop [s]",
                     "C set-up [s]", "ratio / C", "ratio / C + set-up", "target", "met?", "max |state - C|",
                     "CPU/wall bat, C", "load (1 min)"],
                    [[f"{s['robots_per_bat']} robot(s) per bat, {s['objective_calls']} calls x {s['batch_runs_per_call']} runs",
                      f"{s['run_steps']:.3g}", f"{s['bat_wall_s']:.2f}", f"{s['bat_fused_loop_run_s']:.2f}",
                      f"{s['c_run_loop_s']:.2f}", f"{s['c_python_setup_s']:.2f}", f"{s['ratio_to_c_run_loop']:.3g}",
                      f"{s['ratio_to_c_with_setup']:.3g}", f"<= {s['target']:g}", "yes" if s["met"] else "NO",
                      f"{s['max_abs_state_difference_to_c']:.1e}", f"{s['bat_cpu_over_wall']:.2f}, {s['c_cpu_over_wall']:.2f}",
                      f"{s['load_average_before_bat'][0]:.2f}-{s['load_average_after_c'][0]:.2f}"] for s in speed]))
    print(f"\n{'quick' if quick else 'full'} benchmark took {total:.0f} s; load average {load_start[0]:.2f} at the start, "
          f"{load_end[0]:.2f} at the end (1 min, {os.cpu_count()} CPUs); results in {args.output}; figures in {args.figures}")
    save(True)
    return 0

if __name__ == "__main__":
    sys.exit(main())
