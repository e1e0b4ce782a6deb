# Sciavicco & Siciliano's task augmentation on a spatial arm: the published xArm7 of
# example-robot-data (its STL meshes converted to OBJ collision geometry) moves its tool
# frame 0.3 m sideways on a straight line (quintic time law, 4 s) from the home pose; a
# 4 cm sphere at (0.10, 0.12, 0.64) m lies where the unconstrained forearm (link4) passes.
# The obstacle rows use SceneGraph signed distances between the link's mesh (its convex
# hull) and the sphere, with a 3 cm threshold; position task (m = 3 of n = 7 joints).
name: xarm7_clik_sphere
description: "xArm7, CLIK law (10) on the extended system: the forearm keeps 3 cm from a sphere beside the tool path"
experiment: xarm7_clik_sphere
variant: constrained
robot: {name: xarm7, end_effector: link_eef}
controller: !ConstrainedClik
  law: pseudoinverse
  alpha: 1000
  task: position
  period: 0.001
  trajectory: {duration: 4.0, start_time: 0.0, time_law: quintic}
  obstacles:
    - {name: ball, shape: sphere, radius: 0.04, position: [0.10, 0.12, 0.64]}
  constraints:
    - {kind: obstacle, name: obstacle_link4, link: link4, obstacle: ball, threshold: 0.03,
       enabled: true}
    - {kind: obstacle, name: obstacle_link5, link: link5, obstacle: ball, threshold: 0.03,
       enabled: true}
initial: {configuration: home}
command: {position: [0.31, 0.3, 0.346]}
duration: 5.0
