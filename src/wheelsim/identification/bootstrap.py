"""Bootstrap confidence intervals for few resampled units (steps, run-downs).

The replicates come from :func:`scipy.stats.bootstrap` (independent resampling of each group,
Efron & Tibshirani 1993 ch. 6). A plain percentile interval from n units is too narrow when n is
small: the bootstrap variance of a mean is (n-1)/n of the unbiased one, and normal quantiles
stand in for Student's. The *expanded percentile interval* (Hesterberg 2015) corrects
both by reading the bootstrap distribution at the tail probability alpha'/2 with

.. math:: \\Phi^{-1}(\\alpha'/2) = -\\sqrt{\\tfrac{n}{n-p}}\\; t_{n-p,\\,1-\\alpha/2},

p being the number of parameters fitted to the n units (1 for a mean, 2 for a line).
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable, Sequence

import numpy as np
from scipy.stats import DegenerateDataWarning, bootstrap, norm
from scipy.stats import t as student_t

__all__ = ["expanded_tail", "bootstrap_replicates", "expanded_interval"]

#: scipy >= 1.15 names the generator ``rng`` (SPEC 7); older versions ``random_state``
_SEED_KEYWORD = "rng" if "rng" in inspect.signature(bootstrap).parameters else "random_state"


def expanded_tail(n: int, p: int, confidence: float) -> float:
    """alpha'/2 of the expanded percentile interval (Hesterberg 2015); NaN when n - p < 1."""
    dof = n - p
    if dof < 1:
        return float("nan")
    quantile = np.sqrt(n / dof) * student_t.ppf(0.5 + confidence / 2.0, dof)
    return float(norm.sf(quantile))


def bootstrap_replicates(
    statistic: Callable[..., np.ndarray], sizes: Sequence[int], n_resamples: int, seed: int
) -> np.ndarray:
    """(K, n_resamples) replicates of a K-valued ``statistic`` of independently resampled groups.

    ``statistic(i_1, ..., i_G)`` receives, for each group g of ``sizes[g]`` units, an integer
    array (..., sizes[g]) of resampled unit indices and returns (K, ...); replicates it cannot
    compute are NaN. Seeded and deterministic.
    """

    def on_indices(*samples, axis=-1):
        idx = [np.moveaxis(np.asarray(s), axis, -1).astype(np.intp) for s in samples]
        return statistic(*idx)

    data = tuple(np.arange(n, dtype=float) for n in sizes)
    with warnings.catch_warnings():  # NaN replicates (degenerate resamples) are counted by the caller
        warnings.simplefilter("ignore", DegenerateDataWarning)
        res = bootstrap(data, on_indices, n_resamples=int(n_resamples), vectorized=True, paired=False,
                        method="percentile", **{_SEED_KEYWORD: np.random.default_rng(seed)})
    return np.atleast_2d(res.bootstrap_distribution)


def expanded_interval(replicates: np.ndarray, tail: float) -> tuple[float, float]:
    """(low, high) quantiles at ``tail`` and 1 - ``tail`` of the finite replicates (NaN if none)."""
    values = np.asarray(replicates, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0 or not np.isfinite(tail):
        return float("nan"), float("nan")
    lo, hi = np.quantile(values, [tail, 1.0 - tail])
    return float(lo), float(hi)
