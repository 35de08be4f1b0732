"""Scalar ("static") Kalman filter and first-order low-pass filter, batched (seed 001 sec. 2.7).

Scalar Kalman filter
--------------------
The signal is modelled as a random walk observed in white noise, x_k = x_{k-1} + w_k,
z_k = x_k + v_k, with var(w) = sigma_Q^2 and var(v) = sigma_R^2. One step of the filter is
seed 001 eqs. (21)-(25) as corrected in REFERENCES.md:

    a priori      x^-_k = x^+_{k-1}                                   (21)
                  P^-_k = P^+_{k-1} + sigma_Q^2                        (22)
    a posteriori  K_k   = P^-_k / (P^-_k + sigma_R^2)                  (23)
                  x^+_k = x^-_k + K_k (z_k - x^-_k)                    (24)
                  P^+_k = (1 - K_k) P^-_k                              (25)

starting from x^+_0 = x0 and P^+_0 = P0 (the seed's sigma_Pk^2 = 100). It is filterpy's
``KalmanFilter(dim_x=1, dim_z=1)`` with F = H = 1, Q = sigma_Q^2, R = sigma_R^2, which the tests
check step by step. A measurement that is NaN skips the a-posteriori stage (x^+ = x^-, P^+ = P^-).

The covariance recursion does not depend on the data; it converges to the positive root of the
scalar Riccati equation (P^-)^2 - sigma_Q^2 P^- - sigma_Q^2 sigma_R^2 = 0,

    P^-_inf = (sigma_Q^2 + sqrt(sigma_Q^4 + 4 sigma_Q^2 sigma_R^2)) / 2,
    K_inf   = P^-_inf / (P^-_inf + sigma_R^2),

after which the filter is the exponential smoother x^+_k = (1 - K_inf) x^+_{k-1} + K_inf z_k:
the same structure as the first-order filter below with alpha = K_inf. Its time constant is
-T_s / ln(1 - K_inf) (:func:`equivalent_time_constant`).

First-order low-pass filter
---------------------------
tau dy/dt + y = u, discretised exactly for an input held constant over each sample interval
(step-invariant / zero-order-hold discretisation, Franklin, Powell & Workman, *Digital Control of
Dynamic Systems*, chapter on discrete equivalents):

    y_k = y_{k-1} + alpha (z_k - y_{k-1}),      alpha = 1 - exp(-T_s / tau),

where the sample z_k stands for the input over the interval (t_{k-1}, t_k] that ends at it (as a
Hall-pulse count over the window ending at t_k does). For a unit step whose first held interval
ends at sample 0, y_k = 1 - exp(-(k + 1) T_s / tau): the continuous response at the end of each
interval, exactly. (The textbook ZOH form y_k = (1 - alpha) y_{k-1} + alpha z_{k-1} is the same
filter delayed by one sample.) The seed compares the Kalman filter with tau = 0.0674 s.

Both filters are compiled kernels (numba, explicit loops over the batch; DESIGN.md
"Performance"); :class:`ScalarKalmanFilter` and :class:`FirstOrderFilter` are the readable
``reset``/``step`` faces, :func:`scalar_kalman_filter` and :func:`first_order_filter` run whole
(B, T) records, and :class:`ScalarKalmanBlock` / :class:`FirstOrderFilterBlock` are kernel blocks
(:mod:`wheelsim.sim.protocols`) for the engine and the fused loop. One step of either filter is
written once, in the per-run functions :func:`scalar_kalman_step_run` and
:func:`first_order_step_run`, which the batched steps and the block kernels call.
Parameters may be scalars or per-run (B,) arrays.

The constant-velocity Kalman filter of seed 000 lives in :mod:`wheelsim.estimation.cv_kalman`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import vector_view

__all__ = [
    "scalar_kalman_step_run",
    "scalar_kalman_step",
    "scalar_kalman_run",
    "scalar_kalman_kernel",
    "first_order_step_run",
    "first_order_step",
    "first_order_run",
    "first_order_kernel",
    "ScalarKalmanOutput",
    "scalar_kalman_filter",
    "innovation_log_likelihood",
    "steady_state_covariance",
    "steady_state_gain",
    "equivalent_time_constant",
    "first_order_coefficient",
    "first_order_filter",
    "ScalarKalmanFilter",
    "FirstOrderFilter",
    "ScalarKalmanBlock",
    "FirstOrderFilterBlock",
]


# ---------------------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def scalar_kalman_step_run(z, estimate, covariance, process_var, measurement_var, gain):
    """One filter step (eqs. 21-25) for ONE run, every channel, in place; all arguments (C,) arrays.

    ``estimate`` and ``covariance`` hold x^+_{k-1}, P^+_{k-1} on entry and x^+_k, P^+_k on exit;
    ``gain`` receives K_k (0 where z_k is NaN and the update is skipped). Every channel is its own
    scalar filter, so the batched :func:`scalar_kalman_step` (runs as channels) and the block's
    :func:`scalar_kalman_kernel` both call this and evaluate the same expressions.
    """
    for c in range(z.shape[0]):
        p_prior = covariance[c] + process_var[c]  # (22); (21) leaves the estimate as it is
        if z[c] != z[c]:  # NaN: no measurement, prediction only
            covariance[c] = p_prior
            gain[c] = 0.0
            continue
        k = p_prior / (p_prior + measurement_var[c])  # (23)
        estimate[c] = estimate[c] + k * (z[c] - estimate[c])  # (24)
        covariance[c] = (1.0 - k) * p_prior  # (25)
        gain[c] = k


@njit(cache=True)
def scalar_kalman_step(z, estimate, covariance, process_var, measurement_var, gain):
    """One filter step (eqs. 21-25) for every run, in place; all arguments are (B,) arrays.

    ``estimate`` and ``covariance`` hold x^+_{k-1}, P^+_{k-1} on entry and x^+_k, P^+_k on exit;
    ``gain`` receives K_k (0 where z_k is NaN and the update is skipped). The runs are independent
    scalar filters: this is :func:`scalar_kalman_step_run` with the runs as its channels.
    """
    scalar_kalman_step_run(z, estimate, covariance, process_var, measurement_var, gain)


@njit(cache=True)
def scalar_kalman_run(z, x0, p0, process_var, measurement_var, estimate, covariance, gain, loglik):
    """Filter whole records: z (B, T); x0, p0, process_var, measurement_var (B,).

    Writes x^+_k, P^+_k and K_k into the (B, T) arrays ``estimate``, ``covariance``, ``gain`` and
    the Gaussian log-likelihood of the innovations, sum_k -1/2 [ln(2 pi S_k) + nu_k^2 / S_k] with
    nu_k = z_k - x^-_k and S_k = P^-_k + sigma_R^2, into ``loglik`` (B,). NaN samples add nothing.
    """
    n_batch, n_time = z.shape
    log_two_pi = np.log(2.0 * np.pi)
    for b in range(n_batch):
        x = x0[b]
        p = p0[b]
        q = process_var[b]
        r = measurement_var[b]
        total = 0.0
        for k in range(n_time):
            p_prior = p + q
            zk = z[b, k]
            if zk != zk:
                p = p_prior
                gain[b, k] = 0.0
            else:
                s = p_prior + r
                nu = zk - x
                total += -0.5 * (log_two_pi + np.log(s) + nu * nu / s)
                g = p_prior / s
                x = x + g * nu
                p = (1.0 - g) * p_prior
                gain[b, k] = g
            estimate[b, k] = x
            covariance[b, k] = p
        loglik[b] = total


@njit(cache=True, inline="always")
def first_order_step_run(z, output, alpha):
    """y_k = y_{k-1} + alpha (z_k - y_{k-1}) for ONE run, every channel (C,), in place; NaN input holds y.

    The batched :func:`first_order_step` (runs as channels) and :func:`first_order_kernel` call this.
    """
    for c in range(z.shape[0]):
        if z[c] == z[c]:
            output[c] = output[c] + alpha[c] * (z[c] - output[c])


@njit(cache=True)
def first_order_step(z, output, alpha):
    """y_k = y_{k-1} + alpha (z_k - y_{k-1}) for every run, in place; NaN input holds y.

    All arguments (B,); :func:`first_order_step_run` with the runs as its channels.
    """
    first_order_step_run(z, output, alpha)


@njit(cache=True, inline="always")
def scalar_kalman_kernel(tick, t, state, params, noise, table, z, estimate_out):
    """Kernel of :class:`ScalarKalmanBlock` for one run (contract: :mod:`wheelsim.sim.protocols`).

    :func:`scalar_kalman_step_run` on the C channels of the measurement z, then y = x^+_k.
    params = [sigma_Q^2 (C), sigma_R^2 (C)]; state = [x^+ (C), P^+ (C), K (C)].
    """
    n_chan = z.shape[0]
    estimate = vector_view(state, 0, n_chan)
    covariance = vector_view(state, n_chan, n_chan)
    gain = vector_view(state, 2 * n_chan, n_chan)
    process_var = vector_view(params, 0, n_chan)
    measurement_var = vector_view(params, n_chan, n_chan)
    scalar_kalman_step_run(z, estimate, covariance, process_var, measurement_var, gain)
    for c in range(n_chan):
        estimate_out[c] = estimate[c]


@njit(cache=True, inline="always")
def first_order_kernel(tick, t, state, params, noise, table, z, output):
    """Kernel of :class:`FirstOrderFilterBlock` for one run: :func:`first_order_step_run` on the C channels.

    params = [alpha (C)]; state = [y (C)].
    """
    first_order_step_run(z, state, params)
    for c in range(z.shape[0]):
        output[c] = state[c]


@njit(cache=True)
def first_order_run(z, y0, alpha, output):
    """First-order filter over whole records: z (B, T), y0 and alpha (B,), output (B, T)."""
    n_batch, n_time = z.shape
    for b in range(n_batch):
        y = y0[b]
        a = alpha[b]
        for k in range(n_time):
            zk = z[b, k]
            if zk == zk:
                y = y + a * (zk - y)
            output[b, k] = y


# ---------------------------------------------------------------------------------------- helpers
def _per_run(value, batch: int, name: str) -> np.ndarray:
    """A scalar or (B,) parameter as a contiguous float (B,) array."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(batch, float(arr))
    if arr.shape != (batch,):
        raise ValueError(f"{name} must be a scalar or have shape ({batch},), got {arr.shape}")
    return np.ascontiguousarray(arr)


def _records(z) -> np.ndarray:
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        z = z[None, :]
    if z.ndim != 2:
        raise ValueError(f"records must have shape (B, T) or (T,), got {z.shape}")
    return np.ascontiguousarray(z)


def _check_variances(process_var, measurement_var, initial_covariance) -> None:
    if np.any(np.asarray(process_var) < 0):
        raise ValueError("the process variance sigma_Q^2 must be non-negative")
    if np.any(np.asarray(measurement_var) <= 0):
        raise ValueError("the measurement variance sigma_R^2 must be positive")
    if np.any(np.asarray(initial_covariance) < 0):
        raise ValueError("the initial covariance P0 must be non-negative")


@dataclass(frozen=True)
class ScalarKalmanOutput:
    """A filtered record: every array is (B, T) but ``log_likelihood`` (B,)."""

    estimate: np.ndarray  #: x^+_k
    covariance: np.ndarray  #: P^+_k
    gain: np.ndarray  #: K_k
    log_likelihood: np.ndarray  #: sum of the innovations' Gaussian log-densities


def scalar_kalman_filter(z, process_variance, measurement_variance, initial_covariance=100.0, initial_estimate=0.0) -> ScalarKalmanOutput:
    """Run the scalar Kalman filter (seed 001 eqs. 21-25) over records ``z`` of shape (B, T).

    Parameters
    ----------
    z
        Measurements, (B, T) (or (T,) for one run); NaN marks a missing sample.
    process_variance
        sigma_Q^2, scalar or per run (B,).
    measurement_variance
        sigma_R^2 > 0, scalar or per run.
    initial_covariance
        P^+_0 (the seed uses 100), scalar or per run.
    initial_estimate
        x^+_0, scalar or per run.
    """
    z = _records(z)
    batch = z.shape[0]
    _check_variances(process_variance, measurement_variance, initial_covariance)
    q = _per_run(process_variance, batch, "process_variance")
    r = _per_run(measurement_variance, batch, "measurement_variance")
    p0 = _per_run(initial_covariance, batch, "initial_covariance")
    x0 = _per_run(initial_estimate, batch, "initial_estimate")
    est, cov, gain = np.empty_like(z), np.empty_like(z), np.empty_like(z)
    loglik = np.empty(batch)
    scalar_kalman_run(z, x0, p0, q, r, est, cov, gain, loglik)
    return ScalarKalmanOutput(est, cov, gain, loglik)


def innovation_log_likelihood(z, process_variance, measurement_variance, initial_covariance=100.0, initial_estimate=0.0) -> np.ndarray:
    """Log-likelihood of records (B, T) under the filter's random-walk model, one value per run.

    ln L = sum_k -1/2 [ln(2 pi S_k) + nu_k^2 / S_k],  nu_k = z_k - x^-_k,  S_k = P^-_k + sigma_R^2
    (prediction-error decomposition; Harvey, *Forecasting, Structural Time Series Models and the
    Kalman Filter*, 1989, ch. 3). Maximising it over sigma_Q^2 fits the random-walk intensity to
    the data.
    """
    return scalar_kalman_filter(z, process_variance, measurement_variance, initial_covariance, initial_estimate).log_likelihood


def steady_state_covariance(process_variance, measurement_variance):
    """A-priori covariance P^-_inf, positive root of P^2 - sigma_Q^2 P - sigma_Q^2 sigma_R^2 = 0."""
    q = np.asarray(process_variance, dtype=float)
    r = np.asarray(measurement_variance, dtype=float)
    return (q + np.sqrt(q * q + 4.0 * q * r)) / 2.0


def steady_state_gain(process_variance, measurement_variance):
    """K_inf = P^-_inf / (P^-_inf + sigma_R^2) of the scalar filter (module docstring)."""
    p = steady_state_covariance(process_variance, measurement_variance)
    return p / (p + np.asarray(measurement_variance, dtype=float))


def equivalent_time_constant(gain, sample_period):
    """Time constant -T_s / ln(1 - g) of the smoother y_k = (1 - g) y_{k-1} + g z_k [s]."""
    return -float(sample_period) / np.log1p(-np.asarray(gain, dtype=float))


def first_order_coefficient(time_constant, sample_period):
    """alpha = 1 - exp(-T_s / tau) of the exactly discretised first-order filter."""
    tau = np.asarray(time_constant, dtype=float)
    if np.any(tau <= 0) or not sample_period > 0:
        raise ValueError("the time constant and sample period must be positive")
    return -np.expm1(-float(sample_period) / tau)


def first_order_filter(z, time_constant, sample_period, initial_output=0.0) -> np.ndarray:
    """First-order low-pass filter over records (B, T): y_k = y_{k-1} + alpha (z_k - y_{k-1}).

    Parameters
    ----------
    z
        Samples (B, T) or (T,); NaN holds the output.
    time_constant
        tau [s], scalar or per run (B,).
    sample_period
        T_s [s].
    initial_output
        y_{-1}, scalar or per run (the firmware's initial value; 0 by default).
    """
    z = _records(z)
    batch = z.shape[0]
    alpha = _per_run(first_order_coefficient(time_constant, sample_period), batch, "time_constant")
    y0 = _per_run(initial_output, batch, "initial_output")
    out = np.empty_like(z)
    first_order_run(z, y0, alpha, out)
    return out


# ---------------------------------------------------------------------------------------- objects
class ScalarKalmanFilter:
    """The batched scalar Kalman filter as an object with ``reset(batch)`` and ``step(z)``.

    Parameters
    ----------
    process_variance, measurement_variance, initial_covariance, initial_estimate
        sigma_Q^2, sigma_R^2, P0 and x0 (see :func:`scalar_kalman_filter`); scalars or (B,).

    Attributes
    ----------
    estimate, covariance, gain : (B,) ndarray
        x^+_k, P^+_k and K_k after the last step.
    """

    def __init__(self, process_variance, measurement_variance, initial_covariance=100.0, initial_estimate=0.0) -> None:
        _check_variances(process_variance, measurement_variance, initial_covariance)
        self.process_variance = process_variance
        self.measurement_variance = measurement_variance
        self.initial_covariance = initial_covariance
        self.initial_estimate = initial_estimate
        self.estimate = self.covariance = self.gain = None

    def reset(self, batch: int) -> np.ndarray:
        """Start ``batch`` runs at x0, P0; return the initial estimate."""
        self._q = _per_run(self.process_variance, batch, "process_variance")
        self._r = _per_run(self.measurement_variance, batch, "measurement_variance")
        self.estimate = _per_run(self.initial_estimate, batch, "initial_estimate").copy()
        self.covariance = _per_run(self.initial_covariance, batch, "initial_covariance").copy()
        self.gain = np.zeros(batch)
        return self.estimate.copy()

    def step(self, z) -> np.ndarray:
        """Process one measurement per run (B,) and return the a-posteriori estimates x^+_k."""
        if self.estimate is None:
            raise RuntimeError("call reset(batch) before step")
        z = np.ascontiguousarray(np.broadcast_to(np.asarray(z, dtype=float), self.estimate.shape))
        scalar_kalman_step(z, self.estimate, self.covariance, self._q, self._r, self.gain)
        return self.estimate.copy()

    @property
    def steady_state_gain(self):
        """K_inf of every run (closed form)."""
        return steady_state_gain(self.process_variance, self.measurement_variance)


class FirstOrderFilter:
    """The batched first-order filter with ``reset(batch)`` and ``step(z)``.

    Parameters
    ----------
    time_constant
        tau [s], scalar or (B,).
    sample_period
        T_s [s].
    initial_output
        y_{-1}, scalar or (B,).
    """

    def __init__(self, time_constant, sample_period: float, initial_output=0.0) -> None:
        self.time_constant = time_constant
        self.sample_period = float(sample_period)
        self.alpha = first_order_coefficient(time_constant, sample_period)
        self.initial_output = initial_output
        self.output = None

    def reset(self, batch: int) -> np.ndarray:
        self._alpha = _per_run(self.alpha, batch, "time_constant")
        self.output = _per_run(self.initial_output, batch, "initial_output").copy()
        return self.output.copy()

    def step(self, z) -> np.ndarray:
        """Process one sample per run (B,) and return y_k."""
        if self.output is None:
            raise RuntimeError("call reset(batch) before step")
        z = np.ascontiguousarray(np.broadcast_to(np.asarray(z, dtype=float), self.output.shape))
        first_order_step(z, self.output, self._alpha)
        return self.output.copy()


class _FilterBlock(KernelBlockMixin):
    """Engine block applying a batched scalar filter to every component of one bus signal.

    A signal of shape (C,) per run is filtered as C independent scalars; per-run parameters
    apply to all components of their run.
    """

    def __init__(self, measurement: str, output: str, period: float, channels: int, unit: str, labels, name: str) -> None:
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.measurement, self.output = measurement, output
        self.channels = int(channels)
        self.inputs = (measurement,)
        self.outputs = {output: SignalSpec((self.channels,), unit, tuple(labels))}

    def _channel_param(self, value, batch: int, name: str) -> np.ndarray:
        """A scalar or (B,) parameter repeated over the channels, (B, C)."""
        return np.repeat(_per_run(value, batch, name), self.channels).reshape(batch, self.channels)

    def _state_view(self, i: int) -> np.ndarray | None:
        state = getattr(self, "_kstate", None)
        return None if state is None else state[:, i * self.channels:(i + 1) * self.channels]


class ScalarKalmanBlock(_FilterBlock):
    """The scalar Kalman filter as an engine block (reads ``measurement``, writes ``output``).

    Parameters
    ----------
    measurement, output
        Bus signal names; the measurement has shape (channels,) per run.
    period
        Sample period [s]: the filter runs every period, on the latest measurement.
    process_variance, measurement_variance, initial_covariance, initial_estimate
        As in :class:`ScalarKalmanFilter`; scalars or per run (B,).

    In a loop it runs its kernel, :func:`scalar_kalman_kernel` (one :func:`scalar_kalman_step_run`
    per tick); the filter's x^+, P^+ and K are :attr:`estimate`, :attr:`covariance`, :attr:`gain`.
    """

    kernel = staticmethod(scalar_kalman_kernel)

    def __init__(
        self,
        measurement: str,
        output: str,
        period: float,
        process_variance,
        measurement_variance,
        initial_covariance=100.0,
        initial_estimate=0.0,
        channels: int = 1,
        unit: str = "",
        labels=(),
        name: str = "kalman",
    ) -> None:
        super().__init__(measurement, output, period, channels, unit, labels, name)
        _check_variances(process_variance, measurement_variance, initial_covariance)
        self.params = (process_variance, measurement_variance, initial_covariance, initial_estimate)

    def kernel_setup(self, batch: int) -> KernelSetup:
        """x^+_0, P^+_0 and K = 0 of ``batch`` runs and their variances; the layout of :func:`scalar_kalman_kernel`."""
        names = ("process_variance", "measurement_variance", "initial_covariance", "initial_estimate")
        q, r, p0, x0 = (self._channel_param(v, batch, n) for v, n in zip(self.params, names))
        state = np.hstack([x0, p0, np.zeros_like(x0)])
        return KernelSetup(state, np.hstack([q, r]), {self.output: x0.copy()})

    @property
    def estimate(self) -> np.ndarray | None:
        """x^+_k of every run and channel (B, C), a view of the kernel state (None before ``reset``)."""
        return self._state_view(0)

    @property
    def covariance(self) -> np.ndarray | None:
        """P^+_k (B, C), a view of the kernel state."""
        return self._state_view(1)

    @property
    def gain(self) -> np.ndarray | None:
        """K_k of the last step (B, C), a view of the kernel state."""
        return self._state_view(2)


class FirstOrderFilterBlock(_FilterBlock):
    """The first-order filter as an engine block; ``time_constant`` scalar or per run (B,).

    In a loop it runs its kernel, :func:`first_order_kernel` (one :func:`first_order_step_run` per tick).
    """

    kernel = staticmethod(first_order_kernel)

    def __init__(
        self,
        measurement: str,
        output: str,
        period: float,
        time_constant,
        initial_output=0.0,
        channels: int = 1,
        unit: str = "",
        labels=(),
        name: str = "lowpass",
    ) -> None:
        super().__init__(measurement, output, period, channels, unit, labels, name)
        first_order_coefficient(time_constant, period)  # validates
        self.time_constant, self.initial_output = time_constant, initial_output

    def kernel_setup(self, batch: int) -> KernelSetup:
        """y_{-1} of ``batch`` runs and alpha = 1 - exp(-T_s / tau); the layout of :func:`first_order_kernel`."""
        tau = self._channel_param(self.time_constant, batch, "time_constant")
        y0 = self._channel_param(self.initial_output, batch, "initial_output")
        alpha = first_order_coefficient(tau.reshape(-1), self.period).reshape(batch, self.channels)
        return KernelSetup(y0.copy(), np.ascontiguousarray(alpha), {self.output: y0.copy()})
