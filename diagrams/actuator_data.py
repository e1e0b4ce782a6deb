"""DC-motor tables of the Cincinnati Milacron T3-776 simulations, as data.

Source: S. Tosunoglu, "Adaptive control of robotic manipulators", PhD dissertation,
University of Florida, 1986, table 6.8 (plant actuators) and table 6.9 (reference-model
actuators). The assignment of the scanned columns to the parameters is a reconstruction
[RM column assignment]. The thesis calls the values "representative of DC motors", not the real
T3-776 motors.

Reconstructions and guesses:

* The power of ten of the rotor inertias was lost in the scan. :data:`ROTOR_INERTIA_EXPONENT`
  ``k = 2`` is our reconstruction, the same as ``urdf/t3_776.urdf`` (whose header gives the
  reasoning): the torque constants (≈ 136 N·m/A) are referred to the joint, so J is taken as
  already reflected to the joint (gear ratio 1): J = 421 … 84 kg·m², 0.44, 0.15 and 0.86 of
  the link inertia seen by joints 1–3 at the initial pose (the wrist joints are dominated
  by the rotors, as on a geared arm). Every function takes ``k``.
* The inductances L = (0.5, 0.5, 0.4, 0.3, 0.25, 0.2) H are a guess [G]: the thesis's scan gives none.
* Table 6.9 gives only J_r and D_r; the other reference-model values are the plant's.

Tosunoglu's 3-link spatial arm is reconstructed as the first three T3-776 joints, so its
motors are actuators 1–3 [G].

Units below are the thesis's: J lbm·ft², D lbf·ft/(rad/s), K_T lbf·ft/A, R Ω, K_b V/(rad/s),
L H. The functions return SI :class:`~systems.dc_motor.DcMotorParameters`.
"""

from __future__ import annotations

from systems.dc_motor import DcMotorParameters

#: Exponent k of the rotor inertias J = (…)·10^k lbm·ft² (lost in the scan; reconstruction).
ROTOR_INERTIA_EXPONENT = 2

SOURCE = (
    "Tosunoglu 1986, PhD dissertation (University of Florida), tables 6.8 (plant) and "
    "6.9 (reference model); column assignment reconstructed [RM]; rotor-inertia exponent "
    "and inductances reconstructed [G]"
)

#: Table 6.8, plant actuators (imperial units, J without the factor 10^k).
T3_776_PLANT_TABLE = {
    "J_mantissa_lbm_ft2": (100.0, 50.0, 50.0, 30.0, 30.0, 20.0),
    "D_lbf_ft_per_rad_s": (0.30, 0.30, 0.20, 0.30, 0.25, 0.20),
    "K_T_lbf_ft_per_A": (100.0, 100.0, 100.0, 80.0, 30.0, 10.0),
    "R_ohm": (15.0, 15.0, 10.0, 8.0, 6.0, 6.0),
    "K_b_V_per_rad_s": (0.8, 0.8, 0.8, 0.8, 0.7, 0.6),
    "L_H": (0.5, 0.5, 0.4, 0.3, 0.25, 0.2),  # [G] a guess
}

#: Table 6.9, reference-model actuators: J_r and D_r; the rest as the plant's.
T3_776_REFERENCE_TABLE = {
    **T3_776_PLANT_TABLE,
    "J_mantissa_lbm_ft2": (150.0, 45.0, 55.0, 25.0, 25.0, 25.0),
    "D_lbf_ft_per_rad_s": (0.35, 0.35, 0.25, 0.25, 0.30, 0.25),
}


def _from_table(table, k) -> DcMotorParameters:
    scale = 10.0 ** float(k)
    return DcMotorParameters.from_imperial(
        J_lbm_ft2=[j * scale for j in table["J_mantissa_lbm_ft2"]],
        D_lbf_ft_per_rad_s=table["D_lbf_ft_per_rad_s"],
        K_T_lbf_ft_per_A=table["K_T_lbf_ft_per_A"],
        R_ohm=table["R_ohm"],
        K_b_V_per_rad_s=table["K_b_V_per_rad_s"],
        L_H=table["L_H"],
    )


def t3_776_plant_motors(k: float = ROTOR_INERTIA_EXPONENT) -> DcMotorParameters:
    """The six plant motors of the T3-776 (table 6.8), SI; J = table·10^k lbm·ft²."""
    return _from_table(T3_776_PLANT_TABLE, k)


def t3_776_reference_motors(k: float = ROTOR_INERTIA_EXPONENT) -> DcMotorParameters:
    """The six reference-model motors of the T3-776 (table 6.9), SI."""
    return _from_table(T3_776_REFERENCE_TABLE, k)


def three_link_plant_motors(k: float = ROTOR_INERTIA_EXPONENT) -> DcMotorParameters:
    """Plant motors of the reconstructed 3-link spatial arm: T3-776 actuators 1–3."""
    return t3_776_plant_motors(k).subset(range(3))


def three_link_reference_motors(k: float = ROTOR_INERTIA_EXPONENT) -> DcMotorParameters:
    """Reference-model motors of the reconstructed 3-link arm: T3-776 actuators 1–3."""
    return t3_776_reference_motors(k).subset(range(3))


#: Motor tables by name: ``(plant motors, reference-model motors)`` functions.
MOTOR_TABLES = {
    "t3_776": (t3_776_plant_motors, t3_776_reference_motors),
    "three_link": (three_link_plant_motors, three_link_reference_motors),
}
