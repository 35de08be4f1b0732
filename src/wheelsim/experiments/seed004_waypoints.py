"""Seed 004 sec. 3.2: the waypoint planner of Fig. 9 and the exactly linearised position controller.

``loop: seed004_waypoints``: the planner (:mod:`wheelsim.planning.waypoints`) turns six waypoints
and a final orientation into a trajectory; the robot (:mod:`wheelsim.models.ssl4`) with its
on-board 2DOF velocity loop (:mod:`wheelsim.experiments.seed004_velocity_loop`) follows it under the
position controller on the exactly linearised system (:mod:`wheelsim.control.exact_linearisation`,
eqs. 14-18), which here reads the TRUE pose and velocity (the vision and tracker are seed 004's
tracking scenario). The position loop runs at 125 Hz (8 ms: the 120 Hz of the paper's control
thread is not a whole number of 1 ms plant steps).

Metrics (per run): ``tracking_rmse`` (position against the planned trajectory [m]),
``tracking_max`` [m], ``heading_rmse`` [rad], ``final_position_error`` [m] and
``final_heading_error`` [rad] at the end of the run, ``waypoint_miss_max`` (largest over the
waypoints of the closest distance the robot came to it, each searched from where the previous one
was passed [m]), ``waypoints_in_order`` (1 when the robot came within 5 cm of every waypoint in
their order, :func:`path_metrics`), ``planned_duration`` [s], ``planned_speed_max``
[m/s] and ``planned_accel_max`` [m/s^2] of the plan.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import Field

from ..control.exact_linearisation import ExactLinearisationController, position_gains
from ..models.ssl4 import SSL4Plant
from ..models.ssl4_params import ERFORCE_ROBOT
from ..plotting import save
from ..planning.waypoints import PlannerLimits, TrajectoryReference, WaypointTrajectory, plan_waypoints
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, Strict, step_problems
from ..sim import Result, Simulator
from .seed004_velocity_control import ControlSection, SensingSection, loop_settings
from .seed004_velocity_loop import LoopSettings, design_feedback, velocity_blocks

__all__ = ["Config", "Loop", "PlannerSection", "PositionSection", "path_metrics"]


class PlannerSection(Strict):
    """``planner:``: the waypoints and the planner's limits."""

    start: tuple[float, float] = (0.0, 0.0)
    start_orientation: float = Field(0.0, description="[rad]")
    waypoints: list[tuple[float, float]] = Field(..., min_length=1, description="(x, y) [m], in order")
    final_orientation: float = Field(..., description="[rad]")
    max_speed: float = Field(2.0, gt=0, description="[m/s]")
    max_accel: float = Field(3.0, gt=0, description="[m/s^2]")
    max_angular_speed: float = Field(6.0, gt=0, description="[rad/s]")
    max_angular_accel: float = Field(30.0, gt=0, description="[rad/s^2]")

    def plan(self) -> WaypointTrajectory:
        limits = PlannerLimits(self.max_speed, self.max_accel, self.max_angular_speed, self.max_angular_accel)
        return plan_waypoints(self.start, self.waypoints, self.final_orientation, limits, self.start_orientation)


class PositionSection(Strict):
    """``position:``: the position controller on the linearised system."""

    period: float = Field(0.008, gt=0, description="[s]")
    bandwidth: tuple[float, float, float] = Field((5.0, 5.0, 5.0), description="omega per global axis [rad/s]")
    damping: float = Field(1.0, gt=0)
    tau: float | None = Field(None, gt=0, description="eq. (14)'s velocity-loop time constant [s]; default 1 / K_ff")
    command_limit: tuple[float, float, float] = Field((3.0, 3.0, 10.0), description="[m/s, m/s, rad/s]")
    linearise: str = Field("measured", pattern="^(measured|model)$",
                           description="velocity in eq. (18): the measured one, or eq. (14)'s state run on the "
                                       "commands sent (ExactLinearisationController)")
    damp: str = Field("measured", pattern="^(measured|model)$", description="velocity in the k_d term: likewise")
    predict: str = Field("tracker", pattern="^(tracker|model)$",
                         description="pose fed back: the tracker's constant-velocity prediction to now, or its pose "
                                     "at the last capture moved on by the model velocity since (tracking only)")


class Config(CommonConfig):
    """Schema of ``loop: seed004_waypoints``."""

    planner: PlannerSection
    position: PositionSection = Field(default_factory=PositionSection)
    control: ControlSection = Field(default_factory=ControlSection)
    sensing: SensingSection = Field(default_factory=lambda: SensingSection(fusions=["encoders_gyro_accel"]))

    def settings(self) -> LoopSettings:
        return loop_settings(self.control, self.sensing, self.sim.dt, self.sensing.fusions[0])

    def controller(self, pose: str = "state", velocity: str = "state",
                   capture: str | None = None) -> ExactLinearisationController:
        p = self.position
        gains = [position_gains(w, p.damping) for w in p.bandwidth]
        tau = p.tau if p.tau is not None else 1.0 / self.control.feedforward_gains[0]
        return ExactLinearisationController(p.period, tau, [g[0] for g in gains], [g[1] for g in gains],
                                            p.command_limit, pose=pose, velocity=velocity, linearise=p.linearise,
                                            damp=p.damp, capture=capture, use_capture=p.predict == "model")


def path_metrics(time: np.ndarray, state: np.ndarray, reference: np.ndarray, trajectory: WaypointTrajectory,
                 pass_radius: float = 0.05) -> dict:
    """The module docstring's metrics of one run: ``state`` (T, >= 6) plant states, ``reference`` (T, 9).

    Waypoints in order: searching each waypoint from the sample where the previous one was passed on,
    the robot comes within ``pass_radius`` of every one (a start that is also the last waypoint is
    not mistaken for it).
    """
    err = state[:, 0:2] - reference[:, 0:2]
    dist = np.linalg.norm(err, axis=1)
    head = (state[:, 2] - reference[:, 2] + np.pi) % (2 * np.pi) - np.pi
    final = trajectory.points[-1]
    misses, k, in_order = [], 0, True
    for w in trajectory.points[1:]:
        d = np.linalg.norm(state[k:, 0:2] - w, axis=1)
        misses.append(float(d.min()))
        inside = np.flatnonzero(d < pass_radius)
        if inside.size == 0:
            in_order = False
        else:
            k += int(inside[0])
    return {
        "tracking_rmse": float(np.sqrt(np.mean(dist**2))),
        "tracking_max": float(dist.max()),
        "heading_rmse": float(np.sqrt(np.mean(head**2))),
        "final_position_error": float(np.linalg.norm(state[-1, 0:2] - final)),
        "final_heading_error": float(abs((state[-1, 2] - trajectory.orientations[-1] + np.pi) % (2 * np.pi) - np.pi)),
        "waypoint_miss_max": float(max(misses)),
        "waypoints_in_order": float(in_order),
    }


@registry("loop").register("seed004_waypoints", Config)
class Loop:
    """The waypoint path of Fig. 9 driven by the exactly linearised position controller (module docstring)."""

    perturbable: tuple[str, ...] = ()
    metric_units = {"tracking_rmse": "m", "tracking_max": "m", "heading_rmse": "rad", "final_position_error": "m",
                    "final_heading_error": "rad", "waypoint_miss_max": "m", "waypoints_in_order": "",
                    "planned_duration": "s", "planned_speed_max": "m/s", "planned_accel_max": "m/s^2"}

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = step_problems(cfg.sim.dt, [(("sim", "duration"), cfg.sim.duration)],
                                 [(("position", "period"), cfg.position.period), (("control", "period"), cfg.control.period)])
        try:
            plan = cfg.planner.plan()
            if plan.duration > cfg.sim.duration:
                problems.append((("sim", "duration"), f"shorter than the planned {plan.duration:.2f} s"))
        except ValueError as exc:
            problems.append((("planner", "waypoints"), str(exc)))
        if cfg.position.predict == "model" and not hasattr(cfg, "vision"):
            problems.append((("position", "predict"), "'model' moves the tracker's last capture on: only with vision"))
        return problems

    def build(self, cfg: Config, pose: str = "state", velocity: str = "state", capture: str | None = None):
        """(plant, blocks, trajectory): reference, position controller, then the on-board velocity loop."""
        plan = cfg.planner.plan()
        s = cfg.settings()
        design = design_feedback(ERFORCE_ROBOT, s)
        plant = SSL4Plant(ERFORCE_ROBOT, initial_pose=(*cfg.planner.start, cfg.planner.start_orientation))
        blocks = [TrajectoryReference(plan, cfg.position.period), cfg.controller(pose, velocity, capture),
                  *velocity_blocks(ERFORCE_ROBOT, ERFORCE_ROBOT, s, design, "two_dof")]
        return plant, blocks, plan

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        plant, blocks, plan = self.build(cfg)
        sim = Simulator(plant, blocks, dt=cfg.sim.dt, duration=cfg.sim.duration,
                        record_period=cfg.sim.record_period, record=["trajectory", "velocity_command", "voltage"])
        res = sim.run(len(run_indices), seed=seed, run_indices=run_indices)
        per_run = [path_metrics(res.time, res["state"][b], res["trajectory"][b], plan) for b in range(len(run_indices))]
        metrics = {k: np.array([m[k] for m in per_run]) for k in per_run[0]}
        t = np.linspace(0.0, plan.duration, 20001)
        _, v, a = plan.sample(t)
        n = len(run_indices)
        metrics["planned_duration"] = np.full(n, plan.duration)
        metrics["planned_speed_max"] = np.full(n, float(np.hypot(v[:, 0], v[:, 1]).max()))
        metrics["planned_accel_max"] = np.full(n, float(np.hypot(a[:, 0], a[:, 1]).max()))
        res.meta.update(waypoint_times=[float(x) for x in plan.waypoint_times])
        return {"path": res}, metrics

    def tables(self, outcome) -> list[str]:
        return []

    def figures(self, outcome, folder: Path) -> list[Path]:
        cfg: Config = outcome.scenario.config
        res: Result = outcome.results["path"]
        plan = cfg.planner.plan()
        import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)

        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5))
        pts = plan.points
        ax.plot(pts[:, 0], pts[:, 1], "k:", lw=0.8, label="linear intercepts")
        ax.plot(res["trajectory"][0, :, 0], res["trajectory"][0, :, 1], color="0.5", lw=1.5, label="planned spline")
        ax.plot(res["state"][0, :, 0], res["state"][0, :, 1], lw=1.0, label="robot")
        ax.plot(pts[1:, 0], pts[1:, 1], "ko")
        for p, v in zip(pts, plan.waypoint_velocities):
            ax.arrow(p[0], p[1], 0.15 * v[0], 0.15 * v[1], width=0.005, color="C3")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=8)
        ax.set_title("waypoints, planned spline (waypoint velocities as arrows) and the robot")
        err = np.linalg.norm(res["state"][0, :, 0:2] - res["trajectory"][0, :, 0:2], axis=1)
        ax2.plot(res.time, 1e3 * err, label="position error [mm]")
        ax2.plot(res.time, np.degrees(res["state"][0, :, 2]), label="heading [deg]")
        ax2.plot(res.time, np.degrees(res["trajectory"][0, :, 2]), "--", label="planned heading [deg]")
        ax2.set_xlabel("time [s]")
        ax2.legend(fontsize=8)
        return [save(fig, folder / "waypoints.png")]
