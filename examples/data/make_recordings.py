"""Generate the example bench recordings of ``wheelsim identify`` (examples/data/*.csv).

Run ``python examples/data/make_recordings.py`` to rewrite them (deterministic: same files every
time), or ``--check`` to verify the shipped files are what this script writes.

The model is a DC motor (armature inductance L included) with viscous and dry friction,

    L di/dt = V - R i - K_e w,        J dw/dt = K_t i - B w - T_f sgn(w),

integrated with :func:`scipy.integrate.solve_ivp` (not wheelsim's simulator), segment by segment:
at rest the motor sticks until |K_t i| exceeds T_f; while it turns sgn(w) is the direction of the
step; when the voltage is removed the armature opens (i = 0) and the motor coasts until it stops
(an event at w = 0), then stays at rest. What a bench logs is then made of it:

* the encoder: cumulative counts floor(theta * counts_per_rev / 2 pi + phase), a random phase
  (quantisation; 960 counts/rev is a 240-line quadrature encoder);
* the voltage: the applied voltage plus white noise (20 mV), as an ADC logs it, or the exact PWM
  duty the controller commanded;
* the speed of a tachometer (a speed column rather than counts): w plus white noise;
* the current: i plus white noise (an ACS712-type sensor).

Files:

``bench_voltage.csv``   default layout: time [s], voltage [V] (noisy log), counts (960/rev).
``bench_current.csv``   default layout: time, voltage, speed [rad/s] (tachometer), current [A];
                        only K_t is given, B comes from K_t i = B w + T_f without R_a.
``bench_logger.csv``    another logger's layout (semicolons; t_ms, duty_pct, enc_ticks, i_mA),
                        forward and reverse steps; read it with ``--columns bench_logger.yaml``.

Each CSV's ``#`` header holds the keys ``wheelsim identify`` reads (encoder, motor constants)
and, as ``##`` comments, the true B, J and T_f it was generated with.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent

#: the true motor of the examples (a small 12 V motor, constants at the motor shaft)
MOTOR = dict(K_t=0.0235, K_e=0.0235, R=2.1, L=1.2e-3, B=3.0e-5, J=8.0e-6, T_f=1.2e-3)
CPR = 960


def simulate(steps, hold: float, off: float, h: float, motor=MOTOR):
    """Sample times, applied voltage, current and shaft angle of steps from rest, each then removed.

    ``steps`` are the step voltages [V]; each is held ``hold`` s, then removed for ``off`` s.
    """
    K_t, K_e, R, L, B, J, T_f = (motor[k] for k in ("K_t", "K_e", "R", "L", "B", "J", "T_f"))
    period = hold + off
    n = int(round(len(steps) * period / h))
    t = np.arange(n) * h
    volts, amps, theta = np.zeros(n), np.zeros(n), np.zeros(n)
    opts = dict(method="LSODA", rtol=1e-10, atol=1e-12, dense_output=True)
    angle = 0.0
    for k, V in enumerate(steps):
        t0, t1, t2 = k * period, k * period + hold, (k + 1) * period
        s = float(np.sign(V))
        # at rest until the torque of the current overcomes the dry friction
        def stick_event(tt, x):
            return K_t * abs(x[0]) - T_f
        stick_event.terminal = True
        stuck = solve_ivp(lambda tt, x, V=V: [(V - R * x[0]) / L], (t0, t1), [0.0], events=stick_event, **opts)
        tb = stuck.t[-1]
        move = solve_ivp(lambda tt, x, V=V, s=s: [(K_t * x[1] - B * x[0] - T_f * s) / J, (V - R * x[1] - K_e * x[0]) / L, x[0]],
                         (tb, t1), [0.0, stuck.y[0, -1], angle], **opts)

        def stop_event(tt, x):
            return x[0]
        stop_event.terminal = True
        coast = solve_ivp(lambda tt, x, s=s: [(-B * x[0] - T_f * s) / J, x[0]], (t1, t2), [move.y[0, -1], move.y[2, -1]],
                          events=stop_event, **opts)
        ts = coast.t[-1]
        seg = (t >= t0 - 1e-9) & (t < t2 - 1e-9)
        tt = t[seg]
        on = (tt >= tb) & (tt < t1 - 1e-9)
        rest = tt < tb
        th = np.where(tt < t1 - 1e-9, move.sol(np.clip(tt, tb, t1))[2], coast.sol(np.clip(tt, t1, ts))[1])
        theta[seg] = np.where(rest, angle, th)
        cur = np.where(rest, stuck.sol(np.clip(tt, t0, tb))[0], move.sol(np.clip(tt, tb, t1))[1])
        amps[seg] = np.where(tt < t1 - 1e-9, cur, 0.0) * np.where(on | rest, 1.0, 0.0)
        volts[seg] = np.where(tt < t1 - 1e-9, V, 0.0)
        angle = float(coast.y[1, -1])
    speed = np.gradient(theta, t)  # only for the tachometer column
    return t, volts, amps, theta, speed


def _truth_lines(motor=MOTOR) -> list[str]:
    return [f"## true values (make_recordings.py): B = {motor['B']:g} N m s/rad, J = {motor['J']:g} kg m^2, "
            f"T_f = {motor['T_f']:g} N m, L = {motor['L']:g} H"]


def _csv(header_lines, names, columns, formats, delimiter=",") -> str:
    out = io.StringIO()
    for line in header_lines:
        out.write(f"{line}\n" if line.startswith("#") else f"# {line}\n")  # prose lines are "## ..."
    out.write(delimiter.join(names) + "\n")
    for row in zip(*columns):
        out.write(delimiter.join(f % v for f, v in zip(formats, row)) + "\n")
    return out.getvalue()


def bench_voltage(rng) -> str:
    t, v, _, theta, _ = simulate(np.linspace(2.0, 12.0, 11), hold=1.0, off=1.0, h=0.01)
    counts = np.floor(theta * CPR / (2 * np.pi) + rng.uniform())
    v_log = v + rng.normal(0.0, 0.020, v.size)
    header = ["## wheelsim identify example: voltage steps 2-12 V, each held 1 s then removed (armature open)",
              "## for 1 s; voltage logged with 20 mV noise; 960-count encoder; 100 Hz.", *_truth_lines(),
              "encoder: {counts_per_rev: 960}",
              f"motor: {{torque_constant: {MOTOR['K_t']}, back_emf_constant: {MOTOR['K_e']}, resistance: {MOTOR['R']}}}"]
    return _csv(header, ["time", "voltage", "counts"], [t, v_log, counts], ["%.2f", "%.4f", "%d"])


def bench_current(rng) -> str:
    t, v, i, _, w = simulate(np.linspace(3.0, 12.0, 10), hold=1.0, off=1.0, h=0.01)
    header = ["## wheelsim identify example: voltage steps 3-12 V, 1 s on, 1 s off (armature open); voltage",
              "## logged with 20 mV noise, tachometer speed with 0.5 rad/s noise, current with 15 mA noise.",
              "## Only K_t is given: B from K_t i = B w + T_f needs no R_a.", *_truth_lines(),
              f"motor: {{torque_constant: {MOTOR['K_t']}}}"]
    cols = [t, v + rng.normal(0.0, 0.020, v.size), w + rng.normal(0.0, 0.5, w.size), i + rng.normal(0.0, 0.015, i.size)]
    return _csv(header, ["time", "voltage", "speed", "current"], cols, ["%.2f", "%.4f", "%.3f", "%.4f"])


def bench_logger(rng) -> str:
    duty = np.array([20.0, 35.0, 50.0, 65.0, 80.0, 95.0, -30.0, -60.0, -90.0])  # percent of the 12 V supply
    t, v, i, theta, _ = simulate(duty / 100.0 * 12.0, hold=1.2, off=1.0, h=0.005)
    duty_log = np.where(v != 0.0, np.repeat(duty, t.size // duty.size), 0.0)
    ticks = np.floor(theta * CPR / (2 * np.pi) + rng.uniform())
    header = ["## another logger's layout: read it with --columns bench_logger.yaml", *_truth_lines()]
    cols = [t * 1e3, duty_log, ticks, (i + rng.normal(0.0, 0.015, i.size)) * 1e3]
    return _csv(header, ["t_ms", "duty_pct", "enc_ticks", "i_mA"], cols, ["%.0f", "%.1f", "%d", "%.0f"], ";")


RECORDINGS = {"bench_voltage.csv": (bench_voltage, 1), "bench_current.csv": (bench_current, 2),
              "bench_logger.csv": (bench_logger, 3)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="verify the shipped files instead of writing them")
    args = parser.parse_args(argv)
    stale = []
    for name, (make, seed) in RECORDINGS.items():
        text = make(np.random.default_rng(seed))
        path = HERE / name
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(name)
        else:
            path.write_text(text)
            print(f"wrote {path} ({len(text) / 1024:.0f} kB)")
    if stale:
        print(f"not what make_recordings.py writes: {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
