"""Seed 004 sec. 2: the robot drives the waypoint path with its position controller fed by the tracker.

``loop: seed004_tracking``: the waypoint scenario (:mod:`wheelsim.experiments.seed004_waypoints`)
with the true pose replaced by what the tracker (:mod:`wheelsim.estimation.vision_tracker`) makes
of the simulated vision (:mod:`wheelsim.sensors.vision`: unsynchronised cameras, latency with
jitter, losses, occlusions, out-of-order arrival). Two cases with the same seed (so the same
packets): ``refilter`` (late packets re-filtered from the kept history) and ``drop`` (late packets
thrown away); with ``position.predict: model`` (the controller moves the tracker's last capture on
by its model velocity, not in the paper) a third, ``paper_prediction``: ``refilter`` with the
tracker's own constant-velocity prediction to now fed back instead.

Metrics per case (per run), on the tracking loop's ticks:

- ``valid_fraction``: share of control cycles with an estimate (from the first detection on);
- ``tracker_rmse`` / ``raw_rmse``: position RMSE against the truth of the tracker's estimate
  predicted to "now" and of the latest raw detection to have arrived; ``tracker_to_raw`` their ratio
  (the issue: <= 0.5). The tracker's estimate is ALWAYS its own constant-velocity prediction to now
  (the paper's), in every case: with ``position.predict: model`` the controller feeds back another
  pose (moved on by its model velocity), but these metrics do not use it;
- ``tracker_rmse_visible`` / ``raw_rmse_visible`` / ``tracker_to_raw_visible``: the same outside
  the occlusion windows (inside them the raw detection is stale and the ratio flatters the tracker);
- ``occlusion_error_max``: the tracker's largest position error inside the occlusion windows;
- ``late_fraction``: share of packets that arrived after a packet captured later (reconstructed
  from the recorded outbox);
- the path metrics of :func:`~wheelsim.experiments.seed004_waypoints.path_metrics`.

``drop_to_refilter`` (in the ``refilter`` case): tracker RMSE with late packets dropped over the
RMSE with them re-filtered, each in its own closed loop (so on slightly different paths). The
``replay.*`` metrics isolate the effect: the refilter run's recorded packets replayed through the
stand-alone :class:`~wheelsim.estimation.vision_tracker.VisionTracker` both ways (:func:`replay`):
packets fused in order / re-filtered / dropped, the RMSE of each (``tracker_rmse_visible``: outside
the occlusion windows), and ``replay.drop_to_refilter``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import Field

from ..estimation.vision_tracker import TrackerSettings, VisionPacket, VisionTracker, VisionTrackerBlock
from ..plotting import save
from ..scenario.blocks_seed004 import CameraSpec
from ..scenario.registry import registry
from ..scenario.schema import Strict
from ..sensors.vision import Camera, VisionSimulator
from ..sim import Result, Simulator
from . import seed004_waypoints as waypoints

__all__ = ["Config", "Loop", "TrackerSection", "late_fraction", "replay"]


class VisionSection(Strict):
    """``vision:``: the cameras and the occlusion windows."""

    cameras: list[CameraSpec] = Field(..., min_length=1, max_length=4)
    occlusions: list[tuple[float, float]] = Field(default_factory=list, description="(start, end) [s]")
    capacity: int = Field(16, ge=1, description="outbox size")


class TrackerSection(Strict):
    """``tracker:``: ER-Force's filter settings (REFERENCES.md) and the loop period."""

    period: float = Field(0.008, gt=0, description="tracking + control loop period [s] (paper: 1/120)")
    accel_std: float = Field(4.0, gt=0)
    angular_accel_std: float = Field(10.0, gt=0)
    position_std: float = Field(0.004, gt=0)
    angle_std: float = Field(0.01, gt=0)
    timeout: float = Field(1.0, gt=0)
    history: int = Field(24, ge=1)
    process_noise: str = Field("discrete", pattern="^(discrete|continuous)$",
                               description="Q from sigma: ER-Force's piecewise-constant acceleration (G G^T) or "
                                           "continuous white noise (spectral density sigma^2)")

    def settings(self, late: str) -> TrackerSettings:
        return TrackerSettings(self.accel_std, self.angular_accel_std, self.position_std, self.angle_std, self.timeout,
                               late=late, history=self.history, process_noise=self.process_noise)


class Config(waypoints.Config):
    """Schema of ``loop: seed004_tracking``: the waypoint scenario plus ``vision`` and ``tracker``."""

    vision: VisionSection
    tracker: TrackerSection = Field(default_factory=TrackerSection)


def late_fraction(time: np.ndarray, outbox: np.ndarray, capacity: int) -> float:
    """Share of packets that arrived after a packet captured later, from the recorded outbox (T, K x 9) of one run."""
    rows = outbox.reshape(outbox.shape[0], capacity, 9)
    seen: dict[int, float] = {}
    for r in rows:
        for p in r:
            if p[0] > 0:
                seen[int(p[0])] = float(p[2])
    if not seen:
        return 0.0
    captures = np.array([seen[k] for k in sorted(seen)])
    latest = np.maximum.accumulate(captures)
    return float(np.mean(captures[1:] < latest[:-1])) if captures.size > 1 else 0.0


def replay(time: np.ndarray, outbox: np.ndarray, capacity: int, settings: TrackerSettings) -> tuple[np.ndarray, dict]:
    """Run the stand-alone :class:`~wheelsim.estimation.vision_tracker.VisionTracker` over a recorded outbox.

    Tick by tick as the block does (the packets new at each tick, in capture order, then the estimate
    at the tick): (T, 3) position/heading estimates (nan before the first detection) and the counts
    of packets fused in order, re-filtered and dropped. Run on the same packets with ``late="drop"``
    it measures what the history buys on the same trajectory.
    """
    tracker = VisionTracker(settings)
    rows = outbox.reshape(outbox.shape[0], capacity, 9)
    last = 0.0
    out = np.full((time.size, 3), np.nan)
    counts = {"in_order": 0, "refiltered": 0, "dropped": 0}
    for i, t in enumerate(time):
        new = sorted((p for p in rows[i] if p[0] > last), key=lambda p: p[2])
        for p in new:
            code = tracker.feed(VisionPacket(p[2], p[4], p[5], p[6], int(p[1]), p[7], p[8]))
            counts[code] += 1
        if new:
            last = max(p[0] for p in new)
        tracker.expire(t)
        est = tracker.estimate(t)
        if est is not None:
            out[i] = est[0][:3]
    return out, counts


@registry("loop").register("seed004_tracking", Config)
class Loop(waypoints.Loop):
    """The waypoint path closed through vision and the tracker (module docstring)."""

    metric_units = {**waypoints.Loop.metric_units, "valid_fraction": "", "tracker_rmse": "m", "raw_rmse": "m",
                    "tracker_to_raw": "", "occlusion_error_max": "m", "late_fraction": "", "drop_to_refilter": "",
                    "in_order": "", "refiltered": "", "dropped": "", "tracker_rmse_visible": "m",
                    "raw_rmse_visible": "m", "tracker_to_raw_visible": ""}

    def check(self, cfg: Config, comps: dict) -> list[tuple[tuple, str]]:
        problems = super().check(cfg, comps)
        for i, cam in enumerate(cfg.vision.cameras):
            for key in ("period", "phase"):
                value = getattr(cam, key) / cfg.sim.dt
                if abs(value - round(value)) > 1e-9:
                    problems.append((("vision", "cameras", i, key), f"must be a whole number of sim.dt = {cfg.sim.dt} s"))
        if abs(cfg.tracker.period - cfg.position.period) > 1e-12:
            problems.append((("tracker", "period"), "the tracker and the position controller share one loop: equal periods"))
        return problems

    def build_tracking(self, cfg: Config, late: str, predict: str | None = None):
        """(plant, blocks, plan); ``predict`` overrides ``position.predict``."""
        if predict is not None and predict != cfg.position.predict:
            cfg = cfg.model_copy(update={"position": cfg.position.model_copy(update={"predict": predict})})
        plant, blocks, plan = self.build(cfg, pose="pose_estimate", velocity="velocity_global_estimate",
                                         capture="track_capture")
        cams = [Camera(**c.model_dump()) for c in cfg.vision.cameras]
        vision = VisionSimulator(cams, cfg.sim.dt, cfg.vision.occlusions, cfg.vision.capacity)
        tracker = VisionTrackerBlock(cfg.tracker.settings(late), cfg.tracker.period, cfg.vision.capacity)
        return plant, [vision, tracker, *blocks], plan

    def run(self, scenario, comps, run_indices: list[int], seed: int):
        cfg: Config = scenario.config
        results, metrics = {}, {}
        rmse = {}
        cases = [("refilter", "refilter", None), ("drop", "drop", None)]
        if cfg.position.predict == "model":  # the same loop with the paper's prediction to now, for comparison
            cases.append(("paper_prediction", "refilter", "tracker"))
        for case, late, predict in cases:
            plant, blocks, plan = self.build_tracking(cfg, late, predict)
            sim = Simulator(plant, blocks, dt=cfg.sim.dt, duration=cfg.sim.duration, record_period=cfg.tracker.period,
                            record=["trajectory", "pose_estimate", "track_valid", "raw_detection", "vision_packets",
                                    "velocity_command"])
            res = sim.run(len(run_indices), seed=seed, run_indices=run_indices)
            results[case] = res
            per_run = []
            for b in range(len(run_indices)):
                m = waypoints.path_metrics(res.time, res["state"][b], res["trajectory"][b], plan)
                truth = res["state"][b, :, 0:2]
                valid = res["track_valid"][b, :, 0] > 0.5
                started = np.argmax(valid) if valid.any() else len(valid)
                est_err = np.linalg.norm(res["pose_estimate"][b, :, 0:2] - truth, axis=1)[started:]
                raw_err = np.linalg.norm(res["raw_detection"][b, :, 0:2] - truth, axis=1)[started:]
                t = res.time[started:]
                occl = np.zeros(t.shape, bool)
                for a, e in cfg.vision.occlusions:
                    occl |= (t >= a) & (t < e)
                m.update(valid_fraction=float(valid[started:].mean()),
                         tracker_rmse=float(np.sqrt(np.mean(est_err**2))), raw_rmse=float(np.sqrt(np.mean(raw_err**2))),
                         occlusion_error_max=float(est_err[occl].max()) if occl.any() else 0.0,
                         late_fraction=late_fraction(res.time, res["vision_packets"][b], cfg.vision.capacity))
                m["tracker_to_raw"] = m["tracker_rmse"] / m["raw_rmse"]
                # outside the occlusion windows (where the latest raw detection is not simply stale)
                vis = ~occl
                m.update(tracker_rmse_visible=float(np.sqrt(np.mean(est_err[vis] ** 2))),
                         raw_rmse_visible=float(np.sqrt(np.mean(raw_err[vis] ** 2))))
                m["tracker_to_raw_visible"] = m["tracker_rmse_visible"] / m["raw_rmse_visible"]
                per_run.append(m)
            for k in per_run[0]:
                metrics[f"{case}.{k}"] = np.array([m[k] for m in per_run])
            rmse[case] = metrics[f"{case}.tracker_rmse"]
        metrics["refilter.drop_to_refilter"] = rmse["drop"] / rmse["refilter"]
        # the same packets (the refilter run's), replayed through the stand-alone tracker both ways
        res = results["refilter"]
        for b in range(len(run_indices)):
            truth = res["state"][b, :, 0:2]
            errs = {}
            seen = np.ones(res.time.shape, bool)
            for a, e in cfg.vision.occlusions:
                seen &= ~((res.time >= a) & (res.time < e))
            for late in ("refilter", "drop"):
                est, counts = replay(res.time, res["vision_packets"][b], cfg.vision.capacity, cfg.tracker.settings(late))
                ok = np.isfinite(est[:, 0])
                errs[late] = float(np.sqrt(np.mean(np.sum((est[ok, 0:2] - truth[ok]) ** 2, axis=1))))
                vis = ok & seen
                metrics.setdefault(f"replay.{late}.tracker_rmse_visible", np.zeros(len(run_indices)))[b] = float(
                    np.sqrt(np.mean(np.sum((est[vis, 0:2] - truth[vis]) ** 2, axis=1))))
                for key, value in counts.items():
                    metrics.setdefault(f"replay.{late}.{key}", np.zeros(len(run_indices)))[b] = value
                metrics.setdefault(f"replay.{late}.tracker_rmse", np.zeros(len(run_indices)))[b] = errs[late]
            metrics.setdefault("replay.drop_to_refilter", np.zeros(len(run_indices)))[b] = errs["drop"] / errs["refilter"]
        return results, metrics

    def figures(self, outcome, folder: Path) -> list[Path]:
        cfg: Config = outcome.scenario.config
        res: Result = outcome.results["refilter"]
        import matplotlib.pyplot as plt  # here for speed: validating a config imports this module (issue 12)

        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5))
        ax.plot(res["trajectory"][0, :, 0], res["trajectory"][0, :, 1], color="0.5", lw=1.5, label="planned")
        ax.plot(res["state"][0, :, 0], res["state"][0, :, 1], lw=1.0, label="robot (true)")
        ax.plot(res["raw_detection"][0, :, 0], res["raw_detection"][0, :, 1], ".", ms=2, label="latest raw detection")
        ax.set_aspect("equal")
        ax.legend(fontsize=8)
        ax.set_title("waypoint path closed through vision and the tracker")
        for case, r in outcome.results.items():
            err = np.linalg.norm(r["pose_estimate"][0, :, 0:2] - r["state"][0, :, 0:2], axis=1)
            ax2.plot(r.time, 1e3 * err, lw=0.9, label=f"tracker now-estimate, case {case}")
        raw = np.linalg.norm(res["raw_detection"][0, :, 0:2] - res["state"][0, :, 0:2], axis=1)
        ax2.plot(res.time, 1e3 * raw, lw=0.6, alpha=0.6, label="latest raw detection")
        for a, e in cfg.vision.occlusions:
            ax2.axvspan(a, e, color="0.85")
        ax2.set_ylim(0, max(5.0, 1e3 * np.percentile(raw, 99)))
        ax2.set_xlabel("time [s]")
        ax2.set_ylabel("position error [mm]")
        ax2.legend(fontsize=8)
        return [save(fig, folder / "tracking.png")]
