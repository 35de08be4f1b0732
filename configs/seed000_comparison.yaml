# Seed 000 sec. 4, Fig. 5 and Tables 1-2, made FAIR (issue 9): (a) LQR + GPI observer ("proposed"), (b) LQR + LESO,
# (c) the reference "LKF" method (Kalman filter on the pose, no disturbance estimate), and (a), (b) with the
# observer on the tracking error (eq. 28), each TUNED BY THE SAME PROCEDURE for several power weights (fronts:),
# then evaluated on the SAME 50 perturbed robots with the same sensor noise; accuracy against power, matched pairs.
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
  FAIR COMPARISON (issue 9; docs/seed000_fair_comparison.md has the numbers). Every method - GPI (p = 2) and LESO
  (p = 1) with the observer on the pose, the same two with the observer on the tracking error (seed 000 eq. 28),
  and the LKF (its LQR and its sigma_a) - is tuned by the SAME procedure (fronts: bat, 30 x 61 evaluations, seed 0,
  nominal robot, noise seed 1000, 10 s) for six power weights lambda in J = RMSE [mm] + lambda x power [W], and
  every tuned gain set is evaluated on the 50 robots and the noise below (seeds 2024 / 7), none seen by the tuner.
  The cases proposed, leso, lkf, proposed_error, leso_error are the points at the reference lambda = 0.05 mm/W.
  RESULT: the proposed GPI on the pose wins, but narrowly: at its power (7.9 W) the LESO's front gives 2.53 mm
  against its 2.46 mm (2.6 %), and at equal RMSE the LESO needs 9.3 W (18 % more; read on straight chords between
  the lambda points, which favour the proposed method a little: a monotone cubic gives 2.4 % and 16 % more). The error wiring of eq. 28
  gives an 8 % higher RMSE than the pose wiring at equal power for both orders; the LKF, without a disturbance
  estimate, 63 % higher, and it needs six times the power for the proposed RMSE. Differential evolution at the
  same budget (fronts.optimiser) gives the same ratios for proposed / LESO (0.974, 0.844). The earlier headline (proposed 0.67 x
  the LESO's RMSE) compared a bat-tuned controller with an untuned textbook one: the untuned designs are kept as
  leso_textbook and lkf_textbook, and the old hand-chosen GPI as proposed_hand (the bat tuning's start).
  The error is dominated by the reference: q_d'' = 0 from the constant-velocity target filter leaves e ~ p_T''/K_p,
  and the target filter's own error (1.87 mm) is a floor under every controller.
  ASSUMPTIONS, ours, none from the seed: the robot (REFERENCE_OMNI3), the path geometry and timing, the sensor
  rates and noise levels, the perturbation spreads, the events, the cost and its lambdas, the search box. The target
  filter's sigma_a = 0.1 m/s^1.5 was picked near the minimum of the filter's own position error on a grid 0.05-0.3
  (1.8 mm, flat between 0.05 and 0.1); it is the same for every controller. leso_textbook is Bryson's rule with
  limits written down before any run (1 cm, 0.1 m/s, 2 m/s^2 for x and y; 0.02 rad, 0.2 rad/s, 5 rad/s^2 for theta)
  and omega_0 = 4 sqrt(K_p) (Gao 2003's 3-5x rule); lkf_textbook uses that LQR and sigma_a = Bryson's a_max
  (Bar-Shalom's 0.5-1 a_max rule), sigma_z = the pose sensor's stds.
  The seed's Table 1 numbers are not reproducible: it defines neither the metrics nor the path, and its PSNR
  (9.93 dB) below its SNR (56.06 dB) is impossible for any definition where the peak bounds the signal. Its Table 2
  rows are other authors' accuracies on other experiments: printed as literature, not reproduced.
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
  # ---- the fair comparison: every method TUNED ALIKE (fronts: below), at the reference power weight
  proposed:
    kind: observer
    note: GPI (p = 2) on the pose + LQR, tuned by fronts (bat, 30 x 61, lambda = fronts.reference_power_weight)
    observer: {order: 2, input: pose}
    tuned: {method: proposed}
  leso:
    kind: observer
    note: LESO (p = 1) on the pose + LQR, tuned by the same procedure
    observer: {order: 1, input: pose}
    tuned: {method: leso}
  lkf:
    kind: lkf
    note: constant-velocity Kalman filter on the pose + LQR, no disturbance estimate; LQR and sigma_a tuned by the same procedure
    kalman: {noise_model: discrete, measurement_std: null}
    tuned: {method: lkf}
  proposed_error:
    kind: observer
    note: GPI (p = 2) on the tracking error e = q - q_d (seed 000 eq. 28 as printed), tuned by the same procedure
    observer: {order: 2, input: error}
    tuned: {method: proposed_error}
  leso_error:
    kind: observer
    note: LESO (p = 1) on the tracking error, tuned by the same procedure
    observer: {order: 1, input: error}
    tuned: {method: leso_error}
  # ---- untuned designs, for reference (what the earlier comparison pitted against the tuned GPI)
  leso_textbook:
    kind: observer
    note: Bryson's rule; omega_0 = 4 x the closed-loop natural frequency sqrt(K_p) (Gao 2003's 3-5x rule)
    lqr: {method: bryson, max_error: [0.01, 0.01, 0.02], max_rate: [0.1, 0.1, 0.2], max_acceleration: [2.0, 2.0, 5.0]}
    observer: {order: 1, bandwidth_factor: 4.0, input: pose}
  lkf_textbook:
    kind: lkf
    note: the LQR of leso_textbook; sigma_a = Bryson's a_max (Bar-Shalom's 0.5-1 a_max rule)
    lqr: {method: bryson, max_error: [0.01, 0.01, 0.02], max_rate: [0.1, 0.1, 0.2], max_acceleration: [2.0, 2.0, 5.0]}
    kalman: {acceleration_noise: [2.0, 2.0, 5.0], noise_model: discrete, measurement_std: null}
  proposed_hand:
    kind: observer
    note: the GPI with the earlier HAND-CHOSEN gains, omega_n = 25 rad/s, zeta = 0.8 (q_p / r = omega_n^4, q_d / r = omega_n^2 (4 zeta^2 - 2)), omega_0 = 40 rad/s; the start of configs/seed000_bat_tuning.yaml
    lqr: {method: weights, q_p: [390625.0, 390625.0, 390625.0], q_d: [350.0, 350.0, 350.0], r: [1.0, 1.0, 1.0]}
    observer: {order: 2, bandwidth: [40.0, 40.0, 40.0], input: pose}
cases:
  proposed: {controller: proposed}
  leso: {controller: leso}
  lkf: {controller: lkf}
  proposed_error: {controller: proposed_error}
  leso_error: {controller: leso_error}
  leso_textbook: {controller: leso_textbook}
  lkf_textbook: {controller: lkf_textbook}
  proposed_hand: {controller: proposed_hand}
fronts:
  # Every method tuned ALIKE (experiments/seed000_fronts.py): the same optimiser, budget, population and seed,
  # the same cost J = RMSE [mm] + lambda x mean power [W] per run, the same tuning robot (nominal), noise and
  # horizon (the overrides: 10 s, seeds 1000, NOT the 50 robots and noise below), the same log10 box; no method
  # gets a starting point. Then every tuned gain set is evaluated on this config's 50 robots and noise.
  store: tuned/seed000_fronts.yaml    # loaded when its fingerprint matches this procedure, else tuned (and
                                      # written there only with --write-tuned; always fronts.yaml in the run folder)
  optimiser: bat                      # the paper's; differential_evolution or cmaes at the same budget
  population: 30
  budget: 1830                        # 30 x 61: the bat's initial population and 60 iterations
  seed: 0
  power_weights: [0.0, 0.02, 0.05, 0.1, 0.3, 1.0]   # lambda [mm/W]: from accuracy only to power dominating
  reference_power_weight: 0.05
  reference_method: proposed
  case: proposed                      # its uncertainty switches (P, N, D, contact switching all on)
  tuning_overrides: ["sim.duration=10", "monte_carlo.seed=1000", "seed=1000"]
  robots_per_candidate: 1
  bounds:
    q_p: [1.0e3, 1.0e7]
    q_d: [1.0, 1.0e4]
    omega0: [10.0, 300.0]
    acceleration_noise: [0.1, 1000.0]
  methods:
    proposed: {kind: observer, order: 2, input: pose, label: "GPI p=2 (pose)"}
    leso: {kind: observer, order: 1, input: pose, label: "LESO p=1 (pose)"}
    lkf: {kind: lkf, noise_model: discrete, label: "LKF (pose)"}
    proposed_error: {kind: observer, order: 2, input: error, label: "GPI p=2 (error, eq. 28)"}
    leso_error: {kind: observer, order: 1, input: error, label: "LESO p=1 (error, eq. 28)"}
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
  - {numerator: proposed_error, denominator: leso_error}
  - {numerator: proposed, denominator: proposed_hand}
  - {numerator: leso_textbook, denominator: lkf_textbook}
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
  # Every row compares one method's measured output with another's on the same robots and noise: the paper's
  # claims (basis: paper) and our own wiring question (second_method: a second design of the same estimator).
  # The matched pairs come from the fronts (fronts_table); "<m>_vs_proposed.rmse_ratio_at_equal_power" is
  # proposed's RMSE over m's RMSE read off m's front at proposed's power (< 1: proposed is more accurate).
  - metric: leso_vs_proposed.rmse_ratio_at_equal_power
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 000 sec. 4, Fig. 5 (the proposed method improves on the LESO method)
    note: FAIR (both tuned alike) - at equal power the GPI is more accurate than the LESO, by 2.6 % at the reference lambda.
  - metric: leso_vs_proposed.rmse_ratio_at_equal_power
    value: 0.9
    compare: at_least
    basis: second_method
    source: ours (the fair fronts)
    note: FINDING - but by less than 10 %; untuned, the LESO's Bryson gains made the gap look like 33 % (leso_textbook).
  - metric: leso_vs_proposed.power_ratio_at_equal_rmse
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 000 sec. 4, Fig. 5
    note: at equal RMSE the GPI needs less power than the LESO (7.9 W against 9.3 W at the reference point).
  - metric: lkf_vs_proposed.rmse_ratio_at_equal_power
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 000 sec. 4, Fig. 5 (the LKF reference method is the worst)
    note: tuned alike (LQR and sigma_a), the LKF without a disturbance estimate stays well behind at equal power.
  - metric: leso_over_lkf.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    statistic: max
    basis: paper
    source: seed 000 sec. 4, Fig. 5
    note: tuned LESO better than tuned LKF on every one of the 50 robots (the LKF also draws about twice the power).
  - metric: leso_textbook_over_lkf_textbook.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    statistic: max
    basis: paper
    source: seed 000 sec. 4, Fig. 5
    note: with the textbook designs (Bryson's LQR for both) the LESO beats the LKF on every robot as well.
  - metric: leso_error_vs_proposed.rmse_ratio_at_equal_power
    value: 1.0
    compare: at_most
    basis: second_method
    source: ours (seed 000 eq. 28 puts the observer on the tracking error; the pose wiring is the second design)
    note: FINDING - tuned alike, the pose observer beats the error observer of eq. 28 at equal power (LESO on e shown).
  - metric: proposed_error_vs_proposed.rmse_ratio_at_equal_power
    value: 1.0
    compare: at_most
    basis: second_method
    source: ours
    note: and the GPI on the error as well.
  - metric: proposed_over_proposed_hand.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 000 sec. 4 (the bat-tuned controller); robots and noise the tuner never saw
    note: the tuned GPI is at least as accurate as the hand-chosen one on these 50 robots, at 7.9 W against 12.4 W.
output:
  timeseries_runs: 8           # the run folder keeps the series of the first 8 robots (all 50 would be ~100 MB);
                               # metrics.json and the tables cover all 50
