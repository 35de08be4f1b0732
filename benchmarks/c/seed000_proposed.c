/*
 * seed000_proposed.c -- the seed 000 "proposed" closed loop in plain C (the C peer of
 * benchmarks/seed000_c_peer.py).
 *
 * The loop of wheelsim.experiments.seed000_closed_loop.simulate_tracking for case (a) of
 * configs/seed000_comparison.yaml, run by run and step by step:
 *
 *   1. pose sensor (every pose_every steps): q + std * n, n ~ N(0, I) pre-drawn by Python;
 *   2. target sensor (every tgt_every steps): p_T(t_k) from a table + std * n, n pre-drawn;
 *   3. target filter (every ctrl_every steps): constant-velocity Kalman per axis (x, y): the
 *      first tick starts from the measurement, later ticks predict over ctrl_period and, every
 *      kf_every ticks, apply the Joseph-form update; q_d = [p^, heading], q_d' = [v^, 0], q_d'' = 0;
 *   4. GPI/ESO observer of the measured pose, n_obs = order + 2 states per channel
 *      (exact discrete transition phi, gamma and gain K, as wheelsim's eso_step_run);
 *   5. compensated law u = G^-1 (q_d'' - f^ - K_p e - K_d e'), Gaussian elimination with partial
 *      pivoting (wheelsim's _solve_in_place), clipped to +-limit;
 *   6. the omni3 plant with force/torque pulses and the switching contact radius of seed 000
 *      eq. (7) (wheelsim's omni3_event_rhs + omni3_rhs), classical RK4 at dt with the voltage held.
 *
 * Every expression keeps the evaluation order of wheelsim's numba kernels (C and Python parse
 * a + b * c - d the same way, left to right), so with -ffp-contract=off (no fused multiply-add)
 * and without -ffast-math the result is the same floating-point computation. The transcendental
 * calls (cos, sin, floor; tanh and sin only for non-zero friction / sine disturbance, as the
 * kernel skips them) go to the same libm that numba's compiled code calls.
 *
 * Nothing is allocated: each run's scratch lives on the stack. No global state; one thread.
 * The caller (Python) passes the design numbers (gains after the blocks' reset), each run's
 * parameter row and the noise, and owns every array.
 */

#include <math.h>
#include <string.h>

#define NX 9        /* omni3 state: X, Y, theta, X', Y', theta', phi_1..3 */
#define NU 3        /* three motor voltages */
#define NCH 3       /* observer / controller channels x, y, theta */
#define NAX 2       /* target filter axes x, y */
#define MAX_OBS 8   /* largest observer state per channel (order + 2) */
#define BASE 31     /* omni3 parameter columns: robot 15 + disturbance 16 */

/* the doubles wheelsim computes in numpy, written exactly (hex float literals) */
static const double SQRT3_2 = 0x1.bb67ae8584caap-1;           /* np.sqrt(3.0) / 2.0 */
static const double HALF_PI = 0x1.921fb54442d18p+0;           /* 0.5 * np.pi */
static const double QUARTER_PI = 0x1.921fb54442d18p-1;        /* 0.25 * np.pi */
static const double THREE_EIGHTHS_PI = 0x1.2d97c7f3321d2p+0;  /* 0.375 * np.pi */
static const double TWO_PI = 0x1.921fb54442d18p+2;            /* 2.0 * np.pi */

static inline double clip(double v, double lo, double hi)
{
    /* min(max(v, lo), hi) as numba evaluates it for finite numbers */
    double m = v > lo ? v : lo;
    return m < hi ? m : hi;
}

/* seed 000 eq. (7) for one wheel: wheelsim.models.omni3._contact_radius_scalar */
static inline double contact_radius(double wheel_angle, double inner, double outer)
{
    double a = THREE_EIGHTHS_PI - wheel_angle;
    double s = a - HALF_PI * floor(a / HALF_PI);
    return s < QUARTER_PI ? inner : outer;
}

/* wheelsim.models.omni3.omni3_rhs, term for term */
static inline void omni3_rhs(double t, const double *x, const double *u, const double *p,
                             double const_x, double const_y, double const_z, double *out)
{
    double mass = p[0], inertia = p[1], r = p[2], d_in = p[3], d_out = p[4], switching = p[5];
    double res = p[6], kt = p[7], ke = p[8], visc = p[9], rotor = p[10], vmax = p[11];
    double bw = p[12], tc = p[13], eps = p[14];
    double th = x[2], xd = x[3], yd = x[4], w = x[5];
    double c = cos(th);
    double s = sin(th);
    double vx = c * xd + s * yd;
    double vy = -s * xd + c * yd;
    double l1, l2, l3;
    if (switching > 0.5) {
        l1 = contact_radius(x[6], d_in, d_out);
        l2 = contact_radius(x[7], d_in, d_out);
        l3 = contact_radius(x[8], d_in, d_out);
    } else {
        l1 = 0.5 * (d_in + d_out);
        l2 = l1;
        l3 = l1;
    }
    double beta0 = rotor / (r * r);
    double beta1 = (visc + kt * ke / res) / (r * r);
    double beta2 = kt / (r * res);
    double g13 = -0.5 * (l1 + l2 - 2.0 * l3);
    double g23 = SQRT3_2 * (l1 - l2);
    double g33 = l1 * l1 + l2 * l2 + l3 * l3;
    double m11 = 1.5 * beta0 + mass;
    double m22 = m11;
    double m13 = beta0 * g13;
    double m23 = beta0 * g23;
    double m33 = beta0 * g33 + inertia;
    double w1 = (-0.5 * vx + SQRT3_2 * vy + l1 * w) / r;
    double w2 = (-0.5 * vx - SQRT3_2 * vy + l2 * w) / r;
    double w3 = (vx + l3 * w) / r;
    double f1, f2, f3;
    if (tc != 0.0) {
        f1 = (bw * w1 + tc * tanh(w1 / eps)) / r;
        f2 = (bw * w2 + tc * tanh(w2 / eps)) / r;
        f3 = (bw * w3 + tc * tanh(w3 / eps)) / r;
    } else {
        f1 = bw * w1 / r;
        f2 = bw * w2 / r;
        f3 = bw * w3 / r;
    }
    double on = t >= p[21] ? 1.0 : 0.0;
    double two_pi_t = TWO_PI * t;
    double dx = const_x + on * p[18];
    double dy = const_y + on * p[19];
    double dz = const_z + on * p[20];
    if (p[22] != 0.0)
        dx += p[22] * sin(two_pi_t * p[25] + p[28]);
    if (p[23] != 0.0)
        dy += p[23] * sin(two_pi_t * p[26] + p[29]);
    if (p[24] != 0.0)
        dz += p[24] * sin(two_pi_t * p[27] + p[30]);
    double u1 = clip(u[0], -vmax, vmax);
    double u2 = clip(u[1], -vmax, vmax);
    double u3 = clip(u[2], -vmax, vmax);
    double r1 = beta2 * (-0.5 * u1 - 0.5 * u2 + u3) - (-0.5 * f1 - 0.5 * f2 + f3) + (c * dx + s * dy);
    double r2 = beta2 * SQRT3_2 * (u1 - u2) - SQRT3_2 * (f1 - f2) + (-s * dx + c * dy);
    double r3 = beta2 * (l1 * u1 + l2 * u2 + l3 * u3) - (l1 * f1 + l2 * f2 + l3 * f3) + dz;
    double spin = mass * w;
    r1 -= 1.5 * beta1 * vx - spin * vy + beta1 * g13 * w;
    r2 -= spin * vx + 1.5 * beta1 * vy + beta1 * g23 * w;
    r3 -= beta1 * (g13 * vx + g23 * vy + g33 * w);
    r1 -= m11 * w * vy;
    r2 += m22 * w * vx;
    r3 -= w * (m13 * vy - m23 * vx);
    double a11 = m22 * m33 - m23 * m23;
    double a12 = m13 * m23;
    double a13 = -m22 * m13;
    double a22 = m11 * m33 - m13 * m13;
    double a23 = -m11 * m23;
    double a33 = m11 * m22;
    double det = m11 * a11 + m13 * a13;
    double z1 = (a11 * r1 + a12 * r2 + a13 * r3) / det;
    double z2 = (a12 * r1 + a22 * r2 + a23 * r3) / det;
    double z3 = (a13 * r1 + a23 * r2 + a33 * r3) / det;
    out[0] = xd;
    out[1] = yd;
    out[2] = w;
    out[3] = c * z1 - s * z2;
    out[4] = s * z1 + c * z2;
    out[5] = z3;
    out[6] = w1;
    out[7] = w2;
    out[8] = w3;
}

/* wheelsim.experiments.seed000_closed_loop.omni3_event_rhs: the pulses on at t are summed onto
 * the constant disturbance of columns 31-33; column 34 holds the number of events, then
 * (start, duration, F_X, F_Y, tau_z) per event. */
static inline void omni3_event_rhs(double t, const double *x, const double *u, const double *p, double *out)
{
    double dx = p[BASE];
    double dy = p[BASE + 1];
    double dz = p[BASE + 2];
    int n = (int)p[BASE + 3];
    for (int j = 0; j < n; j++) {
        int k = BASE + 4 + 5 * j;
        if (t >= p[k] && t < p[k] + p[k + 1]) {
            dx += p[k + 2];
            dy += p[k + 3];
            dz += p[k + 4];
        }
    }
    omni3_rhs(t, x, u, p, dx, dy, dz, out);
}

/* one classical RK4 step in place: wheelsim.sim.integrators.integrate_span, method 1 */
static inline void rk4_step(double t, double *x, const double *u, const double *p, double dt)
{
    double k1[NX], k2[NX], k3[NX], k4[NX], tmp[NX];
    omni3_event_rhs(t, x, u, p, k1);
    for (int i = 0; i < NX; i++)
        tmp[i] = x[i] + 0.5 * dt * k1[i];
    omni3_event_rhs(t + 0.5 * dt, tmp, u, p, k2);
    for (int i = 0; i < NX; i++)
        tmp[i] = x[i] + 0.5 * dt * k2[i];
    omni3_event_rhs(t + 0.5 * dt, tmp, u, p, k3);
    for (int i = 0; i < NX; i++)
        tmp[i] = x[i] + dt * k3[i];
    omni3_event_rhs(t + dt, tmp, u, p, k4);
    for (int i = 0; i < NX; i++)
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* wheelsim.estimation.cv_kalman.cv_kalman_predict for one axis; s = [p, v], c = [P11, P12, P22] */
static inline void cv_predict(double *s, double *c, double T, const double *q)
{
    s[0] += T * s[1];
    double p11 = c[0], p12 = c[1], p22 = c[2];
    c[0] = p11 + 2.0 * T * p12 + T * T * p22 + q[0];
    c[1] = p12 + T * p22 + q[1];
    c[2] = p22 + q[2];
}

/* wheelsim.estimation.cv_kalman.cv_kalman_update (Joseph form) for one axis; NaN z skips it */
static inline void cv_update(double z, double *s, double *c, double r)
{
    if (z != z)
        return;
    double p11 = c[0], p12 = c[1], p22 = c[2];
    double sv = p11 + r;
    double k1 = p11 / sv;
    double k2 = p12 / sv;
    double innovation = z - s[0];
    s[0] += k1 * innovation;
    s[1] += k2 * innovation;
    double one = 1.0 - k1;
    c[0] = one * one * p11 + r * k1 * k1;
    c[1] = one * (p12 - k2 * p11) + r * k1 * k2;
    c[2] = k2 * k2 * p11 - 2.0 * k2 * p12 + p22 + r * k2 * k2;
}

/* wheelsim.estimation.eso.eso_step_run: state (NCH, n) row stride MAX_OBS, gain (NCH, n),
 * input_gain (NCH, NU) */
static inline void eso_step(double state[NCH][MAX_OBS], int n, const double *error, const double *applied,
                            const double *known_acc, const double *input_gain, const double *phi,
                            const double *gamma, const double *gain, int predict)
{
    double prior[MAX_OBS];
    for (int c = 0; c < NCH; c++) {
        if (predict) {
            double w = known_acc[c];
            for (int j = 0; j < NU; j++)
                w += input_gain[c * NU + j] * applied[j];
            for (int i = 0; i < n; i++) {
                double acc = gamma[i] * w;
                for (int j = i; j < n; j++)
                    acc += phi[i * n + j] * state[c][j];
                prior[i] = acc;
            }
        } else {
            for (int i = 0; i < n; i++)
                prior[i] = state[c][i];
        }
        double innovation = error[c] - prior[0];
        for (int i = 0; i < n; i++)
            state[c][i] = prior[i] + gain[c * n + i] * innovation;
    }
}

/* wheelsim.control.disturbance_rejection._solve_in_place for NCH x NCH; x overwrites rhs */
static inline void solve_in_place(double mat[NCH][NCH], double *rhs)
{
    const int n = NCH;
    for (int col = 0; col < n; col++) {
        int piv = col;
        double big = fabs(mat[col][col]);
        for (int r = col + 1; r < n; r++) {
            if (fabs(mat[r][col]) > big) {
                big = fabs(mat[r][col]);
                piv = r;
            }
        }
        if (big == 0.0) {
            for (int r = 0; r < n; r++)
                rhs[r] = NAN;
            return;
        }
        if (piv != col) {
            for (int j = 0; j < n; j++) {
                double tmp = mat[col][j];
                mat[col][j] = mat[piv][j];
                mat[piv][j] = tmp;
            }
            double tmp = rhs[col];
            rhs[col] = rhs[piv];
            rhs[piv] = tmp;
        }
        for (int r = col + 1; r < n; r++) {
            double fac = mat[r][col] / mat[col][col];
            if (fac != 0.0) {
                for (int j = col; j < n; j++)
                    mat[r][j] -= fac * mat[col][j];
                rhs[r] -= fac * rhs[col];
            }
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double acc = rhs[r];
        for (int j = r + 1; j < n; j++)
            acc -= mat[r][j] * rhs[j];
        rhs[r] = acc / mat[r][r];
    }
}

/* wheelsim.control.disturbance_rejection.compensated_law_run; writes the clipped voltage */
static inline void compensated_law(const double *e, const double *de, const double *fh, const double *ra,
                                   const double *kp, const double *kd, const double *input_gain,
                                   const double *limit, double *applied)
{
    double mat[NCH][NCH];
    double rhs[NCH];
    for (int c = 0; c < NCH; c++) {
        rhs[c] = ra[c] - fh[c] - kp[c] * e[c] - kd[c] * de[c];
        for (int j = 0; j < NCH; j++)
            mat[c][j] = input_gain[c * NCH + j];
    }
    solve_in_place(mat, rhs);
    for (int j = 0; j < NCH; j++) {
        double lim = limit[j];
        applied[j] = clip(rhs[j], -lim, lim);
    }
}

/*
 * run_loop: B runs of n_steps plant steps each, one run after the other.
 *
 * Arrays are C-contiguous float64 (fail: int64), shapes in brackets:
 *   x0 [B][9]                 initial states
 *   params [B][n_params]      omni3_event_rhs parameter rows (n_params >= 35 + 5 * events)
 *   bound [9]                 |x_i| > bound_i (or non-finite) counts as diverged (integrate_span)
 *   pose_std [3]              sigma_p, sigma_p, sigma_theta
 *   pose_noise [B][n_pose][3] standard normals, one row per pose sample (n_pose >= n_steps / pose_every + 1)
 *   tgt_pos [n_tgt][2]        p_T at the target sensor's sample times
 *   tgt_noise [B][n_tgt][2]   standard normals, one row per target sample
 *   kf_q [B][2][3], kf_r [B][2], kf_p0 [B][2][2]   target filter: Q, measurement variance, (P11, P22) at reset
 *   phi [n_obs][n_obs], gamma [n_obs], eso_gain [B][3][n_obs]   observer transition and gain
 *   input_gain [B][3][3]      G (observer and controller), kp, kd, limit [B][3]
 *   state_rec [B][n_rec][9], ref_rec, volt_rec [B][n_rec][3]   record row j = step j * record_every
 *                             (the caller fills them with NaN; a diverged run's later rows stay so)
 *   fail [B]                  first step at which the run diverged, else -1
 * Returns 0, or a negative code for arguments it cannot take (nothing is written then):
 *   -1 n_obs out of range, -2 a noise / target table too short, -3 n_rec too small, -4 bad periods.
 */
int run_loop(int B, int n_steps, double dt, int record_every, int n_rec,
             const double *x0, const double *params, int n_params, const double *bound,
             int pose_every, const double *pose_std, const double *pose_noise, int n_pose,
             int tgt_every, const double *tgt_pos, const double *tgt_noise, double tgt_std, int n_tgt,
             int ctrl_every, double ctrl_period, double heading,
             int kf_every, const double *kf_q, const double *kf_r, const double *kf_p0,
             int n_obs, const double *phi, const double *gamma, const double *eso_gain,
             const double *input_gain, const double *kp, const double *kd, const double *limit,
             double *state_rec, double *ref_rec, double *volt_rec, long long *fail)
{
    if (n_obs < 3 || n_obs > MAX_OBS)
        return -1;
    if (pose_every < 1 || tgt_every < 1 || ctrl_every < 1 || kf_every < 1 || record_every < 1 || n_steps < 0)
        return -4;
    if (n_pose < n_steps / pose_every + 1 || n_tgt < n_steps / tgt_every + 1)
        return -2;
    if (n_rec < n_steps / record_every + 1)
        return -3;

    for (int b = 0; b < B; b++) {
        const double *p = params + (size_t)b * n_params;
        const double *pn = pose_noise + (size_t)b * n_pose * 3;
        const double *tn = tgt_noise + (size_t)b * n_tgt * 2;
        const double *g = input_gain + (size_t)b * NCH * NU;
        const double *K = eso_gain + (size_t)b * NCH * n_obs;
        const double *qb = kf_q + (size_t)b * NAX * 3;
        const double *rb = kf_r + (size_t)b * NAX;
        const double *kpb = kp + (size_t)b * NCH, *kdb = kd + (size_t)b * NCH, *limb = limit + (size_t)b * NCH;
        double *srec = state_rec + (size_t)b * n_rec * NX;
        double *rrec = ref_rec + (size_t)b * n_rec * 3;
        double *vrec = volt_rec + (size_t)b * n_rec * 3;

        double x[NX];
        for (int i = 0; i < NX; i++) {
            x[i] = x0[(size_t)b * NX + i];
            srec[i] = x[i];
        }
        double volt[NU] = {0.0, 0.0, 0.0};
        double pose[3] = {0.0, 0.0, 0.0};
        double tgt[NAX] = {0.0, 0.0};
        double rq[3] = {0.0, 0.0, heading};
        double rv[3] = {0.0, 0.0, 0.0};
        double ra[3] = {0.0, 0.0, 0.0};            /* q_d'' = 0 with the filtered reference */
        double no_acc[NCH] = {0.0, 0.0, 0.0};      /* the pose observer's known acceleration */
        double kf_s[NAX][2], kf_c[NAX][3];
        for (int a = 0; a < NAX; a++) {
            kf_s[a][0] = 0.0;
            kf_s[a][1] = 0.0;                      /* initial velocity 0 */
            kf_c[a][0] = kf_p0[((size_t)b * NAX + a) * 2];
            kf_c[a][1] = 0.0;
            kf_c[a][2] = kf_p0[((size_t)b * NAX + a) * 2 + 1];
        }
        double eso[NCH][MAX_OBS];
        memset(eso, 0, sizeof eso);
        double e[NCH], de[NCH], fh[NCH];

        /* "k % period == 0" kept as next-due step counters (as wheelsim's compiled loop): they fire
         * at exactly the same steps without an integer division per test and step */
        int pose_tick = 0, tgt_tick = 0, tick = 0;
        int next_pose = 0, next_tgt = 0, next_ctrl = 0, next_kf = 0, next_rec = 0;
        fail[b] = -1;
        for (int k = 0;; k++) {
            if (k == next_pose) {
                next_pose += pose_every;
                for (int i = 0; i < 3; i++)
                    pose[i] = x[i] + pose_std[i] * pn[pose_tick * 3 + i];
                pose_tick++;
            }
            if (k == next_tgt) {
                next_tgt += tgt_every;
                for (int i = 0; i < NAX; i++)
                    tgt[i] = tgt_pos[tgt_tick * 2 + i] + tgt_std * tn[tgt_tick * 2 + i];
                tgt_tick++;
            }
            if (k == next_ctrl) {
                next_ctrl += ctrl_every;
                int kf_due = tick == next_kf;    /* tick % kf_every == 0 */
                if (kf_due)
                    next_kf += kf_every;
                /* target filter -> reference */
                if (tick == 0) {
                    for (int a = 0; a < NAX; a++) {
                        kf_s[a][0] = tgt[a];
                        kf_c[a][0] = rb[a];
                        kf_c[a][1] = 0.0;
                    }
                } else {
                    for (int a = 0; a < NAX; a++)
                        cv_predict(kf_s[a], kf_c[a], ctrl_period, qb + a * 3);
                    if (kf_due)
                        for (int a = 0; a < NAX; a++)
                            cv_update(tgt[a], kf_s[a], kf_c[a], rb[a]);
                }
                for (int a = 0; a < NAX; a++) {
                    rq[a] = kf_s[a][0];
                    rv[a] = kf_s[a][1];
                }
                /* observer of the measured pose, then the law on e = q^ - q_d, e' = q'^ - q_d' */
                if (tick == 0) {
                    for (int c = 0; c < NCH; c++)
                        eso[c][0] = pose[c];
                }
                eso_step(eso, n_obs, pose, volt, no_acc, g, phi, gamma, K, tick > 0);
                for (int c = 0; c < NCH; c++) {
                    e[c] = eso[c][0] - rq[c];
                    de[c] = eso[c][1] - rv[c];
                    fh[c] = eso[c][2];
                }
                compensated_law(e, de, fh, ra, kpb, kdb, g, limb, volt);
                tick++;
            }
            if (k == next_rec) {
                int j = next_rec / record_every;
                next_rec += record_every;
                for (int i = 0; i < 3; i++) {
                    rrec[j * 3 + i] = rq[i];
                    vrec[j * 3 + i] = volt[i];
                }
            }
            if (k >= n_steps)
                break;
            rk4_step((double)k * dt, x, volt, p, dt);
            int bad = 0;
            for (int i = 0; i < NX; i++)
                if (!isfinite(x[i]) || fabs(x[i]) > bound[i])
                    bad = 1;
            if (bad) {
                fail[b] = k + 1;
                break;
            }
            if (k + 1 == next_rec) {             /* the state after the step into a record step */
                int j = next_rec / record_every;
                for (int i = 0; i < NX; i++)
                    srec[j * NX + i] = x[i];
            }
        }
    }
    return 0;
}
