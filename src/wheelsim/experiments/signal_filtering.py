"""Scalar Kalman filter vs first-order filter on noisy motor current and speed (seed 001 sec. 3.4).

Seed 001 (sec. 2.7, 3.4, Figs. 6-7) filters the motor current (ACS712-30A, corrupted by PWM
interference) and the Hall-sensor wheel speed of its left motor, suspended and driven open loop
at PWM 225 (10.30 V, Table 1), with a scalar Kalman filter (sigma_Q^2 = 0.05 for current,
P0 = 100, sigma_R^2 = the largest steady-state variance measured) and compares it with a
first-order filter of time constant 0.0674 s: on current the Kalman filter is better, on speed both
are good, the first-order one "with a small amplitude offset".

The experiment, in simulation:

1. **Design tests.** ``design.tests`` records of the same experiment, with their own noise streams
   (component names ``design/...``), play the seed's "tests": sigma_R^2 of each signal is the
   largest sample variance of its raw record in the steady-state window
   t >= ``analysis.steady_state_start``; a sigma_Q^2 given as ``max_likelihood`` is the grid point
   maximising the innovations' log-likelihood summed over the tests
   (:func:`fit_process_variance`). The design does not depend on which evaluation runs are
   simulated, so run i of a Monte Carlo batch equals run i alone.
2. **Evaluation runs.** The motor (:data:`~wheelsim.models.motor.SEED001_LEFT_MOTOR`, no load)
   starts at rest with the voltage applied at t = 0; every T_s the microcontroller samples the
   current sensor (:class:`~wheelsim.sensors.current.CurrentSensor`) and the Hall encoder (plus
   additive white noise, :class:`~wheelsim.sensors.noise.AdditiveNoise`), and runs both filters on
   both signals, as the seed's robot does after the design.
3. **Metrics** against the true current and speed at the sample instants (:func:`filter_metrics`).

In steady state both filters are exponential smoothers y_k = (1 - g) y_{k-1} + g z_k, with
g = K_inf for the Kalman filter and g = alpha = 1 - exp(-T_s/tau) for the first-order filter; on a
constant signal plus noise the smaller g always leaves the smaller error (the error variance
g/(2 - g) sigma^2 of white noise and the ripple's gain |g / (1 - (1 - g) e^{-j Omega})| both grow
with g). The ordering in steady state therefore follows from K_inf < alpha, which depends on the
sample period and on sigma_R^2 (:func:`steady_state_ordering`); the docs show where it flips.

The YAML schema (:class:`~wheelsim.experiments.signal_filtering_schema.Config` and its sections)
and the recorded signals (``SIGNALS``, ``recorded_series``) are defined in
:mod:`wheelsim.experiments.signal_filtering_schema`, the figures in
:mod:`wheelsim.experiments.signal_filtering_figures`; import them from there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..control.open_loop import ConstantVoltage
from ..estimation.kalman import (
    FirstOrderFilterBlock,
    ScalarKalmanBlock,
    equivalent_time_constant,
    first_order_coefficient,
    innovation_log_likelihood,
    steady_state_gain,
)
from ..models.motor import MotorPlant
from ..report import table
from ..scenario.registry import registry
from ..scenario.schema import step_problems
from ..sensors.current import CurrentSensor, aliased_frequency
from ..sensors.encoder import HallEncoder
from ..sensors.noise import AdditiveNoise
from ..sim import Result, Simulator
from . import signal_filtering_figures
from .signal_filtering_schema import SIGNALS, Config, recorded_series

__all__ = [
    "FilterDesign",
    "simulate_test",
    "steady_state_variance",
    "fit_process_variance",
    "design_filters",
    "area_lag",
    "dominant_frequency",
    "filter_metrics",
    "steady_state_ordering",
    "Loop",
]

# ---------------------------------------------------------------------------------------- design
@dataclass(frozen=True)
class FilterDesign:
    """Filter settings of one signal and where they came from."""

    process_variance: float  #: sigma_Q^2 used
    measurement_variance: float  #: sigma_R^2 = largest steady-state variance of the design tests
    test_variances: np.ndarray  #: steady-state variance of each design test
    ml_process_variance: float  #: maximum-likelihood sigma_Q^2 on the design tests (whether used or not)
    process_variance_source: str  #: "config" or "max_likelihood"


def simulate_test(cfg: Config, batch: int, run_indices: Sequence[int], seed: int, prefix: str = "", filters: Mapping[str, FilterDesign] | None = None) -> Result:
    """Simulate the open-loop test: voltage step at t = 0, both sensors sampled every T_s.

    Blocks (names prefixed with ``prefix``, which selects the random streams): constant voltage,
    Hall encoder on the motor shaft (``speed_encoder``), additive speed noise (``speed_measured``),
    current sensor (``current_measured``, ``current_measured_true``) and, if ``filters`` is given,
    the Kalman (``<signal>_kalman``) and first-order (``<signal>_lowpass``) filters of both signals.
    The record holds every sample instant t_k = k T_s.
    """
    ts = cfg.sampling.period
    motor = cfg.motor.params()
    blocks: list[Any] = [
        ConstantVoltage(cfg.motor.voltage, ts, name=f"{prefix}voltage_source"),
        HallEncoder(ts, gear_ratio=motor.gear_ratio, pulses_per_rev=cfg.speed_sensor.pulses_per_rev, angle_states=(1,),
                    name=f"{prefix}encoder", output="speed_encoder", labels=("wheel",)),
        AdditiveNoise("speed_encoder", "speed_measured", cfg.speed_sensor.noise_std, ts, unit="rad/s", name=f"{prefix}speed_noise"),
        CurrentSensor(cfg.current_sensor.params(), motor, ts, name=f"{prefix}current_sensor"),
    ]
    if filters is not None:
        f = cfg.filters
        for signal, (raw, unit) in SIGNALS.items():
            d = filters[signal]
            blocks.append(ScalarKalmanBlock(raw, f"{signal}_kalman", ts, d.process_variance, d.measurement_variance,
                                            f.initial_covariance, f.initial_estimate, unit=unit, name=f"{prefix}{signal}_kalman"))
            blocks.append(FirstOrderFilterBlock(raw, f"{signal}_lowpass", ts, f.lowpass_time_constant, f.lowpass_initial_output,
                                                unit=unit, name=f"{prefix}{signal}_lowpass"))
    sim = Simulator(MotorPlant(motor), blocks, dt=cfg.sim.dt, duration=cfg.sim.duration, integrator=cfg.sim.integrator,
                    record_period=ts, divergence_bound=cfg.sim.divergence_bound)
    return sim.run(batch=batch, seed=seed, run_indices=list(run_indices))


def steady_state_variance(records: np.ndarray, time: np.ndarray, start: float) -> np.ndarray:
    """Sample variance (ddof = 1) of each record (B, T) over t >= start: the seed's sigma_R^2 candidates."""
    window = time >= start - 1e-12
    return np.array([np.var(row, ddof=1) for row in records[:, window]])


def fit_process_variance(records: np.ndarray, measurement_variance: float, initial_covariance: float, initial_estimate: float,
                         grid: np.ndarray) -> tuple[float, np.ndarray]:
    """sigma_Q^2 on ``grid`` maximising the innovations' log-likelihood summed over the records.

    Every (grid point, record) pair is one run of the batched filter. Returns the best grid value
    and the summed log-likelihood at every grid point.
    """
    records = np.atleast_2d(records)
    n_tests = records.shape[0]
    z = np.tile(records, (len(grid), 1))
    q = np.repeat(grid, n_tests)
    loglik = innovation_log_likelihood(z, q, measurement_variance, initial_covariance, initial_estimate)
    total = loglik.reshape(len(grid), n_tests).sum(axis=1)
    return float(grid[int(np.argmax(total))]), total


def design_filters(cfg: Config, seed: int) -> dict[str, FilterDesign]:
    """sigma_R^2 and sigma_Q^2 of both signals from the design tests (module docstring, step 1)."""
    d = cfg.design
    result = simulate_test(cfg, d.tests, range(d.tests), seed, prefix="design/")
    grid = np.geomspace(d.grid_low, d.grid_high, d.grid_points)
    designs = {}
    for signal, (raw, _) in SIGNALS.items():
        z = recorded_series(result, raw)
        variances = steady_state_variance(z, result.time, cfg.analysis.steady_state_start)
        r = float(np.max(variances))
        ml, _ = fit_process_variance(z, r, cfg.filters.initial_covariance, cfg.filters.initial_estimate, grid)
        configured = getattr(cfg.filters, f"{signal}_process_variance")
        q, source = (ml, "max_likelihood") if configured == "max_likelihood" else (float(configured), "config")
        designs[signal] = FilterDesign(q, r, variances, ml, source)
    return designs


# ---------------------------------------------------------------------------------------- metrics
def _row_mean(x: np.ndarray) -> np.ndarray:
    """Mean of each row, computed row by row so a run's value does not depend on the batch size
    (numpy's vectorised reductions over axis 1 may round differently for different B)."""
    return np.array([np.mean(row) for row in np.asarray(x, dtype=float)])


def area_lag(truth: np.ndarray, filtered: np.ndarray, time: np.ndarray, end: float, initial: float = 0.0) -> np.ndarray:
    """Lag of ``filtered`` behind ``truth`` from the area between them before ``end`` [s].

    lag = T_s sum_{t_k < end} (x_k - y_k) / (x_final - x_rest), x_final = mean truth over t >= end,
    x_rest = ``initial`` (the value before the step). For a linear filter of unit DC gain following
    a signal that moves from one constant to another, this is the filter's mean delay (the first
    moment of its impulse response): (1 - alpha) / alpha * T_s for the first-order filter.
    """
    ts = float(time[1] - time[0])
    before = time < end - 1e-12
    final = _row_mean(truth[:, ~before])
    area = np.array([np.sum(row) for row in truth[:, before] - filtered[:, before]])
    return ts * area / (final - initial)


def dominant_frequency(records: np.ndarray, sample_period: float, pad: int = 64) -> np.ndarray:
    """Frequency [Hz] of the highest peak of each record's Hann-windowed, zero-padded periodogram (mean removed)."""
    window = np.hanning(records.shape[1])
    n = pad * records.shape[1]
    freqs = np.fft.rfftfreq(n, d=sample_period)
    peaks = []
    for row in np.asarray(records, dtype=float):  # row by row: independent of the batch size
        spectrum = np.abs(np.fft.rfft((row - row.mean()) * window, n=n))
        peaks.append(freqs[np.argmax(spectrum[1:]) + 1])
    return np.array(peaks)


def filter_metrics(result: Result, steady_start: float, sample_period: float) -> dict[str, np.ndarray]:
    """Per-run metrics of both signals (definitions in docs/seed001_signal_filtering.md).

    For each signal s in (current, speed) and each of raw / kf / lowpass: ``s.<f>_rmse`` (all
    samples), ``s.steady_<f>_rmse`` and ``s.steady_<f>_mean_error`` (t >= steady_start), ``s.<f>_lag``
    (:func:`area_lag` over t < steady_start); the ratios ``s.kf_rmse_over_lowpass_rmse``,
    ``s.steady_kf_rmse_over_lowpass_rmse`` and the difference ``s.lowpass_lag_minus_kf_lag``.
    """
    t = result.time
    steady = t >= steady_start - 1e-12
    out: dict[str, np.ndarray] = {}
    for signal, (raw, _) in SIGNALS.items():
        truth = recorded_series(result, f"{signal}_true")
        estimates = {"raw": recorded_series(result, raw), "kf": recorded_series(result, f"{signal}_kalman"), "lowpass": recorded_series(result, f"{signal}_lowpass")}
        for label, y in estimates.items():
            err = y - truth
            out[f"{signal}.{label}_rmse"] = np.sqrt(_row_mean(err**2))
            out[f"{signal}.steady_{label}_rmse"] = np.sqrt(_row_mean(err[:, steady] ** 2))
            out[f"{signal}.steady_{label}_mean_error"] = _row_mean(err[:, steady])
            out[f"{signal}.{label}_lag"] = area_lag(truth, y, t, steady_start)
        out[f"{signal}.kf_rmse_over_lowpass_rmse"] = out[f"{signal}.kf_rmse"] / out[f"{signal}.lowpass_rmse"]
        out[f"{signal}.steady_kf_rmse_over_lowpass_rmse"] = out[f"{signal}.steady_kf_rmse"] / out[f"{signal}.steady_lowpass_rmse"]
        out[f"{signal}.lowpass_lag_minus_kf_lag"] = out[f"{signal}.lowpass_lag"] - out[f"{signal}.kf_lag"]
    out["current.ripple_alias_measured"] = dominant_frequency(recorded_series(result, "current_measured")[:, steady], sample_period)
    return out


def steady_state_ordering(process_variance, measurement_variance, time_constant, sample_period) -> dict[str, float]:
    """Closed-form steady-state comparison: K_inf, alpha and their equivalent time constants.

    ``kalman_smoother`` is True when K_inf < alpha, i.e. when the Kalman filter smooths more in
    steady state and so has the smaller steady-state error on a constant signal.
    """
    k = float(steady_state_gain(process_variance, measurement_variance))
    a = float(first_order_coefficient(time_constant, sample_period))
    return {
        "kf_gain": k,
        "lowpass_gain": a,
        "kf_time_constant": float(equivalent_time_constant(k, sample_period)),
        "lowpass_time_constant": float(time_constant),
        "kalman_smoother": k < a,
    }


# ---------------------------------------------------------------------------------------- loop
#: one unit string for metrics shared by both signals (the runner looks units up without the prefix)
_signal_units = "A (current) or rad/s (speed)"


@registry("loop").register("signal_filtering", Config)
class Loop:
    """Scalar Kalman vs first-order filter on simulated motor current and Hall speed (seed 001 Figs. 6-7)."""

    perturbable: tuple[str, ...] = ()
    metric_units = {
        **{f"{p}{f}_rmse": _signal_units for p in ("", "steady_") for f in ("raw", "kf", "lowpass")},
        **{f"steady_{f}_mean_error": _signal_units for f in ("raw", "kf", "lowpass")},
        **{f"{f}_lag": "s" for f in ("raw", "kf", "lowpass")},
        "kf_rmse_over_lowpass_rmse": "1",
        "steady_kf_rmse_over_lowpass_rmse": "1",
        "lowpass_lag_minus_kf_lag": "s",
        "measurement_variance": "A^2 (current) or (rad/s)^2 (speed)",
        "process_variance": "A^2 (current) or (rad/s)^2 (speed)",
        "ml_process_variance": "A^2 (current) or (rad/s)^2 (speed)",
        "kf_steady_gain": "1",
        "lowpass_gain": "1",
        "kf_time_constant": "s",
        "ripple_alias_measured": "Hz",
        "ripple_alias_predicted": "Hz",
    }

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        ts = cfg.sampling.period
        # both simulations (design tests, evaluation runs): sim.duration at sim.dt, every block and the record at T_s
        problems = step_problems(cfg.sim.dt, [(("sim", "duration"), cfg.sim.duration)], [(("sampling", "period"), ts)])
        if cfg.sim.record_period is not None and abs(cfg.sim.record_period - ts) > 1e-12:
            problems.append((("sim", "record_period"), f"this experiment records at the sample period ({ts} s); leave record_period out"))
        start = cfg.analysis.steady_state_start
        if not 2 * ts <= start <= cfg.sim.duration - 10 * ts:
            problems.append((("analysis", "steady_state_start"), f"must leave at least 10 samples of steady state before sim.duration = {cfg.sim.duration} s"))
        if not cfg.design.grid_low < cfg.design.grid_high:
            problems.append((("design", "grid_high"), "must be larger than grid_low"))
        return problems

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        """Design the filters on the design tests, then simulate the evaluation runs as one batch."""
        cfg: Config = scenario.config
        ts = cfg.sampling.period
        designs = design_filters(cfg, seed)
        result = simulate_test(cfg, len(run_indices), run_indices, seed, filters=designs)
        result.meta["design"] = {
            s: {"process_variance": d.process_variance, "measurement_variance": d.measurement_variance,
                "test_variances": [float(v) for v in d.test_variances], "ml_process_variance": d.ml_process_variance,
                "process_variance_source": d.process_variance_source}
            for s, d in designs.items()
        }
        result.meta["steady_state_start"] = cfg.analysis.steady_state_start
        metrics = filter_metrics(result, cfg.analysis.steady_state_start, ts)
        batch = len(run_indices)
        for signal, d in designs.items():
            order = steady_state_ordering(d.process_variance, d.measurement_variance, cfg.filters.lowpass_time_constant, ts)
            for name, value in (("measurement_variance", d.measurement_variance), ("process_variance", d.process_variance),
                                ("ml_process_variance", d.ml_process_variance), ("kf_steady_gain", order["kf_gain"]),
                                ("lowpass_gain", order["lowpass_gain"]), ("kf_time_constant", order["kf_time_constant"])):
                metrics[f"{signal}.{name}"] = np.full(batch, value)
        alias = float(aliased_frequency(cfg.current_sensor.ripple_frequency, 1.0 / ts))
        metrics["current.ripple_alias_predicted"] = np.full(batch, alias)
        return {"filtering": result}, metrics

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:
        """The filter comparison (mean over runs, std in brackets) and the filter design."""
        m = outcome.metrics
        runs = len(outcome.run_indices)

        def cell(name, scale=1.0, digits=4):
            v = m[name] * scale
            return f"{v.mean():.{digits}g}" + (f" ({v.std():.2g})" if runs > 1 else "")

        rows = []
        for signal, (_, unit) in SIGNALS.items():
            for label, title in (("raw", "raw measurement"), ("kf", "scalar Kalman"), ("lowpass", "first order")):
                rows.append([signal, title, cell(f"{signal}.{label}_rmse"), cell(f"{signal}.steady_{label}_rmse"),
                             cell(f"{signal}.steady_{label}_mean_error", digits=3), cell(f"{signal}.{label}_lag", 1e3, 3), unit])
        header = ["signal", "filter", "RMSE all", "RMSE steady", "mean error steady", "lag [ms]", "unit"]
        comparison = f"Filters against the true signal, mean over {runs} run(s) (std)\n" + table(header, rows)
        design_cfg = outcome.scenario.config.design
        tests = outcome.results["filtering"].meta["design"]

        def ml_cell(value):
            edge = " (grid edge)" if value <= design_cfg.grid_low * (1 + 1e-9) or value >= design_cfg.grid_high * (1 - 1e-9) else ""
            return f"{value:.4g}{edge}"

        design_rows = []
        for signal, (_, unit) in SIGNALS.items():
            design_rows.append([signal, f"{m[f'{signal}.process_variance'][0]:.4g}", ml_cell(m[f"{signal}.ml_process_variance"][0]),
                                ", ".join(f"{v:.3g}" for v in tests[signal]["test_variances"]),
                                f"{m[f'{signal}.measurement_variance'][0]:.4g}", f"{m[f'{signal}.kf_steady_gain'][0]:.4f}",
                                f"{1e3 * m[f'{signal}.kf_time_constant'][0]:.1f}", f"{m[f'{signal}.lowpass_gain'][0]:.4f}",
                                f"{unit}"])
        design = "Filter design (sigma^2 in unit^2; tau_eq = -T_s / ln(1 - K_inf))\n" + table(
            ["signal", "sigma_Q^2 used", "sigma_Q^2 ML", "steady variance of each design test", "sigma_R^2 (largest)", "K_inf", "tau_eq KF [ms]", "alpha first order", "unit"], design_rows)
        alias = (f"PWM ripple {outcome.scenario.config.current_sensor.ripple_frequency:.3f} Hz sampled at "
                 f"{1 / outcome.scenario.config.sampling.period:.4g} Hz appears at {m['current.ripple_alias_predicted'][0]:.3f} Hz; "
                 f"periodogram peak of the raw steady-state current: {cell('current.ripple_alias_measured')} Hz")
        return [comparison, design, alias]

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Figs. 6 and 7 of the seed (run 0), the current's spectrum, and the per-run errors."""
        return signal_filtering_figures.figures(outcome, Path(folder))
