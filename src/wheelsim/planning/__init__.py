"""References, paths, targets and planners.

The compiled kernels stay in their modules.
"""

from .._namespace import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(globals(), {
    "paths": ("Path", "Line", "Circle", "FigureEight"),
    "delayed": ("Delayed",),
    "setpoints": ("Setpoint",),
    "speed_reference": ("SpeedReference",),
    "targets": ("WaypointTarget", "ten_targets", "SEED000_START_POSE"),
    "target_reference": ("TargetReference",),
    "waypoints": ("WaypointTrajectory", "TrajectoryReference", "PlannerLimits", "plan_waypoints"),
    "disturbance_profile": ("DisturbanceProfile",),
})
