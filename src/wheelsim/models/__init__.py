"""Robot and actuator models: parameter sets with their layouts, and plants for the engine.

- :mod:`~wheelsim.models.motor` -- the DC motor with gearbox (seed 001 eqs. 1-10);
- :mod:`~wheelsim.models.differential` -- the motor-driven differential drive and the unicycle
  (seeds 001 and 002);
- :mod:`~wheelsim.models.omni3`, :mod:`~wheelsim.models.omni3_params`,
  :mod:`~wheelsim.models.omni3_lumped` -- seed 000's three-wheel omni robot;
- :mod:`~wheelsim.models.ssl4`, :mod:`~wheelsim.models.ssl4_params` -- seed 004's four-wheel SSL robot;
- :mod:`~wheelsim.models.motor_identification` -- B and J from bench tests (seed 001 sec. 2.1).

The compiled kernels (``*_rhs``, ``*_deriv``) stay in their modules.
"""

from .._namespace import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(globals(), {
    "motor": ("MOTOR_LAYOUT", "DCMotorParams", "MotorPlant", "BenchMotorPlant", "SEED001_LEFT_MOTOR"),
    "differential": ("DIFFDRIVE_LAYOUT", "DifferentialDriveParams", "DifferentialDrivePlant", "UnicyclePlant",
                     "SEED001_ROBOT", "SEED002_ROBOT", "body_velocity", "wheel_speeds", "point_velocity"),
    "omni3": ("Omni3Plant", "Omni3EventPlant", "DisturbanceEvent"),
    "omni3_params": ("OMNI3_ROBOT_LAYOUT", "Omni3Params", "Omni3Disturbance", "NO_DISTURBANCE", "REFERENCE_OMNI3",
                     "REFERENCE_OMNI3_WITH_FRICTION"),
    "omni3_lumped": ("Omni3LumpedPlant", "LumpedCoefficients", "lumped_coefficients"),
    "ssl4": ("SSL4Plant",),
    "ssl4_params": ("SSL4_LAYOUT", "SSL4Motor", "SSL4Params", "EC45_FLAT_50W", "ERFORCE_ROBOT"),
    "motor_identification": ("MotorIdentification", "identify_motor"),
    "frames": ("wrap_angle", "rotation_2d"),
    "_params": ("ParameterLayout", "Column", "ParameterBoundError"),
})
