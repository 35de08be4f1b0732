"""The seed 000 closed loop written as a naive per-step numpy loop (the peer of ``seed000.py``).

The loop is that of :func:`wheelsim.experiments.seed000_closed_loop.simulate_tracking` for the
proposed controller (GPI/ESO observer on the measured pose + the compensated law, reference from a
constant-velocity Kalman filter on the target measurements):

1. pose sensor: q + N(0, diag(sigma_p, sigma_p, sigma_theta)^2), every ``pose_period``;
2. target sensor: p_T(t) + N(0, sigma_T^2 I), every ``target_period``;
3. target filter: CV Kalman prediction every control period, Joseph update on every measurement;
4. GPI observer of order p on the measured pose (exact discrete transition Phi, Gamma, gain K);
5. compensated law u = G^-1 (q_d'' - f^ - K_p e - K_d e'), clipped to +-V_max (Gaussian
   elimination with partial pivoting, batched);
6. the omni3 plant with its force/torque pulses and eq. (7)'s switching contact radius, RK4 at dt,
   the voltage held over the step.

Every equation is rewritten here in plain numpy on (B, ...) arrays and stepped by a Python ``for``
loop over plant steps, with no numba: what one writes without a framework. Only the DESIGN
numbers are taken from the library (the blocks' gains after ``reset``, the target's sampled path,
the parameter matrix and the run's noise generators), so both simulate the same robots with the
same noise. The expressions keep the kernels' floating-point evaluation order, so the two agree
to rounding (``tests/test_seed000_benchmark_peers.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SQRT3_2 = 0.8660254037844386  # sqrt(3) / 2, as wheelsim.models.omni3
_BASE = 31  # omni3 parameter columns (robot 15 + disturbance 16)
_CONST = 15  # first column of the constant disturbance in that layout


@dataclass
class NaiveRun:
    time: np.ndarray  # (T,)
    state: np.ndarray  # (B, T, 9)
    reference: np.ndarray  # (B, T, 3)
    voltage: np.ndarray  # (B, T, 3)


# ------------------------------------------------------------------------------------------ plant
def contact_radius(phi, inner, outer):
    a = 0.375 * np.pi - phi
    s = a - 0.5 * np.pi * np.floor(a / (0.5 * np.pi))
    return np.where(s < 0.25 * np.pi, inner, outer)


def omni3_event_deriv(t, x, u, p, n_events):
    """(B, 9) derivative of the omni3 model with pulses: the cfunc's equations, column by column."""
    # the event pulses are summed into the constant disturbance (wheelsim's omni3_event_rhs)
    dxc = p[:, _BASE]
    dyc = p[:, _BASE + 1]
    dzc = p[:, _BASE + 2]
    for j in range(n_events):
        k = _BASE + 4 + 5 * j
        on_j = (t >= p[:, k]) & (t < p[:, k] + p[:, k + 1])
        dxc = np.where(on_j, dxc + p[:, k + 2], dxc)
        dyc = np.where(on_j, dyc + p[:, k + 3], dyc)
        dzc = np.where(on_j, dzc + p[:, k + 4], dzc)
    mass, inertia, r, d_in, d_out, switching = (p[:, i] for i in range(6))
    res, kt, ke, visc, rotor, vmax = (p[:, i] for i in range(6, 12))
    bw, tc, eps = p[:, 12], p[:, 13], p[:, 14]
    th, xd, yd, w = x[:, 2], x[:, 3], x[:, 4], x[:, 5]
    c = np.cos(th)
    s = np.sin(th)
    vx = c * xd + s * yd
    vy = -s * xd + c * yd
    mean = 0.5 * (d_in + d_out)
    sw = switching > 0.5
    l1 = np.where(sw, contact_radius(x[:, 6], d_in, d_out), mean)
    l2 = np.where(sw, contact_radius(x[:, 7], d_in, d_out), mean)
    l3 = np.where(sw, contact_radius(x[:, 8], d_in, d_out), mean)
    beta0 = rotor / (r * r)
    beta1 = (visc + kt * ke / res) / (r * r)
    beta2 = kt / (r * res)
    g13 = -0.5 * (l1 + l2 - 2.0 * l3)
    g23 = SQRT3_2 * (l1 - l2)
    g33 = l1 * l1 + l2 * l2 + l3 * l3
    m11 = 1.5 * beta0 + mass
    m22 = m11
    m13 = beta0 * g13
    m23 = beta0 * g23
    m33 = beta0 * g33 + inertia
    w1 = (-0.5 * vx + SQRT3_2 * vy + l1 * w) / r
    w2 = (-0.5 * vx - SQRT3_2 * vy + l2 * w) / r
    w3 = (vx + l3 * w) / r
    f1 = (bw * w1 + tc * np.tanh(w1 / eps)) / r
    f2 = (bw * w2 + tc * np.tanh(w2 / eps)) / r
    f3 = (bw * w3 + tc * np.tanh(w3 / eps)) / r
    on = (t >= p[:, 21]).astype(float)
    two_pi_t = 2.0 * np.pi * t
    dx = dxc + on * p[:, 18] + p[:, 22] * np.sin(two_pi_t * p[:, 25] + p[:, 28])
    dy = dyc + on * p[:, 19] + p[:, 23] * np.sin(two_pi_t * p[:, 26] + p[:, 29])
    dz = dzc + on * p[:, 20] + p[:, 24] * np.sin(two_pi_t * p[:, 27] + p[:, 30])
    u1 = np.minimum(np.maximum(u[:, 0], -vmax), vmax)
    u2 = np.minimum(np.maximum(u[:, 1], -vmax), vmax)
    u3 = np.minimum(np.maximum(u[:, 2], -vmax), vmax)
    r1 = beta2 * (-0.5 * u1 - 0.5 * u2 + u3) - (-0.5 * f1 - 0.5 * f2 + f3) + (c * dx + s * dy)
    r2 = beta2 * SQRT3_2 * (u1 - u2) - SQRT3_2 * (f1 - f2) + (-s * dx + c * dy)
    r3 = beta2 * (l1 * u1 + l2 * u2 + l3 * u3) - (l1 * f1 + l2 * f2 + l3 * f3) + dz
    spin = mass * w
    r1 = r1 - (1.5 * beta1 * vx - spin * vy + beta1 * g13 * w)
    r2 = r2 - (spin * vx + 1.5 * beta1 * vy + beta1 * g23 * w)
    r3 = r3 - beta1 * (g13 * vx + g23 * vy + g33 * w)
    r1 = r1 - m11 * w * vy
    r2 = r2 + m22 * w * vx
    r3 = r3 - w * (m13 * vy - m23 * vx)
    a11 = m22 * m33 - m23 * m23
    a12 = m13 * m23
    a13 = -m22 * m13
    a22 = m11 * m33 - m13 * m13
    a23 = -m11 * m23
    a33 = m11 * m22
    det = m11 * a11 + m13 * a13
    z1 = (a11 * r1 + a12 * r2 + a13 * r3) / det
    z2 = (a12 * r1 + a22 * r2 + a23 * r3) / det
    z3 = (a13 * r1 + a23 * r2 + a33 * r3) / det
    return np.stack([xd, yd, w, c * z1 - s * z2, s * z1 + c * z2, z3, w1, w2, w3], axis=1)


def rk4_step(t, x, u, p, dt, n_events):
    k1 = omni3_event_deriv(t, x, u, p, n_events)
    k2 = omni3_event_deriv(t + 0.5 * dt, x + 0.5 * dt * k1, u, p, n_events)
    k3 = omni3_event_deriv(t + 0.5 * dt, x + 0.5 * dt * k2, u, p, n_events)
    k4 = omni3_event_deriv(t + dt, x + dt * k3, u, p, n_events)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# ---------------------------------------------------------------------------- filter, observer, law
def cv_predict(s, c, T, q):
    """CV Kalman prediction; s (B, A, 2) [p, v], c (B, A, 3) [P11, P12, P22], q (B, A, 3)."""
    s[..., 0] = s[..., 0] + T * s[..., 1]
    p11, p12, p22 = c[..., 0].copy(), c[..., 1].copy(), c[..., 2].copy()
    c[..., 0] = p11 + 2.0 * T * p12 + T * T * p22 + q[..., 0]
    c[..., 1] = p12 + T * p22 + q[..., 1]
    c[..., 2] = p22 + q[..., 2]


def cv_update(z, s, c, r):
    """Joseph-form update with measurement z (B, A), variance r (B, A)."""
    p11, p12, p22 = c[..., 0].copy(), c[..., 1].copy(), c[..., 2].copy()
    sv = p11 + r
    k1 = p11 / sv
    k2 = p12 / sv
    innovation = z - s[..., 0]
    s[..., 0] = s[..., 0] + k1 * innovation
    s[..., 1] = s[..., 1] + k2 * innovation
    one = 1.0 - k1
    c[..., 0] = one * one * p11 + r * k1 * k1
    c[..., 1] = one * (p12 - k2 * p11) + r * k1 * k2
    c[..., 2] = k2 * k2 * p11 - 2.0 * k2 * p12 + p22 + r * k2 * k2


def gpi_step(state, e, u, known_acc, G, phi, gamma, K, predict):
    """GPI/ESO sample: prior = Phi x + Gamma (a + G u) (or x on the first sample), x = prior + K (e - prior_0)."""
    if predict:
        w = known_acc.copy()
        for j in range(u.shape[1]):
            w = w + G[:, :, j] * u[:, None, j]
        n = state.shape[2]
        prior = np.empty_like(state)
        for i in range(n):
            acc = gamma[i] * w
            for j in range(i, n):
                acc = acc + phi[i, j] * state[:, :, j]
            prior[:, :, i] = acc
    else:
        prior = state.copy()
    innovation = e - prior[:, :, 0]
    return prior + K * innovation[:, :, None]


def solve_batched(mat, rhs):
    """mat (B, n, n) x = rhs (B, n) for every run: Gaussian elimination with partial pivoting."""
    mat = mat.copy()
    rhs = rhs.copy()
    B, n = rhs.shape
    rows = np.arange(B)
    for col in range(n):
        piv = col + np.argmax(np.abs(mat[:, col:, col]), axis=1)  # first largest, as the kernel
        swap = piv != col
        if swap.any():
            top, other = mat[rows, col].copy(), mat[rows, piv].copy()
            mat[rows, col], mat[rows, piv] = other, top
            rt, ro = rhs[rows, col].copy(), rhs[rows, piv].copy()
            rhs[rows, col], rhs[rows, piv] = ro, rt
        for r in range(col + 1, n):
            fac = mat[:, r, col] / mat[:, col, col]
            mat[:, r, col:] = mat[:, r, col:] - fac[:, None] * mat[:, col, col:]
            rhs[:, r] = rhs[:, r] - fac * rhs[:, col]
    for r in range(n - 1, -1, -1):
        acc = rhs[:, r]
        for j in range(r + 1, n):
            acc = acc - mat[:, r, j] * rhs[:, j]
        rhs[:, r] = acc / mat[:, r, r]
    return rhs


def compensated_law(e, de, fh, ra, kp, kd, G, lim):
    rhs = ra - fh - kp * e - kd * de
    cmd = solve_batched(G, rhs)
    return np.minimum(np.maximum(cmd, -lim), lim)


# ---------------------------------------------------------------------------------------- the loop
def naive_numpy(robot, settings, setup, run_indices, seed: int = 0) -> NaiveRun:
    """The proposed controller's closed loop (module docstring), stepped by a Python loop in numpy."""
    from wheelsim.experiments.seed000_closed_loop import build_blocks
    from wheelsim.models.omni3 import Omni3EventPlant
    from wheelsim.sim import draw_normals, run_generators, steps_of

    if settings.kind != "observer" or settings.observer_input != "pose" or setup.reference_mode != "filtered":
        raise NotImplementedError("the naive peer covers the pose observer with the filtered reference only")
    run_indices = [int(r) for r in run_indices]
    B = len(run_indices)
    # ------------------------------------------------------------- design numbers from the library
    plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    blocks = build_blocks(setup, settings)
    for bl in blocks:
        bl.reset(B, run_generators(seed, run_indices, bl.name))
    pose_b, tgt_b, ref_b, obs_b, ctl_b = blocks
    dt = setup.dt
    n_steps = steps_of(setup.duration, dt, "duration")
    every = steps_of(setup.record_period, dt, "record_period")
    pose_every, tgt_every, ctrl_every = (steps_of(bl.period, dt, bl.name) for bl in blocks[:3])
    T = float(setup.control_period)
    x = plant.initial_state(B).astype(float)
    p = np.asarray(plant.parameter_matrix(B), dtype=float)
    n_events = len(plant.events)
    kf = ref_b._kf
    kf_q, kf_r, kf_every = kf.filter._q, kf.filter._r, kf.measurement_every
    kf_p0 = kf.filter.covariance
    phi, gamma, K, G = obs_b._phi, obs_b._gamma, obs_b._gain, obs_b._input_gain
    kp, kd, lim = ctl_b._kp, ctl_b._kd, ctl_b._lim
    pose_std, tgt_std = pose_b.std, float(tgt_b.std)
    n_pose, n_tgt = n_steps // pose_every + 1, n_steps // tgt_every + 1
    # The sensors' own streams, all ticks at once: a Generator yields the same normals whether the
    # Python engine draws them NOISE_CHUNK ticks at a time or the fused loop up front.
    pose_noise = draw_normals(seed, run_indices, pose_b.name, (n_pose, 3))
    tgt_noise = draw_normals(seed, run_indices, tgt_b.name, (n_tgt, 2))
    tgt_pos = setup.target.position(np.arange(n_tgt) * tgt_every * dt)
    # --------------------------------------------------------------------------- state of the loop
    n_rec = n_steps // every + 1
    state_rec = np.full((B, n_rec, 9), np.nan)
    ref_rec = np.full((B, n_rec, 3), np.nan)
    volt_rec = np.full((B, n_rec, 3), np.nan)
    state_rec[:, 0] = x
    volt = np.zeros((B, 3))
    pose = np.zeros((B, 3))
    tgt = np.zeros((B, 2))
    rq = np.zeros((B, 3))
    rq[:, 2] = setup.heading_reference
    rv = np.zeros((B, 3))
    ra = np.zeros((B, 3))  # q_d'' = 0 with the filtered reference
    kf_s = np.zeros((B, 2, 2))
    kf_c = np.zeros((B, 2, 3))
    kf_c[..., 0] = kf_p0[..., 0]
    kf_c[..., 2] = kf_p0[..., 2]
    eso = np.zeros((B, 3, phi.shape[0]))
    no_acc = np.zeros((B, 3))
    pose_tick = tgt_tick = tick = 0
    for k in range(n_steps + 1):
        if k % pose_every == 0:
            pose = x[:, 0:3] + pose_std * pose_noise[:, pose_tick]
            pose_tick += 1
        if k % tgt_every == 0:
            tgt = tgt_pos[tgt_tick] + tgt_std * tgt_noise[:, tgt_tick]
            tgt_tick += 1
        if k % ctrl_every == 0:
            if tick == 0:
                kf_s[..., 0] = tgt
                kf_c[..., 0] = kf_r
                kf_c[..., 1] = 0.0
            else:
                cv_predict(kf_s, kf_c, T, kf_q)
                if tick % kf_every == 0:
                    cv_update(tgt, kf_s, kf_c, kf_r)
            rq[:, 0:2] = kf_s[..., 0]
            rv[:, 0:2] = kf_s[..., 1]
            if tick == 0:
                eso[:, :, 0] = pose
            eso = gpi_step(eso, pose, volt, no_acc, G, phi, gamma, K, predict=tick > 0)
            volt = compensated_law(eso[:, :, 0] - rq, eso[:, :, 1] - rv, eso[:, :, 2], ra, kp, kd, G, lim)
            tick += 1
        if k % every == 0:
            ref_rec[:, k // every] = rq
            volt_rec[:, k // every] = volt
        if k == n_steps:
            break
        x = rk4_step(k * dt, x, volt, p, dt, n_events)
        if (k + 1) % every == 0:
            state_rec[:, (k + 1) // every] = x
    return NaiveRun(np.arange(n_rec) * (every * dt), state_rec, ref_rec, volt_rec)
