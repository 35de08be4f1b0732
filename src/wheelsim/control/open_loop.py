"""Open-loop commands: a constant voltage, the motor bench's driver, a velocity along a path.

Blocks that drive a plant without feedback, all kernel blocks (:mod:`wheelsim.sim.protocols`), so
loops made of them and of other kernel blocks fuse:

* :class:`ConstantVoltage`: the same voltage from t = 0 (seed 001 sec. 3.4: the left motor
  suspended and driven at PWM 225; sec. 3.3: Table 2's open-loop steps);
* :class:`BenchCommand`: seed 001's bench driver (sec. 3.2): a voltage step, held, then removed,
  the armature left open (the run-down of eq. 7) or shorted through the bridge;
* :class:`OpenLoopVelocity`: a body-velocity command v = |p_d'(t)|, Omega = 0 along a reference
  path, with no position feedback (mode 2 of seed 001 Table 3).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..planning.paths import Path as ReferencePath
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec

__all__ = [
    "ConstantVoltage",
    "BenchCommand",
    "OpenLoopVelocity",
    "constant_voltage_kernel",
    "bench_command_kernel",
    "open_loop_velocity_kernel",
]


@njit(cache=True, inline="always")
def constant_voltage_kernel(tick, t, state, params, noise, table, voltage):
    """Kernel of :class:`ConstantVoltage`: V = the run's voltage, params = [V]."""
    voltage[0] = params[0]


class ConstantVoltage(KernelBlockMixin):
    """Writes the same voltage (1,) from t = 0 (open loop, from rest).

    Parameters
    ----------
    voltage
        V [V]: one for every run, or one per run (B,).
    period
        Block period [s].
    output, name
        Bus signal written and block name.
    labels
        Channel label of the output (none by default).
    """

    inputs: tuple[str, ...] = ()
    kernel = staticmethod(constant_voltage_kernel)

    def __init__(self, voltage, period: float, output: str = "voltage", name: str = "voltage_source",
                 labels: tuple[str, ...] = ()) -> None:
        volts = np.asarray(voltage, dtype=float)
        if volts.ndim > 1:
            raise ValueError(f"voltage must be a scalar or one per run (B,), got shape {volts.shape}")
        self.voltage = float(volts) if volts.ndim == 0 else volts.copy()
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.outputs = {output: SignalSpec((1,), "V", tuple(labels))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        volts = np.ascontiguousarray(np.broadcast_to(np.asarray(self.voltage, dtype=float), (batch,))).reshape(batch, 1)
        return KernelSetup(np.zeros((batch, 0)), volts.copy(), {self.output: volts.copy()})


@njit(cache=True, inline="always")
def bench_command_kernel(tick, t, state, params, noise, table, command):
    """Kernel of :class:`BenchCommand` for one run: [V, connected] at this tick.

    on = (n_step <= tick < n_removal); command = [V if on else 0, 1 if on or not armature_open else 0].
    params = [V, n_step, n_removal, armature_open (1 or 0)].
    """
    on = params[1] <= tick < params[2]
    command[0] = params[0] if on else 0.0
    command[1] = 1.0 if (on or params[3] == 0.0) else 0.0


class BenchCommand(KernelBlockMixin):
    """The bench's motor driver as an engine block: a voltage step, then the voltage removed.

    Writes ``[voltage, connected]`` for :class:`~wheelsim.models.motor.BenchMotorPlant`: from
    ``step_time`` to ``removal_time`` the run's own ``voltage`` with the armature connected; before
    and after, 0 V with the armature open (``armature_open=True``, the coasting of seed 001 eq. 7)
    or shorted through the bridge (``armature_open=False``).

    Parameters
    ----------
    voltage
        Step voltage of every run, shape (B,) [V].
    step_time, removal_time
        When the voltage is applied and removed [s]; whole multiples of ``period``.
    period
        Block period [s].

    In a loop it runs its kernel, :func:`bench_command_kernel`.
    """

    inputs: tuple[str, ...] = ()
    kernel = staticmethod(bench_command_kernel)

    def __init__(
        self,
        voltage,
        step_time: float,
        removal_time: float,
        period: float,
        armature_open: bool = True,
        name: str = "bench_driver",
        output: str = "bench_command",
    ) -> None:
        self.voltage = np.asarray(voltage, dtype=float).reshape(-1)
        self.period = float(period)
        self.latency = 0.0
        self.name = name
        self.output = output
        self.armature_open = bool(armature_open)
        self.ticks = []
        for what, value in (("step_time", step_time), ("removal_time", removal_time)):
            n = round(value / self.period)
            if abs(n * self.period - value) > 1e-9 * max(1.0, value):
                raise ValueError(f"{what} = {value!r} s is not a whole multiple of the driver period {period!r} s")
            self.ticks.append(n)
        if not self.ticks[0] < self.ticks[1]:
            raise ValueError("the voltage must be removed after it is applied")
        self.outputs = {output: SignalSpec((2,), "V, 1", ("voltage", "connected"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        """The per-run voltage and the switching ticks (:func:`bench_command_kernel`); before the step, 0 V."""
        if batch != self.voltage.size:
            raise ValueError(f"the driver has {self.voltage.size} voltages for a batch of {batch}")
        params = np.column_stack([self.voltage, np.full(batch, float(self.ticks[0])), np.full(batch, float(self.ticks[1])),
                                  np.full(batch, 1.0 if self.armature_open else 0.0)])
        held = np.zeros((batch, 2))
        held[:, 1] = 0.0 if self.armature_open else 1.0
        return KernelSetup(np.zeros((batch, 0)), np.ascontiguousarray(params), {self.output: held})


@njit(cache=True, inline="always")
def open_loop_velocity_kernel(tick, t, state, params, noise, table, command):
    """Kernel of :class:`OpenLoopVelocity`: [v, Omega] = [|p_d'(t)| (the table row), 0]."""
    command[0] = table[0]
    command[1] = 0.0


class OpenLoopVelocity(KernelBlockMixin):
    """Velocity command without position feedback: v = |p_d'(t)|, Omega = 0.

    Mode 2 of seed 001 Table 3: the robot is pointed along the line and its wheel PI loops follow
    the reference speed; nothing corrects the position. The speed is a known function of time,
    tabulated at the tick times (:meth:`kernel_table`); the same for every run.
    """

    inputs: tuple[str, ...] = ()
    kernel = staticmethod(open_loop_velocity_kernel)
    table_width = 1

    def __init__(self, path: ReferencePath, period: float, output: str = "velocity_command", name: str = "open_loop_command"):
        self.name = name
        self.path = path
        self.period = float(period)
        self.latency = 0.0
        self.output = output
        self.outputs = {output: SignalSpec((2,), "m/s, rad/s", ("v", "omega"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        return KernelSetup(np.zeros((batch, 0)), np.zeros((batch, 0)), {self.output: np.zeros((batch, 2))})

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """|p_d'(t)| at ``times``, (T, 1).

        The velocities come from :meth:`~wheelsim.planning.paths.Path.sample_each`, row i bitwise
        what the path gives at ``float(times[i])`` alone, and each row's norm is taken on its own
        (``np.linalg.norm`` of that (2,) vector), so a row does not depend on how many times are
        asked at once (:mod:`wheelsim.sim.protocols`, ``table``).
        """
        _, velocity = self.path.sample_each(np.asarray(times, dtype=float).reshape(-1))
        return np.array([float(np.linalg.norm(v)) for v in velocity], dtype=float).reshape(-1, 1)
