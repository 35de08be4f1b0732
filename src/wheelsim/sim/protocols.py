"""What a loop is made of: signals, plants and blocks, and the kernel contract that lets a loop fuse.

This module is a leaf: it imports nothing of wheelsim, so models, sensors, estimators and
controllers can name these types without importing the engine (DESIGN.md, "The house").

The block contract
------------------
Every block has a readable Python face (:class:`Block`: parameters, ``reset``, ``update``) and may
also carry a numba kernel (:class:`KernelBlock`). A loop whose plant is a :class:`CompiledPlant`
and whose blocks are all kernel blocks is fused by :mod:`wheelsim.sim.compiler` into one compiled
function; otherwise the Python engine steps it (:class:`wheelsim.sim.Simulator`). Both run the same
kernels, so their numbers are bitwise equal.

A block kernel advances ONE run by one tick of the block. It is a module-level
``@njit(cache=True, inline="always")`` function with the positional signature

    kernel(tick, t, state, params, noise, table, in_1, ..., in_m, out_1, ..., out_k)

tick : int
    The block's own tick counter, 0 at its first run (t = tick * period).
t : float
    Time of this tick [s] (= step * dt, never an accumulated sum).
state : (S,) float64
    The run's block state, carried from tick to tick; scratch space belongs here too, so a tick
    allocates nothing.
params : (P,) float64
    The run's parameter row (gains, limits, matrices flattened C-order; integers as floats).
noise : (d,) float64
    This tick's standard normal draws for this run (``noise_size`` = d; empty when 0). They are
    drawn from the run's own stream, ``run_generators(seed, run_indices, block.name)``, so a run's
    numbers do not depend on its batch.
table : (W,) float64
    This tick's row of a table shared by every run (``kernel_table``; empty when W = 0), for a
    known function of time such as a target's position. The Python path evaluates it one tick at
    a time and the fused loop all ticks at once, so ``kernel_table`` must give row i bitwise the
    same either way (numpy squares a float64 scalar with ``pow`` and an array by multiplying:
    ``Path.sample_each`` shows how to keep to it).
in_i : (n_i,) float64
    The input signals in the order of ``kernel_inputs``, each flattened C-order; the plant state is
    the signal ``"state"``. A ``None`` entry is an optional input left unwired: the kernel gets an
    empty array there (``in_i.shape[0] == 0``). ``inputs`` lists the wired ones, for the checks.
out_j : (m_j,) float64
    The output signals in the order of ``outputs``, written completely on every tick. A kernel
    must not read them (with latency they are slots of a delay line): what it needs from its last
    tick it keeps in ``state``.

The fused loop keeps every run's block state inside the compiled call: after a fused run a
block's Python attributes (an observer's ``state``, a PI's ``integral``) still hold what its last
``reset`` or Python-path run left, not the fused run's final values.

A plant kernel (:class:`CompiledPlant`) is ``rhs(t, x, u, p, out)`` for one run, the function the
plant's ``deriv`` cfunc wraps, so the fused loop inlines exactly the engine's arithmetic.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["SignalSpec", "Plant", "CompiledPlant", "Block", "KernelBlock", "KernelSetup"]


@dataclass(frozen=True)
class SignalSpec:
    """Shape (per run), unit and component labels of one bus signal."""

    shape: tuple[int, ...] = ()
    unit: str = ""
    labels: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        """Number of floats per run (the flattened length a kernel sees)."""
        return int(math.prod(self.shape))


@runtime_checkable
class Plant(Protocol):
    """What the engine needs of a plant (see :mod:`wheelsim.models`)."""

    name: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_signal: str
    input_size: int
    deriv: Any  # numba cfunc with models.signature.DERIV_SIGNATURE

    def parameter_matrix(self, batch: int) -> np.ndarray:
        """Parameters of every run, shape (B, P)."""

    def initial_state(self, batch: int) -> np.ndarray:
        """Initial states, shape (B, n)."""


@runtime_checkable
class CompiledPlant(Plant, Protocol):
    """A plant whose right-hand side the loop compiler can inline.

    ``rhs(t, x, u, p, out)`` is a module-level ``@njit(inline="always")`` function for one run,
    the same arithmetic ``deriv`` wraps.
    """

    rhs: Any


@runtime_checkable
class Block(Protocol):
    """A sensor, reference, estimator or controller that runs every ``period`` seconds.

    ``reset`` returns the outputs held on the bus before the block first runs;
    ``update`` returns its new outputs. Both return dicts keyed by the names in ``outputs``.
    ``latency`` [s] delays what the bus sees of an update. A block may also declare
    ``input_shapes`` (signal name -> shape): the engine then checks, before anything runs, that
    each wired input has that shape (for ``"state"``: that the plant has at least that many states).
    """

    name: str
    period: float
    latency: float
    inputs: tuple[str, ...]
    outputs: Mapping[str, SignalSpec]

    def reset(self, batch: int, rngs: Sequence[np.random.Generator]) -> dict[str, np.ndarray]: ...

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]: ...


@dataclass
class KernelSetup:
    """A kernel block's per-run arrays at the start of a run.

    state : (B, S) float64
        Initial block state of every run.
    params : (B, P) float64
        Parameter row of every run.
    outputs : dict of (B, *shape) float64
        Outputs held on the bus before the first tick, keyed like ``Block.outputs``.
    """

    state: np.ndarray
    params: np.ndarray
    outputs: dict[str, np.ndarray] = field(default_factory=dict)


@runtime_checkable
class KernelBlock(Block, Protocol):
    """A block with a compiled face (module docstring: the kernel signature).

    ``kernel_setup(batch)`` gives the initial state, parameter rows and held outputs;
    ``noise_size`` is the number of standard normals drawn per tick and run; ``table_width`` the
    width of the shared per-tick table ``kernel_table(times)`` returns (shape (len(times), W)),
    evaluated at the block's tick times.

    A block whose initial state is itself random (a PWM counter's phase) sets the optional class
    attribute ``setup_draws = True``: it is then called as ``kernel_setup(batch, rngs)`` with its
    runs' Generators (the ones :meth:`Block.reset` gets), draws what it needs, and every engine
    path draws the block's per-tick normals from THE SAME Generators afterwards, so the numbers
    are those of a Python block that draws at reset and then per tick.
    """

    kernel: Any
    kernel_inputs: tuple[str | None, ...]
    noise_size: int
    table_width: int

    def kernel_setup(self, batch: int) -> KernelSetup: ...

    def kernel_table(self, times: np.ndarray) -> np.ndarray: ...
