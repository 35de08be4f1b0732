"""Placeholder: being written (seed 001 experiment motor_identification)."""
