# Chiaverini, Sciavicco & Siciliano, on a published arm: the same comparison as the PUMA
# 560's, on the UR5 of example-robot-data through its own wrist singularity (q5 = 0: the
# axes of joints 4 and 6 align), to show the strategies are not PUMA-specific.
# As ur5_ik_through_wrist with the midpoint moved off the singularity across the motion:
# q_m' = q_m + (0, 0, 0, 90, 2, -90) deg (|q5| stays >= about 2 deg along the line).
name: ur5_ik_near_wrist
description: "UR5, inverse kinematics strategies on a line passing 2 deg from the wrist singularity"
experiment: ur5_ik
variant: near_wrist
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
  q: [-5.419938, -124.880558, 105.820737, -53.562317, -20.9436, 19.583621]
  unit: deg
command:
  position: [0.261477, 0.309223, 0.586745]
  rpy: [61.131178, 46.710542, 172.835803]
duration: 5.0
