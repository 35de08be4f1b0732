# seed 000 bat-tuned gains (loop seed000_bat_tuning, config seed000_bat_tuning, bat seed 0)
# 30 bats x 60 iterations, 1 robot(s) per bat, kappa 1, effort weights {'mean_power': 0.02, 'saturation': 0.05}
# tuned cost 2.50718 mm (hand-chosen 2.69712 mm); tracking RMSE 2.269 mm, power 10.98 W on case 'proposed' of seed000_comparison.yaml with ['sim.duration=10', 'monte_carlo.seed=1000', 'seed=1000']
# date 2026-12-13; command: wheelsim run configs/seed000_bat_tuning.yaml --check --out /tmp/bt_full2
q_p:
- 751314.7554871168
- 751314.7554871168
- 9470322.53726958
q_d:
- 14.195954466259517
- 14.195954466259517
- 119.25636030460191
r:
- 1.0
- 1.0
- 1.0
omega0:
- 15.467680713145855
- 15.467680713145855
- 30.669064797336254
