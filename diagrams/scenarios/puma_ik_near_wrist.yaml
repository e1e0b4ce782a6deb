# Chiaverini, Sciavicco & Siciliano: accuracy against robustness of the inverse
# differential kinematics strategies, on one straight wrist-centre and orientation line.
# As puma_ik_through_wrist, but the line's midpoint is moved off the singularity, across
# the direction of motion: X_m = X(q_m') with q_m' = q_m + (0, 0, 0, 90, 2, -90) deg
# (q5 = 2 deg, q4 + q6 unchanged) and the same twist V; along the line q5 stays >= 2 deg
# (its minimum, about 2.0 deg, is asserted by the tests).
name: puma_ik_near_wrist
description: "PUMA 560, inverse kinematics strategies on a line passing 2 deg from the wrist singularity"
experiment: puma_ik
variant: near_wrist
# q4 starts at -142.7 deg, past the model's joint-4 limit (-110 deg); the kinematic study
# ignores joint limits, so they are allowed here, with a warning.
robot: {name: puma560, end_effector: wrist_center, joint_limits: warn}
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
  q: [-20.964938, -69.44059, 59.319023, -142.719727, 20.357564, 157.718896]
  unit: deg
command:
  position: [0.161077, 0.157728, 0.7668]
  rpy: [-8.841847, 8.692063, 13.61618]
duration: 5.0
