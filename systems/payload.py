"""A payload picked up during a run, as the weight it adds at a point of a body.

Used for Tosunoglu's T3-776 study (5 lbm more on the reference robot from t = 0.7 s): the
step is modelled by its weight ``m g`` only (its inertia is neglected) [G], applied
through the plant's ``applied_spatial_force`` input.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from systems.validation import as_finite_vector, positive

__all__ = ["PayloadStep"]


def _force_list(body_index, p_BoBq_B, f_W):
    force = ExternallyAppliedSpatialForce()
    force.body_index = body_index
    force.p_BoBq_B = p_BoBq_B
    force.F_Bq_W = SpatialForce(np.zeros(3), f_W)
    return [force]


class PayloadStep(LeafSystem):
    """Weight of a mass ``mass_kg`` at point ``p_BoBq_B`` of body ``body_index``, from
    ``t_step`` on (float only).

    .. pydrake_system::

        name: PayloadStep
        output_ports:
        - applied_spatial_force

    The two possible outputs (a zero force before ``t_step``, the weight ``m g`` from then
    on) are built once at construction; the output is whichever applies at the context's
    time (the same two list objects every time: no force is built per evaluation; the
    port's value, a C++ ``std::vector``, receives a copy of the chosen one).  The output
    depends on time only.
    Raises :class:`~systems.validation.ParameterError` naming ``mass_kg`` (> 0),
    ``t_step`` (>= 0), ``p_BoBq_B`` or ``gravity`` (3 finite values).
    """

    def __init__(self, body_index, p_BoBq_B, mass_kg: float, t_step: float,
                 gravity=(0.0, 0.0, -9.81)):
        super().__init__()
        self._body = body_index
        self._p = as_finite_vector("p_BoBq_B", p_BoBq_B, 3)
        self._weight = positive("mass_kg", mass_kg) * as_finite_vector("gravity", gravity, 3)
        self._t = positive("t_step", t_step, allow_zero=True)
        self._off = _force_list(body_index, self._p, np.zeros(3))
        self._on = _force_list(body_index, self._p, self._weight)
        self.DeclareAbstractOutputPort(
            "applied_spatial_force", lambda: Value(self._off), self._calc,
            prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.set_value(self._on if context.get_time() >= self._t else self._off)
