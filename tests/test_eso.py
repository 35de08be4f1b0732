"""ESO / GPI observer (seed 000 eqs. 27-31, corrected): gains, poles, exactness on polynomial
disturbances, the LESO special case, batching and the discretisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from wheelsim.estimation.eso import ExtendedStateObserver
from wheelsim.estimation.eso_design import continuous_matrices, discrete_matrices, observer_gains, state_names

ORDERS = [1, 2, 3, 4]


# ---------------------------------------------------------------- helpers
def exact_truth(f: Polynomial, b: float, u: np.ndarray, period: float, e0=0.0, edot0=0.0, derivs=1):
    """Sampled e, e' and f, f', ... of e'' = f(t) + b u with u held over each sample, exactly.

    Closed form per sample from the antiderivatives F1 = int f, F2 = int F1 (no matrix exponential):
    e'[k+1] = e'[k] + b u T + F1(t+T) - F1(t),
    e[k+1]  = e[k] + e'[k] T + b u T^2/2 + F2(t+T) - F2(t) - F1(t) T.
    Returns (K+1, 2 + derivs): columns e, e', f, f', ..., f^(derivs-1).
    """
    F1 = f.integ(1)
    F2 = f.integ(2)
    n_steps = len(u)
    t = np.arange(n_steps + 1) * period
    e = np.empty(n_steps + 1)
    ed = np.empty(n_steps + 1)
    e[0], ed[0] = e0, edot0
    for k in range(n_steps):
        t0, t1 = t[k], t[k + 1]
        e[k + 1] = e[k] + ed[k] * period + b * u[k] * period**2 / 2 + F2(t1) - F2(t0) - F1(t0) * period
        ed[k + 1] = ed[k] + b * u[k] * period + F1(t1) - F1(t0)
    cols = [e, ed] + [f.deriv(j)(t) for j in range(derivs)]
    return np.column_stack(cols)


def run_single(obs: ExtendedStateObserver, e: np.ndarray, u: np.ndarray, init: bool = False):
    """Drive a one-run, one-channel observer: first sample a correction, then predict + correct.

    ``init`` sets e^ = e[0] first (as the engine block does by default).
    """
    obs.reset(1)
    if init:
        obs.initialize(np.array([[e[0]]]))
    out = [obs.step(np.array([[e[0]]]), np.zeros((1, 1)), predict=False)[0, 0]]
    for k in range(1, len(e)):
        out.append(obs.step(np.array([[e[k]]]), np.array([[u[k - 1]]]))[0, 0])
    return np.array(out)


def input_sequence(n_steps, period, rng):
    t = np.arange(n_steps) * period
    return 0.8 * np.sin(3.0 * t + rng.uniform(0, 6)) + 0.3 * np.cos(11.0 * t)


# ---------------------------------------------------------------- gains and poles
def test_gains_are_binomial_coefficients_of_s_plus_w0_power():
    for p in ORDERS + [6]:
        n = p + 2
        w0 = 7.5
        lam = observer_gains(p, w0)
        # state i carries lambda_{p+1-i} = C(p+2, p+1-i) w0^(i+1)  (seed 000 eqs. 29-31)
        np.testing.assert_allclose(lam, [math.comb(n, p + 1 - i) * w0 ** (i + 1) for i in range(n)], rtol=1e-15)
        # = coefficients of (s + w0)^(p+2) below the leading one
        np.testing.assert_allclose(lam, np.poly([-w0] * n)[1:], rtol=1e-12)
    # per channel and per run
    w = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    g = observer_gains(2, w)
    assert g.shape == (2, 3, 4)
    np.testing.assert_allclose(g[1, 2], observer_gains(2, 6.0), rtol=1e-15)


@pytest.mark.parametrize("p", ORDERS + [6])
@pytest.mark.parametrize("w0", [0.5, 7.0, 40.0])
def test_continuous_characteristic_polynomial_is_s_plus_w0_power(p, w0):
    A, B, C, L = continuous_matrices(p, w0)
    n = p + 2
    assert A.shape == (n, n) and B.shape == (n, 1) and C.shape == (1, n) and L.shape == (n, 1)
    got = np.poly(A - L @ C)
    want = np.poly([-w0] * n)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


@pytest.mark.parametrize("p", ORDERS + [6])
@pytest.mark.parametrize("period", [1e-4, 1e-3, 1e-2])
@pytest.mark.parametrize("w0", [2.0, 60.0, 400.0])
def test_discrete_poles_are_exp_of_continuous_poles(p, period, w0):
    Phi, Gamma, C, L, K = discrete_matrices(p, w0, period)
    n = p + 2
    want = np.poly([math.exp(-w0 * period)] * n)
    # predictor error Phi - L C and current-estimator error Phi - K C Phi: both (z - e^(-w0 T))^n
    np.testing.assert_allclose(np.poly(Phi - L @ C), want, atol=1e-11)
    np.testing.assert_allclose(np.poly(Phi - K @ C @ Phi), want, atol=1e-11)
    np.testing.assert_allclose(Phi @ K, L, rtol=1e-12, atol=0)


@pytest.mark.parametrize("p", [1, 3, 5])
def test_discrete_model_is_the_exact_zoh_of_the_chain_of_integrators(p):
    period = 2e-3
    A, B, _, _ = continuous_matrices(p, 1.0)
    n = p + 2
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n:] = B
    ex = expm(aug * period)
    Phi, Gamma, _, _, _ = discrete_matrices(p, 10.0, period)
    np.testing.assert_allclose(Phi, ex[:n, :n], rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(Gamma, ex[:n, n:], rtol=1e-13, atol=1e-18)


def test_discrete_gain_tends_to_period_times_continuous_gain():
    for p in ORDERS:
        for period in [1e-5, 1e-6]:
            K = discrete_matrices(p, 10.0, period).K[:, 0]
            np.testing.assert_allclose(K / period, observer_gains(p, 10.0), rtol=(p + 2) * 10.0 * period)


# ---------------------------------------------------------------- LESO by hand
def test_order_one_is_the_classical_leso():
    w0, b = 12.0, 2.5
    A, B, C, L = continuous_matrices(1, w0)
    beta1, beta2, beta3 = 3 * w0, 3 * w0**2, w0**3
    np.testing.assert_allclose(L[:, 0], [beta1, beta2, beta3], rtol=1e-15)

    def leso(z, y, u):
        """Classical LESO (Han; Gao 2003) written out:
        z1' = z2 + b1 (y - z1),  z2' = z3 + b u + b2 (y - z1),  z3' = b3 (y - z1)."""
        ey = y - z[0]
        return np.array([z[1] + beta1 * ey, z[2] + b * u + beta2 * ey, beta3 * ey])

    rng = np.random.default_rng(0)
    for _ in range(5):
        z, y, u = rng.normal(size=3), rng.normal(), rng.normal()
        ours = A @ z + B[:, 0] * (b * u) + L[:, 0] * (y - C[0] @ z)
        np.testing.assert_allclose(ours, leso(z, y, u), rtol=1e-13)

    # the sampled observer follows the hand-written continuous LESO (integrated with the true e(t))
    # to O(w0 T): true plant e'' = f + b u(t), f = 1.5 + 0.4 t, u smooth
    period = 1e-4
    f = Polynomial([1.5, 0.4])

    def u_of(t):
        return 0.5 * np.sin(2.0 * t)

    def joint(t, x):
        return np.concatenate([[x[1], f(t) + b * u_of(t)], leso(x[2:], x[0], u_of(t))])

    n_steps = 20000
    t = np.arange(n_steps + 1) * period
    sol = solve_ivp(joint, (0, t[-1]), [0.2, 0.0, 0.2, 0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, method="DOP853")
    obs = ExtendedStateObserver(1, w0, b, period, channels=("c",))
    # u held over each sample at its mid-point value approximates the smooth u to O(T^2)
    u_held = u_of(t[:-1] + period / 2)
    est = run_single(obs, sol.y[0], u_held, init=True)
    for i in range(3):
        np.testing.assert_allclose(est[:, i], sol.y[2 + i], atol=w0 * period * np.abs(sol.y[2 + i]).max())
    # a ramp is one degree too many for p = 1: f^ lags by c lambda_1 / lambda_0 = 3 c / w0
    np.testing.assert_allclose(f(t[-1]) - est[-1, 2], 3 * 0.4 / w0, rtol=1e-3)


# ---------------------------------------------------------------- polynomial disturbances
@pytest.mark.parametrize("p", ORDERS)
def test_polynomial_of_degree_p_minus_1_is_estimated_exactly(p):
    rng = np.random.default_rng(p)
    period, w0, b = 1e-3, 25.0, 1.7
    f = Polynomial(rng.uniform(-2, 2, size=p))  # degree p - 1
    n_steps = 3000
    u = input_sequence(n_steps, period, rng)
    truth = exact_truth(f, b, u, period, e0=0.3, edot0=-0.2, derivs=p)
    obs = ExtendedStateObserver(p, w0, b, period, channels=("c",))
    est = run_single(obs, truth[:, 0], u)
    err = est - truth
    scale = np.abs(truth).max(axis=0)
    assert np.all(np.abs(err[-1]) <= 1e-8 * np.maximum(scale, 1.0)), err[-1]
    # and it actually had something to estimate: large error early on
    assert np.abs(err[5, 2]) > 1e-3


@pytest.mark.parametrize("p", ORDERS)
def test_polynomial_of_degree_p_leaves_a_bounded_nonzero_error(p):
    rng = np.random.default_rng(10 + p)
    period, w0, b = 1e-3, 25.0, 1.7
    coef = np.append(rng.uniform(-2, 2, size=p), 3.0)  # degree p, leading 3 t^p
    f = Polynomial(coef)
    n_steps = 3000
    u = input_sequence(n_steps, period, rng)
    truth = exact_truth(f, b, u, period, derivs=p)
    obs = ExtendedStateObserver(p, w0, b, period, channels=("c",))
    est = run_single(obs, truth[:, 0], u)
    ftil = truth[:, 2] - est[:, 2]
    # steady: f^(p) = c = 3 p! constant; continuous prediction eps = -(A - L C)^-1 E c
    c = 3.0 * math.factorial(p)
    A, B, C, L = continuous_matrices(p, w0)
    E = np.zeros(p + 2)
    E[-1] = 1.0
    eps_cont = -np.linalg.solve(A - L @ C, E * c)
    # exact discrete steady state of eps[k] = (I - K C)(Phi eps[k-1] + g c), g_i = T^(n-i)/(n-i)!
    Phi, Gamma, Cd, Ld, K = discrete_matrices(p, w0, period)
    n = p + 2
    g = np.array([period ** (n - i) / math.factorial(n - i) for i in range(n)])
    IKC = np.eye(n) - K @ Cd
    eps_disc = np.linalg.solve(np.eye(n) - IKC @ Phi, IKC @ g * c)
    assert abs(ftil[-1]) > 1e-4  # non-zero ...
    np.testing.assert_allclose(ftil[-1], eps_disc[2], rtol=1e-6)  # ... the predicted constant ...
    np.testing.assert_allclose(ftil[-1], eps_cont[2], rtol=0.1)  # ... close to the continuous one
    tail = ftil[n_steps // 2 :]
    assert np.ptp(tail) < 1e-6 * abs(ftil[-1]) + 1e-12  # ... and bounded (settled)


@pytest.mark.parametrize("p", [1, 2, 3])
def test_continuous_observer_on_exactly_integrated_truth(p):
    """The continuous form (A, B, C, L) itself: truth and observer integrated together by scipy."""
    w0, b = 15.0, 0.8
    A, B, C, L = continuous_matrices(p, w0)
    n = p + 2

    def run(f):
        def rhs(t, x):
            u = np.sin(t)
            e, ed, xh = x[0], x[1], x[2:]
            dxh = A @ xh + B[:, 0] * (b * u) + L[:, 0] * (e - xh[0])
            return np.concatenate([[ed, f(t) + b * u], dxh])

        sol = solve_ivp(rhs, (0, 4.0), np.zeros(2 + n), rtol=1e-11, atol=1e-12, method="DOP853")
        return sol.y[:, -1], sol.t[-1]

    f = Polynomial(np.arange(1.0, p + 1.0))  # degree p - 1
    x, t_end = run(f)
    assert abs(x[4] - f(t_end)) < 1e-6 * max(1.0, abs(f(t_end)))
    f2 = Polynomial(np.append(np.arange(1.0, p + 1.0), 2.0))  # degree p
    x, t_end = run(f2)
    E = np.zeros(n)
    E[-1] = 2.0 * math.factorial(p)
    eps = -np.linalg.solve(A - L @ C, E)
    np.testing.assert_allclose(f2(t_end) - x[4], eps[2], rtol=1e-5)


def test_zoh_of_the_observer_ode_keeps_poles_but_not_exactness():
    """Why the current estimator on the exact model, not the ZOH of the continuous observer ODE."""
    p, w0, b, period = 2, 25.0, 1.0, 1e-3
    A, B, C, L = continuous_matrices(p, w0)
    n = p + 2
    F = A - L @ C
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n] = F
    aug[:n, n] = B[:, 0]
    aug[:n, n + 1] = L[:, 0]
    ex = expm(aug * period)
    Phi_o, G_w, G_e = ex[:n, :n], ex[:n, n], ex[:n, n + 1]
    np.testing.assert_allclose(np.poly(Phi_o), np.poly([math.exp(-w0 * period)] * n), atol=1e-11)

    f = Polynomial([0.5, -1.0])
    u = np.full(3000, 2.0)  # a constant push: e keeps moving
    truth = exact_truth(f, b, u, period, derivs=p)
    x = np.zeros(n)
    x[0] = truth[0, 0]
    for k in range(len(u)):
        x = Phi_o @ x + G_w * (b * u[k]) + G_e * truth[k, 0]
    zoh_err = abs(x[2] - truth[-1, 2])
    obs = ExtendedStateObserver(p, w0, b, period, channels=("c",))
    ours_err = abs(run_single(obs, truth[:, 0], u)[-1, 2] - truth[-1, 2])
    assert ours_err < 1e-9
    assert zoh_err > 1e3 * ours_err and zoh_err > 1e-3


# ---------------------------------------------------------------- MIMO gain, batching, kernel
def numpy_reference(p, w0, gain, period, errors, inputs, accel):
    """The module docstring's equations in plain numpy, for every run and channel at once."""
    Phi, Gamma, _, _, _ = discrete_matrices(p, 1.0, period)
    K = np.stack([[discrete_matrices(p, w, period).K[:, 0] for w in row] for row in w0])
    x = np.zeros(K.shape)
    out = []
    for k in range(len(errors)):
        if k:
            w = np.einsum("bcj,bj->bc", gain, inputs[k - 1]) + accel[k - 1]
            x = np.einsum("ij,bcj->bci", Phi, x) + Gamma[:, 0] * w[..., None]
        x = x + K * (errors[k] - x[..., 0])[..., None]
        out.append(x.copy())
    return np.array(out)


def drive(obs, errors, inputs, accel):
    obs.reset(errors.shape[1])
    out = [obs.step(errors[0], np.zeros_like(inputs[0]), predict=False)]
    for k in range(1, len(errors)):
        out.append(obs.step(errors[k], inputs[k - 1], accel[k - 1]))
    return np.array(out)


def random_case(rng, batch=5, n_chan=3, n_in=3, n_steps=200):
    w0 = rng.uniform(5, 80, size=(batch, n_chan))
    gain = rng.normal(size=(batch, n_chan, n_in)) + 2 * np.eye(n_chan, n_in)
    errors = rng.normal(size=(n_steps, batch, n_chan))
    inputs = rng.normal(size=(n_steps, batch, n_in))
    accel = rng.normal(size=(n_steps, batch, n_chan))
    return w0, gain, errors, inputs, accel


def test_kernel_matches_numpy_reference_with_coupled_input_gain():
    rng = np.random.default_rng(4)
    w0, gain, errors, inputs, accel = random_case(rng, n_in=2)
    obs = ExtendedStateObserver(3, w0, gain, 1e-3)
    got = drive(obs, errors, inputs, accel)
    want = numpy_reference(3, w0, gain, 1e-3, errors, inputs, accel)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_batched_runs_equal_single_runs_bitwise():
    rng = np.random.default_rng(5)
    w0, gain, errors, inputs, accel = random_case(rng)
    batched = drive(ExtendedStateObserver(2, w0, gain, 1e-3), errors, inputs, accel)
    for b in range(w0.shape[0]):
        one = slice(b, b + 1)
        single = drive(ExtendedStateObserver(2, w0[b], gain[b], 1e-3), errors[:, one], inputs[:, one], accel[:, one])
        assert np.array_equal(batched[:, b : b + 1], single)


def test_input_gain_forms_and_per_step_override():
    rng = np.random.default_rng(6)
    w0, gain, errors, inputs, accel = random_case(rng, batch=2)
    diag = np.array([1.5, 0.5, 2.0])
    a = drive(ExtendedStateObserver(1, 20.0, diag, 1e-3), errors, inputs, accel)
    b = drive(ExtendedStateObserver(1, 20.0, np.diag(diag), 1e-3), errors, inputs, accel)
    assert np.array_equal(a, b)
    # a matrix gain G u is the same as identity gain fed with the product G u
    G = gain[0]
    c = drive(ExtendedStateObserver(1, 20.0, G, 1e-3), errors, inputs, accel)
    d = drive(ExtendedStateObserver(1, 20.0, 1.0, 1e-3), errors, np.einsum("cj,kbj->kbc", G, inputs), accel)
    np.testing.assert_allclose(c, d, rtol=1e-12, atol=1e-12)
    # a gain passed to step overrides the fixed one for that sample
    obs = ExtendedStateObserver(1, 20.0, 1.0, 1e-3)
    obs.reset(2)
    obs.step(errors[0], inputs[0], predict=False)
    x1 = obs.step(errors[1], inputs[0], accel[0], input_gain=G)
    obs2 = ExtendedStateObserver(1, 20.0, G, 1e-3)
    obs2.reset(2)
    obs2.step(errors[0], inputs[0], predict=False)
    assert np.array_equal(x1, obs2.step(errors[1], inputs[0], accel[0]))


def test_outputs_and_validation():
    obs = ExtendedStateObserver(3, 10.0, np.eye(3), 1e-3, output="gpi")
    init = obs.reset(4)
    assert set(init) == {"gpi_error", "gpi_error_rate", "gpi_disturbance", "gpi_state"}
    assert init["gpi_state"].shape == (4, 15)
    assert obs.outputs["gpi_state"].labels[:5] == tuple(f"x.{s}" for s in state_names(3))
    assert obs.inputs == ("pose_measured", "reference", "voltage", "reference_acceleration")
    with pytest.raises(ValueError, match="order"):
        ExtendedStateObserver(0, 10.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match="order"):
        ExtendedStateObserver(1.5, 10.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match="bandwidth"):
        ExtendedStateObserver(1, -1.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match="period"):
        ExtendedStateObserver(1, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="diagonal"):
        ExtendedStateObserver(1, 1.0, [1.0, 2.0], 1e-3)
    with pytest.raises(ValueError, match="bandwidth"):
        ExtendedStateObserver(1, [1.0, 2.0], 1.0, 1e-3).reset(2)
    obs = ExtendedStateObserver(1, 10.0, np.ones((3, 2)), 1e-3)
    obs.reset(1)
    with pytest.raises(ValueError, match="applied input"):
        obs.step(np.zeros((1, 3)), np.zeros((1, 3)))


def test_block_update_uses_the_input_held_over_the_last_sample():
    """Engine face: at tick k the bus holds u[k-1]; q_d''[k-1] and G[k-1] come from the last tick."""
    rng = np.random.default_rng(7)
    n_steps, batch = 30, 2
    q, qd, qdd = (rng.normal(size=(n_steps, batch, 3)) for _ in range(3))
    u = rng.normal(size=(n_steps, batch, 3))
    gains = rng.normal(size=(n_steps, batch, 3, 3)) + 2 * np.eye(3)
    block = ExtendedStateObserver(2, 30.0, np.eye(3), 1e-3, input_gain_signal="gain")
    block.reset(batch)
    ref = ExtendedStateObserver(2, 30.0, np.eye(3), 1e-3)
    ref.reset(batch)
    for k in range(n_steps):
        bus = {"pose_measured": q[k], "reference": qd[k], "reference_acceleration": qdd[k], "gain": gains[k],
               "voltage": u[k - 1] if k else np.zeros((batch, 3))}
        out = block.update(k * 1e-3, None, bus)
        if k == 0:
            ref.initialize(q[0] - qd[0])
            want = ref.step(q[0] - qd[0], np.zeros((batch, 3)), predict=False)
        else:
            want = ref.step(q[k] - qd[k], u[k - 1], -qdd[k - 1], gains[k - 1])
        assert np.array_equal(out["eso_state"], want.reshape(batch, -1))
        assert np.array_equal(out["eso_disturbance"], want[:, :, 2])
    assert block.inputs == ("pose_measured", "reference", "voltage", "reference_acceleration", "gain")
