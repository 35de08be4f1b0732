"""Exact sampling of ẋ = A x + B u + D w for guaranteed interval observers.

Over one sample [t_k, t_k + T] with u held (zero-order hold) and w(t) ANY measurable signal in
the box [w_lo, w_hi] (REFERENCES.md, seed 002: the guarantee must survive sampling),

    x(t_k + T) = A_d x(t_k) + B_d u_k + ∫_0^T e^{A s} D w(t_k + T - s) ds,
    A_d = e^{A T},  B_d = ∫_0^T e^{A s} ds B                              (exact),

so for any matrix H (an observer's coordinate map) the disturbance term obeys, entry by entry,

    H ∫ e^{A s} D w ds ≤ G⁺ w_hi - G⁻ w_lo,   G± = ∫_0^T (H e^{A s} D)^± ds,

(and the mirror bound), with M⁺ = max(M, 0), M⁻ = M⁺ - M. The bound is attained by the bang-bang
signal w = w_hi where the integrand is positive: no smaller box holds for every admissible w.
Where an entry of H e^{A s} D keeps one sign on [0, T] (checked on a fine grid), its part's integral is
the part of the exact integral (Van Loan's block exponential); where it changes sign the zeros are
located (Brent's method in each grid cell where the sign flips) and the integral over each piece
between zeros, where the entry keeps its sign, is again exact (Van Loan), so (.)⁺ and (.)⁻ are
summed piece by piece. Assumption: an entry does not change sign twice inside one cell of the
grid (T / 128); a quadrature of the kinked (.)⁺ would be off by O(cell²) instead.

For a discrete-time system x_{k+1} = A x_k + B u_k + D w_k the same quantities are simply A, B and
(H D)^±.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SampledSystem", "box_image", "disturbance_parts", "neg", "pos", "sample_system"]


def pos(m: np.ndarray) -> np.ndarray:
    """M⁺ = max(M, 0) entrywise."""
    return np.maximum(np.asarray(m, dtype=float), 0.0)


def neg(m: np.ndarray) -> np.ndarray:
    """M⁻ = M⁺ - M = max(-M, 0) entrywise."""
    return np.maximum(-np.asarray(m, dtype=float), 0.0)


def box_image(m: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest box holding {M x : lo ≤ x ≤ hi}: M⁺lo - M⁻hi ≤ M x ≤ M⁺hi - M⁻lo (REFERENCES.md, seed 002)."""
    mp, mn = pos(m), neg(m)
    return mp @ lo - mn @ hi, mp @ hi - mn @ lo


@dataclass(frozen=True)
class SampledSystem:
    """The model an interval observer runs on, at its sample period.

    Attributes
    ----------
    A, B, C, D
        Continuous (``time == "continuous"``) or discrete matrices as given.
    Ad, Bd
        Sample-to-sample transition and input matrices (equal to A, B in discrete time).
    dt
        Sample period T [s].
    time
        ``"continuous"`` or ``"discrete"``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    dt: float
    time: str

    @property
    def n(self) -> int:
        return self.A.shape[0]


def _as_matrix(m, rows: int | None, name: str) -> np.ndarray:
    a = np.atleast_2d(np.asarray(m, dtype=float))
    if rows is not None and a.shape[0] != rows:
        raise ValueError(f"interval observer: {name} has {a.shape[0]} rows; expected {rows} (one per state)")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"interval observer: {name} has non-finite entries")
    return a


def sample_system(A, B, C, D, dt: float, time: str = "continuous") -> SampledSystem:
    """Validate (A, B, C, D) and compute the exact zero-order-hold transition (module docstring)."""
    from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
    A = _as_matrix(A, None, "A")
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"interval observer: A must be square; got shape {A.shape}")
    B, D = _as_matrix(B, n, "B"), _as_matrix(D, n, "D")
    C = _as_matrix(C, None, "C")
    if C.shape[1] != n:
        raise ValueError(f"interval observer: C has {C.shape[1]} columns; expected {n} (one per state)")
    if not dt > 0:
        raise ValueError(f"interval observer: dt must be positive; got {dt}")
    if time == "discrete":
        return SampledSystem(A, B, C, D, A.copy(), B.copy(), float(dt), time)
    if time != "continuous":
        raise ValueError(f"interval observer: time must be 'continuous' or 'discrete'; got {time!r}")
    m = B.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A * dt, B * dt
    e = expm(big)
    return SampledSystem(A, B, C, D, e[:n, :n], e[:n, n:], float(dt), time)


def _integral(A: np.ndarray, H: np.ndarray, D: np.ndarray, dt: float) -> np.ndarray:
    """∫_0^T H e^{A s} D ds exactly, by the block exponential exp([[A, D], [0, 0]] T) (Van Loan 1978)."""
    from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
    n, q = D.shape
    big = np.zeros((n + q, n + q))
    big[:n, :n], big[:n, n:] = A * dt, D * dt
    return H @ expm(big)[:n, n:]


#: Grid on which the sign of each entry of H e^{As} D is checked (and its zeros bracketed).
_SIGN_GRID = 129


def _signed_parts(A: np.ndarray, h: np.ndarray, d: np.ndarray, grid: np.ndarray, vals: np.ndarray) -> tuple[float, float]:
    """(∫(h e^{As} d)⁺ ds, ∫(h e^{As} d)⁻ ds) over the grid's span for one entry that changes sign.

    The zeros are bracketed by the grid values ``vals`` and found by :func:`scipy.optimize.brentq`;
    on each piece between zeros the entry keeps its sign and its integral
    ∫_a^b h e^{As} d ds = (h e^{A a}) ∫_0^{b-a} e^{As} ds d is exact (:func:`_integral`).
    """
    from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
    from scipy.optimize import brentq

    f = lambda s: float(h @ expm(A * s) @ d)
    cuts = [grid[0]]
    for k in range(len(grid) - 1):
        if vals[k] == 0.0 and k > 0:
            cuts.append(grid[k])
        elif vals[k] * vals[k + 1] < 0.0:
            cuts.append(brentq(f, grid[k], grid[k + 1], xtol=1e-15 * grid[-1], rtol=4 * np.finfo(float).eps))
    cuts.append(grid[-1])
    plus = minus = 0.0
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b > a:
            piece = float(_integral(A, h[None] @ expm(A * a), d[:, None], b - a)[0, 0])
            plus, minus = plus + max(piece, 0.0), minus + max(-piece, 0.0)
    return plus, minus


def disturbance_parts(system: SampledSystem, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(G⁺, G⁻) with H Σ_sample D w between G⁺ w_lo - G⁻ w_hi and G⁺ w_hi - G⁻ w_lo (module docstring).

    Where an entry changes sign inside the sample its parts are summed over the pieces between
    its zeros (:func:`_signed_parts`, exact up to rounding and the zeros' location) and both are
    widened by 1e-12 times the entry's integral of |.| plus 1e-300 for those errors.
    """
    from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
    H = np.asarray(H, dtype=float)
    if system.time == "discrete":
        g = H @ system.D
        return pos(g), neg(g)
    A, D, dt = system.A, system.D, system.dt
    exact = _integral(A, H, D, dt)
    grid = np.linspace(0.0, dt, _SIGN_GRID)
    vals = H @ expm(A[None] * grid[:, None, None]) @ D
    changes = (vals.max(axis=0) > 0) & (vals.min(axis=0) < 0)
    gp, gn = pos(exact), neg(exact)
    for i, j in zip(*np.nonzero(changes)):
        ip, im = _signed_parts(A, H[i], D[:, j], grid, vals[:, i, j])
        margin = 1e-12 * (ip + im) + 1e-300
        gp[i, j], gn[i, j] = ip + margin, im + margin
    return gp, gn
