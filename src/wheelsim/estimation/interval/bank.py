"""Design 4: a bank of per-state-optimal guaranteed observers, intersected and fed back at every sample.

Construction. For every state i, the transformation observer of design 2 whose gain
minimises the steady-state width of state i is found by a search (Nelder-Mead over L from design
2's gain; the width of a candidate is the closed form of :func:`quick_widths`, real distinct poles
no faster than half the sampling rate); where a cooperative gain exists, the gain of least steady-state
width (the LP of :func:`.gains.min_width_gain`) joins as well, and so do the designer's own
poles (design 2's). The bank runs all of them (:mod:`._core`) and at each sample

1. intersects their x boxes with each other and with the boxes the measurements give directly
   (x_j ∈ (y_i - [v̲_i, v̄_i]) / c for an output row c e_j), and at the first sample with x(0)'s box;
2. feeds the intersection back into every member: z ∈ [z̲, z̄] ∩ box_image(P T, x̲, x̄).

Containment argument. Suppose every member's z box holds its z = P T x at sample k. Then each
member's x box holds x_k (it is the image box of a box holding z plus the box of N v), the
measurement boxes hold x_k because |v| is within its box, so the intersection holds x_k. The image
under P T of a box holding x_k holds z_k = P T x_k, so the fed-back z boxes still hold z_k. Each
member's propagation to k + 1 is its own guaranteed recursion (box images of boxes holding the
true z_k, w_k, v_k), so the z boxes hold z_{k+1}: by induction, lower ≤ x ≤ upper at every sample.
The intersection is never wider than any member on any state, so it is at most design 2's width
(design 2 is a member) and at most the best member's width for each state; the feedback makes it
smaller still, because a member whose x box is wide on one state is reset on the others.
"""

from __future__ import annotations

import numpy as np

from ._core import (
    DesignError,
    IntervalObserver,
    diagonal_form,
    make_problem,
)
from .gains import min_width_gain
from .transformation import placed_gain, transformation_observer

__all__ = ["bank_observer", "optimal_gain", "quick_widths"]


def quick_widths(A, C, D, L, dw, dv, time: str, dt: float, top: float = np.inf) -> np.ndarray:
    """Steady-state width per state of the sampled transformation observer with gain L (closed form).

    With R = diag(r) = P (A - L C) P⁻¹ (real, distinct r, :func:`._core.diagonal_form`), the sampled
    member (:mod:`._core`) has R_d = diag(e^{r T}), Q_d = diag((e^{r T} - 1)/r) P L and a disturbance
    drive ≈ |P D| Δw T, so the width is |S| (I - R_d)⁻¹ (|P D| Δw T + |Q_d| Δv) (P_d = P to first
    order in T); in discrete time |S| (I - |R|)⁻¹ (|P D| Δw + |P L| Δv). inf when the design fails
    or a pole is faster than ``top``.
    """
    try:
        R, P = diagonal_form(A - L @ C, "bank")
    except (DesignError, np.linalg.LinAlgError):
        return np.full(A.shape[0], np.inf)
    r = np.diag(R)
    if time == "continuous" and (np.max(r) >= 0 or np.min(r) < -top):
        return np.full(A.shape[0], np.inf)
    if time == "discrete" and np.max(np.abs(r)) >= 1:
        return np.full(A.shape[0], np.inf)
    Q = P @ L
    S = np.linalg.inv(P)
    if time == "continuous":
        drive = np.abs(P @ D) @ dw * dt + (np.abs(Q) * (np.expm1(r * dt) / r)[:, None]) @ dv
        wz = drive / -np.expm1(r * dt)
    else:
        wz = (np.abs(P @ D) @ dw + np.abs(Q) @ dv) / (1.0 - np.abs(r))
    return np.abs(S) @ wz


#: Largest pole magnitude the search may use, times 1/T (continuous time): a sampled observer
#: gains nothing from poles far beyond the sampling rate.
_MAX_RATE = 0.5


def optimal_gain(A, C, D, dw, dv, state: int, L0, time: str, dt: float, iterations: int = 300) -> np.ndarray:
    """The gain minimising :func:`quick_widths` of ``state``, by Nelder-Mead over L from L0 (design 2's).

    ``iterations`` per entry of L bounds the search (the guarantee does not depend on it).
    """
    top = _MAX_RATE / dt
    shape = L0.shape

    def cost(theta):
        w = quick_widths(A, C, D, theta.reshape(shape), dw, dv, time, dt, top)[state]
        return w if np.isfinite(w) else 1e300

    from scipy.optimize import minimize  # here for speed: scipy.optimize takes ~0.2-0.4 s and validating imports this module (issue 12)
    res = minimize(cost, L0.ravel(), method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-12, "maxiter": iterations * L0.size, "adaptive": True})
    return res.x.reshape(shape) if res.fun < cost(L0.ravel()) else L0


def bank_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt: float, time: str = "continuous", poles=None,
                  extra_poles=(), extra_gains=(), search_iterations: int = 300, **block) -> IntervalObserver:
    """Build design 4: ``poles`` (design 2's) start the search and join the bank; ``extra_poles`` and
    ``extra_gains`` (e.g. design 1's L, when design 2 reuses it) join it too.

    ``search_iterations`` (per gain entry) bounds the Nelder-Mead search of :func:`optimal_gain`.
    """
    system, bounds = make_problem(A, B, C, D, w_bounds, v_bounds, x0_box, dt, time)
    if poles is None:
        raise DesignError("bank observer: give starting poles (design 2's)")
    dw = bounds.w_hi - bounds.w_lo
    dv = bounds.v_hi - bounds.v_lo
    A0, C0, D0 = system.A, system.C, system.D
    gains = [placed_gain(A0, C0, ps) for ps in [poles, *extra_poles]]
    gains += [np.atleast_2d(np.asarray(g, float)) for g in extra_gains]
    gains += [optimal_gain(A0, C0, D0, dw, dv, i, gains[0], time, dt, search_iterations) for i in range(system.n)]
    L = min_width_gain(A0, C0, dv, np.abs(D0) @ dw, time=time)
    gains += [] if L is None else [L]
    members = []
    for L in gains:  # each as design 2 builds it (design 1's route when A - L C is already cooperative)
        try:
            members.append(transformation_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt, time, gain=L).members[0])
        except DesignError:
            continue
    if not members:
        raise DesignError("bank observer: no member could be built")
    return IntervalObserver(system, bounds, members, feedback=True, design="bank", **block)
