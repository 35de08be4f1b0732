"""Helpers for frozen parameter dataclasses whose fields may be scalars or per-run (B,) arrays."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from ..errors import ModelError

__all__ = ["Column", "ParameterLayout", "ParameterBoundError", "as_batch", "batch_size_of", "require", "replace"]


def as_batch(value: object, batch: int, name: str) -> np.ndarray:
    """Broadcast a scalar or (B,) parameter to shape (batch,), or raise ModelError."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(batch, float(arr))
    if arr.shape != (batch,):
        raise ModelError(f"parameter {name!r} has shape {arr.shape}; expected a scalar or ({batch},)")
    return arr


def batch_size_of(values: Iterable[object]) -> int | None:
    """The batch size implied by the array-valued fields, or None when all are scalars."""
    sizes = {np.asarray(v).shape[0] for v in values if np.ndim(v) == 1}
    if len(sizes) > 1:
        raise ModelError(f"per-run parameters disagree on the batch size: {sorted(sizes)}")
    return sizes.pop() if sizes else None


def require(condition: object, message: str) -> None:
    """Raise ModelError(message) unless ``condition`` holds for every run."""
    if not np.all(condition):
        raise ModelError(message)


def replace(params, **changes):
    """``dataclasses.replace`` that keeps validation (frozen dataclasses re-run __post_init__)."""
    return dataclasses.replace(params, **changes)


# ---------------------------------------------------------------------------------------- layouts
class ParameterBoundError(ModelError):
    """A parameter violates a bound of its layout; says which field, which bound, which value.

    Attributes
    ----------
    model
        The model whose layout declares the bound ("omni3", "differential_drive").
    field
        Dotted path of the field in the parameter dataclass, e.g. ``"motor.inertia"``.
    bound
        The bound as text, e.g. ``"> 0"`` or ``">= 0 and < 1"``.
    value
        The first offending value.
    run
        Its position in the batch when the field is a per-run array, else None.
    """

    def __init__(self, model: str, field: str, bound: str, value: float, run: int | None = None, unit: str = "") -> None:
        self.model, self.field, self.bound, self.value, self.run, self.unit = model, field, bound, value, run, unit
        where = "" if run is None else f" (run {run} of the batch)"
        unit_text = f" {unit}" if unit and unit != "1" else ""
        super().__init__(f"{model} {field} must be {bound}; got {value!r}{unit_text}{where}")

    def __reduce__(self):
        return type(self), (self.model, self.field, self.bound, self.value, self.run, self.unit)


@dataclasses.dataclass(frozen=True)
class Column:
    """One column of a parameter matrix: which field fills it, its unit, its bounds.

    Parameters
    ----------
    field
        Dotted path of the field in the parameter dataclass (``"motor.resistance"``).
    unit
        SI unit ("1" for a dimensionless number).
    description
        What the column holds, with the paper's symbol; the YAML schema shows it with the unit.
    gt, ge, lt, le
        Bounds (strictly greater, greater or equal, ...); None: no bound. The pydantic names,
        so the YAML schema takes them as they are.
    component
        For a vector field ((3,) or (B, 3)): which component fills the column.
    finite
        Whether the value must be finite (a motor's voltage limit may be inf: no limit).
    name
        The column's name in the layout; default: ``field`` (``field[component]`` for a component).
    """

    field: str
    unit: str
    description: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    component: int | None = None
    finite: bool = True
    name: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            name = self.field if self.component is None else f"{self.field}[{self.component}]"
            object.__setattr__(self, "name", name)

    @property
    def bounds(self) -> dict[str, float]:
        """The bounds that are set, as pydantic ``Field`` keywords."""
        return {k: getattr(self, k) for k in ("gt", "ge", "lt", "le") if getattr(self, k) is not None}

    @property
    def bound_text(self) -> str:
        ops = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
        return " and ".join(f"{ops[k]} {v:g}" for k, v in self.bounds.items())

    def value(self, params: object):
        """The column's value read from ``params`` (scalar or (B,))."""
        node = params
        for part in self.field.split("."):
            node = node[part] if isinstance(node, dict) else getattr(node, part)
        if self.component is not None:
            node = np.asarray(node, dtype=float)[..., self.component]
        return node

    def check(self, value: object, model: str) -> None:
        """Raise :class:`ParameterBoundError` unless every run's ``value`` is finite (when required) and in bounds."""
        arr = np.asarray(value, dtype=float)
        ok = np.ones(arr.shape, dtype=bool)
        if self.finite:
            ok &= np.isfinite(arr)
        for key, v in self.bounds.items():
            ok &= {"gt": arr > v, "ge": arr >= v, "lt": arr < v, "le": arr <= v}[key]
        if np.all(ok):
            return
        bound = " and ".join(x for x in ("finite" if self.finite else "", self.bound_text) if x)
        field = self.name
        if arr.ndim == 0:
            raise ParameterBoundError(model, field, bound, float(arr), None, self.unit)
        flat = np.flatnonzero(~ok.reshape(arr.shape[0], -1).all(axis=1)) if arr.ndim > 1 else np.flatnonzero(~ok)
        run = int(flat[0])
        raise ParameterBoundError(model, field, bound, float(np.asarray(arr[run]).reshape(-1)[0]), run, self.unit)


class ParameterLayout:
    """The parameter layout of a model, declared once: column order, field, unit and bounds.

    Everything else reads it: the dataclass's matrix (:meth:`matrix`) and validation
    (:meth:`validate`), the kernels' column indices (:meth:`index`, kept as module-level int
    constants that numba freezes at compile time, so ``p[_MASS]`` compiles to ``p[0]``) and the
    YAML schema's bounds and descriptions (:meth:`schema`).

    Parameters
    ----------
    model
        Name used in error messages.
    columns
        The columns in matrix order.
    extras
        Fields of the dataclass that no kernel reads (a motor's gear ratio, which only the
        encoders use), declared here so that their unit and bounds too are written once:
        :meth:`validate` and :meth:`schema` cover them; :meth:`matrix`, :meth:`index` and
        :attr:`size` do not.
    """

    def __init__(self, model: str, columns: Iterable[Column], extras: Iterable[Column] = ()) -> None:
        self.model = model
        self.columns: tuple[Column, ...] = tuple(columns)
        self.extras: tuple[Column, ...] = tuple(extras)
        self._index = {c.name: i for i, c in enumerate(self.columns)}
        names = [c.name for c in self.columns + self.extras]
        if len(set(names)) != len(names):
            raise ValueError(f"{model}: duplicate column names in the parameter layout")

    def __repr__(self) -> str:
        return f"ParameterLayout({self.model!r}, {len(self.columns)} columns: {', '.join(self.names)})"

    def __len__(self) -> int:
        return len(self.columns)

    @property
    def size(self) -> int:
        """Number of columns P."""
        return len(self.columns)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.columns)

    def index(self, name: str) -> int:
        """Column index of ``name`` (a field path, or ``field[k]`` for a vector component)."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"{self.model} layout has no column {name!r}; columns: {', '.join(self.names)}") from None

    def column(self, name: str) -> Column:
        return self.columns[self.index(name)]

    def then(self, other: ParameterLayout, model: str | None = None) -> ParameterLayout:
        """This layout followed by ``other`` (e.g. a robot then its disturbance); names must not clash."""
        return ParameterLayout(model or self.model, self.columns + other.columns, self.extras + other.extras)

    def prefixed(self, prefix: str) -> ParameterLayout:
        """The same layout for a sub-dataclass held in field ``prefix`` of a larger one.

        ``MOTOR_LAYOUT.prefixed("motor_right")`` has the columns ``motor_right.resistance``, ...,
        so a robot's layout includes its motors' columns (and bounds) without restating them.
        """
        def move(c: Column) -> Column:
            return dataclasses.replace(c, field=f"{prefix}.{c.field}", name="")

        return ParameterLayout(self.model, [move(c) for c in self.columns], [move(c) for c in self.extras])

    def matrix(self, params: object, batch: int) -> np.ndarray:
        """(batch, P) matrix: column j holds ``columns[j]``'s field of ``params``, broadcast to (batch,)."""
        return np.column_stack([as_batch(c.value(params), batch, c.name) for c in self.columns])

    def fields(self) -> tuple[str, ...]:
        """The distinct field paths, in column order, then the extras'."""
        return tuple(dict.fromkeys(c.field for c in self.columns + self.extras))

    def validate(self, params: object, fields: Iterable[str] | None = None) -> None:
        """Check every column (or those of ``fields``) of ``params`` against its bounds.

        ``params`` is the dataclass, or a dict keyed by field path (missing keys are skipped).
        Raises :class:`ParameterBoundError` naming the field, the bound and the value.
        """
        wanted = None if fields is None else set(fields)
        for c in self.columns + self.extras:
            if wanted is not None and c.field not in wanted:
                continue
            if isinstance(params, dict):
                if c.field not in params:
                    continue
                value = params[c.field]
                if c.component is not None:
                    value = np.asarray(value, dtype=float)[..., c.component]
            else:
                value = c.value(params)
            c.check(value, self.model)

    def schema(self, field: str, note: str = "") -> dict:
        """Keywords for a pydantic ``Field`` of ``field``: its bounds and ``description [unit]``.

        The YAML schema takes these instead of restating them: ``Field(None, **LAYOUT.schema("mass"))``.
        """
        cols = [c for c in self.columns + self.extras if c.field == field]
        if not cols:
            raise KeyError(f"{self.model} layout has no field {field!r}")
        c = cols[0]
        text = f"{c.description} [{c.unit}]" if c.unit and c.unit != "1" else c.description
        if note:
            text = f"{text}; {note}"
        return {**c.bounds, "description": text}
