"""Sweeps: grid parsing, one run folder per point equal to a plain run of that point, chunked and
Dask-run points bitwise equal to unchunked local ones, resuming, and the errors."""

from __future__ import annotations

import importlib.util
import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from wheelsim.cli import main
from wheelsim.errors import ConfigError, SimulationDiverged
from wheelsim.scenario import load_results, load_scenario, run_scenario
from wheelsim.scenario.sweep import (
    LocalExecutor,
    merge_chunks,
    parse_grid,
    run_chunk,
    run_sweep,
    summary_rows,
    sweep_points,
)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
MC = str(CONFIGS / "seed001_monte_carlo.yaml")
BASE = ["sim.duration=1.0"]
# monte_carlo.seed draws the perturbed robots (this loop has no other noise), so both keys matter
GRIDS = ["monte_carlo.runs=[3, 5]", "monte_carlo.seed=[1, 2]"]


def _grids(texts=GRIDS):
    return [parse_grid(t) for t in texts]


def _sweep(out, **kw):
    return run_sweep(MC, _grids(kw.pop("grids", GRIDS)), out, base_overrides=BASE, plots=False, **kw)


# ---------------------------------------------------------------------------------------- grid
def test_grid_is_every_combination_and_zip_pairs_them():
    grids = _grids(["monte_carlo.runs=[3, 5]", "seed=[1, 2]"])
    points = sweep_points(grids)
    assert [p.label for p in points] == ["p000", "p001", "p002", "p003"]
    assert [p.values for p in points] == [{"monte_carlo.runs": 3, "seed": 1}, {"monte_carlo.runs": 3, "seed": 2},
                                         {"monte_carlo.runs": 5, "seed": 1}, {"monte_carlo.runs": 5, "seed": 2}]
    assert points[3].overrides == ("monte_carlo.runs=5", "seed=2")
    zipped = sweep_points(grids, zip_grids=True)
    assert [p.values for p in zipped] == [{"monte_carlo.runs": 3, "seed": 1}, {"monte_carlo.runs": 5, "seed": 2}]


def test_grid_values_keep_their_yaml_types():
    g = parse_grid("controllers.proposed.observer.bandwidth=[[20, 20, 20], [40.5, 40, 40]]")
    assert g.key == "controllers.proposed.observer.bandwidth" and g.values == ([20, 20, 20], [40.5, 40, 40])
    assert sweep_points([g])[1].overrides == ("controllers.proposed.observer.bandwidth=[40.5, 40, 40]",)
    # floats in exponent form, strings with commas, null: each override reads back as the same value
    from wheelsim.scenario.yamlio import parse_override

    values = (1e-05, 2.5e20, "a, b", None, [1e-3, "x"])
    for p, want in zip(sweep_points([parse_grid(f"k={_yaml_list(values)}")]), values, strict=True):
        assert parse_override(p.overrides[0])[1] == want


def _yaml_list(values):
    import yaml

    return yaml.safe_dump(list(values), default_flow_style=True, width=1e9).strip()


@pytest.mark.parametrize("text, words", [
    ("seed=3", "a non-empty YAML list"),
    ("seed=[]", "a non-empty YAML list"),
    ("seed", "key.path=value"),
    ("seed=[1, 2", "not valid YAML"),
])
def test_bad_grid_says_what_was_expected(text, words):
    with pytest.raises(ConfigError, match=words):
        parse_grid(text)


def test_duplicate_grid_keys_and_unequal_zip_lengths_are_errors():
    with pytest.raises(ConfigError, match="more than once"):
        sweep_points(_grids(["seed=[1, 2]", "seed=[3]"]))
    with pytest.raises(ConfigError, match="one length"):
        sweep_points(_grids(["seed=[1, 2]", "monte_carlo.runs=[3]"]), zip_grids=True)
    with pytest.raises(ConfigError, match="at least one --grid"):
        sweep_points([])
    with pytest.raises(ConfigError, match="lists a value twice"):
        sweep_points(_grids(["seed=[1, 2, 1]"]))


# ---------------------------------------------------------------------------------------- running
def test_each_point_folder_is_the_plain_run_of_that_point(tmp_path):
    seen = []
    out = _sweep(tmp_path / "s", on_point=lambda p, f, skipped: seen.append((p.label, skipped)))
    assert seen == [("p000", False), ("p001", False), ("p002", False), ("p003", False)]
    index = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert [p["label"] for p in index["points"]] == ["p000", "p001", "p002", "p003"]
    for p in out.points:
        plain = run_scenario(load_scenario(MC, BASE + list(p.overrides)))
        saved = load_results(out.folders[p.label] / "timeseries.npz")
        kept = json.loads((out.folders[p.label] / "metrics.json").read_text())
        config = (out.folders[p.label] / "config.yaml").read_text()
        assert kept["runs"] == p.values["monte_carlo.runs"] and f"seed: {p.values['monte_carlo.seed']}" in config
        for case, res in plain.results.items():
            n = saved[case].batch_size  # the config's output: keeps the first N runs' time series
            assert res.select(range(n)).equals(saved[case])
        for name, values in plain.metrics.items():
            assert out.metrics[p.label][name]["mean"] == float(np.mean(values))
    assert out.metrics["p000"] != out.metrics["p001"]  # another monte_carlo.seed, other robots
    header, rows = summary_rows(out, ["line.rmse_position_error"])
    assert header == ["point", "monte_carlo.runs", "monte_carlo.seed", "line.rmse_position_error"]
    assert [r[:3] for r in rows] == [["p000", "3", "1"], ["p001", "3", "2"], ["p002", "5", "1"], ["p003", "5", "2"]]
    with pytest.raises(ConfigError, match="no metric"):
        summary_rows(out, ["nope"])


def test_chunked_point_is_bitwise_the_unchunked_one():
    whole = run_chunk(MC, BASE + ["monte_carlo.runs=7"], None)
    parts = [run_chunk(MC, BASE + ["monte_carlo.runs=7"], r) for r in ([0, 1, 2], [3, 4, 5], [6])]
    results, metrics, runs = merge_chunks(parts)
    assert runs == list(range(7)) == whole[2]
    for case in whole[0]:
        assert results[case].equals(whole[0][case])
        assert results[case].meta["run_indices"] == whole[0][case].meta["run_indices"]
    for name in whole[1]:
        assert np.array_equal(metrics[name], whole[1][name])


def test_chunking_a_loop_whose_results_are_not_per_run_is_refused():
    """Motor identification records one bench row per run AND PWM level: its runs cannot be split."""
    cfg = str(CONFIGS / "seed001_motor_identification.yaml")
    parts = [run_chunk(cfg, ["monte_carlo.runs=2"], [r]) for r in (0, 1)]
    with pytest.raises(ConfigError, match="not one row per run; sweep it without --chunk-runs"):
        merge_chunks(parts)


def test_sweep_resumes_and_refuses_a_different_sweep(tmp_path):
    out = tmp_path / "s"
    first = _sweep(out)
    stamps = {p: (first.folders[p] / "metrics.json").stat().st_mtime_ns for p in first.folders}
    again = _sweep(out)
    assert again.skipped == ["p000", "p001", "p002", "p003"]
    assert {p: (again.folders[p] / "metrics.json").stat().st_mtime_ns for p in again.folders} == stamps
    assert again.metrics == first.metrics
    with pytest.raises(ConfigError, match="different sweep"):
        _sweep(out, grids=["monte_carlo.runs=[3, 6]", "monte_carlo.seed=[1, 2]"])
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "file.txt").write_text("x")
    with pytest.raises(ConfigError, match="holds no sweep"):
        _sweep(tmp_path / "other")


class _InterruptedAfter(LocalExecutor):
    """Runs the first ``n`` tasks, then behaves as if the user pressed Ctrl-C."""

    def __init__(self, n: int) -> None:
        self.n = n

    def run(self, fn, tasks):
        for i, item in enumerate(super().run(fn, tasks)):
            if i == self.n:
                raise KeyboardInterrupt
            yield item


def test_interrupted_sweep_keeps_finished_points_and_resumes_the_rest(tmp_path):
    out = tmp_path / "s"
    with pytest.raises(KeyboardInterrupt):
        _sweep(out, executor=_InterruptedAfter(2))
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["p000", "p001", "sweep.json"]
    assert not any(p.name.endswith(".tmp") for p in out.iterdir())
    done = _sweep(out)
    assert done.skipped == ["p000", "p001"] and sorted(done.folders) == ["p000", "p001", "p002", "p003"]


def test_invalid_point_is_reported_before_anything_runs(tmp_path):
    with pytest.raises(ConfigError, match=r"sweep point p001 \(monte_carlo.runs=0\)") as err:
        _sweep(tmp_path / "s", grids=["monte_carlo.runs=[3, 0]"])
    assert err.value.key_path == ("monte_carlo", "runs")
    assert not (tmp_path / "s").exists()


def test_dask_executor_gives_bitwise_the_local_results(tmp_path):
    pytest.importorskip("distributed")
    from wheelsim.scenario.sweep import DaskExecutor

    grids = ["monte_carlo.runs=[5]", "monte_carlo.seed=[1, 2]"]
    local = _sweep(tmp_path / "local", grids=grids)
    remote = _sweep(tmp_path / "dask", grids=grids, executor=lambda: DaskExecutor(n_workers=2), chunk_runs=2)
    a0, a1 = (load_results(local.folders[k] / "timeseries.npz") for k in ("p000", "p001"))
    assert not a0["line"].equals(a1["line"])  # the two points differ, so a swap would be seen
    for label in local.folders:
        a = load_results(local.folders[label] / "timeseries.npz")
        b = load_results(remote.folders[label] / "timeseries.npz")
        assert all(a[c].equals(b[c]) for c in a)
        assert json.loads((local.folders[label] / "metrics.json").read_text())["metrics"] == \
            json.loads((remote.folders[label] / "metrics.json").read_text())["metrics"]


# ---------------------------------------------------------------------------------------- errors and CLI
def test_errors_survive_pickling_with_their_fields():
    err = pickle.loads(pickle.dumps(ConfigError("bad", file="f.yaml", key_path=("a", 0), line=4)))
    assert (err.message, err.file, err.key_path, err.line) == ("bad", "f.yaml", ("a", 0), 4)
    div = pickle.loads(pickle.dumps(SimulationDiverged(1.5, 3, "x", 9.0, 2.0, context="sweep point with seed=1")))
    assert (div.time, div.batch_index, div.variable, div.value, div.bound) == (1.5, 3, "x", 9.0, 2.0)
    assert str(div).startswith("sweep point with seed=1: simulation diverged at t = 1.5 s in run 3")


def test_divergence_in_a_chunk_names_the_run_and_the_point():
    with pytest.raises(SimulationDiverged, match=r"sweep point p007 \(.*sim.divergence_bound=1e-05\): .* in run [3-5]:") as err:
        run_chunk(MC, [*BASE, "monte_carlo.runs=6", "sim.divergence_bound=1e-05"], [3, 4, 5], "p007")
    assert err.value.batch_index in (3, 4, 5)
    with pytest.raises(ConfigError, match="at sweep point p002: a perturbed run is not physical"):
        run_chunk(MC, [*BASE, "monte_carlo.perturb={robot.mass: {dist: normal, std: 50.0}}"], [0, 1, 2, 3], "p002")


def test_cli_sweep_prints_the_summary_and_exit_codes(tmp_path, capsys):
    args = ["sweep", MC, "--grid", "monte_carlo.seed=[1, 2]", "--set", "sim.duration=1", "--set", "monte_carlo.runs=3",
            "--no-plots", "--out", str(tmp_path / "s"), "--metric", "line.rmse_position_error"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "p000 written: monte_carlo.seed=1" in printed
    assert "| point | monte_carlo.seed | line.rmse_position_error |" in printed
    assert main(args) == 0
    assert "(done before, kept)" in capsys.readouterr().out
    assert main(args[:-2] + ["--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--scheduler needs --executor dask" in capsys.readouterr().err
    assert main(args[:-2] + ["--workers", "2"]) == 2
    assert "--workers needs --executor dask" in capsys.readouterr().err
    if importlib.util.find_spec("distributed") is not None:
        fresh = ["--out", str(tmp_path / "u"), "--executor", "dask", "--scheduler", "bogus://nowhere"]
        assert main(args[:-4] + fresh) == 2
        assert "cannot reach the Dask scheduler at 'bogus://nowhere'" in capsys.readouterr().err
        assert not (tmp_path / "u").exists()  # the scheduler is tried before anything is written
    assert main(args[:-4] + ["--out", str(tmp_path / "w"), "--executor", "dask", "--workers", "0"]) == 2
    assert "--workers: must be at least 1, got 0" in capsys.readouterr().err and not (tmp_path / "w").exists()
    assert main(["sweep", MC, "--grid", "seed=1", "--out", str(tmp_path / "t")]) == 2
    assert "non-empty YAML list" in capsys.readouterr().err


def test_checks_before_running_leave_nothing_behind(tmp_path):
    with pytest.raises(ConfigError, match="--chunk-runs must be a positive"):
        _sweep(tmp_path / "s", chunk_runs=0)
    assert not (tmp_path / "s").exists()
    bat = str(CONFIGS / "seed000_bat_tuning.yaml")
    with pytest.raises(ConfigError, match=r"outside its run folder .*--set tuning.gains_output=null") as err:
        run_sweep(bat, _grids(["tuning.kappa=[0.0, 1.0]"]), tmp_path / "b", plots=False)
    assert err.value.key_path == ("tuning", "gains_output") and err.value.line is not None
    assert not (tmp_path / "b").exists()


def test_incomplete_point_folder_and_edited_config_are_refused(tmp_path):
    cfg = tmp_path / "mc.yaml"
    shutil.copy(MC, cfg)
    grids = _grids(["monte_carlo.seed=[1, 2]"])
    run_sweep(cfg, grids, tmp_path / "s", base_overrides=BASE, plots=False)
    shutil.rmtree(tmp_path / "s" / "p001")
    (tmp_path / "s" / "p001").mkdir()
    (tmp_path / "s" / "p001" / "config.yaml").write_text("x: 1\n")
    with pytest.raises(ConfigError, match="not a complete run folder .*delete it"):
        run_sweep(cfg, grids, tmp_path / "s", base_overrides=BASE, plots=False)
    shutil.rmtree(tmp_path / "s" / "p001")
    cfg.write_text(cfg.read_text().replace("\nseed: 1\n", "\nseed: 2\n"))  # same name, other contents
    with pytest.raises(ConfigError, match="different sweep"):
        run_sweep(cfg, grids, tmp_path / "s", base_overrides=BASE, plots=False)


def test_executor_factory_is_not_called_when_every_point_is_done(tmp_path):
    _sweep(tmp_path / "s", grids=["monte_carlo.seed=[1]"])

    def no_executor():
        raise AssertionError("no point left to run, no executor needed")

    again = _sweep(tmp_path / "s", grids=["monte_carlo.seed=[1]"], executor=no_executor)
    assert again.skipped == ["p000"]


def test_summary_columns_are_the_union_of_the_points_metrics(tmp_path):
    from wheelsim.scenario.sweep import SweepOutcome

    points = sweep_points(_grids(["k=[1, 2]"]))
    stats = {"mean": 1.5, "std": 0.0, "min": 1.5, "max": 1.5}
    outcome = SweepOutcome(tmp_path, points, {}, {"p001": {"b.x": stats}, "p000": {"a.x": stats}})
    header, rows = summary_rows(outcome)
    assert header == ["point", "k", "a.x", "b.x"]
    assert rows == [["p000", "1", "1.5", "-"], ["p001", "2", "-", "1.5"]]
    assert summary_rows(outcome, ["b.x"])[1] == [["p000", "1", "-"], ["p001", "2", "1.5"]]


def test_run_time_checks_of_the_tracking_loop_come_at_validation():
    """A case duration or block period that is not whole plant steps is a ConfigError, not a mid-run stop."""
    cfg = str(CONFIGS / "seed001_trajectory_tracking.yaml")
    with pytest.raises(ConfigError, match="cases.line.duration = 1.0005 s is not a whole multiple") as err:
        load_scenario(cfg, ["cases.line.duration=1.0005"])
    assert err.value.key_path == ("cases", "line", "duration")
    with pytest.raises(ConfigError, match="encoder.period = 0.0505 s"):
        load_scenario(cfg, ["encoder.period=0.0505"])
    # the default sim.duration is not checked: loops that time their own runs never use it
    from pydantic import ValidationError

    from wheelsim.scenario.schema import SimSettings

    assert SimSettings(dt=0.003).duration == 10.0
    with pytest.raises(ValidationError, match="duration = 10.0 s is not a whole multiple of dt = 0.003 s"):
        SimSettings(dt=0.003, duration=10.0)
    with pytest.raises(ValidationError, match="record_period = 0.01 s"):
        SimSettings(dt=0.003, record_period=0.01)
