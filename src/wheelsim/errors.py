"""Exceptions that are part of wheelsim's interface (DESIGN.md principle 7).

Each error carries the facts a user needs to fix the problem, and ``str(err)`` is one or two
readable lines, which is what the command line prints.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

__all__ = ["WheelsimError", "ConfigError", "ModelError", "SimulationDiverged", "PluginError", "ResourceError",
           "format_key_path"]


class WheelsimError(Exception):
    """Base class of every error wheelsim raises on purpose."""


def format_key_path(path: Sequence[str | int]) -> str:
    """Render a key path such as ``("cases", "line", 0)`` as ``cases.line[0]``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<top level>"


class ConfigError(WheelsimError):
    """A scenario file (or a ``--set`` override) is not what the schema expects.

    Parameters
    ----------
    message
        What was expected, in words.
    file
        The YAML file, or ``None`` for a config built in Python.
    key_path
        The path of the offending key, e.g. ``("robot", "mass")``.
    line
        1-based line in ``file`` where the key (or its nearest parent) stands.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        key_path: Sequence[str | int] = (),
        line: int | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.key_path = tuple(key_path)
        self.line = line
        super().__init__(str(self))

    def __reduce__(self):
        # keyword-only fields: the default reduction (cls(*args)) would lose them across processes
        return partial(type(self), self.message, file=self.file, key_path=self.key_path, line=self.line), ()

    @property
    def key(self) -> str:
        """The key path as one dotted string."""
        return format_key_path(self.key_path)

    def __str__(self) -> str:
        where = self.file or "<config>"
        if self.line is not None:
            where += f":{self.line}"
        if not self.key_path:  # an error about the whole file or a command-line option
            return f"{where}: {self.message}"
        return f"{where}: {self.key}: {self.message}"


class PluginError(WheelsimError):
    """A package declared as a ``wheelsim.components`` entry point failed to import.

    The message names the entry point and the import's own error, which is chained as the cause.
    """


class ResourceError(WheelsimError, MemoryError):
    """Work that cannot fit in the machine's memory, refused before it is allocated.

    Attributes
    ----------
    needed, available
        Bytes the work would hold, and bytes the machine had free.
    """

    def __init__(self, message: str, needed: int = 0, available: int = 0) -> None:
        self.needed = needed
        self.available = available
        super().__init__(message)

    def __reduce__(self):
        return type(self), (str(self), self.needed, self.available)


class ModelError(WheelsimError, ValueError):
    """Physically meaningless model parameters (negative mass, singular geometry, ...)."""


class SimulationDiverged(WheelsimError):
    """The plant state became non-finite or left its configured bound.

    Attributes
    ----------
    time
        Simulation time [s] of the first step at which the state was bad.
    batch_index
        Which run of the batch diverged first.
    variable
        Name of the offending state variable.
    value
        Its value at that step.
    context
        Where it ran, when that is not the plain run (e.g. a sweep point); empty otherwise.
    """

    def __init__(self, time: float, batch_index: int, variable: str, value: float, bound: float,
                 context: str = "") -> None:
        self.time = time
        self.batch_index = batch_index
        self.variable = variable
        self.value = value
        self.bound = bound
        self.context = context
        super().__init__(str(self))

    def __reduce__(self):
        return type(self), (self.time, self.batch_index, self.variable, self.value, self.bound, self.context)

    def __str__(self) -> str:
        return (
            (f"{self.context}: " if self.context else "")
            + f"simulation diverged at t = {self.time:.6g} s in run {self.batch_index}: "
            f"state '{self.variable}' = {self.value:.6g} (bound {self.bound:.6g})"
        )
