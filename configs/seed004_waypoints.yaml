# Seed 004 sec. 3.2 (ER-Force TDP 2012, Fig. 9): the waypoint planner and the position controller on
# the exactly linearised robot (eqs. 14-18). Six waypoints, a final orientation of 90 deg; the robot
# starts at rest at the origin facing 0. The planner's limits are ours (the paper gives none): 2 m/s,
# 3 m/s^2 (inside the velocity loop's 4 m/s^2 budget, leaving the position loop headroom), 6 rad/s,
# 30 rad/s^2. The position loop runs at 125 Hz (the paper's 120 Hz is not a whole number of 1 ms
# plant steps) on the TRUE pose here; the vision + tracker version is configs/seed004_tracking.yaml.
# Position gains: double poles at 5 rad/s per global axis (pole placement), well below the velocity
# loop's 1 / tau = K_ff = 40 1/s that eq. (14)'s model assumes.
name: seed004_waypoints
description: >
  ER-Force waypoint planner (Fig. 9) through six waypoints with a final orientation, followed by the
  SSL robot under the exactly linearised position controller and its on-board 2DOF velocity loop.
loop: seed004_waypoints
seed: 4
sim:
  dt: 0.001
  duration: 8.0
  record_period: 0.008
planner:
  start: [0.0, 0.0]
  start_orientation: 0.0
  waypoints: [[1.0, 0.5], [2.0, 1.5], [1.5, 2.5], [0.0, 2.0], [-1.0, 1.0], [0.0, 0.0]]
  final_orientation: 1.5707963267948966
  max_speed: 2.0
  max_accel: 3.0
  max_angular_speed: 6.0
  max_angular_accel: 30.0
position:
  period: 0.008
  bandwidth: [5.0, 5.0, 5.0]
  damping: 1.0
  command_limit: [3.0, 3.0, 10.0]
sensing:
  fusions: [encoders_gyro_accel]
expect:
  - metric: waypoints_in_order
    basis: invariant
    value: 1.0
    compare: at_least
    source: "issue 11: waypoints passed in order"
  - metric: final_position_error
    basis: invariant
    value: 0.01
    compare: at_most
    source: "issue 11: final pose reached (ours: within 1 cm)"
  - metric: final_heading_error
    basis: invariant
    value: 0.02
    compare: at_most
    source: "issue 11: final pose reached (ours: within 0.02 rad)"
  - metric: planned_accel_max
    basis: consistency
    value: 3.0
    rel_tolerance: 0.0
    compare: at_most
    source: "planner limit"
    note: >
      A consistency check, not a reproduction: the planner respects the acceleration limit it was given
      (its two constant-acceleration halves are sized from it), so only a planner bug can fail this row.
