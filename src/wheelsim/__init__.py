"""wheelsim: simulate, estimate and control wheeled mobile robots; reproduce papers from YAML.

Quick tour::

    from wheelsim import load_scenario, run_scenario
    outcome = run_scenario(load_scenario("configs/seed001_trajectory_tracking.yaml"))
    outcome.metrics["line.rmse_position_error"]
    outcome.results["line"].plot(["handle_position", "voltage"])

The subpackages are the library's namespaces: :mod:`wheelsim.models`, :mod:`wheelsim.sensors`,
:mod:`wheelsim.estimation`, :mod:`wheelsim.control`, :mod:`wheelsim.planning`,
:mod:`wheelsim.identification`, :mod:`wheelsim.tuning`, :mod:`wheelsim.sim` (the engine) and
:mod:`wheelsim.scenario` (YAML). The names below are imported on first use.
"""

from ._namespace import lazy_exports

__version__ = "0.1.0"

_all, __getattr__, __dir__ = lazy_exports(globals(), {
    "sim": ("Simulator", "Result", "SignalSpec"),
    "scenario": ("load_scenario", "run_scenario", "scenario_from_dict"),
    "errors": ("ConfigError", "ModelError"),
})
__all__ = ["__version__", *_all]
del _all
