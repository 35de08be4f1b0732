"""Additive Gaussian noise (wheelsim.sensors.noise) and the ideal speed sensor (wheelsim.sensors.ideal)."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.control.open_loop import ConstantVoltage
from wheelsim.models.motor import SEED001_LEFT_MOTOR, MotorPlant
from wheelsim.sensors.ideal import IdealSpeedSensor
from wheelsim.sensors.noise import AdditiveNoise
from wheelsim.sim import Simulator, run_generators


def test_noise_is_one_normal_per_component_and_tick_from_the_runs_stream():
    """z = x + sigma n with n the run's standard normals in order, (T, *shape) per run."""
    shape, std, batch, ticks = (2, 3), 0.4, 3, 1500  # more ticks than one chunk of the Python face
    block = AdditiveNoise("x", "z", std, 0.01, shape=shape, name="meas_noise")
    assert block.noise_size == 6
    runs = [4, 0, 4]
    block.reset(batch, run_generators(7, runs, "meas_noise"))
    x = np.broadcast_to(np.arange(6, dtype=float).reshape(shape), (batch,) + shape).copy()
    got = np.stack([block.update(k * 0.01, None, {"x": x})["z"] for k in range(ticks)], axis=1)
    for b, g in enumerate(run_generators(7, runs, "meas_noise")):
        assert np.array_equal(got[b], x[b] + std * g.standard_normal((ticks,) + shape))
    assert np.array_equal(got[0], got[2])
    with pytest.raises(ValueError):
        AdditiveNoise("x", "z", -1.0, 0.01)


@pytest.mark.parametrize("batch", [1, 5])
def test_sensors_on_the_motor_fuse_and_equal_the_python_engine(batch):
    blocks = [ConstantVoltage(np.linspace(2.0, 10.0, batch), 0.01), IdealSpeedSensor(0.005),
              AdditiveNoise("speed_measured", "speed_noisy", 0.3, 0.01, unit="rad/s", name="speed_noise")]
    res = {path: Simulator(MotorPlant(SEED001_LEFT_MOTOR), blocks, dt=1e-3, duration=1.2, record_period=0.005,
                           path=path).run(batch=batch, seed=3, run_indices=list(range(2, 2 + batch)))
           for path in ("auto", "python")}
    assert res["auto"].meta["path"] == "fused"
    for name in res["auto"].signals:
        assert np.array_equal(res["auto"][name], res["python"][name]), name
    fused = res["auto"]
    # the ideal sensor holds the speed sampled at its ticks (every 5 ms = every record)
    assert np.array_equal(fused["speed_measured"][:, 1:, 0], fused["state.speed"][:, 1:])
    assert np.array_equal(fused["speed_measured"][:, 0, 0], np.zeros(batch))
    noise = fused["speed_noisy"][:, 2::2, 0] - fused["speed_measured"][:, 2::2, 0]
    assert 0.2 < noise.std() < 0.4
