"""Seed 002 tracking: Kanayama's error dynamics (corrected eq. 9), critical damping, eq. (15)'s compensation."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wheelsim.control.kanayama import error_rates, kanayama_command, reference_trajectory, tracking_error
from wheelsim.experiments.seed002_tracking import Loop
from wheelsim.scenario.closed_loop import compose
from wheelsim.scenario.runner import load_scenario, run_scenario

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "seed002_tracking.yaml"


def test_error_dynamics_match_corrected_eq9():
    """q_e of eq. (8) along an integrated unicycle, differentiated numerically, obeys the corrected eq. (9)."""
    v = lambda t: 0.4 + 0.2 * np.sin(1.3 * t)  # noqa: E731
    w = lambda t: 0.3 * np.cos(0.7 * t)  # noqa: E731
    sol = solve_ivp(lambda t, q: [v(t) * np.cos(q[2]), v(t) * np.sin(q[2]), w(t)], (0, 6), [0.3, -0.2, 0.5],
                    dense_output=True, rtol=1e-11, atol=1e-12)
    h = 1e-5
    for t in np.linspace(0.5, 5.5, 11):
        def qe(s):
            q = sol.sol(s)
            ref = reference_trajectory("figure_eight", np.array([s]), 2.0, 20.0)[0]
            return np.array(tracking_error(q[0], q[1], q[2], ref[0], ref[1], ref[2]))
        numeric = (qe(t + h) - qe(t - h)) / (2 * h)
        ref = reference_trajectory("figure_eight", np.array([t]), 2.0, 20.0)[0]
        xe, ye, pe = qe(t)
        assert np.allclose(numeric, error_rates(xe, ye, pe, v(t), w(t), ref[3], ref[4]), atol=1e-6)


def _lateral_eigs(k2, k3, vd=0.5, k1=2.0):
    """Eigenvalues of the closed loop's (y_e, phi_e) Jacobian at zero error, v_d constant, omega_d = 0."""
    def f(z):
        xe, ye, pe = z
        vc, wc = kanayama_command(xe, ye, pe, vd, 0.0, k1, k2, k3)
        return np.array(error_rates(xe, ye, pe, vc, wc, vd, 0.0))
    h = 1e-7
    J = np.array([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(3)]).T
    return np.linalg.eigvals(J[1:, 1:])


def test_k3_equal_2_sqrt_k2_is_critically_damped():
    k2, vd = 4.0, 0.5
    lam = _lateral_eigs(k2, 2 * np.sqrt(k2), vd)
    # double real pole at -k3 vd / 2 = -sqrt(k2) vd (to the accuracy of the finite-difference Jacobian)
    assert np.allclose(lam, -np.sqrt(k2) * vd, atol=1e-3)
    under = _lateral_eigs(k2, np.sqrt(k2), vd)
    assert np.max(np.abs(under.imag)) > 0.1  # a smaller k3 oscillates
    over = _lateral_eigs(k2, 4 * np.sqrt(k2), vd)
    assert np.all(np.abs(over.imag) < 1e-9) and abs(over[0] - over[1]) > 0.5


def test_compensation_lowers_tracking_rmse_and_command_rate_is_the_derivative():
    outcome = run_scenario(load_scenario(CONFIG, ["sim.duration=10.0"]))
    m = outcome.metrics
    assert m["compensated.position_rmse"][0] < m["uncompensated.position_rmse"][0]
    assert m["compensated.v_rmse"][0] < 0.5 * m["uncompensated.v_rmse"][0]
    # the Kanayama block's Theta_c' is the time derivative of its Theta_c (between the step's jumps)
    res = outcome.results["compensated"]
    t, cmd, rate = res.time, res["velocity_command"][0], res["velocity_command_rate"][0]
    keep = (t > 1.0) & (t < 5.9)
    numeric = np.gradient(cmd[:, 0], t)[keep]
    assert np.sqrt(np.mean((numeric - rate[keep, 0]) ** 2)) < 0.05 * np.sqrt(np.mean(rate[keep, 0] ** 2)) + 1e-3


def assert_fused_equals_python(doc: dict, duration: float, run_indices, seed: int) -> None:
    """The closed_loop document ``doc``, cut to ``duration``, takes the fused path and equals the Python one bit for bit."""
    runs = {}
    for path in ("fused", "python"):
        d = copy.deepcopy(doc)
        d["sim"] = {**d["sim"], "duration": duration}
        d["path"] = path
        runs[path] = compose(d).run(run_indices, seed)
    assert runs["fused"].meta["path"] == "fused"
    assert runs["fused"].equals(runs["python"])


@pytest.mark.slow
def test_tracking_loop_fused_equals_python_bitwise():
    scenario = load_scenario(CONFIG)
    assert_fused_equals_python(Loop().document(scenario.config, "compensated"), 1.0, [0, 1], 2)
