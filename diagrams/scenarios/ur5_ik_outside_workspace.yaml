# Chiaverini, Sciavicco & Siciliano, on a published arm: the same comparison as the PUMA
# 560's, on the UR5 of example-robot-data through its own wrist singularity (q5 = 0: the
# axes of joints 4 and 6 align), to show the strategies are not PUMA-specific.
# Same start as ur5_ik_through_wrist; the end lies 1.2 m from the base axis, beyond the
# UR5's reach (about 0.85 m).
name: ur5_ik_outside_workspace
description: "UR5, inverse kinematics strategies on a line ending outside the workspace"
experiment: ur5_ik
variant: outside_workspace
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
  position: [0.9, 0.85, 0.66402]
  rpy: [60.333083, 47.199442, 174.113788]
duration: 5.0
# the plain pseudoinverse's joints grow without bound: a loose state bound lets the others finish
simulation: {state_bound: 1.0e+12}
# The line ends outside the workspace on purpose (the strategies are compared on how they
# fail): the task is not achieved, as intended.
task_expected: false
