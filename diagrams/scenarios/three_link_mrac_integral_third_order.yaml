# BEYOND THE THESIS: three_link_mrac_integral with third-order plant motors (armature inductance L > 0,
# the inductances a guess [G]: diagrams/actuator_data.py), all else equal. The thesis's
# own runs use the simplified (L = 0) motors; this variant shows what the inductance
# changes (the report's model-order figure). No fixed-model twin.
#
# Tosunoglu 1986, chapter 3 simulations: the 3-link spatial arm (a reconstruction: the first
# three T3-776 joints with the wrist lumped into link 3, urdf/three_link.urdf) under
# model-reference adaptive control (structure 4), WITH integral feedback: K3 places the
# poles at -1, -7, -9 (the T3-776 joints-1-3 design: K1 = -79, K2 = -17, K3 = 63 per joint).
# Gains (thesis): K1 = diag(-13.5, -13.5, -20), K2 = diag(-10.5, -10.5, -12) (error poles
# -1.5, -9 for joints 1-2 and -2, -10 for joint 3), Q = 5 I; S = (2, 2, 1) [RM]. R = (2, 3,
# 1) [RM] on per-unit signals [G: the thesis's units are lost]: angles per rad, rates per
# rad/s, u_r and the adaptive voltage per voltage_base_V, v per sigma_max(C)
# (systems.adaptive_control.kernels.per_unit_gains). Parameter mismatch: the ideal robot (reference
# model, and the controller's model of the arm) carries a 60 kg payload at the wrist and has
# the table-6.9 motors; the plant has none and the table-6.8 motors. Plant: simplified
# motors (L = 0, the thesis's order). Plant and reference robot start together at the initial
# joints (0, 50, 10) deg (the thesis treats different initial positions as a disturbance);
# the reference robot moves to the command under its own PD + gravity law (u_r unlimited:
# no rating) and the plant follows it. Twin: <name>_no_adaptation (adaptation: none,
# all else equal).
name: three_link_mrac_integral_third_order
description: "3-link arm, MRAC (structure 4) with integral feedback: the offset vanishes; third-order motors (beyond the thesis)"
experiment: three_link_mrac
variant: integral_third_order
robot: {name: three_link}
controller: !ModelReferenceAdaptive
  K1: [-79, -79, -79]
  K2: [-17, -17, -17]
  K3: [63, 63, 63]
  Q: 5.0
  adaptation: structure4
  R_gains: [2.0, 3.0, 1.0]
  S_gains: [2, 2, 1]
  # No voltage rating: the thesis states none and clips nothing. voltage_base_V is the
  # voltage unit of the per-unit adaptation gains, not a limit [G]: ~1.5x the 962 V the
  # T3-776 data need to hold joint 2 against gravity (k absorbs any other choice).
  voltage_base_V: [1500.0]
  plant_actuator: third_order  # beyond the thesis: L > 0 [G]
  motors: three_link
  reference: {K_P: [2000, 2000, 1000], K_D: [1000, 1000, 500], payload_kg: 60.0,
              q0: [0, 50, 10]}
initial: {configuration: initial}
command: {q: [-5, 70, -25]}
duration: 8.0
# Integration: RK3 at accuracy 1e-4 (about twice as fast as 1e-6; the claims' metrics
# move by at most 2e-4 of themselves and far less than their thresholds' noise band,
# tests/test_adaptive_scenarios.py).
simulation: {log_period: 0.005, accuracy: 1.0e-4}
