"""Seed 000 target-tracking loop: the plant with pulses, the closed loop's error against its own
error dynamics, batch = single runs, LESO = the GPI code path with p = 1, the gains file, the
metric identities, and the ordering of the three controllers on a small Monte Carlo batch."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.signal import impulse

from wheelsim.errors import ConfigError
from wheelsim.experiments import seed000_metrics as sm
from wheelsim.experiments.seed000_closed_loop import (
    ControllerSettings,
    TrackingSetup,
    bryson_weights,
    lqr_from_weights,
    nominal_input_gain,
    settings_from_table,
    simulate_tracking,
    tracking_costs,
    tracking_rmse,
)
from wheelsim.models.omni3 import DisturbanceEvent, Omni3EventPlant, Omni3Plant, omni3_deriv
from wheelsim.models.omni3_params import REFERENCE_OMNI3, Omni3Disturbance
from wheelsim.planning.targets import ten_targets
from wheelsim.scenario import load_scenario, run_scenario, scenario_from_dict

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
COMPARISON = CONFIGS / "seed000_comparison.yaml"
TARGET = ten_targets()
CLEAN_ROBOT = REFERENCE_OMNI3.__class__(**{**REFERENCE_OMNI3.__dict__, "contact_switching": False})
KP, KD = lqr_from_weights(*bryson_weights([0.01, 0.01, 0.02], [0.1, 0.1, 0.2], [2.0, 2.0, 5.0]))


def _comparison_dict(cases=("proposed", "leso", "lkf"), runs=8, duration=6.0):
    data = yaml.safe_load(COMPARISON.read_text())
    data["cases"] = {k: v for k, v in data["cases"].items() if k in cases}
    data["ratios"] = [r for r in data["ratios"] if r["numerator"] in cases and r["denominator"] in cases]
    data["expect"] = [e for e in data["expect"] if e["metric"].split("_over_")[0] in cases]
    data["figures"]["cases"] = [c for c in data["figures"]["cases"] if c in cases]
    data["monte_carlo"]["runs"] = runs
    data["sim"]["duration"] = duration
    data["disturbance"]["events"] = [e for e in data["disturbance"]["events"] if e["start"] + e["duration"] <= duration]
    # no tuning here: the tuned controllers read the shipped store's points at the reference lambda
    fronts = data.pop("fronts", None)
    for ctrl in data["controllers"].values():
        if "tuned" in ctrl and fronts is not None:
            ctrl["tuned"] = {**ctrl["tuned"], "store": fronts["store"], "power_weight": fronts["reference_power_weight"]}
    return data


# ---------------------------------------------------------------------------------------- plant
def test_event_plant_is_the_omni3_model_with_the_pulse_added_to_its_constant_disturbance():
    rng = np.random.default_rng(0)
    base = Omni3Disturbance(constant=(0.5, -0.2, 0.05))
    events = (DisturbanceEvent(1.0, 0.5, (10.0, -3.0), 0.4), DisturbanceEvent(1.2, 1.0, (0.0, 2.0), -0.1))
    plant = Omni3EventPlant(REFERENCE_OMNI3, base, events)
    p = plant.parameter_matrix(1)[0].copy()
    for t in (0.3, 1.0, 1.1, 1.3, 1.5, 2.1, 2.2):
        x = rng.normal(size=9)
        u = rng.uniform(-12, 12, 3)
        got, want = np.empty(9), np.empty(9)
        plant.deriv(t, x, u, p, got)
        total = np.array(base.constant) + sum(ev.value(t) for ev in events)
        ref = Omni3Plant(REFERENCE_OMNI3, Omni3Disturbance(constant=tuple(total)))
        omni3_deriv(t, x, u, ref.parameter_matrix(1)[0], want)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_allclose(plant.external_force([t], 1)[0, 0], total, rtol=0, atol=1e-15)
    # without events its kernel gives the plain plant's derivative bit for bit (so it can always
    # use the event kernel, and cases with and without pulses share one fused loop)
    plain = Omni3EventPlant(REFERENCE_OMNI3, base)
    ref_p = Omni3Plant(REFERENCE_OMNI3, base).parameter_matrix(1)[0]
    p0 = plain.parameter_matrix(1)[0].copy()
    np.testing.assert_array_equal(p0[: ref_p.size], ref_p)
    for t in (0.0, 0.7, 3.1):
        x = rng.normal(size=9)
        u = rng.uniform(-12, 12, 3)
        got, want = np.empty(9), np.empty(9)
        plain.deriv(t, x, u, p0, got)
        omni3_deriv(t, x, u, ref_p, want)
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="duration"):
        DisturbanceEvent(1.0, 0.0)


# ---------------------------------------------------------------------------------------- closed loop
def _impulse_l1(kp, kd):
    """||h||_1 of 1/(s^2 + K_d s + K_p): the worst-case gain from an acceleration disturbance to e."""
    t = np.linspace(0, 3.0, 30001)
    _, h = impulse(([1.0], [1.0, kd, kp]), T=t)
    return float(np.trapezoid(np.abs(h), t))


@pytest.mark.parametrize("order", [1, 2])
def test_no_uncertainty_no_noise_error_is_bounded_by_the_error_dynamics(order):
    """Exact reference (q_d, q_d', q_d'' analytic), exact pose, nominal robot, no switching, no pulses.

    The tracking error obeys e'' + K_d e' + K_p e = w (seed 000 eq. 26), w = f - f^ plus what the
    observer misses of q and q', so after the start transient |e| <= ||h||_1 sup|w| per channel.
    The samples give w at the sampling instants; within a sample f - q_d'' and the error move on
    while u is held, which adds at most one sample's change of (f - q_d'') + K_p e + K_d e'.
    """
    setup = TrackingSetup(TARGET, duration=5.0, record_period=0.001, reference_mode="exact",
                          pose_position_std=0.0, pose_heading_std=0.0, target_std=0.0)
    s = ControllerSettings("observer", KP, KD, order=order, bandwidth=4 * np.sqrt(KP))
    res = simulate_tracking(CLEAN_ROBOT, s, setup)
    plant = Omni3EventPlant(CLEAN_ROBOT, None, (), initial_pose=setup.initial_pose)
    gain = nominal_input_gain(REFERENCE_OMNI3, setup.heading_reference)
    f = sm.lumped_disturbance(plant, res, gain)[0]
    qhat, dqhat, fhat = (a[0] for a in sm.observer_estimates(res))
    q, dq = res["state"][0, :, 0:3], res["state"][0, :, 3:6]
    w = (f - fhat) + KP * (q - qhat) + KD * (dq - dqhat)
    e = q - res["reference"][0]
    de = dq - res["reference_velocity"][0]
    t = res.time
    late, mid = t >= 2.0, t >= 1.0
    drive = f - res["reference_acceleration"][0]
    for c in range(3):
        hold = (np.max(np.abs(np.diff(drive[mid, c]))) + KP[c] * np.max(np.abs(np.diff(e[mid, c])))
                + KD[c] * np.max(np.abs(np.diff(de[mid, c]))))
        bound = _impulse_l1(KP[c], KD[c]) * (np.max(np.abs(w[mid, c])) + hold)
        assert np.max(np.abs(e[late, c])) <= bound + 1e-9, c
    pos_err = np.linalg.norm(e[late, 0:2], axis=-1)
    # the GPI follows the ramping damping force without lag (9 um); the LESO lags it (0.33 mm)
    assert np.max(pos_err) < (2e-5 if order == 2 else 5e-4)
    assert tracking_rmse(res)[0] < 1.5e-3  # start transient included (robot at rest, target moving)


def test_gpi_estimates_the_true_lumped_disturbance_without_noise():
    setup = TrackingSetup(TARGET, duration=6.0, record_period=0.001, reference_mode="exact",
                          pose_position_std=0.0, pose_heading_std=0.0, target_std=0.0,
                          events=(DisturbanceEvent(2.0, 1.0, (10.0, 0.0), 0.5),))
    s = ControllerSettings("observer", KP, KD, order=2, bandwidth=4 * np.sqrt(KP))
    res = simulate_tracking(CLEAN_ROBOT, s, setup)
    plant = Omni3EventPlant(CLEAN_ROBOT, None, setup.events, initial_pose=setup.initial_pose)
    gain = nominal_input_gain(REFERENCE_OMNI3, setup.heading_reference)
    f = sm.lumped_disturbance(plant, res, gain)[0]
    fhat = res["eso_disturbance"][0]
    t = res.time
    settled = ((t > 1.0) & (t < 2.0)) | ((t > 2.3) & (t < 3.0)) | (t > 3.3)
    assert np.max(np.abs(fhat[settled] - f[settled])) < 0.02  # m/s^2 (rad/s^2), away from the pulse edges
    # the observer's external-force estimate finds the pulse: 10 N and 0.5 N m
    dhat = sm.external_force_estimate(res, REFERENCE_OMNI3, gain)[0]
    on = (t > 2.3) & (t < 3.0)
    np.testing.assert_allclose(dhat[on].mean(axis=0), [10.0, 0.0, 0.5], atol=0.05)
    assert np.max(np.abs(dhat[(t > 1.0) & (t < 2.0)])) < 0.05


def test_force_estimate_formula_recovers_the_injected_force_from_exact_inputs():
    """d^ of the nominal model, fed the true q, q' and the true f, is the injected d exactly."""
    setup = TrackingSetup(TARGET, duration=2.0, record_period=0.001, pose_position_std=0.0, pose_heading_std=0.0,
                          disturbance=Omni3Disturbance(constant=(1.0, -2.0, 0.1), sine_amplitude=(3.0, 0.0, 0.2),
                                                       sine_frequency=(1.0, 0.0, 2.0)),
                          events=(DisturbanceEvent(0.5, 0.5, (4.0, 4.0), -0.3),))
    s = ControllerSettings("observer", KP, KD, order=2, bandwidth=4 * np.sqrt(KP))
    res = simulate_tracking(CLEAN_ROBOT, s, setup)
    plant = Omni3EventPlant(CLEAN_ROBOT, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    gain = nominal_input_gain(REFERENCE_OMNI3, setup.heading_reference)
    res.signals["eso_error"] = res["state"][..., 0:3].copy()
    res.signals["eso_error_rate"] = res["state"][..., 3:6].copy()
    res.signals["eso_disturbance"] = sm.lumped_disturbance(plant, res, gain)
    dhat = sm.external_force_estimate(res, REFERENCE_OMNI3, gain)
    np.testing.assert_allclose(dhat, res["external_force"], atol=1e-9)


# ---------------------------------------------------------------------------------------- batches
def test_batch_rows_equal_single_runs_bitwise_for_every_controller():
    data = _comparison_dict(runs=3, duration=1.5)
    data["disturbance"]["events"] = [{"start": 0.5, "duration": 0.5, "force": [10.0, 0.0], "torque": 0.2}]
    scenario = scenario_from_dict(data)
    full = run_scenario(scenario)
    alone = run_scenario(scenario, run_indices=[2])
    for case in ("proposed", "leso", "lkf"):
        assert alone.results[case].equals(full.results[case].select(2)), case
    for name, values in alone.metrics.items():
        assert np.array_equal(values[0], full.metrics[name][2], equal_nan=True), name
    # the controllers saw the same robots and the same noise
    meas = [full.results[c]["pose_measured"] - full.results[c]["state"][..., 0:3] for c in ("proposed", "leso", "lkf")]
    np.testing.assert_allclose(meas[0], meas[1], atol=1e-15)
    np.testing.assert_allclose(meas[0], meas[2], atol=1e-15)
    assert not np.allclose(meas[0][0], meas[0][1])  # but different noise in different runs


def test_simulate_runs_b_gain_sets_in_one_batch_equal_to_single_runs():
    setup = TrackingSetup(TARGET, duration=1.0, events=(DisturbanceEvent(0.3, 0.3, (5.0, 0.0), 0.0),))
    rows = np.array([[4e5] * 3 + [350.0] * 3 + [1.0] * 3 + [40.0] * 3, [4e4] * 3 + [100.0] * 3 + [1.0] * 3 + [60.0] * 3,
                     [1e4] * 3 + [25.0] * 3 + [0.25] * 3 + [30.0] * 3])
    costs = tracking_costs(REFERENCE_OMNI3, settings_from_table(rows), setup, run_indices=[0, 1, 2], seed=4)
    for i in range(3):
        one = tracking_costs(REFERENCE_OMNI3, settings_from_table(rows[i : i + 1]), setup, run_indices=[i], seed=4)
        assert one[0] == costs[i]
    assert len(set(costs.tolist())) == 3


# The fused loop against the Python engine path (every variant, batch sizes, repeated run
# indices): tests/test_seed000_fused.py.


def test_leso_is_the_gpi_code_path_with_order_one():
    """The proposed controller with observer.order = 1 and leso's gains is bitwise the leso case."""
    data = _comparison_dict(cases=("proposed", "leso_textbook"), runs=2, duration=1.0)
    leso = data["controllers"]["leso_textbook"]
    kp, _ = lqr_from_weights(*bryson_weights(leso["lqr"]["max_error"], leso["lqr"]["max_rate"], leso["lqr"]["max_acceleration"]))
    data["controllers"]["proposed"] = {
        "kind": "observer", "lqr": copy.deepcopy(leso["lqr"]),
        "observer": {"order": 2, "bandwidth": (4.0 * np.sqrt(kp)).tolist(), "input": "pose"},
    }
    out = run_scenario(scenario_from_dict(data))
    assert not out.results["proposed"].equals(out.results["leso_textbook"])  # p = 2 differs
    data["controllers"]["proposed"]["observer"]["order"] = 1
    out = run_scenario(scenario_from_dict(data))
    assert out.results["proposed"].equals(out.results["leso_textbook"])


# ---------------------------------------------------------------------------------------- config
def test_gains_file_overrides_the_weights(tmp_path):
    data = _comparison_dict(cases=("proposed",), runs=1, duration=0.5)
    # the shipped proposed case reads the tuned gains: start from the hand-chosen inline weights
    data["controllers"]["proposed"] = copy.deepcopy(data["controllers"]["proposed_hand"])
    ctrl = data["controllers"]["proposed"]
    gains = {"q_p": ctrl["lqr"]["q_p"], "q_d": ctrl["lqr"]["q_d"], "r": ctrl["lqr"]["r"], "omega0": ctrl["observer"]["bandwidth"]}
    inline = run_scenario(scenario_from_dict(copy.deepcopy(data), file=str(tmp_path / "c.yaml")))
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump({ch: {k: v[i] for k, v in gains.items()} for i, ch in enumerate(("x", "y", "theta"))}))
    data["controllers"]["proposed"]["gains_file"] = "gains.yaml"  # relative to the config's folder
    del data["controllers"]["proposed"]["lqr"]  # the file gives them instead: both at once is an error
    del data["controllers"]["proposed"]["observer"]["bandwidth"]
    from_file = run_scenario(scenario_from_dict(copy.deepcopy(data), file=str(tmp_path / "c.yaml")))
    assert from_file.results["proposed"].equals(inline.results["proposed"])
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump({**gains, "omega0": [20.0, 20.0, 20.0]}))
    changed = run_scenario(scenario_from_dict(copy.deepcopy(data), file=str(tmp_path / "c.yaml")))
    assert changed.results["proposed"].meta["bandwidth"] == [20.0, 20.0, 20.0]
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump({**gains, "omega_0": [1.0, 1.0, 1.0]}))
    with pytest.raises(ConfigError, match="unknown"):
        run_scenario(scenario_from_dict(copy.deepcopy(data), file=str(tmp_path / "c.yaml")))
    data["controllers"]["proposed"]["gains_file"] = "missing.yaml"
    with pytest.raises(ConfigError, match="does not exist"):
        run_scenario(scenario_from_dict(copy.deepcopy(data), file=str(tmp_path / "c.yaml")))
    data["controllers"]["proposed"]["lqr"] = copy.deepcopy(data["controllers"]["proposed_hand"]["lqr"])
    with pytest.raises(ConfigError, match="drop lqr"):
        scenario_from_dict(data, file=str(tmp_path / "c.yaml"))


def test_config_errors_name_the_key():
    data = _comparison_dict(cases=("proposed",), runs=2, duration=0.5)
    bad = copy.deepcopy(data)
    bad["cases"]["proposed"]["controller"] = "propsed"
    with pytest.raises(ConfigError, match="did you mean 'proposed'") as err:
        scenario_from_dict(bad)
    assert err.value.key_path == ("cases", "proposed", "controller")
    bad = copy.deepcopy(data)
    bad["controllers"]["proposed_hand"]["observer"]["bandwidth_factor"] = 4.0  # it has bandwidth already
    with pytest.raises(ConfigError, match="not both"):
        scenario_from_dict(bad)
    bad = copy.deepcopy(data)
    bad["controllers"]["proposed"]["observer"]["bandwidth_factor"] = 4.0  # the gains file gives omega0
    with pytest.raises(ConfigError, match="drop observer.bandwidth"):
        scenario_from_dict(bad)
    bad = copy.deepcopy(data)
    bad["monte_carlo"]["perturb"]["robot.motor.torque_constnt"] = {"dist": "normal", "std": 0.1, "relative": True}
    with pytest.raises(ConfigError, match="did you mean 'torque_constant'"):
        scenario_from_dict(bad)
    bad = copy.deepcopy(data)
    bad["target_sensor"]["period"] = 0.0205
    with pytest.raises(ConfigError, match="whole multiple"):
        scenario_from_dict(bad)


def test_perturbed_motor_constant_moves_the_back_emf_with_it():
    scenario = load_scenario(COMPARISON, ["monte_carlo.runs=4"])
    from wheelsim.scenario.runner import perturbed_components

    robot = perturbed_components(scenario, [0, 1, 2, 3])[("robot",)].params()
    assert np.shape(robot.motor.torque_constant) == (4,)
    np.testing.assert_array_equal(robot.motor.back_emf_constant, robot.motor.torque_constant)
    nominal = scenario.components[("robot",)].params()
    assert float(nominal.mass) == 10.0 and nominal.contact_switching


# ---------------------------------------------------------------------------------------- metrics
def test_detection_scores_and_the_causal_window():
    t = np.arange(0, 10, 0.01)
    truth = (t >= 2) & (t < 4)
    flags = np.stack([truth, np.ones_like(truth), np.zeros_like(truth), (t >= 2.1) & (t < 4.1)])
    sens, spec = sm.detection_scores(flags, truth, t, edges=[2.0, 4.0], margin=0.2)
    np.testing.assert_allclose(sens, [100, 100, 0, 100])
    np.testing.assert_allclose(spec, [100, 0, 100, 100])  # the late flags fall inside the unscored margins
    sens, spec = sm.detection_scores(flags[:, :100], truth[:100], t[:100], edges=[], margin=0.0)
    assert np.all(np.isnan(sens)) and np.all(spec[[0, 2]] == 100)
    x = np.arange(12.0).reshape(1, 12)
    np.testing.assert_allclose(sm.causal_mean(x, 3)[0], [0, 0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10])


def test_psnr_snr_mse_accuracy_definitions_on_a_known_error():
    """A robot that sits 3 mm outside the target everywhere: closed forms of the Table 1 metrics."""
    setup = TrackingSetup(TARGET, duration=0.5, reference_mode="exact", pose_position_std=0.0, pose_heading_std=0.0)
    s = ControllerSettings("observer", KP, KD, order=2, bandwidth=4 * np.sqrt(KP))
    res = simulate_tracking(CLEAN_ROBOT, s, setup)
    tgt = res["target_position"]
    radial = tgt / np.linalg.norm(tgt, axis=-1, keepdims=True)
    res.signals["state"] = res["state"].copy()
    res.signals["state"][..., 0:2] = tgt + 0.003 * radial
    plant = Omni3EventPlant(CLEAN_ROBOT, None, (), initial_pose=setup.initial_pose)
    gain = nominal_input_gain(REFERENCE_OMNI3, setup.heading_reference)
    m = sm.tracking_metrics(res, plant, CLEAN_ROBOT, REFERENCE_OMNI3, gain, accuracy_threshold=0.005,
                            force_threshold=5.0, torque_threshold=0.25, detection_margin=0.2)
    assert m["tracking_rmse"][0] == pytest.approx(0.003, rel=1e-9)
    assert m["mse"][0] == pytest.approx(9e-6, rel=1e-9)
    peak = np.max(np.linalg.norm(tgt[0], axis=-1))
    assert m["psnr"][0] == pytest.approx(10 * np.log10(peak**2 / 9e-6), rel=1e-9)
    n_samples = len(res.time)
    assert m["snr"][0] == pytest.approx(10 * np.log10(np.sum(tgt[0] ** 2) / (n_samples * 9e-6)), rel=1e-9)
    assert m["snr"][0] <= m["psnr"][0]
    assert m["accuracy"][0] == 100.0
    assert np.isnan(m["sensitivity"][0])  # no events


# ---------------------------------------------------------------------------------------- ordering
def test_ordering_of_the_controllers_on_a_small_monte_carlo():
    """8 robots, 6 s, same noise. The LKF (no disturbance estimate) is the worst, tuned or textbook, on
    every robot. Tuned alike, the GPI and the LESO are within a few per cent of each other, and on this
    short window the LESO comes out slightly ahead (the 50-robot, 20 s fronts give the GPI 2.6 %):
    their order is not asserted here, only that they are that close."""
    data = _comparison_dict(cases=("proposed", "leso", "lkf", "leso_textbook", "lkf_textbook"), runs=8, duration=6.0)
    out = run_scenario(scenario_from_dict(data))
    m = out.metrics
    mean = {c: float(np.mean(m[f"{c}.tracking_rmse"])) for c in ("proposed", "leso", "lkf")}
    assert max(mean["proposed"], mean["leso"]) < mean["lkf"], mean
    assert abs(mean["proposed"] / mean["leso"] - 1.0) < 0.05, mean
    assert np.all(m["leso_over_lkf.tracking_rmse_ratio"] < 1.0)
    assert np.all(m["leso_textbook_over_lkf_textbook.tracking_rmse_ratio"] < 1.0)
    assert np.all(np.isnan(m["lkf.sensitivity"]))
    assert np.all(m["proposed.mean_power"] > 0)
