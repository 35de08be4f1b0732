"""Design 1: the cooperative interval observer (Gouzé, Rapaport & Hadj-Sadok 2000).

    x̄' = A x̄ + B u + L (y - C x̄) + D⁺w̄ - D⁻w̲ + L⁻v̄ - L⁺v̲          (and the mirror for x̲)

(REFERENCES.md, seed 002), valid when A - L C is Metzler and Hurwitz: the errors x̄ - x and
x - x̲ then obey a positive linear system with nonnegative inputs and stay nonnegative. The gain
comes from the linear program of :mod:`.gains`, with a :class:`DesignError` naming the obstacle
when none exists (as on seed 002's robot, whose disturbance state is unmeasured with A_33 = 0).

Sampled with the measurement held between samples, the observer is the exact sampled image of
this error system (:mod:`._core`): R_d = e^{(A - L C) T} ≥ 0, Q_d = ∫_0^T e^{(A - LC)s} ds L, and P
from P A_d - R_d P = Q_d C (P → I as T → 0); in discrete time R = A - L C ≥ 0 Schur, P = I.
"""

from __future__ import annotations

import numpy as np

from ._core import DesignError, IntervalObserver, make_problem, member_from_sylvester
from .gains import cooperative_gain, is_metzler

__all__ = ["cooperative_observer"]


def cooperative_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt: float, time: str = "continuous",
                         gain=None, **block) -> IntervalObserver:
    """Build design 1. ``gain`` (n, p) skips the LP (it must make A - L C cooperative).

    Parameters
    ----------
    A, B, C, D
        System matrices (continuous, or discrete when ``time="discrete"``).
    w_bounds, v_bounds
        Disturbance and noise boxes: b (|.| ≤ b), [lo, hi] or [[lo...], [hi...]].
    x0_box
        [[x0_lo...], [x0_hi...]].
    dt
        Sample period [s].
    block
        Keyword arguments of :class:`IntervalObserver` (signal names, block name).
    """
    system, bounds = make_problem(A, B, C, D, w_bounds, v_bounds, x0_box, dt, time)
    L = cooperative_gain(system.A, system.C, time) if gain is None else np.atleast_2d(np.asarray(gain, float))
    M = system.A - L @ system.C
    if gain is not None and not (is_metzler(M) and (time == "continuous" or np.all(M >= 0))):
        raise DesignError("cooperative observer: the given gain does not make A - L C cooperative")
    if time == "discrete":
        member = member_from_sylvester(system, M, L, P=np.eye(system.n), what="cooperative observer")
    else:
        try:
            member = member_from_sylvester(system, M, L, what="cooperative observer")
        except DesignError:
            # eig(A - L C) meets eig(A), so the sampled Sylvester equation is singular: design the
            # sampled observer directly, A_d - L_d C nonnegative and Schur (the LP in discrete time)
            Ld = cooperative_gain(system.Ad, system.C, "discrete")
            member = member_from_sylvester(system, system.Ad - Ld @ system.C, Ld, P=np.eye(system.n), sampled=True,
                                           what="cooperative observer (sampled design)")
    obs = IntervalObserver(system, bounds, [member], design="cooperative", **block)
    obs.design_gain = L
    return obs
