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
4. the plant takes one RK4 (or Euler) step with the held input, its right-hand side inlined, the
   same expressions as :func:`~wheelsim.sim.integrators.integrate_span`; a state that is not
   finite or exceeds its bound stops that run and marks the step.

Runs are independent, so :meth:`FusedLoop.run` splits the batch into contiguous chunks and calls
the function on each from ``numba.get_num_threads()`` threads (it releases the GIL). A ``prange``
over runs would do the same inside numba, but its parallel pass more than doubled the compile time
of a whole loop (measured: 38 s against 14 s for the seed 000 loop), for no faster run.

The source depends only on the loop's structure (which kernels, how they are wired, which signals
are recorded, the integrator); periods, latencies, gains and initial values are arguments, so a
changed value reuses the compiled function.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

from .codegen import load_generated, qualified_name

__all__ = ["FusedLoop", "LoopStructure"]


@dataclass(frozen=True)
class LoopStructure:
    """Everything the generated source depends on (and nothing else).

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


def _source(st: LoopStructure) -> tuple[str, list]:
    """The generated module's source and the kernels it imports."""
    sig = {name: f"sig_{i}" for i, name in enumerate(st.signals)}
    sig["state"] = "x"
    kernels = [st.plant_rhs] + [blk[0] for blk in st.blocks]
    imports = []
    mod, name = qualified_name(st.plant_rhs)
    imports.append(f"from {mod} import {name} as rhs")
    for i, blk in enumerate(st.blocks):
        mod, name = qualified_name(blk[0])
        imports.append(f"from {mod} import {name} as kernel_{i}")

    args = ["n_steps", "dt", "every", "bound", "x0", "pp", "fail", "x_end", "rec_state", "per", "lat"]
    for i in range(len(st.blocks)):
        args += [f"S_{i}", f"P_{i}", f"N_{i}", f"T_{i}"]
    args += [f"I_{i}" for i in range(len(st.signals))]
    args += [f"R_{st.signals.index(n)}" for n in st.recorded]

    L = []  # body of the loop over runs: run b from start to end
    L.append("x = x0[b].copy()")
    L.append("p = pp[b]")
    L.append("n = x.shape[0]")
    L += ["k1 = np.empty(n)", "k2 = np.empty(n)", "k3 = np.empty(n)", "k4 = np.empty(n)", "tmp = np.empty(n)"]
    for i in range(len(st.signals)):
        L.append(f"sig_{i} = I_{i}[b].copy()")
    for i, (_, ins, outs, noise, table, latent) in enumerate(st.blocks):
        L.append(f"st_{i} = S_{i}[b].copy()")
        L.append(f"pa_{i} = P_{i}[b].copy()")
        L.append(f"tk_{i} = 0")
        L.append(f"nx_{i} = 0")
        L.append(f"per_{i} = per[{i}]")
        if latent:
            L.append(f"lat_{i} = lat[{i}]")
            L.append(f"ns_{i} = lat_{i} // per_{i} + 1")
            L.append(f"dl_{i} = 0")
            for j, o in enumerate(outs):
                L.append(f"q_{i}_{j} = np.empty((ns_{i}, {sig[o]}.shape[0]))")
    L.append("nr = 0")
    L.append("row = 0")
    L.append("k = 0")
    L.append("while True:")
    W = []  # inside the while loop
    for i, (_, ins, outs, noise, table, latent) in enumerate(st.blocks):
        if latent:
            W.append(f"while dl_{i} < tk_{i} and dl_{i} * per_{i} + lat_{i} <= k:")
            W.append(f"    slot = dl_{i} % ns_{i}")
            for j, o in enumerate(outs):
                W.append(f"    for j in range({sig[o]}.shape[0]):")
                W.append(f"        {sig[o]}[j] = q_{i}_{j}[slot, j]")
            W.append(f"    dl_{i} += 1")
    W.append("t = k * dt")
    for i, (_, ins, outs, noise, table, latent) in enumerate(st.blocks):
        W.append(f"if k == nx_{i}:")
        W.append(f"    nx_{i} += per_{i}")
        targets = [f"q_{i}_{j}[tk_{i} % ns_{i}]" for j in range(len(outs))] if latent else [sig[o] for o in outs]
        call = [f"tk_{i}", "t", f"st_{i}", f"pa_{i}",
                f"N_{i}[b, tk_{i}]" if noise else "EMPTY",
                f"T_{i}[tk_{i}]" if table else "EMPTY"] + ["EMPTY" if n is None else sig[n] for n in ins] + targets
        W.append(f"    kernel_{i}({', '.join(call)})")
        W.append(f"    tk_{i} += 1")
    W.append("if k == nr:")
    W.append("    nr += every")
    W.append("    for j in range(n):")
    W.append("        rec_state[b, row, j] = x[j]")
    for name in st.recorded:
        i = st.signals.index(name)
        W.append(f"    for j in range(sig_{i}.shape[0]):")
        W.append(f"        R_{i}[b, row, j] = sig_{i}[j]")
    W.append("    row += 1")
    W.append("if k >= n_steps:")
    W.append("    break")
    u = sig[st.input_signal]
    if st.method == "euler":
        W += [f"plant_rhs(t, x, {u}, p, k1)", "for i in range(n):", "    x[i] += dt * k1[i]"]
    elif st.method == "rk4":
        W += [
            f"plant_rhs(t, x, {u}, p, k1)",
            "for i in range(n):", "    tmp[i] = x[i] + 0.5 * dt * k1[i]",
            f"plant_rhs(t + 0.5 * dt, tmp, {u}, p, k2)",
            "for i in range(n):", "    tmp[i] = x[i] + 0.5 * dt * k2[i]",
            f"plant_rhs(t + 0.5 * dt, tmp, {u}, p, k3)",
            "for i in range(n):", "    tmp[i] = x[i] + dt * k3[i]",
            f"plant_rhs(t + dt, tmp, {u}, p, k4)",
            "for i in range(n):", "    x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])",
        ]
    else:
        raise ValueError(f"unknown integrator {st.method!r}")
    W += [
        "bad = False",
        "for i in range(n):",
        "    if not np.isfinite(x[i]) or abs(x[i]) > bound[i]:",
        "        bad = True",
        "if bad:",
        "    fail[b] = k + 1",
        "    break",
        "k += 1",
    ]
    L += ["    " + w for w in W]
    L.append("for j in range(n):")
    L.append("    x_end[b, j] = x[j]")

    wiring = "\n".join(
        f"#   block {i}: {qualified_name(blk[0])[1]}({', '.join(str(n) for n in blk[1])}) -> {', '.join(blk[2])}"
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
            *imports,
            "",
            "# unwired inputs, no noise, no table: a global array numba freezes into the code, so its",
            "# length 0 is a compile-time constant and a kernel's branch on it is compiled away",
            "EMPTY = np.empty(0)",
            "",
            "",
            "@njit(cache=True)",
            "def plant_rhs(t, x, u, p, out):",
            '    """The plant\'s rhs, inlined here once; the four RK4 stages call this (numba would copy',
            '    the inlined rhs into each stage, which costs compile time, not run time)."""',
            "    rhs(t, x, u, p, out)",
            "",
            "",
            "@njit(cache=True, nogil=True)",
            f"def fused({', '.join(args)}):",
            "    for b in range(x0.shape[0]):",
            *["        " + line for line in L],
            "",
        ]
    )
    return source, kernels


class FusedLoop:
    """A compiled whole-loop function for one :class:`LoopStructure` (loaded or compiled once)."""

    _loaded: dict[LoopStructure, object] = {}

    def __init__(self, structure: LoopStructure) -> None:
        self.structure = structure
        if structure not in self._loaded:
            source, kernels = _source(structure)
            self._loaded[structure] = load_generated("loop", source, kernels)
        self.module = self._loaded[structure]
        self.function = self.module.fused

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
        per recorded signal and ``state_record`` (B, R, n) are filled in place.
        """
        st = self.structure
        batch = x0.shape[0]
        fail = np.full(batch, -1, dtype=np.int64)
        x_end = np.empty_like(x0)
        per = np.asarray(periods, dtype=np.int64)
        lat = np.asarray(latencies, dtype=np.int64)

        def call(sl: slice) -> None:
            # every per-run array is sliced on its leading (run) axis: contiguous views
            args = [np.int64(n_steps), float(dt), np.int64(every), bound, x0[sl], params[sl], fail[sl], x_end[sl],
                    state_record[sl], per, lat]
            for state, prm, noise, table in block_arrays:
                args += [state[sl], prm[sl], noise[sl] if noise.shape[0] == batch else noise, table]
            args += [initial[n][sl] for n in st.signals]
            args += [records[n][sl] for n in st.recorded]
            self.function(*args)

        workers = max(1, min(numba.get_num_threads(), batch))
        if workers == 1:
            call(slice(0, batch))
        else:
            # a few chunks per thread, so runs that stop early (diverged) do not leave a thread idle
            n_chunks = min(batch, 4 * workers)
            edges = np.linspace(0, batch, n_chunks + 1).round().astype(int)
            with ThreadPoolExecutor(workers) as pool:
                list(pool.map(call, [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]))
        return fail, x_end
