"""Shared test helpers: tiny engine blocks whose behaviour is known exactly.

They are handed to the tests through the ``blocks`` fixture (a namespace of classes), so the test
modules need not import this file.
"""

from __future__ import annotations

import os
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

from wheelsim.sim.protocols import SignalSpec

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


class ConstantBlock:
    """Writes the same value (one per run, or one for all runs) every period."""

    inputs: tuple[str, ...] = ()

    def __init__(self, output, value, period, name=None, unit="", labels=()):
        value = np.asarray(value, dtype=float)
        self.value = value
        self.shape = value.shape[-1:] if value.ndim else ()
        self.name = name or f"const_{output}"
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.outputs = {output: SignalSpec(self.shape, unit, tuple(labels))}

    def _full(self, batch):
        return np.array(np.broadcast_to(self.value, (batch,) + self.shape), dtype=float)

    def reset(self, batch, rngs=None):
        return {self.output: self._full(batch)}

    def update(self, t, state, bus):
        return {self.output: self._full(batch=state.shape[0])}


class ScheduleBlock:
    """Writes ``f(t)`` (a function of the tick time returning shape ``shape``) every period."""

    inputs: tuple[str, ...] = ()

    def __init__(self, output, func, period, shape=(1,), initial=0.0, name=None):
        self.func = func
        self.shape = tuple(shape)
        self.name = name or f"schedule_{output}"
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.initial = initial
        self.outputs = {output: SignalSpec(self.shape, "", ())}

    def reset(self, batch, rngs=None):
        return {self.output: np.full((batch,) + self.shape, float(self.initial))}

    def update(self, t, state, bus):
        value = np.asarray(self.func(t), dtype=float)
        return {self.output: np.array(np.broadcast_to(value, (state.shape[0],) + self.shape))}


class StateProbe:
    """Copies chosen plant state components to the bus at each tick, optionally with a latency.

    Also logs the tick times it was called at (``calls``), so a test can check the schedule.
    """

    inputs = ("state",)

    def __init__(self, output, indices, period, latency=0.0, initial=np.nan, name=None):
        self.indices = list(indices)
        self.name = name or f"probe_{output}"
        self.period = float(period)
        self.latency = float(latency)
        self.output = output
        self.initial = initial
        self.outputs = {output: SignalSpec((len(self.indices),), "", ())}
        self.calls: list[float] = []

    def reset(self, batch, rngs=None):
        self.calls = []
        return {self.output: np.full((batch, len(self.indices)), float(self.initial))}

    def update(self, t, state, bus):
        self.calls.append(t)
        return {self.output: state[:, self.indices].copy()}


class NoiseBlock:
    """Draws one standard normal per run per tick from the run's own generator (principle 4)."""

    inputs: tuple[str, ...] = ()

    def __init__(self, period, output="noise", name="noise"):
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.outputs = {output: SignalSpec((1,), "", ())}

    def reset(self, batch, rngs):
        self.rngs = list(rngs)
        assert len(self.rngs) == batch
        return {self.output: np.zeros((batch, 1))}

    def update(self, t, state, bus):
        return {self.output: np.array([[g.standard_normal()] for g in self.rngs])}


@pytest.fixture
def blocks():
    """The helper block classes of this file."""
    return SimpleNamespace(
        Constant=ConstantBlock, Schedule=ScheduleBlock, Probe=StateProbe, Noise=NoiseBlock
    )
