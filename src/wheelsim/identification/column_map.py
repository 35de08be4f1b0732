"""The YAML column map: how a bench recording's CSV is laid out and what motor it holds.

A map (``wheelsim identify REC.csv --columns MAP.yaml``), or the same keys written as ``#``
comment lines at the top of the CSV, say which column is which quantity, in which unit, how a
PWM duty becomes a voltage, the encoder's counts per revolution and the motor's constants::

    columns:
      time: {name: t_ms, unit: ms}
      pwm: {name: duty_pct, scale: 0.01}      # duty as a fraction of full scale
      counts: enc_ticks
      current: {name: i_mA, unit: mA}
    driver: {supply: 12.0}                    # V = duty x supply
    encoder: {counts_per_rev: 960}
    motor: {torque_constant: 0.0235, back_emf_constant: 0.0235, resistance: 2.1}

Every model is :class:`~wheelsim.scenario.schema.Strict` (unknown keys are errors) and refuses
strings for numbers and NaN or infinity; :func:`validate_column_map` turns pydantic's errors
into a :class:`~wheelsim.errors.ConfigError` naming the file, key and line.
"""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, field_validator, model_validator

from ..scenario.schema import Strict, validate_section
from ..scenario.yamlio import LineMap

__all__ = [
    "UNITS",
    "Column",
    "Columns",
    "Driver",
    "Encoder",
    "MotorConstants",
    "IdentifySettings",
    "ColumnMap",
    "validate_column_map",
]

#: unit name -> factor to SI, per quantity (time s, voltage V, speed rad/s, current A)
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "voltage": {"V": 1.0, "mV": 1e-3},
    "speed": {"rad/s": 1.0, "rpm": 2.0 * 3.141592653589793 / 60.0, "rev/s": 2.0 * 3.141592653589793,
              "deg/s": 3.141592653589793 / 180.0},
    "current": {"A": 1.0, "mA": 1e-3},
    "pwm": {"1": 1.0},
    "counts": {"1": 1.0},
}


class _Model(Strict):
    """Strict, and no string-to-number coercion, NaN or infinity anywhere in a map."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Column(_Model):
    """One CSV column: its header name and the map to SI, value = (raw x scale + offset) x unit."""

    name: str = Field(..., min_length=1, description="header of the column in the CSV")
    unit: str | None = Field(None, description="unit of the raw values (see UNITS); default SI")
    scale: float = Field(1.0, description="factor applied to the raw values before the unit")
    offset: float = Field(0.0, description="added after the scale, before the unit")

    @model_validator(mode="after")
    def _nonzero(self):
        if self.scale == 0:
            raise ValueError("scale must be non-zero")
        return self


ColumnSpec = str | Column


class Columns(_Model):
    """``columns:``: quantity -> column (a header name, or a :class:`Column`).

    One of ``voltage`` / ``pwm`` and one of ``speed`` / ``counts``; ``current`` is optional. A
    quantity left out is looked for under its own name in the CSV's header.
    """

    time: ColumnSpec = Field("time", description="sample time [s]")
    voltage: ColumnSpec | None = Field(None, description="logged armature voltage [V]")
    pwm: ColumnSpec | None = Field(None, description="PWM duty; the driver: section maps it to volts")
    speed: ColumnSpec | None = Field(None, description="measured shaft speed [rad/s]")
    counts: ColumnSpec | None = Field(None, description="cumulative encoder counts; encoder.counts_per_rev")
    current: ColumnSpec | None = Field(None, description="measured armature current [A]")

    @field_validator("time", "voltage", "pwm", "speed", "counts", "current")
    @classmethod
    def _known_unit(cls, spec, info):
        if isinstance(spec, Column) and spec.unit is not None and spec.unit not in UNITS[info.field_name]:
            raise ValueError(f"unit {spec.unit!r} is not one of {', '.join(UNITS[info.field_name])}")
        return spec

    @model_validator(mode="after")
    def _one_of_each(self):
        for a, b in (("voltage", "pwm"), ("speed", "counts")):
            if getattr(self, a) is not None and getattr(self, b) is not None:
                raise ValueError(f"give either {a} or {b}, not both")
        return self


class Driver(_Model):
    """``driver:``: the PWM duty -> voltage map of the bridge.

    Either ``supply`` (V = duty x supply, the duty a fraction after the column's scale), or the
    measured points ``pwm_points`` -> ``voltage_points`` (interpolated, PCHIP by default).
    """

    supply: float | None = Field(None, gt=0, description="bridge supply [V]: V = duty x supply")
    pwm_points: list[float] | None = Field(None, min_length=2, description="duties of the measured points")
    voltage_points: list[float] | None = Field(None, min_length=2, description="their voltages [V]")
    interpolation: Literal["pchip", "linear"] = "pchip"

    @model_validator(mode="after")
    def _one_map(self):
        points = self.pwm_points is not None or self.voltage_points is not None
        if (self.supply is not None) == points:
            raise ValueError("give either supply or pwm_points with voltage_points")
        if points:
            if self.pwm_points is None or self.voltage_points is None:
                raise ValueError("pwm_points and voltage_points go together")
            if len(self.pwm_points) != len(self.voltage_points):
                raise ValueError("pwm_points and voltage_points must have the same length")
            if any(b <= a for a, b in zip(self.pwm_points, self.pwm_points[1:])):
                raise ValueError("pwm_points must be increasing")
        return self


class Encoder(_Model):
    """``encoder:``: counts per revolution of the shaft whose speed is identified."""

    counts_per_rev: float = Field(..., gt=0, description="counts per shaft revolution (4x a quadrature line count)")


class MotorConstants(_Model):
    """``motor:``: the constants the identification takes as known (seed 001 sec. 2.1).

    K_t always; K_e and R_a unless the current is measured (and the run-downs are open-armature).
    """

    torque_constant: float = Field(..., gt=0, description="K_t [N m/A]")
    back_emf_constant: float | None = Field(None, gt=0, description="K_e [V s/rad]")
    resistance: float | None = Field(None, gt=0, description="armature resistance R_a [ohm]")
    armature_open: bool = Field(True, description="the driver opens the armature at zero voltage (else shorts it)")


class IdentifySettings(_Model):
    """``identification:``: the options of :func:`~wheelsim.identification.robust.identify_recording`."""

    friction: Literal["coulomb", "viscous"] = Field("coulomb", description="coulomb: B w + T_f; viscous: B w only")
    min_dwell: float = Field(0.3, gt=0, description="shortest voltage plateau [s]")
    level_tolerance: float | None = Field(None, gt=0, description="plateau tolerance [V]; default 6 noise std")
    steady_fraction: float = Field(0.5, gt=0, le=1, description="trailing part of a plateau taken as steady")
    run_down_floor: float = Field(0.1, gt=0, lt=1, description="run-down fit stops below this fraction of w_ss")
    bootstrap: int = Field(4000, ge=200, le=200_000, description="bootstrap replicates")
    confidence: float = Field(0.95, gt=0.5, lt=1, description="level of the intervals")
    seed: int = Field(0, ge=0, description="seed of the bootstrap")


class ColumnMap(_Model):
    """The whole map (every section optional)."""

    description: str = ""
    delimiter: str = Field(",", min_length=1, max_length=1, description="CSV field separator")
    columns: Columns = Field(default_factory=Columns)
    driver: Driver | None = None
    encoder: Encoder | None = None
    motor: MotorConstants | None = None
    identification: IdentifySettings = Field(default_factory=IdentifySettings)


def validate_column_map(data, file: str | None = None, lines: LineMap | None = None) -> ColumnMap:
    """Validate a parsed map; errors are :class:`~wheelsim.errors.ConfigError` naming ``file`` and key."""
    return validate_section(ColumnMap, data, file=file, lines=lines)
