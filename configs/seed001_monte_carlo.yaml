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
  - metric: line.final_displacement_error
    statistic: mean
    value: 0.04
    compare: at_most
    source: seed 001 Table 3
    note: >
      On average the perturbed robots end within 2 % of the intended 2 m displacement. The worst
      ones do not (about 3 %): the odometry assumes the nominal wheel radius, so a 1 % radius error
      becomes a distance and heading error no feedback on odometry can see.
