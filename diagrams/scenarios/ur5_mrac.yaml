# Universal Robots UR5 (example-robot-data) under model-reference adaptive control
# (Tosunoglu 1986, structure 4, no integral feedback) with its motor data inline.
# Motors: the class of brushless (frameless, sinusoidally commutated) servo motors with
# harmonic-drive gearing of ratio ~100 used in the joints of 5 kg-payload collaborative
# arms, on a 48 V DC bus. REPRESENTATIVE values of that class (orders of magnitude), NOT
# the vendor's data: shoulder and elbow (the 150 N m joints of the URDF): rotor + wave
# generator inertia 1.2e-4 kg m^2, K_T = K_b = 0.13 N m/A, R = 0.4 ohm, L = 0.8 mH;
# wrists (28 N m): 2.5e-5 kg m^2, 0.05 N m/A, 1.2 ohm, 1 mH; viscous damping 5e-5 and
# 2e-5 N m s/rad; gear ratio 101 (seen at the joint: 1.22 and 0.26 kg m^2, 13.1 and
# 5.05 N m/A; 150 N m takes 11.4 A, 4.6 V; the URDF's 3.15 rad/s 41 V of back EMF).
# Motor-side SI values (diagrams.actuator_data.Motors); the builder writes J and the gear
# ratio into the plant's joint actuators (the published URDF has no rotor inertia).
# Discrepancy: the reference robot and the controller's model have those nominal motors
# and a 3 kg tool at tool0; the plant has no tool and hot motors: winding resistance
# +15 % (copper, about +40 K), rotor inertia +20 %, viscous damping x2 [G].
# Gains: the reference robot's own PD + gravity law (its u_r) critically damped at 4 rad/s
# on each joint's mass-matrix diagonal plus reflected rotor inertia at the start,
# (3.39, 4.53, 2.07, 0.50, 0.51, 0.27) kg m^2: K_P = 16 M_ii, K_D = 8 M_ii, rounded. Error
# poles -5 and -20 on every joint (K1 = -100, K2 = -25), faster than the reference
# motion; Q = I. R_gains = S_gains = 0.5 per unit (10^k, k = -0.3 as in t3_776_mrac_*;
# per-unit: angles per rad, rates per rad/s, u_r and the adaptive voltage per the rating,
# v per sigma_max(C)). The plant and the reference robot start together; the reference
# robot moves 30 deg in every joint (as ur5_pd_gravity) and the plant follows it.
name: ur5_mrac
description: "UR5, MRAC with inline motor data (servo motors, harmonic drives, 48 V)"
experiment: ur5_mrac
variant: plain
robot: {name: ur5, end_effector: tool0}
controller: !ModelReferenceAdaptive
  K1: [-100, -100, -100, -100, -100, -100]
  K2: [-25, -25, -25, -25, -25, -25]
  Q: 1.0
  adaptation: structure4
  R_gains: [0.5, 0.5, 0.5]
  S_gains: [0.5, 0.5, 0.5]
  plant_actuator: third_order
  plant_motors:           # the arm's (hot) motors, motor side of the gear, SI
    J: [1.44e-4, 1.44e-4, 1.44e-4, 3.0e-5, 3.0e-5, 3.0e-5]       # kg m^2
    D: [1.0e-4, 1.0e-4, 1.0e-4, 4.0e-5, 4.0e-5, 4.0e-5]          # N m s/rad
    K_T: [0.13, 0.13, 0.13, 0.05, 0.05, 0.05]                    # N m/A
    R: [0.46, 0.46, 0.46, 1.38, 1.38, 1.38]                      # ohm
    K_b: [0.13, 0.13, 0.13, 0.05, 0.05, 0.05]                    # V s/rad
    L: [8.0e-4, 8.0e-4, 8.0e-4, 1.0e-3, 1.0e-3, 1.0e-3]          # H
    gear_ratio: [101, 101, 101, 101, 101, 101]
    rating: [48, 48, 48, 48, 48, 48]                             # V (the bus)
  reference_motors:       # the nominal motors: the reference robot's and the model's
    J: [1.2e-4, 1.2e-4, 1.2e-4, 2.5e-5, 2.5e-5, 2.5e-5]
    D: [5.0e-5, 5.0e-5, 5.0e-5, 2.0e-5, 2.0e-5, 2.0e-5]
    K_T: [0.13, 0.13, 0.13, 0.05, 0.05, 0.05]
    R: [0.4, 0.4, 0.4, 1.2, 1.2, 1.2]
    K_b: [0.13, 0.13, 0.13, 0.05, 0.05, 0.05]
    L: [8.0e-4, 8.0e-4, 8.0e-4, 1.0e-3, 1.0e-3, 1.0e-3]
    gear_ratio: [101, 101, 101, 101, 101, 101]
    rating: [48, 48, 48, 48, 48, 48]
  reference: {K_P: [55, 72, 33, 8, 8, 4.4], K_D: [27, 36, 17, 4, 4, 2.2], payload_kg: 3.0,
              q0: [0, -60, 60, -90, -90, 0]}
initial: {q: [0, -60, 60, -90, -90, 0], unit: deg}
command: {q: [30, -90, 90, -60, -60, 30], unit: deg}
duration: 2.0
simulation: {log_period: 0.005, accuracy: 1.0e-4}
