"""benchmarks/tuners.py: its test functions have their known minima, its summary counts right, a quick run
keeps the equal-budget contract (nothing timed; the seed 000 part and the speed target run in the benchmark)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import rosen

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tuners():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    spec = importlib.util.spec_from_file_location("wheelsim_bench_tuners", ROOT / "benchmarks" / "tuners.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_functions_against_closed_forms_and_scipy(tuners):
    rng = np.random.default_rng(3)
    X = rng.uniform(-2, 2, (20, 6))
    np.testing.assert_allclose(tuners.rosenbrock(X), [rosen(x) for x in X], rtol=1e-13)
    k = rng.integers(-3, 4, (20, 6)).astype(float)  # integer points: cos(2 pi k) = 1
    np.testing.assert_allclose(tuners.rastrigin(k), np.sum(k**2, axis=1), atol=1e-9)
    m = np.repeat(rng.integers(1, 5, 20)[:, None], 6, axis=1).astype(float)  # (m, ..., m): f = 20 (1 - exp(-0.2 m))
    np.testing.assert_allclose(tuners.ackley(m), 20.0 * (1.0 - np.exp(-0.2 * m[:, 0])), rtol=1e-12)
    for name in tuners.FUNCTIONS:  # shifted: minimum 0 at o, inside the box, positive around it
        f, lo, hi, o = tuners.shifted(name, 6, seed=1)
        assert np.all((lo < o) & (o < hi))
        assert abs(f(o[None, :])[0]) < 1e-12
        assert np.all(f(o + rng.normal(0, 0.1, (10, 6))) > 0)
        assert not np.allclose(o, (lo + hi) / 2)


def test_summary_counts_evaluations_to_the_bats_median(tuners):
    def run(best_history):
        return {"best": best_history[-1], "evaluations": [10, 20, 30], "best_history": best_history,
                "n_nonfinite": 0, "wall_s": 0.0}

    runs = {"bat": [run([5.0, 4.0, 3.0]), run([5.0, 5.0, 4.0]), run([6.0, 6.0, 6.0])],  # median best 4.0
            "differential_evolution": [run([4.0, 1.0, 1.0]), run([3.9, 3.0, 2.0]), run([9.0, 9.0, 9.0])],
            "cmaes": [run([9.0, 9.0, 4.5]), run([9.0, 9.0, 9.0]), run([4.0, 4.0, 4.0])]}
    s = tuners.summarise(runs, budget=30)
    assert s["bat_median_best"] == 4.0
    de, cma, bat = (s["methods"][m] for m in ("differential_evolution", "cmaes", "bat"))
    assert de["evaluations_to_bat_median_best"] == [10, 10, None] and de["median_evaluations_to_bat_median_best"] == 10
    assert de["reaches_in_at_most_half_budget"] is True and de["seeds_reaching_within_half_budget"] == 2
    assert cma["evaluations_to_bat_median_best"] == [None, None, 10] and cma["median_evaluations_to_bat_median_best"] is None
    assert cma["reaches_in_at_most_half_budget"] is False
    assert bat["evaluations_to_bat_median_best"] == [20, 30, None] and bat["reaches_in_at_most_half_budget"] is None


def test_quick_run_on_the_functions(tuners, tmp_path):
    out = tmp_path / "tuners.json"
    assert tuners.main(["--quick", "--functions-only", "--seeds", "2", "--output", str(out), "--figures", str(tmp_path)]) == 0
    data = json.loads(out.read_text())
    budget = data["settings"]["budget"]
    assert {r["problem"] for r in data["results"]} == {f"{n}_6d" for n in tuners.FUNCTIONS}
    for r in data["results"]:
        for runs in r["runs"].values():
            for one in runs:  # equal budgets, used up; best so far never rises; never below the known minimum
                assert one["n_evaluations"] == budget and one["evaluations"][-1] == budget
                assert np.all(np.diff(one["best_history"]) <= 0)
                assert one["best"] >= 0.0
        assert (tmp_path / f"tuners_{r['problem']}.png").is_file()
    assert data["load_average_start"] and data["git"]["commit"]
