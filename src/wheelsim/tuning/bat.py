"""Bat algorithm (Yang 2010), batched: the whole population is scored in one objective call.

Source: X.-S. Yang, "A New Metaheuristic Bat-Inspired Algorithm", in *Nature Inspired Cooperative
Strategies for Optimization (NICSO 2010)*, Studies in Computational Intelligence 284, Springer,
2010, pp. 65-74 (cited as seed 000 ref. [12]). Equation numbers below are the paper's.

Each bat i has a position x_i (a candidate solution in the box [lower, upper]), a velocity v_i, a
loudness A_i and a pulse rate r_i; x* is the best position found so far. One iteration t = 1, 2, ...:

1. frequency, drawn afresh for every bat at every iteration (eq. 2)::

       f_i = f_min + (f_max - f_min) beta_i,        beta_i ~ U[0, 1]

2. flight (eqs. 3-4, sign corrected, see below); the move uses the *new* velocity::

       v_i <- v_i + (x* - x_i) f_i
       c_i  = x_i + v_i

3. local random walk around the best (eq. 5), taken instead of the flight when rand > r_i,
   i.e. with probability 1 - r_i::

       c_i = x* + eps_i * mean(A) * walk_scale * (upper - lower),     eps_i ~ U[-1, 1]^d

   eq. (5) reads x_new = x_old + eps A^t with x_old "a solution among the best"; here x_old = x*,
   A^t is the population's mean loudness, and the step is made relative to the box width per
   coordinate so the same ``walk_scale`` means the same thing for a gain in [0, 1] and one in
   [0, 1000].

4. bound handling of every candidate c_i (clipping to the box, or reflection at its walls).

5. one batched evaluation F(c) of all candidates; candidate i is accepted when
   rand < A_i and F(c_i) < F(x_i) (strictly better than the bat's own current cost). On
   acceptance x_i <- c_i and (eq. 6)::

       A_i <- alpha A_i,        r_i <- r_i^0 (1 - exp(-gamma t))

6. x* <- the best candidate whenever one is strictly better than x*, accepted or not.

Sign of the flight. The paper prints eq. (3) as v_i <- v_i + (x_i - x*) f_i. With f_i >= 0 that
pushes a bat *away* from the best: per coordinate, with d = x_i - x* and x* held fixed, the
printed rule maps (d, v) by the matrix [[1 + f, 1], [f, 1]], whose trace 2 + f exceeds 2 while its
determinant is 1, so it has a real eigenvalue (2 + f + sqrt(f^2 + 4 f)) / 2 > 1: distances grow
geometrically and the bats pile up on the box walls. Yang's own MATLAB demo draws f in [-2, 0]
with the printed difference, which is the attracting rule v_i <- v_i + (x* - x_i) f_i with
f in [0, 2] used here; its matrix [[1 - f, 1], [-f, 1]] has eigenvalues on the unit circle for
0 < f < 4. A bat at rest (v = 0) with 0 < f < 2 therefore moves toward x*.

Known bugs of public versions that are *not* reproduced here (details in docs/bat_algorithm.md):
NiaPy 2.7.1 inverts both random tests (local walk when rand < r_i, acceptance when rand > A_i) and
flies with the repelling sign; mealpy's ``OriginalBA`` draws each bat's frequency once for the
whole run, flies with the repelling sign and discards the new velocity of a rejected candidate.

Deliberate choices where the paper is silent or ambiguous:

- The paper's pseudo-code compares f(x_i) with f(x*) in the acceptance test; this module
  compares with the bat's own current cost, as Yang's MATLAB demo does (strictly: < where the
  demo has <=).
- The update is synchronous: every bat flies toward the x* of the start of the iteration, so the
  population can be scored in one call (Yang's demo updates x* bat by bat).
- The velocity is kept whether or not the candidate is accepted; the position only changes on
  acceptance (as in Yang's demo). Bound handling acts on the candidate, not on the velocity.
- A bat starts with r_i = r_i^0 and A_i = A_i^0; its first acceptance at iteration t sets
  r_i = r_i^0 (1 - e^(-gamma t)), below r_i^0, from where later acceptances raise it back toward
  r_i^0. After k acceptances A_i = alpha^k A_i^0.
- Velocities start at zero; positions uniformly in the box unless given.

The objective is called with the whole population, ``objective(X)`` with X of shape
(n_bats, dim), and returns the n_bats costs: once for the initial population and once per
iteration, so the simulation engine scores all bats in one batched run (DESIGN.md principle 1).
A cost that is NaN (a run that could not be scored) counts as +inf: never accepted, never best.
An objective that averages over Monte Carlo samples does the expansion itself, e.g. repeats each
bat's parameters S times into one (n_bats * S)-run batch, runs it, reshapes the costs to
(n_bats, S) and returns their mean (see :func:`bat_optimize`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import progress

__all__ = [
    "BatResult",
    "bat_optimize",
    "draw_frequencies",
    "update_velocities",
    "move",
    "local_walk",
    "apply_bounds",
    "acceptance_mask",
    "reduced_loudness",
    "pulse_rate_after_acceptance",
]

BOUND_MODES = ("clip", "reflect")


# --------------------------------------------------------------------------------------------
# one iteration, one equation per function (pure: arrays in, new arrays out)
# --------------------------------------------------------------------------------------------


def draw_frequencies(rng: np.random.Generator, n_bats: int, f_min: float, f_max: float) -> np.ndarray:
    """Pulse frequencies f_i = f_min + (f_max - f_min) beta_i, beta_i ~ U[0, 1] (Yang 2010 eq. 2).

    Returns
    -------
    numpy.ndarray
        Shape (n_bats,), one fresh frequency per bat; call once per iteration.
    """
    beta = rng.random(n_bats)
    return f_min + (f_max - f_min) * beta


def update_velocities(
    velocities: np.ndarray, positions: np.ndarray, best: np.ndarray, frequencies: np.ndarray
) -> np.ndarray:
    """Attracting velocity update v_i + (x* - x_i) f_i (Yang 2010 eq. 3, sign corrected).

    Parameters
    ----------
    velocities, positions
        v and x, shape (n_bats, dim).
    best
        x*, shape (dim,).
    frequencies
        f, shape (n_bats,).

    Returns
    -------
    numpy.ndarray
        The new velocities, shape (n_bats, dim). The paper's printed (x_i - x*) repels the bats
        from x* (module docstring); this is the attracting form.
    """
    return velocities + (best[None, :] - positions) * frequencies[:, None]


def move(positions: np.ndarray, new_velocities: np.ndarray) -> np.ndarray:
    """Candidate positions x_i + v_i with the *new* velocities (Yang 2010 eq. 4)."""
    return positions + new_velocities


def local_walk(
    best: np.ndarray,
    mean_loudness: float,
    eps: np.ndarray,
    width: np.ndarray,
    walk_scale: float,
) -> np.ndarray:
    """Random walk around the best, x* + eps * mean(A) * walk_scale * width (Yang 2010 eq. 5).

    Parameters
    ----------
    best
        x*, shape (dim,).
    mean_loudness
        Mean loudness of the population, the paper's A^t.
    eps
        Draws from U[-1, 1], shape (m, dim) (one row per walking bat).
    width
        Box width upper - lower per coordinate, shape (dim,).
    walk_scale
        Step as a fraction of the box width at mean loudness 1.

    Returns
    -------
    numpy.ndarray
        Shape (m, dim); each coordinate j lies within mean_loudness * walk_scale * width_j of x*_j.
    """
    return best[None, :] + eps * (mean_loudness * walk_scale) * width[None, :]


def apply_bounds(
    candidates: np.ndarray, lower: np.ndarray, upper: np.ndarray, mode: str = "clip"
) -> np.ndarray:
    """Bring candidates back into the box [lower, upper].

    ``"clip"`` puts every coordinate outside the box on the nearest wall. ``"reflect"`` mirrors it
    at the wall it crossed, as often as needed (the coordinate is folded into the box with period
    2 (upper - lower)), so a bat that overshoots by s lands s inside the wall; an infinite
    coordinate is put on its wall.
    """
    if mode == "clip":
        return np.clip(candidates, lower, upper)
    if mode == "reflect":
        width = upper - lower
        with np.errstate(invalid="ignore"):  # inf mod w is NaN, replaced below
            folded = np.mod(candidates - lower, 2.0 * width)
        folded = lower + np.where(folded > width, 2.0 * width - folded, folded)
        # coordinates already inside are returned bit for bit (the fold would round them);
        # an infinite coordinate has no mirror image and goes to its wall
        inside = (candidates >= lower) & (candidates <= upper)
        folded = np.where(np.isfinite(candidates), folded, np.clip(candidates, lower, upper))
        return np.where(inside, candidates, folded)
    raise ValueError(f"unknown bound mode {mode!r}; expected one of {BOUND_MODES}")


def acceptance_mask(
    candidate_costs: np.ndarray, current_costs: np.ndarray, loudness: np.ndarray, uniforms: np.ndarray
) -> np.ndarray:
    """Which candidates the bats accept: rand < A_i and F(c_i) < F(x_i) (Yang 2010, Fig. 1).

    ``uniforms`` are the U[0, 1) draws, one per bat. A bat whose loudness is >= 1 always accepts an
    improvement; one that is not strictly better is never accepted.
    """
    return (uniforms < loudness) & (candidate_costs < current_costs)


def reduced_loudness(loudness: np.ndarray, alpha: float) -> np.ndarray:
    """Loudness after one acceptance, A_i <- alpha A_i (Yang 2010 eq. 6); k acceptances: alpha^k A_i^0."""
    return alpha * loudness


def pulse_rate_after_acceptance(initial_pulse_rate: np.ndarray, gamma: float, iteration: int) -> np.ndarray:
    """Pulse rate set on an acceptance at iteration t, r_i^0 (1 - exp(-gamma t)) (Yang 2010 eq. 6)."""
    return initial_pulse_rate * (1.0 - np.exp(-gamma * iteration))


# --------------------------------------------------------------------------------------------
# the optimiser
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatResult:
    """Outcome of :func:`bat_optimize`.

    Attributes
    ----------
    x
        Best position found, shape (dim,).
    cost
        Its cost.
    n_evaluations
        Objective values computed: n_bats * (n_iterations + 1).
    n_calls
        Objective calls: n_iterations + 1 (one per iteration, one for the initial population).
    best_cost_history, mean_loudness_history, mean_pulse_rate_history
        Shape (n_iterations + 1,): entry 0 after scoring the initial population, entry t after
        iteration t.
    n_accepted_history
        Shape (n_iterations + 1,): how many bats accepted their candidate at iteration t
        (entry 0 is 0).
    """

    x: np.ndarray
    cost: float
    n_evaluations: int
    n_calls: int
    best_cost_history: np.ndarray
    mean_loudness_history: np.ndarray
    mean_pulse_rate_history: np.ndarray
    n_accepted_history: np.ndarray


def _as_generator(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (np.random.SeedSequence, int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(rng)
    raise TypeError("rng must be a numpy.random.Generator, a SeedSequence or an int seed")


def _draw_range(rng: np.random.Generator, value, n_bats: int, name: str) -> np.ndarray:
    """Per-bat initial values: a ``(low, high)`` tuple is drawn uniformly; a scalar or (n_bats,) is taken."""
    if isinstance(value, tuple):
        if len(value) != 2 or not float(value[0]) <= float(value[1]):
            raise ValueError(f"{name}: a range must be a tuple (low, high) with low <= high, got {value!r}")
        low, high = float(value[0]), float(value[1])
        return low + (high - low) * rng.random(n_bats)
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n_bats, float(arr))
    if arr.shape == (n_bats,):
        return arr.copy()
    raise ValueError(
        f"{name}: expected a (low, high) tuple, a scalar or one value per bat, got shape {arr.shape}"
    )


def _evaluate(objective: Callable[[np.ndarray], np.ndarray], X: np.ndarray) -> np.ndarray:
    costs = np.asarray(objective(X.copy()), dtype=float)
    if costs.shape != (X.shape[0],):
        raise ValueError(
            f"objective must return one cost per bat, shape ({X.shape[0]},); got shape {costs.shape}"
        )
    return np.where(np.isnan(costs), np.inf, costs)


def bat_optimize(
    objective: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    *,
    rng,
    n_bats: int = 20,
    n_iterations: int = 100,
    f_min: float = 0.0,
    f_max: float = 2.0,
    alpha: float = 0.9,
    gamma: float = 0.9,
    initial_loudness=(1.0, 2.0),
    initial_pulse_rate=(0.0, 1.0),
    walk_scale: float = 0.01,
    bounds: str = "clip",
    initial_positions: np.ndarray | None = None,
    show_progress: bool = True,
) -> BatResult:
    """Minimise a batched objective over a box with the bat algorithm (Yang 2010; module docstring).

    Parameters
    ----------
    objective
        ``objective(X) -> costs`` with X of shape (n_bats, dim) and costs of shape (n_bats,).
        Called n_iterations + 1 times, always with the whole population. NaN costs count as +inf.
        For a cost averaged over S Monte Carlo samples, expand inside the objective, e.g.::

            def objective(X):                       # X: (n_bats, dim)
                runs = np.repeat(X, S, axis=0)      # (n_bats * S, dim), one batched run
                costs = simulate(runs, seeds=np.tile(sample_seeds, len(X)))
                return costs.reshape(len(X), S).mean(axis=1)

        Reusing the same sample seeds at every call (common random numbers) keeps the
        comparison between bats, and between iterations, fair.
    lower, upper
        Box bounds, shape (dim,) (scalars broadcast only together with ``initial_positions``);
        finite, lower < upper.
    rng
        ``numpy.random.Generator``, ``SeedSequence`` or int seed; the only source of randomness.
    n_bats, n_iterations
        Population size and number of iterations.
    f_min, f_max
        Frequency range of eq. (2); Yang uses [0, 2].
    alpha, gamma
        Loudness decay and pulse-rate growth of eq. (6); Yang uses 0.9 for both.
    initial_loudness, initial_pulse_rate
        A_i^0 and r_i^0: a ``(low, high)`` tuple drawn uniformly per bat (defaults [1, 2] and
        [0, 1]), a scalar for all bats, or an array of one value per bat.
    walk_scale
        Local-walk step as a fraction of the box width per coordinate, multiplied by the mean
        loudness (eq. 5 and module docstring).
    bounds
        ``"clip"`` (default) or ``"reflect"``; see :func:`apply_bounds`.
    initial_positions
        Optional (n_bats, dim) starting population (e.g. a hand-tuned gain set among random
        ones); by default uniform in the box.
    show_progress
        Open a progress task per iteration (default); :func:`wheelsim.tuning.optimisers.minimise`
        reports progress itself and turns this off.

    Returns
    -------
    BatResult
    """
    gen = _as_generator(rng)
    if initial_positions is not None:
        initial_positions = np.array(initial_positions, dtype=float, ndmin=2)
        dim = initial_positions.shape[1]
    else:
        shape = np.broadcast_shapes(np.shape(lower), np.shape(upper))
        if len(shape) != 1 or shape[0] < 1:
            raise ValueError("lower and upper must be 1-D arrays of the problem dimension")
        dim = shape[0]
    lower = np.broadcast_to(np.asarray(lower, dtype=float), (dim,)).copy()
    upper = np.broadcast_to(np.asarray(upper, dtype=float), (dim,)).copy()
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower < upper)):
        raise ValueError("bounds must be finite with lower < upper in every coordinate")
    if n_bats < 1 or n_iterations < 0:
        raise ValueError("need n_bats >= 1 and n_iterations >= 0")
    if not f_min <= f_max:
        raise ValueError("need f_min <= f_max")
    if not 0.0 < alpha <= 1.0 or not gamma >= 0.0:
        raise ValueError("need 0 < alpha <= 1 and gamma >= 0")
    if bounds not in BOUND_MODES:
        raise ValueError(f"unknown bound mode {bounds!r}; expected one of {BOUND_MODES}")
    width = upper - lower

    if initial_positions is None:
        x = lower + width * gen.random((n_bats, dim))
    else:
        if initial_positions.shape != (n_bats, dim):
            raise ValueError(f"initial_positions must have shape ({n_bats}, {dim})")
        x = apply_bounds(initial_positions, lower, upper, bounds)
    v = np.zeros((n_bats, dim))
    loudness = _draw_range(gen, initial_loudness, n_bats, "initial_loudness")
    r0 = _draw_range(gen, initial_pulse_rate, n_bats, "initial_pulse_rate")
    pulse_rate = r0.copy()

    cost = _evaluate(objective, x)
    i_best = int(np.argmin(cost))
    best_x, best_cost = x[i_best].copy(), float(cost[i_best])

    hist_best = np.empty(n_iterations + 1)
    hist_loud = np.empty(n_iterations + 1)
    hist_rate = np.empty(n_iterations + 1)
    hist_accepted = np.zeros(n_iterations + 1, dtype=int)
    hist_best[0], hist_loud[0], hist_rate[0] = best_cost, loudness.mean(), pulse_rate.mean()

    bar = progress.task("bat tuning", total=n_iterations, unit="generation") if show_progress else progress.Task(None, "")
    for t in range(1, n_iterations + 1):
        # fixed draw order per iteration, whatever the branch taken: beta, walk test, eps, accept
        freq = draw_frequencies(gen, n_bats, f_min, f_max)
        walk_test = gen.random(n_bats)
        eps = gen.uniform(-1.0, 1.0, (n_bats, dim))
        accept_test = gen.random(n_bats)

        v = update_velocities(v, x, best_x, freq)
        candidates = move(x, v)
        walking = walk_test > pulse_rate
        if np.any(walking):
            candidates[walking] = local_walk(best_x, float(loudness.mean()), eps[walking], width, walk_scale)
        candidates = apply_bounds(candidates, lower, upper, bounds)

        cand_cost = _evaluate(objective, candidates)
        accepted = acceptance_mask(cand_cost, cost, loudness, accept_test)
        x[accepted] = candidates[accepted]
        cost[accepted] = cand_cost[accepted]
        loudness[accepted] = reduced_loudness(loudness[accepted], alpha)
        pulse_rate[accepted] = pulse_rate_after_acceptance(r0[accepted], gamma, t)

        i_cand = int(np.argmin(cand_cost))
        if cand_cost[i_cand] < best_cost:
            best_x, best_cost = candidates[i_cand].copy(), float(cand_cost[i_cand])

        hist_best[t], hist_loud[t], hist_rate[t] = best_cost, loudness.mean(), pulse_rate.mean()
        hist_accepted[t] = int(np.count_nonzero(accepted))
        bar.update()
    bar.close()

    return BatResult(
        x=best_x,
        cost=best_cost,
        n_evaluations=n_bats * (n_iterations + 1),
        n_calls=n_iterations + 1,
        best_cost_history=hist_best,
        mean_loudness_history=hist_loud,
        mean_pulse_rate_history=hist_rate,
        n_accepted_history=hist_accepted,
    )
