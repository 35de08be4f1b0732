"""The SSL robot's actuator chain: desired acceleration -> four torques -> four voltages (seed 004 sec. 3.1).

Acceleration to torque, eqs. (9)-(10) with the inverse dynamics of the model
(:mod:`wheelsim.models.ssl4`): the generalised force that gives the robot-frame acceleration a at
the velocity v is Q = M_eff a - m omega [v_y, -v_x, 0] (M_eff includes the rotors' inertia
reflected to the wheels, which dominates), and

    T_set = r_w F_ff Q                                                         (eq. 10)

(F_ff of eq. 9, :func:`~wheelsim.models.ssl4_params.force_feedforward_matrix`, so that
F_c T_set / r_w = Q). If a motor would need more than the current limit, all four torques are
scaled by one factor (the direction of Q is kept).

Torque control per motor, eq. (13):

    U_M = n k_EMF + T_set R_A / k_M + (T_set - k_M i_meas) k_T,

back-EMF compensation from the motor speed n (from the filtered velocity estimate), the static prefilter, and P feedback on
the torque estimated from the measured current; clipped to +-U_max. Every constant here is the
controller's MODEL (nominal), not the simulated robot's.

An addition of ours (``integral=True``, the default): an integral of the torque error,
U_I[n] = U_I[n-1] + k_T T / T_I (T_set - k_M i_meas), clamped to +-U_max. At a 1 kHz sampled loop the
P feedback of eq. (13) can only be as strong as deadbeat (k_T k_M / R_A = a / (1 - a) = 0.31 for the
EC45 flat), so an error in k_EMF leaves 1 / 1.31 of the back-EMF mismatch as a torque proportional to
speed: positive velocity feedback that, at k_EMF 10 % too high, outgrows the acceleration budget and
runs the robot away (measured). The integral removes that steady-state torque error: the "current
loop, not voltage mode" of REFERENCES.md. T_I = a T / 0.25 puts both poles of the sampled current
loop at z = 0.5 (:func:`torque_integral_time`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..models.ssl4_params import SSL4Params, effective_mass_matrix, force_feedforward_matrix, wheel_jacobian
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view

__all__ = ["actuator_row", "ACTUATOR_ROW_SIZE", "inverse_dynamics_run", "AccelerationToTorque",
           "acceleration_to_torque_kernel", "TorqueControl", "torque_control_kernel", "deadbeat_torque_gain",
           "torque_integral_time"]

# actuator row layout: [r_w, m, M_eff (9), F_ff (4 x 3), N (4 x 3) motor speed per body velocity,
#                       k_EMF, R_A, k_M, U_max, I_max]
_RW, _MASS, _MEFF, _FFF, _NMAT = 0, 1, 2, 11, 23
_KE, _RES, _KM, _UMAX, _IMAX = 35, 36, 37, 38, 39
ACTUATOR_ROW_SIZE = 40


def _scalar(value) -> float:
    arr = np.asarray(value, dtype=float)
    if arr.ndim:
        raise ValueError("the controller's model is one robot (scalars), not a per-run batch")
    return float(arr)


def actuator_row(model: SSL4Params) -> np.ndarray:
    """The controller's model of the robot as one parameter row (layout in the module source)."""
    m = model.motor
    speeds = _scalar(model.gear_ratio) * wheel_jacobian(model) / _scalar(model.wheel_radius)
    row = np.concatenate([
        [_scalar(model.wheel_radius), _scalar(model.mass)],
        effective_mass_matrix(model).ravel(),
        force_feedforward_matrix(model).ravel(),
        speeds.ravel(),
        [_scalar(m.back_emf_constant), _scalar(m.resistance), _scalar(m.torque_constant), _scalar(m.voltage_limit),
         _scalar(m.current_limit)],
    ])
    assert row.size == ACTUATOR_ROW_SIZE
    return row


@njit(cache=True, inline="always")
def inverse_dynamics_run(ax, ay, aw, vx, vy, w, row, offset, torque):
    """torque (4,) = r_w F_ff (M_eff a - m omega [v_y, -v_x, 0]) (eq. 10); ``row`` the actuator row at ``offset``."""
    meff = matrix_view(row, offset + _MEFF, 3, 3)
    fff = matrix_view(row, offset + _FFF, 4, 3)
    mass = row[offset + _MASS]
    q0 = meff[0, 0] * ax + meff[0, 1] * ay + meff[0, 2] * aw - mass * w * vy
    q1 = meff[1, 0] * ax + meff[1, 1] * ay + meff[1, 2] * aw + mass * w * vx
    q2 = meff[2, 0] * ax + meff[2, 1] * ay + meff[2, 2] * aw
    rw = row[offset + _RW]
    for k in range(4):
        torque[k] = rw * (fff[k, 0] * q0 + fff[k, 1] * q1 + fff[k, 2] * q2)


@njit(cache=True, inline="always")
def acceleration_to_torque_kernel(tick, t, state, params, noise, table, accel, velocity, torque):
    """Kernel of :class:`AccelerationToTorque`: eq. (10) then one common scale to the current limit.

    params = actuator row; velocity may be unwired (then v = 0 in the Coriolis term).
    """
    if velocity.shape[0] > 0:
        vx, vy, w = velocity[0], velocity[1], velocity[2]
    else:
        vx, vy, w = 0.0, 0.0, 0.0
    inverse_dynamics_run(accel[0], accel[1], accel[2], vx, vy, w, params, 0, torque)
    limit = params[_KM] * params[_IMAX]
    peak = 0.0
    for k in range(4):
        peak = max(peak, abs(torque[k]))
    if peak > limit:
        scale = limit / peak
        for k in range(4):
            torque[k] *= scale


class AccelerationToTorque(KernelBlockMixin):
    """Desired robot-frame acceleration [a_x, a_y, omega'] -> four motor torques (module docstring).

    Parameters
    ----------
    model
        The controller's model of the robot.
    period
        [s].
    accel, velocity, output
        Bus signals (``velocity`` the estimate for the Coriolis term; None: leave it out).
    """

    kernel = staticmethod(acceleration_to_torque_kernel)

    def __init__(self, model: SSL4Params, period: float, accel: str = "accel_command",
                 velocity: str | None = "velocity_estimate", output: str = "torque_set",
                 name: str = "acceleration_to_torque") -> None:
        self.name, self.period, self.latency = name, float(period), 0.0
        self.row = actuator_row(model)
        self._kernel_inputs = (accel, velocity)
        self.inputs = tuple(s for s in (accel, velocity) if s is not None)
        self.input_shapes = {accel: (3,), **({velocity: (3,)} if velocity else {})}
        self.output = output
        self.outputs = {output: SignalSpec((4,), "N m", ("T_1", "T_2", "T_3", "T_4"))}

    @property
    def kernel_inputs(self):
        return self._kernel_inputs

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.tile(self.row, (batch, 1)), {self.output: np.zeros((batch, 4))})


def deadbeat_torque_gain(model: SSL4Params, period: float) -> float:
    """k_T that places the sampled current loop's pole at 0 (deadbeat) on the model.

    With the back-EMF compensated, the armature sampled with a zero-order hold is
    i[n+1] = a i[n] + (1 - a) U[n] / R_A, a = exp(-R_A T / L); eq. (13)'s feedback term gives the
    pole a - (1 - a) k_T k_M / R_A, zero for k_T = a R_A / ((1 - a) k_M) [V / (N m)].
    """
    m = model.motor
    a = np.exp(-_scalar(m.resistance) * period / _scalar(m.inductance))
    return float(a * _scalar(m.resistance) / ((1.0 - a) * _scalar(m.torque_constant)))


def torque_integral_time(model: SSL4Params, period: float) -> float:
    """T_I [s] that, with the deadbeat k_T, puts both poles of the sampled current loop at z = 0.5.

    With the deadbeat P term the loop on (i, U_I) has the characteristic polynomial z^2 - z + a T / T_I
    (a = exp(-R_A T / L)); a T / T_I = 1/4 gives the double root 1/2.
    """
    m = model.motor
    a = np.exp(-_scalar(m.resistance) * period / _scalar(m.inductance))
    return float(4.0 * a * period)


@njit(cache=True, inline="always")
def torque_control_kernel(tick, t, state, params, noise, table, torque_set, velocity, x, voltage):
    """Kernel of :class:`TorqueControl`, eq. (13) per motor plus the optional integral (module docstring).

    params = [k_EMF, R_A, k_M, k_T, U_max, current index, k_T T / T_I (0: none), N (4 x 3)];
    state = [U_I (4)]. The motor speeds n = N v come from the velocity estimate ``velocity``
    (N = R_G G / r_w); ``x`` is the plant state, whose currents from ``current index`` on are what
    the current sensors read.
    """
    ke, res, km, kt, umax = params[0], params[1], params[2], params[3], params[4]
    first = int(params[5])
    ki = params[6]
    nmat = matrix_view(params, 7, 4, 3)
    for k in range(4):
        tset = torque_set[k]
        n = nmat[k, 0] * velocity[0] + nmat[k, 1] * velocity[1] + nmat[k, 2] * velocity[2]
        err = tset - km * x[first + k]
        state[k] = min(max(state[k] + ki * err, -umax), umax)
        u = n * ke + tset * res / km + err * kt + state[k]
        voltage[k] = min(max(u, -umax), umax)


class TorqueControl(KernelBlockMixin):
    """Per-motor torque control of eq. (13) (module docstring); writes the four voltages.

    Parameters
    ----------
    model
        The controller's motor model (R_A, k_M, k_EMF, U_max) and gear.
    period
        [s].
    gain
        k_T [V / (N m)]; default :func:`deadbeat_torque_gain`.
    back_emf_compensation
        Include n k_EMF (default) or not.
    integral
        Add the torque-error integral (module docstring) with T_I = :func:`torque_integral_time`.
    torque_set, velocity, output
        Bus signals; the motor speeds for the back-EMF term come from the velocity estimate
        (the raw Hall speed at 1 kHz is quantised to 131 rad/s of motor speed, 3.3 V of back-EMF),
        the currents from the plant state (states 6-9 of the SSL plant).
    """

    kernel = staticmethod(torque_control_kernel)

    def __init__(self, model: SSL4Params, period: float, gain: float | None = None, back_emf_compensation: bool = True,
                 torque_set: str = "torque_set", velocity: str = "velocity_estimate", output: str = "voltage",
                 name: str = "torque_control", current_state: int = 6, integral: bool = True) -> None:
        self.name, self.period, self.latency = name, float(period), 0.0
        self.gain = deadbeat_torque_gain(model, period) if gain is None else float(gain)
        if not self.gain >= 0:
            raise ValueError("torque control gain k_T must be >= 0")
        m = model.motor
        ke = _scalar(m.back_emf_constant) if back_emf_compensation else 0.0
        speeds = _scalar(model.gear_ratio) * wheel_jacobian(model) / _scalar(model.wheel_radius)
        self.integral = bool(integral)
        ki = self.gain * period / torque_integral_time(model, period) if self.integral else 0.0
        self.row = np.concatenate([[ke, _scalar(m.resistance), _scalar(m.torque_constant), self.gain,
                                    _scalar(m.voltage_limit), float(current_state), ki], speeds.ravel()])
        self.inputs = (torque_set, velocity, "state")
        self.input_shapes = {torque_set: (4,), velocity: (3,), "state": (current_state + 4,)}
        self.output = output
        self.outputs = {output: SignalSpec((4,), "V", ("U_1", "U_2", "U_3", "U_4"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 4)), np.tile(self.row, (batch, 1)), {self.output: np.zeros((batch, 4))})
