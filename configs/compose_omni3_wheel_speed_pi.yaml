# A loop no paper runs, written in YAML alone: seed 000's omni robot under seed 001-style PI
# wheel-speed loops. Hall encoders on the three wheel shafts (the omni3 state's wheel angles are
# states 6-8; 19:1 gears as the preset's motor), a staircase of wheel-speed setpoints, a PI per wheel
# with the motor's 12 V limit. PI gains: direct synthesis (seed 001 eqs. 14-16) on the loaded wheel,
# first-order plant k / (T s + 1) with k = 1/K_e ~ 1.7 rad/s/V and T ~ 0.1 s, closed-loop T_c = 0.2 s
# -> K_p = T / (k T_c) ~ 0.3, T_I = T; chosen by hand from those numbers, not tuned.
name: compose_omni3_wheel_speed_pi
loop: closed_loop
seed: 1
sim:
  dt: 0.001
  duration: 4.0
  record_period: 0.01
plant:
  type: omni3
  preset: reference
  contact_switching: false
  initial_pose: [0.0, 0.0, 0.0]
blocks:
  - type: hall_encoder
    name: wheel_encoders
    period: 0.01
    gear_ratio: 19.0
    pulses_per_rev: 64
    angle_states: [6, 7, 8]
    output: wheel_speed
  - type: setpoint
    name: wheel_speed_setpoints
    period: 0.01
    values: [[0.0, 0.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, -10.0]]
    times: [0.0, 0.5, 2.0]
    unit: rad/s
    output: wheel_speed_reference
  - type: pi
    name: wheel_pi
    period: 0.01
    kp: 0.3
    ti: 0.1
    limit: 12.0
    channels: [w1, w2, w3]
    reference: wheel_speed_reference
    measurement: wheel_speed
    output: voltage
metrics:
  - {name: speed_rmse_settled, kind: rmse, signal: wheel_speed, reference: wheel_speed_reference, start: 3.0, unit: rad/s}
  - {name: speed_error_final, kind: final_abs, signal: wheel_speed, reference: wheel_speed_reference, unit: rad/s}
  - {name: voltage_peak, kind: max_abs, signal: voltage, unit: V}
