"""Performance metrics of tracking runs, each a function of arrays with the batch axis first.

Every function returns one value per run, shape (B,). Definitions (the docs' metric table):

- position error e(t) = |p(t) - p_d(t)|, p the controlled point (h for seed 001), p_d the reference;
- ``rmse_position_error`` = sqrt(mean_t e(t)^2) over the recorded samples [m];
- ``max_position_error`` = max_t e(t) [m];
- ``final_position_error`` = e(T) [m];
- ``final_displacement_error`` = |(p(T) - p(0)) - (p_d(T) - p_d(0))|: the travelled displacement
  against the intended one, as seed 001 Table 3 compares them [m];
- ``control_effort`` = integral of sum_i u_i(t)^2 dt (rectangle rule on the samples) [V^2 s].
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "position_error",
    "rmse_position_error",
    "max_position_error",
    "final_position_error",
    "final_displacement_error",
    "control_effort",
]


def position_error(position: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """e(t) = |p(t) - p_d(t)|, (B, T) from (B, T, 2) and (T, 2) or (B, T, 2)."""
    return np.linalg.norm(position - reference, axis=-1)


def rmse_position_error(position: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(position_error(position, reference) ** 2, axis=-1))


def max_position_error(position: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.max(position_error(position, reference), axis=-1)


def final_position_error(position: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return position_error(position, reference)[..., -1]


def final_displacement_error(position: np.ndarray, reference: np.ndarray) -> np.ndarray:
    reference = np.broadcast_to(reference, position.shape)
    travelled = position[:, -1] - position[:, 0]
    intended = reference[:, -1] - reference[:, 0]
    return np.linalg.norm(travelled - intended, axis=-1)


def control_effort(inputs: np.ndarray, sample_period: float) -> np.ndarray:
    """Integral of the summed squared inputs, (B,) from (B, T, m)."""
    return np.sum(inputs[:, :-1] ** 2, axis=(-1, -2)) * sample_period
