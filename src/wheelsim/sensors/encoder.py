"""Hall-effect wheel encoder on the motor shaft (seed 001 sec. 1.1 and 3.1).

A magnet with ``pulses_per_rev`` poles on the MOTOR shaft (6 on seed 001's robot) gives
``pulses_per_rev * gear_ratio`` pulses per wheel revolution. Every sample period T_s the sensor
counts the pulses since the last sample and reports the wheel speed

    w_meas[n] = 2 pi (N[n] - N[n-1]) / (pulses_per_rev * gear_ratio * T_s),
    N = floor(phi_wheel * pulses_per_rev * gear_ratio / (2 pi)),

so the measurement is quantised to 2 pi / (pulses_per_rev * gear_ratio * T_s). A single Hall
sensor cannot tell direction; the count is signed here, as if the firmware signs it by the
commanded direction.

Optionally the reported speed carries additive white Gaussian noise of standard deviation
``speed_noise_std`` [rad/s] (seed 001 sec. 3.4: the PWM of the H-bridges makes the measured signals
noisy), drawn from each run's own generator; the pulse count itself stays exact. With the default
``speed_noise_std = 0`` nothing is drawn and the output is the plain pulse count above.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["HallEncoder", "hall_encoder_kernel"]


@njit(cache=True, inline="always")
def hall_encoder_kernel(tick, t, state, params, noise, table, x, speed, counts):
    """Kernel of :class:`HallEncoder` for one run (contract: :mod:`wheelsim.sim.protocols`).

    Per channel i (module docstring, seed 001 sec. 3.1):

        N_i[n]    = floor(phi_i * pulses per wheel rev / (2 pi)),
        w_meas[n] = (N_i[n] - N_i[n-1]) * 2 pi / (pulses per wheel rev * T_s)  (+ std * noise_i),

    with N[-1] = N[0] (the first sample has no window and reads 0). ``x`` is the plant state.

    params = [angle state index (C), pulses per wheel rev (C), speed quantum (C), noise std];
    state = [N[n-1] (C)]; noise (C,) when the block is noisy, else empty.
    """
    n_chan = speed.shape[0]
    for i in range(n_chan):
        count = np.floor(x[int(params[i])] * params[n_chan + i] / (2.0 * np.pi))
        if tick == 0:  # first sample: no window yet
            state[i] = count
        w = (count - state[i]) * params[2 * n_chan + i]
        if noise.shape[0] > 0:  # one draw per channel from the run's own stream
            w = w + params[3 * n_chan] * noise[i]
        state[i] = count
        speed[i] = w
        counts[i] = count


class HallEncoder(KernelBlockMixin):
    """Hall encoder block on one or more shafts: reads their angles from the plant state.

    Parameters
    ----------
    period
        Sample period T_s [s] (also the counting window).
    gear_ratio
        Motor revolutions per output revolution: scalar, or one per channel.
    pulses_per_rev
        Pulses per motor revolution (6 on seed 001's robot).
    angle_states
        Indices of the output-shaft angles in the plant state, one per channel; default
        (phi_right, phi_left) of the differential drive. ``(1,)`` reads a :class:`MotorPlant`.
    labels
        Channel names; default ("right", "left") for two channels, else "0", "1", ...
    latency
        Delay before the measurement reaches the bus [s].
    name, output
        Block name and the bus signal it writes.
    speed_noise_std
        Standard deviation of the Gaussian noise added to the reported speed [rad/s]; 0 (default)
        for none.

    In a loop it runs its kernel, :func:`hall_encoder_kernel`.
    """

    kernel = staticmethod(hall_encoder_kernel)
    inputs = ("state",)

    def __init__(
        self,
        period: float,
        gear_ratio: float | Sequence[float] = 64.0,
        pulses_per_rev: int = 6,
        angle_states: tuple[int, ...] = (5, 6),
        latency: float = 0.0,
        name: str = "encoder",
        output: str = "wheel_speed_measured",
        labels: tuple[str, ...] | None = None,
        speed_noise_std: float = 0.0,
    ) -> None:
        if pulses_per_rev < 1:
            raise ValueError("pulses_per_rev must be a positive integer")
        if not (np.isfinite(speed_noise_std) and speed_noise_std >= 0):
            raise ValueError("speed_noise_std must be a finite non-negative number")
        self.speed_noise_std = float(speed_noise_std)
        self.name = name
        self.period = float(period)
        self.latency = float(latency)
        self.pulses_per_rev = int(pulses_per_rev)
        self.angle_states = tuple(int(i) for i in angle_states)
        n = len(self.angle_states)
        if labels is None:
            labels = ("right", "left") if n == 2 else tuple(str(i) for i in range(n))
        if len(labels) != n:
            raise ValueError("one label per encoder channel")
        self.gear_ratio = np.broadcast_to(np.asarray(gear_ratio, dtype=float), (n,)).copy()
        self.output = output
        self.outputs = {
            output: SignalSpec((n,), "rad/s", tuple(labels)),
            f"{output}_counts": SignalSpec((n,), "pulses", tuple(labels)),
        }
        #: the plant state must have at least this many components (checked when the loop is built)
        self.input_shapes = {"state": (max(self.angle_states) + 1,)}
        #: standard normals drawn per tick and run: one per channel when noisy, else none
        self.noise_size = n if self.speed_noise_std > 0 else 0

    @property
    def pulses_per_wheel_rev(self) -> np.ndarray:
        return self.pulses_per_rev * self.gear_ratio

    @property
    def resolution(self) -> np.ndarray:
        """Speed quantum 2 pi / (pulses per wheel rev * T_s) [rad/s], per wheel."""
        return 2 * np.pi / (self.pulses_per_wheel_rev * self.period)

    def counts(self, wheel_angle: np.ndarray) -> np.ndarray:
        """Pulse count N = floor(phi * pulses per wheel rev / 2 pi), shape like ``wheel_angle``."""
        return np.floor(wheel_angle * self.pulses_per_wheel_rev / (2 * np.pi))

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Zero counts and speeds of ``batch`` runs; the layout of :func:`hall_encoder_kernel`."""
        n = len(self.angle_states)
        row = np.concatenate([np.asarray(self.angle_states, dtype=float), self.pulses_per_wheel_rev, self.resolution,
                              [self.speed_noise_std]])
        params = np.tile(row, (batch, 1))
        outputs = {self.output: np.zeros((batch, n)), f"{self.output}_counts": np.zeros((batch, n))}
        return KernelSetup(np.zeros((batch, n)), params, outputs)
