"""wheelsim.tuning.minimise: one interface to bat, differential evolution and CMA-ES.

Checked against closed-form minima of standard functions, the budget contract, +inf handling,
bitwise determinism, and scipy's own differential_evolution run with the same settings.
"""

import sys

import numpy as np
import pytest

from wheelsim.tuning.optimisers import METHODS, minimise


def sphere(X):
    return np.sum((X - 0.3) ** 2, axis=1)


def rosenbrock(X):
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


@pytest.mark.parametrize("method", METHODS)
def test_finds_the_sphere_minimum_within_the_budget(method):
    if method == "cmaes":
        pytest.importorskip("cma")
    res = minimise(sphere, [-5.0] * 3, [5.0] * 3, method=method, budget=1200, population=20, seed=1)
    assert res.n_evaluations <= 1200
    assert res.evaluations[-1] == res.n_evaluations
    # the best point is one that was evaluated, and it is near the closed-form minimum x = 0.3
    assert res.cost == pytest.approx(float(sphere(res.x[None])[0]), abs=0)
    assert np.max(np.abs(res.x - 0.3)) < 0.2
    assert np.all(np.diff(res.best_history) <= 0)  # best so far never gets worse


@pytest.mark.parametrize("method", METHODS)
def test_same_seed_same_result_bitwise_other_seed_differs(method):
    if method == "cmaes":
        pytest.importorskip("cma")
    a = minimise(rosenbrock, [-2.0] * 4, [2.0] * 4, method=method, budget=400, population=20, seed=5)
    b = minimise(rosenbrock, [-2.0] * 4, [2.0] * 4, method=method, budget=400, population=20, seed=5)
    c = minimise(rosenbrock, [-2.0] * 4, [2.0] * 4, method=method, budget=400, population=20, seed=6)
    assert np.array_equal(a.x, b.x) and a.cost == b.cost
    assert np.array_equal(a.best_history, b.best_history)
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("method", METHODS)
def test_diverging_candidates_score_inf_are_counted_and_never_stop_the_search(method):
    if method == "cmaes":
        pytest.importorskip("cma")
    seen = {"inf": 0, "n": 0}

    def half_diverge(X):  # every candidate with x0 > 1 "diverges": NaN or inf
        out = sphere(X)
        bad = X[:, 0] > 1.0
        out[bad] = np.where(np.arange(bad.sum()) % 2 == 0, np.nan, np.inf)
        seen["inf"] += int(bad.sum())
        seen["n"] += len(X)
        return out

    res = minimise(half_diverge, [-5.0] * 2, [5.0] * 2, method=method, budget=600, population=20, seed=2)
    assert res.n_nonfinite == seen["inf"] > 0
    assert res.n_evaluations == seen["n"]
    assert np.isfinite(res.cost) and res.x[0] <= 1.0
    assert sum(g.n_nonfinite for g in res.history) == res.n_nonfinite


def test_differential_evolution_is_scipys_with_the_same_settings():
    """Our wrapper adds counting only: scipy called directly with the same init and generator agrees bitwise."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    lo, hi, pop, budget, seed = np.full(3, -2.0), np.full(3, 2.0), 10, 200, 11
    ours = minimise(rosenbrock, lo, hi, method="differential_evolution", budget=budget, population=pop, seed=seed)
    gen = np.random.default_rng(seed)
    init = qmc.scale(qmc.LatinHypercube(d=3, rng=gen).random(pop), lo, hi)
    ref = differential_evolution(lambda x: rosenbrock(np.asarray(x).T), list(zip(lo, hi)), init=init,
                                 maxiter=budget // pop - 1, popsize=1, tol=0.0, atol=0.0, polish=False,
                                 vectorized=True, updating="deferred", rng=gen)
    assert ours.cost == ref.fun
    assert np.array_equal(ours.x, ref.x)
    assert ours.n_evaluations == budget  # (maxiter + 1) generations of pop members


def test_bat_is_bat_optimize_with_the_same_start():
    from wheelsim.tuning import bat_optimize

    ours = minimise(sphere, [-5.0] * 2, [5.0] * 2, method="bat", budget=300, population=15, seed=4)
    gen = np.random.default_rng(4)
    x_init = -5.0 + 10.0 * gen.random((15, 2))
    ref = bat_optimize(sphere, [-5.0] * 2, [5.0] * 2, rng=gen, n_bats=15, n_iterations=19, initial_positions=x_init)
    assert ours.cost == ref.cost and np.array_equal(ours.x, ref.x)
    assert ours.n_evaluations == ref.n_evaluations == 300


@pytest.mark.parametrize("method", METHODS)
def test_x0_is_evaluated_first(method):
    if method == "cmaes":
        pytest.importorskip("cma")
    x0 = np.array([0.3, 0.3])
    # one generation only: x0 must be in it. DE and CMA-ES keep their members in the unit cube: x0 comes back to rounding
    res = minimise(sphere, [-5.0] * 2, [5.0] * 2, method=method, budget=20, population=20, seed=0, x0=x0)
    assert res.cost < 1e-28 and np.allclose(res.x, x0, rtol=0, atol=1e-14)


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="unknown optimiser 'nelder'.*bat, differential_evolution, cmaes"):
        minimise(sphere, [0.0], [1.0], method="nelder", budget=10, population=5, seed=0)
    with pytest.raises(ValueError, match="lower < upper"):
        minimise(sphere, [1.0], [0.0], budget=10, population=5, seed=0)
    with pytest.raises(ValueError, match="budget >= population"):
        minimise(sphere, [0.0], [1.0], budget=4, population=5, seed=0)
    with pytest.raises(ValueError, match="at least 5"):
        minimise(sphere, [0.0], [1.0], method="differential_evolution", budget=40, population=4, seed=0)
    with pytest.raises(ValueError, match="option 'popsize' .*"):
        minimise(sphere, [0.0], [1.0], method="differential_evolution", budget=40, population=5, seed=0,
                 options={"popsize": 3})
    with pytest.raises(ValueError, match="option 'sigma0' is not a setting of bat"):
        minimise(sphere, [0.0], [1.0], budget=40, population=5, seed=0, options={"sigma0": 0.3})
    with pytest.raises(ValueError, match="seed must be >= 0"):
        minimise(sphere, [0.0], [1.0], budget=40, population=5, seed=-1)
    with pytest.raises(ValueError, match="one cost per candidate"):
        minimise(lambda X: np.zeros(3), [0.0], [1.0], budget=40, population=5, seed=0)


def test_cmaes_options_that_would_break_the_budget_or_the_box_are_refused():
    pytest.importorskip("cma")
    for name, value in (("popsize", 40), ("maxfevals", 10**6), ("bounds", [-1.0, 2.0])):
        with pytest.raises(ValueError, match=f"option '{name}' is set by the tuning section"):
            minimise(sphere, [0.0] * 2, [1.0] * 2, method="cmaes", budget=40, population=5, seed=0, options={name: value})
    res = minimise(sphere, [0.0] * 2, [1.0] * 2, method="cmaes", budget=40, population=5, seed=0,
                   options={"sigma0": 0.2, "CMA_active": False})  # a cma option passes through
    assert res.n_evaluations == 40


def test_cmaes_without_the_package_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)  # import cma now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'wheelsim\[cma\]'"):
        minimise(sphere, [0.0], [1.0], method="cmaes", budget=40, population=5, seed=0)
