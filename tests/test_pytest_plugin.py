"""The pytest plugin: scenario files' expectations collected and run as test items (pytester, in a subprocess:
numba does not survive the module reloads of an in-process run)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parents[1]
FLAGSHIP = (ROOT / "configs" / "seed001_trajectory_tracking.yaml").read_text()
SHORT = ["--wheelsim-set", "cases.line.duration=2.0", "--wheelsim-set", "cases.circle.duration=2.0"]

# two expectations on a 2 s run: the first holds (any error is under 100 m), the second cannot
# (a 2 s run travels 0.1 m at most, so the final displacement error is far above 1e-9 m)
EXPECT = """
expect:
  - {metric: line.max_position_error, value: 100.0, compare: at_most, source: bound}
  - {metric: line.final_displacement_error, value: 0.0, tolerance: 1.0e-9, source: seed 001 Table 3}
"""


def scenario_text(expect: str) -> str:
    head = FLAGSHIP.split("\nexpect:")[0]
    return head + "\n" + expect


@pytest.fixture
def configs(pytester):
    folder = pytester.mkdir("scenarios")
    (folder / "tracking.yaml").write_text(scenario_text(EXPECT))
    (folder / "no_expect.yaml").write_text(FLAGSHIP.split("\nexpect:")[0] + "\n")  # not a test
    (folder / "broken.yaml").write_text(scenario_text(EXPECT).replace("pulses_per_rev: 6", "pulses_per_rev: six"))
    return folder


@pytest.mark.slow
def test_each_expectation_is_an_item_and_a_failure_shows_paper_ours_error(pytester, configs):
    result = pytester.runpytest_subprocess("--wheelsim-configs", str(configs), *SHORT, "-p", "no:cacheprovider", "-rf")
    result.assert_outcomes(passed=1, failed=2)
    out = result.stdout.str()
    # the failing expectation's row of `wheelsim run --check`: paper / required, ours, error, FAIL
    assert "paper / required" in out and "FAIL" in out and "seed 001 Table 3" in out
    # the file that does not validate fails with wheelsim's one-line error naming the key
    assert "encoder.pulses_per_rev" in out and "expected a number" in out
    assert "Traceback" not in out


def test_collection_lists_one_item_per_expectation(pytester, configs):
    result = pytester.runpytest_subprocess("--wheelsim-configs", str(configs), "--collect-only", "-q", "-p", "no:cacheprovider")
    out = result.stdout.str()
    assert "tracking.yaml::expect[0] line.max_position_error" in out
    assert "tracking.yaml::expect[1] line.final_displacement_error" in out
    assert "broken.yaml::validate" in out
    assert "no_expect.yaml" not in out


def test_without_the_option_yaml_files_are_not_collected(pytester, configs):
    result = pytester.runpytest_subprocess(str(configs), "--collect-only", "-q", "-p", "no:cacheprovider")
    assert "tracking.yaml" not in result.stdout.str()


def test_a_missing_folder_is_a_usage_error(pytester):
    result = pytester.runpytest_subprocess("--wheelsim-configs", "nowhere")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert "nowhere" in result.stderr.str()
