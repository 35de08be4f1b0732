"""``wheelsim identify RECORDING.csv``: B and J of a DC motor, with intervals, from a bench recording.

The command reads the CSV (its ``#`` header and an optional ``--columns`` map,
:mod:`wheelsim.identification.recording`), identifies the motor
(:func:`wheelsim.identification.robust.identify_recording`), prints B, J and the dry friction
with their confidence intervals and writes a report folder (report.md, fit.png, results.json)
atomically. Exit 0 on success, 2 on bad input (one line naming the file and the column or key).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import ConfigError

__all__ = ["example_recording_dirs", "resolve_recording", "add_parser", "run"]

EXIT_OK, EXIT_BAD_INPUT = 0, 2


def example_recording_dirs() -> list[Path]:
    """Where shipped example recordings are looked for: ./examples/data, then the package's.

    The package's ``wheelsim/examples_data`` is the repository's ``examples/data`` (a link in a
    checkout, package data in an installed wheel), so an example is found by name from any folder.
    """
    dirs = [Path.cwd() / "examples" / "data", Path(__file__).resolve().parent / "examples_data"]
    return list({d.resolve(): d for d in dirs if d.is_dir()}.values())  # each folder once, in this order


def resolve_recording(name: str, suffix: str = ".csv") -> Path:
    """A path as given, or the shipped example of that name (with or without ``suffix``)."""
    if Path(name).exists():
        return Path(name)
    found = next((c for d in example_recording_dirs() for c in (d / name, d / f"{name}{suffix}") if c.is_file()), None)
    if found is None:
        raise ConfigError("no such file, and no shipped example recording of that name (examples/data/)", file=name)
    return found


def add_parser(subparsers) -> None:
    """Register ``identify`` on the ``wheelsim`` sub-command parsers."""
    p = subparsers.add_parser("identify", help="identify a DC motor's B and J (with intervals) from a bench recording CSV")
    p.add_argument("recording", help="CSV file (time, voltage or pwm, speed or counts, optional current), "
                   "or the name of a shipped example in examples/data/")
    p.add_argument("--columns", metavar="MAP.yaml", help="column map for another CSV layout (see docs/identify.md)")
    p.add_argument("--out", metavar="DIR", help="report folder to create (default runs/identify-<recording>)")
    p.add_argument("--no-plots", action="store_true", help="skip the figure")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)


def _interval(name: str, est, unit: str, level: str) -> str:
    if est.value != est.value:
        return f"  {name:<4}: not identified (see the notes)"
    if est.low != est.low:
        return f"  {name:<4}= {est.value:.5g} {unit:<10} (too few steps or run-downs for an interval)"
    return f"  {name:<4}= {est.value:.5g} {unit:<10} {level} interval [{est.low:.5g}, {est.high:.5g}]"


def run(args) -> int:
    """Run ``wheelsim identify``; returns the exit code (0 ok, 2 bad input)."""
    import matplotlib

    from .identification.recording import load_recording
    from .identification.report import write_report
    from .identification.robust import identify_from_recording
    from .scenario.rundir import default_run_folder

    matplotlib.use("Agg")
    try:
        path = resolve_recording(args.recording)
        columns = resolve_recording(args.columns, ".yaml") if args.columns else None
        rec = load_recording(path, columns)
        result = identify_from_recording(rec)
        out = Path(args.out) if args.out else default_run_folder(f"identify-{path.stem}")
        try:
            folder = write_report(out, result, rec, plots=not args.no_plots)
        except OSError as exc:
            raise ConfigError(f"cannot write the report folder: {exc.strerror or exc}", file=str(out)) from None
    except ConfigError as exc:
        if getattr(args, "debug", False):
            raise
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    level = f"{100 * result.confidence:g} %"
    s, rd = result.steps, result.run_downs
    torque = "the measured current" if result.torque_from == "current" else "the voltage (K_e, R_a)"
    print(f"{path.name}: {int(s.used.sum())} step(s), {int((rd.time_constant == rd.time_constant).sum())} run-down(s); "
          f"torque from {torque}; {result.friction} friction")
    print(_interval("B", result.viscous_friction, "N m s/rad", level))
    print(_interval("J", result.inertia, "kg m^2", level))
    if result.friction == "coulomb":
        print(_interval("T_f", result.dry_friction, "N m", level))
    for note in result.notes:
        print(f"  note: {note}")
    print(f"report folder: {folder}")
    return EXIT_OK
