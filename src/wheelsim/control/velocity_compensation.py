"""The compensating velocity law of seed 002 eq. (15), on the velocity model of eq. (31).

With Theta = [v, omega], Theta' = A Theta + B tau + D (D the lumped disturbance, eq. 7) and the
command Theta_c with its rate Theta_c' (Kanayama, :mod:`.kanayama`), the law

    tau = B^-1 ( Theta_c' + K_x (Theta_c - Theta^) - [K_d f^ + (1 - K_d) A Theta^] ),    clipped,

gives e' = -K_x e + (D - K_d D^) for e = Theta - Theta_c: with K_d = 1 the extended-state
observer's estimate f^ = A Theta + D (seed 002 eqs. 12-14) cancels the disturbance, with K_d = 0
the law uses the nominal model only and a constant D leaves e = D / K_x. The seed's eq. (15) prints
"B^-1(Theta_c' - A Theta) - K_x (Theta_c - Theta^) + K_d d^", whose signs do not close the loop;
this is the form that gives its stated aim, e' -> 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view

__all__ = ["compensated_velocity_kernel", "CompensatedVelocityController"]


@njit(cache=True, inline="always")
def compensated_velocity_kernel(tick, t, state, params, noise, table, command, command_rate, velocity, lumped, torque):
    """params = [B^-1 (2x2), A (2x2), K_x (2), K_d, limit]; outputs the clipped torque (module docstring)."""
    binv = matrix_view(params, 0, 2, 2)
    a = matrix_view(params, 4, 2, 2)
    kx = vector_view(params, 8, 2)
    kd, limit = params[10], params[11]
    r0 = command_rate[0] + kx[0] * (command[0] - velocity[0])
    r1 = command_rate[1] + kx[1] * (command[1] - velocity[1])
    r0 -= kd * lumped[0] + (1.0 - kd) * (a[0, 0] * velocity[0] + a[0, 1] * velocity[1])
    r1 -= kd * lumped[1] + (1.0 - kd) * (a[1, 0] * velocity[0] + a[1, 1] * velocity[1])
    for i in range(2):
        u = binv[i, 0] * r0 + binv[i, 1] * r1
        torque[i] = min(max(u, -limit), limit)


class CompensatedVelocityController(KernelBlockMixin):
    """Seed 002 eq. (15) (module docstring).

    Parameters
    ----------
    A, B
        The nominal velocity model of eq. (31) (2x2 each).
    kx
        Velocity-error gains K_x (scalar or 2).
    compensation
        K_d: 1 cancels the observer's disturbance estimate, 0 uses the nominal model only.
    period, limit
        Sample period [s] and torque-command limit.
    command, velocity, lumped, output, name
        Bus signals: Theta_c (and ``<command>_rate``), Theta^ and f^ = A Theta + D (the ESO's
        ``_error_rate`` and ``_disturbance``), the torque command written.
    """

    kernel = staticmethod(compensated_velocity_kernel)

    def __init__(self, A, B, kx, compensation: float, period: float, limit: float = np.inf,
                 command: str = "velocity_command", velocity: str = "eso_error_rate", lumped: str = "eso_disturbance",
                 output: str = "torque_command", name: str = "velocity_controller") -> None:
        self.A, self.B = np.asarray(A, float).reshape(2, 2), np.asarray(B, float).reshape(2, 2)
        self.kx = np.broadcast_to(np.asarray(kx, float), (2,)).copy()
        if np.any(self.kx <= 0):
            raise ValueError(f"velocity controller {name!r}: K_x must be positive; got {kx}")
        if not 0.0 <= compensation <= 1.0:
            raise ValueError(f"velocity controller {name!r}: compensation K_d must be in [0, 1]; got {compensation}")
        self.compensation, self.limit = float(compensation), float(limit)
        self.name, self.period, self.latency, self.output = name, float(period), 0.0, output
        self.inputs = (command, f"{command}_rate", velocity, lumped)
        self.outputs = {output: SignalSpec((2,), "N m", ("right", "left"))}
        self.input_shapes = {n: (2,) for n in self.inputs}

    def kernel_setup(self, batch: int) -> KernelSetup:
        row = np.concatenate([np.linalg.inv(self.B).ravel(), self.A.ravel(), self.kx, [self.compensation, self.limit]])
        return KernelSetup(np.zeros((batch, 0)), np.tile(row, (batch, 1)), {self.output: np.zeros((batch, 2))})
