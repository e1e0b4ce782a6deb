# Lee 2000, section 6.2: the circle of trussarm_circle_coarse (radius 5 cm, 16 control
# points, 1.25 cm/s, two modules, the same built arm) with fine positioning: an exact
# position sensor read at 10 Hz and dq = W_e^-1 [v - v_hat; 0] every 0.1 s.
name: trussarm_circle_fine
description: "Trussarm (2 modules), 5 cm circle, coarse + fine positioning"
experiment: trussarm_circle
variant: fine
controller: !Trussarm
  study: tracking
  modules: 2
  path: {shape: circle, centre: [0.0, 0.0, 0.93], size: 0.05, speed: 0.0125, points: 16,
         dwell: 4.0}
  # the built arm (systems/trussarm/imperfections.py): module constants within +-0.05 mm
  # and actuator zero lengths within +-0.5 mm (half the last digit the thesis gives them
  # in: a reading, no tolerance is stated), extensions at whole encoder counts (the
  # first two modules' counts per metre, whose speed limits the servos have); one arm, seed 0
  imperfections: {enabled: true, dimension_tolerance: 5.0e-5, zero_tolerance: 5.0e-4,
                  seed: 0}
  fine: {enabled: true, period: 0.1}
duration: 30.0
simulation: {log_period: 0.05, max_step: 0.05}
