"""The trajectory-tracking loop of seed 001 (Fig. 5), as a registered scenario loop.

Blocks, in the order they run each sample: Hall encoders -> odometry (or the true pose) -> Martins
tanh controller (eq. 20) -> wheel-speed references (inverse eq. 18) -> PI per wheel (eq. 13) -> the
motor-driven differential drive. With ``robot.type: unicycle`` the inner loop is skipped: the
velocity command drives the kinematic robot directly and the controller sees the true pose.

Each case (``cases:``) is one reference path; metrics are computed for the controlled point h.

The loop of a case is a ``closed_loop`` composition (:meth:`TrackingLoop.composition`: blocks
``hall_encoder``, ``odometry`` or ``pose_sensor``, ``martins_tanh`` on the case's path,
``wheel_speed_reference``, ``pi``, by their YAML types), validated and wired by
:func:`~wheelsim.scenario.closed_loop.compose`; the run folder keeps it as ``loop_<case>.yaml``.
The sections here say what the paper varies (robot, encoder, PI tuning, controller, paths); the
composition is derived from them (the PI gains by direct synthesis on the nominal robot, the
firmware's geometry from it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from .. import metrics as m
from .. import plotting
from ..sim import Result
from .closed_loop import Composition, compose
from .component_spec import ComponentSpec
from .components import DifferentialDriveConfig, wheel_speed_loop
from .registry import registry
from .schema import CommonConfig, Strict, step_problems

__all__ = ["TrackingCase", "TrackingConfig", "TrackingLoop"]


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
    path: Literal["auto", "fused", "python"] = Field("auto", description="how to run the loop (auto: fused when it can)")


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

    def run_population(self, scenarios, run_indices: list[int], seed: int) -> list[tuple[dict, dict, np.ndarray]]:
        """Several scenarios of this loop (a tuner's candidates) as one fused batch per case (:mod:`wheelsim.sim.stacking`).

        Each scenario runs ``run_indices`` (common random numbers); returns per scenario
        ({case: Result}, metrics, (R,) diverged in any case), bitwise what :meth:`run` gives for
        it alone. StackingError when their loops differ in structure (another path, period, ...).
        """
        from ..sim.stacking import run_stacked
        from .runner import perturbed_components

        robots = [perturbed_components(sc, run_indices)[("robot",)] for sc in scenarios]
        out = [({}, {}, np.zeros(len(run_indices), dtype=bool)) for _ in scenarios]
        for case in scenarios[0].config.cases:
            sims = [self.composition(sc.config, sc.components, case).simulator(plant=robot)
                    for sc, robot in zip(scenarios, robots)]
            stacked = run_stacked(sims, [run_indices] * len(sims), seed)
            for sc, (results, metrics, diverged), res, div in zip(scenarios, out, stacked.results, stacked.diverged):
                comps = sc.components
                path = registry("path").get(sc.config.cases[case].reference.type).build(comps[("cases", case, "reference")])
                self._add_handle(res, comps[("trajectory_controller",)].handle_distance, path)
                res.meta["case"] = case
                results[case] = res
                metrics.update({f"{case}.{name}": values for name, values in self.metrics(res).items()})
                diverged |= div
        return out

    def tables(self, outcome) -> list[str]:
        return []

    def artifacts(self, outcome, folder: Path) -> list[Path]:
        """``loop_<case>.yaml``: each case's loop as a runnable ``closed_loop`` file (the nominal robot)."""
        cfg = outcome.scenario.config
        note = ("The loop of case {case} of {name}, as a closed_loop composition. It runs the NOMINAL robot "
                "(a Monte Carlo perturbs the plant section per run) and records every signal; "
                "the point h and its metrics are the tracking loop's (scenario/tracking.py).")
        return [self.composition(cfg, outcome.scenario.components, case).write(
                    folder / f"loop_{case}.yaml", note.format(case=case, name=cfg.name), seed=outcome.seed)
                for case in cfg.cases]

    def composition(self, cfg: TrackingConfig, comps: dict[tuple, Any], case: str) -> Composition:
        """The loop of one case as a ``closed_loop`` composition (module docstring; controllers on the nominal robot).

        Encoder -> odometry (or the true pose) -> Martins tanh on the case's path -> wheel-speed
        references -> PI per wheel -> the robot; for a unicycle, true pose -> Martins tanh -> robot.
        """
        nominal = comps[("robot",)]
        traj = comps[("trajectory_controller",)]
        path = {"type": cfg.cases[case].reference.type, **comps[("cases", case, "reference")].model_dump()}
        martins = registry("trajectory_controller").get(cfg.trajectory_controller.type).build(traj, path)
        truth = {"type": "pose_sensor", "name": "pose_sensor", "period": traj.period, "output": "pose_estimate"}
        if isinstance(nominal, DifferentialDriveConfig):
            encoder = registry("sensor").get(cfg.encoder.type).build(comps[("encoder",)], nominal)
            pi = registry("speed_controller").get(cfg.speed_controller.type).build(comps[("speed_controller",)], nominal)
            pose = truth if traj.pose_source == "truth" else None
            blocks = wheel_speed_loop(nominal, encoder, pi, martins, traj.period, pose=pose)
        else:  # kinematic robot: the velocity command is the plant input
            blocks = [truth, {**martins, "output": registry("plant").get(cfg.robot.type).build(nominal).input_signal}]
        sim = {**cfg.sim.model_dump(), "duration": cfg.cases[case].duration or cfg.sim.duration}
        document = {"name": f"{cfg.name}.{case}", "seed": cfg.seed, "sim": sim, "path": cfg.path,
                    "plant": {"type": cfg.robot.type, **nominal.model_dump()}, "blocks": blocks}
        return compose(document, file=f"{cfg.name}, case {case}")

    def simulate(self, cfg: TrackingConfig, comps: dict[tuple, Any], robot: Any, case: str, batch: int, run_indices, seed: int) -> Result:
        """Run one case's composition on the batch; ``robot`` (the plant) may carry per-run arrays."""
        composition = self.composition(cfg, comps, case)
        result = composition.run(run_indices if run_indices is not None else range(batch), seed, plant=robot)
        path = registry("path").get(cfg.cases[case].reference.type).build(comps[("cases", case, "reference")])
        self._add_handle(result, comps[("trajectory_controller",)].handle_distance, path)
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
        batch = pos.shape[0]
        err = pos - ref if batch > 1 else pos[0] - ref[0]  # a Monte Carlo batch is drawn as a band
        files.append(
            plotting.save(
                plotting.series_figure(
                    t,
                    [
                        ("x error", "m", [("$x_d - x_h$", -err[..., 0], "-")]),
                        ("y error", "m", [("$y_d - y_h$", -err[..., 1], "-")]),
                        ("|error|", "m", [(r"$\|p_d - h\|$", np.linalg.norm(err, axis=-1), "-")]),
                    ],
                    f"{case}: position error of h " + ("(run 0)" if batch == 1 else f"({batch} runs)"),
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
