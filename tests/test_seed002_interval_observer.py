"""Seed 002 interval observers on the robot (loop seed002_interval_observer): containment, widths, Table 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheelsim.errors import ConfigError
from wheelsim.scenario.runner import load_scenario, run_scenario

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "seed002_interval_observer.yaml"


def test_robot_interval_observers_contain_and_design4_is_narrower():
    outcome = run_scenario(load_scenario(CONFIG, ["monte_carlo.runs=3", "sim.duration=5.0"]))
    m, res = outcome.metrics, outcome.results["loop"]
    assert "state 3 is not measured" in res.meta["failed_designs"]["cooperative"]
    assert res.meta["path"] == "fused"
    for design in ("transformation", "tnl", "bank"):
        assert np.all(m[f"{design}.margin"] >= 0.0), design
        for s in ("v", "omega", "d"):
            assert np.all(m[f"{design}.valid_{s}"] == 1.0)
    for s in ("v", "omega", "d"):
        assert np.all(m[f"ratio.{s}"] <= 0.8)
    # the disturbance the observers were told about is what the truth did (and no more)
    assert 0.5 < m["bounds.use_h"].max() <= 1.0 and 0.5 < m["bounds.use_w_omega"].max() <= 1.0
    # the measurement alone bounds v to 2 x 0.005: the bank is at most that wide
    assert np.all(res["bank_upper"][..., 0] - res["bank_lower"][..., 0] <= 0.01 * (1 + 1e-9))


def test_the_sampled_model_is_exact_for_held_inputs():
    """seed002_sampled_model against a fine RK4 of eq. (13) with u, w_omega and d held over one sample."""
    from wheelsim.models.differential import SEED002_ROBOT, seed002_extended_model, seed002_sampled_model

    T = 0.001
    Ad, Bd, C, Dd = seed002_sampled_model(SEED002_ROBOT, T)
    A, B, _, D = seed002_extended_model(SEED002_ROBOT)
    x0, u, w_omega, delta = np.array([0.3, -0.2, 0.7]), np.array([1.5, -0.5]), 0.2, 1e-3
    x, h = x0.copy(), T / 1000
    f = lambda x: A @ x + B @ u + D @ [w_omega, 0.0]  # noqa: E731  (d held: d' = 0 inside the sample)
    for _ in range(1000):
        k1 = f(x); k2 = f(x + h / 2 * k1); k3 = f(x + h / 2 * k2); k4 = f(x + h * k3)  # noqa: E702
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x[2] += delta  # then d steps at the sample instant
    assert np.allclose(Ad @ x0 + Bd @ u + Dd @ [w_omega, delta], x, rtol=0, atol=1e-14)


def test_a_bound_below_the_disturbance_is_refused_with_its_key():
    with pytest.raises(ConfigError, match=r"observer.w_bound\[1\]"):
        load_scenario(CONFIG, ["observer.w_bound=[0.38, 1.0]"])


@pytest.mark.slow
def test_interval_loop_fused_equals_python_bitwise():
    from test_seed002_tracking import assert_fused_equals_python

    from wheelsim.experiments.seed002_interval_observer import Loop

    scenario = load_scenario(CONFIG, ["designs.search_iterations=5"])
    loop = Loop()
    doc = loop.document(scenario.config, list(loop.buildable(scenario.config)[0]))
    assert_fused_equals_python(doc, 0.3, [0, 3], 2)
