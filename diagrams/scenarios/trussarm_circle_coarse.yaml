# Lee 2000, section 6.2: a two-module Trussarm tracks a circle of radius 5 cm (the
# thesis's radius with two modules) in the xz-plane at 1.25 cm/s, through 16 control
# points 1.57 s apart (the path is their chords; actuators ramped at dk/dT between them),
# after a 4 s dwell at the first point. Coarse positioning only, on the same built arm
# (its imperfections) as trussarm_square_coarse.
name: trussarm_circle_coarse
description: "Trussarm (2 modules), 5 cm circle, coarse positioning only"
experiment: trussarm_circle
variant: coarse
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
  fine: {enabled: false}
duration: 30.0
simulation: {log_period: 0.05, max_step: 0.05}
