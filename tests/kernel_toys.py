"""Tiny kernel blocks and a compiled plant whose behaviour is known exactly, for the loop compiler's tests.

A plain module (not a test file) so the generated loops can import its kernels by name.
"""

from __future__ import annotations

import numpy as np
from numba import cfunc, njit

from wheelsim.models.signature import DERIV_SIGNATURE
from wheelsim.sim import KernelBlockMixin, KernelSetup, SignalSpec


@njit(cache=True, inline="always")
def oscillator_rhs(t, x, u, p, out):
    """x0' = x1, x1' = -p0 x0 - p1 x1 + u0 (a damped oscillator driven by the held input)."""
    out[0] = x[1]
    out[1] = -p[0] * x[0] - p[1] * x[1] + u[0]


@cfunc(DERIV_SIGNATURE, cache=True)
def oscillator_deriv(t, x, u, p, out):
    oscillator_rhs(t, x, u, p, out)


class Oscillator:
    """A compiled plant: the engine integrates ``deriv``, the fused loop inlines ``rhs``."""

    name = "oscillator"
    state_names = ("position", "velocity")
    state_units = ("m", "m/s")
    input_signal = "force"
    input_size = 1
    deriv = oscillator_deriv
    rhs = oscillator_rhs

    def __init__(self, stiffness=4.0, damping=0.4, x0=(1.0, 0.0)):
        self.stiffness, self.damping, self.x0 = stiffness, damping, x0

    def parameter_matrix(self, batch):
        k = np.broadcast_to(np.asarray(self.stiffness, dtype=float), (batch,))
        c = np.broadcast_to(np.asarray(self.damping, dtype=float), (batch,))
        return np.ascontiguousarray(np.column_stack([k, c]))

    def initial_state(self, batch):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(self.x0, dtype=float), (batch, 2)))


class PythonOscillator(Oscillator):
    """The same plant without the compiled rhs: forces the Python path."""

    rhs = None

    def __getattribute__(self, name):
        if name == "rhs":
            raise AttributeError(name)
        return super().__getattribute__(name)


@njit(cache=True, inline="always")
def noisy_position_kernel(tick, t, state, params, noise, table, x, out):
    out[0] = x[0] + params[0] * noise[0]


class NoisyPosition(KernelBlockMixin):
    """Measures x0 plus N(0, std^2) every period; ``latency`` delays it."""

    kernel = staticmethod(noisy_position_kernel)
    noise_size = 1
    inputs = ("state",)

    def __init__(self, period, std, latency=0.0, name="position_sensor", output="position_measured"):
        self.name, self.period, self.latency, self.std = name, float(period), float(latency), std
        self.outputs = {output: SignalSpec((1,), "m")}

    def kernel_setup(self, batch):
        std = np.broadcast_to(np.asarray(self.std, dtype=float), (batch,)).reshape(batch, 1)
        return KernelSetup(np.zeros((batch, 0)), np.ascontiguousarray(std),
                           {n: np.zeros((batch, 1)) for n in self.outputs})


@njit(cache=True, inline="always")
def schedule_kernel(tick, t, state, params, noise, table, out):
    out[0] = table[0]
    out[1] = table[1]


class Schedule(KernelBlockMixin):
    """Writes a known function of time from its table: [sin(t), tick index]."""

    kernel = staticmethod(schedule_kernel)
    table_width = 2
    inputs = ()

    def __init__(self, period, name="schedule"):
        self.name, self.period = name, float(period)
        self.outputs = {"setpoint": SignalSpec((2,), "")}

    def kernel_setup(self, batch):
        return KernelSetup(np.zeros((batch, 0)), np.zeros((batch, 0)), {"setpoint": np.full((batch, 2), -1.0)})

    def kernel_table(self, times):
        return np.column_stack([0.2 * np.sin(times), np.round(times / self.period)])


@njit(cache=True, inline="always")
def pi_kernel(tick, t, state, params, noise, table, setpoint, measured, offset, force, integral):
    """u = kp e + ki I, I += T e (forward Euler), e = setpoint[0] - measured[0] (+ optional offset)."""
    e = setpoint[0] - measured[0]
    if offset.shape[0] > 0:
        e += offset[0]
    u = params[0] * e + params[1] * state[0]
    state[0] += params[2] * e
    force[0] = u
    integral[0] = state[0]


class ToyPI(KernelBlockMixin):
    """A PI controller with integrator state and an optional wired offset input."""

    kernel = staticmethod(pi_kernel)

    def __init__(self, period, kp=2.0, ki=1.0, offset=None, name="pi"):
        self.name, self.period, self.latency = name, float(period), 0.0
        self.kp, self.ki, self.offset = kp, ki, offset
        self.inputs = tuple(n for n in ("setpoint", "position_measured", offset) if n)
        self.outputs = {"force": SignalSpec((1,), "N"), "integral": SignalSpec((1,), "m s")}

    @property
    def kernel_inputs(self):
        return ("setpoint", "position_measured", self.offset)

    def kernel_setup(self, batch):
        kp = np.broadcast_to(np.asarray(self.kp, dtype=float), (batch,))
        ki = np.broadcast_to(np.asarray(self.ki, dtype=float), (batch,))
        params = np.column_stack([kp, ki, np.full(batch, self.period)])
        return KernelSetup(np.zeros((batch, 1)), params, {"force": np.zeros((batch, 1)), "integral": np.zeros((batch, 1))})


class PlainOffset:
    """A block written in plain Python (no kernel): a constant offset."""

    inputs = ()

    def __init__(self, period, value=0.05, name="offset"):
        self.name, self.period, self.latency, self.value = name, float(period), 0.0, value
        self.outputs = {"offset": SignalSpec((1,), "m")}

    def reset(self, batch, rngs=None):
        return {"offset": np.full((batch, 1), self.value)}

    def update(self, t, state, bus):
        return {"offset": np.full((state.shape[0], 1), self.value)}


@njit(cache=True, inline="always")
def offset_kernel(tick, t, state, params, noise, table, out):
    out[0] = params[0]


class KernelOffset(PlainOffset, KernelBlockMixin):
    """The same offset with a kernel."""

    kernel = staticmethod(offset_kernel)

    reset = KernelBlockMixin.reset
    update = KernelBlockMixin.update

    def kernel_setup(self, batch):
        return KernelSetup(np.zeros((batch, 0)), np.full((batch, 1), self.value), {"offset": np.full((batch, 1), self.value)})
