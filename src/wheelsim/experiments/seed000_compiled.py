"""Seed 000 closed loop compiled whole: one numba call runs every step of every run.

:func:`simulate_compiled` calls the same kernels as the engine (the omni3 event model the engine's
cfunc wraps, the CV Kalman, ESO and compensated-law kernels), inlined, so it is bitwise equal to :func:`~wheelsim.experiments.seed000_closed_loop.simulate_tracking` (tested);
:func:`simulate` is the tuner's entry point (one batched run, one cost per run).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..control.disturbance_rejection import compensated_law_run
from ..estimation.eso import eso_step_run
from ..estimation.cv_kalman import (
    cv_kalman_predict,
    cv_kalman_update,
)
from ..models.omni3 import (
    Omni3Params,
)
from .seed000_closed_loop import (
    ControllerSettings,
    Omni3EventPlant,
    TrackingSetup,
    _rows,
    build_blocks,
    omni3_event_rhs,
    simulate_tracking,
    tracking_rmse,
)


def simulate(params: Omni3Params, controller_settings_per_run: ControllerSettings, setup: TrackingSetup,
             run_indices: Sequence[int] | None = None, seed: int = 0, cost: str = "target",
             method: str = "compiled") -> np.ndarray:
    """B robots with B gain sets in ONE batched run; returns each run's tracking RMSE [m] (the tuner's cost).

    ``cost``: ``"target"`` (RMSE against the true target) or ``"reference"`` (against q_d).
    ``method``: ``"compiled"`` (default, :func:`simulate_compiled`) or ``"engine"``
    (:func:`simulate_tracking`); both give bitwise the same costs. Build per-run settings from a
    tuner population with :func:`settings_from_table`.
    """
    if method == "compiled":
        result = simulate_compiled(params, controller_settings_per_run, setup, run_indices, seed)
    elif method == "engine":
        result = simulate_tracking(params, controller_settings_per_run, setup, run_indices, seed)
    else:
        raise ValueError(f"method must be 'compiled' or 'engine', got {method!r}")
    return tracking_rmse(result, cost)


# ---------------------------------------------------------------------------------------- compiled loop
@dataclass(frozen=True)
class CompiledRun:
    """What :func:`simulate_compiled` records: time (T,), state (B, T, 9), reference and voltage (B, T, 3)."""

    time: np.ndarray
    state: np.ndarray
    reference: np.ndarray
    voltage: np.ndarray
    target_position: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return getattr(self, name)


def _predraw(seed: int, run_indices: Sequence[int], block: str, shape: tuple[int, ...], n_draws: int) -> np.ndarray:
    """(B, n_draws, *shape) standard normals: the numbers :class:`_ChunkedNormal` gives ``block``.

    A Generator's ``standard_normal`` yields the same sequence whether drawn in chunks or in one
    call (tested), so each run's stream is drawn in one call, on as many threads as numba uses
    (numpy releases the GIL while it fills an array); a run index that occurs several times (a
    tuner's common random numbers) is drawn once and copied.
    """
    from concurrent.futures import ThreadPoolExecutor

    from numba import get_num_threads

    from ..sim import run_generators

    unique, where = np.unique(np.asarray(run_indices, dtype=np.int64), return_inverse=True)
    drawn = np.empty((len(unique), n_draws) + tuple(shape))
    rngs = run_generators(seed, [int(r) for r in unique], block)

    def fill(i: int) -> None:
        rngs[i].standard_normal(out=drawn[i])

    workers = max(1, min(get_num_threads(), len(unique)))
    if workers == 1:
        for i in range(len(unique)):
            fill(i)
    else:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(fill, range(len(unique))))
    return drawn if np.array_equal(where, np.arange(len(run_indices))) else drawn[where]


@njit(cache=True)
def _rk4_step(t, x, u, p, dt, k1, k2, k3, k4, tmp):
    """One classical RK4 step of :func:`omni3_event_rhs` in place: the arithmetic of
    :func:`~wheelsim.sim.integrators.integrate_span` (method 1) term for term, with the
    right-hand side called directly instead of through a function pointer."""
    n = x.shape[0]
    omni3_event_rhs(t, x, u, p, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    omni3_event_rhs(t + 0.5 * dt, tmp, u, p, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    omni3_event_rhs(t + 0.5 * dt, tmp, u, p, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    omni3_event_rhs(t + dt, tmp, u, p, k4)
    for i in range(n):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, inline="always")
def _cv_filter_tick(first, due, z, state, covariance, process_noise, measurement_var, gain, period):
    """One tick of a constant-velocity Kalman block, for one run (leading axis 1), as the engine's
    block does it: the first tick starts from the measurement (variance = the measurement's, no
    velocity covariance); later ticks predict over ``period`` and, when ``due``, update."""
    if first:
        for a in range(state.shape[1]):
            state[0, a, 0] = z[0, a]
            covariance[0, a, 0] = measurement_var[0, a]
            covariance[0, a, 1] = 0.0
    else:
        cv_kalman_predict(state, covariance, period, process_noise)
        if due:
            cv_kalman_update(z, state, covariance, measurement_var, gain)


@njit(cache=True, parallel=True)
def _fused_loop(x0, params, n_steps, dt, bound, every,
                pose_every, pose_noise, pose_std, tgt_every, tgt_pos, tgt_noise, tgt_std,
                ctrl_every, ctrl_period, ref_mode, heading, ref_pos, ref_vel, ref_acc,
                kf_every, kf_q, kf_r, kf_p0, kind, phi, gamma, eso_gain, gain, kp, kd, limit,
                lkf_every, lkf_q, lkf_r, lkf_p0, state_rec, ref_rec, volt_rec, fail):
    """The five blocks of :func:`build_blocks` and the RK4 plant for every run, run by run (in parallel).

    Each run repeats exactly the operations of the engine path (same kernels: the omni3 event model,
    cv_kalman_*, eso_step_run, compensated_law_run; same order at a tick; RK4 and the divergence
    check as integrate_span), so its numbers are bitwise those of :func:`simulate_tracking`.
    kind: 0 observer on the pose, 1 observer on the error, 2 LKF. Every scratch array is allocated
    once per run, none per step.
    """
    n_batch, n = x0.shape
    n_obs = phi.shape[0]
    for b in prange(n_batch):
        x = x0[b].copy()
        p = params[b]
        rec = state_rec[b]
        volt = np.zeros(3)
        cmd = np.zeros(3)
        pose = np.zeros((1, 3))
        tgt = np.zeros((1, 2))
        rq = np.zeros(3)
        rq[2] = heading
        rv = np.zeros(3)
        ra = np.zeros(3)
        kf_s = np.zeros((1, 2, 2))
        kf_c = np.zeros((1, 2, 3))
        kf_g = np.zeros((1, 2, 2))
        for a in range(2):
            kf_c[0, a, 0] = kf_p0[b, a, 0]
            kf_c[0, a, 2] = kf_p0[b, a, 1]
        eso = np.zeros((3, n_obs))
        prior = np.zeros(n_obs)
        prev_acc = np.zeros(3)
        lk_s = np.zeros((1, 3, 2))
        lk_c = np.zeros((1, 3, 3))
        lk_g = np.zeros((1, 3, 2))
        for a in range(3):
            lk_c[0, a, 0] = lkf_p0[b, a, 0]
            lk_c[0, a, 2] = lkf_p0[b, a, 1]
        e = np.zeros(3)
        de = np.zeros(3)
        fh = np.zeros(3)
        mat = np.zeros((3, 3))
        rhs = np.zeros(3)
        k1 = np.empty(n)
        k2 = np.empty(n)
        k3 = np.empty(n)
        k4 = np.empty(n)
        tmp = np.empty(n)
        gain_b = gain[b]
        eso_gain_b = eso_gain[b]
        # "k % period == 0" tests kept as next-due step counters (an integer division per test and
        # step was a tenth of the loop's cost); they fire at exactly the same steps.
        pose_tick = 0
        tgt_tick = 0
        tick = 0
        next_pose = 0
        next_tgt = 0
        next_ctrl = 0
        next_kf = 0
        next_lkf = 0
        # record row out_row: reference and voltage at step k = out_row * every (= next_out), and the
        # state after the step INTO that k, i.e. one iteration earlier (row 0 is x0, set by the caller)
        next_out = 0
        out_row = 0
        k = 0
        while True:
            if k == next_pose:
                next_pose += pose_every
                for i in range(3):
                    pose[0, i] = x[i] + pose_std[i] * pose_noise[b, pose_tick, i]
                pose_tick += 1
            if k == next_tgt:
                next_tgt += tgt_every
                for i in range(2):
                    tgt[0, i] = tgt_pos[tgt_tick, i] + tgt_std * tgt_noise[b, tgt_tick, i]
                tgt_tick += 1
            if k == next_ctrl:
                next_ctrl += ctrl_every
                kf_due = tick == next_kf
                if kf_due:
                    next_kf += kf_every
                lkf_due = tick == next_lkf
                if lkf_due:
                    next_lkf += lkf_every
                # target filter -> reference
                if ref_mode == 0:
                    _cv_filter_tick(tick == 0, kf_due, tgt, kf_s, kf_c, kf_q[b:b + 1], kf_r[b:b + 1], kf_g, ctrl_period)
                    for a in range(2):
                        rq[a] = kf_s[0, a, 0]
                        rv[a] = kf_s[0, a, 1]
                else:
                    for a in range(2):
                        rq[a] = ref_pos[tick, a]
                        rv[a] = ref_vel[tick, a]
                        ra[a] = ref_acc[tick, a]
                # observer and controller
                if kind == 2:
                    _cv_filter_tick(tick == 0, lkf_due, pose, lk_s, lk_c, lkf_q[b:b + 1], lkf_r[b:b + 1], lk_g, ctrl_period)
                    for a in range(3):
                        e[a] = lk_s[0, a, 0] - rq[a]
                        de[a] = lk_s[0, a, 1] - rv[a]
                        fh[a] = 0.0
                else:
                    for a in range(3):
                        e[a] = pose[0, a] if kind == 0 else pose[0, a] - rq[a]
                    if tick == 0:
                        for a in range(3):
                            eso[a, 0] = e[a]
                        eso_step_run(eso, e, volt, prev_acc, gain_b, phi, gamma, eso_gain_b, False, prior)
                    else:
                        eso_step_run(eso, e, volt, prev_acc, gain_b, phi, gamma, eso_gain_b, True, prior)
                    if kind == 1:
                        for a in range(3):
                            prev_acc[a] = -ra[a]
                    for a in range(3):
                        if kind == 0:
                            e[a] = eso[a, 0] - rq[a]
                            de[a] = eso[a, 1] - rv[a]
                        else:
                            e[a] = eso[a, 0]
                            de[a] = eso[a, 1]
                        fh[a] = eso[a, 2]
                compensated_law_run(e, de, fh, ra, kp[b], kd[b], gain_b, limit[b], cmd, volt, mat, rhs)
                tick += 1
            if k == next_out:
                next_out += every
                for i in range(3):
                    ref_rec[b, out_row, i] = rq[i]
                    volt_rec[b, out_row, i] = volt[i]
                out_row += 1
            if k >= n_steps:
                break
            _rk4_step(k * dt, x, volt, p, dt, k1, k2, k3, k4, tmp)
            bad = False
            for i in range(n):
                if not np.isfinite(x[i]) or abs(x[i]) > bound[i]:
                    bad = True
            if bad:
                fail[b] = k + 1
                break
            if k + 1 == next_out:
                for i in range(n):
                    rec[out_row, i] = x[i]
            k += 1


def simulate_compiled(robot: Omni3Params, settings: ControllerSettings, setup: TrackingSetup,
                      run_indices: Sequence[int] | None = None, seed: int = 0) -> CompiledRun:
    """:func:`simulate_tracking` as ONE compiled loop over steps (numba, runs in parallel).

    The blocks are built and reset exactly as for the engine (their gains, noise streams and
    initial states are read from the reset blocks), then :func:`_fused_loop` repeats the engine's
    operations step by step; the recorded state, reference and voltage are bitwise the engine's
    (tests/test_seed000_loop.py). It records only those three signals: use it where only costs are
    needed (a tuner's population), and :func:`simulate_tracking` for figures and metrics.
    """
    from ..errors import SimulationDiverged
    from ..sim import run_generators, steps_of

    if run_indices is None:
        sizes = {s for s in (robot.batch_size, _rows(settings.kp), _rows(settings.bandwidth)) if s}
        if len(sizes) > 1:
            raise ValueError(f"batch sizes disagree: {sorted(sizes)}")
        run_indices = list(range(sizes.pop() if sizes else 1))
    run_indices = [int(r) for r in run_indices]
    B = len(run_indices)
    plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    blocks = build_blocks(setup, settings)
    dt = setup.dt
    n_steps = steps_of(setup.duration, dt, "duration")
    every = steps_of(setup.record_period, dt, "record_period")
    periods = [steps_of(bl.period, dt, f"{bl.name}.period") for bl in blocks]
    pose_b, tgt_b, ref_b, obs_b, ctl_b = blocks
    if not (periods[2] == periods[3] == periods[4]):
        raise ValueError("the compiled loop runs the target filter, observer and controller at one period")
    for bl in blocks:
        bl.reset(B, run_generators(seed, run_indices, bl.name))
    n_pose = n_steps // periods[0] + 1
    n_tgt = n_steps // periods[1] + 1
    n_ctrl = n_steps // periods[2] + 1
    pose_noise = _predraw(seed, run_indices, pose_b.name, (3,), n_pose)
    tgt_noise = _predraw(seed, run_indices, tgt_b.name, (2,), n_tgt)
    tgt_pos = np.ascontiguousarray(setup.target.position(np.arange(n_tgt) * periods[1] * dt))
    tc = np.arange(n_ctrl) * periods[2] * dt
    if setup.reference_mode == "exact":
        ref_pos, ref_vel, ref_acc = (np.ascontiguousarray(f(tc)) for f in (setup.target.position, setup.target.velocity, setup.target.acceleration))
        kf = None
    else:
        ref_pos = ref_vel = ref_acc = np.zeros((1, 2))
        kf = ref_b._kf
    z2 = np.zeros((B, 2, 3))
    kf_q = z2 if kf is None else kf.filter._q
    kf_r = np.zeros((B, 2)) if kf is None else kf.filter._r
    kf_p0 = np.zeros((B, 2, 2)) if kf is None else np.ascontiguousarray(kf.filter.covariance[:, :, [0, 2]])
    kf_every = 1 if kf is None else kf.measurement_every
    if settings.kind == "lkf":
        kind = 2
        lk = obs_b.filter
        lkf_q, lkf_r, lkf_p0, lkf_every = lk._q, lk._r, np.ascontiguousarray(lk.covariance[:, :, [0, 2]]), obs_b.measurement_every
        phi, gamma, eso_gain = np.eye(3), np.zeros(3), np.zeros((B, 3, 3))
        gain = ctl_b._gain
    else:
        kind = 0 if settings.observer_input == "pose" else 1
        lkf_q, lkf_r, lkf_p0, lkf_every = np.zeros((B, 3, 3)), np.zeros((B, 3)), np.zeros((B, 3, 2)), 1
        phi, gamma, eso_gain = obs_b._phi, obs_b._gamma, obs_b._gain
        gain = obs_b._input_gain
        if not np.array_equal(gain, ctl_b._gain):
            raise ValueError("observer and controller must use the same input gain")
    x0 = np.ascontiguousarray(plant.initial_state(B), dtype=float)
    params = np.ascontiguousarray(plant.event_parameter_matrix(B), dtype=float)
    n_rec = n_steps // every + 1
    state_rec = np.full((B, n_rec, 9), np.nan)
    state_rec[:, 0] = x0
    ref_rec = np.full((B, n_rec, 3), np.nan)
    volt_rec = np.full((B, n_rec, 3), np.nan)
    fail = np.full(B, -1, dtype=np.int64)
    bound = np.full(9, float(setup.divergence_bound)) if np.ndim(setup.divergence_bound) == 0 else None
    if bound is None:
        raise ValueError("the compiled loop takes one divergence bound for all states")
    def w(a):  # contiguous, writable float arrays: one compiled signature for every variant
        return np.require(np.asarray(a, dtype=float), requirements=["C", "W"])

    _fused_loop(x0, params, n_steps, dt, bound, every,
                periods[0], pose_noise, w(pose_b.std), periods[1], tgt_pos, tgt_noise, float(tgt_b.std),
                periods[2], float(setup.control_period), 0 if setup.reference_mode == "filtered" else 1,
                float(setup.heading_reference), w(ref_pos), w(ref_vel), w(ref_acc),
                int(kf_every), w(kf_q), w(kf_r), w(kf_p0), kind, w(phi), w(gamma),
                w(eso_gain), w(gain), w(ctl_b._kp), w(ctl_b._kd), w(ctl_b._lim),
                int(lkf_every), w(lkf_q), w(lkf_r), w(lkf_p0), state_rec, ref_rec, volt_rec, fail)
    if (fail >= 0).any():
        failed = np.flatnonzero(fail >= 0)
        b = int(failed[np.argmin(fail[failed])])
        raise SimulationDiverged(time=float(fail[b] * dt), batch_index=b, variable="state", value=float("nan"), bound=float(bound[0]))
    time = np.arange(n_rec) * (every * dt)
    target = setup.target.position(time)
    return CompiledRun(time, state_rec, ref_rec, volt_rec, np.broadcast_to(target, (B,) + target.shape).copy())
