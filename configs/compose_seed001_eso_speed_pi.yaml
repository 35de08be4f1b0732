# A loop no paper runs, written in YAML alone: seed 001's robot with a seed 000-style extended-state
# observer on each wheel feeding the PI speed loops. Its Hall encoders (6 pulses per motor
# revolution, 64:1) count pulses every 10 ms; a static gain turns the cumulative counts into wheel
# angles (2 pi / 384 rad per pulse); a LESO (order 1) per wheel models phi'' = f + G u with
# G = K_t / (R_a J_eff) = 0.129 rad/s^2/V (the seed 001 motor at the wheel, J_eff = J + m r^2 / 2 =
# 0.036 kg m^2) and estimates phi, phi' and f; the PI loops (direct synthesis, seed 001 eqs. 14-16,
# T_c = 1 s on the loaded wheel: K_p = T / (k T_c) = 7.76 V/(rad/s), T_I = T = 14.5 s) use the
# observer's speed phi'^ instead of the quantised Hall speed. A second static gain maps the true
# (v, Omega) of the state to wheel speeds, w = (v +- Omega d / 2) / r (seed 001 eq. 18), so the
# metrics compare the TRUE wheel speeds with the setpoints. Numbers derived as stated, not tuned.
name: compose_seed001_eso_speed_pi
loop: closed_loop
seed: 1
sim:
  dt: 0.001
  duration: 12.0
  record_period: 0.01
plant:
  type: differential_drive
  preset: seed001
blocks:
  - type: hall_encoder
    name: encoders
    period: 0.01
    gear_ratio: 64.0
    pulses_per_rev: 6
    angle_states: [5, 6]
    output: wheel_speed_hall
  - type: static_gain
    name: counts_to_angle
    period: 0.01
    gain: [0.016362461737446838, 0.016362461737446838]
    input: wheel_speed_hall_counts
    output: wheel_angle
    unit: rad
  - type: eso
    name: wheel_observer
    period: 0.01
    order: 1
    bandwidth: 8.0
    input_gain: [0.1288601025319314, 0.1288601025319314]
    channels: [right, left]
    measurement: wheel_angle
    input: voltage
    unit: rad
    output: wheel_eso
  - type: setpoint
    name: wheel_speed_setpoints
    period: 0.01
    values: [[0.0, 0.0], [3.0, 3.0], [4.0, 2.0]]
    times: [0.0, 1.0, 6.0]
    unit: rad/s
    output: wheel_speed_reference
  - type: pi
    name: speed_pi
    period: 0.01
    kp: 7.76
    ti: 14.5
    limit: 11.444444444444445
    reference: wheel_speed_reference
    measurement: wheel_eso_error_rate
    output: voltage
  - type: static_gain
    name: true_wheel_speed
    period: 0.01
    gain: [[0, 0, 0, 16.39344262295082, 5.163934426229508, 0, 0], [0, 0, 0, 16.39344262295082, -5.163934426229508, 0, 0]]
    input: state
    output: wheel_speed_true
    unit: rad/s
metrics:
  - {name: true_speed_rmse_settled, kind: rmse, signal: wheel_speed_true, reference: wheel_speed_reference, start: 9.0, unit: rad/s}
  - {name: observer_speed_error_rmse, kind: rmse, signal: wheel_eso_error_rate, reference: wheel_speed_true, start: 2.0, unit: rad/s}
  - {name: hall_speed_error_rmse, kind: rmse, signal: wheel_speed_hall, reference: wheel_speed_true, start: 2.0, unit: rad/s}
