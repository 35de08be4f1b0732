"""The SSL robot's velocity state from wheel encoders, gyro and accelerometer (seed 004 sec. 3.1).

"In order to perform sensor data fusion and state estimation a Kalman Filter is used": here one
scalar Kalman filter per robot-frame axis (Kalman 1960; Bar-Shalom et al. 2001, sec. 5.2).

Translation (v_x, v_y): the accelerometer drives the prediction, the encoders correct it,

    v^-[n] = v[n-1] + T (a_meas[n-1] - omega x v)     (body-frame derivative of v_R, sensors.imu)
    P^-[n] = P[n-1] + q_a,     q_a = (sigma_a T)^2     (accelerometer noise integrated over T)
    K      = P^- / (P^- + r),   v[n] = v^- + K (z[n] - v^-),   P[n] = (1 - K) P^-,

z = E w_meas the body velocity from the four measured wheel speeds, E = r_w pinv(G) (the wheel
Jacobian G of :mod:`wheelsim.models.ssl4_params`), r its variance (the Hall quantisation
q^2 / 12 of every wheel mapped through E's row). Rotation: a random walk (q_w = (sigma_wdot T)^2)
corrected first by the encoders' omega, then by the gyro (sequential scalar updates, which for
independent measurement noise equal the joint update).

Either inertial sensor can be left out (``use_accelerometer``, ``use_gyro``): without the
accelerometer the translation prediction is a random walk too (q_a = (sigma T)^2 with sigma the
largest acceleration expected), so the filter is the encoders' first-order low-pass with the
steady-state gain of that walk; without the gyro its update is skipped (r = inf, K = 0).

The filter treats the axes as independent (E's rows correlate the encoders' errors a little; the
filter ignores that, an approximation stated here).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..models.ssl4_params import SSL4Params, wheel_jacobian
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["SSL4VelocityKalman", "velocity_kalman_kernel", "scalar_kalman_step", "steady_state_gain",
           "encoder_velocity_matrix"]


def encoder_velocity_matrix(params: SSL4Params) -> np.ndarray:
    """E = r_w pinv(G) (3, 4): body velocity [v_x, v_y, omega] from the four wheel speeds [rad/s]."""
    return float(params.wheel_radius) * np.linalg.pinv(wheel_jacobian(params))


def steady_state_gain(q: float, r: float) -> float:
    """Steady-state Kalman gain of the scalar random walk x[n] = x[n-1] + w (var q), z = x + v (var r).

    P^- solves P^-^2 - q P^- - q r = 0 (Riccati), so P^- = (q + sqrt(q^2 + 4 q r)) / 2 and K = P^- / (P^- + r).
    """
    if q < 0 or r <= 0:
        raise ValueError("steady_state_gain needs q >= 0 and r > 0")
    prior = 0.5 * (q + np.sqrt(q * q + 4.0 * q * r))
    return float(prior / (prior + r))


@njit(cache=True, inline="always")
def scalar_kalman_step(x, p, z, r):
    """One scalar update: returns (x + K (z - x), (1 - K) p), K = p / (p + r)."""
    k = p / (p + r)
    return x + k * (z - x), (1.0 - k) * p


@njit(cache=True, inline="always")
def velocity_kalman_kernel(tick, t, state, params, noise, table, wheel_speed, gyro, accel, velocity):
    """Kernel of :class:`SSL4VelocityKalman` (module docstring).

    params = [T, E (3 x 4), q_a, q_w, r_x, r_y, r_w_enc, r_gyro, P0, use accelerometer (0/1)]; state = [v (3), P (3), a_prev (2)].
    """
    dt = params[0]
    zx = 0.0
    zy = 0.0
    zw = 0.0
    for j in range(4):
        zx += params[1 + j] * wheel_speed[j]
        zy += params[5 + j] * wheel_speed[j]
        zw += params[9 + j] * wheel_speed[j]
    qa, qw = params[13], params[14]
    rx, ry, rw, rg = params[15], params[16], params[17], params[18]
    if tick == 0:
        state[3] = params[19]
        state[4] = params[19]
        state[5] = params[19]
    else:
        vx, vy, w = state[0], state[1], state[2]
        use_acc = params[20]
        state[0] = vx + use_acc * dt * (state[6] + w * vy)
        state[1] = vy + use_acc * dt * (state[7] - w * vx)
        state[3] += qa
        state[4] += qa
        state[5] += qw
    state[0], state[3] = scalar_kalman_step(state[0], state[3], zx, rx)
    state[1], state[4] = scalar_kalman_step(state[1], state[4], zy, ry)
    state[2], state[5] = scalar_kalman_step(state[2], state[5], zw, rw)
    state[2], state[5] = scalar_kalman_step(state[2], state[5], gyro[0], rg)
    state[6] = accel[0]
    state[7] = accel[1]
    velocity[0] = state[0]
    velocity[1] = state[1]
    velocity[2] = state[2]


class SSL4VelocityKalman(KernelBlockMixin):
    """Velocity Kalman filter of the SSL robot (module docstring): encoders + gyro + accelerometer.

    Parameters
    ----------
    params
        The robot MODEL (nominal geometry for E).
    period
        T [s]; the encoders, the IMU and this block share it.
    encoder_resolution
        Speed quantum of one wheel's measurement [rad/s] (``HallEncoder.resolution``).
    accel_std
        sigma_a [m/s^2] of the accelerometer reading (sets q_a); without the accelerometer, the
        largest acceleration expected.
    angular_accel_std
        sigma_wdot [rad/s^2] of the rotation random walk.
    gyro_std
        sigma_g [rad/s] of the gyro reading.
    initial_std
        Initial standard deviation of every axis [m/s, rad/s].
    wheel_speed, gyro, accel, output
        Bus signals.
    use_accelerometer, use_gyro
        Which inertial sensors the filter fuses (module docstring).
    """

    kernel = staticmethod(velocity_kalman_kernel)

    def __init__(self, params: SSL4Params, period: float, encoder_resolution: float, accel_std: float = 0.1,
                 angular_accel_std: float = 200.0, gyro_std: float = 2e-3, initial_std: float = 0.01,
                 wheel_speed: str = "wheel_speed", gyro: str = "gyro", accel: str = "accel",
                 output: str = "velocity_estimate", name: str = "velocity_kalman", use_accelerometer: bool = True,
                 use_gyro: bool = True) -> None:
        if not (encoder_resolution > 0 and accel_std > 0 and angular_accel_std > 0 and gyro_std > 0 and initial_std > 0):
            raise ValueError("velocity Kalman filter: resolutions and standard deviations must be positive")
        self.name, self.period, self.latency = name, float(period), 0.0
        self.matrix = encoder_velocity_matrix(params)
        self.q_a = (accel_std * period) ** 2
        self.q_w = (angular_accel_std * period) ** 2
        quant_var = encoder_resolution**2 / 12.0
        self.r_encoder = (self.matrix**2).sum(axis=1) * quant_var
        self.use_accelerometer, self.use_gyro = bool(use_accelerometer), bool(use_gyro)
        self.r_gyro = gyro_std**2 if use_gyro else np.inf
        self.p0 = initial_std**2
        self.inputs = (wheel_speed, gyro, accel)
        self.input_shapes = {wheel_speed: (4,), gyro: (1,), accel: (2,)}
        self.output = output
        self.outputs = {output: SignalSpec((3,), "m/s, m/s, rad/s", ("v_x", "v_y", "omega"))}

    def row(self) -> np.ndarray:
        return np.concatenate([[self.period], self.matrix.ravel(), [self.q_a, self.q_w], self.r_encoder,
                               [self.r_gyro, self.p0, float(self.use_accelerometer)]])

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 8)), np.tile(self.row(), (batch, 1)), {self.output: np.zeros((batch, 3))})
