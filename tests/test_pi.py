"""Discrete PI (seed 001 eqs. 11-16, corrected) and direct-synthesis tuning."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.control.pi import PIController, direct_synthesis
from wheelsim.models.motor import SEED001_LEFT_MOTOR, MotorPlant
from wheelsim.sim import Simulator

M = SEED001_LEFT_MOTOR


def hand_pi(errors, kp, ti, ts, limit=np.inf, integrate_when_saturated=True):
    """The corrected eq. 13 written out: u_i[n] = u_i[n-1] + K_p T_s e[n] / T_I, u = sat(K_p e + u_i)."""
    ui = 0.0
    out = []
    for e in errors:
        ui = ui + kp * ts * e / ti
        out.append(min(max(kp * e + ui, -limit), limit))
    return np.array(out)


def drive(pi, errors, batch=1):
    """Feed an error sequence (T, B, C) or (T,) through PIController.step; return (T, B, C)."""
    errors = np.asarray(errors, float)
    if errors.ndim == 1:
        errors = np.broadcast_to(errors[:, None, None], (len(errors), batch, len(pi.channels)))
    pi.reset(errors.shape[1])
    return np.array([pi.step(e, np.zeros_like(e)) for e in errors])


def test_unsaturated_output_is_corrected_eq13():
    rng = np.random.default_rng(1)
    errors = rng.normal(size=200)
    kp, ti, ts = 0.7, 0.45, 0.05
    pi = PIController(kp, ti, ts, limit=np.inf, channels=("w",))
    got = drive(pi, errors)[:, 0, 0]
    np.testing.assert_allclose(got, hand_pi(errors, kp, ti, ts), rtol=1e-12, atol=1e-12)
    # the uncorrected form u_i += K_p T_s (e[n] - e[n-1]) / T_I would differ
    wrong = kp * errors + kp * ts * errors / ti
    assert not np.allclose(got, wrong)


def test_error_is_reference_minus_measurement():
    pi = PIController(2.0, 1.0, 0.1, channels=("a", "b"))
    pi.reset(1)
    u = pi.step(np.array([[3.0, 1.0]]), np.array([[1.0, 2.0]]))
    # e = (2, -1): u = K_p e + K_p T_s e / T_I = 2 e + 0.2 e
    np.testing.assert_allclose(u, [[4.4, -2.2]], rtol=1e-14)


def test_per_run_and_per_channel_gains():
    rng = np.random.default_rng(2)
    kp = np.array([[0.5, 1.0], [2.0, 3.0], [0.1, 0.2]])
    ti = np.array([[0.3, 0.6], [1.0, 2.0], [0.05, 0.5]])
    errors = rng.normal(size=(50, 3, 2))
    pi = PIController(kp, ti, 0.01)
    got = drive(pi, errors)
    for b in range(3):
        for c in range(2):
            np.testing.assert_allclose(got[:, b, c], hand_pi(errors[:, b, c], kp[b, c], ti[b, c], 0.01), rtol=1e-12)


@pytest.mark.parametrize("anti_windup", [False, True])
def test_saturated_output_never_exceeds_limit(anti_windup):
    rng = np.random.default_rng(3)
    errors = 20 * rng.normal(size=(500, 4, 2))
    limit = np.array([1.0, 2.5])
    pi = PIController(1.5, 0.2, 0.01, limit=limit, anti_windup=anti_windup)
    got = drive(pi, errors)
    assert np.all(np.abs(got) <= limit + 0.0)
    assert np.any(np.abs(got) == limit)  # the limit is actually reached
    if not anti_windup:
        # without anti-windup the output is the clipped unsaturated law
        for b in range(4):
            for c in range(2):
                np.testing.assert_allclose(
                    got[:, b, c], hand_pi(errors[:, b, c], 1.5, 0.2, 0.01, limit=limit[c]), rtol=1e-12, atol=1e-12
                )


def test_anti_windup_leaves_saturation_when_the_error_changes_sign():
    """Long positive error, then a small negative one: with conditional integration the very first
    negative-error sample is below the limit; without it the wound-up integral keeps it saturated."""
    kp, ti, ts, lim = 1.0, 0.5, 0.01, 1.0
    errors = np.concatenate([np.full(500, 5.0), np.full(2000, -0.2)])
    with_aw = drive(PIController(kp, ti, ts, limit=lim, anti_windup=True, channels=("w",)), errors)[:, 0, 0]
    no_aw = drive(PIController(kp, ti, ts, limit=lim, anti_windup=False, channels=("w",)), errors)[:, 0, 0]
    assert np.all(with_aw[:500] == lim) and np.all(no_aw[:500] == lim)
    assert with_aw[500] < lim
    # conditional integration: K_p e = 5 > lim from the first sample, so u_i never left 0, and the
    # first negative sample gives u = K_p e + K_p T_s e / T_I exactly
    assert with_aw[500] == pytest.approx(-0.2 * kp - kp * ts * 0.2 / ti, rel=1e-12)
    # without anti-windup the integral is 500 * K_p T_s 5 / T_I = 50: it takes
    # (50 - lim - 0.2 K_p) / (K_p T_s 0.2 / T_I) ~ 12 200 samples of -0.2 to unwind; still saturated here
    assert np.all(no_aw[500:] == lim)
    # hand computation of the unwinding time for a shorter saturation (e = -0.3 afterwards)
    errors = np.concatenate([np.full(20, 5.0), np.full(2000, -0.3)])
    no_aw = drive(PIController(kp, ti, ts, limit=lim, anti_windup=False, channels=("w",)), errors)[:, 0, 0]
    ui0 = 20 * kp * ts * 5.0 / ti  # 2.0
    # n-th negative sample (n = 1, 2, ...): u = -0.3 kp + ui0 - n kp ts 0.3 / ti; first n with u < lim
    n_leave = int(np.floor((ui0 - 0.3 * kp - lim) / (kp * ts * 0.3 / ti))) + 1  # 117, not a tie
    leave = np.flatnonzero(no_aw[20:] < lim)[0] + 1
    assert leave == n_leave


def test_anti_windup_property_random_sequences():
    """For any error sequence: whenever the output sat at +limit (-limit) and the error turns
    negative (positive), the next output is strictly inside the limits (integral never wound up)."""
    rng = np.random.default_rng(4)
    lim = 2.0
    for _ in range(20):
        errors = rng.choice([-1, 1], size=300) * rng.exponential(3.0, size=300)
        u = drive(PIController(0.8, 0.1, 0.02, limit=lim, anti_windup=True, channels=("w",)), errors)[:, 0, 0]
        for n in range(1, len(u)):
            if u[n - 1] == lim and errors[n] < 0:
                assert u[n] < lim
            if u[n - 1] == -lim and errors[n] > 0:
                assert u[n] > -lim


def test_direct_synthesis_formula():
    kp, ti = direct_synthesis(2.0, 0.6, 0.3)
    assert kp == pytest.approx(0.6 / (2.0 * 0.3), rel=1e-15)
    assert ti == 0.6
    for bad in [(0.0, 1, 1), (1, -1, 1), (1, 1, 0)]:
        with pytest.raises(ValueError):
            direct_synthesis(*bad)
    with pytest.raises(ValueError):
        PIController(1.0, 0.0, 0.01)


class _Speed:
    """Ideal speed sensor of the motor plant."""

    inputs = ("state",)

    def __init__(self, period):
        from wheelsim.sim.protocols import SignalSpec

        self.name, self.period, self.latency = "speed_sensor", period, 0.0
        self.outputs = {"speed": SignalSpec((1,), "rad/s", ("w",))}

    def reset(self, batch, rngs=None):
        return {"speed": np.zeros((batch, 1))}

    def update(self, t, state, bus):
        return {"speed": state[:, :1].copy()}


def motor_loop(blocks, reference, tc, ts=1e-3, duration=5.0, anti_windup=True, limit=None):
    k, T = M.dc_gain, M.time_constant
    kp, ti = direct_synthesis(k, T, tc)
    pi = PIController(kp, ti, ts, limit=M.voltage_limit if limit is None else limit, reference="ref",
                      measurement="speed", output="voltage", channels=("w",), anti_windup=anti_windup)
    ref = reference if callable(reference) else (lambda t: [reference])
    sim = Simulator(MotorPlant(M), [blocks.Schedule("ref", ref, ts), _Speed(ts), pi], dt=1e-3,
                    duration=duration, record_period=0.01)
    return sim.run()


@pytest.mark.parametrize("tc", [0.2, 1.0])
def test_direct_synthesis_closed_loop_is_first_order(blocks, tc):
    """k/(Ts+1) under DS-PI: loop gain 1/(T_c s), closed loop 1/(T_c s + 1)."""
    r = 5.0
    res = motor_loop(blocks, r, tc, duration=5 * tc)
    w = res["state.speed"][0]
    expected = r * (1 - np.exp(-res.time / tc))
    assert np.max(np.abs(w - expected)) < 0.02 * r
    # voltage stayed inside the limit, so the linear analysis applies
    assert np.max(np.abs(res["voltage"])) < M.voltage_limit
    # and a much slower design is visibly slower: the closed form is discriminating
    assert np.max(np.abs(w - r * (1 - np.exp(-res.time / (2 * tc))))) > 0.05 * r


def test_closed_loop_recovery_with_and_without_anti_windup(blocks):
    """Reference far above the top speed for 3 s, then 5 rad/s. With anti-windup the voltage leaves
    saturation at the first PI sample after the drop; without it, only after the integral unwinds."""
    k_top = M.dc_gain * M.voltage_limit
    ref = lambda t: [1.5 * k_top if t < 3.0 else 5.0]

    def leave_time(anti_windup):
        res = motor_loop(blocks, ref, 0.5, ts=0.01, duration=10.0, anti_windup=anti_windup)
        u = res["voltage"][0, :, 0]
        assert np.all(u <= M.voltage_limit)
        after = np.flatnonzero((res.time >= 3.0) & (u < M.voltage_limit))
        return res.time[after[0]], res

    t_aw, res_aw = leave_time(True)
    t_no, _ = leave_time(False)
    assert t_aw == pytest.approx(3.0, abs=1e-9)
    assert t_no > 3.5
    # with anti-windup the speed then settles on the new reference (the frozen integral leaves a
    # transient in the cancelled plant mode, time constant T = 0.63 s, hence the 7 s wait)
    assert res_aw["state.speed"][0, -1] == pytest.approx(5.0, abs=0.01)
