"""Component registries: one per kind of component, names from YAML to builders (principle 6).

A registry entry pairs a pydantic model of the component's parameters with a builder. Unknown
names raise :class:`~wheelsim.errors.ConfigError` with a "did you mean" hint; nothing falls back
silently.

Registries are filled by the packages that define the components, never by this one: each such
package registers its own (``@registry("loop").register("motor_identification", Config)``) and
is declared as an entry point of the group :data:`PLUGIN_GROUP` in its ``pyproject.toml``::

    [project.entry-points."wheelsim.components"]
    experiments = "wheelsim.experiments"

The first lookup or listing of any registry imports every package so declared, once. A package
that fails to import raises :class:`~wheelsim.errors.PluginError` naming its entry point.
"""

from __future__ import annotations

import difflib
import threading
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from pydantic import BaseModel

from ..errors import ConfigError, PluginError

__all__ = ["Registry", "Entry", "REGISTRIES", "PLUGIN_GROUP", "registry", "load_plugins", "did_you_mean"]

#: Entry-point group of the packages that register components (``name = "importable.module"``).
PLUGIN_GROUP = "wheelsim.components"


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
        load_plugins()
        if not isinstance(name, str):
            raise ConfigError(f"expected the name of a {self.kind} (text), got {name!r}; known: "
                              f"{', '.join(sorted(self._entries))}", file=file, key_path=key_path, line=line)
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(sorted(self._entries))
            hint = "" if _plugins.names else (
                f" (no package declares the {PLUGIN_GROUP!r} entry points: reinstall wheelsim, e.g. `pip install -e .`)")
            raise ConfigError(
                f"unknown {self.kind} {name!r}{did_you_mean(name, self._entries)}; known: {known}{hint}",
                file=file,
                key_path=key_path,
                line=line,
            ) from None

    def names(self) -> list[str]:
        """The registered names, sorted (plugins loaded first)."""
        load_plugins()
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        """The registered entries, sorted by name (plugins loaded first)."""
        return [self._entries[n] for n in self.names()]


class _Plugins:
    """The packages of :data:`PLUGIN_GROUP`: imported once, by the first registry lookup."""

    def __init__(self) -> None:
        self.loaded = False
        self.names: list[str] = []  # entry-point names, once loaded
        self.failure: tuple[str, BaseException] | None = None  # (message, cause) of a failed import
        self._loading = False
        self._lock = threading.RLock()  # a second thread waits until every package is registered

    def load(self) -> None:
        if self.loaded:
            return
        with self._lock:
            if self.loaded or self._loading:  # done, or a plugin being imported looks a name up
                return
            if self.failure is not None:  # the same error every time, not a half-filled registry
                raise PluginError(self.failure[0]) from self.failure[1]
            self._loading = True
            try:
                names = []
                for ep in entry_points(group=PLUGIN_GROUP):
                    try:
                        ep.load()
                    except Exception as exc:
                        message = (f"the {PLUGIN_GROUP!r} entry point {ep.name!r} ({ep.value}) failed to import: "
                                   f"{type(exc).__name__}: {exc}")
                        self.failure = (message, exc)
                        raise PluginError(message) from exc
                    names.append(ep.name)
                self.names = names
                self.loaded = True
            finally:
                self._loading = False


_plugins = _Plugins()


def load_plugins() -> None:
    """Import every package declared under :data:`PLUGIN_GROUP`, once (later calls return at once).

    Raises
    ------
    PluginError
        A declared package failed to import (again on every call, until it imports).
    """
    _plugins.load()


REGISTRIES: dict[str, Registry] = {
    kind: Registry(kind)
    for kind in ("loop", "robot", "sensor", "speed_controller", "trajectory_controller", "path", "plant", "block")
}


def registry(kind: str) -> Registry:
    """The registry of one kind of component."""
    return REGISTRIES[kind]
