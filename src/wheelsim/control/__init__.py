"""Controllers, each usable on its own and as a loop block.

- :mod:`~wheelsim.control.lqr` -- LQR gains through python-control (seed 000);
- :mod:`~wheelsim.control.disturbance_rejection` -- the compensated LQR law (seed 000 eq. 28);
- :mod:`~wheelsim.control.pi` -- discrete PI with direct-synthesis tuning (seed 001);
- :mod:`~wheelsim.control.kinematic` -- Martins' tanh trajectory controller (seed 001);
- :mod:`~wheelsim.control.kanayama`, :mod:`~wheelsim.control.velocity_compensation` -- seed 002;
- :mod:`~wheelsim.control.feedforward`, :mod:`~wheelsim.control.ssl4_actuation`,
  :mod:`~wheelsim.control.ssl4_state_controller`, :mod:`~wheelsim.control.exact_linearisation` -- seed 004;
- :mod:`~wheelsim.control.open_loop`, :mod:`~wheelsim.control.static_gain` -- generic blocks.

The compiled kernels stay in their modules.
"""

from .._namespace import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(globals(), {
    "lqr": ("lqr_gains", "double_integrator", "double_integrator_gains"),
    "disturbance_rejection": ("DisturbanceRejectionController", "compensated_law"),
    "pi": ("PIController", "direct_synthesis"),
    "kinematic": ("MartinsTanhController", "WheelSpeedReference", "martins_tanh"),
    "kanayama": ("KanayamaController", "kanayama_command", "tracking_error"),
    "velocity_compensation": ("CompensatedVelocityController",),
    "feedforward": ("FeedForwardReference",),
    "ssl4_actuation": ("AccelerationToTorque", "TorqueControl"),
    "ssl4_state_controller": ("VelocityStateController", "place_pi_gains", "phase_margin"),
    "exact_linearisation": ("ExactLinearisationController", "position_gains"),
    "open_loop": ("ConstantVoltage", "BenchCommand", "OpenLoopVelocity"),
    "static_gain": ("StaticGain",),
})
