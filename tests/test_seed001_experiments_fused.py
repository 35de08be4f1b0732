"""Seed 001's bench, speed-loop, displacement and signal-filtering loops: fused equals Python, bit for bit.

Every block of the motor-identification bench (bench driver, Hall encoder), the speed loop (step and
ramp reference, Hall or ideal sensor, PI) and the displacement tests (Hall encoders, odometry,
Martins controller or the open-loop velocity command, wheel-speed references, PI) is a kernel
block and their plants have a compiled ``rhs``, so the shipped configs fuse by default. The
experiments are run exactly as ``wheelsim run`` runs them, with the engine path forced by handing
the experiment modules a ``Simulator`` with ``path=`` set; every recorded signal and every metric is
compared with ``np.array_equal``. The signal-filtering loop's current sensor draws its PWM phase
at set-up, before its per-tick normals (``setup_draws``: see
:class:`wheelsim.sensors.current.CurrentSensor`); it fuses too.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

import wheelsim.experiments.motor_bench as motor_bench
import wheelsim.experiments.speed_loop_tuning as speed_loop_tuning
from wheelsim.control.open_loop import ConstantVoltage
from wheelsim.estimation.kalman import FirstOrderFilterBlock, ScalarKalmanBlock
from wheelsim.models.motor import SEED001_LEFT_MOTOR, MotorPlant
from wheelsim.scenario import load_scenario, run_scenario
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sensors.current import CurrentSensor, CurrentSensorParams
from wheelsim.sensors.noise import AdditiveNoise
from wheelsim.sim import Simulator

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
#: the modules that build each experiment's Simulator
MODULES = {
    "seed001_motor_identification": (motor_bench,),
    "seed001_speed_loop_tuning": (speed_loop_tuning, motor_bench),
    "seed001_displacement_tests": (),
}
#: the configs whose engine path is a key of their own (``path: python``)
PATH_KEY = {"seed001_displacement_tests"}


def _outcome(config: str, overrides: list[str], path: str | None, monkeypatch, run_indices=None):
    """The shipped config's outcome with the engine path forced to ``path`` (None: the default)."""
    if path is not None and config in PATH_KEY:
        overrides = [*overrides, f"path={path}"]
    with monkeypatch.context() as m:
        if path is not None:
            for module in MODULES[config]:
                m.setattr(module, "Simulator", functools.partial(Simulator, path=path))
        return run_scenario(load_scenario(CONFIGS / f"{config}.yaml", overrides), run_indices=run_indices)


def _simulated(outcome) -> dict:
    """The results the engine produced (the scanner's record and Table 2's summary are not engine runs)."""
    return {name: r for name, r in outcome.results.items() if "path" in r.meta}


def _assert_bitwise_equal(fused, python):
    assert fused.results.keys() == python.results.keys()
    for case, a in fused.results.items():
        b = python.results[case]
        assert a.meta.get("path") == ("fused" if "path" in a.meta else None), case
        assert b.meta.get("path") == ("python" if "path" in b.meta else None), case
        assert a.signals.keys() == b.signals.keys()
        assert np.array_equal(a.time, b.time)
        for name in a.signals:
            assert a[name].shape == b[name].shape, (case, name)
            assert np.array_equal(a[name], b[name], equal_nan=True), (case, name)
    assert fused.metrics.keys() == python.metrics.keys()
    for name in fused.metrics:
        assert np.array_equal(fused.metrics[name], python.metrics[name], equal_nan=True), name


@pytest.mark.parametrize("config", sorted(MODULES))
def test_shipped_config_fuses_by_default(config, monkeypatch):
    outcome = _outcome(config, [], None, monkeypatch)
    simulated = _simulated(outcome)
    assert simulated
    for case, result in simulated.items():
        assert result.meta["path"] == "fused", (case, result.meta.get("path_reason"))
        assert result.meta["path_reason"] == "every block has a kernel"


#: a small Monte Carlo batch of each config, with the sensor noise on (the per-tick normals of the
#: Hall encoder, one per channel, from each run's own stream)
MONTE_CARLO = {
    "seed001_motor_identification": ["monte_carlo={runs: 3}", "encoder.speed_noise_std=0.2"],
    "seed001_speed_loop_tuning": ["monte_carlo={runs: 3}", "sensor.speed_noise_std=0.1"],
    "seed001_displacement_tests": ["monte_carlo={runs: 3}", "encoder.speed_noise_std=0.05"],
}


@pytest.mark.parametrize("config", sorted(MODULES))
@pytest.mark.parametrize("batch", ["B1", "monte_carlo"])
def test_shipped_config_fused_equals_python(config, batch, monkeypatch):
    overrides, runs = ([], None) if batch == "B1" else (MONTE_CARLO[config], [2, 0, 2])
    fused = _outcome(config, overrides, "fused", monkeypatch, runs)
    python = _outcome(config, overrides, "python", monkeypatch, runs)
    _assert_bitwise_equal(fused, python)
    for case, result in _simulated(fused).items():
        assert np.ptp(result["state"][:, :, 0]) > 0.1, case  # the plant moved: not two idle runs compared
        if runs is not None:  # a repeated run index is the same run, wherever it sits in the batch
            for name in result.signals:
                rows = result[name].shape[0] // len(runs)  # the bench has several rows per run
                assert np.array_equal(result[name][:rows], result[name][2 * rows:3 * rows]), (case, name)


def test_steady_speeds_fuses_and_equals_python(monkeypatch):
    """Table 2's open-loop steps (a constant voltage per row on the motor)."""
    volts = np.array([3.0, 6.0, 10.3])
    speeds = {}
    for path in ("fused", "python"):
        with monkeypatch.context() as m:
            m.setattr(motor_bench, "Simulator", functools.partial(Simulator, path=path))
            speeds[path] = motor_bench.steady_speeds(SEED001_LEFT_MOTOR, volts, 5.0)
    assert np.array_equal(speeds["fused"], speeds["python"])
    np.testing.assert_allclose(speeds["fused"], SEED001_LEFT_MOTOR.steady_state_speed(volts), rtol=1e-3)


@pytest.mark.parametrize("runs", [[3], [3, 4, 5, 6, 7, 8], [2, 5, 2]])
def test_signal_filtering_blocks_fuse_and_equal_python(runs):
    """The signal-filtering loop: voltage step, Hall encoder, additive noise, the current sensor (its
    phase drawn at set-up), scalar Kalman and first-order filters (per-run settings) on the motor;
    a repeated run index draws the same numbers (common random numbers)."""
    ts, batch = 0.05, len(runs)

    def loop(path):
        blocks = [
            ConstantVoltage(10.3, ts),
            HallEncoder(ts, gear_ratio=64.0, angle_states=(1,), name="encoder", output="speed_encoder", labels=("wheel",)),
            AdditiveNoise("speed_encoder", "speed_measured", 0.3, ts, unit="rad/s", name="speed_noise"),
            CurrentSensor(CurrentSensorParams(), SEED001_LEFT_MOTOR, ts),
            ScalarKalmanBlock("current_measured", "current_kalman", ts, np.linspace(0.01, 0.2, batch), 0.7, 100.0, 0.0),
            ScalarKalmanBlock("speed_measured", "speed_kalman", ts, np.linspace(0.01, 0.2, batch), 0.4, 100.0, 0.0),
            FirstOrderFilterBlock("speed_measured", "speed_lowpass", ts, np.linspace(0.03, 0.1, batch)),
        ]
        return Simulator(MotorPlant(SEED001_LEFT_MOTOR), blocks, dt=1e-3, duration=3.0, record_period=ts, path=path)

    fused, python = loop("auto").run(batch=batch, seed=5, run_indices=runs), loop("python").run(batch=batch, seed=5, run_indices=runs)
    assert fused.meta["path"] == "fused" and python.meta["path"] == "python"
    for name in fused.signals:
        assert np.array_equal(fused[name], python[name]), name
    assert fused["speed_kalman"][:, -1, 0].min() > 10.0  # the motor spun up and the filters followed
    if runs == [2, 5, 2]:
        assert np.array_equal(fused["current_measured"][0], fused["current_measured"][2])
        assert not np.array_equal(fused["current_measured"][0], fused["current_measured"][1])


def test_signal_filtering_config_runs_fused():
    outcome = run_scenario(load_scenario(CONFIGS / "seed001_signal_filtering.yaml"), run_indices=[0, 1])
    result = outcome.results["filtering"]
    assert result.meta["path"] == "fused", result.meta["path_reason"]
