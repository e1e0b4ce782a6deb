# Wu & Lin 1996, example 1 (Fig. 3): an infeasible region (inside the wrist-centre
# singular cylinder, radius d2 + d3 = 0.1501 m) lies between start and target.
# Start joints q1..q3: the paper's (-21.27, -82.41, 54.18) deg refined by a numerical IK
# solve (done once offline) so that the wrist centre is exactly at (-0.1, 0.2, 0.8);
# the paper's rounded values give (-0.09997, 0.19999, 0.8).
# Wrist held (spec: position task with the 3x3 wrist-centre Jacobian of joints 1-3, or
# 3x6 with the wrist held): joints 4-6 are held at their start angles by a joint PD with
# the task gains; the wrist centre does not depend on them, so the task is resolved over
# joints 1-3 exactly as with the 3x3 Jacobian.
name: wu_lin_ex1_darac
description: "PUMA 560, DARAC, example 1: infeasible region between start and target"
experiment: wu_lin_ex1
variant: darac
robot:
  name: puma560
  end_effector: wrist_center
controller: !ResolvedAcceleration
  method: darac
  task: position
  held_joints: [3, 4, 5]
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
