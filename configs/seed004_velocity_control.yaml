# Seed 004 sec. 3.1 (ER-Force TDP 2012): model-based feed-forward (eq. 3) + state controller
# against feedback-only on the four-wheel SSL robot, compared FAIRLY:
#  - both structures run the same actuator chain: inverse dynamics with the rotor inertia reflected
#    to the wheels (it dominates the effective inertia, ~4.2 kg against the 1.5 kg body), force
#    distribution F_ff (eq. 9), torque control with back-EMF compensation and current feedback
#    (eq. 13, deadbeat k_T), and the same acceleration budget (control.accel_limit);
#  - both use the same sensing: Hall edges on the motor shafts (48 per motor revolution, the EC45
#    flat's 8 pole pairs), and either the encoders alone through their Kalman low-pass (the random
#    walk's steps are the acceleration budget), or the paper's fusion of encoders + gyro +
#    accelerometer (sensing.fusions runs both);
#  - the feedback gains are the same in both, tuned per axis up to the loop's own 45 deg phase
#    margin on that sensing (pole placement of a PI state controller, bandwidth raised until the
#    margin of the sampled loop model reaches 45 deg); a feedback-only controller is built this way
#    by its authors: as fast as its sensing allows;
#  - errors are measured on the TRUE velocity against the command and against the command
#    rate-limited to the budget, never against the 2DOF's internal reference.
# Model mismatch: the true robot at the four corners mass x (1 +- 0.2), k_M and k_EMF x (1 +- 0.1);
# the controllers keep the nominal model. Choices that are ours (not in the paper): K_ff = 40 1/s,
# the budget (4 m/s^2, 40 rad/s^2), IMU noise (MPU-class: 2e-3 rad/s, 0.1 m/s^2 per 1 kHz sample,
# 98 Hz low-pass), the 10 A current limit, the yaw inertia (uniform disc).
# Caveat (measured, docs/seed004_velocity_control.md): the voltage budget is NOT the same for both:
# the 2DOF plans v_d within voltage_fraction x U_max (19.2 V), the feedback-only loop drives up to
# 24 V. Seed 4's random sequence stays inside 19.2 V; of seeds 1-12, the three whose commands leave
# that envelope (7, 8, 11) fail the Hall-sensing claims below.
name: seed004_velocity_control
description: >
  ER-Force SSL robot, velocity control: two-degree-of-freedom (feed-forward + state controller) against
  feedback-only, same actuator chain, budget and sensing, feedback tuned to 45 deg phase margin; nominal
  and four model-mismatch corners; steps, a ramp-and-turn and a random SSL-like command sequence.
loop: seed004_velocity_control
seed: 4
sim:
  dt: 0.001
  duration: 4.0
control:
  period: 0.001
  accel_limit: [4.0, 4.0, 40.0]
  feedforward_gains: [40.0, 40.0, 40.0]
  voltage_fraction: 0.8
  phase_margin: 45.0
sensing:
  fusions: [encoders, encoders_gyro_accel]
  hall_pulses_per_rev: 48
  imu_cutoff: 98.0
  gyro_std: 0.002
  accel_std: 0.1
  kalman_accel_std: 0.1
  kalman_angular_accel_std: 200.0
mismatch:
  mass: 0.2
  motor_constants: 0.1
profiles:
  step_amplitude: [1.5, 2.0, 8.0]
  step_hold: 0.7
  ramp_speed: 2.0
  ramp_turn: 4.0
  random_rate: [50.0, 100.0]
  random_bandwidth: 0.5
  random_scale: [1.0, 1.0, 3.0]
  duration: 4.0
expect:
  - metric: claims.encoders.rotation_rmse_reduction
    value: 0.30
    compare: at_least
    source: "issue 11: feasibility study of this set-up (Hall sensing)"
  - metric: claims.encoders.translation_rmse_reduction
    value: 0.20
    compare: at_least
    source: "issue 11: feasibility study of this set-up (Hall sensing)"
  - metric: claims.encoders.worst_corner_ratio
    value: 1.0
    compare: at_most
    source: "issue 11: at the worst corner feed-forward no worse on any axis"
  - metric: claims.encoders_gyro_accel.rotation_rmse_reduction
    value: 0.0
    compare: at_most
    source: "ours: where feed-forward does not help (docs/seed004_velocity_control.md)"
    note: "with the accelerometer and gyro the feedback reaches beyond the reference model's bandwidth"
