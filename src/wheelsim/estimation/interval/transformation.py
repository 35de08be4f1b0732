"""Design 2: interval observer by coordinate transformation (Raïssi, Efimov & Zolghadri 2012; Mazenc & Bernard 2011).

The recipe of its authors: choose L with A - L C Hurwitz (the cooperative gain of design 1 when
one exists, otherwise poles placed by :func:`scipy.signal.place_poles`); take a Metzler Hurwitz R
with the spectrum of A - L C (diagonal, for real distinct poles; A - L C itself, with P = I, when
it is already cooperative, so that design 2 with design 1's gain is design 1); solve the Sylvester equation P A - R P = Q C (Mazenc & Bernard's form, here with
Q = P₀ L from the eigenvectors of A - L C, so that L = P⁻¹ Q is the chosen gain) by
:func:`scipy.linalg.solve_sylvester`; run the cooperative observer on z = P x,

    z̄' = R z̄ + P B u + Q y + (P D)⁺w̄ - (P D)⁻w̲ + Q⁻v̄ - Q⁺v̲,

and map back with S = P⁻¹:  x̄ = S⁺z̄ - S⁻z̲,  x̲ = S⁺z̲ - S⁻z̄  (REFERENCES.md, seed 002).
This last step is where the method's conservatism comes from: a tight z box maps to a wide x box
when S mixes the coordinates. Sampled: :mod:`._core` (R_d = e^{R T}, Q_d, discrete Sylvester).
"""

from __future__ import annotations

import numpy as np

from ._core import (
    DesignError,
    IntervalObserver,
    diagonal_form,
    make_problem,
    member_from_sylvester,
)
from .cooperative import cooperative_observer
from .gains import is_metzler

__all__ = ["placed_gain", "transformation_observer", "transformation_pair"]


def placed_gain(A: np.ndarray, C: np.ndarray, poles) -> np.ndarray:
    """L with eig(A - L C) = poles (:func:`scipy.signal.place_poles` on the dual pair)."""
    # imported here for speed: scipy.signal (with scipy.stats) takes ~0.5-0.9 s to import and
    # validating a config imports this module (issue 12)
    from scipy.signal import place_poles

    poles = np.asarray(poles, dtype=float)
    if poles.shape != (A.shape[0],):
        raise DesignError(f"pole placement needs {A.shape[0]} poles; got {poles.tolist()}")
    try:
        return place_poles(A.T, C.T, poles).gain_matrix.T
    except ValueError as exc:
        raise DesignError(f"pole placement failed: {exc}") from exc


def transformation_pair(A: np.ndarray, C: np.ndarray, L: np.ndarray, what: str = "transformation observer"):
    """(R, Q) of the recipe for the gain L: R Metzler Hurwitz with eig(A - L C), Q = P₀ L."""
    M = A - L @ C
    if is_metzler(M):
        return M, L
    R, P0 = diagonal_form(M, what)
    return R, P0 @ L


def transformation_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt: float, time: str = "continuous",
                            gain=None, poles=None, **block) -> IntervalObserver:
    """Build design 2 from a gain L (``gain``) or from ``poles`` placed for A - L C.

    In discrete time the poles are those of A_d - L C (inside the unit circle); R = diag(poles) may
    then have negative entries, which the interval recursion handles with R⁺/R⁻ (:mod:`._core`).
    """
    system, bounds = make_problem(A, B, C, D, w_bounds, v_bounds, x0_box, dt, time)
    if gain is None:
        if poles is None:
            raise DesignError("transformation observer: give a gain L or the poles of A - L C")
        L = placed_gain(system.A, system.C, poles)
    else:
        L = np.atleast_2d(np.asarray(gain, float))
    M = system.A - L @ system.C
    if is_metzler(M) and (time == "continuous" or np.all(M >= 0)):
        # A - L C is already cooperative (design 1's gain): the recipe needs no transformation, P = I,
        # so this is design 1 with that gain (and its sampling, cooperative_observer)
        obs = cooperative_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt, time, gain=L, **block)
        obs.design, obs.design_R, obs.design_Q = "transformation", M, L
        return obs
    R, Q = transformation_pair(system.A, system.C, L)
    member = member_from_sylvester(system, R, Q, what="transformation observer")
    obs = IntervalObserver(system, bounds, [member], design="transformation", **block)
    obs.design_gain, obs.design_R, obs.design_Q = L, R, Q
    return obs
