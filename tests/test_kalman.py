"""Scalar Kalman filter against filterpy and the scalar Riccati equation; first-order filter against
its closed-form step response and scipy.signal (seed 001 sec. 2.7)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from filterpy.kalman import KalmanFilter
from hypothesis import given, settings
from hypothesis import strategies as st

from wheelsim.estimation.kalman import (
    FirstOrderFilter,
    FirstOrderFilterBlock,
    ScalarKalmanBlock,
    ScalarKalmanFilter,
    equivalent_time_constant,
    first_order_coefficient,
    first_order_filter,
    innovation_log_likelihood,
    scalar_kalman_filter,
    steady_state_covariance,
    steady_state_gain,
)
from wheelsim.models.motor import SEED001_LEFT_MOTOR, MotorPlant
from wheelsim.sim import Simulator

# four runs with different settings, one of them the seed's current filter (sigma_Q^2 = 0.05, P0 = 100)
Q = np.array([0.05, 1.0e-3, 2.5, 0.3])
R = np.array([0.7, 0.02, 4.0, 1.0e-2])
P0 = np.array([100.0, 1.0, 0.0, 7.5])
X0 = np.array([0.0, -3.0, 12.0, 0.5])


def records(batch: int = 4, n: int = 250, seed: int = 7) -> np.ndarray:
    """Random walks observed in white noise, one row per run."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(0.0, 0.4, (batch, n)), axis=1)
    return walk + rng.normal(0.0, 1.0, (batch, n))


def filterpy_run(z: np.ndarray, q: float, r: float, p0: float, x0: float):
    """filterpy's KalmanFilter(dim_x=1, dim_z=1), F = H = 1: estimates, covariances, gains, log-likelihoods."""
    kf = KalmanFilter(dim_x=1, dim_z=1)
    kf.x = np.array([[x0]])
    kf.P = np.array([[p0]])
    kf.F = np.array([[1.0]])
    kf.H = np.array([[1.0]])
    kf.Q = np.array([[q]])
    kf.R = np.array([[r]])
    out = {"x": [], "P": [], "K": [], "ll": []}
    for value in z:
        kf.predict()
        if np.isnan(value):
            kf.update(None)
            out["K"].append(0.0)
            out["ll"].append(0.0)
        else:
            kf.update(value)
            out["K"].append(kf.K[0, 0])
            out["ll"].append(float(kf.log_likelihood))
        out["x"].append(kf.x[0, 0])
        out["P"].append(kf.P[0, 0])
    return {k: np.array(v) for k, v in out.items()}


def test_batched_filter_equals_filterpy_step_by_step():
    z = records()
    got = scalar_kalman_filter(z, Q, R, P0, X0)
    for b in range(len(Q)):
        ref = filterpy_run(z[b], Q[b], R[b], P0[b], X0[b])
        np.testing.assert_allclose(got.estimate[b], ref["x"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(got.covariance[b], ref["P"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(got.gain[b], ref["K"], rtol=1e-12, atol=1e-12)


def test_object_step_equals_filterpy_and_missing_samples_only_predict():
    z = records(n=60)
    z[:, [3, 17, 18, 40]] = np.nan  # missing measurements: filterpy's update(None)
    kf = ScalarKalmanFilter(Q, R, P0, X0)
    np.testing.assert_array_equal(kf.reset(len(Q)), X0)
    est, cov = [], []
    for k in range(z.shape[1]):
        est.append(kf.step(z[:, k]))
        cov.append(kf.covariance.copy())
    est, cov = np.array(est).T, np.array(cov).T
    for b in range(len(Q)):
        ref = filterpy_run(z[b], Q[b], R[b], P0[b], X0[b])
        np.testing.assert_allclose(est[b], ref["x"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(cov[b], ref["P"], rtol=1e-12, atol=1e-12)
    batch = scalar_kalman_filter(z, Q, R, P0, X0)
    assert np.all(batch.gain[:, [3, 17, 18, 40]] == 0.0)


def test_log_likelihood_is_the_sum_of_filterpys():
    z = records(n=120)
    z[1, 5] = np.nan
    ours = innovation_log_likelihood(z, Q, R, P0, X0)
    for b in range(len(Q)):
        assert ours[b] == pytest.approx(filterpy_run(z[b], Q[b], R[b], P0[b], X0[b])["ll"].sum(), rel=1e-11)


def test_steady_state_gain_solves_the_scalar_riccati_equation():
    z = records(n=3000)
    gain = scalar_kalman_filter(z, Q, R, P0, X0).gain[:, -1]
    np.testing.assert_allclose(gain, steady_state_gain(Q, R), rtol=1e-12)
    for q, r in zip(Q, R):
        # filter DARE: P = A P A' - A P H'(H P H' + R)^-1 H P A' + Q with A = H = 1 gives the prior P^-
        dare = scipy.linalg.solve_discrete_are(np.array([[1.0]]), np.array([[1.0]]), np.array([[q]]), np.array([[r]]))
        assert steady_state_covariance(q, r) == pytest.approx(dare[0, 0], rel=1e-10)
    # with Q << R the gain tends to sqrt(Q / R)
    assert steady_state_gain(1e-8, 1.0) == pytest.approx(1e-4, rel=1e-3)


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-6, 1e3), st.floats(1e-6, 1e3))
def test_steady_state_covariance_is_a_fixed_point(q, r):
    p_prior = steady_state_covariance(q, r)
    k = p_prior / (p_prior + r)
    assert k == pytest.approx(steady_state_gain(q, r), rel=1e-12)
    assert (1 - k) * p_prior + q == pytest.approx(p_prior, rel=1e-9)  # one more step returns to P^-


def test_equivalent_time_constant_reproduces_the_geometric_decay():
    k, ts = 0.234, 0.05
    tau = equivalent_time_constant(k, ts)
    steps = np.arange(10)
    np.testing.assert_allclose((1 - k) ** steps, np.exp(-steps * ts / tau), rtol=1e-12)


def test_first_order_step_response_is_the_continuous_one_at_the_samples():
    tau, ts = 0.0674, 0.05
    assert first_order_coefficient(tau, ts) == pytest.approx(1 - np.exp(-ts / tau), rel=1e-15)
    y = first_order_filter(np.ones(40), tau, ts)[0]
    k = np.arange(40)
    # the sample z_k holds the input over (t_{k-1}, t_k]: at t_k the step has acted for (k + 1) T_s
    np.testing.assert_allclose(y, 1 - np.exp(-(k + 1) * ts / tau), rtol=0, atol=1e-15)


def test_first_order_filter_equals_scipy_lfilter_and_the_zoh_discretisation():
    rng = np.random.default_rng(3)
    z = rng.normal(size=(3, 200))
    tau = np.array([0.0674, 0.01, 1.5])
    ts = 0.02
    y0 = np.array([0.0, 2.0, -1.0])
    ours = first_order_filter(z, tau, ts, initial_output=y0)
    for b in range(3):
        a = 1 - np.exp(-ts / tau[b])
        ref, _ = scipy.signal.lfilter([a], [1.0, a - 1.0], z[b], zi=[(1 - a) * y0[b]])
        np.testing.assert_allclose(ours[b], ref, rtol=1e-12, atol=1e-13)
        # scipy's ZOH discretisation of 1 / (tau s + 1) is our filter one sample later
        num, den, _ = scipy.signal.cont2discrete(([1.0], [tau[b], 1.0]), ts, method="zoh")
        zoh = scipy.signal.lfilter(np.ravel(num), den, np.concatenate([z[b], [0.0]]))
        np.testing.assert_allclose(zoh[1:], first_order_filter(z[b], tau[b], ts)[0], rtol=1e-10, atol=1e-12)
    obj = FirstOrderFilter(tau, ts, y0)
    obj.reset(3)
    stepped = np.array([obj.step(z[:, k]) for k in range(z.shape[1])]).T
    np.testing.assert_allclose(stepped, ours, rtol=0, atol=1e-15)


class _NoiseSource:
    """Standard normal samples per run from the run's generator, shape (1,)."""

    inputs: tuple[str, ...] = ()
    latency = 0.0

    def __init__(self, period):
        from wheelsim.sim import SignalSpec

        self.name, self.period = "source", period
        self.outputs = {"z": SignalSpec((1,))}

    def reset(self, batch, rngs):
        self.rngs = list(rngs)
        return {"z": np.zeros((batch, 1))}

    def update(self, t, state, bus):
        return {"z": np.array([[3.0 + g.standard_normal()] for g in self.rngs])}


def test_filter_blocks_in_the_engine_equal_filterpy_and_lfilter():
    ts = 0.01
    q, r = np.array([0.05, 0.5, 0.005]), np.array([1.0, 0.2, 0.3])
    blocks = [
        _NoiseSource(ts),
        _VoltageZero(ts),
        ScalarKalmanBlock("z", "z_kalman", ts, q, r, initial_covariance=100.0, initial_estimate=0.0),
        FirstOrderFilterBlock("z", "z_lowpass", ts, np.array([0.0674, 0.02, 0.2])),
    ]
    sim = Simulator(MotorPlant(SEED001_LEFT_MOTOR), blocks, dt=0.001, duration=0.5, record_period=ts)
    res = sim.run(batch=3, seed=11)
    z = res["z"][..., 0]
    for b in range(3):
        ref = filterpy_run(z[b], q[b], r[b], 100.0, 0.0)
        np.testing.assert_allclose(res["z_kalman"][b, :, 0], ref["x"], rtol=1e-12, atol=1e-12)
        a = 1 - np.exp(-ts / [0.0674, 0.02, 0.2][b])
        np.testing.assert_allclose(res["z_lowpass"][b, :, 0], scipy.signal.lfilter([a], [1.0, a - 1.0], z[b]), rtol=1e-12, atol=1e-13)


class _VoltageZero:
    inputs: tuple[str, ...] = ()
    latency = 0.0

    def __init__(self, period):
        from wheelsim.sim import SignalSpec

        self.name, self.period = "volts", period
        self.outputs = {"voltage": SignalSpec((1,), "V")}

    def reset(self, batch, rngs):
        return {"voltage": np.zeros((batch, 1))}

    def update(self, t, state, bus):
        return {"voltage": np.zeros((state.shape[0], 1))}


def test_invalid_settings_are_refused():
    with pytest.raises(ValueError, match="sigma_R"):
        scalar_kalman_filter(np.ones(5), 0.05, 0.0)
    with pytest.raises(ValueError, match="sigma_Q"):
        ScalarKalmanFilter(-1.0, 1.0)
    with pytest.raises(ValueError, match="shape"):
        scalar_kalman_filter(np.ones((2, 5)), np.ones(3), 1.0)
    with pytest.raises(ValueError, match="positive"):
        first_order_filter(np.ones(5), 0.0, 0.05)
    with pytest.raises(RuntimeError, match="reset"):
        ScalarKalmanFilter(0.05, 1.0).step(np.ones(2))


def test_filter_blocks_step_the_same_filters_as_the_objects_bit_for_bit():
    """Per-run parameters over C = 2 channels, NaN samples included: the kernel blocks' Python face
    gives exactly the ScalarKalmanFilter / FirstOrderFilter objects run on the (B * C) scalars."""
    batch, channels, ts = 4, 2, 0.05
    rng = np.random.default_rng(5)
    z = rng.normal(1.0, 0.5, (60, batch, channels))
    z[[3, 17, 18], 1, 0] = np.nan
    tau = np.array([0.0674, 0.02, 0.3, 1.0])
    kf = ScalarKalmanBlock("z", "z_kf", ts, Q, R, P0, X0, channels=channels)
    lp = FirstOrderFilterBlock("z", "z_lp", ts, tau, initial_output=X0, channels=channels)
    ref_kf = ScalarKalmanFilter(np.repeat(Q, channels), np.repeat(R, channels), np.repeat(P0, channels), np.repeat(X0, channels))
    ref_lp = FirstOrderFilter(np.repeat(tau, channels), ts, np.repeat(X0, channels))
    assert np.array_equal(kf.reset(batch)["z_kf"].ravel(), ref_kf.reset(batch * channels))
    assert np.array_equal(lp.reset(batch)["z_lp"].ravel(), ref_lp.reset(batch * channels))
    for k in range(z.shape[0]):
        bus = {"z": z[k]}
        assert np.array_equal(kf.update(k * ts, None, bus)["z_kf"].ravel(), ref_kf.step(z[k].ravel()))
        assert np.array_equal(lp.update(k * ts, None, bus)["z_lp"].ravel(), ref_lp.step(z[k].ravel()))
        assert np.array_equal(kf.covariance.ravel(), ref_kf.covariance)
        assert np.array_equal(kf.gain.ravel(), ref_kf.gain)
    assert np.array_equal(kf.estimate.ravel(), ref_kf.estimate)
