# Universal Robots UR5 (example-robot-data) under joint PD + gravity compensation, from a
# bent pose to one 30 deg away in every joint. The published URDF has no rotor inertia and
# no joint damping, so the gains follow the bare link inertias: K_P = M_ii w^2 and
# K_D = 2 M_ii w (critical damping) with M_ii the mass-matrix diagonal at the start,
# (2.17, 3.31, 0.85, 0.24, 0.25, 0.017) kg m^2, rounded; w = 8 rad/s, except 7.4 rad/s on
# the shoulder lift joint, whose first torque (PD on a 30 deg error plus 38 N m of gravity,
# 132 N m) then stays well below its 150 N m limit. Settles to 0.1 deg in about 1.5 s (the
# joints are coupled); final error below 0.01 deg.
# Sampled at 1 ms: K_D T / M_ii <= 0.02 on every joint, far below 2.
name: ur5_pd_gravity
description: "UR5: joint PD + gravity compensation, sampled at 1 ms, 30 deg in every joint"
experiment: ur5_pd_gravity
robot:
  name: ur5
  end_effector: tool0
controller: !JointPd
  K_P: [140, 180, 55, 15, 16, 1.1]
  K_D: [35, 49, 14, 3.9, 4.0, 0.27]
  period: 0.001
initial:
  q: [0, -60, 60, -90, -90, 0]
  unit: deg
command:
  q: [30, -90, 90, -60, -60, 30]
  unit: deg
duration: 2.0
