"""``loop: closed_loop``: any loop written in YAML alone, a plant and an ordered list of blocks.

```yaml
loop: closed_loop
plant: {type: omni3, preset: reference}
blocks:
  - {type: hall_encoder, period: 0.01, gear_ratio: 19, angle_states: [6, 7, 8], output: wheel_speed}
  - {type: setpoint, period: 0.01, values: [[0, 0, 0], [5, -5, 0]], times: [0, 1], output: wheel_speed_reference}
  - {type: pi, period: 0.01, kp: 0.5, ti: 0.2, limit: 12, channels: [w1, w2, w3], measurement: wheel_speed}
metrics:
  - {name: speed_rmse, kind: rmse, signal: "wheel_speed", reference: "wheel_speed_reference", start: 1.5}
```

Blocks come from the ``block`` registry (:mod:`wheelsim.scenario.blocks`), the plant from the
``plant`` registry; each block's keys are its own schema's. The blocks run in the order listed,
every one at its own period: a block reading a signal that a LATER block writes sees that signal's
held value from the previous sample, so the order itself says where the loop's delay is and no
algebraic loop can form. Validation (``wheelsim validate``) builds the blocks and checks the
wiring before anything runs: a signal nobody writes, a signal written twice, an input of the
wrong shape (or a block reading more plant states than there are), the plant's input missing or
of the wrong size, two blocks with one name, a period that is not a whole number of
plant steps; each error names the key.

The loop fuses into one compiled function when every block has a kernel (all of the registered
ones do). ``metrics`` compute per-run numbers from the recorded signals; ``expect`` may check them.

An experiment builds its loop the same way from a dict (:func:`compose`, giving a
:class:`Composition`): the seed 000 and seed 001 scenarios turn each case into such a document,
run it, and write it to the run folder as a ``loop: closed_loop`` file that reruns the case.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field

from .. import plotting
from ..errors import ConfigError
from ..sim import Result, Simulator
from ..sim.engine import input_shape_problem
from .blocks import signal_fields
from .component_spec import ComponentSpec
from .registry import registry
from .schema import CommonConfig, Strict, step_problems, validate_section

__all__ = ["MetricSection", "ClosedLoopConfig", "ClosedLoop", "Composition", "compose", "signal_slice"]

_SLICE = re.compile(r"^(?P<name>[A-Za-z_][\w.]*)(\[(?P<a>-?\d+)?(?P<colon>:)?(?P<b>-?\d+)?\])?$")


class MetricSection(Strict):
    """One per-run metric of the recorded signals, on the samples at t >= ``start``.

    ``signal`` and ``reference`` are signal names with an optional component index or slice
    (``state[0:2]``, ``voltage[1]``); the error is signal - reference (reference default 0).
    kinds: ``rmse`` sqrt(mean over samples of sum over components of err^2), ``max_abs``
    max |err|, ``mean_abs`` mean |err|, ``final_abs`` |err| summed over components at the last sample.
    """

    name: str = Field(..., pattern=r"^[A-Za-z_][\w]*$")
    kind: Literal["rmse", "max_abs", "mean_abs", "final_abs"]
    signal: str
    reference: str | None = None
    start: float = Field(0.0, ge=0, description="ignore samples before this time [s]")
    unit: str = ""


class ClosedLoopConfig(CommonConfig):
    """Schema of a ``loop: closed_loop`` scenario."""

    plant: ComponentSpec
    blocks: list[ComponentSpec] = Field(..., min_length=1)
    record: list[str] | None = Field(None, description="bus signals kept in the results (default all)")
    path: Literal["auto", "fused", "python"] = Field("auto", description="how to run the loop (auto: fused when it can)")
    metrics: list[MetricSection] = Field(default_factory=list)


def signal_slice(text: str) -> tuple[str, slice]:
    """``"name[a:b]"`` -> ("name", slice(a, b)); ``"name[i]"`` -> ("name", slice(i, i + 1)); ``"name"`` -> all."""
    m = _SLICE.match(text.strip())
    if m is None:
        raise ValueError(f"{text!r} is not a signal name with an optional [index] or [start:stop]")
    a = int(m["a"]) if m["a"] is not None else None
    b = int(m["b"]) if m["b"] is not None else None
    if m["colon"] is None:
        if a is None:
            return m["name"], slice(None)
        return m["name"], slice(a, a + 1 if a != -1 else None)
    return m["name"], slice(a, b)


class ClosedLoop:
    """How a ``closed_loop`` scenario is checked, run and measured."""

    perturbable = ("plant",)

    def __init__(self) -> None:
        self.metric_units: dict[str, str] = {}

    def component_specs(self, cfg: ClosedLoopConfig) -> dict[tuple, tuple[str, ComponentSpec]]:
        specs = {("plant",): ("plant", cfg.plant)}
        for i, spec in enumerate(cfg.blocks):
            specs[("blocks", i)] = ("block", spec)
        return specs

    # ------------------------------------------------------------------ building and checking
    def build(self, cfg: ClosedLoopConfig, comps: dict[tuple, Any], plant_cfg: Any | None = None):
        """(plant, blocks) from the validated components; ``plant_cfg`` may be a perturbed one."""
        plant = registry("plant").get(cfg.plant.type).build(plant_cfg if plant_cfg is not None else comps[("plant",)])
        blocks = [registry("block").get(spec.type).build(comps[("blocks", i)]) for i, spec in enumerate(cfg.blocks)]
        return plant, blocks

    def simulator(self, cfg: ClosedLoopConfig, plant, blocks) -> Simulator:
        s = cfg.sim
        return Simulator(plant, blocks, dt=s.dt, duration=s.duration, integrator=s.integrator,
                         record_period=s.record_period, divergence_bound=s.divergence_bound, path=cfg.path,
                         record=cfg.record)

    def check(self, cfg: ClosedLoopConfig, comps: dict[tuple, Any]) -> list[tuple[tuple, str]]:
        """Timing, names and wiring, each problem with the key it is about."""
        return self.checked_build(cfg, comps)[0]

    def checked_build(self, cfg: ClosedLoopConfig, comps: dict[tuple, Any]) -> tuple[list[tuple[tuple, str]], Any, list]:
        """(problems, plant, blocks): :meth:`check`'s problems and what it built to find them (None, [] if it could not)."""
        self.metric_units = {m.name: m.unit for m in cfg.metrics}
        periods = [(("blocks", i, "period"), comps[("blocks", i)].period) for i in range(len(cfg.blocks))]
        latencies = [(("blocks", i, "latency"), getattr(comps[("blocks", i)], "latency", 0.0)) for i in range(len(cfg.blocks))]
        problems = step_problems(cfg.sim.dt, durations=[(("sim", "duration"), cfg.sim.duration)], periods=periods)
        problems += step_problems(cfg.sim.dt, periods=[x for x in latencies if x[1]])
        problems += self._metric_window_problems(cfg)
        if problems:
            return problems, None, []
        try:
            plant, blocks = self.build(cfg, comps)
        except ValueError as exc:  # a block's own validation (shapes of gains, labels, ...)
            return [(("blocks",), str(exc))], None, []
        return self._wiring_problems(cfg, comps, plant, blocks), plant, blocks

    @staticmethod
    def _metric_window_problems(cfg: ClosedLoopConfig) -> list[tuple[tuple, str]]:
        """A metric whose ``start`` is after the last recorded sample would average nothing."""
        steps = round(cfg.sim.duration / cfg.sim.dt)
        every = round((cfg.sim.record_period or cfg.sim.dt) / cfg.sim.dt)
        last = (steps // every) * every * cfg.sim.dt
        return [(("metrics", i, "start"), f"starts at {m.start:g} s, after the last recorded sample ({last:g} s); "
                 "shorten it or lengthen sim.duration")
                for i, m in enumerate(cfg.metrics) if m.start > last + 1e-12]

    def _wiring_problems(self, cfg, comps, plant, blocks) -> list[tuple[tuple, str]]:
        names: dict[str, int] = {}
        for i, block in enumerate(blocks):
            if block.name in names:
                return [(("blocks", i, "name"), f"block name {block.name!r} is taken by blocks[{names[block.name]}]; "
                         "names must be unique (each names a random stream)")]
            names[block.name] = i
        writer: dict[str, int] = {}
        for i, block in enumerate(blocks):
            for signal in block.outputs:
                if signal == "state":
                    return [(self._signal_key(cfg, comps, i, signal, "output"), "'state' is the plant state; no block may write it")]
                if signal in writer:
                    return [(self._signal_key(cfg, comps, i, signal, "output"),
                             f"signal {signal!r} is already written by blocks[{writer[signal]}] ({blocks[writer[signal]].name})")]
                writer[signal] = i
        for i, block in enumerate(blocks):
            for signal in block.inputs:
                if signal != "state" and signal not in writer:
                    known = ", ".join(sorted(writer)) or "none"
                    return [(self._signal_key(cfg, comps, i, signal, "input"),
                             f"block {block.name!r} reads {signal!r}, which no block writes; signals: {known}")]
        specs = {name: spec for block in blocks for name, spec in block.outputs.items()}
        for i, block in enumerate(blocks):
            for signal, shape in getattr(block, "input_shapes", {}).items():
                problem = input_shape_problem(signal, tuple(shape), specs, len(plant.state_names))
                if problem:
                    key = ("blocks", i) if signal == "state" else self._signal_key(cfg, comps, i, signal, "input")
                    return [(key, f"block {block.name!r} {problem}")]
        if plant.input_signal not in writer:
            return [(("plant",), f"the plant reads {plant.input_signal!r} ({plant.input_size} values), which no block writes")]
        spec = blocks[writer[plant.input_signal]].outputs[plant.input_signal]
        if spec.shape != (plant.input_size,):
            i = writer[plant.input_signal]
            return [(self._signal_key(cfg, comps, i, plant.input_signal, "output"),
                     f"the plant needs {plant.input_signal!r} of shape ({plant.input_size},), blocks[{i}] writes {spec.shape}")]
        for j, metric in enumerate(cfg.metrics):
            for key in ("signal", "reference"):
                text = getattr(metric, key)
                if text is None:
                    continue
                try:
                    name, _ = signal_slice(text)
                except ValueError as exc:
                    return [(("metrics", j, key), str(exc))]
                if name != "state" and name not in writer:
                    return [(("metrics", j, key), f"no signal {name!r}; signals: state, {', '.join(sorted(writer))}")]
        return []

    @staticmethod
    def _signal_key(cfg, comps, i: int, signal: str, role: str) -> tuple:
        """The key of blocks[i] whose value names ``signal`` (or blocks[i] when none does)."""
        block_cfg = comps[("blocks", i)]
        for field, kind in signal_fields(type(block_cfg)).items():
            value = getattr(block_cfg, field)
            if value is None or not kind.startswith(role):
                continue
            # an output key also names the signals derived from it (<output>_counts, <prefix>_error, ...)
            if value == signal or (role == "output" and signal.startswith(f"{value}_")):
                return ("blocks", i, field)
        return ("blocks", i)

    # ------------------------------------------------------------------ running
    def run(self, scenario, comps: dict[tuple, Any], run_indices: list[int], seed: int):
        cfg: ClosedLoopConfig = scenario.config
        plant, blocks = self.build(cfg, scenario.components, plant_cfg=comps[("plant",)])
        result = self.simulator(cfg, plant, blocks).run(batch=len(run_indices), seed=seed, run_indices=run_indices)
        return {"loop": result}, self.metrics(cfg, result)

    def run_population(self, scenarios: Sequence[Any], run_indices: list[int], seed: int) -> list[tuple[dict, dict, np.ndarray]]:
        """Several scenarios of this loop (a tuner's candidates) as ONE fused batch (:mod:`wheelsim.sim.stacking`).

        Each scenario runs ``run_indices`` (common random numbers: the same robots and noise for
        all); returns per scenario ({"loop": Result}, metrics, (R,) diverged), bitwise what
        :meth:`run` gives for it alone. StackingError when their loops differ in structure.
        """
        from ..sim.stacking import run_stacked
        from .runner import perturbed_components

        sims = []
        for sc in scenarios:
            plant, blocks = self.build(sc.config, sc.components, plant_cfg=perturbed_components(sc, run_indices)[("plant",)])
            sims.append(self.simulator(sc.config, plant, blocks))
        stacked = run_stacked(sims, [run_indices] * len(sims), seed)
        return [({"loop": res}, self.metrics(sc.config, res), div)
                for sc, res, div in zip(scenarios, stacked.results, stacked.diverged)]

    @staticmethod
    def metrics(cfg: ClosedLoopConfig, result: Result) -> dict[str, np.ndarray]:
        """The ``metrics:`` of the config, per run (MetricSection's definitions)."""
        out = {}
        for m in cfg.metrics:
            keep = result.time >= m.start - 1e-12
            name, sl = signal_slice(m.signal)
            err = result[name][:, keep][..., sl]
            if m.reference is not None:
                rname, rsl = signal_slice(m.reference)
                err = err - result[rname][:, keep][..., rsl]
            err = err.reshape(err.shape[0], err.shape[1], -1)
            if m.kind == "rmse":
                out[m.name] = np.sqrt(np.mean(np.sum(err**2, axis=-1), axis=-1))
            elif m.kind == "max_abs":
                out[m.name] = np.max(np.abs(err), axis=(1, 2))
            elif m.kind == "mean_abs":
                out[m.name] = np.mean(np.abs(err), axis=(1, 2))
            else:
                out[m.name] = np.sum(np.abs(err[:, -1]), axis=-1)
        return out

    def tables(self, outcome) -> list[str]:
        return []

    def figures(self, outcome, folder: Path) -> list[Path]:
        """One panel per recorded bus signal of run 0, and the plant state."""
        result = outcome.results["loop"]
        t = result.time
        panels = []
        for name, values in result.signals.items():
            v = values[0].reshape(len(t), -1)
            labels = result.labels.get(name) or tuple(str(i) for i in range(v.shape[1]))
            panels.append((name, result.units.get(name, ""), [(str(lab), v[:, i], "-") for i, lab in enumerate(labels)]))
        fig = plotting.series_figure(t, panels, f"{outcome.scenario.name}: run 0")
        return [plotting.save(fig, folder / "signals.png")]


@dataclass(frozen=True)
class Composition:
    """A validated ``closed_loop`` document: its config and every component's validated section.

    What an experiment builds its loop from (:func:`compose`): the same schema, registries and
    wiring checks as a ``loop: closed_loop`` file, so the loop it runs can be written out as one
    (:meth:`yaml`) and run on its own by ``wheelsim run``.
    """

    config: ClosedLoopConfig
    components: dict[tuple, Any]
    document: dict[str, Any]
    #: the plant and blocks validation built and checked (the simulator runs these blocks)
    checked: tuple[Any, tuple] = ()

    def build(self, plant: Any | None = None):
        """Fresh (plant, blocks); ``plant`` replaces the plant section (e.g. a perturbed robot, which has ``params()``)."""
        return ClosedLoop().build(self.config, self.components, plant_cfg=plant)

    def simulator(self, plant: Any | None = None) -> Simulator:
        """The :class:`~wheelsim.sim.Simulator` of the loop (``sim:``, ``path:``, ``record:`` of the document).

        It runs the blocks validation checked (a run resets them, so simulators made one after the
        other may share them); ``plant`` replaces the plant section as in :meth:`build`.
        """
        loop = ClosedLoop()
        checked_plant, blocks = self.checked
        if plant is not None:
            checked_plant = registry("plant").get(self.config.plant.type).build(plant)
        return loop.simulator(self.config, checked_plant, list(blocks))

    def run(self, run_indices: Sequence[int], seed: int, plant: Any | None = None) -> Result:
        """Simulate the runs ``run_indices`` as one batch with the scenario seed ``seed``."""
        runs = [int(r) for r in run_indices]
        return self.simulator(plant).run(batch=len(runs), seed=seed, run_indices=runs)

    def yaml(self, comment: str = "", seed: int | None = None) -> str:
        """The document as ``loop: closed_loop`` YAML (tuples as lists, infinities as ``.inf``).

        ``comment`` goes first, as ``#`` lines; ``seed`` replaces the document's scenario seed.
        """
        doc = dict(self.document)
        if seed is not None:  # after the name, where a scenario file has it
            doc = {k: v for k, v in doc.items() if k != "seed"}
            keys = list(doc)
            at = keys.index("name") + 1 if "name" in keys else 0
            doc = {**{k: doc[k] for k in keys[:at]}, "seed": int(seed), **{k: doc[k] for k in keys[at:]}}
        head = "".join(f"# {line}\n" for line in textwrap.wrap(comment, 100))
        return head + yaml.dump(_plain(doc), Dumper=_FlowListDumper, sort_keys=False, width=120)

    def write(self, path: str | Path, comment: str = "", seed: int | None = None) -> Path:
        """Write :meth:`yaml` to ``path``; return it."""
        path = Path(path)
        path.write_text(self.yaml(comment, seed))
        return path


class _FlowListDumper(yaml.SafeDumper):
    """Lists of numbers on one line (``gains: [1.0, 1.0]``; a matrix one row a line)."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flat = bool(data) and not any(isinstance(v, (dict, list)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)


_FlowListDumper.add_representer(list, _represent_list)


def _plain(value: Any) -> Any:
    """``value`` with tuples and numpy scalars/arrays turned into YAML-safe lists and floats."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def compose(document: Mapping[str, Any], file: str | None = None) -> Composition:
    """Validate a ``closed_loop`` document held in a dict: plant and blocks by registered type, then the wiring.

    The document has the keys of a ``loop: closed_loop`` file (``loop`` may be left out; ``name``
    is required). Each section is validated by its registered schema and the loop by
    :meth:`ClosedLoop.check`, exactly as ``wheelsim validate`` does for a file.

    Raises
    ------
    ConfigError
        Naming ``file`` and the key of the document at fault.
    """
    doc = {"loop": "closed_loop", **dict(document)}
    if doc["loop"] != "closed_loop":
        raise ConfigError(f"a composition is a closed_loop document, not loop {doc['loop']!r}", file=file, key_path=("loop",))
    cfg = validate_section(ClosedLoopConfig, doc, file=file)
    loop = ClosedLoop()
    comps: dict[tuple, Any] = {}
    for path, (kind, spec) in loop.component_specs(cfg).items():
        entry = registry(kind).get(spec.type, file=file, key_path=path + ("type",))
        comps[path] = validate_section(entry.params, spec.model_extra or {}, path=path, file=file)
    problems, plant, blocks = loop.checked_build(cfg, comps)
    for path, message in problems:
        raise ConfigError(message, file=file, key_path=path)
    return Composition(cfg, comps, doc, (plant, tuple(blocks)))


@registry("loop").register("closed_loop", ClosedLoopConfig)
def closed_loop() -> ClosedLoop:
    """Any plant and blocks, wired by signal name in YAML (scenario/closed_loop.py)."""
    return ClosedLoop()
