"""State and disturbance estimators, each usable on its own and as a loop block.

- :mod:`~wheelsim.estimation.eso`, :mod:`~wheelsim.estimation.eso_design` -- extended-state (GPI / LESO)
  observers and their gains (seed 000);
- :mod:`~wheelsim.estimation.cv_kalman` -- the constant-velocity Kalman filter of a target (seed 000);
- :mod:`~wheelsim.estimation.kalman` -- scalar Kalman and first-order filters (seed 001);
- :mod:`~wheelsim.estimation.odometry` -- wheel odometry and the ideal pose sensor (seed 001);
- :mod:`~wheelsim.estimation.interval` -- guaranteed interval observers (seed 002);
- :mod:`~wheelsim.estimation.ssl4_velocity_kalman`, :mod:`~wheelsim.estimation.vision_tracker` --
  seed 004's on-board velocity filter and the vision tracker.

The compiled kernels stay in their modules.
"""

from .._namespace import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(globals(), {
    "eso": ("ExtendedStateObserver",),
    "eso_design": ("ContinuousObserver", "DiscreteObserver", "observer_gains", "continuous_matrices", "discrete_matrices"),
    "cv_kalman": ("ConstantVelocityKalman", "ConstantVelocityKalmanBlock", "cv_process_noise"),
    "kalman": ("ScalarKalmanFilter", "FirstOrderFilter", "ScalarKalmanBlock", "FirstOrderFilterBlock",
               "scalar_kalman_filter", "first_order_filter", "steady_state_gain", "steady_state_covariance",
               "equivalent_time_constant"),
    "odometry": ("Odometry", "PoseSensor"),
    "interval": ("IntervalObserver", "DesignError", "cooperative_observer", "transformation_observer",
                 "tnl_observer", "bank_observer", "cooperative_gain", "min_width_gain"),
    "ssl4_velocity_kalman": ("SSL4VelocityKalman",),
    "vision_tracker": ("VisionTracker", "VisionTrackerBlock", "VisionPacket", "TrackerSettings"),
})
