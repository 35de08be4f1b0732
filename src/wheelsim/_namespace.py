"""Curated public namespaces whose names are imported on first use (PEP 562).

A subpackage's ``__init__`` lists the names users import from it, module by module::

    __all__, __getattr__, __dir__ = lazy_exports(globals(), {"eso": ("ExtendedStateObserver",)})

``from wheelsim.estimation import ExtendedStateObserver`` then imports ``wheelsim.estimation.eso``
at that moment, not when the package is imported, so ``import wheelsim.models.motor`` (or
``wheelsim validate``) does not pay for every model and its compiled kernels. Each name has one
definition, in its module; the package namespace is the curated way to reach it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    namespace: dict[str, Any], exports: Mapping[str, Sequence[str]]
) -> tuple[list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """``(__all__, __getattr__, __dir__)`` for a package exporting ``exports``' names lazily.

    Parameters
    ----------
    namespace
        The package's ``globals()``; a name is cached there after its first import.
    exports
        Submodule name (relative, e.g. ``"eso"`` or ``"interval"``) -> the names it provides.

    Raises
    ------
    ValueError
        When two submodules export the same name (a curated namespace has one meaning per name).
    """
    package = namespace["__name__"]
    where: dict[str, str] = {}
    for module, names in exports.items():
        for name in names:
            if name in where:
                raise ValueError(f"{package}: {name!r} is exported by both .{where[name]} and .{module}")
            where[name] = module

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return sorted(where), __getattr__, __dir__
