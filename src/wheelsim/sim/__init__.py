"""Simulation engine: integrators, the multi-rate closed loop, and results."""

from .engine import Block, Plant, SignalSpec, Simulator, run_generators, steps_of
from .integrators import DERIV_SIGNATURE, METHODS, integrate_span
from .result import Result

__all__ = [
    "Block",
    "Plant",
    "SignalSpec",
    "Simulator",
    "Result",
    "DERIV_SIGNATURE",
    "METHODS",
    "integrate_span",
    "run_generators",
    "steps_of",
]
