# Seed 002 (Applied Sciences-style WMR paper) secs. 2.3-2.4 and Fig. 3: Kanayama tracking of a
# circle with the extended-state observer's disturbance estimate compensated (eq. 15) or not, under
# a wheel-torque disturbance with a step and a sine.
name: seed002_tracking
loop: seed002_tracking
description: >
  Seed 002's robot (Table 1: M = 50 kg, r = 0.125 m, 2b = 0.5 m; torque-commanded wheels) tracks a
  circle of radius 2 m in 25 s (v_d = 0.50 m/s) from the origin. Kanayama's law (eq. 10, corrected)
  gives Theta_c; a linear ESO (seed 000's, order 1, on the wheel odometry s and psi) estimates the
  velocities and the lumped disturbance f = A Theta + D; eq. (15) turns them into wheel torques,
  with K_d = 1 (compensated) or K_d = 0 (nominal model only). The disturbance between the
  command and the wheels: a 3 N m step on both wheels at t = 6 s (force 48 N, 0.95 m/s^2 on v')
  and a 1 N m, 0.4 Hz sine on the right wheel (a yaw disturbance), plus the model error of a
  10 % heavier true robot (55 kg against the model's 50 kg).
notes: >
  CHOICES (the seed prints none): k1 = 2 1/s, k2 = 4 1/m^2, k3 = 2 sqrt(k2) = 4 1/m (critical
  damping of the linearised lateral error); K_x = 10 1/s on v and omega (velocity loop ten times
  faster than the pose loop); ESO bandwidth 40 rad/s (four times the velocity loop); all blocks at
  5 ms, plant step 1 ms (RK4). The velocity command rate Theta_c' is computed from the corrected
  error dynamics (eq. 9) with the true v, omega. Assumed robot numbers: SEED002_ROBOT (I_v, I_w, c,
  k documented there). The compensation gain printed is ours; the paper gives only Fig. 3 (a
  qualitative claim of better tracking and robustness).
seed: 2
sim:
  dt: 0.001
  duration: 20.0
  record_period: 0.01
robot: {mass: 55.0}
model: {mass: 50.0}
controller:
  period: 0.005
  k1: 2.0
  k2: 4.0
  kx: [10.0, 10.0]
  limit: 20.0
observer:
  order: 1
  bandwidth: 40.0
reference: {kind: circle, size: 2.0, trajectory_period: 25.0}
disturbance:
  steps: [[6.0, 0.0, [3.0, 3.0]]]
  sines: [[0.4, 0.0, [1.0, 0.0]]]
metrics_start: 2.0
expect:
  # Issue 9 audit: the paper's qualitative claim (Fig. 3); a compensation that made tracking worse fails it
  - {metric: gain.position_pct, value: 0.0, compare: at_least, basis: paper, source: "seed 002 sec. 3, Fig. 3",
     note: "compensation lowers the tracking RMSE"}
  - {metric: gain.v_pct, value: 0.0, compare: at_least, basis: paper, source: "seed 002 sec. 3, Fig. 3",
     note: "and the velocity-tracking RMSE"}
