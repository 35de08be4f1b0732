"""Gyroscope and accelerometer on the four-wheel SSL robot (seed 004 sec. 3.1, "Measurement").

The gyro reads the yaw rate omega; the accelerometer the acceleration of the robot's centre in
the inertial frame, expressed in the robot frame (a two-axis MEMS part mounted at the centre):

    a_meas = v_R' + omega x v_R = (v_x' - omega v_y, v_y' + omega v_x),

where v_R' is the plant's own robot-frame acceleration (:func:`~wheelsim.models.ssl4.ssl4_body_acceleration_run`,
a function of the state alone, so the sensor needs the TRUE robot's parameters, not a model's).
Each channel passes a first-order digital low-pass (the part's configurable DLPF),

    y[n] = beta y[n-1] + (1 - beta) (s[n] + sigma w[n]),   beta = exp(-2 pi f_c T_s),

with white Gaussian noise w of standard deviation sigma per sample (gyro sigma_g [rad/s],
accelerometer sigma_a [m/s^2]), drawn from the run's own stream.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..models.ssl4 import ssl4_body_acceleration_run
from ..models.ssl4_params import SSL4_LAYOUT, SSL4Params
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import vector_view

__all__ = ["SSL4Imu", "imu_kernel"]

_P = SSL4_LAYOUT.size


@njit(cache=True, inline="always")
def imu_kernel(tick, t, state, params, noise, table, x, gyro, accel):
    """Kernel of :class:`SSL4Imu` (module docstring); params = [robot row (P), beta, sigma_g, sigma_a],
    state = [gyro filter, accel filters (2), scratch (3)]."""
    phi, xd, yd, w = x[2], x[3], x[4], x[5]
    c = np.cos(phi)
    s = np.sin(phi)
    vx = c * xd + s * yd
    vy = -s * xd + c * yd
    acc = vector_view(state, 3, 3)
    ssl4_body_acceleration_run(vx, vy, w, x[6], x[7], x[8], x[9], params, acc)
    beta, sg, sa = params[_P], params[_P + 1], params[_P + 2]
    raw_g = w + sg * noise[0]
    raw_x = acc[0] - w * vy + sa * noise[1]
    raw_y = acc[1] + w * vx + sa * noise[2]
    if tick == 0:
        state[0] = raw_g
        state[1] = raw_x
        state[2] = raw_y
    else:
        state[0] = beta * state[0] + (1.0 - beta) * raw_g
        state[1] = beta * state[1] + (1.0 - beta) * raw_x
        state[2] = beta * state[2] + (1.0 - beta) * raw_y
    gyro[0] = state[0]
    accel[0] = state[1]
    accel[1] = state[2]


class SSL4Imu(KernelBlockMixin):
    """Gyro + two-axis accelerometer of the SSL robot (module docstring); reads the plant state.

    Parameters
    ----------
    params
        The TRUE robot (the one simulated; fields may be per-run arrays).
    period
        Sample period T_s [s].
    gyro_std, accel_std
        Noise per sample [rad/s], [m/s^2].
    cutoff
        Low-pass cutoff f_c [Hz] of both channels (inf: no filter).
    gyro, accel
        Bus signals written.
    """

    kernel = staticmethod(imu_kernel)
    inputs = ("state",)
    noise_size = 3

    def __init__(self, params: SSL4Params, period: float, gyro_std: float = 2e-3, accel_std: float = 0.1,
                 cutoff: float = 98.0, gyro: str = "gyro", accel: str = "accel", name: str = "imu") -> None:
        if not (gyro_std >= 0 and accel_std >= 0 and cutoff > 0):
            raise ValueError("imu: noise levels must be >= 0 and the cutoff > 0")
        self.params, self.gyro_std, self.accel_std, self.cutoff = params, float(gyro_std), float(accel_std), float(cutoff)
        self.name, self.period, self.latency = name, float(period), 0.0
        self.outputs = {gyro: SignalSpec((1,), "rad/s", ("omega",)), accel: SignalSpec((2,), "m/s^2", ("a_x", "a_y"))}
        self.gyro, self.accel = gyro, accel
        self.input_shapes = {"state": (14,)}

    @property
    def beta(self) -> float:
        return float(np.exp(-2.0 * np.pi * self.cutoff * self.period))

    def kernel_setup(self, batch: int) -> KernelSetup:
        extra = np.tile([self.beta, self.gyro_std, self.accel_std], (batch, 1))
        params = np.hstack([self.params.vector(batch), extra])
        return KernelSetup(np.zeros((batch, 6)), params,
                           {self.gyro: np.zeros((batch, 1)), self.accel: np.zeros((batch, 2))})
