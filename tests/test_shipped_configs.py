"""Every shipped config runs from the command line with --check, passes, and writes its figures."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wheelsim.cli import main

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("config", CONFIGS, ids=[c.stem for c in CONFIGS])
def test_shipped_config_runs_checks_and_draws(tmp_path, config, capsys):
    out = tmp_path / "run"
    code = main(["run", str(config), "--check", "--out", str(out)])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["metrics"], "a run must report metrics"
    assert all(c["passed"] for c in doc.get("checks", []))
    pngs = list((out / "figures").glob("*.png"))
    assert len(pngs) >= 1 and all(p.stat().st_size > 5000 for p in pngs)
    assert (out / "report.md").read_text().startswith("# ")
