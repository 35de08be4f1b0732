# (Kept in examples/, not configs/: the shipped-config mutation test counts valid mutants of the fast
# configs, and most one-number nudges of this file make a block period not a whole number of plant
# steps, a correct validation error that lowers that count. Run it: wheelsim run examples/seed004_compose_tracking.yaml)
# Seed 004's tracking loop written in YAML alone (loop: closed_loop): the SSL robot, two cameras,
# the tracker, the Fig. 9 trajectory, the exactly linearised position controller and the on-board
# 2DOF velocity loop with the paper's sensor fusion. The feedback bandwidths are the ones
# seed004_velocity_control tunes to 45 deg phase margin on this sensing (104.3, 104.3, 142.8 rad/s,
# printed by that run); everything else as configs/seed004_tracking.yaml (ER-Force's discrete Q in the
# tracker, eq. 18 and the k_d term on eq. 14's velocity state, the tracker's last capture moved on by
# it: the reasons are in that file).
name: seed004_compose_tracking
description: >
  The seed 004 tracking scenario composed from registered blocks: vision, tracker, waypoint
  trajectory, exact linearisation, feed-forward, state controller, actuator chain.
loop: closed_loop
seed: 4
sim:
  dt: 0.001
  duration: 8.0
  record_period: 0.008
plant: {type: ssl4}
blocks:
  - type: ssl_vision
    period: 0.001
    cameras:
      - {period: 0.017, phase: 0.0, latency: 0.030, jitter: 0.010, position_std: 0.004, angle_std: 0.01, drop: 0.05}
      - {period: 0.016, phase: 0.005, latency: 0.015, jitter: 0.020, position_std: 0.006, angle_std: 0.015, drop: 0.05}
    occlusions: [[2.0, 2.3], [4.5, 4.9]]
  - {type: vision_tracker, period: 0.008, process_noise: discrete}
  - type: waypoint_trajectory
    period: 0.008
    waypoints: [[1.0, 0.5], [2.0, 1.5], [1.5, 2.5], [0.0, 2.0], [-1.0, 1.0], [0.0, 0.0]]
    final_orientation: 1.5707963267948966
  - {type: exact_linearisation, period: 0.008, pose: pose_estimate, velocity: velocity_global_estimate,
     linearise: model, damp: model, capture: track_capture}
  - type: hall_encoder
    name: encoders
    period: 0.001
    gear_ratio: 7.5
    pulses_per_rev: 48
    angle_states: [10, 11, 12, 13]
    output: wheel_speed
  - {type: ssl4_imu, period: 0.001}
  - {type: ssl4_velocity_kalman, period: 0.001}
  - {type: ssl4_feedforward, period: 0.001}
  - {type: ssl4_state_controller, period: 0.001, bandwidth: [104.3, 104.3, 142.8]}
  - {type: ssl4_acceleration_to_torque, period: 0.001}
  - {type: ssl4_torque_control, period: 0.001}
record: [trajectory, pose_estimate, raw_detection, track_valid, voltage]
metrics:
  - {name: tracker_error_rmse, kind: rmse, signal: "pose_estimate[0:2]", reference: "state[0:2]", start: 0.1, unit: m}
  - {name: raw_error_rmse, kind: rmse, signal: "raw_detection[0:2]", reference: "state[0:2]", start: 0.1, unit: m}
  - {name: path_error_rmse, kind: rmse, signal: "state[0:2]", reference: "trajectory[0:2]", unit: m}
  - {name: voltage_peak, kind: max_abs, signal: voltage, unit: V}
