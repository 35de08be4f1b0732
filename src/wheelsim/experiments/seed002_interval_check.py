"""Seed 002: the published interval-observer check case (Wang, Lim & Shen 2018), and the signals it uses.

``loop: seed002_interval_check`` runs the four designs of :mod:`wheelsim.estimation.interval` on a
linear system given in the config (REFERENCES.md, seed 002: the discrete check case
A = [[0.3, -0.7], [0.6, -0.5]], B = I, C = [1 0], |w| <= 0.5, |v| <= 0.1), the truth simulated
exactly with disturbances and noise that are constants, steps, sines or bang-bang at the bounds,
drawn per run. It prints, per design, whether lower <= x <= upper held on every sample of every run
(the smallest margin) and the steady-state widths, measured (mean over the second half) and in
closed form (:meth:`~wheelsim.estimation.interval.IntervalObserver.steady_widths`). A design that
cannot be built says why (the cooperative one cannot here: A's unmeasured column has a negative
entry).
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from .. import plotting
from ..estimation.interval import (
    DesignError,
    IntervalObserver,
    bank_observer,
    cooperative_observer,
    tnl_observer,
    transformation_observer,
)
from ..report import table
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, Strict
from ..sim import Result, run_generators

__all__ = ["DESIGNS", "Config", "Loop", "bounded_signals", "build_designs", "draw_signal_params", "simulate_linear"]

#: The four designs, in the order of the tables.
DESIGNS = ("cooperative", "transformation", "tnl", "bank")


def draw_signal_params(rng: np.random.Generator, k: int, max_frequency: float) -> dict[str, np.ndarray]:
    """One run's random bounded signal on k channels: kind (0 constant, 1 step, 2 sine, 3 bang-bang), phase, ..."""
    return {"kind": rng.integers(0, 4, k), "phase": rng.uniform(0, 2 * np.pi, k),
            "freq": rng.uniform(0.05, 1.0, k) * max_frequency, "level": rng.uniform(-1, 1, k),
            "switch": rng.uniform(0.0, 1.0, k)}


def bounded_signals(params: list[dict[str, np.ndarray]], lo: np.ndarray, hi: np.ndarray, t: float,
                    switch_time: float) -> np.ndarray:
    """(B, k) values at time t of every run's signal (:func:`draw_signal_params`), all inside [lo, hi]."""
    kind = np.stack([p["kind"] for p in params])
    phase = np.stack([p["phase"] for p in params])
    freq = np.stack([p["freq"] for p in params])
    level = np.stack([p["level"] for p in params])
    switch = np.stack([p["switch"] for p in params]) * switch_time
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    const = mid + half * level
    step = np.where(t >= switch, const, mid - half * level)
    sine = mid + half * np.sin(freq * t + phase)
    bang = np.where(np.sin(freq * t + phase) >= 0, hi, lo)
    return np.clip(np.choose(kind, [const, step, sine, bang]), lo, hi)


def simulate_linear(obs: dict[str, IntervalObserver], A, B, C, D, bounds, steps: int, dt: float, time: str,
                    seed: int, run_indices, substeps: int = 4, input_amplitude: float = 1.0) -> Result:
    """Exact truth of ẋ = A x + B u + D w (or its discrete form) and every observer's bounds.

    Continuous time: w is held over ``substeps`` sub-steps of each sample and the transition is
    exact (a legitimate signal inside the bounds); u_k = amplitude cos(0.3 k) per input.
    """
    from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
    A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
    n, m, q, p = A.shape[0], B.shape[1], D.shape[1], C.shape[0]
    runs = len(run_indices)
    if time == "continuous":
        h = dt / substeps
        big = np.zeros((n + m + q, n + m + q))
        big[:n, :n], big[:n, n:n + m], big[:n, n + m:] = A * h, B * h, D * h
        e = expm(big)
        Ad, Bd, Dd = e[:n, :n], e[:n, n:n + m], e[:n, n + m:]
    else:
        Ad, Bd, Dd, substeps, h = A, B, D, 1, dt
    rx = run_generators(seed, run_indices, "initial_state")
    x = np.stack([g.uniform(bounds["x0_lo"], bounds["x0_hi"]) for g in rx])
    wp = [draw_signal_params(g, q, 0.5 / dt) for g in run_generators(seed, run_indices, "disturbance")]
    vp = [draw_signal_params(g, p, 0.5 / dt) for g in run_generators(seed, run_indices, "noise")]
    horizon = steps * dt
    xs = np.zeros((runs, steps, n))
    out = {name: (np.zeros((runs, steps, n)), np.zeros((runs, steps, n))) for name in obs}
    for k in range(steps):
        t = k * dt
        u = np.full((runs, m), input_amplitude * np.cos(0.3 * k))
        v = bounded_signals(vp, bounds["v_lo"], bounds["v_hi"], t, horizon)
        y = x @ C.T + v
        xs[:, k] = x
        for name, o in obs.items():
            lo, hi = o.step(u, y)
            out[name][0][:, k], out[name][1][:, k] = lo, hi
        for s in range(substeps):
            w = bounded_signals(wp, bounds["w_lo"], bounds["w_hi"], t + s * h, horizon)
            x = x @ Ad.T + u @ Bd.T + w @ Dd.T
    labels = tuple(f"x{i + 1}" for i in range(n))
    signals = {"state": xs}
    for name, (lo, hi) in out.items():
        signals[f"{name}_lower"], signals[f"{name}_upper"] = lo, hi
    return Result(np.arange(steps) * dt, signals, labels={k: labels for k in signals}, meta={"dt": dt, "time": time})


# ---------------------------------------------------------------------------------------- schema
class SystemSection(Strict):
    """``system:`` the linear model and its boxes."""

    time: Literal["continuous", "discrete"] = "discrete"
    A: list[list[float]]
    B: list[list[float]]
    C: list[list[float]]
    D: list[list[float]]
    w_bound: list[float] = Field(..., description="|w_i| <= w_bound[i]")
    v_bound: list[float] = Field(..., description="|v_i| <= v_bound[i]")
    x0_box: list[list[float]] = Field(..., description="[[lo...], [hi...]]")
    dt: float = Field(1.0, gt=0, description="sample period (1 for a discrete-time system)")


class DesignSection(Strict):
    """``designs:`` the stated choices of designs 2-4 (design 1 has none: its gain comes from the LP)."""

    poles: list[float] = Field(..., description="eig(A - L C) of design 2, and design 4's starting point")
    tnl_poles: list[float] = Field(..., description="eig(T A - L C) of design 3")
    tnl_output_weight: float = Field(0.5, description="design 3: N = weight * pinv(C)")
    search_iterations: int = Field(300, ge=1, description="design 4: Nelder-Mead iterations per gain entry")


class Config(CommonConfig):
    """Schema of ``loop: seed002_interval_check``."""

    system: SystemSection
    designs: DesignSection
    steps: int = Field(400, ge=10, description="samples simulated")
    input_amplitude: float = 1.0


def build_designs(system: SystemSection, designs: DesignSection) -> tuple[dict[str, IntervalObserver], dict[str, str]]:
    """The observers that can be built, and for the others the reason.

    Design 2 follows its authors' recipe: the gain of design 1 when design 1 can be built (then
    R = A - L C, P = I), else the configured poles; design 4 holds that gain too, so it is never
    wider than design 2.
    """
    s = system
    box = np.array(s.x0_box)
    args = (s.A, s.B, s.C, s.D, np.array(s.w_bound), np.array(s.v_bound), box, s.dt, s.time)

    def transformation():
        if "cooperative" in built:
            return transformation_observer(*args, gain=built["cooperative"].design_gain)
        return transformation_observer(*args, poles=designs.poles)

    builders = {
        "cooperative": lambda: cooperative_observer(*args),
        "transformation": transformation,
        "tnl": lambda: tnl_observer(*args, poles=designs.tnl_poles, output_weight=designs.tnl_output_weight),
        "bank": lambda: bank_observer(*args, poles=designs.poles, search_iterations=designs.search_iterations,
                                      extra_gains=[built["cooperative"].design_gain] if "cooperative" in built else []),
    }
    built: dict[str, IntervalObserver] = {}
    failed: dict[str, str] = {}
    for name, make in builders.items():
        try:
            built[name] = make()
        except DesignError as err:
            failed[name] = str(err)
    return built, failed


@registry("loop").register("seed002_interval_check", Config)
class Loop:
    """Containment and steady-state widths of the four designs on a linear check case.

    Metrics per design d that could be built: ``d.margin`` (smallest of x - lower and upper - x over
    every sample, state and run: >= 0 means contained), ``d.width_xi`` (mean width over the second
    half of the samples), ``d.steady_width_xi`` (the closed-form steady-state width: of the one member for designs 1-3, of
    the bank's narrowest member, an upper bound of the bank's own width, for design 4), all per run.
    """

    perturbable: tuple[str, ...] = ()
    metric_units: ClassVar[dict[str, str]] = {"margin": "", **{f"{k}_x{i}": "" for k in ("width", "steady_width") for i in range(1, 7)}}

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        s, problems = cfg.system, []
        n = len(s.A)
        for key, mat, rows, cols in [("A", s.A, n, n), ("B", s.B, n, None), ("C", s.C, None, n), ("D", s.D, n, None)]:
            shape = np.shape(mat)
            if len(shape) != 2 or (rows is not None and shape[0] != rows) or (cols is not None and shape[1] != cols):
                problems.append((("system", key), f"expected a {rows or 'k'} x {cols or 'k'} matrix; got shape {shape}"))
        if problems:
            return problems
        if len(s.w_bound) != np.shape(s.D)[1]:
            problems.append((("system", "w_bound"), f"expected {np.shape(s.D)[1]} bounds (columns of D)"))
        if len(s.v_bound) != np.shape(s.C)[0]:
            problems.append((("system", "v_bound"), f"expected {np.shape(s.C)[0]} bounds (rows of C)"))
        if np.shape(s.x0_box) != (2, n):
            problems.append((("system", "x0_box"), f"expected [[lo]*{n}, [hi]*{n}]"))
        for key in ("poles", "tnl_poles"):
            if len(getattr(cfg.designs, key)) != n:
                problems.append((("designs", key), f"expected {n} poles"))
        return problems

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        s = cfg.system
        obs, failed = build_designs(s, cfg.designs)
        bounds = {"w_lo": -np.array(s.w_bound), "w_hi": np.array(s.w_bound), "v_lo": -np.array(s.v_bound),
                  "v_hi": np.array(s.v_bound), "x0_lo": np.array(s.x0_box[0]), "x0_hi": np.array(s.x0_box[1])}
        result = simulate_linear(obs, s.A, s.B, s.C, s.D, bounds, cfg.steps, s.dt, s.time, seed, run_indices,
                                 input_amplitude=cfg.input_amplitude)
        result.meta["failed_designs"] = failed
        metrics = {}
        x = result["state"]
        half = cfg.steps // 2
        for name, o in obs.items():
            lo, hi = result[f"{name}_lower"], result[f"{name}_upper"]
            metrics[f"{name}.margin"] = np.minimum((x - lo).min(axis=(1, 2)), (hi - x).min(axis=(1, 2)))
            width = (hi - lo)[:, half:].mean(axis=1)
            steady = o.steady_widths().min(axis=0)
            for i in range(x.shape[2]):
                metrics[f"{name}.width_x{i + 1}"] = width[:, i]
                metrics[f"{name}.steady_width_x{i + 1}"] = np.full(len(run_indices), steady[i])
        return {"check": result}, metrics

    def tables(self, outcome) -> list[str]:
        result, m = outcome.results["check"], outcome.metrics
        n = result["state"].shape[2]
        rows = []
        for name in DESIGNS:
            if f"{name}.margin" not in m:
                rows.append([name, "cannot be built", "", *([""] * n)])
                continue
            margin = float(np.min(m[f"{name}.margin"]))
            widths = [f"{np.mean(m[f'{name}.width_x{i + 1}']):.4f} ({m[f'{name}.steady_width_x{i + 1}'][0]:.4f})"
                      for i in range(n)]
            rows.append([name, "yes" if margin >= 0 else "NO", f"{margin:.2e}", *widths])
        header = ["design", "contained", "smallest margin", *[f"width x{i + 1} (closed form)" for i in range(n)]]
        notes = [f"  {k}: {v}" for k, v in result.meta["failed_designs"].items()]
        runs = result["state"].shape[0]
        return [f"Interval observers on {outcome.scenario.name} ({runs} runs x {len(result.time)} samples)\n"
                + table(header, rows) + ("\n" + "\n".join(notes) if notes else "")]

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Each state of run 0 with the bounds of every design."""
        result = outcome.results["check"]
        t, x = result.time, result["state"][0]
        panels = []
        for i in range(x.shape[1]):
            series = [("truth", x[:, i], "k-")]
            for name, style in zip(DESIGNS, ("g:", "r--", "m-.", "b-")):
                if f"{name}_lower" in result:
                    series += [(name, result[f"{name}_lower"][0][:, i], style),
                               ("_nolegend_", result[f"{name}_upper"][0][:, i], style)]
            panels.append((f"x{i + 1}", "", series))
        fig = plotting.series_figure(t, panels, f"{outcome.scenario.name}: run 0")
        return [plotting.save(fig, folder / "bounds.png")]
