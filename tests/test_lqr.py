"""Double-integrator LQR (seed 000 eqs. 23-24): python-control against the closed form and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from wheelsim.control.lqr import closed_loop_poles, double_integrator, double_integrator_gains, lqr_gains

WEIGHTS = [(1.0, 0.0, 1.0), (100.0, 1.0, 1.0), (4.0, 1.0, 2.0), (2500.0, 10.0, 0.01), (0.03, 5.0, 7.0)]


@pytest.mark.parametrize("qp,qd,r", WEIGHTS)
def test_python_control_matches_closed_form(qp, qd, r):
    kp, kd = lqr_gains(qp, qd, r)
    assert isinstance(kp, float) and isinstance(kd, float)
    np.testing.assert_allclose(kp, np.sqrt(qp / r), rtol=1e-9)
    np.testing.assert_allclose(kd, np.sqrt(qd / r + 2 * np.sqrt(qp / r)), rtol=1e-9)
    np.testing.assert_allclose(double_integrator_gains(qp, qd, r), (kp, kd), rtol=1e-9)


@pytest.mark.parametrize("qp,qd,r", WEIGHTS)
def test_matches_scipy_riccati_and_closed_form_riccati_solution(qp, qd, r):
    A, B = double_integrator()
    Q, R = np.diag([qp, qd]), np.array([[r]])
    P = solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ P)[0]
    np.testing.assert_allclose(lqr_gains(qp, qd, r), K, rtol=1e-9)
    # the closed-form P of the module docstring solves the Riccati equation
    p2 = np.sqrt(qp * r)
    p3 = np.sqrt(r * (qd + 2 * p2))
    Pc = np.array([[p2 * p3 / r, p2], [p2, p3]])
    np.testing.assert_allclose(Pc, P, rtol=1e-9)
    residual = A.T @ Pc + Pc @ A - Pc @ B @ np.linalg.solve(R, B.T @ Pc) + Q
    assert np.abs(residual).max() < 1e-9 * max(1.0, np.abs(Q).max())
    assert np.all(np.linalg.eigvalsh(Pc) > 0)


@pytest.mark.parametrize("qp,qd,r", WEIGHTS)
def test_closed_loop_poles_are_stable_roots_of_s2_kd_s_kp(qp, qd, r):
    kp, kd = lqr_gains(qp, qd, r)
    A, B = double_integrator()
    eig = np.sort_complex(np.linalg.eigvals(A - B @ np.array([[kp, kd]])))
    assert np.all(eig.real < 0)
    np.testing.assert_allclose(eig, np.sort_complex(np.roots([1.0, kd, kp])), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(closed_loop_poles(kp, kd)), eig, rtol=1e-7, atol=1e-9)
    # an LQR double integrator is at least 1/sqrt(2) damped
    assert kd / (2 * np.sqrt(kp)) >= 1 / np.sqrt(2) - 1e-12


def test_vectorised_per_run_and_channel():
    rng = np.random.default_rng(0)
    qp = rng.uniform(1, 100, size=(4, 3))
    qd = rng.uniform(0, 5, size=(3,))
    r = 0.5
    kp, kd = lqr_gains(qp, qd, r)
    assert kp.shape == kd.shape == (4, 3)
    for b in range(4):
        for c in range(3):
            np.testing.assert_allclose((kp[b, c], kd[b, c]), lqr_gains(qp[b, c], qd[c], r), rtol=0, atol=0)
    np.testing.assert_allclose(double_integrator_gains(qp, qd, r), (kp, kd), rtol=1e-9)
    assert closed_loop_poles(kp, kd).shape == (4, 3, 2)


@pytest.mark.parametrize("bad", [(0.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, 0.0), (np.nan, 1.0, 1.0)])
def test_invalid_weights_raise(bad):
    with pytest.raises(ValueError):
        lqr_gains(*bad)
    with pytest.raises(ValueError):
        double_integrator_gains(*bad)
