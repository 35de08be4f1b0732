"""The ER-Force four-wheel SSL robot as a compiled plant (seed 004, sec. 3.1, eqs. 11-12 and 15-16).

Geometry, numbering and parameters: :mod:`wheelsim.models.ssl4_params`. The plant's state is

    [X, Y, phi, X', Y', phi', i_1, i_2, i_3, i_4, theta_1, theta_2, theta_3, theta_4]

(global pose and its rate, the four motor currents, the four wheel angles); its input is the four
motor voltages U_i, clipped to +-U_max.

Equations, for one run. With the robot-frame velocity v_R = T(phi) [X', Y', phi'] (eqs. 15-16),
the wheel surface speeds s = G v_R and the motor speeds n_i = R_G s_i / r_w,

    L di_i/dt = U_i - R_A i_i - k_EMF n_i                         (armature, per motor)
    tau_i     = k_M i_i - b n_i                                    (motor-shaft torque)
    M_eff v_R' = F_c tau / r_w - diag(m, m, 0) omega [-v_y, v_x, 0]  (eqs. 11-12 + rotor inertia)
    theta_i'  = s_i / r_w

with M_eff = diag(m, m, I) + beta0 G^T G (the rotors' inertia reflected to the wheels, which
dominates: about 4.2 kg against the 1.5 kg body for y) and F_c = R_G G^T (eq. 12). The Coriolis
term is the body's: in the rotating robot frame m (v_R' + omega x v_R) is the force. Global
accelerations follow from d/dt (T^T v_R) = T^T (v_R' + omega [-v_y, v_x, 0]). Traction is ideal
(no wheel slip): this model cannot say when a step is limited by the floor's grip.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .signature import LazyDeriv, deriv_getattr
from .ssl4_params import ERFORCE_ROBOT, SSL4_LAYOUT, SSL4Params

__all__ = ["STATE_NAMES", "STATE_UNITS", "SSL4Plant", "ssl4_rhs", "ssl4_deriv", "ssl4_body_acceleration_run"]  # noqa: F822  (ssl4_deriv: built on first use, __getattr__ below)

STATE_NAMES = ("x", "y", "phi", "x_dot", "y_dot", "phi_dot", "i_1", "i_2", "i_3", "i_4",
               "theta_1", "theta_2", "theta_3", "theta_4")
STATE_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s", "A", "A", "A", "A", "rad", "rad", "rad", "rad")

_MASS = SSL4_LAYOUT.index("mass")
_INERTIA = SSL4_LAYOUT.index("yaw_inertia")
_LEVER = SSL4_LAYOUT.index("lever_arm")
_WHEEL_R = SSL4_LAYOUT.index("wheel_radius")
_GEAR = SSL4_LAYOUT.index("gear_ratio")
_RES = SSL4_LAYOUT.index("motor.resistance")
_IND = SSL4_LAYOUT.index("motor.inductance")
_KM = SSL4_LAYOUT.index("motor.torque_constant")
_KE = SSL4_LAYOUT.index("motor.back_emf_constant")
_JROT = SSL4_LAYOUT.index("motor.rotor_inertia")
_VISC = SSL4_LAYOUT.index("motor.viscous_friction")
_UMAX = SSL4_LAYOUT.index("motor.voltage_limit")
_SIN0 = SSL4_LAYOUT.index("wheel_sin[0]")
_COS0 = SSL4_LAYOUT.index("wheel_cos[0]")


@njit(cache=True, inline="always")
def ssl4_body_acceleration_run(vx, vy, w, i1, i2, i3, i4, p, acc):
    """Robot-frame acceleration v_R' = M_eff^-1 (F_c tau / r_w - m omega [-v_y, v_x, 0]) into acc (3,).

    (vx, vy, w) the robot-frame velocity, i_k the motor currents, p the :data:`SSL4_LAYOUT` row.
    Solved with the adjugate of the symmetric 3 x 3 M_eff. Depends on the state only (not on the
    voltages: the inductance sits between), so an accelerometer can read it.
    """
    mass, inertia, lever, rw, gear = p[_MASS], p[_INERTIA], p[_LEVER], p[_WHEEL_R], p[_GEAR]
    km, visc = p[_KM], p[_VISC]
    beta0 = p[_JROT] * gear * gear / (rw * rw)
    gx = 0.0
    gy = 0.0
    gw = 0.0
    gxx = 0.0
    gxy = 0.0
    gyy = 0.0
    gxw = 0.0
    gyw = 0.0
    for k in range(4):
        sx = -p[_SIN0 + k]
        sy = p[_COS0 + k]
        cur = i1 if k == 0 else (i2 if k == 1 else (i3 if k == 2 else i4))
        motor_speed = gear * (sx * vx + sy * vy + lever * w) / rw
        f = gear * (km * cur - visc * motor_speed) / rw  # R_G tau_i / r_w
        gx += sx * f
        gy += sy * f
        gw += lever * f
        gxx += sx * sx
        gxy += sx * sy
        gyy += sy * sy
        gxw += sx * lever
        gyw += sy * lever
    m11 = mass + beta0 * gxx
    m12 = beta0 * gxy
    m13 = beta0 * gxw
    m22 = mass + beta0 * gyy
    m23 = beta0 * gyw
    m33 = inertia + beta0 * 4.0 * lever * lever
    r1 = gx + mass * w * vy
    r2 = gy - mass * w * vx
    r3 = gw
    a11 = m22 * m33 - m23 * m23
    a12 = m13 * m23 - m12 * m33
    a13 = m12 * m23 - m13 * m22
    a22 = m11 * m33 - m13 * m13
    a23 = m12 * m13 - m11 * m23
    a33 = m11 * m22 - m12 * m12
    det = m11 * a11 + m12 * a12 + m13 * a13
    acc[0] = (a11 * r1 + a12 * r2 + a13 * r3) / det
    acc[1] = (a12 * r1 + a22 * r2 + a23 * r3) / det
    acc[2] = (a13 * r1 + a23 * r2 + a33 * r3) / det


@njit(cache=True, inline="always")
def ssl4_rhs(t, x, u, p, out):
    """Right-hand side of the module docstring's model for one run (x (14,), u (4,), p (22,) in SSL4_LAYOUT)."""
    phi, xd, yd, w = x[2], x[3], x[4], x[5]
    c = np.cos(phi)
    s = np.sin(phi)
    vx = c * xd + s * yd  # eq. (15)-(16): v_R = T(phi) v_G
    vy = -s * xd + c * yd
    lever, rw, gear = p[_LEVER], p[_WHEEL_R], p[_GEAR]
    res, ind, ke, umax = p[_RES], p[_IND], p[_KE], p[_UMAX]
    for k in range(4):
        surface = -p[_SIN0 + k] * vx + p[_COS0 + k] * vy + lever * w
        volt = min(max(u[k], -umax), umax)
        out[6 + k] = (volt - res * x[6 + k] - ke * gear * surface / rw) / ind
        out[10 + k] = surface / rw
    # the body's acceleration goes in out[3:6] first (robot frame), then is rotated in place
    ssl4_body_acceleration_run(vx, vy, w, x[6], x[7], x[8], x[9], p, out[3:6])
    ax = out[3] - w * vy  # v_R' + omega x v_R, robot frame
    ay = out[4] + w * vx
    out[0] = xd
    out[1] = yd
    out[2] = w
    out[3] = c * ax - s * ay  # T^T(phi)
    out[4] = s * ax + c * ay


def _ssl4_deriv(t, x, u, p, out):
    """The engine's kernel (DERIV_SIGNATURE) around :func:`ssl4_rhs`."""
    ssl4_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_ssl4_deriv`, built on first use (``ssl4_deriv``, ``Plant.deriv``).
_SSL4_DERIV = LazyDeriv(_ssl4_deriv)


class SSL4Plant:
    """The four-wheel SSL robot as an engine plant (a CompiledPlant); input: the four motor voltages [V].

    Parameters
    ----------
    params
        Robot parameters (fields may be per-run arrays).
    initial_pose
        (X, Y, phi) at t = 0 [m, m, rad], (3,) or (B, 3); the robot starts at rest, currents zero.
    initial_velocity
        (X', Y', phi') at t = 0, global frame, (3,) or (B, 3).
    input_signal
        Bus signal holding the four voltages.
    """

    name = "ssl4"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_size = 4
    deriv = _SSL4_DERIV
    rhs = ssl4_rhs

    def __init__(self, params: SSL4Params = ERFORCE_ROBOT, initial_pose=(0.0, 0.0, 0.0),
                 initial_velocity=(0.0, 0.0, 0.0), input_signal: str = "voltage") -> None:
        self.params = params
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.initial_velocity = np.asarray(initial_velocity, dtype=float)
        self.input_signal = input_signal

    def parameter_matrix(self, batch: int) -> np.ndarray:
        return np.ascontiguousarray(self.params.vector(batch))

    def initial_state(self, batch: int) -> np.ndarray:
        x0 = np.zeros((batch, len(STATE_NAMES)))
        x0[:, 0:3] = np.broadcast_to(self.initial_pose, (batch, 3))
        x0[:, 3:6] = np.broadcast_to(self.initial_velocity, (batch, 3))
        return x0


__getattr__ = deriv_getattr(__name__, ssl4_deriv=_SSL4_DERIV)
