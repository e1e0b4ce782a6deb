# Lee 2000, section 5.5.3 (Fig. 5.36): the 10 cm square of trussarm_square_coarse with all
# four modules, clockwise from its (-5, 0, -5) cm corner at 1.25 cm/s through 8 control
# points 4 s apart, after a 4 s dwell; the square's centre 3.5 cm below the home tip, as
# the two-module run's. Coarse positioning only, on a built arm with the imperfections of
# trussarm_square_coarse (module constants +-0.05 mm, actuator zeros +-0.5 mm, the four
# modules' encoder counts; one arm, seed 0). The thesis's experiment on the real arm gave
# a tracking error of 2.7 % (2 % with two modules); it used its pen as the tool, this run
# the tip.
name: trussarm_square_four_modules_coarse
description: "Trussarm (4 modules), 10 cm square, coarse positioning only"
experiment: trussarm_square_four_modules
variant: coarse
controller: !Trussarm
  study: tracking
  modules: 4
  path: {shape: square, centre: [0.0, 0.0, 1.90], size: 0.10, speed: 0.0125, points: 8,
         dwell: 4.0}
  imperfections: {enabled: true, dimension_tolerance: 5.0e-5, zero_tolerance: 5.0e-4,
                  seed: 0}
  fine: {enabled: false}
duration: 36.0
simulation: {log_period: 0.05, max_step: 0.05}
