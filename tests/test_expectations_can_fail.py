"""Issue 9, part 4: for each kind of expectation, a deliberately wrong model or config makes a row FAIL.

Each case runs a shipped config through the real machinery (``load_scenario`` + ``run_scenario`` +
``check_expectations``), once as shipped (every row of the kind must pass, or at least the named one)
and once broken (at least one row of that kind must fail). Cheap configs and fewer Monte Carlo runs keep
it fast: seed 001's signal filtering at 2 evaluation runs (its design tests, hence R and K_inf, do not
depend on that count), seed 002's interval check at 20 runs, seed 001's motor identification at its
shipped bench.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelsim.scenario import check_expectations, load_scenario, run_scenario

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FILTERING = ["monte_carlo.runs=2"]


def _rows(name: str, overrides: list[str] | None = None) -> list:
    return check_expectations(run_scenario(load_scenario(CONFIGS / f"{name}.yaml", overrides or [])))


def _of(rows, basis: str, metric: str | None = None) -> list:
    out = [r for r in rows if r.expectation.basis == basis and (metric is None or r.expectation.metric == metric)]
    assert out, f"no {basis} row{'' if metric is None else ' on ' + metric}"
    return out


@pytest.fixture(scope="module")
def filtering_as_shipped():
    return _rows("seed001_signal_filtering", FILTERING)


def test_paper_rows_fail_with_a_wrong_filter_tuning(filtering_as_shipped):
    """The seed's claim (the Kalman filter beats the first-order one on current) fails when the filter is
    told a process variance 100 times the seed's 0.05 A^2: K_inf -> 0.9, it then smooths less than alpha."""
    assert all(r.passed for r in _of(filtering_as_shipped, "paper"))
    broken = _rows("seed001_signal_filtering", FILTERING + ["filters.current_process_variance=5.0"])
    failed = [r.expectation.metric for r in _of(broken, "paper") if not r.passed]
    assert "current.steady_kf_rmse_over_lowpass_rmse" in failed


def test_closed_form_rows_fail_with_a_wrong_filter_constant(filtering_as_shipped):
    """speed.lowpass_lag = (1 - alpha)/alpha T_s + T_s/2 for tau = 0.0674 s; a filter built with tau = 0.2 s lags 0.2 s."""
    assert all(r.passed for r in _of(filtering_as_shipped, "closed_form", "speed.lowpass_lag"))
    broken = _rows("seed001_signal_filtering", FILTERING + ["filters.lowpass_time_constant=0.2"])
    assert not any(r.passed for r in _of(broken, "closed_form", "speed.lowpass_lag"))


def test_second_method_rows_fail_with_a_wrong_riccati_solution(filtering_as_shipped, monkeypatch):
    """K_inf from the library's closed form against scipy's discrete Riccati solver: a library that forgot the
    prediction step (K = Q / (Q + R)) fails."""
    assert all(r.passed for r in _of(filtering_as_shipped, "second_method"))
    import wheelsim.experiments.signal_filtering as sf

    monkeypatch.setattr(sf, "steady_state_gain", lambda q, r: q / (q + r))
    broken = _rows("seed001_signal_filtering", FILTERING)
    assert not any(r.passed for r in _of(broken, "second_method"))


def test_invariant_rows_fail_with_an_observer_told_too_small_a_disturbance_bound(monkeypatch):
    """Containment lower <= x <= upper is guaranteed only for the bounds the observer is told; one told half
    the true |w| <= 0.5 loses the truth (the disturbances go bang-bang at the true bounds)."""
    shipped = _rows("seed002_interval_check", ["monte_carlo.runs=20"])
    assert all(r.passed for r in _of(shipped, "invariant"))
    import wheelsim.experiments.seed002_interval_check as ic

    build = ic.build_designs

    def told_half(system, designs):
        return build(system.model_copy(update={"w_bound": [0.5 * w for w in system.w_bound]}), designs)

    monkeypatch.setattr(ic, "build_designs", told_half)
    broken = _rows("seed002_interval_check", ["monte_carlo.runs=20"])
    assert not all(r.passed for r in _of(broken, "invariant"))


def test_consistency_rows_fail_with_other_motor_constants():
    """Table 1's B is eq. (6) with the effective constants inferred from that table (a self-check, to 0.01 %);
    a 2 % different armature resistance breaks it, while the bench's own B recovery (closed form) still holds."""
    shipped = _rows("seed001_motor_identification")
    assert all(r.passed for r in _of(shipped, "consistency"))
    broken = _rows("seed001_motor_identification", ["motor.resistance=1.994"])
    assert not any(r.passed for r in _of(broken, "consistency"))
    assert all(r.passed for r in _of(broken, "closed_form", "identification.B_recovery_error_pct"))
