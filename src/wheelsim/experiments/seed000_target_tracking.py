"""Seed 000 sec. 4: the three-wheel omni robot chases a moving target (Figs. 1-6, Tables 1-2).

The closed loop (every rate stated; DESIGN.md principle 3)
---------------------------------------------------------
Plant: :class:`Omni3EventPlant`, the Ren & Ma model of :mod:`wheelsim.models.omni3` (switching
contact radius of eq. (7) on unless a case turns it off) integrated with RK4 at dt = 1 ms, plus
external force/torque EVENTS (pulses) on top of :class:`~wheelsim.models.omni3_params.Omni3Disturbance`.
Blocks, in the order they run at a tick:

1. ``pose_sensor`` (1 kHz): the true pose [X, Y, theta] plus white Gaussian noise
   (sigma_p on X and Y, sigma_theta on theta), from the run's own stream.
2. ``target_sensor`` (50 Hz): the TRUE target position p_T(t) (:mod:`wheelsim.planning.targets`)
   plus white noise sigma_T.
3. ``target_filter`` (1 kHz): the constant-velocity Kalman filter of
   :mod:`wheelsim.estimation.cv_kalman` on the target measurements: it predicts every millisecond and
   corrects at 50 Hz. Its estimate is the reference: q_d = [p^_T, theta_d], q_d' = [v^_T, 0],
   q_d'' = 0 (the CV model has no acceleration). theta_d is constant (the start heading pi/2 by
   default): an omni robot need not turn to translate. A case may use the ``exact`` reference
   instead (p_T, p_T', p_T'' analytic) to look at the controller alone.
4. ``observer`` (1 kHz): (a), (b) the ESO / GPI observer of :mod:`wheelsim.estimation.eso`
   (order p = 2 "proposed", p = 1 "LESO") on the measured pose q, or on e = q - q_d (below);
   (c) the constant-velocity Kalman filter on the measured pose ("LKF").
5. ``controller`` (1 kHz): the compensated law of :mod:`wheelsim.control.disturbance_rejection`,
   u = G^-1 (q_d'' - f^ - K_p e - K_d e') clipped at the nominal V_max, with e, e' from the
   observer's (or the LKF's) estimates; for (c) f^ = 0.

Controllers know only the NOMINAL robot: G = M_d^-1 B0 = :func:`~wheelsim.models.omni3_matrices.input_gain`
of the nominal parameters at the desired heading theta_d (seed 000 eq. (18): M_d = M(q_d)), at the
mean contact radius. K_p, K_d come from the double-integrator LQR (:func:`wheelsim.control.lqr.lqr_gains`).

What the observer watches (``observer.input``). ``"pose"`` (default): the observer of q,
q'' = f + G u (known acceleration 0, ``reference=None`` in
:class:`~wheelsim.estimation.eso.ExtendedStateObserver`); the controller forms e = q^ - q_d,
e' = q'^ - q_d' itself (``error_source="measured"`` reading the observer's q^, q'^). The reference
comes from a Kalman filter corrected at 50 Hz, so q_d jumps a little at every correction; an
observer of q is blind to the jumps. ``"error"``: the observer of e = q - q_d as seed 000 eq. (28)
prints it, with the known acceleration -q_d'' paired with the feed-forward (the library's default
pairing); it reads each jump of q_d as an impulse of its lumped disturbance, but it also
estimates the target's acceleration, which q_d'' = 0 leaves out. For a smooth reference with its
acceleration fed forward the two are the same estimator. Both estimate the plant-side
f = q'' - G u, which Fig. 6 compares with the model's (seed000_metrics). Which one wins depends on
the observer order (docs/seed000_experiments.md, "Findings").

Uncertainty. Parametric: the robot section's numbers perturbed by ``monte_carlo.perturb`` (mass,
inertia, motor constants, ...; the Loop's ``perturbable``); the controllers keep the nominal ones.
Non-parametric: sensor noise, force/torque events, a constant force, and the switching contact
radius. Each case switches them on or off.

Random streams: only the two sensors draw (components ``pose_sensor`` and ``target_sensor``),
from :func:`~wheelsim.sim.engine.run_generators`; every controller variant gives its blocks the
same names, so the three controllers of a comparison see the same noise, and run i of a batch
equals run i alone, bitwise.

The loop is a ``closed_loop`` composition (:func:`~wheelsim.experiments.seed000_closed_loop.tracking_composition`;
the run folder keeps each case's as ``loop_<case>.yaml``, runnable on its own). Every block of it
is a kernel block, so :func:`simulate_tracking` runs it as one generated numba loop
(:mod:`wheelsim.sim.compiler`), bitwise equal to the Python engine path (tested).
:func:`tracking_costs` runs B robots with B gain sets (every gain may be per run,
:func:`settings_from_table` builds them from a population) in ONE batch and returns per-run costs.

Metrics (Table 1), the tables and the figures are in :mod:`wheelsim.experiments.seed000_metrics`;
the definitions in docs/seed000_experiments.md. The YAML schema (:class:`Config` and its sections)
is in :mod:`wheelsim.experiments.seed000_schema`; the ``robot: {type: omni3}`` component is
registered in :mod:`wheelsim.scenario.components`.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from ..errors import ConfigError
from ..models.omni3_params import Omni3Params
from ..scenario import shipped_configs_dirs
from ..scenario.components import Omni3RobotConfig
from ..scenario.registry import did_you_mean, registry
from ..scenario.runner import perturbed_components
from ..scenario.schema import step_problems
from ..sensors.pose import POSE_CHANNELS
from .seed000_closed_loop import (
    ControllerSettings,
    TrackingSetup,
    lqr_from_weights,
    nominal_input_gain,
    simulate_tracking,
    tracking_composition,
    tracking_plant,
)
from .seed000_metrics import (
    METRIC_UNITS,
    case_figures,
    comparison_figure,
    comparison_table,
    literature_table,
    tracking_metrics,
)
from .seed000_schema import CaseSection, Config, ControllerSection

__all__ = [
    "load_gains_file",
    "write_gains_file",
    "case_inputs",
    "case_robot_setup",
    "controller_settings",
    "tracking_setup",
    "Loop",
]


# ---------------------------------------------------------------------------------------- config -> library
GAINS_KEYS = ("q_p", "q_d", "r", "omega0")


def load_gains_file(path: str | Path) -> dict[str, np.ndarray]:
    """Read a gains YAML: ``{q_p: [x, y, theta], q_d: [...], r: [...], omega0: [...]}`` or, per channel,
    ``{x: {q_p, q_d, r, omega0}, y: {...}, theta: {...}}``. Returns each key as a (3,) array.

    Raises ConfigError (naming the file and key) on a missing file, an unknown key or a bad value.
    """

    path = Path(path)
    if not path.is_file():
        raise ConfigError("gains_file does not exist", file=str(path))
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ConfigError("a gains file holds a mapping", file=str(path))
    if set(data) <= set(POSE_CHANNELS) and data:
        if set(data) != set(POSE_CHANNELS):
            raise ConfigError(f"per-channel gains need all of {', '.join(POSE_CHANNELS)}", file=str(path))
        for ch in POSE_CHANNELS:
            if not isinstance(data[ch], dict) or set(data[ch]) != set(GAINS_KEYS):
                raise ConfigError(f"channel {ch!r} needs exactly {', '.join(GAINS_KEYS)}", file=str(path), key_path=(ch,))
        table = {k: [data[ch][k] for ch in POSE_CHANNELS] for k in GAINS_KEYS}
    else:
        unknown = set(data) - set(GAINS_KEYS)
        missing = set(GAINS_KEYS) - set(data)
        if unknown or missing:
            raise ConfigError(f"a gains file needs exactly {', '.join(GAINS_KEYS)} (unknown: {sorted(unknown)}, missing: {sorted(missing)})",
                              file=str(path))
        table = {k: data[k] for k in GAINS_KEYS}
    out = {}
    for k, v in table.items():
        arr = np.asarray(v, dtype=float) if not isinstance(v, str) else np.array([np.nan])
        if arr.shape != (3,) or not np.all(np.isfinite(arr)) or (k != "q_d" and np.any(arr <= 0)) or np.any(arr < 0):
            raise ConfigError(f"{k} must be three positive numbers (q_d may be 0)", file=str(path), key_path=(k,))
        out[k] = arr
    return out


def write_gains_file(path: str | Path, q_p, q_d, r, omega0, comment: str = "") -> Path:
    """Write {q_p, q_d, r, omega0} (each 3 values: x, y, theta) in the format :func:`load_gains_file` reads."""
    path = Path(path)
    data = {k: [float(v) for v in np.broadcast_to(np.asarray(val, dtype=float), (3,))]
            for k, val in zip(GAINS_KEYS, (q_p, q_d, r, omega0))}
    text = "".join(f"# {line}\n" for line in comment.splitlines()) + yaml.safe_dump(data, sort_keys=False)
    path.write_text(text)
    load_gains_file(path)  # validates what was written
    return path


def _resolve_gains_path(name: str, config_file: str | None) -> Path:
    """A relative ``gains_file`` is looked for beside the config, then in the shipped configs folder.

    The second place lets a config built in Python (no file), or a copy elsewhere, use the shipped
    tuned gains; the first one found wins, and a missing file is an error when it is loaded.
    """
    p = Path(name)
    if p.is_absolute():
        return p
    candidates = ([Path(config_file).resolve().parent / p] if config_file is not None else []) + [
        d / p for d in shipped_configs_dirs()
    ]
    return next((c for c in candidates if c.exists()), candidates[0])


def controller_settings(spec: ControllerSection, cfg: Config, config_file: str | None = None, label: str = "",
                        store: dict | None = None) -> ControllerSettings:
    """:class:`ControllerSettings` of one ``controllers:`` entry (LQR via python-control)."""
    if spec.tuned is not None:  # gains of a fronts store (seed000_fronts)
        from .seed000_fronts import tuned_settings

        return tuned_settings(spec, cfg, config_file, label, store)
    if spec.gains_file is not None:
        gains = load_gains_file(_resolve_gains_path(spec.gains_file, config_file))
        q_p, q_d, r = gains["q_p"], gains["q_d"], gains["r"]
    else:
        q_p, q_d, r = spec.lqr.weights()
    kp, kd = lqr_from_weights(q_p, q_d, r)
    if spec.kind == "observer":
        obs = spec.observer
        if spec.gains_file is not None:
            bandwidth = gains["omega0"]
        elif obs.bandwidth is not None:
            bandwidth = np.asarray(obs.bandwidth, float)
        else:
            bandwidth = obs.bandwidth_factor * np.sqrt(kp)
        return ControllerSettings("observer", kp, kd, order=obs.order, bandwidth=bandwidth, observer_input=obs.input, label=label)
    k = spec.kalman
    ps = cfg.pose_sensor
    std = k.measurement_std if k.measurement_std is not None else (ps.position_std, ps.position_std, ps.heading_std)
    return ControllerSettings("lkf", kp, kd, acceleration_noise=np.asarray(k.acceleration_noise, float),
                              measurement_std=np.asarray(std, float), noise_model=k.noise_model, label=label)


def tracking_setup(cfg: Config, case: CaseSection, nominal: Omni3Params, initial_pose) -> TrackingSetup:
    """The :class:`TrackingSetup` of one case."""
    noise = case.sensor_noise
    dist, events = cfg.disturbance.build() if case.disturbance else (None, ())
    heading = float(initial_pose[2]) if cfg.heading_reference is None else float(cfg.heading_reference)
    return TrackingSetup(
        target=cfg.target.build(), nominal=nominal, dt=cfg.sim.dt, duration=case.duration or cfg.sim.duration,
        record_period=cfg.sim.record_period or cfg.sim.dt, control_period=cfg.control_period,
        pose_period=cfg.pose_sensor.period,
        pose_position_std=cfg.pose_sensor.position_std if noise else 0.0,
        pose_heading_std=cfg.pose_sensor.heading_std if noise else 0.0,
        target_period=cfg.target_sensor.period,
        target_std=cfg.target_sensor.position_std if noise else 0.0,
        target_filter_std=cfg.target_sensor.position_std,
        target_acceleration_noise=cfg.target_filter.acceleration_noise,
        target_noise_model=cfg.target_filter.noise_model,
        target_initial_velocity_std=cfg.target_filter.initial_velocity_std,
        reference_mode=case.reference, heading_reference=heading, initial_pose=tuple(initial_pose),
        disturbance=dist, events=events, divergence_bound=cfg.sim.divergence_bound,
    )


def case_robot_setup(scenario, case: str, run_indices: Sequence[int] | None = None):
    """(robot, setup) of one case of a loaded scenario: :func:`case_inputs` without the controller."""
    cfg: Config = scenario.config
    c = cfg.cases[case]
    nominal_cfg = scenario.components[("robot",)]
    nominal = nominal_cfg.params()
    n_runs = cfg.monte_carlo.runs if cfg.monte_carlo is not None else 1
    runs = list(range(n_runs)) if run_indices is None else [int(r) for r in run_indices]
    robot = perturbed_components(scenario, runs)[("robot",)].params() if c.parametric_uncertainty else nominal
    if c.contact_switching is not None:
        robot = dataclasses.replace(robot, contact_switching=c.contact_switching)
    return robot, tracking_setup(cfg, c, nominal, nominal_cfg.initial_pose)


def case_inputs(scenario, case: str, run_indices: Sequence[int] | None = None):
    """(robot, setup, settings) of one case of a loaded scenario, for :func:`simulate` (e.g. a tuner).

    ``robot`` carries the Monte Carlo perturbation of ``run_indices`` when the case has parametric
    uncertainty (the same draws the scenario run uses), else the nominal robot.
    """
    cfg: Config = scenario.config
    c = cfg.cases[case]
    robot, setup = case_robot_setup(scenario, case, run_indices)
    settings = controller_settings(cfg.controllers[c.controller], cfg, scenario.file, c.controller)
    return robot, setup, settings


#: Bus signals the loop does not keep in its results (simulate_tracking has them): the observer's full
#: extended state (its first three components are kept as eso_error, eso_error_rate, eso_disturbance),
#: the unsaturated command, the LKF's position std and the target's velocity.
_DROPPED_SIGNALS = ("eso_state", "voltage_command", "lkf_position_std", "target_velocity")


def _fronts_store(outcome) -> dict | None:
    """The fronts store a run used (kept in its first case's meta by :meth:`Loop.run`), or None without ``fronts:``."""
    return next(iter(outcome.results.values())).meta.get("fronts_store")


# ---------------------------------------------------------------------------------------- loop
@registry("loop").register("seed000_target_tracking", Config)
class Loop:
    """Target tracking by the seed 000 omni robot: every case one batch (Figs. 1-6, Tables 1-2)."""

    perturbable: tuple[str, ...] = ("robot",)

    def __init__(self) -> None:

        self.metric_units = {**METRIC_UNITS, "tracking_rmse_ratio": "1", "reference_rmse_ratio": "1",
                             "tracking_max_error_ratio": "1", "mse_ratio": "1", "rmse_at_equal_power": "mm",
                             "power_at_equal_rmse": "W", "rmse_ratio_at_equal_power": "1", "power_ratio_at_equal_rmse": "1"}

    def component_specs(self, cfg: Config) -> dict:
        return {("robot",): ("robot", cfg.robot)}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems: list[tuple[tuple, str]] = []
        if cfg.robot.type != "omni3":
            problems.append((("robot", "type"), f"this loop simulates the omni3 robot, not {cfg.robot.type!r}"))
            return problems
        dt = cfg.sim.dt
        problems += step_problems(dt, periods=[(("control_period",), cfg.control_period),
                                               (("pose_sensor", "period"), cfg.pose_sensor.period),
                                               (("target_sensor", "period"), cfg.target_sensor.period)])
        if not problems:
            for path, value in ((("target_sensor", "period"), cfg.target_sensor.period), (("pose_sensor", "period"), cfg.pose_sensor.period)):
                if abs(round(value / cfg.control_period) * cfg.control_period - value) > 1e-9 * value or value < cfg.control_period:
                    problems.append((path, f"must be a whole multiple of control_period = {cfg.control_period} s"))
        problems += step_problems(dt, durations=[
            (("cases", name, "duration"), case.duration) if case.duration is not None else (("sim", "duration"), cfg.sim.duration)
            for name, case in cfg.cases.items()])
        for name, case in cfg.cases.items():
            if case.controller not in cfg.controllers:
                hint = did_you_mean(case.controller, cfg.controllers)
                message = f"no controller {case.controller!r}{hint}; controllers: {', '.join(cfg.controllers)}"
                problems.append((("cases", name, "controller"), message))
        for i, case in enumerate(cfg.figures.cases or []):
            if case not in cfg.cases:
                problems.append((("figures", "cases", i), f"no case {case!r}{did_you_mean(case, cfg.cases)}; cases: {', '.join(cfg.cases)}"))
        if cfg.fronts is not None:
            from .seed000_fronts import fronts_problems

            problems += fronts_problems(cfg)
        for i, ratio in enumerate(cfg.ratios):
            for key in ("numerator", "denominator"):
                if getattr(ratio, key) not in cfg.cases:
                    problems.append((("ratios", i, key), f"no case {getattr(ratio, key)!r}; cases: {', '.join(cfg.cases)}"))
            if ratio.metric not in ("tracking_rmse", "reference_rmse", "tracking_max_error", "mse"):
                problems.append((("ratios", i, "metric"), "ratio metric must be tracking_rmse, reference_rmse, tracking_max_error or mse"))
        return problems

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        """Every case as one batch; the perturbed robot is shared by all cases with parametric uncertainty."""

        cfg: Config = scenario.config
        nominal_cfg: Omni3RobotConfig = scenario.components[("robot",)]
        nominal = nominal_cfg.params()
        perturbed = comps[("robot",)].params()
        results, metrics = {}, {}
        store = None
        if cfg.fronts is not None:  # every method tuned alike (or loaded), before the cases that use the gains
            from .seed000_fronts import tune_or_load

            store = tune_or_load(scenario)
        settings_cache: dict[str, ControllerSettings] = {}
        for name, case in cfg.cases.items():
            if case.controller not in settings_cache:
                settings_cache[case.controller] = controller_settings(cfg.controllers[case.controller], cfg, scenario.file,
                                                                      case.controller, store)
            settings = settings_cache[case.controller]
            robot = perturbed if case.parametric_uncertainty else nominal
            if case.contact_switching is not None:
                robot = dataclasses.replace(robot, contact_switching=case.contact_switching)
            setup = tracking_setup(cfg, case, nominal, nominal_cfg.initial_pose)
            result = simulate_tracking(robot, settings, setup, run_indices, seed)
            result.meta.update(case=name, controller_name=case.controller, kp=np.asarray(settings.kp).tolist(),
                               kd=np.asarray(settings.kd).tolist(),
                               bandwidth=None if settings.bandwidth is None else np.asarray(settings.bandwidth).tolist(),
                               events=[dataclasses.asdict(e) for e in setup.events])
            plant = tracking_plant(tracking_composition(setup, settings, robot), robot)
            gain = nominal_input_gain(nominal, setup.heading_reference)
            values = tracking_metrics(result, plant, robot, nominal, gain, accuracy_threshold=cfg.metrics.accuracy_threshold,
                                      force_threshold=cfg.detection.force_threshold, torque_threshold=cfg.detection.torque_threshold,
                                      detection_margin=cfg.detection.margin, detection_window=cfg.detection.window)
            for bulky in _DROPPED_SIGNALS:  # redundant for the figures and metrics; keeps the run folder small
                result.signals.pop(bulky, None)
                result.units.pop(bulky, None)
                result.labels.pop(bulky, None)
            results[name] = result
            for metric, v in values.items():
                metrics[f"{name}.{metric}"] = v
        for ratio in cfg.ratios:
            key = f"{ratio.numerator}_over_{ratio.denominator}.{ratio.metric}_ratio"
            metrics[key] = metrics[f"{ratio.numerator}.{ratio.metric}"] / metrics[f"{ratio.denominator}.{ratio.metric}"]
        if store is not None:
            from .seed000_fronts import fronts_metrics

            metrics.update(fronts_metrics(scenario, store, run_indices, seed, metrics))  # tuned cases: not run twice
            next(iter(results.values())).meta["fronts_store"] = store
        return results, metrics

    def artifacts(self, outcome, folder: Path) -> list[Path]:
        """``loop_<case>.yaml``: each case's loop as a runnable ``closed_loop`` file (on the nominal robot)."""
        scenario = outcome.scenario
        cfg: Config = scenario.config
        nominal_cfg = scenario.components[("robot",)]
        nominal = nominal_cfg.params()
        files = []
        store = _fronts_store(outcome)
        for name, case in cfg.cases.items():
            settings = controller_settings(cfg.controllers[case.controller], cfg, scenario.file, case.controller, store)
            robot = nominal if case.contact_switching is None else dataclasses.replace(nominal, contact_switching=case.contact_switching)
            setup = tracking_setup(cfg, case, nominal, nominal_cfg.initial_pose)
            note = (f"The loop of case {name} of {cfg.name} (controller {case.controller}), as a closed_loop "
                    "composition, on the NOMINAL robot (with parametric uncertainty the runs perturb it). The "
                    "metrics, tables and figures are the experiment's (experiments/seed000_metrics.py).")
            composition = tracking_composition(setup, settings, robot, name=f"{cfg.name}.{name}")
            files.append(composition.write(folder / f"loop_{name}.yaml", note, seed=outcome.seed))
        if store is not None:  # the gains this run used, tuned or loaded (the tracked store is written only on request)
            from .seed000_fronts import write_run_store

            files.append(write_run_store(store, folder))
        return files

    # ------------------------------------------------------------------ report
    def tables(self, outcome) -> list[str]:

        store = _fronts_store(outcome)
        if store is None:
            return [comparison_table(outcome), literature_table(outcome)]
        from .seed000_fronts_report import fronts_report

        return [comparison_table(outcome), fronts_report(outcome, store), literature_table(outcome)]

    def figures(self, outcome, folder: Path) -> list[Path]:

        files = []
        wanted = outcome.scenario.config.figures.cases
        for case, result in outcome.results.items():
            if wanted is None or case in wanted:
                files += case_figures(result, case, folder)
        if len(outcome.results) > 1:
            files.append(comparison_figure(outcome, folder))
        if outcome.scenario.config.fronts is not None:
            from .seed000_fronts_report import evaluation_from_metrics, front_figure

            f = outcome.scenario.config.fronts
            files.append(front_figure(f, evaluation_from_metrics(f, outcome.metrics), folder))
        return files
