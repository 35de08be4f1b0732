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
from numba import njit

from ._params import Column, ParameterLayout
from .omni3 import STATE_NAMES, STATE_UNITS, Omni3Plant
from .omni3_matrices import SQRT3_2
from .omni3_params import REFERENCE_OMNI3, Omni3Params
from .signature import LazyDeriv, deriv_getattr

__all__ = [
    "OMNI3_LUMPED_LAYOUT",
    "LumpedCoefficients",
    "lumped_coefficients",
    "omni3_lumped_rhs",
    "omni3_lumped_deriv",  # noqa: F822  (built on first use: __getattr__ below)
    "Omni3LumpedPlant",
]

#: Columns of :meth:`LumpedCoefficients.vector`, declared once (matrix, validation, the kernel's
#: column constants). The a's are damping coefficients (<= 0), the b's input gains (> 0).
OMNI3_LUMPED_LAYOUT = ParameterLayout("omni3_lumped", [
    Column("a1", "1/s", "a1 of eq. (16), X'' damping", le=0),
    Column("b1", "m/(s^2 V)", "b1 of eq. (16), X'' input gain", gt=0),
    Column("a2", "1/s", "a2 of eq. (16), Y'' damping", le=0),
    Column("b2", "m/(s^2 V)", "b2 of eq. (16), Y'' input gain", gt=0),
    Column("a3", "1/s", "a3 of eq. (16), phi'' damping", le=0),
    Column("b3", "rad/(s^2 V)", "b3 of eq. (16), phi'' input gain", gt=0),
    Column("base_radius", "m", "L = (D_in + D_out) / 2, the wheels' distance from the centre", gt=0),
    Column("wheel_radius", "m", "r, wheel radius", gt=0),
    Column("voltage_limit", "V", "V_max, supply voltage limit", gt=0, finite=False),
])
_A1, _B1 = OMNI3_LUMPED_LAYOUT.index("a1"), OMNI3_LUMPED_LAYOUT.index("b1")
_A2, _B2 = OMNI3_LUMPED_LAYOUT.index("a2"), OMNI3_LUMPED_LAYOUT.index("b2")
_A3, _B3 = OMNI3_LUMPED_LAYOUT.index("a3"), OMNI3_LUMPED_LAYOUT.index("b3")
_ELL = OMNI3_LUMPED_LAYOUT.index("base_radius")
_RADIUS = OMNI3_LUMPED_LAYOUT.index("wheel_radius")
_VMAX = OMNI3_LUMPED_LAYOUT.index("voltage_limit")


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

    def __post_init__(self) -> None:
        OMNI3_LUMPED_LAYOUT.validate(self)

    def vector(self, batch: int) -> np.ndarray:
        """(B, 9): the columns of :data:`OMNI3_LUMPED_LAYOUT`, which :func:`omni3_lumped_rhs` reads."""
        return OMNI3_LUMPED_LAYOUT.matrix(self, batch)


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


@njit(cache=True, inline="always")
def omni3_lumped_rhs(t, x, u, p, out):
    """Seed 000 eq. (16) corrected, wheels numbered as Gamma's rows (module docstring), one run.

    x as in :func:`~wheelsim.models.omni3.omni3_rhs`; p = :meth:`LumpedCoefficients.vector`. The wheel
    angles follow the kinematics r phi_i' = (Gamma V_M)_i at the mean radius L, so encoders work
    on this plant too. The loop compiler inlines it; :func:`omni3_lumped_deriv` wraps it for the engine.
    """
    a1, b1, a2, b2, a3, b3 = p[_A1], p[_B1], p[_A2], p[_B2], p[_A3], p[_B3]
    ell, r, vmax = p[_ELL], p[_RADIUS], p[_VMAX]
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


def _omni3_lumped_deriv(t, x, u, p, out):
    """:func:`omni3_lumped_rhs` as the engine's compiled-function plant derivative."""
    omni3_lumped_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_omni3_lumped_deriv`, built on first use (``omni3_lumped_deriv``, ``Plant.deriv``).
_OMNI3_LUMPED_DERIV = LazyDeriv(_omni3_lumped_deriv)


class Omni3LumpedPlant:
    """Seed 000 eq. (16), the lumped nominal model, as an engine plant (same state and input as
    :class:`Omni3Plant`). Coefficients from :func:`lumped_coefficients` of ``params``.

    A compiled plant (:class:`wheelsim.sim.protocols.CompiledPlant`): the engine integrates
    :func:`omni3_lumped_deriv`, the loop compiler inlines :func:`omni3_lumped_rhs`.
    """

    name = "omni3_lumped"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_size = 3
    deriv = _OMNI3_LUMPED_DERIV
    rhs = staticmethod(omni3_lumped_rhs)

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
        """(B, 9) rows of :data:`OMNI3_LUMPED_LAYOUT`."""
        return self.coefficients.vector(batch)

    def initial_state(self, batch: int) -> np.ndarray:
        return Omni3Plant.initial_state(self, batch)  # same layout


__getattr__ = deriv_getattr(__name__, omni3_lumped_deriv=_OMNI3_LUMPED_DERIV)
