"""How long `wheelsim validate` takes on each shipped config: a fresh process each time, as a user runs it.

    python benchmarks/cli_validate.py [--repeat 3] [--json benchmarks/results_cli_validate.json]

Prints a table (best and median wall time of ``repeat`` runs of the console command, and the
in-process validation time once imported) and writes the figures as JSON. Target (issue 12): at
most 1 s per shipped config from the command line, milliseconds in-process.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results_cli_validate.json"))
    args = ap.parse_args()
    from wheelsim.scenario import load_scenario

    rows = []
    for config in sorted((ROOT / "configs").glob("*.yaml")):
        walls = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "wheelsim.cli", "validate", str(config)],
                                  capture_output=True, text=True)
            walls.append(time.perf_counter() - start)
            if proc.returncode != 0:
                raise SystemExit(f"{config.name}: validate exited {proc.returncode}: {proc.stderr}")
        load_scenario(config)
        start = time.perf_counter()
        n = 20
        for _ in range(n):
            load_scenario(config)
        in_process = (time.perf_counter() - start) / n
        rows.append({"config": config.name, "best_s": min(walls), "median_s": statistics.median(walls),
                     "in_process_ms": 1e3 * in_process})
    print(f"{'config':<40} {'best [s]':>9} {'median [s]':>11} {'in-process [ms]':>16}")
    for r in rows:
        print(f"{r['config']:<40} {r['best_s']:>9.2f} {r['median_s']:>11.2f} {r['in_process_ms']:>16.2f}")
    doc = {"load_average": os.getloadavg(), "cpu_count": os.cpu_count(), "repeat": args.repeat, "rows": rows,
           "target_s": 1.0}
    Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
