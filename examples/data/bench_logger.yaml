# Column map of bench_logger.csv (semicolon-separated; time in ms, PWM duty in percent of the
# 12 V supply, cumulative encoder ticks, current in mA). wheelsim identify bench_logger.csv
# --columns bench_logger.yaml; see docs/identify.md for every key.
description: another logger's layout, forward and reverse PWM steps
delimiter: ";"
columns:
  time: {name: t_ms, unit: ms}
  pwm: {name: duty_pct, scale: 0.01}     # percent -> fraction of full scale
  counts: enc_ticks
  current: {name: i_mA, unit: mA}
driver:
  supply: 12.0                           # V = duty x supply
encoder:
  counts_per_rev: 960                    # 240-line quadrature encoder on the motor shaft
motor:
  torque_constant: 0.0235                # K_t [N m/A]
  back_emf_constant: 0.0235              # K_e [V s/rad]
  resistance: 2.1                        # R_a [ohm]
  armature_open: true
identification:
  friction: coulomb
  min_dwell: 0.3
