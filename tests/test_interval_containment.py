"""Containment of the four interval-observer designs (seed 002, REFERENCES.md): lower <= x <= upper.

Property test over random stable systems of 2-6 states, continuous and discrete time; the truth is
simulated exactly (zero-order hold over sub-steps, so a sine or a step is a legitimate signal inside
the bounds), with disturbances that are constants, steps, sines and bang-bang at the bounds (slow,
and fast enough to switch inside a sample), measurement noise of the same kinds, and initial states
inside the initial box (corners included). Every example runs a batch of RUNS simulated runs through
every design that can be built and checks every step with no tolerance (the kernel rounds outward);
the simulated runs are counted: >= 1000 in all.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from wheelsim.estimation.interval import (
    DesignError,
    bank_observer,
    cooperative_gain,
    cooperative_observer,
    tnl_observer,
    transformation_observer,
)
from wheelsim.estimation.interval.gains import is_metzler

RUNS = 64
STEPS = 120
SUB = 3
TOTAL_RUNS = []


def signal(kind: np.ndarray, lo, hi, t, phase, freq, level, switch):
    """(runs, k) values at time t of each run's signal kind: 0 constant, 1 step, 2 sine, 3 bang-bang, 4 fast bang-bang."""
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    const = mid + half * level
    step = np.where(t >= switch, mid + half * level, mid - half * level)
    sine = mid + half * np.sin(freq * t + phase)
    bang = np.where(np.sin(freq * t + phase) >= 0, hi, lo)
    fast = np.where(np.sin(997.0 * freq * t + phase) >= 0, hi, lo)  # switches between sub-steps
    out = np.choose(kind, [const, step, sine, bang, fast])
    return np.clip(out, lo, hi)


def random_signals(rng, runs, k):
    return {"kind": rng.integers(0, 5, (runs, k)), "phase": rng.uniform(0, 6.3, (runs, k)),
                "freq": rng.uniform(0.5, 40.0, (runs, k)), "level": rng.uniform(-1, 1, (runs, k)),
                "switch": rng.uniform(0.0, 1.0, (runs, k))}


def run_designs(A, B, C, D, wb, vb, box, dt, time, observers, rng):
    """Simulate RUNS runs exactly and step every observer; return the worst margin per observer."""
    n, m, q, p = A.shape[0], B.shape[1], D.shape[1], C.shape[0]
    if time == "continuous":
        h = dt / SUB
        big = np.zeros((n + m + q, n + m + q))
        big[:n, :n], big[:n, n:n + m], big[:n, n + m:] = A * h, B * h, D * h
        e = expm(big)
        Ad, Bd, Dd, sub = e[:n, :n], e[:n, n:n + m], e[:n, n + m:], SUB
    else:
        Ad, Bd, Dd, sub, h = A, B, D, 1, dt
    x = rng.uniform(box[0], box[1], (RUNS, n))
    corners = rng.integers(0, 2, (RUNS // 3, n))
    x[: RUNS // 3] = np.where(corners == 1, box[1], box[0])
    ws, vs = random_signals(rng, RUNS, q), random_signals(rng, RUNS, p)
    ucoef = rng.normal(size=(RUNS, m))
    worst = {name: np.inf for name in observers}
    for k in range(STEPS):
        t = k * dt
        u = ucoef * np.cos(3.0 * t)
        v = signal(vs["kind"], -vb, vb, t, vs["phase"], vs["freq"], vs["level"], vs["switch"])
        y = x @ C.T + v
        for name, obs in observers.items():
            lo, hi = obs.step(u, y)
            worst[name] = min(worst[name], float(np.min(x - lo)), float(np.min(hi - x)))
            assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
        for s in range(sub):
            w = signal(ws["kind"], -wb, wb, t + s * h, ws["phase"], ws["freq"], ws["level"], ws["switch"])
            x = x @ Ad.T + u @ Bd.T + w @ Dd.T
    return worst


@st.composite
def systems(draw):
    n = draw(st.integers(2, 6))
    p = draw(st.integers(1, min(2, n)))
    time = draw(st.sampled_from(["continuous", "discrete"]))
    seed = draw(st.integers(0, 2**31 - 1))
    return n, p, time, seed


@settings(max_examples=16, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(systems())
def test_every_design_contains_the_truth(case):
    n, p, time, seed = case
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    if time == "continuous":
        A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.2, 2.0)) * np.eye(n)
        dt = 0.01
    else:
        A *= rng.uniform(0.3, 0.95) / np.max(np.abs(np.linalg.eigvals(A)))
        dt = 1.0
    q = rng.integers(1, 3)
    B, D = rng.normal(size=(n, 1)), rng.normal(size=(n, q))
    C = rng.normal(size=(p, n))
    if rng.uniform() < 0.5:  # unit-row outputs as often as generic ones
        C = np.eye(n)[rng.choice(n, p, replace=False)] * rng.uniform(0.5, 2.0, (p, 1))
    wb, vb = rng.uniform(0.05, 1.0, q), rng.uniform(0.01, 0.3, p)
    half = rng.uniform(0.1, 2.0, n)
    box = np.array([-half, half]) + rng.normal(size=n)
    if time == "continuous":
        poles = -np.linspace(1.0, 3.0, n) * (1.0 + abs(np.max(np.linalg.eigvals(A).real)))
    else:
        poles = np.linspace(0.2, 0.6, n)
    args = (A, B, C, D, wb, vb, box, dt, time)
    observers = {}
    try:
        observers["cooperative"] = cooperative_observer(*args)
    except DesignError as err:
        assert "no gain L" in str(err)
    for name, build in [("transformation", lambda: transformation_observer(*args, poles=poles)),
                        ("tnl", lambda: tnl_observer(*args, poles=poles)),
                        ("bank", lambda: bank_observer(*args, poles=poles, search_iterations=15))]:
        try:
            observers[name] = build()
        except DesignError:
            continue  # an ill-conditioned random design: the builder refuses it, which is allowed
    assert "transformation" in observers or "bank" in observers or n > 4
    worst = run_designs(A, B, C, D, wb, vb, box, dt, time, observers, rng)
    TOTAL_RUNS.append(RUNS)  # simulated runs, each checked by every design built
    bad = {k: v for k, v in worst.items() if v < 0}
    assert not bad, f"containment violated: {bad}"


def test_property_test_ran_enough_runs():
    """Runs after the property test in file order: at least 1000 simulated runs were checked."""
    if not TOTAL_RUNS:
        pytest.skip("property test not run in this session")
    assert sum(TOTAL_RUNS) >= 1000


def test_cooperative_gain_is_metzler_hurwitz_and_infeasible_case_is_named():
    A = np.array([[-1.0, 2.0], [-3.0, -1.0]])
    C = np.array([[1.0, 0.0]])
    L = cooperative_gain(A, C)
    M = A - L @ C
    assert is_metzler(M) and np.max(np.linalg.eigvals(M).real) < 0
    robot = np.array([[-2.46, 0.0, 1.0], [0.0, -3.0, 0.0], [0.0, 0.0, 0.0]])
    with pytest.raises(DesignError, match="state 3 is not measured"):
        cooperative_gain(robot, np.eye(3)[:2])


def test_transformation_solves_sylvester_and_places_the_poles():
    A = np.array([[-2.46, 0.0, 1.0], [0.0, -3.0, 0.0], [0.0, 0.0, 0.0]])
    C = np.eye(3)[:2]
    obs = transformation_observer(A, np.zeros((3, 1)), C, np.eye(3)[:, 1:], [0.2, 0.5], [0.01, 0.01],
                                  [[-1] * 3, [1] * 3], 1.0, time="discrete", poles=[0.5, 0.6, 0.7])
    m = obs.members[0]
    P = np.linalg.inv(m.S)
    # P (A - L C) = R P with L = P^-1 Q, and R diagonal with the placed poles
    assert np.allclose(P @ (A - m.gain @ C), m.R @ P, atol=1e-10)
    assert np.allclose(np.sort(np.diag(m.R)), [0.5, 0.6, 0.7])


def test_a_runs_bounds_do_not_depend_on_its_batch():
    """Batched stepping: run b of a batch of 3 gives the bits of the same run stepped alone."""
    A = np.array([[-1.0, 0.5], [0.2, -2.0]])
    args = (A, np.array([[1.0], [0.0]]), np.array([[1.0, 0.0]]), np.eye(2), [0.1, 0.2], [0.05], [[-1, -1], [1, 1]], 0.01)
    batch = transformation_observer(*args, poles=[-3.0, -4.0])
    single = transformation_observer(*args, poles=[-3.0, -4.0])
    rng = np.random.default_rng(1)
    for _ in range(50):
        u, y = rng.normal(size=(3, 1)), rng.normal(size=(3, 1))
        lo, hi = batch.step(u, y)
        lo1, hi1 = single.step(u[1:2], y[1:2])
        assert np.array_equal(lo[1], lo1[0]) and np.array_equal(hi[1], hi1[0])


def test_disturbance_parts_of_a_sign_changing_entry_bound_the_exact_integrals():
    """∫(H e^{As} D)^± ds where the entry changes sign inside the sample: never below scipy's quad, and tight.

    (A composite Gauss-Legendre quadrature of the kinked (.)^+ fell short by up to 1e-5 of the integral.)
    """
    from scipy.integrate import quad

    from wheelsim.estimation.interval._sampling import disturbance_parts, sample_system

    A, dt = np.diag([-1.0, -50.0]), 0.05
    system = sample_system(A, np.zeros((2, 1)), np.eye(2), np.ones((2, 1)), dt)
    for s0 in np.linspace(0.11, 0.89, 9) * dt:
        H = np.array([[np.exp(-49.0 * s0), -1.0]])  # H e^{As} D = e^{-49 s0} e^{-s} - e^{-50 s}: zero at s0
        f = lambda s: np.exp(-49.0 * s0 - s) - np.exp(-50.0 * s)  # noqa: E731
        exact_p = quad(lambda s: max(f(s), 0.0), 0, dt, points=[s0], epsabs=1e-17, epsrel=1e-13)[0]
        exact_n = quad(lambda s: max(-f(s), 0.0), 0, dt, points=[s0], epsabs=1e-17, epsrel=1e-13)[0]
        gp, gn = disturbance_parts(system, H)
        total = exact_p + exact_n
        assert exact_p <= gp[0, 0] <= exact_p + 1e-9 * total and exact_n <= gn[0, 0] <= exact_n + 1e-9 * total
