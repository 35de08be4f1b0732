"""The benchmarked closed loop, built three ways: wheelsim, a naive numpy loop, python-control.

The loop is seed 001's trajectory tracking (Fig. 5): Hall encoders on both wheels -> odometry ->
Martins tanh controller on the point a ahead of the axle -> inverse kinematics to wheel-speed
references -> PI speed controllers with conditional-integration anti-windup -> wheel voltages of
the motor-driven differential drive, integrated with RK4 at dt = 1 ms. All discrete blocks run
every T_s (10 ms here), and hold their outputs in between.

* :func:`build_wheelsim` assembles it from wheelsim's public API (the thing being measured); every
  block has a kernel, so by default the loop compiler fuses it into one numba call, and
  ``path="python"`` gives the Python engine for comparison.
* :func:`naive_numpy` re-implements every equation in plain numpy on (B, n) arrays and steps it
  with a Python loop over the plant steps: what one writes without a simulation framework.
* :func:`python_control` models the plant as a ``control.nlsys`` and, because python-control has
  no sampled-data (mixed continuous/discrete) simulation, calls ``control.input_output_response``
  once per controller period with the voltage held over it (zero-order hold); between calls the
  same numpy controllers as :func:`naive_numpy` run. That is how a python-control user simulates
  a digital controller around a continuous plant. The integration is scipy's adaptive RK45 (the
  python-control default method) at tight tolerances, so it is compared on accuracy, not on
  method: python-control offers no fixed-step RK4.

The peers read the robot's parameters by field name from the same
:class:`~wheelsim.models.differential.DifferentialDriveParams`, not from wheelsim's packed parameter
vector, so a layout mistake in the kernel would show up as a disagreement.

The numpy expressions are written in the same floating-point evaluation order as wheelsim's
compiled kernels. That matters for one reason: the encoder takes ``floor`` of the wheel angle, so a
last-bit difference right at a pulse edge flips one count (a 1.6 rad/s jump of the measured speed
at T_s = 10 ms), and two otherwise equal simulations part ways. With the same order the results
agree to rounding, and the agreement test can be tight.

This module is a plain file (``benchmarks`` is not a package): import it by path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wheelsim.control.kinematic import MartinsTanhController, WheelSpeedReference
from wheelsim.control.pi import PIController, direct_synthesis
from wheelsim.estimation.odometry import Odometry
from wheelsim.models.differential import SEED001_ROBOT, DifferentialDriveParams, DifferentialDrivePlant
from wheelsim.planning.paths import Line, Path
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sim import Simulator

__all__ = ["Loop", "seed001_loop", "build_wheelsim", "naive_numpy", "python_control", "STATE_NAMES"]

STATE_NAMES = ("x", "y", "theta", "v", "omega", "phi_right", "phi_left")


@dataclass(frozen=True)
class Loop:
    """Everything that defines one closed-loop scenario (shared by wheelsim and the peers)."""

    robot: DifferentialDriveParams
    path: Path
    initial_pose: tuple[float, float, float]
    handle: float  # a [m]
    gains: tuple[float, float]  # (k_x, k_y) [1/s]
    saturation: tuple[float, float]  # (l_x, l_y) [m/s]
    kp: float  # PI gain [V / (rad/s)]
    ti: float  # PI integral time [s]
    voltage_limit: float  # PI output saturation [V]
    nominal_radius: float  # wheel radius the firmware assumes [m]
    nominal_track: float  # track the firmware assumes [m]
    gear_ratio: float
    pulses_per_rev: int
    controller_period: float  # T_s [s]
    dt: float  # plant step [s]
    duration: float  # simulated time [s]
    record_period: float  # [s]

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def control_every(self) -> int:
        return int(round(self.controller_period / self.dt))

    @property
    def record_every(self) -> int:
        return int(round(self.record_period / self.dt))


def seed001_loop(
    duration: float = 10.0,
    controller_period: float = 0.01,
    dt: float = 1e-3,
    robot: DifferentialDriveParams = SEED001_ROBOT,
    initial_pose=(0.0, 0.0, 0.0),
    path: Path | None = None,
) -> Loop:
    """Seed 001's tracking loop with the PI tuned by direct synthesis (T_c = 1 s).

    The PI is tuned on the nominal robot: each wheel's motor sees its own inertia plus half the
    body mass at the wheel rim, J_eff = J + m r^2 / 2, with the motor's damping and DC gain.
    """
    nominal = SEED001_ROBOT
    motor = nominal.motor_left
    r = float(nominal.wheel_radius_left)
    j_eff = motor.inertia + nominal.mass * r**2 / 2
    kp, ti = direct_synthesis(motor.dc_gain, j_eff / motor.damping, 1.0)
    a = 0.1
    return Loop(
        robot=robot,
        path=path if path is not None else Line((a, 0.0), (2.0 + a, 0.0), 0.1, 0.05),
        initial_pose=tuple(float(v) for v in initial_pose),
        handle=a,
        gains=(1.0, 1.0),
        saturation=(0.1, 0.1),
        kp=float(kp),
        ti=float(ti),
        voltage_limit=float(motor.voltage_limit),
        nominal_radius=r,
        nominal_track=float(nominal.track),
        gear_ratio=float(motor.gear_ratio),
        pulses_per_rev=6,
        controller_period=float(controller_period),
        dt=float(dt),
        duration=float(duration),
        record_period=float(controller_period),
    )


# ---------------------------------------------------------------------------------------- wheelsim
def build_wheelsim(loop: Loop, path: str = "auto") -> Simulator:
    """The loop as a wheelsim :class:`~wheelsim.sim.Simulator` (public API only).

    ``path`` is the Simulator's: ``"auto"`` (what a user gets) fuses the loop, since every block
    has a kernel; ``"python"`` steps the blocks from the Python engine.
    """
    ts = loop.controller_period
    blocks = [
        HallEncoder(ts, gear_ratio=loop.gear_ratio, pulses_per_rev=loop.pulses_per_rev),
        Odometry(loop.nominal_radius, loop.nominal_track, ts, loop.initial_pose),
        MartinsTanhController(loop.path, loop.handle, loop.gains, loop.saturation, ts),
        WheelSpeedReference(loop.nominal_radius, loop.nominal_track, ts),
        PIController(loop.kp, loop.ti, ts, loop.voltage_limit),
    ]
    plant = DifferentialDrivePlant(loop.robot, initial_pose=loop.initial_pose)
    return Simulator(plant, blocks, dt=loop.dt, duration=loop.duration, record_period=loop.record_period, path=path)


# ------------------------------------------------------------------------------- shared numpy pieces
class _PlantParams:
    """The robot's constants as (B,) arrays, read by field name."""

    def __init__(self, robot: DifferentialDriveParams, batch: int) -> None:
        def col(value) -> np.ndarray:
            return np.array(np.broadcast_to(np.asarray(value, dtype=float), (batch,)))

        self.mass = col(robot.mass)
        self.yaw_inertia = col(robot.yaw_inertia)
        self.r_r = col(robot.wheel_radius_right)
        self.r_l = col(robot.wheel_radius_left)
        self.track = col(robot.track)
        mr, ml = robot.motor_right, robot.motor_left
        self.ra_r, self.kt_r, self.ke_r = col(mr.resistance), col(mr.torque_constant), col(mr.back_emf_constant)
        self.b_r, self.j_r, self.vmax_r = col(mr.viscous_friction), col(mr.inertia), col(mr.voltage_limit)
        self.ra_l, self.kt_l, self.ke_l = col(ml.resistance), col(ml.torque_constant), col(ml.back_emf_constant)
        self.b_l, self.j_l, self.vmax_l = col(ml.viscous_friction), col(ml.inertia), col(ml.voltage_limit)

    def scalars(self, b: int = 0) -> dict[str, float]:
        return {name: float(value[b]) for name, value in vars(self).items()}


def _deriv_numpy(x: np.ndarray, u: np.ndarray, q: _PlantParams) -> np.ndarray:
    """dx/dt of the motor-driven differential drive for all runs; x (B, 7), u (B, 2)."""
    theta, v, omega = x[:, 2], x[:, 3], x[:, 4]
    # no-slip: wheel speeds from the body velocities
    w_r = (v + 0.5 * q.track * omega) / q.r_r
    w_l = (v - 0.5 * q.track * omega) / q.r_l
    # the driver clips the armature voltage; motor torque at the wheel shaft
    volt_r = np.minimum(np.maximum(u[:, 0], -q.vmax_r), q.vmax_r)
    volt_l = np.minimum(np.maximum(u[:, 1], -q.vmax_l), q.vmax_l)
    tau_r = q.kt_r * (volt_r - q.ke_r * w_r) / q.ra_r - q.b_r * w_r
    tau_l = q.kt_l * (volt_l - q.ke_l * w_l) / q.ra_l - q.b_l * w_l
    # 2x2 mass matrix in (v, Omega) with the wheel inertias reflected through the radii
    jr = q.j_r / (q.r_r * q.r_r)
    jl = q.j_l / (q.r_l * q.r_l)
    m11 = q.mass + jr + jl
    m12 = 0.5 * q.track * (jr - jl)
    m22 = q.yaw_inertia + 0.25 * q.track * q.track * (jr + jl)
    force = tau_r / q.r_r + tau_l / q.r_l
    torque = 0.5 * q.track * (tau_r / q.r_r - tau_l / q.r_l)
    det = m11 * m22 - m12 * m12
    dx = np.empty_like(x)
    dx[:, 0] = v * np.cos(theta)
    dx[:, 1] = v * np.sin(theta)
    dx[:, 2] = omega
    dx[:, 3] = (m22 * force - m12 * torque) / det
    dx[:, 4] = (m11 * torque - m12 * force) / det
    dx[:, 5] = w_r
    dx[:, 6] = w_l
    return dx


class _Controllers:
    """Encoder, odometry, Martins tanh law, inverse kinematics and PI, as one numpy object."""

    def __init__(self, loop: Loop, batch: int) -> None:
        self.loop = loop
        self.ts = loop.controller_period
        self.pulses_per_wheel_rev = loop.pulses_per_rev * loop.gear_ratio
        self.last_counts: np.ndarray | None = None
        self.pose = np.array(np.broadcast_to(np.asarray(loop.initial_pose, dtype=float), (batch, 3)))
        self.integral = np.zeros((batch, 2))

    def step(self, t: float, x: np.ndarray) -> np.ndarray:
        """Run every block once at time t on the true state x (B, 7); return the voltages (B, 2)."""
        lp, ts = self.loop, self.ts
        # Hall encoder: signed pulse count on each motor shaft, speed from the count difference
        counts = np.floor(x[:, 5:7] * self.pulses_per_wheel_rev / (2 * np.pi))
        if self.last_counts is None:
            self.last_counts = counts
        measured = (counts - self.last_counts) * (2 * np.pi / (self.pulses_per_wheel_rev * ts))
        self.last_counts = counts
        # odometry with the nominal geometry, heading at mid-step
        r, d = lp.nominal_radius, lp.nominal_track
        v = (r * measured[:, 0] + r * measured[:, 1]) / 2.0
        om = (r * measured[:, 0] - r * measured[:, 1]) / d
        dth = om * ts
        mid = self.pose[:, 2] + 0.5 * dth
        self.pose[:, 0] += v * ts * np.cos(mid)
        self.pose[:, 1] += v * ts * np.sin(mid)
        self.pose[:, 2] += dth
        # Martins tanh law on the point a ahead of the axle
        href = np.asarray(lp.path.position(t), dtype=float)
        hdot = np.asarray(lp.path.velocity(t), dtype=float)
        a = lp.handle
        (kx, ky), (lx, ly) = lp.gains, lp.saturation
        c, s = np.cos(self.pose[:, 2]), np.sin(self.pose[:, 2])
        ex = href[0] - (self.pose[:, 0] + a * c)
        ey = href[1] - (self.pose[:, 1] + a * s)
        ux = hdot[0] + lx * np.tanh(kx * ex / lx)
        uy = hdot[1] + ly * np.tanh(ky * ey / ly)
        v_ref = c * ux + s * uy
        om_ref = (-s * ux + c * uy) / a
        # wheel-speed references (inverse kinematics, nominal geometry)
        ref = np.column_stack([(v_ref + om_ref * d / 2.0) / r, (v_ref - om_ref * d / 2.0) / r])
        # PI with conditional integration
        err = ref - measured
        prop = lp.kp * err
        integ = self.integral + lp.kp * ts * err / lp.ti
        raw = prop + integ
        lim = lp.voltage_limit
        hold = ((raw > lim) & (err > 0.0)) | ((raw < -lim) & (err < 0.0))
        integ = np.where(hold, self.integral, integ)
        self.integral = integ
        return np.minimum(np.maximum(prop + integ, -lim), lim)


# ------------------------------------------------------------------------------------ naive numpy
def naive_numpy(loop: Loop, batch: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Simulate ``batch`` identical runs with a Python loop over plant steps, numpy on (B, 7).

    Returns (time (T,), state (B, T, 7)) at the record times, like wheelsim's ``Result``.
    """
    q = _PlantParams(loop.robot, batch)
    ctl = _Controllers(loop, batch)
    dt, n, every, rec = loop.dt, loop.n_steps, loop.control_every, loop.record_every
    x = np.zeros((batch, 7))
    x[:, :3] = loop.initial_pose
    out = np.full((batch, n // rec + 1, 7), np.nan)
    out[:, 0] = x
    u = np.zeros((batch, 2))
    half, sixth = 0.5 * dt, dt / 6.0
    for k in range(n):
        if k % every == 0:
            u = ctl.step(k * dt, x)
        # classical RK4, input held
        k1 = _deriv_numpy(x, u, q)
        k2 = _deriv_numpy(x + half * k1, u, q)
        k3 = _deriv_numpy(x + half * k2, u, q)
        k4 = _deriv_numpy(x + dt * k3, u, q)
        x = x + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if (k + 1) % rec == 0:
            out[:, (k + 1) // rec] = x
    return np.arange(n // rec + 1) * (rec * dt), out


# --------------------------------------------------------------------------------- python-control
def make_nlsys(loop: Loop):
    """The plant as a python-control ``nlsys``: inputs [V_R, V_L], states = outputs = the 7 states.

    The right-hand side is a plain Python function on scalars (``math``), as a python-control user
    would write it; it evaluates the same equations as :func:`_deriv_numpy`.
    """
    import control

    q = _PlantParams(loop.robot, 1).scalars()
    jr = q["j_r"] / (q["r_r"] * q["r_r"])
    jl = q["j_l"] / (q["r_l"] * q["r_l"])
    half_track = 0.5 * q["track"]

    def update(t, x, u, params):
        theta, v, omega = x[2], x[3], x[4]
        w_r = (v + half_track * omega) / q["r_r"]
        w_l = (v - half_track * omega) / q["r_l"]
        volt_r = min(max(u[0], -q["vmax_r"]), q["vmax_r"])
        volt_l = min(max(u[1], -q["vmax_l"]), q["vmax_l"])
        tau_r = q["kt_r"] * (volt_r - q["ke_r"] * w_r) / q["ra_r"] - q["b_r"] * w_r
        tau_l = q["kt_l"] * (volt_l - q["ke_l"] * w_l) / q["ra_l"] - q["b_l"] * w_l
        m11 = q["mass"] + jr + jl
        m12 = half_track * (jr - jl)
        m22 = q["yaw_inertia"] + 0.25 * q["track"] * q["track"] * (jr + jl)
        force = tau_r / q["r_r"] + tau_l / q["r_l"]
        torque = half_track * (tau_r / q["r_r"] - tau_l / q["r_l"])
        det = m11 * m22 - m12 * m12
        return np.array(
            [
                v * math.cos(theta),
                v * math.sin(theta),
                omega,
                (m22 * force - m12 * torque) / det,
                (m11 * torque - m12 * force) / det,
                w_r,
                w_l,
            ]
        )

    return control.nlsys(update, None, inputs=["V_R", "V_L"], states=list(STATE_NAMES), name="diffdrive")


def python_control(
    loop: Loop, rtol: float = 1e-9, atol: float = 1e-11, method: str = "RK45"
) -> tuple[np.ndarray, np.ndarray]:
    """Sampled-data loop: one ``input_output_response`` per controller period, voltage held.

    Returns (time (T,), state (1, T, 7)) at the controller ticks (``loop.record_period`` must equal
    ``loop.controller_period``). ``rtol``/``atol`` go to ``scipy.integrate.solve_ivp``.
    """
    import control

    if loop.record_every != loop.control_every:
        raise ValueError("the python-control peer records at the controller ticks only")
    plant = make_nlsys(loop)
    ctl = _Controllers(loop, 1)
    ts = loop.controller_period
    n_ticks = loop.n_steps // loop.control_every
    x = np.zeros(7)
    x[:3] = loop.initial_pose
    out = np.full((1, n_ticks + 1, 7), np.nan)
    out[0, 0] = x
    ivp = {"rtol": rtol, "atol": atol}
    for j in range(n_ticks):
        t0 = j * ts
        u = ctl.step(t0, x[None, :])[0]
        resp = control.input_output_response(
            plant,
            np.array([t0, t0 + ts]),
            np.column_stack([u, u]),
            x,
            solve_ivp_method=method,
            solve_ivp_kwargs=ivp,
        )
        x = np.array(resp.states[:, -1])
        out[0, j + 1] = x
    return np.arange(n_ticks + 1) * ts, out
