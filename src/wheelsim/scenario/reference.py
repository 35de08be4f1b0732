"""The config reference, rendered from the schema: every key with its type, default, unit, bounds and meaning.

Nothing here is written by hand: the rows come from the pydantic models of
:mod:`wheelsim.scenario.schema`, of every registered loop and of every registered component
(:mod:`wheelsim.scenario.registry`), so the reference cannot drift from what validation
accepts. ``wheelsim explain --all`` prints it (``docs/config_reference.md`` is that output,
checked by a test), ``wheelsim explain KEY.PATH`` the rows of one key.
"""

from __future__ import annotations

import math
import re
import typing
from dataclasses import dataclass
from enum import Enum
from typing import Any, Literal

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from .component_spec import ComponentSpec
from .registry import REGISTRIES, did_you_mean, registry
from .schema import CommonConfig

__all__ = ["Row", "model_rows", "loop_rows", "component_rows", "reference_markdown", "explain"]

_UNIT = re.compile(r"\[([^\]]+)\]")


@dataclass(frozen=True)
class Row:
    """One key of the reference."""

    path: str
    type: str
    default: str
    unit: str
    bounds: str
    description: str


def _type_name(annotation: Any) -> str:
    """A reader's name for a type annotation: ``number``, ``list of number``, ``one of 'a', 'b'``."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if annotation is type(None):
        return "null"
    if annotation is float:
        return "number"
    if annotation is int:
        return "integer"
    if annotation is bool:
        return "true/false"
    if annotation is str:
        return "text"
    if annotation is Any:
        return "any"
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is typing.Union or type(annotation).__name__ == "UnionType":
        return " or ".join(_type_name(a) for a in args)
    if origin in (list, set, frozenset) or (origin is not None and getattr(origin, "__name__", "") == "Sequence"):
        return f"list of {_type_name(args[0]) if args else 'any'}"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {_type_name(args[0])}"
        return "[" + ", ".join(_type_name(a) for a in args) + "]"
    if origin is dict:
        return f"mapping of {_type_name(args[0])} to {_type_name(args[1])}" if args else "mapping"
    if isinstance(annotation, type) and issubclass(annotation, ComponentSpec):
        return "component"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "section"
    if isinstance(annotation, type) and issubclass(annotation, Enum):
        return "one of " + ", ".join(repr(m.value) for m in annotation)
    return getattr(annotation, "__name__", str(annotation))


def _render(value: Any) -> str:
    if isinstance(value, BaseModel):
        return "(section)"
    if isinstance(value, float) and math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if isinstance(value, Enum):
        return repr(value.value)
    if isinstance(value, tuple):
        value = list(value)
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, str) else str(value)


def _default(field) -> str:
    if field.default_factory is not None:
        try:
            return _render(field.default_factory())
        except TypeError:  # a factory taking the validated data
            return "(computed)"
    if field.default is PydanticUndefined:
        return "required"
    return _render(field.default)


def _bounds(field) -> str:
    out = []
    for item in field.metadata:
        for attr, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="), ("min_length", "length >="),
                           ("max_length", "length <="), ("multiple_of", "multiple of"), ("pattern", "matches")):
            value = getattr(item, attr, None)
            if value is not None:
                out.append(f"{sign} {value}")
    return ", ".join(out)


def _first_line(doc: str | None) -> str:
    return (doc or "").strip().split("\n\n")[0].replace("\n", " ").strip()


def _models_in(annotation: Any) -> list[tuple[str, type[BaseModel]]]:
    """(path suffix, model) of the sections inside an annotation: ``""``, ``"[i]"`` or ``".<name>"``."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel) and not issubclass(annotation, ComponentSpec):
        return [("", annotation)]
    if origin is typing.Annotated:
        return _models_in(args[0])
    if origin is typing.Union or type(annotation).__name__ == "UnionType":
        return [m for a in args for m in _models_in(a)]
    if origin in (list, tuple) or (origin is not None and getattr(origin, "__name__", "") == "Sequence"):
        return [("[i]" + s, m) for a in args if a is not Ellipsis for s, m in _models_in(a)]
    if origin is dict and len(args) == 2:
        return [(".<name>" + s, m) for s, m in _models_in(args[1])]
    return []


def model_rows(model: type[BaseModel], prefix: str = "", kinds: typing.Mapping[str, str] | None = None,
               _seen: tuple = ()) -> list[Row]:
    """Every key of ``model`` (nested sections expanded) under ``prefix``.

    ``kinds`` maps a component field's path to its registry kind, for the "component" rows.
    """
    rows: list[Row] = []
    kinds = kinds or {}
    for name, field in model.model_fields.items():
        path = f"{prefix}.{name}" if prefix else name
        description = field.description or ""
        nested = _models_in(field.annotation)
        if not description and nested:
            description = _first_line(nested[0][1].__doc__)
        kind = kinds.get(path)
        if _type_name(field.annotation) == "component" or "component" in _type_name(field.annotation):
            known = ", ".join(registry(kind).names()) if kind in REGISTRIES else "a registered type"
            description = (description + "; " if description else "") + \
                f"a {kind or 'component'}: `type:` picks one of {known}, the other keys are that type's (see below)"
        unit = _UNIT.search(description)
        rows.append(Row(path, _type_name(field.annotation), _default(field), unit.group(1) if unit else "",
                        _bounds(field), description))
        for suffix, sub in nested:
            if sub in _seen:
                continue
            rows += model_rows(sub, path + suffix, kinds, _seen + (model,))
    return rows


def _loop_kinds(entry) -> dict[str, str]:
    """Component field path -> registry kind for a loop, from what it declares (``sections``)."""
    kinds: dict[str, str] = {}
    try:
        loop = entry.build()
    except Exception:  # a loop that cannot be built without a config: no kinds to show
        return kinds
    kinds.update(getattr(loop, "sections", {}) or {})
    for name, field in entry.params.model_fields.items():
        if name in kinds:
            continue
        singular = name[:-1] if name.endswith("s") else name
        if singular in REGISTRIES and ("component" in _type_name(field.annotation)):
            kinds[f"{name}[i]" if singular != name else name] = singular
            kinds[name] = singular
    if "cases" in entry.params.model_fields:
        kinds.setdefault("cases.<name>.reference", "path")
    return kinds


def loop_rows(name: str) -> list[Row]:
    """The keys of a scenario whose ``loop:`` is ``name``."""
    entry = registry("loop").get(name)
    return model_rows(entry.params, kinds=_loop_kinds(entry))


def component_rows(kind: str, name: str) -> list[Row]:
    """The keys of one registered component (besides ``type``)."""
    return model_rows(registry(kind).get(name).params)


def _table(rows: list[Row]) -> list[str]:
    def cell(text: str) -> str:
        return text.replace("|", "\\|").replace("\n", " ")

    out = ["| key | type | default | unit | bounds | description |", "|---|---|---|---|---|---|"]
    out += [f"| `{r.path}` | {cell(r.type)} | {cell(r.default)} | {cell(r.unit)} | {cell(r.bounds)} | "
            f"{cell(r.description)} |" for r in rows]
    return out


def reference_markdown() -> str:
    """The whole reference as Markdown: every loop's keys, then every component's parameters."""
    out = ["# Config reference", "",
           "Generated from the schema by `wheelsim explain --all` (do not edit; a test fails when it is stale:",
           "regenerate with `wheelsim explain --all > docs/config_reference.md`). One key: `wheelsim explain KEY.PATH`.",
           "", "A scenario file picks its loop with `loop:`; the keys it may hold are those of that loop. A",
           "*component* section names a registered type with `type:` and takes that type's keys, listed in",
           "the second part. Units are SI unless stated; `.inf` is accepted only where the default is `.inf`.", "",
           "## Loops", ""]
    common = model_rows(CommonConfig)
    out += ["### Keys of every scenario", "", _first_line(CommonConfig.__doc__), ""] + _table(common) + [""]
    for entry in registry("loop").entries():
        rows = [r for r in loop_rows(entry.name) if r not in common]
        out += [f"### `loop: {entry.name}`", "", entry.summary, "", "Besides the keys of every scenario:", ""]
        out += (_table(rows) if rows else ["(none)"]) + [""]
    out += ["## Components", ""]
    for kind, reg in REGISTRIES.items():
        if kind == "loop":
            continue
        for entry in reg.entries():
            rows = component_rows(kind, entry.name)
            out += [f"### {kind} `type: {entry.name}`", "", entry.summary, ""]
            out += (_table(rows) if rows else ["(no parameters)"]) + [""]
    return "\n".join(out).rstrip() + "\n"


def explain(key: str) -> str:
    """The reference rows of one key path, wherever it occurs: every loop and component that has it.

    ``key`` is dotted as in the YAML (``sim.dt``, ``robot.mass``, ``monte_carlo.perturb``); a list
    index or case name may be written as such (``cases.line.duration``, ``blocks[0].period``) or as
    ``<name>`` / ``[i]``. A component key is found under its section and under the component's own
    parameters (``robot.mass`` lists ``mass`` of each robot type that has it).
    """
    wanted = key.strip()
    generic = re.sub(r"\[\d+\]", "[i]", wanted)
    found: list[tuple[str, Row]] = []
    names: set[str] = set()

    def matches(row: Row) -> bool:
        pattern = re.escape(row.path).replace(re.escape("<name>"), r"[^.\[\]]+").replace(re.escape("[i]"), r"\[(?:i|\d+)\]")
        return re.fullmatch(pattern, wanted) is not None or re.fullmatch(pattern, generic) is not None

    for entry in registry("loop").entries():
        kinds = _loop_kinds(entry)
        for row in model_rows(entry.params, kinds=kinds):
            names.add(row.path)
            if matches(row):
                found.append((f"loop: {entry.name}", row))
        for section, kind in kinds.items():  # a component's own keys under its section
            if kind not in REGISTRIES:
                continue
            for comp in registry(kind).entries():
                for row in model_rows(comp.params, prefix=section):
                    names.add(row.path)
                    if matches(row):
                        found.append((f"loop: {entry.name}, {kind} type: {comp.name}", row))
    for kind, reg in REGISTRIES.items():  # a bare component key: pi.kp, or kp alone
        if kind == "loop":
            continue
        for comp in reg.entries():
            for row in model_rows(comp.params, prefix=comp.name):
                if matches(row):
                    found.append((f"{kind} type: {comp.name}", row))
    if not found:
        from ..errors import ConfigError

        plain = sorted({re.sub(r"\[i\]|\.<name>", "", n) for n in names})
        raise ConfigError(f"no config key {wanted!r}{did_you_mean(wanted, plain)}; `wheelsim explain --all` "
                          "lists every key", file="explain")
    places: dict[Row, list[str]] = {}
    for where, row in found:
        places.setdefault(row, [])
        if where not in places[row]:
            places[row].append(where)
    n_loops = len(registry("loop").names())
    lines = []
    for row, wheres in places.items():
        where = "every loop" if len(wheres) == n_loops and all(w.startswith("loop: ") and "," not in w for w in wheres) \
            else "; ".join(wheres)
        lines.append(f"{row.path}  ({where})")
        lines.append(f"  type: {row.type}; default: {row.default}" + (f"; unit: {row.unit}" if row.unit else "")
                     + (f"; bounds: {row.bounds}" if row.bounds else ""))
        if row.description:
            lines.append(f"  {row.description}")
    return "\n".join(lines)
