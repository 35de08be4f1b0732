"""Benchmark the seed 002 interval-observer scenario against issue 10's speed target.

Usage::

    python benchmarks/seed002_interval.py            # 1000 runs x 10 s at 1 ms, three repeats
    python benchmarks/seed002_interval.py --quick    # 200 runs, one repeat (the time scales with runs)

The loop is ``configs/seed002_interval_observer.yaml``: seed 002's robot (RK4 at 1 ms), torque
setpoints, the disturbance profile, the bounded-noise sensor and the three interval observers that
can be built (design 2, design 3 and the bank of design 4; design 1 cannot), every block at 1 ms,
fused into one compiled function and run on ``numba.get_num_threads()`` threads. Recorded: the bank's
bounds at 10 ms (the rest would need 300 MB for 1000 runs). Timed: ``Simulator.run`` after one warm-up
run (the observers' construction, design 4's gain search and the compile are outside the target and
printed separately). Target (issue 10): 1000 runs x 10 s at dt = 1 ms in <= 10 s on 2 cores. The
machine is shared: the 1-minute load average and CPU / wall are printed beside every figure.
Writes ``benchmarks/results_seed002_interval.json``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from _common import benchmark_parser, git_state, table, timed_calls, versions, write_json

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONFIG = ROOT / "configs" / "seed002_interval_observer.yaml"
DEFAULT_OUTPUT = HERE / "results_seed002_interval.json"
TARGET_S = 10.0
RUNS = 1000


def main(argv=None) -> int:
    args = benchmark_parser(__doc__.splitlines()[0], "200 runs, one repeat", DEFAULT_OUTPUT, 1).parse_args(argv)
    import numba

    from wheelsim.experiments.seed002_interval_observer import Loop
    from wheelsim.scenario.closed_loop import compose
    from wheelsim.scenario.runner import load_scenario

    runs = 200 if args.quick else RUNS
    repeats = 1 if args.quick else 3
    scenario = load_scenario(CONFIG)
    cfg = scenario.config
    loop = Loop()
    start = time.perf_counter()
    designs = list(loop.buildable(cfg)[0])
    doc = loop.document(cfg, designs)
    doc["sim"] = {**doc["sim"], "duration": 10.0, "dt": 0.001, "record_period": 0.01}
    doc["record"] = ["bank_lower", "bank_upper"]
    composition = compose(doc, file="seed002 interval benchmark")
    sim = composition.simulator()
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    sim.run(batch=2, seed=cfg.seed, run_indices=[0, 1])  # compile (or load) the fused loop
    compile_s = time.perf_counter() - start
    load = os.getloadavg()[0]
    walls, cpus = timed_calls(lambda: sim.run(batch=runs, seed=cfg.seed, run_indices=list(range(runs))), repeats)
    best = min(walls)
    per_1000 = best * 1000 / runs
    threads = numba.get_num_threads()
    rows = [[f"{runs} runs x 10 s, dt 1 ms", f"{best:.2f}", f"{per_1000:.2f}", f"{TARGET_S:.0f}",
             "yes" if per_1000 <= TARGET_S else "NO", f"{cpus[walls.index(best)] / best:.2f}", f"{load:.2f}"]]
    print(f"designs in the loop: {', '.join(designs)}; numba threads: {threads}; path: "
          f"{sim.run(batch=1, seed=0, run_indices=[0]).meta['path']}")
    print(f"observer construction (design 4's search included) {build_s:.1f} s, first run (compile or cache) {compile_s:.1f} s")
    print(table(["case", "best wall [s]", "per 1000 runs [s]", "target [s]", "met", "CPU/wall", "load 1 min"], rows))
    write_json(args.output, {
        "benchmark": "seed002_interval", "config": str(CONFIG.relative_to(ROOT)), "runs": runs, "repeats": repeats,
        "walls_s": walls, "cpus_s": cpus, "per_1000_runs_s": per_1000, "target_s": TARGET_S, "met": per_1000 <= TARGET_S,
        "threads": threads, "load_average_1min": load, "build_s": build_s, "first_run_s": compile_s,
        "designs": designs, "versions": versions(), "git": git_state(ROOT), "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
