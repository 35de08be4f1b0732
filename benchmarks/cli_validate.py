"""How long `wheelsim validate` takes on each shipped config: a fresh process each time, as a user runs it.

    python benchmarks/cli_validate.py [--repeat 3] [--json benchmarks/results_cli_validate.json]

Prints a table (best and median wall time of ``repeat`` runs of the console command, and the
in-process validation time once imported) and writes the figures as JSON. Target (issue 12): at
most 1 s per shipped config from the command line, milliseconds in-process.

Bytecode: a user's Python keeps compiled ``.pyc`` files (pip writes them at install; an editable
install writes them on first import). The timed runs do the same, into a temporary
``PYTHONPYCACHEPREFIX`` filled by one untimed run first, so a ``PYTHONDONTWRITEBYTECODE`` in the
environment (set on the shared build machine) neither slows them down nor writes into the tree.
One more run per config with the environment as given (``no_pyc_s``: every wheelsim module
compiled from source when that variable is set) shows what that costs.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results_cli_validate.json"))
    args = ap.parse_args()
    load_start = os.getloadavg()
    from wheelsim.scenario import load_scenario

    pycache = tempfile.mkdtemp(prefix="wheelsim-pycache-")
    as_user = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"} | {"PYTHONPYCACHEPREFIX": pycache}

    def validate(config: Path, env: dict[str, str]) -> float:
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "wheelsim.cli", "validate", str(config)],
                              capture_output=True, text=True, env=env)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"{config.name}: validate exited {proc.returncode}: {proc.stderr}")
        return wall

    rows = []
    for config in sorted((ROOT / "configs").glob("*.yaml")):
        validate(config, as_user)  # untimed: fills the bytecode cache (and the numba cache, if empty)
        walls = [validate(config, as_user) for _ in range(args.repeat)]
        no_pyc = validate(config, dict(os.environ))
        load_scenario(config)
        start = time.perf_counter()
        n = 20
        for _ in range(n):
            load_scenario(config)
        in_process = (time.perf_counter() - start) / n
        rows.append({"config": config.name, "best_s": min(walls), "median_s": statistics.median(walls),
                     "no_pyc_s": no_pyc, "in_process_ms": 1e3 * in_process})
    shutil.rmtree(pycache, ignore_errors=True)
    print(f"{'config':<40} {'best [s]':>9} {'median [s]':>11} {'no .pyc [s]':>12} {'in-process [ms]':>16}")
    for r in rows:
        print(f"{r['config']:<40} {r['best_s']:>9.2f} {r['median_s']:>11.2f} {r['no_pyc_s']:>12.2f} "
              f"{r['in_process_ms']:>16.2f}")
    print(f"load average (1, 5, 15 min) at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    doc = {"load_average_start": load_start, "load_average": os.getloadavg(), "cpu_count": os.cpu_count(),
           "repeat": args.repeat, "PYTHONDONTWRITEBYTECODE_in_environment": "PYTHONDONTWRITEBYTECODE" in os.environ,
           "rows": rows, "target_s": 1.0}
    Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
