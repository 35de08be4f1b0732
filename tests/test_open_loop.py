"""Open-loop command blocks (wheelsim.control.open_loop): each tick's output against its definition,
the Python face against the fused loop, and the old blocks' validation."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.control.open_loop import BenchCommand, ConstantVoltage, OpenLoopVelocity
from wheelsim.planning.delayed import Delayed
from wheelsim.models.differential import UnicyclePlant
from wheelsim.models.motor import SEED001_LEFT_MOTOR, BenchMotorPlant, MotorPlant
from wheelsim.planning.paths import Circle, Line
from wheelsim.sim import Simulator


def test_constant_voltage_scalar_and_per_run():
    one = ConstantVoltage(6.5, 0.01)
    assert one.voltage == 6.5 and isinstance(one.voltage, float)
    assert np.array_equal(one.reset(3)["voltage"], np.full((3, 1), 6.5))
    assert np.array_equal(one.update(0.0, None, {})["voltage"], np.full((3, 1), 6.5))
    per_run = ConstantVoltage([1.0, -2.0, 3.5], 0.01, labels=("motor",))
    assert per_run.outputs["voltage"].labels == ("motor",)
    per_run.reset(3)
    for k in range(3):
        assert per_run.update(k * 0.01, None, {})["voltage"].ravel().tolist() == [1.0, -2.0, 3.5]
    with pytest.raises(ValueError):
        ConstantVoltage(np.ones((2, 2)), 0.01)


@pytest.mark.parametrize("armature_open", [True, False])
def test_bench_command_steps_then_removes_the_voltage(armature_open):
    volts = np.array([2.0, 7.0, -4.0])
    driver = BenchCommand(volts, step_time=0.03, removal_time=0.07, period=0.01, armature_open=armature_open)
    idle = [0.0, 0.0 if armature_open else 1.0]
    held = driver.reset(3)["bench_command"]
    assert np.array_equal(held, np.tile(idle, (3, 1)))
    for tick in range(12):
        out = driver.update(tick * 0.01, None, {})["bench_command"]
        if 3 <= tick < 7:
            assert np.array_equal(out, np.column_stack([volts, np.ones(3)]))
        else:
            assert np.array_equal(out, np.tile(idle, (3, 1)))


def test_bench_command_validation():
    with pytest.raises(ValueError, match="whole multiple"):
        BenchCommand([1.0], 0.0, 1.005, 0.01)
    with pytest.raises(ValueError, match="removed after"):
        BenchCommand([1.0], 1.0, 1.0, 0.01)
    with pytest.raises(ValueError, match="2 voltages for a batch of 3"):
        BenchCommand([1.0, 2.0], 0.0, 1.0, 0.01).reset(3)


@pytest.mark.parametrize("delay", [None, 2.0])
def test_open_loop_velocity_is_the_path_speed_at_each_tick(delay):
    """Row i of the table is the norm of the path's velocity at that time alone, bit for bit (as the
    block computed it before it had a table), whether the path is a Line or the displacement tests'
    delayed Line."""
    line = Line((0.1, 0.2), (1.5, 0.6), 0.33, 0.05)
    path = line if delay is None else Delayed(line, delay)
    cmd = OpenLoopVelocity(path, 0.02)
    times = np.arange(700) * 0.02
    table = cmd.kernel_table(times)
    assert table.shape == (700, 1)
    for t, row in zip(times, table):
        assert row[0] == float(np.linalg.norm(path.velocity(float(t))))
        assert row[0] == cmd.kernel_table(np.array([t]))[0, 0]
    assert np.array_equal(cmd.reset(2)["velocity_command"], np.zeros((2, 2)))
    for k in (0, 7, 160, 400):  # the Python face tabulates at the update's own time
        out = cmd.update(k * 0.02, None, {})["velocity_command"]
        assert np.array_equal(out, np.tile([table[k, 0], 0.0], (2, 1)))
    assert table[:, 0].max() > 0.2
    assert cmd.kernel_table(np.zeros(0)).shape == (0, 1)


@pytest.mark.parametrize("batch", [1, 4])
def test_open_loop_loops_fuse_and_equal_the_python_engine(batch):
    """The three commands drive their plants; the fused loop equals the Python engine bit for bit."""
    volts = np.linspace(3.0, 9.0, batch)
    loops = {
        "motor": (MotorPlant(SEED001_LEFT_MOTOR), [ConstantVoltage(volts, 0.01)]),
        "bench": (BenchMotorPlant(SEED001_LEFT_MOTOR), [BenchCommand(volts, 0.1, 0.6, 0.01)]),
        "unicycle": (UnicyclePlant(), [OpenLoopVelocity(Circle((0.0, 0.0), 0.5, 0.3), 0.02)]),
    }
    for name, (plant, blocks) in loops.items():
        res = {path: Simulator(plant, blocks, dt=1e-3, duration=1.0, record_period=0.005, path=path).run(batch=batch)
               for path in ("auto", "python")}
        assert res["auto"].meta["path"] == "fused", name
        for sig in res["auto"].signals:
            assert np.array_equal(res["auto"][sig], res["python"][sig]), (name, sig)
        assert np.ptp(res["auto"]["state"][0, :, 0]) > 0.01, name  # something moved
