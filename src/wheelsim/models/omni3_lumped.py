"""The lumped world-frame model of seed 000 eq. (16), an alternative nominal model of the omni robot.

Corrected rows (REFERENCES.md): X'' = a1 X' + b1 [...], Y'' = a2 Y' + b2 [2 sin(phi) u1 +
(-sin(phi) + sqrt(3) cos(phi)) u2 + (-sin(phi) - sqrt(3) cos(phi)) u3], phi'' = a3 phi' + b3 (u1 + u2 + u3),
with the seed's wheel numbering translated to Gamma's (see :mod:`wheelsim.models.omni3`). It drops
the rotor-coupling term 1.5 beta0 theta' J q' / (m + 1.5 beta0) of the full model, so it is exact
only without switching, friction and disturbance, at theta' = 0 (docs/omni3_model.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import cfunc

from ._params import as_batch
from .omni3 import STATE_NAMES, STATE_UNITS, Omni3Plant
from .omni3_matrices import SQRT3_2
from .omni3_params import REFERENCE_OMNI3, Omni3Params
from .signature import DERIV_SIGNATURE

__all__ = ["LumpedCoefficients", "lumped_coefficients", "omni3_lumped_deriv", "Omni3LumpedPlant"]


@dataclass(frozen=True)
class LumpedCoefficients:
    """a1, b1, a2, b2, a3, b3 of seed 000 eq. (16), plus the L and r its wheel kinematics use."""

    a1: np.ndarray
    b1: np.ndarray
    a2: np.ndarray
    b2: np.ndarray
    a3: np.ndarray
    b3: np.ndarray
    base_radius: np.ndarray
    wheel_radius: np.ndarray
    voltage_limit: np.ndarray

    def vector(self, batch: int) -> np.ndarray:
        """(B, 9) in the layout :func:`omni3_lumped_deriv` reads."""
        names = ("a1", "b1", "a2", "b2", "a3", "b3", "base_radius", "wheel_radius", "voltage_limit")
        return np.column_stack([as_batch(getattr(self, n), batch, n) for n in names])


def lumped_coefficients(params: Omni3Params) -> LumpedCoefficients:
    """Coefficients of eq. (16) from the full model with every L_i = L = (D_in + D_out)/2.

    With equal radii Gamma^T Gamma = diag(3/2, 3/2, 3 L^2), so M1 and the damping part of C1 are
    diagonal. Rotation: (I_v + 3 L^2 beta0) theta'' = -3 L^2 beta1' theta' + beta2 L sum(u).
    Translation, in the world frame (R commutes with the isotropic 2x2 blocks):
    (m + 1.5 beta0) [X'', Y''] = -1.5 beta1' [X', Y'] + beta2 R sum_i d_i u_i + 1.5 beta0 theta' J [X', Y'];
    eq. (16) drops the last term. beta1' = beta1 + b_w / r^2 (viscous wheel friction included;
    Coulomb friction and disturbances are not part of eq. (16)). The bracket of eq. (16) is twice
    the world x (y) component of sum_i d_i u_i, hence b1 = beta2 / (2 (m + 1.5 beta0)).
    """
    r = np.asarray(params.wheel_radius, dtype=float)
    beta0, beta2 = params.beta0, params.beta2
    beta1 = params.beta1 + np.asarray(params.wheel_viscous_friction) / r**2
    ell = params.base_radius
    m_t = np.asarray(params.mass) + 1.5 * beta0
    i_t = np.asarray(params.yaw_inertia) + 3.0 * ell**2 * beta0
    a = -1.5 * beta1 / m_t
    b = beta2 / (2.0 * m_t)
    return LumpedCoefficients(
        a1=a, b1=b, a2=a, b2=b,
        a3=-3.0 * ell**2 * beta1 / i_t, b3=beta2 * ell / i_t,
        base_radius=ell, wheel_radius=r, voltage_limit=np.asarray(params.motor.voltage_limit, dtype=float),
    )


@cfunc(DERIV_SIGNATURE, cache=True)
def omni3_lumped_deriv(t, x, u, p, out):
    """Seed 000 eq. (16) corrected, wheels numbered as Gamma's rows (module docstring), one run.

    x as in :func:`omni3_deriv`; p = LumpedCoefficients.vector(). The wheel angles follow the
    kinematics r phi_i' = (Gamma V_M)_i at the mean radius L, so encoders work on this plant too.
    """
    a1, b1, a2, b2, a3, b3, ell, r, vmax = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    th, xd, yd, w = x[2], x[3], x[4], x[5]
    c = np.cos(th)
    s = np.sin(th)
    sq3 = 2.0 * SQRT3_2
    u1 = min(max(u[0], -vmax), vmax)
    u2 = min(max(u[1], -vmax), vmax)
    u3 = min(max(u[2], -vmax), vmax)
    out[0] = xd
    out[1] = yd
    out[2] = w
    out[3] = a1 * xd + b1 * (-(c + sq3 * s) * u1 + (-c + sq3 * s) * u2 + 2.0 * c * u3)
    out[4] = a2 * yd + b2 * ((-s + sq3 * c) * u1 + (-s - sq3 * c) * u2 + 2.0 * s * u3)
    out[5] = a3 * w + b3 * (u1 + u2 + u3)
    vx = c * xd + s * yd
    vy = -s * xd + c * yd
    out[6] = (-0.5 * vx + SQRT3_2 * vy + ell * w) / r
    out[7] = (-0.5 * vx - SQRT3_2 * vy + ell * w) / r
    out[8] = (vx + ell * w) / r


class Omni3LumpedPlant:
    """Seed 000 eq. (16), the lumped nominal model, as an engine plant (same state and input as
    :class:`Omni3Plant`). Coefficients from :func:`lumped_coefficients` of ``params``.
    """

    name = "omni3_lumped"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_size = 3
    deriv = omni3_lumped_deriv

    def __init__(
        self,
        params: Omni3Params = REFERENCE_OMNI3,
        initial_pose=(0.0, 0.0, 0.0),
        initial_velocity=(0.0, 0.0, 0.0),
        initial_wheel_angles=(0.0, 0.0, 0.0),
        input_signal: str = "voltage",
    ) -> None:
        self.params = params
        self.coefficients = lumped_coefficients(params)
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.initial_velocity = np.asarray(initial_velocity, dtype=float)
        self.initial_wheel_angles = np.asarray(initial_wheel_angles, dtype=float)
        self.input_signal = input_signal

    def parameter_matrix(self, batch: int) -> np.ndarray:
        return self.coefficients.vector(batch)

    def initial_state(self, batch: int) -> np.ndarray:
        return Omni3Plant.initial_state(self, batch)  # same layout
