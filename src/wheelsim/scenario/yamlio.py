"""YAML loading that remembers where each key stands, for error messages with line numbers."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError

__all__ = ["load_yaml", "LineMap", "parse_override", "apply_override", "EXPONENT_FLOAT"]


class LineMap:
    """Key path (tuple of str/int) -> 1-based line of that key in the file."""

    def __init__(self, lines: dict[tuple, int] | None = None) -> None:
        self.lines = lines or {}

    def line(self, path) -> int | None:
        """Line of ``path`` or of its nearest ancestor that is in the file."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return self.lines.get((), None)


def _walk(node: yaml.Node, path: tuple, lines: dict) -> None:
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = key_node.value
            lines[path + (key,)] = key_node.start_mark.line + 1
            _walk(value_node, path + (key,), lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[path + (i,)] = item.start_mark.line + 1
            _walk(item, path + (i,), lines)


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser when PyYAML has it
    """SafeLoader that reads ``1e6`` and ``1.0e-3`` as numbers, as YAML 1.2 (and every reader) does.

    PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent (``1.0e+3``), so
    ``1e6`` or ``1.0e3`` would silently be text; the schema never turns text into numbers.
    """


#: a float in exponent form that YAML 1.1 (PyYAML) reads as text: 1e6, 1.0e3, -2E-3
EXPONENT_FLOAT = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", EXPONENT_FLOAT, list("-+.0123456789"))


class _UniqueKeyLoader(_Loader):
    """The loader that refuses duplicate keys instead of silently keeping the last."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ConfigError(
                f"key {key!r} appears twice (first on line {seen[key]})",
                file=getattr(loader, "_wheelsim_file", None),
                key_path=(str(key),),
                line=key_node.start_mark.line + 1,
            )
        seen[key] = key_node.start_mark.line + 1
    return _Loader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml(path: str | Path) -> tuple[dict[str, Any], LineMap]:
    """Read a YAML mapping and the line of every key; errors become ConfigError."""
    path = Path(path)
    file = str(path)
    if path.is_dir():
        raise ConfigError("is a folder, not a YAML file", file=file)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read the file: {exc.strerror or exc}", file=file) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not a text (UTF-8) file: byte {exc.start} is 0x{exc.object[exc.start]:02x}; "
                          "a scenario is a YAML text file", file=file) from None
    if "\x00" in text:
        raise ConfigError("not a text file (it holds NUL bytes); a scenario is a YAML text file", file=file)
    try:
        loader = _UniqueKeyLoader(text)
        loader._wheelsim_file = file
        try:
            node = loader.get_single_node()  # one parse: the nodes give the lines, then the data
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"not valid YAML: {problem}", file=file, line=line) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("the file must hold a mapping of keys (name:, sim:, robot:, ...)", file=file, line=1)
    lines: dict[tuple, int] = {}
    if node is not None:
        _walk(node, (), lines)
    return data, LineMap(lines)


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """Split ``key.path=value`` (value parsed as YAML) from ``--set``."""
    if "=" not in text:
        raise ConfigError(f"--set expects key.path=value, got {text!r}", file="--set")
    key, _, value = text.partition("=")
    parts = tuple(p for p in key.strip().split("."))
    if not all(parts):
        raise ConfigError(f"--set key {key!r} has an empty part", file="--set")
    if not value.strip():
        raise ConfigError(f"--set {key.strip()}= has no value; give one (null for none), or leave the key out "
                          "for its default", file="--set", key_path=parts)
    try:
        parsed = yaml.load(value, Loader=_Loader)
    except yaml.YAMLError:
        raise ConfigError(f"--set value {value!r} is not valid YAML", file="--set", key_path=parts) from None
    return parts, parsed


def apply_override(data: dict[str, Any], parts: tuple[str, ...], value: Any, source: str = "--set") -> None:
    """Set ``data[p0][p1]...`` to value, creating intermediate mappings; a numeric part indexes a list.

    ``blocks.2.kp`` sets the ``kp`` of the third entry of ``blocks`` (a ``closed_loop`` file, a
    tuned.yaml of one). ``source`` names where the override came from in errors.
    """
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not (part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node)):
                where = ".".join(parts[:i])
                raise ConfigError(f"{where} is a list of {len(node)}: {part!r} is not an index of it", file=source,
                                  key_path=parts[: i + 1])
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        else:
            raise ConfigError(f"cannot set a key inside {'.'.join(parts[:i])!r}: it is not a mapping or a list",
                              file=source, key_path=parts[:i])
