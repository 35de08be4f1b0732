"""Kanayama's tracking controller (Kanayama et al. 1990; seed 002 eqs. 8-10, corrected).

Tracking error in the robot frame (seed 002 eq. 8): q_e = R(phi)^T (q_d - q),

    x_e =  cos(phi) (x_d - x) + sin(phi) (y_d - y)
    y_e = -sin(phi) (x_d - x) + cos(phi) (y_d - y)
    phi_e = phi_d - phi   (wrapped to (-pi, pi]).

Its dynamics (Kanayama 1990; REFERENCES.md: seed eq. 9 has two sign/term errors):

    x_e' =  omega y_e - v + v_d cos(phi_e),   y_e' = -omega x_e + v_d sin(phi_e),   phi_e' = omega_d - omega.

Velocity command (seed 002 eq. 10):

    v_c = v_d cos(phi_e) + k1 x_e,     omega_c = omega_d + k2 v_d y_e + k3 v_d sin(phi_e).

Linearised about zero error at constant v_d > 0 and omega_d = 0, the lateral pair obeys
y_e'' + k3 v_d y_e' + k2 v_d^2 y_e = 0: critically damped for k3 = 2 sqrt(k2).
The block also gives the command's time derivative Theta_c' (from the error dynamics above and
the reference's accelerations), which the compensating law of seed 002 eq. (15) feeds forward.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = ["tracking_error", "error_rates", "kanayama_command", "kanayama_kernel", "KanayamaController",
           "reference_trajectory", "REFERENCE_COLUMNS"]

#: Columns of a reference row: pose, velocities and their rates.
REFERENCE_COLUMNS = ("x_d", "y_d", "phi_d", "v_d", "omega_d", "v_d_rate", "omega_d_rate")


@njit(cache=True, inline="always")
def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@njit(cache=True, inline="always")
def tracking_error(x, y, phi, xd, yd, phid):
    """(x_e, y_e, phi_e) of seed 002 eq. (8), phi_e wrapped to (-pi, pi]."""
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = xd - x, yd - y
    return c * dx + s * dy, -s * dx + c * dy, _wrap(phid - phi)


@njit(cache=True, inline="always")
def error_rates(xe, ye, phie, v, omega, vd, omegad):
    """(x_e', y_e', phi_e') by Kanayama's corrected eq. (9) (module docstring)."""
    return omega * ye - v + vd * np.cos(phie), -omega * xe + vd * np.sin(phie), omegad - omega


@njit(cache=True, inline="always")
def kanayama_command(xe, ye, phie, vd, omegad, k1, k2, k3):
    """(v_c, omega_c) of seed 002 eq. (10)."""
    return vd * np.cos(phie) + k1 * xe, omegad + k2 * vd * ye + k3 * vd * np.sin(phie)


@njit(cache=True, inline="always")
def kanayama_kernel(tick, t, state, params, noise, table, plant_state, command, command_rate, error):
    """Kernel of :class:`KanayamaController`: params = [k1, k2, k3], table = the reference row.

    plant_state = [x, y, phi, v, omega]; outputs Theta_c, Theta_c' and q_e.
    """
    k1, k2, k3 = params[0], params[1], params[2]
    xd, yd, phid, vd, wd, vd_rate, wd_rate = table[0], table[1], table[2], table[3], table[4], table[5], table[6]
    xe, ye, phie = tracking_error(plant_state[0], plant_state[1], plant_state[2], xd, yd, phid)
    vc, wc = kanayama_command(xe, ye, phie, vd, wd, k1, k2, k3)
    dxe, dye, dphie = error_rates(xe, ye, phie, plant_state[3], plant_state[4], vd, wd)
    command[0], command[1] = vc, wc
    command_rate[0] = vd_rate * np.cos(phie) - vd * np.sin(phie) * dphie + k1 * dxe
    command_rate[1] = wd_rate + k2 * (vd_rate * ye + vd * dye) + k3 * (vd_rate * np.sin(phie) + vd * np.cos(phie) * dphie)
    error[0], error[1], error[2] = xe, ye, phie


def reference_trajectory(kind: str, times: np.ndarray, size: float, period: float) -> np.ndarray:
    """Rows of :data:`REFERENCE_COLUMNS` at ``times`` for a ``circle`` or a ``figure_eight``.

    circle: (size sin(W t), size (1 - cos(W t))), W = 2 pi / period, from the origin heading +x;
    figure_eight (lemniscate of Gerono): (size sin(W t), (size/2) sin(2 W t)). phi_d = atan2(y', x'),
    v_d = |p'|, omega_d = (x' y'' - y' x'')/v_d^2 and their rates in closed form.
    """
    t = np.asarray(times, dtype=float)
    w = 2 * np.pi / period
    if kind == "circle":
        s, c = np.sin(w * t), np.cos(w * t)
        p = [size * s, size * (1 - c)]
        d1 = [size * w * c, size * w * s]
        d2 = [-size * w**2 * s, size * w**2 * c]
        d3 = [-size * w**3 * c, -size * w**3 * s]
    elif kind == "figure_eight":
        s, c, s2, c2 = np.sin(w * t), np.cos(w * t), np.sin(2 * w * t), np.cos(2 * w * t)
        p = [size * s, 0.5 * size * s2]
        d1 = [size * w * c, size * w * c2]
        d2 = [-size * w**2 * s, -2 * size * w**2 * s2]
        d3 = [-size * w**3 * c, -4 * size * w**3 * c2]
    else:
        raise ValueError(f"reference trajectory: kind must be 'circle' or 'figure_eight'; got {kind!r}")
    xd1, yd1 = d1
    xd2, yd2 = d2
    xd3, yd3 = d3
    v = np.hypot(xd1, yd1)
    v_rate = (xd1 * xd2 + yd1 * yd2) / v
    cross = xd1 * yd2 - yd1 * xd2
    omega = cross / v**2
    omega_rate = (xd1 * yd3 - yd1 * xd3) / v**2 - 2 * cross * v_rate / v**3
    phi = np.arctan2(yd1, xd1)
    return np.stack([p[0], p[1], phi, v, omega, v_rate, omega_rate], axis=-1)


class KanayamaController(KernelBlockMixin):
    """Seed 002 eq. (10) on a circle or figure-eight reference, with the command's rate.

    Parameters
    ----------
    k1, k2, k3
        Gains of x_e, y_e and sin(phi_e); ``k3=None`` gives the critically damped 2 sqrt(k2).
    period
        Sample period [s].
    kind, size, trajectory_period
        The reference (:func:`reference_trajectory`).
    output, name
        Outputs ``<output>`` (Theta_c = [v_c, omega_c]), ``<output>_rate`` and ``<output>_error`` (q_e).

    Reads the plant state's first five components [x, y, phi, v, omega].
    """

    inputs = ("state",)
    kernel = staticmethod(kanayama_kernel)
    table_width = len(REFERENCE_COLUMNS)

    def __init__(self, k1: float, k2: float, k3: float | None, period: float, kind: str = "circle", size: float = 2.0,
                 trajectory_period: float = 25.0, output: str = "velocity_command", name: str = "kanayama") -> None:
        if not (k1 > 0 and k2 > 0):
            raise ValueError(f"Kanayama gains k1, k2 must be positive; got {k1}, {k2}")
        self.k1, self.k2 = float(k1), float(k2)
        self.k3 = 2.0 * np.sqrt(self.k2) if k3 is None else float(k3)
        reference_trajectory(kind, np.zeros(1), size, trajectory_period)  # validates kind
        self.kind, self.size, self.trajectory_period = kind, float(size), float(trajectory_period)
        self.name, self.period, self.latency, self.output = name, float(period), 0.0, output
        self.outputs = {output: SignalSpec((2,), "m/s, rad/s", ("v", "omega")),
                        f"{output}_rate": SignalSpec((2,), "m/s^2, rad/s^2", ("v", "omega")),
                        f"{output}_error": SignalSpec((3,), "m, m, rad", ("x_e", "y_e", "phi_e"))}
        self.input_shapes = {"state": (5,)}

    def reference(self, times: np.ndarray) -> np.ndarray:
        """The reference rows at ``times``."""
        return reference_trajectory(self.kind, times, self.size, self.trajectory_period)

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(self.reference(times))

    def kernel_setup(self, batch: int) -> KernelSetup:
        params = np.tile([self.k1, self.k2, self.k3], (batch, 1))
        outs = {self.output: np.zeros((batch, 2)), f"{self.output}_rate": np.zeros((batch, 2)),
                f"{self.output}_error": np.zeros((batch, 3))}
        return KernelSetup(np.zeros((batch, 0)), params, outs)
