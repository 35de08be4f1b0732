"""Seed 000's fair comparison (experiments/seed000_fronts.py): the matched-pair interpolation against
closed forms, the fingerprint, the tracked store and the tune-or-load rule, the LKF's per-run sigma_a.

The re-tuning test is slow and tiny (4 candidates x 3 generations, 0.3 s horizon, 2 robots)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from wheelsim.errors import ConfigError
from wheelsim.experiments.seed000_closed_loop import ControllerSettings, TrackingSetup, simulate_tracking, tracking_rmse
from wheelsim.experiments.seed000_fronts import (
    evaluate_fronts,
    fingerprint,
    front_points,
    interpolate_front,
    load_store,
    matched_pairs,
    procedure,
    store_path,
    write_store,
)
from wheelsim.experiments.seed000_tuning_problem import TuningProblem
from wheelsim.models.omni3_params import REFERENCE_OMNI3
from wheelsim.planning.targets import ten_targets
from wheelsim.scenario import load_scenario, run_scenario, scenario_from_dict
from wheelsim.scenario.runner import allow_external_writes

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
COMPARISON = CONFIGS / "seed000_comparison.yaml"


# ---------------------------------------------------------------------------------------- interpolation
def test_front_interpolation_is_straight_in_log_power_and_refuses_outside_the_range():
    # points on RMSE = 5 - 2 log10(P): every interpolated value is on that line exactly
    power = np.array([0.5, 1.0, 4.0, 20.0])
    rmse = 5.0 - 2.0 * np.log10(power)
    for p in (0.7, 1.0, 3.3, 19.0):
        assert interpolate_front(rmse, power, at_power=p) == pytest.approx(5.0 - 2.0 * np.log10(p), abs=1e-12)
    for r in (4.0, 3.5, 2.6):
        assert interpolate_front(rmse, power, at_rmse=r) == pytest.approx(10 ** ((5.0 - r) / 2.0), rel=1e-12)
    assert np.isnan(interpolate_front(rmse, power, at_power=0.2))
    assert np.isnan(interpolate_front(rmse, power, at_power=30.0))
    assert np.isnan(interpolate_front(rmse, power, at_rmse=1.0))


def test_dominated_points_leave_the_front():
    r, p = front_points([3.0, 2.0, 2.5, 1.0], [1.0, 2.0, 3.0, 10.0])  # (2.5, 3.0) is dominated by (2.0, 2.0)
    np.testing.assert_array_equal(p, [1.0, 2.0, 10.0])
    np.testing.assert_array_equal(r, [3.0, 2.0, 1.0])


def test_matched_pairs_of_a_front_shifted_in_power():
    """Method b = method a at twice the power: at equal RMSE b needs exactly 2x (closed form), and at a's
    power b's RMSE is a's at half that power."""
    f = load_scenario(COMPARISON).config.fronts
    w = len(f.power_weights)
    power = np.geomspace(0.5, 20.0, w)[::-1]
    rmse = 5.0 - 2.0 * np.log10(power)
    ev = {"proposed": {"rmse_mm": rmse[:, None] * np.ones((1, 3)), "power_w": power[:, None] * np.ones((1, 3))},
          "leso": {"rmse_mm": rmse[:, None] * np.ones((1, 3)), "power_w": 2 * power[:, None] * np.ones((1, 3))}}
    f = f.model_copy(update={"methods": {k: f.methods[k] for k in ev}})
    pairs = matched_pairs(f, ev)
    iw = f.power_weights.index(f.reference_power_weight)
    assert pairs["leso_vs_proposed.power_ratio_at_equal_rmse"] == pytest.approx(0.5, rel=1e-12)
    want = 5.0 - 2.0 * np.log10(power[iw] / 2.0)
    assert pairs["leso_vs_proposed.rmse_at_equal_power"] == pytest.approx(want, rel=1e-12)


# ---------------------------------------------------------------------------------------- fingerprint, store
def test_fingerprint_follows_the_procedure_not_the_report():
    base = load_scenario(COMPARISON)
    fp = fingerprint(procedure(base))
    same = [["monte_carlo.runs=3"], ["expect=[]"], ["figures.cases=[proposed]"],
            ["sim.duration=5"],  # the tuning overrides set 10 s
            ["fronts.reference_power_weight=0.1"]]  # the reference point is a report choice (shipped: 0.05)
    for o in same:
        assert fingerprint(procedure(load_scenario(COMPARISON, o))) == fp, o
    changed = [["fronts.budget=900"], ["fronts.optimiser=differential_evolution"], ["fronts.seed=1"], ["fronts.population=20"],
               ["fronts.power_weights=[0.0, 0.1]", "fronts.reference_power_weight=0.1"], ["fronts.bounds.omega0=[5.0, 300.0]"],
               ["pose_sensor.position_std=0.001"], ["fronts.tuning_overrides=[sim.duration=8, monte_carlo.seed=1000, seed=1000]"],
               ["fronts.robots_per_candidate=2"], ["target.leg_time=2.5"]]
    for o in changed:
        assert fingerprint(procedure(load_scenario(COMPARISON, o))) != fp, o


def test_the_tracked_store_matches_the_shipped_procedure():
    """configs/tuned/seed000_fronts.yaml is current: run --check loads it (no tuning) and every method
    has a point per power weight, each within the box (the bounds of the config)."""
    scenario = load_scenario(COMPARISON)
    f = scenario.config.fronts
    store = load_store(store_path(scenario))
    assert store["fingerprint"] == fingerprint(procedure(scenario))
    assert "produced by: wheelsim run" in store_path(scenario).read_text().splitlines()[1]
    for name, m in f.methods.items():
        pts = store["fronts"][name]["points"]
        assert [p["power_weight"] for p in pts] == f.power_weights
        third = f.bounds.omega0 if m.kind == "observer" else f.bounds.acceleration_noise
        for p in pts:
            assert p["evaluations"] <= f.budget
            g = p["gains"]
            assert f.bounds.q_p[0] <= g["q_p"][0] <= f.bounds.q_p[1]
            key = "omega0" if m.kind == "observer" else "acceleration_noise"
            assert third[0] <= min(g[key]) and max(g[key]) <= third[1]


def test_an_edited_store_is_refused(tmp_path):
    store = load_store(store_path(load_scenario(COMPARISON)))
    bad = copy.deepcopy(store)
    bad["procedure"]["budget"] = 1
    write_store(tmp_path / "s.yaml", bad, "test")
    with pytest.raises(ConfigError, match="fingerprint"):
        load_store(tmp_path / "s.yaml")
    with pytest.raises(ConfigError, match="does not exist"):
        load_store(tmp_path / "missing.yaml")


# ---------------------------------------------------------------------------------------- LKF per run
def test_lkf_with_per_run_sigma_a_equals_each_run_alone():
    """The tuner's population gives every run its own sigma_a: run i of the batch is run i alone, bitwise."""
    setup = TrackingSetup(ten_targets(), duration=0.4)
    kp, kd = np.full(3, 200.0), np.full(3, 28.0)
    sig = np.array([[2.0, 2.0, 5.0], [40.0, 40.0, 1.0]])
    std = np.array([5e-4, 5e-4, 1e-3])
    both = simulate_tracking(REFERENCE_OMNI3, ControllerSettings("lkf", kp, kd, acceleration_noise=sig, measurement_std=std),
                             setup, [0, 1], seed=3, record=("reference",))
    for i in range(2):
        one = simulate_tracking(REFERENCE_OMNI3, ControllerSettings("lkf", kp, kd, acceleration_noise=sig[i], measurement_std=std),
                                setup, [i], seed=3, record=("reference",))
        np.testing.assert_array_equal(one["state"][0], both["state"][i])
    assert tracking_rmse(both)[0] != tracking_rmse(both)[1]


def test_tuning_problem_for_the_lkf_reads_sigma_a_from_the_third_columns():
    scenario = load_scenario(COMPARISON, ["sim.duration=0.3"])
    problem = TuningProblem(scenario, "proposed", 1, 1.0, {"mean_power": 0.1}, kind="lkf")
    z = np.array([[5.0, 2.0, 0.5, 5.5, 1.5, -0.5]])
    s = problem.settings(np.hstack([10 ** z[:, [0, 0, 3]], 10 ** z[:, [1, 1, 4]], np.ones((1, 3)), 10 ** z[:, [2, 2, 5]]]))
    np.testing.assert_allclose(s.acceleration_noise, [[10 ** 0.5, 10 ** 0.5, 10 ** -0.5]], rtol=1e-15)
    np.testing.assert_allclose(s.measurement_std, [5e-4, 5e-4, 1e-3])
    parts = problem.components(z)
    assert parts["cost"][0] == pytest.approx(parts["tracking_rmse"][0, 0] + 0.1 * parts["mean_power"][0, 0], rel=1e-12)


# ---------------------------------------------------------------------------------------- tune or load
def _tiny(store: Path) -> dict:
    data = yaml.safe_load(COMPARISON.read_text())
    data["sim"]["duration"] = 0.5
    data["monte_carlo"]["runs"] = 2
    data["expect"] = []
    data["disturbance"]["events"] = []
    data["cases"] = {k: data["cases"][k] for k in ("proposed", "lkf")}
    data["controllers"] = {k: data["controllers"][k] for k in ("proposed", "lkf")}
    data["ratios"] = []
    data["figures"]["cases"] = ["proposed"]
    f = data["fronts"]
    f.update(store=str(store), population=4, budget=12, power_weights=[0.0, 0.05, 1.0],
             tuning_overrides=["sim.duration=0.3", "monte_carlo.seed=1000", "seed=1000"])
    f["methods"] = {k: f["methods"][k] for k in ("proposed", "leso", "lkf")}
    return data


@pytest.mark.slow
def test_tune_then_load_and_the_tracked_store_is_written_only_when_allowed(tmp_path):
    store = tmp_path / "tuned" / "fronts.yaml"
    data = _tiny(store)
    file = str(COMPARISON)
    first = run_scenario(scenario_from_dict(copy.deepcopy(data), file=file))
    meta = first.results["proposed"].meta["fronts_store"]
    assert meta["source"] == "tuned" and not meta["written"] and not store.exists()  # not asked: not written
    with allow_external_writes():
        second = run_scenario(scenario_from_dict(copy.deepcopy(data), file=file))
    assert second.results["proposed"].meta["fronts_store"]["written"] and store.is_file()
    # same seed, same procedure: the tuned store is the same, bitwise, and the metrics too
    def points(store):  # everything but the wall time
        return {m: [{k: v for k, v in p.items() if k != "wall_time"} for p in f["points"]] for m, f in store["fronts"].items()}

    assert points(second.results["proposed"].meta["fronts_store"]) == points(meta)
    third = run_scenario(scenario_from_dict(copy.deepcopy(data), file=file))
    assert third.results["proposed"].meta["fronts_store"]["source"] == "loaded"
    for k, v in first.metrics.items():
        np.testing.assert_array_equal(third.metrics[k], v, err_msg=k)
    # the tuned case IS the front's point at the reference lambda (same robots, noise, gains): the run takes
    # it from the case; the batched front evaluation, run here for every point, gives the same numbers
    ev = evaluate_fronts(third.scenario, third.results["proposed"].meta["fronts_store"], third.run_indices, third.seed)
    np.testing.assert_allclose(ev["proposed"]["rmse_mm"][1], 1e3 * third.metrics["proposed.tracking_rmse"], rtol=1e-9)
    np.testing.assert_allclose(ev["lkf"]["power_w"][1], third.metrics["lkf.mean_power"], rtol=1e-9)
    np.testing.assert_allclose(ev["leso"]["rmse_mm"][2], 1e3 * third.metrics["front_leso_1.tracking_rmse"], rtol=0)
    # another procedure: the store does not match, the run tunes again and leaves the file alone
    text = store.read_text()
    data["fronts"]["seed"] = 1
    other = run_scenario(scenario_from_dict(copy.deepcopy(data), file=file))
    assert other.results["proposed"].meta["fronts_store"]["source"] == "tuned"
    assert store.read_text() == text
    tables = other.scenario.loop.tables(other)
    assert "left unchanged" in tables[1] and "RMSE at equal power" in tables[1]
    assert "LITERATURE" in tables[2] and "87.00" in tables[2]


def test_a_tuned_lkf_refuses_another_sigma_z_than_it_was_tuned_with():
    """The store's sigma_a was tuned with the tuning scenario's pose sensor stds as sigma_z: an LKF controller told
    another sigma_z would silently run a filter the tuner never scored (and the run would put it on the front)."""
    from wheelsim.experiments.seed000_target_tracking import controller_settings

    for std, ok in (([5e-4, 5e-4, 1e-3], True), ([1e-3, 1e-3, 2e-3], False)):
        sc = load_scenario(COMPARISON, [f"controllers.lkf.kalman.measurement_std={std}"])
        cfg = sc.config
        if ok:
            s = controller_settings(cfg.controllers["lkf"], cfg, sc.file, "lkf")
            np.testing.assert_array_equal(s.measurement_std, std)
        else:
            with pytest.raises(ConfigError, match="sigma_z") as err:
                controller_settings(cfg.controllers["lkf"], cfg, sc.file, "lkf")
            assert err.value.key_path == ("controllers", "lkf", "kalman", "measurement_std")
