"""Observer gains that make the error system cooperative, found by linear programs.

Continuous time (Gouzé, Rapaport & Hadj-Sadok 2000): L with A - L C Metzler (nonnegative off the
diagonal) and Hurwitz. A Metzler M is Hurwitz iff λᵀ M < 0 for some λ > 0 (Farina & Rinaldi 2000,
Thm. 11), so with Λ = diag(λ) and Y = Λ L both conditions are LINEAR in (λ, Y):

    (Λ A - Y C)_ij ≥ 0  (i ≠ j),      1ᵀ (Λ A - Y C) ≤ -ε 1ᵀ,      λ ≥ 1,

and L = Λ⁻¹ Y (Rami & Tadeo 2007 use the same change of variables). Discrete time: A - L C ≥ 0
entrywise and Schur, i.e. 1ᵀ(Λ A - Y C) ≤ λᵀ - ε 1ᵀ.

The widest-box-first objective min Σ|Y| keeps the gain small. With the steady-state objective
(:func:`min_width_gain`), by LP duality for positive systems the optimum is the smallest weighted
steady-state width cᵀ W of the cooperative observer over all such gains:
cᵀ W = cᵀ (-M)⁻¹ δ = min{ λᵀ δ : λᵀ(-M) ≥ cᵀ, λ ≥ 0 }, δ = |D|Δw + |L|Δv, and λᵀ|L| = 1ᵀ|Y|.
The LP keeps the bound λ ≥ 1 of the feasibility problem (λ_i → 0 with Y_i fixed is an unbounded
gain), so its optimum is the smallest width over the gains whose certificate has λ ≥ 1: an upper
bound of the smallest over all cooperative gains, not that minimum (measured on random 3-state
systems: the same LP with λ ≥ 0 is narrower in 33 of 83, by up to 2x).
"""

from __future__ import annotations

import numpy as np

from ._core import DesignError

__all__ = ["cooperative_gain", "infeasibility_reason", "is_metzler", "min_width_gain"]


def is_metzler(m: np.ndarray, tol: float = 0.0) -> bool:
    """True when every off-diagonal entry of m is ≥ -tol."""
    off = m - np.diag(np.diag(m))
    return bool(np.all(off >= -tol))


def infeasibility_reason(A: np.ndarray, C: np.ndarray, time: str) -> str:
    """A reason no cooperative gain exists, when a simple necessary condition fails ('' otherwise).

    An unmeasured state j (column j of C zero) keeps column j of A in A - L C: its off-diagonal
    entries (every entry, in discrete time) must already be ≥ 0, and its diagonal entry < 0 (a
    Metzler Hurwitz matrix) or < 1 (a nonnegative Schur matrix).
    """
    for j in range(A.shape[0]):
        if np.all(C[:, j] == 0):
            bad = [i for i in range(A.shape[0]) if A[i, j] < 0 and (i != j or time == "discrete")]
            if bad:
                i = bad[0]
                kind = "Metzler" if time == "continuous" else "nonnegative"
                return (f"state {j + 1} is not measured, so column {j + 1} of A - L C is that of A, and "
                        f"A[{i + 1},{j + 1}] = {A[i, j]:g} < 0 keeps A - L C from being {kind}")
            if time == "continuous" and A[j, j] >= 0:
                return (f"state {j + 1} is not measured and A[{j + 1},{j + 1}] = {A[j, j]:g} >= 0 stays on the "
                        f"diagonal of A - L C, so A - L C cannot be Metzler and Hurwitz")
            if time == "discrete" and A[j, j] >= 1:
                return (f"state {j + 1} is not measured and A[{j + 1},{j + 1}] = {A[j, j]:g} >= 1 stays on the "
                        f"diagonal of A - L C, so A - L C cannot be nonnegative and Schur")
    return ""


def _lp(A: np.ndarray, C: np.ndarray, time: str, cost_lambda: np.ndarray, cost_y: np.ndarray,
        weights: np.ndarray | None, margin: float):
    n, p = A.shape[0], C.shape[0]
    nv = n + 2 * n * p  # λ, Y (row-major), T ≥ |Y|
    iy = lambda i, k: n + i * p + k
    it = lambda i, k: n + n * p + i * p + k
    rows, rhs = [], []

    def entry(i, j):
        """Coefficients of (Λ A - Y C)_ij."""
        r = np.zeros(nv)
        r[i] += A[i, j]
        for k in range(p):
            r[iy(i, k)] -= C[k, j]
        return r

    for i in range(n):
        for j in range(n):
            if i != j or time == "discrete":
                rows.append(-entry(i, j))
                rhs.append(0.0)
    for j in range(n):
        col = sum(entry(i, j) for i in range(n))
        if time == "discrete":
            col[j] -= 1.0
        if weights is None:
            rows.append(col)
            rhs.append(-margin)
        else:
            rows.append(col)
            rhs.append(-weights[j])
    for i in range(n):
        for k in range(p):
            r = np.zeros(nv)
            r[iy(i, k)], r[it(i, k)] = 1.0, -1.0
            rows.append(r.copy())
            rhs.append(0.0)
            r[iy(i, k)] = -1.0
            rows.append(r)
            rhs.append(0.0)
    cost = np.concatenate([cost_lambda, np.zeros(n * p), cost_y.ravel()])
    bounds = [(1.0, 1e9)] * n + [(None, None)] * (n * p) + [(0.0, None)] * (n * p)
    from scipy.optimize import linprog  # here for speed: scipy.optimize takes ~0.2-0.4 s and validating imports this module (issue 12)
    res = linprog(cost, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    if res.status != 0:
        return None
    lam = res.x[:n]
    Y = res.x[n:n + n * p].reshape(n, p)
    return Y / lam[:, None]


def _check(A, C, L, time, what):
    M = A - L @ C
    ok = is_metzler(M, 1e-12) and (np.max(np.linalg.eigvals(M).real) < 0 if time == "continuous"
                                   else np.all(M >= -1e-12) and np.max(np.abs(np.linalg.eigvals(M))) < 1)
    if not ok:  # pragma: no cover - the LP's constraints imply it
        raise DesignError(f"{what}: the LP's gain does not make A - L C cooperative and stable")
    return L


def cooperative_gain(A, C, time: str = "continuous", margin: float | None = None) -> np.ndarray:
    """A gain L with A - L C Metzler and Hurwitz (continuous) or nonnegative and Schur (discrete).

    Raises :class:`DesignError` with the reason when the LP (module docstring) is infeasible.
    """
    A, C = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(C, float))
    n, p = A.shape[0], C.shape[0]
    margin = 1e-3 * (1.0 + np.abs(A).max()) if margin is None else margin
    L = _lp(A, C, time, np.zeros(n), np.ones((n, p)), None, margin)
    if L is None:
        reason = infeasibility_reason(A, C, time) or "the linear program over (λ, Y = ΛL) is infeasible"
        kind = "Metzler and Hurwitz" if time == "continuous" else "nonnegative and Schur"
        raise DesignError(f"cooperative (Gouzé) observer: no gain L makes A - L C {kind}: {reason}")
    return _check(A, C, L, time, "cooperative gain")


def min_width_gain(A, C, noise_width, disturbance_width, weights=None, time: str = "continuous") -> np.ndarray | None:
    """A cooperative gain of small weighted steady-state box width (the LP of the module docstring, λ ≥ 1), or None.

    ``disturbance_width`` is |D| Δw per state (continuous: per unit time; discrete: per sample),
    ``noise_width`` is Δv per output. None when no cooperative gain exists.
    """
    A, C = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(C, float))
    n = A.shape[0]
    c = np.ones(n) if weights is None else np.asarray(weights, float)
    cost_y = np.broadcast_to(np.asarray(noise_width, float), (n, C.shape[0]))
    L = _lp(A, C, time, np.asarray(disturbance_width, float), cost_y, c, 0.0)
    return None if L is None else _check(A, C, L, time, "min-width gain")
