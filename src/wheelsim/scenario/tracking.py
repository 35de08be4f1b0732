"""The trajectory-tracking loop of seed 001 (Fig. 5), as a registered scenario loop.

Blocks, in the order they run each sample: Hall encoders -> odometry (or the true pose) -> Martins
tanh controller (eq. 20) -> wheel-speed references (inverse eq. 18) -> PI per wheel (eq. 13) -> the
motor-driven differential drive. With ``robot.type: unicycle`` the inner loop is skipped: the
velocity command drives the kinematic robot directly and the controller sees the true pose.

Each case (``cases:``) is one reference path; metrics are computed for the controlled point h.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .. import metrics as m
from .. import plotting
from ..control.kinematic import WheelSpeedReference
from ..estimation.odometry import Odometry, PoseSensor
from ..sim import Result, Simulator
from .components import DifferentialDriveConfig
from .registry import registry
from .schema import CommonConfig, Strict, step_problems

__all__ = ["ComponentSpec", "TrackingCase", "TrackingConfig", "TrackingLoop"]


class ComponentSpec(BaseModel):
    """A component section: ``type`` picks the registered component, the other keys are its own."""

    model_config = ConfigDict(extra="allow")
    type: str


class TrackingCase(Strict):
    """One reference path to follow."""

    reference: ComponentSpec
    duration: float | None = Field(None, gt=0, description="overrides sim.duration for this case [s]")


class TrackingConfig(CommonConfig):
    """Schema of a ``loop: tracking`` scenario."""

    robot: ComponentSpec
    encoder: ComponentSpec = Field(default_factory=lambda: ComponentSpec(type="hall"))
    speed_controller: ComponentSpec = Field(default_factory=lambda: ComponentSpec(type="pi"))
    trajectory_controller: ComponentSpec = Field(default_factory=lambda: ComponentSpec(type="martins_tanh"))
    cases: dict[str, TrackingCase] = Field(..., min_length=1)


class TrackingLoop:
    """How a tracking scenario is resolved, simulated, measured and drawn."""

    #: component sections and the registry each is looked up in
    sections = {
        "robot": "robot",
        "encoder": "sensor",
        "speed_controller": "speed_controller",
        "trajectory_controller": "trajectory_controller",
    }
    #: sections whose numeric keys ``monte_carlo.perturb`` may name
    perturbable = ("robot",)
    metric_units = {
        "rmse_position_error": "m",
        "max_position_error": "m",
        "final_position_error": "m",
        "final_displacement_error": "m",
        "control_effort": "V^2 s",
    }

    def component_specs(self, cfg: TrackingConfig) -> dict[tuple, tuple[str, ComponentSpec]]:
        """Key path -> (registry kind, spec) of every component section, cases included."""
        specs = {(name,): (kind, getattr(cfg, name)) for name, kind in self.sections.items()}
        for case, spec in cfg.cases.items():
            specs[("cases", case, "reference")] = ("path", spec.reference)
        return specs

    def check(self, cfg: TrackingConfig, comps: dict[tuple, Any]) -> list[tuple[tuple, str]]:
        """Cross-section problems: (key path, message)."""
        problems = []
        kinematic = cfg.robot.type == "unicycle"
        if kinematic and comps[("trajectory_controller",)].pose_source == "odometry":
            problems.append((("trajectory_controller", "pose_source"), "a unicycle robot has no encoders: use pose_source: truth"))
        # every duration and block period a whole number of plant steps (else the engine stops mid-run)
        problems += step_problems(
            cfg.sim.dt,
            durations=[(("cases", name, "duration"), case.duration or cfg.sim.duration) for name, case in cfg.cases.items()],
            periods=[((*path, "period"), comp.period) for path, comp in comps.items() if getattr(comp, "period", None)],
        )
        return problems

    # ------------------------------------------------------------------ simulation
    def run(self, scenario, comps: dict[tuple, Any], run_indices: list[int], seed: int):
        """Every case as one batch; ``comps`` carries the perturbed robot, controllers see the nominal one."""
        results, metrics = {}, {}
        for case in scenario.config.cases:
            result = self.simulate(scenario.config, scenario.components, comps[("robot",)], case, len(run_indices), run_indices, seed)
            result.meta["case"] = case
            results[case] = result
            for name, values in self.metrics(result).items():
                metrics[f"{case}.{name}"] = values
        return results, metrics

    def tables(self, outcome) -> list[str]:
        return []

    def simulate(self, cfg: TrackingConfig, comps: dict[tuple, Any], robot: Any, case: str, batch: int, run_indices, seed: int) -> Result:
        """Build the blocks for one case and run the batch; ``robot`` may carry per-run arrays."""
        robot_entry = registry("robot").get(cfg.robot.type)
        plant = robot_entry.build(robot)
        nominal = comps[("robot",)]
        traj_cfg = comps[("trajectory_controller",)]
        path = registry("path").get(cfg.cases[case].reference.type).build(comps[("cases", case, "reference")])
        traj_entry = registry("trajectory_controller").get(cfg.trajectory_controller.type)
        if isinstance(nominal, DifferentialDriveConfig):
            traj = traj_entry.build(traj_cfg, path)
            enc_cfg = comps[("encoder",)]
            encoder = registry("sensor").get(cfg.encoder.type).build(
                enc_cfg, [nominal.motor_right.gear_ratio, nominal.motor_left.gear_ratio]
            )
            pi_cfg = comps[("speed_controller",)]
            pi = registry("speed_controller").get(cfg.speed_controller.type).build(pi_cfg, nominal)
            r_nom = nominal.nominal_wheel_radius
            if traj_cfg.pose_source == "odometry":
                pose = Odometry(r_nom, float(nominal.track), enc_cfg.period, initial_pose=nominal.initial_pose)
            else:
                pose = PoseSensor(traj_cfg.period)
            wheels = WheelSpeedReference(r_nom, float(nominal.track), traj_cfg.period)
            blocks = [encoder, pose, traj, wheels, pi]
        else:  # kinematic robot: the velocity command is the plant input
            traj = traj_entry.build(traj_cfg, path, output=plant.input_signal)
            blocks = [PoseSensor(traj_cfg.period), traj]
        duration = cfg.cases[case].duration or cfg.sim.duration
        sim = Simulator(
            plant,
            blocks,
            dt=cfg.sim.dt,
            duration=duration,
            integrator=cfg.sim.integrator,
            record_period=cfg.sim.record_period,
            divergence_bound=cfg.sim.divergence_bound,
        )
        result = sim.run(batch=batch, seed=seed, run_indices=run_indices)
        self._add_handle(result, traj_cfg.handle_distance, path)
        return result

    @staticmethod
    def _add_handle(result: Result, handle: float, path) -> None:
        """Append the true point h and its reference p_d(t) to the result."""
        x, y, th = result["state.x"], result["state.y"], result["state.theta"]
        result.signals["handle_position"] = np.stack([x + handle * np.cos(th), y + handle * np.sin(th)], -1)
        result.units["handle_position"] = "m"
        result.labels["handle_position"] = ("x", "y")
        ref = path.position(result.time)
        result.signals["handle_reference_exact"] = np.broadcast_to(ref, result.signals["handle_position"].shape).copy()
        result.units["handle_reference_exact"] = "m"
        result.labels["handle_reference_exact"] = ("x", "y")

    # ------------------------------------------------------------------ evaluation
    def metrics(self, result: Result) -> dict[str, np.ndarray]:
        """Per-run metrics of one case (definitions in :mod:`wheelsim.metrics`)."""
        pos, ref = result["handle_position"], result["handle_reference_exact"]
        out = {
            "rmse_position_error": m.rmse_position_error(pos, ref),
            "max_position_error": m.max_position_error(pos, ref),
            "final_position_error": m.final_position_error(pos, ref),
            "final_displacement_error": m.final_displacement_error(pos, ref),
        }
        command = result["voltage"] if "voltage" in result else result["velocity_command"]
        out["control_effort"] = m.control_effort(command, float(result.meta["record_period"]))
        return out

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Figures of every case."""
        return [f for case, result in outcome.results.items() for f in self.case_figures(result, case, folder)]

    def case_figures(self, result: Result, case: str, folder: Path) -> list[Path]:
        """xy path, position errors, wheel speeds and motor voltages of one case (run 0 first)."""
        t = result.time
        pos, ref = result["handle_position"], result["handle_reference_exact"]
        files = [plotting.save(plotting.xy_figure(pos, ref[0], f"{case}: path of the point h"), folder / f"{case}_xy.png")]
        err = pos[0] - ref[0]
        files.append(
            plotting.save(
                plotting.series_figure(
                    t,
                    [
                        ("x error", "m", [("x_d - x_h", -err[:, 0], "-")]),
                        ("y error", "m", [("y_d - y_h", -err[:, 1], "-")]),
                        ("|error|", "m", [("|p_d - h|", np.linalg.norm(err, axis=-1), "-")]),
                    ],
                    f"{case}: position error of h (run 0)",
                ),
                folder / f"{case}_errors.png",
            )
        )
        if "wheel_speed_reference" in result:
            w_true = np.stack([result["state.phi_right"][0], result["state.phi_left"][0]], -1)
            w_true = np.gradient(w_true, t, axis=0)
            panels = []
            for i, side in enumerate(("right", "left")):
                panels.append(
                    (
                        f"{side} wheel",
                        "rad/s",
                        [
                            ("reference", result["wheel_speed_reference"][0, :, i], "k--"),
                            ("encoder", result["wheel_speed_measured"][0, :, i], "-"),
                            ("true", w_true[:, i], "-"),
                        ],
                    )
                )
            files.append(plotting.save(plotting.series_figure(t, panels, f"{case}: wheel speeds (run 0)"), folder / f"{case}_wheel_speeds.png"))
            volts = result["voltage"][0]
            files.append(
                plotting.save(
                    plotting.series_figure(
                        t,
                        [("voltage", "V", [("right", volts[:, 0], "-"), ("left", volts[:, 1], "-")])],
                        f"{case}: motor voltages (run 0)",
                    ),
                    folder / f"{case}_voltages.png",
                )
            )
        return files


@registry("loop").register("tracking", TrackingConfig)
def tracking_loop() -> TrackingLoop:
    """Trajectory tracking of a differential-drive robot (seed 001 Fig. 5)."""
    return TrackingLoop()
