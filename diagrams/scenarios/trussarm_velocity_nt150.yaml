# Lee 2000, section 5.6 (Figures 5.40-5.42): resolved-motion-rate control of the four-module
# equivalent discrete model, q_dot = W_e^-1 [v_dot; 0], around the circle
# c + r (cos W t, 0, sin W t) with c = (0, 0, 1.75) m, r = 0.4 m and W = 1 rad/s, driven by
# the velocity at n_t = 150 trajectory points (held between them), from the optimal
# configuration at the first point; no position feedback, no actuator limits (the study
# is of the equivalent model: the circle's top, 2.15 m high, is beyond the real arm's reach).
name: trussarm_velocity_nt150
description: "Trussarm (4 modules), velocity tracking of a 0.4 m circle, n_t = 150"
experiment: trussarm_velocity
variant: nt150
controller: !Trussarm
  study: velocity
  modules: 4
  velocity: {centre: [0.0, 0.0, 1.75], radius: 0.4, rate: 1.0, points: 150}
duration: 6.283185307179586
simulation: {log_period: 0.01, accuracy: 1.0e-6, max_step: 0.01}
