"""YAML loading that remembers where each key stands, for error messages with line numbers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError

__all__ = ["load_yaml", "LineMap", "parse_override", "apply_override"]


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


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys instead of silently keeping the last."""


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
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml(path: str | Path) -> tuple[dict[str, Any], LineMap]:
    """Read a YAML mapping and the line of every key; errors become ConfigError."""
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read the file: {exc.strerror or exc}", file=file) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        loader = _UniqueKeyLoader(text)
        loader._wheelsim_file = file
        try:
            data = loader.get_single_data()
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
    try:
        parsed = yaml.safe_load(value) if value.strip() else None
    except yaml.YAMLError:
        raise ConfigError(f"--set value {value!r} is not valid YAML", file="--set", key_path=parts) from None
    return parts, parsed


def apply_override(data: dict[str, Any], parts: tuple[str, ...], value: Any) -> None:
    """Set ``data[p0][p1]...`` to value, creating intermediate mappings."""
    node = data
    for i, part in enumerate(parts[:-1]):
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(
                f"cannot set a key inside {'.'.join(parts[: i + 1])!r}: it is not a mapping",
                file="--set",
                key_path=parts[: i + 1],
            )
        node = nxt
    node[parts[-1]] = value
