"""Placeholder: being written (seed 001 experiment speed_loop_tuning)."""
