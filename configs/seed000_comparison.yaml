# Seed 000 sec. 4, Fig. 5 and Tables 1-2: three controllers on the SAME seeded Monte Carlo batch of
# 50 perturbed robots with the same sensor noise: (a) LQR + GPI observer ("proposed"), (b) LQR + LESO
# with textbook gains, (c) the reference "LKF" method (Kalman filter on the pose, no disturbance
# estimate). Plus four ablation cases that say WHERE the difference comes from.
name: seed000_comparison
loop: seed000_target_tracking
description: >
  The seed 000 reference robot (REFERENCE_OMNI3, an assumed 10 kg three-wheel omni robot, docs/omni3_model.md)
  starts at q = [1; 0; pi/2] and chases a target that visits ten waypoints on a closed zig-zag about the
  origin (radius 1.0 / 0.8 m, 2 s per leg, one 20 s lap, 0.21-0.36 m/s). A 50 Hz target sensor (2 mm noise)
  feeds a constant-velocity Kalman filter whose estimate is the reference q_d (q_d'' = 0); a 1 kHz pose
  sensor (0.5 mm, 1 mrad noise) feeds the observer; RK4 at 1 ms; every block at 1 kHz but the target
  sensor. Uncertainty in every case: 50 robots with perturbed mass, yaw inertia, wheel radius and motor
  constants (the controllers use the nominal robot), switching contact radius (seed 000 eq. 7), sensor noise
  and four force/torque pulses. Every case has the same robots and the same noise streams.
notes: >
  FINDINGS (docs/seed000_experiments.md has the numbers). (0) (a) uses the bat-tuned gains of
  configs/tuned/seed000_gains.yaml (tuned on other robots and noise, seed 1000); with them the LESO at the same
  gains (leso_tuned) is 17 % worse than the GPI on every robot: the tuner chose a low omega_0 on x and y where
  the observer order matters. (1) With the earlier HAND-CHOSEN gains (cases *_hand) the ordering holds too,
  but there what makes (a) better than (b) is its higher LQR bandwidth (omega_n = 25 rad/s against Bryson's
  14 rad/s), not the observer order: gpi_textbook (p = 2 with (b)'s gains) and leso_hand (p = 1 with the hand
  gains) land next to (b) and proposed_hand respectively. The error is
  dominated by the reference: q_d'' = 0 from the constant-velocity target filter leaves e ~ p_T''/K_p, so the
  stiffer loop wins; the GPI's extra order buys little because the lumped disturbance here is nearly
  piecewise constant (damping, pulses) and its ramps are slow. (2) With the observer watching the tracking error
  e = q - q_d (seed 000 eq. 28 literally, cases *_error) the LESO with TEXTBOOK gains is the best controller of
  all: it also estimates the target's acceleration, which the pose observer cannot see; the GPI, one order
  higher, reads the 50 Hz jumps of the filtered reference as disturbance and does worse than the LESO.
  So the seed's claim "tuned LQR + observer beats LESO" holds only with the observer on the pose; with the
  seed's own error observer it reverses, and the expectations below assert both. (3) The LKF baseline has no
  disturbance estimate: the motors' back-EMF damping alone (about 2.8 s^-1 times the speed, 0.9 m/s^2 at
  0.3 m/s) leaves a steady error f/K_p of several mm, and each 10 N pulse another 5 mm.
  ASSUMPTIONS, ours, none from the seed: the robot (REFERENCE_OMNI3), the path geometry and timing, the sensor
  rates and noise levels, the perturbation spreads, the events. The target filter's sigma_a = 0.1 m/s^1.5 was
  picked near the minimum of the filter's own position error on a grid 0.05-0.3 (1.8 mm, flat between 0.05
  and 0.1); it is the same for every controller. The hand-chosen weights and omega_0 (proposed_hand,
  and the bat tuning's starting point) came from a coarse grid over omega_n, zeta and omega_0 on 8 robots of
  another seed (1000). The baseline (b) is
  Bryson's rule with limits written down before any run (1 cm, 0.1 m/s, 2 m/s^2 for x and y; 0.02 rad,
  0.2 rad/s, 5 rad/s^2 for theta; 2 m/s^2 is about half of what the motors give at rest) and omega_0 = 4 sqrt(K_p),
  the middle of the 3-5x rule (Gao 2003). (c) uses (b)'s LQR and a discrete white-acceleration Kalman filter
  with sigma_a = Bryson's a_max (Bar-Shalom's 0.5-1 a_max rule), sigma_z = the pose sensor's stds.
  The seed's Table 1 numbers are not reproducible: it defines neither the metrics nor the path, and its PSNR
  (9.93 dB) below its SNR (56.06 dB) is impossible for any definition where the peak bounds the signal.
seed: 7
sim:
  dt: 0.001
  duration: 20.0
  integrator: rk4
  record_period: 0.019         # s: 19 steps, coprime with the 20 ms target corrections, so the 1053 samples per
                               # run see every phase of the correction cycle (a 10 or 20 ms record would sample the
                               # voltage right at the corrections and bias the power); keeps the run folder near 100 MB
robot:
  type: omni3
  preset: reference
  contact_switching: true
  initial_pose: [1.0, 0.0, 1.5707963267948966]
heading_reference: null          # the start heading pi/2, held
control_period: 0.001
target:
  center: [0.0, 0.0]
  radius: 1.0
  zigzag: 0.2
  leg_time: 2.0
  start_angle: 0.0
  count: 10
pose_sensor:
  period: 0.001
  position_std: 0.0005
  heading_std: 0.001
target_sensor:
  period: 0.02
  position_std: 0.002
target_filter:
  acceleration_noise: 0.1
  noise_model: continuous
  initial_velocity_std: 1.0
disturbance:
  events:
    - {start: 4.0, duration: 1.0, force: [10.0, 0.0], torque: 0.0}
    - {start: 8.0, duration: 1.0, force: [0.0, 0.0], torque: 0.5}
    - {start: 12.0, duration: 1.5, force: [-6.0, 8.0], torque: 0.0}
    - {start: 16.0, duration: 1.0, force: [0.0, -10.0], torque: -0.5}
controllers:
  proposed:
    kind: observer
    note: BAT-TUNED by configs/seed000_bat_tuning.yaml (started from proposed_hand's gains)
    observer: {order: 2, input: pose}
    gains_file: tuned/seed000_gains.yaml   # q_p, q_d, r, omega0 per channel, written by the bat tuning
  proposed_hand:
    kind: observer
    note: ablation - (a) with its earlier HAND-CHOSEN gains, omega_n = 25 rad/s, zeta = 0.8 (q_p / r = omega_n^4, q_d / r = omega_n^2 (4 zeta^2 - 2)), omega_0 = 40 rad/s
    lqr: {method: weights, q_p: [390625.0, 390625.0, 390625.0], q_d: [350.0, 350.0, 350.0], r: [1.0, 1.0, 1.0]}
    observer: {order: 2, bandwidth: [40.0, 40.0, 40.0], input: pose}
  leso:
    kind: observer
    note: Bryson's rule; omega_0 = 4 x the closed-loop natural frequency sqrt(K_p)
    lqr: {method: bryson, max_error: [0.01, 0.01, 0.02], max_rate: [0.1, 0.1, 0.2], max_acceleration: [2.0, 2.0, 5.0]}
    observer: {order: 1, bandwidth_factor: 4.0, input: pose}
  lkf:
    kind: lkf
    note: the LQR of leso; constant-velocity Kalman filter on the measured pose; no disturbance estimate
    lqr: {method: bryson, max_error: [0.01, 0.01, 0.02], max_rate: [0.1, 0.1, 0.2], max_acceleration: [2.0, 2.0, 5.0]}
    kalman: {acceleration_noise: [2.0, 2.0, 5.0], noise_model: discrete, measurement_std: null}
  gpi_textbook:
    kind: observer
    note: ablation - the GPI observer (p = 2) with leso's gains and omega_0 rule
    lqr: {method: bryson, max_error: [0.01, 0.01, 0.02], max_rate: [0.1, 0.1, 0.2], max_acceleration: [2.0, 2.0, 5.0]}
    observer: {order: 2, bandwidth_factor: 4.0, input: pose}
  leso_tuned:
    kind: observer
    note: ablation - the LESO (p = 1) with proposed's (bat-tuned) gains and omega_0
    observer: {order: 1, input: pose}
    gains_file: tuned/seed000_gains.yaml   # the same gains as proposed
  leso_hand:
    kind: observer
    note: ablation - the LESO (p = 1) with proposed_hand's gains and omega_0
    lqr: {method: weights, q_p: [390625.0, 390625.0, 390625.0], q_d: [350.0, 350.0, 350.0], r: [1.0, 1.0, 1.0]}
    observer: {order: 1, bandwidth: [40.0, 40.0, 40.0], input: pose}
  proposed_error:
    kind: observer
    note: ablation - proposed with the observer on e = q - q_d (seed 000 eq. 28 as printed)
    lqr: {method: weights, q_p: [390625.0, 390625.0, 390625.0], q_d: [350.0, 350.0, 350.0], r: [1.0, 1.0, 1.0]}
    observer: {order: 2, bandwidth: [40.0, 40.0, 40.0], input: error}
  leso_error:
    kind: observer
    note: ablation - leso with the observer on e = q - q_d
    lqr: {method: bryson, max_error: [0.01, 0.01, 0.02], max_rate: [0.1, 0.1, 0.2], max_acceleration: [2.0, 2.0, 5.0]}
    observer: {order: 1, bandwidth_factor: 4.0, input: error}
cases:
  proposed: {controller: proposed}
  leso: {controller: leso}
  lkf: {controller: lkf}
  gpi_textbook: {controller: gpi_textbook}
  leso_tuned: {controller: leso_tuned}
  proposed_hand: {controller: proposed_hand}
  leso_hand: {controller: leso_hand}
  proposed_error: {controller: proposed_error}
  leso_error: {controller: leso_error}
detection:
  force_threshold: 5.0          # N: half the smallest force pulse
  torque_threshold: 0.25        # N m: half the torque pulse
  window: 0.1                   # s: causal mean of the estimate before thresholding (5 recorded samples, 95 ms)
  margin: 0.2                   # s not scored after each event edge: the window plus the observer's settling
metrics:
  accuracy_threshold: 0.005     # m
figures:
  cases: [proposed, leso, lkf]  # per-case figures for the three controllers; comparison.png shows every case
ratios:
  - {numerator: proposed, denominator: leso}
  - {numerator: leso, denominator: lkf}
  - {numerator: gpi_textbook, denominator: leso}
  - {numerator: leso_tuned, denominator: proposed}
  - {numerator: proposed_hand, denominator: leso}
  - {numerator: leso_hand, denominator: proposed_hand}
  - {numerator: proposed_error, denominator: leso_error}
monte_carlo:
  runs: 50
  seed: 2024
  perturb:
    robot.mass: {dist: normal, std: 0.10, relative: true}
    robot.yaw_inertia: {dist: normal, std: 0.15, relative: true}
    robot.wheel_radius: {dist: normal, std: 0.02, relative: true}
    robot.motor.resistance: {dist: normal, std: 0.10, relative: true}
    robot.motor.torque_constant: {dist: normal, std: 0.10, relative: true}
expect:
  - metric: proposed_over_leso.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    source: seed 000 sec. 4, Fig. 5 ("improvement ... relative to ... the LESO method")
    note: (a) < (b), per run on the same robots and noise, averaged over the 50 runs.
  - metric: leso_over_lkf.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    source: seed 000 sec. 4, Fig. 5 (the LKF reference method is the worst)
    note: (b) < (c).
  - metric: leso_over_lkf.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    statistic: max
    source: seed 000 sec. 4, Fig. 5
    note: Without a disturbance estimate the LKF is worse on every one of the 50 robots.
  - metric: leso_tuned_over_proposed.tracking_rmse_ratio
    value: 1.0
    compare: at_least
    source: ablation (ours)
    note: FINDING - with the bat-tuned gains (low omega_0 on x, y) the LESO is worse than the GPI on every robot.
  - metric: proposed_hand_over_leso.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    source: ablation (ours)
    note: the hand-chosen gains beat the textbook LESO as well
  - metric: leso_hand_over_proposed_hand.tracking_rmse_ratio
    value: 1.0
    tolerance: 0.05
    source: ablation (ours)
    note: FINDING - with the hand-chosen gains the LESO does as well as the GPI within 5 %; there the edge is the gains.
  - metric: proposed_error_over_leso_error.tracking_rmse_ratio
    value: 1.0
    compare: at_least
    source: ablation (ours)
    note: FINDING - with the observer on the tracking error (seed eq. 28 as printed) the ordering (a) < (b) reverses.
output:
  timeseries_runs: 8           # the run folder keeps the series of the first 8 robots (all 50 would be ~100 MB);
                               # metrics.json and the tables cover all 50
