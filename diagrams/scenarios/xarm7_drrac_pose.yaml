# UFactory xArm7 (7-DOF, example-robot-data) under DRRAC: full 6-D pose task of link_eef
# from the 'home' configuration (0, -30, 0, 30, 0, 60, 0) deg to a reachable pose: the
# forward kinematics of q = (20, -10, 10, 50, -10, 60, 10) deg (computed once offline
# with the same model), p = (0.3605511718, 0.2010536613, 0.3632618845) m,
# rpy = (169.6808877219, -1.1239754804, 24.9772935588) deg.  The 6x7 Jacobian is wide:
# DRRAC also removes the self-motion (null-space) velocity every sample.
# Period 1 ms, not the paper's 3 ms: the URDF's viscous joint damping (2-10 N m s/rad) on
# the light wrist links acts with time constants below 3 ms, so a torque held for 3 ms
# cannot cancel it (the "ideal computed torque" assumption fails; at 3 ms the orientation
# error stalls around 0.05-0.1 rad).
name: xarm7_drrac_pose
description: "xArm7, DRRAC, full 6-D pose step to a reachable pose"
experiment: xarm7_drrac_pose
robot:
  name: xarm7
  end_effector: link_eef
controller: !ResolvedAcceleration
  method: drrac
  task: full
  orientation_error: quaternion
  K_P: 64
  K_D: 16
  period: 0.001
  damping: wu_lin_eq26
  rho_max: 0.02
  sigma_0: 0.02
initial:
  configuration: home
command:
  position: [0.3605511718, 0.2010536613, 0.3632618845]
  rpy: [169.6808877219, -1.1239754804, 24.9772935588]
duration: 3.0
