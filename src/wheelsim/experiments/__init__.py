"""Experiments that are not a plain closed loop, one module each.

Each module holds the experiment's computations as library functions, its YAML schema ``Config``
(a :class:`~wheelsim.scenario.schema.CommonConfig`) and its ``Loop`` (the runner protocol of
:class:`wheelsim.scenario.runner.Loop`); :mod:`wheelsim.scenario.loops` registers them by name.
"""
