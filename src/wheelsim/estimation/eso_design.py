"""Gains and matrices of the extended-state (ESO/GPI) observer of order p (seed 000 eqs. 27-31).

The design half of :mod:`wheelsim.estimation.eso`, whose docstring derives it: the state names
[e, e', f_1, ..., f_p], the continuous gains that place every pole at -omega_0
(:func:`observer_gains`), the continuous matrices (:func:`continuous_matrices`), and the exact
sampled chain of integrators with the discrete predictor-corrector gains that place every pole at
exp(-omega_0 T) (:func:`discrete_matrices`, Ackermann's formula in exact rational arithmetic).
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["state_names", "observer_gains", "continuous_matrices", "discrete_matrices", "ContinuousObserver",
           "DiscreteObserver"]


def state_names(order: int) -> tuple[str, ...]:
    """Names of the extended state [e, e', f_1, ..., f_p] of one channel."""
    return ("e", "edot") + tuple(f"f{k}" for k in range(1, order + 1))


class ContinuousObserver(NamedTuple):
    """Continuous-time observer x^' = A x^ + B w + L (e - C x^) of one channel (n = p + 2)."""

    A: np.ndarray  #: (n, n) chain of integrators
    B: np.ndarray  #: (n, 1) where the known acceleration w enters (the e' row)
    C: np.ndarray  #: (1, n) measured output e
    L: np.ndarray  #: (n, 1) output-injection gains [lambda_{p+1}, ..., lambda_0]


class DiscreteObserver(NamedTuple):
    """Sampled observer of one channel: x- = Phi x^ + Gamma w, x^ = x- + K (e - C x-)."""

    Phi: np.ndarray  #: (n, n) exact transition of the extended model over T
    Gamma: np.ndarray  #: (n, 1) exact held-input gain
    C: np.ndarray  #: (1, n)
    L: np.ndarray  #: (n, 1) predictor-form gain, L = Phi K
    K: np.ndarray  #: (n, 1) current-estimator (correction) gain


def _check_order(order) -> int:
    if isinstance(order, bool) or not float(order).is_integer() or int(order) < 1:
        raise ValueError(f"observer order p must be an integer >= 1, got {order!r}")
    return int(order)


def _check_bandwidth(bandwidth) -> np.ndarray:
    w0 = np.asarray(bandwidth, dtype=float)
    if not np.all(np.isfinite(w0)) or not np.all(w0 > 0):
        raise ValueError("observer bandwidth omega_0 must be positive and finite")
    return w0


def observer_gains(order: int, bandwidth) -> np.ndarray:
    """Continuous gains L = [lambda_{p+1}, ..., lambda_0] (seed 000 eqs. 30-31), state order.

    lambda_j = C(p+2, j) omega_0^(p+2-j), so the gain on state i (0 = e, 1 = e', 2 = f_1, ...) is
    C(n, i+1) omega_0^(i+1). ``bandwidth`` may be an array; the result has shape
    ``bandwidth.shape + (p + 2,)``.
    """
    p = _check_order(order)
    w0 = _check_bandwidth(bandwidth)
    n = p + 2
    return np.stack([math.comb(n, i + 1) * w0 ** (i + 1) for i in range(n)], axis=-1)


def _chain(n: int) -> np.ndarray:
    return np.eye(n, k=1)


def continuous_matrices(order: int, bandwidth: float) -> ContinuousObserver:
    """A, B, C, L of one channel's continuous observer (seed 000 eqs. 28-31), for analysis."""
    p = _check_order(order)
    n = p + 2
    B = np.zeros((n, 1))
    B[1, 0] = 1.0
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    L = observer_gains(p, float(bandwidth)).reshape(n, 1)
    return ContinuousObserver(_chain(n), B, C, L)


def _transition(n: int, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of the chain of integrators: Phi_ij = T^(j-i)/(j-i)!, Gamma = [T^2/2, T, 0...]."""
    phi = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            phi[i, j] = period ** (j - i) / math.factorial(j - i)
    gamma = np.zeros(n)
    gamma[0] = 0.5 * period * period
    gamma[1] = period
    return phi, gamma


def _solve_fraction(a: list[list[Fraction]], b: list[Fraction]) -> list[Fraction]:
    """Exact Gauss-Jordan solve of a small rational system."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        piv = next(r for r in range(col, n) if m[r][col] != 0)
        m[col], m[piv] = m[piv], m[col]
        pv = m[col][col]
        m[col] = [v / pv for v in m[col]]
        for r in range(n):
            if r != col and m[r][col] != 0:
                fac = m[r][col]
                m[r] = [vr - fac * vc for vr, vc in zip(m[r], m[col])]
    return [m[i][n] for i in range(n)]


@lru_cache(maxsize=None)
def _ackermann_coefficients(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Rational coefficient vectors of the scaled gains L~(delta) and K~(delta), as floats.

    Returns (WL, WK), each (n, n): L~_i = sum_k WL[k, i] delta^(n-k), K~_i = sum_k WK[k, i] delta^(n-k),
    with WL[k] = C(n, k) (Phi~ - I)^k O~^-1 e_{n-1} and WK[k] = Phi~^-1 WL[k] (module docstring).
    """
    n = order + 2
    fact = [Fraction(math.factorial(k)) for k in range(n)]
    # observability matrix of (Phi~, C~): row k is the first row of Phi~^k = exp(k N), i.e. k^j / j!
    obs = [[Fraction(k**j) / fact[j] for j in range(n)] for k in range(n)]
    y = _solve_fraction(obs, [Fraction(0)] * (n - 1) + [Fraction(1)])
    n1 = [[(Fraction(1) / fact[j - i]) if j > i else Fraction(0) for j in range(n)] for i in range(n)]
    inv_phi = [  # Phi~^-1 = exp(-N)
        [(Fraction((-1) ** (j - i)) / fact[j - i]) if j >= i else Fraction(0) for j in range(n)] for i in range(n)
    ]
    wl = np.zeros((n, n))
    wk = np.zeros((n, n))
    vec = y
    for k in range(n):  # the k = n term vanishes: (Phi~ - I) is nilpotent of index n
        scaled = [Fraction(math.comb(n, k)) * v for v in vec]
        wl[k] = [float(v) for v in scaled]
        wk[k] = [float(sum(inv_phi[i][j] * scaled[j] for j in range(n))) for i in range(n)]
        vec = [sum(n1[i][j] * vec[j] for j in range(n)) for i in range(n)]
    return wl, wk


@njit(cache=True)
def _discrete_gains(bandwidth, period, coeff, out):
    """Scaled Ackermann sum for every entry of ``bandwidth`` (flat, (N,)), into ``out`` (N, n)."""
    n = coeff.shape[1]
    for q in range(bandwidth.shape[0]):
        delta = -math.expm1(-bandwidth[q] * period)
        for i in range(n):
            acc = 0.0
            for k in range(n):
                pw = 1.0
                for _ in range(n - k):
                    pw *= delta
                acc += coeff[k, i] * pw
            scale = 1.0
            for _ in range(i):
                scale *= period
            out[q, i] = acc / scale


def _gains_array(order: int, bandwidth: np.ndarray, period: float, which: int) -> np.ndarray:
    coeff = np.ascontiguousarray(_ackermann_coefficients(order)[which])
    flat = np.ascontiguousarray(bandwidth, dtype=float).reshape(-1)
    out = np.empty((flat.shape[0], order + 2))
    _discrete_gains(flat, float(period), coeff, out)
    return out.reshape(bandwidth.shape + (order + 2,))


def discrete_matrices(order: int, bandwidth: float, period: float) -> DiscreteObserver:
    """Phi, Gamma, C, L, K of one channel's sampled observer (module docstring), for analysis."""
    p = _check_order(order)
    w0 = float(_check_bandwidth(bandwidth))
    if not period > 0:
        raise ValueError(f"sample period must be positive, got {period!r}")
    n = p + 2
    phi, gamma = _transition(n, float(period))
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    L = _gains_array(p, np.asarray(w0), period, 0).reshape(n, 1)
    K = _gains_array(p, np.asarray(w0), period, 1).reshape(n, 1)
    return DiscreteObserver(phi, gamma.reshape(n, 1), C, L, K)
