"""A payload picked up during a run, as the weight it adds at a point of a body.

Used for Tosunoglu's T3-776 study (5 lbm more on the reference robot from t = 0.7 s): the
step is modelled by its weight ``m g`` only (its inertia is neglected) [G], applied
through the plant's ``applied_spatial_force`` input.
"""

import dataclasses as dc

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from systems.common.sampling import declare_samples
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    positive,
    record_or_fields,
)

__all__ = ["PayloadStep", "PayloadStepParams"]


@dc.dataclass(frozen=True)
class PayloadStepParams:
    """The parameters of :class:`PayloadStep`, checked once, on construction: the mass
    ``mass_kg`` (kg, >= 0; 0 adds no weight) whose weight is applied from ``t_step``
    (s, >= 0) on.

    The reference robot's ``payload_step`` of a ``!ModelReferenceAdaptive`` scenario is
    this record (YAML keys ``mass_kg``, ``t_step``). The T3-776 runs use 5 lbm
    (2.26796 kg) from 0.7 s, the thesis's study; the point it acts at is the payload
    frame's, given to the block beside the record.
    """

    mass_kg: float = 0.0
    t_step: float = 0.0

    def __post_init__(self):
        positive("mass_kg", self.mass_kg, allow_zero=True)
        positive("t_step", self.t_step, allow_zero=True)


def _force_list(body_index, p_BoBq_B, f_W):
    force = ExternallyAppliedSpatialForce()
    force.body_index = body_index
    force.p_BoBq_B = p_BoBq_B
    force.F_Bq_W = SpatialForce(np.zeros(3), f_W)
    return [force]


#: Period of the step's event: longer than any run, so the event fires once, at ``t_step``.
_ONCE_S = 1e9


class PayloadStep(LeafSystem):
    """Weight of a mass ``params.mass_kg`` at point ``p_BoBq_B`` of body ``body_index``,
    from ``params.t_step`` on (float only): ``params`` a :class:`PayloadStepParams`, or its
    fields as keywords (``mass_kg=..., t_step=...``), never both.

    .. pydrake_system::

        name: PayloadStep
        output_ports:
        - applied_spatial_force

    The step is an *event*, not a read of the time: a one-element discrete state (0 before,
    1 after) is set by a discrete update at ``t_step`` (a periodic sample,
    :func:`systems.common.sampling.declare_samples`, with offset ``t_step`` and a period,
    :data:`_ONCE_S`, longer than any run) and at initialization
    (so a step at 0, or a context started after ``t_step``, is on from the start).  The
    integrator therefore ends a step exactly at ``t_step`` and restarts from there, instead
    of bracketing a discontinuity in its derivatives with ever smaller steps (the T3-776 runs
    went down to 1 µs steps around the old time-read step).

    The two possible outputs (a zero force, the weight ``m g``) are built once at
    construction; the output is whichever the discrete state selects (the same two list
    objects every time: no force is built per evaluation; the port's value, a C++
    ``std::vector``, receives a copy of the chosen one).
    Raises :class:`~systems.common.validation.ParameterError` naming ``mass_kg`` (>= 0),
    ``t_step`` (>= 0), ``p_BoBq_B`` or ``gravity`` (3 finite values).
    """

    def __init__(self, body_index, p_BoBq_B, params: PayloadStepParams = None,
                 gravity=(0.0, 0.0, -9.81), **fields):
        super().__init__()
        params = record_or_fields(PayloadStepParams, params, fields)
        self._params = params
        self._body = body_index
        self._p = as_finite_vector("p_BoBq_B", p_BoBq_B, 3)
        self._weight = float(params.mass_kg) * as_finite_vector("gravity", gravity, 3)
        self._t = float(params.t_step)
        self._off = _force_list(body_index, self._p, np.zeros(3))
        self._on = _force_list(body_index, self._p, self._weight)
        self._state = self.DeclareDiscreteState(1)
        declare_samples(self, _ONCE_S, self._switch, offset=self._t)
        self.DeclareAbstractOutputPort(
            "applied_spatial_force", lambda: Value(self._off), self._calc,
            prerequisites_of_calc={self.discrete_state_ticket(self._state)})

    @property
    def params(self) -> PayloadStepParams:
        """The parameter record the block was built with."""
        return self._params

    @property
    def t_step(self) -> float:
        """The time (s) the weight is applied from."""
        return self._t

    def _switch(self, context, discrete_state):
        on = 1.0 if context.get_time() >= self._t else 0.0
        discrete_state.get_mutable_vector(self._state).SetAtIndex(0, on)

    def forces(self, context) -> list:
        """The force list the output port carries in ``context``: the weight's list when the
        discrete state is on, else the zero force's (one of the two lists built at
        construction, the same object every time; the port's value is a copy of it)."""
        on = context.get_discrete_state(self._state).GetAtIndex(0) > 0.5
        return self._on if on else self._off

    def _calc(self, context, output):
        output.set_value(self.forces(context))
