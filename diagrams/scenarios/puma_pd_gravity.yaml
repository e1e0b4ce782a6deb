# PUMA 560 joint PD + gravity compensation from a nearby pose to the ready pose.
# Reflected motor inertia J_m G^2 is on (Armstrong, Khatib & Burdick 1986 rotor data):
# a joint-space PD sampled at 3 ms needs it, the bare wrist links (1e-4 kg m^2) would make
# K_D T / M far above 2. Gains: diagonal, a well-damped response of every joint.
name: puma_pd_gravity
description: "PUMA 560: joint PD + gravity compensation, sampled at 3 ms, to the ready pose"
experiment: puma_pd_gravity
robot:
  name: puma560
  end_effector: wrist_center
  reflected_inertia: true
controller: !JointPd
  K_P: [400, 400, 200, 20, 20, 10]
  K_D: [80, 80, 40, 2, 2, 1]
  period: 0.003
initial:
  q: [20, -60, 60, 20, 30, 20]
  unit: deg
command:
  configuration: ready
duration: 4.0
