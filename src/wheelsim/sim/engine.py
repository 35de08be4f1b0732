"""The closed-loop engine: a fixed-step plant and multi-rate blocks on an integer step counter.

Time is the step counter ``k`` (t = k * dt, never an accumulated float; DESIGN.md principle 3).
At every step where some block is due, the engine

1. delivers the sensor outputs whose latency has elapsed,
2. runs the due blocks in the order given (sensors first, then estimators, then controllers), each
   reading the plant state and the signal bus and writing its outputs to the bus, where they are
   held (zero-order hold) until the block runs again,
3. integrates the plant with the compiled :func:`~wheelsim.sim.integrators.integrate_span` up to
   the next such step, its input held.

Between events no Python runs, so a loop whose controllers run every 10 ms pays the interpreter
once per 10 plant steps at dt = 1 ms. A block with ``latency > 0`` computes its output at its tick
from the state at that tick, and the bus sees it ``latency`` later.

That is the Python path, the reference and the path for blocks written in plain Python. When the
plant has a compiled right-hand side and every block a kernel (the contract of
:mod:`wheelsim.sim.protocols`), :class:`Simulator` instead hands the loop to the loop compiler
(:mod:`wheelsim.sim.compiler`), which runs the same steps in one generated numba function; the
two paths are bitwise equal (tests/test_fused_loop.py).
"""

from __future__ import annotations

import zlib
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Mapping, Sequence

import numba
import numpy as np

from .. import progress
from ..errors import SimulationDiverged
from ..resources import require_memory
from .codegen import unbound
from .compiler import FusedLoop, LoopStructure
from .integrators import METHODS, integrate_span
from .protocols import Block, CompiledPlant, KernelBlock, Plant, SignalSpec
from .result import Result

__all__ = ["Simulator", "steps_of", "run_generators", "draw_normals", "writable", "PATHS"]

#: How :meth:`Simulator.run` may run a loop: ``"auto"`` fuses it when it can.
PATHS = ("auto", "fused", "python")

#: Most bytes of pre-drawn noise one fused call holds; larger batches run in chunks of runs.
NOISE_BUDGET = 256 * 2**20

#: Fewest runs in one fused call when progress is shown (it then runs in ~20 chunks, each a report).
PROGRESS_CHUNK = 16


def _compiled_span(args: tuple):
    """Run ``integrate_span(*args)`` once and return its compiled entry point for these types.

    Calling the entry point skips numba's argument typing, which for the first-class ``deriv``
    function costs about 8 us per call: most of a call's overhead when a controller runs every
    plant step. The engine passes the same types every call (float64 C arrays, ints, a float).
    """
    integrate_span(*args)
    signature = tuple(numba.typeof(a) for a in args)
    overload = integrate_span.overloads.get(signature)
    return overload.entry_point if overload is not None else integrate_span


def writable(a) -> np.ndarray:
    """``a`` as a C-contiguous, writable float64 array, copied only when it is not one already.

    Every array handed to compiled code goes through here: a read-only array (``np.broadcast_to``
    makes them) is another numba type, and would compile the whole fused loop a second time.
    """
    return np.require(a, dtype=float, requirements=("C", "W"))


def input_shape_problem(name: str, shape: tuple[int, ...], specs: Mapping[str, SignalSpec], n_states: int) -> str:
    """Why input ``name`` cannot have ``shape`` on this bus ('' when it can; unwritten signals are
    reported elsewhere). For ``"state"`` the plant needs at least ``shape[0]`` states."""
    if name == "state":
        return "" if n_states >= shape[0] else f"reads {shape[0]} plant states, the plant has {n_states}"
    spec = specs.get(name)
    if spec is None or spec.shape == shape:
        return ""
    return f"expects {name!r} of shape {shape}, it has shape {spec.shape}"


def steps_of(seconds: float, dt: float, what: str) -> int:
    """Convert a duration to a whole number of plant steps, or raise ValueError naming ``what``."""
    if not abs(seconds / dt) < 2**53:  # also NaN and inf
        raise ValueError(f"{what} = {seconds!r} s is not a finite number of plant steps of dt = {dt!r} s")
    steps = round(seconds / dt)
    if steps < 0 or abs(steps * dt - seconds) > 1e-9 * max(1.0, abs(seconds)):
        raise ValueError(f"{what} = {seconds!r} s is not a whole multiple of the plant step dt = {dt!r} s")
    return int(steps)


def run_generators(seed: int, run_indices: Sequence[int], component: str) -> list[np.random.Generator]:
    """One independent Generator per run for one component.

    Stream = ``SeedSequence(seed, spawn_key=(run_index, crc32(component)))``, so a run draws the
    same numbers whatever batch it is in and whatever other components exist (principle 4).
    """
    tag = zlib.crc32(component.encode())
    return [
        np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(r), tag))) for r in run_indices
    ]


def draw_normals(seed: int, run_indices: Sequence[int], component: str, shape: tuple[int, ...]) -> np.ndarray:
    """(B, *shape) standard normals, run ``i`` from its own :func:`run_generators` stream.

    A Generator gives the same sequence drawn in chunks or at once, so these are the numbers a
    block drawing tick by tick sees. A run index that occurs more than once (common random numbers)
    is drawn once; the streams are filled on threads (numpy releases the GIL while it fills).
    """
    unique, where = np.unique(np.asarray(run_indices, dtype=np.int64), return_inverse=True)
    drawn = np.empty((len(unique),) + tuple(shape))
    rngs = run_generators(seed, [int(r) for r in unique], component)
    workers = max(1, min(numba.get_num_threads(), len(unique)))
    if workers == 1:
        for g, out in zip(rngs, drawn):
            g.standard_normal(out=out)
    else:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(lambda i: rngs[i].standard_normal(out=drawn[i]), range(len(unique))))
    if np.array_equal(where.ravel(), np.arange(len(run_indices))):
        return drawn
    return drawn[where.ravel()]


class Simulator:
    """A plant and its blocks, ready to run batches.

    Parameters
    ----------
    plant
        The continuous-time plant; its input is the bus signal ``plant.input_signal``.
    blocks
        Sensors, estimators, controllers, in the order they run within one step.
    dt
        Plant step [s].
    duration
        Simulated time [s]; a whole number of steps.
    integrator
        ``"rk4"`` (default) or ``"euler"``.
    record_period
        Sample period of the recorded time series [s]; default ``dt``.
    divergence_bound
        Largest admissible ``abs`` of each state: a float for all, or a mapping from state name to
        bound (others unbounded). Non-finite states always count as diverged.
    path
        ``"auto"`` (default): the fused loop when the plant has a compiled right-hand side and
        every block a kernel (:mod:`wheelsim.sim.protocols`), else the Python engine;
        ``"fused"`` insists on the fused loop (a ``ValueError`` says why it cannot);
        ``"python"`` always steps the blocks from Python. Both give bitwise the same numbers;
        ``Result.meta["path"]`` and ``["path_reason"]`` say which ran and why.
    record
        Bus signals kept in the Result (default: all); the plant state is always kept.
    """

    def __init__(
        self,
        plant: Plant,
        blocks: Sequence[Block],
        dt: float,
        duration: float,
        integrator: str = "rk4",
        record_period: float | None = None,
        divergence_bound: float | Mapping[str, float] = np.inf,
        path: str = "auto",
        record: Sequence[str] | None = None,
    ) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        if integrator not in METHODS:
            raise ValueError(f"integrator must be one of {sorted(METHODS)}, got {integrator!r}")
        self.plant = plant
        self.blocks = list(blocks)
        self.dt = float(dt)
        self.integrator = integrator
        self.n_steps = steps_of(duration, dt, "duration")
        self.record_every = steps_of(record_period if record_period is not None else dt, dt, "record_period")
        if self.record_every < 1:
            raise ValueError("record_period must be at least one plant step")
        self.periods = [steps_of(b.period, dt, f"{b.name}.period") for b in self.blocks]
        self.latencies = [steps_of(getattr(b, "latency", 0.0), dt, f"{b.name}.latency") for b in self.blocks]
        for b, p in zip(self.blocks, self.periods):
            if p < 1:
                raise ValueError(f"{b.name}.period must be at least one plant step")
        self.bound = self._bound_vector(divergence_bound)
        self.specs = self._check_wiring()
        if path not in PATHS:
            raise ValueError(f"path must be one of {list(PATHS)}, got {path!r}")
        self.record = tuple(self.specs) if record is None else tuple(dict.fromkeys(record))
        unknown = [n for n in self.record if n not in self.specs]
        if unknown:
            raise ValueError(f"record names signals no block writes: {unknown}; signals: {sorted(self.specs)}")
        self.fusable, self.fuse_reason = self._fusable()
        if path == "fused" and not self.fusable:
            raise ValueError(f"this loop cannot be fused: {self.fuse_reason}")
        self.path = "fused" if path == "fused" or (path == "auto" and self.fusable) else "python"
        if path == "python" and self.fusable:
            self.fuse_reason = "path='python' was asked for (the loop could be fused)"

    # ------------------------------------------------------------------ setup
    def _bound_vector(self, bound: float | Mapping[str, float]) -> np.ndarray:
        names = self.plant.state_names
        if isinstance(bound, Mapping):
            unknown = set(bound) - set(names)
            if unknown:
                raise ValueError(f"divergence_bound names unknown states {sorted(unknown)}; states: {list(names)}")
            return np.array([float(bound.get(n, np.inf)) for n in names])
        return np.full(len(names), float(bound))

    def _check_wiring(self) -> dict[str, SignalSpec]:
        specs: dict[str, SignalSpec] = {}
        for block in self.blocks:
            for name, spec in block.outputs.items():
                if name in specs or name == "state":
                    raise ValueError(f"signal {name!r} is written by two blocks")
                specs[name] = spec
        for block in self.blocks:
            for name in block.inputs:
                if name != "state" and name not in specs:
                    raise ValueError(f"block {block.name!r} reads {name!r}, which no block writes")
        n_states = len(self.plant.state_names)
        for block in self.blocks:
            for name, shape in getattr(block, "input_shapes", {}).items():
                problem = input_shape_problem(name, tuple(shape), specs, n_states)
                if problem:
                    raise ValueError(f"block {block.name!r}: {problem}")
        plant_in = specs.get(self.plant.input_signal)
        if plant_in is None:
            raise ValueError(f"the plant's input {self.plant.input_signal!r} is written by no block")
        if plant_in.shape != (self.plant.input_size,):
            raise ValueError(
                f"the plant needs {self.plant.input_signal!r} of shape ({self.plant.input_size},), "
                f"the block gives {plant_in.shape}"
            )
        return specs

    # ------------------------------------------------------------------ running
    def _fusable(self) -> tuple[bool, str]:
        """(can the loop compiler fuse this loop, why or why not)."""
        if not isinstance(self.plant, CompiledPlant):
            return False, f"plant {self.plant.name!r} has no compiled right-hand side (rhs)"
        for block in self.blocks:
            if not isinstance(block, KernelBlock):
                return False, f"block {block.name!r} ({type(block).__name__}) has no kernel"
        return True, "every block has a kernel"

    def run(self, batch: int = 1, seed: int = 0, run_indices: Sequence[int] | None = None) -> Result:
        """Simulate ``batch`` runs at once and return their :class:`Result`.

        ``run_indices`` (default ``0..batch-1``) pick each run's random streams, so run ``i`` of a
        Monte Carlo batch is bitwise equal to a single run with ``run_indices=[i]``.
        """
        if run_indices is None:
            run_indices = list(range(batch))
        if len(run_indices) != batch:
            raise ValueError("run_indices must have one entry per run")
        run_indices = [int(r) for r in run_indices]
        n_rec = self.n_steps // self.record_every + 1
        values = len(self.plant.state_names) + sum(int(np.prod(self.specs[n].shape)) for n in self.record)
        require_memory(8.0 * batch * n_rec * values, f"the recorded time series of {batch} run(s) x {n_rec} samples")
        with progress.simulation(batch, self.n_steps) as task:
            if self.path == "fused":
                state_rec, bus_rec = self._run_fused(batch, seed, run_indices, task)
            else:
                state_rec, bus_rec = self._run_python(batch, seed, run_indices, task)
        return self._result(state_rec, bus_rec, seed, run_indices)

    def _plant_arrays(self, batch: int) -> tuple[np.ndarray, np.ndarray]:
        """The plant's initial states (a fresh copy, advanced in place) and its parameter rows."""
        return (np.array(self.plant.initial_state(batch), dtype=float, order="C"),
                writable(self.plant.parameter_matrix(batch)))

    def _run_python(self, batch: int, seed: int, run_indices: list[int], task: progress.Task):
        """The reference path: blocks stepped from Python, the plant by the compiled integrator."""
        dt, n_steps, every = self.dt, self.n_steps, self.record_every
        plant = self.plant
        x, p = self._plant_arrays(batch)
        n_rec = n_steps // every + 1
        state_rec = np.full((batch, n_rec, x.shape[1]), np.nan)
        state_rec[:, 0] = x

        bus: dict[str, np.ndarray] = {}
        for block in self.blocks:
            init = block.reset(batch, run_generators(seed, run_indices, block.name))
            bus.update(self._checked(block, init, batch))
        bus_rec = {n: np.full((batch, n_rec) + self.specs[n].shape, np.nan) for n in self.record}
        fail = np.full(batch, -1, dtype=np.int64)
        method = METHODS[self.integrator]
        pending: list[tuple[int, dict[str, np.ndarray]]] = []
        span = None  # the compiled integrator, resolved on the first call

        k = 0
        while True:
            if pending:
                due = [item for item in pending if item[0] <= k]
                pending = [item for item in pending if item[0] > k]
                for _, out in sorted(due, key=lambda item: item[0]):
                    bus.update(out)
            t = k * dt
            for block, period, latency in zip(self.blocks, self.periods, self.latencies):
                if k % period == 0:
                    out = self._checked(block, block.update(t, x, bus), batch)
                    if latency:
                        pending.append((k + latency, out))
                    else:
                        bus.update(out)
            k_next = n_steps
            for period in self.periods:
                k_next = min(k_next, (k // period + 1) * period)
            for due_at, _ in pending:
                k_next = min(k_next, due_at)
            r0, r1 = -(-k // every), -(-k_next // every) if k_next < n_steps else n_rec
            if r1 > r0:
                for name, rec in bus_rec.items():
                    rec[:, r0:r1] = bus[name][:, None]
            if k >= n_steps:
                break
            u = writable(bus[plant.input_signal])
            args = (plant.deriv, method, x, u, p, k, k_next - k, dt, self.bound, state_rec, every, fail)
            if span is None:
                span = _compiled_span(args)
            else:
                span(*args)
            if (fail >= 0).any():
                self._raise_diverged(fail, x)
            task.update(batch * (k_next - k))
            k = k_next
        return state_rec, bus_rec

    def fused_setup(self, batch: int, seed: int, run_indices: list[int]) -> dict:
        """A fused call's inputs but the noise (structure, plant x0/params, per block state/params/table,
        flat initial bus, setup_rngs, ticks); :mod:`wheelsim.sim.stacking` joins several."""
        dt, n_steps = self.dt, self.n_steps
        plant = self.plant
        x0, params = self._plant_arrays(batch)
        latent = [lat > 0 for lat in self.latencies]
        structure = LoopStructure(
            plant_rhs=unbound(plant.rhs),
            method=self.integrator,
            blocks=tuple((unbound(b.kernel), tuple(b.kernel_inputs), tuple(b.outputs), bool(b.noise_size), bool(b.table_width), lat)
                         for b, lat in zip(self.blocks, latent)),
            signals=tuple(self.specs),
            input_signal=plant.input_signal,
            recorded=self.record,
        )
        initial: dict[str, np.ndarray] = {}
        per_block = []
        ticks = [n_steps // per + 1 for per in self.periods]
        setup_rngs: dict[int, list[np.random.Generator]] = {}  # blocks whose set-up draws: their runs' streams
        for i, (block, n_ticks, per) in enumerate(zip(self.blocks, ticks, self.periods)):
            if getattr(block, "setup_draws", False):
                setup_rngs[i] = run_generators(seed, run_indices, block.name)
                setup = block.kernel_setup(batch, setup_rngs[i])
            else:
                setup = block.kernel_setup(batch)
            initial.update(self._checked(block, setup.outputs, batch))
            table = np.zeros((1, 0))
            if block.table_width:
                table = writable(block.kernel_table((np.arange(n_ticks) * per) * dt))
                if table.shape != (n_ticks, block.table_width):
                    raise RuntimeError(f"block {block.name!r} table has shape {table.shape}, "
                                       f"expected ({n_ticks}, {block.table_width})")
            per_block.append((np.array(setup.state, dtype=float, order="C"), writable(setup.params), table))
        flat = {n: writable(v.reshape(batch, -1)) for n, v in initial.items()}
        return dict(structure=structure, x0=x0, params=params, per_block=per_block, flat=flat,
                    setup_rngs=setup_rngs, ticks=ticks, seed=seed, run_indices=run_indices)

    def fused_noise(self, setup: dict, sl: slice) -> list[np.ndarray]:
        """Each block's noise (runs of ``sl``, ticks, size); once per slice, in order (set-up streams continue)."""
        out = []
        for i, (block, n_ticks) in enumerate(zip(self.blocks, setup["ticks"])):
            noise = np.zeros((1, 1, 0))
            if block.noise_size and i in setup["setup_rngs"]:  # continue the streams its set-up drew from
                noise = np.stack([g.standard_normal((n_ticks, block.noise_size)) for g in setup["setup_rngs"][i][sl]])
            elif block.noise_size:
                noise = draw_normals(setup["seed"], setup["run_indices"][sl], block.name, (n_ticks, block.noise_size))
            out.append(noise)
        return out

    def fused_chunk(self, batch: int, ticks: list[int], shown: bool = False) -> int:
        """Runs per fused call: noise within NOISE_BUDGET bytes (shown progress: ~20 calls); never changes a bit."""
        noise_bytes = sum(8 * n_ticks * b.noise_size for b, n_ticks in zip(self.blocks, ticks))
        chunk = max(1, min(batch, NOISE_BUDGET // max(noise_bytes, 1)))
        return min(chunk, max(PROGRESS_CHUNK, -(-batch // 20))) if shown else chunk

    def _run_fused(self, batch: int, seed: int, run_indices: list[int], task: progress.Task):
        """The loop compiler's path: one generated numba call per chunk of runs."""
        n_steps, every = self.n_steps, self.record_every
        setup = self.fused_setup(batch, seed, run_indices)
        x0, params, per_block, flat = setup["x0"], setup["params"], setup["per_block"], setup["flat"]
        loop = FusedLoop(setup["structure"])
        n_rec = n_steps // every + 1
        state_rec = np.full((batch, n_rec, x0.shape[1]), np.nan)
        bus_rec = {n: np.full((batch, n_rec, self.specs[n].size), np.nan) for n in self.record}
        chunk = self.fused_chunk(batch, setup["ticks"], shown=task.reporter is not None)
        for lo in range(0, batch, chunk):
            sl = slice(lo, min(batch, lo + chunk))
            arrays = [(st[sl], pa[sl], noise, table)
                      for (st, pa, table), noise in zip(per_block, self.fused_noise(setup, sl))]
            fail, x_end = loop.run(
                n_steps=n_steps, dt=self.dt, every=every, bound=self.bound, x0=x0[sl], params=params[sl],
                periods=self.periods, latencies=self.latencies, block_arrays=arrays,
                initial={n: v[sl] for n, v in flat.items()}, records={n: v[sl] for n, v in bus_rec.items()},
                state_record=state_rec[sl],
            )
            if (fail >= 0).any():
                full = np.full(batch, -1, dtype=np.int64)
                full[sl] = fail
                xs = np.zeros_like(x0)
                xs[sl] = x_end
                self._raise_diverged(full, xs)
            task.update((sl.stop - sl.start) * n_steps)
        bus_rec = {n: v.reshape((batch, n_rec) + self.specs[n].shape) for n, v in bus_rec.items()}
        return state_rec, bus_rec

    def _result(self, state_rec: np.ndarray, bus_rec: dict[str, np.ndarray], seed: int, run_indices: list[int]) -> Result:
        plant, every, dt = self.plant, self.record_every, self.dt
        n_rec = state_rec.shape[1]
        signals = {"state": state_rec, **bus_rec}
        units = {"state": ", ".join(plant.state_units), **{n: self.specs[n].unit for n in bus_rec}}
        labels = {"state": tuple(plant.state_names),
                  **{n: self.specs[n].labels for n in bus_rec if self.specs[n].labels}}
        meta = {
            "dt": dt,
            "duration": self.n_steps * dt,
            "integrator": self.integrator,
            "record_period": every * dt,
            "seed": int(seed),
            "run_indices": [int(r) for r in run_indices],
            "plant": plant.name,
            "blocks": {b.name: {"period": b.period, "latency": getattr(b, "latency", 0.0)} for b in self.blocks},
            "path": self.path,
            "path_reason": self.fuse_reason,
        }
        return Result(time=np.arange(n_rec) * (every * dt), signals=signals, units=units, labels=labels, meta=meta)

    def _checked(self, block: Block, out: Mapping[str, np.ndarray], batch: int) -> dict[str, np.ndarray]:
        if set(out) != set(block.outputs):
            raise RuntimeError(f"block {block.name!r} returned {sorted(out)}, declared {sorted(block.outputs)}")
        checked = {}
        for name, value in out.items():
            value = np.asarray(value, dtype=float)
            want = (batch,) + block.outputs[name].shape
            if value.shape != want:
                raise RuntimeError(f"block {block.name!r} output {name!r} has shape {value.shape}, expected {want}")
            checked[name] = value
        return checked

    def _raise_diverged(self, fail: np.ndarray, x: np.ndarray) -> None:
        failed = np.flatnonzero(fail >= 0)
        b = int(failed[np.argmin(fail[failed])])
        row = x[b]
        bad = ~np.isfinite(row) | (np.abs(row) > self.bound)
        i = int(np.flatnonzero(bad)[0])
        raise SimulationDiverged(
            time=float(fail[b] * self.dt),
            batch_index=b,
            variable=self.plant.state_names[i],
            value=float(row[i]),
            bound=float(self.bound[i]),
        )
