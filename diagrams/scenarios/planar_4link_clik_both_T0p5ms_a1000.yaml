# Sciavicco & Siciliano 1987, case study, run 4 (both constraints, law 23): the sampling
# study. Planar four-link arm (0.3 m links), the tip on a straight line from
# (0.5598, -0.15) to (0.8, -0.2) m in 3 s, trapezoidal speed with v_max = 0.12 m/s; joint
# angles in the paper's convention; obstacle point c = (0.7, -0.28) m, d_o = 0.03 m on
# link 4 (1 mm sphere, 5 mm link capsule: margin 6 mm); q3 <= -80 deg with a 2 deg
# threshold. The paper samples at T = 1 ms with alpha = 1000 = 1/T.
# This run: T = 0.5 ms, alpha = 1000 1/s as in the paper (alpha T = 0.5).
# One of seven runs of experiment planar_4link_clik_sampling: T in {0.25, 0.5, 1, 2} ms
# with alpha = 1/T and with alpha = 1000 (at T = 1 ms they coincide); 4 s (the line ends
# at 3 s) to keep the T = 0.25 ms runs cheap.
name: planar_4link_clik_both_T0p5ms_a1000
description: "run 4 (both constraints, law 23) at T = 0.5 ms, alpha = 1000 1/s (alpha T = 0.5)"
experiment: planar_4link_clik_sampling
variant: T0p5ms_a1000
robot: {name: planar_4link, end_effector: tip}
controller: !ConstrainedClik
  law: transpose
  alpha: 1000
  task: xy
  period: 0.0005
  trajectory: {duration: 3.0, start_time: 0.0, time_law: trapezoidal, peak_speed: 0.12}
  obstacles:
    - {name: c, shape: sphere, radius: 0.001, position: [0.7, -0.28, 0.0]}
  constraints:
    - {kind: obstacle, name: obstacle_link4, link: link4, obstacle: c, threshold: 0.03,
       form: linear, margin: 0.006, gain: 1.0, enabled: true}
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
duration: 4.0
