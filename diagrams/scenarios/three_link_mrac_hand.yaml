# Tosunoglu 1986, chapter 3 simulations: the 3-link spatial arm (a reconstruction: the first
# three T3-776 joints with the wrist lumped into link 3, urdf/three_link.urdf) under
# model-reference adaptive control (structure 4), WITH integral feedback: K3 places the poles at -1, -7, -9
# (the T3-776 joints-1-3 design: K1 = -79, K2 = -17, K3 = 63 per joint).
# Gains (thesis): K1 = diag(-13.5, -13.5, -20), K2 = diag(-10.5, -10.5, -12) (error poles
# -1.5, -9 for joints 1-2 and -2, -10 for joint 3), Q = 5 I; S = (2, 2, 1) [RM].
# R = 1e-4 x (2, 3, 1) [G]: the thesis's units are lost; in SI with voltage inputs the
# listed R = (2, 3, 1) makes the adaptive voltage dominate (tens of kV), so it is scaled.
# Parameter mismatch: the ideal robot (reference model, and the controller's model of the
# arm) carries a 20 kg payload at the wrist and has the table-6.9 motors; the plant has none
# and the table-6.8 motors. Plant: third-order motors (inductances a guess [G]).
# The reference robot rests at the commanded joints; the plant starts 5-35 deg away.
name: three_link_mrac_hand
description: "3-link arm, MRAC with integral feedback in hand coordinates (wrist-centre position)"
experiment: three_link_mrac
variant: hand
robot: {name: three_link}
controller: !ModelReferenceAdaptive
  K1: [-79, -79, -79]
  K2: [-17, -17, -17]
  K3: [63, 63, 63]
  Q: 5.0
  adaptation: structure4
  coordinates: hand        # chapter 4: error in the wrist-centre position (3 rows = 3 joints)
  task: position
  min_singular_value: 0.01  # emergency stop near a singular configuration
  stop_after_s: 6.0         # ... or if the hand error is not within 1 mm after 6 s
  stop_tolerance: 0.001
  R_gains: [2.0e-4, 3.0e-4, 1.0e-4]
  S_gains: [2, 2, 1]
  plant_actuator: third_order
  motors: three_link
  reference: {K_P: [2000, 2000, 1000], K_D: [1000, 1000, 500], payload_kg: 20.0}
initial: {configuration: initial}
command: {q: [-5, 70, -25]}
duration: 8.0
simulation: {log_period: 0.005}
