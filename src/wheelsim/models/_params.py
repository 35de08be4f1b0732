"""Helpers for frozen parameter dataclasses whose fields may be scalars or per-run (B,) arrays."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from ..errors import ModelError


def as_batch(value: object, batch: int, name: str) -> np.ndarray:
    """Broadcast a scalar or (B,) parameter to shape (batch,), or raise ModelError."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(batch, float(arr))
    if arr.shape != (batch,):
        raise ModelError(f"parameter {name!r} has shape {arr.shape}; expected a scalar or ({batch},)")
    return arr


def batch_size_of(values: Iterable[object]) -> int | None:
    """The batch size implied by the array-valued fields, or None when all are scalars."""
    sizes = {np.asarray(v).shape[0] for v in values if np.ndim(v) == 1}
    if len(sizes) > 1:
        raise ModelError(f"per-run parameters disagree on the batch size: {sorted(sizes)}")
    return sizes.pop() if sizes else None


def require(condition: object, message: str) -> None:
    """Raise ModelError(message) unless ``condition`` holds for every run."""
    if not np.all(condition):
        raise ModelError(message)


def replace(params, **changes):
    """``dataclasses.replace`` that keeps validation (frozen dataclasses re-run __post_init__)."""
    return dataclasses.replace(params, **changes)
