"""Benchmark wheelsim's closed-loop engine against its targets and against two peers.

Usage::

    python benchmarks/run.py            # full run, a few minutes
    python benchmarks/run.py --quick    # shorter horizons and fewer repeats, under a minute

Everything is measured in this one invocation (the compile-time cases in two child processes it
starts), printed as tables and written to ``benchmarks/results.json``. The loop is seed 001's
trajectory tracking with all controllers at T_s = 10 ms and the plant on RK4 at dt = 1 ms; see
``peers.py`` for its definition and the two re-implementations, and ``README.md`` for what each
number means. wheelsim runs it as a user gets it, ``Simulator(path="auto")``, which fuses the loop
(every block has a kernel); the Python engine (``path="python"``) is timed beside it.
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
DEFAULT_OUTPUT = HERE / "results.json"

# targets (DESIGN.md, Performance)
TARGET_COLD_S = 15.0
TARGET_CACHED_S = 1.0  # "much smaller": a fifteenth of the cold budget
TARGET_RUN_B1_S = 0.5
TARGET_US_PER_STEP_B256 = 1.0
TARGET_US_PER_STEP_B1_FUSED = 1.5


# --------------------------------------------------------------------------------- child process
def _child(repeats: int) -> None:
    """Time import + first run + warm runs in this fresh interpreter; print one JSON line."""
    t0 = time.perf_counter()
    import numba  # noqa: F401  (the dependencies, timed apart from wheelsim)
    import numpy  # noqa: F401

    t1 = time.perf_counter()
    sys.path.insert(0, str(HERE))
    import peers  # imports wheelsim: its cfuncs compile (or load from the cache) here

    t2 = time.perf_counter()
    loop = peers.seed001_loop(10.0)
    first = peers.build_wheelsim(loop).run(batch=1)  # the fused loop compiles (or loads) on this first call
    t3 = time.perf_counter()
    warm = []
    for _ in range(repeats):
        sim = peers.build_wheelsim(loop)
        s = time.perf_counter()
        sim.run(batch=1)
        warm.append(time.perf_counter() - s)
    print(
        json.dumps(
            {
                "import_dependencies_s": t1 - t0,
                "import_wheelsim_s": t2 - t1,
                "first_run_s": t3 - t2,
                "warm_run_s": statistics.median(warm),
                "path": first.meta["path"],
                "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR", ""),
            }
        )
    )


def measure_compile(repeats: int) -> dict:
    """Cold (empty numba cache) and cached first-call cost, each in a fresh child process."""
    out = run_child_twice(Path(__file__).resolve(), repeats)
    for label in ("cold", "cached"):
        r = out[label]
        # import (dependencies included) + first 10 s run, minus what a warm run costs
        r["overhead_s"] = r["import_dependencies_s"] + r["import_wheelsim_s"] + r["first_run_s"] - r["warm_run_s"]
        r["overhead_wheelsim_only_s"] = r["import_wheelsim_s"] + r["first_run_s"] - r["warm_run_s"]
    return out


# ------------------------------------------------------------------------------------ in-process
def measure_wheelsim(peers, horizons: dict[int, float], repeats: dict[int, int], path: str = "auto",
                     threads: int | None = None) -> dict[int, dict]:
    """Wall time of ``Simulator.run`` (construction excluded) per batch size.

    ``path`` is the Simulator's (``"auto"`` fuses this loop); ``threads`` caps numba's threads for
    the measurement (default: all).
    """
    import numba

    out = {}
    before = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    try:
        for batch, horizon in horizons.items():
            loop = peers.seed001_loop(horizon)
            sim = peers.build_wheelsim(loop, path=path)
            ran = sim.run(batch=batch)  # warm-up (compiled already; first allocation of this size)
            med, times = median_time(lambda: sim.run(batch=batch), repeats[batch])
            out[batch] = {
                "horizon_s": horizon,
                "repeats": repeats[batch],
                "path": ran.meta["path"],
                "threads": numba.get_num_threads(),
                "wall_s": med,
                "all_s": times,
                "us_per_run_step": med / (batch * loop.n_steps) * 1e6,
            }
    finally:
        numba.set_num_threads(before)
    return out


def measure_kernel(peers, batch: int, horizon: float, repeats: int) -> dict:
    """The compiled RK4 kernel alone: one ``integrate_span`` call over the whole horizon, input held.

    No controllers and no per-event Python: the floor under the engine's cost per run-step.
    """
    import numpy as np

    from wheelsim.models.differential import DifferentialDrivePlant
    from wheelsim.sim import METHODS, integrate_span

    loop = peers.seed001_loop(horizon)
    plant = DifferentialDrivePlant(loop.robot)
    p = np.ascontiguousarray(plant.parameter_matrix(batch))
    u = np.full((batch, 2), 3.0)
    bound = np.full(7, np.inf)
    n = loop.n_steps
    record = np.empty((batch, n // loop.record_every + 1, 7))

    def once():
        x = plant.initial_state(batch)
        fail = np.full(batch, -1, dtype=np.int64)
        integrate_span(plant.deriv, METHODS["rk4"], x, u, p, 0, n, loop.dt, bound, record, loop.record_every, fail)

    once()
    med, _ = median_time(once, repeats)
    return {"horizon_s": horizon, "wall_s": med, "us_per_run_step": med / (batch * n) * 1e6}


def measure_peer(peers, name: str, batch: int, horizon: float, repeats: int) -> dict:
    """Wall time of one peer, and its largest state difference from wheelsim on the same run."""
    import numpy as np

    loop = peers.seed001_loop(horizon)
    if name == "naive_numpy":
        fn = lambda: peers.naive_numpy(loop, batch)  # noqa: E731
    elif name == "python_control":
        fn = lambda: peers.python_control(loop, rtol=1e-9, atol=1e-11)  # noqa: E731
    elif name == "python_control_default_tol":
        fn = lambda: peers.python_control(loop, rtol=1e-3, atol=1e-6)  # noqa: E731  (solve_ivp defaults)
    else:
        raise ValueError(name)
    _, state = fn()  # warm-up, and the trajectory for the agreement check
    reference = peers.build_wheelsim(loop).run(batch=batch)["state"]
    med, times = median_time(fn, repeats)
    return {
        "batch": batch,
        "horizon_s": horizon,
        "repeats": repeats,
        "wall_s": med,
        "all_s": times,
        "us_per_run_step": med / (batch * loop.n_steps) * 1e6,
        "max_abs_state_difference": float(np.max(np.abs(state - reference))),
    }


# ---------------------------------------------------------------------------------------- report
def main(argv: list[str] | None = None) -> int:
    args = benchmark_parser(__doc__.splitlines()[0], "shorter horizons, fewer repeats (< 1 min)", DEFAULT_OUTPUT, 3).parse_args(argv)
    if args.child:
        _child(args.child_repeats)
        return 0

    quick = args.quick
    started = time.perf_counter()
    sys.path.insert(0, str(HERE))

    compile_info = None
    if not args.skip_compile:
        print("compile time: cold and cached child processes ...", flush=True)
        compile_info = measure_compile(repeats=2 if quick else 3)

    import peers  # noqa: E402  (after the children, so they are not slowed by this process's work)

    print("wheelsim runs ...", flush=True)
    if quick:
        horizons = {1: 10.0, 32: 10.0, 256: 10.0, 1024: 2.0}
        repeats = {1: 5, 32: 3, 256: 3, 1024: 3}
    else:
        horizons = {1: 10.0, 32: 10.0, 256: 10.0, 1024: 10.0}
        repeats = {1: 9, 32: 5, 256: 5, 1024: 3}
    ws = measure_wheelsim(peers, horizons, repeats)
    one_thread = measure_wheelsim(peers, {1: horizons[1], 256: horizons[256]}, {1: repeats[1], 256: repeats[256]}, threads=1)
    print("Python engine runs ...", flush=True)
    engine_batches = (1, 32, 256)
    engine = measure_wheelsim(peers, {b: horizons[b] for b in engine_batches}, {b: repeats[b] for b in engine_batches},
                              path="python")
    kernel = {b: measure_kernel(peers, b, 10.0 if not quick else 2.0, 5 if not quick else 3) for b in (1, 256)}

    print("peers ...", flush=True)
    peer_plan = (
        [("naive_numpy", 1, 2.0, 3), ("naive_numpy", 256, 0.5, 3), ("python_control", 1, 2.0, 3),
         ("python_control_default_tol", 1, 2.0, 3)]
        if quick
        else [("naive_numpy", 1, 10.0, 3), ("naive_numpy", 256, 2.0, 3), ("python_control", 1, 10.0, 3),
              ("python_control_default_tol", 1, 10.0, 3)]
    )
    peer_results = []
    for name, batch, horizon, reps in peer_plan:
        r = measure_peer(peers, name, batch, horizon, reps)
        r["name"] = name
        r["wheelsim_us_per_run_step"] = ws[batch]["us_per_run_step"]
        r["ratio_peer_over_wheelsim"] = r["us_per_run_step"] / ws[batch]["us_per_run_step"]
        peer_results.append(r)

    # ------------------------------------------------------------------ targets table
    cases = []

    def case(name, value, unit, target_text, met, fmt="{:.3g}"):
        cases.append({"case": name, "value": value, "unit": unit, "target": target_text, "met": met})
        return [name, (fmt.format(value) + " " + unit).strip(), target_text, "-" if met is None else ("yes" if met else "NO")]

    rows = []
    if compile_info:
        cold, cached = compile_info["cold"]["overhead_s"], compile_info["cached"]["overhead_s"]
        rows.append(case("first call, cold numba cache (import + first 10 s run - warm run)", cold, "s",
                         f"<= {TARGET_COLD_S:g} s", cold <= TARGET_COLD_S))
        rows.append(case("first call, cached (same, second process on the same cache)", cached, "s",
                         f"<= {TARGET_CACHED_S:g} s", cached <= TARGET_CACHED_S))
        rows.append(case("  cold / cached", cold / cached, "", "", None))
        rows.append(case("  of which wheelsim import + first run, cold", compile_info["cold"]["overhead_wheelsim_only_s"],
                         "s", "", None))
        rows.append(case("  of which wheelsim import + first run, cached",
                         compile_info["cached"]["overhead_wheelsim_only_s"], "s", "", None))
    b1 = ws[1]
    rows.append(case(f"10 s run at dt = 1 ms, B = 1, {b1['path']} (median of {b1['repeats']})", b1["wall_s"] * 10.0 / b1["horizon_s"],
                     "s", f"<= {TARGET_RUN_B1_S:g} s", b1["wall_s"] * 10.0 / b1["horizon_s"] <= TARGET_RUN_B1_S))
    for batch in sorted(ws):
        r = ws[batch]
        label = f"us per run-step, {r['path']}, B = {batch}"
        if batch == 1:
            rows.append(case(label, r["us_per_run_step"], "us", f"<= {TARGET_US_PER_STEP_B1_FUSED:g} us",
                             r["us_per_run_step"] <= TARGET_US_PER_STEP_B1_FUSED))
        elif batch == 256:
            rows.append(case(label, r["us_per_run_step"], "us",
                             f"<= {TARGET_US_PER_STEP_B256:g} us", r["us_per_run_step"] <= TARGET_US_PER_STEP_B256))
        else:
            rows.append(case(f"{label} ({r['horizon_s']:g} s)", r["us_per_run_step"], "us", "", None))
    for batch, r in one_thread.items():
        rows.append(case(f"us per run-step, {r['path']} on ONE thread, B = {batch}", r["us_per_run_step"], "us", "", None))
    for batch, r in engine.items():
        rows.append(case(f"us per run-step, {r['path']} engine, B = {batch}", r["us_per_run_step"], "us", "", None))
        rows.append(case(f"  {r['path']} engine / {ws[batch]['path']}, B = {batch}", r["us_per_run_step"] / ws[batch]["us_per_run_step"],
                         "", "", None))
    for batch, r in kernel.items():
        rows.append(case(f"us per run-step, RK4 kernel alone (no controllers), B = {batch}", r["us_per_run_step"],
                         "us", "", None))

    ratio_rows = [
        [
            r["name"],
            str(r["batch"]),
            f"{r['horizon_s']:g} s",
            f"{r['us_per_run_step']:.3g}",
            f"{r['wheelsim_us_per_run_step']:.3g}",
            f"{r['ratio_peer_over_wheelsim']:.3g}",
            f"{r['max_abs_state_difference']:.1e}",
        ]
        for r in peer_results
    ]

    print()
    print(table(["case", "value", "target", "met?"], rows))
    print()
    print(table(["peer", "B", "horizon", "peer us/run-step", "wheelsim us/run-step", "peer / wheelsim",
                  "max |state - wheelsim|"], ratio_rows))
    total = time.perf_counter() - started
    print(f"\n{'quick' if quick else 'full'} benchmark took {total:.1f} s; results in {args.output}")

    data = {
        "mode": "quick" if quick else "full",
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "versions": versions(),
        "loop": "seed 001 tracking: Hall encoder, odometry, Martins tanh, wheel-speed inversion, PI (T_s = 10 ms); "
        "motor-driven differential drive, RK4 dt = 1 ms",
        "cases": cases,
        "compile": compile_info,
        "wheelsim": {str(b): r for b, r in ws.items()},
        "wheelsim_one_thread": {str(b): r for b, r in one_thread.items()},
        "wheelsim_python_engine": {str(b): r for b, r in engine.items()},
        "kernel_only": {str(b): r for b, r in kernel.items()},
        "peers": peer_results,
        "total_s": total,
    }
    write_json(args.output, data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
