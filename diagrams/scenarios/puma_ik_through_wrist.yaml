# Chiaverini, Sciavicco & Siciliano: accuracy against robustness of the inverse
# differential kinematics strategies, on one straight wrist-centre and orientation line.
# The line is built around a pose X_m = X(q_m) of the wrist singularity (q5 = 0 for
# q_m = (-5, -60, 50, 30, 0, -20) deg) with the task twist V = J(q_m) dq of
# dq = (10, 8, -8, 0, 20, 0) deg: start X_m exp(-V), end X_m exp(+V) (position p_m -/+ v,
# rotation exp(-/+[w]) R_m), so the straight line (linear position, slerp orientation)
# passes exactly through X_m at its midpoint. The initial joints are the IK of the start
# (Newton from q_m - dq, residual 1e-16).
name: puma_ik_through_wrist
description: "PUMA 560, inverse kinematics strategies on a line through the wrist singularity (q5 crosses 0)"
experiment: puma_ik
variant: through_wrist
robot: {name: puma560, end_effector: wrist_center}
controller: !DifferentialIk
  task: full
  orientation_error: angle_axis
  K: 50
  period: 0.001
  singular_joint: 4
  trajectory: {duration: 4.0, start_time: 0.5, time_law: quintic}
  strategies:
    - {kind: pseudoinverse}
    - {kind: pseudoinverse_rows}
    - {kind: modified_pseudoinverse, joint: 4, border_deg: 10}
    - {kind: transpose, K: 50}
    - {kind: dls, damping: 0.05}
    - {kind: dls_manipulability, w0: 0.02, damping_max: 0.05}
    - {kind: dls_smallest_singular_value, epsilon: 0.1}
    - {kind: dls_selective, epsilon: 0.1}
    - {kind: dls_region, joint: 4, epsilon: 0.1745, damping_max: 0.05}
initial:
  q: [-20.964938, -69.44059, 59.319023, 42.986807, -20.530514, -27.62875]
  unit: deg
command:
  position: [0.161077, 0.157728, 0.7668]
  rpy: [-6.9774, 9.369565, 13.520872]
duration: 5.0
