"""wheelsim identify: B and J with intervals from a noisy bench recording (issue 12 item 1).

The recordings here are generated with scipy alone (solve_ivp of the DC motor ODE with dry
friction and armature inductance), not with wheelsim's simulator, and logged as a bench does:
a 960-count encoder and a voltage log with 20 mV of white noise.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wheelsim.cli import main
from wheelsim.identification.bootstrap import expanded_tail
from wheelsim.identification.plateaus import find_plateaus, noise_std
from wheelsim.identification.recording import load_recording
from wheelsim.identification.robust import IdentificationError, identify_recording
from wheelsim.models.motor_identification import fit_run_down, voltage_segments

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples" / "data"

#: a motor unlike the shipped examples' (constants at the encoder's shaft)
TRUE = dict(K_t=0.02, K_e=0.02, R=2.0, L=1e-3, B=2e-5, J=5e-6, T_f=5e-4)
STEPS = (3.0, 4.5, 6.0, 7.5, 9.0, 10.5, 12.0, 5.25)
HOLD, OFF, H, CPR = 1.0, 1.0, 0.01, 960


def scipy_bench(steps=STEPS, hold=HOLD, off=OFF, h=H, p=TRUE, shorted=False):
    """(t, applied V, current, shaft angle): each step from rest, held, then the armature opened.

    At rest the motor sticks until K_t i > T_f; turning forward, J w' = K_t i - B w - T_f and
    L i' = V - R i - K_e w; coasting, J w' = -B w - T_f until w = 0 (an event), then at rest.
    ``shorted``: the driver shorts the armature instead, and the coast is braked by
    K_t K_e / R_a too (L neglected there: its time constant L/R_a is 0.5 ms).
    """
    K_t, K_e, R, L, B, J, T_f = (p[k] for k in ("K_t", "K_e", "R", "L", "B", "J", "T_f"))
    D = B + (K_t * K_e / R if shorted else 0.0)
    period = hold + off
    t = np.arange(round(len(steps) * period / h)) * h
    volts, amps, theta = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    opts = dict(method="LSODA", rtol=1e-10, atol=1e-12, dense_output=True)
    angle = 0.0
    for k, V in enumerate(steps):
        t0, t1, t2 = k * period, k * period + hold, (k + 1) * period
        breakaway = lambda s, x: K_t * x[0] - T_f  # noqa: E731
        breakaway.terminal = True
        stuck = solve_ivp(lambda s, x, V=V: [(V - R * x[0]) / L], (t0, t1), [0.0], events=breakaway, **opts)
        tb = stuck.t[-1]
        on = solve_ivp(lambda s, x, V=V: [(K_t * x[1] - B * x[0] - T_f) / J, (V - R * x[1] - K_e * x[0]) / L, x[0]],
                       (tb, t1), [0.0, stuck.y[0, -1], angle], **opts)
        stop = lambda s, x: x[0]  # noqa: E731
        stop.terminal = True
        coast = solve_ivp(lambda s, x: [(-D * x[0] - T_f) / J, x[0]], (t1, t2), [on.y[0, -1], on.y[2, -1]],
                          events=stop, **opts)
        seg = (t >= t0 - 1e-9) & (t < t2 - 1e-9)
        ts = t[seg]
        driven = ts < t1 - 1e-9
        theta[seg] = np.where(ts < tb, angle, np.where(driven, on.sol(np.clip(ts, tb, t1))[2],
                                                       coast.sol(np.clip(ts, t1, coast.t[-1]))[1]))
        amps[seg] = np.where(ts < tb, stuck.sol(np.clip(ts, t0, tb))[0], on.sol(np.clip(ts, tb, t1))[1]) * driven
        volts[seg] = V * driven
        angle = float(coast.y[1, -1])
    return t, volts, amps, theta


@pytest.fixture(scope="module")
def bench():
    return scipy_bench()


def logged(bench, seed, v_noise=0.020, i_noise=0.01):
    """What the bench logs: noisy voltage, speed differenced from 960-count encoder counts, noisy current."""
    t, v, i, theta = bench
    rng = np.random.default_rng(seed)
    counts = np.floor(theta * CPR / (2 * np.pi) + rng.uniform())
    speed = np.empty_like(t)
    speed[1:] = np.diff(counts) * (2 * np.pi / CPR) / np.diff(t)
    speed[0] = speed[1]
    return t, v + rng.normal(0.0, v_noise, t.size), speed, i + rng.normal(0.0, i_noise, t.size)


# ---------------------------------------------------------------------------------------- coverage
@pytest.mark.parametrize("torque_from", ["voltage", "current"])
def test_true_B_and_J_inside_the_95_pct_intervals_in_90_pct_of_50_seeds(bench, torque_from):
    covered_B = covered_J = 0
    half_widths = []
    for seed in range(50):
        t, v, w, i = logged(bench, seed)
        if torque_from == "voltage":
            res = identify_recording(t, v, w, TRUE["K_t"], TRUE["K_e"], TRUE["R"], seed=seed, bootstrap=2000)
        else:  # no K_e, R_a: the current gives the torque
            res = identify_recording(t, v, w, TRUE["K_t"], current=i, seed=seed, bootstrap=2000)
        assert res.torque_from == torque_from and res.steps.used.sum() == len(STEPS)
        assert res.run_downs.step.size == len(STEPS)
        B, J = res.viscous_friction, res.inertia
        covered_B += B.low <= TRUE["B"] <= B.high
        covered_J += J.low <= TRUE["J"] <= J.high
        half_widths.append([(B.high - B.low) / 2 / B.value, (J.high - J.low) / 2 / J.value])
    print(f"\n{torque_from}: true B inside in {covered_B}/50, true J in {covered_J}/50; median half-widths "
          f"{np.median(half_widths, axis=0) * 100} %")
    assert covered_B >= 45 and covered_J >= 45
    # intervals that cover because they are useless would pass the count: they must also be tight
    assert np.all(np.median(half_widths, axis=0) < 0.03)


# ---------------------------------------------------------------------------------------- plateaus
def staircase(levels, dwell, h, noise, seed=0):
    n = round(dwell / h)
    t = np.arange(len(levels) * n) * h
    clean = np.repeat(levels, n)
    return t, clean, clean + np.random.default_rng(seed).normal(0.0, noise, t.size), n


@pytest.mark.parametrize("noise", [0.0, 0.005, 0.020, 0.050])
def test_plateaus_of_a_noisy_log_are_the_true_steps(noise):
    levels = [0.0, 2.0, 0.0, 2.5, 5.0, 0.0, -3.0, 0.0, 12.0, 0.0]
    t, clean, v, n = staircase(levels, 0.8, 0.01, noise)
    found = find_plateaus(t, v, min_dwell=0.3)
    assert [p.start for p in found] == [k * n for k in range(len(levels))]
    assert [p.stop for p in found] == [(k + 1) * n for k in range(len(levels))]
    np.testing.assert_allclose([p.level for p in found], levels, atol=5 * noise / np.sqrt(n) + 1e-12)
    if noise >= 0.02:  # neighbour differences split the steps of a 20 mV log at the old 50 mV tolerance
        assert len(voltage_segments(v, 0.05)) > 5 * len(levels)


def test_a_ramp_is_a_transition_not_a_plateau():
    t = np.arange(0, 3.0, 0.01)
    v = np.interp(t, [0, 1.0, 1.5, 3.0], [0.0, 0.0, 6.0, 6.0]) + np.random.default_rng(1).normal(0, 0.02, t.size)
    found = find_plateaus(t, v, min_dwell=0.3)
    assert len(found) == 2
    assert t[found[0].stop - 1] <= 1.0 + 0.02 and t[found[1].start] >= 1.5 - 0.02


def test_noise_std_is_robust_to_the_steps():
    # 4000 differences: the MAD estimate's relative standard error is about 1/sqrt(0.37 * 2 * 4000) = 1.8 %
    t, clean, v, _ = staircase([0.0, 5.0, 0.0, 9.0] * 5, 2.0, 0.01, 0.02, seed=3)
    assert noise_std(v) == pytest.approx(np.std(v - clean), rel=0.08)
    assert noise_std(clean) == 0.0


# ---------------------------------------------------------------------------------------- pieces
@pytest.mark.parametrize("tau,c", [(0.25, 0.0), (0.25, 0.2), (0.6, 0.5)])
def test_run_down_fit_recovers_time_constant_and_dry_friction_offset(tau, c):
    """w = w_ss ((1 + c) exp(-t/tau) - c) exactly: the dry-friction run-down (c = T_f / (B w_ss))."""
    t = np.arange(0.0, 3.0, 0.005)
    t0, w_ss = 0.5, 80.0
    w = np.where(t <= t0, w_ss, np.maximum(0.0, w_ss * ((1 + c) * np.exp(-(t - t0) / tau) - c)))
    fit = fit_run_down(t, w, t0, w_ss, dry_friction=True)
    assert fit.time_constant == pytest.approx(tau, rel=1e-6)
    assert fit.offset == pytest.approx(c, abs=1e-6) and fit.amplitude == pytest.approx(1 + c, rel=1e-6)


def test_expanded_tail_is_student_for_large_n_and_wider_for_small():
    # n -> inf: the plain 2.5 % tail; few units: a smaller tail probability (a wider interval)
    assert expanded_tail(10_000, 1, 0.95) == pytest.approx(0.025, rel=2e-3)
    assert expanded_tail(8, 2, 0.95) < expanded_tail(8, 1, 0.95) < 0.025
    assert np.isnan(expanded_tail(2, 2, 0.95))


def test_current_gives_B_without_the_resistance(bench):
    """K_t i = B w + T_f at steady state: a wrong R_a (and K_e) must not matter when the current is logged."""
    t, v, w, i = logged(bench, 7)
    right = identify_recording(t, v, w, TRUE["K_t"], current=i)
    wrong = identify_recording(t, v, w, TRUE["K_t"], 0.5 * TRUE["K_e"], 3.0 * TRUE["R"], current=i)
    assert right.viscous_friction == wrong.viscous_friction and right.inertia == wrong.inertia
    assert right.viscous_friction.low <= TRUE["B"] <= right.viscous_friction.high
    assert right.dry_friction.value == pytest.approx(TRUE["T_f"], rel=0.1)
    # without the current the same wrong constants do matter, and the voltage cross-check shows it
    no_current = identify_recording(t, v, w, TRUE["K_t"], 0.5 * TRUE["K_e"], 3.0 * TRUE["R"])
    assert abs(no_current.viscous_friction.value / TRUE["B"] - 1) > 0.2
    assert wrong.voltage_check == no_current.viscous_friction.value and np.isnan(right.voltage_check)
    both = identify_recording(t, v, w, TRUE["K_t"], TRUE["K_e"], TRUE["R"], current=i)
    assert both.voltage_check == pytest.approx(both.viscous_friction.value, rel=0.01)


def test_viscous_mode_reads_dry_friction_as_viscous(bench):
    """friction='viscous' averages eq. (6), B_k = B + T_f / w_k: biased high by mean(T_f / w_k)."""
    t, v, w, _ = logged(bench, 2)
    res = identify_recording(t, v, w, TRUE["K_t"], TRUE["K_e"], TRUE["R"], friction="viscous")
    expected = TRUE["B"] + np.mean(TRUE["T_f"] / res.steps.speed)
    assert res.viscous_friction.value == pytest.approx(expected, rel=5e-3)
    assert res.viscous_friction.low > TRUE["B"]  # the interval does not cover: a model error, not noise


def test_identification_is_deterministic_per_seed(bench):
    t, v, w, _ = logged(bench, 4)
    args = (t, v, w, TRUE["K_t"], TRUE["K_e"], TRUE["R"])
    a, b = identify_recording(*args, seed=3), identify_recording(*args, seed=3)
    assert a.to_dict() == b.to_dict()
    assert identify_recording(*args, seed=4).viscous_friction.low != a.viscous_friction.low


@pytest.mark.parametrize("v_noise", [0.1, 0.3])
def test_steps_and_run_downs_are_found_in_a_much_noisier_log(bench, v_noise):
    t, v, w, _ = logged(bench, 5, v_noise=v_noise)
    res = identify_recording(t, v, w, TRUE["K_t"], TRUE["K_e"], TRUE["R"])
    assert res.steps.used.sum() == len(STEPS) and np.isfinite(res.run_downs.time_constant).sum() == len(STEPS)
    np.testing.assert_allclose(res.steps.start, np.arange(len(STEPS)) * (HOLD + OFF), atol=1.5 * H)
    # the noise of the log enters B through the steps' mean voltages, and the intervals widen with it
    assert res.viscous_friction.low <= TRUE["B"] <= res.viscous_friction.high
    assert res.inertia.low <= TRUE["J"] <= res.inertia.high


def test_shorted_armature_run_downs_give_J_with_the_electrical_damping():
    """J = t_m (B + K_t K_e / R_a) when the driver shorts the armature; read as open, J is low by B / (B + D_e)."""
    t, v, w, _ = logged(scipy_bench(steps=STEPS[:6], h=1e-3, shorted=True), 0)
    args = (t, v, w, TRUE["K_t"], TRUE["K_e"], TRUE["R"])
    right = identify_recording(*args, armature_open=False)
    assert right.inertia.low <= TRUE["J"] <= right.inertia.high
    wrong = identify_recording(*args, armature_open=True)
    D_e = TRUE["K_t"] * TRUE["K_e"] / TRUE["R"]
    assert wrong.inertia.value == pytest.approx(right.inertia.value * TRUE["B"] / (TRUE["B"] + D_e), rel=0.05)


def test_no_step_and_missing_constants_are_refused():
    t = np.arange(0, 5, 0.01)
    with pytest.raises(IdentificationError, match="no step"):
        identify_recording(t, np.zeros_like(t), np.zeros_like(t), 0.02, 0.02, 2.0)
    with pytest.raises(IdentificationError, match="back_emf_constant"):
        identify_recording(t, np.ones_like(t), np.ones_like(t), 0.02)


# ---------------------------------------------------------------------------------------- CSV and column map
def test_column_map_units_and_pwm_map_give_the_si_recording(tmp_path, bench):
    t, v, w, i = logged(bench, 0, v_noise=0.0)
    rows = "\n".join(f"{a:.9g},{b:.9g},{c:.9g},{d:.9g}" for a, b, c, d in zip(t, v, w, i))
    (tmp_path / "si.csv").write_text("# motor: {torque_constant: 0.02}\ntime,voltage,speed,current\n" + rows + "\n")
    duty = v / 12.0 * 100.0
    rows2 = "\n".join(f"{a * 1e3:.9g};{b:.9g};{c * 60 / (2 * np.pi):.9g};{d * 1e3:.9g}"
                      for a, b, c, d in zip(t, duty, w, i))
    (tmp_path / "other.csv").write_text("ms;pct;rpm;mA\n" + rows2 + "\n")
    (tmp_path / "map.yaml").write_text(
        "delimiter: ';'\ncolumns:\n  time: {name: ms, unit: ms}\n  pwm: {name: pct, scale: 0.01}\n"
        "  speed: {name: rpm, unit: rpm}\n  current: {name: mA, unit: mA}\ndriver: {supply: 12.0}\n"
        "motor: {torque_constant: 0.02}\n")
    a, b = load_recording(tmp_path / "si.csv"), load_recording(tmp_path / "other.csv", tmp_path / "map.yaml")
    for name in ("time", "voltage", "speed", "current"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-8, atol=1e-9, err_msg=name)


def test_encoder_counts_become_the_backward_difference_speed(tmp_path):
    t = np.arange(12) * 0.01
    counts = np.arange(12) ** 2
    (tmp_path / "c.csv").write_text("# encoder: {counts_per_rev: 960}\ntime,voltage,counts\n"
                                    + "\n".join(f"{a},1.0,{c}" for a, c in zip(t, counts)) + "\n")
    rec = load_recording(tmp_path / "c.csv")
    np.testing.assert_allclose(rec.speed[1:], np.diff(counts) * 2 * np.pi / 960 / 0.01)


def test_shipped_recordings_are_what_the_script_writes():
    done = subprocess.run([sys.executable, str(DATA / "make_recordings.py"), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for csv in DATA.glob("*.csv"):
        assert csv.stat().st_size < 200_000


# ---------------------------------------------------------------------------------------- the command
def test_cli_identifies_a_shipped_recording_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["identify", str(DATA / "bench_voltage.csv"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "B   =" in text and "J   =" in text and "95 % interval" in text
    assert {p.name for p in out.iterdir()} == {"report.md", "fit.png", "results.json"}
    # the shipped example's truth is in its header (make_recordings.py): B = 3e-5, J = 8e-6
    import json

    doc = json.loads((out / "results.json").read_text())
    assert doc["viscous_friction"]["low"] <= 3e-5 <= doc["viscous_friction"]["high"]
    assert doc["inertia"]["low"] <= 8e-6 <= doc["inertia"]["high"]


def test_cli_reads_another_layout_through_its_column_map(tmp_path, capsys):
    out = tmp_path / "r"
    code = main(["identify", "bench_logger", "--columns", str(DATA / "bench_logger.yaml"), "--out", str(out),
                 "--no-plots"])
    assert code == 0 and (out / "report.md").exists() and not (out / "fit.png").exists()
    assert "torque from the measured current" in capsys.readouterr().out


def _bad(tmp_path, capsys, argv):
    out = tmp_path / "out"
    code = main(["identify", *argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]
    assert len(err.strip().splitlines()) == 1
    return err


def test_cli_bad_input_exits_2_naming_it_and_writes_nothing(tmp_path, capsys):
    binary = tmp_path / "binary.csv"
    binary.write_bytes(bytes(range(256)) * 4)
    assert "binary.csv" in _bad(tmp_path, capsys, [str(binary)])

    header = "# motor: {torque_constant: 0.02, back_emf_constant: 0.02, resistance: 2.0}\n"
    missing = tmp_path / "missing.csv"
    missing.write_text(header + "time,voltage,sped\n" + "".join(f"{k * 0.01},1.0,3.0\n" for k in range(20)))
    err = _bad(tmp_path, capsys, [str(missing)])
    assert "missing.csv" in err and "speed" in err

    text = tmp_path / "text.csv"
    text.write_text(header + "time,voltage,speed\n" + "".join(f"{k * 0.01},1.0,{'x' if k == 7 else 3.0}\n"
                                                              for k in range(20)))
    err = _bad(tmp_path, capsys, [str(text)])
    assert "text.csv:10" in err and "'x'" in err

    good = DATA / "bench_logger.csv"
    bad_map = tmp_path / "bad_map.yaml"
    bad_map.write_text((DATA / "bench_logger.yaml").read_text().replace("counts_per_rev: 960", "counts_per_rev: '960'"))
    err = _bad(tmp_path, capsys, [str(good), "--columns", str(bad_map)])
    assert "bad_map.yaml" in err and "encoder.counts_per_rev" in err

    typo = tmp_path / "typo.yaml"
    typo.write_text("colums: {time: t}\n")
    err = _bad(tmp_path, capsys, [str(good), "--columns", str(typo)])
    assert "typo.yaml:1" in err and "colums" in err

    assert "nope.csv" in _bad(tmp_path, capsys, [str(tmp_path / "nope.csv")])


def test_cli_staircase_without_run_downs_gives_B_and_says_J_is_not_identified(tmp_path, capsys, bench):
    t, v, w, _ = logged(bench, 1)
    keep = np.ones(t.size, bool)
    for k in range(len(STEPS)):  # each step straight into the next: no 0 V plateau
        keep &= ~((t >= k * (HOLD + OFF) + HOLD - 1e-9) & (t < (k + 1) * (HOLD + OFF) - 1e-9))
    order = np.argsort(v[keep].round(0), kind="stable")  # and ascending, so every step starts from a steady speed
    csv = tmp_path / "stairs.csv"
    csv.write_text("# motor: {torque_constant: 0.02, back_emf_constant: 0.02, resistance: 2.0}\ntime,voltage,speed\n"
                   + "".join(f"{k * H:.2f},{a:.4f},{b:.4f}\n" for k, (a, b) in enumerate(zip(v[keep][order], w[keep][order]))))
    assert main(["identify", str(csv), "--out", str(tmp_path / "r"), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "B   = " in out and "J   : not identified" in out and "no usable run-down" in out


def test_cli_without_motor_constants_exits_2_naming_the_key(tmp_path, capsys):
    csv = tmp_path / "bare.csv"
    csv.write_text("time,voltage,speed\n" + "".join(f"{k * 0.01},1.0,3.0\n" for k in range(20)))
    err = _bad(tmp_path, capsys, [str(csv)])
    assert "bare.csv" in err and "motor" in err
