"""Model-based feed-forward for the SSL robot's velocity (seed 004 sec. 3.1, eq. 3, Figs. 2-4).

An internal model of the robot (a pure integrator per axis: the torque chain of
:mod:`wheelsim.control.ssl4_actuation` makes the model's acceleration the robot's) is driven by a
state controller towards the commanded velocity v_cmd received by radio:

    a = K_ff (v_cmd - v_d),   K_ff = diag(k_ff,1, k_ff,2, k_ff,3)                  (eq. 3)
    v_d[n+1] = v_d[n] + T a_ff[n]

and the acceleration is limited before it is used, so the trajectory it generates is one the
robot can follow ("taking actuator signal limitations into account"):

1. per axis to the acceleration budget |a_j| <= a_max,j (the same budget the feedback-only
   controller gets);
2. then by one factor lambda in [0, 1], the largest for which every motor's torque
   (eq. 10 at v_d) stays within k_M I_max and every motor's voltage k_EMF n_i + R_A T_i / k_M
   within f U_max (f < 1 leaves the feedback headroom).

Outputs: v_d (the desired velocity trajectory) and a_ff = lambda a (the feed-forward
acceleration); exact on the model: the robot performs v_d when driven by a_ff (Fig. 4's remark).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..models.ssl4_params import SSL4Params
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view
from .ssl4_actuation import ACTUATOR_ROW_SIZE, actuator_row, inverse_dynamics_run

__all__ = ["FeedForwardReference", "feedforward_kernel", "limit_factor"]

_ROW = 8  # the actuator row starts after [T, K_ff (3), a_max (3), f]
_KE, _RES, _KM, _UMAX, _IMAX, _NMAT = 35, 36, 37, 38, 39, 23


@njit(cache=True, inline="always")
def _bound(lam, e, g, lim):
    """Largest lambda' <= lam with |e + lambda' g| <= lim.

    When even lambda' = 0 violates it (|e| > lim: the velocity alone needs more), an acceleration
    that reduces |e| is still allowed up to the far side of the band (braking is never blocked);
    one that increases it gives 0.
    """
    if abs(e) > lim:
        if e * g < 0.0:
            return min(lam, (-lim - e) / g if g < 0.0 else (lim - e) / g)
        return 0.0
    if g > 0.0:
        return min(lam, (lim - e) / g)
    if g < 0.0:
        return min(lam, (-lim - e) / g)
    return lam


@njit(cache=True, inline="always")
def limit_factor(a0, a1, a2, vx, vy, w, params, offset, scratch):
    """lambda of the module docstring for the acceleration (a0, a1, a2) at v_d = (vx, vy, w).

    ``params[offset:]`` is the actuator row; ``scratch`` (8,) holds the torques.
    """
    base = vector_view(scratch, 0, 4)
    slope = vector_view(scratch, 4, 4)
    inverse_dynamics_run(0.0, 0.0, 0.0, vx, vy, w, params, offset, base)
    inverse_dynamics_run(a0, a1, a2, 0.0, 0.0, 0.0, params, offset, slope)
    nmat = matrix_view(params, offset + _NMAT, 4, 3)
    km, res, ke = params[offset + _KM], params[offset + _RES], params[offset + _KE]
    tmax = km * params[offset + _IMAX]
    umax = params[offset - 1] * params[offset + _UMAX]
    lam = 1.0
    for k in range(4):
        lam = _bound(lam, base[k], slope[k], tmax)
        n = nmat[k, 0] * vx + nmat[k, 1] * vy + nmat[k, 2] * w
        lam = _bound(lam, ke * n + res * base[k] / km, res * slope[k] / km, umax)
    return max(lam, 0.0)


@njit(cache=True, inline="always")
def feedforward_kernel(tick, t, state, params, noise, table, command, desired, accel_ff):
    """Kernel of :class:`FeedForwardReference`; params = [T, K_ff (3), a_max (3), f, actuator row];
    state = [v_d (3), scratch (8)]."""
    dt = params[0]
    a = vector_view(state, 3, 3)
    for j in range(3):
        raw = params[1 + j] * (command[j] - state[j])
        lim = params[4 + j]
        a[j] = min(max(raw, -lim), lim)
    scratch = vector_view(state, 6, 8)
    lam = limit_factor(a[0], a[1], a[2], state[0], state[1], state[2], params, _ROW, scratch)
    for j in range(3):
        desired[j] = state[j]
        accel_ff[j] = lam * a[j]
        state[j] += dt * accel_ff[j]


class FeedForwardReference(KernelBlockMixin):
    """The model-based feed-forward of eq. (3) with actuator limits (module docstring).

    Parameters
    ----------
    model
        The controller's model of the robot (limits, inertia, F_ff).
    period
        T [s].
    gains
        K_ff diagonal (3,) [1/s].
    accel_limit
        Acceleration budget per axis (3,) [m/s^2, m/s^2, rad/s^2].
    voltage_fraction
        f: share of U_max the feed-forward may plan with.
    command, desired, accel_ff
        Bus signals (read v_cmd; write v_d and a_ff).
    """

    kernel = staticmethod(feedforward_kernel)

    def __init__(self, model: SSL4Params, period: float, gains, accel_limit, voltage_fraction: float = 0.8,
                 command: str = "velocity_command", desired: str = "velocity_desired", accel_ff: str = "accel_ff",
                 name: str = "feedforward") -> None:
        k = np.broadcast_to(np.asarray(gains, dtype=float), (3,)).copy()
        lim = np.broadcast_to(np.asarray(accel_limit, dtype=float), (3,)).copy()
        if np.any(k <= 0) or np.any(lim <= 0) or not 0 < voltage_fraction <= 1:
            raise ValueError("feedforward: gains and acceleration limits must be > 0, voltage_fraction in (0, 1]")
        self.name, self.period, self.latency = name, float(period), 0.0
        self.gains, self.accel_limit, self.voltage_fraction = k, lim, float(voltage_fraction)
        self.row = np.concatenate([[self.period], k, lim, [self.voltage_fraction], actuator_row(model)])
        assert self.row.size == _ROW + ACTUATOR_ROW_SIZE
        self.inputs = (command,)
        self.input_shapes = {command: (3,)}
        self.desired, self.accel_ff = desired, accel_ff
        self.outputs = {desired: SignalSpec((3,), "m/s, m/s, rad/s", ("v_x", "v_y", "omega")),
                        accel_ff: SignalSpec((3,), "m/s^2, m/s^2, rad/s^2", ("a_x", "a_y", "alpha"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 14)), np.tile(self.row, (batch, 1)),
                           {self.desired: np.zeros((batch, 3)), self.accel_ff: np.zeros((batch, 3))})
