"""vector_view and matrix_view equal the slice (reshaped) and write through to their base."""

import numpy as np
from numba import njit

from wheelsim.sim.views import matrix_view, vector_view


@njit
def _matrix_copy(a, start, rows, cols):
    return matrix_view(a, start, rows, cols).copy()


@njit
def _vector_copy(a, start, size):
    return vector_view(a, start, size).copy()


@njit
def _write(a):
    v = matrix_view(a, 3, 2, 2)
    v[1, 0] = -1.0
    w = vector_view(a, 1, 2)
    w[1] = -2.0
    return v.sum() + w.sum()


def test_views_are_the_slices():
    a = np.arange(20.0)
    for start, rows, cols in [(0, 4, 5), (3, 2, 3), (7, 1, 13), (19, 1, 1)]:
        v = _matrix_copy(a, start, rows, cols)
        assert v.shape == (rows, cols)
        assert np.array_equal(v, a[start:start + rows * cols].reshape(rows, cols))
        assert np.array_equal(_vector_copy(a, start, rows * cols), a[start:start + rows * cols])


def test_views_write_through():
    a = np.zeros(8)
    assert _write(a) == -3.0
    assert a[5] == -1.0 and a[2] == -2.0 and np.count_nonzero(a) == 2
