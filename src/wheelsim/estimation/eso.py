"""Extended-state (ESO) and generalized-proportional-integral (GPI) observers, batched (seed 000 eqs. 27-31).

Model, per channel (seed 000 eqs. 19-21 and 28 as corrected in REFERENCES.md). With the tracking
error e = q - q_d, the nominal input gain G = M_d^-1 B0 (C x m; the seed's "M0 B0^-1" in eq. 29 is
M_d^-1 B0) and the applied input u,

    e'' = f + (G u)_c + a_c,

where a is an optional KNOWN acceleration (a = -q_d'' when the controller feeds the reference
acceleration forward, see :mod:`wheelsim.control.disturbance_rejection`; with a = 0 the lumped
disturbance f contains -q_d'' itself, as in the seed's eq. 20). f is modelled as a polynomial in
time of degree p - 1 (eq. 27), so f^(p) = 0 up to the remainder r^(p). With f_1 = f and
f_{k+1} = f_k' the extended state x = [e, e', f_1, ..., f_p] (n = p + 2 components) obeys (eq. 28)

    x' = A x + B w + E f^(p),    e = C x,    w = (G u)_c + a_c,

A = ones on the first superdiagonal (a chain of integrators), B = unit vector of e', C = unit row
of e, E = unit vector of f_p.

Continuous observer (eq. 29, corrected), e~ = e - e^:

    e^'   = e'^ + lambda_{p+1} e~
    e'^'  = w   + f^_1 + lambda_p e~
    f^_k' = f^_{k+1} + lambda_{p-k} e~     (k = 1 .. p-1)
    f^_p' = lambda_0 e~,

i.e. x^' = A x^ + B w + L (e - C x^) with L = [lambda_{p+1}, ..., lambda_0]^T. A - L C is a
companion matrix with characteristic polynomial s^n + lambda_{p+1} s^{n-1} + ... + lambda_0 (eq. 30);
equating it to (s + omega_0)^n (eq. 31) gives

    lambda_j = C(p+2, j) omega_0^(p+2-j),     j = 0 .. p+1,

one bandwidth omega_0 per channel (and per run). p = 1 is the classical linear ESO ("LESO",
gains 3 omega_0, 3 omega_0^2, omega_0^3); p >= 2 is the GPI observer. The estimation error
eps = x - x^ obeys eps' = (A - L C) eps + E f^(p): it decays to zero when f is a polynomial of
degree <= p - 1 and settles to -(A - L C)^-1 E f^(p) when f^(p) is constant (degree p).

Discrete implementation (sample period T, u and a held over each sample, e sampled). The
extended model is a chain of integrators, so its zero-order-hold discretisation is exact and
finite (A is nilpotent):

    x[k+1] = Phi x[k] + Gamma w[k],   Phi_ij = T^(j-i) / (j-i)!  (j >= i),   Gamma = [T^2/2, T, 0, ...]^T,

exactly, whenever f is a polynomial of degree <= p - 1 (then f_p is constant). The observer is the
"current estimator" on this exact model (Franklin, Powell & Workman, *Digital Control of Dynamic
Systems*, 3rd ed., sec. 8.2.2):

    predict:  x-[k] = Phi x^[k-1] + Gamma w[k-1]
    correct:  x^[k] = x-[k] + K (e[k] - C x-[k]),

with the measurement of the same instant used at once. Its errors obey
eps-[k+1] = (Phi - L C) eps-[k] and eps^[k+1] = (Phi - K C Phi) eps^[k], L = Phi K (similar
matrices). L is placed by Ackermann's formula so that

    det(z I - Phi + L C) = (z - z_0)^n,   z_0 = exp(-omega_0 T),

i.e. the continuous design's poles s = -omega_0 mapped by z = e^(sT), exactly. To keep this
well conditioned at small T the design is done in the scaled coordinates x~_i = T^i x_i, where
Phi~_ij = 1/(j-i)! does not depend on T; there, with delta = 1 - z_0 = -expm1(-omega_0 T),

    L~ = (Phi~ - z_0 I)^n O~^-1 e_{n-1} = sum_k C(n, k) delta^(n-k) (Phi~ - I)^k O~^-1 e_{n-1},

whose rational coefficient vectors are computed once per order in exact arithmetic
(:mod:`fractions`); then L_i = L~_i / T^i, K = Phi^-1 L.

Why not the zero-order hold of the continuous observer ODE (exp of the augmented matrix
[[A - L C, B, L], [0, 0, 0]] T)? It keeps the poles e^(sT) as well, but it holds the MEASURED e
constant between samples, which the true e is not: for a moving error it leaves a bias of order
T e' in the estimates and lags half a sample. The estimator above is exact for the model class it
is designed for: with a polynomial f of degree <= p - 1 and a held input its error is exactly
(Phi - K C Phi)^k eps^[0] (tests/test_eso.py compares the two).

Sign convention: e = q - q_d (seed 000 eq. 19), unlike :mod:`wheelsim.control.pi` (e = r - y).
With saturation the observer must be fed the APPLIED (saturated) input, never the command: the
plant only ever sees the applied one, and the difference would be estimated as disturbance.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view
from .eso_design import _check_bandwidth, _check_order, _gains_array, _transition, state_names

__all__ = [
    "eso_step",
    "eso_step_run",
    "eso_block_kernel",
    "input_gain_matrix",
    "ExtendedStateObserver",
]


@njit(cache=True)
def eso_step(state, error, applied_input, known_acceleration, input_gain, phi, gamma, gain, predict):
    """One sample of the observer for every run and channel, in place (module docstring).

    state (B, C, n) holds x^[k-1] on entry and x^[k] on exit; error (B, C) is e[k];
    applied_input (B, m) and known_acceleration (B, C) are u and a held over [k-1, k);
    input_gain (B, C, m) is G; phi (n, n), gamma (n,) the exact transition; gain (B, C, n) is K.
    With ``predict`` false only the correction is applied (first sample after a reset).
    """
    prior = np.empty(state.shape[2])
    for b in range(state.shape[0]):
        eso_step_run(state[b], error[b], applied_input[b], known_acceleration[b], input_gain[b], phi, gamma,
                     gain[b], predict, prior)


@njit(cache=True, _nrt=False)
def eso_step_run(state, error, applied_input, known_acceleration, input_gain, phi, gamma, gain, predict, prior):
    """:func:`eso_step` for ONE run: state (C, n), error (C,), applied_input (m,), known_acceleration (C,),
    input_gain (C, m), gain (C, n); ``prior`` (n,) is scratch. A compiled loop over runs calls this
    with its own scratch, so nothing is allocated per sample.

    Compiled once without reference counting and called (not inlined) by the observer's kernel:
    every fused loop with an observer links this one function instead of compiling its own copy
    (about 1 CPU-s per loop structure); the call costs a few ns per observer tick."""
    n_chan, n = state.shape
    n_in = applied_input.shape[0]
    for c in range(n_chan):
        if predict:
            w = known_acceleration[c]
            for j in range(n_in):
                w += input_gain[c, j] * applied_input[j]
            for i in range(n):
                acc = gamma[i] * w
                for j in range(i, n):
                    acc += phi[i, j] * state[c, j]
                prior[i] = acc
        else:
            for i in range(n):
                prior[i] = state[c, i]
        innovation = error[c] - prior[0]
        for i in range(n):
            state[c, i] = prior[i] + gain[c, i] * innovation


@njit(cache=True, inline="always")
def eso_block_kernel(tick, t, state, params, noise, table, measurement, reference, applied_input,
                     reference_acceleration, input_gain_signal, error_out, rate_out, disturbance_out, state_out):
    """Kernel of :class:`ExtendedStateObserver` for one run (contract: :mod:`wheelsim.sim.protocols`).

    e = measurement - reference (or the measurement itself when ``reference`` is unwired). First
    tick: e^ = e (when initialising from the measurement) and a correction only; later ticks:
    :func:`eso_step_run` with the input, known acceleration a = -q_d'' and gain G held over the
    sample that just ended (stored at the previous tick).

    params = [n, initialise, G (C x m), phi (n x n), gamma (n), K (C x n)];
    state = [x^ (C x n), a held (C), G held (C x m), e (C), prior (n)].
    """
    n_chan = measurement.shape[0]
    n_in = applied_input.shape[0]
    n = int(params[0])
    o = 2
    g0 = matrix_view(params, o, n_chan, n_in)
    o += n_chan * n_in
    phi = matrix_view(params, o, n, n)
    o += n * n
    gamma = vector_view(params, o, n)
    o += n
    gain = matrix_view(params, o, n_chan, n)
    xhat = matrix_view(state, 0, n_chan, n)
    j = n_chan * n
    held_acc = vector_view(state, j, n_chan)
    j += n_chan
    held_gain = matrix_view(state, j, n_chan, n_in)
    j += n_chan * n_in
    e = vector_view(state, j, n_chan)
    j += n_chan
    prior = vector_view(state, j, n)
    for c in range(n_chan):
        e[c] = measurement[c] - reference[c] if reference.shape[0] > 0 else measurement[c]
    if tick == 0 and params[1] != 0.0:
        for c in range(n_chan):
            xhat[c, 0] = e[c]
    g = held_gain if input_gain_signal.shape[0] > 0 else g0
    eso_step_run(xhat, e, applied_input, held_acc, g, phi, gamma, gain, tick > 0, prior)
    for c in range(n_chan):
        held_acc[c] = -reference_acceleration[c] if reference_acceleration.shape[0] > 0 else 0.0
    if input_gain_signal.shape[0] > 0:
        j = n_chan * n + n_chan
        for c in range(n_chan * n_in):
            state[j + c] = input_gain_signal[c]
    for c in range(n_chan):
        error_out[c] = xhat[c, 0]
        rate_out[c] = xhat[c, 1]
        disturbance_out[c] = xhat[c, 2]
        for i in range(n):
            state_out[c * n + i] = xhat[c, i]


def _per_run_channel(value, batch: int, n_chan: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.ascontiguousarray(np.broadcast_to(arr, (batch, n_chan)))
    except ValueError:
        raise ValueError(
            f"{what} has shape {arr.shape}; expected a scalar, ({n_chan},) or ({batch}, {n_chan})"
        ) from None


def input_gain_matrix(input_gain, batch: int, n_chan: int) -> np.ndarray:
    """Broadcast an input gain to (B, C, m): (C,) is a diagonal, (C, m) shared, (B, C, m) per run."""
    g = np.asarray(input_gain, dtype=float)
    if g.ndim == 0:
        g = np.eye(n_chan) * float(g)
    elif g.ndim == 1:
        if g.shape[0] != n_chan:
            raise ValueError(f"a 1-D input gain is the diagonal and needs {n_chan} entries, got {g.shape[0]}")
        g = np.diag(g)
    if g.ndim == 2:
        if g.shape[0] != n_chan:
            raise ValueError(f"input gain has {g.shape[0]} rows; expected one per channel ({n_chan})")
        g = np.broadcast_to(g, (batch,) + g.shape)
    if g.ndim != 3 or g.shape[0] != batch or g.shape[1] != n_chan:
        raise ValueError(
            f"input gain has shape {np.shape(input_gain)}; expected (C,), (C, m) or (B, C, m) with C = {n_chan}"
        )
    if not np.all(np.isfinite(g)):
        raise ValueError("input gain must be finite")
    return np.ascontiguousarray(g)


class ExtendedStateObserver(KernelBlockMixin):
    """Batched ESO / GPI observer of order p on C channels; also an engine block.

    Parameters
    ----------
    order
        p >= 1: f is modelled as a polynomial of degree p - 1 (p = 1: LESO; p >= 2: GPI).
    bandwidth
        omega_0 [rad/s] (all observer poles at -omega_0); scalar, per channel (C,), or (B, C).
    input_gain
        Nominal G = M_d^-1 B0 mapping the applied input to the error acceleration: scalar or (C,)
        (diagonal), (C, m), or per run (B, C, m). A time-varying gain can be passed to :meth:`step`
        or read from the bus (``input_gain_signal``).
    period
        Sample period T [s].
    channels
        Channel labels; their number is C.
    measurement, reference
        Bus signals q (measured) and q_d; the block forms e = q - q_d. With ``reference=None`` the
        measurement is taken to be e itself.
    input
        Bus signal with the APPLIED (saturated) input u, shape (m,).
    reference_acceleration
        Bus signal with q_d''; the observer then uses the known acceleration a = -q_d'' and f^
        excludes it. Must be paired with a controller that feeds q_d'' forward (and None with one
        that does not). None: a = 0.
    input_gain_signal
        Optional bus signal (C, m) with a time-varying G, overriding ``input_gain``.
    output
        Prefix of the output signals ``{output}_error`` (e^), ``{output}_error_rate`` (e'^),
        ``{output}_disturbance`` (f^ = f^_1) and ``{output}_state`` (all n components per channel,
        flattened channel-major).
    initialize_from_measurement
        At the first sample set e^ = e (no initial error on e^, much less peaking); otherwise the
        first sample is a correction of the zero state.

    In a loop it runs its kernel, :func:`eso_block_kernel`; :meth:`step` is the same observer
    (:func:`eso_step_run`) for use outside a loop.
    """

    kernel = staticmethod(eso_block_kernel)

    def __init__(
        self,
        order: int,
        bandwidth,
        input_gain,
        period: float,
        channels: Sequence[str] = ("x", "y", "theta"),
        measurement: str = "pose_measured",
        reference: str | None = "reference",
        input: str = "voltage",
        reference_acceleration: str | None = "reference_acceleration",
        input_gain_signal: str | None = None,
        output: str = "eso",
        name: str = "eso",
        unit: str = "",
        initialize_from_measurement: bool = True,
    ) -> None:
        self.order = _check_order(order)
        self.n_states = self.order + 2
        _check_bandwidth(bandwidth)
        if not period > 0:
            raise ValueError(f"sample period must be positive, got {period!r}")
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.channels = tuple(channels)
        self.bandwidth = bandwidth
        self.input_gain = input_gain
        n_chan = len(self.channels)
        g = input_gain_matrix(input_gain, 1, n_chan) if np.ndim(input_gain) < 3 else np.asarray(input_gain)
        self.n_inputs = int(g.shape[-1])
        self.measurement, self.reference, self.input = measurement, reference, input
        self.reference_acceleration, self.input_gain_signal = reference_acceleration, input_gain_signal
        self.initialize_from_measurement = initialize_from_measurement
        self.inputs = tuple(
            s for s in (measurement, reference, input, reference_acceleration, input_gain_signal) if s is not None
        )
        rate = f"{unit}/s" if unit else "1/s"
        accel = f"{unit}/s^2" if unit else "1/s^2"
        names = state_names(self.order)
        self._signal = {
            "error": f"{output}_error",
            "rate": f"{output}_error_rate",
            "disturbance": f"{output}_disturbance",
            "state": f"{output}_state",
        }
        self.outputs = {
            self._signal["error"]: SignalSpec((n_chan,), unit, self.channels),
            self._signal["rate"]: SignalSpec((n_chan,), rate, self.channels),
            self._signal["disturbance"]: SignalSpec((n_chan,), accel, self.channels),
            self._signal["state"]: SignalSpec(
                (n_chan * self.n_states,), "", tuple(f"{c}.{s}" for c in self.channels for s in names)
            ),
        }
        self._phi, gamma = _transition(self.n_states, self.period)
        self._gamma = np.ascontiguousarray(gamma)
        self.state = None

    # ------------------------------------------------------------------ standalone face
    @property
    def kernel_inputs(self) -> tuple[str | None, ...]:
        return (self.measurement, self.reference, self.input, self.reference_acceleration, self.input_gain_signal)

    @property
    def input_shapes(self) -> dict[str, tuple[int, ...]]:
        """Shape each wired input signal must have (checked when the loop is built)."""
        c, m = len(self.channels), self.n_inputs
        shapes = {self.measurement: (c,), self.reference: (c,), self.input: (m,),
                  self.reference_acceleration: (c,), self.input_gain_signal: (c, m)}
        return {name: shape for name, shape in shapes.items() if name is not None}

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Gains of ``batch`` runs, zero estimates; the layout of :func:`eso_block_kernel`."""
        n_chan, n = len(self.channels), self.n_states
        w0 = _per_run_channel(_check_bandwidth(self.bandwidth), batch, n_chan, "observer bandwidth")
        self._gain = _gains_array(self.order, w0, self.period, 1)
        self._input_gain = input_gain_matrix(self.input_gain, batch, n_chan)
        m = self._input_gain.shape[2]
        head = np.broadcast_to([float(n), float(self.initialize_from_measurement)], (batch, 2))
        params = np.hstack([head, self._input_gain.reshape(batch, -1), np.broadcast_to(self._phi.ravel(), (batch, n * n)),
                            np.broadcast_to(self._gamma, (batch, n)), self._gain.reshape(batch, -1)])
        state = np.zeros((batch, n_chan * n + n_chan + n_chan * m + n_chan + n))
        zero = np.zeros((batch, n_chan))
        outputs = {self._signal["error"]: zero, self._signal["rate"]: zero, self._signal["disturbance"]: zero,
                   self._signal["state"]: np.zeros((batch, n_chan * n))}
        return KernelSetup(state, params, outputs)

    # ------------------------------------------------------------------ standalone face
    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        """Zero the estimates of ``batch`` runs and compute their gains; return the held outputs.

        :attr:`state` (B, C, n) is a view of the kernel state, so it follows the loop's updates.
        """
        out = KernelBlockMixin.reset(self, batch, rngs)
        n_chan = len(self.channels)
        self.state = self._kstate[:, :n_chan * self.n_states].reshape(batch, n_chan, self.n_states)
        self._zero_accel = np.zeros((batch, n_chan))
        return out

    def initialize(self, error, error_rate=None) -> None:
        """Set e^ (and optionally e'^) of every run, e.g. from the first measurement."""
        self.state[:, :, 0] = error
        if error_rate is not None:
            self.state[:, :, 1] = error_rate

    def step(self, error, applied_input, known_acceleration=None, input_gain=None, predict: bool = True) -> np.ndarray:
        """Advance every run by one sample and return the estimates x^[k], shape (B, C, n).

        ``error`` is e[k] (B, C); ``applied_input`` (B, m), ``known_acceleration`` a (B, C) and
        ``input_gain`` (B, C, m) or (C, m) are the values HELD over the sample that just ended.
        """
        batch = self.state.shape[0]
        e = np.ascontiguousarray(error, dtype=float)
        u = np.ascontiguousarray(applied_input, dtype=float)
        if u.shape != (batch, self.n_inputs):
            raise ValueError(f"applied input has shape {u.shape}; expected ({batch}, {self.n_inputs})")
        a = self._zero_accel if known_acceleration is None else np.ascontiguousarray(known_acceleration, dtype=float)
        g = self._input_gain if input_gain is None else input_gain_matrix(input_gain, batch, len(self.channels))
        eso_step(self.state, e, u, a, g, self._phi, self._gamma, self._gain, predict)
        return self.state.copy()

    @property
    def error(self) -> np.ndarray:
        """e^ (B, C)."""
        return self.state[:, :, 0].copy()

    @property
    def error_rate(self) -> np.ndarray:
        """e'^ (B, C)."""
        return self.state[:, :, 1].copy()

    @property
    def disturbance(self) -> np.ndarray:
        """f^ = f^_1 (B, C)."""
        return self.state[:, :, 2].copy()

