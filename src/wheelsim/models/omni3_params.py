"""Parameters of the seed 000 three-wheel omni robot: :class:`Omni3Params` (geometry, mass, the
drive motor, wheel friction, eq. (7) switching) and :class:`Omni3Disturbance` (external world-frame
force and torque), with the documented reference robot.

Both are frozen dataclasses that validate themselves and flatten into the parameter vector the
compiled kernel :func:`wheelsim.models.omni3.omni3_rhs` reads (``vector``: 15 robot columns, then
16 disturbance columns). That layout (field -> column, unit, bounds) is declared once, in
:data:`OMNI3_ROBOT_LAYOUT` and :data:`OMNI3_DISTURBANCE_LAYOUT`: the matrices, the validation, the
kernel's column constants and the YAML schema all read it. The equations they parameterise are in
:mod:`wheelsim.models.omni3`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ._params import Column, ParameterBoundError, ParameterLayout, batch_size_of, require
from .motor import MOTOR_LAYOUT, DCMotorParams

__all__ = [
    "OMNI3_ROBOT_LAYOUT",
    "OMNI3_DISTURBANCE_LAYOUT",
    "OMNI3_PLANT_LAYOUT",
    "DISTURBANCE_COLUMNS",
    "N_ROBOT_PARAMS",
    "N_DISTURBANCE_PARAMS",
    "Omni3Params",
    "Omni3Disturbance",
    "NO_DISTURBANCE",
    "REFERENCE_MOTOR",
    "REFERENCE_OMNI3",
    "REFERENCE_OMNI3_WITH_FRICTION",
]


# ---------------------------------------------------------------------------- layouts
_MOTOR = MOTOR_LAYOUT.prefixed("motor")
#: Columns of :meth:`Omni3Params.vector`, in order. The motor's columns are part of the robot's
#: layout (constants at the wheel shaft, the bounds of :class:`DCMotorParams`).
OMNI3_ROBOT_LAYOUT = ParameterLayout("omni3", [
    Column("mass", "kg", "m, total mass", gt=0),
    Column("yaw_inertia", "kg m^2", "I_v, yaw inertia, rotors excluded", gt=0),
    Column("wheel_radius", "m", "r, wheel radius", gt=0),
    Column("contact_radius_inner", "m", "D_in, contact radius of the inner roller row (seed 000 eq. 7)", gt=0),
    Column("contact_radius_outer", "m", "D_out >= D_in, contact radius of the outer roller row", gt=0),
    Column("contact_switching", "1", "eq. (7) switching on (1) or off (0)", finite=False),
    *_MOTOR.columns,
    Column("wheel_viscous_friction", "N m s/rad", "b_w, viscous friction at each wheel shaft", ge=0),
    Column("wheel_coulomb_friction", "N m", "tau_c, Coulomb friction at each wheel shaft", ge=0),
    Column("coulomb_smoothing", "rad/s", "eps of tau_c tanh(phi' / eps)", gt=0),
], extras=_MOTOR.extras)

_XYZ = (("x", "N"), ("y", "N"), ("z", "N m"))

#: Columns of :meth:`Omni3Disturbance.vector`: the world-frame [F_X, F_Y, tau_z] components of
#: each three-vector field, and the step time.
OMNI3_DISTURBANCE_LAYOUT = ParameterLayout("omni3 disturbance", [
    *(Column("constant", u, f"constant part, {a}", component=k) for k, (a, u) in enumerate(_XYZ)),
    *(Column("step", u, f"step amplitude, {a}", component=k) for k, (a, u) in enumerate(_XYZ)),
    Column("step_time", "s", "t0 of the step"),
    *(Column("sine_amplitude", u, f"sine amplitude, {a}", component=k) for k, (a, u) in enumerate(_XYZ)),
    *(Column("sine_frequency", "Hz", f"sine frequency, {a}", ge=0, component=k) for k, (a, _) in enumerate(_XYZ)),
    *(Column("sine_phase", "rad", f"sine phase, {a}", component=k) for k, (a, _) in enumerate(_XYZ)),
])

#: Column slice of each three-vector field of :data:`OMNI3_DISTURBANCE_LAYOUT`.
DISTURBANCE_COLUMNS = {
    n: slice(OMNI3_DISTURBANCE_LAYOUT.index(f"{n}[0]"), OMNI3_DISTURBANCE_LAYOUT.index(f"{n}[2]") + 1)
    for n in ("constant", "step", "sine_amplitude", "sine_frequency", "sine_phase")
}

#: The columns :class:`~wheelsim.models.omni3.Omni3Plant` hands its kernel: robot, then disturbance.
OMNI3_PLANT_LAYOUT = OMNI3_ROBOT_LAYOUT.then(OMNI3_DISTURBANCE_LAYOUT)

#: Number of columns of :meth:`Omni3Params.vector` and :meth:`Omni3Disturbance.vector`.
N_ROBOT_PARAMS = OMNI3_ROBOT_LAYOUT.size
N_DISTURBANCE_PARAMS = OMNI3_DISTURBANCE_LAYOUT.size


# ---------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Omni3Params:
    """Three-wheel omni robot with dual-row wheels and one DC motor type (module docstring).

    Parameters
    ----------
    mass
        Total mass m [kg] (motors and wheels included).
    yaw_inertia
        I_v, moment of inertia of the whole robot about the vertical axis through its centre
        [kg m^2], rotors excluded (they enter through beta0).
    wheel_radius
        r [m].
    contact_radius_inner, contact_radius_outer
        D_in <= D_out [m]: distance from the robot centre to the contact point when the inner /
        outer roller row touches the ground (seed 000 eq. (7)).
    motor
        The drive motor, constants referred to the wheel shaft (all three wheels alike).
    contact_switching
        True (default): L_i follows eq. (7); False: every L_i is (D_in + D_out) / 2.
    wheel_viscous_friction
        b_w [N m s/rad] at each wheel shaft, on top of the motor's own viscous friction.
    wheel_coulomb_friction
        tau_c [N m] at each wheel shaft.
    coulomb_smoothing
        eps [rad/s] of the smoothed Coulomb law tau_c tanh(phi' / eps).
    source
        Provenance of the numbers.
    """

    mass: float | np.ndarray
    yaw_inertia: float | np.ndarray
    wheel_radius: float | np.ndarray
    contact_radius_inner: float | np.ndarray
    contact_radius_outer: float | np.ndarray
    motor: DCMotorParams
    contact_switching: bool = True
    wheel_viscous_friction: float | np.ndarray = 0.0
    wheel_coulomb_friction: float | np.ndarray = 0.0
    coulomb_smoothing: float | np.ndarray = 0.01
    source: str = ""

    _BODY = (
        "mass",
        "yaw_inertia",
        "wheel_radius",
        "contact_radius_inner",
        "contact_radius_outer",
    )
    _FRICTION = ("wheel_viscous_friction", "wheel_coulomb_friction", "coulomb_smoothing")

    def __post_init__(self) -> None:
        require(isinstance(self.motor, DCMotorParams), "omni3 motor must be a DCMotorParams")
        require(isinstance(self.contact_switching, (bool, np.bool_)), "omni3 contact_switching must be True or False")
        for name in self._BODY + self._FRICTION:
            require(np.ndim(getattr(self, name)) <= 1, f"omni3 {name} must be a scalar or a (B,) array")
        OMNI3_ROBOT_LAYOUT.validate(self)
        ok = np.asarray(np.asarray(self.contact_radius_outer) >= np.asarray(self.contact_radius_inner))
        if not np.all(ok):
            run = None if ok.ndim == 0 else int(np.flatnonzero(~ok)[0])
            outer = np.broadcast_to(np.asarray(self.contact_radius_outer, dtype=float), ok.shape)
            raise ParameterBoundError("omni3", "contact_radius_outer", ">= contact_radius_inner (D_out >= D_in)",
                                      float(outer if run is None else outer[run]), run, "m")
        self.batch_size  # noqa: B018  (raises when per-run fields disagree)

    def _numeric(self) -> list:
        return [getattr(self, n) for n in self._BODY + self._FRICTION] + self.motor._numeric()

    @property
    def batch_size(self) -> int | None:
        """Number of runs implied by per-run fields, None when every field is a scalar."""
        return batch_size_of(self._numeric())

    @property
    def base_radius(self):
        """Mean contact radius (D_in + D_out) / 2 [m]: L_i when switching is off."""
        return 0.5 * (np.asarray(self.contact_radius_inner) + np.asarray(self.contact_radius_outer))

    @property
    def beta0(self):
        """beta0 = n^2 I0 / r^2 = J / r^2 [kg], the rotors' inertia seen at the rim (seed 000)."""
        return np.asarray(self.motor.inertia) / np.asarray(self.wheel_radius) ** 2

    @property
    def beta1(self):
        """beta1 = n^2 (b0 + k_t k_b / R_a) / r^2 [N s/m], motor damping seen at the rim (seed 000)."""
        return np.asarray(self.motor.damping) / np.asarray(self.wheel_radius) ** 2

    @property
    def beta2(self):
        """beta2 = n k_t / (r R_a) [N/V], rim force per volt at stall (seed 000)."""
        mot = self.motor
        return np.asarray(mot.torque_constant) / (np.asarray(self.wheel_radius) * np.asarray(mot.resistance))

    def vector(self, batch: int) -> np.ndarray:
        """(B, 15) matrix in the layout :func:`omni3_deriv` reads (:data:`OMNI3_ROBOT_LAYOUT`).

        Columns: m, I_v, r, D_in, D_out, switching (1/0), R_a, K_t, K_e, B, J, V_max, b_w, tau_c, eps.
        """
        return OMNI3_ROBOT_LAYOUT.matrix(self, batch)


def _axes3(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    require(arr.ndim in (1, 2) and arr.shape[-1] == 3, f"disturbance {name} must have shape (3,) or (B, 3), got {arr.shape}")
    require(np.all(np.isfinite(arr)), f"disturbance {name} must be finite")
    return arr


@dataclass(frozen=True)
class Omni3Disturbance:
    """External force and torque on the robot, WORLD frame, applied at the centre.

    d(t) = constant + step * [t >= step_time] + sine_amplitude * sin(2 pi sine_frequency t + sine_phase)

    component-wise over [F_X (N), F_Y (N), tau_z (N m)]. The three-vector fields are (3,) (the same
    for every run) or (B, 3) (one row per run); ``step_time`` is a scalar or (B,).

    Parameters
    ----------
    constant
        Constant part [N, N, N m].
    step
        Amplitude switched on at ``step_time`` [N, N, N m].
    step_time
        t0 [s] of the step.
    sine_amplitude, sine_frequency, sine_phase
        Sinusoid per component: amplitude [N, N, N m], frequency [Hz], phase [rad].
    """

    constant: tuple | np.ndarray = (0.0, 0.0, 0.0)
    step: tuple | np.ndarray = (0.0, 0.0, 0.0)
    step_time: float | np.ndarray = 0.0
    sine_amplitude: tuple | np.ndarray = (0.0, 0.0, 0.0)
    sine_frequency: tuple | np.ndarray = (0.0, 0.0, 0.0)
    sine_phase: tuple | np.ndarray = (0.0, 0.0, 0.0)

    _VECTORS = ("constant", "step", "sine_amplitude", "sine_frequency", "sine_phase")

    def __post_init__(self) -> None:
        for name in self._VECTORS:
            _axes3(getattr(self, name), name)
        require(np.ndim(self.step_time) <= 1, "disturbance step_time must be a scalar or a (B,) array")
        OMNI3_DISTURBANCE_LAYOUT.validate(self)
        self.batch_size  # noqa: B018

    @property
    def batch_size(self) -> int | None:
        """Runs implied by (B, 3) fields or a (B,) step_time; None when shared by all runs."""
        sizes = {np.asarray(getattr(self, n)).shape[0] for n in self._VECTORS if np.ndim(getattr(self, n)) == 2}
        if np.ndim(self.step_time) == 1:
            sizes.add(np.shape(self.step_time)[0])
        require(len(sizes) <= 1, f"disturbance fields disagree on the batch size: {sorted(sizes)}")
        return sizes.pop() if sizes else None

    def vector(self, batch: int) -> np.ndarray:
        """(B, 16) in :data:`OMNI3_DISTURBANCE_LAYOUT`: constant (3), step (3), step_time, sine
        amplitude (3), frequency (3), phase (3)."""
        return OMNI3_DISTURBANCE_LAYOUT.matrix(self, batch)

    def evaluate(self, t: float, batch: int = 1) -> np.ndarray:
        """d(t) for every run, shape (B, 3), world frame (the kernel computes the same)."""
        v = self.vector(batch)
        c, st, a, f, ph = (v[:, DISTURBANCE_COLUMNS[n]] for n in ("constant", "step", "sine_amplitude", "sine_frequency", "sine_phase"))
        on = (t >= v[:, OMNI3_DISTURBANCE_LAYOUT.index("step_time")]).astype(float)[:, None]
        return c + on * st + a * np.sin(2.0 * np.pi * f * t + ph)


NO_DISTURBANCE = Omni3Disturbance()

#: A datasheet-LIKE small 12 V brushed DC gearmotor. ASSUMPTION, not a transcription of one
#: product's datasheet (seed 000's section-4 numbers are not physical, REFERENCES.md): numbers
#: typical of a 37 mm, ~20 W class motor with a 19:1 spur gearbox. Motor shaft: R_a = 2.5 ohm,
#: k_t = k_b = 0.0185 N m/A = V s/rad (about 516 rpm/V, SI-consistent so k_t = k_b), no-load
#: current 0.15 A at 12 V, whence the no-load speed (12 - 2.5 * 0.15) / 0.0185 = 628 rad/s
#: (6000 rpm) and b0 = k_t I_nl / w_nl = 4.4e-6 N m s/rad (the no-load loss, modelled viscous);
#: I0 = 3.3e-6 kg m^2 rotor plus 0.5e-6 for gears and the 0.15 kg wheel reflected through n^2.
#: At the wheel: stall torque 1.69 N m, no-load speed 33 rad/s (1.65 m/s rim speed on r = 0.05 m).
#: Gear efficiency and armature inductance are neglected, as in seed 000.
REFERENCE_MOTOR = DCMotorParams.from_motor_shaft(
    resistance=2.5,
    torque_constant=0.0185,
    back_emf_constant=0.0185,
    viscous_friction=4.4e-6,
    inertia=3.8e-6,
    gear_ratio=19.0,
    voltage_limit=12.0,
    source="assumed datasheet-like 12 V, 19:1 gearmotor (omni3 module, REFERENCE_MOTOR comment)",
)

#: The reference robot for seed 000 scenarios (ASSUMPTION, REFERENCES.md "use a documented
#: reference robot"): 10 kg, wheels r = 0.05 m, wheel base radius 0.2 m with the contact point
#: 5 mm inside / outside it (D_in = 0.195 m, D_out = 0.205 m, a dual-row wheel about 30 mm wide),
#: I_v = 0.25 kg m^2 (a uniform 10 kg disc of radius 0.224 m), :data:`REFERENCE_MOTOR` on each
#: wheel, switching contact radius on, no wheel friction. Derived: beta0 = 0.549 kg,
#: beta1 = 20.4 N s/m, beta2 = 2.81 N/V; translation time constant
#: (m + 1.5 beta0)/(1.5 beta1) = 0.35 s, rotation (I_v + 3 L^2 beta0)/(3 L^2 beta1) = 0.13 s;
#: 12 V on all three wheels spins it at beta2 u / (beta1 L) = 8.3 rad/s.
REFERENCE_OMNI3 = Omni3Params(
    mass=10.0,
    yaw_inertia=0.25,
    wheel_radius=0.05,
    contact_radius_inner=0.195,
    contact_radius_outer=0.205,
    motor=REFERENCE_MOTOR,
    contact_switching=True,
    source="assumed reference robot (REFERENCES.md seed 000: ~10 kg, r = 0.05 m, L = 0.2 m); see omni3 docs",
)

#: :data:`REFERENCE_OMNI3` with wheel friction (ASSUMPTION): Coulomb 0.05 N m and viscous
#: 2e-3 N m s/rad at each wheel shaft (about 1 N of rolling and gear drag at the rim), eps = 0.01 rad/s.
REFERENCE_OMNI3_WITH_FRICTION = dataclasses.replace(
    REFERENCE_OMNI3,
    wheel_viscous_friction=2e-3,
    wheel_coulomb_friction=0.05,
    coulomb_smoothing=0.01,
    source=REFERENCE_OMNI3.source + "; wheel friction assumed",
)
