# Wu & Lin 1996, Fig. 1: planar two-link arm (0.5 m links) at the workspace boundary.
# Start: tip on the y axis at (0, 0.6) (q1 = 90 - acos(0.6) = 36.8699 deg,
# q2 = 2 acos(0.6) = 106.2602 deg); target (0, 1.3) on the y axis, outside the reach
# of 1.0 m.  The nearest reachable point is the boundary point B = (0, 1.0).
name: planar_2link_boundary_darac
description: "planar two-link arm, DARAC: tip along the y axis to a target outside the reach"
experiment: planar_2link_boundary
variant: darac
robot:
  name: planar_2link
  end_effector: tip
controller: !ResolvedAcceleration
  method: darac
  task: xy
  K_P: 64
  K_D: 16
  period: 0.003
  damping: wu_lin_eq26
  rho_max: 0.02
  sigma_0: 0.02
initial:
  q: [36.869898, 106.260205]
  unit: deg
command:
  position: [0.0, 1.3, 0.0]
duration: 4.0
