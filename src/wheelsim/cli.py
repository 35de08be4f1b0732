"""The ``wheelsim`` command line. It parses arguments and calls :mod:`wheelsim.scenario`.

Exit codes: 0 success; 1 an expectation of ``--check`` failed; 2 bad input: a config, file or
argument error, work that cannot fit in memory, or a configured system that diverged (DESIGN.md
principle 7); 3 an internal error (a bug: please report it with the ``--debug`` traceback);
130 interrupted (Ctrl-C); 141 the reader of the output went away (``| head``). Errors print as
one or two lines; ``--debug`` shows the traceback. Progress goes to stderr: a bar on a terminal,
a line now and then otherwise, nothing with ``--quiet``.

The heavy packages (the simulator with numba, matplotlib) are imported by the commands that
need them, so ``wheelsim validate`` and ``wheelsim explain`` start quickly.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from . import __version__, identify_cli, tune_cli
from .errors import ConfigError, ResourceError, SimulationDiverged, WheelsimError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 130, 141

#: Metrics printed by ``run`` without ``--full`` (all of them are in metrics.json and report.md).
SUMMARY_METRICS = 12


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wheelsim", description="Simulate wheeled mobile robots from YAML scenarios.")
    parser.add_argument("--version", action="version", version=f"wheelsim {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    quiet = argparse.ArgumentParser(add_help=False)
    quiet.add_argument("-q", "--quiet", action="store_true", help="no progress and only the folder line on stdout")

    run = sub.add_parser("run", parents=[common, quiet], help="run a scenario and write a run folder")
    run.add_argument("config", help="scenario YAML file, or the name of a shipped config")
    run.add_argument("--out", help="run folder to create (default runs/<name>, numbered if taken)")
    run.add_argument("--seed", type=int, help="override the scenario seed")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a config value (YAML syntax), repeatable")
    run.add_argument("--check", action="store_true", help="evaluate the expect: block; exit 1 if one fails")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    run.add_argument("--csv", action="store_true", help="also write the time series as CSV")
    run.add_argument("--full", action="store_true", help=f"print every metric (default: the first {SUMMARY_METRICS})")
    tune_cli.add_set_file_argument(run)
    run.add_argument("--write-tuned", dest="write_tuned", action="store_true",
                     help="let the loop update a tracked file outside the run folder (e.g. configs/tuned/*.yaml)")

    val = sub.add_parser("validate", parents=[common], help="check a scenario file without running it")
    val.add_argument("config")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE")
    tune_cli.add_set_file_argument(val)

    sw = sub.add_parser("sweep", parents=[common, quiet],
                        help="run a scenario over a grid of config values, one run folder per point")
    sw.add_argument("config", help="scenario YAML file, or the name of a shipped config")
    sw.add_argument("--grid", dest="grids", action="append", default=[], metavar="KEY.PATH=[V1, V2, ...]",
                    help="a swept key and its values (a YAML list), repeatable; the points are every combination")
    sw.add_argument("--zip", action="store_true", help="take the grids' i-th values together instead of every combination")
    sw.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a config value at every point, repeatable")
    sw.add_argument("--seed", type=int, help="override the scenario seed at every point")
    tune_cli.add_set_file_argument(sw)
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

    sub.add_parser("list", parents=[common], help="shipped configs and every registered component, by kind")

    exp = sub.add_parser("explain", parents=[common], help="what a config key means: type, default, unit, bounds")
    exp.add_argument("key", nargs="?", help="dotted key path, e.g. sim.dt, robot.mass, monte_carlo.runs")
    exp.add_argument("--all", action="store_true", help="the whole config reference (Markdown)")
    identify_cli.add_parser(sub)
    tune_cli.add_parser(sub, [common, quiet])
    return parser


def _reporter(args):
    from .progress import Reporter

    return Reporter("off" if getattr(args, "quiet", False) else "auto", stream=sys.stderr)


def _overrides(args) -> list[str]:
    return list(args.overrides) + ([f"seed={args.seed}"] if args.seed is not None else [])


def _memory_refusal(exc: ResourceError, scenario) -> ConfigError:
    """The ConfigError for a batch too large for memory, at the key that sets its size."""
    mc = scenario.config.monte_carlo
    key = ("monte_carlo", "runs") if mc is not None and mc.runs > 1 else ("sim", "record_period")
    advice = ("lower monte_carlo.runs, raise sim.record_period, or split the runs with "
              "`wheelsim sweep --chunk-runs N`") if key[0] == "monte_carlo" else "raise sim.record_period or shorten sim.duration"
    return ConfigError(f"{mc.runs if key[0] == 'monte_carlo' else 'these'} runs cannot fit: {exc}; {advice}", file=scenario.file, key_path=key, line=scenario.lines.line(key))


#: Monte Carlo blocks of at least this many runs are sized by running run 0 alone first.
PROBE_RUNS = 10_000


def _require_memory_for(scenario, run_scenario) -> None:
    """Refuse, before the batch is set up, a Monte Carlo block whose time series cannot fit in memory.

    The bytes a run records are measured on run 0 alone (bitwise the run 0 of the batch); the
    batch holds ``runs`` times that, a lower bound of what it needs.
    """
    from .resources import format_bytes, require_memory

    mc = scenario.config.monte_carlo
    if mc is None or mc.runs < PROBE_RUNS:
        return
    probe = run_scenario(scenario, run_indices=[0])
    per_run = sum(v.nbytes for r in probe.results.values() for v in r.signals.values()) + 8 * len(probe.metrics)
    require_memory(per_run * mc.runs, f"the time series of {mc.runs} runs ({format_bytes(per_run)} each, measured "
                   "on run 0)")


def _require_writable(out: Path) -> None:
    """Refuse an ``--out`` that cannot be created before anything is simulated (nothing is left behind)."""
    import tempfile

    parent = out.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        Path(tempfile.mkdtemp(prefix=".wheelsim-probe.", dir=parent)).rmdir()
    except OSError as exc:
        raise ConfigError(f"cannot create the run folder {str(out)!r} ({parent}: {exc.strerror or exc})",
                          file="--out") from None


def _cmd_run(args) -> int:
    import matplotlib

    from .progress import task, use
    from .report import check_table, metrics_table
    from .scenario import check_expectations, default_run_folder, resolve_config_path, run_scenario, write_outcome
    from .scenario.runner import allow_external_writes

    matplotlib.use("Agg")  # an application choice: figures are written to files, no screen needed
    path = resolve_config_path(args.config)
    scenario = tune_cli.load_with_set_file(path, args.set_file, _overrides(args))
    out = Path(args.out) if args.out else default_run_folder(scenario.name)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"output folder {str(out)!r} exists and is not empty; choose another --out", file="--out")
    _require_writable(out)
    start = time.perf_counter()
    with use(_reporter(args)), allow_external_writes(args.write_tuned):
        with task(scenario.name, unit="simulation", counts_simulations=True):
            try:
                _require_memory_for(scenario, run_scenario)
                outcome = run_scenario(scenario)
            except ResourceError as exc:
                raise _memory_refusal(exc, scenario) from None
        wall = time.perf_counter() - start
        rows = check_expectations(outcome) if args.check else None
        folder = write_outcome(outcome, out, plots=not args.no_plots, csv=args.csv, check_rows=rows)
    failed = sum(not r.passed for r in rows) if rows else 0
    if not args.quiet:
        runs = len(outcome.run_indices)
        print(f"{scenario.name}: {len(outcome.results)} case(s) x {runs} run(s) in {wall:.2f} s (seed {outcome.seed})")
        paths = {(r.meta["path"], r.meta.get("path_reason", "")) for r in outcome.results.values() if "path" in r.meta}
        for loop_path, reason in sorted(paths):
            print(f"loop path: {loop_path} ({reason})")
        metrics = outcome.metrics
        if not args.full and len(metrics) > SUMMARY_METRICS:
            shown = dict(list(metrics.items())[:SUMMARY_METRICS])
            print(metrics_table(shown, scenario.loop.metric_units))
            print(f"... and {len(metrics) - SUMMARY_METRICS} more metrics in metrics.json and report.md (--full prints all)")
        else:
            print(metrics_table(metrics, scenario.loop.metric_units))
        for extra in scenario.loop.tables(outcome):
            print()
            print(extra)
        if rows is not None:
            print()
            print(check_table(rows) if rows else "no expect: block in this config; nothing to check")
        print()
    print(f"run folder: {folder}")
    if failed:
        print(f"{failed} expectation(s) failed", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _cmd_sweep(args) -> int:
    import matplotlib

    from .progress import use
    from .report import table
    from .scenario import resolve_config_path
    from .scenario.sweep import DaskExecutor, LocalExecutor, parse_grid, run_sweep, summary_rows

    matplotlib.use("Agg")
    if args.executor != "dask" and (args.scheduler or args.workers is not None):
        raise ConfigError(f"{'--scheduler' if args.scheduler else '--workers'} needs --executor dask",
                          file="--scheduler" if args.scheduler else "--workers")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"must be at least 1, got {args.workers}", file="--workers")
    if args.chunk_runs is not None and args.chunk_runs < 1:
        raise ConfigError(f"must be at least 1, got {args.chunk_runs}", file="--chunk-runs")
    path = resolve_config_path(args.config)
    name = tune_cli.load_with_set_file(path, args.set_file, _overrides(args)).name  # errors name the set-file
    overrides = tune_cli.set_file_overrides(path, args.set_file) + _overrides(args)
    grids = [parse_grid(text) for text in args.grids]
    out = Path(args.out) if args.out else Path("runs") / f"{name}-sweep"  # the same command resumes it

    def on_point(point, folder, skipped):
        if not args.quiet:
            print(f"  {point.label} {'(done before, kept)' if skipped else 'written'}: {', '.join(point.overrides)}",
                  flush=True)

    def executor():
        return DaskExecutor(args.scheduler, args.workers) if args.executor == "dask" else LocalExecutor()

    start = time.perf_counter()
    with use(_reporter(args)):
        outcome = run_sweep(path, grids, out, base_overrides=overrides, zip_grids=args.zip, chunk_runs=args.chunk_runs,
                            executor=executor, plots=not args.no_plots, csv=args.csv, on_point=on_point)
    wall = time.perf_counter() - start
    header, rows = summary_rows(outcome, args.metrics)
    if not args.quiet:
        print(f"{name}: {len(outcome.points)} point(s), {len(outcome.skipped)} kept from before, "
              f"{wall:.2f} s on the {args.executor} executor")
        print(table(header, rows))
        print()
    print(f"sweep folder: {outcome.folder}")
    return EXIT_OK


def validated_line(scenario) -> str:
    """What ``wheelsim validate`` prints for a valid scenario."""
    cases = ", ".join(scenario.config.cases) if hasattr(scenario.config, "cases") else "-"
    mc = scenario.config.monte_carlo
    return f"{scenario.file}: valid ({scenario.config.loop} loop; cases: {cases}; runs: {mc.runs if mc else 1})"


def _cmd_validate(args) -> int:
    from .scenario import resolve_config_path

    path = resolve_config_path(args.config)
    print(validated_line(tune_cli.load_with_set_file(path, args.set_file, args.overrides)))
    return EXIT_OK


def _block_role(entry) -> str:
    """What a block is, from the package of the class its builder returns: controller, observer, ..."""
    import typing

    roles = {"control": "controllers", "estimation": "observers and estimators", "sensors": "sensors",
             "planning": "references and paths", "models": "models"}
    try:
        returned = typing.get_type_hints(entry.build).get("return")
    except Exception:  # an annotation that does not resolve: no role to show
        returned = None
    for cls in getattr(returned, "__mro__", (returned,)):  # the class, or the first base from a role's package
        package = getattr(cls, "__module__", "").split(".")
        if len(package) > 1 and package[0] == "wheelsim" and package[1] in roles:
            return roles[package[1]]
    try:  # no annotation: the package the builder imports its block from
        import inspect
        import re

        found = re.search(r"from \.\.(\w+)", inspect.getsource(entry.build))
    except (OSError, TypeError):
        found = None
    return roles.get(found.group(1), "other") if found else "other"


def _tuners() -> list[tuple[str, str]]:
    """(name, summary) of each optimiser of ``tuning.optimiser`` / ``wheelsim tune --optimiser``."""
    from .tuning.optimisers import METHODS, cma_available

    summaries = {"bat": "the bat algorithm (Yang 2010), sign-corrected; seed 000's tuner",
                 "differential_evolution": "scipy's differential evolution (Storn & Price 1997), one call per generation",
                 "cmaes": "CMA-ES (Hansen's cma package)" + ("" if cma_available() else " (not installed: pip install cma)")}
    return [(name, summaries.get(name, "")) for name in METHODS]


def _cmd_list(args) -> int:
    from .scenario import REGISTRIES, shipped_configs

    configs = shipped_configs()
    print("configs (run one by name: wheelsim run NAME):")
    for path in configs:
        print(f"  {path.stem:<36} {path}")
    if not configs:
        print("  (none found: give a path)")
    for kind, reg in REGISTRIES.items():
        entries = reg.entries()
        if kind == "block":
            groups: dict[str, list] = {}
            for entry in entries:
                groups.setdefault(_block_role(entry), []).append(entry)
            for role in sorted(groups):
                print(f"block ({role}):")
                for entry in groups[role]:
                    print(f"  {entry.name:<22} {entry.summary}")
            continue
        print(f"{kind}:")
        for entry in entries:
            print(f"  {entry.name:<22} {entry.summary}")
    print("optimiser (tuning.optimiser, wheelsim tune --optimiser):")
    for name, summary in _tuners():
        print(f"  {name:<22} {summary}")
    return EXIT_OK


def _cmd_explain(args) -> int:
    from .scenario.reference import explain, reference_markdown

    if args.all == bool(args.key):
        raise ConfigError("give a key path (e.g. sim.dt) or --all", file="explain")
    print(reference_markdown() if args.all else explain(args.key), end="\n" if not args.all else "")
    return EXIT_OK


COMMANDS = {"run": _cmd_run, "sweep": _cmd_sweep, "validate": _cmd_validate, "list": _cmd_list,
            "explain": _cmd_explain}
COMMANDS["identify"] = identify_cli.run
COMMANDS["tune"] = tune_cli.run


def _one_line(text: str) -> str:
    """The message on one line: control characters from the input (a key named "a\\nb") escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is Ctrl-C, also when a C extension (numba loading its cache) wrapped it."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _quiet_stdout() -> None:
    """After a broken pipe: send what is still buffered to /dev/null, so exiting prints nothing."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``wheelsim`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    args.argv = list(argv) if argv is not None else sys.argv[1:]
    if args.command is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    return guarded(lambda: COMMANDS[args.command](args), args)


def guarded(call, args) -> int:
    """Run ``call()`` as the command ``args.command``: its exit code, every failure one line on stderr.

    This is where no exception escapes: wheelsim's own errors, unreadable files, broken pipes and
    interrupts get their exit codes (module docstring); anything else is an internal error, exit
    3 (``args.debug`` re-raises instead).
    """
    try:
        code = call()
        sys.stdout.flush()  # a reader gone (| head) shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except SimulationDiverged as exc:
        if args.debug:
            raise
        print(f"error: {exc}\n(check the parameters and gains; sim.divergence_bound sets the bound)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except WheelsimError as exc:  # ConfigError, ModelError, PluginError, ResourceError
        if args.debug:
            raise
        print(f"error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return _on_interrupt(args)
    except OSError as exc:  # a file or folder of the command line that cannot be read or written
        if args.debug:
            raise
        where = exc.filename or "file"
        print(f"error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:
        if _interrupted(exc):
            return _on_interrupt(args)
        if args.debug:
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (a bug in wheelsim: please report it with the "
              "traceback that --debug shows)", file=sys.stderr)
        return EXIT_INTERNAL


def _on_interrupt(args) -> int:
    try:
        if args.command == "sweep":
            print("interrupted; the points written so far are kept: run the same sweep again to resume", file=sys.stderr)
        elif args.command == "run":
            print("interrupted; no run folder was written", file=sys.stderr)
        else:
            print("interrupted", file=sys.stderr)
    except (BrokenPipeError, OSError):
        pass
    return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
