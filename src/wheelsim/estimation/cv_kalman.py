"""Constant-velocity Kalman filter, batched over runs and axes (seed 000 sec. 4).

It filters the moving target's measurements and is the "LKF" baseline. Model, per axis
(Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001,
sec. 6.2-6.3): state s = [p, v], transition over a step T

    s_k = F s_{k-1} + w_k,   F = [[1, T], [0, 1]],   w_k ~ N(0, Q),
    z_k = H s_k + v_k,       H = [1, 0],             v_k ~ N(0, sigma_z^2),

with one of two process-noise models (``noise_model``):

    "continuous": white acceleration of power spectral density q = sigma_a^2 [m^2/s^3]
                  (sigma_a = ``acceleration_noise`` in m/s^(3/2)):
                  Q = q [[T^3/3, T^2/2], [T^2/2, T]]          (filterpy Q_continuous_white_noise)
    "discrete":   acceleration constant over each step, std sigma_a [m/s^2]:
                  Q = sigma_a^2 [[T^4/4, T^3/2], [T^3/2, T^2]]  (filterpy Q_discrete_white_noise)

The continuous model gives the same Q for n predictions of T/n as for one of T (Q adds up
exactly along F), so a filter that predicts every millisecond and corrects at 50 Hz has the
statistics of one that predicts in 20 ms steps; the discrete model does not have this property.

One step (filterpy ``KalmanFilter.predict`` / ``update``, which the tests match):

    predict   s^- = F s^+,    P^- = F P^+ F^T + Q
    update    S = H P^- H^T + sigma_z^2,   K = P^- H^T / S,   s^+ = s^- + K (z - H s^-)
              P^+ = (I - K H) P^- (I - K H)^T + K sigma_z^2 K^T      (Joseph form)

Each axis is independent (diagonal model), so the 2 x 2 algebra is written out in the kernels
and P is stored as its three distinct entries [P11, P12, P22]. A NaN measurement skips the update.

The kernels :func:`cv_kalman_predict` and :func:`cv_kalman_update` are compiled (numba, explicit
loops over the batch and the axes; DESIGN.md "Performance"); :class:`ConstantVelocityKalman` is
the readable ``reset``/``predict``/``update`` face and :class:`ConstantVelocityKalmanBlock` runs it
in the engine. Parameters may be scalars, per axis (A,), per run (B,) or (B, A) arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view

__all__ = [
    "cv_process_noise",
    "cv_kalman_predict",
    "cv_kalman_update",
    "cv_kalman_predict_run",
    "cv_kalman_update_run",
    "cv_block_tick",
    "cv_block_kernel",
    "ConstantVelocityKalman",
    "ConstantVelocityKalmanBlock",
]


def cv_process_noise(period, acceleration_noise, noise_model: str = "continuous") -> np.ndarray:
    """[Q11, Q12, Q22] of the constant-velocity model over ``period`` (see the module docstring).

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


@njit(cache=True, inline="always")
def cv_kalman_predict_run(state, covariance, period, process_noise):
    """Prediction for ONE run, every axis, in place: state (A, 2), covariance (A, 3), process_noise (A, 3)."""
    T = period
    for a in range(state.shape[0]):
        state[a, 0] += T * state[a, 1]
        p11 = covariance[a, 0]
        p12 = covariance[a, 1]
        p22 = covariance[a, 2]
        covariance[a, 0] = p11 + 2.0 * T * p12 + T * T * p22 + process_noise[a, 0]
        covariance[a, 1] = p12 + T * p22 + process_noise[a, 1]
        covariance[a, 2] = p22 + process_noise[a, 2]


@njit(cache=True, inline="always")
def cv_kalman_update_run(z, state, covariance, measurement_var, gain):
    """Joseph-form update for ONE run, every axis, in place: z (A,), state (A, 2), covariance (A, 3),
    measurement_var (A,), gain (A, 2) receives K (zero where z is NaN and the update is skipped)."""
    for a in range(state.shape[0]):
        zk = z[a]
        if zk != zk:
            gain[a, 0] = 0.0
            gain[a, 1] = 0.0
            continue
        r = measurement_var[a]
        p11 = covariance[a, 0]
        p12 = covariance[a, 1]
        p22 = covariance[a, 2]
        s = p11 + r
        k1 = p11 / s
        k2 = p12 / s
        innovation = zk - state[a, 0]
        state[a, 0] += k1 * innovation
        state[a, 1] += k2 * innovation
        one = 1.0 - k1
        # (I - K H) P (I - K H)^T + K r K^T, I - K H = [[1 - k1, 0], [-k2, 1]]
        covariance[a, 0] = one * one * p11 + r * k1 * k1
        covariance[a, 1] = one * (p12 - k2 * p11) + r * k1 * k2
        covariance[a, 2] = k2 * k2 * p11 - 2.0 * k2 * p12 + p22 + r * k2 * k2
        gain[a, 0] = k1
        gain[a, 1] = k2


@njit(cache=True)
def cv_kalman_predict(state, covariance, period, process_noise):
    """Prediction for every run and axis, in place.

    state (B, A, 2) [p, v]; covariance (B, A, 3) [P11, P12, P22]; period T; process_noise (B, A, 3).
    """
    for b in range(state.shape[0]):
        cv_kalman_predict_run(state[b], covariance[b], period, process_noise[b])


@njit(cache=True)
def cv_kalman_update(z, state, covariance, measurement_var, gain):
    """Measurement update (Joseph form) for every run and axis, in place; NaN in z skips it.

    z (B, A); state (B, A, 2); covariance (B, A, 3); measurement_var (B, A); gain (B, A, 2)
    receives K (zero where skipped).
    """
    for b in range(state.shape[0]):
        cv_kalman_update_run(z[b], state[b], covariance[b], measurement_var[b], gain[b])


@njit(cache=True, inline="always")
def cv_block_tick(tick, z, state, params):
    """One tick of :class:`ConstantVelocityKalmanBlock` for one run, in place (its docstring).

    params = [T, measurement_every, initialize_from_measurement, Q (A x 3), sigma_z^2 (A)];
    state = [s (A x 2), P (A x 3), K (A x 2)], A = z.shape[0].
    """
    n_axes = z.shape[0]
    s = matrix_view(state, 0, n_axes, 2)
    c = matrix_view(state, 2 * n_axes, n_axes, 3)
    g = matrix_view(state, 5 * n_axes, n_axes, 2)
    q = matrix_view(params, 3, n_axes, 3)
    r = vector_view(params, 3 + 3 * n_axes, n_axes)
    if tick == 0 and params[2] != 0.0:
        for a in range(n_axes):
            s[a, 0] = z[a]
            c[a, 0] = r[a]
            c[a, 1] = 0.0
        return
    if tick > 0:
        cv_kalman_predict_run(s, c, params[0], q)
    if tick % int(params[1]) == 0:
        cv_kalman_update_run(z, s, c, r, g)


@njit(cache=True, inline="always")
def cv_block_kernel(tick, t, state, params, noise, table, z, position, velocity, position_std):
    """Kernel of :class:`ConstantVelocityKalmanBlock` (contract: :mod:`wheelsim.sim.protocols`)."""
    cv_block_tick(tick, z, state, params)
    n_axes = z.shape[0]
    for a in range(n_axes):
        position[a] = state[2 * a]
        velocity[a] = state[2 * a + 1]
        position_std[a] = np.sqrt(state[2 * n_axes + 3 * a])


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
        ``"continuous"`` (default) or ``"discrete"`` (module docstring).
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


class ConstantVelocityKalmanBlock(KernelBlockMixin):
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

    Its kernel is :func:`cv_block_kernel`; the filter's equations are :func:`cv_kalman_predict_run`
    and :func:`cv_kalman_update_run`, shared with :class:`ConstantVelocityKalman`.
    """

    kernel = staticmethod(cv_block_kernel)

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
        #: shape the measurement must have (checked when the loop is built)
        self.input_shapes = {measurement: (len(labels),)}
        rate = f"{unit}/s" if unit else "1/s"
        self._names = (f"{output}_position", f"{output}_velocity", f"{output}_position_std")
        self.outputs = {
            self._names[0]: SignalSpec((len(labels),), unit, labels),
            self._names[1]: SignalSpec((len(labels),), rate, labels),
            self._names[2]: SignalSpec((len(labels),), unit, labels),
        }

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Per-run state [s, P, K] and parameters [T, every, init, Q, sigma_z^2] (:func:`cv_block_tick`)."""
        f = self.filter
        f.reset(batch)
        state = np.hstack([f.state.reshape(batch, -1), f.covariance.reshape(batch, -1), f.gain.reshape(batch, -1)])
        head = np.broadcast_to([self.period, float(self.measurement_every), float(self.initialize_from_measurement)], (batch, 3))
        params = np.hstack([head, f._q.reshape(batch, -1), f._r])
        outputs = {self._names[0]: f.position, self._names[1]: f.velocity,
                   self._names[2]: np.sqrt(f.covariance[:, :, 0])}
        return KernelSetup(state, params, outputs)
