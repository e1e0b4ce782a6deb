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


class PayloadStep(LeafSystem):
    """Weight of a mass ``mass_kg`` at point ``p_BoBq_B`` of body ``body_index``, from
    ``t_step`` on (float only).

    .. pydrake_system::

        name: PayloadStep
        output_ports:
        - applied_spatial_force
    """

    def __init__(self, body_index, p_BoBq_B, mass_kg: float, t_step: float,
                 gravity=(0.0, 0.0, -9.81)):
        super().__init__()
        self._body = body_index
        self._p = as_finite_vector("p_BoBq_B", p_BoBq_B, 3)
        self._weight = positive("mass_kg", mass_kg) * as_finite_vector("gravity", gravity, 3)
        self._t = positive("t_step", t_step, allow_zero=True)
        self.DeclareAbstractOutputPort(
            "applied_spatial_force", lambda: Value([ExternallyAppliedSpatialForce()]),
            self._calc)

    def _calc(self, context, output):
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body
        force.p_BoBq_B = self._p
        on = context.get_time() >= self._t
        force.F_Bq_W = SpatialForce(np.zeros(3), self._weight if on else np.zeros(3))
        output.set_value([force])
