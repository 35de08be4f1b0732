"""Martins tanh trajectory controller (seed 001 eq. 20) on an ideal kinematic robot, against the
closed-loop error ODE h~' = -L tanh(K L^-1 h~) integrated by scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wheelsim.control.kinematic import MartinsTanhController, WheelSpeedReference
from wheelsim.estimation.odometry import PoseSensor
from wheelsim.models.differential import UnicyclePlant, body_velocity, point_velocity
from wheelsim.planning.paths import Circle, Line
from wheelsim.sim import Simulator
from wheelsim.sim.protocols import SignalSpec

A = 0.15
GAINS = np.array([1.0, 0.8])
SATURATION = np.array([0.2, 0.3])
DURATION = 20.0

CASES = {
    # initial errors of 0.36 m: k |h~| / l > 1, so the tanh saturates and the response is not linear
    "line": (Line((0.5, 0.4), (3.5, 1.0), 0.1), (0.0, 0.0, 0.3)),
    "circle": (Circle((0.0, 0.0), 1.0, 0.2), (0.2, -0.4, -0.5)),
}


def handle_error(path, period):
    pose0 = CASES[path][1]
    ref = CASES[path][0]
    ctrl = MartinsTanhController(ref, A, GAINS, SATURATION, period)
    sim = Simulator(UnicyclePlant(pose0), [PoseSensor(period), ctrl], dt=period / 2, duration=DURATION,
                    record_period=0.02)
    res = sim.run()
    state = res["state"][0]
    h = np.column_stack([state[:, 0] + A * np.cos(state[:, 2]), state[:, 1] + A * np.sin(state[:, 2])])
    return res.time, ref.position(res.time) - h, ref


def predicted(t, e0):
    sol = solve_ivp(lambda _, e: -SATURATION * np.tanh(GAINS * e / SATURATION), (0.0, t[-1]), e0, t_eval=t,
                    rtol=1e-11, atol=1e-13)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("path", sorted(CASES))
def test_handle_error_follows_the_closed_loop_ode(path):
    errs = {}
    for period in (0.01, 0.005):
        t, err, ref = handle_error(path, period)
        expect = predicted(t, err[0])
        errs[period] = np.max(np.abs(err - expect))
        # with a zero-order hold the command is stale by up to one period: the error may differ
        # from the continuous loop by at most the distance h covers in one period
        h_speed = np.max(np.linalg.norm(ref.velocity(t), axis=-1)) + np.linalg.norm(SATURATION)
        assert errs[period] < period * h_speed, (period, errs[period])
        assert np.all(np.abs(err[-1]) < 1e-5)  # converged, as the ODE says
    # and the discrepancy is a ZOH effect: first order in the period
    assert 1.7 < errs[0.01] / errs[0.005] < 2.3


@pytest.mark.parametrize("path", sorted(CASES))
def test_prediction_is_discriminating(path):
    """A loop with other gains would be far from the simulated one (the ODE check is not vacuous)."""
    t, err, _ = handle_error(path, 0.005)
    other = solve_ivp(lambda _, e: -SATURATION * np.tanh(2 * GAINS * e / SATURATION), (0.0, t[-1]), err[0],
                      t_eval=t, rtol=1e-10).y.T
    assert np.max(np.abs(err - other)) > 0.05


def test_command_inverts_eq19():
    """A(theta) [v_ref, Omega_ref] = h_d' + L tanh(K L^-1 h~) for arbitrary poses (eq. 19 and 20)."""
    rng = np.random.default_rng(0)
    ref = Circle((0.3, -0.1), 0.7, 0.25, phase=0.4)
    ctrl = MartinsTanhController(ref, A, GAINS, SATURATION, 0.01)
    ctrl.reset(16)
    poses = np.column_stack([rng.uniform(-2, 2, 16), rng.uniform(-2, 2, 16), rng.uniform(-np.pi, np.pi, 16)])
    t = 3.7
    cmd = ctrl.command(t, poses)
    hx = np.column_stack(point_velocity(poses[:, 2], cmd[:, 0], cmd[:, 1], A))
    h = poses[:, :2] + A * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    want = ref.velocity(t) + SATURATION * np.tanh(GAINS * (ref.position(t) - h) / SATURATION)
    np.testing.assert_allclose(hx, want, rtol=1e-12, atol=1e-12)


def test_controller_rejects_singular_handle_and_bad_gains():
    ref = Line()
    with pytest.raises(ValueError):
        MartinsTanhController(ref, 0.0)
    with pytest.raises(ValueError):
        MartinsTanhController(ref, 0.1, gains=(1.0, -1.0))
    with pytest.raises(ValueError):
        MartinsTanhController(ref, 0.1, saturation=(0.0, 0.1))


def test_wheel_speed_reference_inverts_eq18():
    class Cmd:
        name, period, latency, inputs = "cmd", 0.1, 0.0, ()
        outputs = {"velocity_command": SignalSpec((2,), "", ("v", "omega"))}

        def reset(self, batch, rngs=None):
            return {"velocity_command": np.zeros((batch, 2))}

        def update(self, t, state, bus):
            return {"velocity_command": np.array([[0.3, -0.8], [-0.1, 0.5]])}

    r, d = 0.061, 0.63
    block = WheelSpeedReference(r, d, 0.1)
    bus = Cmd().update(0.0, np.zeros((2, 3)), {})
    w = block.update(0.0, np.zeros((2, 3)), bus)["wheel_speed_reference"]
    v, omega = body_velocity(w[:, 0], w[:, 1], r, r, d)
    np.testing.assert_allclose(np.column_stack([v, omega]), bus["velocity_command"], rtol=1e-12, atol=1e-15)
    # in a loop: one tick of the command is seen by the reference block in the same step
    sim = Simulator(UnicyclePlant(), [Cmd(), block], dt=0.1, duration=0.3)
    res = sim.run(batch=2)
    np.testing.assert_allclose(res["wheel_speed_reference"][:, 1], w, rtol=1e-15)
