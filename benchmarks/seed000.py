"""Benchmark the seed 000 closed loop against the issue-3 targets and against a naive numpy peer.

Usage::

    python benchmarks/seed000.py            # full run, about 4.5 min (robust tuning ~50 s, the commands ~2.5 min)
    python benchmarks/seed000.py --quick    # robust tuning on 4 iterations, extrapolated; shorter peers
    python benchmarks/seed000.py --skip-compile --skip-cli   # the in-process figures only

Everything is measured in this one invocation (the compile-time cases in child processes it
starts), printed as tables and written to ``benchmarks/results_seed000.json``. The loop is the
``proposed`` case of ``configs/seed000_comparison.yaml`` (GPI observer + bat-tunable LQR, sensor
noise, four force/torque pulses, switching contact radius) cut to 10 s at dt = 1 ms, run by
``simulate_tracking`` on the generated fused loop (the default) and on the Python engine
(``path="python"``); the tuner-facing cost is ``tracking_costs``. The ``wheelsim run`` cases time
whole shipped-config commands in child processes, first on empty compile caches, then warm. See
``seed000_peers.py`` for the naive re-implementation and ``README.md`` for what each number means.
"""

from __future__ import annotations

# Only the standard library at module level: the child mode times the heavy imports itself.
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

from _common import (benchmark_parser, count_files, fresh_cache_env, git_state, median_time, run_child_twice, table,
                     timed_calls, versions, write_json)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONFIG = ROOT / "configs" / "seed000_comparison.yaml"
CASE = "proposed"
DURATION = 10.0
DEFAULT_OUTPUT = HERE / "results_seed000.json"

# targets (issue 3, section 5)
TARGET_BAT_S = 15.0
TARGET_ROBUST_S = 90.0
TARGET_MC_S = 10.0
TARGET_US_PER_STEP = 0.6  # at B >= 240
# the generic fused loop replaced the hand-fused one: no slower than it was (figures below)
TARGET_CLI_COMPILE_S = 20.0  # cold - warm wall time of one shipped config's command
TARGET_CLI_CACHED_S = 1.0  # the first call of the loop in a second process on the filled caches
TARGET_CLI_WARM_S = {"seed000_comparison": 12.0, "seed000_target_tracking": 4.0, "seed001_trajectory_tracking": 2.5}
N_BATS, N_ITER, N_ROBUST = 30, 60, 8
ROBUST_SPREAD = 1.0  # robust cost = mean + ROBUST_SPREAD * std over the 8 robots

#: The hand-fused loop (experiments/seed000_compiled.py, deleted in 519210b) as
#: README.md recorded it at commit 86d59f3: two full runs on a quiet machine (min, max).
HAND_FUSED = {
    "bat_s": (4.8, 7.4),
    "robust_bat_s": (43.5, 45.3),
    "monte_carlo_s": (3.3, 3.7),
    "us_per_run_step": {1: (0.88, 1.34), 30: (0.28, 0.41), 240: (0.289, 0.373), 1000: (0.315, 0.377)},
    "us_per_run_step_one_thread_240": (0.55, 0.56),
    "first_call_cold_s": (13.8, 17.5),
    "first_call_cached_s": (0.025, 0.026),
}
#: Shipped configs whose whole ``wheelsim run`` command is timed cold and warm (extra CLI arguments).
CLI_CONFIGS = {
    "seed000_target_tracking": [],
    "seed000_comparison": [],
    "seed001_trajectory_tracking": [],
    # tuning.gains_output=null: the tuned gains stay in the run folder (not configs/tuned/)
    "seed000_bat_tuning": ["--set", "tuning.gains_output=null"],
}

# bat search box over [q_p (3), q_d (3), r (3), omega_0 (3)] around the hand-chosen gains
# (q_p = 390625, q_d = 350, r = 1, omega_0 = 40: omega_n = 25 rad/s, zeta = 0.8)
BOX_LOWER = [1.0e4] * 3 + [10.0] * 3 + [0.5] * 3 + [15.0] * 3
BOX_UPPER = [1.0e6] * 3 + [2000.0] * 3 + [2.0] * 3 + [80.0] * 3


def _load(duration: float = DURATION):
    from wheelsim.scenario import load_scenario

    return load_scenario(str(CONFIG), [f"sim.duration={duration:g}"])


# --------------------------------------------------------------------------------- child process
def _child(repeats: int) -> None:
    """Time import + first fused run + warm runs in this fresh interpreter; print one JSON line.

    Two loop structures: ``simulate_tracking`` recording every signal (what ``wheelsim run``
    records) and then ``tracking_costs`` recording only the reference (what a tuner runs): each is
    its own generated loop, so each compiles (or loads) once.
    """
    t0 = time.perf_counter()
    import numba  # noqa: F401
    import numpy  # noqa: F401

    t1 = time.perf_counter()
    from wheelsim.experiments.seed000_closed_loop import simulate_tracking, tracking_costs
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    t2 = time.perf_counter()
    robot, setup, settings = case_inputs(_load(), CASE, [0])
    t3 = time.perf_counter()
    out = {}
    for name, fn in (("tracking", simulate_tracking), ("costs", tracking_costs)):
        s = time.perf_counter()
        fn(robot, settings, setup, [0])  # the generated loop and the kernels it inlines compile (or load) here
        first = time.perf_counter() - s
        warm = []
        for _ in range(repeats):
            s = time.perf_counter()
            fn(robot, settings, setup, [0])
            warm.append(time.perf_counter() - s)
        out[f"first_{name}_s"] = first
        out[f"warm_{name}_s"] = statistics.median(warm)
    print(json.dumps({
        "import_dependencies_s": t1 - t0,
        "import_wheelsim_s": t2 - t1,
        "load_scenario_s": t3 - t2,
        "first_run_s": out["first_tracking_s"],
        "warm_run_s": out["warm_tracking_s"],
        **out,
        "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR", ""),
        "wheelsim_cache_dir": os.environ.get("WHEELSIM_CACHE_DIR", ""),
    }))


def measure_compile(repeats: int) -> dict:
    """Cold (empty numba and wheelsim caches) and cached first call of the fused loop, each in a fresh child."""
    out = run_child_twice(Path(__file__).resolve(), repeats, cwd=ROOT)
    for label in ("cold", "cached"):
        r = out[label]
        # first 10 s run minus a warm one: the compile (or cache load) of the loop
        r["first_call_overhead_s"] = r["first_run_s"] - r["warm_run_s"]
        r["costs_first_call_overhead_s"] = r["first_costs_s"] - r["warm_costs_s"]
        r["import_wheelsim_plus_overhead_s"] = r["import_wheelsim_s"] + r["first_call_overhead_s"]
    return out


def _wheelsim_run(config: str, extra: list[str], out_dir: str, env: dict) -> dict:
    """One ``wheelsim run configs/<config>.yaml --no-plots`` in a child process: wall time, load."""
    import subprocess

    cmd = [sys.executable, "-c", "import sys; from wheelsim.cli import main; sys.exit(main())",
           "run", str(ROOT / "configs" / f"{config}.yaml"), "--no-plots", "--out", out_dir, *extra]
    load = os.getloadavg()[0]
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False, cwd=str(ROOT))
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"wheelsim run {config} failed:\n{proc.stderr[-3000:]}")
    first = proc.stdout.strip().splitlines()[0] if proc.stdout.strip() else ""
    sim_time = None
    for line in proc.stdout.splitlines():  # the bat tuning's own clock, e.g. "| tuning.simulation_time | 8.63 |"
        if "tuning.simulation_time" in line:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            try:
                sim_time = float(cells[1])
            except (IndexError, ValueError):
                pass
    return {"wall_s": wall, "load_average_1min": load, "summary_line": first, "tuning_simulation_time_s": sim_time}


def measure_cli(configs: dict, warm_repeats: int) -> dict:
    """Per shipped config: its whole command on empty compile caches (cold), then ``warm_repeats``
    times on the caches it filled (warm, median); cold - warm is the compile it pays once."""
    import shutil
    import tempfile

    results = {}
    for config, extra in configs.items():
        root = tempfile.mkdtemp(prefix=f"wheelsim-bench-cli-{config}-")
        try:
            env = fresh_cache_env(os.path.join(root, "cache"))
            print(f"  wheelsim run {config} (cold, then {warm_repeats} warm) ...", flush=True)
            cold = _wheelsim_run(config, extra, os.path.join(root, "run-cold"), env)
            files = count_files(os.path.join(root, "cache"))
            warm = [_wheelsim_run(config, extra, os.path.join(root, f"run-warm-{i}"), env) for i in range(warm_repeats)]
        finally:
            shutil.rmtree(root, ignore_errors=True)
        warm_s = statistics.median(w["wall_s"] for w in warm)
        results[config] = {
            "extra_args": extra, "cold": cold, "warm": warm, "warm_median_s": warm_s,
            "compile_overhead_s": cold["wall_s"] - warm_s, "cache_files": files,
            "warm_tuning_simulation_time_s": (statistics.median(w["tuning_simulation_time_s"] for w in warm)
                                              if warm and warm[0]["tuning_simulation_time_s"] is not None else None),
        }
    return results


# ------------------------------------------------------------------------------------ in-process
def _tile_params(params, reps: int):
    """Omni3Params with every per-run field tiled ``reps`` times (run j of copy i = run j)."""
    import dataclasses

    import numpy as np

    changes = {}
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if dataclasses.is_dataclass(v):
            changes[f.name] = _tile_params(v, reps)
        elif isinstance(v, np.ndarray) and v.ndim >= 1:
            changes[f.name] = np.tile(v, reps)
    return dataclasses.replace(params, **changes)


def _objective(robot, setup, run_indices, samples: int, stats: dict):
    """The batched bat objective: every bat (x samples robots) in ONE fused tracking_costs call."""
    import numpy as np

    from wheelsim.errors import SimulationDiverged
    from wheelsim.experiments.seed000_closed_loop import settings_from_table, tracking_costs

    def objective(X):
        table = np.repeat(X, samples, axis=0)
        try:
            cost = tracking_costs(robot, settings_from_table(table, closed_form=True), setup, run_indices=run_indices)
        except SimulationDiverged:  # never seen in this box; scored as unusable rather than crash
            stats["diverged_calls"] = stats.get("diverged_calls", 0) + 1
            return np.full(len(X), np.inf)
        stats["calls"] = stats.get("calls", 0) + 1
        cost = cost.reshape(len(X), samples)
        return cost.mean(axis=1) + (ROBUST_SPREAD * cost.std(axis=1) if samples > 1 else 0.0)

    return objective


def measure_bat(scenario, robust: bool, n_iterations: int) -> dict:
    import numpy as np

    from wheelsim.experiments.seed000_target_tracking import case_inputs
    from wheelsim.tuning import bat_optimize

    load = os.getloadavg()[0]
    start = time.perf_counter()
    if robust:
        robots, setup, _ = case_inputs(scenario, CASE, range(N_ROBUST))  # the scenario's own draws 0..7
        robot = _tile_params(robots, N_BATS)
        run_indices = list(np.tile(np.arange(N_ROBUST), N_BATS))  # common random numbers per robot
        samples = N_ROBUST
    else:
        _, setup, _ = case_inputs(scenario, CASE, [0])
        robot = scenario.components[("robot",)].params()  # the nominal robot for every bat
        run_indices = [0] * N_BATS  # every bat sees the same noise
        samples = 1
    stats: dict = {}
    res = bat_optimize(_objective(robot, setup, run_indices, samples, stats), np.array(BOX_LOWER), np.array(BOX_UPPER),
                       rng=12345, n_bats=N_BATS, n_iterations=n_iterations)
    wall = time.perf_counter() - start
    n_calls = n_iterations + 1
    full_calls = N_ITER + 1
    return {
        "robust": robust, "batch_per_call": N_BATS * samples, "n_iterations_run": n_iterations, "n_calls": n_calls,
        "wall_s": wall, "wall_per_call_s": wall / n_calls,
        "wall_extrapolated_s": wall / n_calls * full_calls, "extrapolated": n_iterations != N_ITER,
        "us_per_run_step": wall / (n_calls * N_BATS * samples * round(setup.duration / setup.dt)) * 1e6,
        "best_cost_m": float(res.cost), "best_cost_history_m": [float(c) for c in res.best_cost_history],
        "best_x": [float(v) for v in res.x], "load_average_1min": load, **stats,
    }


def measure_monte_carlo(scenario, n_runs: int) -> dict:
    import numpy as np

    from wheelsim.experiments.seed000_closed_loop import tracking_costs
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    load = os.getloadavg()[0]
    start = time.perf_counter()
    robot, setup, settings = case_inputs(scenario, CASE, range(n_runs))
    t_inputs = time.perf_counter() - start
    cost = tracking_costs(robot, settings, setup, run_indices=range(n_runs))
    wall = time.perf_counter() - start
    n = round(setup.duration / setup.dt)
    return {"runs": n_runs, "wall_s": wall, "inputs_s": t_inputs, "simulate_s": wall - t_inputs,
            "us_per_run_step": (wall - t_inputs) / (n_runs * n) * 1e6,
            "mean_rmse_m": float(np.mean(cost)), "max_rmse_m": float(np.max(cost)), "load_average_1min": load}


def measure_per_step(scenario_by_horizon, path: str, batch: int, horizon: float, repeats: int,
                     threads: int | None = None) -> dict:
    """Median wall time of ``simulate_tracking(path=path)`` ("fused" or "python") on ``batch`` runs,
    every signal recorded; ``threads`` caps numba's threads (None: all)."""
    import numba

    from wheelsim.experiments.seed000_closed_loop import simulate_tracking
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    robot, setup, settings = case_inputs(scenario_by_horizon(horizon), CASE, range(batch))
    before = numba.get_num_threads()
    numba.set_num_threads(threads or before)
    load = os.getloadavg()[0]
    try:
        times, cpus = timed_calls(lambda: simulate_tracking(robot, settings, setup, range(batch), path=path), repeats)
    finally:
        numba.set_num_threads(before)
    med = statistics.median(times)
    cpu_over_wall = statistics.median(c / w for c, w in zip(cpus, times))
    n = round(setup.duration / setup.dt)
    label = path if threads is None else f"{path}, {threads} thread{'s' if threads > 1 else ''}"
    return {"path": label, "batch": batch, "horizon_s": horizon, "repeats": repeats, "threads": threads or before,
            "wall_s": med, "all_s": times, "us_per_run_step": med / (batch * n) * 1e6, "load_average_1min": load,
            "cpu_over_wall": cpu_over_wall}


def measure_peer(scenario_by_horizon, peers, batch: int, horizon: float, repeats: int) -> dict:
    import numpy as np

    from wheelsim.experiments.seed000_closed_loop import simulate_tracking
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    robot, setup, settings = case_inputs(scenario_by_horizon(horizon), CASE, range(batch))
    run = peers.naive_numpy(robot, settings, setup, range(batch))  # warm-up and the agreement check
    ref = simulate_tracking(robot, settings, setup, range(batch), path="fused")
    med, times = median_time(lambda: peers.naive_numpy(robot, settings, setup, range(batch)), repeats)
    n = round(setup.duration / setup.dt)
    return {"name": "naive_numpy", "batch": batch, "horizon_s": horizon, "repeats": repeats, "wall_s": med,
            "all_s": times, "us_per_run_step": med / (batch * n) * 1e6,
            "max_abs_state_difference": float(np.max(np.abs(run.state - ref["state"])))}


# ---------------------------------------------------------------------------------------- report
def _range(r) -> str:
    return f"{r[0]:.3g}-{r[1]:.3g}" if r[0] != r[1] else f"{r[0]:.3g}"


def main(argv: list[str] | None = None) -> int:
    parser = benchmark_parser(__doc__.splitlines()[0], "robust tuning on 4 iterations (extrapolated), shorter peers, "
                              "one warm run per command", DEFAULT_OUTPUT, 2)
    parser.add_argument("--skip-cli", action="store_true", help="skip timing the shipped configs' wheelsim run commands")
    parser.add_argument("--cli-warm-repeats", type=int, default=3, help="warm runs per command (default: %(default)s)")
    args = parser.parse_args(argv)
    if args.child:
        _child(args.child_repeats)
        return 0

    quick = args.quick
    started = time.perf_counter()
    load_start = os.getloadavg()
    sys.path.insert(0, str(HERE))

    compile_info = None
    if not args.skip_compile:
        print("compile time: cold and cached child processes ...", flush=True)
        compile_info = measure_compile(repeats=2)
    cli_info = None
    if not args.skip_cli:
        print("wheelsim run of the shipped configs, cold and warm caches ...", flush=True)
        cli_info = measure_cli(CLI_CONFIGS, 1 if quick else args.cli_warm_repeats)

    import seed000_peers as peers  # noqa: E402
    from wheelsim.experiments.seed000_closed_loop import simulate_tracking, tracking_costs  # noqa: E402
    from wheelsim.experiments.seed000_target_tracking import case_inputs  # noqa: E402

    scenarios: dict = {}

    def scenario_by_horizon(h):
        if h not in scenarios:
            scenarios[h] = _load(h)
        return scenarios[h]

    scenario = scenario_by_horizon(DURATION)
    r0, s0, c0 = case_inputs(scenario_by_horizon(0.5), CASE, [0])
    for path in ("fused", "python"):  # compile / load every loop structure before anything is timed
        simulate_tracking(r0, c0, s0, [0], path=path)
    tracking_costs(r0, c0, s0, [0])

    print("bat tuning, one nominal robot per bat ...", flush=True)
    bat = measure_bat(scenario, robust=False, n_iterations=N_ITER)
    robust_iters = 4 if quick else N_ITER
    print(f"robust bat tuning, {N_ROBUST} robots per bat ({robust_iters} iterations) ...", flush=True)
    robust = measure_bat(scenario, robust=True, n_iterations=robust_iters)
    print("1000-run Monte Carlo ...", flush=True)
    mc = measure_monte_carlo(scenario, 1000)

    print("per run-step, fused and python engine ...", flush=True)
    batches = (1, 30, 240, 1000)
    per_step = []
    for b in batches:
        per_step.append(measure_per_step(scenario_by_horizon, "fused", b, DURATION, 1 if (quick or b == 1000) else 3))
    # one core: the issue compares with a compiled C loop on one core (benchmarks/seed000_c_peer.py)
    for b in (1, 240):
        per_step.append(measure_per_step(scenario_by_horizon, "fused", b, 2.0 if quick else DURATION,
                                         1 if quick else 3, threads=1))
    for b in batches:
        h = 2.0 if (quick and b in (1, 1000)) else DURATION
        per_step.append(measure_per_step(scenario_by_horizon, "python", b, h, 1 if (quick or b >= 240) else 3))
    fused_us = {r["batch"]: r["us_per_run_step"] for r in per_step if r["path"] == "fused"}

    print("naive numpy peer ...", flush=True)
    peer_h = 0.5 if quick else 2.0
    peer_results = []
    for b in (1, 240):
        r = measure_peer(scenario_by_horizon, peers, b, peer_h, 1 if quick else 3)
        r["wheelsim_fused_us_per_run_step"] = fused_us[b]
        r["ratio_peer_over_fused"] = r["us_per_run_step"] / fused_us[b]
        peer_results.append(r)

    # ------------------------------------------------------------------ targets table
    cases = []

    def case(name, value, unit, hand, target_text, met, fmt="{:.3g}"):
        # hand: the hand-fused loop's (min, max) as README.md recorded it; shown with value / each.
        # It is not a verdict: those two runs spread by up to 50 % (a shared VM), so "no slower than
        # the hand-fused path" needs both measured in one sitting (README.md: the A/B of 519210b).
        ratio = None if hand is None else (value / hand[1], value / hand[0])
        cases.append({"case": name, "value": value, "unit": unit, "hand_fused_readme": hand,
                      "ratio_to_hand_fused_readme": ratio, "target": target_text, "met": met})
        return [name, (fmt.format(value) + " " + unit).strip(), "" if hand is None else f"{_range(hand)} {unit}",
                "" if ratio is None else f"{ratio[0]:.2f}-{ratio[1]:.2f}",
                target_text, "-" if met is None else ("yes" if met else "NO")]

    H = HAND_FUSED
    rows = [
        case(f"bat tuning, {N_BATS} bats x {N_ITER} iterations, nominal robot (B = {N_BATS})", bat["wall_s"], "s",
             H["bat_s"], f"<= {TARGET_BAT_S:g} s", bat["wall_s"] <= TARGET_BAT_S),
    ]
    label = (f"robust bat tuning, {N_ROBUST} robots per bat (B = {N_BATS * N_ROBUST})"
             + (f", EXTRAPOLATED from {robust_iters} iterations" if robust["extrapolated"] else ""))
    rows.append(case(label, robust["wall_extrapolated_s"], "s", H["robust_bat_s"], f"<= {TARGET_ROBUST_S:g} s",
                     robust["wall_extrapolated_s"] <= TARGET_ROBUST_S))
    rows.append(case("1000-run Monte Carlo of the proposed controller (inputs + tracking_costs)", mc["wall_s"], "s",
                     H["monte_carlo_s"], f"<= {TARGET_MC_S:g} s", mc["wall_s"] <= TARGET_MC_S))
    for b in (240, 1000):
        rows.append(case(f"us per run-step, fused, B = {b}", fused_us[b], "us", H["us_per_run_step"][b],
                         f"<= {TARGET_US_PER_STEP:g} us", fused_us[b] <= TARGET_US_PER_STEP))
    one = {r["batch"]: r["us_per_run_step"] for r in per_step if r["path"] == "fused, 1 thread"}
    rows.append(case("us per run-step, fused on ONE thread, B = 240", one[240], "us", H["us_per_run_step_one_thread_240"],
                     "", None))
    if compile_info:
        rows.append(case("first call of the fused loop, cold caches (first run - warm run)",
                         compile_info["cold"]["first_call_overhead_s"], "s", H["first_call_cold_s"],
                         f"<= {TARGET_CLI_COMPILE_S:g} s", compile_info["cold"]["first_call_overhead_s"] <= TARGET_CLI_COMPILE_S))
        rows.append(case("  then tracking_costs (a second structure), cold",
                         compile_info["cold"]["costs_first_call_overhead_s"], "s", None, "", None))
        rows.append(case("first call of the fused loop, cached (second process)",
                         compile_info["cached"]["first_call_overhead_s"], "s", H["first_call_cached_s"],
                         f"<= {TARGET_CLI_CACHED_S:g} s", compile_info["cached"]["first_call_overhead_s"] <= TARGET_CLI_CACHED_S))
        rows.append(case("  wheelsim import, cold / cached", compile_info["cold"]["import_wheelsim_s"], "s", None, "", None))
        rows[-1][1] = f"{compile_info['cold']['import_wheelsim_s']:.3g} / {compile_info['cached']['import_wheelsim_s']:.3g} s"
    if cli_info:
        for config, r in cli_info.items():
            rows.append(case(f"wheelsim run {config}: cold - warm (compile; cold {r['cold']['wall_s']:.3g} s)",
                             r["compile_overhead_s"], "s", None,
                             f"<= {TARGET_CLI_COMPILE_S:g} s", r["compile_overhead_s"] <= TARGET_CLI_COMPILE_S))
            target = TARGET_CLI_WARM_S.get(config)
            rows.append(case(f"wheelsim run {config}: warm (median of {len(r['warm'])})", r["warm_median_s"], "s", None,
                             "" if target is None else f"<= {target:g} s",
                             None if target is None else r["warm_median_s"] <= target))
            if r["warm_tuning_simulation_time_s"] is not None:
                rows.append(case("  of which tuning.simulation_time (warm)", r["warm_tuning_simulation_time_s"], "s",
                                 None, "", None))

    step_rows = [[r["path"], str(r["batch"]), f"{r['horizon_s']:g} s", f"{r['wall_s']:.3g} s", f"{r['us_per_run_step']:.3g}",
                  f"{r['load_average_1min']:.2f}", f"{r['cpu_over_wall']:.2f}"] for r in per_step]
    step_rows += [["bat (per call, incl. LQR)", str(bat["batch_per_call"]), f"{DURATION:g} s", f"{bat['wall_per_call_s']:.3g} s",
                   f"{bat['us_per_run_step']:.3g}", f"{bat['load_average_1min']:.2f}", ""],
                  ["robust bat (per call)", str(robust["batch_per_call"]), f"{DURATION:g} s",
                   f"{robust['wall_per_call_s']:.3g} s", f"{robust['us_per_run_step']:.3g}", f"{robust['load_average_1min']:.2f}", ""],
                  ["Monte Carlo tracking_costs", "1000", f"{DURATION:g} s", f"{mc['simulate_s']:.3g} s",
                   f"{mc['us_per_run_step']:.3g}", f"{mc['load_average_1min']:.2f}", ""]]
    peer_rows = [[r["name"], str(r["batch"]), f"{r['horizon_s']:g} s", f"{r['us_per_run_step']:.3g}",
                  f"{r['wheelsim_fused_us_per_run_step']:.3g}", f"{r['ratio_peer_over_fused']:.3g}",
                  f"{r['max_abs_state_difference']:.1e}"] for r in peer_results]

    print()
    print(table(["case", "value", "hand-fused (README, 86d59f3)", "value / hand-fused", "target", "met?"], rows))
    print()
    print(table(["path", "B", "horizon", "wall (median)", "us/run-step", "load avg", "CPU / wall"], step_rows))
    print()
    print(table(["peer", "B", "horizon", "peer us/run-step", "fused us/run-step", "peer / fused",
                  "max |state - fused|"], peer_rows))
    total = time.perf_counter() - started
    load_end = os.getloadavg()
    print(f"\n{'quick' if quick else 'full'} benchmark took {total:.1f} s; load average {load_start[0]:.2f} at the start, "
          f"{load_end[0]:.2f} at the end (1 min, {os.cpu_count()} CPUs); results in {args.output}")

    data = {
        "mode": "quick" if quick else "full",
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "load_average_start": list(load_start),
        "load_average_end": list(load_end),
        "versions": versions(),
        "git": git_state(ROOT),
        "loop": f"seed 000 {CASE} case of {CONFIG.name}, {DURATION:g} s at dt = 1 ms: omni3 + pulses + eq. (7) "
        "switching on RK4, pose and target sensors, CV Kalman target filter, GPI observer (p = 2), compensated law",
        "bat_box": {"lower": BOX_LOWER, "upper": BOX_UPPER, "robust_cost": f"mean + {ROBUST_SPREAD:g} std over {N_ROBUST} robots"},
        "hand_fused_readme_86d59f3": {k: (v if not isinstance(v, dict) else {str(b): r for b, r in v.items()})
                                      for k, v in HAND_FUSED.items()},
        "cases": cases,
        "compile": compile_info,
        "cli": cli_info,
        "bat": bat,
        "robust_bat": robust,
        "monte_carlo": mc,
        "per_run_step": per_step,
        "peers": peer_results,
        "total_s": total,
    }
    write_json(args.output, data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
