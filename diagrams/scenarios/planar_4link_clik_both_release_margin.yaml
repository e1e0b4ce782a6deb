# Sciavicco & Siciliano 1987, case study, run 4 (both constraints, law 23) at the paper's
# T = 1 ms and alpha = 1000 1/s (alpha T = 1), WITH A RELEASE MARGIN: BEYOND THE PAPER.
# The paper releases a constraint as soon as its error is negative; here the obstacle
# constraint is released only once link 4 is more than 3 mm beyond d_o = 0.03 m
# (release_margin: 0.003 m). 3 mm is 25 times the per-sample motion of the tip along the
# line (v_max T = 0.12 m/s x 1 ms = 0.12 mm) and a tenth of d_o: a band a contracting
# active loop would never leave. The run shows the switching goes on: with the obstacle
# row active the sampled law's step gain (the largest eigenvalue of T alpha J_e W J_e^T)
# exceeds 2, so the row's error flips sign with growing amplitude until it leaves the
# band (claim sciavicco87.sampling.release_margin_keeps_switching). Planar four-link arm
# (0.3 m links), the tip on a straight line from (0.5598, -0.15) to (0.8, -0.2) m in 3 s,
# trapezoidal speed with v_max = 0.12 m/s; obstacle point c = (0.7, -0.28) m (1 mm sphere,
# 5 mm link capsule: margin 6 mm); q3 <= -80 deg with a 2 deg threshold; 4 s as the
# other runs of experiment planar_4link_clik_sampling.
name: planar_4link_clik_both_release_margin
description: "run 4 at T = 1 ms, alpha = 1000 1/s (alpha T = 1) with a 3 mm release margin on the obstacle constraint (beyond the paper)"
experiment: planar_4link_clik_sampling
variant: T1ms_release_margin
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
       form: linear, margin: 0.006, gain: 1.0, enabled: true,
       release_margin: 0.003}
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
