# Tosunoglu 1986, chapter 6: the Cincinnati Milacron T3-776 (urdf/t3_776.urdf, tables
# 6.6-6.8) under MRAC (structure 4) with integral feedback (order 18 error system).
# K1 = diag(-79 x3, -139 x3), K2 = diag(-17 x3, -22 x3), K3 = diag(63 x3, 198 x3): poles
# -1, -7, -9 (joints 1-3) and -2, -9, -11 (joints 4-6). Q = 0.5 I (reproduces the thesis's
# P table with state order [e, de/dt, e_a3], de_a3/dt = -e). S_i = R_i = 10^k I, k lost:
# k = -4 here [G]. Payload discrepancy: the reference robot (and the controller's model)
# carries 5 lbm (2.268 kg) at the hand throughout and 5 lbm more from t = 0.7 s (weight
# only). Nonlinear model terms refreshed at 50 Hz. Initial plant joints (0, 50, 10, 50, 0,
# -40) deg [RM]; reference joints (-5, 70, -25, 100, 50, -90) deg [G: joint 2 lost].
name: t3_776_mrac_50hz
description: "T3-776, MRAC with integral feedback, payload discrepancy, model terms at 50 Hz"
experiment: t3_776_mrac
variant: 50hz
robot: {name: t3_776}
controller: !ModelReferenceAdaptive
  K1: [-79, -79, -79, -139, -139, -139]
  K2: [-17, -17, -17, -22, -22, -22]
  K3: [63, 63, 63, 198, 198, 198]
  Q: 0.5
  adaptation: structure4
  R_gains: [1.0e-4, 1.0e-4, 1.0e-4]
  S_gains: [1.0e-4, 1.0e-4, 1.0e-4]
  refresh_rate_hz: 50.0
  plant_actuator: third_order
  motors: t3_776
  reference:
    K_P: [20000, 20000, 10000, 2000, 2000, 1000]
    K_D: [10000, 10000, 5000, 1000, 1000, 500]
    payload_kg: 2.26796
    payload_step_kg: 2.26796
    payload_step_time_s: 0.7
initial: {configuration: initial}
command: {q: [-5, 70, -25, 100, 50, -90]}
duration: 8.0
simulation: {log_period: 0.005}
