"""The common engine of the interval observers: a batch of guaranteed boxes in observer coordinates.

Every design of this package is, after sampling, the same recursion (REFERENCES.md, seed 002; the
TNL form of seed 002 eqs. (32)-(34) with the noise term the seed drops). With an invertible P, a
matrix T and N such that T + N C = I (T E + N C = I with E = I), the coordinates
z = P T x and S = P⁻¹ give

    x_k = S z_k + N (y_k - v_k)                                 (x = T x + N C x),
    z_{k+1} = R z_k + G_u u_k + G_y (y_k - v_k) + P T w_k,        G_u = P T B_d,
                                                                 G_y = R P N + Q,

whenever P solves the Sylvester equation  P T A_d - R P = Q C  (seed 002 eq. (33); then
P T A_d x = R z + (R P N + Q) C x). w_k = ∫ e^{A s} D w ds is the sampled disturbance and v_k the
measurement noise, both in known boxes. For boxes [z̲, z̄] the interval recursion

    z̄_{k+1} = R⁺ z̄_k - R⁻ z̲_k + G_u u_k + G_y y_k + (P T w)_hi - (G_y v)_lo
    z̲_{k+1} = R⁺ z̲_k - R⁻ z̄_k + G_u u_k + G_y y_k + (P T w)_lo - (G_y v)_hi
    x̄_k = S⁺ z̄_k - S⁻ z̲_k + N y_k + (-N v)_hi,   x̲_k = S⁺ z̲_k - S⁻ z̄_k + N y_k + (-N v)_lo

keeps z̲ ≤ z ≤ z̄ and x̲ ≤ x ≤ x̄ at every sample by induction, since each line is the
smallest box holding the image of a box (:func:`._sampling.box_image`); the kernel rounds every
bound outward by the worst rounding error of its sum, so this holds in floating point too. Writing R = R⁺ - R⁻ makes
the recursion valid for ANY R; when R ≥ 0 (the cooperative case: R = e^{R_c T} with R_c Metzler,
or a nonnegative discrete R) R⁻ = 0 and the width obeys w_{k+1} = R w_k + const, which stays
bounded because R is Schur.

A bank (design 4, :mod:`.bank`) runs several such members and, at every sample, intersects their
x boxes with each other and with the boxes the measurements give directly (x_j = (y_i - v_i)/c
when row i of C is c e_j), then feeds the intersection back into every member:
z ∈ [z̲, z̄] ∩ box_image(P T, x̲, x̄). Each set holds the truth, so their intersection does and the
induction continues.

The recursion is one numba kernel for ONE run (:func:`interval_kernel`, the kernel-block contract
of :mod:`wheelsim.sim.protocols`); :class:`IntervalObserver` is the block, and its :meth:`step`
the standalone, batched API.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ...sim.kernel_block import KernelBlockMixin
from ...sim.protocols import KernelSetup, SignalSpec
from ...sim.views import matrix_view, vector_view
from ._sampling import SampledSystem, box_image, disturbance_parts, neg, pos

__all__ = [
    "Bounds",
    "DesignError",
    "IntervalObserver",
    "Member",
    "diagonal_form",
    "interval_kernel",
    "make_problem",
    "member_from_sylvester",
    "sampled_pair",
]


class DesignError(ValueError):
    """An interval observer cannot be built for this system (the message says which condition fails)."""


@dataclass(frozen=True)
class Bounds:
    """Validated disturbance, noise and initial boxes."""

    w_lo: np.ndarray
    w_hi: np.ndarray
    v_lo: np.ndarray
    v_hi: np.ndarray
    x0_lo: np.ndarray
    x0_hi: np.ndarray

    @classmethod
    def make(cls, system: SampledSystem, w_bounds, v_bounds, x0_box) -> Bounds:
        q, p, n = system.D.shape[1], system.C.shape[0], system.n

        def pair(value, size, name):
            arr = np.asarray(value, dtype=float)
            if arr.ndim == 0 or arr.shape == (size,):  # symmetric |.| <= value, per channel (wins over [lo, hi])
                if np.any(arr < 0) or not np.all(np.isfinite(arr)):
                    raise ValueError(f"interval observer: {name} as a bound b (|.| <= b) needs finite b >= 0; "
                                     f"got {arr.tolist()} (give [lo, hi] for a box that is not symmetric)")
                hi = np.broadcast_to(arr, (size,)).astype(float)
                return -hi, hi.copy()
            if arr.shape != (2, size) and arr.shape != (2,):
                raise ValueError(f"interval observer: {name} must be a bound b (|.| <= b), a pair [lo, hi] or "
                                 f"[[lo]*{size}, [hi]*{size}]; got shape {arr.shape}")
            lo, hi = (np.broadcast_to(arr[0], (size,)).astype(float), np.broadcast_to(arr[1], (size,)).astype(float))
            if np.any(lo > hi) or not np.all(np.isfinite(arr)):
                raise ValueError(f"interval observer: {name} needs finite lo <= hi; got {arr.tolist()}")
            return lo, hi

        w_lo, w_hi = pair(w_bounds, q, "w_bounds")
        v_lo, v_hi = pair(v_bounds, p, "v_bounds")
        box = np.asarray(x0_box, dtype=float)
        if box.shape != (2, n) or np.any(box[0] > box[1]) or not np.all(np.isfinite(box)):
            raise ValueError(f"interval observer: x0_box must be [[lo]*{n}, [hi]*{n}] with lo <= hi; got {box.tolist()}")
        return cls(w_lo, w_hi, v_lo, v_hi, box[0].copy(), box[1].copy())


@dataclass(frozen=True)
class Member:
    """One observer in the coordinates z = F x (F = P T) of the module docstring, sampled."""

    R: np.ndarray
    Gu: np.ndarray
    Gy: np.ndarray
    S: np.ndarray
    N: np.ndarray
    F: np.ndarray
    Hp: np.ndarray
    Hn: np.ndarray
    gain: np.ndarray  # L = P⁻¹ Q of the sampled system, for reports

    def steady_width(self, bounds: Bounds) -> np.ndarray:
        """Steady-state width of the x box when R ≥ 0 is Schur: |S| (I - R)⁻¹ c + |N| Δv."""
        dz = self.Hp @ (bounds.w_hi - bounds.w_lo) + self.Hn @ (bounds.w_hi - bounds.w_lo)
        dz = dz + np.abs(self.Gy) @ (bounds.v_hi - bounds.v_lo)
        n = self.R.shape[0]
        if np.max(np.abs(np.linalg.eigvals(np.abs(self.R)))) >= 1.0:
            return np.full(n, np.inf)
        wz = np.linalg.solve(np.eye(n) - np.abs(self.R), dz)
        return np.abs(self.S) @ wz + np.abs(self.N) @ (bounds.v_hi - bounds.v_lo)


def sampled_pair(system: SampledSystem, R: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R_d, Q_d): a continuous design's error matrix and gain at the sample period.

    R_d = e^{R T} (nonnegative when R is Metzler, Schur when R is Hurwitz) and Q_d = ∫_0^T e^{R s} ds Q,
    the exact sampled image of ż = R z + Q (.) (held input); in discrete time R and Q as given.
    """
    from scipy.linalg import expm  # here for speed: validating a config imports this module (issue 12)
    if system.time == "discrete":
        return np.asarray(R, float), np.asarray(Q, float)
    n, p = Q.shape
    big = np.zeros((n + p, n + p))
    big[:n, :n], big[:n, n:] = R * system.dt, Q * system.dt
    e = expm(big)
    return e[:n, :n], e[:n, n:]


def member_from_sylvester(system: SampledSystem, R: np.ndarray, Q: np.ndarray, N: np.ndarray | None = None,
                          P: np.ndarray | None = None, what: str = "observer", sampled: bool = False) -> Member:
    """Build a member from the design pair (R, Q) (and N of the TNL form): solve P T A_d - R_d P = Q_d C.

    The Sylvester equation (seed 002 eq. (33)) is solved by :func:`scipy.linalg.solve_sylvester`
    in the form (-R_d) P + P (T A_d) = Q_d C; ``P`` may be given when it is known (P = I for the
    cooperative design in discrete time). ``sampled=True`` takes R and Q as already sampled
    (R_d, Q_d). Raises :class:`DesignError` when P is singular.
    """
    from scipy.linalg import solve_sylvester  # here for speed: validating a config imports this module (issue 12)
    n, p = system.n, system.C.shape[0]
    N = np.zeros((n, p)) if N is None else np.asarray(N, dtype=float)
    T = np.eye(n) - N @ system.C
    if sampled:
        Rd, Qd = np.asarray(R, float), np.asarray(Q, float)
    else:
        Rd, Qd = sampled_pair(system, np.asarray(R, float), np.asarray(Q, float))
    if P is None:
        try:
            P = solve_sylvester(-Rd, T @ system.Ad, Qd @ system.C)
        except (np.linalg.LinAlgError, ValueError) as exc:  # pragma: no cover - scipy raises on failure
            raise DesignError(f"{what}: the Sylvester equation P T A_d - R_d P = Q_d C has no unique solution ({exc})") from exc
    resid = np.linalg.norm(P @ T @ system.Ad - Rd @ P - Qd @ system.C)
    scale = max(1.0, np.linalg.norm(P) * (np.linalg.norm(system.Ad) + np.linalg.norm(Rd)))
    cond = np.linalg.cond(P)
    if not np.isfinite(cond) or cond > 1e10 or resid > 1e-8 * scale:
        raise DesignError(f"{what}: the Sylvester solution P is singular or inaccurate (cond {cond:.3g}, "
                          f"residual {resid:.3g}); choose R with a spectrum apart from A's and (R, Q) controllable")
    S = np.linalg.inv(P)
    F = P @ T
    Hp, Hn = disturbance_parts(system, F)
    return Member(R=Rd, Gu=F @ system.Bd, Gy=Rd @ P @ N + Qd, S=S, N=N, F=F, Hp=Hp, Hn=Hn, gain=S @ Qd)


# ------------------------------------------------------------------------------------------ kernel
_HEAD = 5  # params[0:5] = n, q, p, members, feedback flag

#: Outward rounding: every computed bound (the z propagation, the x map and the fed-back z image)
#: is widened by (terms + 2) x 2^-52 x the sum of the magnitudes of its terms, which covers the
#: rounding error of the sum (Higham 2002, eq. 3.5), so the guarantee holds for floating-point
#: arithmetic as well, with the truth on the bound.
_ROUND = 2.0**-52


@njit(cache=True, inline="always")
def _member_offset(n, q, p, m):
    """Start of member m's block in the parameter row."""
    size = 6 * n * n + n * q + 2 * n * p + 4 * n
    return _HEAD + m * size


@njit(cache=True, inline="always")
def interval_kernel(tick, t, state, params, noise, table, u, y, lower, upper):
    """One sample of every member for ONE run (module docstring recursion, then the bank's intersection).

    state = [z̲ (M n), z̄ (M n), u_{k-1} (q), y_{k-1} (p), scratch (2 n)];
    params = [n, q, p, M, feedback, per member: R⁺, R⁻, G_u, G_y, S⁺, S⁻, N, F⁺, F⁻, c_z̲, c_z̄, c_x̲, c_x̄,
    then (feedback) the measurement rows: state index, coefficient, v̲, v̄ per output, and x0 box].
    At tick 0 the z boxes are those of the initial box; later ticks first propagate them with the
    previous sample's u and y, then read this sample's y.
    """
    n = int(params[0])
    q = int(params[1])
    p = int(params[2])
    nm = int(params[3])
    feedback = params[4] > 0.5
    zl = vector_view(state, 0, nm * n)
    zh = vector_view(state, nm * n, nm * n)
    u_prev = vector_view(state, 2 * nm * n, q)
    y_prev = vector_view(state, 2 * nm * n + q, p)
    scratch = vector_view(state, 2 * nm * n + q + p, 2 * n)
    for i in range(n):
        lower[i] = -np.inf
        upper[i] = np.inf
    for m in range(nm):
        o = _member_offset(n, q, p, m)
        rp = matrix_view(params, o, n, n)
        rn = matrix_view(params, o + n * n, n, n)
        gu = matrix_view(params, o + 2 * n * n, n, q)
        gy = matrix_view(params, o + 2 * n * n + n * q, n, p)
        o2 = o + 2 * n * n + n * q + n * p
        sp = matrix_view(params, o2, n, n)
        sn = matrix_view(params, o2 + n * n, n, n)
        nn = matrix_view(params, o2 + 2 * n * n, n, p)
        o3 = o2 + 2 * n * n + n * p + 2 * n * n
        czl = vector_view(params, o3, n)
        czh = vector_view(params, o3 + n, n)
        cxl = vector_view(params, o3 + 2 * n, n)
        cxh = vector_view(params, o3 + 3 * n, n)
        a = m * n
        if tick > 0:
            for i in range(n):
                known = 0.0
                mag = 0.0
                for j in range(q):
                    known += gu[i, j] * u_prev[j]
                    mag += abs(gu[i, j] * u_prev[j])
                for j in range(p):
                    known += gy[i, j] * y_prev[j]
                    mag += abs(gy[i, j] * y_prev[j])
                hi = known + czh[i]
                lo = known + czl[i]
                mag_hi = mag + abs(czh[i])
                mag_lo = mag + abs(czl[i])
                for j in range(n):
                    hi += rp[i, j] * zh[a + j] - rn[i, j] * zl[a + j]
                    lo += rp[i, j] * zl[a + j] - rn[i, j] * zh[a + j]
                    mag_hi += abs(rp[i, j] * zh[a + j]) + abs(rn[i, j] * zl[a + j])
                    mag_lo += abs(rp[i, j] * zl[a + j]) + abs(rn[i, j] * zh[a + j])
                scratch[i] = lo - _ROUND * (n + q + p + 2) * mag_lo
                scratch[n + i] = hi + _ROUND * (n + q + p + 2) * mag_hi
            for i in range(n):
                zl[a + i] = scratch[i]
                zh[a + i] = scratch[n + i]
        for i in range(n):
            meas = 0.0
            mag = 0.0
            for j in range(p):
                meas += nn[i, j] * y[j]
                mag += abs(nn[i, j] * y[j])
            hi = meas + cxh[i]
            lo = meas + cxl[i]
            mag_hi = mag + abs(cxh[i])
            mag_lo = mag + abs(cxl[i])
            for j in range(n):
                hi += sp[i, j] * zh[a + j] - sn[i, j] * zl[a + j]
                lo += sp[i, j] * zl[a + j] - sn[i, j] * zh[a + j]
                mag_hi += abs(sp[i, j] * zh[a + j]) + abs(sn[i, j] * zl[a + j])
                mag_lo += abs(sp[i, j] * zl[a + j]) + abs(sn[i, j] * zh[a + j])
            upper[i] = min(upper[i], hi + _ROUND * (2 * n + p + 2) * mag_hi)
            lower[i] = max(lower[i], lo - _ROUND * (2 * n + p + 2) * mag_lo)
    if feedback:
        om = _member_offset(n, q, p, nm)
        for i in range(p):
            j = int(params[om + 4 * i])
            if j >= 0:
                c = params[om + 4 * i + 1]
                e1 = (y[i] - params[om + 4 * i + 3]) / c
                e2 = (y[i] - params[om + 4 * i + 2]) / c
                lo = min(e1, e2)
                hi = max(e1, e2)
                lo -= _ROUND * 4.0 * (abs(y[i]) + abs(params[om + 4 * i + 2]) + abs(params[om + 4 * i + 3])) / abs(c)
                hi += _ROUND * 4.0 * (abs(y[i]) + abs(params[om + 4 * i + 2]) + abs(params[om + 4 * i + 3])) / abs(c)
                upper[j] = min(upper[j], hi)
                lower[j] = max(lower[j], lo)
        if tick == 0:
            ob = om + 4 * p
            for i in range(n):
                lower[i] = max(lower[i], params[ob + i])
                upper[i] = min(upper[i], params[ob + n + i])
        for m in range(nm):
            o = _member_offset(n, q, p, m)
            o2 = o + 2 * n * n + n * q + n * p + 2 * n * n + n * p
            fp = matrix_view(params, o2, n, n)
            fn = matrix_view(params, o2 + n * n, n, n)
            a = m * n
            for i in range(n):
                hi = 0.0
                lo = 0.0
                mag_hi = 0.0
                mag_lo = 0.0
                for j in range(n):
                    hi += fp[i, j] * upper[j] - fn[i, j] * lower[j]
                    lo += fp[i, j] * lower[j] - fn[i, j] * upper[j]
                    mag_hi += abs(fp[i, j] * upper[j]) + abs(fn[i, j] * lower[j])
                    mag_lo += abs(fp[i, j] * lower[j]) + abs(fn[i, j] * upper[j])
                zh[a + i] = min(zh[a + i], hi + _ROUND * (2 * n + 2) * mag_hi)
                zl[a + i] = max(zl[a + i], lo - _ROUND * (2 * n + 2) * mag_lo)
    for j in range(q):
        u_prev[j] = u[j]
    for j in range(p):
        y_prev[j] = y[j]


class IntervalObserver(KernelBlockMixin):
    """A sampled guaranteed interval observer: one member (designs 1-3) or an intersected bank (design 4).

    Parameters
    ----------
    system
        The sampled model (:func:`._sampling.sample_system`).
    bounds
        Disturbance, noise and initial boxes.
    members
        The members (:func:`member_from_sylvester`).
    feedback
        Intersect the members' boxes and the measurement boxes and feed the result back (design 4).
    design
        Label used in reports ("cooperative", "transformation", "tnl", "bank").
    input, output, name
        Bus signals in a loop: the applied input u (read), the measurement y (``measurement``, read)
        and the prefix of the outputs ``<output>_lower`` and ``<output>_upper``.

    Notes
    -----
    :meth:`step` takes u_k (the input applied from this sample on) and y_k and returns the boxes at
    this sample; in a loop the block must therefore come after the block that writes u.
    """

    kernel = staticmethod(interval_kernel)

    def __init__(self, system: SampledSystem, bounds: Bounds, members: list[Member], feedback: bool = False,
                 design: str = "", state_labels: tuple[str, ...] | None = None, input: str = "u",
                 measurement: str = "y", output: str = "interval", name: str = "interval_observer",
                 unit: str = "") -> None:
        if not members:
            raise DesignError("an interval observer needs at least one member")
        self.system, self.bounds, self.members = system, bounds, list(members)
        self.feedback, self.design = bool(feedback), design
        self.name, self.period, self.latency = name, system.dt, 0.0
        n = system.n
        labels = tuple(state_labels) if state_labels else tuple(f"x{i + 1}" for i in range(n))
        self.input_name, self.measurement_name, self.output = input, measurement, output
        self.inputs = (input, measurement)
        self.outputs = {f"{output}_lower": SignalSpec((n,), unit, labels), f"{output}_upper": SignalSpec((n,), unit, labels)}
        self.input_shapes = {input: (system.B.shape[1],), measurement: (system.C.shape[0],)}
        self._row = self._parameter_row()

    # ------------------------------------------------------------------ parameter row
    def _measurement_rows(self) -> np.ndarray:
        rows = []
        C, b = self.system.C, self.bounds
        for i in range(C.shape[0]):
            nz = np.flatnonzero(C[i])
            if len(nz) == 1:
                rows += [float(nz[0]), C[i, nz[0]], b.v_lo[i], b.v_hi[i]]
            else:
                rows += [-1.0, 1.0, 0.0, 0.0]
        return np.array(rows)

    def _parameter_row(self) -> np.ndarray:
        s, b = self.system, self.bounds
        n, q, p = s.n, s.B.shape[1], s.C.shape[0]
        parts = [np.array([n, q, p, len(self.members), 1.0 if self.feedback else 0.0])]
        for m in self.members:
            czl = m.Hp @ b.w_lo - m.Hn @ b.w_hi - (pos(m.Gy) @ b.v_hi - neg(m.Gy) @ b.v_lo)
            czh = m.Hp @ b.w_hi - m.Hn @ b.w_lo - (pos(m.Gy) @ b.v_lo - neg(m.Gy) @ b.v_hi)
            cxl = -(pos(m.N) @ b.v_hi - neg(m.N) @ b.v_lo)
            cxh = -(pos(m.N) @ b.v_lo - neg(m.N) @ b.v_hi)
            parts += [pos(m.R).ravel(), neg(m.R).ravel(), m.Gu.ravel(), m.Gy.ravel(), pos(m.S).ravel(),
                      neg(m.S).ravel(), m.N.ravel(), pos(m.F).ravel(), neg(m.F).ravel(), czl, czh, cxl, cxh]
        parts += [self._measurement_rows(), b.x0_lo, b.x0_hi]
        return np.ascontiguousarray(np.concatenate(parts))

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Every run starts from the members' images of the initial box (z = F x), rounded outward."""
        s, b = self.system, self.bounds
        n, q, p, nm = s.n, s.B.shape[1], s.C.shape[0], len(self.members)
        state = np.zeros((batch, 2 * nm * n + q + p + 2 * n))
        mag0 = np.maximum(np.abs(b.x0_lo), np.abs(b.x0_hi))
        for k, m in enumerate(self.members):
            lo, hi = box_image(m.F, b.x0_lo, b.x0_hi)
            pad = _ROUND * (2 * n + 2) * (np.abs(m.F) @ mag0)  # outward, as in the kernel
            state[:, k * n:(k + 1) * n] = lo - pad
            state[:, (nm + k) * n:(nm + k + 1) * n] = hi + pad
        params = np.ascontiguousarray(np.broadcast_to(self._row, (batch, self._row.size)))
        outs = {f"{self.output}_lower": np.broadcast_to(b.x0_lo, (batch, n)).copy(),
                f"{self.output}_upper": np.broadcast_to(b.x0_hi, (batch, n)).copy()}
        return KernelSetup(state, params, outs)

    # ------------------------------------------------------------------ standalone API
    def step(self, u, y) -> tuple[np.ndarray, np.ndarray]:
        """Advance every run by one sample: u_k (B, m) applied from now on, y_k (B, p); return (lower, upper) (B, n).

        The first call (or a call with a new batch size) resets the batch to the initial box.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        y = np.atleast_2d(np.asarray(y, dtype=float))
        if u.shape[0] != y.shape[0]:
            raise ValueError(f"interval observer step: u has {u.shape[0]} runs and y {y.shape[0]}")
        if getattr(self, "_kbatch", None) != u.shape[0]:
            self.reset(u.shape[0])
        out = self.update(self._ktick * self.period, None, {self.input_name: u, self.measurement_name: y})
        return out[f"{self.output}_lower"], out[f"{self.output}_upper"]

    def steady_widths(self) -> np.ndarray:
        """Steady-state width per state of each member (rows), from :meth:`Member.steady_width`."""
        return np.array([m.steady_width(self.bounds) for m in self.members])


def make_problem(A, B, C, D, w_bounds, v_bounds, x0_box, dt: float, time: str) -> tuple[SampledSystem, Bounds]:
    """Validate the standalone arguments ``(A, B, C, D, w_bounds, v_bounds, x0_box, dt)`` of every design."""
    from ._sampling import sample_system

    system = sample_system(A, B, C, D, dt, time)
    return system, Bounds.make(system, w_bounds, v_bounds, x0_box)


def diagonal_form(M: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, P) with P M P⁻¹ = R = diag(eig M), for M with real, distinct eigenvalues (else DesignError).

    A diagonal R is Metzler; this is the transformation of Raïssi, Efimov & Zolghadri (2012, Sec. IV)
    for a real, simple spectrum.
    """
    eig, vec = np.linalg.eig(M)
    if np.max(np.abs(eig.imag)) > 1e-9 * (1.0 + np.max(np.abs(eig))):
        raise DesignError(f"{what}: A - L C has complex eigenvalues {np.round(eig, 6).tolist()}; choose real poles")
    eig, vec = eig.real, vec.real
    order = np.argsort(eig)
    eig, vec = eig[order], vec[:, order]
    if np.min(np.diff(eig)) < 1e-9 * (1.0 + np.max(np.abs(eig))) if len(eig) > 1 else False:
        raise DesignError(f"{what}: A - L C has a repeated eigenvalue; choose distinct poles")
    return np.diag(eig), np.linalg.inv(vec)
