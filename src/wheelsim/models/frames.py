"""Planar rotations and angle wrapping shared by every robot model."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["wrap_angle", "rotation_2d", "wrap_angle_scalar"]


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap an angle [rad] to the half-open interval [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True)
def wrap_angle_scalar(angle: float) -> float:
    """Compiled scalar version of :func:`wrap_angle`."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def rotation_2d(theta: np.ndarray | float) -> np.ndarray:
    """Rotation matrices R(theta) = [[cos, -sin], [sin, cos]], shape ``theta.shape + (2, 2)``."""
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
