"""Design 3: the descriptor (TNL) interval observer of seed 002 eqs. (32)-(34), as corrected.

For E ẋ = A x + B u + D w, y = C x + v pick T, N with T E + N C = I (here E = I, so T = I - N C
for any N); then x = ξ + N C x with ξ = T x. Choose R Metzler Hurwitz, Q, and solve eq. (33)

    P T A - R P = Q C,      L = P⁻¹ Q,

so ζ = P ξ obeys ζ' = R ζ + P((T A - L C) N + L)(y - v) + P T B u + P T D w (eq. 32 with the
noise term, REFERENCES.md), and the bounds are (eq. 34 with the "+ N y" the seed drops)

    x̄ = S⁺ζ̄ - S⁻ζ̲ + N y + (-N v)_hi,   x̲ = S⁺ζ̲ - S⁻ζ̄ + N y + (-N v)_lo,   S = P⁻¹.

Here R = diag(poles) and Q = P₀ L for the gain L placing the poles of T A - L C (P₀ its
eigenvector transform), so P = P₀ solves eq. (33) exactly. N defaults to half the pseudo-inverse of
C (the bounds lean half on y itself; with N = C⁺ the projected T A can lose observability, and with
N = 0 this is design 2). Sampled: :mod:`._core` (eq. 33 with A_d, R_d = e^{R T}, Q_d).
"""

from __future__ import annotations

import numpy as np

from ._core import IntervalObserver, diagonal_form, make_problem, member_from_sylvester
from .transformation import placed_gain

__all__ = ["tnl_observer", "tnl_pair"]


def tnl_pair(A: np.ndarray, C: np.ndarray, N: np.ndarray, poles) -> tuple[np.ndarray, np.ndarray]:
    """(R, Q) of eq. (33) for poles of T A - L C, T = I - N C."""
    T = np.eye(A.shape[0]) - N @ C
    L = placed_gain(T @ A, C, poles)
    R, P0 = diagonal_form(T @ A - L @ C, "TNL observer")
    return R, P0 @ L


def tnl_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt: float, time: str = "continuous", poles=None,
                 N=None, output_weight: float = 0.5, **block) -> IntervalObserver:
    """Build design 3; ``N`` (n, p) or ``output_weight`` times the pseudo-inverse of C."""
    system, bounds = make_problem(A, B, C, D, w_bounds, v_bounds, x0_box, dt, time)
    N = output_weight * np.linalg.pinv(system.C) if N is None else np.atleast_2d(np.asarray(N, float))
    if poles is None:
        from ._core import DesignError

        raise DesignError("TNL observer: give the poles of T A - L C (R = diag(poles))")
    R, Q = tnl_pair(system.A, system.C, N, poles)
    member = member_from_sylvester(system, R, Q, N=N, what="TNL observer")
    obs = IntervalObserver(system, bounds, [member], design="tnl", **block)
    obs.design_R, obs.design_Q, obs.design_N = R, Q, N
    return obs
