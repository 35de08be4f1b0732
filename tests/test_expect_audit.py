"""Issue 9, part 4: every ``expect:`` row of every shipped config says what it is compared WITH.

``Expectation.basis`` is one of paper, closed_form, second_method, invariant, consistency. This test is
strict: it checks every ``configs/*.yaml`` and fails for a config whose rows do not all declare a basis
(the owners of the seed 000, seed 004 and seed 001 trajectory-tracking configs set theirs). A row labelled
``consistency`` is a self-check, and the config must say so in words; the printed ``--check`` table marks it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from wheelsim.report import BASIS_LABELS, check_table
from wheelsim.scenario.runner import CheckRow
from wheelsim.scenario.schema import Expectation

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SHIPPED = sorted(CONFIGS.glob("*.yaml"))
BASES = {"paper", "closed_form", "second_method", "invariant", "consistency"}


def _rows(path: Path) -> list[dict]:
    data = yaml.safe_load(path.read_text()) or {}
    return list(data.get("expect") or [])


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_every_expect_row_declares_its_basis(path):
    missing = [f"expect[{i}] {row.get('metric')}" for i, row in enumerate(_rows(path)) if row.get("basis") not in BASES]
    assert not missing, f"{path.name}: rows without a basis ({', '.join(sorted(BASES))}): {'; '.join(missing)}"


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_a_consistency_row_is_called_one_in_the_config(path):
    rows = [r for r in _rows(path) if r.get("basis") == "consistency"]
    if rows:
        assert "consistency" in path.read_text().lower().replace("basis: consistency", ""), (
            f"{path.name}: {len(rows)} consistency row(s) but the config never says, in words, that they are self-checks")


def test_the_basis_set_is_the_schemas():
    assert set(Expectation.model_fields["basis"].annotation.__args__[0].__args__) == BASES  # Literal inside Optional
    assert set(BASIS_LABELS) == BASES | {None}


def test_the_check_table_shows_the_basis_and_marks_consistency_rows():
    rows = [CheckRow(Expectation(metric="a.b", value=1.0, tolerance=0.1, basis="closed_form"), 1.05, True),
            CheckRow(Expectation(metric="a.c", value=1.0, tolerance=0.1, basis="consistency"), 1.0, True),
            CheckRow(Expectation(metric="a.d", value=1.0, compare="at_most"), 2.0, False)]
    text = check_table(rows)
    lines = text.splitlines()
    assert "basis" in lines[0] and "paper / required" in lines[0]
    assert "closed form" in lines[2] and "consistency*" in lines[3] and "none given" in lines[4] and "FAIL" in lines[4]
    assert lines[-1].startswith("* consistency:")  # the mark is explained under the table
    assert "* consistency" not in check_table(rows[:1])  # and only when there is such a row
