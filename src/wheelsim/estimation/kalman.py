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
(B, T) records, and :class:`ScalarKalmanBlock` / :class:`FirstOrderFilterBlock` run in the engine.
Parameters may be scalars or per-run (B,) arrays.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..sim.engine import SignalSpec

__all__ = [
    "scalar_kalman_step",
    "scalar_kalman_run",
    "first_order_step",
    "first_order_run",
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
@njit(cache=True)
def scalar_kalman_step(z, estimate, covariance, process_var, measurement_var, gain):
    """One filter step (eqs. 21-25) for every run, in place; all arguments are (B,) arrays.

    ``estimate`` and ``covariance`` hold x^+_{k-1}, P^+_{k-1} on entry and x^+_k, P^+_k on exit;
    ``gain`` receives K_k (0 where z_k is NaN and the update is skipped).
    """
    for b in range(z.shape[0]):
        p_prior = covariance[b] + process_var[b]  # (22); (21) leaves the estimate as it is
        if z[b] != z[b]:  # NaN: no measurement, prediction only
            covariance[b] = p_prior
            gain[b] = 0.0
            continue
        k = p_prior / (p_prior + measurement_var[b])  # (23)
        estimate[b] = estimate[b] + k * (z[b] - estimate[b])  # (24)
        covariance[b] = (1.0 - k) * p_prior  # (25)
        gain[b] = k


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


@njit(cache=True)
def first_order_step(z, output, alpha):
    """y_k = y_{k-1} + alpha (z_k - y_{k-1}) for every run, in place; NaN input holds y."""
    for b in range(z.shape[0]):
        if z[b] == z[b]:
            output[b] = output[b] + alpha[b] * (z[b] - output[b])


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


class _FilterBlock:
    """Engine block applying a batched scalar filter to every component of one bus signal.

    A signal of shape (C,) per run is filtered as B*C independent scalars; per-run parameters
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

    def _flat_param(self, value, batch: int, name: str) -> np.ndarray:
        return np.repeat(_per_run(value, batch, name), self.channels)

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        z = np.asarray(bus[self.measurement], dtype=float).reshape(-1)
        out = self.filter.step(z)
        return {self.output: out.reshape(-1, self.channels)}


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
    """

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

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        names = ("process_variance", "measurement_variance", "initial_covariance", "initial_estimate")
        flat = [self._flat_param(v, batch, n) for v, n in zip(self.params, names)]
        self.filter = ScalarKalmanFilter(*flat)
        return {self.output: self.filter.reset(batch * self.channels).reshape(batch, self.channels)}


class FirstOrderFilterBlock(_FilterBlock):
    """The first-order filter as an engine block; ``time_constant`` scalar or per run (B,)."""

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

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        tau = self._flat_param(self.time_constant, batch, "time_constant")
        y0 = self._flat_param(self.initial_output, batch, "initial_output")
        self.filter = FirstOrderFilter(tau, self.period, y0)
        return {self.output: self.filter.reset(batch * self.channels).reshape(batch, self.channels)}


# =========================================================================================
# Constant-velocity Kalman filter (seed 000 sec. 4: the moving target; the "LKF" baseline)
# =========================================================================================
#
# Model, per axis (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking and
# Navigation*, 2001, sec. 6.2-6.3): state s = [p, v], transition over a step T
#
#     s_k = F s_{k-1} + w_k,   F = [[1, T], [0, 1]],   w_k ~ N(0, Q),
#     z_k = H s_k + v_k,       H = [1, 0],             v_k ~ N(0, sigma_z^2),
#
# with one of two process-noise models (``noise_model``):
#
#     "continuous": white acceleration of power spectral density q = sigma_a^2 [m^2/s^3]
#                   (sigma_a = ``acceleration_noise`` in m/s^(3/2)):
#                   Q = q [[T^3/3, T^2/2], [T^2/2, T]]          (filterpy Q_continuous_white_noise)
#     "discrete":   acceleration constant over each step, std sigma_a [m/s^2]:
#                   Q = sigma_a^2 [[T^4/4, T^3/2], [T^3/2, T^2]]  (filterpy Q_discrete_white_noise)
#
# The continuous model gives the same Q for n predictions of T/n as for one of T (Q adds up
# exactly along F), so a filter that predicts every millisecond and corrects at 50 Hz has the
# statistics of one that predicts in 20 ms steps; the discrete model does not have this property.
#
# One step (filterpy ``KalmanFilter.predict`` / ``update``, which the tests match):
#
#     predict   s^- = F s^+,    P^- = F P^+ F^T + Q
#     update    S = H P^- H^T + sigma_z^2,   K = P^- H^T / S,   s^+ = s^- + K (z - H s^-)
#               P^+ = (I - K H) P^- (I - K H)^T + K sigma_z^2 K^T      (Joseph form)
#
# Each axis is independent (diagonal model), so the 2 x 2 algebra is written out in the kernels
# and P is stored as its three distinct entries [P11, P12, P22]. A NaN measurement skips the update.


def cv_process_noise(period, acceleration_noise, noise_model: str = "continuous") -> np.ndarray:
    """[Q11, Q12, Q22] of the constant-velocity model over ``period`` (see the section comment).

    ``acceleration_noise`` broadcasts (any shape); the result has its shape + (3,).
    """
    T = float(period)
    if not T > 0:
        raise ValueError(f"period must be positive, got {period!r}")
    s2 = np.asarray(acceleration_noise, dtype=float) ** 2
    if noise_model == "continuous":
        entries = (T**3 / 3.0, T**2 / 2.0, T)
    elif noise_model == "discrete":
        entries = (T**4 / 4.0, T**3 / 2.0, T**2)
    else:
        raise ValueError(f"noise_model must be 'continuous' or 'discrete', got {noise_model!r}")
    return np.stack([s2 * e for e in entries], axis=-1)


@njit(cache=True)
def cv_kalman_predict(state, covariance, period, process_noise):
    """Prediction for every run and axis, in place.

    state (B, A, 2) [p, v]; covariance (B, A, 3) [P11, P12, P22]; period T; process_noise (B, A, 3).
    """
    n_batch, n_axes = state.shape[0], state.shape[1]
    T = period
    for b in range(n_batch):
        for a in range(n_axes):
            state[b, a, 0] += T * state[b, a, 1]
            p11 = covariance[b, a, 0]
            p12 = covariance[b, a, 1]
            p22 = covariance[b, a, 2]
            covariance[b, a, 0] = p11 + 2.0 * T * p12 + T * T * p22 + process_noise[b, a, 0]
            covariance[b, a, 1] = p12 + T * p22 + process_noise[b, a, 1]
            covariance[b, a, 2] = p22 + process_noise[b, a, 2]


@njit(cache=True)
def cv_kalman_update(z, state, covariance, measurement_var, gain):
    """Measurement update (Joseph form) for every run and axis, in place; NaN in z skips it.

    z (B, A); state (B, A, 2); covariance (B, A, 3); measurement_var (B, A); gain (B, A, 2)
    receives K (zero where skipped).
    """
    n_batch, n_axes = state.shape[0], state.shape[1]
    for b in range(n_batch):
        for a in range(n_axes):
            zk = z[b, a]
            if zk != zk:
                gain[b, a, 0] = 0.0
                gain[b, a, 1] = 0.0
                continue
            r = measurement_var[b, a]
            p11 = covariance[b, a, 0]
            p12 = covariance[b, a, 1]
            p22 = covariance[b, a, 2]
            s = p11 + r
            k1 = p11 / s
            k2 = p12 / s
            innovation = zk - state[b, a, 0]
            state[b, a, 0] += k1 * innovation
            state[b, a, 1] += k2 * innovation
            one = 1.0 - k1
            # (I - K H) P (I - K H)^T + K r K^T, I - K H = [[1 - k1, 0], [-k2, 1]]
            covariance[b, a, 0] = one * one * p11 + r * k1 * k1
            covariance[b, a, 1] = one * (p12 - k2 * p11) + r * k1 * k2
            covariance[b, a, 2] = k2 * k2 * p11 - 2.0 * k2 * p12 + p22 + r * k2 * k2
            gain[b, a, 0] = k1
            gain[b, a, 1] = k2


def _per_run_axis(value, batch: int, n_axes: int, name: str) -> np.ndarray:
    """A scalar, (A,), (B,) or (B, A) parameter as a contiguous (B, A) array.

    A 1-D array is read as per axis when its length is A and as per run otherwise (when B = A,
    a 1-D array is taken per axis; pass (B, A) to be explicit).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape[0] != n_axes:
        arr = arr[:, None]
    try:
        return np.ascontiguousarray(np.broadcast_to(arr, (batch, n_axes)), dtype=float).copy()
    except ValueError:
        raise ValueError(
            f"{name} has shape {np.shape(value)}; expected a scalar, ({n_axes},), ({batch},) or ({batch}, {n_axes})"
        ) from None


class ConstantVelocityKalman:
    """Batched constant-velocity Kalman filter on A independent axes, with ``reset``/``predict``/``update``.

    Parameters
    ----------
    period
        Prediction step T [s] of :meth:`predict` (another step can be passed to it).
    acceleration_noise
        sigma_a: see ``noise_model``. Scalar, per axis (A,), per run (B,) or (B, A).
    measurement_std
        sigma_z [same unit as the position]; scalar, (A,), (B,) or (B, A).
    axes
        Number of axes A (or a tuple of axis labels).
    noise_model
        ``"continuous"`` (default) or ``"discrete"`` (section comment above).
    initial_position, initial_velocity
        s^+_0; scalars, (A,), (B,) or (B, A).
    initial_position_var, initial_velocity_var
        Diagonal of P^+_0 (off-diagonal zero); same shapes.

    Attributes
    ----------
    state : (B, A, 2) ndarray
        [p, v] per run and axis.
    covariance : (B, A, 3) ndarray
        [P11, P12, P22].
    gain : (B, A, 2) ndarray
        K of the last update.
    """

    def __init__(
        self,
        period: float,
        acceleration_noise,
        measurement_std,
        axes=1,
        noise_model: str = "continuous",
        initial_position=0.0,
        initial_velocity=0.0,
        initial_position_var=1.0,
        initial_velocity_var=1.0,
    ) -> None:
        if not period > 0:
            raise ValueError(f"period must be positive, got {period!r}")
        if np.any(np.asarray(acceleration_noise, dtype=float) < 0):
            raise ValueError("acceleration_noise must be non-negative")
        if np.any(np.asarray(measurement_std, dtype=float) <= 0):
            raise ValueError("measurement_std must be positive")
        if np.any(np.asarray(initial_position_var, dtype=float) < 0) or np.any(np.asarray(initial_velocity_var, dtype=float) < 0):
            raise ValueError("initial variances must be non-negative")
        cv_process_noise(period, 0.0, noise_model)  # validates the model name
        self.period = float(period)
        self.acceleration_noise = acceleration_noise
        self.measurement_std = measurement_std
        self.labels = tuple(axes) if isinstance(axes, (tuple, list)) else tuple(str(i) for i in range(int(axes)))
        self.n_axes = len(self.labels)
        self.noise_model = noise_model
        self.initial = (initial_position, initial_velocity, initial_position_var, initial_velocity_var)
        self.state = self.covariance = self.gain = None

    def reset(self, batch: int) -> np.ndarray:
        """Start ``batch`` runs from s^+_0, P^+_0; return the state (B, A, 2)."""
        A = self.n_axes
        self._sigma_a = _per_run_axis(self.acceleration_noise, batch, A, "acceleration_noise")
        self._r = _per_run_axis(self.measurement_std, batch, A, "measurement_std") ** 2
        self._q = np.ascontiguousarray(cv_process_noise(self.period, self._sigma_a, self.noise_model))
        p0, v0, pv0, vv0 = (_per_run_axis(v, batch, A, n) for v, n in zip(self.initial, ("initial_position", "initial_velocity", "initial_position_var", "initial_velocity_var")))
        self.state = np.ascontiguousarray(np.stack([p0, v0], axis=-1))
        self.covariance = np.ascontiguousarray(np.stack([pv0, np.zeros_like(pv0), vv0], axis=-1))
        self.gain = np.zeros((batch, A, 2))
        return self.state.copy()

    def _require_reset(self) -> None:
        if self.state is None:
            raise RuntimeError("call reset(batch) before predict/update")

    def predict(self, period: float | None = None) -> np.ndarray:
        """Prior over ``period`` (default the filter's T) for every run; returns the state (B, A, 2)."""
        self._require_reset()
        if period is None or float(period) == self.period:
            T, q = self.period, self._q
        else:
            T = float(period)
            q = np.ascontiguousarray(cv_process_noise(T, self._sigma_a, self.noise_model))
        cv_kalman_predict(self.state, self.covariance, T, q)
        return self.state.copy()

    def update(self, z) -> np.ndarray:
        """Correct with measurements z (B, A) (NaN: no measurement); returns the state (B, A, 2)."""
        self._require_reset()
        z = np.ascontiguousarray(np.broadcast_to(np.asarray(z, dtype=float), self.state.shape[:2]))
        cv_kalman_update(z, self.state, self.covariance, self._r, self.gain)
        return self.state.copy()

    def initialize(self, position, velocity=None, position_var=None, velocity_var=None) -> None:
        """Overwrite s^+ (and optionally the diagonal of P^+, zeroing P12) of every run."""
        self._require_reset()
        self.state[:, :, 0] = position
        if velocity is not None:
            self.state[:, :, 1] = velocity
        if position_var is not None or velocity_var is not None:
            if position_var is not None:
                self.covariance[:, :, 0] = position_var
            if velocity_var is not None:
                self.covariance[:, :, 2] = velocity_var
            self.covariance[:, :, 1] = 0.0

    @property
    def position(self) -> np.ndarray:
        """p^ (B, A)."""
        return self.state[:, :, 0].copy()

    @property
    def velocity(self) -> np.ndarray:
        """v^ (B, A)."""
        return self.state[:, :, 1].copy()

    def steady_state_gain(self, measurement_period: float | None = None) -> np.ndarray:
        """Steady-state K (B, A, 2) of a filter corrected every ``measurement_period`` (default T).

        Iterates the covariance recursion (predict over the measurement period, update) to
        convergence; for analysis, not in a hot path.
        """
        self._require_reset()
        T = self.period if measurement_period is None else float(measurement_period)
        q = np.ascontiguousarray(cv_process_noise(T, self._sigma_a, self.noise_model))
        st = np.zeros_like(self.state)
        cov = self.covariance.copy()
        gain = np.zeros_like(self.gain)
        z = np.zeros(self.state.shape[:2])
        for _ in range(100_000):
            before = cov.copy()
            cv_kalman_predict(st, cov, T, q)
            cv_kalman_update(z, st, cov, self._r, gain)
            if np.allclose(cov, before, rtol=1e-13, atol=0.0):
                break
        return gain


class ConstantVelocityKalmanBlock:
    """The constant-velocity Kalman filter as an engine block on a (A,) measurement signal.

    Every ``period`` it predicts over T; on ticks that are multiples of ``measurement_period``
    it then corrects with the measurement on the bus (the sensor must run at that period, from
    t = 0, and come before this block in the block list). At the first tick the filter starts
    at p^ = z_0, v^ = ``initial_velocity``, P^+ = diag(sigma_z^2, ``initial_velocity_var``)
    when ``initialize_from_measurement`` (default); otherwise it corrects its prior with z_0.

    Parameters
    ----------
    measurement
        Bus signal with the measured positions, shape (A,).
    period, measurement_period
        T [s] and the measurement period (a whole multiple of T; default T).
    acceleration_noise, measurement_std, noise_model, initial_*
        As in :class:`ConstantVelocityKalman`; per run (B,) or (B, A) allowed.
    output
        Prefix of the outputs ``{output}_position`` and ``{output}_velocity`` (each (A,)) and
        ``{output}_position_std`` (sqrt P11, (A,)).
    """

    def __init__(
        self,
        measurement: str,
        period: float,
        acceleration_noise,
        measurement_std,
        axes=("x", "y", "theta"),
        measurement_period: float | None = None,
        noise_model: str = "continuous",
        initial_velocity=0.0,
        initial_velocity_var=1.0,
        initialize_from_measurement: bool = True,
        output: str = "cv_kalman",
        unit: str = "",
        name: str = "cv_kalman",
    ) -> None:
        self.filter = ConstantVelocityKalman(
            period, acceleration_noise, measurement_std, axes, noise_model,
            initial_velocity=initial_velocity, initial_velocity_var=initial_velocity_var,
        )
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        mp = self.period if measurement_period is None else float(measurement_period)
        every = round(mp / self.period)
        if every < 1 or abs(every * self.period - mp) > 1e-9 * mp:
            raise ValueError(f"measurement_period {mp!r} must be a whole multiple of the period {self.period!r}")
        self.measurement_every = int(every)
        self.measurement = measurement
        self.initialize_from_measurement = initialize_from_measurement
        self.inputs = (measurement,)
        labels = self.filter.labels
        rate = f"{unit}/s" if unit else "1/s"
        self._names = (f"{output}_position", f"{output}_velocity", f"{output}_position_std")
        self.outputs = {
            self._names[0]: SignalSpec((len(labels),), unit, labels),
            self._names[1]: SignalSpec((len(labels),), rate, labels),
            self._names[2]: SignalSpec((len(labels),), unit, labels),
        }

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        self.filter.reset(batch)
        self._tick = 0
        return self._outputs()

    def _outputs(self) -> dict[str, np.ndarray]:
        f = self.filter
        return {self._names[0]: f.position, self._names[1]: f.velocity, self._names[2]: np.sqrt(f.covariance[:, :, 0])}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        z = bus[self.measurement]
        f = self.filter
        if self._tick == 0:
            if self.initialize_from_measurement:
                f.initialize(z, position_var=f._r)
            else:
                f.update(z)
        else:
            f.predict()
            if self._tick % self.measurement_every == 0:
                f.update(z)
        self._tick += 1
        return self._outputs()


__all__ += [
    "cv_process_noise",
    "cv_kalman_predict",
    "cv_kalman_update",
    "ConstantVelocityKalman",
    "ConstantVelocityKalmanBlock",
]
