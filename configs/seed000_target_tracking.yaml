# Seed 000 sec. 4, Figs. 1-4 and 6: the three-wheel omni robot starts at q = [1; 0; pi/2] and chases a
# target over its ten waypoints, with and without parametric and non-parametric uncertainty; the
# proposed controller (LQR + GPI observer, p = 2). Fig. 6: the observer's disturbance (torque)
# estimate against the true lumped disturbance and the injected torque.
name: seed000_target_tracking
loop: seed000_target_tracking
description: >
  The seed 000 reference robot (REFERENCE_OMNI3, an assumed 10 kg three-wheel omni robot) starts at (1, 0)
  heading pi/2 and follows a target that visits ten waypoints on a closed zig-zag about the origin (radius
  1.0 / 0.8 m, 2 s per leg: one 20 s lap). The reference is a constant-velocity Kalman filter on a 50 Hz
  target sensor; the proposed controller (LQR + GPI observer on the 1 kHz pose measurement, compensated
  law) runs at 1 kHz; RK4 at 1 ms. Four cases: no uncertainty (seed Fig. 4 "outside parametric and
  nonparametric indeterminacy"), parametric only, non-parametric only, both (seed Figs. 2-3); 8 perturbed
  robots each. Fig. 6 is case "both"'s disturbance figure.
notes: >
  "No uncertainty": the nominal robot, exact sensors, no disturbance, contact switching off; the target
  filter still makes the reference (from exact measurements), so what is left is the filter's lag and
  q_d'' = 0. "Parametric": the 8 robots of monte_carlo below (mass, yaw inertia, wheel radius, motor
  resistance and torque constant; the controller keeps the nominal numbers), nothing else. "Non-parametric":
  nominal robot, sensor noise (pose 0.5 mm / 1 mrad at 1 kHz, target 2 mm at 50 Hz), four force/torque pulses
  and the switching contact radius of eq. (7). "Both": all of it. The true lumped disturbance of Fig. 6 is
  f = q'' - G u with q'' from the plant's own kernel at the recorded state and G = M_d^-1 B0 the
  controller's nominal gain: what the observer is meant to estimate (docs/seed000_experiments.md).
  Assumptions as in seed000_comparison.yaml (same robot, path, sensors, events). The controller gains are the
  proposed method's TUNED ones, as the paper shows its figures with its tuned controller: the point at
  lambda = 0.05 mm/W of the comparison's fair tuning (configs/tuned/seed000_fronts.yaml, the same procedure for
  every method; tuned on the nominal robot with noise seed 1000, not on these robots). The seed's figures show no numbers we could compare
  with; the expectations below are ours: bounds from the closed-loop dynamics and orderings between cases.
seed: 3
sim:
  dt: 0.001
  duration: 20.0
  integrator: rk4
  record_period: 0.011         # s: coprime with the 20 ms target corrections (every phase of the cycle is sampled)
robot:
  type: omni3
  preset: reference
  contact_switching: true
  initial_pose: [1.0, 0.0, 1.5707963267948966]
heading_reference: null
control_period: 0.001
target: {center: [0.0, 0.0], radius: 1.0, zigzag: 0.2, leg_time: 2.0, start_angle: 0.0, count: 10}
pose_sensor: {period: 0.001, position_std: 0.0005, heading_std: 0.001}
target_sensor: {period: 0.02, position_std: 0.002}
target_filter: {acceleration_noise: 0.1, noise_model: continuous, initial_velocity_std: 1.0}
disturbance:
  events:
    - {start: 4.0, duration: 1.0, force: [10.0, 0.0], torque: 0.0}
    - {start: 8.0, duration: 1.0, force: [0.0, 0.0], torque: 0.5}
    - {start: 12.0, duration: 1.5, force: [-6.0, 8.0], torque: 0.0}
    - {start: 16.0, duration: 1.0, force: [0.0, -10.0], torque: -0.5}
controllers:
  proposed:
    kind: observer
    note: the proposed GPI (p = 2) + LQR with its TUNED gains, the point at the comparison's reference lambda of the fair procedure (configs/seed000_comparison.yaml, fronts)
    observer: {order: 2, input: pose}
    tuned: {method: proposed, power_weight: 0.05, store: tuned/seed000_fronts.yaml}
cases:
  nominal:
    controller: proposed
    parametric_uncertainty: false
    sensor_noise: false
    disturbance: false
    contact_switching: false
  parametric:
    controller: proposed
    parametric_uncertainty: true
    sensor_noise: false
    disturbance: false
    contact_switching: false
  nonparametric:
    controller: proposed
    parametric_uncertainty: false
    sensor_noise: true
    disturbance: true
    contact_switching: true
  both:
    controller: proposed
    parametric_uncertainty: true
    sensor_noise: true
    disturbance: true
    contact_switching: true
detection: {force_threshold: 5.0, torque_threshold: 0.25, window: 0.1, margin: 0.2}
metrics: {accuracy_threshold: 0.005}
ratios:
  - {numerator: nominal, denominator: both}
  - {numerator: parametric, denominator: both}
monte_carlo:
  runs: 8
  seed: 2024
  perturb:
    robot.mass: {dist: normal, std: 0.10, relative: true}
    robot.yaw_inertia: {dist: normal, std: 0.15, relative: true}
    robot.wheel_radius: {dist: normal, std: 0.02, relative: true}
    robot.motor.resistance: {dist: normal, std: 0.10, relative: true}
    robot.motor.torque_constant: {dist: normal, std: 0.10, relative: true}
expect:
  # The seed's figures show no numbers: the rows below hold its qualitative claims to thresholds of ours
  # (basis paper), and compare the observer's estimate with the true lumped disturbance the plant's own kernel
  # gives (second_method). A by-hand row "within 1 cm of the reference at every sample" was dropped: it
  # compared the model with nothing but our choice.
  - metric: nominal.tracking_rmse
    value: 0.003
    compare: at_most
    basis: paper
    source: seed 000 Fig. 4 (the path followed without indeterminacy; no number, the 3 mm threshold is ours)
    note: Without uncertainty the robot stays within 3 mm RMS of the true target (the target filter's own lag is most of it).
  - metric: both.tracking_rmse
    value: 0.005
    compare: at_most
    basis: paper
    source: seed 000 Figs. 2-3 ("the robot has traversed all the paths" under uncertainty; threshold ours)
    note: With every uncertainty on, still within 5 mm RMS of the true target on all 8 robots' average.
  - metric: nominal_over_both.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    statistic: max
    basis: paper
    source: seed 000 Figs. 2-4 (with against without indeterminacy)
    note: Uncertainty costs accuracy on every robot.
  - metric: parametric_over_both.tracking_rmse_ratio
    value: 1.0
    compare: at_most
    statistic: max
    basis: paper
    source: seed 000 Figs. 2-4
    note: The non-parametric part (noise, pulses, switching) adds to the parametric error on every robot.
  - metric: both.sensitivity
    value: 80.08
    compare: at_least
    basis: paper
    source: seed 000 Table 1 (sensitivity 80.08 %, undefined there; our definition in docs/seed000_experiments.md)
    note: The pulses are detected from the observer's estimate at least as often as the seed reports.
  - metric: both.disturbance_estimate_rmse
    value: 1.0
    compare: at_most
    basis: second_method
    source: the true lumped disturbance f = q'' - G u from the plant's kernel at the recorded state (seed Fig. 6)
    note: The observer's estimate follows the true f (x, y) within 1 m/s^2 RMS despite the 1 kHz noise (0.42 measured).
