"""Several simulators of one loop structure as ONE fused call: a tuner's population in one batch.

A tuner scores P candidate parameter sets on N robots each. The candidates differ only in values
(gains, time constants, saturations), which the fused loop takes as per-run arguments (a block's
parameter row, its state, its initial outputs; the plant's parameter row and initial state,
:mod:`wheelsim.sim.compiler`). So P simulators of identical structure are one batch of
sum(B_i) runs: :func:`run_stacked` sets each up exactly as :meth:`Simulator.run` would
(:meth:`Simulator.fused_setup`, same random streams from its own run indices), concatenates
their per-run arrays along the run axis and calls the compiled loop once. Runs of a fused call are
independent (the generated function loops over runs with nothing shared but read-only tables),
so run j of simulator i is bitwise equal to that run of ``simulators[i].run(...)`` alone
(tests/test_stacking.py).

Identical structure means: every simulator takes the fused path, and they share the
:class:`~wheelsim.sim.compiler.LoopStructure` (kernels, wiring, recorded signals, integrator),
the plant step, the number of steps, the record period, every block's period and latency, the
divergence bound, the signal shapes, every block's state and parameter widths, and every block's
time table (a table is one array for all runs of a call). :func:`stack_problem` says which of
these differ; :func:`run_stacked` raises :class:`StackingError` with that reason.

A run that diverges does not raise here (as :meth:`Simulator.run` does): its records hold NaN
from the failing step on and :attr:`StackedRun.diverged` marks it, so one bad candidate does not
stop the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import progress
from ..resources import require_memory
from .compiler import FusedLoop
from .engine import Simulator
from .result import Result

__all__ = ["StackingError", "StackedRun", "stack_problem", "run_stacked"]


class StackingError(ValueError):
    """The simulators cannot run as one fused call (the message says what differs)."""


@dataclass
class StackedRun:
    """What :func:`run_stacked` returns, one entry per simulator.

    Attributes
    ----------
    results
        Each simulator's :class:`~wheelsim.sim.Result` (its runs, in its run order).
    diverged
        (B_i,) bool per simulator: the run left its divergence bound (or was not finite).
    fail_time
        (B_i,) per simulator: the time [s] it diverged, NaN where it did not.
    """

    results: list[Result]
    diverged: list[np.ndarray]
    fail_time: list[np.ndarray]


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def stack_problem(simulators: Sequence[Simulator]) -> str:
    """Why ``simulators`` cannot run as one fused call ('' when they can), from their settings alone.

    What only set-up reveals (state and parameter widths, tables) :func:`run_stacked` checks.
    """
    if not simulators:
        return "no simulators given"
    for i, sim in enumerate(simulators):
        if sim.path != "fused":
            return f"simulator {i} does not run fused ({sim.fuse_reason})"
    ref = simulators[0]
    checks = [
        ("the plant step dt", lambda s: s.dt),
        ("the number of steps (duration)", lambda s: s.n_steps),
        ("the record period", lambda s: s.record_every),
        ("the integrator", lambda s: s.integrator),
        ("the block periods", lambda s: tuple(s.periods)),
        ("the block latencies", lambda s: tuple(s.latencies)),
        ("the plant states", lambda s: tuple(s.plant.state_names)),
        ("the signals and their shapes", lambda s: tuple((n, sp.shape) for n, sp in s.specs.items())),
        ("the recorded signals", lambda s: s.record),
        ("the block names", lambda s: tuple(b.name for b in s.blocks)),
    ]
    for i, sim in enumerate(simulators[1:], start=1):
        for what, get in checks:
            if get(sim) != get(ref):
                return f"simulator {i} differs from simulator 0 in {what}: {get(sim)!r} against {get(ref)!r}"
        if not _same_bits(sim.bound, ref.bound):
            return f"simulator {i} differs from simulator 0 in the divergence bound"
    return ""


def _setup_problem(sims: Sequence[Simulator], setups: list[dict]) -> str:
    ref = setups[0]
    for i, (sim, su) in enumerate(zip(sims[1:], setups[1:]), start=1):
        if su["structure"] != ref["structure"]:
            return f"simulator {i} has another loop structure (kernels or wiring) than simulator 0"
        if su["x0"].shape[1:] != ref["x0"].shape[1:] or su["params"].shape[1:] != ref["params"].shape[1:]:
            return f"simulator {i}'s plant has another state or parameter width than simulator 0's"
        for n in ref["flat"]:
            if su["flat"][n].shape[1:] != ref["flat"][n].shape[1:]:
                return f"simulator {i}'s initial {n!r} has another width than simulator 0's"
        for block, (st, pa, table), (st0, pa0, table0) in zip(sim.blocks, su["per_block"], ref["per_block"]):
            if st.shape[1:] != st0.shape[1:] or pa.shape[1:] != pa0.shape[1:]:
                return f"block {block.name!r} of simulator {i} has another state or parameter width than simulator 0's"
            if not _same_bits(table, table0):
                return (f"block {block.name!r} of simulator {i} has another time table than simulator 0's "
                        "(a table is shared by every run of one call)")
    return ""


def run_stacked(simulators: Sequence[Simulator], run_indices: Sequence[Sequence[int]], seed: int) -> StackedRun:
    """Run every simulator's runs as one fused batch; results bitwise those of each run alone.

    Parameters
    ----------
    simulators
        Simulators of one structure (module docstring), e.g. one per candidate parameter set.
    run_indices
        Per simulator, the run indices picking its random streams (as in :meth:`Simulator.run`);
        common random numbers: give every simulator the same list.
    seed
        The scenario seed of every random stream.

    Raises
    ------
    StackingError
        When the simulators differ in structure (the message names what).
    """
    sims = list(simulators)
    if len(run_indices) != len(sims):
        raise ValueError(f"run_indices needs one list per simulator: {len(sims)} simulators, {len(run_indices)} lists")
    problem = stack_problem(sims)
    if problem:
        raise StackingError(problem)
    runs = [[int(r) for r in ri] for ri in run_indices]
    sizes = [len(r) for r in runs]
    if min(sizes) < 1:
        raise ValueError("every simulator needs at least one run")
    ref = sims[0]
    total, n_steps, every = sum(sizes), ref.n_steps, ref.record_every
    n_rec = n_steps // every + 1
    values = len(ref.plant.state_names) + sum(int(np.prod(ref.specs[n].shape)) for n in ref.record)
    require_memory(8.0 * total * n_rec * values, f"the recorded time series of {total} stacked run(s) x {n_rec} samples")
    setups = [sim.fused_setup(b, seed, r) for sim, b, r in zip(sims, sizes, runs)]
    problem = _setup_problem(sims, setups)
    if problem:
        raise StackingError(problem)
    loop = FusedLoop(setups[0]["structure"])
    starts = np.concatenate([[0], np.cumsum(sizes)])
    n_x = setups[0]["x0"].shape[1]
    state_rec = np.full((total, n_rec, n_x), np.nan)
    bus_rec = {n: np.full((total, n_rec, ref.specs[n].size), np.nan) for n in ref.record}
    fail = np.full(total, -1, dtype=np.int64)
    chunk = ref.fused_chunk(total, setups[0]["ticks"])
    with progress.simulation(total, n_steps) as task:
        for lo in range(0, total, chunk):
            hi = min(total, lo + chunk)
            parts = []  # (simulator, its local slice) overlapping rows lo:hi, in order
            for i in range(len(sims)):
                a, b = max(lo, starts[i]), min(hi, starts[i + 1])
                if a < b:
                    parts.append((i, slice(int(a - starts[i]), int(b - starts[i]))))
            noises = [sims[i].fused_noise(setups[i], sl) for i, sl in parts]

            def cat(get):
                return np.ascontiguousarray(np.concatenate([get(setups[i], sl) for i, sl in parts]))

            arrays = []
            for j, blk in enumerate(ref.blocks):
                table = setups[0]["per_block"][j][2]
                st = cat(lambda su, sl: su["per_block"][j][0][sl])
                pa = cat(lambda su, sl: su["per_block"][j][1][sl])
                noise = (np.ascontiguousarray(np.concatenate([nz[j] for nz in noises])) if blk.noise_size
                         else np.zeros((1, 1, 0)))
                arrays.append((st, pa, noise, table))
            f, _ = loop.run(
                n_steps=n_steps, dt=ref.dt, every=every, bound=ref.bound,
                x0=cat(lambda su, sl: su["x0"][sl]), params=cat(lambda su, sl: su["params"][sl]),
                periods=ref.periods, latencies=ref.latencies, block_arrays=arrays,
                initial={n: cat(lambda su, sl, n=n: su["flat"][n][sl]) for n in setups[0]["flat"]},
                records={n: v[lo:hi] for n, v in bus_rec.items()}, state_record=state_rec[lo:hi],
            )
            fail[lo:hi] = f
            task.update((hi - lo) * n_steps)
    results, diverged, fail_time = [], [], []
    for i, sim in enumerate(sims):
        a, b = int(starts[i]), int(starts[i + 1])
        bus = {n: v[a:b].reshape((b - a, n_rec) + sim.specs[n].shape).copy() for n, v in bus_rec.items()}
        results.append(sim._result(state_rec[a:b].copy(), bus, seed, runs[i]))
        diverged.append(fail[a:b] >= 0)
        fail_time.append(np.where(fail[a:b] >= 0, fail[a:b] * sim.dt, np.nan))
    return StackedRun(results, diverged, fail_time)
