"""Numpy reference face of the Ren & Ma three-wheel omni model (seed 000): geometry and matrices.

Plain, vectorised numpy versions of the matrices that :func:`wheelsim.models.omni3.omni3_rhs`
evaluates inline, for tests, the energy balance, observers and controllers. The equations, as
corrected in REFERENCES.md, are stated in the :mod:`wheelsim.models.omni3` docstring; import
these names from this module. Implemented (seed 000 equation numbers):

* eq. (1): the rotation R(theta), :func:`rotation_matrix`; eqs. (2), (8): V_M = R^T q',
  :func:`body_velocity`;
* eqs. (4)-(6): the kinematic matrix Gamma, :func:`kinematic_matrix` (drive directions
  :data:`DRIVE_DIRECTIONS`), the body-frame M1, C1, B1 of eq. (3), :func:`body_mass_matrix`,
  :func:`body_coriolis_matrix`, :func:`body_input_matrix`, and the wheel speeds
  r phi' = Gamma V_M, :func:`wheel_speeds`;
* eq. (7): the switching contact radius, :func:`contact_radius` and :func:`contact_radii`;
* eqs. (8)-(10), world frame: with V_M = R^T q' and V_M' = R^T q'' + (dR^T/dt) q',

      M q'' + C q' = B u + R^T d - Gamma^T tau_f / r,
      M = M1 R^T,   C = M1 dR^T/dt + C1 R^T,   B = B1,

  :func:`mass_matrix`, :func:`coriolis_matrix`, :func:`input_matrix`. M is not symmetric
  (M R = M1 is, and so is the world inertia R M1 R^T);
* eq. (21): :func:`input_gain` = M^-1 B = R M1^-1 B1, the M_d^-1 B0 that observers and
  controllers use.

:func:`motor_currents` and :func:`kinetic_energy` (T = 1/2 V_M^T M1 V_M) serve the energy balance.
Parameters are :class:`~wheelsim.models.omni3_params.Omni3Params`, whose fields may be per-run (B,)
arrays; every function broadcasts over leading batch axes. This module does not import
:mod:`wheelsim.models.omni3` at run time (omni3 imports it), so there is no import cycle.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .omni3_params import Omni3Params

__all__ = [
    "DRIVE_DIRECTIONS",
    "SQRT3_2",
    "body_coriolis_matrix",
    "body_input_matrix",
    "body_mass_matrix",
    "body_velocity",
    "contact_radii",
    "contact_radius",
    "coriolis_matrix",
    "input_gain",
    "input_matrix",
    "kinematic_matrix",
    "kinetic_energy",
    "mass_matrix",
    "motor_currents",
    "rotation_matrix",
    "wheel_speeds",
]

SQRT3_2 = np.sqrt(3.0) / 2.0

#: Drive direction d_i of each wheel in the body frame: the first two columns of Gamma.
DRIVE_DIRECTIONS = np.array([[-0.5, SQRT3_2], [-0.5, -SQRT3_2], [1.0, 0.0]])
DRIVE_DIRECTIONS.setflags(write=False)


# ---------------------------------------------------------------------------- eq. (7)
_HALF_PI = 0.5 * np.pi
_QUARTER_PI = 0.25 * np.pi
_THREE_EIGHTHS_PI = 0.375 * np.pi


def contact_radius(wheel_angle, inner, outer):
    """L(phi) of seed 000 eq. (7): ``inner`` (D_in) on (pi/8, 3pi/8] + k pi/2, else ``outer`` (D_out).

    Broadcasts over ``wheel_angle``, ``inner`` and ``outer``.
    """
    a = _THREE_EIGHTHS_PI - np.asarray(wheel_angle, dtype=float)
    s = a - _HALF_PI * np.floor(a / _HALF_PI)
    return np.where(s < _QUARTER_PI, inner, outer)


def _batch_shape(params: Omni3Params) -> tuple[int, ...]:
    n = params.batch_size
    return () if n is None else (n,)


def _field(value, lead: tuple[int, ...]) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), lead)


def contact_radii(params: Omni3Params, wheel_angles=None) -> np.ndarray:
    """The three contact radii L_i [m], shape (..., 3).

    ``wheel_angles`` (..., 3) gives eq. (7)'s switched radii when ``params.contact_switching``;
    ``None`` (or switching off) gives the mean radius (D_in + D_out) / 2 for every wheel, the
    nominal value a model-based controller would use.
    """
    inner = np.asarray(params.contact_radius_inner, dtype=float)
    outer = np.asarray(params.contact_radius_outer, dtype=float)
    if wheel_angles is None or not params.contact_switching:
        lead = _batch_shape(params)
        if wheel_angles is not None:
            lead = np.broadcast_shapes(lead, np.shape(wheel_angles)[:-1])
        return np.array(np.broadcast_to(params.base_radius[..., None], lead + (3,)), dtype=float)
    phi = np.asarray(wheel_angles, dtype=float)
    if phi.shape[-1:] != (3,):
        raise ValueError(f"wheel_angles must have shape (..., 3), got {phi.shape}")
    return contact_radius(phi, inner[..., None], outer[..., None]).astype(float)


def kinematic_matrix(radii) -> np.ndarray:
    """Gamma (..., 3, 3) of seed 000 eqs. (4)-(6): rows [d_i, L_i], with r phi_i' = (Gamma V_M)_i."""
    radii = np.asarray(radii, dtype=float)
    gamma = np.empty(radii.shape[:-1] + (3, 3))
    gamma[..., :, :2] = DRIVE_DIRECTIONS
    gamma[..., :, 2] = radii
    return gamma


def rotation_matrix(heading) -> np.ndarray:
    """R(theta) (..., 3, 3), body to world, seed 000 eq. (1)."""
    th = np.asarray(heading, dtype=float)
    c, s = np.cos(th), np.sin(th)
    out = np.zeros(th.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def _rotation_transpose_rate(heading, heading_rate) -> np.ndarray:
    """d R^T / dt = theta' [[-sin, cos, 0], [-cos, -sin, 0], [0, 0, 0]]."""
    th = np.asarray(heading, dtype=float)
    w = np.asarray(heading_rate, dtype=float)
    th, w = np.broadcast_arrays(th, w)
    c, s = np.cos(th), np.sin(th)
    out = np.zeros(th.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = -s * w, c * w, -c * w, -s * w
    return out


def _gram(params: Omni3Params, wheel_angles):
    gamma = kinematic_matrix(contact_radii(params, wheel_angles))
    return gamma, np.swapaxes(gamma, -1, -2) @ gamma


def body_mass_matrix(params: Omni3Params, wheel_angles=None) -> np.ndarray:
    """M1 = diag(m, m, I_v) + beta0 Gamma^T Gamma, (..., 3, 3), seed 000 eq. (4) corrected."""
    _, gram = _gram(params, wheel_angles)
    lead = gram.shape[:-2]
    m1 = _field(params.beta0, lead)[..., None, None] * gram
    mass = _field(params.mass, lead)
    m1[..., 0, 0] += mass
    m1[..., 1, 1] += mass
    m1[..., 2, 2] += _field(params.yaw_inertia, lead)
    return m1


def body_coriolis_matrix(params: Omni3Params, heading_rate, wheel_angles=None) -> np.ndarray:
    """C1 = beta1 Gamma^T Gamma + m theta' [[0, -1, 0], [1, 0, 0], [0, 0, 0]], seed 000 eq. (5) corrected.

    Wheel friction is not in C1 (it enters as a separate generalised force).
    """
    _, gram = _gram(params, wheel_angles)
    lead = np.broadcast_shapes(gram.shape[:-2], np.shape(heading_rate))
    gram = np.broadcast_to(gram, lead + (3, 3))
    c1 = _field(params.beta1, lead)[..., None, None] * gram
    spin = _field(params.mass, lead) * _field(heading_rate, lead)
    c1[..., 0, 1] -= spin
    c1[..., 1, 0] += spin
    return c1


def body_input_matrix(params: Omni3Params, wheel_angles=None) -> np.ndarray:
    """B1 = beta2 Gamma^T, (..., 3, 3), seed 000 eq. (6)."""
    gamma, _ = _gram(params, wheel_angles)
    lead = gamma.shape[:-2]
    return _field(params.beta2, lead)[..., None, None] * np.swapaxes(gamma, -1, -2)


def mass_matrix(params: Omni3Params, heading, wheel_angles=None) -> np.ndarray:
    """World-frame M = M1 R^T (..., 3, 3), seed 000 eq. (10). Not symmetric; M R = M1 is."""
    return body_mass_matrix(params, wheel_angles) @ np.swapaxes(rotation_matrix(heading), -1, -2)


def coriolis_matrix(params: Omni3Params, heading, heading_rate, wheel_angles=None) -> np.ndarray:
    """World-frame C = M1 dR^T/dt + C1 R^T (..., 3, 3), seed 000 eq. (10)."""
    m1 = body_mass_matrix(params, wheel_angles)
    c1 = body_coriolis_matrix(params, heading_rate, wheel_angles)
    rt = np.swapaxes(rotation_matrix(heading), -1, -2)
    return m1 @ _rotation_transpose_rate(heading, heading_rate) + c1 @ rt


def input_matrix(params: Omni3Params, wheel_angles=None) -> np.ndarray:
    """World-frame B = B1 (..., 3, 3), seed 000 eq. (10) (independent of the heading)."""
    return body_input_matrix(params, wheel_angles)


def input_gain(params: Omni3Params, heading, wheel_angles=None) -> np.ndarray:
    """M^-1 B = R M1^-1 B1 (..., 3, 3): world acceleration per volt, the M_d^-1 B0 of seed 000 eq. (21).

    With ``wheel_angles=None`` this is the nominal gain at the mean contact radius.
    """
    m1 = body_mass_matrix(params, wheel_angles)
    b1 = body_input_matrix(params, wheel_angles)
    m1, b1 = np.broadcast_arrays(m1, b1)
    return rotation_matrix(heading) @ np.linalg.solve(m1, b1)


def body_velocity(state) -> np.ndarray:
    """V_M = R^T q' (..., 3) from states (..., 9) (seed 000 eqs. (2), (8))."""
    x = np.asarray(state, dtype=float)
    c, s = np.cos(x[..., 2]), np.sin(x[..., 2])
    return np.stack([c * x[..., 3] + s * x[..., 4], -s * x[..., 3] + c * x[..., 4], x[..., 5]], -1)


def wheel_speeds(params: Omni3Params, state) -> np.ndarray:
    """Wheel speeds phi_i' = (Gamma V_M)_i / r [rad/s], (..., 3), with eq. (7)'s radii at the state."""
    x = np.asarray(state, dtype=float)
    gamma = kinematic_matrix(contact_radii(params, x[..., 6:9]))
    rim = np.einsum("...ij,...j->...i", gamma, body_velocity(x))
    return rim / np.asarray(params.wheel_radius, dtype=float)[..., None]


def motor_currents(params: Omni3Params, state, voltages) -> np.ndarray:
    """Armature currents i = (u - K_e phi') / R_a [A], (..., 3); u clipped to the voltage limit."""
    mot = params.motor
    vmax = np.asarray(mot.voltage_limit, dtype=float)[..., None]
    u = np.clip(np.asarray(voltages, dtype=float), -vmax, vmax)
    w = wheel_speeds(params, state)
    return (u - np.asarray(mot.back_emf_constant)[..., None] * w) / np.asarray(mot.resistance)[..., None]


def kinetic_energy(params: Omni3Params, state) -> np.ndarray:
    """T = 1/2 V_M^T M1 V_M [J] (body, plus rotors through beta0), shape (...)."""
    x = np.asarray(state, dtype=float)
    v = body_velocity(x)
    m1 = body_mass_matrix(params, x[..., 6:9])
    return 0.5 * np.einsum("...i,...ij,...j->...", v, m1, v)
