"""Benchmark the seed 000 closed loop against the issue-3 targets and against a naive numpy peer.

Usage::

    python benchmarks/seed000.py            # full run, about 2 min (the robust tuning is ~45 s)
    python benchmarks/seed000.py --quick    # robust tuning on 4 iterations, extrapolated; shorter peers

Everything is measured in this one invocation (the compile-time cases in two child processes it
starts), printed as tables and written to ``benchmarks/results_seed000.json``. The loop is the
``proposed`` case of ``configs/seed000_comparison.yaml`` (GPI observer + bat-tunable LQR, sensor
noise, four force/torque pulses, switching contact radius) cut to 10 s at dt = 1 ms; see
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

from _common import benchmark_parser, median_time, run_child_twice, table, versions, write_json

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
N_BATS, N_ITER, N_ROBUST = 30, 60, 8
ROBUST_SPREAD = 1.0  # robust cost = mean + ROBUST_SPREAD * std over the 8 robots

# bat search box over [q_p (3), q_d (3), r (3), omega_0 (3)] around the hand-chosen gains
# (q_p = 390625, q_d = 350, r = 1, omega_0 = 40: omega_n = 25 rad/s, zeta = 0.8)
BOX_LOWER = [1.0e4] * 3 + [10.0] * 3 + [0.5] * 3 + [15.0] * 3
BOX_UPPER = [1.0e6] * 3 + [2000.0] * 3 + [2.0] * 3 + [80.0] * 3


def _load(duration: float = DURATION):
    from wheelsim.scenario import load_scenario

    return load_scenario(str(CONFIG), [f"sim.duration={duration:g}"])


# --------------------------------------------------------------------------------- child process
def _child(repeats: int) -> None:
    """Time import + first compiled run + warm runs in this fresh interpreter; print one JSON line."""
    t0 = time.perf_counter()
    import numba  # noqa: F401
    import numpy  # noqa: F401

    t1 = time.perf_counter()
    from wheelsim.experiments.seed000_compiled import simulate_compiled
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    t2 = time.perf_counter()
    robot, setup, settings = case_inputs(_load(), CASE, [0])
    t3 = time.perf_counter()
    simulate_compiled(robot, settings, setup, [0])  # _fused_loop and its kernels compile (or load) here
    t4 = time.perf_counter()
    warm = []
    for _ in range(repeats):
        s = time.perf_counter()
        simulate_compiled(robot, settings, setup, [0])
        warm.append(time.perf_counter() - s)
    print(json.dumps({
        "import_dependencies_s": t1 - t0,
        "import_wheelsim_s": t2 - t1,
        "load_scenario_s": t3 - t2,
        "first_run_s": t4 - t3,
        "warm_run_s": statistics.median(warm),
        "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR", ""),
    }))


def measure_compile(repeats: int) -> dict:
    """Cold (empty numba cache) and cached first call of the compiled loop, each in a fresh child."""
    out = run_child_twice(Path(__file__).resolve(), repeats, cwd=ROOT)
    for label in ("cold", "cached"):
        r = out[label]
        # first 10 s run minus a warm one: the compile (or cache load) of the loop
        r["first_call_overhead_s"] = r["first_run_s"] - r["warm_run_s"]
        r["import_wheelsim_plus_overhead_s"] = r["import_wheelsim_s"] + r["first_call_overhead_s"]
    return out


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
    """The batched bat objective: every bat (x samples robots) in ONE simulate call."""
    import numpy as np

    from wheelsim.errors import SimulationDiverged
    from wheelsim.experiments.seed000_target_tracking import settings_from_table, simulate

    def objective(X):
        table = np.repeat(X, samples, axis=0)
        try:
            cost = simulate(robot, settings_from_table(table, closed_form=True), setup, run_indices=run_indices)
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
        "best_x": [float(v) for v in res.x], **stats,
    }


def measure_monte_carlo(scenario, n_runs: int) -> dict:
    import numpy as np

    from wheelsim.experiments.seed000_target_tracking import case_inputs, simulate

    start = time.perf_counter()
    robot, setup, settings = case_inputs(scenario, CASE, range(n_runs))
    t_inputs = time.perf_counter() - start
    cost = simulate(robot, settings, setup, run_indices=range(n_runs))
    wall = time.perf_counter() - start
    n = round(setup.duration / setup.dt)
    return {"runs": n_runs, "wall_s": wall, "inputs_s": t_inputs, "simulate_s": wall - t_inputs,
            "us_per_run_step": (wall - t_inputs) / (n_runs * n) * 1e6,
            "mean_rmse_m": float(np.mean(cost)), "max_rmse_m": float(np.max(cost))}


def measure_per_step(scenario_by_horizon, path: str, batch: int, horizon: float, repeats: int,
                     threads: int | None = None) -> dict:
    """Median wall time of one path on ``batch`` runs; ``threads`` caps numba's threads (None: all)."""
    import numba

    from wheelsim.experiments.seed000_compiled import simulate_compiled
    from wheelsim.experiments.seed000_target_tracking import case_inputs, simulate_tracking

    robot, setup, settings = case_inputs(scenario_by_horizon(horizon), CASE, range(batch))
    fn = simulate_compiled if path == "compiled" else simulate_tracking
    before = numba.get_num_threads()
    numba.set_num_threads(threads or before)
    try:
        med, times = median_time(lambda: fn(robot, settings, setup, range(batch)), repeats)
    finally:
        numba.set_num_threads(before)
    n = round(setup.duration / setup.dt)
    label = path if threads is None else f"{path}, {threads} thread{'s' if threads > 1 else ''}"
    return {"path": label, "batch": batch, "horizon_s": horizon, "repeats": repeats, "threads": threads or before,
            "wall_s": med, "all_s": times, "us_per_run_step": med / (batch * n) * 1e6}


def measure_peer(scenario_by_horizon, peers, batch: int, horizon: float, repeats: int) -> dict:
    import numpy as np

    from wheelsim.experiments.seed000_compiled import simulate_compiled
    from wheelsim.experiments.seed000_target_tracking import case_inputs

    robot, setup, settings = case_inputs(scenario_by_horizon(horizon), CASE, range(batch))
    run = peers.naive_numpy(robot, settings, setup, range(batch))  # warm-up and the agreement check
    ref = simulate_compiled(robot, settings, setup, range(batch))
    med, times = median_time(lambda: peers.naive_numpy(robot, settings, setup, range(batch)), repeats)
    n = round(setup.duration / setup.dt)
    return {"name": "naive_numpy", "batch": batch, "horizon_s": horizon, "repeats": repeats, "wall_s": med,
            "all_s": times, "us_per_run_step": med / (batch * n) * 1e6,
            "max_abs_state_difference": float(np.max(np.abs(run.state - ref.state)))}


# ---------------------------------------------------------------------------------------- report
def main(argv: list[str] | None = None) -> int:
    args = benchmark_parser(__doc__.splitlines()[0], "robust tuning on 4 iterations (extrapolated), shorter peers", DEFAULT_OUTPUT, 2).parse_args(argv)
    if args.child:
        _child(args.child_repeats)
        return 0

    quick = args.quick
    started = time.perf_counter()
    sys.path.insert(0, str(HERE))

    compile_info = None
    if not args.skip_compile:
        print("compile time: cold and cached child processes ...", flush=True)
        compile_info = measure_compile(repeats=2)

    import seed000_peers as peers  # noqa: E402
    from wheelsim.experiments.seed000_compiled import simulate_compiled  # noqa: E402
    from wheelsim.experiments.seed000_target_tracking import case_inputs  # noqa: E402

    scenarios: dict = {}

    def scenario_by_horizon(h):
        if h not in scenarios:
            scenarios[h] = _load(h)
        return scenarios[h]

    scenario = scenario_by_horizon(DURATION)
    r0, s0, c0 = case_inputs(scenario_by_horizon(0.5), CASE, [0])
    simulate_compiled(r0, c0, s0, [0])  # compile / load the loop before anything is timed

    print("bat tuning, one nominal robot per bat ...", flush=True)
    bat = measure_bat(scenario, robust=False, n_iterations=N_ITER)
    robust_iters = 4 if quick else N_ITER
    print(f"robust bat tuning, {N_ROBUST} robots per bat ({robust_iters} iterations) ...", flush=True)
    robust = measure_bat(scenario, robust=True, n_iterations=robust_iters)
    print("1000-run Monte Carlo ...", flush=True)
    mc = measure_monte_carlo(scenario, 1000)

    print("per run-step, compiled and engine ...", flush=True)
    batches = (1, 30, 240, 1000)
    per_step = []
    for b in batches:
        per_step.append(measure_per_step(scenario_by_horizon, "compiled", b, DURATION, 1 if (quick or b == 1000) else 3))
    # one core, for the reference figure (a compiled C loop: about 0.28 us per step on one core)
    per_step.append(measure_per_step(scenario_by_horizon, "compiled", 240, 2.0 if quick else DURATION, 1 if quick else 3,
                                     threads=1))
    for b in batches:
        h = 2.0 if (quick and b in (1, 1000)) else DURATION
        per_step.append(measure_per_step(scenario_by_horizon, "engine", b, h, 1 if (quick or b >= 240) else 3))
    compiled_us = {r["batch"]: r["us_per_run_step"] for r in per_step if r["path"] == "compiled"}

    print("naive numpy peer ...", flush=True)
    peer_h = 0.5 if quick else 2.0
    peer_results = []
    for b in (1, 240):
        r = measure_peer(scenario_by_horizon, peers, b, peer_h, 1 if quick else 3)
        r["wheelsim_compiled_us_per_run_step"] = compiled_us[b]
        r["ratio_peer_over_compiled"] = r["us_per_run_step"] / compiled_us[b]
        peer_results.append(r)

    # ------------------------------------------------------------------ targets table
    cases = []

    def case(name, value, unit, target_text, met, fmt="{:.3g}"):
        cases.append({"case": name, "value": value, "unit": unit, "target": target_text, "met": met})
        return [name, (fmt.format(value) + " " + unit).strip(), target_text, "-" if met is None else ("yes" if met else "NO")]

    rows = [
        case(f"bat tuning, {N_BATS} bats x {N_ITER} iterations, nominal robot (B = {N_BATS})", bat["wall_s"], "s",
             f"<= {TARGET_BAT_S:g} s", bat["wall_s"] <= TARGET_BAT_S),
    ]
    label = (f"robust bat tuning, {N_ROBUST} robots per bat (B = {N_BATS * N_ROBUST})"
             + (f", EXTRAPOLATED from {robust_iters} iterations" if robust["extrapolated"] else ""))
    rows.append(case(label, robust["wall_extrapolated_s"], "s", f"<= {TARGET_ROBUST_S:g} s",
                     robust["wall_extrapolated_s"] <= TARGET_ROBUST_S))
    rows.append(case("1000-run Monte Carlo of the proposed controller (inputs + simulate)", mc["wall_s"], "s",
                     f"<= {TARGET_MC_S:g} s", mc["wall_s"] <= TARGET_MC_S))
    for b in (240, 1000):
        rows.append(case(f"us per run-step, compiled, B = {b}", compiled_us[b], "us", f"<= {TARGET_US_PER_STEP:g} us",
                         compiled_us[b] <= TARGET_US_PER_STEP))
    if compile_info:
        rows.append(case("first call of the compiled loop, cold numba cache (first run - warm run)",
                         compile_info["cold"]["first_call_overhead_s"], "s", "", None))
        rows.append(case("first call of the compiled loop, cached (second process)",
                         compile_info["cached"]["first_call_overhead_s"], "s", "", None))
        rows.append(case("  wheelsim import, cold / cached", compile_info["cold"]["import_wheelsim_s"], "s", "", None))
        rows[-1][1] = f"{compile_info['cold']['import_wheelsim_s']:.3g} / {compile_info['cached']['import_wheelsim_s']:.3g} s"

    step_rows = [[r["path"], str(r["batch"]), f"{r['horizon_s']:g} s", f"{r['wall_s']:.3g} s", f"{r['us_per_run_step']:.3g}"]
                 for r in per_step]
    step_rows += [["bat (per call, incl. LQR)", str(bat["batch_per_call"]), f"{DURATION:g} s", f"{bat['wall_per_call_s']:.3g} s",
                   f"{bat['us_per_run_step']:.3g}"],
                  ["robust bat (per call)", str(robust["batch_per_call"]), f"{DURATION:g} s",
                   f"{robust['wall_per_call_s']:.3g} s", f"{robust['us_per_run_step']:.3g}"],
                  ["Monte Carlo simulate", "1000", f"{DURATION:g} s", f"{mc['simulate_s']:.3g} s", f"{mc['us_per_run_step']:.3g}"]]
    peer_rows = [[r["name"], str(r["batch"]), f"{r['horizon_s']:g} s", f"{r['us_per_run_step']:.3g}",
                  f"{r['wheelsim_compiled_us_per_run_step']:.3g}", f"{r['ratio_peer_over_compiled']:.3g}",
                  f"{r['max_abs_state_difference']:.1e}"] for r in peer_results]

    print()
    print(table(["case", "value", "target", "met?"], rows))
    print()
    print(table(["path", "B", "horizon", "wall (median)", "us/run-step"], step_rows))
    print()
    print(table(["peer", "B", "horizon", "peer us/run-step", "compiled us/run-step", "peer / compiled",
                  "max |state - compiled|"], peer_rows))
    total = time.perf_counter() - started
    print(f"\n{'quick' if quick else 'full'} benchmark took {total:.1f} s; results in {args.output}")

    data = {
        "mode": "quick" if quick else "full",
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "versions": versions(),
        "loop": f"seed 000 {CASE} case of {CONFIG.name}, {DURATION:g} s at dt = 1 ms: omni3 + pulses + eq. (7) "
        "switching on RK4, pose and target sensors, CV Kalman target filter, GPI observer (p = 2), compensated law",
        "bat_box": {"lower": BOX_LOWER, "upper": BOX_UPPER, "robust_cost": f"mean + {ROBUST_SPREAD:g} std over {N_ROBUST} robots"},
        "cases": cases,
        "compile": compile_info,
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
