"""Resolved-acceleration control (RAC, DARAC, DRRAC) of an arm as one Drake block.

Wu & Lin, "Damped-rate resolved-acceleration control for manipulators", IFAC 1996.  At
every sample the block evaluates, from its own *model* plant (not the simulated one):

1. the end-effector pose ``X_WE``, the task Jacobian ``J`` (rows of ``[ω; v]``), the bias
   ``J̇ q̇`` and the task velocity ``J q̇``  (:mod:`systems.common.kinematics`);
2. the task error ``e = [s e_o(R_d, R); p_d − p]`` (rows selected) and the commanded task
   acceleration ``a* = a_d + K_D (v_d − v) + K_P e − J̇ q̇``  (eq. 6).  The orientation
   error is scaled by ``s`` so that the gains mean what they say (``orientation_scale``:
   by default the half-angle forms, the quaternion vector part ``u sin(θ/2)`` and the
   Rodrigues vector ``u tan(θ/2)``, are doubled, so that K_P = 64, K_D = 16 gives the
   double pole at −8 in the rotational directions as in the translational ones;
   ``"as_defined"`` keeps the paper's vectors, whose small-angle stiffness is K_P/2);
3. the joint acceleration ``q̈*`` by RAC (eq. 6), DARAC (eq. 12) or DRRAC (eq. 23) with the
   damping schedule evaluated at ``σ_min(J)`` (eq. 26)  (:mod:`systems.resolved_acceleration.kernels`).
   With ``held_joints`` (a position-only task on an arm with a wrist, say) those joints
   are not used for the task: they follow ``q̈*_h = K_P,h (q_h0 − q_h) − K_D,h q̇_h``
   (held at ``hold_positions``), and the task is resolved over the other joints,
   ``J_a q̈*_a = a* − J_h q̈*_h``.  For the PUMA 560 wrist centre (whose position does not
   depend on joints 4–6) holding joints 4–6 is the spec's "3×6 Jacobian with the wrist
   held", and the solve is exactly the 3×3 wrist-centre Jacobian of joints 1–3;
4. the computed torque ``τ = M(q) q̈* + C(q, q̇) q̇ − τ_g(q)``  (eq. 4, Drake's sign
   convention; the model's force elements, gravity and joint damping, are compensated), by
   recursive Newton–Euler (:func:`systems.common.dynamics.computed_torque`, with a reused
   ``MultibodyForces``).

Ports
    ``estimated_state`` (2n, ``[q; v]``); ``desired_pose`` (12): the desired pose as the
    position ``p_WD`` (3) followed by the rotation matrix ``R_WD`` flattened column by
    column (9) — see :func:`pose_vector`; for a position task the rotation part is unused
    (but must still be given, any rotation will do).  Optional ``desired_twist`` and
    ``desired_acceleration`` (6 each, full ``[ω; v]`` in the world frame; the block selects
    the task rows); when not connected they are zero (step commands, as in the paper).
    Outputs ``generalized_force`` (n), and for logging ``qdd_star`` (n), ``sigma_min`` (1),
    ``rho`` (1) and ``p_WE`` (3, the end-effector position of the model at the sample).

Sampling
    ``period > 0``: the law runs every ``period`` s (and at initialization) and all outputs
    are held in between (zero-order hold).  ``period == 0``: continuous, direct feedthrough
    (RAC/DARAC only: DRRAC's rate damping uses δt = ``period`` and needs ``period > 0``);
    the law then runs once per context for all five outputs (one cache entry,
    :func:`systems.common.sampling.declare_law_outputs`).  The parameters (``method``,
    ``task``, ``orientation_error``, …) are one record,
    :class:`~systems.resolved_acceleration.params.ResolvedAccelerationParams`, checked
    when it is made (what needs the arm when the block is made), so the per-sample kernels
    run with ``check=False``.

Scalar types
    The block is a ``TemplateSystem`` over ``float`` and ``AutoDiffXd``.  The float law
    (``_law_float``) is the arithmetic of the kernels named above with ``check=False``
    (:func:`~systems.common.kinematics.float_pose_error`, eq. 6, the one-SVD solve of
    :func:`~systems.resolved_acceleration.kernels.resolve_acceleration`, the computed torque)
    inlined, operation for operation, so it gives the kernels' numbers to the last bit
    (tested against ``_law_generic``, the same law composed of the kernel calls).  SVD has no
    AutoDiff version, so for ``AutoDiffXd`` only ``method="rac"`` is supported (used to
    linearise continuous RAC loops); it solves ``J q̈* = a*`` with
    :func:`systems.common.linalg.solve_generic` (LAPACK on the values, exact derivatives from
    ``d(A⁻¹b) = A⁻¹(db − dA x)``).  A square ``J`` is
    solved directly; a wide full-row-rank ``J`` uses ``Jᵀ (J Jᵀ)⁻¹ a*`` and a tall
    full-column-rank ``J`` uses ``(JᵀJ)⁻¹ Jᵀ a*`` — the same pseudoinverse as the float
    kernel away from singularities.  Converting a DARAC/DRRAC block to AutoDiffXd raises
    ``NotImplementedError`` (a ``RuntimeError``, so
    :func:`diagrams.analysis.linearize` with ``method="auto"`` falls back to finite
    differences).
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces_
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.common.dynamics import computed_torque, model_for_scalar
from systems.common.scratch import ModelLaw, declare_workspace
from systems.common.kinematics import (
    POSE_VECTOR_SIZE,
    check_frame,
    desired_pose_error,
    float_pose_error,
    orientation_error_scale,
    pose_from_vector,
    pose_vector,
)
from systems.common.linalg import solve_generic, thin_svd, values
from systems.singularity_robust.kernels import pseudoinverse_gains
from systems.resolved_acceleration.kernels import (
    commanded_task_acceleration,
    resolve_acceleration,
)
from systems.resolved_acceleration.params import ResolvedAccelerationParams, scalar_or_matrix
from systems.common.sampling import declare_law_outputs
from systems.common.validation import ParameterError, record_or_fields

__all__ = [
    "ResolvedAccelerationController_",
    "ResolvedAccelerationController",
    "ResolvedAccelerationParams",
    "pose_vector",
    "pose_from_vector",
]


def _index_or_slice(indices):
    """``slice(a, b)`` for the contiguous ascending indices ``a..b-1`` (a view when
    indexing), else the indices as an integer array."""
    indices = [int(i) for i in indices]
    if indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.asarray(indices, dtype=np.intp)


def _rac_generic(J, a_star):
    m, n = J.shape
    if m == n:
        return solve_generic(J, a_star)
    if m < n:
        return J.T @ solve_generic(J @ J.T, a_star)
    return solve_generic(J.T @ J, J.T @ a_star)


#: This module, given to ``TemplateSystem.define`` (which otherwise inspects the call
#: stack to find it: tens of milliseconds per template at import).
_SCOPE = sys.modules[__name__]


@TemplateSystem.define("ResolvedAccelerationController_", T_list=(float, AutoDiffXd),
                       scope=_SCOPE)
def ResolvedAccelerationController_(T):
    class Impl(LeafSystem_[T], ModelLaw):
        """Resolved-acceleration control with computed torque (RAC, DARAC or DRRAC).

        .. pydrake_system::

            name: ResolvedAccelerationController
            input_ports:
            - estimated_state
            - desired_pose
            - desired_twist (optional)
            - desired_acceleration (optional)
            output_ports:
            - generalized_force
            - qdd_star
            - sigma_min
            - rho
            - p_WE

        Parameters
        ----------
        model_plant, model_context
            The controller's model of the arm (finalized float ``MultibodyPlant``) and a
            context holding its (possibly perturbed) parameters.
        end_effector : str
            Name of the controlled frame in ``model_plant``.
        params : ResolvedAccelerationParams
            The method, the task rows, the gains, the period, the damping schedule's
            parameters, the orientation error and the held joints
            (:class:`~systems.resolved_acceleration.params.ResolvedAccelerationParams`);
            or give its fields as keywords instead (``method=..., task=..., K_P=...``),
            never both.
        hold_positions : sequence of float
            The angles (rad) the record's ``held_joints`` are held at (one per held joint;
            required with ``held_joints``, usually their initial angles).
        """

        def _construct(self, model_plant, model_context, end_effector, params=None,
                       hold_positions=None, converter=None, **fields):
            LeafSystem_[T].__init__(self, converter)
            params = record_or_fields(ResolvedAccelerationParams, params, fields)
            method = params.method
            if T is AutoDiffXd and method != "rac":
                raise NotImplementedError(
                    f"method: {method!r} uses the SVD and is float-only; only 'rac' "
                    "supports AutoDiffXd (linearise it by finite differences)"
                )
            n = model_plant.num_velocities()
            if model_plant.num_positions() != n:
                raise ParameterError(
                    "model_plant", "needs num_positions == num_velocities "
                    f"(got {model_plant.num_positions()} and {n})"
                )
            held, hold_q = params.hold(n, hold_positions)
            check_frame(model_plant, end_effector, "end_effector")
            rows = params.rows()
            m = len(rows)
            self._params = params
            self._end_effector = end_effector
            self._K_P, self._K_D = params.gain_matrices()
            self._period = float(params.period)
            self._e_scale = orientation_error_scale(params.orientation_error,
                                                    params.orientation_scale)
            damping = params.damping_schedule()
            self._float_model = (model_plant, model_context)
            # Per-Context scratch (one cache entry): a copy of the model's Context to set
            # the state in and the applied-forces workspace of the inverse dynamics,
            # ``self._scratch(context)`` = (context, forces).
            self._plant, prototype = model_for_scalar(model_plant, model_context, T)
            plant = self._plant
            self._scratch = declare_workspace(
                self, lambda: (prototype.Clone(), MultibodyForces_[T](plant)),
                "model context at x, applied forces")
            frame_index = model_plant.GetFrameByName(end_effector).index()
            self._frame = self._plant.get_frame(frame_index)
            self._method = method
            self._rows = rows
            self._rows_list = list(rows)
            self._orientation = params.orientation_error
            self._held = np.asarray(held, dtype=np.intp)
            self._active = np.asarray([j for j in range(n) if j not in set(held)],
                                      dtype=np.intp)
            # Hot-path constants: the task rows as a slice when contiguous (a view, no
            # copy), the world frame and the origin offset of the Drake calls.
            self._row_sel = (slice(rows[0], rows[-1] + 1)
                             if list(rows) == list(range(rows[0], rows[-1] + 1))
                             else self._rows_list)
            self._world = self._plant.world_frame()
            self._origin = np.zeros(3)
            self._hold_q = None if hold_q is None else np.asarray(hold_q, float)
            self._hold_kp, self._hold_kd = params.hold_gains()
            self._damping = damping
            self._n = n
            self._m = m
            # Scalar gains stay scalars in the hot path (cheaper than m×m products).
            self._kp = scalar_or_matrix(self._K_P)
            self._kd = scalar_or_matrix(self._K_D)
            self._kp_scalar = isinstance(self._kp, float)
            self._kd_scalar = isinstance(self._kd, float)
            # The float law's constants: the error kernel of the task rows and orientation,
            # the held and active joints as slices when contiguous (views, no copies), and
            # the rank cut-off of the solve (max(m, n_active) eps, resolve_acceleration's).
            self._pose_error = (float_pose_error(rows, self._orientation, self._e_scale)
                                if T is float else None)
            self._held_sel = _index_or_slice(held) if held else None
            self._active_sel = _index_or_slice(self._active)
            self._rcond = max(m, len(self._active)) * float(np.finfo(float).eps)
            self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
            self.desired_pose = self.DeclareVectorInputPort("desired_pose", POSE_VECTOR_SIZE)
            self.desired_twist = self.DeclareVectorInputPort("desired_twist", 6)
            self.desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", 6)
            outputs = [("generalized_force", n), ("qdd_star", n), ("sigma_min", 1),
                       ("rho", 1), ("p_WE", 3)]
            declare_law_outputs(self, outputs, self._law, self._period)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._float_model, other._end_effector, other._params,
                            hold_positions=other._hold_q, converter=converter)

        @property
        def params(self) -> ResolvedAccelerationParams:
            """The parameter record the block was made with (passed on to its
            scalar-converted copies)."""
            return self._params

        @property
        def held_joints(self) -> tuple:
            """0-based indices of the joints held in place (not used for the task)."""
            return tuple(int(j) for j in self._held)

        @property
        def damping(self):
            """The damping schedule (its ``threshold`` defines a boundary touch)."""
            return self._damping

        @property
        def method(self) -> str:
            return self._method

        @property
        def end_effector_frame(self):
            """The task frame of the model plant (its end effector)."""
            return self._frame

        @property
        def period(self) -> float:
            return self._period

        def _optional(self, port, context):
            if port.HasValue(context):
                return np.asarray(port.Eval(context))[self._rows_list]
            return None

        def _law_float(self, context):
            """The law for ``T = float``: the arithmetic of :meth:`_law_generic` (and of the
            kernels it calls with ``check=False``: the same operations in the same order, so
            the same numbers, tested) with the choices resolved at construction and the
            kernels' pieces inlined (no per-sample checks, dispatch or result tuples).
            Products of contiguous operands (the SVD's factors) are ``ndarray.dot``: the
            BLAS call ``@`` makes, for a third of its per-call cost on these small operands;
            on the strided views of the Jacobian ``@`` stays (``dot`` copies them and calls
            another kernel, whose sums can differ in the last bit)."""
            n = self._n
            x = self.estimated_state.Eval(context)
            pose_d = self.desired_pose.Eval(context)
            plant, frame, world, origin = self._plant, self._frame, self._world, self._origin
            pc, forces = self._scratch(context)
            plant.SetPositionsAndVelocities(pc, x)
            qdot = x[n:]
            e, p = self._pose_error(pose_d, frame.CalcPoseInWorld(pc))
            sel = self._row_sel
            J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, frame,
                                                  origin, world, world)[sel]
            jdv = plant.CalcBiasSpatialAcceleration(
                pc, JacobianWrtVariable.kV, frame, origin, world, world).get_coeffs()[sel]
            # eq. (6): a* = a_d + K_D (v_d − v) + K_P e − J̇ q̇
            v = J @ qdot
            twist = self.desired_twist
            dv = twist.Eval(context)[sel] - v if twist.HasValue(context) else -v
            kp, kd = self._kp, self._kd
            a_star = ((kd * dv if self._kd_scalar else kd.dot(dv))
                      + (kp * e if self._kp_scalar else kp.dot(e)) - jdv)
            accel = self.desired_acceleration
            if accel.HasValue(context):
                a_star = a_star + accel.Eval(context)[sel]
            held = self._held_sel
            if held is not None:
                active = self._active_sel
                qdd_h = (self._hold_kp * (self._hold_q - x[held])  # held ⊂ 0..n-1: q
                         - self._hold_kd * qdot[held])
                a_star = a_star - J[:, held] @ qdd_h
                J, qdot_task = J[:, active], qdot[active]
            else:
                qdot_task = qdot
            # one thin SVD for σ_min, the damping and the solve (resolve_acceleration)
            U, s, Vt = thin_svd(J)
            sigma_min = float(s[-1])
            method = self._method
            if method == "rac":
                rho = 0.0
                qdd = (pseudoinverse_gains(s, self._rcond) * a_star.dot(U)).dot(Vt)
            else:
                rho = float(self._damping(sigma_min))
                rho2 = rho * rho
                if rho2 > 0.0:  # σ/(σ²+ρ²), else the pseudoinverse's gains (dls_gains)
                    s2 = s * s
                    d = s2 + rho2
                    gain = s / d
                else:
                    s2 = None
                    gain = pseudoinverse_gains(s, self._rcond)
                if method == "darac":
                    qdd = (gain * a_star.dot(U)).dot(Vt)
                else:
                    # eq. (23)-(24) with the thin SVD (_drrac_from_svd)
                    keep = (s2 / d if s2 is not None
                            else (s > self._rcond * s[0]).astype(float))
                    V = Vt.T
                    kept = V.dot(keep * Vt.dot(qdot_task))
                    qdd = V.dot(gain * U.T.dot(a_star)) - (qdot_task - kept) / self._period
            if held is not None:
                qdd_task = qdd
                qdd = np.empty(n)
                qdd[active] = qdd_task
                qdd[held] = qdd_h
            # Computed torque (eq. 4): recursive Newton–Euler with the model's force
            # elements (gravity) as applied forces.
            tau = computed_torque(plant, pc, qdd, forces)
            out = np.empty(2 * n + 5)
            out[:n], out[n:2 * n] = tau, qdd
            out[2 * n], out[2 * n + 1], out[2 * n + 2:] = sigma_min, rho, p
            return out

        def _law_generic(self, context):
            """The law for any scalar type composed of the kernel calls: the law of
            ``AutoDiffXd`` blocks (RAC only), and for floats the reference the float law
            is tested against."""
            n = self._n
            x = self.estimated_state.Eval(context)
            pose_d = self.desired_pose.Eval(context)
            plant, frame = self._plant, self._frame
            pc, forces = self._scratch(context)
            plant.SetPositionsAndVelocities(pc, x)
            qdot = x[n:]
            X_WE = frame.CalcPoseInWorld(pc)
            p = X_WE.translation()
            e = desired_pose_error(pose_d, X_WE, self._rows_list, self._orientation,
                                   self._e_scale)
            # the Drake calls of systems.common.kinematics.jacobian / jdot_v, rows as a view
            world, sel = self._world, self._row_sel
            J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, frame,
                                                  self._origin, world, world)[sel]
            jdv = np.asarray(plant.CalcBiasSpatialAcceleration(
                pc, JacobianWrtVariable.kV, frame, self._origin, world,
                world).get_coeffs())[sel]
            v = J @ qdot
            a_star = commanded_task_acceleration(
                e, v, jdv, self._kp, self._kd,
                desired_velocity=self._optional(self.desired_twist, context),
                desired_acceleration=self._optional(self.desired_acceleration, context),
                check=False,
            )
            held = self._held
            if held.size:
                # Held joints: a joint-space PD to their hold angles; the task is resolved
                # over the others with the held joints' contribution moved to the right.
                q = x[:n]
                qdd_h = (self._hold_kp * (self._hold_q - q[held])
                         - self._hold_kd * qdot[held])
                a_star = a_star - J[:, held] @ qdd_h
                J_task, qdot_task = J[:, self._active], qdot[self._active]
            else:
                J_task, qdot_task = J, qdot
            if T is float:
                res = resolve_acceleration(self._method, J_task, a_star, qdot_task,
                                           self._period, self._damping, check=False)
                qdd_task, sigma_min, rho = res.qdd_star, res.sigma_min, res.rho
            else:
                qdd_task = _rac_generic(J_task, a_star)
                sigma_min = float(np.linalg.svd(values(J_task), compute_uv=False)[-1])
                rho = 0.0
            if held.size:
                qdd = np.empty(n, dtype=qdd_task.dtype)
                qdd[self._active] = qdd_task
                qdd[held] = qdd_h
            else:
                qdd = qdd_task
            # Computed torque (eq. 4): τ = M q̈* + C q̇ − τ_g by recursive Newton–Euler, with
            # the force elements (gravity) of the model as the applied forces.
            tau = computed_torque(plant, pc, qdd, forces)
            return np.concatenate([tau, qdd, [T(sigma_min), T(rho)], p])

        _law = _law_float if T is float else _law_generic

        def reference_law(self, context):
            """The law composed of the kernels' calls (the AutoDiff law): for ``T = float``
            the reference that :meth:`evaluate_law`'s inlined arithmetic equals bit for bit
            (the tests compare them at random states)."""
            return self._law_generic(context)

    return Impl


ResolvedAccelerationController = ResolvedAccelerationController_[None]
