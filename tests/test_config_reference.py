"""docs/config_reference.md is the schema rendered (`wheelsim explain --all`), and explain finds keys."""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelsim.cli import main
from wheelsim.scenario.reference import explain, reference_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_config_reference_is_not_stale():
    text = (ROOT / "docs" / "config_reference.md").read_text()
    assert text == reference_markdown(), (
        "docs/config_reference.md is stale: regenerate it with `wheelsim explain --all > docs/config_reference.md`")


def test_reference_rows_come_from_the_schema():
    from wheelsim.scenario.schema import SimSettings

    text = explain("sim.dt")
    field = SimSettings.model_fields["dt"]
    assert f"default: {field.default}" in text and "unit: s" in text and "> 0" in text
    assert field.description in text


def test_explain_names_each_component_type_having_the_key(capsys):
    assert main(["explain", "robot.mass"]) == 0
    out = capsys.readouterr().out
    assert "differential_drive" in out and "kg" in out


def test_explain_unknown_key_exits_2_with_a_hint(capsys):
    assert main(["explain", "sim.dtt"]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'sim.dt'" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("kind", ["loop:", "block (controllers):", "block (observers and estimators):", "tuner"])
def test_list_shows_every_kind(capsys, kind):
    assert main(["list"]) == 0
    assert kind in capsys.readouterr().out
