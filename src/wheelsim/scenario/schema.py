"""The YAML schema: pydantic models of the sections every scenario shares.

Loop-specific sections (robot, sensors, controllers, cases) are declared by the loop's own model
in :mod:`wheelsim.scenario.components`; this module holds what is common and the one function that
turns pydantic's errors into :class:`~wheelsim.errors.ConfigError` with file, key path and line.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

from ..errors import ConfigError
from ..sim import steps_of
from .registry import did_you_mean
from .yamlio import EXPONENT_FLOAT, LineMap

__all__ = [
    "Strict",
    "SimSettings",
    "Perturbation",
    "MonteCarlo",
    "Expectation",
    "OutputSettings",
    "CommonConfig",
    "step_problems",
    "expectation_problems",
    "validate_section",
]


_NUMBERS = (int, float)
_SEQUENCES = (list, tuple, set, frozenset, typing.Sequence)


def _options(annotation: Any) -> tuple:
    """The members of a union annotation (``X | None``, ``Optional[X]``, ``Annotated[X, ...]``), else itself."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _options(typing.get_args(annotation)[0])
    if origin is typing.Union or origin is types.UnionType:
        return tuple(m for a in typing.get_args(annotation) for m in _options(a))
    return (annotation,)


def _takes_text(option: Any) -> bool:
    """Whether a (non-union) annotation may legitimately be given as a YAML string."""
    if option in _NUMBERS or option is bool or option is type(None):
        return False
    origin = typing.get_origin(option)
    if origin is Literal:
        return any(isinstance(v, str) for v in typing.get_args(option))
    if origin is not None and (origin in (dict, list, tuple, set, frozenset) or origin in _SEQUENCES):
        return False
    if isinstance(option, type) and issubclass(option, (BaseModel, dict, list, tuple)):
        return False
    return True  # str, Any, Path, enums, ...


def _number_problem(annotation: Any, value: Any, allow_inf: bool) -> str | None:
    """Why ``value`` must not reach a field typed ``annotation``, or None.

    Two rules the schema states for every number (DESIGN.md principle 7): text is never turned
    into a number (``dt: "0.001"`` is refused, not read as 0.001), and a number is finite (NaN
    never, ±inf only where the field's own default is infinite, i.e. infinity has a meaning there,
    e.g. "no saturation"). Containers are checked item by item; nested models check themselves.
    The one text taken as a number is the exponent form without a dot or sign (``1e6``,
    ``1.0e3``): YAML 1.2 reads it as a number, and only PyYAML's YAML 1.1 ``safe_load`` (which a
    caller of :func:`~wheelsim.scenario.scenario_from_dict` may have used) leaves it as text.
    """
    options = _options(annotation)
    if isinstance(value, str):
        if any(_takes_text(o) for o in options) or not any(
                o in _NUMBERS or typing.get_origin(o) is not None for o in options):
            return None
        if EXPONENT_FLOAT.match(value):  # what YAML 1.2 reads as a number and PyYAML's safe_load as text
            return None
        hint = ""
        try:
            float(value)
            hint = " (write it without quotes)"
        except ValueError:
            pass
        return f"expected a number, got the text {value!r}{hint}"
    if isinstance(value, float) and not math.isfinite(value):
        if float in options or any(o is Any for o in options):
            if math.isnan(value):
                return "expected a finite number, got .nan"
            if not allow_inf:
                return f"expected a finite number, got {'-' if value < 0 else ''}.inf"
        return None
    if isinstance(value, (list, tuple)):
        for option in options:
            origin = typing.get_origin(option)
            if origin in (list, tuple, set, frozenset) or origin in _SEQUENCES:
                args = [a for a in typing.get_args(option) if a is not Ellipsis]
                for i, item in enumerate(value):
                    item_type = args[i] if origin is tuple and len(args) > 1 and i < len(args) else (args[0] if args else Any)
                    problem = _number_problem(item_type, item, allow_inf)
                    if problem:
                        return f"item {i}: {problem}"
        return None
    if isinstance(value, dict):
        for option in options:
            if typing.get_origin(option) is dict:
                args = typing.get_args(option)
                for key, item in value.items():
                    problem = _number_problem(args[1] if len(args) == 2 else Any, item, allow_inf)
                    if problem:
                        return f"{key!r}: {problem}"
        return None
    return None


class Strict(BaseModel):
    """Base of every schema model: unknown keys are errors, values are not coerced from strings.

    Every field of every model derived from it is checked before pydantic converts it: text where
    a number is meant is an error (pydantic alone would read ``"0.001"`` as 0.001), and so is a
    non-finite number, except ±inf in a field whose default is infinite (see
    :func:`_number_problem`).
    """

    # defer_build: a model's validator is built on its first use, not when its module is imported;
    # `wheelsim validate` imports every registered component's model and uses a few (issue 12)
    model_config = ConfigDict(extra="forbid", strict=False, frozen=False, defer_build=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_text_numbers_or_nan(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields.get(info.field_name) if info.field_name else None
        if field is None or value is None or isinstance(value, (bool, int)) or isinstance(value, BaseModel):
            return value
        default = field.default
        allow_inf = isinstance(default, float) and math.isinf(default)
        problem = _number_problem(field.annotation, value, allow_inf)
        if problem:
            raise ValueError(problem)
        return value


class SimSettings(Strict):
    """``sim:``: plant step, horizon, integrator, recording and divergence bound."""

    dt: float = Field(0.001, gt=0, description="plant integration step [s]")
    duration: float = Field(10.0, gt=0, description="simulated time [s]; a case may override it")
    integrator: Literal["rk4", "euler"] = Field("rk4", description="fixed-step integrator of the plant")
    record_period: float | None = Field(None, gt=0, description="sample period of the saved series [s]; default dt")
    divergence_bound: float | dict[str, float] = Field(
        1.0e6, description="largest |state| before the run counts as diverged: one number or per state name"
    )

    @field_validator("duration", "record_period")
    @classmethod
    def _whole_steps(cls, value: float | None, info: ValidationInfo) -> float | None:
        # time is an integer step counter (DESIGN.md principle 3): say so here, not mid-run. A
        # default duration is not checked: some loops never use it (they time their own runs).
        dt = info.data.get("dt")
        if value is None or dt is None:
            return value
        if not value / dt < 2**53:  # an integer step count (and finite)
            raise ValueError(f"{info.field_name} = {value!r} s is more than 2^53 plant steps of dt = {dt!r} s")
        if abs(round(value / dt) * dt - value) > 1e-9 * max(1.0, value):
            raise ValueError(f"{info.field_name} = {value!r} s is not a whole multiple of dt = {dt!r} s")
        return value


class Perturbation(Strict):
    """One perturbed parameter of a Monte Carlo batch.

    ``normal``: mean (default: the nominal value) and std; ``uniform``: low and high. With
    ``relative: true`` the numbers are fractions of the nominal value: normal gives
    nominal * (1 + N(0, std)), uniform nominal * (1 + U(low, high)).
    """

    dist: Literal["normal", "uniform"] = Field(..., description="distribution of the per-run values")
    std: float | None = Field(None, ge=0, description="standard deviation (normal), in the parameter's unit or as a fraction")
    mean: float | None = Field(None, description="centre of a normal draw (default: the nominal value)")
    low: float | None = Field(None, description="lower end of a uniform draw")
    high: float | None = Field(None, description="upper end of a uniform draw")
    relative: bool = Field(False, description="numbers are fractions of the nominal value: nominal * (1 + draw)")

    @model_validator(mode="after")
    def _check(self):
        if self.dist == "normal":
            if self.std is None:
                raise ValueError("a normal perturbation needs std")
            if self.low is not None or self.high is not None:
                raise ValueError("a normal perturbation takes mean and std, not low/high")
        else:
            if self.low is None or self.high is None:
                raise ValueError("a uniform perturbation needs low and high")
            if not self.low <= self.high:
                raise ValueError("uniform perturbation needs low <= high")
            if self.std is not None or self.mean is not None:
                raise ValueError("a uniform perturbation takes low and high, not mean/std")
        if self.relative and self.mean is not None:
            raise ValueError("a relative normal perturbation is centred on the nominal value; drop mean")
        return self


class MonteCarlo(Strict):
    """``monte_carlo:``: N perturbed runs simulated as ONE batch."""

    runs: int = Field(..., ge=1, le=1_000_000, description="runs in the batch, each with its own draws and noise")
    seed: int | None = Field(None, ge=0, description="seed of the perturbation draws; default the scenario seed")
    perturb: dict[str, Perturbation] = Field(
        default_factory=dict, description="perturbed parameters by key path (robot.mass, plant.motor.B, ...)")


class Expectation(Strict):
    """One line of ``expect:``: a metric, the published or required value, and why."""

    metric: str = Field(..., description="a metric of the loop, with its case or table prefix (line.rmse_position_error)")
    value: float = Field(..., description="the published or required value")
    tolerance: float | None = Field(None, ge=0, description="absolute tolerance")
    rel_tolerance: float | None = Field(None, ge=0, description="tolerance as a fraction of |value|")
    compare: Literal["within", "at_most", "at_least"] = Field("within", description="how ours must relate to value")
    statistic: Literal["mean", "std", "min", "max"] = Field("mean", description="statistic over the Monte Carlo runs")
    source: str = Field("", description="where the value comes from (paper, table, figure)")
    basis: Literal["paper", "closed_form", "second_method", "invariant", "consistency"] | None = Field(
        None, description="what the model's number is compared WITH: a paper's number, a closed form, a second "
                          "method, an invariant, or (consistency) a check of the implementation against itself")
    note: str = Field("", description="free text")

    @model_validator(mode="after")
    def _check(self):
        if self.compare == "within" and self.tolerance is None and self.rel_tolerance is None:
            raise ValueError("compare: within needs tolerance or rel_tolerance")
        return self


class TunedParameter(Strict):
    """One tuned config key of ``tuning.parameters``: its box and how the optimiser sees it."""

    low: float | list[float] = Field(..., description="lower bound (a list: one per element of a list-valued key)")
    high: float | list[float] = Field(..., description="upper bound, above low")
    scale: Literal["linear", "log"] = Field("linear", description="log: the optimiser searches log10 of the value (bounds > 0)")


class TuningRobustness(Strict):
    """``tuning.robustness``: score each candidate on several perturbed robots with common random numbers."""

    robots: int = Field(1, ge=1, description="the first N Monte Carlo runs (the same robots and noise for every candidate)")
    k: float = Field(0.0, ge=0, description="cost = mean + k * std of the per-robot costs")


class TuningSpec(Strict):
    """``tuning:``: what ``wheelsim tune`` tunes, the cost, the budget and the optimiser (issue 9)."""

    parameters: dict[str, TunedParameter] = Field(..., min_length=1, description="config key path -> box and scale")
    cost: dict[str, float] = Field(..., min_length=1, description="metric -> weight; cost per run = sum of weight x metric")
    robustness: TuningRobustness = Field(default_factory=TuningRobustness, description="robots per candidate, k")
    optimiser: Literal["bat", "differential_evolution", "cmaes"] = Field("bat", description="the search method")
    budget: int = Field(..., ge=1, description="objective evaluations (candidate scores) in all")
    population: int = Field(20, ge=1, description="candidates per generation, scored in one batched run")
    seed: int = Field(0, ge=0, description="the optimiser's seed (the scenario's own seed keeps fixing the noise)")
    start: Literal["config", "random"] = Field("config", description="config: the file's own values are one starting candidate")
    options: dict[str, Any] = Field(default_factory=dict, description="optimiser settings passed through (alpha, mutation, sigma0, ...)")


class OutputSettings(Strict):
    """``output:``: how much of the time series the run folder keeps (metrics always cover every run)."""

    timeseries_runs: int | None = Field(
        None, ge=0, description="save the time series of the first N runs only (default: every run; 0: none)"
    )
    timeseries_dtype: Literal["float64", "float32"] = Field(
        "float64", description="float32 halves the file; float64 keeps the simulated values bit for bit"
    )


class CommonConfig(Strict):
    """Keys every scenario file has, whatever its loop."""

    name: str = Field(..., min_length=1, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="the scenario's name: run folders are runs/<name>")
    description: str = Field("", description="what the scenario shows (first lines of report.md)")
    loop: str = Field(..., description="the registered loop that runs it (`wheelsim list`)")
    seed: int = Field(0, ge=0, description="seed of every random stream; same config and seed, same bits")
    sim: SimSettings = Field(default_factory=SimSettings, description="plant step, horizon, integrator, recording")
    monte_carlo: MonteCarlo | None = Field(None, description="perturbed runs simulated as one batch (default: one run)")
    expect: list[Expectation] = Field(default_factory=list, description="published values checked by `run --check`")
    output: OutputSettings = Field(default_factory=OutputSettings, description="how much of the time series is saved")
    notes: str = Field("", description="free text: assumptions, sources")
    tuning: TuningSpec | None = Field(None, description="what `wheelsim tune` tunes (ignored by `wheelsim run`)")


def step_problems(dt: float, durations=(), periods=()) -> list[tuple[tuple, str]]:
    """(key path, message) of every time a loop hands the engine that is not a whole number of plant steps.

    ``durations`` and ``periods`` are (key path, seconds) pairs, or (key path, seconds, label) when
    the time is not the key's value alone (e.g. a hold plus a run-down), checked with
    :func:`wheelsim.sim.steps_of` against ``dt`` (the plant step the loop will run them at), as the
    engine does mid-run; a period must also be at least one step. For a loop's ``check``.
    """
    problems: list[tuple[tuple, str]] = []
    for item, is_period in [(d, False) for d in durations] + [(p, True) for p in periods]:
        path, value = tuple(item[0]), item[1]
        what = item[2] if len(item) > 2 else ".".join(map(str, path))
        try:
            steps = steps_of(value, dt, what)
        except (ValueError, OverflowError) as exc:
            problems.append((path, str(exc)))
            continue
        if is_period and steps < 1:
            problems.append((path, f"{what} = {value!r} s is shorter than the plant step dt = {dt!r} s"))
    return problems


def expectation_problems(expect: list[Expectation], metric_units: typing.Mapping[str, str]) -> list[tuple[tuple, str]]:
    """(key path, message) for each ``expect:`` entry naming a metric the loop does not compute.

    A metric name is the loop's metric (a key of its ``metric_units``) behind any prefixes the loop
    puts before it (the case, a table row, ...): ``line.final_displacement_error`` names
    ``final_displacement_error``. Checked at validation, so a misspelt name fails before the
    simulation rather than after it.
    """
    problems = []
    for i, exp in enumerate(expect):
        parts = exp.metric.split(".")
        if any(".".join(parts[k:]) in metric_units for k in range(len(parts))):
            continue
        known = ", ".join(sorted(metric_units)) or "none (this loop declares no metrics)"
        problems.append((("expect", i, "metric"),
                         f"no metric {exp.metric!r}{did_you_mean(parts[-1], metric_units)}; "
                         f"metrics of this loop (after a case or table prefix): {known}"))
    return problems


def _message(err: dict[str, Any], model: type[BaseModel]) -> str:
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        key = err["loc"][-1] if err["loc"] else "?"
        parent = _model_at(model, err["loc"][:-1])
        hint = did_you_mean(key, parent.model_fields) if parent is not None else ""
        allowed = f"; allowed here: {', '.join(parent.model_fields)}" if parent is not None else ""
        return f"unknown key {key!r}{hint}{allowed}"
    if kind == "missing":
        if err["loc"] and isinstance(err["loc"][-1], int):
            return f"too few entries: item {err['loc'][-1]} is missing"
        return "required key is missing"
    msg = err.get("msg", "invalid value")
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if "input" in err and kind not in ("model_type",) and "got " not in msg:
        return f"{msg} (got {err['input']!r})"
    return msg


def _first_model(annotation: Any) -> type[BaseModel] | None:
    """The first pydantic model class inside a type annotation (``X | None``, ``list[X]``, ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _first_model(arg)
        if found is not None:
            return found
    return None


def _model_at(model: type[BaseModel], loc) -> type[BaseModel] | None:
    """The model class reached by following the field names of ``loc`` from ``model``.

    List indices and dict keys are stepped over: they index the container whose item model the
    previous field's annotation already gave.
    """
    current: type[BaseModel] | None = model
    for part in loc:
        if current is None:
            return None
        if isinstance(part, str) and part in current.model_fields:
            current = _first_model(current.model_fields[part].annotation)
    return current


def _data_path(data: Any, loc, kind: str) -> tuple:
    """The part of a pydantic error location that names keys of the input.

    Pydantic puts union members and validator tags in ``loc`` (``('divergence_bound', 'float')``);
    only the keys and indices that exist in the data (plus a missing or unknown last key) are
    the user's key path.
    """
    out = []
    node = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(node, dict) and part in node:
            out.append(part)
            node = node[part]
        elif isinstance(node, (list, tuple)) and isinstance(part, int) and 0 <= part < len(node):
            out.append(part)
            node = node[part]
        elif last and kind in ("missing", "extra_forbidden"):
            out.append(part)
    return tuple(out)


def validate_section(model: type[BaseModel], data: Any, *, path=(), file: str | None = None, lines: LineMap | None = None):
    """Validate ``data`` against ``model``; on failure raise ConfigError for the first problem.

    ``path`` is where ``data`` stands in the file, so the key path and line are those of the file.
    """
    try:
        return model.model_validate(data)
    except (ArithmeticError, TypeError, MemoryError) as exc:  # a validator not written for such a value (1e308 s)
        raise ConfigError(f"a value is out of range for this section: {type(exc).__name__}: {exc}", file=file,
                          key_path=tuple(path), line=lines.line(path) if lines else None) from None
    except ValidationError as exc:
        errors = exc.errors()
        first = errors[0]
        loc = tuple(path) + _data_path(data, first["loc"], first.get("type", ""))
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        line = lines.line(loc) if lines else None
        raise ConfigError(_message(first, model) + more, file=file, key_path=loc, line=line) from None
