"""The one compiled-function signature every plant derivative shares.

A plant's right-hand side is a numba ``cfunc`` ``deriv(t, x, u, p, out)`` acting on ONE run: time
``t``, state ``x`` (n,), held input ``u`` (m,), parameter vector ``p`` (P,), writing dx/dt into
``out`` (n,). The engine's integrator (:mod:`wheelsim.sim.integrators`) takes it as a first-class
function, so one compiled integrator serves every plant and numba can cache it on disk.
"""

from numba import types

__all__ = ["DERIV_SIGNATURE"]

_vec = types.float64[::1]
DERIV_SIGNATURE = types.void(types.float64, _vec, _vec, _vec, _vec)
