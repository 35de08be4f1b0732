"""The step-and-ramp speed reference (wheelsim.planning.speed_reference) against its closed form."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.planning.speed_reference import SpeedReference


def test_kernel_ticks_are_the_closed_form():
    amp = np.array([3.0, 3.0, -2.0, 5.0])
    acc = np.array([np.inf, 2.0, 0.5, 40.0])
    ref = SpeedReference(amp, acc, step_time=0.5, period=0.1)
    assert np.array_equal(ref.reset(4)["speed_reference"], np.zeros((4, 1)))
    for tick in range(60):
        out = ref.update(tick * 0.1, None, {})["speed_reference"][:, 0]
        elapsed = (tick - 5) * 0.1
        with np.errstate(invalid="ignore"):  # inf * 0 at the step, discarded by the where
            ramp = np.where(np.isfinite(acc), acc * elapsed, np.inf)
        expected = np.zeros(4) if elapsed < 0 else np.minimum(amp, ramp)
        assert np.array_equal(out, expected), tick
        assert np.array_equal(ref.value(tick, 4)[:, 0], expected), tick


def test_scalar_settings_broadcast_and_bad_settings_raise():
    ref = SpeedReference(2.0, np.inf, 0.0, 0.01)
    ref.reset(3)
    assert np.array_equal(ref.update(0.0, None, {})["speed_reference"], np.full((3, 1), 2.0))
    with pytest.raises(ValueError, match="positive"):
        SpeedReference(1.0, -1.0, 0.5, 0.1)
    with pytest.raises(ValueError, match="whole multiple"):
        SpeedReference(1.0, np.inf, -0.1, 0.1)
