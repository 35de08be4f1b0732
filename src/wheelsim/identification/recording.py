"""A bench recording read from CSV: time, applied voltage, speed and (optionally) current in SI.

The CSV has one header row of column names and one row per sample. Lines at the top starting
with ``#`` are a YAML header with the keys of a column map
(:mod:`~wheelsim.identification.column_map`), so a recording can carry its own layout, encoder
and motor constants; a separate map file given with ``--columns`` overrides it key by key. The
YAML is the text of those lines with the ``#`` and one space removed, so a comment line inside
the header is written ``## text``.

Conversions: every column to SI by its unit and scale; a PWM duty to volts by the driver's map
(duty x supply, or the measured points; a duty of exactly 0 is 0 V, the bridge off); cumulative
encoder counts N_k to the angle theta_k = 2 pi N_k / counts_per_rev and to the speed as the
backward difference (theta_k - theta_{k-1}) / (t_k - t_{k-1}), the mean speed over the
interval before each sample, as a pulse-counting encoder reports it (seed 001 sec. 1.1).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.interpolate import PchipInterpolator

from ..errors import ConfigError
from ..scenario.yamlio import LineMap, load_yaml
from .column_map import UNITS, Column, ColumnMap, validate_column_map

__all__ = ["Recording", "read_column_map", "load_recording"]

#: fewest samples a recording may have
MIN_ROWS = 10


@dataclass(frozen=True)
class Recording:
    """One bench recording in SI units.

    Attributes
    ----------
    time
        Sample times (T,) [s], strictly increasing.
    voltage
        Applied armature voltage (T,) [V] (logged, or mapped from the PWM duty).
    speed
        Shaft speed (T,) [rad/s] (measured, or differenced from the encoder counts).
    current
        Measured armature current (T,) [A], or None.
    source
        The CSV file.
    columns
        Quantity -> the CSV column it came from.
    map
        The validated column map (header and ``--columns`` merged).
    map_file
        The ``--columns`` map file, or None.
    """

    time: np.ndarray
    voltage: np.ndarray
    speed: np.ndarray
    current: np.ndarray | None
    source: str
    columns: dict[str, str]
    map: ColumnMap
    map_file: str | None = None


def _split_header(text: str) -> tuple[str, list[str], int]:
    """(YAML of the leading # lines, the remaining lines, number of header lines)."""
    lines = text.splitlines()
    n = 0
    yaml_lines = []
    while n < len(lines) and lines[n].lstrip().startswith("#"):
        body = lines[n].lstrip()[1:]
        yaml_lines.append(body[1:] if body.startswith(" ") else body)
        n += 1
    return "\n".join(yaml_lines), lines[n:], n


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _has(data, path) -> bool:
    node = data
    for part in path:
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def read_column_map(csv_path: str | Path, text: str, map_path: str | Path | None = None) -> ColumnMap:
    """The column map of a recording: its ``#`` header, overridden by ``map_path`` key by key.

    Errors name the file a key came from (the map file, else the CSV) and, for the map file, the line.
    """
    csv_file = str(csv_path)
    header_yaml, _, _ = _split_header(text)
    header: dict = {}
    if header_yaml.strip():
        try:
            header = yaml.safe_load(header_yaml)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            raise ConfigError(f"the # header is not valid YAML: {getattr(exc, 'problem', None) or exc}",
                              file=csv_file, line=mark.line + 1 if mark is not None else None) from None
        if header is None:
            header = {}
        if not isinstance(header, dict):
            raise ConfigError("the # header must be a YAML mapping of column-map keys (or prose as '## text')",
                              file=csv_file, line=1)
    over, lines = {}, LineMap()
    if map_path is not None:
        try:
            over, lines = load_yaml(map_path)
        except ConfigError as exc:
            if not exc.message.startswith("the file must hold a mapping"):
                raise
            raise ConfigError("a column map must be a mapping of keys (columns:, driver:, encoder:, motor:, "
                              "identification:)", file=exc.file, line=exc.line) from None
    try:
        return validate_column_map(_merge(header, over))
    except ConfigError as exc:
        from_map = map_path is not None and _has(over, exc.key_path[:1]) and (
            len(exc.key_path) <= 1 or _has(over, exc.key_path) or not _has(header, exc.key_path))
        raise ConfigError(exc.message, file=str(map_path) if from_map else csv_file, key_path=exc.key_path,
                          line=lines.line(exc.key_path) if from_map else None) from None


def _spec(spec) -> Column:
    return Column(name=spec) if isinstance(spec, str) else spec


def load_recording(csv_path: str | Path, map_path: str | Path | None = None) -> Recording:
    """Read a bench recording from CSV (with its ``#`` header and an optional column-map file).

    Raises
    ------
    ConfigError
        Unreadable file, missing or non-numeric column, bad map key, non-increasing time; the
        message names the file and the column, key or line.
    """
    csv_file = str(csv_path)
    try:
        raw = Path(csv_path).read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read the recording: {exc.strerror or exc}", file=csv_file) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError("not a text CSV file (it is not UTF-8)", file=csv_file) from None
    cmap = read_column_map(csv_path, text, map_path)
    map_file = str(map_path) if map_path is not None else csv_file
    _, body, n_header = _split_header(text)
    rows = [(n_header + i + 1, r) for i, r in enumerate(csv.reader(io.StringIO("\n".join(body)), delimiter=cmap.delimiter))
            if r and any(cell.strip() for cell in r)]
    if not rows:
        raise ConfigError("no header row of column names", file=csv_file)
    header_line, names = rows[0]
    names = [n.strip() for n in names]
    data = rows[1:]
    if len(data) < MIN_ROWS:
        raise ConfigError(f"only {len(data)} data row(s); a recording needs at least {MIN_ROWS}", file=csv_file)

    cols = cmap.columns
    chosen: dict[str, Column] = {"time": _spec(cols.time)}
    for pair in (("voltage", "pwm"), ("speed", "counts")):
        given = [q for q in pair if getattr(cols, q) is not None]
        if given:
            chosen[given[0]] = _spec(getattr(cols, given[0]))
            continue
        found = [q for q in pair if q in names]
        if not found:
            other = [d for d in ";\t|," if len(names) == 1 and d in names[0] and d != cmap.delimiter]
            hint = f"; is the separator {other[0]!r}? (delimiter: in the column map)" if other else ""
            raise ConfigError(f"no {pair[0]} column: name one {pair[0]!r} or {pair[1]!r}, or map it with "
                              f"columns.{pair[0]} / columns.{pair[1]} (the header has: {', '.join(names)}){hint}",
                              file=csv_file, line=header_line)
        chosen[found[0]] = Column(name=found[0])
    if cols.current is not None:
        chosen["current"] = _spec(cols.current)
    elif "current" in names:
        chosen["current"] = Column(name="current")
    if "pwm" in chosen and cmap.driver is None:
        raise ConfigError("a pwm column needs a driver: section (supply, or pwm_points and voltage_points)",
                          file=map_file, key_path=("driver",))
    if "counts" in chosen and cmap.encoder is None:
        raise ConfigError("a counts column needs encoder.counts_per_rev", file=map_file, key_path=("encoder",))

    values: dict[str, np.ndarray] = {}
    for quantity, col in chosen.items():
        if col.name not in names:
            raise ConfigError(f"column {col.name!r} ({quantity}) not found; the header has: {', '.join(names)}",
                              file=csv_file, line=header_line)
        j = names.index(col.name)
        out = np.empty(len(data))
        for k, (line, r) in enumerate(data):
            cell = r[j].strip() if j < len(r) else ""
            try:
                out[k] = float(cell)
            except ValueError:
                raise ConfigError(f"column {col.name!r}: {cell!r} is not a number", file=csv_file, line=line) from None
            if not np.isfinite(out[k]):
                raise ConfigError(f"column {col.name!r}: {cell!r} is not a finite number", file=csv_file, line=line)
        unit = UNITS[quantity][col.unit] if col.unit is not None else 1.0
        values[quantity] = (out * col.scale + col.offset) * unit

    time = values["time"]
    bad = np.flatnonzero(np.diff(time) <= 0)
    if bad.size:
        raise ConfigError(f"column {chosen['time'].name!r}: time must increase, but row {bad[0] + 2} is not after "
                          f"row {bad[0] + 1}", file=csv_file, line=data[bad[0] + 1][0])
    if "pwm" in chosen:
        values["voltage"] = _pwm_to_volts(values["pwm"], cmap, map_file, chosen["pwm"].name)
    if "counts" in chosen:
        angle = 2.0 * np.pi * values["counts"] / cmap.encoder.counts_per_rev
        speed = np.empty_like(angle)
        speed[1:] = np.diff(angle) / np.diff(time)
        speed[0] = speed[1]
        values["speed"] = speed
    return Recording(
        time=time,
        voltage=values["voltage"],
        speed=values["speed"],
        current=values.get("current"),
        source=csv_file,
        columns={q: c.name for q, c in chosen.items()},
        map=cmap,
        map_file=None if map_path is None else str(map_path),
    )


def _pwm_to_volts(duty: np.ndarray, cmap: ColumnMap, map_file: str, column: str) -> np.ndarray:
    driver = cmap.driver
    if driver.supply is not None:
        return duty * driver.supply
    x, y = np.asarray(driver.pwm_points), np.asarray(driver.voltage_points)
    on = duty != 0
    if np.any(duty[on] < x[0]) or np.any(duty[on] > x[-1]):
        raise ConfigError(f"column {column!r}: duties must lie within the measured range [{x[0]:g}, {x[-1]:g}] "
                          "(0 is the bridge off)", file=map_file, key_path=("driver", "pwm_points"))
    volts = np.zeros_like(duty)
    # shape-preserving cubic through the measured points (Fritsch & Carlson 1980), or straight lines
    volts[on] = PchipInterpolator(x, y)(duty[on]) if driver.interpolation == "pchip" else np.interp(duty[on], x, y)
    return volts
