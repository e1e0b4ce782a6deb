"""Physics checks of the DC-motor blocks (:mod:`systems.adaptive_control.dc_motor`).

The reference solutions are independent of the blocks: the linear motor + inertia ODE
``L i' = V0 − R i − K_b ω``, ``(I + J_m) ω' = K_T i − D ω`` solved with a matrix
exponential (scipy.linalg.expm), and the first-order solution for L = 0.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.actuator_data import (
    ROTOR_INERTIA_EXPONENT,
    t3_776_plant_motors,
    t3_776_reference_motors,
    three_link_plant_motors,
    three_link_reference_motors,
)
from systems.adaptive_control.dc_motor import (
    DcMotor,
    DcMotor_,
    DcMotorParameters,
    DcMotorSimplified,
    DcMotorSimplified_,
    current_derivative,
    motor_torque,
    simplified_current,
    simplified_torque,
)

LINK_INERTIA = 0.08  # kg·m² about the joint axis
V0 = 12.0  # V


def motor(L=0.5, **overrides):
    """One motor: J_m + I = 0.1 kg·m², mechanical time constant ≈ 0.1 s."""
    values = dict(J=[0.02], D=[0.05], K_T=[1.0], R=[1.0], K_b=[0.9], L=[L])
    values.update(overrides)
    return DcMotorParameters(**values)


def one_joint_plant(J_m):
    """A real MultibodyPlant: one body on a revolute joint about z (centre of mass on the
    axis, gravity off), with the motor's rotor inertia as the actuator's rotor inertia."""
    plant = MultibodyPlant(time_step=0.0)
    inertia = SpatialInertia(
        mass=1.0, p_PScm_E=np.zeros(3),
        G_SP_E=UnitInertia(LINK_INERTIA, LINK_INERTIA, LINK_INERTIA),
    )
    body = plant.AddRigidBody("rotor_link", inertia)
    joint = plant.AddJoint(RevoluteJoint(
        "joint", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0]
    ))
    actuator = plant.AddJointActuator("motor", joint)
    actuator.set_default_rotor_inertia(float(J_m))
    actuator.set_default_gear_ratio(1.0)
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    return plant


def step_response(p, times, simplified=False):
    """Simulate plant + motor under V0; return ω(t_k) and i(t_k)."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(one_joint_plant(p.J[0]))
    block = builder.AddSystem(DcMotorSimplified(p) if simplified else DcMotor(p))
    source = builder.AddSystem(ConstantVectorSource([V0]))
    builder.Connect(source.get_output_port(), block.GetInputPort("voltage"))
    builder.Connect(plant.get_state_output_port(), block.GetInputPort("estimated_state"))
    builder.Connect(block.GetOutputPort("generalized_force"), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ResetIntegratorFromFlags(simulator, "runge_kutta5", 0.01)
    simulator.get_mutable_integrator().set_target_accuracy(1e-11)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    block_context = block.GetMyContextFromRoot(context)
    simulator.Initialize()
    omega, current = [], []
    for t in times:
        simulator.AdvanceTo(t)
        omega.append(plant.GetVelocities(plant_context)[0])
        current.append(block.GetOutputPort("current").Eval(block_context)[0])
    return np.array(omega), np.array(current)


def analytic_third_order(p, times):
    """[i(t), ω(t)] of the linear ODE from rest, by the matrix exponential of the
    augmented system [x; V]' = [[A, b], [0, 0]] [x; V]."""
    J_tot = LINK_INERTIA + p.J[0]
    A = np.array([
        [-p.R[0] / p.L[0], -p.K_b[0] / p.L[0]],
        [p.K_T[0] / J_tot, -p.D[0] / J_tot],
    ])
    b = np.array([1.0 / p.L[0], 0.0])
    M = np.zeros((3, 3))
    M[:2, :2] = A
    M[:2, 2] = b
    z0 = np.array([0.0, 0.0, V0])
    return np.array([scipy.linalg.expm(M * t) @ z0 for t in times])[:, :2]


def analytic_first_order(p, times):
    J_tot = LINK_INERTIA + p.J[0]
    damping = p.D[0] + p.K_T[0] * p.K_b[0] / p.R[0]
    return omega_ss(p) * (1.0 - np.exp(-damping * np.asarray(times) / J_tot))


def omega_ss(p):
    return p.K_T[0] * V0 / (p.K_T[0] * p.K_b[0] + p.R[0] * p.D[0])


TIMES = np.linspace(0.0, 1.0, 41)


def test_step_response_matches_matrix_exponential():
    p = motor(L=0.05)
    omega, current = step_response(p, TIMES)
    exact = analytic_third_order(p, TIMES)
    scale = omega_ss(p)
    assert np.max(np.abs(omega - exact[:, 1])) < 1e-6 * scale
    assert np.max(np.abs(current - exact[:, 0])) < 1e-6 * np.max(np.abs(exact[:, 0]))
    # Steady state ω_ss = K_T V0 / (K_T K_b + R D), reached after many time constants.
    omega_late, _ = step_response(p, [5.0])
    assert omega_late[0] == pytest.approx(scale, rel=1e-6)
    assert analytic_third_order(p, [5.0])[0, 1] == pytest.approx(scale, rel=1e-9)


def test_simplified_step_response_matches_first_order():
    p = motor(L=0.0)
    omega, current = step_response(p, TIMES, simplified=True)
    exact = analytic_first_order(p, TIMES)
    assert np.max(np.abs(omega - exact)) < 1e-6 * omega_ss(p)
    np.testing.assert_allclose(current, (V0 - p.K_b[0] * omega) / p.R[0], rtol=1e-12)


def test_inductance_to_zero_approaches_simplified_motor():
    times = np.linspace(0.0, 0.5, 101)
    omega_0, _ = step_response(motor(L=0.0), times, simplified=True)
    errors = []
    for L in (1e-1, 1e-2, 1e-3, 1e-4):
        omega_L, _ = step_response(motor(L=L), times)
        errors.append(np.max(np.abs(omega_L - omega_0)))
    errors = np.array(errors)
    ratios = errors[1:] / errors[:-1]
    # Measured: errors ≈ (3.9, 0.86, 0.11, 0.011) rad/s, ratios ≈ (0.22, 0.13, 0.098).
    # L = 0.1 s·Ω/R is as slow as the mechanics (≈ 0.1 s), so the first step is not yet
    # asymptotic; from L = 1e-2 on the error is O(L) (ratio → the L ratio 0.1).
    assert np.all(np.diff(errors) < 0), errors
    assert ratios[0] < 0.3, ratios
    assert np.all(ratios[1:] < 0.15) and np.all(ratios[1:] > 0.07), ratios
    per_L = errors[2:] / np.array([1e-3, 1e-4])
    assert per_L[1] == pytest.approx(per_L[0], rel=0.1), per_L


# --- kernels ---------------------------------------------------------------------------------

def random_parameters(rng, n=4, L=None):
    return DcMotorParameters(
        J=rng.uniform(0.0, 0.1, n), D=rng.uniform(0.0, 1.0, n), K_T=rng.uniform(0.1, 2.0, n),
        R=rng.uniform(0.5, 10.0, n), K_b=rng.uniform(0.0, 2.0, n),
        L=rng.uniform(0.01, 1.0, n) if L is None else np.full(n, L),
    )


def test_kernels_against_direct_formulas():
    rng = np.random.default_rng(1)
    p = random_parameters(rng)
    V, i, qdot = rng.normal(size=(3, p.n))
    for k in range(p.n):
        assert current_derivative(p, V, i, qdot)[k] == pytest.approx(
            (V[k] - p.R[k] * i[k] - p.K_b[k] * qdot[k]) / p.L[k], rel=1e-14)
        assert motor_torque(p, i, qdot)[k] == pytest.approx(
            p.K_T[k] * i[k] - p.D[k] * qdot[k], rel=1e-14)
        assert simplified_torque(p, V, qdot)[k] == pytest.approx(
            p.K_T[k] / p.R[k] * (V[k] - p.K_b[k] * qdot[k]) - p.D[k] * qdot[k], rel=1e-14)
        assert simplified_current(p, V, qdot)[k] == pytest.approx(
            (V[k] - p.K_b[k] * qdot[k]) / p.R[k], rel=1e-14)


def test_kernels_autodiff_derivatives():
    rng = np.random.default_rng(2)
    p = random_parameters(rng, n=3)
    V, qdot = rng.normal(size=(2, 3))
    x = InitializeAutoDiff(np.concatenate([V, qdot])).reshape(-1)
    tau = simplified_torque(p, x[:3], x[3:])
    grad = np.array([t.derivatives() for t in tau])
    np.testing.assert_allclose(grad[:, :3], np.diag(p.K_T / p.R), rtol=1e-14)
    np.testing.assert_allclose(grad[:, 3:], np.diag(-p.K_T * p.K_b / p.R - p.D), rtol=1e-14)


def test_simplified_block_output_at_random_inputs():
    rng = np.random.default_rng(3)
    p = random_parameters(rng)
    block = DcMotorSimplified(p)
    context = block.CreateDefaultContext()
    for _ in range(5):
        V, q, v = rng.normal(size=(3, p.n))
        block.GetInputPort("voltage").FixValue(context, V)
        block.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
        tau = block.GetOutputPort("generalized_force").Eval(context)
        np.testing.assert_allclose(tau, (p.K_T / p.R) * (V - p.K_b * v) - p.D * v,
                                   rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(block.GetOutputPort("current").Eval(context),
                                   (V - p.K_b * v) / p.R, rtol=1e-13, atol=1e-14)


def test_third_order_block_derivatives_and_outputs():
    rng = np.random.default_rng(4)
    p = random_parameters(rng)
    block = DcMotor(p)
    context = block.CreateDefaultContext()
    np.testing.assert_array_equal(context.get_continuous_state_vector().CopyToVector(),
                                  np.zeros(p.n))
    V, q, v, i = rng.normal(size=(4, p.n))
    context.SetContinuousState(i)
    block.GetInputPort("voltage").FixValue(context, V)
    block.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
    np.testing.assert_allclose(block.EvalTimeDerivatives(context).CopyToVector(),
                               (V - p.R * i - p.K_b * v) / p.L, rtol=1e-13)
    np.testing.assert_allclose(block.GetOutputPort("generalized_force").Eval(context),
                               p.K_T * i - p.D * v, rtol=1e-13)
    np.testing.assert_array_equal(block.GetOutputPort("current").Eval(context), i)
    # No direct feedthrough from the voltage to the torque (the current is a state).
    assert not block.HasDirectFeedthrough(0, 0)
    assert DcMotorSimplified(p).HasDirectFeedthrough(0, 0)


@pytest.mark.parametrize("cls", [DcMotor, DcMotorSimplified])
def test_autodiff_conversion(cls):
    rng = np.random.default_rng(5)
    p = random_parameters(rng, n=2)
    block = cls(p)
    ad = block.ToAutoDiffXd()
    assert isinstance(ad, (DcMotor_[AutoDiffXd], DcMotorSimplified_[AutoDiffXd]))
    assert ad.parameters is p
    context = ad.CreateDefaultContext()
    V = InitializeAutoDiff(np.array([1.0, -2.0])).reshape(-1)
    ad.GetInputPort("voltage").FixValue(context, V)
    ad.GetInputPort("estimated_state").FixValue(
        context, np.array([AutoDiffXd(x) for x in (0.1, 0.2, 0.3, -0.4)]))
    tau = ad.GetOutputPort("generalized_force").Eval(context)
    if cls is DcMotorSimplified:
        grad = np.array([t.derivatives() for t in tau])
        np.testing.assert_allclose(grad, np.diag(p.K_T / p.R), rtol=1e-14)
    else:
        np.testing.assert_allclose([t.value() for t in tau], -p.D * np.array([0.3, -0.4]))
        d = ad.EvalTimeDerivatives(context).CopyToVector()
        grad = np.array([x.derivatives() for x in d])
        np.testing.assert_allclose(grad, np.diag(1.0 / p.L), rtol=1e-14)


# --- validation ---------------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("R", [0.0]), ("R", [-1.0]), ("K_T", [0.0]), ("L", [-0.1]), ("D", [-0.1]), ("J", [-1e-3]),
    ("K_b", [-0.5]), ("R", [float("nan")]), ("L", [float("inf")]),
])
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=rf"^{field}:"):
        motor(**{field: value})


def test_mismatched_lengths_rejected():
    with pytest.raises(ValueError, match="same length.*'R': 2"):
        motor(R=[1.0, 2.0])


def test_dc_motor_needs_inductance():
    with pytest.raises(ValueError, match=r"^L:.*DcMotorSimplified"):
        DcMotor(motor(L=0.0))
    with pytest.raises(ValueError, match=r"^L:"):
        DcMotor(motor().simplified())
    with pytest.raises(ValueError, match="parameters"):
        DcMotor({"R": 1.0})
    DcMotorSimplified(motor(L=0.0))  # fine


def test_with_inductance_and_simplified_copies():
    p = motor(L=0.3)
    q = p.with_inductance(0.01)
    assert q.L.tolist() == [0.01] and p.L.tolist() == [0.3]
    np.testing.assert_array_equal(q.R, p.R)
    assert p.simplified().L.tolist() == [0.0]
    with pytest.raises(ValueError, match="^L:"):
        p.with_inductance([0.1, 0.2])
    with pytest.raises(ValueError):
        p.R[0] = 5.0  # read-only arrays: the dataclass is frozen all the way down


# --- units and data ------------------------------------------------------------------------------

def test_from_imperial_conversion_by_hand():
    p = DcMotorParameters.from_imperial(
        J_lbm_ft2=[1.0], D_lbf_ft_per_rad_s=[2.0], K_T_lbf_ft_per_A=[10.0], R_ohm=[15.0],
        K_b_V_per_rad_s=[0.8], L_H=[0.5],
    )
    # 1 lbm·ft² = 0.45359237 kg × (0.3048 m)²; 1 lbf·ft = 0.45359237 × 9.80665 N × 0.3048 m.
    assert p.J[0] == pytest.approx(0.45359237 * 0.3048**2, rel=1e-9)
    assert p.J[0] == pytest.approx(0.0421401101, rel=1e-10)
    assert p.D[0] == pytest.approx(2.0 * 0.45359237 * 9.80665 * 0.3048, rel=1e-9)
    assert p.K_T[0] == pytest.approx(13.558179483, rel=1e-10)
    assert (p.R[0], p.K_b[0], p.L[0]) == (15.0, 0.8, 0.5)


def test_t3_776_tables():
    plant = t3_776_plant_motors()
    ref = t3_776_reference_motors()
    assert plant.n == ref.n == 6
    k = ROTOR_INERTIA_EXPONENT
    assert plant.J[0] == pytest.approx(100 * 10.0**k * 0.0421401101)
    assert t3_776_plant_motors(k=-4).J[0] == pytest.approx(100e-4 * 0.0421401101)
    assert ref.J[0] == pytest.approx(150 * 10.0**k * 0.0421401101)
    assert ref.D[5] == pytest.approx(0.25 * 1.3558179483)
    assert plant.K_T[3] == pytest.approx(80 * 1.3558179483)
    np.testing.assert_array_equal(plant.R, [15, 15, 10, 8, 6, 6])
    np.testing.assert_array_equal(ref.R, plant.R)
    np.testing.assert_array_equal(ref.L, plant.L)
    three = three_link_plant_motors()
    assert three.n == 3
    np.testing.assert_array_equal(three.K_b, plant.K_b[:3])
    np.testing.assert_array_equal(three_link_reference_motors().J, ref.J[:3])
    DcMotor(plant)  # all L > 0


def test_motor_table_rotor_inertias_are_the_urdf_rotor_inertias():
    """The plant's reflected rotor inertia (URDF) and the motor table agree (same k)."""
    from pydrake.multibody.plant import MultibodyPlant

    from diagrams.robots import RobotSource, add_robot

    for name, motors in (("t3_776", t3_776_plant_motors()), ("three_link", three_link_plant_motors())):
        plant = MultibodyPlant(0.0)
        add_robot(plant, RobotSource(name=name))
        plant.Finalize()
        J = [plant.get_joint_actuator(i).default_rotor_inertia()
             for i in plant.GetJointActuatorIndices()]
        np.testing.assert_allclose(J, motors.J, rtol=1e-9)
