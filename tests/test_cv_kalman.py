"""Batched constant-velocity Kalman filter: equal to filterpy step by step, per-run parameters,
missing measurements, the engine block's schedule, and the statistics it claims."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise, Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from wheelsim.estimation.cv_kalman import (
    ConstantVelocityKalman,
    ConstantVelocityKalmanBlock,
    cv_process_noise,
)
from wheelsim.sim import SignalSpec, Simulator


def filterpy_cv(T, sigma_a, sigma_z, model, x0, v0, pv0, vv0):
    """filterpy's KalmanFilter set up as the constant-velocity model of one axis."""
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F = np.array([[1.0, T], [0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0]])
    if model == "continuous":
        kf.Q = Q_continuous_white_noise(dim=2, dt=T, spectral_density=sigma_a**2)
    else:
        kf.Q = Q_discrete_white_noise(dim=2, dt=T, var=sigma_a**2)
    kf.R = np.array([[sigma_z**2]])
    kf.x = np.array([[x0], [v0]])
    kf.P = np.diag([pv0, vv0])
    return kf


@pytest.mark.parametrize("model", ["continuous", "discrete"])
def test_equals_filterpy_step_by_step_with_per_run_parameters(model):
    rng = np.random.default_rng(3)
    B, A, T, n = 5, 3, 0.02, 200
    sigma_a = rng.uniform(0.1, 3.0, (B, A))
    sigma_z = rng.uniform(0.005, 0.2, (B, A))
    x0 = rng.normal(size=(B, A))
    v0 = rng.normal(size=(B, A))
    pv0 = rng.uniform(0.1, 2.0, (B, A))
    vv0 = rng.uniform(0.1, 2.0, (B, A))
    ours = ConstantVelocityKalman(T, sigma_a, sigma_z, A, model, x0, v0, pv0, vv0)
    ours.reset(B)
    refs = [[filterpy_cv(T, sigma_a[b, a], sigma_z[b, a], model, x0[b, a], v0[b, a], pv0[b, a], vv0[b, a]) for a in range(A)] for b in range(B)]
    truth = np.cumsum(rng.normal(size=(n, B, A)), axis=0) * 0.05
    z = truth + sigma_z * rng.normal(size=(n, B, A))
    z[17, 2, 1] = np.nan  # a missing sample: prediction only
    worst = 0.0
    for k in range(n):
        ours.predict()
        ours.update(z[k])
        for b in range(B):
            for a in range(A):
                kf = refs[b][a]
                kf.predict()
                kf.update(None if np.isnan(z[k, b, a]) else z[k, b, a])
                P = ours.covariance[b, a]
                np.testing.assert_allclose(ours.state[b, a], kf.x[:, 0], rtol=1e-12, atol=1e-13)
                np.testing.assert_allclose([P[0], P[1], P[1], P[2]], kf.P.ravel(), rtol=1e-12, atol=1e-15)
                worst = max(worst, float(np.max(np.abs(ours.state[b, a] - kf.x[:, 0]))))
    assert worst < 1e-12


def test_process_noise_matches_filterpy_and_adds_up_along_the_model():
    T = 0.001
    np.testing.assert_allclose(cv_process_noise(T, 2.0, "discrete")[[0, 1, 1, 2]].reshape(2, 2), Q_discrete_white_noise(2, T, 4.0), rtol=1e-14)
    np.testing.assert_allclose(cv_process_noise(T, 2.0, "continuous")[[0, 1, 1, 2]].reshape(2, 2), Q_continuous_white_noise(2, T, 4.0), rtol=1e-14)
    # continuous model: 20 predictions of 1 ms give the covariance of one prediction of 20 ms
    fine = ConstantVelocityKalman(T, 1.5, 0.01, 1)
    coarse = ConstantVelocityKalman(20 * T, 1.5, 0.01, 1)
    fine.reset(1)
    coarse.reset(1)
    for _ in range(20):
        fine.predict()
    coarse.predict()
    np.testing.assert_allclose(fine.covariance, coarse.covariance, rtol=1e-12)
    with pytest.raises(ValueError, match="noise_model"):
        cv_process_noise(T, 1.0, "white")


def test_batch_rows_equal_single_runs_bitwise():
    rng = np.random.default_rng(0)
    B, A = 6, 2
    sa = rng.uniform(0.5, 2, B)  # per run (B,)
    kf = ConstantVelocityKalman(0.01, sa, 0.02, A)
    kf.reset(B)
    z = rng.normal(size=(50, B, A))
    for k in range(50):
        kf.predict()
        kf.update(z[k])
    for b in (0, 4):
        one = ConstantVelocityKalman(0.01, sa[b : b + 1], 0.02, A)
        one.reset(1)
        for k in range(50):
            one.predict()
            one.update(z[k, b : b + 1])
        assert np.array_equal(one.state[0], kf.state[b])
        assert np.array_equal(one.covariance[0], kf.covariance[b])


def test_error_statistics_match_the_covariance_on_the_model():
    """Truth drawn from the filter's own model (white acceleration, Q exact): the filter is unbiased
    and the spread of its error over 400 runs is its P11 (a consistency check of Q and the update)."""
    rng = np.random.default_rng(11)
    B, T, n, sa, sz = 400, 0.02, 300, 0.5, 0.01
    kf = ConstantVelocityKalman(T, sa, sz, 1, initial_position_var=1e-6, initial_velocity_var=1e-6)
    kf.reset(B)
    q = cv_process_noise(T, sa)
    chol = np.linalg.cholesky(np.array([[q[0], q[1]], [q[1], q[2]]]))
    F = np.array([[1.0, T], [0.0, 1.0]])
    s = np.zeros((B, 2))
    for _ in range(n):
        s = s @ F.T + rng.standard_normal((B, 2)) @ chol.T
        kf.predict()
        kf.update((s[:, 0] + sz * rng.standard_normal(B))[:, None])
    err = kf.position[:, 0] - s[:, 0]
    p11 = kf.covariance[0, 0, 0]
    assert abs(np.mean(err)) < 4 * np.sqrt(p11 / B)
    assert np.var(err) == pytest.approx(p11, rel=0.2)  # 400 samples: the variance is known to ~7 %
    verr = kf.velocity[:, 0] - s[:, 1]
    assert np.var(verr) == pytest.approx(kf.covariance[0, 0, 2], rel=0.2)


def test_steady_state_gain_is_a_fixed_point():
    kf = ConstantVelocityKalman(0.02, 1.0, 0.01, 1)
    kf.reset(1)
    K = kf.steady_state_gain()
    # alpha-beta filter relation for the steady state of this model: 0 < K1 < 1, K2 > 0
    assert 0 < K[0, 0, 0] < 1 and K[0, 0, 1] > 0
    for _ in range(3000):
        kf.predict()
        kf.update(np.zeros((1, 1)))
    np.testing.assert_allclose(kf.gain, K, rtol=1e-10)


class _Sampled:
    """Writes [c * t] every period (a sensor at its own rate)."""

    inputs: tuple[str, ...] = ()

    def __init__(self, period, slope):
        self.name, self.period, self.latency = "sampled", period, 0.0
        self.slope = np.asarray(slope, float)
        self.outputs = {"z": SignalSpec((len(self.slope),), "m")}

    def reset(self, batch, rngs=None):
        return {"z": np.zeros((batch, len(self.slope)))}

    def update(self, t, state, bus):
        return {"z": np.broadcast_to(self.slope * t, (state.shape[0], len(self.slope))).copy()}


class _Still:
    name, state_names, state_units, input_signal, input_size = "still", ("x",), ("m",), "u", 1

    def __init__(self):
        from wheelsim.models.motor import motor_deriv

        self.deriv = motor_deriv

    def parameter_matrix(self, batch):
        return np.tile([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0], (batch, 1))

    def initial_state(self, batch):
        return np.zeros((batch, 2))


def test_block_predicts_every_tick_and_corrects_on_the_measurement_schedule():
    """Sensor at 50 Hz, filter at 1 kHz: the block equals the object driven by hand."""

    class _Plant(_Still):
        state_names, state_units = ("speed", "angle"), ("rad/s", "rad")

    class _Zero:
        inputs: tuple[str, ...] = ()
        name, period, latency = "zero", 0.001, 0.0
        outputs = {"u": SignalSpec((1,), "V")}

        def reset(self, batch, rngs=None):
            return {"u": np.zeros((batch, 1))}

        def update(self, t, state, bus):
            return {"u": np.zeros((state.shape[0], 1))}

    slope = [0.2, -0.1]
    block = ConstantVelocityKalmanBlock("z", 0.001, 0.5, 0.01, axes=("x", "y"), measurement_period=0.02, output="kf", name="kf")
    sim = Simulator(_Plant(), [_Zero(), _Sampled(0.02, slope), block], dt=0.001, duration=0.2)
    res = sim.run(batch=2)
    ref = ConstantVelocityKalman(0.001, 0.5, 0.01, 2, initial_velocity_var=1.0)
    ref.reset(2)
    expected = []
    for k in range(201):
        z_held = np.asarray(slope) * ((20 * (k // 20)) * 0.001)  # the sensor's value, held since its last tick
        if k == 0:
            ref.initialize(np.broadcast_to(z_held, (2, 2)), position_var=0.01**2)
        else:
            ref.predict()
            if k % 20 == 0:
                ref.update(np.broadcast_to(z_held, (2, 2)))
        expected.append(ref.position.copy())
    np.testing.assert_array_equal(res["kf_position"], np.stack(expected, axis=1))
    assert res["kf_velocity"][0, -1, 0] == pytest.approx(0.2, rel=0.05)
    with pytest.raises(ValueError, match="whole multiple"):
        ConstantVelocityKalmanBlock("z", 0.001, 0.5, 0.01, measurement_period=0.0205)


def test_rejects_bad_parameters():
    with pytest.raises(ValueError, match="measurement_std"):
        ConstantVelocityKalman(0.01, 1.0, 0.0)
    with pytest.raises(ValueError, match="acceleration_noise"):
        ConstantVelocityKalman(0.01, -1.0, 1.0)
    kf = ConstantVelocityKalman(0.01, 1.0, 1.0, 3)
    with pytest.raises(ValueError, match="shape"):
        ConstantVelocityKalman(0.01, np.ones(5), 1.0, 3).reset(4)  # 5 values: neither A = 3 nor B = 4
    with pytest.raises(RuntimeError, match="reset"):
        kf.predict()
