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
* No voltage rating: the thesis states none, and nothing in its surviving text says a
  voltage was clipped, so the presets carry none (no ``Saturation`` block).

The motor constants and energy balance. For an ideal DC motor the torque constant and the
back-EMF constant are one number in SI units (the electrical power ``K_b θ̇ i`` turned into
mechanical power ``K_T i θ̇``). Table 6.8's are not: ``K_T`` = 135.6, 135.6, 135.6, 108.5,
40.7, 13.6 N·m/A against ``K_b`` = 0.8, 0.8, 0.8, 0.8, 0.7, 0.6 V·s/rad, ratios 169.5,
169.5, 169.5, 135.6, 58.1, 22.6 (:func:`constant_ratios`). No single unit or per-unit
factor explains six different ratios. One reading does: ``K_T`` stated at the joint,
behind a gear of ratio ``N = K_T / K_b`` (the larger reductions at the heavy base joints,
the smaller at the wrist, as on geared arms), and ``K_b`` at the motor shaft; the
thesis excludes the gears from its model ("backlash at joints and connecting gear systems
are not included in the mathematical model", ch. 2), which speaks of their dynamics, not
of their ratio. Under that reading the joint-side back-EMF constant is ``N K_b = K_T``.
The thesis simulated the table as printed, so its runs here do too (presets ``t3_776``,
``three_link``: electrical damping ``K_T K_b / R`` of 7.2 N·m·s/rad on joint 2, while the
power balance would need ``K_T² / R`` = 1226); the presets ``t3_776_consistent`` and
``three_link_consistent`` are the gear reading, ``K_b = K_T`` at the joint, run beside them
as "beyond the thesis" variants (``*_consistent_motors`` scenarios).

Tosunoglu's 3-link spatial arm is reconstructed as the first three T3-776 joints, so its
motors are actuators 1–3 [G].

Units below are the thesis's: J lbm·ft², D lbf·ft/(rad/s), K_T lbf·ft/A, R Ω, K_b V/(rad/s),
L H. The functions return SI :class:`~systems.adaptive_control.dc_motor.DcMotorParameters`.

A scenario gives motors either by preset name (``motors: t3_776``: the tables below,
:func:`preset_motors`) or inline as :class:`Motors` (motor-side SI values with a gear
ratio and a voltage rating, e.g. ``plant_motors: {J: [...], ...}``).
"""

import dataclasses as dc
import math
from typing import List, Optional, Tuple

import numpy as np

from diagrams.errors import ScenarioError
from systems.adaptive_control.dc_motor import DcMotorParameters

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


def constant_ratios(motors: DcMotorParameters) -> np.ndarray:
    """``K_T / K_b`` per motor (SI: N·m/A over V·s/rad, 1 for an ideal DC motor): for
    table 6.8 the gear ratio that would make the constants consistent (module docstring)."""
    return np.asarray(motors.K_T, float) / np.asarray(motors.K_b, float)


def consistent(motors: DcMotorParameters) -> DcMotorParameters:
    """``motors`` with the joint-side back-EMF constant made the torque constant
    (``K_b = K_T``, SI): the gear reading of table 6.8 (module docstring)."""
    return dc.replace(motors, K_b=np.asarray(motors.K_T, float).copy())


#: Motor tables by name: ``(plant motors, reference-model motors)`` functions. The
#: ``*_consistent`` tables are the gear reading of the constants (``K_b = K_T`` at the
#: joint), beyond the thesis.
MOTOR_TABLES = {
    "t3_776": (t3_776_plant_motors, t3_776_reference_motors),
    "three_link": (three_link_plant_motors, three_link_reference_motors),
    "t3_776_consistent": (lambda: consistent(t3_776_plant_motors()),
                          lambda: consistent(t3_776_reference_motors())),
    "three_link_consistent": (lambda: consistent(three_link_plant_motors()),
                              lambda: consistent(three_link_reference_motors())),
}


# --- motor data of a scenario: inline values or a named preset ------------------------------

#: The motor-data fields, in the order the messages list them.
MOTOR_FIELDS = ("J", "D", "K_T", "R", "K_b", "L", "gear_ratio", "rating")
_POSITIVE = ("K_T", "R", "gear_ratio", "rating")  # > 0; the others >= 0

#: ``K_T`` (N·m/A) and ``K_b`` (V·s/rad) of one motor differing by more than this factor
#: get a warning (:meth:`Motors.constant_mismatch`). For the ideal DC motor the two are the
#: same number in SI units (the electrical power ``K_b θ̇ i`` is the mechanical ``K_T i θ̇``);
#: data sheets of brushless motors state them with line-to-line or phase, peak or rms
#: conventions that differ by √(3/2) ≈ 1.22 or √3 ≈ 1.73 [G: the factor 2 admits both].
CONSTANT_MISMATCH_FACTOR = 2.0


@dc.dataclass
class Motors:
    """One DC motor per joint, as a scenario writes it (``controller.plant_motors``,
    ``controller.reference_motors`` of ``!ModelReferenceAdaptive``).

    Values on the **motor side** of an ideal (lossless, rigid) gear of ratio ``gear_ratio``
    ``N`` (motor turns per joint turn), SI units, one value per joint:

    ``J`` rotor inertia (kg·m², ≥ 0; include the gear's input inertia), ``D`` viscous
    damping (N·m·s/rad, ≥ 0), ``K_T`` torque constant (N·m/A, > 0), ``R`` armature
    resistance (Ω, > 0), ``K_b`` back-EMF constant (V·s/rad, ≥ 0), ``L`` armature
    inductance (H, ≥ 0; 0 only with ``plant_actuator: second_order``), ``gear_ratio``
    (> 0; 1 = direct drive) and ``rating`` (V, > 0: the voltage limit, a ``Saturation``
    block; empty = no limit, as in the thesis's simulations, which state no rating;
    ``reference_motors`` without one use the plant's).

    Seen at the joint (:meth:`joint_parameters`, what the blocks use): ``J N²``, ``D N²``,
    ``K_T N``, ``K_b N``, ``R``, ``L``. For the ideal DC motor ``K_T`` and ``K_b`` are the
    same number in SI units; values further apart than :data:`CONSTANT_MISMATCH_FACTOR`
    get a warning.
    """

    J: List[float] = dc.field(default_factory=list)
    D: List[float] = dc.field(default_factory=list)
    K_T: List[float] = dc.field(default_factory=list)
    R: List[float] = dc.field(default_factory=list)
    K_b: List[float] = dc.field(default_factory=list)
    L: List[float] = dc.field(default_factory=list)
    gear_ratio: List[float] = dc.field(default_factory=list)
    rating: List[float] = dc.field(default_factory=list)

    def check(self, field: str, n: Optional[int] = None, rating_required: bool = False,
              count: str = "one per joint") -> None:
        """Raise the :class:`~diagrams.errors.ScenarioError` of the first bad value,
        naming it under ``field`` (e.g. ``controller.plant_motors.R[2]``): every list of
        ``n`` values (``count`` says which: one per joint; ``n`` = the length of ``J``
        when not given), finite, ``K_T``, ``R``, ``gear_ratio``, ``rating`` > 0, the others
        ≥ 0; ``rating`` may be empty unless ``rating_required``."""
        if n is None:
            n = len(self.J)
        if n == 0:
            raise ScenarioError(f"{field}.J", "expected one rotor inertia per joint (kg m^2), "
                                              "got none")
        for name in MOTOR_FIELDS:
            values = getattr(self, name)
            if name == "rating" and not values and not rating_required:
                continue
            if len(values) != n:
                raise ScenarioError(f"{field}.{name}", f"expected {n} values ({count}), "
                                                       f"got {len(values)}")
            for i, value in enumerate(values):
                positive = name in _POSITIVE
                if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
                    raise ScenarioError(
                        f"{field}.{name}[{i}]",
                        f"expected a finite value {'> 0' if positive else '>= 0'} "
                        f"({_UNITS[name]}), got {value!r}")

    def joint_parameters(self) -> DcMotorParameters:
        """The motors seen at the joints (SI): ``J N²``, ``D N²``, ``K_T N``, ``K_b N``,
        ``R``, ``L`` (``N`` the gear ratio; call :meth:`check` first)."""
        N = np.asarray(self.gear_ratio, float)
        return DcMotorParameters(
            J=np.asarray(self.J, float) * N ** 2, D=np.asarray(self.D, float) * N ** 2,
            K_T=np.asarray(self.K_T, float) * N, R=self.R, K_b=np.asarray(self.K_b, float) * N,
            L=self.L)

    def constant_mismatch(self) -> List[int]:
        """The joints whose ``K_T`` and ``K_b`` differ by more than
        :data:`CONSTANT_MISMATCH_FACTOR` (they are one number for the ideal DC motor)."""
        return [i for i, (kt, kb) in enumerate(zip(self.K_T, self.K_b))
                if not (kb > 0 and 1.0 / CONSTANT_MISMATCH_FACTOR
                        <= kt / kb <= CONSTANT_MISMATCH_FACTOR)]

    @classmethod
    def at_the_joint(cls, parameters: DcMotorParameters, rating=None) -> "Motors":
        """Motor data of joint-side ``parameters`` (gear ratio 1), with ``rating`` (V, one
        value for every motor or one per motor; ``None``: no rating)."""
        n = parameters.n
        rating = ([] if rating is None else
                  np.broadcast_to(np.asarray(rating, float).reshape(-1), (n,)).tolist())
        return cls(**{name: getattr(parameters, name).tolist()
                      for name in ("J", "D", "K_T", "R", "K_b", "L")},
                   gear_ratio=[1.0] * n, rating=rating)


_UNITS = {"J": "kg m^2", "D": "N m s/rad", "K_T": "N m/A", "R": "ohm", "K_b": "V s/rad",
          "L": "H", "gear_ratio": "motor turns per joint turn", "rating": "V"}


def preset_motors(name: str) -> Tuple[Motors, Motors]:
    """``(plant, reference-model)`` :class:`Motors` of the preset ``name`` (a key of
    :data:`MOTOR_TABLES`): the tables' joint-side values, gear ratio 1, no rating (the
    thesis states none and its simulations clip no voltage)."""
    plant, reference = MOTOR_TABLES[name]
    return Motors.at_the_joint(plant()), Motors.at_the_joint(reference())
