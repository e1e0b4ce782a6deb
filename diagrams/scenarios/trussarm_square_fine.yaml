# Lee 2000, section 6.2: a two-module Trussarm tracks a 10 cm square in the xz-plane,
# clockwise from its (-5, 0, -5) cm corner at 1.25 cm/s, through 8 control points 4 s
# apart (actuators ramped at dk/dT between them), after a 4 s dwell at the start.
# Fine positioning: a global position sensor (exact, read at 10 Hz) and the correction
# dq = W_e^-1 [v - v_hat; 0] every 0.1 s on top of the coarse layer, under the same
# built arm as trussarm_square_coarse (thesis: 1.3 mm coarse, 0.2 mm with fine control).
name: trussarm_square_fine
description: "Trussarm (2 modules), 10 cm square, coarse + fine positioning"
experiment: trussarm_square
variant: fine
controller: !Trussarm
  study: tracking
  modules: 2
  path: {shape: square, centre: [0.0, 0.0, 0.93], size: 0.10, speed: 0.0125, points: 8,
         dwell: 4.0}
  # the built arm (systems/trussarm/imperfections.py): module constants within +-0.05 mm
  # and actuator zero lengths within +-0.5 mm (half the last digit the thesis gives them
  # in: a reading, no tolerance is stated), extensions at whole encoder counts (the
  # first two modules' counts per metre, whose speed limits the servos have); one arm, seed 0
  imperfections: {enabled: true, dimension_tolerance: 5.0e-5, zero_tolerance: 5.0e-4,
                  seed: 0}
  fine: {enabled: true, period: 0.1}
duration: 36.0
simulation: {log_period: 0.05, max_step: 0.05}
