"""Tuning: batched metaheuristics that score a whole population in one simulation run.

- :mod:`wheelsim.tuning.bat` -- the bat algorithm (Yang 2010), sign-corrected.
"""

from .bat import BatResult, bat_optimize

__all__ = ["BatResult", "bat_optimize"]
