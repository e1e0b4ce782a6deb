"""Joint-space PD control with gravity compensation, the foundation's reference loop.

``τ = K_P (q_d − q) + K_D (v_d − v) − τ_g(q)`` with ``τ_g`` from the controller's *model*
plant (Drake's sign convention, ``M v̇ + C v = τ_g + τ``, so ``−τ_g`` compensates gravity).
With an exact model the closed loop linearised at ``q = q_d`` is
``M(q_d) δq̈ + K_D δq̇ + K_P δq = 0``: its eigenvalues are the roots of
``det(M s² + K_D s + K_P) = 0``.
"""

from __future__ import annotations

import sys

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.common.dynamics import model_for_scalar
from systems.common.scratch import ModelLaw, declare_workspace
from systems.common.sampling import check_period, declare_law_outputs
from systems.common.validation import ParameterError, symmetric_positive_definite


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
        K_P, K_D
            Symmetric positive-definite n×n gains (a scalar or a vector means a diagonal).
        period
            Sample period (s) with zero-order hold; 0 = continuous.
        gravity_compensation
            Add ``−τ_g(q)`` of the model (default ``True``).
        """

        def _construct(self, model_plant, model_context, K_P, K_D, period=0.0,
                       gravity_compensation=True, converter=None):
            LeafSystem_[T].__init__(self, converter)
            n = model_plant.num_velocities()
            if model_plant.num_positions() != n:
                raise ParameterError(
                    "model_plant", "PD control needs num_positions == num_velocities "
                    f"(got {model_plant.num_positions()} and {n})"
                )
            self._K_P = symmetric_positive_definite("K_P", K_P, n)
            self._K_D = symmetric_positive_definite("K_D", K_D, n)
            self._period = check_period(period)
            self._gravity = bool(gravity_compensation)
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
            Impl._construct(self, *other._float_model, other._K_P, other._K_D, other._period,
                            other._gravity, converter=converter)

        def _law(self, context):
            n = self._n
            x = self.estimated_state.Eval(context)
            xd = self.desired_state.Eval(context)
            tau = self._K_P @ (xd[:n] - x[:n]) + self._K_D @ (xd[n:] - x[n:])
            if self._gravity:
                plant, pc = self._plant, self._scratch(context)[0]
                plant.SetPositionsAndVelocities(pc, x)
                tau = tau - plant.CalcGravityGeneralizedForces(pc)
            return tau

    return Impl


PdGravityController = PdGravityController_[None]
