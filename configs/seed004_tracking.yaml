# Seed 004 sec. 2 (ER-Force TDP 2012): the robot drives the waypoint path of seed004_waypoints.yaml
# with the position controller fed by the tracker of late, lossy vision. Two cameras, unsynchronised:
# camera 0 every 17 ms (~59 Hz) from t = 0 with 30 ms + U(0, 10 ms) latency, camera 1 every 16 ms
# (~62 Hz) from 5 ms with 15 ms + U(0, 20 ms): the faster camera's packets often overtake the slower
# one's, so packets arrive out of capture order. ("60 Hz" is not a whole number of 1 ms plant steps.)
# Noise per camera: 4 mm / 0.01 rad (ER-Force's R) and 6 mm / 0.015 rad; 5 % of detections lost at
# random; the robot occluded for every camera in two windows. The tracker: ER-Force's settings
# (sigma_a = 4 m/s^2, sigma_phi = 10 rad/s^2, R = diag(0.004^2, 0.004^2, 0.01^2) unless the packet
# says otherwise, 1 s timeout) in a 125 Hz loop (the paper's 120 Hz is not a whole number of plant
# steps); late packets re-filtered from a 24-measurement history, compared with dropping them.
# Measured, not asserted: how far the closed loop strays from the planned path (tracking_rmse,
# tracking_max, waypoint_miss_max) -- it does NOT stay within a few cm: docs/seed004_tracking.md.
name: seed004_tracking
description: >
  ER-Force SSL robot on the six-waypoint path with the position loop closed through simulated
  SSL-Vision (two unsynchronised cameras, latency with jitter, losses, occlusions, out-of-order
  packets) and the Kalman tracker; late packets re-filtered against dropped.
loop: seed004_tracking
seed: 4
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
expect:
  - metric: refilter.valid_fraction
    value: 1.0
    compare: at_least
    source: "issue 11: an estimate on every control cycle, including through occlusions"
  - metric: refilter.tracker_to_raw
    value: 0.5
    compare: at_most
    source: "issue 11: tracker RMSE at most half that of the latest raw detection"
