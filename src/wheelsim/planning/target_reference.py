"""The tracking reference q_d, q_d', q_d'' of seed 000, from a moving target.

Seed 000 sec. 4: the robot chases a moving target at a fixed heading theta_d. The reference is
either the target's exact motion (``"exact"``: position, velocity and acceleration of the known
:class:`~wheelsim.planning.targets.WaypointTarget` at each tick) or what a constant-velocity
Kalman filter makes of the noisy target measurements (``"filtered"``: the filter of
:mod:`wheelsim.estimation.cv_kalman`, whose equations the kernel calls). A kernel block
(:mod:`wheelsim.sim.protocols`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..estimation.cv_kalman import ConstantVelocityKalmanBlock, cv_block_tick
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import vector_view
from .targets import WaypointTarget

__all__ = ["TargetReference", "target_reference_filtered_kernel", "target_reference_exact_kernel"]

_CHANNELS = ("x", "y", "theta")


@njit(cache=True, inline="always")
def target_reference_filtered_kernel(tick, t, state, params, noise, table, measured, position, velocity, acceleration):
    """Kernel of :class:`TargetReference` in ``"filtered"`` mode: the CV Kalman filter
    (:func:`~wheelsim.estimation.cv_kalman.cv_block_tick`) on the target measurement;
    q_d = [p^, theta_d], q_d' = [v^, 0], q_d'' = 0. params = [theta_d, CV-block parameters]."""
    cv_block_tick(tick, measured, state, vector_view(params, 1, params.shape[0] - 1))
    for a in range(2):
        position[a] = state[2 * a]
        velocity[a] = state[2 * a + 1]
        acceleration[a] = 0.0
    position[2] = params[0]
    velocity[2] = 0.0
    acceleration[2] = 0.0


@njit(cache=True, inline="always")
def target_reference_exact_kernel(tick, t, state, params, noise, table, position, velocity, acceleration):
    """Kernel of :class:`TargetReference` in ``"exact"`` mode: the table row [p_T, p_T', p_T''] (6);
    q_d = [p_T, theta_d], q_d' = [p_T', 0], q_d'' = [p_T'', 0]. params = [theta_d]."""
    for a in range(2):
        position[a] = table[a]
        velocity[a] = table[2 + a]
        acceleration[a] = table[4 + a]
    position[2] = params[0]
    velocity[2] = 0.0
    acceleration[2] = 0.0


class TargetReference(KernelBlockMixin):
    """The reference q_d, q_d', q_d'' (3 channels each) from the target (module docstring, block 3).

    ``mode="filtered"``: a constant-velocity Kalman filter (:class:`ConstantVelocityKalmanBlock`)
    on the target measurements, predicted every ``period`` and corrected every
    ``measurement_period``; q_d = [p^, theta_d], q_d' = [v^, 0], q_d'' = 0.
    ``mode="exact"``: q_d = [p_T(t), theta_d], q_d' = [p_T'(t), 0], q_d'' = [p_T''(t), 0].
    """

    def __init__(self, target: WaypointTarget, period: float, heading: float, mode: str = "filtered",
                 measurement: str = "target_measured", measurement_period: float = 0.02,
                 acceleration_noise=0.5, measurement_std=0.005, noise_model: str = "continuous",
                 initial_velocity_std: float = 1.0, name: str = "target_filter") -> None:
        if mode not in ("filtered", "exact"):
            raise ValueError(f"reference mode must be 'filtered' or 'exact', got {mode!r}")
        self.target = target
        self.mode = mode
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.heading = float(heading)
        if mode == "filtered":
            self.kernel = target_reference_filtered_kernel
            self._kf = ConstantVelocityKalmanBlock(
                measurement, period, acceleration_noise, measurement_std, axes=("x", "y"),
                measurement_period=measurement_period, noise_model=noise_model,
                initial_velocity=0.0, initial_velocity_var=initial_velocity_std**2, output="target_kf", name=name,
            )
            self.inputs = (measurement,)
        else:
            self.kernel = target_reference_exact_kernel
            self.table_width = 6
            self.inputs = ()
        self.outputs = {
            "reference": SignalSpec((3,), "m, m, rad", _CHANNELS),
            "reference_velocity": SignalSpec((3,), "m/s, m/s, rad/s", _CHANNELS),
            "reference_acceleration": SignalSpec((3,), "m/s^2, m/s^2, rad/s^2", _CHANNELS),
        }

    def kernel_setup(self, batch: int) -> KernelSetup:
        """The CV filter's state and parameters behind theta_d (filtered), or theta_d alone (exact)."""
        q = np.zeros((batch, 3))
        q[:, 2] = self.heading
        outputs = {"reference": q, "reference_velocity": np.zeros((batch, 3)), "reference_acceleration": np.zeros((batch, 3))}
        heading = np.full((batch, 1), self.heading)
        if self.mode == "exact":
            return KernelSetup(np.zeros((batch, 0)), heading, outputs)
        kf = self._kf.kernel_setup(batch)
        return KernelSetup(kf.state, np.hstack([heading, kf.params]), outputs)

    def kernel_table(self, times: np.ndarray) -> np.ndarray:
        """[p_T, p_T', p_T''] at the tick times, (T, 6) (exact mode)."""
        t = np.asarray(times, dtype=float)
        return np.hstack([self.target.position(t), self.target.velocity(t), self.target.acceleration(t)])
