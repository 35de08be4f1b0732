"""Seed 004 sec. 3.1: two-degree-of-freedom velocity control against feedback-only, fairly compared.

What is compared (``loop: seed004_velocity_control``): the two structures of
:mod:`wheelsim.experiments.seed004_velocity_loop` on the same robot, actuator chain, acceleration
budget and sensing, with the SAME feedback gains, tuned per axis up to the loop's own phase-margin
limit (45 deg) on that sensing. For each sensing (``sensing.fusions``: encoders only, the Hall
quantisation and its low-pass; or the paper's encoders + gyro + accelerometer Kalman filter),
each command profile (``steps``, ``ramp_turn``, ``random``) and each robot (nominal, then the four
corners mass x (1 -+ m), motor constants k_M and k_EMF x (1 -+ k)) both structures run; the
controllers always use the nominal model.

Metrics, per sensing, structure, profile and axis (x, y, omega), on the TRUE robot-frame velocity:

- ``rmse_command``: against the command v_cmd itself;
- ``rmse_rate_limited``: against the command rate-limited to the acceleration budget (the best
  any controller with that budget can do; never against the 2DOF's own reference v_d);
- ``peak_voltage``: largest |U_i| of the four motors;
- on ``steps``: ``rise_time`` (10 % to 90 % of the step) and ``overshoot_pct``.

Each is given for the nominal robot (``nominal``) and as the largest over the four corners
(``worst``). ``pooled`` pools the samples of ``ramp_turn`` and ``random``: a step is limited by
the acceleration budget (traction) for any controller, and its error against the command is
mostly the ramp no controller can avoid, so steps are reported (rise time, overshoot) but not
pooled. The claims of the issue are computed as metrics, not assumed, per random sequence
(:func:`~wheelsim.experiments.seed004_velocity_sweep.claims_of`; ``<fusion>.run_sequence.*`` for the
run's own seed, ``<fusion>.sequence.<q>.*`` for every seed q of ``profiles.random_sequences``, all
of them one batch), and ``claims.<fusion>.*`` is the WORST over those sequences:

- ``rotation_rmse_reduction`` = 1 - RMSE_2DOF / RMSE_FB, omega against the command, nominal,
  pooled (the issue: >= 0.30 on realistic sensing); ``best_rotation_rmse_reduction`` its largest;
- ``translation_rmse_reduction`` = the smaller of the x and y reductions against the rate-limited
  command (>= 0.20);
- ``worst_corner_ratio``: at the worst corner (the largest RMSE against the command over both
  structures, each axis normalised by its nominal feedback-only RMSE, summed over the axes;
  ``worst_corner``, 1-4, the index into ``CORNERS``), the largest over the axes of
  RMSE_2DOF / RMSE_FB against the command (the issue: <= 1); ``worst_sequence`` the seed where the
  largest occurs;
- ``max_corner_ratio``: the same ratio's largest value over every corner (no claim: where a corner
  makes the robot STRONGER than modelled, the feedback-only loop turns the extra strength into more
  acceleration than the budget, while the 2DOF keeps to its planned reference);
- ``<fusion>.corner_ratio.<corner>.<axis>``: the run sequence's ratio for every robot and axis.

The same budget for both structures: the acceleration budget, and (``control.voltage_envelope``)
the voltage envelope f U_max the feed-forward plans in, held on the state controller's output in
both; the random commands are scaled into that envelope (``profiles.random_within_envelope``).

``margin.<fusion>.*``: the feedback-only loop's crossover and phase margin identified on the
simulated loop by sine injection against the linear model's, at each of ``margin.bandwidth_factors``
(:mod:`~wheelsim.experiments.seed004_loop_margin`); ``deviation_max`` the largest |simulated - model|.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from ..models.ssl4_params import ERFORCE_ROBOT, SSL4Params
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, Strict, step_problems
from ..sim import Result, Simulator
from .seed004_velocity_sweep import CORNERS, claims_of, pooled_rmse, robot_velocity, sweep
from .seed004_velocity_loop import (
    STRUCTURES,
    FeedbackDesign,
    LoopSettings,
    build_velocity_loop,
    design_feedback,
    inside_envelope,
    ramp_turn_commands,
    random_commands,
    rate_limited,
    sample_hold,
    step_commands,
)

__all__ = ["Config", "Loop", "ControlSection", "SensingSection", "loop_settings", "corner_robots", "step_metrics", "AXES", "PROFILES"]

AXES = ("x", "y", "omega")
PROFILES = ("steps", "ramp_turn", "random")


class ControlSection(Strict):
    """``control:``: what both structures share."""

    period: float = Field(1e-3, gt=0, description="sensors, filter, controller and torque loop period [s]")
    accel_limit: tuple[float, float, float] = Field((4.0, 4.0, 40.0), description="acceleration budget [m/s^2, m/s^2, rad/s^2]")
    feedforward_gains: tuple[float, float, float] = Field((40.0, 40.0, 40.0), description="K_ff of eq. (3) [1/s]")
    voltage_fraction: float = Field(0.8, gt=0, le=1, description="f: the voltage envelope f U_max both structures are held in "
                                    "(the feed-forward plans v_d in it)")
    voltage_envelope: bool = Field(True, description="hold the state controller's output in f U_max in both structures "
                                   "(false: only the feed-forward plans in it, the feedback-only loop may drive U_max)")
    phase_margin: float = Field(45.0, gt=0, lt=90, description="margin the feedback is tuned down to [deg]")


class SensingSection(Strict):
    """``sensing:``: Hall encoders, IMU and the velocity filter."""

    fusions: list[Literal["encoders", "encoders_gyro_accel"]] = Field(["encoders", "encoders_gyro_accel"], min_length=1)
    hall_pulses_per_rev: int = Field(48, ge=1, description="Hall edges per motor revolution (EC45 flat: 8 pole pairs x 6)")
    imu_cutoff: float = Field(98.0, gt=0, description="IMU low-pass cutoff [Hz]")
    gyro_std: float = Field(2e-3, ge=0, description="gyro noise per sample [rad/s]")
    accel_std: float = Field(0.1, ge=0, description="accelerometer noise per sample [m/s^2]")
    kalman_accel_std: float = Field(0.1, gt=0, description="the filter's accelerometer sigma [m/s^2]")
    kalman_angular_accel_std: float = Field(200.0, gt=0, description="the filter's rotation random walk [rad/s^2]")


class MismatchSection(Strict):
    """``mismatch:``: the four corners of the true robot against the controllers' nominal model."""

    mass: float = Field(0.2, ge=0, lt=1, description="relative mass error m")
    motor_constants: float = Field(0.1, ge=0, lt=1, description="relative error k of k_M and k_EMF (together)")


class ProfilesSection(Strict):
    """``profiles:``: the three command profiles."""

    step_amplitude: tuple[float, float, float] = Field((1.5, 2.0, 8.0), description="[m/s, m/s, rad/s]")
    step_hold: float = Field(0.7, gt=0, description="time per step [s]")
    ramp_speed: float = Field(2.0, gt=0, description="[m/s]")
    ramp_turn: float = Field(4.0, gt=0, description="[rad/s]")
    random_rate: tuple[float, float] = Field((50.0, 100.0), description="radio update rate range [Hz]")
    random_bandwidth: float = Field(0.5, gt=0, description="[Hz]")
    random_scale: tuple[float, float, float] = Field((1.0, 1.0, 3.0), description="standard deviation per axis")
    duration: float = Field(4.0, gt=0, description="simulated time of each profile [s]")
    random_within_envelope: bool = Field(True, description="scale each random command into the voltage envelope: "
                                         "velocities the robot can hold within control.voltage_fraction x U_max")
    random_sequences: list[int] = Field(list(range(1, 13)), description="seeds of the random SSL-like sequences the "
                                        "claims are checked on (each claim: its worst sequence); [] for the run's seed only")


class MarginSection(Strict):
    """``margin:``: the phase margin identified on the simulated feedback-only loop (sine injection)."""

    bandwidth_factors: list[float] = Field([1.0, 1.5], description="bandwidths measured, as multiples of the tuned "
                                           "ones (1: at the margin limit; [] skips the measurement)")
    points: int = Field(8, ge=2, description="frequencies per axis, log-spaced over 1-3 x the bandwidth")
    amplitude: float = Field(1.0, gt=0, description="injected sine [m/s^2, rad/s^2]")


class Config(CommonConfig):
    """Schema of ``loop: seed004_velocity_control``."""

    control: ControlSection = Field(default_factory=ControlSection)
    sensing: SensingSection = Field(default_factory=SensingSection)
    mismatch: MismatchSection = Field(default_factory=MismatchSection)
    profiles: ProfilesSection = Field(default_factory=ProfilesSection)
    margin: MarginSection = Field(default_factory=MarginSection)

    def settings(self, fusion: str) -> LoopSettings:
        return loop_settings(self.control, self.sensing, self.sim.dt, fusion)


def loop_settings(c: ControlSection, s: SensingSection, dt: float, fusion: str) -> LoopSettings:
    """The :class:`LoopSettings` of a ``control`` and a ``sensing`` section (commands on the plant step ``dt``)."""
    return LoopSettings(period=c.period, accel_limit=tuple(c.accel_limit), feedforward_gains=tuple(c.feedforward_gains),
                        voltage_fraction=c.voltage_fraction, phase_margin=c.phase_margin,
                        hall_pulses_per_rev=s.hall_pulses_per_rev, imu_cutoff=s.imu_cutoff, gyro_std=s.gyro_std,
                        accel_std=s.accel_std, kalman_accel_std=s.kalman_accel_std,
                        kalman_angular_accel_std=s.kalman_angular_accel_std, command_period=dt, fusion=fusion,
                        voltage_envelope=c.voltage_envelope)


def corner_robots(nominal: SSL4Params, mass: float, motor: float) -> SSL4Params:
    """The nominal robot and the four corners as one per-run batch, in the order of ``CORNERS``."""
    fm = np.array([1.0, 1 - mass, 1 - mass, 1 + mass, 1 + mass])
    fk = np.array([1.0, 1 - motor, 1 + motor, 1 - motor, 1 + motor])
    mot = dataclasses.replace(nominal.motor, torque_constant=nominal.motor.torque_constant * fk,
                              back_emf_constant=nominal.motor.back_emf_constant * fk)
    return dataclasses.replace(nominal, mass=nominal.mass * fm, motor=mot)


def step_metrics(time: np.ndarray, velocity: np.ndarray, start: float, end: float, target: float) -> tuple[float, float]:
    """(rise time 10 % -> 90 % [s], overshoot [%]) of one run's step to ``target`` in [start, end)."""
    sel = (time >= start) & (time < end)
    t, v = time[sel], velocity[sel] / target
    i10 = np.argmax(v >= 0.1) if np.any(v >= 0.1) else None
    i90 = np.argmax(v >= 0.9) if np.any(v >= 0.9) else None
    rise = float(t[i90] - t[i10]) if i10 is not None and i90 is not None else np.nan
    return rise, float(max(0.0, 100.0 * (v.max() - 1.0)))


@registry("loop").register("seed004_velocity_control", Config)
class Loop:
    """2DOF vs feedback-only velocity control on the SSL robot (module docstring)."""

    perturbable: tuple[str, ...] = ()
    metric_units = {"rmse_command": "", "rmse_rate_limited": "", "peak_voltage": "V", "rise_time": "s",
                    "overshoot_pct": "%", "bandwidth": "rad/s", "rotation_rmse_reduction": "",
                    "translation_rmse_reduction": "", "worst_corner_ratio": "", "worst_corner": "",
                    "max_corner_ratio": "", "best_rotation_rmse_reduction": "", "worst_sequence": "",
                    "sequences": "", "run_seed": "", "crossover": "rad/s", "phase_margin": "deg",
                    "phase_margin_min": "deg", "deviation_max": "deg"}

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = step_problems(cfg.sim.dt, [(("profiles", "duration"), cfg.profiles.duration)],
                                 [(("control", "period"), cfg.control.period)])
        if abs(cfg.control.period - cfg.sim.dt) > 1e-12:
            problems.append((("control", "period"), "the torque loop runs at the plant step: set it to sim.dt"))
        return problems

    def commands(self, cfg: Config, seed: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        p = cfg.profiles
        return {
            "steps": step_commands(p.step_amplitude, p.step_hold),
            "ramp_turn": ramp_turn_commands(p.ramp_speed, p.ramp_turn, 0.01),
            "random": self.random_sequence(cfg, seed),
        }

    @staticmethod
    def random_sequence(cfg: Config, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """The random SSL-like sequence of ``seed``, inside the voltage envelope if ``profiles.random_within_envelope``."""
        p = cfg.profiles
        times, values = random_commands(np.random.default_rng([seed, 4]), p.duration, p.random_rate,
                                        p.random_bandwidth, p.random_scale, dt=cfg.sim.dt)
        if p.random_within_envelope:
            values = inside_envelope(values, ERFORCE_ROBOT, cfg.control.voltage_fraction)
        return times, values

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        nominal = ERFORCE_ROBOT
        robots = corner_robots(nominal, cfg.mismatch.mass, cfg.mismatch.motor_constants)
        commands = self.commands(cfg, seed)
        results: dict[str, Result] = {}
        metrics: dict[str, np.ndarray] = {}
        n = len(run_indices)

        def put(name, value):
            metrics[name] = np.full(n, float(value))

        put("random.run_seed", seed)
        for fusion in cfg.sensing.fusions:
            s = cfg.settings(fusion)
            design = design_feedback(nominal, s)
            if cfg.margin.bandwidth_factors:
                self.margins(cfg, s, design, seed, fusion, put)
            for j, axis in enumerate(AXES):
                put(f"{fusion}.design.bandwidth_{axis}", design.bandwidth[j])
            pooled: dict[str, list] = {}
            ramp: dict[str, tuple] = {}  # per structure: the ramp-and-turn errors every swept sequence is pooled with
            for structure in STRUCTURES:
                errs_cmd, errs_rl = [], []
                for profile in PROFILES:
                    times, values = commands[profile]
                    plant, blocks = build_velocity_loop(robots, nominal, s, design, structure, times, values)
                    sim = Simulator(plant, blocks, dt=cfg.sim.dt, duration=cfg.profiles.duration,
                                    record_period=cfg.sim.dt, record=["velocity_command", "voltage", "velocity_estimate"])
                    res = sim.run(len(CORNERS), seed=seed, run_indices=list(range(len(CORNERS))))
                    res.meta.update(corners=list(CORNERS), fusion=fusion, structure=structure, profile=profile)
                    results[f"{fusion}.{structure}.{profile}"] = res
                    v = robot_velocity(res)
                    cmd = sample_hold(times, values, res.time)
                    rl = rate_limited(cmd, cfg.sim.dt, s.accel_limit)
                    e_cmd, e_rl = v - cmd[None], v - rl[None]
                    errs_cmd.append(e_cmd)
                    errs_rl.append(e_rl)
                    if profile == "ramp_turn":
                        ramp[structure] = (e_cmd, e_rl)
                    key = f"{fusion}.{structure}.{profile}"
                    peak = np.abs(res["voltage"]).max(axis=(1, 2))
                    put(f"{key}.nominal.peak_voltage", peak[0])
                    put(f"{key}.worst.peak_voltage", peak[1:].max())
                    for j, axis in enumerate(AXES):
                        r_cmd = np.sqrt(np.mean(e_cmd[..., j] ** 2, axis=1))
                        r_rl = np.sqrt(np.mean(e_rl[..., j] ** 2, axis=1))
                        put(f"{key}.nominal.rmse_command_{axis}", r_cmd[0])
                        put(f"{key}.worst.rmse_command_{axis}", r_cmd[1:].max())
                        put(f"{key}.nominal.rmse_rate_limited_{axis}", r_rl[0])
                        put(f"{key}.worst.rmse_rate_limited_{axis}", r_rl[1:].max())
                    if profile == "steps":
                        amp, hold, start = cfg.profiles.step_amplitude, cfg.profiles.step_hold, 0.1
                        windows = {"y": (start, start + hold, amp[1]), "x": (start + hold, start + 2 * hold, amp[0]),
                                   "omega": (start + 2 * hold, start + 3 * hold, amp[2])}
                        for j, axis in enumerate(AXES):
                            a, b, target = windows[axis]
                            sm = [step_metrics(res.time, v[r, :, j], a, b, target) for r in range(len(CORNERS))]
                            put(f"{key}.nominal.rise_time_{axis}", sm[0][0])
                            put(f"{key}.worst.rise_time_{axis}", max(x[0] for x in sm[1:]))
                            put(f"{key}.nominal.overshoot_pct_{axis}", sm[0][1])
                            put(f"{key}.worst.overshoot_pct_{axis}", max(x[1] for x in sm[1:]))
                # pooled over the two non-step profiles (steps are budget-limited for any controller): (corners, axes)
                pooled[structure] = (pooled_rmse(*errs_cmd[1:]), pooled_rmse(*errs_rl[1:]))
                for j, axis in enumerate(AXES):
                    put(f"{fusion}.{structure}.pooled.nominal.rmse_command_{axis}", pooled[structure][0][0, j])
                    put(f"{fusion}.{structure}.pooled.nominal.rmse_rate_limited_{axis}", pooled[structure][1][0, j])
                    put(f"{fusion}.{structure}.pooled.worst.rmse_command_{axis}", pooled[structure][0][1:, j].max())
                    put(f"{fusion}.{structure}.pooled.worst.rmse_rate_limited_{axis}", pooled[structure][1][1:, j].max())
            two, fb = pooled["two_dof"], pooled["feedback_only"]
            # every corner's and axis's ratio on the run's sequence (the claims are read off these)
            for c, corner in enumerate(CORNERS):
                for j, axis in enumerate(AXES):
                    put(f"{fusion}.corner_ratio.{corner}.{axis}", two[0][c, j] / fb[0][c, j])
            found = {"run": claims_of(two, fb)}
            # the same claims on every sequence of profiles.random_sequences, pooled with the ramp-and-turn
            sequences = [seed_ for seed_ in cfg.profiles.random_sequences if seed_ != seed]
            if sequences:
                swept = sweep(cfg, self.random_sequence, s, design, robots, sequences, ramp, seed)
                for seed_, (claims, peaks) in swept.items():
                    found[seed_] = claims
                    for name, value in claims.items():
                        put(f"{fusion}.sequence.{seed_}.{name}", value)
                    for structure, value in peaks.items():
                        put(f"{fusion}.sequence.{seed_}.{structure}.nominal.peak_voltage", value)
            for name, value in found["run"].items():
                put(f"{fusion}.run_sequence.{name}", value)
            # the claims: the worst over the sequences (the run's own and the swept ones)
            worst_ratio = max(found, key=lambda k: found[k]["worst_corner_ratio"])
            put(f"claims.{fusion}.rotation_rmse_reduction", min(c["rotation_rmse_reduction"] for c in found.values()))
            put(f"claims.{fusion}.best_rotation_rmse_reduction",
                max(c["rotation_rmse_reduction"] for c in found.values()))
            put(f"claims.{fusion}.translation_rmse_reduction",
                min(c["translation_rmse_reduction"] for c in found.values()))
            put(f"claims.{fusion}.worst_corner_ratio", found[worst_ratio]["worst_corner_ratio"])
            put(f"claims.{fusion}.worst_corner", found[worst_ratio]["worst_corner"])
            put(f"claims.{fusion}.worst_sequence", seed if worst_ratio == "run" else worst_ratio)
            put(f"claims.{fusion}.max_corner_ratio", max(c["max_corner_ratio"] for c in found.values()))
            put(f"claims.{fusion}.sequences", len(found))
        return results, metrics

    @staticmethod
    def margins(cfg: Config, s: LoopSettings, design: FeedbackDesign, seed: int, fusion: str, put) -> None:
        """The feedback-only loop's crossover and phase margin identified on the simulated loop, against the
        linear model, at each bandwidth factor (:mod:`~wheelsim.experiments.seed004_loop_margin`)."""
        from .seed004_loop_margin import factor_key, simulated_margins

        found = simulated_margins(ERFORCE_ROBOT, s, cfg.margin.bandwidth_factors, cfg.margin.points,
                                  cfg.margin.amplitude, seed, design)
        for key, value in found.items():
            put(f"margin.{fusion}.{key}", value)
        first = factor_key(cfg.margin.bandwidth_factors[0])
        put(f"margin.{fusion}.{first}.simulated.phase_margin_min",
            min(found[f"{first}.simulated.phase_margin_{a}"] for a in AXES))
        put(f"margin.{fusion}.deviation_max", max(abs(v - found[k.replace(".simulated.", ".model.")])
                                                  for k, v in found.items() if ".simulated.phase_margin" in k))

    # ------------------------------------------------------------------ output
    def tables(self, outcome) -> list[str]:
        from .seed004_velocity_report import velocity_tables

        return velocity_tables(outcome.scenario.config, {k: float(v[0]) for k, v in outcome.metrics.items()})

    def figures(self, outcome, folder: Path) -> list[Path]:
        from .seed004_velocity_report import velocity_figures

        return velocity_figures(outcome, folder)
