# UFactory xArm7 (7-DOF, example-robot-data) under DRRAC: full 6-D pose task of link_eef
# from the 'home' configuration (0, -30, 0, 30, 0, 60, 0) deg to a reachable pose: the
# forward kinematics of q = (20, -10, 10, 50, -10, 60, 10) deg (computed once offline
# with the same model), p = (0.3605511718, 0.2010536613, 0.3632618845) m,
# rpy = (169.6808877219, -1.1239754804, 24.9772935588) deg.  The 6x7 Jacobian is wide:
# DRRAC also removes the self-motion (null-space) velocity every sample.
# Period 0.3 ms, not the paper's 3 ms: the URDF's viscous joint damping (2-10 N m s/rad) on
# the light wrist links acts with time constants below 0.1 ms, so a torque held for a
# sample cannot cancel it (the "ideal computed torque" assumption fails). Measured with the
# orientation gain at its stated value (orientation_scale: unit_gain): at 3 ms the
# orientation error stalls around 0.05-0.1 rad, at 1 ms it still wanders between 0.005 and
# 0.07 rad over the 3 s, at 0.3 ms it is below 1e-3 rad from t = 2.5 s.
# The plant stays continuous (RK3, stiff: the fastest wrist damping mode has a 69 us time
# constant). A discrete plant (simulation.plant_time_step, TAMSI or SAP) was measured
# against RK3 at accuracy 1e-9 over the 3 s: at 0.3 ms (about 4x faster than RK3) the final
# orientation error is 5e-10 rad instead of 7e-4 rad (the held torque's transient is gone;
# q is 0.04 rad off), at 0.15 ms (TAMSI) joint 7 drifts into its limit, at 0.1 ms (3x
# faster) the residual metrics are 28-34 % off, and the steps that keep q within 1e-3 rad
# (37.5 us: 5e-4 rad, about 1.5x faster) still move the residual joint speeds by 7 %.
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
  period: 0.0003
  damping: wu_lin_eq26
  rho_max: 0.02
  sigma_0: 0.02
initial:
  configuration: home
command:
  position: [0.3605511718, 0.2010536613, 0.3632618845]
  rpy: [169.6808877219, -1.1239754804, 24.9772935588]
duration: 3.0
