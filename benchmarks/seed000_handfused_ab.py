"""Seed 000: the generic fused loop against the deleted hand-fused loop, A/B in one sitting.

Usage::

    python benchmarks/seed000_handfused_ab.py              # 2 rounds: about 4 min
    python benchmarks/seed000_handfused_ab.py --rounds 3   # more alternations on a noisy machine

The hand-fused loop (``experiments/seed000_compiled.py``, a numba loop written by hand for seed
000's proposed case) was deleted in 519210b; the issue asks the generic loop to be no slower on the
bat tuning (30 bats x 60 iterations) and the 1000-run Monte Carlo. This script extracts the tree of
its last commit (``git archive ba793e3 src configs`` into a temporary folder) and runs, alternating
``old, new, old, new, ...``, one child process per side and round that measures (each on warm
caches: a warm-up call first):

* the bat tuning of ``seed000.py`` (``bat_optimize`` with 30 bats x 60 iterations on the nominal
  robot, every objective call one batched run; ``simulate(..., method="compiled")`` in the old tree,
  ``tracking_costs`` here), the tuned best cost (both find the same) and the wall time;
* the 1000-run Monte Carlo (``case_inputs`` on 1000 perturbed robots plus one batched call);
* the per-run-step cost of one call at B = 240 and B = 1 on ONE numba thread (``simulate_compiled``
  / ``simulate_tracking``: each path's own entry point with every signal it records), minimum of
  several calls.

Each figure is printed per round with the 1-minute load average and written to
``benchmarks/results_seed000_handfused_ab.json``; the summary gives the minimum over rounds and the
ratio new / old of those minima. Timing only; ``tests/test_seed000_fused.py`` pins that both compute
the same numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
HAND_FUSED_COMMIT = "ba793e3"
DEFAULT_OUTPUT = HERE / "results_seed000_handfused_ab.json"

#: The child: measures one tree (the one on its sys.path) and prints one JSON line.
WORKER = r'''
import json, os, sys, time
import numpy as np
import numba
side, root = sys.argv[1], sys.argv[2]
from wheelsim.scenario import load_scenario
from wheelsim.experiments.seed000_target_tracking import case_inputs
from wheelsim.experiments.seed000_closed_loop import settings_from_table, simulate_tracking
from wheelsim.tuning import bat_optimize
if side == "old":
    from wheelsim.experiments.seed000_compiled import simulate, simulate_compiled
    def costs(robot, settings, setup, run_indices):
        return simulate(robot, settings, setup, run_indices=run_indices)
    def one_call(robot, settings, setup, run_indices):
        return simulate_compiled(robot, settings, setup, run_indices)
else:
    from wheelsim.experiments.seed000_closed_loop import tracking_costs
    def costs(robot, settings, setup, run_indices):
        return tracking_costs(robot, settings, setup, run_indices=run_indices)
    def one_call(robot, settings, setup, run_indices):
        return simulate_tracking(robot, settings, setup, run_indices)
N_BATS, N_ITER = 30, 60
LO = np.array([1.0e4] * 3 + [10.0] * 3 + [0.5] * 3 + [15.0] * 3)
HI = np.array([1.0e6] * 3 + [2000.0] * 3 + [2.0] * 3 + [80.0] * 3)
scenario = load_scenario(os.path.join(root, "configs", "seed000_comparison.yaml"), ["sim.duration=10"])
out = {"side": side}
_, setup, _ = case_inputs(scenario, "proposed", [0])
robot = scenario.components[("robot",)].params()
runs = [0] * N_BATS
def objective(X):
    return costs(robot, settings_from_table(X, closed_form=True), setup, runs)
objective(np.tile((LO + HI) / 2, (N_BATS, 1)))  # warm-up: load or compile
load = os.getloadavg()[0]
start = time.perf_counter()
res = bat_optimize(objective, LO, HI, rng=12345, n_bats=N_BATS, n_iterations=N_ITER)
out["bat_s"] = time.perf_counter() - start
out["bat_load"] = load
out["bat_best_cost_m"] = float(res.cost)
robots, mc_setup, mc_settings = case_inputs(scenario, "proposed", range(2))
costs(robots, mc_settings, mc_setup, [0, 1])  # warm-up for this structure
load = os.getloadavg()[0]
start = time.perf_counter()
robots, mc_setup, mc_settings = case_inputs(scenario, "proposed", range(1000))
cost = costs(robots, mc_settings, mc_setup, list(range(1000)))
out["mc_s"] = time.perf_counter() - start
out["mc_load"] = load
out["mc_mean_rmse_m"] = float(np.mean(cost))
numba.set_num_threads(1)
for B, reps in ((240, 3), (1, 15)):
    rb, sb, gb = case_inputs(scenario, "proposed", range(B))
    one_call(rb, gb, sb, list(range(B)))
    load = os.getloadavg()[0]
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        one_call(rb, gb, sb, list(range(B)))
        times.append(time.perf_counter() - start)
    out[f"us_per_run_step_1thread_B{B}"] = min(times) / (B * 10000) * 1e6
    out[f"load_B{B}"] = load
print("RESULT " + json.dumps(out))
'''


def _extract(commit: str, folder: str) -> None:
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "src", "configs"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", folder], input=archive.stdout, check=True)


def _child(side: str, tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    proc = subprocess.run([sys.executable, "-c", WORKER, side, str(tree)], env=env, capture_output=True, text=True,
                          cwd=str(tree), check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{side} child failed:\n{proc.stderr[-3000:]}")
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


KEYS = (("bat_s", "bat tuning 30 x 60 (s)"), ("mc_s", "1000-run Monte Carlo (s)"),
        ("us_per_run_step_1thread_B240", "us/run-step, 1 thread, B = 240"),
        ("us_per_run_step_1thread_B1", "us/run-step, 1 thread, B = 1"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2, help="alternations old/new (default: %(default)s)")
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help="JSON file (default: %(default)s)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    from _common import git_state, table, versions, write_json

    rows = []
    with tempfile.TemporaryDirectory(prefix="wheelsim-handfused-") as tmp:
        _extract(HAND_FUSED_COMMIT, tmp)
        trees = {"old": Path(tmp), "new": ROOT}
        for rnd in range(args.rounds):
            for side in ("old", "new"):
                print(f"round {rnd + 1}/{args.rounds}: {side} (load {os.getloadavg()[0]:.2f}) ...", flush=True)
                r = _child(side, trees[side])
                r["round"] = rnd + 1
                rows.append(r)
                print("   " + ", ".join(f"{k} {r[k]:.3g}" for k, _ in KEYS), flush=True)
    best = {side: {k: min(r[k] for r in rows if r["side"] == side) for k, _ in KEYS} for side in ("old", "new")}
    summary = [[label, f"{best['old'][k]:.3g}", f"{best['new'][k]:.3g}", f"{best['new'][k] / best['old'][k]:.2f}"]
               for k, label in KEYS]
    loads = [r[key] for r in rows for key in ("bat_load", "mc_load", "load_B240", "load_B1")]
    print()
    print(table(["case (minimum over rounds)", f"hand-fused ({HAND_FUSED_COMMIT})", "generic fused (now)", "new / old"], summary))
    print(f"\nload average (1 min) at the measurements: {min(loads):.2f}-{max(loads):.2f} on {os.cpu_count()} CPUs; "
          f"best costs old/new: {sorted({round(r['bat_best_cost_m'], 12) for r in rows})}")
    write_json(args.output, {
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "rounds": args.rounds, "hand_fused_commit": HAND_FUSED_COMMIT,
        "versions": versions(), "git": git_state(ROOT), "rows": rows, "minimum": best,
        "ratio_new_over_old": {k: best["new"][k] / best["old"][k] for k, _ in KEYS},
        "load_average_range": [min(loads), max(loads)],
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
