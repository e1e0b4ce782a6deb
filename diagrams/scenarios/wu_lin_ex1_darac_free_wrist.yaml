# Wu & Lin 1996, example 1 (Fig. 3): an infeasible region (inside the wrist-centre
# singular cylinder, radius d2 + d3 = 0.1501 m) lies between start and target.
# Start joints q1..q3: the paper's (-21.27, -82.41, 54.18) deg refined by a numerical IK
# solve (done once offline) so that the wrist centre is exactly at (-0.1, 0.2, 0.8);
# the paper's rounded values give (-0.09997, 0.19999, 0.8).
# Variant: the WRIST FREE. The position task uses the 3x6 wrist-centre Jacobian and
# nothing holds joints 4-6 (their Jacobian columns are zero, so DARAC commands them no
# acceleration and any wrist velocity picked up during the passes near the singular
# circle persists): compare wu_lin_ex1_darac, which holds the wrist as the spec allows.
name: wu_lin_ex1_darac_free_wrist
description: "PUMA 560, DARAC, example 1 with the wrist free (3x6 Jacobian, nothing holds joints 4-6)"
experiment: wu_lin_ex1
variant: darac_free_wrist
robot:
  name: puma560
  end_effector: wrist_center
controller: !ResolvedAcceleration
  method: darac
  task: position
  K_P: 64
  K_D: 16
  period: 0.003
  damping: wu_lin_eq26
  rho_max: 0.02
  sigma_0: 0.02
initial:
  q: [-21.26997397, -82.41299447, 54.18222863, 0, 0, 0]
  unit: deg
command:
  position: [0.15, -0.15, 0.6]
duration: 6.0
# Integration: RK3 at accuracy 1e-4 (twice as fast as 1e-6; the claims' metrics stay within
# 1e-4 relative of a 1e-9 run, tests/test_wu_lin_measures.py).
simulation: {accuracy: 1.0e-4}
