"""The SSL robot's velocity state controller (seed 004 sec. 3.1, "State controller", Fig. 8).

Per robot-frame axis j (x, y, phi), on the velocity estimate v^ and a reference r (the
feed-forward's v_d in the two-degree-of-freedom structure, the command itself feedback-only):

    e = r - v^,   x_I[n] = x_I[n-1] + k_i T e,   a = a_ff + k_p e + x_I,   a -> clip to +-a_max,

with conditional integration (x_I is held when the output is clipped and e pushes further), then,
optionally, the voltage envelope the feed-forward plans with (f U_max on the model at the velocity
estimate; :class:`VelocityStateController`), so that a feedback-only controller gets the same
voltage budget as the two-degree-of-freedom one. The
actuator chain (:mod:`wheelsim.control.ssl4_actuation`) turns a into torques on the model, so each
axis is v' = a behind the torque loop: "the system is completely controllable", and the gains come
from pole placement (python-control ``place``) on the axis model with its integral state,

    d/dt [v, z] = [[0, 0], [-1, 0]] [v, z] + [1, 0]^T a + [0, 1]^T r,   a = -K [v, z],

poles at -omega_b (a double pole): k_p = 2 omega_b, k_i = omega_b^2 (the closed form; tested).

Tuning to a stability margin (:func:`tune_bandwidth`): the bandwidth omega_b is raised until the
sampled loop's phase margin falls to the target (45 deg), on a linear model of the loop as it
runs (:func:`axis_open_loop`): armature lag tau_e = L / R_A behind the eq. (13) torque loop, the
body integrator, sampled with a zero-order hold; the sensing (encoder speed = mean speed over the
last sample, a first-order low-pass on the IMU channel) and the velocity Kalman filter at its
steady-state gains (:mod:`wheelsim.estimation.ssl4_velocity_kalman`); quantisation and noise are
left out of the linear model (they are in the simulation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..models.ssl4_params import SSL4Params
from ..sim.kernel_block import KernelBlockMixin
from ..sim.views import vector_view
from .feedforward import limit_factor
from .ssl4_actuation import ACTUATOR_ROW_SIZE, actuator_row

if TYPE_CHECKING:  # python-control (which loads matplotlib) is imported where it is used
    import control
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["place_pi_gains", "AxisLoop", "axis_open_loop", "closed_loop_poles", "phase_margin", "tune_bandwidth",
           "rotation_steady_gains", "VelocityStateController", "state_controller_kernel"]

_F = 10  # params index of the envelope's voltage fraction; the actuator row follows it


def place_pi_gains(bandwidth: float) -> tuple[float, float]:
    """(k_p, k_i) placing both poles of the axis model with integral state at -bandwidth (python-control)."""
    if not bandwidth > 0:
        raise ValueError("bandwidth must be > 0")
    a = np.array([[0.0, 0.0], [-1.0, 0.0]])
    b = np.array([[1.0], [0.0]])
    # place() wants distinct poles; a double pole is the limit of a pair split by a hair, and
    # acker (Ackermann's formula) handles the repeated pole exactly
    import control

    k = np.asarray(control.acker(a, b, [-bandwidth, -bandwidth])).ravel()
    return float(k[0]), float(-k[1])


def rotation_steady_gains(q: float, r_encoder: float, r_gyro: float, iterations: int = 20000) -> tuple[float, float]:
    """Steady-state gains (K_enc, K_gyro) of the rotation filter's random walk with two sequential updates.

    Without a gyro (r_gyro = inf) K_gyro = 0 and K_enc is the one-measurement walk's closed form.
    """
    if not np.isfinite(r_gyro):
        prior = 0.5 * (q + np.sqrt(q * q + 4.0 * q * r_encoder))
        return float(prior / (prior + r_encoder)), 0.0
    p = r_gyro
    k1 = k2 = 0.0
    for _ in range(iterations):
        prior = p + q
        k1 = prior / (prior + r_encoder)
        p1 = (1 - k1) * prior
        k2 = p1 / (p1 + r_gyro)
        p_new = (1 - k2) * p1
        if abs(p_new - p) <= 1e-15 * max(p, 1e-300):
            p = p_new
            break
        p = p_new
    return float(k1), float(k2)


@dataclass(frozen=True)
class AxisLoop:
    """The linear model of one axis's sampled loop (module docstring).

    period
        T [s] of sensors, filter, controller and torque loop.
    armature_lag
        tau_e = L / R_A [s].
    torque_gain
        k_T k_M / R_A (eq. 13's feedback in normalised units).
    sensor_cutoff
        Low-pass cutoff of the IMU channel [Hz].
    kind
        "translation" (accelerometer drives the filter's prediction, encoder gain ``gain``) or
        "rotation" (random walk, encoder gain ``gain``, gyro gain ``gyro_gain``).
    accelerometer
        Translation only: whether the accelerometer drives the prediction (else a random walk).
    """

    period: float
    armature_lag: float
    torque_gain: float
    sensor_cutoff: float
    kind: str
    gain: float
    gyro_gain: float = 0.0
    accelerometer: bool = True

    def state_space(self) -> control.StateSpace:
        """Discrete state space from the commanded acceleration a[n] to the estimate v^[n].

        State X[n] = [alpha_n, v_n, zbar_n, f_{n-1}, v^_{n-1}]: the acceleration the current gives,
        the velocity, the encoders' mean speed over the last sample, the IMU low-pass state and the
        last estimate.
        """
        from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
        t = self.period
        cont = np.array([[-1.0 / self.armature_lag, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        inp = np.array([[1.0 / self.armature_lag], [0.0], [0.0]])
        big = np.zeros((4, 4))
        big[:3, :3] = cont * t
        big[:3, 3:] = inp * t
        e = expm(big)
        phi, gam = e[:3, :3], e[:3, 3]
        beta = np.exp(-2 * np.pi * self.sensor_cutoff * t)
        kt = self.torque_gain
        k = self.gain
        # U~ = (1 + kt) a - kt alpha: closed torque loop, input a
        a_cl = phi.copy()
        a_cl[:, 0] -= gam * kt
        b_cl = gam * (1 + kt)
        n = 5
        A = np.zeros((n, n))
        B = np.zeros(n)
        C = np.zeros(n)
        # the estimate at n (output), as a function of X[n]
        if self.kind == "translation":
            # v^_n = (1 - K)(v^_{n-1} + T f_{n-1}) + K zbar_n
            C[4], C[3], C[2] = 1 - k, (1 - k) * t * float(self.accelerometer), k
            # f_n = beta f_{n-1} + (1 - beta) alpha_n
            f_row = np.zeros(n)
            f_row[3], f_row[0] = beta, 1 - beta
        elif self.kind == "rotation":
            # prior v^_{n-1}; after the encoder: (1 - K1) prior + K1 zbar; after the gyro g_n:
            # (1 - K2)(...) + K2 g_n, g_n = beta g_{n-1} + (1 - beta) v_n  (state 3 is the gyro filter)
            k2 = self.gyro_gain
            f_row = np.zeros(n)
            f_row[3], f_row[1] = beta, 1 - beta
            C = (1 - k2) * ((1 - k) * np.eye(n)[4] + k * np.eye(n)[2]) + k2 * f_row
        else:
            raise ValueError(f"kind must be 'translation' or 'rotation', not {self.kind!r}")
        # alpha, v: the plant
        A[0, :3], B[0] = a_cl[0], b_cl[0]
        A[1, :3], B[1] = a_cl[1], b_cl[1]
        # zbar_{n+1} = (p_{n+1} - p_n) / T
        A[2, :3], B[2] = a_cl[2] / t, b_cl[2] / t
        A[2, :3] -= np.array([0.0, 0.0, 1.0 / t])  # p enters only as the difference
        A[0, 2] = A[1, 2] = A[2, 2] = 0.0  # p itself is not a state: exact zeros, not expm's rounding
        A[3] = f_row
        A[4] = C
        import control

        return control.ss(A, B.reshape(n, 1), C.reshape(1, n), np.zeros((1, 1)), t)


def axis_open_loop(loop: AxisLoop, bandwidth: float) -> control.TransferFunction:
    """L(z) = C(z) P(z): the PI of :func:`place_pi_gains` times the axis model, broken at the controller output."""
    kp, ki = place_pi_gains(bandwidth)
    t = loop.period
    # kp + ki T z / (z - 1) = ((kp + ki T) z - kp) / (z - 1)
    import control

    pi = control.tf([kp + ki * t, -kp], [1.0, -1.0], t)
    return pi * control.ss2tf(loop.state_space())


def closed_loop_poles(loop: AxisLoop, bandwidth: float) -> np.ndarray:
    """Eigenvalues of the sampled closed loop [X, x_I] (negative feedback of the estimate, r = 0)."""
    kp, ki = place_pi_gains(bandwidth)
    sys = loop.state_space()
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    t = loop.period
    n = a.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = a - (kp + ki * t) * b @ c
    big[:n, n:] = b
    big[n:, :n] = -ki * t * c
    big[n, n] = 1.0
    return np.linalg.eigvals(big)


def phase_margin(loop: AxisLoop, bandwidth: float, points: int = 4000) -> float:
    """Phase margin [deg] of :func:`axis_open_loop` at its lowest-margin gain crossover; -inf if the loop is unstable.

    L(e^{j w T}) is evaluated on a logarithmic grid up to the Nyquist frequency with python-control's
    frequency response (its ``stability_margins`` falls back to a coarse grid on this high-order loop).
    """
    if np.any(np.abs(closed_loop_poles(loop, bandwidth)) >= 1.0):
        return -np.inf
    omega = np.logspace(-1, np.log10(np.pi / loop.period) - 1e-6, points)
    resp = axis_open_loop(loop, bandwidth)(np.exp(1j * omega * loop.period))
    resp = np.asarray(resp).ravel()
    mag = np.abs(resp)
    cross = np.flatnonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0) | (mag[:-1] < 1.0) & (mag[1:] >= 1.0))
    if cross.size == 0:
        return np.inf
    margins = []
    for i in cross:
        f = np.log(mag[i]) / (np.log(mag[i]) - np.log(mag[i + 1]))  # log-linear interpolation to |L| = 1
        phase = np.angle(resp[i]) + f * np.angle(resp[i + 1] / resp[i])
        margins.append((180.0 + np.degrees(phase)) % 360.0)
    return float(min(margins))


def tune_bandwidth(loop: AxisLoop, target_margin: float = 45.0, low: float = 1.0, high: float | None = None,
                   iterations: int = 40) -> float:
    """The largest bandwidth omega_b whose loop keeps ``target_margin`` degrees of phase margin (bisection)."""
    high = high if high is not None else 0.5 * np.pi / loop.period
    if phase_margin(loop, low) < target_margin:
        raise ValueError(f"even omega_b = {low} rad/s gives less than {target_margin} deg of phase margin")
    if phase_margin(loop, high) >= target_margin:
        return float(high)
    for _ in range(iterations):
        mid = np.sqrt(low * high)
        if phase_margin(loop, mid) >= target_margin:
            low = mid
        else:
            high = mid
    return float(low)


@njit(cache=True, inline="always")
def state_controller_kernel(tick, t, state, params, noise, table, reference, estimate, feedforward, accel):
    """Kernel of :class:`VelocityStateController`.

    params = [T, k_p (3), k_i (3), a_max (3), f (0: no voltage envelope), actuator row];
    state = [x_I (3), scratch (8), x_I of the last tick (3)].
    """
    dt = params[0]
    for j in range(3):
        state[11 + j] = state[j]
        e = reference[j] - estimate[j]
        ff = feedforward[j] if feedforward.shape[0] > 0 else 0.0
        kp, ki, lim = params[1 + j], params[4 + j], params[7 + j]
        integ = state[j] + ki * dt * e
        raw = ff + kp * e + integ
        if (raw > lim and e > 0.0) or (raw < -lim and e < 0.0):
            integ = state[j]
            raw = ff + kp * e + integ
        state[j] = integ
        accel[j] = min(max(raw, -lim), lim)
    if params[_F] > 0.0:
        scratch = vector_view(state, 3, 8)
        lam = limit_factor(accel[0], accel[1], accel[2], estimate[0], estimate[1], estimate[2], params, _F + 1,
                           scratch)
        if lam < 1.0:
            for j in range(3):
                e = reference[j] - estimate[j]
                if e * accel[j] > 0.0:  # the envelope holds the output: hold the integral pushing further
                    state[j] = state[11 + j]
                accel[j] *= lam


class VelocityStateController(KernelBlockMixin):
    """Per-axis velocity state controller (module docstring) writing the acceleration command.

    Parameters
    ----------
    period
        T [s].
    kp, ki
        (3,) gains [1/s], [1/s^2] (e.g. from :func:`place_pi_gains`).
    accel_limit
        (3,) acceleration budget.
    reference, estimate, feedforward, output
        Bus signals; ``feedforward`` None for the feedback-only controller.
    model, voltage_fraction
        The voltage envelope (both or neither): the output a, already clipped to the budget, is
        scaled by the one factor lambda in [0, 1] that keeps every motor's torque on ``model``
        (eq. 10 at the velocity estimate) within k_M I_max and its voltage k_EMF n + R_A T / k_M
        within f U_max, as the feed-forward plans v_d
        (:func:`~wheelsim.control.feedforward.limit_factor`; an acceleration that lowers a motor's
        excess is never blocked). The integral of an axis the envelope holds back, pushing further,
        is held. None: no envelope (the budget alone).
    """

    kernel = staticmethod(state_controller_kernel)

    def __init__(self, period: float, kp, ki, accel_limit, reference: str = "velocity_desired",
                 estimate: str = "velocity_estimate", feedforward: str | None = "accel_ff",
                 output: str = "accel_command", name: str = "state_controller", model: SSL4Params | None = None,
                 voltage_fraction: float | None = None) -> None:
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (3,)).copy()
        self.ki = np.broadcast_to(np.asarray(ki, dtype=float), (3,)).copy()
        self.accel_limit = np.broadcast_to(np.asarray(accel_limit, dtype=float), (3,)).copy()
        if np.any(self.kp < 0) or np.any(self.ki < 0) or np.any(self.accel_limit <= 0):
            raise ValueError("state controller: gains must be >= 0 and limits > 0")
        if (model is None) != (voltage_fraction is None):
            raise ValueError("state controller: the voltage envelope needs both model and voltage_fraction")
        if voltage_fraction is not None and not 0 < voltage_fraction <= 1:
            raise ValueError(f"state controller: voltage_fraction must be in (0, 1], not {voltage_fraction}")
        self.voltage_fraction = 0.0 if voltage_fraction is None else float(voltage_fraction)
        self._envelope = np.zeros(ACTUATOR_ROW_SIZE) if model is None else actuator_row(model)
        self.name, self.period, self.latency = name, float(period), 0.0
        self._kernel_inputs = (reference, estimate, feedforward)
        self.inputs = tuple(s for s in self._kernel_inputs if s is not None)
        self.input_shapes = {s: (3,) for s in self.inputs}
        self.output = output
        self.outputs = {output: SignalSpec((3,), "m/s^2, m/s^2, rad/s^2", ("a_x", "a_y", "alpha"))}

    @property
    def kernel_inputs(self):
        return self._kernel_inputs

    def kernel_setup(self, batch: int) -> KernelSetup:
        row = np.concatenate([[self.period], self.kp, self.ki, self.accel_limit, [self.voltage_fraction],
                              self._envelope])
        assert row.size == _F + 1 + ACTUATOR_ROW_SIZE
        return KernelSetup(np.zeros((batch, 14)), np.tile(row, (batch, 1)), {self.output: np.zeros((batch, 3))})
