"""Identification of a DC motor from a user's own bench recording (``wheelsim identify``).

:mod:`~wheelsim.identification.plateaus` finds the constant levels of a noisy voltage log,
:mod:`~wheelsim.identification.column_map` is the YAML description of a CSV layout,
:mod:`~wheelsim.identification.recording` reads a CSV into arrays,
:mod:`~wheelsim.identification.bootstrap` gives the confidence intervals,
:mod:`~wheelsim.identification.robust` identifies B and J, and
:mod:`~wheelsim.identification.report` writes the report folder.
"""

from .._namespace import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(globals(), {
    "robust": ("identify_recording", "identify_from_recording", "RecordingIdentification", "Estimate",
               "IdentificationError"),
    "recording": ("Recording", "load_recording", "read_column_map"),
    "column_map": ("ColumnMap",),
    "plateaus": ("Plateau", "find_plateaus"),
    "report": ("write_report",),
})
