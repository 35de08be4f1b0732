"""Seed 001 motor identification (secs. 2.1, 3.2, 3.3; Tables 1 and 2), simulated on the bench.

Three parts, one scenario (``loop: motor_identification``):

1. **Bench.** The suspended, unloaded motor is driven open loop at PWM levels from 10 % to 90 %
   (seed 001 sec. 3.2), all levels as ONE batch, on the simulated bench of
   :mod:`wheelsim.experiments.motor_bench` (voltage step, run-down, Hall encoder, identification
   of B and J per level). Each level's voltage comes from the H-bridge's PWM -> voltage curve
   (:func:`~wheelsim.experiments.motor_identification_schema.pwm_to_voltage`, through the voltages the seed measured); the averages of B and J over
   the levels must be the model's true B and J.
2. **Table 1.** B from the seed's own voltages and sensor speeds by eq. (6) with one set of
   effective constants (a consistency check, see the config notes); the sensor-vs-tachometer
   percentage column; J from run-downs simulated with the time constants t_m = J / B the table
   implies, identified back with the same routine.
3. **Table 2.** The motor with the AVERAGE B and J simulated at the measured voltages, as the
   seed's validation does (sec. 3.3).

This module holds the loop and :func:`bench_batch`. The printed tables, ``pwm_to_voltage``,
``sensor_error_pct`` and the YAML sections (``Config``, ...) are defined in
:mod:`wheelsim.experiments.motor_identification_schema`, the bench (``simulate_bench``,
``identify_records``, ``steady_speeds``, ``bench_records``) in
:mod:`wheelsim.experiments.motor_bench`; import them from there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from ..models.motor import DCMotorParams
from ..models.motor_identification import (
    MotorIdentification,
    viscous_friction_from_steady_state,
)
from ..report import table
from ..scenario.registry import registry
from ..scenario.schema import SimSettings, step_problems
from ..sim import Result
from . import motor_identification_figures
from .motor_bench import identify_records, simulate_bench, steady_speeds
from .motor_identification_schema import (
    SEED001_TABLE1,
    SEED001_TABLE1_AVERAGES,
    SEED001_TABLE2,
    Config,
    EncoderSection,
    sensor_error_pct,
)

__all__ = [
    "bench_batch",
    "Loop",
]


# ---------------------------------------------------------------------------------------- the loop
def bench_batch(
    motor: DCMotorParams,
    voltage,
    hold: float,
    run_down: float,
    encoder: EncoderSection,
    armature_open: bool,
    sim: SimSettings,
    run_indices: Sequence[int],
    seed: int,
    encoder_name: str = "bench_encoder",
) -> Result:
    """:func:`~wheelsim.experiments.motor_bench.simulate_bench` for every voltage of every scenario run, as one batch.

    Rows are run-major (run 0's voltages first); row i of run r draws its encoder noise from the
    stream of engine run index r * len(voltage) + i, so a run gives the same record in any batch.
    """
    voltage = np.asarray(voltage, dtype=float).reshape(-1)
    return simulate_bench(
        motor, np.tile(voltage, len(run_indices)), hold, run_down, encoder.period, encoder.pulses_per_rev,
        encoder.speed_noise_std, armature_open, dt=sim.dt, record_period=sim.record_period,
        seed=seed, run_indices=_rows(run_indices, voltage.size), encoder_name=encoder_name, integrator=sim.integrator,
    )


def _rows(run_indices: Sequence[int], per_run: int) -> list[int]:
    """Engine run indices of ``per_run`` batch rows for each scenario run (run r -> r*n .. r*n+n-1)."""
    return [int(r) * per_run + i for r in run_indices for i in range(per_run)]


def _tag(pwm: float) -> str:
    return f"pwm{int(round(pwm))}"


@registry("loop").register("motor_identification", Config)
class Loop:
    """Seed 001 motor identification: bench steps and run-downs, Tables 1 and 2.

    Results: ``bench`` (every PWM level of every run, rows run-major), ``table1_run_down`` (the four
    rows of Table 1), ``table2`` (the open-loop validation). Metrics, one value per run:

    - ``identification.B_mean``, ``.J_mean``: means over the levels of B (eq. 6) and J (eq. 9)
      identified from the bench records; ``.B_true``, ``.J_true``: the simulated motor's;
      ``.B_recovery_error_pct`` = 100 (B_mean / B_true - 1), likewise J; ``.B_worst_level_error_pct``:
      the largest |error| of a single level [%]; ``.dc_gain``, ``.time_constant``: k and T of eq. (10)
      from the identified means; ``.levels``: number of PWM levels.
    - ``table1.B.pwmN``: eq. (6) on Table 1's voltage and sensor speed; ``table1.sensor_error_pct.pwmN``:
      ``motor_identification_schema.sensor_error_pct`` of its sensor and tachometer columns; ``table1.J.pwmN`` and
      ``table1.run_down_time.pwmN``: J and t_m identified from the run-down simulated with that row's
      B and J = t_m B, t_m = J/B of the table; ``table1.run_down_pulses.pwmN``: w t_m times the pulses
      per radian, the Hall pulses a whole run-down from that row's speed gives.
    - ``table2.speed.pwmN``: speed of the average-B, average-J motor ``table2_duration`` after a step to
      Table 2's voltage; ``table2.speed_error_pct.pwmN`` = 100 (ours - measured) / measured;
      ``table2.paper_error_pct.pwmN``: the same from the paper's own simulated column;
      ``table2.dc_gain``: our k; ``table2.paper_dc_gain``: mean of the paper's simulated speed / V;
      ``table2.paper_torque_over_resistance``: the K_t/R_a that gain implies with eq. (10);
      ``table2.gain_without_back_emf``: (K_t/R_a)/B, the gain if K_t K_e/R_a is left out.
    """

    perturbable: tuple[str, ...] = ()
    metric_units = {
        "B_mean": "N m s/rad",
        "J_mean": "kg m^2",
        "B_true": "N m s/rad",
        "J_true": "kg m^2",
        "B_recovery_error_pct": "%",
        "J_recovery_error_pct": "%",
        "B_worst_level_error_pct": "%",
        "J_worst_level_error_pct": "%",
        "dc_gain": "(rad/s)/V",
        "time_constant": "s",
        "levels": "",
        **{f"B.{_tag(r.pwm)}": "N m s/rad" for r in SEED001_TABLE1},
        **{f"J.{_tag(r.pwm)}": "kg m^2" for r in SEED001_TABLE1},
        **{f"run_down_time.{_tag(r.pwm)}": "s" for r in SEED001_TABLE1},
        **{f"sensor_error_pct.{_tag(r.pwm)}": "%" for r in SEED001_TABLE1},
        **{f"run_down_pulses.{_tag(r.pwm)}": "pulses" for r in SEED001_TABLE1},
        **{f"speed.{_tag(r.pwm)}": "rad/s" for r in SEED001_TABLE2},
        **{f"speed_error_pct.{_tag(r.pwm)}": "%" for r in SEED001_TABLE2},
        **{f"paper_error_pct.{_tag(r.pwm)}": "%" for r in SEED001_TABLE2},
        "paper_dc_gain": "(rad/s)/V",
        "paper_torque_over_resistance": "N m/(A ohm)",
        "gain_without_back_emf": "(rad/s)/V",
    }

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = []
        levels = cfg.bench.levels()
        lo, hi = min(cfg.driver.pwm_points), max(cfg.driver.pwm_points)
        if levels[0] < lo or levels[-1] > hi:
            problems.append((("bench", "pwm_start"), f"the PWM levels must lie within the driver's measured points [{lo:g}, {hi:g}]"))
        period = cfg.encoder.period
        for key, value in (("hold", cfg.bench.hold), ("run_down", cfg.bench.run_down)):
            if abs(round(value / period) * period - value) > 1e-9:
                problems.append((("bench", key), f"must be a whole multiple of encoder.period = {period} s"))
        rec = cfg.sim.record_period if cfg.sim.record_period is not None else cfg.sim.dt
        if abs(round(period / rec) * rec - period) > 1e-9:
            problems.append((("sim", "record_period"), f"must divide encoder.period = {period} s (the records are read at its ticks)"))
        if cfg.identification.steady_window >= cfg.bench.hold:
            problems.append((("identification", "steady_window"), "must be shorter than bench.hold"))
        problems += self.timing_problems(cfg)
        return problems

    @staticmethod
    def timing_problems(cfg: Config) -> list[tuple[tuple, str]]:
        """Every duration and period :meth:`run` gives the engine, a whole number of plant steps sim.dt.

        The bench and the Table 1 run-downs run hold + run_down with the driver and the encoder at
        encoder.period (sim.record_period is checked by the sim section); Table 2 runs table2_duration
        with one voltage block of that period.
        """
        dt, period = cfg.sim.dt, cfg.encoder.period
        problems = step_problems(dt, periods=[(("encoder", "period"), period), (("table2_duration",), cfg.table2_duration)])
        for section in ("bench", "table1"):
            hold, run_down = getattr(cfg, section).hold, getattr(cfg, section).run_down
            found = step_problems(dt, [((section, "hold"), hold)])
            if not found:
                found = step_problems(dt, [((section, "run_down"), hold + run_down, f"{section}.hold + {section}.run_down")])
            n = round(hold / period)
            if section == "table1" and not found and (n < 1 or abs(n * period - hold) > 1e-9 * max(1.0, hold)):
                # the rule of the bench driver (bench.hold already has the stricter one above)
                found.append(((section, "hold"), (f"must be a whole multiple of encoder.period = {period} s "
                                                  "(the bench driver removes the voltage on an encoder tick)")))
            problems += found
        return problems

    # ------------------------------------------------------------------ simulation
    def _bench(self, cfg: Config, motor: DCMotorParams, voltage, hold, run_down, run_indices, seed, name) -> Result:
        return bench_batch(motor, voltage, hold, run_down, cfg.encoder, cfg.bench.armature_open, cfg.sim, run_indices, seed, name)

    def identify(self, cfg: Config, result: Result) -> MotorIdentification:
        """Run :func:`~wheelsim.experiments.motor_bench.identify_records` on a bench result (every row one record)."""
        ident = cfg.identification
        return identify_records(
            result, cfg.motor.motor(), cfg.encoder.period, ident.steady_window, ident.run_down_method,
            cfg.bench.armature_open, ident.smoothing,
        )

    @staticmethod
    def table1_motor(base: DCMotorParams) -> tuple[np.ndarray, np.ndarray, DCMotorParams]:
        """(B by eq. 6 from Table 1's columns, implied t_m = J/B, per-row motor) for the round trip."""
        V = np.array([r.voltage for r in SEED001_TABLE1])
        w = np.array([r.sensor_speed for r in SEED001_TABLE1])
        B = viscous_friction_from_steady_state(V, w, float(base.torque_constant), float(base.back_emf_constant), float(base.resistance))
        t_m = np.array([r.inertia / r.viscous_friction for r in SEED001_TABLE1])
        return B, t_m, replace(base, viscous_friction=B, inertia=t_m * B, source="seed 001 Table 1 rows")

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        n_runs = len(run_indices)
        motor = cfg.motor.motor()
        levels = cfg.bench.levels()
        volts = cfg.driver.voltage(levels)
        results: dict[str, Result] = {}
        metrics: dict[str, np.ndarray] = {}

        # 1. the bench: every level of every run in one batch
        bench = self._bench(cfg, motor, volts, cfg.bench.hold, cfg.bench.run_down, run_indices, seed, "bench_encoder")
        bench.meta.update(pwm_levels=[float(p) for p in levels], voltages=[float(v) for v in volts], runs=n_runs)
        results["bench"] = bench
        ident = self.identify(cfg, bench)
        L = len(levels)
        B_id = ident.viscous_friction.reshape(n_runs, L)
        J_id = ident.inertia.reshape(n_runs, L)
        B_true, J_true = float(motor.viscous_friction), float(motor.inertia)
        B_mean, J_mean = B_id.mean(axis=1), np.nanmean(J_id, axis=1)
        metrics["identification.B_mean"] = B_mean
        metrics["identification.J_mean"] = J_mean
        metrics["identification.B_true"] = np.full(n_runs, B_true)
        metrics["identification.J_true"] = np.full(n_runs, J_true)
        metrics["identification.B_recovery_error_pct"] = 100 * (B_mean / B_true - 1)
        metrics["identification.J_recovery_error_pct"] = 100 * (J_mean / J_true - 1)
        metrics["identification.B_worst_level_error_pct"] = 100 * np.max(np.abs(B_id / B_true - 1), axis=1)
        metrics["identification.J_worst_level_error_pct"] = 100 * np.max(np.abs(J_id / J_true - 1), axis=1)
        damping = B_mean + float(motor.torque_constant * motor.back_emf_constant / motor.resistance)
        metrics["identification.dc_gain"] = float(motor.torque_constant / motor.resistance) / damping
        metrics["identification.time_constant"] = J_mean / damping
        metrics["identification.levels"] = np.full(n_runs, float(L))

        # 2. Table 1: eq. (6) on the printed columns, and the run-down round trip
        B1, t_m1, motor1 = self.table1_motor(motor)
        for row, B in zip(SEED001_TABLE1, B1):
            tag = _tag(row.pwm)
            metrics[f"table1.B.{tag}"] = np.full(n_runs, B)
            metrics[f"table1.sensor_error_pct.{tag}"] = np.full(n_runs, float(sensor_error_pct(row.sensor_speed, row.tachometer_speed)))
        v1 = np.array([r.voltage for r in SEED001_TABLE1])
        tiled = _tile_motor(motor1, n_runs)
        rd = self._bench(cfg, tiled, v1, cfg.table1.hold, cfg.table1.run_down, run_indices, seed, "table1_encoder")
        rd.meta.update(pwm_levels=[r.pwm for r in SEED001_TABLE1], implied_run_down_time=[float(x) for x in t_m1])
        results["table1_run_down"] = rd
        id1 = self.identify(cfg, rd)
        J1 = id1.inertia.reshape(n_runs, len(SEED001_TABLE1))
        tm1 = id1.run_down_time.reshape(n_runs, len(SEED001_TABLE1))
        pulses_per_rad = cfg.encoder.pulses_per_rev * float(motor.gear_ratio) / (2 * np.pi)
        for i, row in enumerate(SEED001_TABLE1):
            tag = _tag(row.pwm)
            metrics[f"table1.J.{tag}"] = J1[:, i]
            metrics[f"table1.run_down_time.{tag}"] = tm1[:, i]
            metrics[f"table1.run_down_pulses.{tag}"] = np.full(n_runs, row.sensor_speed * t_m1[i] * pulses_per_rad)

        # 3. Table 2: the average-B, average-J motor at the measured voltages
        v2 = np.array([r.voltage for r in SEED001_TABLE2])
        w2 = steady_speeds(motor, v2, cfg.table2_duration, dt=cfg.sim.dt)
        results["table2"] = _table2_result(v2, w2)
        for row, w in zip(SEED001_TABLE2, w2):
            tag = _tag(row.pwm)
            metrics[f"table2.speed.{tag}"] = np.full(n_runs, w)
            metrics[f"table2.speed_error_pct.{tag}"] = np.full(n_runs, 100 * (w - row.measured_speed) / row.measured_speed)
            metrics[f"table2.paper_error_pct.{tag}"] = np.full(
                n_runs, 100 * (row.simulated_speed - row.measured_speed) / row.measured_speed
            )
        metrics["table2.dc_gain"] = np.full(n_runs, float(motor.dc_gain))
        k_paper = float(np.mean([r.simulated_speed / r.voltage for r in SEED001_TABLE2]))
        metrics["table2.paper_dc_gain"] = np.full(n_runs, k_paper)
        metrics["table2.paper_torque_over_resistance"] = np.full(n_runs, k_paper * float(motor.damping))
        # hypothesis: the paper's Simulink model left the back-EMF damping K_t K_e / R_a out of eq. (10)
        metrics["table2.gain_without_back_emf"] = np.full(n_runs, float(motor.torque_constant / motor.resistance / motor.viscous_friction))
        return results, metrics

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:
        """Seed 001 Tables 1 and 2 in the paper's layout, paper | ours | error."""
        m = {k: float(v[0]) for k, v in outcome.metrics.items()}
        rows = []
        for r in SEED001_TABLE1:
            tag = _tag(r.pwm)
            B, J = m[f"table1.B.{tag}"], m[f"table1.J.{tag}"]
            err = m[f"table1.sensor_error_pct.{tag}"]
            rows.append([
                r.pwm, f"{r.pwm_pct:g}", f"{r.voltage:.3f}", f"{r.sensor_speed:.4f}", f"{r.tachometer_speed:.4f}",
                f"{r.sensor_error_pct:+.2f}", f"{err:+.3f}",
                f"{1e3 * r.viscous_friction:.4f}", f"{1e3 * B:.4f}", f"{100 * (B / r.viscous_friction - 1):+.3f}",
                f"{1e3 * r.inertia:.4f}", f"{1e3 * J:.4f}", f"{100 * (J / r.inertia - 1):+.2f}",
            ])
        rows.append([
            "avg", "", "", "", "", "", "",
            f"{1e3 * SEED001_TABLE1_AVERAGES[0]:.5f}", f"{1e3 * m['identification.B_mean']:.5f}",
            f"{100 * (m['identification.B_mean'] / SEED001_TABLE1_AVERAGES[0] - 1):+.3f}",
            f"{1e3 * SEED001_TABLE1_AVERAGES[1]:.5f}", f"{1e3 * m['identification.J_mean']:.5f}",
            f"{100 * (m['identification.J_mean'] / SEED001_TABLE1_AVERAGES[1] - 1):+.2f}",
        ])
        t1 = table(
            ["PWM", "%PWM", "V [V]", "sensor w [rad/s]", "tacho w [rad/s]", "(%) paper", "(%) ours",
             "B paper [mN m s]", "B ours", "B err %", "J paper [g m^2]", "J ours", "J err %"],
            rows,
        )
        t1 = (
            "Table 1 (seed 001, left motor): B by eq. (6) from the table's own V and sensor speed with one set of\n"
            "effective constants; (%) = 100 (tacho - sensor) / tacho, the seed's sign; J identified from run-downs\n"
            "simulated with the table's implied t_m = J/B; 'avg': paper average over all its levels vs the mean\n"
            "identified on the simulated bench (whose true B, J are those averages).\n" + t1
        )
        rows2 = []
        for r in SEED001_TABLE2:
            tag = _tag(r.pwm)
            w = m[f"table2.speed.{tag}"]
            rows2.append([
                r.pwm, f"{r.pwm_pct:g}", f"{r.voltage:.2f}", f"{r.measured_speed:.4f}",
                f"{r.simulated_speed:.3f}", f"{w:.3f}", f"{100 * (w / r.simulated_speed - 1):+.2f}",
                f"{r.printed_error_pct:+.2f}", f"{m[f'table2.paper_error_pct.{tag}']:+.2f}", f"{m[f'table2.speed_error_pct.{tag}']:+.2f}",
            ])
        t2 = table(
            ["PWM", "%PWM", "V [V]", "measured w", "simulated w paper", "ours", "ours vs paper %",
             "(%) printed", "(%) paper recomputed", "(%) ours"],
            rows2,
        )
        t2 = (
            "Table 2 (seed 001): open-loop speed of the average-B, average-J motor; (%) = 100 (sim - measured) / measured.\n"
            f"Steady gain: paper {m['table2.paper_dc_gain']:.4f} (rad/s)/V, ours k = K_t/(R_a B + K_t K_e) = {m['table2.dc_gain']:.4f}.\n"
            + t2
        )
        ident = table(
            ["quantity", "model (true)", "identified (run 0)", "error %"],
            [
                ["B [N m s/rad]", f"{m['identification.B_true']:.5e}", f"{m['identification.B_mean']:.5e}", f"{m['identification.B_recovery_error_pct']:+.3f}"],
                ["J [kg m^2]", f"{m['identification.J_true']:.5e}", f"{m['identification.J_mean']:.5e}", f"{m['identification.J_recovery_error_pct']:+.3f}"],
            ],
        )
        ident = f"Bench identification over {int(m['identification.levels'])} PWM levels (means of eqs. 6 and 9):\n" + ident
        return [t1, t2, ident]

    def figures(self, outcome, folder: Path) -> list[Path]:
        """Raw records, run-downs with the e^-1 crossing, B and J per level against Table 1."""
        return motor_identification_figures.figures(outcome, Path(folder))


def _tile_motor(motor: DCMotorParams, n: int) -> DCMotorParams:
    """A per-row motor repeated for ``n`` runs (row-major: run 0's rows first)."""
    changes = {}
    for f in fields(motor):
        value = getattr(motor, f.name)
        if f.name != "source" and np.ndim(value) == 1:
            changes[f.name] = np.tile(value, n)
    return replace(motor, **changes)


def _table2_result(voltage: np.ndarray, speed: np.ndarray) -> Result:
    return Result(
        time=np.zeros(1),
        signals={"voltage": voltage[:, None], "speed": speed[:, None]},
        units={"voltage": "V", "speed": "rad/s"},
        meta={"pwm": [r.pwm for r in SEED001_TABLE2]},
    )
