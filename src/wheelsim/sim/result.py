"""Simulation results: time, named signals with units, and the batch axis.

Every signal is an array of shape ``(B, T)`` or ``(B, T, k)``: batch first, then time, then the
signal's components, whose names are kept in ``labels`` (``("right", "left")`` for the two wheel
voltages, the state names for the plant state).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Result"]


@dataclass
class Result:
    """The recorded time series of one (batched) closed-loop run.

    Attributes
    ----------
    time : (T,) ndarray
        Sample times [s], ``time[j] = j * record_period``, computed from integer step counts.
    signals : dict of str to ndarray
        Each ``(B, T)`` or ``(B, T, k)``.
    units : dict of str to str
        SI unit of each signal (``"m"``, ``"rad/s"``, ``"V"``, ...).
    labels : dict of str to tuple of str
        Names of the components of a vector signal.
    meta : dict
        JSON-serialisable facts about the run (dt, integrator, seed, run indices, ...).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    labels: dict[str, tuple[str, ...]] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ access
    @property
    def batch_size(self) -> int:
        """Number of runs B."""
        first = next(iter(self.signals.values()))
        return int(first.shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        """A signal by name; ``"state.x"`` picks the component labelled ``x`` of ``state``."""
        if name in self.signals:
            return self.signals[name]
        base, _, component = name.rpartition(".")
        if base in self.signals and component in self.labels.get(base, ()):
            return self.signals[base][..., self.labels[base].index(component)]
        known = ", ".join(sorted(self.signals))
        raise KeyError(f"no signal {name!r}; the result has: {known}")

    def unit(self, name: str) -> str:
        """Unit of a signal or of one component (``"state.v"`` -> ``"m/s"``).

        A vector signal whose components differ in unit stores them comma-separated, one per label.
        """
        if name in self.signals:
            return self.units.get(name, "")
        base, _, component = name.rpartition(".")
        unit = self.units.get(base, "")
        parts = [u.strip() for u in unit.split(",")]
        labels = self.labels.get(base, ())
        if len(parts) == len(labels) > 1 and component in labels:
            return parts[labels.index(component)]
        return unit

    def __contains__(self, name: object) -> bool:
        try:
            self[name]  # type: ignore[index]
        except (KeyError, TypeError):
            return False
        return True

    def select(self, batch_indices: int | Iterable[int]) -> "Result":
        """A result holding only the given runs (batch axis kept)."""
        idx = np.atleast_1d(np.asarray(batch_indices, dtype=int))
        return Result(
            time=self.time.copy(),
            signals={k: v[idx] for k, v in self.signals.items()},
            units=dict(self.units),
            labels=dict(self.labels),
            meta=dict(self.meta),
        )

    def equals(self, other: "Result") -> bool:
        """Bitwise equality of time and every signal (NaNs in the same places count as equal)."""
        if set(self.signals) != set(other.signals) or not np.array_equal(self.time, other.time):
            return False
        return all(
            self.signals[k].shape == other.signals[k].shape
            and np.array_equal(self.signals[k], other.signals[k], equal_nan=True)
            for k in self.signals
        )

    # ------------------------------------------------------------------ files
    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Plain arrays (names under ``prefix``) that :meth:`from_arrays` turns back into this result."""
        header = {"units": self.units, "labels": {k: list(v) for k, v in self.labels.items()}, "meta": self.meta}
        arrays = {f"{prefix}time": self.time, f"{prefix}header": np.array(json.dumps(header))}
        arrays.update({f"{prefix}signal/{k}": v for k, v in self.signals.items()})
        return arrays

    @classmethod
    def from_arrays(cls, data: Mapping[str, np.ndarray], prefix: str = "") -> "Result":
        """Inverse of :meth:`to_arrays`; ``data`` may be an open ``np.load`` archive."""
        header = json.loads(str(data[f"{prefix}header"]))
        tag = f"{prefix}signal/"
        return cls(
            time=np.asarray(data[f"{prefix}time"]),
            signals={k[len(tag):]: np.asarray(data[k]) for k in data.keys() if k.startswith(tag)},
            units=header["units"],
            labels={k: tuple(v) for k, v in header["labels"].items()},
            meta=header["meta"],
        )

    def save(self, path: str | Path) -> Path:
        """Write the result to one compressed ``.npz`` file; :meth:`load` reads it back exactly."""
        path = Path(path)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **self.to_arrays())
        return path

    @classmethod
    def load(cls, path: str | Path, case: str | None = None) -> Result:
        """Read a result written by :meth:`save`, or one case of a run folder.

        Parameters
        ----------
        path
            A file written by :meth:`save`; a run folder written by ``wheelsim run`` (its
            ``timeseries.npz`` is read); or that ``timeseries.npz`` itself.
        case
            Which case of a run folder; may be left out when the folder holds one case.

        Raises
        ------
        FileNotFoundError
            No such file, or a folder without ``timeseries.npz``.
        KeyError
            ``case`` is not in the run folder, or it was left out and the folder holds several
            (the message names them).
        """
        path = Path(path)
        if path.is_dir():
            if not (path / "timeseries.npz").is_file():
                raise FileNotFoundError(f"{path} is a folder without timeseries.npz: not a run folder")
            path = path / "timeseries.npz"
        with np.load(path, allow_pickle=False) as data:
            if "header" in data.files:
                if case is not None:
                    raise KeyError(f"{path} holds one result (written by Result.save), not cases; drop case=")
                return cls.from_arrays(data)
            cases = cls._cases_in(data)
            if case is None and len(cases) == 1:
                case = cases[0]
            if case is None or case not in cases:
                what = "give case=" if case is None else f"no case {case!r};"
                raise KeyError(f"{path} holds cases {', '.join(cases)}: {what} one of them "
                               "(Result.load_cases reads them all)")
            return cls.from_arrays(data, prefix=f"{case}/")

    @staticmethod
    def _cases_in(data) -> list[str]:
        """The case names of a run folder's archive, in the order they were written."""
        return [k[: -len("/header")] for k in data.files if k.endswith("/header")]

    @classmethod
    def load_cases(cls, path: str | Path) -> dict[str, Result]:
        """Every case of a run folder (or of its ``timeseries.npz``), in the order written."""
        path = Path(path)
        if path.is_dir():
            path = path / "timeseries.npz"
        with np.load(path, allow_pickle=False) as data:
            return {case: cls.from_arrays(data, prefix=f"{case}/") for case in cls._cases_in(data)}

    def __repr__(self) -> str:
        if not self.signals:
            return "Result(no signals)"
        span = f"{self.time[0]:g}-{self.time[-1]:g} s" if len(self.time) else "no samples"
        parts = []
        for name, data in list(self.signals.items())[:8]:
            labels = self.labels.get(name)
            comps = f"[{', '.join(labels)}]" if labels and len(labels) <= 4 else (f"[{data.shape[2]}]" if data.ndim == 3 else "")
            unit = self.units.get(name, "")
            parts.append(f"{name}{comps}" + (f" {unit}" if unit and "," not in unit else ""))
        more = f", ... {len(self.signals) - 8} more" if len(self.signals) > 8 else ""
        path = f", path {self.meta['path']}" if "path" in self.meta else ""
        return (f"Result({self.batch_size} run(s) x {len(self.time)} samples, {span}{path}; "
                f"{', '.join(parts)}{more})")

    def to_xarray(self):
        """The result as an :class:`xarray.Dataset`: one variable per signal, labelled axes.

        Dimensions are ``run`` (the run indices of ``meta["run_indices"]`` when present), ``time``
        [s] and, for a vector signal, ``<signal>_component`` labelled with its component names;
        each variable's ``units`` attribute holds its unit and the dataset's ``meta`` attribute the
        run's facts as JSON. Needs the optional ``xarray`` package (``pip install 'wheelsim[xarray]'``).
        """
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("Result.to_xarray needs the optional package xarray: "
                              "pip install 'wheelsim[xarray]' (or pip install xarray)") from None
        runs = self.meta.get("run_indices")
        if not isinstance(runs, list) or len(runs) != self.batch_size:
            runs = list(range(self.batch_size))
        coords: dict[str, Any] = {"run": runs, "time": ("time", self.time, {"units": "s"})}
        variables = {}
        for name, data in self.signals.items():
            dims: tuple[str, ...] = ("run", "time")
            if data.ndim == 3:
                comp = f"{name}_component"
                dims += (comp,)
                coords[comp] = list(self.labels.get(name) or [str(i) for i in range(data.shape[2])])
            variables[name] = (dims, data, {"units": self.units.get(name, "")})
        return xr.Dataset(variables, coords=coords, attrs={"meta": json.dumps(self.meta)})

    def _columns(self) -> list[tuple[str, str, np.ndarray]]:
        """(column name, unit, (B, T) array) for every scalar component, in signal order."""
        cols = []
        for name, data in self.signals.items():
            unit = self.units.get(name, "")
            if data.ndim == 2:
                cols.append((name, unit, data))
            else:
                labels = self.labels.get(name) or tuple(str(i) for i in range(data.shape[2]))
                for i, label in enumerate(labels):
                    cols.append((f"{name}.{label}", self.unit(f"{name}.{label}"), data[:, :, i]))
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write a long-format CSV: one row per (run, time), one column per signal component.

        The header names each column with its unit in brackets, e.g. ``state.x [m]``.
        """
        path = Path(path)
        cols = self._columns()
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["run", "time [s]"] + [f"{n} [{u}]" if u else n for n, u, _ in cols])
            for b in range(self.batch_size):
                block = np.column_stack([self.time] + [c[b] for _, _, c in cols])
                for row in block:
                    writer.writerow([b] + [repr(float(v)) for v in row])
        return path

    # ------------------------------------------------------------------ plotting
    def plot(self, names: str | Iterable[str] | None = None, batch: int | Iterable[int] = 0, axes: Any = None):
        """Plot signals against time, one axis per signal, and return the matplotlib figure.

        Parameters
        ----------
        names
            Signal names (``"state.x"`` style allowed); default every signal.
        batch
            Run index or indices to draw.
        axes
            Optional sequence of matplotlib axes, one per signal.
        """
        import matplotlib.pyplot as plt  # on demand: wheelsim.sim does not load matplotlib to simulate

        if names is None:
            names = list(self.signals)
        elif isinstance(names, str):
            names = [names]
        names = list(names)
        runs = np.atleast_1d(np.asarray(batch, dtype=int))
        if axes is None:
            fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7, 2.2 * len(names)), squeeze=False)
            axes = axes[:, 0]
        else:
            fig = axes[0].figure
        for ax, name in zip(axes, names):
            data = self[name]
            labels = self.labels.get(name) if data.ndim == 3 else None
            for b in runs:
                series = data[b]
                if series.ndim == 1:
                    ax.plot(self.time, series, label=f"run {b}" if len(runs) > 1 else name)
                else:
                    for i in range(series.shape[1]):
                        lab = labels[i] if labels else str(i)
                        ax.plot(self.time, series[:, i], label=lab if len(runs) == 1 else f"{lab} run {b}")
            unit = self.unit(name)
            ax.set_ylabel(f"{name} [{unit}]" if unit else name)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize="small")
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        return fig

    def summary(self) -> Mapping[str, str]:
        """Signal name → ``shape [unit]``, for a quick look in a notebook."""
        return {k: f"{v.shape} [{self.units.get(k, '')}]" for k, v in self.signals.items()}
