"""The ``wheelsim`` command line. It parses arguments and calls :mod:`wheelsim.scenario`.

Exit codes: 0 success; 1 an expectation of ``--check`` failed; 2 bad input: a config, file or
argument error, or a configured system that diverged (DESIGN.md principle 7). Errors print as one
or two lines; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import matplotlib

from . import __version__
from .errors import ConfigError, SimulationDiverged, WheelsimError
from .report import check_table, metrics_table, table
from .scenario import (
    REGISTRIES,
    check_expectations,
    default_run_folder,
    load_scenario,
    resolve_config_path,
    run_scenario,
    shipped_configs,
    write_outcome,
)
from .scenario.sweep import DaskExecutor, LocalExecutor, parse_grid, run_sweep, summary_rows

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wheelsim", description="Simulate wheeled mobile robots from YAML scenarios.")
    parser.add_argument("--version", action="version", version=f"wheelsim {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run a scenario and write a run folder")
    run.add_argument("config", help="scenario YAML file, or the name of a shipped config")
    run.add_argument("--out", help="run folder to create (default runs/<name>, numbered if taken)")
    run.add_argument("--seed", type=int, help="override the scenario seed")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a config value (YAML syntax), repeatable")
    run.add_argument("--check", action="store_true", help="evaluate the expect: block; exit 1 if one fails")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    run.add_argument("--csv", action="store_true", help="also write the time series as CSV")
    run.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)

    val = sub.add_parser("validate", help="check a scenario file without running it")
    val.add_argument("config")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE")
    val.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)

    sw = sub.add_parser("sweep", help="run a scenario over a grid of config values, one run folder per point")
    sw.add_argument("config", help="scenario YAML file, or the name of a shipped config")
    sw.add_argument("--grid", dest="grids", action="append", default=[], metavar="KEY.PATH=[V1, V2, ...]",
                    help="a swept key and its values (a YAML list), repeatable; the points are every combination")
    sw.add_argument("--zip", action="store_true", help="take the grids' i-th values together instead of every combination")
    sw.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a config value at every point, repeatable")
    sw.add_argument("--seed", type=int, help="override the scenario seed at every point")
    sw.add_argument("--out", help="sweep folder (default runs/<name>-sweep); an existing folder of the same "
                    "sweep is resumed")
    sw.add_argument("--chunk-runs", type=int, metavar="N", help="split each point's Monte Carlo runs into tasks of N runs")
    sw.add_argument("--executor", choices=("local", "dask"), default="local",
                    help="local: in this process (default); dask: on a Dask distributed cluster")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (tcp://host:8786); "
                    "default with --executor dask: a local cluster")
    sw.add_argument("--workers", type=int, help="workers of the local Dask cluster (default: the CPU count)")
    sw.add_argument("--metric", dest="metrics", action="append", default=None, metavar="NAME",
                    help="metric to show in the summary table, repeatable (default: all)")
    sw.add_argument("--no-plots", action="store_true", help="skip the figures")
    sw.add_argument("--csv", action="store_true", help="also write the time series as CSV")
    sw.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)

    lst = sub.add_parser("list", help="shipped configs and registered component names")
    lst.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return parser


def _cmd_run(args) -> int:
    matplotlib.use("Agg")  # an application choice: figures are written to files, no screen needed
    path = resolve_config_path(args.config)
    overrides = list(args.overrides) + ([f"seed={args.seed}"] if args.seed is not None else [])
    scenario = load_scenario(path, overrides)
    out = Path(args.out) if args.out else default_run_folder(scenario.name)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"output folder {str(out)!r} exists and is not empty; choose another --out", file="--out")
    start = time.perf_counter()
    outcome = run_scenario(scenario)
    wall = time.perf_counter() - start
    rows = check_expectations(outcome) if args.check else None
    folder = write_outcome(outcome, out, plots=not args.no_plots, csv=args.csv, check_rows=rows)
    runs = len(outcome.run_indices)
    print(f"{scenario.name}: {len(outcome.results)} case(s) x {runs} run(s) in {wall:.2f} s (seed {outcome.seed})")
    paths = {(r.meta["path"], r.meta.get("path_reason", "")) for r in outcome.results.values() if "path" in r.meta}
    for path, reason in sorted(paths):
        print(f"loop path: {path} ({reason})")
    print(metrics_table(outcome.metrics, scenario.loop.metric_units))
    for extra in scenario.loop.tables(outcome):
        print()
        print(extra)
    if rows is not None:
        print()
        print(check_table(rows) if rows else "no expect: block in this config; nothing to check")
    print(f"\nrun folder: {folder}")
    if rows and not all(r.passed for r in rows):
        failed = sum(not r.passed for r in rows)
        print(f"{failed} expectation(s) failed", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _cmd_sweep(args) -> int:
    matplotlib.use("Agg")
    if args.executor != "dask" and (args.scheduler or args.workers is not None):
        raise ConfigError(f"{'--scheduler' if args.scheduler else '--workers'} needs --executor dask",
                          file="--scheduler" if args.scheduler else "--workers")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"must be at least 1, got {args.workers}", file="--workers")
    path = resolve_config_path(args.config)
    overrides = list(args.overrides) + ([f"seed={args.seed}"] if args.seed is not None else [])
    grids = [parse_grid(text) for text in args.grids]
    name = load_scenario(path, overrides).name
    out = Path(args.out) if args.out else Path("runs") / f"{name}-sweep"  # the same command resumes it

    def progress(point, folder, skipped):
        print(f"  {point.label} {'(done before, kept)' if skipped else 'written'}: {', '.join(point.overrides)}", flush=True)

    def executor():
        return DaskExecutor(args.scheduler, args.workers) if args.executor == "dask" else LocalExecutor()

    start = time.perf_counter()
    outcome = run_sweep(path, grids, out, base_overrides=overrides, zip_grids=args.zip, chunk_runs=args.chunk_runs,
                        executor=executor, plots=not args.no_plots, csv=args.csv, on_point=progress)
    wall = time.perf_counter() - start
    header, rows = summary_rows(outcome, args.metrics)
    print(f"{name}: {len(outcome.points)} point(s), {len(outcome.skipped)} kept from before, "
          f"{wall:.2f} s on the {args.executor} executor")
    print(table(header, rows))
    print(f"\nsweep folder: {outcome.folder}")
    return EXIT_OK


def _cmd_validate(args) -> int:
    scenario = load_scenario(resolve_config_path(args.config), args.overrides)
    cases = ", ".join(scenario.config.cases) if hasattr(scenario.config, "cases") else "-"
    mc = scenario.config.monte_carlo
    print(f"{scenario.file}: valid ({scenario.config.loop} loop; cases: {cases}; runs: {mc.runs if mc else 1})")
    return EXIT_OK


def _cmd_list(args) -> int:
    configs = shipped_configs()
    print("configs:")
    for path in configs:
        print(f"  {path}")
    if not configs:
        print("  (none found: run from the project folder, or give a path)")
    for kind, reg in REGISTRIES.items():
        print(f"{kind}:")
        for entry in reg.entries():
            print(f"  {entry.name:<22} {entry.summary}")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``wheelsim`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    command = {"run": _cmd_run, "sweep": _cmd_sweep, "validate": _cmd_validate, "list": _cmd_list}[args.command]
    try:
        return command(args)
    except ConfigError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:
        if args.debug:
            raise
        print(f"error: {exc}\n(check the parameters and gains; sim.divergence_bound sets the bound)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except WheelsimError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if args.command == "sweep":
            print("interrupted; the points written so far are kept: run the same sweep again to resume", file=sys.stderr)
        else:
            print("interrupted; no run folder was written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
