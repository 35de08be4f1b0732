"""Generated numba modules: where they are written, how they are named, how they are loaded.

The loop compiler (:mod:`wheelsim.sim.compiler`) and the batched steppers of kernel blocks
(:mod:`wheelsim.sim.kernel_block`) write Python source that calls block and plant kernels, and
compile it with ``numba.njit(cache=True)``. numba's disk cache reloads a function only from a
module it can import by name and whose source file has not changed, so each generated source is
written once to ``<cache dir>/wheelsim_<kind>_<key>.py`` and imported by that name, with the cache
dir on ``sys.path``.

The key is a hash of the generated source and of the source of every kernel it inlines, with
the kernels they call in turn, the intrinsics they use (:mod:`wheelsim.sim.views`) and the
module-level constants they read (numba freezes those at compile time). Parameter values are never part of it: they are arguments. So a second process
or a changed gain reuses the compiled module, a changed wiring compiles a new one once, and an
edited kernel changes the key: a stale fused loop can never be loaded.

The cache dir is ``$WHEELSIM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/wheelsim`` (default
``~/.cache/wheelsim``), in a sub-folder per numba version.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import sys
import tempfile
import types
from pathlib import Path

import numba
from numba.core.extending import _Intrinsic
from numba.core.registry import CPUDispatcher

__all__ = ["cache_dir", "kernel_fingerprint", "load_generated", "qualified_name", "unbound"]

_SIMPLE = (int, float, bool, str, complex, type(None))


def cache_dir() -> Path:
    """The folder generated modules are written to (created on first use)."""
    root = os.environ.get("WHEELSIM_CACHE_DIR")
    if root:
        base = Path(root)
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wheelsim"
    folder = base / f"generated-numba-{numba.__version__}"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def unbound(func):
    """The numba function itself: a dispatcher stored as a class attribute and read from an
    instance comes back as a bound method."""
    return func.__func__ if isinstance(func, types.MethodType) else func


def qualified_name(func) -> tuple[str, str]:
    """(module, name) of a module-level numba function, checked to be importable as such.
    """
    func = unbound(func)
    py = getattr(func, "py_func", None)
    if py is None or not isinstance(func, CPUDispatcher):
        raise TypeError(f"{func!r} is not a numba @njit function")
    module, name = py.__module__, py.__name__
    if getattr(importlib.import_module(module), name, None) is not func:
        raise TypeError(f"kernel {module}.{name} must be a module-level @njit function reachable by that name")
    return module, name


def _code_names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def kernel_fingerprint(*funcs) -> str:
    """Hash of the source of ``funcs`` (numba functions or intrinsics), every numba function they call,
    and the constants they read."""
    digest = hashlib.sha256()
    seen: set[int] = set()
    stack = list(funcs)
    while stack:
        func = stack.pop()
        if id(func) in seen:
            continue
        seen.add(id(func))
        if isinstance(func, _Intrinsic):  # one the generated source itself calls (sim.views)
            digest.update(f"{func._name}:".encode() + inspect.getsource(func._defn).encode())
            continue
        py = func.py_func
        digest.update(f"{py.__module__}.{py.__qualname__}\n".encode())
        digest.update(inspect.getsource(py).encode())
        glb = py.__globals__
        for name in sorted(_code_names(py.__code__)):
            if name not in glb:
                continue
            value = glb[name]
            if isinstance(value, CPUDispatcher):
                stack.append(value)
            elif isinstance(value, _Intrinsic):  # e.g. sim.views: its code generator is compiled in too
                digest.update(f"{name}:".encode() + inspect.getsource(value._defn).encode())
            elif isinstance(value, types.ModuleType):
                continue
            elif isinstance(value, _SIMPLE) or (isinstance(value, tuple) and all(isinstance(v, _SIMPLE) for v in value)):
                digest.update(f"{name}={value!r}\n".encode())
            elif hasattr(value, "dtype") and hasattr(value, "tobytes"):  # a global array numba freezes
                digest.update(name.encode() + value.tobytes())
    return digest.hexdigest()


def load_generated(kind: str, source: str, kernels=()) -> types.ModuleType:
    """Write ``source`` (once) as ``wheelsim_<kind>_<key>`` in :func:`cache_dir` and import it.

    ``kernels`` are the numba functions the source calls; their fingerprint is part of the key.
    """
    key = hashlib.sha256((source + kernel_fingerprint(*kernels) + sys.version).encode()).hexdigest()[:20]
    name = f"wheelsim_{kind}_{key}"
    if name in sys.modules:
        return sys.modules[name]
    folder = cache_dir()
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(source)
        os.replace(tmp, path)
    if str(folder) not in sys.path:
        sys.path.append(str(folder))
    importlib.invalidate_caches()
    return importlib.import_module(name)
