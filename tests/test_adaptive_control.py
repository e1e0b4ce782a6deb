"""Tests of the model-reference adaptive control kernels and block (Tosunoglu 1986).

Kernel tests check the Lyapunov design against the thesis's tables of ``P`` (3-link arm and
Cincinnati Milacron T3-776 with integral feedback), the designed eigenvalues and the
identities ``AᵀP + PA = −Q`` and ``v = P₂ᵀe₁ + P₃e₂``.  Block tests use a 2-link planar arm
in a vertical plane (gravity acts) with reflected rotor inertia, defined here as a URDF
string: with a matched model and no adaptation the closed loop has exactly the designed
error dynamics, which the AutoDiff linearisation of the diagram checks.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.analysis import linearize
from systems.adaptive_control.kernels import (
    ErrorSystemDesign,
    error_system_design,
    pi_control,
    per_unit_gains,
    pi_gain_derivatives,
    structure4_control,
    structure4_gains,
)
from systems.adaptive_control.blocks import (
    ModelReferenceAdaptiveController,
    ModelReferenceAdaptiveController_,
    MracParams,
)

# ----------------------------------------------------------------------------- designs

K1_3 = [-13.5, -13.5, -20.0]
K2_3 = [-10.5, -10.5, -12.0]
T3_K1 = [-79] * 3 + [-139] * 3
T3_K2 = [-17] * 3 + [-22] * 3
T3_K3 = [63] * 3 + [198] * 3


def _blocks(P, n, k):
    return [[P[i * n:(i + 1) * n, j * n:(j + 1) * n] for j in range(k)] for i in range(k)]


def test_three_link_P_matches_thesis_table():
    d = error_system_design(K1_3, K2_3, 5.0)
    (P1, P2), (P2t, P3) = _blocks(d.P, 3, 2)
    np.testing.assert_allclose(P1, np.diag([5.3968, 5.3968, 5.8750]), atol=5e-5)
    np.testing.assert_allclose(P2, np.diag([0.1852, 0.1852, 0.1250]), atol=5e-5)
    np.testing.assert_allclose(P3, np.diag([0.2557, 0.2557, 0.2188]), atol=5e-5)
    np.testing.assert_allclose(P2t, P2.T, atol=1e-14)
    np.testing.assert_allclose(d.designed_eigenvalues, [-10, -9, -9, -2, -1.5, -1.5],
                               atol=1e-9)


def test_t3_776_augmented_P_matches_thesis_table():
    d = error_system_design(T3_K1, T3_K2, 0.5, K3=T3_K3)
    assert d.augmented and d.n_error == 18 and d.P.shape == (18, 18)
    B = _blocks(d.P, 6, 3)
    expected = {
        (0, 0): (1.5154, 2.1289), (0, 1): (0.0165, 0.0194), (0, 2): (-1.0552, -2.4528),
        (1, 1): (0.0157, 0.0122), (1, 2): (-0.0040, -0.0013), (2, 2): (1.3543, 4.0255),
    }
    for (i, j), (a, b) in expected.items():
        np.testing.assert_allclose(B[i][j], np.diag([a] * 3 + [b] * 3), atol=5e-5,
                                   err_msg=f"P{i + 1}{j + 1}")
        np.testing.assert_allclose(B[j][i], B[i][j].T, atol=1e-14)
    np.testing.assert_allclose(
        d.designed_eigenvalues, sorted([-1, -7, -9] * 3 + [-2, -9, -11] * 3), atol=1e-8)


@pytest.mark.parametrize("K3", [None, T3_K3])
def test_lyapunov_identity_and_v(K3):
    d = error_system_design(T3_K1, T3_K2, 0.5 if K3 else 3.0, K3=K3)
    A, P, Q = d.A, d.P, d.Q
    np.testing.assert_allclose(A.T @ P + P @ A, -Q, atol=1e-10)
    np.testing.assert_allclose(d.C, d.B.T @ P)
    rng = np.random.default_rng(0)
    e = rng.normal(size=d.n_error)
    n = d.n_joints
    v_direct = P[:n, n:2 * n].T @ e[:n] + P[n:2 * n, n:2 * n] @ e[n:2 * n]
    if K3 is not None:
        v_direct = v_direct + P[n:2 * n, 2 * n:] @ e[2 * n:]
    np.testing.assert_allclose(d.v(e), v_direct, atol=1e-12)
    assert d.V(e) == pytest.approx(e @ P @ e)
    z = rng.normal(size=n)
    assert d.Vdot_bound(e, z) == pytest.approx(-e @ Q @ e + 2 * d.v(e) @ z)
    # V̇ along ė = A e + B z equals the bound (3.72)
    edot = A @ e + d.B @ z
    assert 2 * e @ P @ edot == pytest.approx(d.Vdot_bound(e, z))


def test_v_is_scalar_generic():
    from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

    d = error_system_design(K1_3, K2_3, 5.0)
    e = InitializeAutoDiff(np.arange(1.0, 7.0)).reshape(-1)
    np.testing.assert_allclose(ExtractGradient(d.v(e)), d.C)
    assert d.V(e).value() == pytest.approx(np.arange(1.0, 7.0) @ d.P @ np.arange(1.0, 7.0))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(K1=[-1, 2], K2=[-1, -1], Q=1), ["K1", "joint 2", "K1 < 0"]),
        (dict(K1=[-1, -2], K2=[-1, 0], Q=1), ["K2", "joint 2", "K2 < 0"]),
        (dict(K1=[-1, -2], K2=[-1, -1, -1], Q=1), ["K2", "2"]),
        (dict(K1=[-1, -2], K2=[-1, -1], Q=np.eye(3)), ["Q", "4x4"]),
        (dict(K1=[-1, -2], K2=[-1, -1], Q=np.diag([1, 1, -1, 1])), ["Q", "positive"]),
        (dict(K1=[-1, -2], K2=[-1, -1], Q=[[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                           [0, 0, 0, 1]]), ["Q", "symmetric"]),
        (dict(K1=[-79, -139], K2=[-17, -22], K3=[63], Q=0.5), ["K3", "2"]),
        (dict(K1=[-79, -139], K2=[-17, 1], K3=[63, 198], Q=0.5), ["K2", "joint 2", "K2 < 0"]),
        (dict(K1=[-79, -139], K2=[-17, -22], K3=[63, -1], Q=0.5), ["K3", "joint 2", "K3 > 0"]),
        (dict(K1=[-1, -139], K2=[-17, -22], K3=[63, 198], Q=0.5),
         ["K3", "joint 1", "K1*K2 > K3"]),
        (dict(K1=[-79, -139], K2=[-17, -22], K3=[63, 198], Q=np.eye(4)), ["Q", "6x6"]),
    ],
)
def test_invalid_designs_raise_naming_the_parameter(kwargs, words):
    with pytest.raises(ValueError) as err:
        error_system_design(**kwargs)
    for w in words:
        assert w in str(err.value)


def test_adaptation_kernels_match_direct_formulas():
    rng = np.random.default_rng(1)
    n = 3
    v, x1, x2, ur = (rng.normal(size=n) for _ in range(4))
    R = [np.diag(rng.uniform(1, 2, n)) for _ in range(3)]
    S = [np.diag(rng.uniform(1, 2, n)) for _ in range(3)]
    K = structure4_gains(v, x1, x2, ur, R, S)
    for Ki, Ri, Si, x in zip(K, R, S, (x1, x2, ur)):
        np.testing.assert_allclose(Ki, Ri @ np.outer(v, x) @ Si)
    direct = K[0] @ x1 + K[1] @ x2 + K[2] @ ur
    np.testing.assert_allclose(structure4_control(v, x1, x2, ur, R, S), direct)
    np.testing.assert_allclose(pi_gain_derivatives(v, x1, x2, ur, R, S), K)
    KI = [rng.normal(size=(n, n)) for _ in range(3)]
    np.testing.assert_allclose(pi_control(KI, v, x1, x2, ur, R, S),
                               direct + KI[0] @ x1 + KI[1] @ x2 + KI[2] @ ur)


def test_per_unit_gains_make_the_adaptive_voltage_homogeneous_in_the_units():
    """Gains on per-unit signals: a unit error (v = v̄) with every signal at its unit scale
    gives rᵢ sᵢ times the rating per term; the adaptive voltage scales with the rating when
    u_r is given in the same proportion (volts per volt), and does not depend on the scale
    of v: doubling v̄ and v leaves it unchanged."""
    n = 3
    rating = np.array([1500.0, 1000.0, 300.0])
    r, s = (2.0, 3.0, 1.0), (2.0, 2.0, 1.0)
    R, S = per_unit_gains(r, s, v_unit=0.4, u_unit=rating)
    ones = np.ones(n) / np.sqrt(n)  # unit-norm signals
    for i in range(3):
        x = [np.zeros(n)] * 3
        x[i] = ones * ([1.0, 1.0, 1.0][i])
        if i == 2:
            x[i] = ones * rating          # u_r at the rating, per joint
        u = structure4_control(0.4 * np.eye(n)[0], x[0], x[1], x[2], R, S)
        np.testing.assert_allclose(u, r[i] * s[i] * rating[0] * np.eye(n)[0])
    rng = np.random.default_rng(3)
    v, x1, x2, ur = (rng.normal(size=n) for _ in range(4))
    base = structure4_control(v, x1, x2, ur * rating, R, S)
    R2, S2 = per_unit_gains(r, s, v_unit=0.8, u_unit=2 * rating)
    np.testing.assert_allclose(structure4_control(2 * v, x1, x2, 2 * ur * rating, R2, S2),
                               2 * base)
    with pytest.raises(ValueError, match="u_unit"):
        per_unit_gains(r, s, v_unit=1.0, u_unit=[1500.0, -1.0])
    with pytest.raises(ValueError, match="v_unit"):
        per_unit_gains(r, s, v_unit=0.0, u_unit=1500.0)
    with pytest.raises(ValueError, match="R_gains"):
        per_unit_gains((1.0, 2.0), s, v_unit=1.0, u_unit=1500.0)


# ----------------------------------------------------------------------------- arm

_ARM = """<?xml version="1.0"?>
<robot name="arm2" xmlns:drake="http://drake.mit.edu">
  <link name="link1">
    <inertial><origin xyz="0.25 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="world"/><child link="link1"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <transmission name="t1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"/>
    <actuator name="m1"><drake:rotor_inertia value="{J1}"/>
      <drake:gear_ratio value="1"/></actuator>
  </transmission>
  <transmission name="t2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j2"/>
    <actuator name="m2"><drake:rotor_inertia value="{J2}"/>
      <drake:gear_ratio value="1"/></actuator>
  </transmission>
</robot>
"""

K1_2 = [-13.5, -20.0]
K2_2 = [-10.5, -12.0]
K3_2 = [63.0, 198.0]
K1_2a = [-79.0, -139.0]
K2_2a = [-17.0, -22.0]


class _Motor:
    """Duck-typed simplified motor parameters (per joint)."""

    D = np.array([0.02, 0.01])
    K_T = np.array([0.5, 0.4])
    R = np.array([2.0, 1.5])
    K_b = np.array([0.5, 0.4])
    J = np.array([0.01, 0.02])


def _arm(builder=None):
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(_ARM.format(J1=_Motor.J[0], J2=_Motor.J[1]), "urdf")
    plant.Finalize()
    if builder is not None:
        builder.AddSystem(plant)
    return plant


def _model():
    plant = _arm()
    return plant, plant.CreateDefaultContext()


def _record(design, **fields):
    """The block's record of ``design``'s gains, with a unit of 1 for ``u_r`` and the
    output (``voltage_base_V``), so that its default per-unit gains ``R = (2, 3, 1)``,
    ``S = (2, 2, 1)`` are the SI matrices of :func:`_si_gains`."""
    return MracParams(K1=design.K1.tolist(), K2=design.K2.tolist(),
                      K3=[] if design.K3 is None else design.K3.tolist(),
                      Q=float(design.Q[0, 0]), voltage_base_V=[1.0], **fields)


def _si_gains(design, n=2):
    """The SI ``R``, ``S`` of the default per-unit gains on unit signals: ``Rᵢ = rᵢ I /
    σ_max(C)`` (``v`` per the ``v`` of a unit error), ``Sᵢ = sᵢ I`` (per_unit_gains)."""
    sigma = float(np.linalg.svd(design.C, compute_uv=False).max())
    return (tuple(r * np.eye(n) / sigma for r in (2.0, 3.0, 1.0)),
            tuple(s_ * np.eye(n) for s_ in (2.0, 2.0, 1.0)))


def test_rotor_inertia_is_in_the_model_mass_matrix():
    plant, ctx = _model()
    ref = MultibodyPlant(0.0)
    Parser(ref).AddModelsFromString(_ARM.format(J1=0, J2=0), "urdf")
    ref.Finalize()
    diff = plant.CalcMassMatrix(ctx) - ref.CalcMassMatrix(ref.CreateDefaultContext())
    np.testing.assert_allclose(diff, np.diag(_Motor.J), atol=1e-12)


X_R = np.array([0.4, -0.7, 0.0, 0.0])
X_P0 = np.array([0.1, -0.2, 0.3, -0.1])


def _loop(design, output="torque", refresh_period=0.0, adaptation="none"):
    """Plant ← controller (→ simplified motor for voltage), constant references."""
    from systems.adaptive_control.dc_motor import DcMotorParameters, DcMotorSimplified

    builder = DiagramBuilder()
    plant = _arm(builder)
    model, model_ctx = _model()
    rate = 1.0 / refresh_period if refresh_period else None
    ctrl = builder.AddSystem(ModelReferenceAdaptiveController(
        model, model_ctx, _record(design, adaptation=adaptation, refresh_rate_hz=rate),
        motor=_Motor(), output=output))
    for port, value in (("reference_state", X_R), ("reference_acceleration", np.zeros(2)),
                        ("reference_input", np.zeros(2))):
        src = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(src.get_output_port(), ctrl.GetInputPort(port))
    builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("estimated_state"))
    if output == "torque":
        builder.Connect(ctrl.GetOutputPort("control"), plant.get_actuation_input_port())
    else:
        m = _Motor
        motor = builder.AddSystem(DcMotorSimplified(
            DcMotorParameters(J=m.J, D=m.D, K_T=m.K_T, R=m.R, K_b=m.K_b, L=[0, 0])))
        builder.Connect(ctrl.GetOutputPort("control"), motor.GetInputPort("voltage"))
        builder.Connect(plant.get_state_output_port(), motor.GetInputPort("estimated_state"))
        builder.Connect(motor.GetOutputPort("generalized_force"),
                        plant.get_actuation_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), X_P0)
    return diagram, context, plant, ctrl


@pytest.mark.parametrize("output", ["torque", "voltage"])
@pytest.mark.parametrize("augmented", [False, True])
def test_matched_closed_loop_has_designed_eigenvalues(output, augmented):
    if augmented:
        design = error_system_design(K1_2a, K2_2a, 0.5, K3=K3_2)
    else:
        design = error_system_design(K1_2, K2_2, 5.0)
    diagram, context, _, _ = _loop(design, output=output)
    lin = linearize(diagram, context, method="autodiff")
    assert lin.method == "autodiff"
    np.testing.assert_allclose(lin.eigenvalues.real, design.designed_eigenvalues, atol=1e-6)
    np.testing.assert_allclose(lin.eigenvalues.imag, 0, atol=1e-6)


def test_matched_loop_error_follows_linear_error_dynamics():
    """With the exact model ė = A e along the nonlinear loop (torque output)."""
    from scipy.linalg import expm

    design = error_system_design(K1_2, K2_2, 5.0)
    diagram, context, plant, ctrl = _loop(design)
    e0 = X_R - X_P0
    sim = Simulator(diagram, context)
    sim.get_mutable_integrator().set_target_accuracy(1e-9)
    sim.AdvanceTo(0.3)
    e = ctrl.GetOutputPort("error").Eval(ctrl.GetMyContextFromRoot(context))
    np.testing.assert_allclose(e, expm(design.A * 0.3) @ e0, atol=1e-6)


def test_outputs_error_v_and_lyapunov():
    design = error_system_design(K1_2a, K2_2a, 0.5, K3=K3_2)
    diagram, context, plant, ctrl = _loop(design)
    cctx = ctrl.GetMyMutableContextFromRoot(context)
    e3 = np.array([0.05, -0.02])
    cctx.SetContinuousState(e3)
    e = X_R - X_P0
    ea = np.concatenate([e, e3])
    np.testing.assert_allclose(ctrl.GetOutputPort("error").Eval(cctx), e)
    np.testing.assert_allclose(ctrl.GetOutputPort("augmented_error").Eval(cctx), ea)
    np.testing.assert_allclose(ctrl.GetOutputPort("v").Eval(cctx), design.v(ea))
    assert ctrl.GetOutputPort("lyapunov").Eval(cctx)[0] == pytest.approx(ea @ design.P @ ea)
    # ė_a3 = −e₁
    deriv = ctrl.EvalTimeDerivatives(cctx).get_vector().CopyToVector()
    np.testing.assert_allclose(deriv, -e[:2])


def test_control_law_matches_direct_formula_voltage_structure4():
    design = error_system_design(K1_2, K2_2, 5.0)
    diagram, context, plant, ctrl = _loop(design, output="voltage", adaptation="structure4")
    cctx = ctrl.GetMyContextFromRoot(context)
    u = ctrl.GetOutputPort("control").Eval(cctx)
    model, mctx = _model()
    model.SetPositionsAndVelocities(mctx, X_P0)
    M, Cv, g = (model.CalcMassMatrix(mctx), model.CalcBiasTerm(mctx),
                model.CalcGravityGeneralizedForces(mctx))
    e = X_R - X_P0
    qdd = -(np.diag(K1_2) @ e[:2] + np.diag(K2_2) @ e[2:])
    m = _Motor
    qd = X_P0[2:]
    u1 = m.R / m.K_T * (M @ qdd + (m.D + m.K_T * m.K_b / m.R) * qd + Cv - g)
    v = design.v(e)
    R, S = _si_gains(design)
    x1, x2, ur = X_P0[:2], X_P0[2:], np.zeros(2)
    u2 = sum(Ri @ np.outer(v, x) @ Si @ x for Ri, Si, x in zip(R, S, (x1, x2, ur)))
    np.testing.assert_allclose(u, u1 + u2, rtol=1e-12, atol=1e-12)


def test_pi_adaptation_states():
    design = error_system_design(K1_2, K2_2, 5.0)
    diagram, context, plant, ctrl = _loop(design, adaptation="pi")
    cctx = ctrl.GetMyMutableContextFromRoot(context)
    assert cctx.num_continuous_states() == 12
    rng = np.random.default_rng(3)
    KI = rng.normal(size=12)
    cctx.SetContinuousState(KI)
    e = X_R - X_P0
    v = design.v(e)
    x1, x2, ur = X_P0[:2], X_P0[2:], np.zeros(2)
    R, S = _si_gains(design)
    deriv = ctrl.EvalTimeDerivatives(cctx).get_vector().CopyToVector()
    np.testing.assert_allclose(
        deriv, np.concatenate([(Ri @ np.outer(v, x) @ Si).ravel()
                               for Ri, Si, x in zip(R, S, (x1, x2, ur))]))
    # control = torque part + Σ (K_I + R v xᵀ S) x
    none_loop = _loop(design, adaptation="none")
    u0 = none_loop[3].GetOutputPort("control").Eval(
        none_loop[3].GetMyContextFromRoot(none_loop[1]))
    K = KI.reshape(3, 2, 2)
    expected = u0 + sum((K[i] + R[i] @ np.outer(v, x) @ S[i]) @ x
                        for i, x in enumerate((x1, x2, ur)))
    np.testing.assert_allclose(ctrl.GetOutputPort("control").Eval(cctx), expected, atol=1e-12)


def test_refresh_holds_model_terms_between_updates():
    design = error_system_design(K1_2, K2_2, 5.0)
    _, ccont, pcont, ctrl_c = _loop(design, output="voltage", adaptation="structure4")
    diagram, context, plant, ctrl = _loop(design, output="voltage", adaptation="structure4",
                                          refresh_period=0.02)
    cctx = ctrl.GetMyContextFromRoot(context)
    assert cctx.num_discrete_state_groups() == 1
    assert cctx.get_discrete_state_vector().size() == 2 * 2 + 2 * 2
    assert ctrl.refresh_period == 0.02
    sim = Simulator(diagram, context)
    sim.Initialize()  # initialization refresh at x_p(0)
    u_cont = ctrl_c.GetOutputPort("control").Eval(ctrl_c.GetMyContextFromRoot(ccont))
    np.testing.assert_allclose(ctrl.GetOutputPort("control").Eval(cctx), u_cont, atol=1e-12)
    # move the plant: the held terms are stale until the next refresh
    x_new = np.array([0.5, 0.3, -0.4, 0.2])
    for p, ctx in ((plant, context), (pcont, ccont)):
        p.SetPositionsAndVelocities(p.GetMyMutableContextFromRoot(ctx), x_new)
    u_cont = ctrl_c.GetOutputPort("control").Eval(ctrl_c.GetMyContextFromRoot(ccont))
    assert np.max(np.abs(ctrl.GetOutputPort("control").Eval(cctx) - u_cont)) > 1e-3
    mctx = ctrl.GetMyMutableContextFromRoot(context)
    update = ctrl.EvalUniquePeriodicDiscreteUpdate(mctx)
    mctx.SetDiscreteState(update)
    np.testing.assert_allclose(ctrl.GetOutputPort("control").Eval(mctx), u_cont, atol=1e-12)
    # and the sampled loop runs
    sim.AdvanceTo(0.1)


def test_autodiff_conversion_and_scalar_generic_law():
    from pydrake.autodiffutils import AutoDiffXd

    design = error_system_design(K1_2a, K2_2a, 0.5, K3=K3_2)
    model, mctx = _model()
    for adaptation, refresh in (("structure4", 0.0), ("pi", 0.01), ("none", 0.0)):
        ctrl = ModelReferenceAdaptiveController(
            model, mctx, _record(design, adaptation=adaptation,
                                 refresh_rate_hz=1.0 / refresh if refresh else None),
            motor=_Motor())
        ad = ctrl.ToAutoDiffXd()
        assert isinstance(ad, ModelReferenceAdaptiveController_[AutoDiffXd])
        ctx_f, ctx_a = ctrl.CreateDefaultContext(), ad.CreateDefaultContext()
        for sys, ctx in ((ctrl, ctx_f), (ad, ctx_a)):
            sys.GetInputPort("estimated_state").FixValue(ctx, X_P0)
            sys.GetInputPort("reference_state").FixValue(ctx, X_R)
            sys.GetInputPort("reference_acceleration").FixValue(ctx, [0.1, -0.2])
            sys.GetInputPort("reference_input").FixValue(ctx, [0.3, 0.4])
            if refresh:
                ctx.SetDiscreteState(sys.EvalUniquePeriodicDiscreteUpdate(ctx)
                                     .get_vector().CopyToVector())
        u_f = ctrl.GetOutputPort("control").Eval(ctx_f)
        u_a = ad.GetOutputPort("control").Eval(ctx_a)
        np.testing.assert_allclose([x.value() for x in u_a], u_f, rtol=1e-12)


@pytest.mark.parametrize(
    "fields, kwargs, field",
    [
        (dict(refresh_rate_hz=-10.0), {}, "refresh_rate_hz"),
        (dict(adaptation="mit"), {}, "adaptation"),
        ({}, dict(output="current"), "output"),
        (dict(R_gains=[1.0, -1.0, 1.0]), {}, "R_gains"),
        (dict(S_gains=[1.0, 1.0]), {}, "S_gains"),
        ({}, dict(motor=object()), "motor"),
        ({}, dict(motor=None), "motor"),
        (dict(coordinates="hand", task="xy"), dict(hand_frame="no_such_frame"), "hand_frame"),
        (dict(coordinates="hand"), dict(hand_frame="link2"), "task"),  # 3 rows, 2 joints
        (dict(voltage_base_V=[]), {}, "voltage_base_V"),  # and no rating
    ],
)
def test_invalid_block_parameters_raise(fields, kwargs, field):
    model, mctx = _model()
    args = dict(motor=_Motor())
    args.update(kwargs)
    with pytest.raises(ValueError) as info:
        record = dataclasses.replace(_record(error_system_design(K1_2, K2_2, 5.0)), **fields)
        ModelReferenceAdaptiveController(model, mctx, record, **args)
    assert info.value.parameter == field


def test_design_joint_count_must_match_model():
    model, mctx = _model()
    with pytest.raises(ValueError, match="K1"):
        ModelReferenceAdaptiveController(model, mctx, _record(error_system_design(K1_3, K2_3, 5.0)),
                                         motor=_Motor())


def test_design_is_frozen():
    d = error_system_design(K1_3, K2_3, 5.0)
    assert isinstance(d, ErrorSystemDesign)
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'P'"):
        d.P = None
    with pytest.raises(ValueError, match="read-only"):
        d.P[0, 0] = 1.0


@pytest.mark.parametrize("adaptation, output, augmented, refresh, R_gains, hand", [
    ("structure4", "voltage", False, 0.0, (2.0, 3.0, 1.0), None),
    ("structure4", "torque", True, 0.02, (2.0, 0.5, 1.0), None),
    ("pi", "voltage", True, 0.0, (2.0, 3.0, 1.0), None),
    ("none", "torque", False, 0.0, (2.0, 3.0, 1.0), None),
])
def test_float_law_is_the_generic_law(adaptation, output, augmented, refresh, R_gains, hand):
    """The float law (diagonal gains applied elementwise, each input read once) gives the
    scalar-generic law built on the kernels (matrix gains, structure4_control, pi_control)
    to the last bit, at random plant, reference and controller states."""
    design = (error_system_design(K1_2a, K2_2a, 0.5, K3=K3_2) if augmented
              else error_system_design(K1_2, K2_2, 5.0))
    model, model_ctx = _model()
    hand_fields = ({} if hand is None else
                   dict(coordinates="hand", task=hand["task"],
                        min_singular_value=hand["min_singular_value"]))
    ctrl = ModelReferenceAdaptiveController(
        model, model_ctx,
        _record(design, adaptation=adaptation, R_gains=list(R_gains),
                refresh_rate_hz=1.0 / refresh if refresh else None, **hand_fields),
        motor=_Motor(), output=output, hand_frame=None if hand is None else hand["frame"])
    ctx = ctrl.CreateDefaultContext()
    rng = np.random.default_rng(17)
    for _ in range(10):
        x_p, x_r = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        ctrl.GetInputPort("estimated_state").FixValue(ctx, x_p)
        ctrl.GetInputPort("reference_state").FixValue(ctx, x_r)
        ctrl.GetInputPort("reference_acceleration").FixValue(ctx, rng.normal(size=2))
        ctrl.GetInputPort("reference_input").FixValue(ctx, rng.normal(size=2))
        if ctx.num_continuous_states():
            ctx.SetContinuousState(rng.normal(size=ctx.num_continuous_states()))
        if refresh:
            ctx.SetDiscreteState(rng.normal(size=ctx.get_discrete_state_vector().size()))
        fast, generic = ctrl.evaluate_law(ctx), ctrl.reference_law(ctx)
        assert np.array_equal(fast, generic), (fast, generic)
        if augmented and adaptation != "pi" and hand is None:  # ė_a3 = −e₁
            derivatives = ctrl.EvalTimeDerivatives(ctx).get_vector().CopyToVector()
            assert np.array_equal(derivatives, -(x_r - x_p)[:2])


def test_float_law_is_the_generic_law_in_hand_coordinates():
    """The same, bit for bit, for the shipped hand-coordinates controller (chapter 4: the
    3-link arm's hand position rows), at random states away from its singularities."""
    from diagrams.experiments import family
    from diagrams.scenario import load_scenario
    from systems.adaptive_control.blocks import ModelReferenceAdaptiveController_

    scenario = load_scenario("three_link_mrac_hand")
    built = family(scenario).build(scenario)
    ctrl = next(s for s in built.diagram.GetSystems()
                if isinstance(s, ModelReferenceAdaptiveController_[float]))
    assert ctrl.params.coordinates == "hand"
    ctx = ctrl.CreateDefaultContext()
    rng = np.random.default_rng(29)
    n = ctrl.GetInputPort("estimated_state").size() // 2
    checked = 0
    for _ in range(20):
        q_p, q_r = rng.uniform(0.3, 1.2, n), rng.uniform(0.3, 1.2, n)
        ctrl.GetInputPort("estimated_state").FixValue(ctx, np.r_[q_p, rng.normal(size=n)])
        ctrl.GetInputPort("reference_state").FixValue(ctx, np.r_[q_r, rng.normal(size=n)])
        ctrl.GetInputPort("reference_acceleration").FixValue(ctx, rng.normal(size=n))
        ctrl.GetInputPort("reference_input").FixValue(ctx, rng.normal(size=n))
        if ctx.num_continuous_states():
            ctx.SetContinuousState(rng.normal(size=ctx.num_continuous_states()))
        try:
            generic = ctrl.reference_law(ctx)
        except RuntimeError:  # an emergency stop (a singular hand Jacobian): both stop
            with pytest.raises(RuntimeError):
                ctrl.evaluate_law(ctx)
            continue
        assert np.array_equal(ctrl.evaluate_law(ctx), generic)
        checked += 1
    assert checked >= 10
