"""Parameters and geometry of the ER-Force four-wheel SSL robot (seed 004), plain numpy.

Frames. The robot frame has x to the robot's right and y forward (ER-Force's convention); the
pose in the global frame is [X, Y, phi]. Velocities transform by seed 004 eqs. (15)-(16),

    v_R = T(phi) v_G,     T(phi) = [[cos phi, sin phi, 0], [-sin phi, cos phi, 0], [0, 0, 1]].

Wheels. Wheel i sits at the placement angle alpha_i from the x axis and drives along the tangent
d_i = (-sin alpha_i, cos alpha_i) at the lever arm r (centre to wheel contact; the paper's eq. (12)
calls it "the radius of the robot"). The numbering is the paper's (Fig. 1, eqs. 7-9): 1 front
right, 2 rear right, 3 rear left, 4 front left, so with the front angle a_f and the rear angle a_r
(measured from the lateral x axis)

    alpha = (a_f, -a_r, pi + a_r, pi - a_f),

which makes the pairs 1-4 (front) and 2-3 (rear) mirror images, as eq. (9)'s rotation column
assumes. The wheel surface speed is s_i = G_i v_R with the wheel Jacobian
G = [-sin alpha_i, cos alpha_i, r] (4 x 3), and the force coupling of eq. (12) is

    [F_x, F_y, T_phi]^T = F_c F,    F_c = R_G G^T,    F_i = T_i / r_w,                 (eqs. 11-12)

T_i the motor (shaft) torque, R_G the gear ratio, r_w the wheel radius.

Redundancy, eqs. (6)-(9). Four forces for three axes leave one free direction. The paper fixes
it per axis: equal torque magnitudes for pure x and pure y (eq. 6), which splits F_x between a
front and a rear wheel at x~ = sin a_1 / (|sin a_2| + sin a_1) (eq. 7) and F_y at
y~ = cos a_4 / (cos a_4 + cos a_3) (eq. 8); for rotation the forces of each mirror pair are equal
(their y components cancel) and the x components of the two pairs cancel. The resulting
force feed-forward matrix satisfies F_c F_ff = I. Its x and y columns are eq. (9)'s as printed
(with the signed sines and cosines of alpha_i). The rotation column printed in eq. (9),
1 / (2 r (1 - sin a_1) / sin a_2), has a misplaced parenthesis in the source text: the stated
conditions give 1 / (2 r (1 - sin alpha_1 / sin alpha_2)) (signed sines), i.e.

    front: 1 / (2 r R_G (1 + s_f / s_r)),   rear: 1 / (2 r R_G (1 + s_r / s_f)),   s = |sin a|,

and that is what :func:`force_feedforward_matrix` returns (tested against the conditions). The
paper's F_ff leaves out the gear ratio that its F_c carries; ours includes it, so that
F_c F_ff = I holds literally.

Dynamics (see :mod:`wheelsim.models.ssl4`). The motor rotors turn R_G s_i / r_w; their inertia J
reflected to the wheels adds beta0 G^T G to the body's inertia, beta0 = J R_G^2 / r_w^2
(about 1.2 kg per wheel for the default robot, REFERENCES.md), so the effective inertia matrix is

    M_eff = diag(m, m, I) + beta0 G^T G.

Parameters of ER-Force's robot (REFERENCES.md, seed 004): mass 1.5 kg, lever arm 0.070 m,
wheel radius 0.0255 m, gear 7.5:1, Maxon EC45 flat 50 W motors (R = 0.464 ohm, L = 0.322 mH,
K_t = 25.1 mN m/A, 380 rpm/V, J = 135 g cm^2), 24 V. The yaw inertia is not given there; we take
a uniform disc of the robot's 0.089 m radius, I = m R^2 / 2 = 5.9e-3 kg m^2 (an assumption,
stated). The current limit (10 A) is the motor driver's, an assumption of ours as well.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ._params import Column, ParameterLayout, batch_size_of

__all__ = [
    "SSL4_MOTOR_LAYOUT",
    "SSL4_LAYOUT",
    "SSL4Motor",
    "SSL4Params",
    "EC45_FLAT_50W",
    "ERFORCE_ROBOT",
    "wheel_angles",
    "wheel_jacobian",
    "coupling_matrix",
    "force_feedforward_matrix",
    "effective_mass_matrix",
    "robot_to_global",
    "global_to_robot",
    "rpm_per_volt_to_back_emf",
]


def rpm_per_volt_to_back_emf(speed_constant_rpm_per_volt: float) -> float:
    """Back-EMF constant k_e [V s/rad] from a datasheet speed constant [rpm/V]: k_e = 60 / (2 pi k_n)."""
    return 60.0 / (2.0 * np.pi * speed_constant_rpm_per_volt)


#: Columns of one motor type (constants at the MOTOR shaft). The current limit is the driver's,
#: read by the torque controller, not by the plant: an extra.
SSL4_MOTOR_LAYOUT = ParameterLayout(
    "ssl4 motor",
    [
        Column("resistance", "ohm", "R_A, winding resistance", gt=0),
        Column("inductance", "H", "L, winding inductance", gt=0),
        Column("torque_constant", "N m/A", "k_M, torque constant at the motor shaft", gt=0),
        Column("back_emf_constant", "V s/rad", "k_EMF, back-EMF constant at the motor shaft", ge=0),
        Column("rotor_inertia", "kg m^2", "J, rotor inertia", gt=0),
        Column("viscous_friction", "N m s/rad", "b, viscous friction at the motor shaft", ge=0),
        Column("voltage_limit", "V", "U_max, supply voltage (the plant clips the applied voltage)", gt=0),
    ],
    extras=[Column("current_limit", "A", "I_max, the driver's current limit (read by the controllers)", gt=0)],
)


@dataclass(frozen=True)
class SSL4Motor:
    """One of the four (identical) drive motors, constants at the motor shaft; fields may be (B,) arrays."""

    resistance: float | np.ndarray = 0.464
    inductance: float | np.ndarray = 0.322e-3
    torque_constant: float | np.ndarray = 25.1e-3
    back_emf_constant: float | np.ndarray = rpm_per_volt_to_back_emf(380.0)
    rotor_inertia: float | np.ndarray = 135e-7
    viscous_friction: float | np.ndarray = 0.0
    voltage_limit: float | np.ndarray = 24.0
    current_limit: float | np.ndarray = 10.0
    source: str = "Maxon EC45 flat 50 W datasheet values (REFERENCES.md, seed 004); current limit assumed"

    def __post_init__(self) -> None:
        SSL4_MOTOR_LAYOUT.validate(self)
        batch_size_of([getattr(self, f.name) for f in fields(self) if f.name != "source"])


#: The motor of ER-Force's robot (REFERENCES.md, seed 004).
EC45_FLAT_50W = SSL4Motor()

_GEOMETRY_COLUMNS = (
    [Column("wheel_sin", "1", f"sin alpha_{k + 1} (derived from the wheel angles)", component=k) for k in range(4)]
    + [Column("wheel_cos", "1", f"cos alpha_{k + 1} (derived from the wheel angles)", component=k) for k in range(4)]
)

#: The robot's parameter layout: body, geometry, gear, motor, then derived sin/cos of the wheel
#: angles (so the compiled rhs does no trigonometry on constants).
SSL4_LAYOUT = ParameterLayout(
    "ssl4",
    [
        Column("mass", "kg", "m, robot mass", gt=0),
        Column("yaw_inertia", "kg m^2", "I, yaw inertia of the body (rotors excluded)", gt=0),
        Column("lever_arm", "m", "r, centre to wheel contact (eq. 12's 'robot radius')", gt=0),
        Column("wheel_radius", "m", "r_w, wheel radius", gt=0),
        Column("gear_ratio", "1", "R_G, motor turns per wheel turn", gt=0),
        Column("front_angle", "rad", "a_f, front wheels' angle from the lateral axis", gt=0, lt=np.pi / 2),
        Column("rear_angle", "rad", "a_r, rear wheels' angle from the lateral axis", gt=0, lt=np.pi / 2),
        *SSL4_MOTOR_LAYOUT.prefixed("motor").columns,
        *_GEOMETRY_COLUMNS,
    ],
    extras=SSL4_MOTOR_LAYOUT.prefixed("motor").extras,
)


@dataclass(frozen=True)
class SSL4Params:
    """The four-wheel SSL robot (module docstring); every numeric field may be a per-run (B,) array."""

    mass: float | np.ndarray = 1.5
    yaw_inertia: float | np.ndarray = 0.5 * 1.5 * 0.089**2
    lever_arm: float | np.ndarray = 0.070
    wheel_radius: float | np.ndarray = 0.0255
    gear_ratio: float | np.ndarray = 7.5
    front_angle: float | np.ndarray = np.deg2rad(35.0)
    rear_angle: float | np.ndarray = np.deg2rad(45.0)
    motor: SSL4Motor = EC45_FLAT_50W
    source: str = "ER-Force robot (REFERENCES.md, seed 004); yaw inertia: uniform disc of radius 0.089 m (assumed)"

    def __post_init__(self) -> None:
        SSL4_LAYOUT.validate(self)
        batch_size_of([getattr(self, f.name) for f in fields(self) if f.name not in ("source", "motor")]
                      + [getattr(self.motor, f.name) for f in fields(self.motor) if f.name != "source"])

    @property
    def wheel_angles(self) -> np.ndarray:
        """alpha_i (.., 4) [rad] in the paper's numbering (module docstring)."""
        return wheel_angles(self.front_angle, self.rear_angle)

    @property
    def wheel_sin(self) -> np.ndarray:
        return np.sin(self.wheel_angles)

    @property
    def wheel_cos(self) -> np.ndarray:
        return np.cos(self.wheel_angles)

    @property
    def rotor_reflected_mass(self):
        """beta0 = J R_G^2 / r_w^2 [kg]: one rotor's inertia seen at its wheel's contact point."""
        return self.motor.rotor_inertia * self.gear_ratio**2 / self.wheel_radius**2

    def vector(self, batch: int) -> np.ndarray:
        """(B, P) parameter matrix in :data:`SSL4_LAYOUT` order."""
        return SSL4_LAYOUT.matrix(self, batch)


def _scalar(params: SSL4Params, name: str) -> float:
    value = np.asarray(getattr(params, name) if "." not in name else getattr(params.motor, name.split(".")[1]))
    if value.ndim:
        raise ValueError(f"{name} is a per-run array; the numpy geometry functions take one robot")
    return float(value)


def wheel_angles(front_angle, rear_angle) -> np.ndarray:
    """Placement angles alpha = (a_f, -a_r, pi + a_r, pi - a_f) [rad], shape (..., 4) (module docstring)."""
    f = np.asarray(front_angle, dtype=float)
    r = np.asarray(rear_angle, dtype=float)
    return np.stack([f, -r, np.pi + r, np.pi - f], axis=-1)


def wheel_jacobian(params: SSL4Params) -> np.ndarray:
    """G (4, 3): wheel surface speeds s = G v_R, rows [-sin alpha_i, cos alpha_i, r]."""
    a = wheel_angles(_scalar(params, "front_angle"), _scalar(params, "rear_angle"))
    return np.column_stack([-np.sin(a), np.cos(a), np.full(4, _scalar(params, "lever_arm"))])


def coupling_matrix(params: SSL4Params) -> np.ndarray:
    """F_c = R_G G^T (3, 4), seed 004 eq. (12): [F_x, F_y, T_phi] = F_c [T_i / r_w]."""
    return _scalar(params, "gear_ratio") * wheel_jacobian(params).T


def force_feedforward_matrix(params: SSL4Params) -> np.ndarray:
    """F_ff (4, 3) of seed 004 eq. (9) with the redundancy of eqs. (6)-(8): F = F_ff [F_x, F_y, T_phi].

    Columns (wheel order 1 FR, 2 RR, 3 RL, 4 FL; s_f = sin a_f, s_r = sin a_r, c_f, c_r the cosines):

    * x: equal magnitudes, x~ = s_f / (s_r + s_f) (eq. 7): F_1 = F_4 = -x~ / (2 s_f),
      F_2 = F_3 = (1 - x~) / (2 s_r);
    * y: equal magnitudes, y~ = c_f / (c_f + c_r) (eq. 8): F_1 = -F_4 = y~ / (2 c_f),
      F_2 = -F_3 = (1 - y~) / (2 c_r);
    * phi: mirror pairs equal, x components cancel (module docstring),

    each divided by R_G so that F_c F_ff = I exactly.
    """
    sf, sr = np.sin(_scalar(params, "front_angle")), np.sin(_scalar(params, "rear_angle"))
    cf, cr = np.cos(_scalar(params, "front_angle")), np.cos(_scalar(params, "rear_angle"))
    r, gear = _scalar(params, "lever_arm"), _scalar(params, "gear_ratio")
    xt = sf / (sr + sf)  # eq. (7)
    yt = cf / (cf + cr)  # eq. (8)
    fx = np.array([-xt / (2 * sf), (1 - xt) / (2 * sr), (1 - xt) / (2 * sr), -xt / (2 * sf)])
    fy = np.array([yt / (2 * cf), (1 - yt) / (2 * cr), -(1 - yt) / (2 * cr), -yt / (2 * cf)])
    front = 1.0 / (2.0 * r * (1.0 + sf / sr))
    rear = 1.0 / (2.0 * r * (1.0 + sr / sf))
    fphi = np.array([front, rear, rear, front])
    return np.column_stack([fx, fy, fphi]) / gear


def effective_mass_matrix(params: SSL4Params) -> np.ndarray:
    """M_eff = diag(m, m, I) + beta0 G^T G (3, 3): the body's inertia plus the rotors' reflected to the wheels."""
    g = wheel_jacobian(params)
    beta0 = _scalar(params, "motor.rotor_inertia") * _scalar(params, "gear_ratio") ** 2 / _scalar(params, "wheel_radius") ** 2
    return np.diag([_scalar(params, "mass"), _scalar(params, "mass"), _scalar(params, "yaw_inertia")]) + beta0 * g.T @ g


def global_to_robot(phi) -> np.ndarray:
    """T(phi) of seed 004 eq. (16), shape phi.shape + (3, 3): v_R = T(phi) v_G (eq. 15)."""
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    z, o = np.zeros_like(phi), np.ones_like(phi)
    return np.stack([np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, o], -1)], -2)


def robot_to_global(phi) -> np.ndarray:
    """T(phi)^-1 = T(phi)^T: v_G = T^T(phi) v_R."""
    return np.swapaxes(global_to_robot(phi), -1, -2)


#: ER-Force's robot with the REFERENCES.md numbers.
ERFORCE_ROBOT = SSL4Params()
