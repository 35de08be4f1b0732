"""Seed 002's robot: the differential drive of seed 001 with seed 002's numbers and torque-commanded wheels."""

from __future__ import annotations

import numpy as np

from wheelsim.models.differential import (
    SEED001_ROBOT,
    SEED002_ROBOT,
    DifferentialDrivePlant,
    diffdrive_rhs,
    seed002_extended_model,
    seed002_velocity_model,
)
from wheelsim.planning.disturbance_profile import DisturbanceProfile
from wheelsim.sensors.bounded_noise import BoundedNoiseSensor


def test_dynamics_are_eqs_27_29_corrected():
    """v' and omega' of the shared rhs equal eq. (27)-(29) with Table 1: a_1 = -2c/(M r^2 + 2 I_w), ..."""
    p = SEED002_ROBOT.vector(1)[0]
    M, r, b, iw, iv = 50.0, 0.125, 0.25, 0.015625, 50.0 * 0.61 / 12.0
    a1, b1 = -2.0 / (M * r**2 + 2 * iw), r / (M * r**2 + 2 * iw)
    a2, b2 = -2.0 * b**2 / (iv * r**2 + 2 * iw * b**2), r * b / (iv * r**2 + 2 * iw * b**2)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = np.concatenate([rng.normal(size=3), rng.normal(size=2), rng.normal(size=2)])
        u = rng.uniform(-5, 5, 2)
        out = np.zeros(7)
        diffdrive_rhs(0.0, x, u, p, out)
        v, w = x[3], x[4]
        assert np.isclose(out[3], a1 * v + b1 * (u[0] + u[1]), rtol=1e-12, atol=1e-12)
        assert np.isclose(out[4], a2 * w + b2 * (u[0] - u[1]), rtol=1e-12, atol=1e-12)
        # eq. (1): the non-holonomic constraints A(q) q' = 0 with q = [x, y, phi, theta_r, theta_l]
        phi = x[2]
        assert np.isclose(-out[0] * np.sin(phi) + out[1] * np.cos(phi), 0.0, atol=1e-12)
        assert np.isclose(out[0] * np.cos(phi) + out[1] * np.sin(phi) + b * out[2], r * out[5])
        assert np.isclose(out[0] * np.cos(phi) + out[1] * np.sin(phi) - b * out[2], r * out[6])
    A1, B1 = seed002_velocity_model()
    assert np.allclose(A1, [[a1, 0], [0, a2]]) and np.allclose(B1, [[b1, b1], [b2, -b2]])
    A, B, C, D = seed002_extended_model()
    assert A[0, 2] == 1.0 and np.all(A[2] == 0) and C.shape == (2, 3) and D.shape == (3, 2)


def test_seed001_robot_is_untouched():
    """The seed 001 robot keeps its parameter row (the model is shared, only numbers differ)."""
    row = SEED001_ROBOT.vector(1)[0]
    assert row[0] == 18.5 and row[4] == 0.63
    assert DifferentialDrivePlant(SEED002_ROBOT).input_size == 2


def test_bounded_noise_stays_inside_and_disturbance_rate_bound():
    s = BoundedNoiseSensor(0.001, [3, 4], [0.01, 0.02])
    s.reset(3, [np.random.default_rng(i) for i in range(3)])
    state = np.zeros((3, 7))
    vals = np.array([s.update(0.0, state, {})["velocity_measured"] for _ in range(2000)])
    assert np.all(np.abs(vals[..., 0]) < 0.01) and np.all(np.abs(vals[..., 1]) < 0.02)
    assert vals[..., 0].std() > 0.005  # uniform on (-b, b): std b/sqrt(3)
    d = DisturbanceProfile(0.001, steps=[(1.0, 0.5, [2.0, -1.0])], sines=[(0.5, 0.0, [0.3, 0.3])])
    t = np.arange(0, 3, 1e-4)
    rate = np.abs(np.diff(d.value(t), axis=0) / 1e-4).max(axis=0)
    assert np.all(rate <= d.rate_bound() * (1 + 1e-6))
    single = DisturbanceProfile(0.001, steps=[(1.0, 0.5, [2.0, -1.0])])  # one smooth step: the bound is its peak slope
    peak = np.abs(np.diff(single.value(t), axis=0) / 1e-4).max(axis=0)
    assert np.allclose(peak, [2.0 * np.pi, np.pi], rtol=1e-3) and np.allclose(single.rate_bound(), [2 * np.pi, np.pi])
