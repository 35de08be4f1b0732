"""The one compiled-function signature every plant derivative shares, and its lazy construction.

A plant's right-hand side is a numba ``cfunc`` ``deriv(t, x, u, p, out)`` acting on ONE run: time
``t``, state ``x`` (n,), held input ``u`` (m,), parameter vector ``p`` (P,), writing dx/dt into
``out`` (n,). The engine's integrator (:mod:`wheelsim.sim.integrators`) takes it as a first-class
function, so one compiled integrator serves every plant and numba can cache it on disk.

The cfuncs are built on first use (:class:`LazyDeriv`), not when their module is imported: loading
one from numba's cache starts numba's compiler machinery (a few hundred ms), which ``wheelsim
validate`` and a fused run never need.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from numba import cfunc, types

__all__ = ["DERIV_SIGNATURE", "LazyDeriv", "deriv_getattr"]

_vec = types.float64[::1]
DERIV_SIGNATURE = types.void(types.float64, _vec, _vec, _vec, _vec)


class LazyDeriv:
    """A plant derivative whose ``cfunc`` (:data:`DERIV_SIGNATURE`, disk-cached) is built on first use.

    As a class attribute (``deriv = LazyDeriv(py_func)``) it is a descriptor: ``plant.deriv`` and
    ``Plant.deriv`` are the compiled cfunc itself, the same object every time.

    Parameters
    ----------
    py_func
        A module-level function ``(t, x, u, p, out) -> None`` (numba caches by its module and name).
    """

    def __init__(self, py_func: Callable[..., None]) -> None:
        self.py_func = py_func
        self._compiled: Any = None
        self._lock = threading.Lock()

    def compiled(self) -> Any:
        """The numba cfunc, built (or loaded from numba's cache) the first time."""
        if self._compiled is None:
            with self._lock:
                if self._compiled is None:
                    self._compiled = cfunc(DERIV_SIGNATURE, cache=True)(self.py_func)
        return self._compiled

    def __get__(self, obj: object, owner: type | None = None) -> Any:
        return self.compiled()


def deriv_getattr(module: str, **derivs: LazyDeriv) -> Callable[[str], Any]:
    """A module ``__getattr__`` (PEP 562) giving the compiled cfunc of each :class:`LazyDeriv` by its
    public name, so ``from wheelsim.models.motor import motor_deriv`` builds it on that import."""

    def __getattr__(name: str) -> Any:
        if name in derivs:
            return derivs[name].compiled()
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
