"""One interface to three population optimisers: the bat algorithm, differential evolution, CMA-ES.

:func:`minimise` minimises a *batched* objective over a box: ``objective(X)`` takes a whole
population X of shape (P, d) and returns its P costs, so a simulation-based objective scores a
generation in one batched run (DESIGN.md principle 1). The three methods see the same objective,
the same box and the same budget of objective evaluations:

``"bat"``
    :func:`wheelsim.tuning.bat.bat_optimize` (Yang 2010, sign-corrected; seed 000's tuner),
    ``population`` bats for ``budget // population - 1`` iterations.
``"differential_evolution"``
    :func:`scipy.optimize.differential_evolution` (Storn & Price 1997), ``vectorized=True`` and
    ``updating="deferred"`` so each generation is one call, a Latin-hypercube start of exactly
    ``population`` members, no polishing (a local search would spend evaluations outside the
    budget), ``tol = atol = 0`` (run the budget out).
``"cmaes"``
    :class:`cma.CMAEvolutionStrategy` (Hansen's ``cma`` package, an optional extra:
    ``pip install wheelsim[cma]``) in the box mapped to the unit cube, started at its centre (or
    ``x0``, then also injected as the first candidate of the first generation) with sigma0 = 0.3,
    ask/tell one generation of ``population`` at a time.

Costs that are NaN or infinite (a run that diverged, a gain set that is not admissible) count as
+inf: never best. They are counted (``n_nonfinite``) and shown in the progress line; they never
stop the search. CMA-ES ranks its samples only, so such a sample is told a finite stand-in worse
than every finite cost of its generation.

Determinism: every method draws from generators seeded by ``seed`` alone, so the same objective,
bounds, budget and seed give bitwise the same result. (``cma`` also reseeds numpy's legacy global
generator from its ``seed`` option; wheelsim's own code never draws from that one.)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import progress
from .bat import bat_optimize

__all__ = ["METHODS", "OPTIONS", "Generation", "OptimiseResult", "minimise", "cma_available", "options_problem"]

METHODS = ("bat", "differential_evolution", "cmaes")

#: The settings ``options`` may pass per method. Everything else is fixed by :func:`minimise` (the
#: box, population, budget, seed, start, no polishing, CMA-ES's popsize, bounds and maxfevals), so
#: that the budget and the determinism hold whatever the options. CMA-ES also takes any other
#: option of the ``cma`` package.
OPTIONS = {
    "bat": ("alpha", "gamma", "f_min", "f_max", "walk_scale", "bounds", "initial_loudness", "initial_pulse_rate"),
    "differential_evolution": ("mutation", "recombination", "strategy"),
    "cmaes": ("sigma0",),
}
_CMA_FIXED = ("popsize", "popsize_factor", "bounds", "maxfevals", "BoundaryHandler")


def options_problem(method: str, options: Mapping[str, Any]) -> tuple[str, str] | None:
    """(option, why) for the first option ``method`` does not take, None when all are taken."""
    allowed = OPTIONS.get(method, ())
    for name in options:
        if name in allowed:
            continue
        if method == "cmaes" and name not in _CMA_FIXED and cma_available():
            import cma

            if name in cma.CMAOptions().keys():
                continue
        if method == "cmaes" and name in _CMA_FIXED:
            return name, "is set by the tuning section (population, budget, the box) and cannot be an option"
        extra = ", any option of the cma package except " + ", ".join(_CMA_FIXED) if method == "cmaes" else ""
        return name, f"is not a setting of {method}; expected one of {', '.join(allowed)}{extra}"
    return None


def cma_available() -> bool:
    """True when the optional ``cma`` package can be imported."""
    try:
        import cma  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class Generation:
    """One objective call (one generation): evaluations used so far, best so far, this call's median."""

    index: int
    n_evaluations: int
    best: float
    median: float
    n_nonfinite: int
    elapsed: float


@dataclass(frozen=True)
class OptimiseResult:
    """What :func:`minimise` found.

    Attributes
    ----------
    method
        One of :data:`METHODS`.
    x
        The best point evaluated, shape (d,) (in the objective's own coordinates).
    cost
        Its cost (+inf when no candidate could be scored).
    n_evaluations
        Objective values computed (at most the budget).
    n_nonfinite
        Of those, how many were NaN or infinite.
    history
        One :class:`Generation` per objective call.
    wall_time
        Seconds spent in :func:`minimise`, objective included.
    """

    method: str
    x: np.ndarray
    cost: float
    n_evaluations: int
    n_nonfinite: int
    history: tuple[Generation, ...]
    wall_time: float
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def evaluations(self) -> np.ndarray:
        """Evaluations used after each generation, (G,)."""
        return np.array([g.n_evaluations for g in self.history], dtype=int)

    @property
    def best_history(self) -> np.ndarray:
        """Best cost so far after each generation, (G,)."""
        return np.array([g.best for g in self.history])

    @property
    def median_history(self) -> np.ndarray:
        """Median cost of each generation's candidates, (G,)."""
        return np.array([g.median for g in self.history])

    def evaluations_to_reach(self, target: float) -> int | None:
        """Evaluations used when the best cost first reached ``target`` or below (None: never)."""
        for g in self.history:
            if g.best <= target:
                return g.n_evaluations
        return None


class _Counted:
    """The objective as the optimisers see it: counts, keeps the best point, reports progress."""

    def __init__(self, objective: Callable[[np.ndarray], np.ndarray], dim: int, budget: int, task: progress.Task) -> None:
        self.objective, self.dim, self.budget, self.task = objective, dim, budget, task
        self.n, self.n_nonfinite = 0, 0
        self.best_x, self.best = np.full(dim, np.nan), np.inf
        self.history: list[Generation] = []
        self.start = time.perf_counter()

    def __call__(self, X: np.ndarray) -> np.ndarray:
        X = np.array(X, dtype=float, ndmin=2)
        if X.shape[1] != self.dim:
            raise ValueError(f"the optimiser asked for points of dimension {X.shape[1]}, expected {self.dim}")
        if self.n + X.shape[0] > self.budget:  # an optimiser never asks for more; guard the contract
            raise RuntimeError(f"evaluation budget exceeded: {self.n} used, {X.shape[0]} asked, budget {self.budget}")
        costs = np.asarray(self.objective(X.copy()), dtype=float)
        if costs.shape != (X.shape[0],):
            raise ValueError(f"the objective must return one cost per candidate, shape ({X.shape[0]},); got {costs.shape}")
        bad = ~np.isfinite(costs)
        costs = np.where(bad, np.inf, costs)
        self.n += X.shape[0]
        self.n_nonfinite += int(bad.sum())
        i = int(np.argmin(costs))
        if costs[i] < self.best:
            self.best, self.best_x = float(costs[i]), X[i].copy()
        gen = Generation(len(self.history), self.n, self.best, float(np.median(costs)), int(bad.sum()),
                         time.perf_counter() - self.start)
        self.history.append(gen)
        self.task.status(f"best {self.best:.6g}, median {gen.median:.4g}"
                         + (f", {self.n_nonfinite} diverged" if self.n_nonfinite else ""))
        self.task.update(X.shape[0])
        return costs


def _box(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.atleast_1d(np.asarray(lower, dtype=float)), np.atleast_1d(np.asarray(upper, dtype=float))
    if lo.shape != hi.shape or lo.ndim != 1 or lo.size < 1:
        raise ValueError(f"lower and upper must be 1-D arrays of one length, got shapes {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ValueError("the box must be finite with lower < upper in every coordinate")
    return lo, hi


def minimise(
    objective: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    *,
    method: str = "bat",
    budget: int,
    population: int,
    seed: int,
    x0=None,
    options: Mapping[str, Any] | None = None,
    label: str = "tuning",
) -> OptimiseResult:
    """Minimise ``objective`` over the box [lower, upper] with at most ``budget`` evaluations.

    Parameters
    ----------
    objective
        ``objective(X) -> costs``, X of shape (P, d), costs (P,); called once per generation.
    lower, upper
        The box, (d,) each, finite, lower < upper.
    method
        ``"bat"``, ``"differential_evolution"`` or ``"cmaes"`` (module docstring).
    budget
        Largest number of objective values computed; each method stops at or below it.
    population
        Candidates per generation (bats, DE members, CMA-ES lambda); DE needs at least 5.
    seed
        The only source of randomness.
    x0
        Optional starting point (d,), clipped into the box and scored in the first generation:
        bat 0's position, DE's first member, CMA-ES's mean and first (injected) sample.
    options
        Method settings passed through: the bat's ``alpha``, ``gamma``, ``f_min``, ``f_max``,
        ``walk_scale``, ``bounds``; DE's ``mutation``, ``recombination``, ``strategy``; CMA-ES's
        ``sigma0`` (in the unit cube) and any ``cma`` option.
    label
        The progress task's name.

    Returns
    -------
    OptimiseResult
    """
    if method not in METHODS:
        raise ValueError(f"unknown optimiser {method!r}; expected one of {', '.join(METHODS)}")
    lo, hi = _box(lower, upper)
    dim = lo.size
    population, budget = int(population), int(budget)
    if population < 1 or budget < population:
        raise ValueError(f"need population >= 1 and budget >= population, got {population} and {budget}")
    if x0 is not None:
        x0 = np.clip(np.asarray(x0, dtype=float).reshape(dim), lo, hi)
    opts = dict(options or {})
    bad = options_problem(method, opts)
    if bad:
        raise ValueError(f"option {bad[0]!r} {bad[1]}")
    if int(seed) < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    start = time.perf_counter()
    with progress.task(f"{label} ({method})", total=budget, unit="evaluation") as task:
        counted = _Counted(objective, dim, budget, task)
        if method == "bat":
            _run_bat(counted, lo, hi, population, budget, seed, x0, opts)
        elif method == "differential_evolution":
            _run_de(counted, lo, hi, population, budget, seed, x0, opts)
        else:
            _run_cma(counted, lo, hi, population, budget, seed, x0, opts)
    return OptimiseResult(method, counted.best_x, counted.best, counted.n, counted.n_nonfinite, tuple(counted.history),
                          time.perf_counter() - start, opts)


def _run_bat(counted: _Counted, lo, hi, population: int, budget: int, seed: int, x0, opts: dict) -> None:
    gen = np.random.default_rng(seed)
    x_init = lo + (hi - lo) * gen.random((population, lo.size))
    if x0 is not None:
        x_init[0] = x0
    bat_optimize(counted, lo, hi, rng=gen, n_bats=population, n_iterations=budget // population - 1,
                 initial_positions=x_init, show_progress=False, **opts)


def _run_de(counted: _Counted, lo, hi, population: int, budget: int, seed: int, x0, opts: dict) -> None:
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    if population < 5:
        raise ValueError("differential evolution needs a population of at least 5")
    gen = np.random.default_rng(seed)
    init = qmc.scale(qmc.LatinHypercube(d=lo.size, rng=gen).random(population), lo, hi)
    if x0 is not None:
        init[0] = x0
    differential_evolution(
        lambda x: counted(np.asarray(x).T), list(zip(lo, hi)), init=init, maxiter=budget // population - 1,
        popsize=1, tol=0.0, atol=0.0, polish=False, vectorized=True, updating="deferred", rng=gen, **opts,
    )


def _run_cma(counted: _Counted, lo, hi, population: int, budget: int, seed: int, x0, opts: dict) -> None:
    try:
        import cma
    except ImportError:
        raise ImportError("CMA-ES needs the optional 'cma' package: pip install 'wheelsim[cma]' (or pip install cma)") from None
    width = hi - lo
    mean = np.full(lo.size, 0.5) if x0 is None else (x0 - lo) / width
    sigma0 = float(opts.pop("sigma0", 0.3))
    inopts = {"bounds": [0.0, 1.0], "popsize": population, "seed": int(seed) + 1,  # cma takes seed 0 as "from the clock"
              "maxfevals": budget, "verbose": -9, "tolfun": 0.0, "tolfunhist": 0.0, "tolx": 0.0, "tolstagnation": 10**9,
              **opts}
    es = cma.CMAEvolutionStrategy(mean.tolist(), sigma0, inopts)
    if x0 is not None:  # x0 is also scored: the first candidate of the first generation (as for bat and DE)
        es.inject([mean.tolist()], force=True)
    while counted.n + population <= budget and not es.stop():
        U = np.clip(np.asarray(es.ask(), dtype=float), 0.0, 1.0)
        costs = counted(lo + width * U)
        finite = np.isfinite(costs)
        worst = costs[finite].max() if finite.any() else 0.0
        told = np.where(finite, costs, worst + 1.0 + abs(worst))  # ranks are all CMA-ES uses
        es.tell(list(U), told.tolist())
