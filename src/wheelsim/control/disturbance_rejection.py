"""Disturbance-compensated tracking law with voltage saturation (seed 000 eqs. 22-26), batched.

Sign convention: e = q - q_d (seed 000 eq. 19; the PD part of eq. 24 is
-K_p (q - q_d) - K_d (q' - q_d')). The plant, in the coordinates q of the channels, is

    q'' = f + G u,    G = M_d^-1 B0 (nominal input gain, C x C),

with f the lumped disturbance, so the error obeys e'' = f + G u - q_d''. The law (seed 000 eq. 25,
with the reference-acceleration feed-forward of REFERENCES.md)

    u_c = G^-1 (q_d'' - f^ - K_p e - K_d e'),       u = sat(u_c),

gives, while no input saturates, e'' + K_d e' + K_p e = f~ = f - f^ (eq. 26): with f^ = f the
error is the LQR double integrator's (:mod:`wheelsim.control.lqr`). K_p, K_d are per channel
(diagonal); G is a full matrix, inverted by solving G u_c = v at every step (partial pivoting).

Pairing with the observer. The seed's eq. 25 has no q_d'' because its f (eq. 20) contains the
desired-trajectory terms, i.e. -q_d''. Feeding q_d'' forward here is only consistent if the
observer is told about it: :class:`~wheelsim.estimation.eso.ExtendedStateObserver` with
``reference_acceleration`` set uses e'' = f + G u - q_d'', so its f^ is the plant-side f. Use
both or neither (``reference_acceleration=None`` in both gives the seed's literal eq. 25, whose
f^ must then also track -q_d''). Mixing them counts q_d'' twice or not at all.

Saturation: each motor voltage is clipped to [-V_max, V_max]. While a voltage saturates the
closed-loop error equation above no longer holds, and the observer must be fed the APPLIED
(clipped) voltage, which is what the plant sees: fed the unsaturated command it would read the
missing acceleration G (u - u_c) as disturbance and f^ would be wrong by exactly that. The block
writes only the applied voltage to the bus (the observer's ``input``) and the command separately
as ``{output}_command``.

Where e and e' come from: the observer's estimates (e^, e'^) by default (``error_source =
"observer"``), or measured q, q' minus the reference (``"measured"``). With ``observer=None``
the law runs without compensation (f^ = 0): LQR with feed-forward only, the baseline.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..estimation.eso import input_gain_matrix
from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import matrix_view, vector_view
from .lqr import lqr_gains

__all__ = ["compensated_law", "compensated_law_run", "compensated_law_kernel", "DisturbanceRejectionController"]


@njit(cache=True, _nrt=False)
def _solve_in_place(mat, rhs):
    """Solve mat x = rhs by Gaussian elimination with partial pivoting; x overwrites rhs.

    Compiled once, without reference counting (it allocates nothing), and called, not inlined,
    by every loop that holds the law: each fused loop structure would otherwise compile it again
    (about 0.4 CPU-s), and the call costs a few ns per controller tick."""
    n = rhs.shape[0]
    for col in range(n):
        piv = col
        big = abs(mat[col, col])
        for r in range(col + 1, n):
            if abs(mat[r, col]) > big:
                big = abs(mat[r, col])
                piv = r
        if big == 0.0:
            for r in range(n):
                rhs[r] = np.nan
            return
        if piv != col:
            for j in range(n):
                tmp = mat[col, j]
                mat[col, j] = mat[piv, j]
                mat[piv, j] = tmp
            tmp = rhs[col]
            rhs[col] = rhs[piv]
            rhs[piv] = tmp
        for r in range(col + 1, n):
            fac = mat[r, col] / mat[col, col]
            if fac != 0.0:
                for j in range(col, n):
                    mat[r, j] -= fac * mat[col, j]
                rhs[r] -= fac * rhs[col]
    for r in range(n - 1, -1, -1):
        acc = rhs[r]
        for j in range(r + 1, n):
            acc -= mat[r, j] * rhs[j]
        rhs[r] = acc / mat[r, r]


@njit(cache=True)
def compensated_law(
    error, error_rate, disturbance, reference_acceleration, kp, kd, input_gain, limit, command, applied
):
    """Seed 000 eq. 25 with feed-forward and clipping for every run (module docstring), in place.

    error, error_rate, disturbance, reference_acceleration, kp, kd: (B, C); input_gain (B, C, C);
    limit (B, C); command receives u_c and applied the clipped u, both (B, C).
    """
    n_chan = error.shape[1]
    mat = np.empty((n_chan, n_chan))
    rhs = np.empty(n_chan)
    for b in range(error.shape[0]):
        compensated_law_run(error[b], error_rate[b], disturbance[b], reference_acceleration[b], kp[b], kd[b],
                            input_gain[b], limit[b], command[b], applied[b], mat, rhs)


@njit(cache=True, inline="always")
def compensated_law_run(
    error, error_rate, disturbance, reference_acceleration, kp, kd, input_gain, limit, command, applied, mat, rhs
):
    """:func:`compensated_law` for ONE run: the (C,) rows and input_gain (C, C); ``mat`` (C, C) and
    ``rhs`` (C,) are scratch, so a compiled loop over runs allocates nothing per sample."""
    n_chan = error.shape[0]
    for c in range(n_chan):
        rhs[c] = reference_acceleration[c] - disturbance[c] - kp[c] * error[c] - kd[c] * error_rate[c]
        for j in range(n_chan):
            mat[c, j] = input_gain[c, j]
    _solve_in_place(mat, rhs)
    for j in range(n_chan):
        command[j] = rhs[j]
        lim = limit[j]
        applied[j] = min(max(rhs[j], -lim), lim)


@njit(cache=True, inline="always")
def compensated_law_kernel(tick, t, state, params, noise, table, error_source, rate_source, reference,
                           reference_velocity, disturbance, reference_acceleration, input_gain_signal,
                           applied, command):
    """Kernel of :class:`DisturbanceRejectionController` for one run (contract: :mod:`wheelsim.sim.protocols`).

    e = error_source - reference and e' = rate_source - reference_velocity when the reference is
    wired (measured errors), else the observer's e^, e'^ as they are; f^ and q_d'' are zero when
    unwired; G is the wired gain signal or the block's own. Then :func:`compensated_law_run`.

    params = [K_p (C), K_d (C), limit (C), G (C x C)]; state = scratch [e, e', f^, q_d'', mat (C x C), rhs].
    """
    n = error_source.shape[0]
    kp = vector_view(params, 0, n)
    kd = vector_view(params, n, n)
    lim = vector_view(params, 2 * n, n)
    e = vector_view(state, 0, n)
    de = vector_view(state, n, n)
    fh = vector_view(state, 2 * n, n)
    ra = vector_view(state, 3 * n, n)
    mat = matrix_view(state, 4 * n, n, n)
    rhs = vector_view(state, 4 * n + n * n, n)
    for c in range(n):
        if reference.shape[0] > 0:
            e[c] = error_source[c] - reference[c]
            de[c] = rate_source[c] - reference_velocity[c]
        else:
            e[c] = error_source[c]
            de[c] = rate_source[c]
        fh[c] = disturbance[c] if disturbance.shape[0] > 0 else 0.0
        ra[c] = reference_acceleration[c] if reference_acceleration.shape[0] > 0 else 0.0
    if input_gain_signal.shape[0] > 0:
        gain = matrix_view(input_gain_signal, 0, n, n)
    else:
        gain = matrix_view(params, 3 * n, n, n)
    compensated_law_run(e, de, fh, ra, kp, kd, gain, lim, command, applied, mat, rhs)


def _per_run(value, batch: int, n: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.ascontiguousarray(np.broadcast_to(arr, (batch, n)))
    except ValueError:
        raise ValueError(f"{what} has shape {arr.shape}; expected a scalar, ({n},) or ({batch}, {n})") from None


def _square_gain(input_gain, batch: int, n: int) -> np.ndarray:
    g = input_gain_matrix(input_gain, batch, n)
    if g.shape[2] != n:
        raise ValueError(f"the compensated law needs a square input gain ({n} x {n}), got {g.shape[1:]}")
    return g


class DisturbanceRejectionController(KernelBlockMixin):
    """Batched disturbance-compensated LQR law on C channels (as many motors); an engine block.

    Parameters
    ----------
    kp, kd
        K_p [1/s^2], K_d [1/s]: scalar, per channel (C,) or (B, C); see :meth:`from_lqr`.
    input_gain
        Nominal G = M_d^-1 B0: scalar or (C,) (diagonal), (C, C), or per run (B, C, C). A
        time-varying G can be passed to :meth:`step` or read from the bus (``input_gain_signal``).
    period
        Sample period [s].
    limit
        Voltage limit V_max per motor: scalar, (C,) or (B, C); default none.
    channels
        Channel labels (C of them).
    error_source
        ``"observer"`` (e^, e'^ from the observer's outputs) or ``"measured"``.
    observer
        Output prefix of the :class:`~wheelsim.estimation.eso.ExtendedStateObserver` block, or
        None for no compensation (f^ = 0; needs ``error_source="measured"``).
    reference, reference_velocity, reference_acceleration
        Bus signals q_d, q_d', q_d''. ``reference_acceleration=None`` drops the feed-forward
        (pair it with an observer that has none either, see the module docstring).
    measurement, measurement_velocity
        Bus signals q, q' (measured), used when ``error_source="measured"``.
    output
        Bus signal for the APPLIED voltage (also the observer's input); the unsaturated command
        goes to ``{output}_command``.

    In a loop it runs its kernel, :func:`compensated_law_kernel`; :meth:`step` is the same law
    for use outside a loop.
    """

    kernel = staticmethod(compensated_law_kernel)

    def __init__(
        self,
        kp,
        kd,
        input_gain,
        period: float,
        limit=np.inf,
        channels: Sequence[str] = ("x", "y", "theta"),
        error_source: str = "observer",
        observer: str | None = "eso",
        reference: str = "reference",
        reference_velocity: str = "reference_velocity",
        reference_acceleration: str | None = "reference_acceleration",
        measurement: str = "pose_measured",
        measurement_velocity: str = "velocity_measured",
        input_gain_signal: str | None = None,
        output: str = "voltage",
        motors: Sequence[str] | None = None,
        name: str = "disturbance_rejection",
        unit: str = "V",
    ) -> None:
        if error_source not in ("observer", "measured"):
            raise ValueError(f"error_source must be 'observer' or 'measured', got {error_source!r}")
        if observer is None and error_source == "observer":
            raise ValueError("error_source='observer' needs an observer; use error_source='measured' without one")
        if not period > 0:
            raise ValueError(f"sample period must be positive, got {period!r}")
        if np.any(np.asarray(kp, dtype=float) <= 0) or np.any(np.asarray(kd, dtype=float) <= 0):
            raise ValueError("K_p and K_d must be positive (s^2 + K_d s + K_p Hurwitz)")
        if np.any(np.asarray(limit, dtype=float) <= 0):
            raise ValueError("voltage limit must be positive")
        self.name = name
        self.period = float(period)
        self.latency = 0.0
        self.channels = tuple(channels)
        n = len(self.channels)
        self.kp, self.kd, self.limit = kp, kd, limit
        self.input_gain = input_gain
        if np.ndim(input_gain) < 3:
            g = _square_gain(input_gain, 1, n)[0]
            if np.linalg.cond(g) > 1e12:
                raise ValueError("input gain G = M_d^-1 B0 is singular: the law needs G^-1")
        self.error_source, self.observer = error_source, observer
        self.reference, self.reference_velocity = reference, reference_velocity
        self.reference_acceleration = reference_acceleration
        self.measurement, self.measurement_velocity = measurement, measurement_velocity
        self.input_gain_signal = input_gain_signal
        self.output = output
        wanted: list[str | None] = []
        if error_source == "observer":
            wanted += [f"{observer}_error", f"{observer}_error_rate"]
        else:
            wanted += [measurement, reference, measurement_velocity, reference_velocity]
        if observer is not None:
            wanted.append(f"{observer}_disturbance")
        wanted += [reference_acceleration, input_gain_signal]
        self.inputs = tuple(dict.fromkeys(s for s in wanted if s is not None))
        #: shape each input signal must have (checked when the loop is built)
        self.input_shapes = {name: (n,) for name in self.inputs}
        if input_gain_signal is not None:
            self.input_shapes[input_gain_signal] = (n, n)
        labels = tuple(motors) if motors is not None else self.channels
        self.outputs = {
            output: SignalSpec((n,), unit, labels),
            f"{output}_command": SignalSpec((n,), unit, labels),
        }
        self._out = None

    @classmethod
    def from_lqr(cls, position_weight, velocity_weight, input_weight, input_gain, period, **kwargs):
        """Build with K_p, K_d from the double-integrator LQR (:func:`wheelsim.control.lqr.lqr_gains`)."""
        kp, kd = lqr_gains(position_weight, velocity_weight, input_weight)
        return cls(kp, kd, input_gain, period, **kwargs)

    @property
    def kernel_inputs(self) -> tuple[str | None, ...]:
        if self.error_source == "observer":
            sources = (f"{self.observer}_error", f"{self.observer}_error_rate", None, None)
        else:
            sources = (self.measurement, self.measurement_velocity, self.reference, self.reference_velocity)
        fhat = None if self.observer is None else f"{self.observer}_disturbance"
        return sources + (fhat, self.reference_acceleration, self.input_gain_signal)

    def kernel_setup(self, batch: int) -> KernelSetup:
        """Per-run gains [K_p, K_d, limit, G] and scratch (:func:`compensated_law_kernel`)."""
        n = len(self.channels)
        self._kp = _per_run(self.kp, batch, n, "K_p")
        self._kd = _per_run(self.kd, batch, n, "K_d")
        self._lim = _per_run(self.limit, batch, n, "voltage limit")
        self._gain = _square_gain(self.input_gain, batch, n)
        params = np.hstack([self._kp, self._kd, self._lim, self._gain.reshape(batch, -1)])
        zero = np.zeros((batch, n))
        return KernelSetup(np.zeros((batch, 5 * n + n * n)), params, {self.output: zero, f"{self.output}_command": zero})

    def reset(self, batch: int, rngs=None) -> dict[str, np.ndarray]:
        """Gains of ``batch`` runs; zero held voltages."""
        out = KernelBlockMixin.reset(self, batch, rngs)
        n = len(self.channels)
        self._zero = np.zeros((batch, n))
        self._command = np.zeros((batch, n))
        self._out = np.zeros((batch, n))
        return out

    def step(self, error, error_rate, disturbance=None, reference_acceleration=None, input_gain=None) -> np.ndarray:
        """Return the applied (clipped) voltages (B, C) for e, e', f^ and q_d'' (each (B, C)).

        ``disturbance`` None means f^ = 0 and ``reference_acceleration`` None means q_d'' = 0.
        The unsaturated command is kept in :attr:`command`.
        """
        batch = self._out.shape[0]
        n = len(self.channels)

        def arr(x):
            return self._zero if x is None else np.ascontiguousarray(x, dtype=float)

        g = self._gain if input_gain is None else _square_gain(input_gain, batch, n)
        compensated_law(
            arr(error), arr(error_rate), arr(disturbance), arr(reference_acceleration),
            self._kp, self._kd, g, self._lim, self._command, self._out,
        )
        return self._out.copy()

    @property
    def command(self) -> np.ndarray:
        """The last unsaturated command u_c (B, C)."""
        return self._command.copy()
