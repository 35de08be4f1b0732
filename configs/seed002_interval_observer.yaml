# Seed 002 sec. 3, Figure 2 and Table 2: interval estimation of X1 = v, X2 = omega and X3 = d (the
# lumped disturbance as the extended state of eq. 13) on seed 002's robot, four designs.
name: seed002_interval_observer
loop: seed002_interval_observer
description: >
  Seed 002's robot (Table 1) driven by piecewise-constant wheel torques (1/1, 2/1, 1.5/2 N m from
  t = 0, 4, 7 s) with a lumped disturbance added at the wheels: a smooth 2 N m step on both wheels
  (raised cosine, 1 s, from t = 3 s: an input disturbance / external force of 32 N) and a 0.5 N m,
  0.5 Hz sine on the right wheel (a yaw torque). v and omega are measured every 1 ms with uniform
  noise of +-0.005 m/s and +-0.01 rad/s. Each design of wheelsim.estimation.interval runs on the
  model of eq. (13) for x = [v, omega, d], sampled at 1 ms (exact discretisation, held
  measurements accounted for). 20 runs, each with its own noise.
notes: >
  MODEL ERROR THE BOUNDS COVER. The robot's velocity dynamics are exactly eq. (31) (equal wheels, no
  slip; the nonlinearity is in the pose kinematics, which the observers do not use), so the only
  model error is the lumped disturbance: d = b1 (d_R + d_L) on v' (X3) and w_omega = b2 (d_R - d_L)
  on omega'. The observers are told |w_omega| <= 0.38 and |d'| <= 1.21 (b2 = 0.75, b1 = 0.1538:
  the disturbance profile reaches 0.375 and 1.2083; the loop refuses a bound below what the profile
  can do, and bounds.use_* print the fraction used). x(0) in [-0.05, 0.05] x [-0.05, 0.05] x [-0.5, 0.5].
  SAMPLED MODEL (observer.model: seed002_sampled). The loop holds the torques, hence d and w_omega,
  over each 1 ms sample and d steps at the sample instants; the observers run on the exact discrete
  model of that (seed002_sampled_model: d held enters v like an input, its step bounded by
  |d'| T = 1.21e-3), with the continuous poles below mapped by z = e^{sT}. The continuous model of
  eq. (13) (observer.model: seed002_extended) assumes a d that moves continuously and can miss a
  held-then-stepping d by O(|d'| T^2); its widths differ by < 1 %.
  DESIGN CHOICES. Design 1 (cooperative, Gouze 2000) cannot be built: X3 is unmeasured and A_33 = 0,
  so A_d - L C keeps a 1 on its diagonal (continuous: A - L C a 0) for every L (REFERENCES.md found the same); the table says
  so. Design 2 (coordinate transformation, Raissi, Efimov & Zolghadri 2012 / Mazenc & Bernard 2011)
  by its authors' recipe: with no cooperative gain to reuse, L places eig(A - L C) at -10, -12, -15
  (the rule of thumb of observer poles 3-5 times faster than the plant's fastest, |a2| = 3 1/s),
  R = diag(-10, -12, -15) (Metzler, the spectrum of A - L C), P from the Sylvester equation
  P A - R P = Q C, bounds mapped back with S+/S-. Design 3 (TNL, eqs. 32-34 corrected):
  N = 0.5 pinv(C), eig(T A - L C) at -10, -12, -15. Design 4 (ours): a bank of design 2 and, per
  state, the transformation gain of least steady-state width (search from design 2's gain), boxes
  intersected with each other and with the measurement boxes and fed back at every sample.
  Design 4's advantage has two sources: the per-state search (what a re-tuned design 2 could reach
  for one state at a time) and the intersection; docs/seed002_interval_observers.md separates them.
seed: 2
sim:
  dt: 0.001
  duration: 10.0
  record_period: 0.001
monte_carlo: {runs: 20}
command:
  values: [[1.0, 1.0], [2.0, 1.0], [1.5, 2.0]]
  times: [0.0, 4.0, 7.0]
disturbance:
  steps: [[3.0, 1.0, [2.0, 2.0]]]
  sines: [[0.5, 0.0, [0.5, 0.0]]]
observer:
  period: 0.001
  model: seed002_sampled
  noise_bound: [0.005, 0.01]
  w_bound: [0.38, 1.21]
  x0_box: [[-0.05, -0.05, -0.5], [0.05, 0.05, 0.5]]
designs:
  transformation_poles: [-10.0, -12.0, -15.0]
  tnl_poles: [-10.0, -12.0, -15.0]
  tnl_output_weight: 0.5
metrics_start: 2.0
expect:
  # Issue 9 audit. Removed: ratio.v <= 0.8 and ratio.omega <= 0.8 held by construction: the bank
  # intersects its boxes with the measurement boxes, so its v and omega widths are at most 2 x the noise
  # bounds, 0.01 / 0.1229 = 0.081 and 0.02 / 0.0786 = 0.254 of design 2's, whatever the observers do.
  # Kept: ratio.d (d is not measured, nothing bounds it but the observers) and containment.
  - {metric: transformation.margin, value: 0.0, compare: at_least, statistic: min, basis: invariant,
     source: "interval observer guarantee", note: "containment"}
  - {metric: tnl.margin, value: 0.0, compare: at_least, statistic: min, basis: invariant, source: "interval observer guarantee", note: "containment"}
  - {metric: bank.margin, value: 0.0, compare: at_least, statistic: min, basis: invariant, source: "interval observer guarantee", note: "containment"}
  - {metric: ratio.d, value: 0.8, compare: at_most, statistic: max, basis: paper,
     source: "seed 002 sec. 3, Fig. 2, Table 2 (tighter than the coordinate transformation)",
     note: "design 4 at least 20 % narrower than design 2 on the unmeasured disturbance (the 20 % is ours)"}
