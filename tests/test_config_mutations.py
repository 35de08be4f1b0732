"""No traceback on any input: every shipped config, mutated thousands of times, through the CLI.

Hypothesis mutates each config read at test time (whatever configs/ holds then): a value
replaced (by text, NaN, ±inf, huge or negative numbers, lists, mappings, null, ...), a key
deleted, renamed or added. ``wheelsim validate`` must exit 0 (valid) or 2 (a one-line error), and
no exception may escape the CLI (an escaped one is exit 3 with "internal error"). A few hundred
of the valid mutants with numbers nudged are then run on a short horizon (``wheelsim run``: exit
0, or 2 when the nudged system diverges). The counts are printed.
"""

from __future__ import annotations

import contextlib
import io
import math
import shutil
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wheelsim.cli import main
from wheelsim.scenario.yamlio import load_yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
TOTAL_MUTANTS = 10_000
PER_CONFIG = max(1, math.ceil(TOTAL_MUTANTS / max(1, len(CONFIGS))))
RUN_MUTANTS = 240  # valid mutants run through `wheelsim run`, over the configs fast enough to shorten

WEIRD = st.one_of(
    st.none(), st.booleans(), st.just(""), st.just("0.001"), st.just("1e6"), st.just("text"), st.just("\x00"),
    st.just(float("nan")), st.just(float("inf")), st.just(float("-inf")), st.just(1e308), st.just(-1e308),
    st.just(0), st.just(-1), st.just(2**70), st.just(-0.0), st.just([]), st.just({}), st.just([1, 2, 3]),
    st.just({"a": 1}), st.just([None]), st.just([[1.0]]), st.just({"type": "nope"}),
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), max_size=4),
)
NAMES = st.one_of(st.text(min_size=1, max_size=10), st.sampled_from(["type", "period", "dt", "duration", "runs", "seed"]))

COUNTS: Counter = Counter()


def _paths(node, prefix=()):
    """Every key path (str keys and list indices) of a loaded YAML document."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix + (key,)
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield prefix + (i,)
            yield from _paths(value, prefix + (i,))


def _get(node, path):
    for part in path:
        node = node[part]
    return node


def _copy(node):
    if isinstance(node, dict):
        return {k: _copy(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_copy(v) for v in node]
    return node


@st.composite
def mutants(draw, data):
    """A copy of ``data`` with one to three mutations."""
    doc = _copy(data)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        op = draw(st.sampled_from(["replace", "delete", "rename", "add"] if paths else ["add"]))
        if op == "add":
            mappings = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
            where = draw(st.sampled_from(mappings))
            _get(doc, where)[draw(NAMES)] = _copy(draw(WEIRD))
            continue
        path = draw(st.sampled_from(paths))
        parent, key = _get(doc, path[:-1]), path[-1]
        if op == "replace":
            parent[key] = _copy(draw(WEIRD))
        elif op == "delete":
            del parent[key]
        elif isinstance(parent, dict):  # rename
            new = draw(st.one_of(NAMES, st.just(f"{key}x"), st.just(str(key)[:-1] or "k")))
            parent[new] = parent.pop(key)
    return doc


def _cli(args) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, err.getvalue()


def _write(path: Path, doc) -> None:
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    path.write_text(yaml.dump(doc, Dumper=dumper, sort_keys=False, allow_unicode=True))


@pytest.fixture
def folder(tmp_path):
    """A copy of configs/ (files a config names, e.g. tuned gains, stay beside it)."""
    copy = tmp_path / "configs"
    shutil.copytree(ROOT / "configs", copy)
    return copy


@pytest.mark.parametrize("config", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_validate_never_escapes_on_mutants(config, folder):
    data, _ = load_yaml(config)
    file = folder / f"{config.stem}.mutant.yaml"

    @settings(max_examples=PER_CONFIG, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(mutants(data))
    def check(doc):
        _write(file, doc)
        code, err = _cli(["validate", str(file)])
        COUNTS["mutants"] += 1
        COUNTS[f"exit {code}"] += 1
        assert code in (0, 2), f"exit {code}: {err}\n{yaml.safe_dump(doc)[:2000]}"
        assert "Traceback" not in err
        if code == 2:
            assert err.startswith("error: ") and len(err.strip().splitlines()) <= 2, err

    check()
    assert COUNTS["mutants"] >= PER_CONFIG * (CONFIGS.index(config) + 1) * 0.99


def _shortened(data):
    """The config on a horizon of a few controller periods (where the keys say how long it runs)."""
    doc = _copy(data)
    sim = doc.setdefault("sim", {})
    dt = float(sim.get("dt", 0.001))
    sim["duration"] = round(200 * dt, 12)
    for case in (doc.get("cases") or {}).values():
        if isinstance(case, dict) and "duration" in case:
            case["duration"] = sim["duration"]
    if isinstance(doc.get("monte_carlo"), dict):
        doc["monte_carlo"]["runs"] = min(2, int(doc["monte_carlo"].get("runs", 1)))
    doc.pop("expect", None)
    return doc


@st.composite
def nudged(draw, data):
    """A copy with one to three numbers scaled by a factor in [0.5, 2] (mostly still valid)."""
    doc = _copy(data)
    numbers = [p for p in _paths(doc) if isinstance(_get(doc, p), float) and p[0] not in ("sim", "seed", "monte_carlo")]
    for path in draw(st.lists(st.sampled_from(numbers), min_size=1, max_size=3)) if numbers else []:
        parent = _get(doc, path[:-1])
        parent[path[-1]] = parent[path[-1]] * draw(st.floats(0.5, 2.0))
    return doc


@pytest.mark.slow
def test_valid_mutants_run_on_a_short_horizon(folder, tmp_path, capsys):
    fast = []
    for config in CONFIGS:
        data, _ = load_yaml(config)
        short = _shortened(data)
        file = folder / f"{config.stem}.mutant.yaml"
        _write(file, short)
        start = time.perf_counter()
        code, _ = _cli(["run", str(file), "--no-plots", "--quiet", "--out", str(tmp_path / f"trial-{config.stem}")])
        wall = time.perf_counter() - start
        # the first run of a loop loads (or compiles) its numba code: time a second one
        start = time.perf_counter()
        code2, _ = _cli(["run", str(file), "--no-plots", "--quiet", "--out", str(tmp_path / f"trial2-{config.stem}")])
        wall = time.perf_counter() - start
        if code == code2 == 0 and wall < 0.5:
            fast.append((config, short))
    assert fast, "no shipped config runs in under 0.5 s on a short horizon"
    per = math.ceil(RUN_MUTANTS / len(fast))
    ran = Counter()
    for config, short in fast:
        file = folder / f"{config.stem}.mutant.yaml"

        @settings(max_examples=per, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(nudged(short))
        def check(doc):
            _write(file, doc)
            code, err = _cli(["validate", str(file)])
            assert code in (0, 2), err
            if code != 0:
                return
            ran["run"] += 1
            out = tmp_path / f"run-{ran['run']}"
            code, err = _cli(["run", str(file), "--no-plots", "--quiet", "--out", str(out)])
            ran[f"run exit {code}"] += 1
            assert code in (0, 2), f"exit {code}: {err}"
            assert "Traceback" not in err
            assert (out / "metrics.json").is_file() if code == 0 else not out.exists()

        check()
    with capsys.disabled():
        print(f"\nvalid mutants run: {ran['run']} over {len(fast)} configs ({dict(ran)})")
    assert ran["run"] >= 200


def test_print_mutant_counts(capsys):
    """Runs after the per-config tests (file order): the counts of the property test."""
    if not COUNTS["mutants"]:
        pytest.skip("the mutation tests did not run in this session")
    with capsys.disabled():
        print(f"\nconfig mutants validated: {COUNTS['mutants']} over {len(CONFIGS)} configs; "
          f"{COUNTS['exit 0']} valid, {COUNTS['exit 2']} refused in one line, escaped exceptions: "
          f"{COUNTS['mutants'] - COUNTS['exit 0'] - COUNTS['exit 2']}")
    assert COUNTS["mutants"] >= TOTAL_MUTANTS
    assert COUNTS["exit 0"] + COUNTS["exit 2"] == COUNTS["mutants"]
