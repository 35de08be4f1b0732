"""Seed 001 secs. 2.3-2.4: PI speed control of the suspended motor, tuned by direct synthesis.

The identified motor is the first-order plant of seed 001 eq. (10),

    w(s) / V(s) = k / (T s + 1),   k = K_t / (R_a B + K_t K_e),   T = J / (B + K_t K_e / R_a),

and direct synthesis (eqs. 14-16, :func:`wheelsim.control.pi.direct_synthesis`) chooses the PI
gains K_p = T / (k T_c), T_I = T that make the loop gain 1 / (T_c s): the closed loop is first
order with the chosen time constant T_c, w / w_ref = 1 / (T_c s + 1).

The price is in the voltage. The voltage the loop must apply is

    V(s) = (T s + 1) / (k (T_c s + 1)) w_ref(s),

which for a step of size R jumps to K_p R = (T / T_c) (R / k) at the step (the proportional part
K_p e of eq. 12 with the whole step as error) and settles at R / k: asking for T_c < T means a
voltage overshoot of T / T_c, which the driver's limit clips (seed 001 sec. 2.4 warns of it). An
acceleration ramp on the reference, w_ref = min(R, a t), removes the jump: the voltage then
peaks near (R + a (T - T_c)) / k.

Each case of the scenario is one T_c with or without the ramp; all run as ONE batch on the
motor + Hall encoder + PI of :class:`~wheelsim.control.pi.PIController` (voltage limit from the
motor). A second batch repeats each T_c with an ideal speed sensor sampled fast and a small step,
where the design is exact: the response must be 1 - exp(-t / T_c).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..control.pi import PIController, direct_synthesis
from ..models.motor import DCMotorParams, MotorPlant
from ..planning.speed_reference import SpeedReference
from ..scenario.registry import registry
from ..scenario.schema import CommonConfig, SimSettings, Strict, step_problems
from ..sensors.encoder import HallEncoder
from ..sensors.ideal import IdealSpeedSensor
from ..sim import Result, Simulator
from ..step_response import step_response_metrics
from . import speed_loop_tuning_report
from .motor_bench import identify_records
from .motor_identification import bench_batch
from .motor_identification_schema import (
    BenchSection,
    DriverSection,
    EncoderSection,
    IdentificationSection,
    MotorSection,
)

__all__ = [
    "first_order_plant",
    "simulate_speed_loop",
    "DesignSection",
    "IdentificationBench",
    "ControllerSection",
    "SensorSection",
    "ReferenceSection",
    "VerificationSection",
    "Config",
    "Loop",
]


def first_order_plant(viscous_friction, inertia, torque_constant, back_emf_constant, resistance) -> tuple:
    """(k, T) of the motor as a first-order plant k / (T s + 1), seed 001 eq. (10).

    .. math:: k = \\frac{K_t}{R_a B + K_t K_e}, \\qquad T = \\frac{J}{B + K_t K_e / R_a}
    """
    damping = np.asarray(viscous_friction, dtype=float) + torque_constant * back_emf_constant / resistance
    return torque_constant / (resistance * damping), np.asarray(inertia, dtype=float) / damping


def simulate_speed_loop(
    motor: DCMotorParams,
    kp,
    ti,
    period: float,
    amplitude,
    acceleration,
    step_time: float,
    duration: float,
    sensor: Literal["hall", "ideal"] = "hall",
    pulses_per_rev: int = 6,
    speed_noise_std: float = 0.0,
    anti_windup: bool = True,
    dt: float = 1e-3,
    record_period: float | None = None,
    seed: int = 0,
    run_indices: Sequence[int] | None = None,
    integrator: str = "rk4",
) -> Result:
    """Closed speed loop of the suspended motor: reference -> sensor -> PI (eqs. 12-13) -> motor.

    Parameters
    ----------
    motor
        The plant (:class:`~wheelsim.models.motor.MotorPlant`); its ``voltage_limit`` clips the PI.
    kp, ti
        PI gains, scalars or one per run (B,).
    period
        Sample period of sensor, reference and PI [s].
    amplitude, acceleration
        Reference step R [rad/s] and ramp acceleration a [rad/s^2] (inf: step), per run or scalar.
    step_time
        When the reference leaves 0 [s].
    sensor
        ``"hall"``: :class:`~wheelsim.sensors.encoder.HallEncoder` through the motor's gear;
        ``"ideal"``: :class:`~wheelsim.sensors.ideal.IdealSpeedSensor`.

    Returns
    -------
    Result with ``state`` (speed, angle), ``speed_reference``, ``speed_measured`` and ``voltage``.
    """
    kp = np.atleast_1d(np.asarray(kp, dtype=float))
    ti = np.atleast_1d(np.asarray(ti, dtype=float))
    amp = np.atleast_1d(np.asarray(amplitude, dtype=float))
    acc = np.atleast_1d(np.asarray(acceleration, dtype=float))
    batch = max(kp.size, ti.size, amp.size, acc.size)
    if run_indices is not None:
        batch = len(run_indices)
    reference = SpeedReference(amp, acc, step_time, period)
    if sensor == "hall":
        meas = HallEncoder(
            period, gear_ratio=float(np.asarray(motor.gear_ratio)), pulses_per_rev=pulses_per_rev, angle_states=(1,),
            output="speed_measured", labels=("motor",), speed_noise_std=speed_noise_std,
        )
    elif sensor == "ideal":
        meas = IdealSpeedSensor(period)
    else:
        raise ValueError(f"sensor must be 'hall' or 'ideal', got {sensor!r}")
    limit = np.broadcast_to(np.asarray(motor.voltage_limit, dtype=float), (batch,))[:, None]
    pi = PIController(
        np.broadcast_to(kp, (batch,))[:, None], np.broadcast_to(ti, (batch,))[:, None], period, limit=limit,
        reference="speed_reference", measurement="speed_measured", output="voltage", channels=("motor",),
        anti_windup=anti_windup,
    )
    sim = Simulator(MotorPlant(motor), [reference, meas, pi], dt=dt, duration=duration, integrator=integrator,
                    record_period=record_period)
    return sim.run(batch=batch, seed=seed, run_indices=run_indices)


# ---------------------------------------------------------------------------------------- schema
class IdentificationBench(Strict):
    """The bench identification of ``seed001_motor_identification`` (same sections, same defaults)."""

    driver: DriverSection = Field(default_factory=DriverSection)
    bench: BenchSection = Field(default_factory=BenchSection)
    encoder: EncoderSection = Field(default_factory=EncoderSection)
    identification: IdentificationSection = Field(default_factory=IdentificationSection)


class DesignSection(Strict):
    """Direct synthesis (seed 001 eqs. 14-16) on the first-order plant of eq. (10)."""

    plant: Literal["identified", "model"] = Field(
        "identified", description="k and T from B, J identified on the simulated bench, or from the motor model"
    )
    closed_loop_time_constants: list[float] = Field([0.1, 0.3, 1.0], min_length=1, description="T_c values [s]")

    @model_validator(mode="after")
    def _check(self):
        if any(not tc > 0 for tc in self.closed_loop_time_constants):
            raise ValueError("closed-loop time constants must be positive")
        if len({self.case_tag(tc) for tc in self.closed_loop_time_constants}) != len(self.closed_loop_time_constants):
            raise ValueError("closed-loop time constants must differ by at least 1 ms")
        return self

    @staticmethod
    def case_tag(tc: float) -> str:
        return f"tc{int(round(tc * 1000))}ms"


class ControllerSection(Strict):
    """The discrete PI speed controller (seed 001 eqs. 12-13, corrected)."""

    period: float = Field(0.02, gt=0, description="sample period of encoder and PI [s]")
    anti_windup: bool = True


class SensorSection(Strict):
    """The speed sensor of the loop (sampled at the controller period)."""

    type: Literal["hall", "ideal"] = "hall"
    pulses_per_rev: int = Field(6, ge=1, description="pulses per MOTOR revolution")
    speed_noise_std: float = Field(0.0, ge=0, description="Gaussian noise on the measured speed [rad/s]")


class ReferenceSection(Strict):
    """The speed reference: a step, and its ramped version."""

    speed: float = Field(10.0, gt=0, description="step size R [rad/s]")
    step_time: float = Field(0.1, ge=0, description="when the reference leaves 0 [s]")
    acceleration: float = Field(10.0, gt=0, description="ramp acceleration of the ramp cases [rad/s^2]")


class VerificationSection(Strict):
    """The ideal-sensor repeat where the design must be exact."""

    enabled: bool = True
    period: float = Field(0.001, gt=0, description="sample period [s]")
    speed: float = Field(1.0, gt=0, description="small step, unclipped for every T_c [rad/s]")
    duration: float = Field(3.0, gt=0, description="[s]")


class Config(CommonConfig):
    """Schema of a ``loop: speed_loop_tuning`` scenario (seed 001 secs. 2.3-2.4)."""

    motor: MotorSection = Field(default_factory=MotorSection)
    design: DesignSection = Field(default_factory=DesignSection)
    identification_bench: IdentificationBench = Field(default_factory=IdentificationBench)
    controller: ControllerSection = Field(default_factory=ControllerSection)
    sensor: SensorSection = Field(default_factory=SensorSection)
    reference: ReferenceSection = Field(default_factory=ReferenceSection)
    verification: VerificationSection = Field(default_factory=VerificationSection)


# ---------------------------------------------------------------------------------------- the loop
_CASE_METRICS = ("rise_time", "overshoot_pct", "settling_time", "time_constant", "peak_voltage", "step_voltage",
                 "final_voltage", "voltage_peak_ratio", "kp", "ti")


@registry("loop").register("speed_loop_tuning", Config)
class Loop:
    """Seed 001 PI speed loop by direct synthesis: step responses for several T_c, with and without ramp.

    Results: ``closed_loop`` (every case of every run, run-major), ``verification`` (ideal sensor)
    and, with ``design.plant: identified``, ``bench`` (the identification records). Metrics, one
    value per run:

    - ``design.dc_gain``, ``design.time_constant_plant``: k and T the synthesis used;
      ``design.model_*``: the motor model's; ``design.*_error_pct``: 100 (used / model - 1);
    - per case ``tcNms_step`` / ``tcNms_ramp``: :func:`step_response_metrics` of the true speed and
      the PI voltage (rise_time, overshoot_pct, settling_time, peak_voltage, step_voltage,
      final_voltage, voltage_peak_ratio; time_constant and time_constant_ratio for steps only),
      ``kp``, ``ti``, and for steps ``voltage_kick_ratio`` = step_voltage / (K_p R (1 + T_s/T_I)),
      1 when the first PI output after the step is not clipped;
    - ``tcNms.peak_voltage_ramp_to_step``: peak voltage with the ramp / without;
    - ``ideal_tcNms.*``: time_constant, time_constant_ratio, first_order_deviation, peak_voltage and
      voltage_kick_ratio of the ideal-sensor verification.
    """

    perturbable: tuple[str, ...] = ()
    metric_units = {
        "rise_time": "s",
        "overshoot_pct": "%",
        "settling_time": "s",
        "time_constant": "s",
        "time_constant_ratio": "",
        "first_order_deviation": "",
        "peak_voltage": "V",
        "final_voltage": "V",
        "voltage_peak_ratio": "",
        "voltage_kick_ratio": "",
        "step_voltage": "V",
        "kp": "V/(rad/s)",
        "ti": "s",
        "peak_voltage_ramp_to_step": "",
        "dc_gain": "(rad/s)/V",
        "time_constant_plant": "s",
        "model_dc_gain": "(rad/s)/V",
        "model_time_constant": "s",
        "dc_gain_error_pct": "%",
        "time_constant_error_pct": "%",
    }

    def component_specs(self, cfg: Config) -> dict:
        return {}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = []
        if "duration" not in cfg.sim.model_fields_set:
            problems.append((("sim", "duration"), "give the closed-loop simulation time explicitly"))
        period = cfg.controller.period
        if abs(round(cfg.reference.step_time / period) * period - cfg.reference.step_time) > 1e-9:
            problems.append((("reference", "step_time"), f"must be a whole multiple of controller.period = {period} s"))
        ver = cfg.verification
        if ver.enabled and abs(round(cfg.reference.step_time / ver.period) * ver.period - cfg.reference.step_time) > 1e-9:
            problems.append((("verification", "period"), "reference.step_time must be a whole multiple of it"))
        problems += self.timing_problems(cfg)
        return problems

    @staticmethod
    def timing_problems(cfg: Config) -> list[tuple[tuple, str]]:
        """Every duration and period :meth:`run` gives the engine, a whole number of the plant step it runs at."""
        dt = cfg.sim.dt
        # the closed loop: sim.duration (record_period is checked by the sim section), reference, sensor and PI
        problems = step_problems(dt, [(("sim", "duration"), cfg.sim.duration)], [(("controller", "period"), cfg.controller.period)])
        ver = cfg.verification
        if ver.enabled:  # the ideal-sensor repeat runs at dt = min(sim.dt, verification.period), records at its period
            problems += step_problems(min(dt, ver.period), [(("verification", "duration"), ver.duration)],
                                      [(("verification", "period"), ver.period)])
        if cfg.design.plant == "identified":  # the bench of :func:`_bench_sim`: sim.dt, hold + run_down, encoder ticks
            idb = cfg.identification_bench
            bench, enc = ("identification_bench", "bench"), ("identification_bench", "encoder")
            hold, period = idb.bench.hold, idb.encoder.period
            found = step_problems(dt, [(bench + ("hold",), hold)], [(enc + ("period",), period)])
            if not found:
                found = step_problems(dt, [(bench + ("run_down",), hold + idb.bench.run_down, "identification_bench.bench.hold + run_down")])
            n = round(hold / period)
            if not found and (n < 1 or abs(n * period - hold) > 1e-9 * max(1.0, hold)):  # the rule of BenchCommand
                found.append((bench + ("hold",), (f"must be a whole multiple of identification_bench.encoder.period = {period} s "
                                                  "(the bench driver removes the voltage on an encoder tick)")))
            problems += found
        return problems

    def cases(self, cfg: Config) -> list[tuple[str, float, float]]:
        """(name, T_c, acceleration) of every closed-loop case: step then ramp for each T_c."""
        out = []
        for tc in cfg.design.closed_loop_time_constants:
            tag = cfg.design.case_tag(tc)
            out.append((f"{tag}_step", tc, np.inf))
            out.append((f"{tag}_ramp", tc, cfg.reference.acceleration))
        return out

    # ------------------------------------------------------------------ simulation
    def design_plant(self, cfg: Config, run_indices: list[int], seed: int) -> tuple[np.ndarray, np.ndarray, Result | None]:
        """(k, T) per run, and the bench result when identified (seed 001 eq. 10 from B, J)."""
        motor = cfg.motor.motor()
        n = len(run_indices)
        if cfg.design.plant == "model":
            return np.full(n, float(motor.dc_gain)), np.full(n, float(motor.time_constant)), None
        idb = cfg.identification_bench
        levels = idb.bench.levels()
        volts = idb.driver.voltage(levels)
        bench = bench_batch(motor, volts, idb.bench.hold, idb.bench.run_down, idb.encoder, idb.bench.armature_open,
                            _bench_sim(cfg), run_indices, seed)
        ident = identify_records(bench, motor, idb.encoder.period, idb.identification.steady_window,
                                 idb.identification.run_down_method, idb.bench.armature_open, idb.identification.smoothing)
        L = levels.size
        B = ident.viscous_friction.reshape(n, L).mean(axis=1)
        J = np.nanmean(ident.inertia.reshape(n, L), axis=1)
        k, T = first_order_plant(B, J, float(motor.torque_constant), float(motor.back_emf_constant), float(motor.resistance))
        bench.meta.update(pwm_levels=[float(p) for p in levels])
        return np.asarray(k), np.asarray(T), bench

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        motor = cfg.motor.motor()
        n = len(run_indices)
        k, T, bench = self.design_plant(cfg, run_indices, seed)
        results: dict[str, Result] = {}
        metrics: dict[str, np.ndarray] = {}
        if bench is not None:
            results["bench"] = bench
        metrics["design.dc_gain"] = k
        metrics["design.time_constant_plant"] = T
        metrics["design.model_dc_gain"] = np.full(n, float(motor.dc_gain))
        metrics["design.model_time_constant"] = np.full(n, float(motor.time_constant))
        metrics["design.dc_gain_error_pct"] = 100 * (k / float(motor.dc_gain) - 1)
        metrics["design.time_constant_error_pct"] = 100 * (T / float(motor.time_constant) - 1)

        cases = self.cases(cfg)
        C = len(cases)
        tcs = np.array([c[1] for c in cases])
        gains = [direct_synthesis(float(k[r]), float(T[r]), tc) for r in range(n) for tc in tcs]
        kp = np.array([g[0] for g in gains])
        ti = np.array([g[1] for g in gains])
        acc = np.tile([c[2] for c in cases], n)
        ref = cfg.reference
        res = simulate_speed_loop(
            motor, kp, ti, cfg.controller.period, ref.speed, acc, ref.step_time, cfg.sim.duration, sensor=cfg.sensor.type,
            pulses_per_rev=cfg.sensor.pulses_per_rev, speed_noise_std=cfg.sensor.speed_noise_std,
            anti_windup=cfg.controller.anti_windup, dt=cfg.sim.dt, record_period=cfg.sim.record_period, seed=seed,
            run_indices=[int(r) * C + i for r in run_indices for i in range(C)], integrator=cfg.sim.integrator,
        )
        res.meta.update(cases=[c[0] for c in cases], closed_loop_time_constants=[float(x) for x in tcs])
        results["closed_loop"] = res
        m = step_response_metrics(res.time, res["state.speed"], res["voltage.motor"], ref.speed, ref.step_time,
                                  np.tile(tcs, n))
        m["kp"], m["ti"] = kp, ti
        for i, (name, _tc, a) in enumerate(cases):
            for key in _CASE_METRICS:
                if key == "time_constant" and np.isfinite(a):
                    continue  # a ramp's 63 % time is not a time constant
                metrics[f"{name}.{key}"] = m[key].reshape(n, C)[:, i]
            if not np.isfinite(a):
                metrics[f"{name}.time_constant_ratio"] = m["time_constant_ratio"].reshape(n, C)[:, i]
                kick = m["step_voltage"] / (kp * ref.speed * (1 + cfg.controller.period / ti))
                metrics[f"{name}.voltage_kick_ratio"] = kick.reshape(n, C)[:, i]
        peak = m["peak_voltage"].reshape(n, C)
        for j, tc in enumerate(cfg.design.closed_loop_time_constants):
            metrics[f"{cfg.design.case_tag(tc)}.peak_voltage_ramp_to_step"] = peak[:, 2 * j + 1] / peak[:, 2 * j]

        ver = cfg.verification
        if ver.enabled:
            tcv = np.array(cfg.design.closed_loop_time_constants)
            Cv = tcv.size
            gv = [direct_synthesis(float(k[r]), float(T[r]), tc) for r in range(n) for tc in tcv]
            kpv = np.array([g[0] for g in gv])
            rv = simulate_speed_loop(
                motor, kpv, np.array([g[1] for g in gv]), ver.period, ver.speed, np.inf, ref.step_time, ver.duration,
                sensor="ideal", anti_windup=cfg.controller.anti_windup, dt=min(cfg.sim.dt, ver.period),
                record_period=ver.period, seed=seed, run_indices=[int(r) * Cv + i for r in run_indices for i in range(Cv)],
                integrator=cfg.sim.integrator,
            )
            rv.meta.update(closed_loop_time_constants=[float(x) for x in tcv])
            results["verification"] = rv
            mv = step_response_metrics(rv.time, rv["state.speed"], rv["voltage.motor"], ver.speed, ref.step_time,
                                       np.tile(tcv, n))
            tiv = np.array([g[1] for g in gv])
            kick = mv["step_voltage"] / (kpv * ver.speed * (1 + ver.period / tiv))
            for j, tc in enumerate(tcv):
                tag = f"ideal_{cfg.design.case_tag(tc)}"
                for key in ("time_constant", "time_constant_ratio", "first_order_deviation", "peak_voltage"):
                    metrics[f"{tag}.{key}"] = mv[key].reshape(n, Cv)[:, j]
                metrics[f"{tag}.voltage_kick_ratio"] = kick.reshape(n, Cv)[:, j]
        return results, metrics

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:
        """The step-response table of every case (and of the ideal-sensor verification)."""
        return speed_loop_tuning_report.tables(outcome, self.cases(outcome.scenario.config))

    def figures(self, outcome, folder: Path) -> list[Path]:
        """The speed and voltage responses of every case."""
        return speed_loop_tuning_report.figures(outcome, Path(folder), self.cases(outcome.scenario.config))


def _bench_sim(cfg: Config):
    """Simulation settings of the identification bench: the scenario's dt and integrator, records at the encoder period."""
    return SimSettings(dt=cfg.sim.dt, duration=cfg.identification_bench.bench.hold + cfg.identification_bench.bench.run_down,
                       integrator=cfg.sim.integrator, record_period=cfg.identification_bench.encoder.period)
