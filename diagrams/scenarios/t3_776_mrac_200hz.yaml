# Tosunoglu 1986, chapter 6: the Cincinnati Milacron T3-776 (urdf/t3_776.urdf, tables
# 6.6-6.8) under MRAC (structure 4) with integral feedback (order 18 error system). K1 =
# diag(-79 x3, -139 x3), K2 = diag(-17 x3, -22 x3), K3 = diag(63 x3, 198 x3): poles -1, -7,
# -9 (joints 1-3) and -2, -9, -11 (joints 4-6). Q = 0.5 I: the thesis's printed P table
# solves A^T P + P A = -0.5 I exactly although its text states Q = I (an open factor of 2,
# see the family's docs); state order [e, de/dt, e_a3], de_a3/dt = -e. S_i = R_i = 10^k I, k
# lost [G]: on per-unit signals (angles per rad, rates per rad/s, u_r and the adaptive
# voltage per voltage_base_V, v per sigma_max(C): systems.adaptive_control.kernels.per_unit_gains) k
# = 0, i.e. R_i = S_i = I, the plain reading; the report's scan judges the adaptation over k
# = -3 ... +1. Discrepancy: the reference robot (and the controller's model) carries 5 lbm
# (2.268 kg) at the hand throughout and 5 lbm more from t = 0.7 s (weight only), and has the
# table-6.9 motors (the plant the table-6.8 ones: rotor inertias up to 50 % apart).
# Nonlinear model terms refreshed at 200 Hz. Initial plant joints (0, 50, 10, 50, 0, -40)
# deg [RM], where the reference robot starts too; it moves to the reference joints (-5, 70,
# -25, 100, 50, -90) deg [G: joint 2 lost] under its own PD + gravity law (gains [G]: a
# quarter of an earlier 20000/10000 choice, for a motion within about 1.5x the holding
# voltage) and the plant follows. Twin: <name>_no_adaptation (adaptation: none).
name: t3_776_mrac_200hz
description: "T3-776, MRAC with integral feedback, payload discrepancy, model terms at 200 Hz"
experiment: t3_776_mrac
variant: 200hz
robot: {name: t3_776}
controller: !ModelReferenceAdaptive
  K1: [-79, -79, -79, -139, -139, -139]
  K2: [-17, -17, -17, -22, -22, -22]
  K3: [63, 63, 63, 198, 198, 198]
  Q: 0.5
  adaptation: structure4
  R_gains: [1.0, 1.0, 1.0]  # R_i = S_i = 10^k I with k = adaptation_exponent = 0 [G]
  S_gains: [1.0, 1.0, 1.0]
  adaptation_exponent: 0.0
  refresh_rate_hz: 200.0
  # No voltage rating: the thesis states none and clips nothing. voltage_base_V is the
  # voltage unit of the per-unit adaptation gains, not a limit [G]: ~1.5x the 962 V the
  # T3-776 data need to hold joint 2 against gravity (k absorbs any other choice).
  voltage_base_V: [1500.0]
  plant_actuator: second_order  # the thesis's model order: L = 0 motors (its ch. 6)
  motors: t3_776
  reference:
    K_P: [5000, 5000, 2500, 500, 500, 250]
    K_D: [5000, 5000, 2500, 500, 500, 250]
    q0: [0, 50, 10, 50, 0, -40]
    payload_kg: 2.26796
    payload_step: {mass_kg: 2.26796, t_step: 0.7}
initial: {configuration: initial}
command: {q: [-5, 70, -25, 100, 50, -90]}
duration: 8.0
# Integration: RK3 at accuracy 1e-4 (about twice as fast as 1e-6; the claims' metrics
# move by at most 2e-4 of themselves and far less than their thresholds' noise band,
# tests/test_adaptive_scenarios.py).
simulation: {log_period: 0.005, accuracy: 1.0e-4}
