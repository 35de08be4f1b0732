"""Bat algorithm (Yang 2010, sign-corrected): each update equation, the optimiser's contracts, and
benchmarks against known minima and scipy's differential evolution at the same budget.

Run with ``-s`` to see the benchmark lines (bat algorithm vs differential evolution).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import differential_evolution

import wheelsim.tuning.bat as bat_module
from wheelsim.tuning.bat import (
    acceptance_mask,
    apply_bounds,
    bat_optimize,
    draw_frequencies,
    local_walk,
    move,
    pulse_rate_after_acceptance,
    reduced_loudness,
    update_velocities,
)

# --------------------------------------------------------------------------------------------
# benchmark functions, batched: X (n, d) -> (n,)
# --------------------------------------------------------------------------------------------


def sphere(X):
    return np.sum(X**2, axis=1)


def rosenbrock(X):
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def ackley(X):
    d = X.shape[1]
    return (
        -20.0 * np.exp(-0.2 * np.sqrt(np.sum(X**2, axis=1) / d))
        - np.exp(np.sum(np.cos(2.0 * np.pi * X), axis=1) / d)
        + 20.0
        + np.e
    )


class Recorder:
    """Wraps a batched objective; keeps every batch it was called with and the costs it gave."""

    def __init__(self, func):
        self.func = func
        self.batches: list[np.ndarray] = []
        self.costs: list[np.ndarray] = []

    def __call__(self, X):
        self.batches.append(np.array(X, copy=True))
        c = np.asarray(self.func(X), dtype=float)
        self.costs.append(c.copy())
        return c


def decreasing_cost(X):
    """Every call is strictly better than every earlier one: every candidate improves."""
    decreasing_cost.calls += 1
    return np.full(X.shape[0], -float(decreasing_cost.calls))


# --------------------------------------------------------------------------------------------
# eq. (2): frequency
# --------------------------------------------------------------------------------------------


def test_frequencies_fill_the_range_and_stay_in_it():
    f = draw_frequencies(np.random.default_rng(0), 100_000, 0.5, 2.0)
    assert f.shape == (100_000,)
    assert f.min() >= 0.5 and f.max() <= 2.0
    # uniform on [0.5, 2]: mean 1.25, extremes reached to within a hair
    assert abs(f.mean() - 1.25) < 0.01
    assert f.min() < 0.501 and f.max() > 1.999


def test_frequency_redrawn_for_every_bat_every_iteration(monkeypatch):
    drawn = []
    original = bat_module.draw_frequencies

    def spy(rng, n_bats, f_min, f_max):
        f = original(rng, n_bats, f_min, f_max)
        drawn.append(f)
        return f

    monkeypatch.setattr(bat_module, "draw_frequencies", spy)
    bat_optimize(sphere, -np.ones(3), np.ones(3), rng=1, n_bats=7, n_iterations=5)
    assert len(drawn) == 5
    table = np.array(drawn)  # (iterations, bats)
    assert table.shape == (5, 7)
    # fresh values: no bat keeps its frequency from one iteration to the next (mealpy's bug)
    assert np.all(np.diff(table, axis=0) != 0.0)


# --------------------------------------------------------------------------------------------
# eqs. (3)-(4): flight, sign corrected
# --------------------------------------------------------------------------------------------


def test_velocity_and_position_update_hand_computed():
    x = np.array([[0.5, 1.0], [-1.0, 0.0]])
    v = np.array([[1.0, -2.0], [0.0, 0.0]])
    best = np.array([2.0, -1.0])
    f = np.array([0.5, 2.0])
    v_new = update_velocities(v, x, best, f)
    # bat 0: [1 + (2 - 0.5) 0.5, -2 + (-1 - 1) 0.5]; bat 1: [0 + (2 + 1) 2, 0 + (-1 - 0) 2]
    np.testing.assert_array_equal(v_new, [[1.75, -3.0], [6.0, -2.0]])
    # the move uses the new velocity
    np.testing.assert_array_equal(move(x, v_new), [[2.25, -2.0], [5.0, -2.0]])
    # inputs untouched (pure functions)
    np.testing.assert_array_equal(v, [[1.0, -2.0], [0.0, 0.0]])


@settings(max_examples=200, deadline=None)
@given(
    x=st.lists(st.floats(-100, 100), min_size=3, max_size=3),
    best=st.lists(st.floats(-100, 100), min_size=3, max_size=3),
    f=st.floats(1e-3, 2.0 - 1e-3),
)
def test_bat_at_rest_moves_toward_best_along_the_line(x, best, f):
    x = np.array([x])
    best = np.array(best)
    d0 = np.linalg.norm(x[0] - best)
    if d0 < 1e-6:
        return
    new = move(x, update_velocities(np.zeros_like(x), x, best, np.array([f])))[0]
    # on the line through x and x*: new - x* = (1 - f)(x - x*)
    np.testing.assert_allclose(new - best, (1.0 - f) * (x[0] - best), rtol=1e-9, atol=1e-9 * d0)
    assert np.linalg.norm(new - best) < d0


def test_printed_sign_repels_corrected_sign_does_not():
    """Module docstring claim: per coordinate (d, v) -> M (d, v) with d = x - x*."""
    for f in (0.1, 0.5, 1.0, 1.9):
        printed = np.array([[1.0 + f, 1.0], [f, 1.0]])
        corrected = np.array([[1.0 - f, 1.0], [-f, 1.0]])
        lam = np.abs(np.linalg.eigvals(printed))
        assert lam.max() == pytest.approx((2.0 + f + np.sqrt(f * f + 4.0 * f)) / 2.0)
        assert lam.max() > 1.0
        np.testing.assert_allclose(np.abs(np.linalg.eigvals(corrected)), 1.0, rtol=1e-12)
        # the matrices are what the update functions do, one step of one coordinate
        d, v = 0.7, -0.2
        new_v = update_velocities(np.array([[v]]), np.array([[d]]), np.array([0.0]), np.array([f]))
        new_d = move(np.array([[d]]), new_v)
        np.testing.assert_allclose([new_d[0, 0], new_v[0, 0]], corrected @ [d, v], rtol=1e-14)


# --------------------------------------------------------------------------------------------
# eq. (5): local walk
# --------------------------------------------------------------------------------------------


def test_local_walk_stays_within_its_radius_and_reaches_it():
    rng = np.random.default_rng(3)
    best = np.array([1.0, -2.0, 0.5])
    width = np.array([2.0, 10.0, 0.1])
    eps = rng.uniform(-1.0, 1.0, (20_000, 3))
    walk = local_walk(best, 0.4, eps, width, 0.05)
    radius = 0.4 * 0.05 * width
    ratio = np.abs(walk - best) / radius
    assert ratio.max() <= 1.0 + 1e-12
    assert ratio.max() > 0.999  # the whole cube is used, not a smaller one
    np.testing.assert_allclose(walk.mean(axis=0), best, atol=0.02 * radius.max())


def test_every_walk_candidate_is_near_the_best_of_the_previous_call():
    # r0 = 0 keeps r = 0: every bat walks at every iteration
    rec = Recorder(sphere)
    lower, upper = -np.full(4, 3.0), np.full(4, 5.0)
    res = bat_optimize(
        rec, lower, upper, rng=11, n_bats=9, n_iterations=30, initial_pulse_rate=0.0, walk_scale=0.02
    )
    assert np.all(res.mean_pulse_rate_history == 0.0)
    best_cost, best_x = np.inf, None
    for t, (X, c) in enumerate(zip(rec.batches, rec.costs)):
        if t > 0:
            radius = res.mean_loudness_history[t - 1] * 0.02 * (upper - lower)
            assert np.all(np.abs(X - best_x) <= radius * (1 + 1e-12))
        i = int(np.argmin(c))
        if c[i] < best_cost:
            best_cost, best_x = c[i], X[i].copy()


# --------------------------------------------------------------------------------------------
# eq. (6) and acceptance
# --------------------------------------------------------------------------------------------


def test_loudness_and_pulse_rate_schedules_closed_form():
    a0, r0 = np.array([1.0, 1.7]), np.array([0.3, 0.9])
    a = a0.copy()
    for k in range(1, 25):
        a = reduced_loudness(a, 0.9)
        np.testing.assert_allclose(a, 0.9**k * a0, rtol=1e-12)
    for t in (1, 2, 5, 40):
        np.testing.assert_allclose(pulse_rate_after_acceptance(r0, 0.9, t), r0 * (1 - np.exp(-0.9 * t)))


def test_schedules_inside_the_optimiser_when_every_candidate_is_accepted():
    # A0 = 2, alpha = 0.9: rand < A holds surely while A >= 1, i.e. for the first 7 acceptances
    decreasing_cost.calls = 0
    res = bat_optimize(
        decreasing_cost, np.zeros(2), np.ones(2), rng=0, n_bats=6, n_iterations=7,
        initial_loudness=2.0, initial_pulse_rate=0.5, alpha=0.9, gamma=0.9,
    )
    t = np.arange(8)
    np.testing.assert_array_equal(res.n_accepted_history, [0] + [6] * 7)
    np.testing.assert_allclose(res.mean_loudness_history, 2.0 * 0.9**t, rtol=1e-12)
    np.testing.assert_allclose(res.mean_pulse_rate_history[1:], 0.5 * (1 - np.exp(-0.9 * t[1:])), rtol=1e-12)
    assert res.mean_pulse_rate_history[0] == 0.5


def test_acceptance_rule_needs_strict_improvement():
    loud = np.full(4, 5.0)  # rand < A surely
    u = np.array([0.0, 0.5, 0.9, 0.99])
    assert not acceptance_mask(np.array([1.0, 2.0, 3.0, 4.0]), np.array([1.0, 1.0, 3.0, 2.0]), loud, u).any()
    np.testing.assert_array_equal(
        acceptance_mask(np.array([0.5, 1.0, 2.9, -np.inf]), np.array([1.0, 1.0, 3.0, 2.0]), loud, u),
        [True, False, True, True],
    )
    # and loudness gates an improvement
    np.testing.assert_array_equal(
        acceptance_mask(np.zeros(4), np.ones(4), np.array([0.1, 0.1, 0.95, 0.95]), u), [True, False, True, False]
    )


def test_nothing_accepted_when_nothing_improves():
    res = bat_optimize(
        lambda X: np.ones(X.shape[0]), -np.ones(3), np.ones(3), rng=4, n_bats=10, n_iterations=50
    )
    assert res.n_accepted_history.sum() == 0
    assert np.all(res.mean_loudness_history == res.mean_loudness_history[0])
    assert np.all(res.mean_pulse_rate_history == res.mean_pulse_rate_history[0])


def test_improvements_accepted_with_probability_loudness():
    # alpha = 1 keeps A = 0.3; every candidate improves; acceptances ~ Binomial(N, 0.3)
    decreasing_cost.calls = 0
    n_bats, n_iter, a = 50, 400, 0.3
    res = bat_optimize(
        decreasing_cost, np.zeros(2), np.ones(2), rng=2024, n_bats=n_bats, n_iterations=n_iter,
        initial_loudness=a, alpha=1.0,
    )
    n = n_bats * n_iter
    rate = res.n_accepted_history.sum() / n
    sigma = np.sqrt(a * (1 - a) / n)  # 0.0032
    assert abs(rate - a) < 4 * sigma, rate


# --------------------------------------------------------------------------------------------
# bounds
# --------------------------------------------------------------------------------------------


def test_apply_bounds_hand_values():
    lo, hi = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    c = np.array([[1.2, -1.5], [-0.3, 0.25], [2.5, 4.5], [3.2, -7.0]])
    np.testing.assert_allclose(apply_bounds(c, lo, hi, "clip"), [[1.0, -1.0], [0.0, 0.25], [1.0, 1.0], [1.0, -1.0]])
    # reflect: mirrored at the wall crossed, folded as often as needed (period 2 * width)
    np.testing.assert_allclose(
        apply_bounds(c, lo, hi, "reflect"), [[0.8, -0.5], [0.3, 0.25], [0.5, 0.5], [0.8, 1.0]], atol=1e-12
    )
    np.testing.assert_array_equal(apply_bounds(np.array([[np.inf, -np.inf]]), lo, hi, "reflect"), [[1.0, -1.0]])
    inside = np.array([[0.0, -1.0], [1.0, 1.0], [0.3, 0.2]])
    np.testing.assert_array_equal(apply_bounds(inside, lo, hi, "reflect"), inside)
    with pytest.raises(ValueError, match="bound mode"):
        apply_bounds(c, lo, hi, "wrap")


@pytest.mark.parametrize("mode", ["clip", "reflect"])
def test_no_candidate_leaves_the_box(mode):
    # the minimum lies far outside the box, so bats press against the walls
    rec = Recorder(lambda X: np.sum((X - 10.0) ** 2, axis=1))
    lower, upper = np.array([-1.0, 0.0, -3.0]), np.array([1.0, 0.5, 3.0])
    res = bat_optimize(rec, lower, upper, rng=5, n_bats=15, n_iterations=200, bounds=mode, walk_scale=0.5)
    X = np.concatenate(rec.batches)
    assert np.all(X >= lower) and np.all(X <= upper)
    assert np.all(res.x >= lower) and np.all(res.x <= upper)
    # the best is at the upper corner (clipping puts candidates on it), or near it (reflecting)
    if mode == "clip":
        np.testing.assert_array_equal(res.x, upper)
    else:
        assert np.all(upper - res.x < 0.1 * (upper - lower))


# --------------------------------------------------------------------------------------------
# reproducibility and the batch contract
# --------------------------------------------------------------------------------------------


def run(seed, **kw):
    return bat_optimize(ackley, -np.full(5, 5.0), np.full(5, 5.0), rng=seed, n_bats=12, n_iterations=60, **kw)


def test_same_seed_bitwise_identical_different_seed_different():
    a, b = run(7), run(np.random.default_rng(7))
    for name in ("best_cost_history", "mean_loudness_history", "mean_pulse_rate_history", "n_accepted_history"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert a.x.tobytes() == b.x.tobytes() and a.cost == b.cost
    c = run(8)
    assert not np.array_equal(a.best_cost_history, c.best_cost_history)
    assert not np.array_equal(a.x, c.x)
    # a Generator is consumed, not copied: two runs from one generator differ
    g = np.random.default_rng(7)
    assert not np.array_equal(run(g).x, run(g).x)


def test_objective_called_once_per_iteration_with_the_whole_population():
    rec = Recorder(sphere)
    res = bat_optimize(rec, -np.ones(4), np.ones(4), rng=0, n_bats=13, n_iterations=21)
    assert len(rec.batches) == 22 == res.n_calls
    assert all(X.shape == (13, 4) for X in rec.batches)
    assert res.n_evaluations == 13 * 22
    assert res.best_cost_history.shape == res.mean_loudness_history.shape == (22,)
    # best-so-far is monotone and equals the minimum of every cost returned so far
    np.testing.assert_array_equal(res.best_cost_history, np.minimum.accumulate([c.min() for c in rec.costs]))
    assert res.cost == res.best_cost_history[-1] == sphere(res.x[None])[0]


def test_monte_carlo_objective_expands_inside_one_call():
    """The documented recipe: bats x samples in one batch, common random numbers, mean cost."""
    n_samples = 8
    offsets = np.random.default_rng(99).normal(0.0, 0.05, (n_samples, 3))  # fixed: common random numbers
    inner_shapes = []

    def noisy_batch(runs, sample_index):  # stands for one batched simulation
        inner_shapes.append(runs.shape)
        return np.sum((runs + offsets[sample_index]) ** 2, axis=1)

    def objective(X):
        runs = np.repeat(X, n_samples, axis=0)
        sample_index = np.tile(np.arange(n_samples), X.shape[0])
        return noisy_batch(runs, sample_index).reshape(X.shape[0], n_samples).mean(axis=1)

    res = bat_optimize(objective, -np.ones(3), np.ones(3), rng=3, n_bats=10, n_iterations=300)
    assert inner_shapes == [(10 * n_samples, 3)] * 301
    # the mean cost is minimal at minus the mean offset
    np.testing.assert_allclose(res.x, -offsets.mean(axis=0), atol=0.02)


def test_nan_costs_never_win_and_bad_shapes_raise():
    def half_nan(X):
        c = sphere(X)
        c[::2] = np.nan
        return c

    res = bat_optimize(half_nan, -np.ones(2), np.ones(2), rng=1, n_bats=6, n_iterations=20)
    assert np.isfinite(res.cost) and np.all(np.isfinite(res.best_cost_history))
    with pytest.raises(ValueError, match="one cost per bat"):
        bat_optimize(lambda X: np.zeros((X.shape[0], 1)), -np.ones(2), np.ones(2), rng=1)


def test_initial_positions_are_the_first_batch():
    rec = Recorder(sphere)
    x0 = np.linspace(-1, 1, 8).reshape(4, 2)
    bat_optimize(rec, -np.ones(2), np.ones(2), rng=0, n_bats=4, n_iterations=1, initial_positions=x0)
    np.testing.assert_array_equal(rec.batches[0], x0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(lower=np.ones(2), upper=np.ones(2)), "lower < upper"),
        (dict(lower=-np.ones(2), upper=np.array([1.0, np.inf])), "finite"),
        (dict(bounds="bounce"), "bound mode"),
        (dict(f_min=2.0, f_max=1.0), "f_min"),
        (dict(alpha=0.0), "alpha"),
        (dict(initial_loudness=(2.0, 1.0)), "low <= high"),
        (dict(initial_pulse_rate=np.ones(3)), "one value per bat"),
        (dict(initial_positions=np.zeros((3, 2))), "initial_positions"),
    ],
)
def test_bad_settings_raise(kwargs, match):
    args = dict(lower=-np.ones(2), upper=np.ones(2), rng=0, n_bats=5, n_iterations=2) | kwargs
    with pytest.raises(ValueError, match=match):
        bat_optimize(sphere, **args)


def test_rng_must_be_explicit():
    with pytest.raises(TypeError, match="Generator"):
        bat_optimize(sphere, -np.ones(2), np.ones(2), rng=None)


# --------------------------------------------------------------------------------------------
# benchmarks in 10-D, against differential evolution at the same number of evaluations
# --------------------------------------------------------------------------------------------


def de_same_budget(func, lower, upper, n_bats, n_iterations, seed):
    """scipy's DE with a population of n_bats and n_iterations generations, evaluations counted here.

    (With ``vectorized=True`` scipy's own ``nfev`` counts calls, not evaluations.) DE may stop
    early when its whole population has one cost; it then used fewer evaluations, never more.
    """
    dim = len(lower)
    count = [0]

    def batched(xt):  # scipy passes (dim, S)
        X = np.atleast_2d(xt.T)
        count[0] += X.shape[0]
        return func(X)

    r = differential_evolution(
        batched, list(zip(lower, upper)), popsize=n_bats // dim, maxiter=n_iterations, tol=0.0, atol=0.0,
        polish=False, seed=seed, vectorized=True, updating="deferred", init="random",
    )
    return r.fun, count[0]


def compare(name, func, lower, upper, n_bats, n_iterations, seed, **kw):
    res = bat_optimize(func, lower, upper, rng=seed, n_bats=n_bats, n_iterations=n_iterations, **kw)
    de_cost, de_evals = de_same_budget(func, lower, upper, n_bats, n_iterations, seed)
    assert de_evals <= res.n_evaluations
    print(f"\n{name} 10-D seed {seed}: bat {res.cost:.3g} ({res.n_evaluations} evals)  "
          f"differential_evolution {de_cost:.3g} ({de_evals} evals)")
    return res


def test_sphere_10d():
    lo, hi = np.full(10, -5.12), np.full(10, 5.12)
    res = compare("sphere", sphere, lo, hi, n_bats=40, n_iterations=1000, seed=0)
    # over seeds 0..19 the final cost is 1.3e-4 median, 2.9e-4 worst (docs/bat_algorithm.md)
    assert res.cost < 1e-3
    assert np.max(np.abs(res.x)) < 0.03


def test_rosenbrock_10d():
    lo, hi = np.full(10, -5.0), np.full(10, 10.0)
    results = [
        compare("rosenbrock", rosenbrock, lo, hi, n_bats=40, n_iterations=2500, seed=s) for s in (0, 1, 2)
    ]
    costs = np.array([r.cost for r in results])
    # every run finds the curved valley (random points cost ~1e5-1e6); some stall near the local
    # minimum close to x1 = -1 (cost ~4): seed 0 ends at 6.7. The best run is in the global basin
    # (x1 near +1), its last coordinates still lagging down the valley (x10 ~ 0.4 at cost 0.18).
    assert np.all(costs < 10.0)
    best = results[int(np.argmin(costs))]
    assert best.cost < 0.5
    assert abs(best.x[0] - 1.0) < 0.05


def test_ackley_10d():
    lo, hi = np.full(10, -32.768), np.full(10, 32.768)
    res = compare("ackley", ackley, lo, hi, n_bats=100, n_iterations=1500, seed=0, walk_scale=0.05, alpha=0.7)
    # inside the global basin: the nearest local minima (one coordinate at +-1) cost about 1.2;
    # over seeds 0..19 the final cost is 0.047 median, 0.14 worst
    assert res.cost < 0.5
    assert np.max(np.abs(res.x)) < 0.1


def test_niapy_bat_reaches_the_sphere_minimum_too():
    """Cross-check with NiaPy's BatAlgorithm, if installed (DESIGN.md: never a dependency).

    NiaPy 2.7.1 (niapy/algorithms/basic/ba.py) inverts both random tests of Yang's pseudo-code: it
    takes the local walk when rand < r (Yang: rand > r) and accepts when rand > A (Yang: rand < A);
    it also flies with the printed, repelling (x_i - x*) and keeps one loudness for all bats. So
    the two are not expected to follow the same path; only both reaching the minimum is checked.
    """
    niapy = pytest.importorskip("niapy")
    from niapy.algorithms.basic import BatAlgorithm
    from niapy.problems import Sphere
    from niapy.task import Task

    n_bats, n_iterations = 40, 1000
    task = Task(problem=Sphere(dimension=10, lower=-5.12, upper=5.12), max_evals=n_bats * (n_iterations + 1))
    _, niapy_cost = BatAlgorithm(population_size=n_bats, seed=0).run(task)
    ours = bat_optimize(
        sphere, np.full(10, -5.12), np.full(10, 5.12), rng=0, n_bats=n_bats, n_iterations=n_iterations
    )
    print(f"\nsphere 10-D: ours {ours.cost:.3g}, NiaPy {niapy.__version__} {niapy_cost:.3g}")
    assert ours.cost < 1e-3
    assert niapy_cost < 1e-3
