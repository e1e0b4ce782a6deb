# Sciavicco & Siciliano 1987, case study: planar four-link arm (0.3 m links), the tip on a
# straight line from (0.5598, -0.15) to (0.8, -0.2) m in 3 s, trapezoidal speed with
# v_max = 0.12 m/s (path 0.24535 m: 0.9554 s of acceleration at each end), sampled at
# 1 ms with alpha = 1000 = 1/T_s. Joint angles in the paper's convention (relative angles
# from the y axis: initial.convention); obstacle point c = (0.7, -0.28) m with threshold
# d_o = 0.03 m on link 4 (a 1 mm sphere; the link is a 5 mm capsule, so margin = 6 mm
# measures from the link's axis to c); mechanical limit q3 <= -80 deg with a 2 deg
# threshold (the constraint activates when q3 > -82 deg).
# Run 3: joint-limit constraint only.
name: planar_4link_clik_joint_limit
description: "planar 4-link CLIK, law (23), joint-limit constraint on q3"
experiment: planar_4link_clik
variant: joint_limit
robot: {name: planar_4link, end_effector: tip}
controller: !ConstrainedClik
  law: transpose
  alpha: 1000
  task: xy
  period: 0.001
  trajectory: {duration: 3.0, start_time: 0.0, time_law: trapezoidal, peak_speed: 0.12}
  obstacles:
    - {name: c, shape: sphere, radius: 0.001, position: [0.7, -0.28, 0.0]}
  constraints:
    - {kind: obstacle, name: obstacle_link4, link: link4, obstacle: c, threshold: 0.03,
       form: linear, margin: 0.006, gain: 1.0, enabled: false}
    - {kind: joint_limit, name: joint_limit_q3, joint: 2, limit_deg: -80, side: upper,
       threshold: 2, convention: sciavicco_siciliano, gain: 1.0, enabled: true}
  report_convention: sciavicco_siciliano
  watch_joint: 2
initial:
  q: [180, -30, -90, -30]
  unit: deg
  convention: sciavicco_siciliano
command:
  position: [0.8, -0.2, 0.0]
duration: 5.0
