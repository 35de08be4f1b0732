"""Identification of a DC motor from a user's own bench recording (``wheelsim identify``).

:mod:`~wheelsim.identification.plateaus` finds the constant levels of a noisy voltage log,
:mod:`~wheelsim.identification.column_map` is the YAML description of a CSV layout,
:mod:`~wheelsim.identification.recording` reads a CSV into arrays,
:mod:`~wheelsim.identification.bootstrap` gives the confidence intervals,
:mod:`~wheelsim.identification.robust` identifies B and J, and
:mod:`~wheelsim.identification.report` writes the report folder.
"""
