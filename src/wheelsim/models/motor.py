"""Permanent-magnet DC motor with gearbox, inductance neglected (seed 001 eqs. 1-10).

Electrical (eqs. 1, 5) and torque (eq. 4) relations, with the armature inductance neglected as in
seed 001 sec. 2.1 (L/R is far below J/B):

    V = R_a i + K_e w,     T_g = K_t i,     J dw/dt + B w = T_g - tau_load      (eqs. 1-7)

so the per-actuator model is the first-order system of eq. (10),

    (J s + B + K_t K_e / R_a) w(s) = (K_t / R_a) V(s) - tau_load(s),

with steady-state speed  w_ss = K_t V / (R_a B + K_t K_e)  and time constant
T = J / (B + K_t K_e / R_a).

All constants here are referred to the OUTPUT shaft of the gearbox (the wheel): this is how
seed 001 identified them (speeds of 1-20 rad/s at the wheel). Use :meth:`DCMotorParams.from_motor_shaft`
to convert datasheet (motor-shaft) constants: K_t and K_e scale with the gear ratio n, B and J with
n**2. The gear ratio itself is kept for the sensors on the motor shaft (Hall encoder).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from ._params import Column, ParameterLayout, as_batch, batch_size_of
from .signature import LazyDeriv, deriv_getattr

__all__ = [
    "MOTOR_LAYOUT",
    "MOTOR_PLANT_LAYOUT",
    "DCMotorParams",
    "MotorPlant",
    "BenchMotorPlant",
    "SEED001_LEFT_MOTOR",
    "motor_rhs",
    "motor_deriv",  # noqa: F822  (built on first use: __getattr__ below)
    "bench_motor_rhs",
    "bench_motor_deriv",  # noqa: F822  (built on first use: __getattr__ below)
]


#: The motor's parameter layout, declared once: the six kernel columns [R_a, K_t, K_e, B, J, V_max]
#: (constants at the wheel shaft) and the gear ratio, which only the encoders read. The dataclass
#: validates against it, :meth:`DCMotorParams.vector` fills its columns, the robots' layouts include
#: it (``MOTOR_LAYOUT.prefixed("motor_right")``) and the YAML motor sections take their bounds from it.
MOTOR_LAYOUT = ParameterLayout(
    "dc_motor",
    [
        Column("resistance", "ohm", "R_a, armature resistance", gt=0),
        Column("torque_constant", "N m/A", "K_t = n k_t at the wheel", gt=0),
        Column("back_emf_constant", "V s/rad", "K_e = n k_b at the wheel", ge=0),
        Column("viscous_friction", "N m s/rad", "B = n^2 b0 at the wheel", ge=0),
        Column("inertia", "kg m^2", "J = n^2 I0 at the wheel", gt=0),
        Column("voltage_limit", "V", "V_max, supply voltage limit", gt=0, finite=False),
    ],
    extras=[Column("gear_ratio", "1", "n, motor revolutions per wheel revolution", gt=0)],
)

#: A motor as a plant (:class:`MotorPlant`, :class:`BenchMotorPlant`): the motor's columns, then the load.
MOTOR_PLANT_LAYOUT = MOTOR_LAYOUT.then(
    ParameterLayout("dc_motor", [Column("load_torque", "N m", "tau_load, constant load at the output shaft")]),
)
_R = MOTOR_PLANT_LAYOUT.index("resistance")
_KT = MOTOR_PLANT_LAYOUT.index("torque_constant")
_KE = MOTOR_PLANT_LAYOUT.index("back_emf_constant")
_VISC = MOTOR_PLANT_LAYOUT.index("viscous_friction")
_J = MOTOR_PLANT_LAYOUT.index("inertia")
_VMAX = MOTOR_PLANT_LAYOUT.index("voltage_limit")
_LOAD = MOTOR_PLANT_LAYOUT.index("load_torque")


@dataclass(frozen=True)
class DCMotorParams:
    """DC motor constants referred to the output shaft.

    Parameters
    ----------
    resistance
        Armature resistance R_a [ohm].
    torque_constant
        K_t [N m / A] (output shaft).
    back_emf_constant
        K_e [V s / rad] (output shaft).
    viscous_friction
        B [N m s / rad] of motor, gearbox and wheel.
    inertia
        J [kg m^2] of rotor, gearbox and wheel, at the output shaft.
    gear_ratio
        Motor revolutions per output revolution (64 for seed 001's 1:64 gearbox).
    voltage_limit
        Largest magnitude of armature voltage the driver can apply [V].
    source
        Where the numbers come from.
    """

    resistance: float | np.ndarray
    torque_constant: float | np.ndarray
    back_emf_constant: float | np.ndarray
    viscous_friction: float | np.ndarray
    inertia: float | np.ndarray
    gear_ratio: float = 1.0
    voltage_limit: float | np.ndarray = np.inf
    source: str = ""

    def __post_init__(self) -> None:
        MOTOR_LAYOUT.validate(self)
        batch_size_of(self._numeric())

    def _numeric(self) -> list:
        return [getattr(self, f.name) for f in fields(self) if f.name != "source"]

    @classmethod
    def from_motor_shaft(
        cls,
        resistance: float,
        torque_constant: float,
        back_emf_constant: float,
        viscous_friction: float,
        inertia: float,
        gear_ratio: float,
        voltage_limit: float = np.inf,
        source: str = "",
    ) -> "DCMotorParams":
        """Build from motor-shaft (datasheet) constants: K_t, K_e times n; B, J times n**2."""
        n = gear_ratio
        return cls(
            resistance=resistance,
            torque_constant=torque_constant * n,
            back_emf_constant=back_emf_constant * n,
            viscous_friction=viscous_friction * n**2,
            inertia=inertia * n**2,
            gear_ratio=gear_ratio,
            voltage_limit=voltage_limit,
            source=source,
        )

    @property
    def damping(self):
        """Total damping B + K_t K_e / R_a [N m s / rad] of eq. (10)."""
        return self.viscous_friction + self.torque_constant * self.back_emf_constant / self.resistance

    @property
    def dc_gain(self):
        """Steady-state speed per volt, k = K_t / (R_a B + K_t K_e) [(rad/s)/V] (eq. 10, s = 0)."""
        return self.torque_constant / (self.resistance * self.viscous_friction + self.torque_constant * self.back_emf_constant)

    @property
    def time_constant(self):
        """Mechanical time constant T = J / (B + K_t K_e / R_a) [s] (eq. 10)."""
        return self.inertia / self.damping

    def steady_state_speed(self, voltage):
        """w_ss = K_t V / (R_a B + K_t K_e) [rad/s] for a constant voltage and no load."""
        return self.dc_gain * np.asarray(voltage, dtype=float)

    def current(self, voltage, speed):
        """Armature current i = (V - K_e w) / R_a [A] (eq. 1 with eq. 5)."""
        return (np.asarray(voltage) - self.back_emf_constant * np.asarray(speed)) / self.resistance

    def vector(self, batch: int) -> np.ndarray:
        """(B, 6) matrix [R_a, K_t, K_e, B, J, V_max]: the columns of :data:`MOTOR_LAYOUT`."""
        return MOTOR_LAYOUT.matrix(self, batch)


#: Seed 001's left motor with the effective constants that reproduce its Table 1 (REFERENCES.md):
#: K_t / R_a = 4.634e-3 and K_t K_e / R_a = 1.62e-5 with K_e = 3.49e-3 V s/rad at the wheel;
#: K_t is the RS-775 datasheet value, R_a follows. B and J are Table 1's averages. The supply,
#: 10.30 V at 90 % PWM, gives the voltage limit. These constants fix the ratios the table can
#: identify (k = 1.87 (rad/s)/V, T = 0.62 s); the absolute torque scale is not identified.
SEED001_LEFT_MOTOR = DCMotorParams(
    resistance=9.06e-3 / 4.634e-3,
    torque_constant=9.06e-3,
    back_emf_constant=3.49e-3,
    viscous_friction=2.46275e-3,
    inertia=1.54223e-3,
    gear_ratio=64.0,
    voltage_limit=10.30 / 0.9,
    source="seed 001 Table 1 (averages) with the effective constants of REFERENCES.md",
)


@njit(cache=True, inline="always")
def motor_rhs(t, x, u, p, out):
    """One motor, state [w, phi] (output shaft speed and angle), input [V], params see MotorPlant.

    J dw/dt = K_t (V - K_e w) / R_a - B w - tau_load   (seed 001 eqs. 1-7, 10)

    with V clipped to +-V_max. The loop compiler inlines it; :func:`motor_deriv` wraps it for the engine.
    """
    resistance, kt, ke, visc, inertia, vmax, load = p[_R], p[_KT], p[_KE], p[_VISC], p[_J], p[_VMAX], p[_LOAD]
    volts = min(max(u[0], -vmax), vmax)
    current = (volts - ke * x[0]) / resistance
    out[0] = (kt * current - visc * x[0] - load) / inertia
    out[1] = x[0]


def _motor_deriv(t, x, u, p, out):
    """:func:`motor_rhs` as the engine's compiled-function plant derivative."""
    motor_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_motor_deriv`, built on first use (``motor_deriv``, ``Plant.deriv``).
_MOTOR_DERIV = LazyDeriv(_motor_deriv)


class MotorPlant:
    """A single motor as an engine plant (bench tests, identification): state [speed, angle].

    A compiled plant (:class:`wheelsim.sim.protocols.CompiledPlant`): the engine integrates
    :func:`motor_deriv`, the loop compiler inlines :func:`motor_rhs`, the same arithmetic.

    Parameters
    ----------
    params
        The motor; fields may be per-run arrays.
    load_torque
        Constant load at the output shaft [N m], scalar or per run.
    initial_speed
        Output shaft speed at t = 0 [rad/s].
    input_signal
        Bus signal holding the voltage, shape (1,).
    """

    name = "dc_motor"
    state_names = ("speed", "angle")
    state_units = ("rad/s", "rad")
    input_size = 1
    deriv = _MOTOR_DERIV
    rhs = staticmethod(motor_rhs)

    def __init__(
        self,
        params: DCMotorParams,
        load_torque: float | np.ndarray = 0.0,
        initial_speed: float | np.ndarray = 0.0,
        input_signal: str = "voltage",
    ) -> None:
        self.params = params
        self.load_torque = load_torque
        self.initial_speed = initial_speed
        self.input_signal = input_signal

    def parameter_matrix(self, batch: int) -> np.ndarray:
        """(B, 7) rows of :data:`MOTOR_PLANT_LAYOUT`: the motor's columns, then the load torque."""
        return np.column_stack([self.params.vector(batch), as_batch(self.load_torque, batch, "load_torque")])

    def initial_state(self, batch: int) -> np.ndarray:
        return np.column_stack([as_batch(self.initial_speed, batch, "initial_speed"), np.zeros(batch)])


@njit(cache=True, inline="always")
def bench_motor_rhs(t, x, u, p, out):
    """One motor on the bench, input [V, connected]; with connected = 0 the armature is open.

    connected != 0:  J dw/dt = K_t (V - K_e w) / R_a - B w - tau_load   (as :func:`motor_rhs`)
    connected == 0:  i = 0, so J dw/dt = -B w - tau_load                (seed 001 eq. 7)

    The loop compiler inlines it; :func:`bench_motor_deriv` wraps it for the engine.
    """
    resistance, kt, ke, visc, inertia, vmax, load = p[_R], p[_KT], p[_KE], p[_VISC], p[_J], p[_VMAX], p[_LOAD]
    current = 0.0
    if u[1] != 0.0:
        volts = min(max(u[0], -vmax), vmax)
        current = (volts - ke * x[0]) / resistance
    out[0] = (kt * current - visc * x[0] - load) / inertia
    out[1] = x[0]


def _bench_motor_deriv(t, x, u, p, out):
    """:func:`bench_motor_rhs` as the engine's compiled-function plant derivative."""
    bench_motor_rhs(t, x, u, p, out)


#: The engine's cfunc of :func:`_bench_motor_deriv`, built on first use (``bench_motor_deriv``, ``Plant.deriv``).
_BENCH_MOTOR_DERIV = LazyDeriv(_bench_motor_deriv)


class BenchMotorPlant(MotorPlant):
    """A motor on the identification bench, whose driver can also OPEN the armature circuit.

    Seed 001's run-down test (sec. 2.1, eq. 7) removes the voltage and lets the motor coast with
    no current, J dw/dt + B w = 0. Applying V = 0 through a conducting H-bridge would instead
    short the armature and add the electrical braking K_t K_e / R_a to B. The input signal has two
    components, ``[voltage, connected]``: ``connected`` = 1 drives the motor with ``voltage`` (as
    :class:`MotorPlant`), 0 leaves the armature open (current zero, the voltage ignored).

    Parameters are those of :class:`MotorPlant`; ``input_signal`` defaults to ``"bench_command"``.
    """

    name = "bench_motor"
    input_size = 2
    deriv = _BENCH_MOTOR_DERIV
    rhs = staticmethod(bench_motor_rhs)

    def __init__(
        self,
        params: DCMotorParams,
        load_torque: float | np.ndarray = 0.0,
        initial_speed: float | np.ndarray = 0.0,
        input_signal: str = "bench_command",
    ) -> None:
        super().__init__(params, load_torque=load_torque, initial_speed=initial_speed, input_signal=input_signal)


__getattr__ = deriv_getattr(__name__, motor_deriv=_MOTOR_DERIV, bench_motor_deriv=_BENCH_MOTOR_DERIV)
