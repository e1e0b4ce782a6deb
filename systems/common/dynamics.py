"""Manipulator dynamics from a plant, for any scalar type.

``M(q) v̇ + C(q, v) v = τ_g(q) + τ`` in Drake's sign convention: ``τ_g`` is the generalized
gravity force (:meth:`CalcGravityGeneralizedForces`), so gravity *compensation* is ``−τ_g``.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant_
from pydrake.multibody.tree import MultibodyForces_


@dc.dataclass
class ManipulatorTerms:
    """``M`` (n×n), ``Cv`` = C(q, v) v and ``tau_g`` (Drake's sign: M v̇ + Cv = tau_g + τ)."""

    M: np.ndarray
    Cv: np.ndarray
    tau_g: np.ndarray


def model_for_scalar(model_plant, model_context, T):
    """The controller model plant and a context with the model's parameters, for scalar T."""
    plant = model_plant if T is float else model_plant.ToAutoDiffXd()
    context = plant.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(model_context)
    return plant, context


def manipulator_terms(plant, context) -> ManipulatorTerms:
    """``M``, ``C v`` and ``τ_g`` at the state held in ``context``."""
    return ManipulatorTerms(
        M=plant.CalcMassMatrix(context),
        Cv=plant.CalcBiasTerm(context),
        tau_g=plant.CalcGravityGeneralizedForces(context),
    )


def computed_torque(plant, context, vdot_desired, forces=None) -> np.ndarray:
    """``τ = M(q) v̇* + C(q, v) v − τ_g(q)`` (+ the model's joint damping ``D v``): the
    inverse dynamics of the model (eq. 4 of Wu & Lin), by Drake's recursive Newton–Euler
    (``CalcInverseDynamics``) with the model's force elements as applied forces.

    ``forces`` is an optional ``MultibodyForces`` of ``plant`` to reuse (no allocation in
    a control loop).
    """
    if forces is None:
        forces = MultibodyForces_[_scalar(plant)](plant)
    else:
        forces.SetZero()
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vdot_desired, forces)


def _scalar(plant):
    return AutoDiffXd if isinstance(plant, MultibodyPlant_[AutoDiffXd]) else float
