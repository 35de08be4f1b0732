"""README: every file it points at is in the repository (no ../shared paths), and it cites the four papers."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_no_dangling_paths():
    assert "../shared" not in README
    paths = [p for pair in re.findall(r"`((?:docs|examples|configs|benchmarks|src|tests)/[^`\s]+)`|\]\(([^)#\s]+)\)", README)
             for p in pair if p and not p.startswith(("http://", "https://"))]
    missing = [p for p in paths if not any(c in p for c in "*<{") and not (ROOT / p).exists()]
    assert paths and missing == []


def test_cites_the_four_papers():
    for title in ("Robust Optimization of Routing Robot for Prediction, Estimation and Target Trajectory based on Bat Algorithm",
                  "Development of Robotic System in Open-Source Platform for Mobile Robot",
                  "Design of High Precision Interval Observer for Robot System",
                  "ER-Force Team Description Paper for RoboCup 2012"):
        assert title in README
