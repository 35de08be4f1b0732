"""B, J (and a dry friction) with confidence intervals from one noisy bench recording.

The seed 001 procedure (secs. 2.1, 3.2; :mod:`wheelsim.models.motor_identification`) made
robust for a user's own log of voltage steps and run-downs:

1. **Levels.** The constant-voltage steps are the plateaus of the logged voltage
   (:func:`~wheelsim.identification.plateaus.find_plateaus`: median filter, noise-scaled tolerance,
   minimum dwell), whatever the noise of the log. A plateau near 0 V following a step is its
   run-down.
2. **Steady states.** Over the trailing ``steady_fraction`` of each step the speed w_k, voltage
   V_k and (if logged) current i_k are averaged. The motor torque is K_t i_k when the current is
   measured (then R_a is not needed), else K_t (V_k - K_e w_k)/R_a (seed 001 eq. 6). The steady
   torque balance, with a dry (Coulomb) friction T_f (Olsson et al. 1998),

   .. math:: K_t i_k = B w_k + T_f \\operatorname{sgn} w_k ,

   is fitted by least squares over the steps (``friction="coulomb"``), so T_f does not leak into
   B; ``friction="viscous"`` takes T_f = 0 and B as the mean of eq. (6) over the steps, the seed's
   "average of values", which reads T_f / w_k as extra viscous friction (B_apparent = B + T_f/w).
3. **Run-downs.** Each run-down is fitted with w = w_ss (A exp(-t/t_m) - c)
   (:func:`~wheelsim.models.motor_identification.fit_run_down`; c = T_f/(B w_ss), free), so
   t_m = J/(B + D_e) and J = mean(t_m) (B + D_e) (seed 001 eq. 9), D_e = K_t K_e / R_a when the
   driver shorts the armature at 0 V and 0 when it opens it (the seed's case, eq. 7).
4. **Intervals.** The steps and the run-downs are resampled independently (bootstrap, seeded),
   every replicate refits B, T_f and J, and the intervals are the expanded percentile intervals of
   :mod:`~wheelsim.identification.bootstrap` (steps: n - 2 degrees of freedom for the line, n - 1
   for the mean; J takes the smaller of its two groups' tails, the wider interval).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ConfigError
from ..models.motor_identification import fit_run_down, viscous_friction_from_steady_state
from .bootstrap import bootstrap_replicates, expanded_interval, expanded_tail
from .plateaus import Plateau, find_plateaus, noise_std
from .recording import Recording

__all__ = [
    "IdentificationError",
    "Estimate",
    "Steps",
    "RunDowns",
    "RecordingIdentification",
    "identify_recording",
    "identify_from_recording",
]

#: a step whose steady speed is below this fraction of the fastest step's is stalled (excluded)
STALL_FRACTION = 0.02
#: a plateau within this fraction of the largest |level| of 0 V (or within 6 noise std) is "off"
OFF_FRACTION = 0.02


class IdentificationError(ValueError):
    """The recording does not hold what the identification needs (steps, run-downs, constants)."""


@dataclass(frozen=True)
class Estimate:
    """A value and its confidence interval [low, high] (NaN bounds: too few units for one)."""

    value: float
    low: float
    high: float


@dataclass(frozen=True)
class Steps:
    """The constant-voltage steps, one entry each (arrays)."""

    start: np.ndarray         #: time of the first sample [s]
    end: np.ndarray           #: time of the last sample [s]
    window_start: np.ndarray  #: start of the steady window [s]
    voltage: np.ndarray       #: mean logged voltage over the plateau [V]
    speed: np.ndarray         #: mean speed over the window [rad/s]
    current: np.ndarray       #: mean current over the window [A] (NaN when not logged)
    torque: np.ndarray        #: motor torque K_t i (or eq. 6's K_t (V - K_e w)/R_a) [N m]
    apparent_B: np.ndarray    #: torque / speed, the seed's per-step B of eq. (6) [N m s/rad]
    used: np.ndarray          #: bool: in the fit (False: stalled)


@dataclass(frozen=True)
class RunDowns:
    """The run-downs, one entry each (arrays)."""

    step: np.ndarray           #: index of the step it follows
    start: np.ndarray          #: t0, the first sample at 0 V [s]
    end: np.ndarray            #: last sample of the plateau [s]
    fit_end: np.ndarray        #: last sample fitted [s]
    steady_speed: np.ndarray   #: w_ss of the step [rad/s]
    time_constant: np.ndarray  #: t_m [s] (NaN: fit failed)
    amplitude: np.ndarray      #: A (fraction of w_ss)
    offset: np.ndarray         #: c (fraction of w_ss)
    samples: np.ndarray        #: samples fitted


@dataclass(frozen=True)
class RecordingIdentification:
    """What :func:`identify_recording` found.

    ``viscous_friction`` B [N m s/rad], ``inertia`` J [kg m^2] and ``dry_friction`` T_f [N m]
    with their ``confidence`` intervals; the steps, run-downs and plateaus they came from; how the
    torque was obtained (``torque_from``: "current" or "voltage"); notes on what was excluded;
    ``voltage_check``, B from the voltage (eq. 6) when the current gave it and K_e, R_a are known
    (a cross-check of the constants; NaN otherwise).
    """

    viscous_friction: Estimate
    inertia: Estimate
    dry_friction: Estimate
    confidence: float
    friction: str
    torque_from: str
    armature_open: bool
    electrical_damping: float
    steps: Steps
    run_downs: RunDowns
    plateaus: list[Plateau]
    voltage_noise: float
    bootstrap: int
    seed: int
    constants: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    voltage_check: float = float("nan")

    def to_dict(self) -> dict:
        """Plain JSON-able dict (arrays as lists, NaN as None)."""

        def clean(v):
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, np.ndarray):
                return clean(v.tolist())
            if isinstance(v, (float, np.floating)):
                return None if not np.isfinite(v) else float(v)
            if isinstance(v, np.bool_):
                return bool(v)
            if isinstance(v, np.integer):
                return int(v)
            return v

        return clean(asdict(self))


def _line_fit(speed: np.ndarray, torque: np.ndarray, idx: np.ndarray, coulomb: bool) -> tuple[np.ndarray, np.ndarray]:
    """(B, T_f) over resampled step indices ``idx`` (..., n): least squares, or eq. (6) averaged."""
    w, q = speed[idx], torque[idx]
    if not coulomb:
        return np.mean(q / w, axis=-1), np.zeros(idx.shape[:-1])
    s = np.sign(w)
    sww, sws, sss = (w * w).sum(-1), (w * s).sum(-1), (s * s).sum(-1)
    swq, ssq = (w * q).sum(-1), (s * q).sum(-1)
    det = sww * sss - sws * sws
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = det > 1e-12 * sww * sss
        B = np.where(ok, (sss * swq - sws * ssq) / det, np.nan)
        Tf = np.where(ok, (sww * ssq - sws * swq) / det, np.nan)
    return B, Tf


def identify_recording(
    time,
    voltage,
    speed,
    torque_constant: float,
    back_emf_constant: float | None = None,
    resistance: float | None = None,
    current=None,
    *,
    armature_open: bool = True,
    friction: str = "coulomb",
    min_dwell: float = 0.3,
    level_tolerance: float | None = None,
    steady_fraction: float = 0.5,
    run_down_floor: float = 0.1,
    bootstrap: int = 4000,
    confidence: float = 0.95,
    seed: int = 0,
) -> RecordingIdentification:
    """Identify B, J and a dry friction with bootstrap intervals from one bench recording.

    See the module docstring for the method. The recording holds steps of constant voltage held
    until the speed is steady, each (for J) followed by a run-down at 0 V.

    Parameters
    ----------
    time
        Sample times (T,) [s], increasing.
    voltage
        Applied (logged) armature voltage (T,) [V], noisy or not.
    speed
        Shaft speed (T,) [rad/s].
    torque_constant, back_emf_constant, resistance
        K_t [N m/A], K_e [V s/rad], R_a [ohm] of that shaft. K_e and R_a are needed unless
        ``current`` is given (and, for a shorted armature, always).
    current
        Measured armature current (T,) [A], or None.
    armature_open
        The driver opens the armature at 0 V (default; J = t_m B) or shorts it (J = t_m (B + D_e)).
    friction
        ``"coulomb"`` (default): fit B and T_f; ``"viscous"``: T_f = 0, B averaged from eq. (6).
    min_dwell, level_tolerance
        Plateau detection (:func:`~wheelsim.identification.plateaus.find_plateaus`).
    steady_fraction
        Trailing fraction of each step averaged as its steady state.
    run_down_floor
        The run-down fit stops where the speed falls below this fraction of w_ss.
    bootstrap, confidence, seed
        Replicates, interval level and seed of the bootstrap.

    Returns
    -------
    RecordingIdentification

    Raises
    ------
    IdentificationError
        No usable step, too few steps for the fit, a missing constant, no usable run-down.
    """
    if friction not in ("coulomb", "viscous"):
        raise IdentificationError(f"friction must be 'coulomb' or 'viscous', got {friction!r}")
    time = np.asarray(time, dtype=float)
    voltage = np.asarray(voltage, dtype=float)
    speed = np.asarray(speed, dtype=float)
    current = None if current is None else np.asarray(current, dtype=float)
    arrays = [voltage, speed] + ([current] if current is not None else [])
    if time.ndim != 1 or any(a.shape != time.shape for a in arrays):
        raise IdentificationError("time, voltage, speed (and current) must be 1-D records of one length")
    if not all(np.all(np.isfinite(a)) for a in [time, *arrays]):
        raise IdentificationError("the records must be finite (no NaN or infinity)")
    if current is None and (back_emf_constant is None or resistance is None):
        raise IdentificationError("without a measured current, B needs motor.back_emf_constant and motor.resistance "
                                  "(seed 001 eq. 6)")
    if not armature_open and (back_emf_constant is None or resistance is None):
        raise IdentificationError("a shorted armature (armature_open: false) needs motor.back_emf_constant and "
                                  "motor.resistance for its electrical damping K_t K_e / R_a")
    coulomb = friction == "coulomb"
    notes: list[str] = []
    try:
        plateaus = find_plateaus(time, voltage, min_dwell, level_tolerance)
    except ValueError as exc:
        raise IdentificationError(str(exc)) from None
    sigma = noise_std(voltage)
    if not plateaus:
        raise IdentificationError(f"no voltage plateau of at least min_dwell = {min_dwell:g} s")
    top = max(abs(p.level) for p in plateaus)
    off_level = max(6.0 * sigma, OFF_FRACTION * top)
    is_off = [abs(p.level) <= off_level for p in plateaus]

    # ---- steady states
    rows = []
    for i, p in enumerate(plateaus):
        if is_off[i]:
            continue
        t_a, t_b = time[p.start], time[p.stop - 1]
        w0 = t_b - steady_fraction * (t_b - t_a)
        win = slice(p.start, p.stop)
        sel = time[win] >= w0
        w_ss = float(np.mean(speed[win][sel]))
        i_ss = float(np.mean(current[win][sel])) if current is not None else float("nan")
        rows.append((i, t_a, t_b, w0, p.level, w_ss, i_ss))
    if not rows:
        raise IdentificationError("the voltage never leaves 0 V: the recording holds no step")
    idx_plateau = np.array([r[0] for r in rows])
    st_start, st_end, st_win, st_v, st_w, st_i = (np.array([r[k] for r in rows]) for k in range(1, 7))
    used = np.abs(st_w) >= STALL_FRACTION * np.max(np.abs(st_w))
    if not used.all():
        notes.append(f"{int((~used).sum())} step(s) with (almost) no speed excluded as stalled: "
                     f"V = {', '.join(f'{v:.3g}' for v in st_v[~used])} V")
    if current is not None:
        torque = torque_constant * st_i
        torque_from = "current"
    else:
        torque = (torque_constant / resistance) * (st_v - back_emf_constant * st_w)
        torque_from = "voltage"
    with np.errstate(divide="ignore", invalid="ignore"):
        if torque_from == "voltage":
            apparent = viscous_friction_from_steady_state(st_v, st_w, torque_constant, back_emf_constant, resistance)
        else:
            apparent = torque / st_w
    steps = Steps(st_start, st_end, st_win, st_v, st_w, st_i, torque, apparent, used)
    p_line = 2 if coulomb else 1
    good = np.flatnonzero(used)
    if good.size < p_line or (coulomb and np.unique(np.round(st_w[good], 12)).size < 2):
        raise IdentificationError(f"{good.size} usable step(s): the {'line B w + T_f needs two steps at different speeds' if coulomb else 'fit needs one step'}")
    w_used, q_used = st_w[good], torque[good]
    B, Tf = (float(x) for x in _line_fit(w_used, q_used, np.arange(good.size), coulomb))
    voltage_check = float("nan")
    if torque_from == "current" and back_emf_constant is not None and resistance is not None:
        torque_v = (torque_constant / resistance) * (st_v[good] - back_emf_constant * w_used)
        voltage_check = float(_line_fit(w_used, torque_v, np.arange(good.size), coulomb)[0][()])
    if not (np.isfinite(B) and B > 0):
        raise IdentificationError(f"the fitted viscous friction is not positive (B = {B:.3g}): check the constants, "
                                  "the speed sign and that each step reaches a steady speed")

    # ---- run-downs
    D_e = 0.0 if armature_open else torque_constant * back_emf_constant / resistance
    rd = []
    for k, i in enumerate(idx_plateau):
        if not used[k] or i + 1 >= len(plateaus) or not is_off[i + 1]:
            continue
        nxt = plateaus[i + 1]
        if time[nxt.start] - time[plateaus[i].stop - 1] > min_dwell:
            continue
        t0 = float(time[plateaus[i].stop])  # first sample after the step: the removal
        t_end = float(time[nxt.stop - 1])
        fit = fit_run_down(time, speed, t0, float(st_w[k]), t_end, dry_friction=coulomb, floor=run_down_floor)
        rd.append((k, t0, t_end, fit.end, float(st_w[k]), fit.time_constant, fit.amplitude, fit.offset, fit.samples))
    if rd:
        cols = [np.array([r[j] for r in rd]) for j in range(9)]
        run_downs = RunDowns(cols[0].astype(int), *cols[1:8], cols[8].astype(int))
    else:
        e = np.array([])
        run_downs = RunDowns(e.astype(int), e, e, e, e, e, e, e, e.astype(int))
    tau = run_downs.time_constant
    ok_rd = np.flatnonzero(np.isfinite(tau) & (tau > 0))
    if run_downs.step.size > ok_rd.size:
        notes.append(f"{run_downs.step.size - ok_rd.size} run-down(s) could not be fitted (too short, or no decay)")
    if ok_rd.size == 0:
        notes.append("no usable run-down: J is not identified (a step must be followed by a plateau at 0 V)")
    tau_ok = tau[ok_rd]
    J = float(np.mean(tau_ok) * (B + D_e)) if ok_rd.size else float("nan")

    # ---- bootstrap
    def statistic(i_steps, i_rd=None):
        b, tf = _line_fit(w_used, q_used, i_steps, coulomb)
        if i_rd is None:
            return np.stack([b, tf])
        return np.stack([b, tf, tau_ok[i_rd].mean(axis=-1) * (b + D_e)])

    if ok_rd.size:
        reps = bootstrap_replicates(statistic, [good.size, ok_rd.size], bootstrap, seed)
    else:  # B and T_f only; J has no replicates
        reps = bootstrap_replicates(lambda i_steps: statistic(i_steps), [good.size], bootstrap, seed)
        reps = np.vstack([reps, np.full(reps.shape[1], np.nan)])
    tail_steps = expanded_tail(good.size, p_line, confidence)
    tail_rd = expanded_tail(ok_rd.size, 1, confidence)
    tail_J = min(tail_steps, tail_rd) if np.isfinite(tail_steps) and np.isfinite(tail_rd) else float("nan")
    if not np.isfinite(tail_steps):
        notes.append(f"{good.size} usable step(s) leave no degrees of freedom for an interval on B")
    elif good.size - p_line < 3:
        notes.append(f"only {good.size} steps: the intervals rest on {good.size - p_line} degree(s) of freedom")
    if ok_rd.size and not np.isfinite(tail_rd):
        notes.append("one run-down gives J but no interval on it (two at least)")
    bad_reps = int(np.sum(~np.isfinite(reps[0])))
    if bad_reps:
        notes.append(f"{bad_reps} of {reps.shape[1]} bootstrap replicates drew steps all at one speed (left out)")
    est_B = Estimate(B, *expanded_interval(reps[0], tail_steps))
    est_T = Estimate(Tf, *expanded_interval(reps[1], tail_steps)) if coulomb else Estimate(0.0, 0.0, 0.0)
    est_J = Estimate(J, *expanded_interval(reps[2], tail_J))
    constants = {"torque_constant": torque_constant, "back_emf_constant": back_emf_constant, "resistance": resistance}
    return RecordingIdentification(
        viscous_friction=est_B, inertia=est_J, dry_friction=est_T, confidence=confidence, friction=friction,
        torque_from=torque_from, armature_open=armature_open, electrical_damping=D_e, steps=steps,
        run_downs=run_downs, plateaus=plateaus, voltage_noise=sigma, bootstrap=int(bootstrap), seed=int(seed),
        constants=constants, notes=notes, voltage_check=voltage_check,
    )


def identify_from_recording(rec: Recording) -> RecordingIdentification:
    """:func:`identify_recording` on a loaded recording, with the constants and options of its column map.

    Raises
    ------
    ConfigError
        The map has no ``motor:`` section, or the identification failed (the message names the CSV).
    """
    where = rec.map_file or rec.source
    if rec.map.motor is None:
        raise ConfigError("no motor: section: the identification needs motor.torque_constant (and K_e, R_a "
                          "unless the current is logged)", file=where, key_path=("motor",))
    m, opt = rec.map.motor, rec.map.identification
    try:
        return identify_recording(
            rec.time, rec.voltage, rec.speed, m.torque_constant, m.back_emf_constant, m.resistance, rec.current,
            armature_open=m.armature_open, friction=opt.friction, min_dwell=opt.min_dwell,
            level_tolerance=opt.level_tolerance, steady_fraction=opt.steady_fraction,
            run_down_floor=opt.run_down_floor, bootstrap=opt.bootstrap, confidence=opt.confidence, seed=opt.seed,
        )
    except IdentificationError as exc:
        raise ConfigError(str(exc), file=rec.source) from None
