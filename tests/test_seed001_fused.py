"""Seed 001's trajectory-tracking loop fuses, and the fused loop equals the Python engine bit for bit.

Every block of the loop (Hall encoder, odometry or the true pose, Martins tanh controller,
wheel-speed references, PI) is a kernel block and both plants have a compiled ``rhs``, so
``Simulator(path="auto")`` hands the loop to the loop compiler. The loops here are built exactly as
``wheelsim run`` builds them (``TrackingLoop.simulate``); only the engine path is forced, by
the config's ``path`` key. Every recorded signal and every
metric is compared with ``np.array_equal``: the encoder floors the wheel angles, so a difference
in the last bit anywhere would soon show as a different pulse count and a different trajectory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheelsim.cli import main
from wheelsim.scenario import load_results, load_scenario, run_scenario
from wheelsim.sim import Simulator

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FLAGSHIP = CONFIGS / "seed001_trajectory_tracking.yaml"
MONTE_CARLO = CONFIGS / "seed001_monte_carlo.yaml"

#: the variants of the flagship config: (overrides, whether the loop records the inner loop)
VARIANTS = {
    "odometry": [],
    "true_pose": ["trajectory_controller.pose_source=truth"],
    "unicycle": ["robot={type: unicycle}", "trajectory_controller.pose_source=truth"],
    # the encoder's noise (one draw per channel and tick from the run's own stream) and a latency
    "noisy_latent_encoder": ["encoder.speed_noise_std=0.05", "encoder.latency=0.01"],
}


def _run(config: Path, overrides: list[str], path: str, monkeypatch, run_indices=None, seed=None):
    """The scenario's outcome with the engine path forced to ``path``."""
    outcome = run_scenario(load_scenario(config, [*overrides, f"path={path}"]), run_indices=run_indices, seed=seed)
    for result in outcome.results.values():
        assert result.meta["path"] == path
    return outcome


def _assert_bitwise_equal(fused, python):
    assert fused.results.keys() == python.results.keys()
    for case in fused.results:
        a, b = fused.results[case], python.results[case]
        assert a.signals.keys() == b.signals.keys()
        assert np.array_equal(a.time, b.time)
        for name in a.signals:
            assert a[name].shape == b[name].shape, (case, name)
            assert np.array_equal(a[name], b[name]), (case, name)
            assert np.all(np.isfinite(a[name])), (case, name)
    assert fused.metrics.keys() == python.metrics.keys()
    for name in fused.metrics:
        assert np.array_equal(fused.metrics[name], python.metrics[name]), name


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_flagship_line_and_circle_fused_equal_python(variant, monkeypatch):
    overrides = VARIANTS[variant]
    fused = _run(FLAGSHIP, overrides, "fused", monkeypatch)
    python = _run(FLAGSHIP, overrides, "python", monkeypatch)
    assert set(fused.results) == {"line", "circle"}
    _assert_bitwise_equal(fused, python)
    line = fused.results["line"]
    if variant == "unicycle":
        assert line["state"].shape[-1] == 3 and "voltage" not in line
    else:
        # the inner loop is really there: pulses counted, volts applied
        assert np.abs(line["wheel_speed_measured_counts"][0, -1]).min() > 100
        assert np.abs(line["voltage"]).max() > 5.0
    # and the robot really followed the reference (not a vacuous comparison of two idle runs)
    assert fused.metrics["line.final_displacement_error"][0] < 0.04


@pytest.mark.parametrize("run_indices", [[5], list(range(7)), [3, 1, 3, 0, 6, 1, 3]], ids=["B1", "B7", "repeated"])
def test_monte_carlo_with_per_run_robots_fused_equals_python(run_indices, monkeypatch):
    """Perturbed robots (mass, wheel radii, motor friction and inertia per run) in one batch."""
    fused = _run(MONTE_CARLO, [], "fused", monkeypatch, run_indices=run_indices)
    python = _run(MONTE_CARLO, [], "python", monkeypatch, run_indices=run_indices)
    _assert_bitwise_equal(fused, python)
    state = fused.results["line"]["state"]
    if len(set(run_indices)) > 1:
        assert np.ptp(state[:, -1, 0]) > 1e-4  # the runs really differ
    # a repeated run index is the same run, wherever it sits in the batch
    for i, r in enumerate(run_indices):
        j = run_indices.index(r)
        assert np.array_equal(state[i], state[j])


def test_monte_carlo_batch_of_64_fused_equals_python_and_each_run_alone(monkeypatch):
    fused = _run(MONTE_CARLO, [], "fused", monkeypatch)
    python = _run(MONTE_CARLO, [], "python", monkeypatch)
    _assert_bitwise_equal(fused, python)
    assert fused.results["line"].batch_size == 64
    # a run's numbers do not depend on its batch: run 37 of 64 is run 37 alone
    alone = _run(MONTE_CARLO, [], "fused", monkeypatch, run_indices=[37])
    for name, value in alone.results["line"].signals.items():
        assert np.array_equal(value[0], fused.results["line"][name][37]), name


def test_noisy_encoder_runs_differ_and_repeat(monkeypatch):
    """With noise, runs 0 and 1 differ, a repeated index repeats, fused and Python agree (seed 3)."""
    overrides = VARIANTS["noisy_latent_encoder"] + ["cases.line.duration=5.0", "cases.circle.duration=5.0"]
    fused = _run(FLAGSHIP, overrides, "fused", monkeypatch, seed=3)
    python = _run(FLAGSHIP, overrides, "python", monkeypatch, seed=3)
    _assert_bitwise_equal(fused, python)
    mc = ["monte_carlo={runs: 3}"] + overrides
    batch = _run(FLAGSHIP, mc, "fused", monkeypatch, run_indices=[0, 1, 0], seed=3)
    meas = batch.results["line"]["wheel_speed_measured"]
    assert not np.array_equal(meas[0], meas[1])
    assert np.array_equal(meas[0], meas[2])
    assert np.array_equal(meas[0], fused.results["line"]["wheel_speed_measured"][0])


def test_default_run_of_the_flagship_config_is_fused(tmp_path, capsys):
    """``wheelsim run configs/seed001_trajectory_tracking.yaml``: nothing special asked, the loop fuses."""
    out = tmp_path / "run"
    assert main(["run", str(FLAGSHIP), "--out", str(out)]) == 0
    capsys.readouterr()
    saved = load_results(out / "timeseries.npz")
    assert set(saved) == {"line", "circle"}
    for case, result in saved.items():
        assert result.meta["path"] == "fused", (case, result.meta.get("path_reason"))
        assert result.meta["path_reason"] == "every block has a kernel"


def test_per_run_block_parameters_fused_equal_python_and_each_run_alone():
    """Controller gains, handle, nominal geometry and PI gains given per run (B,) ride in one batch;
    run b of the batch is the loop built with run b's scalars."""
    from wheelsim.control.kinematic import MartinsTanhController, WheelSpeedReference
    from wheelsim.control.pi import PIController
    from wheelsim.estimation.odometry import Odometry
    from wheelsim.models.differential import SEED001_ROBOT, DifferentialDrivePlant
    from wheelsim.planning.paths import Circle
    from wheelsim.sensors.encoder import HallEncoder

    handle = np.array([0.1, 0.15, 0.08])
    kx, ky = np.array([1.0, 0.7, 1.3]), np.array([1.0, 1.2, 0.9])
    radius = np.array([0.061, 0.0605, 0.0615])
    kp = np.array([[1.2, 1.0], [0.9, 1.1], [1.5, 1.5]])

    def loop(path, b=None):
        pick = (lambda v: v) if b is None else (lambda v: v[b])
        blocks = [
            HallEncoder(0.02),
            Odometry(pick(radius), 0.63, 0.02),
            MartinsTanhController(Circle((0.1, 0.5), 0.5, 0.1, -np.pi / 2), pick(handle), (pick(kx), pick(ky)), (0.1, 0.1), 0.02),
            WheelSpeedReference(pick(radius), 0.63, 0.02),
            PIController(pick(kp), 4.0, 0.02, limit=11.0),
        ]
        return Simulator(DifferentialDrivePlant(SEED001_ROBOT), blocks, dt=1e-3, duration=4.0, record_period=0.01, path=path)

    fused, python = loop("fused").run(batch=3), loop("python").run(batch=3)
    for name in fused.signals:
        assert np.array_equal(fused[name], python[name]), name
    assert np.ptp(fused["state"][:, -1, 0]) > 1e-4
    for b in range(3):
        alone = loop("fused", b).run(batch=1)
        for name in fused.signals:
            assert np.array_equal(alone[name][0], fused[name][b]), (b, name)
