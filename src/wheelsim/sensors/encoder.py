"""Hall-effect wheel encoder on the motor shaft (seed 001 sec. 1.1 and 3.1).

A magnet with ``pulses_per_rev`` poles on the MOTOR shaft (6 on seed 001's robot) gives
``pulses_per_rev * gear_ratio`` pulses per wheel revolution. Every sample period T_s the sensor
counts the pulses since the last sample and reports the wheel speed

    w_meas[n] = 2 pi (N[n] - N[n-1]) / (pulses_per_rev * gear_ratio * T_s),
    N = floor(phi_wheel * pulses_per_rev * gear_ratio / (2 pi)),

so the measurement is quantised to 2 pi / (pulses_per_rev * gear_ratio * T_s). A single Hall
sensor cannot tell direction; the count is signed here, as if the firmware signs it by the
commanded direction.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..sim.engine import SignalSpec

__all__ = ["HallEncoder"]


class HallEncoder:
    """Two-wheel Hall encoder block: reads the wheel angles from the plant state.

    Parameters
    ----------
    period
        Sample period T_s [s] (also the counting window).
    gear_ratio
        Motor revolutions per wheel revolution, per wheel: scalar or (right, left).
    pulses_per_rev
        Pulses per motor revolution (6 on seed 001's robot).
    angle_states
        Indices of (phi_right, phi_left) in the plant state.
    latency
        Delay before the measurement reaches the bus [s].
    name, output
        Block name and the bus signal it writes.
    """

    inputs = ("state",)

    def __init__(
        self,
        period: float,
        gear_ratio: float | Sequence[float] = 64.0,
        pulses_per_rev: int = 6,
        angle_states: tuple[int, int] = (5, 6),
        latency: float = 0.0,
        name: str = "encoder",
        output: str = "wheel_speed_measured",
    ) -> None:
        if pulses_per_rev < 1:
            raise ValueError("pulses_per_rev must be a positive integer")
        self.name = name
        self.period = float(period)
        self.latency = float(latency)
        self.pulses_per_rev = int(pulses_per_rev)
        self.gear_ratio = np.broadcast_to(np.asarray(gear_ratio, dtype=float), (2,)).copy()
        self.angle_states = tuple(angle_states)
        self.output = output
        self.outputs = {
            output: SignalSpec((2,), "rad/s", ("right", "left")),
            f"{output}_counts": SignalSpec((2,), "pulses", ("right", "left")),
        }
        self._last = None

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

    def reset(self, batch: int, rngs) -> dict[str, np.ndarray]:
        self._last = None
        return {self.output: np.zeros((batch, 2)), f"{self.output}_counts": np.zeros((batch, 2))}

    def update(self, t: float, state: np.ndarray, bus: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        n = self.counts(state[:, list(self.angle_states)])
        if self._last is None:  # first sample: no window yet
            self._last = n
        speed = (n - self._last) * self.resolution
        self._last = n
        return {self.output: speed, f"{self.output}_counts": n}
