# Seed 001 (COB-2021-2068) sec. 3.5, Table 3, Figs. 8-9: four straight-line displacement tests,
# each watched four ways: by hand (ground truth), by the robot's odometry without and with the
# Martins tanh trajectory controller (eq. 20), and by a fixed SICK LMS291-like scanner tracking a
# reflective cylinder on the robot.
name: seed001_displacement_tests
loop: displacement_tests
description: >
  Seed 001 robot with stated imperfections (wheel radii 0.0612 / 0.0608 m, right motor with 10 %
  more viscous friction and 5 % more armature resistance, slip 1.0 % / 1.5 %, Hall pulses counted
  every 50 ms) driven 1.35 m at 0.0675 m/s, 2.26 m at 0.1883 m/s, 2.96 m at 0.296 m/s and
  (1.4, 0.4) m at 0.3333 m/s, with 0.05 m/s^2 ramps. A fixed 180 deg / 0.5 deg scanner (26.7 ms
  scans, sigma = 1 cm) 2.2 m beside the path follows a 6 cm reflective tube on the axle centre.
notes: >
  The imperfections are illustrative, not identified: the seed gives none. The robot's odometry
  uses the mean wheel radius and cannot see the radius mismatch or the slip, so the trajectory
  controller (which runs on that odometry) cannot correct them either: with 1.0-1.5 % slip the x
  errors with the controller come out near the mean slip, 1.25 %. The checks below are therefore
  CLOSED FORMS of what the odometry cannot see, from the config's own radii, slip and track, not
  the seed's "within 2 %" (which our slip, chosen under 2 %, would satisfy by construction):
  rolling radii rho_i = (1 - s_i) r_i, rho = (rho_R + rho_L)/2 = 0.060238 m against the firmware's
  r = 0.061 m, curvature kappa = (rho_R - rho_L)/(rho d) = 0.018445 1/m (d = 0.63 m). A robot that is
  straight in odometry really runs an arc of length L rho/r and heading change kappa L rho/r, so
  odometry / truth = r/rho = 1.012650 in x (the arc's x projection adds 0.01-0.05 % on tests 1-3),
  truth / intended = rho/r = 0.987508, and the true y = (L rho/r)(1 - cos dpsi)/dpsi = 1.64, 4.59,
  7.88 cm. Test 4 runs at 15.9 deg, so its arc also turns the displacement: x ratio 1.0166.
  Tolerances: one Hall pulse (1.0 mm of travel) plus half the tape's 1 mm over the test length
  (0.0011 on test 1) and the arc projection; 0.0015 in the ratios, 1.5 mm in y.
  The seed's "without trajectory controller" column is about 0.50 times the manual one in x on
  tests 1-3 (0.505, 0.499, 0.497; and 0.502, 0.502, 0.505 times its own odometry with the
  controller, which came from the same logged run). The model, whose open-loop odometry integrates
  the same Hall speeds, gives a ratio near 1: the seed's 50 % is not robot behaviour but, very
  likely, a factor 2 in its offline integration (see docs/seed001_displacement_tests.md). No error
  is added to the model to match it, and the seed's column cannot be reproduced: it is not checked
  (issue 9 removed the rows "ours <= the seed's 49.5-60.3 %", which held by construction); the
  open-loop rows check the same closed form as the controlled ones instead.
  Motor constants are the effective Table-1 ones (REFERENCES.md); the loaded time constant of
  about 14.5 s and top acceleration of about 0.09 m/s^2 make the tests slow to start, hence the
  0.05 m/s^2 ramps. Test 4 (1.456 m at 0.333 m/s) then has a triangular profile that peaks at
  0.27 m/s: like the seed's test 4 it never reaches its speed.
  The scanner geometry (position, target radius) is an assumption: the seed gives neither. The
  mean-point fix of a cylinder sits pi R / 4 in front of its axis and turns with the line of sight,
  which shortens the LIDAR x displacement by about 1 %; the 'lidar_centre' metrics remove that
  offset.
seed: 1
sim:
  dt: 0.001                 # plant step [s], RK4
  integrator: rk4
  record_period: 0.01
  divergence_bound: 1.0e6
robot:
  preset: seed001
  wheel_radius_right: 0.0612   # +0.33 % (the firmware uses the mean, 0.061 m)
  wheel_radius_left: 0.0608    # -0.33 %
  motor_right:
    viscous_friction: 2.709e-3 # Table 1 average + 10 %
    resistance: 2.0529         # 9.06e-3 / 4.634e-3 = 1.9551 ohm, + 5 %
  slip_right: 0.010            # ground covered = (1 - s) r w
  slip_left: 0.015
  initial_pose: [0.8, 2.5, 0.0]   # start position; each test sets its heading
encoder:
  period: 0.05                 # counting window [s]: speed quantum 0.327 rad/s at the wheel
  pulses_per_rev: 6            # seed 001 sec. 1.1
speed_controller:
  period: 0.05
  tuning: direct_synthesis
  tuning_plant: loaded
  closed_loop_time_constant: 1.0
  anti_windup: true
trajectory_controller:
  period: 0.05
  handle_distance: 0.1         # a [m]
  gains: [1.0, 1.0]            # k_x, k_y [1/s]
  saturation: [0.1, 0.1]       # l_x, l_y [m/s]
  pose_source: odometry
lidar:
  position: [2.3, 0.3]         # 2.2 m from the tests' line y = 2.5
  heading: 1.5707963267948966  # middle beam along +y
  field_of_view: 3.141592653589793      # 180 deg
  angular_resolution: 0.008726646259971648  # 0.5 deg
  scan_period: 0.026666666666666667     # 37.5 Hz: two 75 Hz mirror turns at 0.5 deg
  max_range: 8.0               # mm mode
  range_noise_std: 0.01        # 1-sigma, of the order of the LMS2xx data sheet's statistical error
  range_resolution: 0.001      # mm mode
  room: {x_min: 0.0, y_min: 0.0, x_max: 5.0, y_max: 4.0}
  target: {shape: circle, radius: 0.03, offset: [0.0, 0.0]}
  background_scans: 50
  threshold: 0.1
  max_gap: 1
  max_jump: 0.1
  speed_scans: 20              # 0.53 s between the fixes of one speed sample (Fig. 9)
monitoring:
  acceleration: 0.05           # ramp of every reference [m/s^2]
  rest_before: 2.0
  rest_after: 10.0
  rest_window: 1.0
  speed_window_delay: 2.0
  min_speed_window: 1.0
  tape_resolution: 0.001
tests:
  test1: {displacement: [1.35, 0.0], speed: 0.0675}
  test2: {displacement: [2.26, 0.0], speed: 0.1883}
  test3: {displacement: [2.96, 0.0], speed: 0.296}
  test4: {displacement: [1.4, 0.4], speed: 0.3333}
expect:
  # Issue 9 audit. Removed or rewritten, with the reason (docs/seed001_displacement_tests.md, "What the
  # expect rows check"):
  #  - testN.with_controller.monitoring_error_x <= 2 (tests 1-3) and testN.with_controller.tracking_error_x
  #    <= 2: held by construction (the slip was chosen under 2 %); rewritten as the closed forms
  #    with_controller.ratio_x = r/rho and with_controller.tracking_ratio_x = rho/r (signed: a wrong slip
  #    sign fails them, the absolute errors did not tell).
  #  - test4.with_controller.monitoring_error_x <= 26.07: the seed's number, from a run that did not
  #    finish; ours could not come near it; rewritten as test 4's arc closed form.
  #  - testN.open_loop.monitoring_error_x <= 49.50 / 50.13 / 50.30 / 60.27: the seed's factor-2 column,
  #    ours is 1.2 %; held by construction. Tests 1-3 rewritten as open_loop.ratio_x = r/rho; test 4 removed
  #    (its open-loop odometry path is itself curved by the slower right motor: no closed form at 0.1 %).
  # ---- LIDAR: the seed's own column (0.90, 1.32, 1.70, 1.18 %) read as "within 2 %". Not guaranteed by
  #      the config: the scanner geometry was fixed before the numbers and at 1 deg resolution tests 1
  #      and 4 exceed 2 % (docs, geometry table).
  - metric: test1.lidar.monitoring_error_x
    value: 2.0
    compare: at_most
    basis: paper
    source: seed 001 Table 3
    note: LIDAR x within 2 % of the true displacement; the seed prints 0.90 %.
  - metric: test2.lidar.monitoring_error_x
    value: 2.0
    compare: at_most
    basis: paper
    source: seed 001 Table 3
    note: LIDAR x within 2 % of the true displacement; the seed prints 1.32 %.
  - metric: test3.lidar.monitoring_error_x
    value: 2.0
    compare: at_most
    basis: paper
    source: seed 001 Table 3
    note: LIDAR x within 2 % of the true displacement; the seed prints 1.70 %.
  - metric: test4.lidar.monitoring_error_x
    value: 2.0
    compare: at_most
    basis: paper
    source: seed 001 Table 3
    note: LIDAR x within 2 % of the true displacement; the seed prints 1.18 %.
  # ---- odometry against the truth: the closed form r/rho of the unseen rolling radii (notes)
  - {metric: test1.with_controller.ratio_x, value: 1.012650, tolerance: 0.0015, basis: closed_form,
     source: "r/rho, rho = mean (1 - s_i) r_i (config robot)", note: "odometry x / true x with the controller"}
  - {metric: test2.with_controller.ratio_x, value: 1.012650, tolerance: 0.0015, basis: closed_form,
     source: "r/rho, rho = mean (1 - s_i) r_i (config robot)"}
  - {metric: test3.with_controller.ratio_x, value: 1.012650, tolerance: 0.0015, basis: closed_form,
     source: "r/rho, rho = mean (1 - s_i) r_i (config robot)"}
  - {metric: test4.with_controller.ratio_x, value: 1.0166, tolerance: 0.0015, basis: closed_form,
     source: "the unseen arc on the 15.9 deg line: x of (L rho/r) sinc(dpsi/2) at 15.9 deg + dpsi/2",
     note: "replaces 'at most the seed's 26.07 %' (held by construction)"}
  - {metric: test1.open_loop.ratio_x, value: 1.012650, tolerance: 0.0015, basis: closed_form,
     source: "r/rho (config robot)", note: "replaces 'at most the seed's 49.50 %' (held by construction)"}
  - {metric: test2.open_loop.ratio_x, value: 1.012650, tolerance: 0.0015, basis: closed_form,
     source: "r/rho (config robot)", note: "replaces 'at most the seed's 50.13 %'"}
  - {metric: test3.open_loop.ratio_x, value: 1.012650, tolerance: 0.0015, basis: closed_form,
     source: "r/rho (config robot)", note: "replaces 'at most the seed's 50.30 %'"}
  # ---- the truth against the intended displacement with the controller: rho/r and the unseen drift
  - {metric: test1.with_controller.tracking_ratio_x, value: 0.987508, tolerance: 0.0015, basis: closed_form,
     source: "rho/r (config robot)", note: "replaces 'tracking error x <= 2 %' (held by construction)"}
  - {metric: test2.with_controller.tracking_ratio_x, value: 0.987508, tolerance: 0.0015, basis: closed_form,
     source: "rho/r (config robot)"}
  - {metric: test3.with_controller.tracking_ratio_x, value: 0.987508, tolerance: 0.0015, basis: closed_form,
     source: "rho/r (config robot)"}
  - {metric: test1.truth.y, value: 0.01639, tolerance: 0.0015, basis: closed_form,
     source: "(L rho/r)(1 - cos dpsi)/dpsi, dpsi = kappa L rho/r", note: "the lateral drift no odometry sees [m]"}
  - {metric: test2.truth.y, value: 0.04593, tolerance: 0.0015, basis: closed_form,
     source: "(L rho/r)(1 - cos dpsi)/dpsi, dpsi = kappa L rho/r"}
  - {metric: test3.truth.y, value: 0.07878, tolerance: 0.0015, basis: closed_form,
     source: "(L rho/r)(1 - cos dpsi)/dpsi, dpsi = kappa L rho/r"}
