# Chiaverini, Sciavicco & Siciliano: accuracy against robustness of the inverse
# differential kinematics strategies, on one straight wrist-centre and orientation line.
# Same start as puma_ik_through_wrist; the end position is 1.04 m from the base axis,
# beyond the reach of the wrist centre (a2 + d4 = 0.864 m from the shoulder), so every
# strategy meets the elbow (workspace-boundary) singularity on the way.
name: puma_ik_outside_workspace
description: "PUMA 560, inverse kinematics strategies on a line ending outside the workspace"
experiment: puma_ik
variant: outside_workspace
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
  position: [0.75, 0.73, 0.9]
  rpy: [-6.9774, 9.369565, 13.520872]
duration: 5.0
# The plain pseudoinverse's joint angles grow without bound at the boundary; a loose state
# bound lets the other strategies finish (the metrics mark a strategy whose joint speeds
# pass 1e4 rad/s as diverged).
simulation: {state_bound: 1.0e+12}
# The line ends outside the workspace on purpose (the strategies are compared on how they
# fail): the task is not achieved, as intended.
task_expected: false
