"""Registers the experiment loops of :mod:`wheelsim.experiments` under their YAML names."""

from __future__ import annotations

from ..experiments import displacement_tests, motor_identification, signal_filtering, speed_loop_tuning
from ..experiments import seed000_bat_tuning, seed000_target_tracking
from .registry import registry

EXPERIMENTS = {
    "motor_identification": motor_identification,
    "speed_loop_tuning": speed_loop_tuning,
    "signal_filtering": signal_filtering,
    "displacement_tests": displacement_tests,
    "seed000_target_tracking": seed000_target_tracking,
    "seed000_bat_tuning": seed000_bat_tuning,
}

for _name, _module in EXPERIMENTS.items():
    registry("loop").register(_name, _module.Config)(_module.Loop)
