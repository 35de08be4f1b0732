"""Shared pieces of the reproduction tests: run a shipped config, read its metrics and checks."""

from __future__ import annotations

from pathlib import Path

from wheelsim.scenario import check_expectations, load_scenario, run_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def run_shipped(name: str, overrides: list[str] | None = None):
    """Run ``configs/<name>.yaml`` (with optional ``--set``-style overrides); return the Outcome."""
    return run_scenario(load_scenario(CONFIGS / f"{name}.yaml", overrides))


def metric(outcome, name: str) -> float:
    """The value of a single-run metric."""
    return float(outcome.metrics[name][0])


def failed_expectations(outcome, at_least: int) -> list[tuple[str, float, float]]:
    """(metric, ours, paper) of every failed ``expect:`` line; asserts there are ``at_least`` lines."""
    rows = check_expectations(outcome)
    assert len(rows) == len(outcome.scenario.config.expect) >= at_least
    return [(r.expectation.metric, r.ours, r.expectation.value) for r in rows if not r.passed]
