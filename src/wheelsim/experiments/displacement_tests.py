"""Seed 001 sec. 3.5, Table 3: straight-line displacement tests watched four ways.

The seed drove its robot along four straight lines and measured each run four ways: by hand (tape
and stopwatch), by the robot's odometry without and with the trajectory controller in the loop,
and by a fixed SICK LMS291 scanner tracking a reflective object on the robot. This module
simulates the same tests on a robot with stated imperfections and measures them the same four
ways:

1. ground truth ("manual"): the true displacement of the axle centre, rounded to the tape's
   resolution, and the true mean speed over the steady-state window;
2. odometry, open loop: the wheel PI loops follow the reference speed along the line, no
   trajectory controller; the odometry (seed 001 Fig. 5, blocks 5-8) integrates the Hall speeds;
3. odometry with the Martins tanh trajectory controller (seed 001 eq. 20) closing the loop on that
   same odometry: the robot's own estimate;
4. a simulated scanner (:mod:`wheelsim.sensors.lidar`): background subtraction, the target's mean
   point per scan, displacements from the fixes averaged while the robot stands still, speeds from
   a least-squares fit of the fixes against their time stamps.

Each mode is scored by a MONITORING error (against the truth of the same run) and the robot by a
TRACKING error (the truth against the intended); both, and the reusable machinery of the tests
(timeline, scanner track: ``TestTimeline``, ``lidar_track``, ``interpolate_poses``, the error
functions), are defined in :mod:`wheelsim.experiments.displacement_monitoring`; import them from there.

Each run's loop is a ``closed_loop`` composition (:meth:`Loop.composition`, the blocks by their
registered YAML types: ``hall_encoder``, ``odometry``, ``martins_tanh`` or ``open_loop_velocity``
on the delayed line, ``wheel_speed_reference``, ``pi``); this module keeps what is the paper's:
the tests, their timeline, the scanner's view, the metrics, tables and figures.

Each test's reference is a :class:`~wheelsim.planning.paths.Line` for the controlled point h (a
ahead of the axle) with a trapezoidal speed profile, started after a rest (so the scanner sees
the robot standing) and followed by another rest while the robot settles.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..planning.delayed import Delayed
from ..planning.paths import Line
from ..scenario.closed_loop import Composition, compose
from ..scenario.components import (
    DifferentialDriveConfig,
    HallEncoderConfig,
    MartinsTanhConfig,
    PIConfig,
    build_hall,
    build_martins,
    build_pi,
    wheel_speed_loop,
)
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, Strict, step_problems
from ..sensors.lidar import (
    CircleTarget,
    LidarScanner,
    PlateTarget,
    Room,
    circle_centre_from_mean,
    track_velocity,
    window_mean,
)
from ..sim import Result, run_generators
from . import displacement_report
from .displacement_monitoring import (
    TestTimeline,
    interpolate_poses,
    lidar_track,
    monitoring_error,
    tracking_error,
)

__all__ = [
    "LidarConfig",
    "MonitoringConfig",
    "DisplacementTest",
    "Config",
    "Loop",
]

MODES = ("with_controller", "lidar", "lidar_centre", "open_loop")


# ---------------------------------------------------------------------------------------- schema
class RoomConfig(Strict):
    x_min: float = 0.0
    y_min: float = 0.0
    x_max: float = Field(5.0, description="[m]")
    y_max: float = Field(4.0, description="[m]")

    @model_validator(mode="after")
    def _check(self):
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise ValueError("need x_max > x_min and y_max > y_min")
        return self


class TargetConfig(Strict):
    """The reflective object on the robot, in the scan plane."""

    shape: Literal["circle", "plate"] = "circle"
    radius: float = Field(0.03, gt=0, description="cylinder radius [m] (shape: circle)")
    width: float = Field(0.1, gt=0, description="plate width [m] (shape: plate)")
    angle: float = Field(0.0, description="plate direction against the robot's heading [rad] (shape: plate)")
    offset: tuple[float, float] = Field((0.0, 0.0), description="target position in the robot frame [m]")

    def build(self):
        if self.shape == "circle":
            return CircleTarget(self.radius, tuple(self.offset))
        return PlateTarget(self.width, tuple(self.offset), self.angle)


class LidarConfig(Strict):
    """The fixed scanner, its room and target, and the segmentation settings."""

    position: tuple[float, float] = Field((2.3, 0.3), description="scanner origin in the room [m]")
    heading: float = Field(math.pi / 2, description="direction of the middle beam [rad]")
    field_of_view: float = Field(math.pi, gt=0, le=2 * math.pi, description="[rad]")
    angular_resolution: float = Field(math.radians(0.5), gt=0, description="[rad]")
    scan_period: float = Field(1 / 37.5, gt=0, description="[s]")
    first_scan_time: float = Field(0.0, ge=0, description="time stamp of the first scan [s]")
    max_range: float = Field(8.0, gt=0, description="range reported without echo [m]")
    range_noise_std: float = Field(0.01, ge=0, description="1-sigma range noise [m]")
    range_resolution: float = Field(0.001, ge=0, description="range quantum [m]")
    room: RoomConfig = Field(default_factory=RoomConfig)
    target: TargetConfig = Field(default_factory=TargetConfig)
    background_scans: int = Field(50, ge=1, description="empty-room scans averaged into the background")
    threshold: float = Field(0.1, gt=0, description="foreground: this much nearer than the background [m]")
    max_gap: int = Field(1, ge=0, description="missing beams allowed inside a cluster")
    max_jump: float = Field(0.1, gt=0, description="largest range step inside a cluster [m]")
    speed_scans: int = Field(20, ge=1, description="scans between the two fixes of one speed sample (Fig. 9)")

    def scanner(self) -> LidarScanner:
        return LidarScanner(
            position=tuple(self.position), heading=self.heading, field_of_view=self.field_of_view,
            angular_resolution=self.angular_resolution, scan_period=self.scan_period, max_range=self.max_range,
            range_noise_std=self.range_noise_std, range_resolution=self.range_resolution,
            first_scan_time=self.first_scan_time,
        )


class MonitoringConfig(Strict):
    """Timing of every test and the measurement windows."""

    acceleration: float = Field(0.05, gt=0, description="ramp acceleration of the references [m/s^2]")
    rest_before: float = Field(2.0, gt=0, description="robot at rest before the reference starts [s]")
    rest_after: float = Field(10.0, gt=0, description="run time after the reference stops [s]")
    rest_window: float = Field(1.0, gt=0, description="scanner fixes averaged at rest, start and end [s]")
    speed_window_delay: float = Field(2.0, ge=0, description="skipped at the start of the speed plateau [s]")
    min_speed_window: float = Field(1.0, gt=0, description="shortest speed window [s]")
    tape_resolution: float = Field(0.001, ge=0, description="resolution of the manual displacement [m]; 0 = exact")

    @model_validator(mode="after")
    def _check(self):
        if self.rest_window > min(self.rest_before, self.rest_after):
            raise ValueError("rest_window must fit in rest_before and rest_after")
        return self


class DisplacementTest(Strict):
    """One straight-line test: where to, how fast."""

    displacement: tuple[float, float] = Field(..., description="intended (dx, dy) [m]")
    speed: float = Field(..., gt=0, description="cruise speed [m/s]")
    acceleration: float | None = Field(None, gt=0, description="overrides monitoring.acceleration [m/s^2]")
    initial_heading: float | None = Field(None, description="robot heading at the start [rad]; default along the line")

    @model_validator(mode="after")
    def _check(self):
        if math.hypot(*self.displacement) == 0:
            raise ValueError("displacement must be non-zero")
        return self


class Config(CommonConfig):
    """Schema of a ``loop: displacement_tests`` scenario (seed 001 Table 3)."""

    robot: DifferentialDriveConfig = Field(default_factory=DifferentialDriveConfig)
    encoder: HallEncoderConfig = Field(default_factory=HallEncoderConfig)
    speed_controller: PIConfig = Field(default_factory=PIConfig)
    trajectory_controller: MartinsTanhConfig = Field(default_factory=MartinsTanhConfig)
    lidar: LidarConfig = Field(default_factory=LidarConfig)
    monitoring: MonitoringConfig = Field(default_factory=MonitoringConfig)
    tests: dict[str, DisplacementTest] = Field(..., min_length=1)
    path: Literal["auto", "fused", "python"] = Field("auto", description="how to run the loops (auto: fused when it can)")


# ---------------------------------------------------------------------------------------- the loop
def _metric_units() -> dict[str, str]:
    units = {}
    for who in ("intended", "truth", "open_loop.truth") + MODES:
        units.update({f"{who}.x": "m", f"{who}.y": "m", f"{who}.speed": "m/s"})
    for who in MODES:
        units.update({f"{who}.monitoring_error_x": "%", f"{who}.monitoring_error_y": "m", f"{who}.monitoring_error_speed": "%"})
    for who in ("with_controller", "open_loop"):
        units.update({f"{who}.tracking_error_x": "%", f"{who}.tracking_error_y": "m", f"{who}.tracking_error_speed": "%"})
    units["open_loop.ratio_x"] = units["with_controller.ratio_x"] = units["with_controller.tracking_ratio_x"] = "1"
    return units


@registry("loop").register("displacement_tests", Config)
class Loop:
    """Seed 001 Table 3: four straight-line tests, each watched by hand, odometry and a LIDAR."""

    metric_units = _metric_units()
    perturbable: tuple[str, ...] = ()

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps) -> list[tuple[tuple, str]]:
        problems = []
        if cfg.robot.initial_pose[2] != 0.0:
            problems.append((("robot", "initial_pose"), "the start heading comes from each test's initial_heading; give 0 here"))
        room = cfg.lidar.room
        if not (room.x_min < cfg.lidar.position[0] < room.x_max and room.y_min < cfg.lidar.position[1] < room.y_max):
            problems.append((("lidar", "position"), "the scanner must stand inside the room"))
        for name, test in cfg.tests.items():
            x0, y0 = cfg.robot.initial_pose[:2]
            x1, y1 = x0 + test.displacement[0], y0 + test.displacement[1]
            for x, y in ((x0, y0), (x1, y1)):
                if not (room.x_min < x < room.x_max and room.y_min < y < room.y_max):
                    problems.append((("tests", name, "displacement"), "the test leaves the room of lidar.room"))
                    break
        # every block period and the encoder latency in whole plant steps (the run's duration is rounded
        # up to one; sim.record_period is checked by the sim section; the scanner is not an engine block)
        problems += step_problems(
            cfg.sim.dt, [(("encoder", "latency"), cfg.encoder.latency)],
            [(("encoder", "period"), cfg.encoder.period), (("trajectory_controller", "period"), cfg.trajectory_controller.period),
             (("speed_controller", "period"), cfg.speed_controller.period)],
        )
        return problems

    # ------------------------------------------------------------------ simulation
    def line_of(self, cfg: Config, name: str) -> tuple[Line, float]:
        """The reference line of the point h and the start heading of test ``name``."""
        test = cfg.tests[name]
        dx, dy = test.displacement
        heading = math.atan2(dy, dx) if test.initial_heading is None else float(test.initial_heading)
        a = cfg.trajectory_controller.handle_distance
        x0, y0 = cfg.robot.initial_pose[:2]
        h0 = (x0 + a * math.cos(heading), y0 + a * math.sin(heading))
        accel = test.acceleration or cfg.monitoring.acceleration
        return Line(h0, (h0[0] + dx, h0[1] + dy), test.speed, accel), heading

    def timeline(self, cfg: Config, name: str) -> TestTimeline:
        line, _ = self.line_of(cfg, name)
        mon = cfg.monitoring
        return TestTimeline.of(line, mon.rest_before, mon.rest_after, mon.speed_window_delay, mon.min_speed_window,
                               mon.rest_window, cfg.sim.dt)

    def composition(self, cfg: Config, name: str, with_controller: bool) -> Composition:
        """The loop of one test as a ``closed_loop`` composition: Hall encoders -> odometry -> Martins tanh
        (mode 3) or the open-loop speed command (mode 2) on the delayed line -> wheel-speed references
        -> PI per wheel -> the robot, every controller on the robot's nominal geometry."""
        line, heading = self.line_of(cfg, name)
        timeline = self.timeline(cfg, name)
        robot = cfg.robot
        pose0 = (robot.initial_pose[0], robot.initial_pose[1], heading)
        traj = cfg.trajectory_controller
        path = {"type": "line", "start": line.start, "end": line.end, "speed": line.speed, "acceleration": line.acceleration}
        if with_controller:
            command = build_martins(traj, path)
        else:
            command = {"type": "open_loop_velocity", "name": "open_loop_command", "period": traj.period, "path": path}
        blocks = wheel_speed_loop(robot, build_hall(cfg.encoder, robot), build_pi(cfg.speed_controller, robot),
                                  {**command, "start_delay": timeline.start}, traj.period, initial_pose=pose0)
        sim = {**cfg.sim.model_dump(), "duration": timeline.duration}
        mode = "with_controller" if with_controller else "open_loop"
        document = {"name": f"{cfg.name}.{name}.{mode}", "seed": cfg.seed, "sim": sim, "path": cfg.path,
                    "plant": {"type": "differential_drive", **robot.model_dump(), "initial_pose": pose0}, "blocks": blocks}
        return compose(document, file=f"{cfg.name}, test {name} ({mode})")

    def simulate(self, cfg: Config, name: str, with_controller: bool, batch: int, run_indices, seed: int) -> Result:
        """One test as a batch, with the trajectory controller (mode 3) or open loop (mode 2)."""
        timeline = self.timeline(cfg, name)
        composition = self.composition(cfg, name, with_controller)
        result = composition.run(run_indices if run_indices is not None else range(batch), seed)
        batch = result.batch_size
        r_nom = cfg.robot.nominal_wheel_radius
        line, _ = self.line_of(cfg, name)
        path = Delayed(line, timeline.start)
        ref = path.position(result.time)
        result.signals["reference"] = np.broadcast_to(ref, (batch,) + ref.shape).copy()
        result.units["reference"] = "m"
        result.labels["reference"] = ("x", "y")
        w = result["wheel_speed_measured"]
        result.signals["speed_estimate"] = r_nom * (w[..., 0] + w[..., 1]) / 2.0  # eq. (18) on the Hall speeds
        result.units["speed_estimate"] = "m/s"
        result.meta.update(test=name, with_controller=with_controller, timeline=timeline.__dict__)
        return result

    def observe(self, cfg: Config, name: str, result: Result, run_indices, seed: int) -> Result:
        """The scanner's record of a run: scan times, fixes, true target points."""
        lid = cfg.lidar
        scanner = lid.scanner()
        times = scanner.scan_times(float(result.time[-1]))
        poses = interpolate_poses(result.time, result["state"][..., :3], times)
        rngs = run_generators(seed, run_indices, f"lidar/{name}")
        data = lidar_track(scanner, Room(**lid.room.model_dump()), lid.target.build(), times, poses, rngs,
                           lid.background_scans, lid.threshold, lid.max_gap, lid.max_jump)
        signals = {"fix": data["fix"], "n_points": data["n_points"].astype(float), "target": data["target"]}
        units = {"fix": "m", "n_points": "points", "target": "m"}
        labels = {"fix": ("x", "y"), "target": ("x", "y")}
        if lid.target.shape == "circle":
            signals["fix_centre"] = circle_centre_from_mean(data["fix"], scanner.position, lid.target.radius)
            units["fix_centre"], labels["fix_centre"] = "m", ("x", "y")
        return Result(time=times, signals=signals, units=units, labels=labels,
                      meta={"test": name, "scanner": lid.model_dump(mode="json"), "seed": int(seed),
                            "run_indices": [int(r) for r in run_indices]})

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        results, metrics = {}, {}
        batch = len(run_indices)
        for name in cfg.tests:
            closed = self.simulate(cfg, name, True, batch, run_indices, seed)
            opened = self.simulate(cfg, name, False, batch, run_indices, seed)
            scans = self.observe(cfg, name, closed, run_indices, seed)
            results[name], results[f"{name}_open_loop"], results[f"{name}_lidar"] = closed, opened, scans
            for key, values in self.test_metrics(cfg, name, closed, opened, scans).items():
                metrics[f"{name}.{key}"] = values
        return results, metrics

    # ------------------------------------------------------------------ evaluation
    @staticmethod
    def _true_speed(result: Result, window) -> np.ndarray:
        """Tape and stopwatch over the window: |p(t1) - p(t0)| / (t1 - t0) of the axle centre."""
        t = result.time
        p = result["state"][..., :2]
        i0, i1 = np.searchsorted(t, window[0]), np.searchsorted(t, window[1], side="right") - 1
        return np.linalg.norm(p[:, i1] - p[:, i0], axis=-1) / (t[i1] - t[i0])

    @staticmethod
    def _robot_speed(result: Result, window) -> np.ndarray:
        """Mean of the robot's own speed estimate (eq. 18 on the Hall speeds) over the window."""
        sel = (result.time >= window[0]) & (result.time <= window[1])
        return result["speed_estimate"][:, sel].mean(axis=-1)

    def test_metrics(self, cfg: Config, name: str, closed: Result, opened: Result, scans: Result) -> dict[str, np.ndarray]:
        """Values and errors of every mode of one test (module docstring)."""
        test = cfg.tests[name]
        tl = self.timeline(cfg, name)
        batch = closed.batch_size
        res = cfg.monitoring.tape_resolution

        def tape(value):
            return np.round(value / res) * res if res > 0 else value

        def displacement(series):
            return series[:, -1] - series[:, 0]

        window = tl.speed_window
        out: dict[str, np.ndarray] = {}
        out["intended.x"] = np.full(batch, float(test.displacement[0]))
        out["intended.y"] = np.full(batch, float(test.displacement[1]))
        out["intended.speed"] = np.full(batch, float(test.speed))
        for prefix, result in (("truth", closed), ("open_loop.truth", opened)):
            d = tape(displacement(result["state"][..., :2]))
            out[f"{prefix}.x"], out[f"{prefix}.y"] = d[:, 0], d[:, 1]
            out[f"{prefix}.speed"] = self._true_speed(result, window)
        for mode, result in (("with_controller", closed), ("open_loop", opened)):
            d = displacement(result["pose_estimate"][..., :2])
            out[f"{mode}.x"], out[f"{mode}.y"] = d[:, 0], d[:, 1]
            out[f"{mode}.speed"] = self._robot_speed(result, window)
        for mode, signal in (("lidar", "fix"), ("lidar_centre", "fix_centre")):
            if signal not in scans:
                continue
            track = scans[signal]
            d = window_mean(scans.time, track, *tl.final_rest) - window_mean(scans.time, track, *tl.initial_rest)
            out[f"{mode}.x"], out[f"{mode}.y"] = d[:, 0], d[:, 1]
            out[f"{mode}.speed"] = np.linalg.norm(track_velocity(scans.time, track, *window), axis=-1)
        for mode in MODES:
            if f"{mode}.x" not in out:
                continue
            truth = "open_loop.truth" if mode == "open_loop" else "truth"
            out[f"{mode}.monitoring_error_x"] = monitoring_error(out[f"{mode}.x"], out[f"{truth}.x"])
            out[f"{mode}.monitoring_error_y"] = np.abs(out[f"{mode}.y"] - out[f"{truth}.y"])
            out[f"{mode}.monitoring_error_speed"] = monitoring_error(out[f"{mode}.speed"], out[f"{truth}.speed"])
        for mode, truth in (("with_controller", "truth"), ("open_loop", "open_loop.truth")):
            out[f"{mode}.tracking_error_x"] = tracking_error(out[f"{truth}.x"], out["intended.x"])
            out[f"{mode}.tracking_error_y"] = np.abs(out[f"{truth}.y"] - out["intended.y"])
            out[f"{mode}.tracking_error_speed"] = tracking_error(out[f"{truth}.speed"], out["intended.speed"])
        # signed ratios (the errors above are absolute values): odometry over truth in both modes, and the
        # truth over the intended displacement with the controller; their closed forms are in the config
        out["open_loop.ratio_x"] = out["open_loop.x"] / out["open_loop.truth.x"]
        out["with_controller.ratio_x"] = out["with_controller.x"] / out["truth.x"]
        out["with_controller.tracking_ratio_x"] = out["truth.x"] / out["intended.x"]
        return out

    def artifacts(self, outcome, folder: Path) -> list[Path]:
        """``loop_<test>_<mode>.yaml``: each run's loop as a runnable ``closed_loop`` file."""
        cfg: Config = outcome.scenario.config
        files = []
        for name in cfg.tests:
            for with_controller, mode in ((True, "with_controller"), (False, "open_loop")):
                note = (f"The loop of test {name} of {cfg.name} ({mode.replace('_', ' ')}), as a closed_loop "
                        "composition; the scanner, the metrics and Table 3 are the experiment's "
                        "(experiments/displacement_tests.py).")
                files.append(self.composition(cfg, name, with_controller).write(folder / f"loop_{name}_{mode}.yaml", note,
                                                                                 seed=outcome.seed))
        return files

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:
        """Table 3 in the seed's layout, the two kinds of error, and the seed beside ours (run 0)."""
        return displacement_report.tables(outcome)

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Seed Fig. 8 (paths of the four modes, test 1), Fig. 9 (speeds, test 1), all paths."""
        return displacement_report.figures(outcome, Path(folder), lambda t: self.timeline(outcome.scenario.config, t))
