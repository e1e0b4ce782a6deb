# UFactory xArm7 (7-DOF, example-robot-data) under DRRAC: full 6-D pose task of link_eef
# from the 'home' configuration (0, -30, 0, 30, 0, 60, 0) deg to a reachable pose: the
# forward kinematics of q = (20, -10, 10, 50, -10, 60, 10) deg (computed once offline
# with the same model), p = (0.3605511718, 0.2010536613, 0.3632618845) m,
# rpy = (169.6808877219, -1.1239754804, 24.9772935588) deg.  The 6x7 Jacobian is wide:
# DRRAC also removes the self-motion (null-space) velocity every sample.
name: xarm7_drrac_pose
description: "xArm7, DRRAC, full 6-D pose step to a reachable pose"
source: resolved_acceleration
robot:
  name: xarm7
  end_effector: link_eef
controller: !ResolvedAcceleration
  method: drrac
  task: full
  orientation_error: quaternion
  K_P: 64
  K_D: 16
  period: 0.003
  damping: wu_lin_eq26
  rho_max: 0.02
  sigma_0: 0.02
initial:
  configuration: home
command:
  position: [0.3605511718, 0.2010536613, 0.3632618845]
  rpy: [169.6808877219, -1.1239754804, 24.9772935588]
duration: 3.0
