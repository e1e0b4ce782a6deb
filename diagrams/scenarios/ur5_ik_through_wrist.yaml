# Chiaverini, Sciavicco & Siciliano, on a published arm: the same comparison as the PUMA
# 560's, on the UR5 of example-robot-data through its own wrist singularity (q5 = 0: the
# axes of joints 4 and 6 align), to show the strategies are not PUMA-specific.
# Constructed as puma_ik_through_wrist: X_m = X(q_m), q_m = (10, -100, 80, -60, 0, 30)
# deg (q5 = 0), twist V = J(q_m) dq with dq = (10, 8, -8, 0, 20, 0) deg; the line from
# X_m exp(-V) to X_m exp(+V) passes through X_m at its midpoint. Initial joints: the IK
# of the start (Newton from q_m - dq).
name: ur5_ik_through_wrist
description: "UR5, inverse kinematics strategies on a line through the wrist singularity (q5 crosses 0)"
experiment: ur5_ik
variant: through_wrist
robot: {name: ur5, end_effector: tool0}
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
  q: [-0.431048, -107.312067, 87.002849, -59.623427, -19.971748, 28.124518]
  unit: deg
command:
  position: [0.366665, 0.327821, 0.66402]
  rpy: [60.333083, 47.199442, 174.113788]
duration: 5.0
