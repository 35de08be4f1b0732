"""Parameters of the seed 000 three-wheel omni robot: :class:`Omni3Params` (geometry, mass, the
drive motor, wheel friction, eq. (7) switching) and :class:`Omni3Disturbance` (external world-frame
force and torque), with the documented reference robot.

Both are frozen dataclasses that validate themselves and flatten into the parameter vector the
compiled kernel :func:`wheelsim.models.omni3.omni3_rhs` reads (``vector``: 15 robot columns, then
16 disturbance columns). The equations they parameterise are in :mod:`wheelsim.models.omni3`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ._params import as_batch, batch_size_of, require
from .motor import DCMotorParams

__all__ = [
    "N_ROBOT_PARAMS",
    "N_DISTURBANCE_PARAMS",
    "Omni3Params",
    "Omni3Disturbance",
    "NO_DISTURBANCE",
    "REFERENCE_MOTOR",
    "REFERENCE_OMNI3",
    "REFERENCE_OMNI3_WITH_FRICTION",
]


#: Number of columns of :meth:`Omni3Params.vector` and :meth:`Omni3Disturbance.vector`.
N_ROBOT_PARAMS = 15
N_DISTURBANCE_PARAMS = 16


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
        require(np.asarray(self.mass) > 0, "omni3 mass must be positive")
        require(np.asarray(self.yaw_inertia) > 0, "omni3 yaw_inertia must be positive")
        require(np.asarray(self.wheel_radius) > 0, "omni3 wheel_radius must be positive")
        require(np.asarray(self.contact_radius_inner) > 0, "omni3 contact_radius_inner (D_in) must be positive")
        require(
            np.asarray(self.contact_radius_outer) >= np.asarray(self.contact_radius_inner),
            "omni3 contact_radius_outer (D_out) must be at least contact_radius_inner (D_in)",
        )
        require(np.asarray(self.wheel_viscous_friction) >= 0, "omni3 wheel_viscous_friction must be non-negative")
        require(np.asarray(self.wheel_coulomb_friction) >= 0, "omni3 wheel_coulomb_friction must be non-negative")
        require(np.asarray(self.coulomb_smoothing) > 0, "omni3 coulomb_smoothing must be positive")
        require(isinstance(self.motor, DCMotorParams), "omni3 motor must be a DCMotorParams")
        require(isinstance(self.contact_switching, (bool, np.bool_)), "omni3 contact_switching must be True or False")
        for name in self._BODY + self._FRICTION:
            require(np.ndim(getattr(self, name)) <= 1, f"omni3 {name} must be a scalar or a (B,) array")
            require(np.all(np.isfinite(getattr(self, name))), f"omni3 {name} must be finite")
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
        """(B, 15) matrix in the layout :func:`omni3_deriv` reads.

        Columns: m, I_v, r, D_in, D_out, switching (1/0), R_a, K_t, K_e, B, J, V_max, b_w, tau_c, eps.
        """
        mot = self.motor
        cols = [as_batch(getattr(self, n), batch, n) for n in self._BODY]
        cols.append(np.full(batch, 1.0 if self.contact_switching else 0.0))
        cols += [
            as_batch(getattr(mot, n), batch, n)
            for n in ("resistance", "torque_constant", "back_emf_constant", "viscous_friction", "inertia", "voltage_limit")
        ]
        cols += [as_batch(getattr(self, n), batch, n) for n in self._FRICTION]
        return np.column_stack(cols)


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
        require(np.all(_axes3(self.sine_frequency, "sine_frequency") >= 0), "disturbance sine_frequency must be non-negative")
        require(np.ndim(self.step_time) <= 1, "disturbance step_time must be a scalar or a (B,) array")
        require(np.all(np.isfinite(self.step_time)), "disturbance step_time must be finite")
        self.batch_size  # noqa: B018

    @property
    def batch_size(self) -> int | None:
        """Runs implied by (B, 3) fields or a (B,) step_time; None when shared by all runs."""
        sizes = {np.asarray(getattr(self, n)).shape[0] for n in self._VECTORS if np.ndim(getattr(self, n)) == 2}
        if np.ndim(self.step_time) == 1:
            sizes.add(np.shape(self.step_time)[0])
        require(len(sizes) <= 1, f"disturbance fields disagree on the batch size: {sorted(sizes)}")
        return sizes.pop() if sizes else None

    def _rows(self, name: str, batch: int) -> np.ndarray:
        arr = _axes3(getattr(self, name), name)
        if arr.ndim == 2 and arr.shape[0] != batch:
            raise ModelError(f"disturbance {name!r} has shape {arr.shape}; expected (3,) or ({batch}, 3)")
        return np.array(np.broadcast_to(arr, (batch, 3)))

    def vector(self, batch: int) -> np.ndarray:
        """(B, 16): constant (3), step (3), step_time, sine amplitude (3), frequency (3), phase (3)."""
        return np.column_stack(
            [
                self._rows("constant", batch),
                self._rows("step", batch),
                as_batch(self.step_time, batch, "step_time"),
                self._rows("sine_amplitude", batch),
                self._rows("sine_frequency", batch),
                self._rows("sine_phase", batch),
            ]
        )

    def evaluate(self, t: float, batch: int = 1) -> np.ndarray:
        """d(t) for every run, shape (B, 3), world frame (the kernel computes the same)."""
        v = self.vector(batch)
        on = (t >= v[:, 6]).astype(float)[:, None]
        return v[:, 0:3] + on * v[:, 3:6] + v[:, 7:10] * np.sin(2.0 * np.pi * v[:, 10:13] * t + v[:, 13:16])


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
