"""Joint-space PD control with gravity compensation, the foundation's reference loop.

``τ = K_P (q_d − q) + K_D (v_d − v) − τ_g(q)`` with ``τ_g`` from the controller's *model*
plant (Drake's sign convention, ``M v̇ + C v = τ_g + τ``, so ``−τ_g`` compensates gravity).
With an exact model the closed loop linearised at ``q = q_d`` is
``M(q_d) δq̈ + K_D δq̇ + K_P δq = 0``: its eigenvalues are the roots of
``det(M s² + K_D s + K_P) = 0``.
"""

import dataclasses as dc
import sys
from typing import List

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.common.dynamics import model_for_scalar
from systems.common.parameters import (
    declare_matrix_parameter,
    matrix_parameter,
    set_matrix_parameter,
)
from systems.common.scratch import ModelLaw, declare_workspace
from systems.common.sampling import check_period, declare_law_outputs
from systems.common.validation import (
    ParameterError,
    record_or_fields,
    symmetric_positive_definite,
)


@dc.dataclass(frozen=True)
class PdGravityParams:
    """The parameters of :class:`PdGravityController`, checked once, on construction.

    ``K_P``, ``K_D``: the gains (N·m/rad, N·m·s/rad): one value (times I) or one per joint
    (a diagonal), or from Python a number or a symmetric positive-definite matrix.
    ``period``: sample period (s) with zero-order hold; 0 = continuous.
    ``gravity_compensation``: add ``−τ_g(q)`` of the model.

    The scenario's ``!JointPd`` controller is this record (plus the model perturbation):
    its YAML keys are these fields. What needs the arm (a gain per joint of *this* arm)
    is checked by :meth:`gain_matrices`, which the block calls.
    """

    K_P: List[float] = dc.field(default_factory=lambda: [100.0])
    K_D: List[float] = dc.field(default_factory=lambda: [20.0])
    period: float = 0.0
    gravity_compensation: bool = True

    def __post_init__(self):
        for name in ("K_P", "K_D"):
            _check_gain(name, getattr(self, name))
        check_period(self.period)
        if not isinstance(self.gravity_compensation, (bool, np.bool_)):
            raise ParameterError("gravity_compensation",
                                 f"expected true or false, got {self.gravity_compensation!r}")

    def gain_matrices(self, n: int):
        """``(K_P, K_D)`` as symmetric positive-definite n×n matrices for an n-joint arm:
        one value means that value times I."""
        return tuple(symmetric_positive_definite(name, _one_value(getattr(self, name)), n)
                     for name in ("K_P", "K_D"))


def _one_value(gain):
    a = np.asarray(gain, dtype=float)
    return float(a[0]) if a.ndim == 1 and a.size == 1 else a


def _check_gain(name: str, gain) -> None:
    """A gain is one or more finite numbers > 0, or a symmetric positive-definite matrix."""
    try:
        a = np.asarray(gain, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected one gain or one per joint, got {gain!r}") from None
    if a.size == 0 or a.ndim > 2 or not np.all(np.isfinite(a)):
        raise ParameterError(name, f"expected one finite gain or one per joint, got {gain!r}")
    if a.ndim == 2:
        if a.shape[0] != a.shape[1]:
            raise ParameterError(name, f"expected a square matrix, got shape {a.shape}")
        symmetric_positive_definite(name, a, a.shape[0])
    elif np.any(a <= 0):
        raise ParameterError(name, f"expected gains > 0, got {np.atleast_1d(a).tolist()}")


#: This module, given to ``TemplateSystem.define`` (which otherwise inspects the call
#: stack to find it: tens of milliseconds per template at import).
_SCOPE = sys.modules[__name__]


@TemplateSystem.define("PdGravityController_", T_list=(float, AutoDiffXd),
                       scope=_SCOPE)
def PdGravityController_(T):
    class Impl(LeafSystem_[T], ModelLaw):
        """PD + gravity compensation in joint space.

        .. pydrake_system::

            name: PdGravityController
            input_ports:
            - estimated_state
            - desired_state
            output_ports:
            - generalized_force

        Parameters
        ----------
        model_plant, model_context
            The controller's model of the arm (float ``MultibodyPlant`` without geometry)
            and a context holding its parameters (possibly perturbed).
        params : PdGravityParams
            The gains, the period and whether gravity is compensated; or give its fields
            as keywords instead (``K_P=..., K_D=...``).

        The gains are the block's two Drake numeric parameters (``K_P`` then ``K_D``,
        n×n, row-major), whose default is the record's: a sweep or an analysis changes
        them per Context with :meth:`set_gains` (read back with :meth:`gains`), so two
        Contexts of one Diagram can run two gains side by side and a linearisation sees
        the Context's gains. ``params`` stays the record the block was built with.
        """

        def _construct(self, model_plant, model_context, params=None, converter=None,
                       **fields):
            LeafSystem_[T].__init__(self, converter)
            params = record_or_fields(PdGravityParams, params, fields)
            n = model_plant.num_velocities()
            if model_plant.num_positions() != n:
                raise ParameterError(
                    "model_plant", "PD control needs num_positions == num_velocities "
                    f"(got {model_plant.num_positions()} and {n})"
                )
            self._params = params
            self._gain_indices = tuple(declare_matrix_parameter(self, T, K)
                                       for K in params.gain_matrices(n))
            self._period = params.period
            self._gravity = bool(params.gravity_compensation)
            self._float_model = (model_plant, model_context)
            # a per-Context copy of the model's Context (a cache entry) to set the state in,
            # ``self._scratch(context)`` = (context,)
            self._plant, prototype = model_for_scalar(model_plant, model_context, T)
            self._scratch = declare_workspace(self, lambda: (prototype.Clone(),),
                                              "model context at x")
            self._n = n
            self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
            self.desired_state = self.DeclareVectorInputPort("desired_state", 2 * n)
            (self.generalized_force,) = declare_law_outputs(
                self, [("generalized_force", n)], self._law, self._period
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._float_model, other._params, converter=converter)

        def _law(self, context):
            n = self._n
            x = self.estimated_state.Eval(context)
            xd = self.desired_state.Eval(context)
            K_P, K_D = self.gains(context)
            tau = K_P @ (xd[:n] - x[:n]) + K_D @ (xd[n:] - x[n:])
            if self._gravity:
                plant, pc = self._plant, self._scratch(context)[0]
                plant.SetPositionsAndVelocities(pc, x)
                tau = tau - plant.CalcGravityGeneralizedForces(pc)
            return tau

        @property
        def params(self) -> PdGravityParams:
            """The parameter record the block was built with."""
            return self._params

        def gains(self, context):
            """``(K_P, K_D)`` held by ``context`` (the block's own), n×n copies."""
            n = self._n
            return tuple(matrix_parameter(context, i, (n, n)) for i in self._gain_indices)

        def set_gains(self, context, K_P=None, K_D=None):
            """Set the gains held by ``context`` (the block's own; e.g.
            ``block.GetMyMutableContextFromRoot(root)``): each given one as the record
            takes it (one value times I, one per joint, or a symmetric positive-definite
            matrix), checked by the record (:meth:`PdGravityParams.gain_matrices`, the
            error naming ``K_P`` or ``K_D``); a gain not given is left as it is."""
            given = {name: value for name, value in (("K_P", K_P), ("K_D", K_D))
                     if value is not None}
            matrices = dc.replace(self._params, **given).gain_matrices(self._n)
            for name, index, matrix in zip(("K_P", "K_D"), self._gain_indices, matrices):
                if name in given:
                    set_matrix_parameter(context, index, matrix)

    return Impl


PdGravityController = PdGravityController_[None]
