# Lee 2000, section 6.2: a two-module Trussarm tracks a 10 cm square in the xz-plane,
# clockwise from its (-5, 0, -5) cm corner at 1.25 cm/s, through 8 control points 4 s
# apart (actuators ramped at dk/dT between them), after a 4 s dwell at the start.
# Coarse positioning only: feedback from the actuator lengths, none from the tip, so the
# built arm's difference from its model (its imperfections below, derived from the arm,
# not sized to the thesis's 1.3 mm) remains in the path.
name: trussarm_square_coarse
description: "Trussarm (2 modules), 10 cm square, coarse positioning only"
experiment: trussarm_square
variant: coarse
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
  fine: {enabled: false}
duration: 36.0
simulation: {log_period: 0.05, max_step: 0.05}
