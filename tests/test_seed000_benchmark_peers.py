"""The seed 000 benchmark's naive numpy peer simulates the same closed loop (correctness only, nothing timed).

``benchmarks/seed000_peers.py`` rewrites the proposed controller's loop (omni3 plant with pulses
and eq. (7) switching on RK4, pose and target sensors, CV Kalman target filter, GPI observer,
compensated law) in plain numpy; the speed ratio in ``benchmarks/seed000.py`` means something only
if it computes the same trajectory as ``simulate_tracking``, both the generated fused loop the
benchmark times (the default path) and the Python engine stepping the same kernels
(``path="python"``). The peer keeps the kernels' floating-point evaluation order, and on this
machine they agree BITWISE (numpy's and numba's sin/cos/tanh round alike here). The assertions
allow 1e-12 so that a libm whose transcendental functions differ in the last bit does not fail
the test; eq. (7)'s switching is a ``floor`` of a wheel angle, and such a difference could only
matter within a rounding error of a switching edge.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelsim.experiments.seed000_closed_loop import simulate_tracking
from wheelsim.experiments.seed000_target_tracking import case_inputs
from wheelsim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PEERS_FILE = ROOT / "benchmarks" / "seed000_peers.py"
CONFIG = ROOT / "configs" / "seed000_comparison.yaml"


def _load_peers():
    spec = importlib.util.spec_from_file_location("wheelsim_seed000_benchmark_peers", PEERS_FILE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def peers():
    return _load_peers()


def _compare(peers, duration: float, runs, path: str = "fused"):
    scenario = load_scenario(str(CONFIG), [f"sim.duration={duration:g}"])
    robot, setup, settings = case_inputs(scenario, "proposed", runs)
    ref = simulate_tracking(robot, settings, setup, runs, path=path)
    got = peers.naive_numpy(robot, settings, setup, runs)
    np.testing.assert_array_equal(got.time, ref.time)
    for name in ("state", "reference", "voltage"):
        a, b = getattr(got, name), np.asarray(ref[name])
        assert a.shape == b.shape
        assert np.all(np.isfinite(a))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=f"{name} ({path} path)")
    return ref


@pytest.mark.parametrize("path", ["fused", "python"])
def test_naive_peer_reproduces_tracking_loop_half_second(peers, path):
    """0.5 s, four perturbed robots with their own noise: states, reference and voltage at record times."""
    ref = _compare(peers, 0.5, [0, 1, 2, 3], path)
    assert np.ptp(ref["state"][:, :, 0:2]) > 1e-2  # the robot has moved: the comparison is not of a rest state


def test_naive_peer_reproduces_fused_loop_through_a_pulse(peers):
    """4.3 s on one robot: through the switching contact radius and into the first 10 N pulse (t = 4 s)."""
    ref = _compare(peers, 4.3, [5])
    assert ref.time[-1] > 4.0
