"""Seed 002: Kanayama tracking with extended-state compensation (eqs. 8-15, Figure 3).

``loop: seed002_tracking`` composes, per case, a ``closed_loop`` of seed 002's robot
(:data:`~wheelsim.models.differential.SEED002_ROBOT` numbers, torque-commanded wheels): Kanayama's
law (eq. 10) on a circle or figure-eight, wheel odometry [s, psi] (s = r (phi_R + phi_L)/2, psi =
r (phi_R - phi_L)/(2b)), the seed 000 extended-state observer on s'' = v', psi'' = omega' (the
velocity model of eq. 31 with the lumped disturbance as the extended state, eqs. 12-14: the
observer's f^ = A Theta + D), the compensating law of eq. (15), and a known torque disturbance (a
step and a sine) between the command and the wheels. The cases differ only in K_d (1 compensated,
0 not). This module holds seed 002's own metrics (tracking and velocity RMSE, the gain of
compensation, the disturbance estimate's error), its table and Figure 3.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import Field

from .. import plotting
from ..models.differential import seed002_velocity_model
from ..report import table
from ..scenario.blocks_seed002 import Seed002RobotConfig
from ..scenario.closed_loop import compose
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, Strict, step_problems

__all__ = ["Config", "Loop", "lumped_disturbance"]


class ControllerSection(Strict):
    """``controller:`` Kanayama (eq. 10) and the velocity law (eq. 15)."""

    period: float = Field(0.005, gt=0, description="sample period of every block [s]")
    k1: float = Field(..., gt=0)
    k2: float = Field(..., gt=0)
    k3: float | None = Field(None, gt=0, description="default 2 sqrt(k2) (critical damping)")
    kx: list[float] = Field(..., min_length=2, max_length=2, description="K_x of v and omega [1/s]")
    limit: float = Field(20.0, gt=0, description="torque-command limit")


class ObserverSection(Strict):
    """``observer:`` the extended-state observer (seed 000 ESO, order 1: [s, s', f])."""

    order: int = Field(1, ge=1)
    bandwidth: float = Field(..., gt=0, description="omega_0 [rad/s]")


class ReferenceSection(Strict):
    """``reference:`` the trajectory."""

    kind: str = Field("circle", pattern="^(circle|figure_eight)$")
    size: float = Field(2.0, gt=0)
    trajectory_period: float = Field(25.0, gt=0)


class DisturbanceSection(Strict):
    """``disturbance:`` wheel-torque disturbance (N m per wheel)."""

    steps: list[tuple[float, float, list[float]]] = Field([], description="(time, rise time, [right, left])")
    sines: list[tuple[float, float, list[float]]] = Field([], description="(frequency Hz, phase, [right, left])")


class Config(CommonConfig):
    """Schema of ``loop: seed002_tracking``."""

    robot: Seed002RobotConfig = Field(default_factory=Seed002RobotConfig, description="the true robot")
    model: Seed002RobotConfig = Field(default_factory=Seed002RobotConfig, description="the nominal model of ESO and law")
    controller: ControllerSection
    observer: ObserverSection
    reference: ReferenceSection = Field(default_factory=ReferenceSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    cases: dict[str, float] = Field({"compensated": 1.0, "uncompensated": 0.0}, description="case -> K_d")
    metrics_start: float = Field(2.0, ge=0, description="metrics use t >= this [s]")


def lumped_disturbance(result, model: Seed002RobotConfig, robot: Seed002RobotConfig) -> np.ndarray:
    """The truth of D (B, T, 2): Theta' - A_nom Theta - B_nom tau_cmd for the true robot, eq. (7).

    Theta' = A Theta + B (tau_cmd + d_tau) with the true (A, B), so D = (A - A_nom) Theta +
    B d_tau + (B - B_nom) tau_cmd, from the recorded state, command and applied torque.
    """
    A0, B0 = seed002_velocity_model(model.params())
    A1, B1 = seed002_velocity_model(robot.params())
    theta = result["state"][..., 3:5]
    cmd, applied = result["torque_command"], result["wheel_torque"]
    return theta @ (A1 - A0).T + applied @ B1.T - cmd @ B0.T


@registry("loop").register("seed002_tracking", Config)
class Loop:
    """Kanayama + ESO compensation, per case K_d. Metrics per case c (t >= metrics_start):

    ``c.position_rmse`` sqrt(mean(x_e^2 + y_e^2)) [m]; ``c.heading_rmse`` [rad];
    ``c.v_rmse`` / ``c.omega_rmse`` of Theta - Theta_c; ``c.disturbance_rmse_v`` / ``_omega`` of
    D^ - D (D^ = f^ - A_nom Theta^); and ``gain.position_pct``, ``gain.v_pct``: 100 (1 - compensated /
    uncompensated) when both cases exist.
    """

    perturbable: tuple[str, ...] = ("robot",)
    metric_units: ClassVar[dict[str, str]] = {"position_rmse": "m", "heading_rmse": "rad", "v_rmse": "m/s", "omega_rmse": "rad/s",
                                    "disturbance_rmse_v": "m/s^2", "disturbance_rmse_omega": "rad/s^2",
                                    "position_pct": "%", "v_pct": "%", "omega_pct": "%"}

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = step_problems(cfg.sim.dt, [(("sim", "duration"), cfg.sim.duration)],
                                 [(("controller", "period"), cfg.controller.period)])
        if cfg.metrics_start >= cfg.sim.duration:
            problems.append((("metrics_start",), f"must be before sim.duration = {cfg.sim.duration} s; got {cfg.metrics_start}"))
        return problems

    def document(self, cfg: Config, case: str) -> dict:
        """The closed_loop document of one case."""
        c, r = cfg.controller, cfg.model
        half = 0.5 * r.track
        odometry = [[0, 0, 0, 0, 0, r.wheel_radius / 2, r.wheel_radius / 2],
                    [0, 0, 0, 0, 0, r.wheel_radius / (2 * half), -r.wheel_radius / (2 * half)]]
        _, B0 = seed002_velocity_model(r.params())
        robot = cfg.robot.model_dump()
        model = cfg.model.model_dump()
        blocks = [
            {"type": "kanayama", "name": "kanayama", "period": c.period, "k1": c.k1, "k2": c.k2, "k3": c.k3,
             "reference": cfg.reference.kind, "size": cfg.reference.size,
             "trajectory_period": cfg.reference.trajectory_period, "output": "velocity_command"},
            {"type": "static_gain", "name": "odometry", "period": c.period, "gain": odometry, "input": "state",
             "output": "odometry", "unit": "m, rad"},
            {"type": "eso", "name": "eso", "period": c.period, "order": cfg.observer.order,
             "bandwidth": cfg.observer.bandwidth, "input_gain": B0.tolist(), "channels": ["s", "psi"],
             "measurement": "odometry", "input": "torque_command", "output": "eso"},
            {"type": "compensated_velocity", "name": "velocity_controller", "period": c.period, "robot": model,
             "kx": c.kx, "compensation": cfg.cases[case], "limit": c.limit, "command": "velocity_command",
             "velocity": "eso_error_rate", "lumped": "eso_disturbance", "output": "torque_command"},
            {"type": "disturbance_profile", "name": "disturbance", "period": c.period,
             "steps": [list(s) for s in cfg.disturbance.steps], "sines": [list(s) for s in cfg.disturbance.sines],
             "command": "torque_command", "output": "wheel_torque", "unit": "N m"},
        ]
        return {"name": f"{cfg.name}.{case}", "seed": cfg.seed, "sim": cfg.sim.model_dump(),
                "plant": {"type": "seed002_robot", **robot}, "blocks": blocks}

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        results, metrics = {}, {}
        A0, _ = seed002_velocity_model(cfg.model.params())
        for case in cfg.cases:
            res = compose(self.document(cfg, case), file=f"{cfg.name}, case {case}").run(run_indices, seed)
            keep = res.time >= cfg.metrics_start - 1e-12
            err = res["velocity_command_error"][:, keep]
            theta = res["state"][:, keep, 3:5]
            verr = theta - res["velocity_command"][:, keep]
            d_true = lumped_disturbance(res, cfg.model, cfg.robot)
            d_hat = res["eso_disturbance"] - res["eso_error_rate"] @ A0.T
            res.signals["disturbance_true"], res.signals["disturbance_estimate"] = d_true, d_hat
            derr = (d_hat - d_true)[:, keep]
            metrics[f"{case}.position_rmse"] = np.sqrt(np.mean(err[..., 0] ** 2 + err[..., 1] ** 2, axis=1))
            metrics[f"{case}.heading_rmse"] = np.sqrt(np.mean(err[..., 2] ** 2, axis=1))
            metrics[f"{case}.v_rmse"] = np.sqrt(np.mean(verr[..., 0] ** 2, axis=1))
            metrics[f"{case}.omega_rmse"] = np.sqrt(np.mean(verr[..., 1] ** 2, axis=1))
            metrics[f"{case}.disturbance_rmse_v"] = np.sqrt(np.mean(derr[..., 0] ** 2, axis=1))
            metrics[f"{case}.disturbance_rmse_omega"] = np.sqrt(np.mean(derr[..., 1] ** 2, axis=1))
            results[case] = res
        if {"compensated", "uncompensated"} <= set(cfg.cases):
            for key, name in [("position_rmse", "position_pct"), ("v_rmse", "v_pct"), ("omega_rmse", "omega_pct")]:
                metrics[f"gain.{name}"] = 100 * (1 - metrics[f"compensated.{key}"] / metrics[f"uncompensated.{key}"])
        return results, metrics

    def tables(self, outcome) -> list[str]:
        m = outcome.metrics
        rows = []
        for case in outcome.results:
            rows.append([case, *(f"{np.mean(m[f'{case}.{k}']):.4g}" for k in
                                 ("position_rmse", "heading_rmse", "v_rmse", "omega_rmse", "disturbance_rmse_v"))])
        text = "Tracking under the disturbance (mean over runs)\n" + table(
            ["case", "position RMSE [m]", "heading RMSE [rad]", "v RMSE [m/s]", "omega RMSE [rad/s]",
             "D^ error, v [m/s^2]"], rows)
        if "gain.position_pct" in m:
            text += (f"\nCompensation lowers the position RMSE by {np.mean(m['gain.position_pct']):.1f} % and the "
                     f"velocity RMSE by {np.mean(m['gain.v_pct']):.1f} % (v), {np.mean(m['gain.omega_pct']):.1f} % "
                     f"(omega). Paper (sec. 3, Fig. 3): compensation gives 'good tracking control performance and "
                     f"strong robustness', no number.")
        return [text]

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Figure 3: velocity tracking of both cases and the disturbance estimate against the truth; the xy paths."""
        files = []
        first = next(iter(outcome.results.values()))
        t = first.time
        panels = []
        for i, (label, unit) in enumerate([("v", "m/s"), ("omega", "rad/s")]):
            series = [("command (compensated)", outcome.results.get("compensated", first)["velocity_command"][0][:, i], "k--")]
            for case, style in zip(outcome.results, ("b-", "r-")):
                series.append((f"{case}", outcome.results[case]["state"][0][:, 3 + i], style))
            panels.append((label, unit, series))
        comp = outcome.results.get("compensated", first)
        for i, (label, unit) in enumerate([("D_v", "m/s^2"), ("D_omega", "rad/s^2")]):
            panels.append((label, unit, [("truth", comp["disturbance_true"][0][:, i], "k-"),
                                         ("ESO estimate", comp["disturbance_estimate"][0][:, i], "b--")]))
        fig = plotting.series_figure(t, panels, f"{outcome.scenario.name}: velocity tracking and disturbance estimate (Fig. 3)")
        files.append(plotting.save(fig, folder / "figure3_velocity_and_disturbance.png"))
        paths = [(case, r["state"][0][:, 0], r["state"][0][:, 1]) for case, r in outcome.results.items()]
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 5))
        from ..control.kanayama import reference_trajectory

        cfg = outcome.scenario.config
        ref = reference_trajectory(cfg.reference.kind, t, cfg.reference.size, cfg.reference.trajectory_period)
        ax.plot(ref[:, 0], ref[:, 1], "k--", label="reference")
        for (case, x, y), style in zip(paths, ("b-", "r-")):
            ax.plot(x, y, style, label=case)
        ax.set_aspect("equal")
        ax.legend()
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        files.append(plotting.save(fig, folder / "paths.png"))
        return files
