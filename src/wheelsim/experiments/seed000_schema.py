"""YAML schema of loop ``seed000_target_tracking``: the sections of its scenario file.

Each section is a strict pydantic model (an unknown key is an error); :class:`Config` is the whole
file. The ``robot:`` section is a registered component (``type: omni3``,
:class:`~wheelsim.scenario.components.Omni3RobotConfig`). The loop, and the functions that turn
these sections into library objects, are in :mod:`wheelsim.experiments.seed000_target_tracking`.

See Also
--------
configs/seed000_target_tracking.yaml, configs/seed000_comparison.yaml : the shipped scenarios.
"""
from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..scenario.blocks_seed000 import DisturbanceSection, TargetSection
from ..scenario.component_spec import ComponentSpec
from ..scenario.schema import CommonConfig, Strict
from .seed000_closed_loop import bryson_weights

__all__ = [
    "Vec2",
    "Vec3",
    "PoseSensorSection",
    "TargetSensorSection",
    "TargetFilterSection",
    "LQRSection",
    "ObserverSection",
    "KalmanSection",
    "TunedGainsSection",
    "ControllerSection",
    "FrontMethodSection",
    "FrontBoundsSection",
    "FrontsSection",
    "CaseSection",
    "DetectionSection",
    "MetricsSection",
    "FiguresSection",
    "RatioSection",
    "Config",
]

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class PoseSensorSection(Strict):
    """``pose_sensor:``: noisy pose measurement."""

    period: float = Field(0.001, gt=0, description="[s]")
    position_std: float = Field(5e-4, ge=0, description="sigma_p on X and Y [m]")
    heading_std: float = Field(1e-3, ge=0, description="sigma_theta [rad]")


class TargetSensorSection(Strict):
    """``target_sensor:``: noisy target position measurement."""

    period: float = Field(0.02, gt=0, description="[s]; 50 Hz")
    position_std: float = Field(0.002, gt=0, description="sigma_T [m]")


class TargetFilterSection(Strict):
    """``target_filter:``: the constant-velocity Kalman filter that makes the reference."""

    acceleration_noise: float = Field(0.1, gt=0, description="sigma_a (continuous: q = sigma_a^2 [m^2/s^3])")
    noise_model: Literal["continuous", "discrete"] = "continuous"
    initial_velocity_std: float = Field(1.0, gt=0, description="prior std of the target velocity [m/s]")


class LQRSection(Strict):
    """``lqr:``: the weights of the per-channel double-integrator LQR (seed 000 eqs. 23-24)."""

    method: Literal["weights", "bryson"] = "weights"
    q_p: Vec3 | None = Field(None, description="position weights (x, y, theta)")
    q_d: Vec3 | None = Field(None, description="velocity weights")
    r: Vec3 | None = Field(None, description="input (acceleration) weights")
    max_error: Vec3 | None = Field(None, description="Bryson: largest acceptable error [m, m, rad]")
    max_rate: Vec3 | None = Field(None, description="Bryson: largest acceptable error rate [m/s, m/s, rad/s]")
    max_acceleration: Vec3 | None = Field(None, description="Bryson: largest acceptable v = e'' [m/s^2, m/s^2, rad/s^2]")

    @model_validator(mode="after")
    def _check(self):
        direct = (self.q_p, self.q_d, self.r)
        bryson = (self.max_error, self.max_rate, self.max_acceleration)
        if self.method == "weights":
            if any(v is None for v in direct) or any(v is not None for v in bryson):
                raise ValueError("method: weights takes q_p, q_d and r (and no Bryson maxima)")
            if min(self.q_p) <= 0 or min(self.r) <= 0 or min(self.q_d) < 0:
                raise ValueError("need q_p > 0, q_d >= 0, r > 0")
        else:
            if any(v is None for v in bryson) or any(v is not None for v in direct):
                raise ValueError("method: bryson takes max_error, max_rate and max_acceleration (and no weights)")
            if min(min(v) for v in bryson) <= 0:
                raise ValueError("Bryson maxima must be positive")
        return self

    def weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.method == "weights":
            return np.asarray(self.q_p, float), np.asarray(self.q_d, float), np.asarray(self.r, float)
        return bryson_weights(self.max_error, self.max_rate, self.max_acceleration)


class ObserverSection(Strict):
    """``observer:``: the ESO/GPI (seed 000 eqs. 27-31)."""

    order: int = Field(..., ge=1, le=6, description="p: 1 LESO, 2 GPI (proposed)")
    bandwidth: Vec3 | None = Field(None, description="omega_0 per channel [rad/s]")
    bandwidth_factor: float | None = Field(None, gt=0, description="omega_0 = factor * sqrt(K_p) per channel (the 3-5x rule)")
    input: Literal["pose", "error"] = Field("pose", description="what the observer watches: q (default) or e = q - q_d (eq. 28)")

    @model_validator(mode="after")
    def _check(self):
        if self.bandwidth is not None and self.bandwidth_factor is not None:
            raise ValueError("give one of bandwidth and bandwidth_factor, not both")
        if self.bandwidth is not None and min(self.bandwidth) <= 0:
            raise ValueError("observer bandwidths must be positive")
        return self


class KalmanSection(Strict):
    """``kalman:``: the LKF baseline's constant-velocity filter on the measured pose."""

    acceleration_noise: Vec3 | None = Field(None, description="sigma_a per channel (discrete model: std of the acceleration); "
                                             "required unless the controller's gains are ``tuned``")
    noise_model: Literal["continuous", "discrete"] = "discrete"
    measurement_std: Vec3 | None = Field(None, description="sigma_z per channel; null: the pose sensor's stds")


class TunedGainsSection(Strict):
    """``tuned:``: take a controller's gains from a fronts store (seed000_fronts), one method at one power weight."""

    method: str = Field(..., description="a method of the store (a key of fronts.methods)")
    power_weight: float | None = Field(None, ge=0, description="lambda [mm/W] of the point; null: fronts.reference_power_weight")
    store: str | None = Field(None, description="the store YAML, relative to this config's folder; null: this config's "
                                                "fronts (tuned or loaded by this run)")


class ControllerSection(Strict):
    """One controller variant under ``controllers:``."""

    kind: Literal["observer", "lkf"]
    lqr: LQRSection | None = None
    observer: ObserverSection | None = None
    kalman: KalmanSection | None = None
    gains_file: str | None = Field(
        None, description="YAML with q_p, q_d, r, omega0 per channel (e.g. written by the bat tuning), given INSTEAD "
        "of lqr and observer.bandwidth. Relative paths: beside this config, then in the shipped configs folder")
    tuned: TunedGainsSection | None = Field(None, description="gains of a fronts store (LQR weights and omega_0 or sigma_a)")
    note: str = ""

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "observer" and (self.observer is None or self.kalman is not None):
            raise ValueError("kind: observer needs an observer section (and no kalman section)")
        if self.kind == "lkf" and (self.kalman is None or self.observer is not None or self.gains_file is not None):
            raise ValueError("kind: lkf needs a kalman section (and no observer section or gains_file)")
        if self.tuned is not None:
            if self.gains_file is not None or self.lqr is not None:
                raise ValueError("tuned gives the LQR weights: drop lqr and gains_file (nothing is overridden silently)")
            if self.kind == "observer" and (self.observer.bandwidth is not None or self.observer.bandwidth_factor is not None):
                raise ValueError("tuned gives omega0: drop observer.bandwidth / bandwidth_factor")
            if self.kind == "lkf" and self.kalman.acceleration_noise is not None:
                raise ValueError("tuned gives sigma_a: drop kalman.acceleration_noise")
            return self
        if self.kind == "lkf" and self.kalman.acceleration_noise is None:
            raise ValueError("kalman.acceleration_noise is required (or take the gains from a fronts store: tuned)")
        if self.gains_file is not None:
            if self.lqr is not None:
                raise ValueError("gains_file gives the LQR weights: drop lqr (nothing is overridden silently)")
            if self.observer.bandwidth is not None or self.observer.bandwidth_factor is not None:
                raise ValueError("gains_file gives omega0: drop observer.bandwidth / bandwidth_factor")
        else:
            if self.lqr is None:
                raise ValueError("give lqr (weights or Bryson limits) or a gains_file")
            if self.kind == "observer" and self.observer.bandwidth is None and self.observer.bandwidth_factor is None:
                raise ValueError("give observer.bandwidth or observer.bandwidth_factor (or a gains_file)")
        return self


class CaseSection(Strict):
    """One case under ``cases:``: a controller and which uncertainties are on."""

    controller: str = Field(..., description="a key of controllers:")
    parametric_uncertainty: bool = Field(True, description="use the monte_carlo-perturbed robot (else the nominal one)")
    sensor_noise: bool = Field(True, description="noise on the pose and target sensors")
    disturbance: bool = Field(True, description="the disturbance section (constant, sine, events) is applied")
    contact_switching: bool | None = Field(None, description="override the robot's eq. (7) switching (null: the robot's)")
    reference: Literal["filtered", "exact"] = "filtered"
    duration: float | None = Field(None, gt=0, description="overrides sim.duration [s]")


class DetectionSection(Strict):
    """``detection:``: thresholds for detecting the disturbance events from the observer's estimate."""

    force_threshold: float = Field(5.0, gt=0, description="|d^_xy| threshold [N]")
    torque_threshold: float = Field(0.25, gt=0, description="|d^_theta| threshold [N m]")
    margin: float = Field(0.15, ge=0, description="samples this long after an event edge are not scored [s]")
    window: float = Field(0.1, ge=0, description="causal averaging window of the estimate before thresholding [s]; 0: none")


class MetricsSection(Strict):
    """``metrics:``: the accuracy threshold."""

    accuracy_threshold: float = Field(0.005, gt=0, description="|e| at or below this counts as accurate [m]")


class FiguresSection(Strict):
    """``figures:``: which cases get their own xy / error / disturbance figures (the comparison figure is always drawn)."""

    cases: list[str] | None = Field(None, description="case names; null: every case")


class RatioSection(Strict):
    """One per-run ratio metric ``<numerator>_over_<denominator>.<metric>_ratio``."""

    numerator: str
    denominator: str
    metric: str = "tracking_rmse"


class FrontMethodSection(Strict):
    """One method of ``fronts.methods``: what is tuned (six log10 numbers, x/y shared, theta apart)."""

    kind: Literal["observer", "lkf"] = "observer"
    order: int | None = Field(None, ge=1, le=6, description="observer order p (1 LESO, 2 GPI); observer only")
    input: Literal["pose", "error"] = Field("pose", description="what the observer watches (eq. 28: error)")
    noise_model: Literal["continuous", "discrete"] = Field("discrete", description="the LKF's white-acceleration model")
    label: str = ""

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "observer" and self.order is None:
            raise ValueError("an observer method needs its order p")
        if self.kind == "lkf" and (self.order is not None or self.input != "pose"):
            raise ValueError("the lkf method has no order and watches the pose")
        return self


Range = tuple[float, float]


class FrontBoundsSection(Strict):
    """``fronts.bounds``: the search box in natural units (searched in log10; r = 1)."""

    q_p: Range = Field((1.0e3, 1.0e7), description="q_p / r (omega_n = q_p^(1/4): 5.6 - 56 rad/s)")
    q_d: Range = Field((1.0, 1.0e4), description="q_d / r")
    omega0: Range = Field((10.0, 300.0), description="observer bandwidth [rad/s]")
    acceleration_noise: Range = Field((0.1, 1000.0), description="the LKF's sigma_a [m/s^2, rad/s^2]")

    @model_validator(mode="after")
    def _check(self):
        for name in type(self).model_fields:
            lo, hi = getattr(self, name)
            if not 0 < lo < hi:
                raise ValueError(f"{name}: need 0 < low < high")
        return self


class FrontsSection(Strict):
    """``fronts:``: every method tuned alike for several power weights, then evaluated (seed000_fronts)."""

    store: str = Field("tuned/seed000_fronts.yaml", description="tracked store of the tuned gains; relative to this file")
    methods: dict[str, FrontMethodSection] = Field(..., min_length=1)
    reference_method: str = Field(..., description="the method the matched pairs compare the others with")
    power_weights: list[float] = Field(..., min_length=2, description="lambda [mm/W], increasing, >= 0")
    reference_power_weight: float = Field(..., ge=0, description="one of power_weights: the table's reference point")
    case: str = Field(..., description="the case whose uncertainty switches the tuning and the evaluation use")
    optimiser: Literal["bat", "differential_evolution", "cmaes"] = "bat"
    population: int = Field(30, ge=1)
    budget: int = Field(1830, ge=1, description="objective evaluations per tuning (bat: population x (iterations + 1))")
    seed: int = Field(0, ge=0, description="the optimiser's seed, the same for every method and lambda")
    options: dict[str, Any] = Field(default_factory=dict, description="optimiser settings (minimise's options)")
    tuning_overrides: list[str] = Field(default_factory=lambda: ["sim.duration=10", "monte_carlo.seed=1000", "seed=1000"],
                                        description="--set overrides that make the tuning scenario (horizon, robots, noise)")
    robots_per_candidate: int = Field(1, ge=1, description="1: the nominal robot; S > 1: Monte Carlo runs 0..S-1 of the tuning scenario")
    kappa: float = Field(1.0, ge=0, description="cost = mean + kappa * std over the robots (S > 1)")
    bounds: FrontBoundsSection = Field(default_factory=FrontBoundsSection)

    @model_validator(mode="after")
    def _check(self):
        w = self.power_weights
        if min(w) < 0 or any(b <= a for a, b in zip(w, w[1:])):
            raise ValueError("power_weights must be >= 0 and strictly increasing")
        if self.reference_power_weight not in w:
            raise ValueError("reference_power_weight must be one of power_weights")
        if self.reference_method not in self.methods:
            raise ValueError(f"reference_method must be one of {', '.join(self.methods)}")
        return self


class Config(CommonConfig):
    """Schema of a ``loop: seed000_target_tracking`` scenario."""

    robot: ComponentSpec = Field(default_factory=lambda: ComponentSpec(type="omni3"))
    heading_reference: float | None = Field(None, description="theta_d [rad]; null: the start heading")
    control_period: float = Field(0.001, gt=0, description="observer, controller and target-filter period [s]")
    target: TargetSection = Field(default_factory=TargetSection)
    pose_sensor: PoseSensorSection = Field(default_factory=PoseSensorSection)
    target_sensor: TargetSensorSection = Field(default_factory=TargetSensorSection)
    target_filter: TargetFilterSection = Field(default_factory=TargetFilterSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    controllers: dict[str, ControllerSection] = Field(..., min_length=1)
    cases: dict[str, CaseSection] = Field(..., min_length=1)
    detection: DetectionSection = Field(default_factory=DetectionSection)
    metrics: MetricsSection = Field(default_factory=MetricsSection)
    ratios: list[RatioSection] = Field(default_factory=list)
    figures: FiguresSection = Field(default_factory=FiguresSection)
    fronts: FrontsSection | None = Field(None, description="tune or load every method alike per power weight; fronts and matched pairs")
