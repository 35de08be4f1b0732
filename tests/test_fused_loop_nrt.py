"""A kernel that allocates still runs fused: the loop compiler falls back to reference counting.

The generated loop compiles without numba's reference counting (``_nrt=False``) because the block
contract has kernels allocate nothing. A user's kernel that allocates anyway (here: a scratch
``np.empty`` per tick) cannot compile that way; the loop is then compiled with reference counting
and must still equal the Python path bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from kernel_toys import KernelOffset, NoisyPosition, Oscillator, Schedule, ToyPI
from wheelsim.sim import FusedLoop, Simulator

DT = 1e-3


@njit(cache=True, inline="always")
def allocating_offset_kernel(tick, t, state, params, noise, table, out):
    scratch = np.empty(1)  # what the contract forbids: an allocation per tick
    scratch[0] = params[0] * 2.0
    out[0] = scratch[0] - params[0]


class AllocatingOffset(KernelOffset):
    """KernelOffset's constant, computed through a per-tick allocation."""

    kernel = staticmethod(allocating_offset_kernel)


def _loop(path):
    blocks = [AllocatingOffset(4 * DT, value=0.03), NoisyPosition(3 * DT, 0.01), Schedule(5 * DT),
              ToyPI(10 * DT, offset="offset")]
    return Simulator(Oscillator(), blocks, dt=DT, duration=0.3, record_period=2 * DT, path=path)


def test_an_allocating_kernel_runs_fused_with_reference_counting_and_equals_python():
    fused = _loop("fused").run(batch=5, seed=2)
    python = _loop("python").run(batch=5, seed=2)
    assert fused.meta["path"] == "fused"
    for name in python.signals:
        assert np.array_equal(fused[name], python[name], equal_nan=True), name
    assert np.all(fused["offset"] == 0.03)
    assert any(nrt for (_, _, nrt) in FusedLoop._loaded)  # the loop that ran is the NRT one
