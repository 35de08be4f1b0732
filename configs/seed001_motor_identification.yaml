# Seed 001 (COB-2021-2068) secs. 2.1, 3.2, 3.3 and Tables 1-2: identification of the left motor's
# viscous friction B (eq. 6) and inertia J (run-down test, eqs. 7-9), simulated on the bench, and
# the paper's Tables 1 and 2 recomputed.
name: seed001_motor_identification
loop: motor_identification
description: >
  The suspended, unloaded left motor of seed 001 driven open loop at PWM 25 to 225 in steps of 5
  (10 % to 90 % of 255, spacing 1.96 %), all 41 levels simulated as one batch: the voltage is held
  8 s, then removed (armature open, the motor coasts) for 4 s. The speed is the Hall-pulse encoder's
  (6 pulses per motor revolution, 1:64 gear, 10 ms counting window) with Gaussian noise. B and J
  are identified back from these records and compared with the model; Table 1 (B by eq. 6 from the
  printed columns, the sensor-vs-tachometer column, J by round trip through simulated run-downs)
  and Table 2 (open-loop validation with the average B and J) are recomputed.
notes: >
  MOTOR. One set of effective constants for everything (REFERENCES.md, seed 001): K_t/R_a = 4.634e-3
  N m/(A ohm) and K_t K_e/R_a = 1.617e-5 N m s/rad (K_e = 3.49e-3 V s/rad at the wheel, K_t the
  RS-775 datasheet 9.06e-3 N m/A, R_a = 1.955 ohm following); B and J of the simulated motor are
  Table 1's averages 2.46275e-3 N m s/rad and 1.54223e-3 kg m^2, so k = K_t/(R_a B + K_t K_e) =
  1.869 (rad/s)/V and T = J/(B + K_t K_e/R_a) = 0.622 s.
  PWM -> VOLTAGE. The H-bridge is not linear in the duty: the voltage of each PWM level is the
  shape-preserving cubic (PCHIP) through the six multimeter readings the seed gives (Table 1: 0.810,
  4.845, 8.430, 10.300 V at PWM 25, 75, 150, 225; Table 2: 6.45 V at 100 and 9.80 V at 200).
  RUN-DOWN. "Voltage removed" is simulated as an open armature (no current), which is what eq. (7)
  J dw/dt + B w = 0 assumes; a bridge that shorted the armature would add K_t K_e/R_a (0.66 % of B)
  to the damping (bench.armature_open: false, handled by the identification).
  SENSOR (assumptions, the seed gives neither): 10 ms counting window, so the speed quantum is
  2 pi/(6*64*0.01) = 1.64 rad/s, and white Gaussian noise of 0.2 rad/s on every sample.
  IDENTIFICATION. Steady speed = mean over the last 3 s of each 8 s step (13 T: the transient left at
  the window's start is below 3e-4); B by eq. (6); t_m by least-squares fit of A exp(-(t - t0)/t_m) to every run-down
  sample, amplitude free (robust to quantisation, noise and the half-window delay of the counting
  encoder); J = t_m B (eq. 9); averages over the levels as the seed's Table 1 "average of values".
  TABLE 1 IS A CONSISTENCY CHECK, NOT A PREDICTION: the effective constants were inferred from
  Table 1 itself (one pair a, b fits all four rows to 0.003 %). Reproducing its B column proves that
  the printed B are eq. (6) applied to the printed voltage and sensor speed with one constant pair
  (and fixes which speed column was used: the sensor's); it does not prove those constants are the
  motor's physical K_t, K_e, R_a (the datasheet values give B fourteen times larger), nor that B is
  viscous: B falls from 3.41e-3 at PWM 25 to about 2.45e-3 above PWM 75, which a linear model cannot
  give and a dry-friction torque (B_apparent = B + T_f/w) would. The real test of the method is the
  bench above: identifying the model's true B and J from simulated raw records.
  The sensor column is 100 (tacho - sensor)/tacho: that is the sign that gives the printed -23.24 %
  at PWM 25 (the sensor reads HIGH there). Rows 25, 75 and 225 agree within the printed digits
  (1.087 is printed 1.08, truncated); row 150 gives 3.415 against the printed 3.40, a rounding slip
  of 0.015 points in the seed. The "average of values" row is the mean over ALL levels the seed
  measured, not over the four rows it prints (those average 2.705e-3 and 1.236e-3).
  J ROUND TRIP: each Table 1 row is simulated with its own B (eq. 6) and J = t_m B, t_m = J/B of the
  table (0.070, 0.439, 0.700, 0.770 s), then identified back with the same routine. At PWM 25 the
  motor coasts only w t_m = 0.077 rad, 4.7 Hall pulses: one pulse is 21 % of the information and the
  noise is 18 % of the speed, so J at PWM 25 is NOT identifiable with this sensor (over seeds 0-29 the
  round trip ranged from -46 % to +41 %); its expectation is a wide sanity bound and the
  pulse count is checked instead. The seed's own t_m = 0.07 s at PWM 25, six to eleven times shorter
  than at the other levels, is most likely this resolution limit (or dry friction), not inertia.
  TABLE 2: our simulated speeds are 0.7 % below the paper's, because k = 1.8694 here while the paper's
  speeds are all w = 1.8828 V. That gain is K_t/R_a = 4.667e-3 with the back-EMF term of eq. (10)
  (REFERENCES.md quotes 4.713e-3; the arithmetic 1.8827 x 2.4789e-3 gives 4.667e-3), or, within
  0.06 %, the gain a/B = 1.8816 with the back-EMF damping K_t K_e/R_a left out: the paper's Simulink
  model most likely omitted it. Nothing is tuned to close the gap; it is reported. The percentage
  column is 100 (sim - measured)/measured; the seed prints rows 2-4 with a minus sign although every
  simulated speed is above the measured one, and row 3's -2.97 % is a typo for 0.30 %.
seed: 1
sim:
  dt: 0.001                 # plant step [s], RK4; the duration is bench.hold + bench.run_down
  integrator: rk4
  record_period: 0.01       # one record per encoder sample
motor:
  preset: seed001_left      # every key left out comes from the preset
driver:
  pwm_points: [25, 75, 100, 150, 200, 225]
  voltage_points: [0.810, 4.845, 6.45, 8.430, 9.80, 10.300]   # seed 001 Tables 1 and 2 [V]
  interpolation: pchip
  pwm_full_scale: 255
bench:
  pwm_start: 25
  pwm_stop: 225
  pwm_step: 5
  hold: 8.0                 # [s], 13 T
  run_down: 4.0             # [s], 6.4 T
  armature_open: true
encoder:
  period: 0.01              # counting window [s] (assumption)
  pulses_per_rev: 6         # seed 001 sec. 1.1
  speed_noise_std: 0.2      # [rad/s] (assumption)
identification:
  steady_window: 3.0        # [s]
  run_down_method: fit      # fit | area | crossing
  smoothing: 5
table1:
  hold: 8.0
  run_down: 4.0
table2_duration: 10.0       # [s], 16 T
expect:
  # Issue 9 audit (docs/seed001_motor_identification.md, "What the expect rows check"). Removed:
  #  - table1.sensor_error_pct.pwm25/75/150/225 and table2.paper_error_pct.pwm25/75/100/200: arithmetic on
  #    the seed's own printed columns, no model output in them: no model or config can fail them. They
  #    stay metrics (and in the tables); tests/reproduction/test_seed001_motor_identification.py pins them.
  #  - table1.run_down_pulses.pwm25 <= 10: the table's speed x t_m x pulses/rad, again no model output.
  #  - table1.J.pwm25 within 50 %: J is not identifiable there (4.7 pulses); over seeds 0-29 the round
  #    trip spans -46..+41 %, so the bound neither confirms nor catches anything. Kept as a metric.
  # ---- the identification routine on simulated raw records, against the simulated motor's own B and J:
  #      eq. (6) inverts the steady state and eqs. (7)-(9) the exponential run-down (closed forms of the
  #      motor model) on noisy, quantised records of the RK4 simulation
  - {metric: identification.B_recovery_error_pct, value: 0.0, tolerance: 2.0, basis: closed_form,
     source: "eq. (6) on the simulated steady states vs the model's B",
     note: "mean B over the 41 levels identified from noisy, quantised records vs the model's true B [%]"}
  - {metric: identification.J_recovery_error_pct, value: 0.0, tolerance: 2.0, basis: closed_form,
     source: "eqs. (7)-(9) on the simulated run-downs vs the model's J",
     note: "mean J = t_m B over the 41 run-downs vs the model's true J [%]"}
  # ---- Table 1, B column: eq. (6) on the printed V and sensor speed. A CONSISTENCY CHECK: the effective
  #      constants were inferred from these four rows (one pair fits them to 0.003 %), so agreeing proves
  #      the arithmetic and the constants' provenance, not the physics (notes). Tolerance 0.01 %: the
  #      printed five digits and the fit (was 0.5-1 %, 150 times what the fit leaves).
  - {metric: table1.B.pwm25, value: 3.4070e-3, rel_tolerance: 1.0e-4, basis: consistency, source: seed 001 Table 1,
     note: "constants inferred from this table"}
  - {metric: table1.B.pwm75, value: 2.5172e-3, rel_tolerance: 1.0e-4, basis: consistency, source: seed 001 Table 1}
  - {metric: table1.B.pwm150, value: 2.4264e-3, rel_tolerance: 1.0e-4, basis: consistency, source: seed 001 Table 1}
  - {metric: table1.B.pwm225, value: 2.4687e-3, rel_tolerance: 1.0e-4, basis: consistency, source: seed 001 Table 1}
  # ---- Table 1, J column: a ROUND TRIP, not a reproduction: each row is simulated with the table's own J
  #      (t_m = J/B) and identified back; what is checked is the run-down closed form, eqs. (7)-(9), at
  #      each level's speed and pulse count
  - {metric: table1.J.pwm75, value: 1.1050e-3, rel_tolerance: 0.03, basis: closed_form,
     source: "eqs. (7)-(9), simulated with seed 001 Table 1's J", note: "round trip: the table's J is the input"}
  - {metric: table1.J.pwm150, value: 1.6990e-3, rel_tolerance: 0.03, basis: closed_form,
     source: "eqs. (7)-(9), simulated with seed 001 Table 1's J"}
  - {metric: table1.J.pwm225, value: 1.9000e-3, rel_tolerance: 0.03, basis: closed_form,
     source: "eqs. (7)-(9), simulated with seed 001 Table 1's J"}
  # ---- Table 2: the average-B, average-J motor in open loop against the seed's simulated column (an
  #      independent table: the constants came from Table 1); ours 0.7 % low, explained in the notes
  - {metric: table2.speed.pwm25, value: 1.525, rel_tolerance: 0.01, basis: paper, source: seed 001 Table 2}
  - {metric: table2.speed.pwm75, value: 9.116, rel_tolerance: 0.01, basis: paper, source: seed 001 Table 2}
  - {metric: table2.speed.pwm100, value: 12.140, rel_tolerance: 0.01, basis: paper, source: seed 001 Table 2}
  - {metric: table2.speed.pwm200, value: 18.450, rel_tolerance: 0.01, basis: paper, source: seed 001 Table 2}
  - {metric: table2.dc_gain, value: 1.8827, rel_tolerance: 0.01, basis: paper, source: "seed 001 Table 2 (speed / V, REFERENCES.md)",
     note: "the paper's speeds are all 1.8827 V; ours 0.7 % lower, reported, not tuned"}
  - {metric: table2.gain_without_back_emf, value: 1.8827, rel_tolerance: 0.002, basis: paper, source: seed 001 Table 2,
     note: "a/B with K_t K_e/R_a left out: the likely model behind the paper's simulated column"}
  # ---- Table 2: our simulated speed against the MEASURED one, beside the seed's own error (the measured
  #      column is the seed's; 0.30 at PWM 100 is its own columns' value, printed -2.97 % by a typo)
  - {metric: table2.speed_error_pct.pwm25, value: 39.14, tolerance: 1.5, basis: paper, source: seed 001 Table 2,
     note: "the 39 % miss at PWM 25 reproduces (the average B is far from this level's B)"}
  - {metric: table2.speed_error_pct.pwm75, value: 2.86, tolerance: 1.5, basis: paper, source: seed 001 Table 2}
  - {metric: table2.speed_error_pct.pwm100, value: 0.30, tolerance: 1.5, basis: paper, source: seed 001 Table 2,
     note: "printed -2.97 %: a typo, the row's own numbers give 0.30 %"}
  - {metric: table2.speed_error_pct.pwm200, value: 1.29, tolerance: 1.5, basis: paper, source: seed 001 Table 2}
