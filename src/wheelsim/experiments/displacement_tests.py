"""Placeholder: being written (seed 001 experiment displacement_tests)."""
