"""Seed 004 sec. 3.1: the issue's claims of ``loop: seed004_velocity_control`` and their check on many
random command sequences at once (the loop itself: :mod:`wheelsim.experiments.seed004_velocity_control`).

Each random SSL-like sequence (one seed of ``profiles.random_sequences``) is pooled with the same
ramp-and-turn; both structures run every sequence at every robot corner in ONE batch (sequences x
corners runs), the sequence per run chosen by
:class:`~wheelsim.experiments.seed004_velocity_loop.SequenceCommands`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..models.ssl4_params import ERFORCE_ROBOT, SSL4Params, global_to_robot
from ..sim import Result, Simulator
from .seed004_velocity_loop import STRUCTURES, FeedbackDesign, LoopSettings, SequenceCommands, build_velocity_loop, rate_limited

__all__ = ["claims_of", "pooled_rmse", "tile_robots", "sweep", "robot_velocity", "CORNERS"]

CORNERS = ("nominal", "m-k-", "m-k+", "m+k-", "m+k+")


def robot_velocity(res: Result) -> np.ndarray:
    """(B, T, 3) true robot-frame velocity [v_x, v_y, omega] from the recorded plant state (eqs. 15-16)."""
    x = res["state"]
    return np.einsum("btij,btj->bti", global_to_robot(x[..., 2]), x[..., 3:6])


def pooled_rmse(*errors: np.ndarray) -> np.ndarray:
    """(corners, axes) RMSE over time of the profiles' errors (each (corners, T_i, axes)) pooled: the claims' basis."""
    return np.sqrt(np.mean(np.concatenate(errors, axis=1) ** 2, axis=1))


def claims_of(two, fb) -> dict[str, float]:
    """The issue's claims from pooled RMSE (rmse_command, rmse_rate_limited), each (corners, axes), of both structures.

    rotation / translation reductions on the nominal robot (translation: the worse of x and y, against
    the rate-limited command); the worst corner (the largest RMSE against the command over both
    structures, each axis normalised by its nominal feedback-only RMSE, summed over the axes) and the
    largest 2DOF/FB ratio over the axes there; the largest ratio over every corner and axis.
    """
    badness = ((two[0][1:] + fb[0][1:]) / fb[0][0]).sum(axis=1)
    worst = int(np.argmax(badness))
    return {"rotation_rmse_reduction": float(1 - two[0][0, 2] / fb[0][0, 2]),
            "translation_rmse_reduction": float(min(1 - two[1][0, j] / fb[1][0, j] for j in (0, 1))),
            "worst_corner": float(worst + 1),
            "worst_corner_ratio": float((two[0][1 + worst] / fb[0][1 + worst]).max()),
            "max_corner_ratio": float((two[0][1:] / fb[0][1:]).max())}


def tile_robots(robots: SSL4Params, times: int) -> SSL4Params:
    """The per-run batch ``robots`` (the corners) repeated ``times`` times."""
    mot = robots.motor
    return dataclasses.replace(robots, mass=np.tile(robots.mass, times),
                               motor=dataclasses.replace(mot, torque_constant=np.tile(mot.torque_constant, times),
                                                         back_emf_constant=np.tile(mot.back_emf_constant, times)))



def sweep(cfg, random_sequence, s: LoopSettings, design: FeedbackDesign, robots: SSL4Params, sequences: list[int],
          ramp: dict, seed: int) -> dict[int, tuple[dict, dict]]:
    """Both structures on the random sequences of the seeds ``sequences`` (one batch: sequences x corners).

    ``random_sequence(cfg, q)`` gives sequence q's (times, values); each is pooled with the ramp-and-turn
    errors ``ramp`` ({structure: (errors against the command, against the rate-limited command)}, each
    (corners, T, 3)); the robots ``robots`` are the corners. Returns {q: (:func:`claims_of`, nominal peak
    voltage per structure)}; the IMU noise is the run's (``seed``).
    """
    p = cfg.profiles
    draws = [random_sequence(cfg, q) for q in sequences]
    nc = len(CORNERS)
    which = np.repeat(np.arange(len(sequences)), nc)
    batch = tile_robots(robots, len(sequences))
    pooled, peaks = {}, {q: {} for q in sequences}
    for structure in STRUCTURES:
        plant, blocks = build_velocity_loop(batch, ERFORCE_ROBOT, s, design, structure, *draws[0])
        blocks[0] = SequenceCommands(draws, which, s.command_period)
        sim = Simulator(plant, blocks, dt=cfg.sim.dt, duration=p.duration, record_period=cfg.sim.dt,
                        record=["velocity_command", "voltage"])
        res = sim.run(which.size, seed=seed, run_indices=list(range(which.size)))
        v = robot_velocity(res)
        cmd = res["velocity_command"]
        rl = np.stack([rate_limited(cmd[r], cfg.sim.dt, s.accel_limit) for r in range(which.size)])
        peak = np.abs(res["voltage"]).max(axis=(1, 2))
        rc, rr = ramp[structure]
        for i, q in enumerate(sequences):
            sl = slice(i * nc, (i + 1) * nc)
            pooled[(structure, q)] = (pooled_rmse(rc, v[sl] - cmd[sl]), pooled_rmse(rr, v[sl] - rl[sl]))
            peaks[q][structure] = float(peak[i * nc])
    return {q: (claims_of(pooled[("two_dof", q)], pooled[("feedback_only", q)]), peaks[q]) for q in sequences}

