# Seed 002 (REFERENCES.md): the published check case of Wang, Lim & Shen (2018), a discrete-time
# system x_{k+1} = A x_k + B u_k + w_k, y_k = C x_k + v_k, run through the four interval-observer
# designs of wheelsim.estimation.interval. Prints containment and the steady-state widths.
name: seed002_interval_check
loop: seed002_interval_check
description: >
  Wang, Lim & Shen (2018) check case: A = [[0.3, -0.7], [0.6, -0.5]], B = I, C = [1 0], |w| <= 0.5
  on both states, |v| <= 0.1, discrete time. 200 runs (monte_carlo.runs) of 400 samples, each with its own
  disturbance and noise signals (constants, steps, sines, bang-bang at the bounds, drawn per
  channel) and x(0) drawn in the box.
notes: >
  CHOICES. D = I (w enters both states, as B = I suggests; the check case gives one bound for w).
  x(0) in [-1, 1]^2; u_k = cos(0.3 k) on both inputs (the bounds do not depend on u). Design 1
  (cooperative) cannot be built: state 2 is unmeasured, so column 2 of A - L C is A's, whose entry
  A[1,2] = -0.7 < 0 can never be made nonnegative (the table prints the reason). Design 2 (the
  coordinate transformation): eig(A - L C) placed at 0.2 and 0.4, R = diag(0.2, 0.4), P from the
  Sylvester equation. Design 3 (TNL): eig(T A - L C) at 0.2 and 0.4, N = 0.5 pinv(C). Design 4
  (bank): design 2's gain, and per state the gain of least steady-state width found by search.
  The paper gives no widths to compare with; the closed-form steady-state widths (in parentheses)
  are the independent check of the measured ones.
seed: 2
steps: 400
monte_carlo: {runs: 200}
system:
  time: discrete
  dt: 1.0
  A: [[0.3, -0.7], [0.6, -0.5]]
  B: [[1.0, 0.0], [0.0, 1.0]]
  C: [[1.0, 0.0]]
  D: [[1.0, 0.0], [0.0, 1.0]]
  w_bound: [0.5, 0.5]
  v_bound: [0.1]
  x0_box: [[-1.0, -1.0], [1.0, 1.0]]
designs:
  poles: [0.2, 0.4]
  tnl_poles: [0.2, 0.4]
  tnl_output_weight: 0.5
expect:
  # Issue 9 audit: containment is the invariant every interval observer must keep; added, the measured
  # widths against the closed-form steady state (the fixed point of the width recursion,
  # IntervalObserver.steady_widths, printed in parentheses). The bank's x1 is not checked against its
  # closed form: it is the measurement box (2 |v| = 0.2), which the closed form of one member ignores.
  - {metric: transformation.margin, value: 0.0, compare: at_least, statistic: min, basis: invariant,
     source: "interval observer guarantee", note: "lower <= x <= upper on every sample of every run"}
  - {metric: tnl.margin, value: 0.0, compare: at_least, statistic: min, basis: invariant, source: "interval observer guarantee", note: "containment"}
  - {metric: bank.margin, value: 0.0, compare: at_least, statistic: min, basis: invariant, source: "interval observer guarantee", note: "containment"}
  - {metric: transformation.width_x1, value: 23.370833, rel_tolerance: 1.0e-6, basis: closed_form, source: "steady-state width, fixed point of the recursion"}
  - {metric: transformation.width_x2, value: 25.995833, rel_tolerance: 1.0e-6, basis: closed_form, source: "steady-state width, fixed point of the recursion"}
  - {metric: tnl.width_x1, value: 11.785417, rel_tolerance: 1.0e-6, basis: closed_form, source: "steady-state width, fixed point of the recursion"}
  - {metric: tnl.width_x2, value: 25.995833, rel_tolerance: 1.0e-6, basis: closed_form, source: "steady-state width, fixed point of the recursion"}
