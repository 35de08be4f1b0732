# Seed 001 tracking under parameter uncertainty: 64 perturbed robots simulated as ONE batch.
name: seed001_monte_carlo
loop: tracking
description: >
  The seed 001 line-tracking case on 64 robots whose mass, wheel radii and motor constants are
  perturbed; controllers are tuned on the nominal robot and see only its nominal geometry.
notes: >
  Perturbations are engineering guesses, not from the paper: mass +-10 % (normal, 1 sigma 5 %),
  each wheel radius uniform within +-1 %, motor friction and inertia 1 sigma 10 %.
seed: 1
sim: {dt: 0.001, duration: 30.0, record_period: 0.01}
robot: {type: differential_drive, preset: seed001}
encoder: {type: hall, period: 0.05}
speed_controller: {type: pi, period: 0.05, closed_loop_time_constant: 1.0}
trajectory_controller: {type: martins_tanh, period: 0.05, handle_distance: 0.1, gains: [1.0, 1.0], saturation: [0.1, 0.1]}
cases:
  line:
    reference: {type: line, start: [0.1, 0.0], end: [2.1, 0.0], speed: 0.1, acceleration: 0.05}
monte_carlo:
  runs: 64
  seed: 7
  perturb:
    robot.mass: {dist: normal, std: 0.05, relative: true}
    robot.wheel_radius_right: {dist: uniform, low: -0.01, high: 0.01, relative: true}
    robot.wheel_radius_left: {dist: uniform, low: -0.01, high: 0.01, relative: true}
    robot.motor_right.viscous_friction: {dist: normal, std: 0.1, relative: true}
    robot.motor_left.viscous_friction: {dist: normal, std: 0.1, relative: true}
    robot.motor_right.inertia: {dist: normal, std: 0.1, relative: true}
    robot.motor_left.inertia: {dist: normal, std: 0.1, relative: true}
expect:
  # Issue 9 audit: was "mean <= 0.04 m (2 % of 2 m, seed 001 Table 3)", which the +-1 % radius
  # perturbation chosen here guarantees; rewritten as the closed form of what the odometry cannot see.
  - metric: line.final_displacement_error
    statistic: mean
    value: 0.0258
    tolerance: 0.006
    basis: closed_form
    source: "E over the radius draws of |h displacement on the unseen arc - 2 m| (docs/seed001_displacement_tests.md)"
    note: >
      Odometry assumes the nominal radius, so a robot straight in odometry runs an arc of length
      L (1 + (dR + dL)/2) and curvature (dR - dL)/d (d = 0.63 m); h (a = 0.1 m ahead) then misses the
      intended 2 m displacement by e(dR, dL). With dR, dL uniform within +-1 % the expectation of e is
      0.0258 m (std 0.0146 m; mass, friction and inertia change only the transient). Tolerance: 3.3
      standard errors of a 64-run mean (0.0018 m). The worst robots miss by about 3 %.
