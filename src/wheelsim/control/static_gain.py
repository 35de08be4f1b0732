"""A static linear map between signals: y = K x + c (unit conversions, mixing, scaling).

``K`` is a matrix (m, n), a vector (the diagonal, m = n) or a scalar; ``c`` an offset (m,). For
example encoder counts to wheel angles, K = 2 pi / (pulses per wheel revolution). A kernel block
(:mod:`wheelsim.sim.protocols`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view

__all__ = ["StaticGain", "static_gain_kernel"]


@njit(cache=True, inline="always")
def static_gain_kernel(tick, t, state, params, noise, table, x, y):
    """Kernel of :class:`StaticGain`: y_i = sum_j K_ij x_j + c_i; params = [n, K (m x n), c (m)].

    It reads the first n components of x (all of a bus signal, checked; the first n of the plant
    state, which has at least n)."""
    m, n = y.shape[0], int(params[0])
    gain = matrix_view(params, 1, m, n)
    offset = vector_view(params, 1 + m * n, m)
    for i in range(m):
        acc = offset[i]
        for j in range(n):
            acc += gain[i, j] * x[j]
        y[i] = acc


class StaticGain(KernelBlockMixin):
    """y = K x + c every ``period`` (module docstring).

    Parameters
    ----------
    gain
        K: scalar, (n,) diagonal or (m, n).
    size
        n, the input size; needed when ``gain`` is a scalar.
    offset
        c, scalar or (m,).
    input, output, unit, labels
        Bus signals read and written; the output's unit and labels.
    """

    kernel = staticmethod(static_gain_kernel)

    def __init__(self, gain, period: float, input: str, output: str, size: int | None = None, offset=0.0,
                 unit: str = "", labels=(), name: str = "gain") -> None:
        k = np.asarray(gain, dtype=float)
        if k.ndim == 0:
            if size is None:
                raise ValueError("a scalar gain needs the input size")
            k = np.eye(int(size)) * float(k)
        elif k.ndim == 1:
            k = np.diag(k)
        if k.ndim != 2 or not np.all(np.isfinite(k)):
            raise ValueError(f"gain must be a finite scalar, vector or matrix; got shape {np.shape(gain)}")
        if size is not None and k.shape[1] != size:
            raise ValueError(f"gain has {k.shape[1]} columns but the input has size {size}")
        c = np.broadcast_to(np.asarray(offset, dtype=float), (k.shape[0],)).copy()
        self.gain, self.offset = k, c
        self.name, self.period, self.latency = name, float(period), 0.0
        self.inputs = (input,)
        #: shape the input must have (checked when the loop is built); the plant state: at least n
        self.input_shapes = {input: (k.shape[1],)}
        self.output = output
        self.outputs = {output: SignalSpec((k.shape[0],), unit, tuple(labels))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        row = np.concatenate([[float(self.gain.shape[1])], self.gain.ravel(), self.offset])
        return KernelSetup(np.zeros((batch, 0)), np.broadcast_to(row, (batch, row.size)).copy(),
                           {self.output: np.broadcast_to(self.offset, (batch, self.offset.size)).copy()})
