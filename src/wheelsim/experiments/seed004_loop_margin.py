"""Seed 004: the feedback loop's phase margin measured on the SIMULATED loop, not on its linear model.

The feedback gains of :mod:`wheelsim.experiments.seed004_velocity_loop` are tuned to a 45 deg phase
margin on a linear sampled model of one axis (:func:`~wheelsim.control.ssl4_state_controller.tune_bandwidth`),
which leaves out the Hall quantisation, the noise, the coupling of the axes and the nonlinear limits.
Here the margin is identified on the simulated feedback-only loop as it runs, with all of them,
by the classical injection experiment: a sine d = A sin(w t) is added to the state controller's
output c (the acceleration command) on one axis, so the actuator chain receives u = c + d, while
the robot holds a constant reference speed (which dithers the Hall quantisation). Broken at that
point the loop gives C = -L U at the injected frequency, so the loop gain is

    L(j w) = -C(w) / U(w),

C and U the Fourier coefficients of c and u at w over a whole number of periods after the
transient. Over a grid of frequencies around the linear model's crossover, |L| = 1 is located by
log-linear interpolation and the measured phase margin is 180 deg + arg L there, as
:func:`~wheelsim.control.ssl4_state_controller.phase_margin` does on the model.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..control.ssl4_actuation import AccelerationToTorque
from ..control.ssl4_state_controller import axis_open_loop
from ..models.ssl4 import SSL4Plant
from ..models.ssl4_params import SSL4Params
from ..planning.setpoints import Setpoint
from ..sim import Simulator
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from .seed004_velocity_loop import FeedbackDesign, LoopSettings, axis_loops, design_feedback, velocity_blocks

__all__ = ["SineInjection", "injection_kernel", "measure_loop_gain", "crossover_margin", "model_loop_gain",
           "simulated_margins", "factor_key"]


@njit(cache=True, inline="always")
def injection_kernel(tick, t, state, params, noise, table, accel, out):
    """Kernel of :class:`SineInjection`: out = accel + A sin(w t) on axis k; params = [A, w, k]."""
    axis = int(params[2])
    for i in range(3):
        out[i] = accel[i]
    out[axis] += params[0] * np.sin(params[1] * t)


class SineInjection(KernelBlockMixin):
    """Adds A sin(w t) to one axis of the acceleration command, per run (w and the axis per run).

    Parameters
    ----------
    amplitude
        A [m/s^2 or rad/s^2].
    frequencies, axes
        (B,) w [rad/s] and axis index (0 x, 1 y, 2 omega) of every run.
    period
        Tick period [s].
    """

    kernel = staticmethod(injection_kernel)

    def __init__(self, amplitude: float, frequencies, axes, period: float, accel: str = "accel_command",
                 output: str = "accel_injected", name: str = "injection") -> None:
        self.w = np.asarray(frequencies, float)
        self.axes = np.asarray(axes, int)
        if self.w.shape != self.axes.shape or self.w.ndim != 1 or np.any(self.w <= 0):
            raise ValueError("injection: one positive frequency and one axis per run")
        if np.any((self.axes < 0) | (self.axes > 2)):
            raise ValueError("injection: axes must be 0 (x), 1 (y) or 2 (omega)")
        self.amplitude = float(amplitude)
        self.name, self.period, self.latency = name, float(period), 0.0
        self.inputs = (accel,)
        self.input_shapes = {accel: (3,)}
        self.output = output
        self.outputs = {output: SignalSpec((3,), "m/s^2, m/s^2, rad/s^2", ("a_x", "a_y", "alpha"))}

    def kernel_setup(self, batch: int) -> KernelSetup:
        if batch != self.w.size:
            raise ValueError(f"injection was built for {self.w.size} runs, not {batch}")
        params = np.column_stack([np.full(batch, self.amplitude), self.w, self.axes.astype(float)])
        return KernelSetup(np.zeros((batch, 0)), params, {self.output: np.zeros((batch, 3))})


def _fourier(signal: np.ndarray, t: np.ndarray, w: float) -> complex:
    """The complex amplitude of ``signal`` at w over the samples t (a whole number of periods)."""
    return complex(2.0 * np.mean(signal * np.exp(-1j * w * t)))


def measure_loop_gain(model: SSL4Params, s: LoopSettings, design: FeedbackDesign, axes, frequencies,
                      amplitude: float = 1.0, reference=(1.0, 1.0, 3.0), settle: float = 1.0, periods: int = 12,
                      seed: int = 0) -> np.ndarray:
    """L(j w) of the simulated feedback-only loop, one run per (axis, frequency) pair (module docstring).

    The robot (``model``, also the controllers' model) holds the constant robot-frame ``reference``;
    after ``settle`` seconds at least ``periods`` periods of the slowest frequency are simulated, and
    each run is analysed over the whole number of its periods that ends with the run.
    Returns the (B,) complex loop gains.
    """
    w = np.asarray(frequencies, float)
    axes = np.broadcast_to(np.asarray(axes, int), w.shape)
    blocks = velocity_blocks(model, model, s, design, "feedback_only")
    blocks = [b for b in blocks if not isinstance(b, AccelerationToTorque)]
    pos = next(i for i, b in enumerate(blocks) if b.name == "state_controller")
    blocks.insert(pos + 1, SineInjection(amplitude, w, axes, s.period))
    blocks.insert(pos + 2, AccelerationToTorque(model, s.period, accel="accel_injected"))
    command = Setpoint(np.asarray(reference, float), s.period, output="velocity_command", name="command")
    window = np.ceil(periods * 2 * np.pi / w.min() / s.period) * s.period
    sim = Simulator(SSL4Plant(model), [command, *blocks], dt=s.period, duration=round(settle + window, 9),
                    record_period=s.period, record=["accel_command", "accel_injected"])
    res = sim.run(w.size, seed=seed, run_indices=list(range(w.size)))
    gains = np.zeros(w.size, complex)
    for r, (wr, axis) in enumerate(zip(w, axes)):
        n_periods = np.floor((res.time[-1] - settle) * wr / (2 * np.pi))
        sel = res.time > res.time[-1] - n_periods * 2 * np.pi / wr + 0.5 * s.period
        t = res.time[sel]
        c = _fourier(res["accel_command"][r, sel, axis], t, wr)
        u = _fourier(res["accel_injected"][r, sel, axis], t, wr)
        gains[r] = -c / u
    return gains


def factor_key(factor: float) -> str:
    """The metric prefix of a bandwidth factor: 1 -> "x1", 1.5 -> "x1p5"."""
    return f"x{factor:g}".replace(".", "p")


def simulated_margins(model: SSL4Params, s: LoopSettings, factors=(1.0, 1.5), points: int = 8,
                      amplitude: float = 1.0, seed: int = 0, design: FeedbackDesign | None = None) -> dict[str, float]:
    """Crossover [rad/s] and phase margin [deg] per axis, measured on the simulated loop and on the linear model,
    for the feedback tuned to ``s.phase_margin`` (``design``, :func:`design_feedback` of ``model`` and ``s``
    if None) with its bandwidths scaled by each of ``factors``.

    Keys ``<factor_key>.<simulated|model>.<crossover|phase_margin>_<axis>``; frequencies ``points``
    log-spaced from 1 to 3 times each axis's bandwidth (the crossover of the PI's double pole lies
    near 1.8 omega_b); one simulation per factor, every axis and frequency a run of its batch.
    """
    loops, _ = axis_loops(model, s)
    out: dict[str, float] = {}
    spread = np.geomspace(1.0, 3.0, points)
    tuned = design_feedback(model, s) if design is None else design
    for factor in factors:
        scaled = tuned.scaled(factor)
        w = np.concatenate([b * spread for b in scaled.bandwidth])
        axes = np.repeat(np.arange(3), points)
        gains = measure_loop_gain(model, s, scaled, axes, w, amplitude=amplitude, seed=seed)
        for j, name in enumerate(("x", "y", "omega")):
            sel = axes == j
            for kind, g in (("simulated", gains[sel]), ("model", model_loop_gain(loops[j], scaled.bandwidth[j], w[sel]))):
                wc, pm = crossover_margin(w[sel], g)
                out[f"{factor_key(factor)}.{kind}.crossover_{name}"] = wc
                out[f"{factor_key(factor)}.{kind}.phase_margin_{name}"] = pm
    return out


def crossover_margin(frequencies, gain) -> tuple[float, float]:
    """(crossover frequency [rad/s], phase margin [deg]) at the first |L| = 1 crossing of a measured L(j w).

    Log-linear interpolation of |L| and linear interpolation of the unwrapped phase between the
    two grid frequencies around the crossing; (nan, nan) if |L| does not cross 1 on the grid.
    """
    w = np.asarray(frequencies, float)
    g = np.asarray(gain, complex)
    order = np.argsort(w)
    w, g = w[order], g[order]
    mag = np.log(np.abs(g))
    phase = np.unwrap(np.angle(g))
    idx = np.flatnonzero((mag[:-1] >= 0.0) & (mag[1:] < 0.0))
    if idx.size == 0:
        return float("nan"), float("nan")
    i = idx[0]
    f = mag[i] / (mag[i] - mag[i + 1])
    wc = float(np.exp(np.log(w[i]) + f * (np.log(w[i + 1]) - np.log(w[i]))))
    ph = phase[i] + f * (phase[i + 1] - phase[i])
    return wc, float((180.0 + np.degrees(ph)) % 360.0)


def model_loop_gain(loop, bandwidth: float, frequencies) -> np.ndarray:
    """L(e^{j w T}) of the linear sampled model (:func:`~wheelsim.control.ssl4_state_controller.axis_open_loop`)."""
    w = np.asarray(frequencies, float)
    return np.asarray(axis_open_loop(loop, bandwidth)(np.exp(1j * w * loop.period))).ravel()
