"""Fixed-step integrators against closed forms (matrix exponential, sin) and their order of accuracy."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from scipy.linalg import expm

from wheelsim.models.signature import DERIV_SIGNATURE
from wheelsim.sim import METHODS, Simulator
from wheelsim.sim.integrators import integrate_span


# Damped oscillator x' = A x + B u, A = [[0, 1], [-w^2, -2 zeta w]], B = [0, 1]; p = [w^2, 2 zeta w].
@numba.cfunc(DERIV_SIGNATURE)
def oscillator(t, x, u, p, out):
    out[0] = x[1]
    out[1] = -p[0] * x[0] - p[1] * x[1] + u[0]


# Non-autonomous: x' = cos(t) (x = sin t); checks the stage times t, t + h/2, t + h.
@numba.cfunc(DERIV_SIGNATURE)
def cosine_rate(t, x, u, p, out):
    out[0] = np.cos(t)


OMEGA, ZETA, U0 = 3.0, 0.2, 0.7
X0 = np.array([1.0, -0.5])
T_FINAL = 2.0


def oscillator_exact(t, x0=X0, u0=U0):
    """x(t) = e^{At} x0 + int_0^t e^{A s} ds B u via the augmented-matrix exponential."""
    a = np.array([[0.0, 1.0], [-(OMEGA**2), -2 * ZETA * OMEGA]])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a
    aug[:2, 2] = [0.0, u0]
    return (expm(aug * t) @ np.array([x0[0], x0[1], 1.0]))[:2]


def params(batch=1):
    return np.tile([OMEGA**2, 2 * ZETA * OMEGA], (batch, 1))


def direct_final(method, n_steps, deriv=oscillator, x0=X0, u=U0, p=None, t_final=T_FINAL):
    x = np.array([x0], dtype=float)
    n = x.shape[1]
    record = np.full((1, 2, n), np.nan)
    fail = np.full(1, -1, dtype=np.int64)
    integrate_span(
        deriv, METHODS[method], x, np.array([[u]]), params() if p is None else p,
        0, n_steps, t_final / n_steps, np.full(n, np.inf), record, n_steps, fail,
    )
    assert fail[0] == -1
    return x[0]


class OscillatorPlant:
    name = "oscillator"
    state_names = ("pos", "vel")
    state_units = ("m", "m/s")
    input_signal = "u"
    input_size = 1
    deriv = oscillator

    def parameter_matrix(self, batch):
        return params(batch)

    def initial_state(self, batch):
        return np.tile(X0, (batch, 1))


def simulator_final(blocks, method, n_steps):
    dt = T_FINAL / n_steps
    # the constant-input block ticks at 0 and then every 0.5 s, splitting the integration into spans
    sim = Simulator(
        OscillatorPlant(), [blocks.Constant("u", [U0], period=0.5)], dt=dt, duration=T_FINAL, integrator=method
    )
    res = sim.run()
    assert res.time[-1] == pytest.approx(T_FINAL)
    return res["state"][0, -1]


def errors(final, ns):
    exact = oscillator_exact(T_FINAL)
    return np.array([np.linalg.norm(final(n) - exact) for n in ns])


NS = [40, 80, 160, 320]


def test_rk4_fourth_order_direct():
    err = errors(lambda n: direct_final("rk4", n), NS)
    assert err[-1] < 1e-6
    ratios = err[:-1] / err[1:]
    assert np.all((ratios > 12) & (ratios < 20)), ratios


def test_euler_first_order_direct():
    err = errors(lambda n: direct_final("euler", n), [400, 800, 1600, 3200])
    ratios = err[:-1] / err[1:]
    assert np.all((ratios > 1.8) & (ratios < 2.2)), ratios


def test_rk4_fourth_order_through_simulator(blocks):
    err = errors(lambda n: simulator_final(blocks, "rk4", n), NS)
    ratios = err[:-1] / err[1:]
    assert np.all((ratios > 12) & (ratios < 20)), ratios


def test_euler_first_order_through_simulator(blocks):
    err = errors(lambda n: simulator_final(blocks, "euler", n), [400, 800, 1600, 3200])
    ratios = err[:-1] / err[1:]
    assert np.all((ratios > 1.8) & (ratios < 2.2)), ratios


def test_simulator_trajectory_matches_expm(blocks):
    """Every recorded sample, not just the last, is close to the matrix exponential."""
    sim = Simulator(OscillatorPlant(), [blocks.Constant("u", [U0], period=0.1)], dt=1e-3, duration=T_FINAL,
                    record_period=0.05)
    res = sim.run(batch=2)
    exact = np.array([oscillator_exact(t) for t in res.time])
    for b in range(2):
        np.testing.assert_allclose(res["state"][b], exact, atol=1e-10)
    np.testing.assert_allclose(res.time, np.arange(41) * 0.05, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method, order_ratio", [("rk4", (12, 20)), ("euler", (1.8, 2.2))])
def test_time_argument_is_the_stage_time(method, order_ratio):
    """x' = cos t: the integrator must evaluate f at the right times to keep its order."""
    ns = [20, 40, 80] if method == "rk4" else [400, 800, 1600]
    err = np.array(
        [abs(direct_final(method, n, deriv=cosine_rate, x0=[0.0], u=0.0, p=np.zeros((1, 1)))[0] - np.sin(T_FINAL))
         for n in ns]
    )
    ratios = err[:-1] / err[1:]
    lo, hi = order_ratio
    assert np.all((ratios > lo) & (ratios < hi)), ratios


def test_span_start_step_sets_time():
    """Starting at k0 means starting at t = k0 dt: two half spans equal one whole span."""
    dt, n = 0.01, 100
    x_whole = np.zeros((1, 1))
    x_split = np.zeros((1, 1))
    rec = np.full((1, 2, 1), np.nan)
    fail = np.full(1, -1, dtype=np.int64)
    args = (np.zeros((1, 1)), np.zeros((1, 1)))
    integrate_span(cosine_rate, 1, x_whole, *args, 0, n, dt, np.full(1, np.inf), rec, n, fail)
    integrate_span(cosine_rate, 1, x_split, *args, 0, n // 2, dt, np.full(1, np.inf), rec, n, fail)
    integrate_span(cosine_rate, 1, x_split, *args, n // 2, n // 2, dt, np.full(1, np.inf), rec, n, fail)
    assert x_split[0, 0] == pytest.approx(np.sin(n * dt), abs=1e-9)
    assert x_whole[0, 0] == pytest.approx(np.sin(n * dt), abs=1e-9)


def test_record_rows_hold_the_state_at_their_step():
    """record[:, j] is the state after step j * record_every (closed form sin t)."""
    dt, n, every = 0.01, 300, 25
    x = np.zeros((3, 1))
    rec = np.full((3, n // every + 1, 1), np.nan)
    fail = np.full(3, -1, dtype=np.int64)
    integrate_span(cosine_rate, 1, x, np.zeros((3, 1)), np.zeros((3, 1)), 0, n, dt, np.full(1, np.inf), rec, every, fail)
    assert np.all(fail == -1)
    assert np.all(np.isnan(rec[:, 0]))  # row 0 (the initial state) is the caller's to fill
    t = np.arange(1, n // every + 1) * every * dt
    for b in range(3):
        np.testing.assert_allclose(rec[b, 1:, 0], np.sin(t), atol=1e-10)


def test_fail_step_marks_first_bad_step_and_freezes_run():
    """x' = x from x0 = 1 crosses the bound 10 at t = ln 10; a run that fails stops advancing."""
    dt = 1e-3

    x = np.array([[1.0, 0.0], [0.01, 0.0]])
    rec = np.zeros((2, 2, 2))
    fail = np.full(2, -1, dtype=np.int64)
    p = np.array([[-1.0, 0.0], [-1.0, 0.0]])  # w^2 = -1, no damping: x'' = x
    # use the oscillator with negative stiffness: pos grows like cosh, crosses 10 at acosh(10)
    integrate_span(oscillator, 1, x, np.zeros((2, 1)), p, 0, 4000, dt, np.array([10.0, np.inf]), rec, 4000, fail)
    assert fail[0] == int(np.ceil(np.arccosh(10.0) / dt))
    assert 10.0 < x[0, 0] < 10.0 + 11 * dt  # frozen just past the bound
    # run 1 starts at 0.01: 0.01 cosh(4) = 0.27 < 10, it never fails and runs to the end
    assert fail[1] == -1
    assert x[1, 0] == pytest.approx(0.01 * np.cosh(4.0), rel=1e-9)
