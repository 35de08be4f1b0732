"""Simulation: the block contract, integrators, the Python engine, the loop compiler, results."""

from ..models.signature import DERIV_SIGNATURE
from .compiler import FusedLoop, LoopStructure
from .engine import PATHS, Simulator, draw_normals, run_generators, steps_of
from .integrators import METHODS, integrate_span
from .kernel_block import KernelBlockMixin
from .protocols import Block, CompiledPlant, KernelBlock, KernelSetup, Plant, SignalSpec
from .result import Result

__all__ = [
    "Block",
    "CompiledPlant",
    "KernelBlock",
    "KernelBlockMixin",
    "KernelSetup",
    "Plant",
    "SignalSpec",
    "Simulator",
    "PATHS",
    "FusedLoop",
    "LoopStructure",
    "Result",
    "DERIV_SIGNATURE",
    "METHODS",
    "integrate_span",
    "draw_normals",
    "run_generators",
    "steps_of",
]
