"""The loop compiler: one generated numba function runs a whole closed loop, every step of every run.

Given a :class:`~wheelsim.sim.protocols.CompiledPlant` and kernel blocks
(:mod:`wheelsim.sim.protocols`), :class:`FusedLoop` writes the Python source of one function and
compiles it with ``numba.njit(cache=True, nogil=True)`` (see :mod:`wheelsim.sim.codegen` for
where it is written and why it is never stale). The function repeats, run by run, exactly what the
Python engine (:class:`~wheelsim.sim.Simulator`) does, so the two are bitwise equal:

1. at step k, the outputs of latent blocks whose delay has elapsed reach the bus (in tick order);
2. every block due at k (``k`` a multiple of its period) runs its kernel, in the given order,
   reading the bus and writing its outputs there (held until its next tick) or, with a latency,
   into a delay line;
3. the bus and the state are recorded when k is a multiple of the record period;
4. the plant takes one RK4 (or Euler) step with the held input, the same expressions as
   :func:`~wheelsim.sim.integrators.integrate_span`, calling the plant's right-hand side compiled
   once for every loop (:func:`plant_function`); a state that is not finite or exceeds its bound
   stops that run and marks the step.

The function allocates nothing and compiles without numba's reference counting (see
:func:`_source`); block kernels are inlined into it.

Runs are independent, so :meth:`FusedLoop.run` splits the batch into contiguous chunks and calls
the function on each from ``numba.get_num_threads()`` threads (it releases the GIL). A ``prange``
over runs would do the same inside numba, but its parallel pass more than doubled the compile time
of a whole loop (measured: 38 s against 14 s for the seed 000 loop), for no faster run.

The source depends only on the loop's structure (which kernels, how they are wired, which signals
are recorded, the integrator, :class:`LoopSizes`); periods, latencies, gains and initial values are
arguments, so a changed value reuses the compiled function.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np
from numba.core.errors import NumbaError

from .codegen import load_generated, qualified_name, unbound
from .views import vector_view

__all__ = ["FusedLoop", "LoopStructure", "LoopSizes", "plant_function"]


@dataclass(frozen=True)
class LoopStructure:
    """Everything the generated source depends on besides the array sizes of :class:`LoopSizes`
    (and nothing else).

    plant_rhs
        The plant's per-run right-hand side.
    method
        ``"rk4"`` or ``"euler"``.
    blocks
        Per block: (kernel, kernel input names (None: unwired), output names, has noise, has table,
        has latency).
    signals
        Bus signal names in a fixed order ("state" is the plant state, not a bus signal).
    input_signal
        The bus signal driving the plant.
    recorded
        Bus signals recorded (the state always is).
    """

    plant_rhs: object
    method: str
    blocks: tuple[tuple[object, tuple[str | None, ...], tuple[str, ...], bool, bool, bool], ...]
    signals: tuple[str, ...]
    input_signal: str
    recorded: tuple[str, ...]


@dataclass(frozen=True)
class LoopSizes:
    """The array sizes the generated source writes in as literals (structure, never values).

    n_states
        Plant state size: every state loop and the RK4 stages have a constant trip count.
    signals
        Per bus signal of :attr:`LoopStructure.signals`: its flattened size if some kernel reads it
        (or it drives the plant), else None. A kernel sizes its loops from its inputs (channels,
        axes, inputs), so with literal input lengths LLVM unrolls them; outputs nobody reads, block
        states and parameter rows keep run-time lengths, so loops that differ only in those (an
        observer of order 1 or 2, with its longer state) share one compiled function.
    """

    n_states: int
    signals: tuple[int | None, ...]


def _source(st: LoopStructure, sz: LoopSizes, nrt: bool = False) -> tuple[str, list]:
    """The generated module's source and the kernels it imports.

    The function is compiled without numba's reference counting (``_nrt=False``): it allocates
    nothing (the caller passes every buffer), so its array views need no counts, and none of the
    atomic increments and decrements numba would otherwise emit around every inlined kernel call
    (about 14 per block tick, and 8 per call of a non-inlined right-hand side) is left in the loop.
    The bus signals kernels read are borrowed views (:mod:`wheelsim.sim.views`) of literal length
    (:class:`LoopSizes`), so the loop counts kernels derive from them are constants.

    ``nrt=True`` compiles it with reference counting: the fallback for a kernel that allocates
    (which the block contract forbids, but a user's kernel may do; :meth:`FusedLoop.run`).
    """
    sig = {name: f"sig_{i}" for i, name in enumerate(st.signals)}
    sig["state"] = "x"
    n = sz.n_states
    plant = plant_function(st.plant_rhs)
    kernels = [plant] + [blk[0] for blk in st.blocks]
    imports = [f"from {plant.py_func.__module__} import rhs"]
    for i, blk in enumerate(st.blocks):
        mod, name = qualified_name(blk[0])
        imports.append(f"from {mod} import {name} as kernel_{i}")

    args = ["n_steps", "dt", "every", "bound", "X", "pp", "fail", "rec_state", "per", "lat", "work"]
    for i, blk in enumerate(st.blocks):
        args += [f"S_{i}", f"P_{i}", f"N_{i}", f"T_{i}"]
        if blk[5]:
            args += [f"D_{i}_{j}" for j in range(len(blk[2]))]
    args += [f"I_{i}" for i in range(len(st.signals))]
    args += [f"R_{st.signals.index(name)}" for name in st.recorded]

    L = []  # body of the loop over runs b
    L.append("x = X[b]")
    L.append("p = pp[b]")
    for i, w in enumerate(sz.signals):
        L.append(f"sig_{i} = I_{i}[b]" if w is None else f"sig_{i} = vector_view(I_{i}, b * {w}, {w})")
    for i, blk in enumerate(st.blocks):
        L.append(f"st_{i} = S_{i}[b]")
        L.append(f"pa_{i} = P_{i}[b]")
        L.append(f"tk_{i} = 0")
        L.append(f"nx_{i} = 0")
        L.append(f"per_{i} = per[{i}]")
        if blk[5]:
            L.append(f"lat_{i} = lat[{i}]")
            L.append(f"ns_{i} = lat_{i} // per_{i} + 1")
            L.append(f"dl_{i} = 0")
    L.append("nr = 0")
    L.append("row = 0")
    L.append("k = 0")
    L.append("while True:")
    W = []  # inside the while loop
    for i, (_, _ins, outs, _noise, _table, latent) in enumerate(st.blocks):
        if latent:
            W.append(f"while dl_{i} < tk_{i} and dl_{i} * per_{i} + lat_{i} <= k:")
            W.append(f"    slot = dl_{i} % ns_{i}")
            for j, o in enumerate(outs):
                W.append(f"    for j in range({sig[o]}.shape[0]):")
                W.append(f"        {sig[o]}[j] = D_{i}_{j}[slot, j]")
            W.append(f"    dl_{i} += 1")
    W.append("t = k * dt")
    for i, (_, ins, outs, noise, table, latent) in enumerate(st.blocks):
        W.append(f"if k == nx_{i}:")
        W.append(f"    nx_{i} += per_{i}")
        if latent:
            W.append(f"    slot = tk_{i} % ns_{i}")
            targets = [f"D_{i}_{j}[slot]" for j in range(len(outs))]
        else:
            targets = [sig[o] for o in outs]
        call = [f"tk_{i}", "t", f"st_{i}", f"pa_{i}",
                f"N_{i}[b, tk_{i}]" if noise else "EMPTY",
                f"T_{i}[tk_{i}]" if table else "EMPTY"] + ["EMPTY" if n_ is None else sig[n_] for n_ in ins] + targets
        W.append(f"    kernel_{i}({', '.join(call)})")
        W.append(f"    tk_{i} += 1")
    W.append("if k == nr:")
    W.append("    nr += every")
    W.append(f"    for j in range({n}):")
    W.append("        rec_state[b, row, j] = x[j]")
    for name in st.recorded:
        i = st.signals.index(name)
        w = sz.signals[i]
        W.append(f"    for j in range({f'sig_{i}.shape[0]' if w is None else w}):")
        W.append(f"        R_{i}[b, row, j] = sig_{i}[j]")
    W.append("    row += 1")
    W.append("if k >= n_steps:")
    W.append("    break")
    u = sig[st.input_signal]
    if st.method == "euler":
        W += [f"rhs(t, x, {u}, p, k1)", f"for i in range({n}):", "    x[i] += dt * k1[i]"]
    elif st.method == "rk4":
        # the four stages in a loop around ONE call of the plant function; stage s writes k_(s+1)
        # into work[s n:(s + 1) n] and evaluates at tmp = x + h_s k_s, with the same expressions
        # as integrate_span
        W += [
            "for s in range(4):",
            "    if s == 0:",
            "        ts = t",
            f"        for i in range({n}):",
            "            tmp[i] = x[i]",
            "    elif s == 3:",
            "        ts = t + dt",
            f"        for i in range({n}):",
            "            tmp[i] = x[i] + dt * k3[i]",
            "    else:",
            "        ts = t + 0.5 * dt",
            f"        for i in range({n}):",
            f"            tmp[i] = x[i] + 0.5 * dt * work[(s - 1) * {n} + i]",
            f"    rhs(ts, tmp, {u}, p, vector_view(work, s * {n}, {n}))",
            f"for i in range({n}):",
            "    x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])",
        ]
    else:
        raise ValueError(f"unknown integrator {st.method!r}")
    W += [
        "bad = False",
        f"for i in range({n}):",
        "    if not np.isfinite(x[i]) or abs(x[i]) > bound[i]:",
        "        bad = True",
        "if bad:",
        "    fail[b] = k + 1",
        "    break",
        "k += 1",
    ]
    L += ["    " + w for w in W]

    wiring = "\n".join(
        f"#   block {i}: {qualified_name(blk[0])[1]}({', '.join(str(n_) for n_ in blk[1])}) -> {', '.join(blk[2])}"
        + ("  [latency]" if blk[5] else "")
        for i, blk in enumerate(st.blocks)
    )
    source = "\n".join(
        [
            '"""A fused closed loop, generated by wheelsim.sim.compiler; do not edit (it is rewritten)."""',
            f"# plant: {qualified_name(st.plant_rhs)[1]}, integrator {st.method}, input {st.input_signal}",
            wiring,
            "import numpy as np",
            "from numba import njit",
            "from wheelsim.sim.views import vector_view",
            *imports,
            "",
            "# unwired inputs, no noise, no table: a global array numba freezes into the code, so its",
            "# length 0 is a compile-time constant and a kernel's branch on it is compiled away",
            "EMPTY = np.empty(0)",
            "",
            "",
            "@njit(cache=True, nogil=True)" if nrt else "@njit(cache=True, nogil=True, _nrt=False)",
            f"def fused({', '.join(args)}):",
            f"    k1 = vector_view(work, 0, {n})",
            f"    k2 = vector_view(work, {n}, {n})",
            f"    k3 = vector_view(work, {2 * n}, {n})",
            f"    k4 = vector_view(work, {3 * n}, {n})",
            f"    tmp = vector_view(work, {4 * n}, {n})",
            "    for b in range(X.shape[0]):",
            *["        " + line for line in L],
            "",
        ]
    )
    return source, kernels


_PLANT_FUNCTIONS: dict[object, object] = {}


def plant_function(rhs):
    """The plant's right-hand side compiled on its own, without reference counting, for every loop.

    ``rhs`` is the plant's ``@njit(inline="always")`` kernel; the generated module
    ``wheelsim_rhs_<key>`` (key: the source of ``rhs`` and of what it calls, so an edited model
    is a new module) wraps it in ``rhs(t, x, u, p, out)`` compiled with ``_nrt=False`` and cached
    on disk. Every fused loop of that plant calls this one function, so the model (for omni3 the
    largest piece of a loop, a quarter of its compile time) is compiled once per install rather
    than once per loop structure; the call costs no measurable run time (four calls a step).
    """
    rhs = unbound(rhs)
    if rhs not in _PLANT_FUNCTIONS:
        mod, name = qualified_name(rhs)
        source = (
            f'"""The plant function of {mod}.{name} for fused loops (generated by wheelsim.sim.compiler)."""\n'
            "from numba import njit\n"
            f"from {mod} import {name} as kernel\n\n\n"
            "@njit(cache=True, nogil=True, _nrt=False)\n"
            "def rhs(t, x, u, p, out):\n"
            "    kernel(t, x, u, p, out)\n"
        )
        _PLANT_FUNCTIONS[rhs] = load_generated("rhs", source, [rhs]).rhs
    return _PLANT_FUNCTIONS[rhs]


class FusedLoop:
    """A compiled whole-loop function for one :class:`LoopStructure`, loaded or compiled on the first
    :meth:`run` (the array sizes, part of the generated source, are known then) and kept per
    (structure, sizes) in :attr:`_loaded`."""

    _loaded: dict[tuple[LoopStructure, LoopSizes, bool], object] = {}

    def __init__(self, structure: LoopStructure) -> None:
        self.structure = structure
        self.module = None
        self.function = None

    def load(self, sizes: LoopSizes, nrt: bool = False):
        """The generated module for these sizes (written, imported and compiled once per process)."""
        key = (self.structure, sizes, nrt)
        if key not in self._loaded:
            source, kernels = _source(self.structure, sizes, nrt)
            self._loaded[key] = load_generated("loop", source, [*kernels, vector_view])
        self.module = self._loaded[key]
        self.function = self.module.fused
        return self.function

    def run(
        self,
        *,
        n_steps: int,
        dt: float,
        every: int,
        bound: np.ndarray,
        x0: np.ndarray,
        params: np.ndarray,
        periods: Sequence[int],
        latencies: Sequence[int],
        block_arrays: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
        initial: Mapping[str, np.ndarray],
        records: Mapping[str, np.ndarray],
        state_record: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Run every run of the batch; returns (fail step per run, -1 if none; final states).

        ``block_arrays``: per block (state (B, S), params (B, P), noise (B, ticks, d) or empty,
        table (ticks, W) or empty); ``initial`` (B, size) per bus signal; ``records`` (B, R, size)
        per recorded signal and ``state_record`` (B, R, n) are filled in place. Nothing passed in
        is modified except the records: the function works on copies of the states and the bus.
        """
        st = self.structure
        batch, n = x0.shape
        read = {name for blk in st.blocks for name in blk[1] if name is not None} | {st.input_signal}
        sizes = LoopSizes(int(n), tuple(int(initial[name].shape[1]) if name in read else None for name in st.signals))
        fn = self.load(sizes, nrt=(self.structure, sizes, True) in self._loaded)
        fail = np.full(batch, -1, dtype=np.int64)
        x_end = np.array(x0, dtype=float, order="C")  # advanced in place: the final states
        per = np.asarray(periods, dtype=np.int64)
        lat = np.asarray(latencies, dtype=np.int64)
        states = [np.array(s, dtype=float, order="C") for s, _, _, _ in block_arrays]  # advanced in place
        bus = [np.array(initial[name], dtype=float, order="C") for name in st.signals]  # likewise
        widths = {name: bus[i].shape[1] for i, name in enumerate(st.signals)}
        # slots of each latent block's delay line: the outputs of its last lat // per + 1 ticks
        slots = [int(lat[i]) // int(per[i]) + 1 if blk[5] else 0 for i, blk in enumerate(st.blocks)]

        def call(sl: slice) -> list:
            # the arguments for the runs of sl: every per-run array is sliced on its leading (run)
            # axis, contiguous views; a signal of literal length is passed flat (run b's at b * size)
            args = [np.int64(n_steps), float(dt), np.int64(every), bound, x_end[sl], params[sl], fail[sl],
                    state_record[sl], per, lat, np.empty(5 * n)]
            for i, ((_, prm, noise, table), blk) in enumerate(zip(block_arrays, st.blocks)):
                args += [states[i][sl], prm[sl], noise[sl] if blk[3] else _NO_NOISE, table if blk[4] else _NO_TABLE]
                if blk[5]:  # this call's own delay line, reused run after run
                    args += [np.empty((slots[i], widths[o])) for o in blk[2]]
            args += [v[sl] if w is None else v[sl].reshape(-1) for v, w in zip(bus, sizes.signals)]
            args += [records[name][sl] for name in st.recorded]
            return args

        workers = max(1, min(numba.get_num_threads(), batch))
        # a few chunks per thread, so runs that stop early (diverged) do not leave a thread idle
        n_chunks = 1 if workers == 1 else min(batch, 4 * workers)
        edges = np.linspace(0, batch, n_chunks + 1).round().astype(int)
        chunks = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
        if not fn.signatures:  # first call in this process: compiles (or loads) it, here, before the pool
            first = call(chunks[0])
            try:
                fn(*first)
            except NumbaError:
                # a kernel that allocates cannot compile without NRT (numba says so in several ways):
                # the same loop with it; a kernel that is broken fails there too, with numba's usual error
                self._loaded.pop((self.structure, sizes, False), None)
                fn = self.load(sizes, nrt=True)  # later runs of this loop go straight to it
                fn(*call(chunks[0]))
            chunks = chunks[1:]
        if len(chunks) == 1 or workers == 1:
            for sl in chunks:
                fn(*call(sl))
        else:
            with ThreadPoolExecutor(workers) as pool:
                list(pool.map(lambda sl: fn(*call(sl)), chunks))
        return fail, x_end


#: What the function gets for a block without noise or without a table (never read).
_NO_NOISE = np.zeros((1, 1, 0))
_NO_TABLE = np.zeros((1, 0))
