"""No numba disk cache in wheelsim can go stale after an edit.

numba checks a cached function against its own source file only. A cached function that calls a
numba function of ANOTHER module would keep the old callee after that module is edited. Block and
plant kernels (``inline="always"``) are exempt: they are only compiled inlined into generated
modules (wheelsim.sim.codegen), whose names hash the source of every kernel they inline.
This test walks every module and enforces the rule for everything else, cfuncs included.
"""

from __future__ import annotations

import importlib
import pkgutil

from numba.core.registry import CPUDispatcher

import wheelsim
from wheelsim.sim.codegen import _code_names


def _cached_functions():
    for info in pkgutil.walk_packages(wheelsim.__path__, "wheelsim."):
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                if type(obj._cache).__name__ == "NullCache" or obj.targetoptions.get("inline") == "always":
                    continue
                yield f"{mod.__name__}.{name}", obj.py_func
            elif type(obj).__name__ == "CFunc" and getattr(obj, "_pyfunc", None) is not None:
                if obj._pyfunc.__module__ == mod.__name__:
                    yield f"{mod.__name__}.{name} (cfunc)", obj._pyfunc


def test_cached_functions_call_numba_code_of_their_own_module_only():
    offenders = []
    seen = 0
    for label, py in _cached_functions():
        seen += 1
        for n in _code_names(py.__code__):
            callee = py.__globals__.get(n)
            if isinstance(callee, CPUDispatcher) and callee.py_func.__module__ != py.__module__:
                offenders.append(f"{label} calls {callee.py_func.__module__}.{callee.py_func.__name__}")
    assert seen > 10  # the walk found the library's kernels
    assert offenders == []
