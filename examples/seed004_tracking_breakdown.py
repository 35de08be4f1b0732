"""Where the seed 004 tracking loop's path error comes from: the measurements of docs/seed004_tracking.md.

    python examples/seed004_tracking_breakdown.py [runs]     (default 16 runs per case, seed 4)

Each case is configs/seed004_tracking.yaml with ONE thing changed (or the vision + tracker replaced
by :class:`~wheelsim.sensors.vision.DelayedTruth`: the true pose and velocity, late, predicted at
constant velocity), run in the same closed loop; printed: the path error against the plan (RMSE
and largest distance, the mean over the runs and the worst run), the largest waypoint miss, and the
error of the tracker's (or stand-in's) "now" estimate (position and velocity RMSE against the truth).

"before": the first version (the tracker's Q read as continuous white noise; eq. 18, the k_d term and
the pose fed back all the tracker's); "paper prediction": the shipped config but the pose fed back
is the tracker's own constant-velocity prediction; "now": the shipped config.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from wheelsim.control.exact_linearisation import ExactLinearisationController
from wheelsim.experiments import seed004_tracking, seed004_waypoints
from wheelsim.scenario.runner import load_scenario
from wheelsim.sensors.vision import DelayedTruth
from wheelsim.sim import Simulator

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "seed004_tracking.yaml"


def variant(cfg, **sections):
    """The config with some keys of some sections replaced."""
    doc = cfg.model_dump()
    for section, keys in sections.items():
        doc[section].update(keys)
    return type(cfg).model_validate(doc)


def run_case(cfg, runs: int, stand_in=None, radio_latency: float = 0.0, seed: int = 4) -> dict:
    plant, blocks, plan = seed004_tracking.Loop().build_tracking(cfg, "refilter")
    if stand_in is not None:
        blocks = [stand_in, *blocks[2:]]
    for b in blocks:
        if isinstance(b, ExactLinearisationController):
            b.latency = radio_latency  # the command reaches the robot this much later
    sim = Simulator(plant, blocks, dt=cfg.sim.dt, duration=cfg.sim.duration, record_period=0.008,
                    record=["trajectory", "pose_estimate", "velocity_global_estimate"])
    res = sim.run(runs, seed=seed, run_indices=list(range(runs)))
    m = [seed004_waypoints.path_metrics(res.time, res["state"][b], res["trajectory"][b], plan) for b in range(runs)]
    pos = np.linalg.norm(res["pose_estimate"][:, 5:, :2] - res["state"][:, 5:, :2], axis=2)
    vel = np.linalg.norm(res["velocity_global_estimate"][:, 5:, :2] - res["state"][:, 5:, 3:5], axis=2)
    return {"rmse": np.mean([x["tracking_rmse"] for x in m]), "max": np.mean([x["tracking_max"] for x in m]),
            "worst": max(x["tracking_max"] for x in m), "miss": max(x["waypoint_miss_max"] for x in m),
            "in_order": min(x["waypoints_in_order"] for x in m),
            "fed_pos": float(np.sqrt(np.mean(pos**2))), "fed_vel": float(np.sqrt(np.mean(vel**2)))}


def main(runs: int = 16) -> None:
    shipped = load_scenario(CONFIG).config
    old = variant(shipped, tracker={"process_noise": "continuous"},
                  position={"linearise": "measured", "damp": "measured", "predict": "tracker"})
    cams = shipped.model_dump()["vision"]["cameras"]
    no_loss = [dict(c, drop=0.0) for c in cams]
    clean = [dict(c, drop=0.0, position_std=1e-6, angle_std=1e-6) for c in cams]
    cases = []
    paper = variant(shipped, position={"predict": "tracker"})
    for tag, base in (("before", old), ("paper prediction", paper), ("now", shipped)):
        cases += [
            (f"{tag}: as configured", base, None, 0.0),
            (f"{tag}: no occlusions", variant(base, vision={"occlusions": []}), None, 0.0),
            (f"{tag}: no random losses", variant(base, vision={"cameras": no_loss}), None, 0.0),
            (f"{tag}: no losses, no occlusions", variant(base, vision={"cameras": no_loss, "occlusions": []}), None, 0.0),
            (f"{tag}: noise-free, loss-free vision (latency only)", variant(base, vision={"cameras": clean, "occlusions": []}), None, 0.0),
            (f"{tag}: truth 30 ms late, CV-predicted (ideal tracker)", base, DelayedTruth(base.sim.dt, 0.030), 0.0),
            (f"{tag}: truth, no delay", base, DelayedTruth(base.sim.dt, 0.0), 0.0),
            (f"{tag}: + 10 ms radio latency", base, None, 0.010),
            (f"{tag}: occlusions 0.1 s each", variant(base, vision={"occlusions": [[2.0, 2.1], [4.5, 4.6]]}), None, 0.0),
            (f"{tag}: occlusions 0.2 s each", variant(base, vision={"occlusions": [[2.0, 2.2], [4.5, 4.7]]}), None, 0.0),
            (f"{tag}: position bandwidth 3 rad/s", variant(base, position={"bandwidth": [3.0, 3.0, 3.0]}), None, 0.0),
            (f"{tag}: position bandwidth 8 rad/s", variant(base, position={"bandwidth": [8.0, 8.0, 8.0]}), None, 0.0),
        ]
    cases += [
        ("before + one change: Q discrete (ER-Force's)", variant(old, tracker={"process_noise": "discrete"}), None, 0.0),
        ("before + one change: eq. 18 and k_d on the model velocity", variant(old, position={"linearise": "model", "damp": "model"}), None, 0.0),
        ("before + one change: pose moved on by the model velocity", variant(old, position={"predict": "model"}), None, 0.0),
        ("paper prediction, but k_d on the tracker's velocity", variant(paper, position={"damp": "measured"}), None, 0.0),
    ]
    print(f"| case ({runs} runs, seed 4) | path RMSE [mm] | max [mm] (mean / worst run) | waypoint miss [mm] | "
          "in order | tracker pose RMSE [mm] | tracker velocity RMSE [m/s] |")
    print("|---|---|---|---|---|---|---|")
    for label, cfg, stand_in, lat in cases:
        r = run_case(cfg, runs, stand_in, lat)
        print(f"| {label} | {1e3 * r['rmse']:.1f} | {1e3 * r['max']:.0f} / {1e3 * r['worst']:.0f} | {1e3 * r['miss']:.0f} | "
              f"{'all' if r['in_order'] else 'no'} | {1e3 * r['fed_pos']:.1f} | {r['fed_vel']:.3f} |", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 16)
