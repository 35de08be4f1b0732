"""``wheelsim tune`` and ``--set-file``: the flagship tunes from YAML alone and lowers its cost; its
tuned.yaml, rerun by ``wheelsim run --set-file`` (an independent path), gives the tuned cost bit for
bit; nothing is written outside the run folder but with ``--write-tuned``; bad set-files are one-line
errors naming the file and the key."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from test_tune_scenario import TOY
from wheelsim.cli import main

ROOT = Path(__file__).resolve().parents[1]
FLAGSHIP = ROOT / "configs" / "seed001_trajectory_tracking.yaml"


@pytest.fixture
def toy_file(tmp_path):
    path = tmp_path / "toy.yaml"
    path.write_text(TOY)
    return path


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


def test_flagship_tunes_from_yaml_lowers_its_cost_and_its_tuned_yaml_reruns_bitwise(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", str(FLAGSHIP), "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "tuning.json").read_text())
    config = yaml.safe_load(FLAGSHIP.read_text())
    # the start is the config's own values
    assert doc["start"]["values"] == {
        "speed_controller.closed_loop_time_constant": config["speed_controller"]["closed_loop_time_constant"],
        "trajectory_controller.gains": config["trajectory_controller"]["gains"],
        "trajectory_controller.saturation": config["trajectory_controller"]["saturation"]}
    assert doc["tuned"]["cost"] < doc["start"]["cost"]
    assert doc["tuned"]["reproduced"] and doc["n_evaluations"] == config["tuning"]["budget"]
    assert doc["batches"] == "stacked" and len(doc["history"]) == config["tuning"]["budget"] // config["tuning"]["population"]
    assert {"tuned.yaml", "tuning.json", "convergence.png", "report.md"} <= {p.name for p in out.iterdir()}
    tuned = yaml.safe_load((out / "tuned.yaml").read_text())
    assert tuned == doc["tuned"]["values"]
    assert "# start cost:" in (out / "tuned.yaml").read_text()
    # the independent path: the run command on the config with the tuned values, cost from its metrics.json
    for tuned_file, start in ((out / "tuned.yaml", False), (None, True)):
        run = tmp_path / ("start" if start else "rerun")
        args = ["run", str(FLAGSHIP), "--out", str(run), "--no-plots", "-q"]
        assert main(args + ([] if start else ["--set-file", str(tuned_file)])) == 0
        metrics = json.loads((run / "metrics.json").read_text())["metrics"]
        cost = 0.0
        for name, weight in config["tuning"]["cost"].items():
            cost = cost + weight * metrics[name]
        assert cost == doc["start" if start else "tuned"]["cost"]


def test_tune_writes_only_its_run_folder_unless_write_tuned(tmp_path, toy_file, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    before = _files(tmp_path)  # the working folder and the config's own folder (a loop's relative paths)
    assert main(["tune", str(toy_file), "-q", "--no-plots"]) == 0
    after = _files(tmp_path)
    folder = tmp_path / "runs" / "tune_toy_tune"
    assert {p for p in after - before} == _files(folder) and (folder / "tuned.yaml").is_file()
    target = tmp_path / "kept" / "gains.yaml"
    assert main(["tune", str(toy_file), "-q", "--no-plots", "--write-tuned", str(target)]) == 0
    second = tmp_path / "runs" / "tune_toy_tune-2"
    assert target.read_text() == (second / "tuned.yaml").read_text()
    assert _files(tmp_path) == after | _files(second) | {target}


def test_tune_settings_from_the_command_line(tmp_path, toy_file, capsys):
    out = tmp_path / "t"
    assert main(["tune", str(toy_file), "--out", str(out), "--optimiser", "bat", "--budget", "12", "--population", "4",
                 "--seed", "2", "--no-plots"]) == 0
    printed = capsys.readouterr().out
    doc = json.loads((out / "tuning.json").read_text())
    assert doc["settings"]["optimiser"] == "bat" and doc["n_evaluations"] == 12 and doc["settings"]["seed"] == 2
    assert "cost" in printed and "x_rmse" in printed and "batches: stacked" in printed


def test_tune_without_a_tuning_section_is_a_clear_error(tmp_path, capsys):
    code = main(["tune", str(ROOT / "configs" / "compose_omni3_wheel_speed_pi.yaml"), "--out", str(tmp_path / "x")])
    assert code == 2
    assert "no tuning: section" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_diverged_candidates_are_shown(tmp_path, toy_file, capsys):
    code = main(["tune", str(toy_file), "--out", str(tmp_path / "d"), "--no-plots", "--set",
                 "tuning.parameters={blocks.1.gain.0.0: {low: -3.0, high: 3.0}}", "--optimiser", "bat",
                 "--budget", "30", "--population", "10"])
    assert code == 0
    printed = capsys.readouterr().out
    doc = json.loads((tmp_path / "d" / "tuning.json").read_text())
    assert doc["n_diverged"] > 0 and f"{doc['n_diverged']} diverged" in printed


@pytest.mark.parametrize(
    "content, words",
    [
        (None, ["--set-file", "no such file"]),
        ("[1, 2]", ["--set-file", "must hold a mapping", "a list"]),
        ("", ["--set-file", "holds nothing"]),
        ("blocks.1.gian.0.0: 1.0\n", ["--set-file", "blocks.1.gian.0.0", "has no key"]),
        ("blocks.0.position_std: -1.0\n", ["--set-file", "blocks.0.position_std", "greater than or equal to 0"]),
        ("a: [1\n", ["--set-file", "not valid YAML"]),
    ],
)
@pytest.mark.parametrize("command", ["run", "validate", "sweep"])
def test_bad_set_files_are_one_line_errors(tmp_path, toy_file, capsys, content, words, command):
    set_file = tmp_path / "tuned.yaml"
    if content is not None:
        set_file.write_text(content)
    extra = ["--out", str(tmp_path / "o")] if command != "validate" else []
    extra += ["--grid", "seed=[1]"] if command == "sweep" else []
    assert main([command, str(toy_file), "--set-file", str(set_file), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and all(w in err for w in words), err
    assert str(set_file) in err


def test_set_file_applies_before_set_and_indexes_lists(tmp_path, toy_file, capsys):
    set_file = tmp_path / "tuned.yaml"
    set_file.write_text("blocks.1.gain.0.0: -2.0\nseed: 7\n")
    out = tmp_path / "r"
    assert main(["run", str(toy_file), "--set-file", str(set_file), "--set", "seed=9", "--out", str(out), "--no-plots", "-q"]) == 0
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["blocks"][1]["gain"][0][0] == -2.0 and resolved["seed"] == 9


def test_run_write_tuned_allows_external_writes_only_when_given(tmp_path, toy_file, monkeypatch):
    import wheelsim.scenario as scenario_pkg
    from wheelsim.scenario.runner import external_writes_allowed

    seen = []
    real = scenario_pkg.run_scenario

    def spy(*args, **kwargs):
        seen.append(external_writes_allowed())
        return real(*args, **kwargs)

    monkeypatch.setattr(scenario_pkg, "run_scenario", spy)
    assert main(["run", str(toy_file), "--out", str(tmp_path / "a"), "--no-plots", "-q"]) == 0
    assert main(["run", str(toy_file), "--out", str(tmp_path / "b"), "--no-plots", "-q", "--write-tuned"]) == 0
    assert seen == [False, True] and not external_writes_allowed()


def test_a_loop_without_run_population_is_tuned_candidate_by_candidate(tmp_path, capsys):
    """seed 001's speed-loop experiment has no run_population: the fallback says so, and its tuned.yaml
    reruns (wheelsim run --set-file) to the tuned cost bit for bit."""
    config = ROOT / "configs" / "seed001_speed_loop_tuning.yaml"
    short = ["--set", "design.plant=model", "--set", "verification.enabled=false", "--set", "sim.duration=2.0"]
    tuning = ("tuning={parameters: {reference.acceleration: {low: 5.0, high: 20.0}}, "
              "cost: {tc300ms_ramp.peak_voltage: 1.0}, optimiser: bat, budget: 4, population: 2}")
    out = tmp_path / "t"
    assert main(["tune", str(config), *short, "--set", tuning, "--out", str(out), "--no-plots"]) == 0
    assert "candidate by candidate: the speed_loop_tuning loop has no run_population" in capsys.readouterr().out
    doc = json.loads((out / "tuning.json").read_text())
    assert doc["batches"].startswith("candidate by candidate") and doc["n_evaluations"] == 4
    run = tmp_path / "r"
    assert main(["run", str(config), *short, "--set-file", str(out / "tuned.yaml"), "--out", str(run), "--no-plots", "-q"]) == 0
    metrics = json.loads((run / "metrics.json").read_text())["metrics"]
    assert metrics["tc300ms_ramp.peak_voltage"] == doc["tuned"]["cost"]


def test_an_unwritable_write_tuned_target_is_refused_before_tuning(tmp_path, toy_file, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = tmp_path / "never"
    for target in (blocker / "tuned.yaml", tmp_path):  # under a file; a folder
        assert main(["tune", str(toy_file), "--out", str(out), "-q", "--write-tuned", str(target)]) == 2
        err = capsys.readouterr().err
        assert "--write-tuned" in err and str(target) in err and len(err.strip().splitlines()) == 1
        assert not out.exists()


@pytest.mark.parametrize("where", ["search", "folder"])
def test_an_interrupted_or_failed_tune_leaves_no_folder(tmp_path, toy_file, monkeypatch, capsys, where):
    import wheelsim.tuning.tune as tune_mod

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    if where == "search":
        monkeypatch.setattr(tune_mod, "minimise", boom)
    else:  # the run folder's writing fails half way (after tuned.yaml and tuning.json)
        monkeypatch.setattr(tune_mod, "comparison_table", boom)
    out = tmp_path / "runs" / "t"
    code = main(["tune", str(toy_file), "--out", str(out), "-q", "--no-plots", "--write-tuned", str(tmp_path / "w.yaml")])
    assert code != 0 and "interrupted" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "w.yaml").exists()
    assert not (out.parent.exists() and any(out.parent.iterdir()))  # no temporary folder left either


def test_tuning_json_is_strict_json_when_the_start_diverges(tmp_path, toy_file, capsys):
    """The config's own gain +2 diverges (test_tune_scenario): its cost and terms are non-finite, written as text."""
    out = tmp_path / "d"
    assert main(["tune", str(toy_file), "--out", str(out), "--no-plots", "-q", "--set", "blocks=" + json.dumps(
        [{**b, "gain": [[2.0, 0.0, 0.0], [0.0, 0.0, 0.0]]} if b["name"] == "law" else b for b in yaml.safe_load(TOY)["blocks"]]),
        "--set", "tuning.parameters={blocks.1.gain.0.0: {low: -3.0, high: 3.0}}", "--optimiser", "bat"]) == 0

    def refuse(name):
        raise ValueError(f"{name} is not JSON")

    doc = json.loads((out / "tuning.json").read_text(), parse_constant=refuse)
    assert doc["start"]["cost"] == "inf" and doc["start"]["terms"]["x_rmse"]["mean"] == "nan"
    assert isinstance(doc["tuned"]["cost"], float)
