"""Tuning: batched population optimisers that score a whole generation in one simulation run.

- :mod:`wheelsim.tuning.bat` -- the bat algorithm (Yang 2010), sign-corrected.
- :mod:`wheelsim.tuning.optimisers` -- :func:`minimise`, one interface to the bat algorithm,
  scipy's differential evolution and CMA-ES (optional ``cma`` package) at equal budgets.
- :mod:`wheelsim.tuning.scenario_problem` -- a scenario's ``tuning:`` section as a batched
  objective (one population, one fused batch, common random numbers).
- :mod:`wheelsim.tuning.tune` -- ``wheelsim tune``'s run and its run folder (tuned.yaml, ...).
"""

from .bat import BatResult, bat_optimize
from .optimisers import METHODS, Generation, OptimiseResult, cma_available, minimise

__all__ = ["BatResult", "bat_optimize", "METHODS", "Generation", "OptimiseResult", "cma_available", "minimise"]
