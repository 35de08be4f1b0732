"""Benchmark the seed 004 tracking scenario against issue 11's speed target.

Usage::

    python benchmarks/seed004_tracking.py            # 64 runs x 20 s, three repeats
    python benchmarks/seed004_tracking.py --quick    # 16 runs, one repeat (the time scales with runs)

The loop is ``configs/seed004_tracking.yaml`` with late packets re-filtered: the SSL robot (RK4 at
1 ms), two cameras (~59 and ~62 Hz), the tracker and the position controller at 125 Hz, the on-board
velocity loop at 1 kHz, fused into one compiled function and run on ``numba.get_num_threads()``
threads. Recorded: the pose estimate and the state at 0.1 s. Timed: ``Simulator.run`` after one
warm-up run (the velocity loop's tuning and the compile are printed separately). Target (issue 11):
64 runs x 20 s in <= 5 s on 2 cores, warm cache. The machine is shared: the 1-minute load average
and CPU / wall are printed beside the figure. Writes ``benchmarks/results_seed004_tracking.json``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from _common import benchmark_parser, git_state, table, timed_calls, versions, write_json

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONFIG = ROOT / "configs" / "seed004_tracking.yaml"
DEFAULT_OUTPUT = HERE / "results_seed004_tracking.json"
TARGET_S = 5.0
RUNS = 64
DURATION = 20.0


def main(argv=None) -> int:
    args = benchmark_parser(__doc__.splitlines()[0], "16 runs, one repeat", DEFAULT_OUTPUT, 1).parse_args(argv)
    import numba

    from wheelsim.experiments.seed004_tracking import Loop
    from wheelsim.scenario.runner import load_scenario
    from wheelsim.sim import Simulator

    runs = 16 if args.quick else RUNS
    repeats = 1 if args.quick else 3
    cfg = load_scenario(CONFIG).config
    start = time.perf_counter()
    plant, blocks, _ = Loop().build_tracking(cfg, "refilter")
    sim = Simulator(plant, blocks, dt=cfg.sim.dt, duration=DURATION, record_period=0.1, record=["pose_estimate"])
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    first = sim.run(2, seed=cfg.seed, run_indices=[0, 1])
    compile_s = time.perf_counter() - start
    load = os.getloadavg()[0]
    walls, cpus = timed_calls(lambda: sim.run(runs, seed=cfg.seed, run_indices=list(range(runs))), repeats)
    best = min(walls)
    per_64 = best * RUNS / runs
    threads = numba.get_num_threads()
    rows = [[f"{runs} runs x {DURATION:g} s, dt 1 ms", f"{best:.2f}", f"{per_64:.2f}", f"{TARGET_S:.0f}",
             "yes" if per_64 <= TARGET_S else "NO", f"{cpus[walls.index(best)] / best:.2f}", f"{load:.2f}"]]
    print(f"numba threads: {threads}; path: {first.meta['path']}")
    print(f"build (velocity-loop tuning) {build_s:.1f} s, first run (compile or cache) {compile_s:.1f} s")
    print(table(["case", "best wall [s]", "per 64 runs [s]", "target [s]", "met", "CPU/wall", "load 1 min"], rows))
    write_json(args.output, {
        "benchmark": "seed004_tracking", "config": str(CONFIG.relative_to(ROOT)), "runs": runs, "repeats": repeats,
        "duration_s": DURATION, "walls_s": walls, "cpus_s": cpus, "per_64_runs_s": per_64, "target_s": TARGET_S,
        "met": per_64 <= TARGET_S, "threads": threads, "load_average_1min": load, "build_s": build_s,
        "first_run_s": compile_s, "versions": versions(), "git": git_state(ROOT),
        "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
