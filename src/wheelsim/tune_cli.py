"""``wheelsim tune CONFIG``: tune any scenario by its ``tuning:`` section; ``--set-file`` for every command.

``wheelsim tune`` loads CONFIG (``--set-file`` and ``--set`` applied), runs its ``tuning:``
section (:mod:`wheelsim.tuning.tune`) and writes a run folder (``runs/<name>_tune``, numbered
if taken, or ``--out``) holding ``tuned.yaml``, ``tuning.json``, ``convergence.png`` and
``report.md``; it prints the start-versus-tuned table. Nothing is written outside the run folder
unless ``--write-tuned PATH`` asks for it (the only way).

``--set-file FILE`` (on ``run``, ``validate``, ``sweep`` and ``tune``) applies a flat mapping
``key.path: value`` (what ``tuned.yaml`` holds) as overrides before any ``--set``; a key the
config lacks is an error naming the set-file and the key.
"""

from __future__ import annotations

import os
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Any

from .errors import ConfigError

__all__ = ["add_parser", "add_set_file_argument", "read_set_file", "set_file_overrides", "load_with_set_file", "run"]

EXIT_OK = 0


def add_set_file_argument(parser) -> None:
    """``--set-file FILE`` on a sub-command's parser."""
    parser.add_argument("--set-file", dest="set_file", metavar="FILE.yaml",
                        help="apply a flat mapping key.path: value (e.g. a tuned.yaml) as overrides, before any --set")


def add_parser(subparsers, parents) -> None:
    """Register ``tune`` on the ``wheelsim`` sub-command parsers (``parents``: the shared --debug/--quiet)."""
    from .tuning.optimisers import METHODS

    p = subparsers.add_parser(
        "tune", parents=parents, help="tune a scenario by its tuning: section and write a run folder with tuned.yaml",
        description="Tune the keys of CONFIG's tuning: section (bat, differential evolution or CMA-ES; one population "
                    "is one batched run) and write a run folder with tuned.yaml, tuning.json, convergence.png and "
                    "report.md. Nothing is written outside the run folder unless --write-tuned PATH asks for it "
                    "(the only way). Rerun the result with: wheelsim run CONFIG --set-file <folder>/tuned.yaml")
    p.add_argument("config", help="scenario YAML file with a tuning: section, or the name of a shipped config")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value (YAML syntax), repeatable; the candidates start from it")
    add_set_file_argument(p)
    p.add_argument("--optimiser", choices=METHODS, help="override tuning.optimiser")
    p.add_argument("--budget", type=int, metavar="N", help="override tuning.budget (objective evaluations)")
    p.add_argument("--population", type=int, metavar="P", help="override tuning.population (candidates per generation)")
    p.add_argument("--seed", type=int, metavar="S", help="override tuning.seed, the optimiser's seed (the scenario's "
                   "seed, which fixes the noise, is --set seed=N)")
    p.add_argument("--out", metavar="DIR", help="run folder to create (default runs/<name>_tune, numbered if taken)")
    p.add_argument("--write-tuned", dest="write_tuned", metavar="PATH",
                   help="ALSO write tuned.yaml to PATH (the only way tune writes outside its run folder)")
    p.add_argument("--no-plots", action="store_true", help="skip convergence.png")


# ---------------------------------------------------------------------------------------- --set-file
def read_set_file(set_file: str | Path) -> dict[str, Any]:
    """The flat mapping of a set-file, or ConfigError naming it."""
    import yaml

    name = str(set_file)
    path = Path(set_file)
    if not path.is_file():
        raise ConfigError("no such file" if not path.exists() else "is not a file", file=f"--set-file {name}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {str(exc).splitlines()[0]}", file=f"--set-file {name}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read it: {exc}", file=f"--set-file {name}") from None
    if not isinstance(data, dict) or not data:
        got = "nothing" if data is None or data == {} else f"a {type(data).__name__}"
        raise ConfigError(f"must hold a mapping key.path: value (as tuned.yaml does), it holds {got}",
                          file=f"--set-file {name}")
    for key in data:
        if not isinstance(key, str) or not all(key.split(".")):
            raise ConfigError(f"key {key!r} is not a dotted key path such as speed_controller.kp",
                              file=f"--set-file {name}")
    return data


def _yaml_value(value: Any) -> str:
    """``value`` as --set text that parses back to the same value (floats by repr: the same bits)."""
    import yaml

    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf")).strip()
    return text[:-3].strip() if text.endswith("\n...") or text.endswith("...") else text


def _checked_pairs(config: str | Path, set_file: str | Path) -> dict[str, Any]:
    """The set-file's pairs, each key checked against CONFIG as written (defaults and presets filled)."""
    from .scenario import load_scenario
    from .scenario.registry import did_you_mean
    from .tuning.scenario_problem import has_key, resolved_value

    pairs = read_set_file(set_file)
    base = load_scenario(config)
    for key in pairs:
        parts = tuple(key.split("."))
        if not has_key(base, parts):
            parent = resolved_value(base, parts[:-1]) if len(parts) > 1 else base.resolved()
            hint = did_you_mean(parts[-1], parent) if isinstance(parent, dict) else ""
            raise ConfigError(f"the config {config} has no key {key!r}{hint}", file=f"--set-file {set_file}", key_path=parts)
    return pairs


def set_file_overrides(config: str | Path, set_file: str | Path | None) -> list[str]:
    """The set-file's pairs as ``key=value`` --set strings (for ``sweep``), each key checked against CONFIG."""
    if not set_file:
        return []
    return [f"{key}={_yaml_value(value)}" for key, value in _checked_pairs(config, set_file).items()]


def load_with_set_file(config: str | Path, set_file: str | Path | None, overrides: list[str]):
    """load_scenario(config, overrides) with the set-file's pairs applied first; errors name the set-file.

    A set-file key may index a list (``blocks.2.kp``, as a tuned closed_loop's tuned.yaml does).
    """
    from .scenario import load_scenario, scenario_from_dict
    from .scenario.yamlio import apply_override, load_yaml, parse_override

    if not set_file:
        return load_scenario(config, overrides)
    pairs = _checked_pairs(config, set_file)
    data, lines = load_yaml(config)
    for key, value in pairs.items():
        apply_override(data, tuple(key.split(".")), value, source=f"--set-file {set_file}")
    applied = []
    for text in overrides:
        parts, value = parse_override(text)
        apply_override(data, parts, value)
        applied.append((parts, f"--set {text}"))
    applied = [(tuple(k.split(".")), f"--set-file {set_file}: {k}") for k in pairs] + applied
    try:
        return scenario_from_dict(data, file=str(config), lines=lines)
    except ConfigError as err:
        at = tuple(str(p) for p in err.key_path)
        for parts, what in reversed(applied):  # an error at (or around) an overridden key comes from that override
            if at and (at[: len(parts)] == parts or parts[: len(at)] == at):
                raise ConfigError(err.message, file=f"{config} ({what})", key_path=err.key_path) from None
        raise


# ---------------------------------------------------------------------------------------- tune
def _write_outside(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a temporary file beside it, then renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _require_write_target(path: Path) -> None:
    """Refuse a ``--write-tuned PATH`` that cannot be written, before anything is tuned."""
    if path.is_dir():
        raise ConfigError(f"{str(path)!r} is a folder; give the path of the YAML file to write", file="--write-tuned")
    parent = path.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:  # the probe _require_writable uses for --out: an empty folder made and removed at once
        Path(tempfile.mkdtemp(prefix=".wheelsim-probe.", dir=parent)).rmdir()
    except OSError as exc:
        raise ConfigError(f"cannot write {str(path)!r} ({parent}: {exc.strerror or exc})", file="--write-tuned") from None


def run(args) -> int:
    """Run ``wheelsim tune``; returns the exit code (errors raise, the CLI's guard prints them)."""
    import matplotlib

    from .cli import _reporter, _require_writable
    from .progress import use
    from .scenario import default_run_folder, resolve_config_path
    from .tuning.tune import comparison_table, summary_lines, tune_scenario, write_tuning_folder

    matplotlib.use("Agg")
    path = resolve_config_path(args.config)
    settings = [f"tuning.{name}={value}" for name, value in
                (("optimiser", args.optimiser), ("budget", args.budget), ("population", args.population), ("seed", args.seed))
                if value is not None]
    scenario = load_with_set_file(path, getattr(args, "set_file", None), list(args.overrides))
    if scenario.config.tuning is None:
        raise ConfigError("this config has no tuning: section; add one (docs/tuning.md) naming the keys, the cost "
                          "and the budget", file=str(path), key_path=("tuning",))
    if settings:
        scenario = load_with_set_file(path, getattr(args, "set_file", None), list(args.overrides) + settings)
    out = Path(args.out) if args.out else default_run_folder(f"{scenario.name}_tune")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"output folder {str(out)!r} exists and is not empty; choose another --out", file="--out")
    _require_writable(out)
    if args.write_tuned:
        _require_write_target(Path(args.write_tuned))
    argv = getattr(args, "argv", None)
    command = "wheelsim " + shlex.join(argv if argv is not None else sys.argv[1:])
    with use(_reporter(args)):
        outcome = tune_scenario(scenario)
    folder = write_tuning_folder(outcome, out, command=command, plots=not args.no_plots)
    if args.write_tuned:
        _write_outside(Path(args.write_tuned), (folder / "tuned.yaml").read_text())
    if not args.quiet:
        print(f"{scenario.name}: tuned {', '.join(outcome.tuned_values)}")
        print(comparison_table(outcome))
        for line in summary_lines(outcome):
            print(line)
        print()
        if args.write_tuned:
            print(f"tuned.yaml also written to: {args.write_tuned}")
    print(f"run folder: {folder}")
    return EXIT_OK
