"""Disturbance-compensated LQR law (seed 000 eqs. 22-26) with the ESO/GPI observer: the law, the
closed-loop error equation, tracking against an uncompensated baseline, saturation, the engine."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from scipy.linalg import expm

from wheelsim.control.disturbance_rejection import DisturbanceRejectionController
from wheelsim.control.lqr import lqr_gains
from wheelsim.estimation.eso import ExtendedStateObserver
from wheelsim.models.signature import DERIV_SIGNATURE
from wheelsim.sim import SignalSpec, Simulator

T = 1e-3
G = np.array([[2.0, 0.3, 0.0], [-0.2, 1.5, 0.1], [0.1, 0.0, 3.0]])  # coupled, known M_d^-1 B0
C0 = np.array([3.0, -2.0, 1.0])  # disturbance f = c0 + c1 t + a sin(nu t)
C1 = np.array([1.0, 0.5, -1.0])
AMP = np.array([2.0, 1.0, 1.5])
NU = 3.0
KP, KD = lqr_gains(400.0, 10.0, 1.0)  # K_p = 20, K_d = sqrt(50)


def disturbance(t, c0=C0, c1=C1, amp=AMP):
    return c0 + c1 * t + amp * np.sin(NU * t)


def reference(t):
    """q_d, q_d', q_d'' (3,) each."""
    w = np.array([1.0, 0.7, 0.5])
    a = np.array([0.5, 0.3, 0.2])
    return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


class ExactPlant:
    """q'' = f(t) + G u with u held over each sample, advanced exactly (antiderivatives of f)."""

    def __init__(self, batch=1, q0=None, c0=C0, c1=C1, amp=AMP, gain=G):
        self.q = np.zeros((batch, 3)) if q0 is None else np.array(np.broadcast_to(q0, (batch, 3)), float)
        self.v = np.zeros((batch, 3))
        self.c0, self.c1, self.amp, self.gain = c0, c1, amp, gain

    def F1(self, t):
        return self.c0 * t + self.c1 * t**2 / 2 - self.amp / NU * np.cos(NU * t)

    def F2(self, t):
        return self.c0 * t**2 / 2 + self.c1 * t**3 / 6 - self.amp / NU**2 * np.sin(NU * t)

    def advance(self, t0, u):
        t1 = t0 + T
        gu = np.einsum("ij,bj->bi", self.gain, u)
        self.q = self.q + self.v * T + gu * T**2 / 2 + self.F2(t1) - self.F2(t0) - self.F1(t0) * T
        self.v = self.v + gu * T + self.F1(t1) - self.F1(t0)


def closed_loop(ctrl, obs=None, n_steps=4000, plant=None, feed_command=False, oracle=None,
                feed_reference_acceleration=(True, True), ref=reference):
    """Run observer + controller on the exact plant; returns a dict of (K, B, 3) histories.

    The observer gets e[k] and the input APPLIED over the last sample (or the command, with
    ``feed_command``), with the reference acceleration held over that sample.
    ``feed_reference_acceleration`` says whether the (law, observer) get q_d'' (else zero), as the
    engine wiring would with ``reference_acceleration=None``.
    """
    law_ff, obs_ff = feed_reference_acceleration
    plant = plant or ExactPlant()
    batch = plant.q.shape[0]
    ctrl.reset(batch)
    if obs is not None:
        obs.reset(batch)
    hist = {k: [] for k in ("e", "edot", "fhat", "f", "u", "uc", "eddot")}
    u_prev = np.zeros((batch, 3))
    a_prev = np.zeros((batch, 3))
    for k in range(n_steps):
        t = k * T
        qd, qd_dot, qd_dd = ref(t)
        e = plant.q - qd
        edot = plant.v - qd_dot
        f = disturbance(t, plant.c0, plant.c1, plant.amp)
        if obs is not None:
            if k == 0:
                obs.initialize(e)
                obs.step(e, u_prev, predict=False)
            else:
                obs.step(e, u_prev, a_prev)
            fhat = obs.disturbance
            e_used, edot_used = (obs.error, obs.error_rate) if ctrl.error_source == "observer" else (e, edot)
        else:
            fhat = None if oracle is None else oracle(t, f)
            e_used, edot_used = e, edot
        u = ctrl.step(e_used, edot_used, fhat, np.broadcast_to(qd_dd, (batch, 3)) if law_ff else None)
        uc = ctrl.command
        # e'' just after the sample (u applied, f and q_d'' at t_k)
        eddot = f + np.einsum("ij,bj->bi", plant.gain, u) - qd_dd
        for name, val in (("e", e), ("edot", edot), ("fhat", fhat if fhat is not None else np.zeros_like(e)),
                          ("f", np.broadcast_to(f, e.shape)), ("u", u), ("uc", uc), ("eddot", eddot)):
            hist[name].append(np.array(val, dtype=float))
        plant.advance(t, u)
        u_prev = uc if feed_command else u
        a_prev = -np.broadcast_to(qd_dd, (batch, 3)) * obs_ff
    return {k: np.array(v) for k, v in hist.items()}


def rms(x):
    return float(np.sqrt(np.mean(x**2)))


# ---------------------------------------------------------------- the law
def test_law_solves_g_u_equals_virtual_input_with_sign_e_is_q_minus_qd():
    rng = np.random.default_rng(0)
    kp, kd = np.array([4.0, 9.0, 16.0]), np.array([3.0, 4.0, 5.0])
    ctrl = DisturbanceRejectionController(kp, kd, G, T, error_source="measured")
    ctrl.reset(4)
    e, ed, fh, acc = (rng.normal(size=(4, 3)) for _ in range(4))
    u = ctrl.step(e, ed, fh, acc)
    v = acc - fh - kp * e - kd * ed  # seed 000 eq. 25 with q_d'' feed-forward
    np.testing.assert_allclose(np.einsum("ij,bj->bi", G, u), v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u, np.linalg.solve(G, v.T).T, rtol=1e-12, atol=1e-12)
    # e = q - q_d > 0 (robot ahead of the reference) commands a negative acceleration
    ctrl1 = DisturbanceRejectionController(5.0, 2.0, 1.0, T, error_source="measured", observer=None)
    ctrl1.reset(1)
    assert np.all(ctrl1.step(np.ones((1, 3)), np.zeros((1, 3))) == -5.0)
    # a gain passed to step overrides the fixed one, and per-run gains work
    G2 = G + 0.5 * np.eye(3)
    u_over = ctrl.step(e, ed, fh, acc, input_gain=G2)
    np.testing.assert_allclose(np.einsum("ij,bj->bi", G2, u_over), v, rtol=1e-12, atol=1e-12)
    per_run = np.stack([G, G2, G, G2])
    ctrl2 = DisturbanceRejectionController(kp, kd, per_run, T, error_source="measured")
    ctrl2.reset(4)
    u2 = ctrl2.step(e, ed, fh, acc)
    np.testing.assert_allclose(np.einsum("bij,bj->bi", per_run, u2), v, rtol=1e-12, atol=1e-12)


def test_law_batched_equals_single_bitwise():
    rng = np.random.default_rng(1)
    kp = rng.uniform(1, 30, size=(5, 3))
    kd = rng.uniform(1, 10, size=(5, 3))
    gains = rng.normal(size=(5, 3, 3)) + 3 * np.eye(3)
    args = [rng.normal(size=(5, 3)) for _ in range(4)]
    ctrl = DisturbanceRejectionController(kp, kd, gains, T, limit=1.0, error_source="measured")
    ctrl.reset(5)
    u = ctrl.step(*args)
    for b in range(5):
        one = DisturbanceRejectionController(kp[b], kd[b], gains[b], T, limit=1.0, error_source="measured")
        one.reset(1)
        assert np.array_equal(one.step(*(a[b : b + 1] for a in args)), u[b : b + 1])


# ---------------------------------------------------------------- closed loop
def test_error_dynamics_obey_eq26_with_an_exact_estimate():
    """No saturation, f^ = f + delta (oracle): e'' + K_d e' + K_p e = f~ = -delta at every sample."""
    rng = np.random.default_rng(2)
    ctrl = DisturbanceRejectionController(KP, KD, G, T, error_source="measured", observer=None)
    deltas = {}

    def oracle(t, f):
        deltas[t] = rng.normal(size=3) * 0.1
        return (f + deltas[t])[None, :]

    h = closed_loop(ctrl, n_steps=500, plant=ExactPlant(q0=[0.2, -0.1, 0.05]), oracle=oracle)
    ftil = -np.array([deltas[k * T] for k in range(500)])[:, None, :]
    lhs = h["eddot"] + KD * h["edot"] + KP * h["e"]
    np.testing.assert_allclose(lhs, ftil, atol=1e-11)


def test_exact_estimate_gives_the_lqr_double_integrator_response():
    """With f^ = f(t_k) the sampled loop follows e'' + K_d e' + K_p e = 0 to O(T)."""
    ctrl = DisturbanceRejectionController(KP, KD, G, T, error_source="measured", observer=None)
    e0 = np.array([0.2, -0.1, 0.05])
    h = closed_loop(ctrl, n_steps=2000, plant=ExactPlant(q0=e0), oracle=lambda t, f: f[None, :])
    qd0, qd_dot0, _ = reference(0.0)
    x0 = np.stack([e0 - qd0, -qd_dot0])  # e(0) = q(0) - q_d(0), e'(0) = 0 - q_d'(0)
    Acl = np.array([[0.0, 1.0], [-KP, -KD]])
    t = np.arange(2000) * T
    want = np.array([(expm(Acl * tk) @ x0)[0] for tk in t])
    err = np.abs(h["e"][:, 0, :] - want).max()
    assert err < 20 * T * np.abs(x0).max()
    assert np.abs(h["e"][-1]).max() < 1e-3


@pytest.mark.parametrize("error_source", ["observer", "measured"])
def test_compensation_beats_the_uncompensated_lqr(error_source):
    ctrl = DisturbanceRejectionController(KP, KD, G, T, error_source=error_source)
    obs = ExtendedStateObserver(2, [40.0, 40.0, 50.0], G, T)
    h = closed_loop(ctrl, obs, n_steps=5000)
    baseline = DisturbanceRejectionController(KP, KD, G, T, error_source="measured", observer=None)
    base = closed_loop(baseline, n_steps=5000)
    tail = slice(2500, None)
    ours, theirs = rms(h["e"][tail]), rms(base["e"][tail])
    assert ours < 0.03 * theirs, (ours, theirs)
    # the estimate is the plant-side disturbance (q_d'' fed to both observer and law)
    assert rms(h["fhat"][tail] - h["f"][tail]) < 0.05 * rms(h["f"][tail])


def test_feedforward_must_be_paired_with_the_observer():
    """Both with q_d'' (default), or neither (seed's literal eq. 25): tracking; mixed: worse."""
    def run(law_ff, observer_ff):
        signal = "reference_acceleration"
        ctrl = DisturbanceRejectionController(KP, KD, G, T, reference_acceleration=signal if law_ff else None)
        obs = ExtendedStateObserver(2, 40.0, G, T, reference_acceleration=signal if observer_ff else None)
        h = closed_loop(ctrl, obs, feed_reference_acceleration=(law_ff, observer_ff))
        return rms(h["e"][2000:])

    paired, literal = run(True, True), run(False, False)
    mixed = min(run(True, False), run(False, True))
    assert paired < 2.5e-3 and literal < 2.5e-3
    # mixed, the law is left with an uncompensated +-q_d'' (the observer counts it as input)
    assert mixed > 3 * max(paired, literal)


def test_saturation_limits_the_applied_voltage_and_loop_recovers():
    limit = np.array([4.0, 4.0, 3.5])
    ctrl = DisturbanceRejectionController(KP, KD, G, T, limit=limit)
    obs = ExtendedStateObserver(2, 40.0, G, T)
    # a bounded disturbance (no ramp) so that the steady state needs less than the limit
    h = closed_loop(ctrl, obs, n_steps=5000, plant=ExactPlant(q0=[1.0, -1.0, 0.8], c1=np.zeros(3)))
    assert np.all(np.abs(h["u"]) <= limit)
    assert np.any(np.abs(h["uc"]) > 2 * limit)  # it did saturate
    saturated = np.any(np.abs(h["uc"]) > limit, axis=(1, 2))
    assert saturated[:50].all() and not saturated[-1000:].any()
    assert np.abs(h["e"][-500:]).max() < 5e-3


def test_observer_must_be_fed_the_applied_not_the_commanded_input():
    """Constant f and a still reference: the p = 1 model is exact, so fed the APPLIED voltage the
    estimate is exact even while saturated; fed the command it reads G (u - u_c) as disturbance."""
    limit = 3.0

    def still(t):
        return np.zeros(3), np.zeros(3), np.zeros(3)

    def run(feed_command):
        return closed_loop(
            DisturbanceRejectionController(KP, KD, G, T, limit=limit), ExtendedStateObserver(1, 60.0, G, T),
            n_steps=1500, plant=ExactPlant(q0=[1.0, -1.0, 0.8], c1=np.zeros(3), amp=np.zeros(3)),
            feed_command=feed_command, ref=still,
        )

    applied, command = run(False), run(True)
    window = slice(350, 600)  # the observer's initial transient is over, the voltage still saturated
    assert np.all(np.any(np.abs(applied["uc"][window]) > limit, axis=(1, 2)))
    assert np.abs(applied["fhat"] - applied["f"])[window].max() < 1e-6
    assert np.abs(command["fhat"] - command["f"])[window].min() > 1.0
    # with the applied input the loop recovers, with the command it does not
    assert np.abs(applied["e"][-100:]).max() < 0.1 * np.abs(command["e"][-100:]).max()


def test_validation():
    with pytest.raises(ValueError, match="error_source"):
        DisturbanceRejectionController(1.0, 1.0, 1.0, T, error_source="guess")
    with pytest.raises(ValueError, match="needs an observer"):
        DisturbanceRejectionController(1.0, 1.0, 1.0, T, observer=None)
    with pytest.raises(ValueError, match="singular"):
        DisturbanceRejectionController(1.0, 1.0, np.ones((3, 3)), T)
    with pytest.raises(ValueError, match="square"):
        DisturbanceRejectionController(1.0, 1.0, np.ones((3, 2)), T).reset(1)
    with pytest.raises(ValueError, match="positive"):
        DisturbanceRejectionController(0.0, 1.0, 1.0, T)
    ctrl = DisturbanceRejectionController.from_lqr(400.0, 10.0, 1.0, G, T)
    np.testing.assert_allclose((ctrl.kp, ctrl.kd), (KP, KD))


# ---------------------------------------------------------------- in the engine
@numba.cfunc(DERIV_SIGNATURE)
def disturbed_double_integrators(t, x, u, p, out):
    """q'' = c0 + c1 t + a sin(nu t) + G u on three channels; p = [G (9, row-major), c0, c1, a, nu]."""
    for i in range(3):
        out[i] = x[3 + i]
        acc = p[9 + i] + p[12 + i] * t + p[15 + i] * np.sin(p[18] * t)
        for j in range(3):
            acc += p[3 * i + j] * u[j]
        out[3 + i] = acc


class DisturbedPlant:
    name = "disturbed_double_integrators"
    state_names = ("x", "y", "theta", "vx", "vy", "omega")
    state_units = ("m", "m", "rad", "m/s", "m/s", "rad/s")
    input_signal = "voltage"
    input_size = 3
    deriv = disturbed_double_integrators

    def parameter_matrix(self, batch):
        row = np.concatenate([G.ravel(), C0, C1, AMP, [NU]])
        return np.tile(row, (batch, 1))

    def initial_state(self, batch):
        return np.tile([0.1, 0.2, -0.1, 0.0, 0.0, 0.0], (batch, 1))


class ReferenceBlock:
    inputs = ()

    def __init__(self, period):
        self.name, self.period, self.latency = "reference", period, 0.0
        self.outputs = {n: SignalSpec((3,), "", ("x", "y", "theta"))
                        for n in ("reference", "reference_velocity", "reference_acceleration")}

    def _out(self, t, batch):
        return {n: np.tile(v, (batch, 1)) for n, v in zip(self.outputs, reference(t))}

    def reset(self, batch, rngs=None):
        return self._out(0.0, batch)

    def update(self, t, state, bus):
        return self._out(t, state.shape[0])


def engine_loop(blocks, bandwidth, period=2e-3, limit=12.0):
    obs = ExtendedStateObserver(2, bandwidth, G, period)
    ctrl = DisturbanceRejectionController(KP, KD, G, period, limit=limit)
    probe = blocks.Probe("pose_measured", [0, 1, 2], period, name="pose_sensor")
    return Simulator(DisturbedPlant(), [probe, ReferenceBlock(period), obs, ctrl], dt=1e-3, duration=4.0)


def test_engine_closed_loop_tracks_and_batches_bitwise(blocks):
    w0 = np.array([[30.0, 30.0, 30.0], [40.0, 45.0, 50.0]])
    res = engine_loop(blocks, w0).run(batch=2)
    t = res.time
    qd = np.array([reference(tk)[0] for tk in t])
    err = res["state"][:, :, :3] - qd
    tail = t > 2.0
    assert np.abs(err[:, tail]).max() < 1e-2
    fhat = res["eso_disturbance"][:, tail]
    f = np.array([disturbance(tk) for tk in t[tail]])
    assert np.abs(fhat - f).max() < 0.1 * np.abs(f).max()
    assert np.all(np.abs(res["voltage"]) <= 12.0)
    single = engine_loop(blocks, w0[1]).run(batch=1, run_indices=[1])
    assert np.array_equal(single["state"][0], res["state"][1])
    assert np.array_equal(single["eso_state"][0], res["eso_state"][1])
