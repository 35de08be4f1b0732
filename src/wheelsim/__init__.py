"""wheelsim: simulate, estimate and control wheeled mobile robots; reproduce papers from YAML.

Quick tour::

    from wheelsim.scenario import load_scenario, run_scenario
    outcome = run_scenario(load_scenario("configs/seed001_trajectory_tracking.yaml"))
    outcome.metrics["line.rmse_position_error"]
    outcome.results["line"].plot(["handle_position", "voltage"])
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
