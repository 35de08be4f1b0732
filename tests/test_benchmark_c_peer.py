"""The seed 000 C peer simulates the same closed loop as ``simulate_tracking`` (correctness only, nothing timed).

``simulate_tracking`` runs the generated fused loop by default; the C loop is compared with it and
with the Python engine stepping the same kernels (``path="python"``), which the fused loop equals
bitwise (tests/test_seed000_fused.py).

``benchmarks/seed000_c_peer.py`` builds ``benchmarks/c/seed000_proposed.c`` (the proposed case:
omni3 with pulses and eq. (7) switching on RK4, pose and target sensors with noise, CV Kalman
target filter, GPI observer, compensated law) with the system C compiler; its speed ratio means
something only if it computes the same trajectory as wheelsim. The C code keeps the numba
kernels' floating-point evaluation order, is built with -ffp-contract=off (no fused multiply-add,
which LLVM does not use without fastmath either) and calls the same libm for cos, sin and floor,
so on this machine the two agree BITWISE (also at -O0, and over the 10 s of the benchmark). The
assertions allow 1e-12 absolute, on states of order 1 (wheel angles of order 10 rad), so that a
libm or a compiler that differs in the last bit does not fail the test: built with FMA
contraction on (-ffp-contract=fast) the C loop differs from wheelsim by 1.1e-13 after 10 s, the
size of difference that tolerance is meant to absorb. eq. (7)'s switching is a ``floor`` of a
wheel angle, and a last-bit difference could only matter within a rounding error of an edge.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelsim.experiments.seed000_closed_loop import simulate_tracking
from wheelsim.experiments.seed000_target_tracking import case_inputs
from wheelsim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PEER_FILE = ROOT / "benchmarks" / "seed000_c_peer.py"
CONFIG = ROOT / "configs" / "seed000_comparison.yaml"
RUNS = [0, 3, 7]  # distinct run indices: three perturbed robots, each with its own noise
SEED = 11
ATOL = 1e-12


def _load_peer():
    spec = importlib.util.spec_from_file_location("wheelsim_seed000_c_peer", PEER_FILE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def peer():
    module = _load_peer()
    if module.find_compiler() is None:
        pytest.skip("no C compiler ($CC if set, else cc, gcc or clang on PATH): the C peer cannot be built")
    module.build_library()  # a compiler that is there but fails is an error, not a skip
    return module


@pytest.fixture(scope="module")
def inputs():
    # record every step: the comparison sees every plant step, not one in 19
    scenario = load_scenario(str(CONFIG), ["sim.duration=2", "sim.record_period=0.001"])
    return case_inputs(scenario, "proposed", RUNS)


def _assert_same(got, ref):
    np.testing.assert_array_equal(got.time, ref.time)
    for name in ("state", "reference", "voltage"):
        a, b = np.asarray(got[name]), np.asarray(ref[name])
        assert a.shape == b.shape, name
        assert np.all(np.isfinite(a)), name
        np.testing.assert_allclose(a, b, rtol=0, atol=ATOL, err_msg=name)


@pytest.fixture(scope="module")
def baseline(peer, inputs):
    robot, setup, settings = inputs
    return (peer.c_peer_run(robot, settings, setup, RUNS, SEED),
            simulate_tracking(robot, settings, setup, RUNS, SEED, path="fused"))


def test_c_peer_reproduces_simulate_tracking(inputs, baseline):
    """2 s, three perturbed robots with noise on: state, reference and voltage at every step (fused loop)."""
    got, ref = baseline
    _assert_same(got, ref)
    setup = inputs[1]
    assert setup.pose_position_std > 0 and setup.pose_heading_std > 0 and setup.target_std > 0  # noise on
    assert got.state.shape == (len(RUNS), 2001, 9)
    assert np.ptp(ref["state"][:, :, 0:2]) > 1e-2  # the robots have moved: not a comparison of rest states
    assert np.ptp(got.state[:, :, 6:9]) > 1.0  # the wheels turned through eq. (7)'s switching edges
    assert not np.array_equal(got.state[0], got.state[1])  # the runs differ (robot and noise)


def test_c_peer_reproduces_python_engine(inputs, baseline):
    """The same 2 s against ``path="python"``, the engine stepping the kernels between plant spans."""
    robot, setup, settings = inputs
    got, _ = baseline
    _assert_same(got, simulate_tracking(robot, settings, setup, RUNS, SEED, path="python"))


def test_changed_bandwidth_changes_both_identically(peer, inputs, baseline):
    """A per-run observer bandwidth: run 1's omega_0 x 1.5 changes run 1 alike in both, and no other run."""
    robot, setup, settings = inputs
    bandwidth = np.tile(np.asarray(settings.bandwidth, dtype=float), (len(RUNS), 1))
    bandwidth[1] *= 1.5
    changed = dataclasses.replace(settings, bandwidth=bandwidth)
    got = peer.c_peer_run(robot, changed, setup, RUNS, SEED)
    ref = simulate_tracking(robot, changed, setup, RUNS, SEED, path="fused")
    _assert_same(got, ref)
    base_c, base_w = baseline
    np.testing.assert_array_equal(got.state[[0, 2]], base_c.state[[0, 2]])
    np.testing.assert_array_equal(np.asarray(ref["state"])[[0, 2]], np.asarray(base_w["state"])[[0, 2]])
    change_c = np.max(np.abs(got.state[1] - base_c.state[1]))
    change_w = np.max(np.abs(np.asarray(ref["state"])[1] - np.asarray(base_w["state"])[1]))
    assert change_c > 1e-6  # a real change, far above the agreement tolerance
    assert change_c == pytest.approx(change_w, rel=0, abs=2 * ATOL)
