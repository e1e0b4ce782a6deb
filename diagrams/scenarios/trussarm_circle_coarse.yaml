# Lee 2000, section 6.2: a two-module Trussarm tracks a circle of radius 5 cm (the
# thesis's radius with two modules) in the xz-plane at 1.25 cm/s, through 16 control
# points 1.57 s apart (the path is their chords; actuators ramped at dk/dT between them),
# after a 4 s dwell at the first point. Coarse positioning only, under the same linear
# error model (a guess) as trussarm_square_coarse.
name: trussarm_circle_coarse
description: "Trussarm (2 modules), 5 cm circle, coarse positioning only"
experiment: trussarm_circle
variant: coarse
controller: !Trussarm
  study: tracking
  modules: 2
  path: {shape: circle, centre: [0.0, 0.0, 0.93], size: 0.05, speed: 0.0125, points: 16,
         dwell: 4.0}
  error_model:
    gain: [0.008, 0.0, 0.004,  0.0, 0.0, 0.0,  0.003, 0.0, -0.010]  # G, row by row
    offset: [0.0006, 0.0, -0.0008]
  fine: false
duration: 30.0
simulation: {log_period: 0.05, max_step: 0.05}
