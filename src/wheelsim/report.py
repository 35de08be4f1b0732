"""Plain-text tables: metrics of a run, and paper vs ours for ``--check``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["table", "metric_unit", "metrics_table", "check_table", "BASIS_LABELS"]


def metric_unit(name: str, units: Mapping[str, str]) -> str:
    """Unit of a metric: its full name first, then the name without its case prefix."""
    if name in units:
        return units[name]
    return units.get(name.split(".", 1)[-1], "")


def _fmt(value: float) -> str:
    if value is None or not np.isfinite(value):
        return str(value)
    return f"{value:.6g}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A fixed-width text table with a rule under the header (also valid Markdown)."""
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h)) for i, h in enumerate(header)]

    def line(cells):
        return "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"

    rule = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), rule] + [line(r) for r in rows])


def metrics_table(metrics: Mapping[str, np.ndarray], units: Mapping[str, str]) -> str:
    """One row per metric: the value for a single run, mean/std/min/max over a batch."""
    batch = len(next(iter(metrics.values()))) if metrics else 0
    rows = []
    for name, values in metrics.items():
        unit = metric_unit(name, units)
        values = np.asarray(values, dtype=float)
        if batch == 1:
            rows.append([name, _fmt(values[0]), unit])
        else:
            rows.append([name, _fmt(values.mean()), _fmt(values.std()), _fmt(values.min()), _fmt(values.max()), unit])
    header = ["metric", "value", "unit"] if batch == 1 else ["metric", "mean", "std", "min", "max", "unit"]
    return table(header, rows)


BASIS_LABELS = {
    "paper": "paper",
    "closed_form": "closed form",
    "second_method": "second method",
    "invariant": "invariant",
    "consistency": "consistency*",
    None: "none given",
}
"""How the ``basis`` column names what each row compares the model's output WITH (issue 9)."""

CONSISTENCY_NOTE = ("* consistency: the implementation checked against itself (or against numbers derived from the "
                    "same data), not against an independent paper number, closed form, second method or invariant")


def check_table(rows) -> str:
    """paper | ours | error | verdict | basis | source for each evaluated expectation.

    The ``basis`` column says what the model's number is compared with (``Expectation.basis``: a
    paper's number, a closed form, a second method, an invariant); consistency rows are marked
    ``consistency*`` and the table ends with a line saying what that means, so a self-check is never
    read as a reproduction.
    """
    out = []
    consistency = False
    for r in rows:
        e = r.expectation
        if e.compare == "within":
            tol = max(e.tolerance or 0.0, (e.rel_tolerance or 0.0) * abs(e.value))
            want = f"{_fmt(e.value)} ± {_fmt(tol)}"
        else:
            want = ("≤ " if e.compare == "at_most" else "≥ ") + _fmt(e.value)
        rel = f" ({100 * r.error / e.value:+.2f} %)" if e.value else ""
        name = e.metric if e.statistic == "mean" else f"{e.metric} ({e.statistic})"
        basis = getattr(e, "basis", None)
        consistency = consistency or basis == "consistency"
        out.append([name, want, _fmt(r.ours), _fmt(r.error) + rel, "ok" if r.passed else "FAIL",
                    BASIS_LABELS.get(basis, str(basis)), e.source])
    text = table(["metric", "paper / required", "ours", "error", "check", "basis", "source"], out)
    return text + "\n" + CONSISTENCY_NOTE if consistency else text
