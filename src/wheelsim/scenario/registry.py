"""Component registries: one per kind of component, names from YAML to builders (principle 6).

A registry entry pairs a pydantic model of the component's parameters with a builder. Unknown
names raise :class:`~wheelsim.errors.ConfigError` with a "did you mean" hint; nothing falls back
silently.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from ..errors import ConfigError

__all__ = ["Registry", "Entry", "REGISTRIES", "registry", "did_you_mean"]


def did_you_mean(word: str, choices) -> str:
    """' (did you mean 'x'?)' for the closest choice, or '' when none is close."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


@dataclass(frozen=True)
class Entry:
    """A registered component: its name, parameter model, builder and one-line summary."""

    name: str
    params: type[BaseModel]
    build: Callable[..., Any]
    summary: str


class Registry:
    """Names of one kind of component (robot, sensor, path, ...) mapped to their entries."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry] = {}

    def register(self, name: str, params: type[BaseModel]):
        """Decorator: ``@ROBOTS.register("differential_drive", DiffDriveConfig)`` on the builder."""

        def decorate(build: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._entries:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            summary = (build.__doc__ or "").strip().splitlines()[0] if build.__doc__ else ""
            self._entries[name] = Entry(name, params, build, summary)
            return build

        return decorate

    def get(self, name: str, *, file: str | None = None, key_path=(), line: int | None = None) -> Entry:
        """The entry for ``name``, or a ConfigError naming the key and the known names."""
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(sorted(self._entries))
            raise ConfigError(
                f"unknown {self.kind} {name!r}{did_you_mean(name, self._entries)}; known: {known}",
                file=file,
                key_path=key_path,
                line=line,
            ) from None

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        return [self._entries[n] for n in self.names()]


REGISTRIES: dict[str, Registry] = {
    kind: Registry(kind)
    for kind in ("loop", "robot", "sensor", "speed_controller", "trajectory_controller", "path")
}


def registry(kind: str) -> Registry:
    """The registry of one kind of component."""
    return REGISTRIES[kind]
