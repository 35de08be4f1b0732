"""Placeholder: being written (seed 001 experiment signal_filtering)."""
