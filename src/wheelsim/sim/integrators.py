"""Fixed-step integrators for batched plant states, compiled with numba.

A plant's right-hand side is a numba ``cfunc`` with the signature
:data:`~wheelsim.models.signature.DERIV_SIGNATURE` (defined there),
``deriv(t, x, u, p, out)``, acting on ONE run: state ``x`` (n,), held input ``u`` (m,), parameter
vector ``p`` (P,), writing dx/dt into ``out``. Passing it as a first-class function keeps one
compiled integrator for every plant, and lets numba cache it on disk across processes.

:func:`integrate_span` advances every run of a batch through many steps in one call, with the
input held (zero-order hold), so the engine pays Python overhead once per control event rather
than once per step.

The classical Runge-Kutta scheme (Hairer, Norsett & Wanner, *Solving ODEs I*, sec. II.1):

    k1 = f(t, x),  k2 = f(t + h/2, x + h k1/2),  k3 = f(t + h/2, x + h k2/2),  k4 = f(t + h, x + h k3),
    x(t + h) = x + h (k1 + 2 k2 + 2 k3 + k4) / 6,

has global error O(h^4); explicit Euler, x(t + h) = x + h f(t, x), has O(h).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["METHODS", "integrate_span"]

#: Integrator names accepted by the engine, mapped to the code :func:`integrate_span` takes.
METHODS = {"euler": 0, "rk4": 1}


@njit(cache=True)
def integrate_span(deriv, method, x, u, p, k0, n_steps, dt, bound, record, record_every, fail_step):
    """Advance ``x`` (B, n) in place from step ``k0`` through ``n_steps`` steps of ``dt``.

    Parameters
    ----------
    deriv : cfunc with :data:`~wheelsim.models.signature.DERIV_SIGNATURE`
    method : int
        0 explicit Euler, 1 classical RK4 (see :data:`METHODS`).
    x : (B, n) float64, C-contiguous
        States at step ``k0``; overwritten with the states at step ``k0 + n_steps``.
    u : (B, m) float64
        Input held over the whole span.
    p : (B, P) float64
        Parameter vector of each run.
    bound : (n,) float64
        A state with ``abs(x_i) > bound_i`` (or non-finite) counts as diverged.
    record : (B, R, n) float64
        The state after global step ``k`` is written to ``record[:, k // record_every]`` whenever
        ``k % record_every == 0``.
    fail_step : (B,) int64
        Set to the first global step at which a run diverged; runs that stay finite keep -1.
        A diverged run stops advancing.
    """
    n_batch, n = x.shape
    work = np.empty((5, n))
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    for b in range(n_batch):
        if fail_step[b] >= 0:
            continue
        xb = x[b]
        ub = u[b]
        pb = p[b]
        for s in range(n_steps):
            k = k0 + s
            t = k * dt
            if method == 0:
                deriv(t, xb, ub, pb, k1)
                for i in range(n):
                    xb[i] += dt * k1[i]
            else:
                deriv(t, xb, ub, pb, k1)
                for i in range(n):
                    tmp[i] = xb[i] + 0.5 * dt * k1[i]
                deriv(t + 0.5 * dt, tmp, ub, pb, k2)
                for i in range(n):
                    tmp[i] = xb[i] + 0.5 * dt * k2[i]
                deriv(t + 0.5 * dt, tmp, ub, pb, k3)
                for i in range(n):
                    tmp[i] = xb[i] + dt * k3[i]
                deriv(t + dt, tmp, ub, pb, k4)
                for i in range(n):
                    xb[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            bad = False
            for i in range(n):
                if not np.isfinite(xb[i]) or abs(xb[i]) > bound[i]:
                    bad = True
            if bad:
                fail_step[b] = k + 1
                break
            if (k + 1) % record_every == 0:
                r = (k + 1) // record_every
                for i in range(n):
                    record[b, r, i] = xb[i]
    return fail_step
