"""The command line: what it prints, the run folder it writes, and its exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from wheelsim import __version__
from wheelsim.cli import main

ROOT = Path(__file__).resolve().parents[1]
FLAGSHIP = ROOT / "configs" / "seed001_trajectory_tracking.yaml"
SHORT = ["--set", "cases.line.duration=2.0", "--set", "cases.circle.duration=2.0"]


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert __version__ in capsys.readouterr().out


def test_run_writes_folder_and_prints_metrics(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", str(FLAGSHIP), "--out", str(out), *SHORT, "--seed", "4"])
    printed = capsys.readouterr().out
    assert code == 0
    assert "line.rmse_position_error" in printed and "circle.control_effort" in printed
    assert {"config.yaml", "metrics.json", "timeseries.npz", "report.md"} <= {p.name for p in out.iterdir()}
    assert len(list((out / "figures").glob("*.png"))) >= 3
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["seed"] == 4 and resolved["cases"]["line"]["duration"] == 2.0


def test_check_passes_and_fails_with_exit_codes(tmp_path, capsys):
    ok = main(["run", str(FLAGSHIP), "--out", str(tmp_path / "a"), "--check", "--no-plots"])
    assert ok == 0
    assert "paper / required" in capsys.readouterr().out
    # an impossible requirement: the displacement after 2 s cannot be within 0 of the reference
    failing = main(["run", str(FLAGSHIP), "--out", str(tmp_path / "b"), "--check", "--no-plots",
                    "--set", "expect=[{metric: line.max_position_error, value: 0.0, compare: at_most}]", *SHORT])
    assert failing == 1
    checks = json.loads((tmp_path / "b" / "metrics.json").read_text())["checks"]
    assert checks[0]["passed"] is False


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", str(FLAGSHIP), "--set", "robot.mass=-2"], ["robot.mass", "greater than 0"]),
        (["run", str(FLAGSHIP), "--set", "robot.mas=2"], ["robot.mas", "did you mean 'mass'"]),
        (["run", str(FLAGSHIP), "--set", "robot.type=tank"], ["robot.type", "unknown robot"]),
        (["run", "no_such_config.yaml"], ["no_such_config.yaml", "no such file"]),
        (["validate", str(FLAGSHIP), "--set", "sim.integrator=rk5"], ["sim.integrator"]),
        # issue 12: every one of these once ended in a traceback or was silently accepted
        (["validate", str(FLAGSHIP), "--set", "sim.duration=.inf"], ["sim.duration", "finite"]),
        (["run", str(FLAGSHIP), "--set", "sim.duration=.inf"], ["sim.duration", "finite"]),
        (["validate", str(FLAGSHIP), "--set", "robot.mass=.nan"], ["robot.mass", "finite"]),
        (["validate", str(FLAGSHIP), "--set", "robot.mass="], ["robot.mass", "no value"]),
        (["validate", str(FLAGSHIP), "--set", 'sim.dt="0.001"'], ["sim.dt", "expected a number"]),
        (["validate", str(FLAGSHIP), "--set", "sim.duration=1e308"], ["sim.duration", "2^53"]),
        (["validate", str(FLAGSHIP), "--set", "expect=[{metric: line.rmse_positon_error, value: 1, tolerance: 1}]"],
         ["expect[0].metric", "did you mean 'rmse_position_error'"]),
        (["validate", str(FLAGSHIP), "--set", "loop={}"], ["loop", "expected the name of a loop"]),
        (["run", str(FLAGSHIP), "--out", "/proc/nope/run"], ["--out", "/proc/nope/run"]),
        (["explain", "sim.dtt"], ["did you mean 'sim.dt'"]),
    ],
)
def test_bad_input_exits_2_with_one_readable_error(tmp_path, capsys, args, words):
    code = main(args + ["--out", str(tmp_path / "x")] if args[0] == "run" and "--out" not in args else args)
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and len(err.strip().splitlines()) <= 2
    assert "Traceback" not in err
    for w in words:
        assert w in err
    assert not (tmp_path / "x").exists()


def test_diverging_run_exits_2_and_names_the_variable(tmp_path, capsys):
    code = main(["run", str(FLAGSHIP), "--out", str(tmp_path / "x"), *SHORT, "--set", "sim.divergence_bound={v: 0.001}"])
    err = capsys.readouterr().err
    assert code == 2
    assert "'v'" in err and "run 0" in err
    assert not (tmp_path / "x").exists()


def test_occupied_out_folder_is_refused(tmp_path, capsys):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "f").write_text("keep")
    assert main(["run", str(FLAGSHIP), "--out", str(tmp_path / "x"), *SHORT]) == 2
    assert (tmp_path / "x" / "f").read_text() == "keep"


def test_validate_and_list(capsys):
    assert main(["validate", str(FLAGSHIP)]) == 0
    assert "valid" in capsys.readouterr().out
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("seed001_trajectory_tracking.yaml", "differential_drive", "unicycle", "hall", "pi", "martins_tanh", "line", "circle", "figure_eight", "tracking"):
        assert name in out


def test_console_script_and_debug_traceback(tmp_path):
    cmd = [sys.executable, "-m", "wheelsim.cli", "--debug", "validate", str(FLAGSHIP), "--set", "robot.mass=-1"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode != 0 and "Traceback" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "wheelsim.cli", "validate", str(FLAGSHIP), "--set", "robot.mass=-1"], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_binary_file_and_folder_are_one_line_errors(tmp_path, capsys):
    binary = tmp_path / "scenario.yaml"
    binary.write_bytes(bytes(range(256)))
    assert main(["validate", str(binary)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {binary}: not a text") and len(err.strip().splitlines()) == 1
    assert main(["validate", str(tmp_path)]) == 2
    assert "folder" in capsys.readouterr().err


def test_a_monte_carlo_batch_that_cannot_fit_is_refused_up_front(tmp_path, capsys):
    config = ROOT / "configs" / "seed001_monte_carlo.yaml"
    code = main(["run", str(config), "--out", str(tmp_path / "x"), "--set", "monte_carlo.runs=1000000",
                 "--set", "cases.line.duration=5.0", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "monte_carlo.runs" in err and "1000000 runs" in err and "GiB" in err and "available" in err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt(), "wrapped"])
def test_ctrl_c_exits_130_and_writes_nothing(tmp_path, capsys, monkeypatch, interrupt):
    import wheelsim.scenario as scenario

    def stop(*args, **kwargs):
        if interrupt == "wrapped":  # what numba raises when Ctrl-C lands while it loads its cache
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise SystemError("<built-in function ...> returned a result with an exception set") from exc
        raise interrupt

    monkeypatch.setattr(scenario, "run_scenario", stop)
    code = main(["run", str(FLAGSHIP), "--out", str(tmp_path / "x"), *SHORT])
    err = capsys.readouterr().err
    assert code == 130
    assert "Traceback" not in err and "interrupted" in err
    assert not (tmp_path / "x").exists()


def test_broken_pipe_ends_quietly():
    proc = subprocess.run(f"{sys.executable} -m wheelsim.cli list | head -n 1", shell=True, capture_output=True,
                          text=True, executable="/bin/bash")
    assert proc.stdout.startswith("configs")
    assert proc.stderr == ""


def test_quiet_run_prints_only_the_folder(tmp_path, capsys):
    assert main(["run", str(FLAGSHIP), "--out", str(tmp_path / "q"), *SHORT, "--no-plots", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == f"run folder: {tmp_path / 'q'}"
    assert captured.err == ""


def test_shipped_config_runs_by_name_from_another_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["validate", "seed001_trajectory_tracking"]) == 0
    assert "valid" in capsys.readouterr().out


def test_list_shows_the_optimisers(capsys):
    from wheelsim.tuning.optimisers import METHODS

    assert main(["list"]) == 0
    printed = capsys.readouterr().out
    section = printed.split("optimiser (tuning.optimiser, wheelsim tune --optimiser):")[1].splitlines()[1:4]
    assert [line.split()[0] for line in section] == list(METHODS)


def test_sweep_takes_a_set_file_with_a_list_index(tmp_path, capsys):
    """The set-file's blocks.1.gain.0.0 (an index into a list) reaches every point, and only that element changes."""
    from test_tune_scenario import TOY

    config = tmp_path / "toy.yaml"
    config.write_text(TOY)
    (tmp_path / "tuned.yaml").write_text("blocks.1.gain.0.0: -2.5\n")
    assert main(["sweep", str(config), "--set-file", str(tmp_path / "tuned.yaml"), "--grid", "seed=[1, 2]",
                 "--out", str(tmp_path / "sw"), "--no-plots", "-q"]) == 0
    resolved = [yaml.safe_load(p.read_text()) for p in sorted((tmp_path / "sw").rglob("config.yaml"))]
    assert len(resolved) == 2 and all(r["blocks"][1]["gain"] == [[-2.5, 0.0, 0.0], [0.0, 0.0, 0.0]] for r in resolved)


def test_set_indexes_a_list_and_a_bad_index_names_the_key(tmp_path):
    """--set blocks.1.gain.0.1=... changes that element only (as a tuned.yaml's keys do); index 5 of a 2-list is an error."""
    from test_tune_scenario import TOY

    from wheelsim.errors import ConfigError
    from wheelsim.scenario import load_scenario

    config = tmp_path / "toy.yaml"
    config.write_text(TOY)
    s = load_scenario(config, ["blocks.1.gain.0.1=0.75"])
    assert s.raw["blocks"][1]["gain"] == [[-1.0, 0.75, 0.0], [0.0, 0.0, 0.0]]
    with pytest.raises(ConfigError, match=r"blocks\.1\.gain is a list of 2: '5' is not an index of it"):
        load_scenario(config, ["blocks.1.gain.5.0=1"])
