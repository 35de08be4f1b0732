"""Seed 000's loop fused by the loop compiler equals the Python engine path bit for bit.

Every block of the loop (pose and target sensors, the target reference, the ESO/GPI or the LKF,
the compensated law) is a kernel block, so ``simulate_tracking`` fuses by default; the Python path
runs the same kernels block by block. The variants cover both observer wirings, the LKF, the exact
reference, events and no events, blocks at different periods with Coulomb friction and a sine
disturbance, repeated run indices and B = 1, 7 and 64.
"""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.experiments.seed000_closed_loop import ControllerSettings, TrackingSetup, settings_from_table, simulate_tracking
from wheelsim.models.omni3 import DisturbanceEvent
from wheelsim.models.omni3_params import REFERENCE_OMNI3, REFERENCE_OMNI3_WITH_FRICTION, Omni3Disturbance
from wheelsim.planning.targets import ten_targets

TARGET = ten_targets()
ROW = [4e5] * 3 + [350.0] * 3 + [1.0] * 3 + [40.0] * 3
MIXED = dict(control_period=0.002, pose_period=0.006, target_period=0.01, record_period=0.003)


def _case(variant: str, batch: int):
    mixed = variant.endswith("mixed")
    events = () if variant.startswith("no_events") else (DisturbanceEvent(0.3, 0.2, (6.0, -1.0), 0.2),)
    disturbance = (Omni3Disturbance(constant=(0.5, 0.0, 0.0), sine_amplitude=(0.3, 0.0, 0.1), sine_frequency=(1.0, 2.0, 0.5))
                   if mixed else Omni3Disturbance(constant=(0.5, 0.0, 0.0)))
    setup = TrackingSetup(TARGET, duration=0.6, reference_mode="exact" if "exact" in variant else "filtered",
                          events=events, disturbance=disturbance, **(MIXED if mixed else dict(record_period=0.002)))
    bw = np.linspace(30.0, 60.0, batch)
    table = np.tile(ROW, (batch, 1))
    table[:, 9:12] = bw[:, None]
    if variant.startswith("lkf"):
        settings = ControllerSettings("lkf", [25.0] * 3, [10.0] * 3, acceleration_noise=[2.0, 2.0, 5.0],
                                      measurement_std=[5e-4, 5e-4, 1e-3])
    else:
        settings = settings_from_table(table, order=1 if "leso" in variant else 2,
                                       observer_input="error" if "error" in variant else "pose")
    base = REFERENCE_OMNI3_WITH_FRICTION if mixed else REFERENCE_OMNI3
    robot = base.__class__(**{**base.__dict__, "mass": np.linspace(9.0, 11.0, batch)})
    return robot, settings, setup


def _assert_bitwise(a, b):
    assert a.meta["path"] == "fused" and b.meta["path"] == "python"
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


@pytest.mark.parametrize("variant", ["gpi_pose", "leso_error", "lkf", "gpi_exact", "no_events", "gpi_mixed", "lkf_mixed"])
def test_fused_equals_python_path(variant):
    robot, settings, setup = _case(variant, 2)
    runs = [3, 5]
    fused = simulate_tracking(robot, settings, setup, runs, seed=2)
    python = simulate_tracking(robot, settings, setup, runs, seed=2, path="python")
    _assert_bitwise(fused, python)
    assert np.ptp(fused["state"][..., 0:2]) > 1e-3  # the robot moved


@pytest.mark.parametrize("batch", [1, 7, 64])
def test_fused_equals_python_path_at_batch_sizes(batch):
    robot, settings, setup = _case("gpi_pose", batch)
    setup = setup.replace(duration=0.3)
    runs = list(range(batch))
    _assert_bitwise(simulate_tracking(robot, settings, setup, runs, seed=4),
                    simulate_tracking(robot, settings, setup, runs, seed=4, path="python"))


def test_repeated_run_indices_and_batch_independence():
    robot, settings, setup = _case("gpi_pose", 3)
    both = simulate_tracking(robot, settings, setup, [7, 1, 7], seed=9)
    alone = simulate_tracking(robot.__class__(**{**robot.__dict__, "mass": 10.0}),
                              settings_from_table(np.array([ROW[:9] + [45.0] * 3])), setup, [1], seed=9)
    assert np.array_equal(both["state"][1], alone["state"][0])
    assert not np.array_equal(both["state"][0], both["state"][2])  # same noise, different robots and gains
