"""How an interval observer reads its disturbance and noise bounds: never a silent guess."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.estimation.interval import transformation_observer

A = np.array([[0.3, -0.7], [0.6, -0.5]])  # the Wang, Lim & Shen (2018) check case
C = np.array([[1.0, 0.0]])
B = np.zeros((2, 1))
BOX = [[-1.0, -1.0], [1.0, 1.0]]


def build(D, w_bounds, v_bounds=0.1):
    return transformation_observer(A, B, C, D, w_bounds, v_bounds, BOX, 0.01, time="discrete", poles=[0.5, 0.6])


def test_for_as_many_channels_two_numbers_are_magnitudes_and_a_lo_hi_pair_is_refused():
    """With two channels [a, b] means |w1| <= a, |w2| <= b; [-0.5, 0.5] read that way would be a
    negative magnitude, so it is refused with a pointer to the explicit box instead of taken as |.|."""
    per_channel, box = build(np.eye(2), [0.5, 0.2]), build(np.eye(2), [[-0.5, -0.2], [0.5, 0.2]])
    u, y = np.zeros((1, 1)), np.array([[0.2]])
    np.testing.assert_array_equal(per_channel.step(u, y)[1], box.step(u, y)[1])
    with pytest.raises(ValueError, match=r"needs finite b >= 0; got \[-0.5, 0.5\] \(give \[lo, hi\]"):
        build(np.eye(2), [-0.5, 0.5])


def test_a_negative_magnitude_is_refused_not_made_positive():
    with pytest.raises(ValueError, match=r"v_bounds as a bound b .* needs finite b >= 0; got -0.1"):
        build(np.eye(2), 0.5, v_bounds=-0.1)


def test_explicit_boxes_and_symmetric_bounds_agree():
    """|w| <= 0.5 on both channels, given as one number and as the explicit box, builds the same observer."""
    symmetric, box = build(np.eye(2), 0.5), build(np.eye(2), [[-0.5, -0.5], [0.5, 0.5]])
    u, y = np.zeros((1, 1)), np.array([[0.2]])
    for _ in range(5):
        a, b = symmetric.step(u, y), box.step(u, y)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
