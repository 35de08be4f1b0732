# Seed 000 sec. 4: the bat tuning of the proposed controller (bat algorithm, Yang 2010; docs/bat_algorithm.md),
# 30 bats x 60 iterations over the LQR weights and the GPI observer bandwidth: the seed's single-point tuning of
# its own method. The FAIR comparison (every method tuned alike, accuracy against power) is the fronts: section of
# configs/seed000_comparison.yaml. The tuned gains go to the run folder (tuned_gains.yaml) and, with
# --write-tuned only, to tuning.gains_output. docs/seed000_bat_tuning.md.
name: seed000_bat_tuning
loop: seed000_bat_tuning
description: >
  Bat-algorithm tuning of the seed 000 "proposed" controller (double-integrator LQR + GPI observer of order 2 on
  the pose) on the comparison scenario's uncertain case: the reference omni robot chasing the ten-target path
  for 10 s at 1 kHz with pose and target sensor noise, the force/torque pulses of the first 10 s and the
  switching contact radius. Six parameters, log-scaled: q_p, q_d, omega_0 shared by x and y, and q_p, q_d,
  omega_0 of theta (r = 1). Every iteration scores the whole population in ONE compiled batched run.
notes: >
  ASSUMPTIONS, ours (the seed states no objective, no bounds, no horizon): cost per run J = 1000 x tracking RMSE
  [mm] + 0.02 mm/W x mean electrical power [W] + 0.05 mm/% x saturated share [%]; a bat's cost is
  mean + kappa x std of J over its robots, kappa = 1. With robots_per_bat = 1 (shipped, the fast case) every
  bat flies the NOMINAL robot; robots_per_bat = 8 flies runs 0-7 of the base scenario's Monte Carlo batch
  (robust tuning). The base overrides move the Monte Carlo and noise seeds to 1000, so the robots and noise
  tuned on are not the 50 robots (seed 2024) and noise (seed 7) of the comparison. Bat 0 starts at the
  comparison's hand-chosen gains (case proposed_hand: omega_n = 25 rad/s, zeta = 0.8, omega_0 = 40 rad/s), the others uniformly in
  the log box; the bat algorithm's own settings are Yang's (alpha = gamma = 0.9, f in [0, 2]).
seed: 0                         # the bat algorithm's generator (initial positions, loudness, pulse rates, every draw)
base:
  config: seed000_comparison.yaml
  case: proposed_hand           # the hand-chosen gains (bat 0's start; the comparison's cases no longer read this tuning's output)
  overrides: ["sim.duration=10", "monte_carlo.seed=1000", "seed=1000"]
tuning:
  n_bats: 30
  n_iterations: 60
  robots_per_bat: 1
  kappa: 1.0
  effort_weights: {mean_power: 0.02, saturation: 0.05}
  q_p: [1.0e3, 1.0e7]           # omega_n = q_p^(1/4): 5.6 - 56 rad/s
  q_d: [1.0, 1.0e4]
  omega0: [10.0, 300.0]         # rad/s
  seed_hand_chosen: true
  bounds: clip
  gains_output: tuned/seed000_gains.yaml   # rewritten only with --write-tuned; always tuned_gains.yaml in the run folder
expect:
  # The tuning's own 'tuned <= hand' on the tuning robot holds by construction (bat 0 starts at the hand gains)
  # and is not checked. What can fail: the same two gain sets on robots and noise the tuner never saw (the base
  # config's own Monte Carlo runs 0-7, seed 2024, and noise seed 7, over the tuning's 10 s horizon).
  - metric: heldout_tuned_over_hand.cost_ratio
    value: 1.0
    compare: at_most
    basis: paper
    source: seed 000 sec. 4 (bat tuning improves the LQR + observer controller); held-out robots and noise (ours)
    note: the tuned gains cost less than the hand-chosen ones on 8 perturbed robots and noise the tuner did not see.
