"""Seed 002 check case (Wang, Lim & Shen 2018) through ``loop: seed002_interval_check``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelsim.scenario.runner import load_scenario, run_scenario

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "seed002_interval_check.yaml"


def test_check_case_contains_the_truth_and_widths_match_the_closed_form():
    scenario = load_scenario(CONFIG, ["monte_carlo.runs=12", "steps=200"])
    outcome = run_scenario(scenario)
    m = outcome.metrics
    assert "cooperative.margin" not in m  # cannot be built: the result says why
    assert "column 2 of A - L C" in outcome.results["check"].meta["failed_designs"]["cooperative"]
    for design in ("transformation", "tnl", "bank"):
        assert np.all(m[f"{design}.margin"] >= 0.0), design
    # designs 2 and 3: the width recursion does not depend on the data, so the simulated steady
    # width equals (I - |R|)^-1 (...) mapped by |S| exactly, up to the transient's remainder
    for design in ("transformation", "tnl"):
        for i in (1, 2):
            assert np.allclose(m[f"{design}.width_x{i}"], m[f"{design}.steady_width_x{i}"], rtol=1e-6)
    # the bank is never wider than its narrowest member's closed form
    for i in (1, 2):
        assert np.all(m[f"bank.width_x{i}"] <= m[f"bank.steady_width_x{i}"] * (1 + 1e-9))


def test_design2_reuses_design1s_gain_where_one_exists_and_the_bank_holds_it():
    """The issue's fair baseline: where a cooperative gain exists, design 2 is built with it (R = A - L C, P = I)."""
    from wheelsim.experiments.seed002_interval_check import DesignSection, SystemSection, build_designs

    system = SystemSection(time="discrete", A=[[0.3, 0.2], [0.1, 0.4]], B=[[1.0, 0.0], [0.0, 1.0]], C=[[1.0, 0.0]],
                           D=[[1.0, 0.0], [0.0, 1.0]], w_bound=[0.1, 0.1], v_bound=[0.05], x0_box=[[-1, -1], [1, 1]])
    built, failed = build_designs(system, DesignSection(poles=[0.2, 0.4], tnl_poles=[0.2, 0.4], search_iterations=20))
    assert not failed
    coop, trans = built["cooperative"], built["transformation"]
    assert np.array_equal(trans.design_gain, coop.design_gain)
    assert np.allclose(trans.steady_widths(), coop.steady_widths())
    # design 2 (design 1's gain, P = I) is a member of the bank, so the bank is never wider than it
    assert any(np.allclose(w, trans.steady_widths()[0], rtol=1e-12) for w in built["bank"].steady_widths())
