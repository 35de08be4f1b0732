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
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numba
import numpy as np

from ..errors import SimulationDiverged
from .integrators import METHODS, integrate_span
from .result import Result

__all__ = ["SignalSpec", "Plant", "Block", "Simulator", "steps_of", "run_generators"]


@dataclass(frozen=True)
class SignalSpec:
    """Shape (per run), unit and component labels of one bus signal."""

    shape: tuple[int, ...] = ()
    unit: str = ""
    labels: tuple[str, ...] = ()


@runtime_checkable
class Plant(Protocol):
    """What the engine needs of a plant (see :mod:`wheelsim.models`)."""

    name: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_signal: str
    input_size: int
    deriv: Any  # numba cfunc with integrators.DERIV_SIGNATURE

    def parameter_matrix(self, batch: int) -> np.ndarray:
        """Parameters of every run, shape (B, P)."""

    def initial_state(self, batch: int) -> np.ndarray:
        """Initial states, shape (B, n)."""


@runtime_checkable
class Block(Protocol):
    """A sensor, estimator or controller that runs every ``period`` seconds.

    ``reset`` returns the outputs held on the bus before the block first runs;
    ``update`` returns its new outputs. Both return dicts keyed by the names in ``outputs``.
    """

    name: str
    period: float
    latency: float
    inputs: tuple[str, ...]
    outputs: Mapping[str, SignalSpec]

    def reset(self, batch: int, rngs: Sequence[np.random.Generator]) -> dict[str, np.ndarray]: ...

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]: ...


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


def steps_of(seconds: float, dt: float, what: str) -> int:
    """Convert a duration to a whole number of plant steps, or raise ValueError naming ``what``."""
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
    def run(self, batch: int = 1, seed: int = 0, run_indices: Sequence[int] | None = None) -> Result:
        """Simulate ``batch`` runs at once and return their :class:`Result`.

        ``run_indices`` (default ``0..batch-1``) pick each run's random streams, so run ``i`` of a
        Monte Carlo batch is bitwise equal to a single run with ``run_indices=[i]``.
        """
        if run_indices is None:
            run_indices = list(range(batch))
        if len(run_indices) != batch:
            raise ValueError("run_indices must have one entry per run")
        dt, n_steps, every = self.dt, self.n_steps, self.record_every
        plant = self.plant
        x = np.ascontiguousarray(plant.initial_state(batch), dtype=float).copy()
        p = np.ascontiguousarray(plant.parameter_matrix(batch), dtype=float)
        n_rec = n_steps // every + 1
        state_rec = np.full((batch, n_rec, x.shape[1]), np.nan)
        state_rec[:, 0] = x

        bus: dict[str, np.ndarray] = {}
        for block in self.blocks:
            init = block.reset(batch, run_generators(seed, run_indices, block.name))
            bus.update(self._checked(block, init, batch))
        bus_rec = {n: np.full((batch, n_rec) + s.shape, np.nan) for n, s in self.specs.items()}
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
                for name, value in bus.items():
                    bus_rec[name][:, r0:r1] = value[:, None]
            if k >= n_steps:
                break
            u = np.ascontiguousarray(bus[plant.input_signal], dtype=float)
            args = (plant.deriv, method, x, u, p, k, k_next - k, dt, self.bound, state_rec, every, fail)
            if span is None:
                span = _compiled_span(args)
            else:
                span(*args)
            if (fail >= 0).any():
                self._raise_diverged(fail, x)
            k = k_next

        signals = {"state": state_rec, **bus_rec}
        units = {"state": ", ".join(plant.state_units), **{n: s.unit for n, s in self.specs.items()}}
        labels = {"state": tuple(plant.state_names), **{n: s.labels for n, s in self.specs.items() if s.labels}}
        meta = {
            "dt": dt,
            "duration": n_steps * dt,
            "integrator": self.integrator,
            "record_period": every * dt,
            "seed": int(seed),
            "run_indices": [int(r) for r in run_indices],
            "plant": plant.name,
            "blocks": {b.name: {"period": b.period, "latency": getattr(b, "latency", 0.0)} for b in self.blocks},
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
