"""Experiments that are not a plain closed loop, one module each.

Each module holds the experiment's computations as library functions, its YAML schema ``Config``
(a :class:`~wheelsim.scenario.schema.CommonConfig`) and its ``Loop`` (the runner protocol of
:class:`wheelsim.scenario.runner.Loop`), registered under its YAML name with
``@registry("loop").register(name, Config)``.

This package is a ``wheelsim.components`` entry point (pyproject.toml): the scenario registries
import it on their first lookup, and importing it imports every loop module, so every loop is
registered. :mod:`wheelsim.scenario` never imports an experiment.
"""

from __future__ import annotations

from . import (
    displacement_tests,
    motor_identification,
    seed000_bat_tuning,
    seed000_target_tracking,
    signal_filtering,
    speed_loop_tuning,
)
from . import seed002_interval_check, seed002_interval_observer, seed002_tracking  # noqa: F401  (seed 002 loops register themselves)
from . import seed004_tracking, seed004_velocity_control, seed004_waypoints  # noqa: F401  (seed 004 loops register themselves)

__all__ = [
    "displacement_tests",
    "motor_identification",
    "seed000_bat_tuning",
    "seed000_target_tracking",
    "signal_filtering",
    "speed_loop_tuning",
]
