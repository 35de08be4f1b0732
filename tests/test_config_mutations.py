"""No traceback on any input: every shipped config, mutated thousands of times, through the CLI.

Hypothesis drives the mutation of each config read at test time (whatever configs/ holds then): a value
replaced (by text, NaN, ±inf, huge or negative numbers, lists, mappings, null, ...), a key
deleted, renamed or added. ``wheelsim validate`` must exit 0 (valid) or 2 (a one-line error), and
no exception may escape the CLI (an escaped one is exit 3 with "internal error"). A few hundred
of the valid mutants with numbers nudged are then run on a short horizon (``wheelsim run``: exit
0, or 2 when the nudged system diverges). The counts are printed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import shutil
import time
import warnings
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
RUN_MUTANTS = 300  # valid mutants run through `wheelsim run`, over the configs fast enough to shorten
FAST_RUN = 0.25  # seconds a shortened config may take to be among them

#: values a mutation puts in place of a key's value, or under a new key
WEIRD = [None, True, False, "", "0.001", "1e6", "text", "\x00", "a\nb", float("nan"), float("inf"), float("-inf"),
         1e308, -1e308, 0, -1, 1, 2**70, -0.0, 0.5, 1e-300, [], {}, [1, 2, 3], {"a": 1}, [None], [[1.0]],
         {"type": "nope"}, [0.0, 0.0, 0.0], "line", "pi", [1.0, "x"]]
NAMES = ["type", "period", "dt", "duration", "runs", "seed", "name", "x", "", "1", "sim", "cases", "\r"]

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


def _weird(rng):
    pick = rng.randrange(len(WEIRD) + 3)
    if pick < len(WEIRD):
        return _copy(WEIRD[pick])
    return [rng.uniform(-1e3, 1e3), rng.randint(-10**6, 10**6), "".join(rng.choice("ab.-_ 9") for _ in range(5))][pick - len(WEIRD)]


def mutate(data, rng) -> dict:
    """A copy of ``data`` with one to three mutations drawn by ``rng``: replace, delete, rename, add."""
    doc = _copy(data)
    for _ in range(rng.randint(1, 3)):
        paths = list(_paths(doc))
        op = rng.choice(["replace", "delete", "rename", "add"]) if paths else "add"
        if op == "add":
            mappings = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
            _get(doc, rng.choice(mappings))[rng.choice(NAMES + [f"k{rng.randrange(99)}"])] = _weird(rng)
            continue
        path = rng.choice(paths)
        parent, key = _get(doc, path[:-1]), path[-1]
        if op == "replace":
            parent[key] = _weird(rng)
        elif op == "delete":
            del parent[key]
        elif isinstance(parent, dict):  # rename: a near miss or another key's name
            new = rng.choice([f"{key}x", str(key)[:-1] or "k", rng.choice(NAMES)])
            parent[new] = parent.pop(key)
    return doc


def _cli(args) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy's RuntimeWarnings on absurd values are not errors of the CLI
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
    """Every mutant through the CLI's error handling; one in ten as a YAML file through ``wheelsim validate``."""
    from wheelsim.cli import guarded, validated_line
    from wheelsim.scenario import scenario_from_dict

    data, _ = load_yaml(config)
    file = folder / f"{config.stem}.mutant.yaml"
    args = argparse.Namespace(command="validate", debug=False)

    @settings(max_examples=PER_CONFIG, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(st.randoms(use_true_random=False), st.integers(0, 9))
    def check(rng, via_file):
        doc = mutate(data, rng)
        if via_file == 0:  # the whole command: YAML text, file, argument parsing
            _write(file, doc)
            code, err = _cli(["validate", str(file)])
        else:  # the same validation and error handling, without the file
            out, errs = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(errs), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                code = guarded(lambda: print(validated_line(scenario_from_dict(doc, file=str(file)))) or 0, args)
            err = errs.getvalue()
        COUNTS["mutants"] += 1
        COUNTS[f"exit {code}"] += 1
        assert code in (0, 2), f"exit {code}: {err}\n{yaml.safe_dump(doc)[:2000]}"
        assert "Traceback" not in err
        if code == 2:
            assert err.startswith("error: ") and len(err.strip().splitlines()) <= 2, err

    check()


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


def nudged(data, rng) -> dict:
    """A copy with one to three numbers scaled by a factor in [0.5, 2] (mostly still valid)."""
    doc = _copy(data)
    numbers = [p for p in _paths(doc) if isinstance(_get(doc, p), float) and p[0] not in ("sim", "seed", "monte_carlo")]
    for path in rng.sample(numbers, min(len(numbers), rng.randint(1, 3))):
        parent = _get(doc, path[:-1])
        parent[path[-1]] = parent[path[-1]] * rng.uniform(0.5, 2.0)
    return doc


@pytest.mark.slow
def test_valid_mutants_run_on_a_short_horizon(folder, tmp_path, capsys):
    timed = []
    for config in CONFIGS:
        data, _ = load_yaml(config)
        short = _shortened(data)
        file = folder / f"{config.stem}.mutant.yaml"
        _write(file, short)
        start = time.perf_counter()
        code, _ = _cli(["run", str(file), "--no-plots", "--quiet", "--out", str(tmp_path / f"trial-{config.stem}")])
        if code != 0 or time.perf_counter() - start > 15.0:  # long even on a short horizon (or compiling cold)
            continue
        # the first run of a loop loads (or compiles) its numba code: time a second one
        start = time.perf_counter()
        code, _ = _cli(["run", str(file), "--no-plots", "--quiet", "--out", str(tmp_path / f"trial2-{config.stem}")])
        if code == 0:
            timed.append((time.perf_counter() - start, config.name, config, short))
    timed.sort()
    # the configs fast on a short horizon; on a loaded machine at least the two fastest
    fast = [(config, short) for wall, _, config, short in timed if wall < FAST_RUN] or \
        [(config, short) for _, _, config, short in timed[:2]]
    assert fast, f"no shipped config runs in under {FAST_RUN} s on a short horizon"
    per = math.ceil(RUN_MUTANTS / len(fast))
    ran = Counter()
    for config, short in fast:
        file = folder / f"{config.stem}.mutant.yaml"

        @settings(max_examples=per, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(st.randoms(use_true_random=False))
        def check(rng):
            doc = nudged(short, rng)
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
