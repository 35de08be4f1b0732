"""The house rules of DESIGN.md on imports: arrows point one way, and scenario imports no experiment.

Every ``from ... import`` of a wheelsim module counts, at the top of a file or inside a function:
an import moved into a function body still is an arrow.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "wheelsim"


def package_edges() -> dict[str, set[str]]:
    """Top-level wheelsim package (or module) -> the ones it imports from."""
    edges: dict[str, set[str]] = {}
    for file in SRC.rglob("*.py"):
        rel = file.relative_to(SRC)
        me = rel.parts[0].removesuffix(".py")
        at_top = len(rel.parts) == 1
        for node in ast.walk(ast.parse(file.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            module = node.module or ""
            if node.level >= 2 or (node.level == 1 and at_top):
                target = module.split(".")[0]
            elif node.level == 0 and module.startswith("wheelsim."):
                target = module.split(".")[1]
            else:
                continue
            if target and target != me:
                edges.setdefault(me, set()).add(target)
    return edges


def test_no_two_packages_import_each_other():
    edges = package_edges()
    pairs = sorted(f"{a} <-> {b}" for a in edges for b in edges[a] if a < b and a in edges.get(b, ()))
    assert pairs == []


def test_scenario_imports_no_experiment():
    assert "experiments" not in package_edges().get("scenario", set())
