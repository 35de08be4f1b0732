"""Identification of a DC motor's viscous friction B and inertia J from bench records (seed 001 sec. 2.1).

The bench procedure of seed 001 (secs. 2.1 and 3.2): the suspended, unloaded motor is driven by
a sequence of constant voltages; each is held until the speed is steady, then the voltage is
removed and the motor coasts to rest (the "run-down test"). From the records of time, voltage
and speed:

* every steady state gives the viscous friction by seed 001 eq. (6), from K_t i = B w with
  i = (V - K_e w) / R_a:

      B = (K_t / w) (V - K_e w) / R_a ;

* every run-down gives the mechanical time constant t_m, the time the speed takes to fall to
  e^-1 of its steady value. With the armature open (no current) the motor obeys
  J dw/dt + B w = 0 (eq. 7), so w(t) = w_ss exp(-(t - t0) B / J) (eq. 8) and

      J = t_m B                                                                  (eq. 9).

  If the driver instead shorts the armature when the voltage is removed, the back-EMF current
  brakes it too, J dw/dt + (B + K_t K_e / R_a) w = 0, and J = t_m (B + K_t K_e / R_a);
  :func:`identify_motor` takes ``armature_open=False`` for that case.

t_m is found robustly against the coarse, noisy speed of a Hall-pulse encoder by one of three
methods (:func:`run_down_time_constant`):

``"fit"`` (default)
    least-squares fit of A exp(-(t - t0)/t_m) to every speed sample of the run-down after t0,
    amplitude A free. The optimal A is linear in the data, so the fit is a one-dimensional search
    over t_m ("variable projection": Golub & Pereyra 1973). Samples near zero speed are kept
    (they carry the tail), no logarithm is taken (so zero or negative noisy samples do no harm),
    and the free amplitude absorbs any constant delay of the speed samples, such as the half
    window of a pulse-counting encoder.
``"area"``
    t_m = (1 / w_ss) * integral of w from t0 to the end of the run-down, exact for eq. (8) when
    the run-down is complete. With pulse-counting samples (each the mean speed over the interval
    before its time stamp) the backward-rectangle sum is the counted angle, exact to one pulse.
``"crossing"``
    the literal definition: the speed smoothed by a centred moving average, the first crossing
    of w_ss / e found by linear interpolation, minus ``sample_delay`` (use half the counting
    window for a pulse-counting encoder).

Everything here is plain numpy/scipy on arrays, usable on real recorded data as well as on
simulated records.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .motor import DCMotorParams

__all__ = [
    "RUN_DOWN_METHODS",
    "viscous_friction_from_steady_state",
    "inertia_from_run_down",
    "voltage_segments",
    "run_down_time_constant",
    "RunDownFit",
    "fit_run_down",
    "MotorIdentification",
    "identify_motor",
]

#: Names accepted by :func:`run_down_time_constant`.
RUN_DOWN_METHODS = ("fit", "area", "crossing")


def viscous_friction_from_steady_state(voltage, speed, torque_constant, back_emf_constant, resistance):
    """Viscous friction from one steady state, seed 001 eq. (6).

    .. math:: B = \\frac{K_t}{\\omega} \\, \\frac{V - K_e \\omega}{R_a}

    Parameters
    ----------
    voltage
        Armature voltage V [V], scalar or array.
    speed
        Steady speed w [rad/s] at that voltage (same shape, non-zero).
    torque_constant, back_emf_constant, resistance
        K_t [N m/A], K_e [V s/rad], R_a [ohm], referred to the shaft whose speed is given.

    Returns
    -------
    B [N m s/rad], the shape of ``voltage`` and ``speed`` broadcast.
    """
    voltage = np.asarray(voltage, dtype=float)
    speed = np.asarray(speed, dtype=float)
    return torque_constant / speed * (voltage - back_emf_constant * speed) / resistance


def inertia_from_run_down(run_down_time, viscous_friction, electrical_damping=0.0):
    """Inertia from the run-down time constant, seed 001 eq. (9): J = t_m (B + D_e).

    ``electrical_damping`` D_e is 0 for an open armature (the seed's case, eq. 7) and
    K_t K_e / R_a when the armature is shorted during the run-down.
    """
    return np.asarray(run_down_time, dtype=float) * (np.asarray(viscous_friction, dtype=float) + electrical_damping)


def voltage_segments(voltage, tolerance: float = 0.05) -> list[tuple[int, int, float]]:
    """Split a voltage record into runs of (nearly) constant voltage.

    A new segment starts at every sample whose voltage differs from the previous sample's by more
    than ``tolerance`` [V]; a segment's level is the mean of its samples. The voltage at a sample
    is taken to be the one applied from that sample's time on (zero-order hold), so the first
    sample of a segment is where the change happened.

    Returns
    -------
    list of (first index, one-past-last index, level)
    """
    voltage = np.asarray(voltage, dtype=float)
    if voltage.ndim != 1 or voltage.size == 0:
        raise ValueError("voltage must be a non-empty 1-D record")
    starts = np.concatenate([[0], np.flatnonzero(np.abs(np.diff(voltage)) > tolerance) + 1])
    ends = np.concatenate([starts[1:], [voltage.size]])
    return [(int(a), int(b), float(voltage[a:b].mean())) for a, b in zip(starts, ends)]


def _moving_average(values: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average of odd ``width``; the ends use the samples available."""
    if width <= 1:
        return values.copy()
    kernel = np.ones(width)
    return np.convolve(values, kernel, mode="same") / np.convolve(np.ones_like(values), kernel, mode="same")


def _fit_time_constant(t: np.ndarray, y: np.ndarray, upper: float, offset: bool = False) -> tuple[float, float, float]:
    """(tau, A, c) minimising sum (y - A exp(-t/tau) + c)^2, A and c eliminated (variable projection).

    Without ``offset`` c is 0. With it, c is free: the model of a run-down against a constant
    (dry, Coulomb) friction torque T_f, J dw/dt = -B w - T_f, whose solution is
    w = (w0 + c) exp(-t B/J) - c with c = T_f / B until the motor stops.
    """

    def residual(log_tau: float) -> float:
        e = np.exp(-t / np.exp(log_tau))
        ee = e @ e
        if offset:  # SSE - y'y = -b' G^-1 b, G the Gram matrix of (e, 1) and b = (y'e, y'1)
            n, se, ye, ys = float(t.size), e.sum(), y @ e, y.sum()
            det = n * ee - se * se
            if det <= 1e-12 * n * ee:  # e nearly constant: only the constant is fitted
                return -(ys * ys) / n
            return -(n * ye * ye - 2.0 * se * ye * ys + ee * ys * ys) / det
        return -((y @ e) ** 2) / ee if ee > 0 else 0.0  # SSE minus the constant sum y^2

    lower = max(1e-6, 0.05 * float(np.min(np.diff(t))) if t.size > 1 else 1e-6)
    grid = np.linspace(np.log(lower), np.log(upper), 241)
    values = np.array([residual(g) for g in grid])
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    if hi > lo:
        from scipy.optimize import minimize_scalar  # here for speed: scipy.optimize takes ~0.2-0.4 s and validating imports this module (issue 12)
        best = minimize_scalar(residual, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        log_tau = float(best.x) if best.fun <= values[i] else float(grid[i])
    else:
        log_tau = float(grid[i])
    tau = float(np.exp(log_tau))
    e = np.exp(-t / tau)
    if offset:
        gram = np.array([[e @ e, e.sum()], [e.sum(), float(t.size)]])
        amplitude, constant = np.linalg.lstsq(gram, np.array([y @ e, y.sum()]), rcond=None)[0]
        return tau, float(amplitude), float(-constant)
    return tau, float((y @ e) / (e @ e)), 0.0


def run_down_time_constant(
    time,
    speed,
    start: float,
    steady_speed: float,
    method: str = "fit",
    end: float | None = None,
    smoothing: int = 5,
    sample_delay: float = 0.0,
) -> float:
    """Run-down time t_m: time for the speed to fall to e^-1 of ``steady_speed`` (seed 001 eq. 9).

    Parameters
    ----------
    time, speed
        1-D records [s], [rad/s].
    start
        t0, the time the voltage was removed; samples with time > t0 (and <= ``end``) are used.
    steady_speed
        w_ss, the speed before the voltage was removed [rad/s] (sign kept).
    method
        ``"fit"``, ``"area"`` or ``"crossing"`` (see the module docstring).
    end
        Last time of the run-down; default the end of the record.
    smoothing
        Width (samples) of the centred moving average of ``"crossing"``.
    sample_delay
        Delay of the speed samples behind the true speed [s], subtracted by ``"crossing"``
        (half the counting window for a pulse-counting encoder).

    Returns
    -------
    t_m [s]; NaN when the record holds too few run-down samples (or, for ``"crossing"``, the speed
    never reaches w_ss / e).
    """
    if method not in RUN_DOWN_METHODS:
        raise ValueError(f"method must be one of {RUN_DOWN_METHODS}, got {method!r}")
    time = np.asarray(time, dtype=float)
    speed = np.asarray(speed, dtype=float)
    if steady_speed == 0:
        raise ValueError("the steady speed before a run-down must be non-zero")
    end = float(time[-1]) if end is None else float(end)
    sel = (time > start) & (time <= end)
    t = time[sel] - start
    y = speed[sel] / steady_speed  # normalised: falls from about 1 to 0
    if t.size < 2:
        return float("nan")
    if method == "fit":
        tau, _, _ = _fit_time_constant(t, y, upper=10.0 * (end - start))
        return tau
    if method == "area":
        widths = np.diff(np.concatenate([[0.0], t]))
        return float(np.sum(y * widths))
    # crossing
    smooth = _moving_average(y, int(smoothing) | 1)
    level = np.exp(-1.0)
    below = np.flatnonzero(smooth <= level)
    if below.size == 0:
        return float("nan")
    j = int(below[0])
    if j == 0:
        t_cross = t[0]
    else:
        y0, y1 = smooth[j - 1], smooth[j]
        t_cross = t[j - 1] + (y0 - level) / (y0 - y1) * (t[j] - t[j - 1])
    return float(t_cross - sample_delay)


@dataclass(frozen=True)
class RunDownFit:
    """One run-down fitted by :func:`fit_run_down`: w(t) = w_ss (A exp(-(t - t0)/t_m) - c).

    Attributes
    ----------
    time_constant
        t_m [s]; NaN when the fit failed (too few samples, or t_m at the search bound).
    amplitude, offset
        A and c, as fractions of the steady speed (c = T_f / (B w_ss) for a dry friction T_f).
    start, end
        t0 and the time of the last sample fitted [s].
    samples
        Number of samples fitted.
    """

    time_constant: float
    amplitude: float
    offset: float
    start: float
    end: float
    samples: int


def fit_run_down(
    time,
    speed,
    start: float,
    steady_speed: float,
    end: float | None = None,
    *,
    dry_friction: bool = True,
    floor: float = 0.1,
    guard: int = 1,
) -> RunDownFit:
    """Least-squares run-down fit with an optional dry-friction offset (seed 001 eqs. 7-9 extended).

    Against a constant friction torque T_f the run-down obeys J dw/dt = -B w - T_f sgn(w), so
    until the motor stops w(t) = (w0 + c) exp(-(t - t0)/t_m) - c with t_m = J/B and c = T_f/B
    (Coulomb friction: Olsson et al. 1998); with ``dry_friction=False`` c = 0 and this
    is the seed's eq. (8). A and c are linear in the data and eliminated (variable projection,
    Golub & Pereyra 1973), so the fit is a search over t_m alone, as in
    :func:`run_down_time_constant`. The free amplitude absorbs a constant delay of the samples.

    Samples are used from the ``guard``-th after the first one past t0 (that one may straddle the
    moment the voltage was removed) up to the last before the speed, smoothed over 5 samples, first
    falls below ``floor`` times the steady speed: the fit stops before the motor does, where the
    model no longer holds (the speed stays at zero).

    Parameters
    ----------
    time, speed
        1-D records [s], [rad/s].
    start
        t0, the time the voltage was removed [s].
    steady_speed
        w_ss before the removal [rad/s], non-zero (its sign is kept).
    end
        Last time of the run-down; default the end of the record.
    dry_friction
        Fit the offset c (default) or not.
    floor
        Fraction of w_ss at which the fitted part ends.
    guard
        Samples skipped after the first one past t0.

    Returns
    -------
    RunDownFit
    """
    time = np.asarray(time, dtype=float)
    speed = np.asarray(speed, dtype=float)
    if steady_speed == 0:
        raise ValueError("the steady speed before a run-down must be non-zero")
    end = float(time[-1]) if end is None else float(end)
    idx = np.flatnonzero((time > start) & (time <= end))[int(guard):]
    y = speed[idx] / steady_speed
    below = np.flatnonzero(_moving_average(y, 5) < floor)
    if below.size:
        idx, y = idx[: below[0]], y[: below[0]]
    need = 4 if dry_friction else 3
    if idx.size < need:
        return RunDownFit(float("nan"), float("nan"), float("nan"), float(start), float("nan"), int(idx.size))
    t = time[idx] - start
    upper = 20.0 * float(t[-1])
    tau, amplitude, offset = _fit_time_constant(t, y, upper=upper, offset=dry_friction)
    if tau >= 0.999 * upper:  # no decay resolved within the window
        tau = float("nan")
    return RunDownFit(tau, amplitude, offset, float(start), float(time[idx[-1]]), int(idx.size))


@dataclass(frozen=True)
class MotorIdentification:
    """What :func:`identify_motor` found: one entry per constant-voltage step, and the averages.

    Attributes
    ----------
    record
        Index of the record (row of the input arrays) each step came from.
    voltage
        Level V of each step [V].
    steady_speed
        Mean speed over the steady-state window of each step [rad/s].
    viscous_friction
        B of each step by seed 001 eq. (6) [N m s/rad].
    run_down_time
        t_m of the run-down that follows each step [s]; NaN when none follows.
    inertia
        J of each step by eq. (9) [kg m^2]; NaN when no run-down follows.
    step_start, run_down_start, run_down_end
        Times bounding each step and its run-down [s] (NaN when there is no run-down).
    method
        The run-down method used.
    armature_open
        Whether the run-down was taken as an open armature (eq. 7) or a shorted one.
    """

    record: np.ndarray
    voltage: np.ndarray
    steady_speed: np.ndarray
    viscous_friction: np.ndarray
    run_down_time: np.ndarray
    inertia: np.ndarray
    step_start: np.ndarray
    run_down_start: np.ndarray
    run_down_end: np.ndarray
    method: str
    armature_open: bool

    @property
    def viscous_friction_mean(self) -> float:
        """Average of B over the steps, as seed 001 Table 1 reports it [N m s/rad]."""
        return float(np.mean(self.viscous_friction))

    @property
    def inertia_mean(self) -> float:
        """Average of J over the steps with a run-down [kg m^2]."""
        valid = np.isfinite(self.inertia)
        return float(np.mean(self.inertia[valid])) if valid.any() else float("nan")

    def motor(self, base: DCMotorParams, source: str = "identified (seed 001 eqs. 6, 9)") -> DCMotorParams:
        """``base`` with B and J replaced by the identified averages (for k and T of eq. 10)."""
        return replace(base, viscous_friction=self.viscous_friction_mean, inertia=self.inertia_mean, source=source)


def identify_motor(
    time,
    voltage,
    speed,
    torque_constant: float,
    back_emf_constant: float,
    resistance: float,
    *,
    steady_window: float | None = None,
    run_down_method: str = "fit",
    armature_open: bool = True,
    voltage_tolerance: float = 0.05,
    smoothing: int = 5,
    sample_delay: float = 0.0,
) -> MotorIdentification:
    """Identify B and J from bench records of voltage steps and run-downs (seed 001 eqs. 6, 9).

    Every segment of constant non-zero voltage (see :func:`voltage_segments`) is a step: its speed
    is averaged over the last ``steady_window`` seconds (default: its second half) and B follows
    from eq. (6). When the next segment has zero voltage it is the step's run-down: t_m comes from
    :func:`run_down_time_constant` and J from eq. (9).

    Parameters
    ----------
    time
        Sample times (T,) [s], increasing.
    voltage, speed
        Records (T,), or (R, T) for R records sharing the time axis (e.g. one per PWM level) [V],
        [rad/s]. The voltage at a sample is the one applied from that time on.
    torque_constant, back_emf_constant, resistance
        K_t, K_e, R_a, referred to the shaft whose speed is recorded (known from the datasheet or
        a separate test; seed 001 sec. 2.1).
    steady_window
        Length of the averaging window at the end of each step [s].
    run_down_method
        ``"fit"`` (default), ``"area"`` or ``"crossing"``.
    armature_open
        True (default): the voltage removal opens the armature, J = t_m B (eq. 9). False: it shorts
        it, J = t_m (B + K_t K_e / R_a).
    voltage_tolerance
        Voltage change [V] that starts a new segment; also the largest |V| counted as "removed".
    smoothing, sample_delay
        Passed to the ``"crossing"`` method.

    Notes
    -----
    The segments suit an exactly commanded voltage, as the simulated bench records. A logged
    voltage with noise splits into pieces wherever two neighbouring samples differ by more than
    ``voltage_tolerance``; :func:`wheelsim.identification.robust.identify_recording` finds the
    steps of such a log as plateaus instead.

    Returns
    -------
    MotorIdentification
    """
    time = np.asarray(time, dtype=float)
    voltage = np.atleast_2d(np.asarray(voltage, dtype=float))
    speed = np.atleast_2d(np.asarray(speed, dtype=float))
    if time.ndim != 1 or voltage.shape != speed.shape or voltage.shape[1] != time.size:
        raise ValueError("time must be (T,) and voltage, speed (T,) or (R, T) of the same shape")
    if np.any(np.diff(time) <= 0):
        raise ValueError("time must be increasing")
    electrical = 0.0 if armature_open else torque_constant * back_emf_constant / resistance
    rows: list[tuple] = []
    for r in range(voltage.shape[0]):
        segs = voltage_segments(voltage[r], voltage_tolerance)
        for i, (a, b, level) in enumerate(segs):
            if abs(level) <= voltage_tolerance:
                continue
            t_end = time[b - 1]
            window = 0.5 * (t_end - time[a]) if steady_window is None else steady_window
            sel = slice(a, b)
            in_window = time[sel] > t_end - window
            if not in_window.any():
                raise ValueError(f"step at t = {time[a]:g} s of record {r} has no samples in its steady window "
                                 "(a noisy voltage log? wheelsim.identification.robust.identify_recording finds "
                                 "its steps as plateaus)")
            w_ss = float(np.mean(speed[r, sel][in_window]))
            B = float(viscous_friction_from_steady_state(level, w_ss, torque_constant, back_emf_constant, resistance))
            t_m = rd_start = rd_end = float("nan")
            if i + 1 < len(segs) and abs(segs[i + 1][2]) <= voltage_tolerance:
                na, nb, _ = segs[i + 1]
                rd_start = float(time[na])
                rd_end = float(time[nb - 1])
                t_m = run_down_time_constant(
                    time, speed[r], rd_start, w_ss, method=run_down_method, end=rd_end,
                    smoothing=smoothing, sample_delay=sample_delay,
                )
            J = float(inertia_from_run_down(t_m, B, electrical))
            rows.append((r, level, w_ss, B, t_m, J, float(time[a]), rd_start, rd_end))
    if not rows:
        raise ValueError("the records hold no step of non-zero voltage")
    cols = [np.array(c) for c in zip(*rows)]
    return MotorIdentification(
        record=cols[0].astype(int),
        voltage=cols[1],
        steady_speed=cols[2],
        viscous_friction=cols[3],
        run_down_time=cols[4],
        inertia=cols[5],
        step_start=cols[6],
        run_down_start=cols[7],
        run_down_end=cols[8],
        method=run_down_method,
        armature_open=armature_open,
    )
