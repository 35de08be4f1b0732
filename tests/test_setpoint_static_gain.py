"""The two generic blocks: Setpoint (piecewise-constant reference) and StaticGain (y = K x + c)."""

from __future__ import annotations

import numpy as np
import pytest

from kernel_toys import Oscillator
from wheelsim.control.static_gain import StaticGain
from wheelsim.planning.setpoints import Setpoint
from wheelsim.sim import Simulator

DT = 1e-3


def test_setpoint_holds_each_level_from_its_time():
    sp = Setpoint([[0.0, 1.0], [2.0, -1.0], [5.0, 0.5]], period=0.01, times=[0.0, 0.1, 0.25], output="force2")
    t = np.array([0.0, 0.09, 0.1, 0.2, 0.25, 1.0])
    expected = np.array([[0, 1], [0, 1], [2, -1], [2, -1], [5, 0.5], [5, 0.5]], dtype=float)
    assert np.array_equal(sp.kernel_table(t), expected)
    with pytest.raises(ValueError, match="start at 0"):
        Setpoint([[1.0], [2.0]], 0.01, times=[0.1, 0.2])
    with pytest.raises(ValueError, match="one row per switching time"):
        Setpoint([[1.0], [2.0]], 0.01, times=[0.0])


def test_static_gain_is_k_x_plus_c_on_the_plant_state():
    k = np.array([[2.0, -1.0], [0.5, 3.0], [1.0, 1.0]])
    c = np.array([0.1, -0.2, 0.0])
    blocks = [Setpoint([0.3], period=5 * DT, output="force"), StaticGain(k, 5 * DT, "state", "mixed", offset=c)]
    res = Simulator(Oscillator(), blocks, dt=DT, duration=0.2, record_period=5 * DT).run(batch=2)
    assert res.meta["path"] == "fused"
    np.testing.assert_allclose(res["mixed"], res["state"] @ k.T + c, rtol=1e-14, atol=1e-15)


def test_static_gain_shapes():
    assert StaticGain(2.0, 0.01, "a", "b", size=3).gain.shape == (3, 3)
    assert np.array_equal(StaticGain([1.0, 2.0], 0.01, "a", "b").gain, np.diag([1.0, 2.0]))
    with pytest.raises(ValueError, match="needs the input size"):
        StaticGain(2.0, 0.01, "a", "b")
    with pytest.raises(ValueError, match="columns"):
        StaticGain(np.ones((2, 3)), 0.01, "a", "b", size=2)
