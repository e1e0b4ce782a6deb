# Wu & Lin 1996, example 3 (Fig. 5): wrist (orientation) degeneracy.  Full 6-D task to the
# ready-pose wrist centre (-0.0203, 0.1501, 0.8649) with R = I (rpy 0): at the target
# q5 = 0 (joints 4 and 6 aligned).  Start joints 1-3 as in example 1 (numerical IK
# refinement of (-21.27, -82.41, 54.18) deg), joints 4-6 = (0, 28.2, 21.3) deg.
# The desired rotation R = I: command.rpy = (0, 0, 0).
# Orientation error: the quaternion vector part u sin(theta/2), doubled (orientation_scale:
# unit_gain) so that K_P = 64, K_D = 16 is the spec's double pole at -8 in the rotational
# directions too (as printed, the half-angle error gives poles near -2.3 and -13.7).
name: wu_lin_ex3_drrac
description: "PUMA 560, DRRAC, example 3: wrist singularity at the target (q5 = 0)"
experiment: wu_lin_ex3
variant: drrac
robot:
  name: puma560
  end_effector: wrist_center
controller: !ResolvedAcceleration
  method: drrac
  task: full
  orientation_error: quaternion
  orientation_scale: unit_gain
  K_P: 64
  K_D: 16
  period: 0.003
  damping: wu_lin_eq26
  rho_max: 0.02
  sigma_0: 0.02
initial:
  q: [-21.26997397, -82.41299447, 54.18222863, 0, 28.2, 21.3]
  unit: deg
command:
  position: [-0.0203, 0.1501, 0.8649]
  rpy: [0, 0, 0]
duration: 6.0
# Integration: RK3 at accuracy 1e-4 (twice as fast as 1e-6; the claims' metrics stay within
# 1e-4 relative of a 1e-9 run, tests/test_wu_lin_measures.py).
simulation: {accuracy: 1.0e-4}
