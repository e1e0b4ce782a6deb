# Lee 2000, chapters 3 and 5: the four-module Trussarm II held at home, and the performance
# measures of its model: module geometry against the thesis's stack heights (1.9345 m at
# home, 1.675 m and 2.109 m with every actuator at +6 cm and -6 cm), the reachable
# workspace by the extension method (3^12 configurations; the xz-section from 9 symmetric
# actuator settings per module), the controllable and reach-hierarchy fractions of the
# section (thesis: about 69 % and 92 %; controller.performance.workspace holds every
# choice of the two, shipped: 120 spread extension goals, the full stroke, the thesis's
# single-pass hierarchy on its coarse workspace model), dexterity at four postures with the tip at
# (0, 0, 1.85) m, and the actuator-limited tip speed.
name: trussarm_performance
description: "Trussarm II (4 modules): workspace, controllability, dexterity, speed"
experiment: trussarm_performance
controller: !Trussarm
  study: performance
  modules: 4
duration: 0.5
simulation: {log_period: 0.05}
