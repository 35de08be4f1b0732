# Seed 001 (COB-2021-2068) secs. 2.3-2.4: PI speed loop of the suspended motor tuned by direct
# synthesis (eqs. 14-16) on the identified first-order plant (eq. 10); step responses for three
# closed-loop time constants, with and without an acceleration ramp on the reference.
name: seed001_speed_loop_tuning
loop: speed_loop_tuning
description: >
  The left motor of seed 001, suspended, in a closed speed loop: Hall encoder (6 pulses per motor
  revolution, 1:64 gear) and discrete PI at 20 ms, voltage clipped at the motor's 11.44 V. The
  first-order plant k/(T s + 1) is computed from B and J identified on the simulated bench (the
  procedure of seed001_motor_identification); direct synthesis gives K_p = T/(k T_c), T_I = T for
  T_c = 0.1, 0.3 and 1.0 s (faster than, about half of, and slower than the plant's T = 0.62 s).
  Each T_c answers an 8 rad/s step and the same step behind a 10 rad/s^2 ramp, all six in one
  batch; an ideal-sensor repeat at 1 ms with a 1 rad/s step checks the design is first order.
notes: >
  CHOICES (the seed gives none of them): T_c = 0.1, 0.3, 1.0 s spans T/T_c = 6.2, 2.1 and 0.62: at the
  step the PI asks for 6.2x (26.6 V, clipped at 11.44 V), 2.1x (8.9 V, unclipped) and 0.62x (no
  overshoot) of the final 4.28 V. PI and encoder at 20 ms (T_s/T_c at most 0.2): the speed quantum
  is 2 pi/(6*64*0.02) = 0.82 rad/s. Step of 8 rad/s at t = 0.1 s, so that the T_c = 0.3 s kick stays
  clear of the limit; ramp of 10 rad/s^2 (0.8 s to full speed), whose voltage (R + a (T - T_c))/k
  stays below the limit for every T_c. The loop's encoder has no added noise (the identification
  bench's has 0.2 rad/s): noise of std s would add K_p s of voltage jitter, 3.3 s V at T_c = 0.1 s.
  METRICS are of the TRUE motor speed (the simulation's state), not the quantised measurement; the
  63 % time is reported only for the step cases (for a ramp it is not a time constant).
  voltage_kick_ratio = V at the step / (K_p R (1 + T_s/T_I)): the first PI output after the step is
  the proportional kick K_p e of eq. (12) plus the first integral update, 1 exactly when unclipped.
  WHAT HOLDS: with the ideal sensor sampled at 1 ms the loop is first order with time constant T_c
  (63 % time within 2 %, whole response within 2 % of 1 - e^(-t/T_c)). Sampling makes the loop
  FASTER than designed, not slower: with the zero of the PI cancelling the sampled plant pole, the
  discrete closed-loop pole is about 1 - T_s/T_c, a time constant near T_c - T_s/2 (ideal sampler at
  20 ms: 0.955 T_c for T_c = 0.3 s), and the Hall count, a mean over the last window, lags the speed
  by T_s/2, which speeds the response a further few % (0.915 T_c). Hence the 10 % tolerance on the
  Hall cases. T_c = 0.1 s asks for 26.6 V, is clipped to 11.44 V and comes out 1.7 times slower than
  designed. The ramp lowers the peak voltage where T_c < T and changes nothing where T_c > T (there
  the voltage never overshoots). With the 0.82 rad/s quantum the PI voltage chatters by about K_p q
  (2.7 V at T_c = 0.1 s, 0.9 V at 0.3 s): the peak left under the ramp at T_c = 0.1 s is that chatter.
seed: 1
sim:
  dt: 0.001                 # plant step [s], RK4
  duration: 6.0             # closed-loop run [s]
  integrator: rk4
  record_period: 0.001
motor:
  preset: seed001_left      # K_t, K_e, R_a known; the loop's plant; the voltage limit 11.44 V
design:
  plant: identified         # identified | model: k and T from identified B, J or from the model
  closed_loop_time_constants: [0.1, 0.3, 1.0]
identification_bench:       # the bench of seed001_motor_identification, its defaults
  bench: {pwm_start: 25, pwm_stop: 225, pwm_step: 5, hold: 8.0, run_down: 4.0, armature_open: true}
  encoder: {period: 0.01, pulses_per_rev: 6, speed_noise_std: 0.2}
  identification: {steady_window: 3.0, run_down_method: fit}
controller:
  period: 0.02
  anti_windup: true
sensor:
  type: hall
  pulses_per_rev: 6
  speed_noise_std: 0.0
reference:
  speed: 8.0                # [rad/s]
  step_time: 0.1            # [s]
  acceleration: 10.0        # ramp cases [rad/s^2]
verification:
  enabled: true
  period: 0.001
  speed: 1.0
  duration: 3.0
expect:
  # Issue 9 audit. Rewritten:
  #  - tc100ms_step.time_constant_ratio >= 1.5 -> the closed form of the full-voltage response: the loop
  #    stays clipped at U_max = 11.44 V up to 63 %, so t63 = -T ln(1 - 0.632 w_ref/(k U_max)) = 0.1678 s.
  #  - tc100ms_step.voltage_kick_ratio <= 0.5 -> U_max / (K_p w_ref (1 + T_s/T_I)) = 0.4164, labelled a
  #    consistency check (the limiter against the limit it was given).
  #  - the three voltage_kick_ratio = 1 rows are the PI's first output against its own law, eq. (12): consistency.
  # ---- the identified plant against the model's k = K_t/(R_a B + K_t K_e), T = J/(B + K_t K_e/R_a)
  - {metric: design.dc_gain_error_pct, value: 0.0, tolerance: 1.0, basis: closed_form, source: "eq. (10) from the model's constants",
     note: "k = K_t/(R_a B + K_t K_e) from the identified B vs the model's"}
  - {metric: design.time_constant_error_pct, value: 0.0, tolerance: 2.0, basis: closed_form, source: "eq. (10) from the model's constants",
     note: "T = J/(B + K_t K_e/R_a) from the identified B, J vs the model's 0.622 s"}
  # ---- ideal sensor, fast sampling: the direct-synthesis loop is first order with T_c
  - {metric: ideal_tc100ms.time_constant_ratio, value: 1.0, tolerance: 0.02, basis: closed_form, source: seed 001 eqs. 14-15}
  - {metric: ideal_tc300ms.time_constant_ratio, value: 1.0, tolerance: 0.02, basis: closed_form, source: seed 001 eqs. 14-15}
  - {metric: ideal_tc1000ms.time_constant_ratio, value: 1.0, tolerance: 0.02, basis: closed_form, source: seed 001 eqs. 14-15}
  - {metric: ideal_tc100ms.first_order_deviation, value: 0.02, compare: at_most, basis: closed_form,
     source: "seed 001 eqs. 14-15: 1 - exp(-t/T_c)"}
  - {metric: ideal_tc300ms.first_order_deviation, value: 0.02, compare: at_most, basis: closed_form,
     source: "seed 001 eqs. 14-15: 1 - exp(-t/T_c)"}
  - {metric: ideal_tc1000ms.first_order_deviation, value: 0.02, compare: at_most, basis: closed_form,
     source: "seed 001 eqs. 14-15: 1 - exp(-t/T_c)"}
  - {metric: ideal_tc100ms.voltage_kick_ratio, value: 1.0, tolerance: 1.0e-6, basis: consistency, source: seed 001 eq. 12,
     note: "the PI's first output against its own law K_p e (1 + T_s/T_I)"}
  - {metric: ideal_tc300ms.voltage_kick_ratio, value: 1.0, tolerance: 1.0e-6, basis: consistency, source: seed 001 eq. 12}
  - {metric: tc300ms_step.voltage_kick_ratio, value: 1.0, tolerance: 1.0e-6, basis: consistency, source: seed 001 eq. 12,
     note: "9.2 V at the step against 4.3 V final: the voltage overshoot the seed warns about"}
  # ---- Hall encoder at 20 ms: the unclipped designs keep their time constant
  - {metric: tc300ms_step.time_constant_ratio, value: 1.0, tolerance: 0.1, basis: closed_form, source: seed 001 eqs. 14-15,
     note: "sampling (T_c - T_s/2) and the encoder's half-window lag make it about 8 % faster"}
  - {metric: tc1000ms_step.time_constant_ratio, value: 1.0, tolerance: 0.1, basis: closed_form, source: seed 001 eqs. 14-15}
  - {metric: tc100ms_step.time_constant_ratio, value: 1.678, tolerance: 0.02, basis: closed_form,
     source: "full-voltage response: -T ln(1 - 0.632 w_ref/(k U_max)) / T_c",
     note: "K_p R = 26.6 V is clipped to 11.44 V up to 63 %: the response is the open-loop one at U_max (was '>= 1.5')"}
  - {metric: tc100ms_step.voltage_kick_ratio, value: 0.4164, rel_tolerance: 0.005, basis: consistency,
     source: "U_max / (K_p w_ref (1 + T_s/T_I))", note: "the limiter clips the 27.5 V asked at 11.44 V (was '<= 0.5')"}
  # ---- the acceleration ramp removes the voltage overshoot (seed 001 sec. 2.4)
  - {metric: tc100ms.peak_voltage_ramp_to_step, value: 0.9, compare: at_most, basis: paper, source: seed 001 sec. 2.4,
     note: "the ramp removes the 26.6 V demand; much of the peak left is quantisation chatter K_p q = 2.7 V"}
  - {metric: tc300ms.peak_voltage_ramp_to_step, value: 0.8, compare: at_most, basis: paper, source: seed 001 sec. 2.4,
     note: "closed form of the ramp's end (w + a (T - T_c))/k over the kick: 0.655, plus chatter; without the ramp 1"}
  - {metric: tc1000ms.peak_voltage_ramp_to_step, value: 1.0, tolerance: 0.05, basis: closed_form, source: seed 001 sec. 2.4,
     note: "T_c > T: the step never overshoots in voltage, the ramp has nothing to remove"}
