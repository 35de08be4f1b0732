"""The benchmark's peers simulate the same closed loop as wheelsim (correctness only, nothing timed).

``benchmarks/peers.py`` re-implements seed 001's tracking loop in plain numpy and around a
python-control ``nlsys``; the speed ratios in ``benchmarks/run.py`` mean something only if those
peers compute the same trajectory. The numpy peer evaluates the equations in the kernels' order,
so it agrees to rounding. The encoder's ``floor`` could still split the two if a wheel angle fell
within a rounding error of a pulse edge at a sample: one flipped count moves the velocities by
1e-4 to 1e-3 (checked by hand), far above the tolerances below. With differences of 1e-16 over
400 encoder samples the odds of that are about 1e-12, and the scenarios are fixed, so the test is
deterministic.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelsim.models.differential import SEED001_ROBOT, DifferentialDriveParams

PEERS_FILE = Path(__file__).resolve().parents[1] / "benchmarks" / "peers.py"


def _load_peers():
    spec = importlib.util.spec_from_file_location("wheelsim_benchmark_peers", PEERS_FILE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


peers = _load_peers()

DURATION = 2.0


def _asymmetric_robot(mass=SEED001_ROBOT.mass) -> DifferentialDriveParams:
    """Seed 001's robot with a 0.5 mm larger right wheel: couples v and Omega (m12 != 0)."""
    r = SEED001_ROBOT
    return DifferentialDriveParams(
        mass=mass,
        yaw_inertia=r.yaw_inertia,
        wheel_radius_right=0.0615,
        wheel_radius_left=r.wheel_radius_left,
        track=r.track,
        motor_right=r.motor_right,
        motor_left=r.motor_left,
    )


SCENARIOS = {
    # the benchmarked loop itself: straight line, robot on it (theta stays 0)
    "benchmark": dict(),
    # off the line and turned, unequal wheels: every term of the model and controllers is active
    "offset": dict(initial_pose=(0.0, 0.05, 0.3), robot=_asymmetric_robot()),
}


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def case(request):
    loop = peers.seed001_loop(DURATION, **SCENARIOS[request.param])
    result = peers.build_wheelsim(loop).run(batch=1)
    return request.param, loop, result


def test_scenario_exercises_the_loop(case):
    name, loop, result = case
    volts = result["voltage"]
    assert np.all(np.isfinite(result["state"]))
    # the PI hits its limit, so the anti-windup branch is part of what is compared
    assert np.isclose(np.abs(volts).max(), loop.voltage_limit)
    # the encoder has counted pulses on both wheels
    assert np.all(np.abs(result["wheel_speed_measured_counts"][0, -1]) > 10)
    if name == "offset":
        assert np.ptp(result["state"][0, :, 2]) > 0.1  # it turns


def test_naive_numpy_reproduces_wheelsim(case):
    _, loop, result = case
    time, state = peers.naive_numpy(loop, batch=1)
    np.testing.assert_allclose(time, result.time, rtol=0, atol=1e-12)
    assert state.shape == result["state"].shape
    np.testing.assert_allclose(state, result["state"], rtol=0, atol=1e-9)


def test_naive_numpy_per_run_parameters():
    """A batch with a different mass per run: the peer's (B, n) arrays line up with wheelsim's."""
    masses = np.array([15.0, 18.5, 25.0])
    loop = peers.seed001_loop(1.0, initial_pose=(0.0, 0.05, 0.3), robot=_asymmetric_robot(masses))
    result = peers.build_wheelsim(loop).run(batch=3)
    _, state = peers.naive_numpy(loop, batch=3)
    np.testing.assert_allclose(state, result["state"], rtol=0, atol=1e-9)
    assert np.ptp(state[:, -1, 3]) > 1e-3  # the runs really differ


def test_python_control_agrees_to_its_tolerance(case):
    pytest.importorskip("control")
    _, loop, result = case
    rtol, atol = 1e-9, 1e-11
    time, state = peers.python_control(loop, rtol=rtol, atol=atol)
    np.testing.assert_allclose(time, result.time, rtol=0, atol=1e-12)
    # adaptive RK45 at rtol 1e-9 against RK4 at 1 ms, over 200 held-input intervals; the states
    # are O(10) at most (wheel angles), so 1e-6 is a generous bound on the solver's error and
    # still two orders below what one flipped encoder count would do
    np.testing.assert_allclose(state, result["state"], rtol=0, atol=1e-6)
