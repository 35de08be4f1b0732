"""Differential-drive robot: kinematics (seed 001 eqs. 18-19) and motor-driven dynamics.

Kinematics, seed 001 eq. (18), with right/left wheel speeds w_R, w_L, radii r_R, r_L, track d:

    v = (r_R w_R + r_L w_L) / 2,      Omega = (r_R w_R - r_L w_L) / d,

and the pose rates  x' = v cos(theta),  y' = v sin(theta),  theta' = Omega.

Dynamics. The body (mass m, yaw inertia I about the axle centre, centre of mass on the axle) rolls
without slip (slip: see below), so the wheel speeds follow from (v, Omega): w_R = (v + Omega d/2)/r_R and
w_L = (v - Omega d/2)/r_L. Each wheel is driven by a DC motor of :mod:`wheelsim.models.motor`
whose output-shaft torque is tau_i = K_t,i (V_i - K_e,i w_i)/R_a,i - B_i w_i (seed 001 eqs. 1-7).
Lagrange's equations in the generalised velocities (v, Omega), with the wheel-side inertias J_i,

    [m + J_R/r_R^2 + J_L/r_L^2,        (d/2)(J_R/r_R^2 - J_L/r_L^2)  ] [v'    ]   [ tau_R/r_R + tau_L/r_L       ]
    [(d/2)(J_R/r_R^2 - J_L/r_L^2),  I + (d^2/4)(J_R/r_R^2 + J_L/r_L^2)] [Omega'] = [ (d/2)(tau_R/r_R - tau_L/r_L) ]

i.e. the motor torque goes through the gear (constants referred to the wheel) and the wheel radius
to a body force and a body torque. The state is [x, y, theta, v, omega, phi_R, phi_L], the last
two the wheel angles (read by the Hall encoders on the motor shafts).

Longitudinal slip. With a constant slip ratio s_i in [0, 1) the contact point of wheel i moves
over the ground at (1 - s_i) r_i w_i instead of r_i w_i, while the wheel itself (and so its
encoder) turns at w_i. The rolling constraint becomes w_R = (v + Omega d/2)/rho_R and
w_L = (v - Omega d/2)/rho_L with the rolling radius rho_i = (1 - s_i) r_i. The contact force
still follows from the wheel's torque balance, F_i = (tau_i - J_i w_i')/r_i (the torque acts
through the geometric radius r_i), and the body obeys m v' = F_R + F_L and
I Omega' = (d/2)(F_R - F_L). Substituting w_i' = (v' +- Omega' d/2)/rho_i gives the matrix
above with J_i/r_i^2 replaced by J_i/(rho_i r_i); the right-hand side is unchanged. The power
s_i r_i F_i w_i is lost in the slipping contact. At s_R = s_L = 0 this is the rolling model,
bit for bit. This is a kinematic slip model (a constant ratio, not a tyre force law): it states
that a real wheel covers a little less ground than its encoder reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ._params import Column, ParameterLayout, batch_size_of
from .motor import MOTOR_LAYOUT, SEED001_LEFT_MOTOR, DCMotorParams
from .signature import LazyDeriv, deriv_getattr

__all__ = [
    "DIFFDRIVE_LAYOUT",
    "DifferentialDriveParams",
    "DifferentialDrivePlant",
    "UnicyclePlant",
    "SEED001_ROBOT",
    "SEED002_WHEEL_DRIVE",
    "SEED002_ROBOT",
    "seed002_velocity_model",
    "seed002_extended_model",
    "seed002_sampled_model",
    "body_velocity",
    "wheel_speeds",
    "point_velocity",
    "body_velocity_run",
    "wheel_speeds_run",
    "diffdrive_rhs",
    "diffdrive_deriv",  # noqa: F822  (built on first use: __getattr__ below)
    "unicycle_rhs",
    "unicycle_deriv",  # noqa: F822  (built on first use: __getattr__ below)
]

STATE_NAMES = ("x", "y", "theta", "v", "omega", "phi_right", "phi_left")
STATE_UNITS = ("m", "m", "rad", "m/s", "rad/s", "rad", "rad")

_MOTOR_RIGHT = MOTOR_LAYOUT.prefixed("motor_right")
_MOTOR_LEFT = MOTOR_LAYOUT.prefixed("motor_left")
#: Columns of :meth:`DifferentialDriveParams.vector`, in order: the parameter layout of the
#: differential drive, declared once (matrix, validation, :func:`diffdrive_rhs`'s column constants
#: and the YAML schema read it). The two motors' columns are part of it.
DIFFDRIVE_LAYOUT = ParameterLayout("differential drive", [
    Column("mass", "kg", "body mass m, wheels and motors included", gt=0),
    Column("yaw_inertia", "kg m^2", "yaw inertia I about the axle centre", gt=0),
    Column("wheel_radius_right", "m", "r_R, right wheel radius", gt=0),
    Column("wheel_radius_left", "m", "r_L, left wheel radius", gt=0),
    Column("track", "m", "wheel separation d", gt=0),
    *_MOTOR_RIGHT.columns,
    *_MOTOR_LEFT.columns,
    Column("slip_right", "1", "longitudinal slip s_R: ground speed (1 - s) r w", ge=0, lt=1),
    Column("slip_left", "1", "longitudinal slip s_L of the left wheel", ge=0, lt=1),
], extras=_MOTOR_RIGHT.extras + _MOTOR_LEFT.extras)

# The kernel's column indices (module-level ints: numba freezes them, so p[_MASS] compiles to p[0]).
_MASS = DIFFDRIVE_LAYOUT.index("mass")
_YAW_INERTIA = DIFFDRIVE_LAYOUT.index("yaw_inertia")
_RADIUS_R = DIFFDRIVE_LAYOUT.index("wheel_radius_right")
_RADIUS_L = DIFFDRIVE_LAYOUT.index("wheel_radius_left")
_TRACK = DIFFDRIVE_LAYOUT.index("track")
_RESISTANCE_R = DIFFDRIVE_LAYOUT.index("motor_right.resistance")
_TORQUE_CONSTANT_R = DIFFDRIVE_LAYOUT.index("motor_right.torque_constant")
_BACK_EMF_R = DIFFDRIVE_LAYOUT.index("motor_right.back_emf_constant")
_VISCOUS_R = DIFFDRIVE_LAYOUT.index("motor_right.viscous_friction")
_INERTIA_R = DIFFDRIVE_LAYOUT.index("motor_right.inertia")
_VOLTAGE_LIMIT_R = DIFFDRIVE_LAYOUT.index("motor_right.voltage_limit")
_RESISTANCE_L = DIFFDRIVE_LAYOUT.index("motor_left.resistance")
_TORQUE_CONSTANT_L = DIFFDRIVE_LAYOUT.index("motor_left.torque_constant")
_BACK_EMF_L = DIFFDRIVE_LAYOUT.index("motor_left.back_emf_constant")
_VISCOUS_L = DIFFDRIVE_LAYOUT.index("motor_left.viscous_friction")
_INERTIA_L = DIFFDRIVE_LAYOUT.index("motor_left.inertia")
_VOLTAGE_LIMIT_L = DIFFDRIVE_LAYOUT.index("motor_left.voltage_limit")
_SLIP_R = DIFFDRIVE_LAYOUT.index("slip_right")
_SLIP_L = DIFFDRIVE_LAYOUT.index("slip_left")


@dataclass(frozen=True)
class DifferentialDriveParams:
    """Differential-drive robot with two motor-driven wheels.

    Parameters
    ----------
    mass
        Body mass m [kg] (wheels and motors included).
    yaw_inertia
        Body moment of inertia I about the vertical axis through the axle centre [kg m^2].
    wheel_radius_right, wheel_radius_left
        r_R, r_L [m]; unequal radii model a real robot's mismatch.
    track
        Distance d between the wheel contact points [m].
    motor_right, motor_left
        The two drive motors (constants at the wheel shaft).
    source
        Provenance of the numbers.
    slip_right, slip_left
        Longitudinal slip ratios s_R, s_L in [0, 1): the wheel's contact point covers
        (1 - s) r w of ground per unit time while the wheel turns at w (module docstring).
        Default 0, the rolling model.
    """

    mass: float | np.ndarray
    yaw_inertia: float | np.ndarray
    wheel_radius_right: float | np.ndarray
    wheel_radius_left: float | np.ndarray
    track: float | np.ndarray
    motor_right: DCMotorParams
    motor_left: DCMotorParams
    source: str = ""
    slip_right: float | np.ndarray = 0.0
    slip_left: float | np.ndarray = 0.0

    def __post_init__(self) -> None:
        DIFFDRIVE_LAYOUT.validate(self)
        batch_size_of(self._numeric())

    def _numeric(self) -> list:
        return (
            [self.mass, self.yaw_inertia, self.wheel_radius_right, self.wheel_radius_left, self.track]
            + self.motor_right._numeric()
            + self.motor_left._numeric()
            + [self.slip_right, self.slip_left]
        )

    @property
    def batch_size(self) -> int | None:
        """Number of runs implied by per-run fields, None when every field is a scalar."""
        return batch_size_of(self._numeric())

    def vector(self, batch: int) -> np.ndarray:
        """(B, 19) parameter matrix in the layout :func:`diffdrive_deriv` reads (:data:`DIFFDRIVE_LAYOUT`).

        Columns: 0 mass, 1 yaw inertia, 2 r_R, 3 r_L, 4 track, 5-10 right motor and 11-16 left
        motor (each [R_a, K_t, K_e, B, J, V_max]), 17 slip_right, 18 slip_left.
        """
        return DIFFDRIVE_LAYOUT.matrix(self, batch)


#: Seed 001's robot (REFERENCES.md): 18.5 kg, 1:64 gear, wheel radius 0.061 m and track 0.63 m from
#: the stated top speeds (1.95 m/s, 6.195 rad/s). The yaw inertia is an assumption: a uniform
#: 0.7 m x 0.6 m slab of 18.5 kg, m (a^2 + b^2) / 12 = 1.31 kg m^2. Both motors are the identified
#: left motor of Table 1.
SEED001_ROBOT = DifferentialDriveParams(
    mass=18.5,
    yaw_inertia=18.5 * (0.7**2 + 0.6**2) / 12.0,
    wheel_radius_right=0.061,
    wheel_radius_left=0.061,
    track=0.63,
    motor_right=SEED001_LEFT_MOTOR,
    motor_left=SEED001_LEFT_MOTOR,
    source="seed 001 sec. 1.1 and REFERENCES.md; yaw inertia assumed (uniform slab)",
)


#: Seed 002's wheel drive as a torque source (Table 1 and eqs. 27-29): the drive imposes the motor
#: current, so the wheel torque is tau = k u - c w with u the command and w the wheel speed. In this
#: module's motor law tau = K_t (V - K_e w)/R_a - B w that is R_a = 1, K_t = k, K_e = 0, B = c, with
#: V read as the command u [N m per unit gain]. The seed prints no k, c or wheel inertia: k = 1 (u in
#: N m), c = 1 N m s/rad (eq. 29's "a_1 = -2/(M r^2 + 2 I_w)" is -2c/(...) with c = 1 in SI), I_w the
#: inertia of a 2 kg solid disc of radius 0.125 m, (1/2) 2 0.125^2 = 0.015625 kg m^2; command limit
#: 20 N m (assumed).
SEED002_WHEEL_DRIVE = DCMotorParams(
    resistance=1.0,
    torque_constant=1.0,
    back_emf_constant=0.0,
    viscous_friction=1.0,
    inertia=0.5 * 2.0 * 0.125**2,
    voltage_limit=20.0,
    source="seed 002 eqs. (27)-(29): torque-commanded wheel, k = 1, c = 1 N m s/rad, I_w of a 2 kg disc (assumed)",
)

#: Seed 002's robot (Table 1): M = 50 kg, r = 0.125 m, 2b = 0.5 m, the same differential drive as
#: seed 001's (one robot model, other numbers). The yaw inertia I_v is not given: a uniform
#: 0.6 m x 0.5 m slab of 50 kg, M (a^2 + b^2)/12 = 2.542 kg m^2 (assumed).
SEED002_ROBOT = DifferentialDriveParams(
    mass=50.0,
    yaw_inertia=50.0 * (0.6**2 + 0.5**2) / 12.0,
    wheel_radius_right=0.125,
    wheel_radius_left=0.125,
    track=0.5,
    motor_right=SEED002_WHEEL_DRIVE,
    motor_left=SEED002_WHEEL_DRIVE,
    source="seed 002 Table 1; yaw inertia, wheel inertia, k and c assumed (SEED002_WHEEL_DRIVE)",
)


def seed002_velocity_model(params: DifferentialDriveParams = SEED002_ROBOT) -> tuple[np.ndarray, np.ndarray]:
    """(A_1, B_1) of seed 002 eq. (31), x_1 = [v, omega], u_1 = [u_r, u_l], from this module's dynamics.

    For equal wheels (radius r, inertia I_w, damping c, gain k; L = b = d/2) and no slip the
    Lagrange equations of the module docstring decouple into seed 002 eqs. (27)-(29), corrected
    (REFERENCES.md: omega' depends on omega, not v; the printed minus signs of b_1, b_2 and the
    missing damping c are typos):

        v'     = a_1 v + b_1 (u_r + u_l),     a_1 = -2 c / (M r^2 + 2 I_w),         b_1 = k r / (M r^2 + 2 I_w)
        omega' = a_2 omega + b_2 (u_r - u_l), a_2 = -2 c L^2 / (I_v r^2 + 2 I_w L^2), b_2 = k r L / (I_v r^2 + 2 I_w L^2)

    with M the body mass, I_v its yaw inertia, k = K_t / R_a and c = B + K_t K_e / R_a of the motor.
    The parameters must describe equal wheels without slip (ValueError otherwise).
    """
    scalars = [params.wheel_radius_right, params.wheel_radius_left, params.track, params.mass, params.yaw_inertia,
               params.slip_right, params.slip_left]
    if any(np.ndim(v) for v in scalars):
        raise ValueError("seed002_velocity_model needs scalar parameters (one robot)")
    mr, ml = params.motor_right, params.motor_left
    r = float(params.wheel_radius_right)
    same = (r == float(params.wheel_radius_left) and float(mr.inertia) == float(ml.inertia)
            and float(mr.torque_constant) / float(mr.resistance) == float(ml.torque_constant) / float(ml.resistance))
    if not same or params.slip_right or params.slip_left:
        raise ValueError("seed002_velocity_model needs equal wheels and motors and no slip (eqs. 27-29)")
    k = float(mr.torque_constant) / float(mr.resistance)
    c = float(mr.viscous_friction) + float(mr.torque_constant) * float(mr.back_emf_constant) / float(mr.resistance)
    iw, m, iv, half = float(mr.inertia), float(params.mass), float(params.yaw_inertia), 0.5 * float(params.track)
    den_v = m * r * r + 2.0 * iw
    den_w = iv * r * r + 2.0 * iw * half * half
    a1, b1 = -2.0 * c / den_v, k * r / den_v
    a2, b2 = -2.0 * c * half * half / den_w, k * r * half / den_w
    return np.array([[a1, 0.0], [0.0, a2]]), np.array([[b1, b1], [b2, -b2]])


def seed002_extended_model(params: DifferentialDriveParams = SEED002_ROBOT):
    """(A, B, C, D) of seed 002 eq. (13) for the velocity model (31) with the lumped disturbance as a state.

    x = [v, omega, d]: d is the unknown acceleration on v' (input disturbance, external force,
    parameter error, all lumped), omega' has a bounded unknown acceleration w_omega, and d' = h is
    bounded; w = [w_omega, h]. Measured: y = [v, omega] (wheel encoders give both).

        A = [[a_1, 0, 1], [0, a_2, 0], [0, 0, 0]],  B = [[b_1, b_1], [b_2, -b_2], [0, 0]],
        C = [[1, 0, 0], [0, 1, 0]],                  D = [[0, 0], [1, 0], [0, 1]].
    """
    A1, B1 = seed002_velocity_model(params)
    A = np.zeros((3, 3))
    A[:2, :2], A[0, 2] = A1, 1.0
    B = np.vstack([B1, np.zeros((1, 2))])
    C = np.eye(3)[:2]
    D = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return A, B, C, D


def seed002_sampled_model(params: DifferentialDriveParams, period: float):
    """Eq. (13)'s model sampled EXACTLY for a loop whose torques and disturbances are held over each sample.

    In the simulated loop the wheel torques, and so the lumped disturbance d and the yaw disturbance
    w_omega, are constant over each sample [t_k, t_k + T) (zero-order hold) and d steps at the
    sample instants. The exact discrete model is then

        x_{k+1} = A_d x_k + B_d u_k + D_d [w_omega,k, delta_k],    y_k = C x_k + v_k,

    with A_d = e^{A T}, B_d = ∫_0^T e^{A s} ds B (A, B of :func:`seed002_extended_model`: d held
    over the sample enters v like an input), D_d = [∫_0^T e^{A s} ds e_omega, e_d] and
    delta_k = d_{k+1} - d_k, |delta_k| <= T max|d'|. (The continuous model with d' = h bounded
    does not contain a d that is held and then jumps: its box misses that trajectory by O(h T^2).)
    """
    from scipy.linalg import expm

    A, B, C, _ = seed002_extended_model(params)
    n, m = 3, 3  # inputs of the block exponential: the two torques and w_omega
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A * period
    big[:n, n:n + 2] = B * period
    big[1, n + 2] = period
    e = expm(big)
    Ad, Bd = e[:n, :n], e[:n, n:n + 2]
    Dd = np.column_stack([e[:n, n + 2], [0.0, 0.0, 1.0]])
    return Ad, Bd, C, Dd


def body_velocity(wheel_speed_right, wheel_speed_left, wheel_radius_right, wheel_radius_left, track):
    """(v, Omega) from the wheel speeds, seed 001 eq. (18)."""
    v = (wheel_radius_right * wheel_speed_right + wheel_radius_left * wheel_speed_left) / 2.0
    omega = (wheel_radius_right * wheel_speed_right - wheel_radius_left * wheel_speed_left) / track
    return v, omega


def wheel_speeds(v, omega, wheel_radius_right, wheel_radius_left, track):
    """(w_R, w_L) that produce (v, Omega): the inverse of seed 001 eq. (18) (Fig. 5, block 3)."""
    return (v + omega * track / 2.0) / wheel_radius_right, (v - omega * track / 2.0) / wheel_radius_left


#: :func:`body_velocity` compiled for scalars (the same source), for the kernels of one run.
body_velocity_run = njit(cache=True, inline="always")(body_velocity)

#: :func:`wheel_speeds` compiled for scalars (the same source), for the kernels of one run.
wheel_speeds_run = njit(cache=True, inline="always")(wheel_speeds)


def point_velocity(theta, v, omega, handle_distance):
    """Velocity of the point h at distance a ahead of the axle, seed 001 eq. (19)."""
    c, s = np.cos(theta), np.sin(theta)
    return c * v - handle_distance * s * omega, s * v + handle_distance * c * omega


@njit(cache=True, inline="always")
def diffdrive_rhs(t, x, u, p, out):
    """Right-hand side of the motor-driven differential drive (module docstring), one run.

    x = [x, y, theta, v, omega, phi_R, phi_L], u = [V_R, V_L], p = DifferentialDriveParams.vector().
    The loop compiler inlines it; :func:`diffdrive_deriv` wraps it for the engine.
    """
    mass, inertia, r_r, r_l, track = p[_MASS], p[_YAW_INERTIA], p[_RADIUS_R], p[_RADIUS_L], p[_TRACK]
    # rolling radii rho = (1 - s) r; with s = 0 they equal r exactly, so the rolling model is
    # reproduced bit for bit
    rho_r = (1.0 - p[_SLIP_R]) * r_r
    rho_l = (1.0 - p[_SLIP_L]) * r_l
    theta, v, omega = x[2], x[3], x[4]
    w_r = (v + 0.5 * track * omega) / rho_r
    w_l = (v - 0.5 * track * omega) / rho_l
    # each motor: tau = K_t (V - K_e w) / R_a - B w, V clipped to +-V_max
    volts_r = min(max(u[0], -p[_VOLTAGE_LIMIT_R]), p[_VOLTAGE_LIMIT_R])
    tau_r = p[_TORQUE_CONSTANT_R] * (volts_r - p[_BACK_EMF_R] * w_r) / p[_RESISTANCE_R] - p[_VISCOUS_R] * w_r
    volts_l = min(max(u[1], -p[_VOLTAGE_LIMIT_L]), p[_VOLTAGE_LIMIT_L])
    tau_l = p[_TORQUE_CONSTANT_L] * (volts_l - p[_BACK_EMF_L] * w_l) / p[_RESISTANCE_L] - p[_VISCOUS_L] * w_l
    jr = p[_INERTIA_R] / (rho_r * r_r)
    jl = p[_INERTIA_L] / (rho_l * r_l)
    m11 = mass + jr + jl
    m12 = 0.5 * track * (jr - jl)
    m22 = inertia + 0.25 * track * track * (jr + jl)
    f_v = tau_r / r_r + tau_l / r_l
    f_w = 0.5 * track * (tau_r / r_r - tau_l / r_l)
    det = m11 * m22 - m12 * m12
    out[0] = v * np.cos(theta)
    out[1] = v * np.sin(theta)
    out[2] = omega
    out[3] = (m22 * f_v - m12 * f_w) / det
    out[4] = (m11 * f_w - m12 * f_v) / det
    out[5] = w_r
    out[6] = w_l


def _diffdrive_deriv(t, x, u, p, out):
    """:func:`diffdrive_rhs` as the engine's compiled-function plant derivative."""
    diffdrive_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_diffdrive_deriv`, built on first use (``diffdrive_deriv``, ``Plant.deriv``).
_DIFFDRIVE_DERIV = LazyDeriv(_diffdrive_deriv)


class DifferentialDrivePlant:
    """The motor-driven differential drive as an engine plant; input: wheel voltages [V_R, V_L].

    Parameters
    ----------
    params
        Robot parameters (fields may be per-run arrays).
    initial_pose
        (x, y, theta) at t = 0 [m, m, rad], one for all runs or shape (B, 3); the robot starts at rest.
    input_signal
        Bus signal holding the two motor voltages.
    """

    name = "differential_drive"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_size = 2
    deriv = _DIFFDRIVE_DERIV
    rhs = staticmethod(diffdrive_rhs)

    def __init__(self, params: DifferentialDriveParams, initial_pose=(0.0, 0.0, 0.0), input_signal: str = "voltage"):
        self.params = params
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.input_signal = input_signal

    def parameter_matrix(self, batch: int) -> np.ndarray:
        return self.params.vector(batch)

    def initial_state(self, batch: int) -> np.ndarray:
        x0 = np.zeros((batch, 7))
        x0[:, :3] = np.broadcast_to(self.initial_pose, (batch, 3))
        return x0


@njit(cache=True, inline="always")
def unicycle_rhs(t, x, u, p, out):
    """Ideal kinematic robot: the velocity command u = [v, Omega] is followed exactly (eq. 18's pose rates).

    x' = v cos(theta), y' = v sin(theta), theta' = Omega, for one run.
    """
    out[0] = u[0] * np.cos(x[2])
    out[1] = u[0] * np.sin(x[2])
    out[2] = u[1]


def _unicycle_deriv(t, x, u, p, out):
    """:func:`unicycle_rhs` as the engine's compiled-function plant derivative."""
    unicycle_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_unicycle_deriv`, built on first use (``unicycle_deriv``, ``Plant.deriv``).
_UNICYCLE_DERIV = LazyDeriv(_unicycle_deriv)


class UnicyclePlant:
    """Kinematic unicycle, state [x, y, theta], input the body velocity command [v, Omega].

    The 'ideal robot' of the controller tests: whatever velocity is asked for is obtained at once.
    """

    name = "unicycle"
    state_names = ("x", "y", "theta")
    state_units = ("m", "m", "rad")
    input_size = 2
    deriv = _UNICYCLE_DERIV
    rhs = staticmethod(unicycle_rhs)

    def __init__(self, initial_pose=(0.0, 0.0, 0.0), input_signal: str = "velocity_command"):
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.input_signal = input_signal

    def parameter_matrix(self, batch: int) -> np.ndarray:
        return np.zeros((batch, 1))

    def initial_state(self, batch: int) -> np.ndarray:
        return np.array(np.broadcast_to(self.initial_pose, (batch, 3)), dtype=float)


__getattr__ = deriv_getattr(__name__, diffdrive_deriv=_DIFFDRIVE_DERIV, unicycle_deriv=_UNICYCLE_DERIV)
