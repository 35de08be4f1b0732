"""Three-wheel omnidirectional robot with dual-row omni wheels: the Ren & Ma model (seed 000).

Frames and geometry
-------------------
The world (ground) frame is fixed; the body frame sits at the robot's geometric centre, which is
also its centre of mass. The pose is q = [X, Y, theta] (theta the heading), the body velocity
V_M = [v_x, v_y, theta'] and, by seed 000 eqs. (1)-(2),

    q' = R(theta) V_M,      R(theta) = [[cos, -sin, 0], [sin, cos, 0], [0, 0, 1]].

Wheel i sits at the placement angle alpha_i = 30 deg, 150 deg, 270 deg in the body frame and
drives along the tangent d_i = (-sin alpha_i, cos alpha_i), i.e. d_1 = (-1/2, sqrt(3)/2),
d_2 = (-1/2, -sqrt(3)/2), d_3 = (1, 0). Its contact point lies on the wheel axle (the radial line
through alpha_i) at the distance L_i from the centre. The rolling constraint along d_i is
(seed 000 eqs. (4)-(6), REFERENCES.md)

    r phi_i' = (Gamma V_M)_i,     Gamma = [[-1/2,  sqrt(3)/2, L_1],
                                           [-1/2, -sqrt(3)/2, L_2],
                                           [   1,          0, L_3]],

so Gamma's first two columns are the drive directions and its THIRD COLUMN holds the contact
radii L_i: the moment arm of wheel i's traction force about the centre.

Switching contact radius, seed 000 eq. (7). A dual-row omni wheel carries two staggered rows of
rollers. The ground touches the inner row (radius D_in from the robot centre) or the outer row
(D_out) depending on the wheel angle phi_i, with period pi/2:

    L_i = D_in   if  pi/8 + k pi/2 < phi_i <= 3 pi/8 + k pi/2,
    L_i = D_out  if -pi/8 + k pi/2 < phi_i <=   pi/8 + k pi/2,      k integer.

With ``contact_switching=False`` every L_i is the mean (D_in + D_out) / 2.

Motor-driven dynamics (body frame), seed 000 eqs. (3)-(6) as corrected in REFERENCES.md: each
wheel is driven through a gear n by a DC motor with armature resistance R_a, torque constant k_t,
back-EMF constant k_b, rotor inertia I0 and viscous friction b0 (motor shaft; inductance
neglected). With

    beta0 = n^2 I0 / r^2,   beta1 = n^2 (b0 + k_t k_b / R_a) / r^2,   beta2 = n k_t / (r R_a),

    M1 = diag(m, m, I_v) + beta0 Gamma^T Gamma,
    C1 = beta1 Gamma^T Gamma + m theta' [[0, -1, 0], [1, 0, 0], [0, 0, 0]],
    B1 = beta2 Gamma^T,

    M1 V_M' + C1 V_M = B1 u + Q_f + Q_d,                                            (eq. 3)

where u holds the three motor voltages (clipped to the motor's voltage limit). Written out,
Gamma^T Gamma has the entries 3/2, 3/2, L_1^2 + L_2^2 + L_3^2 on the diagonal,
-(L_1 + L_2 - 2 L_3)/2 at (1, 3) and (sqrt(3)/2)(L_1 - L_2) at (2, 3): eq. (4)'s
"(sqrt(3)/2) beta0 + (L_1 - L_2)" is the product (sqrt(3)/2) beta0 (L_1 - L_2), and likewise in
eq. (5). Two generalised forces extend the paper's model (both zero by default):

* wheel friction at each wheel shaft, tau_f,i = b_w phi_i' + tau_c tanh(phi_i' / eps), which
  enters as Q_f = -Gamma^T tau_f / r. Coulomb friction tau_c sign(phi_i') is smoothed with
  tanh(phi_i'/eps) so the right-hand side stays Lipschitz (``coulomb_smoothing`` = eps, default
  0.01 rad/s). The smoothed law has slope tau_c / eps near rest, a mode of rate about
  tau_c / (eps J_wheel) (J_wheel the inertia seen at one wheel); RK4 is stable for
  dt < 2.8 eps J_wheel / tau_c, about 3.5 ms for :data:`~wheelsim.models.omni3_params.REFERENCE_OMNI3_WITH_FRICTION`, whose
  yaw mode is the stiffest;
* an external disturbance d(t) = [F_X, F_Y, tau_z] given in the WORLD frame and applied at the
  centre, Q_d = R^T d (see :class:`~wheelsim.models.omni3_params.Omni3Disturbance`).

World frame, seed 000 eqs. (8)-(10): M q'' + C q' = B u + R^T d - Gamma^T tau_f / r, with M, C,
B stated in :mod:`wheelsim.models.omni3_matrices`, the numpy reference face of these matrices.
The derivative kernel solves the same equation for q''.

State and parameters
--------------------
State [X, Y, theta, X', Y', theta', phi_1, phi_2, phi_3]: world pose and its rate, then the three
wheel angles (which drive eq. (7) and are what the encoders read). The motor is a
:class:`~wheelsim.models.motor.DCMotorParams` whose constants are referred to the wheel shaft
(K_t = n k_t, K_e = n k_b, B = n^2 b0, J = n^2 I0), so beta0 = J / r^2,
beta1 = (B + K_t K_e / R_a) / r^2 and beta2 = K_t / (r R_a), identical to the motor-shaft forms
above. All three wheels share one motor type; its fields, and the robot's, may be per-run (B,)
arrays (parametric uncertainty in a Monte Carlo batch).

Lumped model, seed 000 eq. (16) as corrected in REFERENCES.md, in THIS module's wheel numbering
(the seed numbers the wheels as its eq. (13) does, where wheel 1 drives along the body x axis: its
(u_1, u_2, u_3) are our (u_3, u_1, u_2)):

    X''     = a1 X' + b1 [-(cos + sqrt3 sin) u_1 + (-cos + sqrt3 sin) u_2 + 2 cos u_3]
    Y''     = a2 Y' + b2 [(-sin + sqrt3 cos) u_1 + (-sin - sqrt3 cos) u_2 + 2 sin u_3]
    theta'' = a3 theta' + b3 (u_1 + u_2 + u_3)

with (derived from the model above with L_i = L, see :func:`wheelsim.models.omni3_lumped.lumped_coefficients`)
a1 = a2 = -(3/2) beta1' / (m + (3/2) beta0), b1 = b2 = beta2 / (2 (m + (3/2) beta0)),
a3 = -3 L^2 beta1' / (I_v + 3 L^2 beta0), b3 = beta2 L / (I_v + 3 L^2 beta0), where
beta1' = beta1 + b_w / r^2 also holds the viscous wheel friction. The rotation row is exact for
equal contact radii; the translation rows drop the term (3/2) beta0 theta' J [X', Y'] / (m + (3/2)
beta0) (J the 90 deg rotation) that the rotors' inertia couples in when the body turns. So
eq. (16) equals the full model for equal contact radii (no switching), no Coulomb friction, no
disturbance and theta' = 0, and stays close while |theta'| << beta1 / beta0.

Code: this module holds the compiled kernel (:func:`omni3_rhs`, its cfunc :func:`omni3_deriv`)
and the engine plant :class:`Omni3Plant` (plus the pulse-disturbance variant
:class:`Omni3EventPlant`); the parameters, their layouts and the reference robot
(:class:`~wheelsim.models.omni3_params.Omni3Params`, ``REFERENCE_OMNI3``, ...) live in
:mod:`wheelsim.models.omni3_params`, the plain-numpy matrices (``mass_matrix``, ``input_gain``,
...) in :mod:`wheelsim.models.omni3_matrices`: import each name from the module that defines it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .omni3_matrices import (
    _HALF_PI,
    _QUARTER_PI,
    _THREE_EIGHTHS_PI,
    SQRT3_2,
)
from .omni3_params import (
    DISTURBANCE_COLUMNS,
    NO_DISTURBANCE,
    OMNI3_DISTURBANCE_LAYOUT,
    OMNI3_PLANT_LAYOUT,
    REFERENCE_OMNI3,
    Omni3Disturbance,
    Omni3Params,
)
from .signature import LazyDeriv, deriv_getattr

__all__ = [
    "Omni3Plant",
    "WHEEL_PLACEMENT_ANGLES",
    "STATE_NAMES",
    "STATE_UNITS",
    "omni3_deriv",  # noqa: F822  (built on first use: __getattr__ below)
    "omni3_plant_rhs",
    "omni3_rhs",
    "MAX_EVENTS",
    "DisturbanceEvent",
    "omni3_event_rhs",
    "omni3_event_deriv",  # noqa: F822  (built on first use: __getattr__ below)
    "Omni3EventPlant",
]

#: Angle of each wheel's centre in the body frame [rad]: 30, 150 and 270 deg.
WHEEL_PLACEMENT_ANGLES = (np.pi / 6.0, 5.0 * np.pi / 6.0, 3.0 * np.pi / 2.0)

STATE_NAMES = ("x", "y", "theta", "x_dot", "y_dot", "theta_dot", "phi_1", "phi_2", "phi_3")
STATE_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s", "rad", "rad", "rad")

# ---------------------------------------------------------------------------- columns
# The kernel's column indices, read from OMNI3_PLANT_LAYOUT (robot, then disturbance). Module-level
# ints: numba freezes them at compile time, so p[_MASS] compiles to the same code as p[0].
_MASS = OMNI3_PLANT_LAYOUT.index("mass")
_YAW_INERTIA = OMNI3_PLANT_LAYOUT.index("yaw_inertia")
_WHEEL_RADIUS = OMNI3_PLANT_LAYOUT.index("wheel_radius")
_D_IN = OMNI3_PLANT_LAYOUT.index("contact_radius_inner")
_D_OUT = OMNI3_PLANT_LAYOUT.index("contact_radius_outer")
_SWITCHING = OMNI3_PLANT_LAYOUT.index("contact_switching")
_RESISTANCE = OMNI3_PLANT_LAYOUT.index("motor.resistance")
_TORQUE_CONSTANT = OMNI3_PLANT_LAYOUT.index("motor.torque_constant")
_BACK_EMF_CONSTANT = OMNI3_PLANT_LAYOUT.index("motor.back_emf_constant")
_MOTOR_VISCOUS = OMNI3_PLANT_LAYOUT.index("motor.viscous_friction")
_ROTOR_INERTIA = OMNI3_PLANT_LAYOUT.index("motor.inertia")
_VOLTAGE_LIMIT = OMNI3_PLANT_LAYOUT.index("motor.voltage_limit")
_WHEEL_VISCOUS = OMNI3_PLANT_LAYOUT.index("wheel_viscous_friction")
_WHEEL_COULOMB = OMNI3_PLANT_LAYOUT.index("wheel_coulomb_friction")
_COULOMB_SMOOTHING = OMNI3_PLANT_LAYOUT.index("coulomb_smoothing")
_CONST_X = OMNI3_PLANT_LAYOUT.index("constant[0]")
_CONST_Y = OMNI3_PLANT_LAYOUT.index("constant[1]")
_CONST_Z = OMNI3_PLANT_LAYOUT.index("constant[2]")
_STEP_X = OMNI3_PLANT_LAYOUT.index("step[0]")
_STEP_Y = OMNI3_PLANT_LAYOUT.index("step[1]")
_STEP_Z = OMNI3_PLANT_LAYOUT.index("step[2]")
_STEP_TIME = OMNI3_PLANT_LAYOUT.index("step_time")
_SINE_AMP_X = OMNI3_PLANT_LAYOUT.index("sine_amplitude[0]")
_SINE_AMP_Y = OMNI3_PLANT_LAYOUT.index("sine_amplitude[1]")
_SINE_AMP_Z = OMNI3_PLANT_LAYOUT.index("sine_amplitude[2]")
_SINE_FREQ_X = OMNI3_PLANT_LAYOUT.index("sine_frequency[0]")
_SINE_FREQ_Y = OMNI3_PLANT_LAYOUT.index("sine_frequency[1]")
_SINE_FREQ_Z = OMNI3_PLANT_LAYOUT.index("sine_frequency[2]")
_SINE_PHASE_X = OMNI3_PLANT_LAYOUT.index("sine_phase[0]")
_SINE_PHASE_Y = OMNI3_PLANT_LAYOUT.index("sine_phase[1]")
_SINE_PHASE_Z = OMNI3_PLANT_LAYOUT.index("sine_phase[2]")


# ---------------------------------------------------------------------------- eq. (7)
# The kernel's scalar form; the numpy contact_radius / contact_radii live in omni3_matrices.
@njit(cache=True)
def _contact_radius_scalar(wheel_angle, inner, outer):
    """Seed 000 eq. (7) for one wheel: with s = (3 pi/8 - phi) mod pi/2 in [0, pi/2),
    phi lies in (pi/8 + k pi/2, 3 pi/8 + k pi/2] exactly when s < pi/4."""
    a = _THREE_EIGHTHS_PI - wheel_angle
    s = a - _HALF_PI * np.floor(a / _HALF_PI)
    if s < _QUARTER_PI:
        return inner
    return outer


# ---------------------------------------------------------------------------- kernel
@njit(cache=True, inline="always")
def omni3_rhs(t, x, u, p, const_x, const_y, const_z, out):
    """Right-hand side of the full model (module docstring), one run, as a plain compiled function.

    x = [X, Y, theta, X', Y', theta', phi_1, phi_2, phi_3], u = three motor voltages,
    p = [Omni3Params.vector() | Omni3Disturbance.vector()] (31 columns of OMNI3_PLANT_LAYOUT, read
    through the module's column constants; more are ignored).
    (const_x, const_y, const_z) is the constant part of the world-frame disturbance d, which
    :func:`omni3_deriv` reads from p[15:18]; a caller that adds its own forces (seed 000's pulses)
    passes its sum instead. Solves M1 z = B1 u - C1 V - M1 (dR^T/dt) q' + Q_f + R^T d for
    z = R^T q'' (seed 000 eq. (10)). Compiled loops call it directly (no function pointer), so
    numba can inline it; :func:`omni3_deriv` is the engine's cfunc around it.
    """
    mass, inertia, r = p[_MASS], p[_YAW_INERTIA], p[_WHEEL_RADIUS]
    d_in, d_out, switching = p[_D_IN], p[_D_OUT], p[_SWITCHING]
    res, kt, ke = p[_RESISTANCE], p[_TORQUE_CONSTANT], p[_BACK_EMF_CONSTANT]
    visc, rotor, vmax = p[_MOTOR_VISCOUS], p[_ROTOR_INERTIA], p[_VOLTAGE_LIMIT]
    bw, tc, eps = p[_WHEEL_VISCOUS], p[_WHEEL_COULOMB], p[_COULOMB_SMOOTHING]
    th, xd, yd, w = x[2], x[3], x[4], x[5]
    c = np.cos(th)
    s = np.sin(th)
    vx = c * xd + s * yd  # V_M = R^T q'
    vy = -s * xd + c * yd
    if switching > 0.5:  # eq. (7)
        l1 = _contact_radius_scalar(x[6], d_in, d_out)
        l2 = _contact_radius_scalar(x[7], d_in, d_out)
        l3 = _contact_radius_scalar(x[8], d_in, d_out)
    else:
        l1 = 0.5 * (d_in + d_out)
        l2 = l1
        l3 = l1
    beta0 = rotor / (r * r)
    beta1 = (visc + kt * ke / res) / (r * r)
    beta2 = kt / (r * res)
    # Gamma^T Gamma entries (eqs. 4-5 corrected)
    g13 = -0.5 * (l1 + l2 - 2.0 * l3)
    g23 = SQRT3_2 * (l1 - l2)
    g33 = l1 * l1 + l2 * l2 + l3 * l3
    m11 = 1.5 * beta0 + mass
    m22 = m11
    m13 = beta0 * g13
    m23 = beta0 * g23
    m33 = beta0 * g33 + inertia
    # wheel speeds (Gamma V_M / r) and wheel friction
    w1 = (-0.5 * vx + SQRT3_2 * vy + l1 * w) / r
    w2 = (-0.5 * vx - SQRT3_2 * vy + l2 * w) / r
    w3 = (vx + l3 * w) / r
    # (a term whose coefficient is zero is skipped, not evaluated: it saves the tanh and sin calls,
    # a third of the kernel's cost, and adds exactly 0 otherwise)
    if tc != 0.0:
        f1 = (bw * w1 + tc * np.tanh(w1 / eps)) / r
        f2 = (bw * w2 + tc * np.tanh(w2 / eps)) / r
        f3 = (bw * w3 + tc * np.tanh(w3 / eps)) / r
    else:
        f1 = bw * w1 / r
        f2 = bw * w2 / r
        f3 = bw * w3 / r
    # disturbance, world frame
    on = 1.0 if t >= p[_STEP_TIME] else 0.0
    two_pi_t = 2.0 * np.pi * t
    dx = const_x + on * p[_STEP_X]
    dy = const_y + on * p[_STEP_Y]
    dz = const_z + on * p[_STEP_Z]
    if p[_SINE_AMP_X] != 0.0:
        dx += p[_SINE_AMP_X] * np.sin(two_pi_t * p[_SINE_FREQ_X] + p[_SINE_PHASE_X])
    if p[_SINE_AMP_Y] != 0.0:
        dy += p[_SINE_AMP_Y] * np.sin(two_pi_t * p[_SINE_FREQ_Y] + p[_SINE_PHASE_Y])
    if p[_SINE_AMP_Z] != 0.0:
        dz += p[_SINE_AMP_Z] * np.sin(two_pi_t * p[_SINE_FREQ_Z] + p[_SINE_PHASE_Z])
    u1 = min(max(u[0], -vmax), vmax)
    u2 = min(max(u[1], -vmax), vmax)
    u3 = min(max(u[2], -vmax), vmax)
    # B1 u (eq. 6) + Q_f + R^T d
    r1 = beta2 * (-0.5 * u1 - 0.5 * u2 + u3) - (-0.5 * f1 - 0.5 * f2 + f3) + (c * dx + s * dy)
    r2 = beta2 * SQRT3_2 * (u1 - u2) - SQRT3_2 * (f1 - f2) + (-s * dx + c * dy)
    r3 = beta2 * (l1 * u1 + l2 * u2 + l3 * u3) - (l1 * f1 + l2 * f2 + l3 * f3) + dz
    # - C1 V (eq. 5 corrected)
    spin = mass * w
    r1 -= 1.5 * beta1 * vx - spin * vy + beta1 * g13 * w
    r2 -= spin * vx + 1.5 * beta1 * vy + beta1 * g23 * w
    r3 -= beta1 * (g13 * vx + g23 * vy + g33 * w)
    # - M1 (dR^T/dt) q', with (dR^T/dt) q' = theta' (v_y, -v_x, 0)
    r1 -= m11 * w * vy
    r2 += m22 * w * vx
    r3 -= w * (m13 * vy - m23 * vx)
    # z = M1^-1 rhs, M1 symmetric with m12 = 0 (adjugate / determinant)
    a11 = m22 * m33 - m23 * m23
    a12 = m13 * m23
    a13 = -m22 * m13
    a22 = m11 * m33 - m13 * m13
    a23 = -m11 * m23
    a33 = m11 * m22
    det = m11 * a11 + m13 * a13
    z1 = (a11 * r1 + a12 * r2 + a13 * r3) / det
    z2 = (a12 * r1 + a22 * r2 + a23 * r3) / det
    z3 = (a13 * r1 + a23 * r2 + a33 * r3) / det
    out[0] = xd
    out[1] = yd
    out[2] = w
    out[3] = c * z1 - s * z2  # q'' = R z
    out[4] = s * z1 + c * z2
    out[5] = z3
    out[6] = w1
    out[7] = w2
    out[8] = w3


@njit(cache=True, inline="always")
def omni3_plant_rhs(t, x, u, p, out):
    """The plant's right-hand side: :func:`omni3_rhs` with the layout's constant disturbance (p[15:18])."""
    omni3_rhs(t, x, u, p, p[_CONST_X], p[_CONST_Y], p[_CONST_Z], out)


def _omni3_deriv(t, x, u, p, out):
    """The engine's kernel (DERIV_SIGNATURE) around :func:`omni3_plant_rhs`."""
    omni3_plant_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_omni3_deriv`, built on first use (``omni3_deriv``, ``Plant.deriv``).
_OMNI3_DERIV = LazyDeriv(_omni3_deriv)


class Omni3Plant:
    """The full Ren & Ma model as an engine plant; input: the three motor voltages [V].

    Parameters
    ----------
    params
        Robot parameters (fields may be per-run arrays).
    disturbance
        External world-frame force/torque; default none.
    initial_pose
        (X, Y, theta) at t = 0 [m, m, rad], (3,) or (B, 3).
    initial_velocity
        (X', Y', theta') at t = 0, world frame [m/s, m/s, rad/s], (3,) or (B, 3).
    initial_wheel_angles
        (phi_1, phi_2, phi_3) at t = 0 [rad], (3,) or (B, 3); they set eq. (7)'s starting rows.
    input_signal
        Bus signal holding the three voltages.
    """

    name = "omni3"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_size = 3
    deriv = _OMNI3_DERIV
    rhs = omni3_plant_rhs

    def __init__(
        self,
        params: Omni3Params = REFERENCE_OMNI3,
        disturbance: Omni3Disturbance | None = None,
        initial_pose=(0.0, 0.0, 0.0),
        initial_velocity=(0.0, 0.0, 0.0),
        initial_wheel_angles=(0.0, 0.0, 0.0),
        input_signal: str = "voltage",
    ) -> None:
        self.params = params
        self.disturbance = NO_DISTURBANCE if disturbance is None else disturbance
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.initial_velocity = np.asarray(initial_velocity, dtype=float)
        self.initial_wheel_angles = np.asarray(initial_wheel_angles, dtype=float)
        self.input_signal = input_signal

    def parameter_matrix(self, batch: int) -> np.ndarray:
        return np.hstack([self.params.vector(batch), self.disturbance.vector(batch)])

    def initial_state(self, batch: int) -> np.ndarray:
        x0 = np.zeros((batch, 9))
        x0[:, 0:3] = np.broadcast_to(self.initial_pose, (batch, 3))
        x0[:, 3:6] = np.broadcast_to(self.initial_velocity, (batch, 3))
        x0[:, 6:9] = np.broadcast_to(self.initial_wheel_angles, (batch, 3))
        return x0


# ---------------------------------------------------------------------------------------- events
#: Most force/torque events one run may carry (columns reserved in the parameter matrix).
MAX_EVENTS = 16
_EVENT_BASE = OMNI3_PLANT_LAYOUT.size  # 31: the Omni3Plant parameter columns come first
_EVENT_CONST = _CONST_X  # 15: first column of Omni3Disturbance.constant in that layout


@dataclass(frozen=True)
class DisturbanceEvent:
    """A force/torque pulse on the robot, world frame, at its centre: on for start <= t < start + duration.

    Parameters
    ----------
    start, duration
        [s]; duration > 0.
    force
        (F_X, F_Y) [N] while on.
    torque
        tau_z [N m] while on.
    """

    start: float
    duration: float
    force: tuple[float, float] = (0.0, 0.0)
    torque: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.start) and self.start >= 0):
            raise ValueError("event start must be finite and >= 0")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError("event duration must be positive")
        if len(self.force) != 2 or not np.all(np.isfinite(self.force)) or not np.isfinite(self.torque):
            raise ValueError("event force must be (F_X, F_Y) and torque a finite number")
        object.__setattr__(self, "force", (float(self.force[0]), float(self.force[1])))

    @property
    def end(self) -> float:
        return self.start + self.duration

    def active(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return (t >= self.start) & (t < self.end)

    def value(self, t) -> np.ndarray:
        """[F_X, F_Y, tau_z] at t, shape ``t.shape + (3,)``."""
        on = self.active(t).astype(float)[..., None]
        return on * np.array([self.force[0], self.force[1], self.torque])


@njit(cache=True, inline="always")
def omni3_event_rhs(t, x, u, p, out):
    """:func:`~wheelsim.models.omni3.omni3_rhs` with force/torque pulses added to its constant disturbance.

    p = [omni3 layout (31) | constant d (3) | number of events | (start, duration, F_X, F_Y, tau_z) x MAX_EVENTS].
    The pulses on at t are summed onto the constant d of columns 31-33 and handed to the unchanged
    omni3 model (its own constant columns 15-17 are not read). Compiled loops call it directly.
    """
    dx = p[_EVENT_BASE]
    dy = p[_EVENT_BASE + 1]
    dz = p[_EVENT_BASE + 2]
    n = int(p[_EVENT_BASE + 3])
    for j in range(n):
        k = _EVENT_BASE + 4 + 5 * j
        if t >= p[k] and t < p[k] + p[k + 1]:
            dx += p[k + 2]
            dy += p[k + 3]
            dz += p[k + 4]
    omni3_rhs(t, x, u, p, dx, dy, dz, out)


def _omni3_event_deriv(t, x, u, p, out):
    """The engine's kernel (DERIV_SIGNATURE) for :func:`omni3_event_rhs`; disk-cached like omni3's."""
    omni3_event_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_omni3_event_deriv`, built on first use (``omni3_event_deriv``, ``Plant.deriv``).
_OMNI3_EVENT_DERIV = LazyDeriv(_omni3_event_deriv)


class Omni3EventPlant(Omni3Plant):
    """:class:`~wheelsim.models.omni3.Omni3Plant` plus force/torque pulses (:class:`DisturbanceEvent`).

    Without events it computes the plain plant's numbers bit for bit.
    """

    name = "omni3_events"

    def __init__(self, params: Omni3Params = REFERENCE_OMNI3, disturbance: Omni3Disturbance | None = None,
                 events: Sequence[DisturbanceEvent] = (), **kwargs) -> None:
        super().__init__(params, disturbance, **kwargs)
        self.events = tuple(events)
        if len(self.events) > MAX_EVENTS:
            raise ValueError(f"at most {MAX_EVENTS} disturbance events, got {len(self.events)}")

    # With no events the event kernel computes exactly the plain model (the constant disturbance
    # is copied, no pulse is added: tests/test_seed000_loop.py), so the plant always uses it and a
    # case with pulses and one without share one fused loop.
    deriv = _OMNI3_EVENT_DERIV
    rhs = omni3_event_rhs

    def parameter_matrix(self, batch: int) -> np.ndarray:
        """The :func:`omni3_event_rhs` layout (:meth:`event_parameter_matrix`)."""
        return self.event_parameter_matrix(batch)

    def event_parameter_matrix(self, batch: int) -> np.ndarray:
        """(B, 31 + 4 + 5 MAX_EVENTS) in the :func:`omni3_event_rhs` layout, even with no events."""
        base = super().parameter_matrix(batch)
        extra = np.zeros((batch, 4 + 5 * MAX_EVENTS))
        extra[:, 0:3] = base[:, _EVENT_CONST:_EVENT_CONST + 3]
        extra[:, 3] = len(self.events)
        for j, ev in enumerate(self.events):
            extra[:, 4 + 5 * j:9 + 5 * j] = [ev.start, ev.duration, ev.force[0], ev.force[1], ev.torque]
        return np.ascontiguousarray(np.hstack([base, extra]))

    def external_force(self, time, batch: int) -> np.ndarray:
        """d(t) = Omni3Disturbance + events, (B, T, 3) [N, N, N m], world frame."""
        t = np.asarray(time, dtype=float)
        v = self.disturbance.vector(batch)
        c, st, a, f, ph = (v[:, None, DISTURBANCE_COLUMNS[n]] for n in ("constant", "step", "sine_amplitude", "sine_frequency", "sine_phase"))
        step_time = OMNI3_DISTURBANCE_LAYOUT.index("step_time")
        on = (t[None, :] >= v[:, step_time:step_time + 1]).astype(float)[..., None]
        d = c + on * st + a * np.sin(2.0 * np.pi * f * t[None, :, None] + ph)
        for ev in self.events:
            d = d + ev.value(t)[None]
        return d

    def events_active(self, time) -> np.ndarray:
        """(T,) bool: some event is on at t."""
        t = np.asarray(time, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        for ev in self.events:
            out |= ev.active(t)
        return out


__getattr__ = deriv_getattr(__name__, omni3_deriv=_OMNI3_DERIV, omni3_event_deriv=_OMNI3_EVENT_DERIV)
