# Seed 001 (COB-2021-2068), sec. 2.7 and 3.4, Figs. 6-7: the scalar ("static") Kalman filter
# (eqs. 21-25, corrected) against a first-order filter (tau = 0.0674 s) on the left motor's current
# (ACS712-30A with PWM interference) and Hall-sensor speed, motor suspended, open loop, PWM 225.
name: seed001_signal_filtering
loop: signal_filtering
description: >
  Left motor of seed 001 (SEED001_LEFT_MOTOR, no load) driven open loop at 10.30 V (PWM 225) from
  rest. Every 50 ms the microcontroller samples an ACS712-30A-like current sensor on a 10-bit ADC
  (PWM ripple + white noise) and the Hall encoder (6 pulses per motor revolution, 1:64 gear) plus
  white noise, and filters both with the scalar Kalman filter (sigma_Q^2 = 0.05 A^2 for current,
  maximum-likelihood sigma_Q^2 for speed, P0 = 100, sigma_R^2 = largest steady-state variance of
  four design tests) and with the first-order filter tau = 0.0674 s. 32 evaluation runs with
  independent noise.
notes: >
  Assumptions, none of them from the seed unless said so.
  (1) Motor: the effective constants of REFERENCES.md (R_a = 1.955 ohm, K_e = 3.49e-3 V s/rad at the
  wheel). They make the back-EMF tiny (0.07 V at 19.3 rad/s), so the true current is almost a step
  to V/R_a = 5.27 A that sags to 5.23 A, less than one ADC count; the speed rises with T = 0.62 s to
  19.25 rad/s. Inductance is neglected (seed sec. 2.1), so the current follows the average voltage
  and the PWM shows up only as interference.
  (2) Current sensor: ACS712-30A typical datasheet values (66 mV/A, 2.5 V at zero current, 80 kHz
  bandwidth: the ripple passes unattenuated); ATmega2560 10-bit ADC at 5 V, code = floor(1024 v / 5 V),
  converted at the centre of the step: resolution 5 / (1024 * 0.066) = 0.0740 A; ADC span +-37.9 A.
  (3) Interference, equivalent input current: a 1.0 A sinusoid at the Arduino Mega's default PWM
  frequency 16 MHz / (64 * 510) = 490.196 Hz with a random phase per run, plus 0.25 A white noise.
  These two amplitudes are our choice (the seed gives no number; "very noisy"); they were fixed
  before the first run and not adjusted afterwards.
  (4) Sample period 50 ms for both sensors and filters (the project's speed-loop period, as in
  seed001_trajectory_tracking). At 20 Hz the 490.196 Hz ripple aliases to 9.804 Hz, just under the
  10 Hz Nyquist frequency. THE STEADY-STATE ORDERING DEPENDS ON THIS: in steady state both filters
  are exponential smoothers, the Kalman one with gain K_inf (0.234 here), the first-order one with
  alpha = 1 - exp(-T_s / tau) = 0.524; the smaller gain wins. At T_s = 10 ms alpha = 0.138 and the
  first-order filter is the better one in steady state (docs/seed001_signal_filtering.md). Over the
  whole record the Kalman filter also wins through its fast start (P0 = 100 gives K_1 = 0.995).
  (5) Speed: the HallEncoder's count difference over each 50 ms window (quantum 0.327 rad/s) plus
  0.3 rad/s white noise (our choice). The seed gives sigma_Q^2 only for current; for speed
  sigma_Q^2 is the maximum-likelihood value of the random-walk model on the design tests (grid of
  121 log-spaced values from 1e-4 to 1e2), not a typed-in number; it comes out 0.224 (rad/s)^2,
  K_inf = 0.713. The speed lag ordering depends on this choice: with sigma_Q^2 = 0.05 (the current's
  value) K_inf = 0.46 and the Kalman filter would lag MORE than the first-order one (80 vs 68 ms).
  The same likelihood on the current records goes to the grid floor (1e-4): after the step the true
  current is constant, so the data ask for no random walk at all; the seed's 0.05 is kept for current.
  (6) sigma_R^2 (both signals) is computed, not typed in: the largest sample variance of the raw
  signal over the steady-state window t >= 4 s (6.4 motor time constants after the step) among
  four design tests that have their own noise streams; the 32 evaluation runs are separate.
  (7) Filters start at x0 = 0 and y = 0 (the reading at rest) when the voltage is applied.
seed: 1
sim:
  dt: 0.001                 # plant step [s], RK4; the record is taken at the sample period
  duration: 8.0
  integrator: rk4
motor:
  preset: seed001_left
  voltage: 10.30            # V, seed 001 Table 1, PWM 225
  pwm: 225
sampling:
  period: 0.05              # T_s [s]: ADC, Hall count window, filters
current_sensor:
  sensitivity: 0.066        # V/A, ACS712-30A typical
  zero_current_output: 2.5  # V = Vcc / 2
  rated_current: 30.0       # A
  adc_bits: 10
  adc_reference: 5.0        # V
  ripple_frequency: 490.196 # Hz, Arduino Mega default PWM, 16 MHz / (64 * 510)
  ripple_amplitude: 1.0     # A, assumption
  noise_std: 0.25           # A, assumption
speed_sensor:
  pulses_per_rev: 6         # seed 001 sec. 1.1
  noise_std: 0.3            # rad/s, assumption
filters:
  current_process_variance: 0.05          # A^2, seed 001 sec. 3.4
  speed_process_variance: max_likelihood  # seed gives none for speed
  initial_covariance: 100.0               # P0, seed 001 sec. 3.4
  initial_estimate: 0.0
  lowpass_time_constant: 0.0674           # s, seed 001 sec. 3.4
  lowpass_initial_output: 0.0
design:
  tests: 4
  grid_low: 1.0e-4
  grid_high: 1.0e2
  grid_points: 121
analysis:
  steady_state_start: 4.0   # s; steady-state window [4 s, 8 s]
monte_carlo:
  runs: 32                  # independent noise only; no parameter is perturbed
expect:
  # Issue 9 audit (docs/seed001_signal_filtering.md, "What the expect rows check"). Rewritten:
  #  - current.steady_raw_mean_error within one ADC count (0.074 A): 15 standard errors wide, so no
  #    plausible sensor fault of less than a count could fail it; now 0 +- 0.015 A, three standard errors
  #    of the mean of 80 samples x 32 runs of 0.25 A noise (the mid-step ADC is unbiased).
  #  - speed.lowpass_lag <= 0.1 s: now the closed form (1 - alpha)/alpha T_s + T_s/2 = 0.0704 s.
  # Added: the steady-state current RMSE ratio against its closed form (two exponential smoothers of gain
  # K_inf = 0.2339 and alpha = 0.5238 on white noise plus the 9.804 Hz alias), and both K_inf against
  # scipy's Riccati solver (a second method).
  - {metric: current.kf_steady_gain, value: 0.2339080665, tolerance: 1.0e-8, basis: second_method,
     source: "scipy.linalg.solve_discrete_are(1, 1, Q, R), K = P/(P + R)",
     note: "Q = 0.05, R = 0.700100674 (current.measurement_variance); the library's closed form vs scipy"}
  - {metric: speed.kf_steady_gain, value: 0.7130643620, tolerance: 1.0e-8, basis: second_method,
     source: "scipy.linalg.solve_discrete_are(1, 1, Q, R), K = P/(P + R)",
     note: "Q = 0.223872 (maximum likelihood), R = 0.126336 (speed.measurement_variance)"}
  - metric: current.kf_rmse_over_lowpass_rmse
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 001 sec. 3.4, Fig. 6
    note: On current the scalar Kalman filter is better than the first-order filter (RMS error against the true current, whole record).
  - metric: current.steady_kf_rmse_over_lowpass_rmse
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 001 sec. 3.4, Fig. 6
    note: >
      Also in steady state, not only thanks to the fast start. Holds because K_inf < alpha at
      T_s = 50 ms (notes (4)); at T_s = 10 ms it would not, so the row can fail.
  - metric: current.steady_kf_rmse_over_lowpass_rmse
    value: 1.0
    compare: at_most
    statistic: max
    basis: paper
    source: seed 001 sec. 3.4, Fig. 6
    note: The steady-state ordering holds in every one of the 32 noise realisations, not only on average.
  - metric: current.steady_kf_rmse_over_lowpass_rmse
    value: 0.4479
    tolerance: 0.02
    basis: closed_form
    source: "exponential smoothers: var = g/(2-g) s^2 + A^2/2 |H_g(e^{i w T})|^2, g = K_inf, alpha"
    note: >
      s = 0.25 A white noise (plus q^2/12 of the ADC), A = 1 A ripple aliased to w = 2 pi 9.804 Hz,
      |H_g|^2 = g^2 / (1 - 2 (1 - g) cos wT + (1 - g)^2): sqrt(0.017117 / 0.085329) = 0.4479. Tolerance
      four standard errors of the 32-run mean (per-run std 0.027).
  - metric: current.lowpass_lag_minus_kf_lag
    value: 0.0
    compare: at_least
    basis: paper
    source: seed 001 sec. 3.4 ("for P = 100 the filter showed a fast learning")
    note: The Kalman filter reaches the current step sooner than the first-order filter.
  - metric: current.steady_raw_mean_error
    value: 0.0
    tolerance: 0.015
    basis: closed_form
    source: "unbiased mid-step ADC: mean error 0 +- 3 x 0.25 A / sqrt(80 x 32)"
    note: >
      The seed's clamp meter "coincided with the average value of the current in steady state"; the
      bound is three standard errors of the mean of the steady window's 80 samples over 32 runs
      (was one ADC count, 0.074 A: 15 standard errors).
  - metric: current.ripple_alias_measured
    value: 9.804
    tolerance: 0.125
    basis: closed_form
    source: aliasing of the 490.196 Hz ripple at f_s = 20 Hz (closed form)
    note: The periodogram peak of the raw steady-state current is at the predicted alias, within half a bin of the 80-sample window (0.125 Hz).
  - metric: speed.kf_rmse_over_lowpass_rmse
    value: 1.0
    tolerance: 0.3
    basis: paper
    source: seed 001 sec. 3.4, Fig. 7
    note: On speed both filters are good ("close" read as RMS errors within 30 % of each other, a bound we set before running).
  - metric: speed.lowpass_lag_minus_kf_lag
    value: 0.0
    compare: at_least
    basis: paper
    source: seed 001 sec. 3.4, Fig. 7 ("a good result but with a small amplitude offset")
    note: The first-order filter trails the Kalman filter on the rising speed; the seed's offset is this lag.
  - metric: speed.lowpass_lag
    value: 0.0704
    tolerance: 0.01
    basis: closed_form
    source: "(1 - alpha)/alpha T_s + T_s/2, alpha = 1 - exp(-T_s/tau) = 0.5238"
    note: >
      The first-order filter's ramp lag, 45.4 ms, plus the Hall count's half window, 25 ms (was "below
      0.1 s"); tolerance 10 ms, a fifth of a sample.
  - metric: speed.steady_lowpass_mean_error
    value: 0.0
    tolerance: 0.05
    basis: invariant
    source: unit DC gain of the first-order filter
    note: >
      No steady-state offset (within 0.05 rad/s, 0.3 % of the speed): a first-order filter of unit DC
      gain cannot have one. The seed's "offset" is the lag while the speed rises.
