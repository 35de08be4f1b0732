# Seed 004 sec. 2 (ER-Force TDP 2012): the robot drives the waypoint path of seed004_waypoints.yaml
# with the position controller fed by the tracker of late, lossy vision. Two cameras, unsynchronised:
# camera 0 every 17 ms (~59 Hz) from t = 0 with 30 ms + U(0, 10 ms) latency, camera 1 every 16 ms
# (~62 Hz) from 5 ms with 15 ms + U(0, 20 ms): the faster camera's packets often overtake the slower
# one's, so packets arrive out of capture order. ("60 Hz" is not a whole number of 1 ms plant steps.)
# Noise per camera: 4 mm / 0.01 rad (ER-Force's R) and 6 mm / 0.015 rad; 5 % of detections lost at
# random; the robot lost by every camera in two windows, 0.3 s and 0.4 s, both in curves at ~2 m/s.
# That is a stress test, longer than SSL usually sees: overhead cameras do not lose a robot's top
# marker behind other robots (the paper's occlusion example is the ball); pattern or lighting
# failures last a few frames. Measured: windows up to 0.2 s cost the path nothing; these two do
# with the paper's prediction fed back (case paper_prediction), not with the shipped pose (below)
# (docs/seed004_tracking.md). Kept because the issue asks for tracking through occlusions.
# The tracker: ER-Force's settings (sigma_a = 4 m/s^2, sigma_phi = 10 rad/s^2, R = diag(0.004^2,
# 0.004^2, 0.01^2) unless the packet says otherwise, 1 s timeout) in a 125 Hz loop (the paper's
# 120 Hz is not a whole number of 1 ms plant steps; the exact 120 Hz / 60 Hz rates need a 1/3000 s
# plant step and were measured once, every check holding: docs/seed004_tracking.md, "Timing"); late packets re-filtered from a 24-measurement
# history, compared with dropping them. process_noise: discrete, because that is how ER-Force's
# tracker turns sigma into Q (robotics-erlangen/framework, tracking/robotfilter.cpp: G = (dt^2/2,
# dt) sigma, Q = G G^T); the continuous white-noise reading (spectral density sigma^2) puts sigma^2 dt
# instead of sigma^2 dt^2 on the velocity, 60-125x more at these 8-16 ms steps.
# Position control (eqs. 14-18): the velocity in eq. (18) and in the k_d term is eq. (14)'s velocity
# state run on the commands sent (position.linearise / damp: model), the tracker's pose is the
# feedback. Why: with the tracker's velocity there, eq. (18) weights it by 1 in the command, and a
# 15-40 ms old, noisy velocity moves the robot 0.2 m off the plan (measured, with every other choice
# the same: docs/seed004_tracking.md); the paper does not say where v_G comes from. The gains and
# feed-forward (a_ref, v_ref of the plan) are seed004_waypoints'.
# The pose fed back (position.predict: model, NOT in the 2012 paper, optional): the tracker's pose at
# its last fused capture moved on to now by the integral of that model velocity, instead of the
# tracker's constant-velocity prediction. The tracker itself is the paper's; ER-Force's later
# tracker predicts with its radio commands likewise. Why: in the 0.3-0.4 s blackouts the straight-
# line prediction is 0.23-0.34 m off in the curves and the controller steered by it (worst run 0.12 m
# off the plan); the loop with the paper's prediction still runs, as case paper_prediction.
# "Stays on the path" as a number: in every one of the 16 runs the largest distance from the planned
# position at most the robot radius (0.089 m, REFERENCES.md: the plan never leaves the robot's
# footprint), and every waypoint passed within 5 cm, in order. With the paper's prediction only the
# mean over the runs of that largest distance stays within the robot radius (0.069 m; worst run
# 0.116 m): the "stays on the path" claim holds in every run ONLY with the command-aided pose that is
# not in the 2012 paper; with the paper's prediction it holds on average (docs/seed004_tracking.md).
name: seed004_tracking
description: >
  ER-Force SSL robot on the six-waypoint path with the position loop closed through simulated
  SSL-Vision (two unsynchronised cameras, latency with jitter, losses, occlusions, out-of-order
  packets) and the Kalman tracker; late packets re-filtered against dropped.
loop: seed004_tracking
seed: 4
monte_carlo:
  runs: 16   # each run its own camera noise, losses and latencies; the expectations say which statistic
sim:
  dt: 0.001
  duration: 8.0
planner:
  start: [0.0, 0.0]
  start_orientation: 0.0
  waypoints: [[1.0, 0.5], [2.0, 1.5], [1.5, 2.5], [0.0, 2.0], [-1.0, 1.0], [0.0, 0.0]]
  final_orientation: 1.5707963267948966
position:
  period: 0.008
  bandwidth: [5.0, 5.0, 5.0]
  linearise: model   # eq. (18) on eq. (14)'s velocity state, not the tracker's late velocity (see above)
  damp: model        # likewise in the k_d term; the tracker's pose closes the loop
  predict: model     # the tracker's last capture moved on by the model velocity (see above; not in the paper)
sensing:
  fusions: [encoders_gyro_accel]
vision:
  cameras:
    - {period: 0.017, phase: 0.0, latency: 0.030, jitter: 0.010, position_std: 0.004, angle_std: 0.01, drop: 0.05}
    - {period: 0.016, phase: 0.005, latency: 0.015, jitter: 0.020, position_std: 0.006, angle_std: 0.015, drop: 0.05}
  occlusions: [[2.0, 2.3], [4.5, 4.9]]
  capacity: 16
tracker:
  period: 0.008
  accel_std: 4.0
  angular_accel_std: 10.0
  position_std: 0.004
  angle_std: 0.01
  timeout: 1.0
  history: 24
  process_noise: discrete   # ER-Force's Q = G G^T (see above)
expect:
  - metric: refilter.valid_fraction
    basis: invariant
    value: 1.0
    compare: at_least
    statistic: min
    source: "issue 11: an estimate on every control cycle, including through occlusions"
  - metric: refilter.tracker_to_raw
    basis: second_method
    value: 0.5
    compare: at_most
    statistic: max
    source: "issue 11: tracker RMSE at most half that of the latest raw detection"
    note: "the tracker's own constant-velocity prediction to now (the paper's), not the command-aided pose fed back"
  - metric: refilter.tracker_to_raw_visible
    basis: second_method
    value: 0.5
    compare: at_most
    statistic: max
    source: "issue 11: the same outside the occlusion windows (where the raw detection is not just stale)"
    note: "the paper's prediction, as above"
  - metric: refilter.tracking_max
    basis: paper
    value: 0.089
    compare: at_most
    statistic: max
    source: "issue 11: the closed loop stays on the path; bound: the robot radius (REFERENCES.md)"
    note: "each run's largest distance from the planned position, the worst of the runs"
  - metric: refilter.waypoints_in_order
    basis: invariant
    value: 1.0
    compare: at_least
    statistic: min
    source: "issue 11: the closed loop stays on the path (every waypoint passed within 5 cm, in order, in every run)"
  - metric: paper_prediction.tracking_max
    basis: paper
    value: 0.089
    compare: at_most
    statistic: mean
    source: "issue 11, with the paper's constant-velocity prediction fed back: the bound holds on average only"
    note: "the worst run is in metrics.json (docs/seed004_tracking.md)"
  - metric: paper_prediction.waypoints_in_order
    basis: invariant
    value: 1.0
    compare: at_least
    statistic: min
    source: "issue 11, with the paper's prediction: every waypoint within 5 cm, in order, in every run"
