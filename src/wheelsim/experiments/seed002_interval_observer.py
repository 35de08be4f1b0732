"""Seed 002: interval observers on the robot's extended velocity model (Figure 2, Table 2).

``loop: seed002_interval_observer`` composes a ``closed_loop`` of seed 002's robot driven by
piecewise-constant wheel torques with a smooth known disturbance added (input disturbance and
external force, lumped), a sensor of [v, omega] with bounded noise, and one interval-observer block
per design of :mod:`wheelsim.estimation.interval` on the model of eq. (13),
x = [v, omega, d] (:func:`~wheelsim.models.differential.seed002_extended_model`). A design that
cannot be built is reported with its reason (the cooperative one cannot: d is unmeasured with
A_33 = 0). This module holds seed 002's own numbers:

- the truth of the states: v and omega from the plant, d = b_1 (d_R + d_L) the lumped disturbance
  on v' (the robot's velocity dynamics are exactly eq. 31 for equal wheels without slip, so the
  disturbance is the model error, and it is known to the simulation);
- the bounds the observers are given, checked against what the disturbance can do:
  |w_omega| = |b_2 (d_R - d_L)| and |h| = |d'| <= b_1 (max|d_R'| + max|d_L'|);
- per design: the smallest containment margin, the mean width per state, whether the estimate is
  valid per state (contained on every recorded sample and not growing: Table 2), and design 4's
  width over design 2's; Figure 2 (a)-(c).
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from .. import plotting
from ..estimation.interval import DesignError
from ..models.differential import seed002_extended_model
from ..planning.disturbance_profile import DisturbanceProfile
from ..report import table
from ..scenario.blocks_seed002 import Seed002RobotConfig
from ..scenario.closed_loop import compose
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, Strict, step_problems
from .seed002_interval_check import DESIGNS
from .seed002_tracking import DisturbanceSection

__all__ = ["Config", "Loop", "STATES", "disturbance_bounds"]

STATES = ("v", "omega", "d")


class CommandSection(Strict):
    """``command:`` piecewise-constant wheel torques [N m]."""

    values: list[list[float]] = Field(..., description="[right, left] per level")
    times: list[float] = Field([0.0], description="switching times [s]")


class DesignChoices(Strict):
    """``designs:`` the stated choices (design 1 has none: LP gain)."""

    transformation_poles: list[float] = Field(..., min_length=3, max_length=3, description="design 2: eig(A - L C)")
    tnl_poles: list[float] = Field(..., min_length=3, max_length=3, description="design 3: eig(T A - L C)")
    tnl_output_weight: float = 0.5
    search_iterations: int = Field(300, ge=1, description="design 4's search")
    only: list[Literal["cooperative", "transformation", "tnl", "bank"]] | None = Field(
        None, description="build only these designs (default all four)")


class ObserverSection(Strict):
    """``observer:`` sampling, bounds and initial box shared by the designs."""

    period: float = Field(0.001, gt=0, description="sensor and observer period [s]")
    model: Literal["seed002_sampled", "seed002_extended"] = Field(
        "seed002_sampled", description="the observers' model: exact for held torques (sampled) or eq. 13 in continuous time")
    noise_bound: list[float] = Field(..., min_length=2, max_length=2, description="|noise| of v, omega")
    w_bound: list[float] = Field(..., min_length=2, max_length=2, description="[|w_omega|, |d'|] given to the observers")
    x0_box: list[list[float]] = Field(..., description="[[v, omega, d]_lo, [...]_hi]")


class Config(CommonConfig):
    """Schema of ``loop: seed002_interval_observer``."""

    robot: Seed002RobotConfig = Field(default_factory=Seed002RobotConfig)
    command: CommandSection
    disturbance: DisturbanceSection
    observer: ObserverSection
    designs: DesignChoices
    metrics_start: float = Field(2.0, ge=0, description="widths are averaged over t >= this [s]")


def disturbance_bounds(cfg: Config) -> np.ndarray:
    """[max|w_omega|, max|d'|] that the configured disturbance can reach (module docstring), for b_1, b_2 of the robot."""
    _, B, _, _ = seed002_extended_model(cfg.robot.params())
    b1, b2 = B[0, 0], B[1, 0]
    prof = DisturbanceProfile(cfg.observer.period, cfg.disturbance.steps, cfg.disturbance.sines)
    amp = np.zeros(2)
    for _, _, a in prof.steps:
        amp += np.abs(a)
    for _, _, a in prof.sines:
        amp += np.abs(a)
    # |d_R - d_L| <= sum of |a_R - a_L| over the components
    diff = sum(abs(a[0] - a[1]) for _, _, a in prof.steps) + sum(abs(a[0] - a[1]) for _, _, a in prof.sines)
    return np.array([b2 * diff, b1 * float(np.sum(prof.rate_bound()))])


@registry("loop").register("seed002_interval_observer", Config)
class Loop:
    """The four interval observers on the robot (module docstring). Metrics per design d and state s:

    ``d.margin`` (smallest of x - lower and upper - x, every recorded sample, state and run),
    ``d.width_<s>`` (mean width for t >= metrics_start), ``d.valid_<s>`` (1 or 0), and
    ``ratio.<s>`` = bank width / transformation width; ``bounds.use_w_omega`` and ``bounds.use_h``:
    the largest |w_omega| and |d'| of the truth over the bound given (<= 1).
    """

    perturbable: tuple[str, ...] = ()
    metric_units: ClassVar[dict[str, str]] = {"margin": "", "width_v": "m/s", "width_omega": "rad/s", "width_d": "m/s^2",
                                    "valid_v": "", "valid_omega": "", "valid_d": "", "v": "", "omega": "", "d": "",
                                    "use_w_omega": "", "use_h": ""}

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = step_problems(cfg.sim.dt, [(("sim", "duration"), cfg.sim.duration)],
                                 [(("observer", "period"), cfg.observer.period)])
        if cfg.metrics_start + 1.0 > cfg.sim.duration:
            problems.append((("metrics_start",), f"metrics_start + 1 s (the validity test's first second) must be within "
                                                 f"sim.duration = {cfg.sim.duration} s; got {cfg.metrics_start}"))
        for i, (_, rise, _) in enumerate(cfg.disturbance.steps):
            if rise <= 0:
                problems.append((("disturbance", "steps", i), "an interval observer needs a bounded d': give the step a rise time > 0"))
        if problems:
            return problems
        need = disturbance_bounds(cfg)
        for i, what in enumerate(("|w_omega| = b_2 |d_R - d_L|", "|d'| = b_1 |d_R' + d_L'|")):
            if cfg.observer.w_bound[i] < need[i]:
                problems.append((("observer", "w_bound", i), f"{what} reaches {need[i]:.6g}; the bound must be at least that"))
        if np.shape(cfg.observer.x0_box) != (2, 3):
            problems.append((("observer", "x0_box"), "expected [[v, omega, d]_lo, [v, omega, d]_hi]"))
        return problems

    def observer_block(self, cfg: Config, design: str) -> dict:
        o, d = cfg.observer, cfg.designs
        block = {"type": "interval_observer", "name": f"interval_{design}", "period": o.period, "design": design,
                 "model": o.model, "robot": cfg.robot.model_dump(), "w_bound": o.w_bound,
                 "v_bound": o.noise_bound, "x0_box": o.x0_box, "input": "torque_command",
                 "measurement": "velocity_measured", "output": design}
        if design == "transformation":
            block["poles"] = d.transformation_poles
        elif design == "tnl":
            block.update(poles=d.tnl_poles, output_weight=d.tnl_output_weight)
        elif design == "bank":
            block.update(poles=d.transformation_poles, search_iterations=d.search_iterations)
        return block

    def document(self, cfg: Config, designs: list[str]) -> dict:
        o = cfg.observer
        blocks = [
            {"type": "setpoint", "name": "torque_command", "period": o.period, "values": cfg.command.values,
             "times": cfg.command.times, "unit": "N m", "output": "torque_command"},
            {"type": "disturbance_profile", "name": "disturbance", "period": o.period,
             "steps": [list(s) for s in cfg.disturbance.steps], "sines": [list(s) for s in cfg.disturbance.sines],
             "command": "torque_command", "output": "wheel_torque", "unit": "N m"},
            {"type": "bounded_noise_sensor", "name": "velocity_sensor", "period": o.period, "states": [3, 4],
             "bound": o.noise_bound, "labels": ["v", "omega"], "output": "velocity_measured"},
        ] + [self.observer_block(cfg, d) for d in designs]
        return {"name": cfg.name, "seed": cfg.seed, "sim": cfg.sim.model_dump(),
                "plant": {"type": "seed002_robot", **cfg.robot.model_dump()}, "blocks": blocks}

    def buildable(self, cfg: Config) -> tuple[dict, dict[str, str]]:
        """The designs whose block can be built (design -> observer), and the reason for the others."""
        from ..scenario.blocks_seed002 import IntervalObserverBlock, build_interval_observer

        ok, failed = {}, {}
        for design in cfg.designs.only or DESIGNS:
            spec = {k: v for k, v in self.observer_block(cfg, design).items() if k != "type"}
            try:
                ok[design] = build_interval_observer(IntervalObserverBlock(**spec))
            except DesignError as err:
                failed[design] = str(err)
        return ok, failed

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        built, failed = self.buildable(cfg)
        designs = list(built)
        result = compose(self.document(cfg, designs), file=cfg.name).run(run_indices, seed)
        if "bank" in built:  # the best single member per state: design 2 re-tuned for that state alone
            result.meta["bank_member_widths"] = built["bank"].steady_widths()[1:].min(axis=0).tolist()
        _, B, _, _ = seed002_extended_model(cfg.robot.params())
        dist = result["wheel_torque_disturbance"]
        d_true = B[0, 0] * (dist[..., 0] + dist[..., 1])
        truth = np.concatenate([result["state"][..., 3:5], d_true[..., None]], axis=-1)
        result.signals["truth"] = truth
        result.labels["truth"] = STATES
        result.meta["failed_designs"] = failed
        metrics = {}
        t = result.time
        keep = t >= cfg.metrics_start - 1e-12
        tail = t >= t[-1] - 1.0
        early = keep & (t < cfg.metrics_start + 1.0)
        for design in designs:
            lo, hi = result[f"{design}_lower"], result[f"{design}_upper"]
            margin = np.minimum(truth - lo, hi - truth)
            metrics[f"{design}.margin"] = margin.min(axis=(1, 2))
            width = hi - lo
            for i, s in enumerate(STATES):
                metrics[f"{design}.width_{s}"] = width[:, keep, i].mean(axis=1)
                bounded = width[:, tail, i].mean(axis=1) <= 1.5 * width[:, early, i].mean(axis=1)
                contained = margin[:, :, i].min(axis=1) >= 0
                metrics[f"{design}.valid_{s}"] = (bounded & contained & np.all(np.isfinite(width[..., i]), axis=1)).astype(float)
        if {"bank", "transformation"} <= set(designs):
            for s in STATES:
                metrics[f"ratio.{s}"] = metrics[f"bank.width_{s}"] / metrics[f"transformation.width_{s}"]
        rate = np.abs(np.diff(d_true, axis=1)) / np.diff(t)[None]
        w_omega = B[1, 0] * (dist[..., 0] - dist[..., 1])
        metrics["bounds.use_w_omega"] = np.abs(w_omega).max(axis=1) / cfg.observer.w_bound[0]
        metrics["bounds.use_h"] = rate.max(axis=1) / cfg.observer.w_bound[1]
        return {"loop": result}, metrics

    def tables(self, outcome) -> list[str]:
        m, meta = outcome.metrics, outcome.results["loop"].meta
        rows, rows2 = [], []
        for design, label in zip(DESIGNS, ("1 cooperative (Gouze)", "2 coordinate transformation", "3 TNL descriptor",
                                           "4 bank (ours)")):
            if f"{design}.margin" not in m:
                rows.append([label, "cannot be built", "", "", ""])
                rows2.append([label, "no (cannot be built)", "no", "no"])
                continue
            widths = [f"{np.mean(m[f'{design}.width_{s}']):.4g}" for s in STATES]
            rows.append([label, f"{np.min(m[f'{design}.margin']):.2e}", *widths])
            rows2.append([label, *("yes" if np.all(m[f"{design}.valid_{s}"] == 1) else "no" for s in STATES)])
        if "bank_member_widths" in meta:
            rows.append(["(2 re-tuned per state, closed form)", "", *(f"{w:.4g}" for w in meta["bank_member_widths"])])
        text = ("Mean interval width per state (t >= metrics_start, mean over runs)\n"
                + table(["design", "smallest margin", "v [m/s]", "omega [rad/s]", "d [m/s^2]"], rows))
        if "ratio.v" in m:
            text += "\nDesign 4 / design 2: " + ", ".join(f"{s} {np.mean(m[f'ratio.{s}']):.3f}" for s in STATES)
        text += ("\n\nTable 2 answered from the runs: valid estimate (contained on every sample, not growing)\n"
                 + table(["design", "X1 = v", "X2 = omega", "X3 = d"], rows2))
        for k, v in meta.get("failed_designs", {}).items():
            text += f"\n  {k}: {v}"
        return [text]

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Figure 2 (a)-(c): each state of run 0 with the bounds of design 4 (blue) and design 2 (red)."""
        res = outcome.results["loop"]
        t, truth = res.time, res["truth"][0]
        files = []
        for i, (s, unit, tag) in enumerate(zip(STATES, ("m/s", "rad/s", "m/s^2"), "abc")):
            series = [("truth", truth[:, i], "k-")]
            if "bank_lower" in res:
                series += [("design 4 (bank)", res["bank_lower"][0][:, i], "b:"), ("_nolegend_", res["bank_upper"][0][:, i], "b:")]
            if "transformation_lower" in res:
                series += [("design 2 (transformation)", res["transformation_lower"][0][:, i], "r--"),
                           ("_nolegend_", res["transformation_upper"][0][:, i], "r--")]
            fig = plotting.series_figure(t, [(f"X{i + 1} = {s}", unit, series)], f"Figure 2({tag}): X{i + 1} and its bounds")
            files.append(plotting.save(fig, folder / f"figure2{tag}_{s}.png"))
        return files
