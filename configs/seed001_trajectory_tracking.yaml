# Seed 001 (COB-2021-2068), Fig. 5: the differential-drive robot follows a straight line and a
# circle; PI speed loops per wheel tuned by direct synthesis (eqs. 13-16, corrected), the Martins
# tanh trajectory controller (eq. 20) outside them, odometry from Hall-pulse encoders.
name: seed001_trajectory_tracking
loop: tracking
description: >
  Seed 001 robot (18.5 kg, 1:64 gear, r = 0.061 m, d = 0.63 m) tracking a 2 m straight line and a
  0.5 m circle with the point h 0.1 m ahead of the axle. Inner PI speed loops at 50 ms tuned by
  direct synthesis on the loaded wheel; trajectory controller at 50 ms on the robot's own odometry.
notes: >
  Motor constants are the effective ones that reproduce seed 001 Table 1 (REFERENCES.md); they
  fix k = 1.87 (rad/s)/V and T = 0.62 s of the suspended motor but not the absolute torque scale.
  With the robot's 18.5 kg reflected to the wheels the loaded time constant is about 14.5 s and
  the top acceleration about 0.09 m/s^2, so the references use 0.1 m/s and a 0.05 m/s^2 ramp.
  The yaw inertia (1.31 kg m^2) is an assumption (uniform 0.7 m x 0.6 m slab). The 50 ms
  encoder window gives a speed quantum of 2 pi / (6 * 64 * 0.05) = 0.33 rad/s at the wheel.
seed: 1
sim:
  dt: 0.001                 # plant step [s], RK4
  duration: 30.0
  integrator: rk4
  record_period: 0.01
  divergence_bound: 1.0e6
robot:
  type: differential_drive
  preset: seed001           # every key left out comes from the preset
  initial_pose: [0.0, 0.0, 0.0]
encoder:
  type: hall
  period: 0.05
  pulses_per_rev: 6         # seed 001 sec. 1.1: 6-pole magnet on the motor shaft
speed_controller:
  type: pi
  period: 0.05
  tuning: direct_synthesis
  tuning_plant: loaded      # wheel inertia + half the body mass reflected (straight-line motion)
  closed_loop_time_constant: 1.0
  anti_windup: true
trajectory_controller:
  type: martins_tanh
  period: 0.05
  handle_distance: 0.1      # a [m]
  gains: [1.0, 1.0]         # k_x, k_y [1/s]
  saturation: [0.1, 0.1]    # l_x, l_y [m/s]
  pose_source: odometry
cases:
  line:
    reference: {type: line, start: [0.1, 0.0], end: [2.1, 0.0], speed: 0.1, acceleration: 0.05}
    duration: 30.0
  circle:
    reference: {type: circle, center: [0.1, 0.5], radius: 0.5, speed: 0.1, phase: -1.5707963267948966}
    duration: 35.0
expect:
  # Issue 9 audit: was "<= 0.04 m (seed 001 Table 3's 2 %)", 27x looser than this nominal robot can miss.
  - metric: line.final_displacement_error
    value: 0.0
    tolerance: 0.003
    basis: closed_form
    source: "nominal robot: odometry = truth up to the Hall quantum, 2 pi r / 384 = 1.0 mm per pulse"
    note: >
      With no unseen radius or slip error the controller, which drives the odometry's h to the line's
      end, leaves the true travelled displacement within a few Hall pulses of the intended 2 m (ours
      1.4 mm). The seed's 0.59-1.55 % come from errors its odometry could not see (seed001_displacement_tests).
tuning:
  # `wheelsim tune configs/seed001_trajectory_tracking.yaml`: the PI speed loops' closed-loop time
  # constant and the Martins controller's gains and saturation, for the summed tracking RMSE of
  # the two cases plus a small weight on the motor effort (V^2 s). One robot (no Monte Carlo):
  # the noise-free nominal robot. The start is the values above; see docs/tuning.md.
  parameters:
    speed_controller.closed_loop_time_constant: {low: 0.2, high: 5.0, scale: log}
    trajectory_controller.gains: {low: 0.2, high: 5.0, scale: log}
    trajectory_controller.saturation: {low: [0.05, 0.05], high: [0.3, 0.3]}
  cost:
    line.rmse_position_error: 1.0
    circle.rmse_position_error: 1.0
    line.control_effort: 1.0e-5
    circle.control_effort: 1.0e-5
  optimiser: differential_evolution
  budget: 80
  population: 8
  seed: 0
