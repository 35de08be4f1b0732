"""Seed 000's bat-tuning problem: the search space of the six LQR/observer gains and the batched objective.

The parameterisation (log10 of q_p, q_d and omega_0 per translation and rotation channel, as a
population matrix Z) and :class:`TuningProblem`, whose call scores a whole population as ONE
batched closed-loop run (each bat on ``robots_per_bat`` perturbed robots). The experiment that
runs the bat algorithm on it, its tables and figures: :mod:`wheelsim.experiments.seed000_bat_tuning`.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..control.lqr import double_integrator_gains
from ..errors import SimulationDiverged
from .seed000_closed_loop import (
    ControllerSettings,
    lqr_from_weights,
    settings_from_table,
    simulate_tracking,
    tracking_rmse,
)
from .seed000_metrics import mean_power
from .seed000_target_tracking import case_robot_setup

__all__ = ["PARAM_NAMES", "TuningProblem", "gains_from_z", "hand_chosen_gains", "table_from_z", "z_from_gains"]

PARAM_NAMES = ("log10_q_p_xy", "log10_q_d_xy", "log10_omega0_xy", "log10_q_p_theta", "log10_q_d_theta", "log10_omega0_theta")


# ---------------------------------------------------------------------------------------- parameterisation
def table_from_z(Z) -> np.ndarray:
    """(B, 6) log10 parameters -> (B, 12) table [q_p, q_d, r, omega0] x (x, y, theta) for settings_from_table."""
    P = 10.0 ** np.atleast_2d(np.asarray(Z, dtype=float))
    xy, th = P[:, 0:3], P[:, 3:6]
    out = np.empty((P.shape[0], 12))
    for k in range(3):  # q_p, q_d, (r), omega0 -> columns 0-2, 3-5, 9-11
        col = (0, 3, 9)[k]
        out[:, col], out[:, col + 1], out[:, col + 2] = xy[:, k], xy[:, k], th[:, k]
    out[:, 6:9] = 1.0
    return out


def gains_from_z(z) -> dict[str, np.ndarray]:
    t = table_from_z(z)[0]
    return {"q_p": t[0:3], "q_d": t[3:6], "r": t[6:9], "omega0": t[9:12]}


def z_from_gains(q_p, q_d, r, omega0) -> np.ndarray:
    """Inverse of :func:`table_from_z` for gains with x == y (weights divided by r); (6,)."""
    q_p, q_d, r, w0 = (np.asarray(v, dtype=float) for v in (q_p, q_d, r, omega0))
    qp, qd = q_p / r, np.maximum(q_d / r, 1e-12)
    return np.log10([qp[0], qd[0], w0[0], qp[2], qd[2], w0[2]])


def hand_chosen_gains(base_scenario, case: str) -> dict[str, np.ndarray]:
    """The base case controller's own weights and bandwidth (its ``lqr`` / ``observer``; a gains_file is ignored)."""

    cfg = base_scenario.config
    spec = cfg.controllers[cfg.cases[case].controller]
    q_p, q_d, r = (np.asarray(v, dtype=float) for v in spec.lqr.weights())
    if spec.observer.bandwidth is not None:
        w0 = np.asarray(spec.observer.bandwidth, dtype=float)
    else:
        kp, _ = lqr_from_weights(q_p, q_d, r)
        w0 = spec.observer.bandwidth_factor * np.sqrt(np.asarray(kp, dtype=float))
    return {"q_p": q_p, "q_d": q_d, "r": r, "omega0": w0}


# ---------------------------------------------------------------------------------------- objective
class TuningProblem:
    """The batched objective: ``problem(Z)`` with Z (n_bats, 6) -> n_bats costs, ONE simulation per call.

    The controller is the base case's (its observer order and input), or the one named by the
    keywords: ``kind="observer"`` with ``order`` p and ``observer_input`` ("pose" or "error"), or
    ``kind="lkf"``, whose third and sixth columns of Z are log10 of the Kalman filter's sigma_a
    (x/y, theta) instead of omega_0 (``noise_model``; sigma_z = ``measurement_std``, default the
    pose sensor's stds). ``runs`` (optional) names the base-scenario runs each candidate flies, with
    their noise and their own robots (S = len(runs), also for one run), instead of runs 0..S-1 with
    S = ``robots_per_bat`` (S = 1: the nominal robot); ``seed`` replaces the base config's noise seed.
    ``calls`` counts the calls, ``batch_shapes`` records the population shape
    of each and ``run_counts`` the size of each simulated batch (n_bats * S).
    """

    def __init__(self, base_scenario, case: str, robots_per_bat: int, kappa: float, effort_weights: dict[str, float],
                 *, kind: str | None = None, order: int | None = None, observer_input: str | None = None,
                 noise_model: str = "discrete", measurement_std=None, runs=None, seed: int | None = None):

        cfg = base_scenario.config
        self.base, self.case = base_scenario, case
        self._runs = None if runs is None else [int(r) for r in runs]
        self.S = int(robots_per_bat) if runs is None else len(self._runs)
        self.kappa = float(kappa)
        self.w_power = float(effort_weights.get("mean_power", 0.0))
        self.w_sat = float(effort_weights.get("saturation", 0.0))
        c = cfg.cases[case]
        if kind is None:
            spec = cfg.controllers[c.controller]
            if spec.kind != "observer":
                raise ValueError(f"case {case!r} uses an LKF controller; name the method (kind='lkf') to tune an LKF")
            kind, order, observer_input = "observer", spec.observer.order, spec.observer.input
        if kind not in ("observer", "lkf"):
            raise ValueError(f"kind must be 'observer' or 'lkf', got {kind!r}")
        if kind == "observer" and order is None:
            raise ValueError("an observer controller needs its order")
        self.kind, self.order, self.observer_input = kind, order, observer_input or "pose"
        self.noise_model = noise_model
        ps = cfg.pose_sensor
        std = (ps.position_std, ps.position_std, ps.heading_std) if measurement_std is None else measurement_std
        self.measurement_std = np.asarray(std, dtype=float)
        self.seed = cfg.seed if seed is None else int(seed)
        _, self.setup = case_robot_setup(base_scenario, case, [0])
        self.nominal = self.setup.nominal
        self._robots: dict[int, object] = {}
        self.calls = 0
        self.batch_shapes: list[tuple[int, ...]] = []
        self.run_counts: list[int] = []
        self.sim_time = 0.0

    def run_indices(self, n_bats: int) -> list[int]:
        """Base-scenario run (noise stream, Monte Carlo robot) of each simulated run: bat-major."""
        return np.tile(np.arange(self.S) if self._runs is None else self._runs, n_bats).tolist()

    def robot(self, n_bats: int):

        if n_bats not in self._robots:
            if self.S == 1 and self._runs is None:
                robot = self.nominal
                c = self.base.config.cases[self.case]
                if c.contact_switching is not None:
                    robot = dataclasses.replace(robot, contact_switching=c.contact_switching)
            else:
                robot, _ = case_robot_setup(self.base, self.case, self.run_indices(n_bats))
            self._robots[n_bats] = robot
        return self._robots[n_bats]

    def components(self, Z, python_control: bool = False) -> dict[str, np.ndarray]:
        """Per bat: cost and its parts (means over the S robots) plus the per-run terms, (n_bats,) / (n_bats, S).

        The LQR gains come from the closed form :func:`wheelsim.control.lqr.double_integrator_gains` (a Riccati solve through
        python-control costs 16 ms, three per bat, more than the simulation); ``python_control=True``
        takes them from :func:`settings_from_table` as the comparison loop does (equal to ~1e-15).
        """

        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        n = Z.shape[0]
        table = np.repeat(table_from_z(Z), self.S, axis=0)
        settings = self.settings(table, python_control)
        robot, runs = self.robot(n), self.run_indices(n)
        start = time.perf_counter()
        try:
            res = simulate_tracking(robot, settings, self.setup, runs, self.seed, record=("reference", "voltage"))
            rmse = tracking_rmse(res, "target")
            power = mean_power(robot, res)
            vmax = float(self.nominal.motor.voltage_limit)
            sat = 100.0 * np.mean(np.any(np.abs(res["voltage"]) >= vmax * (1.0 - 1e-12), axis=-1), axis=-1)
        except SimulationDiverged:  # rare: score bat by bat, a diverging bat costs +inf
            self.sim_time += time.perf_counter() - start
            parts = [self._single(Z[i], python_control) for i in range(n)]
            return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        self.sim_time += time.perf_counter() - start
        self.run_counts.append(len(runs))
        per_run = 1e3 * rmse + self.w_power * power + self.w_sat * sat
        J = per_run.reshape(n, self.S)
        cost = J.mean(axis=1) + self.kappa * J.std(axis=1)
        return {"cost": cost, "run_cost": J, "tracking_rmse": (1e3 * rmse).reshape(n, self.S),
                "mean_power": power.reshape(n, self.S), "saturation": sat.reshape(n, self.S)}

    def settings(self, table, python_control: bool = False) -> ControllerSettings:
        """Per-run settings of a (B, 12) table [q_p, q_d, r, omega_0 or sigma_a] x (x, y, theta)."""
        if self.kind == "observer":
            return settings_from_table(table, order=self.order, observer_input=self.observer_input, label="tuner",
                                       closed_form=not python_control)
        table = np.atleast_2d(np.asarray(table, dtype=float))
        lqr = lqr_from_weights if python_control else double_integrator_gains
        kp, kd = lqr(table[:, 0:3], table[:, 3:6], table[:, 6:9])
        return ControllerSettings("lkf", kp, kd, acceleration_noise=table[:, 9:12].copy(),
                                  measurement_std=self.measurement_std, noise_model=self.noise_model, label="tuner")

    def _single(self, z, python_control: bool = False) -> dict[str, np.ndarray]:

        try:
            return self.components(z[None, :], python_control)
        except SimulationDiverged:
            nan = np.full((1, self.S), np.nan)
            return {"cost": np.array([np.inf]), "run_cost": nan, "tracking_rmse": nan, "mean_power": nan, "saturation": nan}

    def __call__(self, Z) -> np.ndarray:
        Z = np.asarray(Z)
        self.calls += 1
        self.batch_shapes.append(tuple(Z.shape))
        return self.components(Z)["cost"]
