"""Simulation, linearisation and Lyapunov analysis on the PUMA PD + gravity loop."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LinearSystem

from diagrams.analysis import linearize, lyapunov, lyapunov_along
from diagrams.builders import add_logger
from diagrams.experiments.joint_pd import build_joint_pd_loop
from systems.joint_pd.blocks import PdGravityParams
from diagrams.simulation import simulate
from model_helpers import PD_K_D, PD_K_P, PD_Q_EQ, pd_poles

Q_EQ, K_P, K_D = PD_Q_EQ, PD_K_P, PD_K_D


@pytest.fixture(scope="module")
def loop():
    from diagrams.robots import RobotSource

    return build_joint_pd_loop(RobotSource(name="puma560"),
                               PdGravityParams(K_P=K_P, K_D=K_D, period=0.0), Q_EQ, Q_EQ)



def test_linearised_poles_are_the_gains_poles(loop):
    lin = linearize(loop.diagram, loop.context(), method="autodiff")
    assert lin.method == "autodiff"
    actual, expected = lin.eigenvalues, pd_poles(loop.plant)
    assert len(actual) == len(expected) == 12
    # match each expected pole to the nearest linearised one (relative 1e-8)
    distance = np.abs(actual[:, None] - expected[None, :])
    assert np.all(distance.min(axis=0) <= 1e-8 * np.abs(expected))
    assert np.all(distance.min(axis=1) <= 1e-8 * np.abs(actual))
    assert lin.is_stable()


def test_autodiff_and_finite_difference_agree(loop):
    ctx = loop.context()
    ad = linearize(loop.diagram, ctx, method="autodiff")
    fd = linearize(loop.diagram, ctx, method="finite_difference")
    assert fd.method == "finite_difference"
    np.testing.assert_allclose(ad.A, fd.A, atol=1e-6, rtol=1e-6)


def test_lyapunov_decreases_along_nonlinear_run(loop):
    lin = linearize(loop.diagram, loop.context())
    lyap = lyapunov(lin.A, np.eye(lin.A.shape[0]))
    # the Lyapunov equation holds and P > 0
    np.testing.assert_allclose(lin.A.T @ lyap.P + lyap.P @ lin.A, -np.eye(12), atol=1e-9)
    assert lyap.P_eigenvalues.min() > 0
    x_start = np.concatenate([Q_EQ + np.deg2rad([2, -2, 2, 3, -3, 3]), np.zeros(6)])
    result = simulate(loop.diagram, 1.5, loop.context(x_start), record_state_period=0.005,
                      accuracy=1e-8)
    assert result.ok, result.status
    V = lyapunov_along(lyap, result.state.data, lin.x0)
    assert V[0] > 100 * V[-1]
    assert np.all(np.diff(V) <= 1e-12 * V[0]), np.max(np.diff(V))


def test_lyapunov_rejects_bad_input():
    with pytest.raises(ValueError, match="A: expected a Hurwitz"):
        lyapunov(np.array([[0.0, 1.0], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="Q: expected a positive-definite"):
        lyapunov(-np.eye(2), np.diag([1.0, -1.0]))


def test_sampled_loop_cannot_be_linearised(puma):
    sampled = build_joint_pd_loop(puma, PdGravityParams(K_P=K_P, K_D=K_D, period=0.003),
                                   Q_EQ, Q_EQ)
    with pytest.raises(ValueError, match="discrete states"):
        linearize(sampled.diagram, sampled.context())


def test_unstable_system_stops_at_the_bound():
    builder = DiagramBuilder()
    plant = builder.AddSystem(LinearSystem(A=[[1.0]], B=np.zeros((1, 0)),
                                           C=[[1.0]], D=np.zeros((1, 0))))
    add_logger(builder, plant.get_output_port(), "x", 0.01)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    ctx.SetContinuousState([1.0])
    result = simulate(diagram, 100.0, ctx, state_bound=1e3)
    assert result.status.startswith("bound:"), result.status
    # e^t reaches 1e3 at t = ln(1e3) ≈ 6.91 s
    assert result.end_time_s == pytest.approx(np.log(1e3), abs=0.05)
    assert np.all(np.isfinite(result["x"].data))


class NanAfter(LeafSystem):
    """ẋ = 1 until t = 0.5 s, then NaN: a block that breaks mid-run."""

    def __init__(self):
        super().__init__()
        self.DeclareContinuousState(1)
        self.DeclareVectorOutputPort("x", 1, lambda c, o: o.SetFromVector(
            c.get_continuous_state_vector().CopyToVector()))

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(
            [np.nan if context.get_time() > 0.5 else 1.0])


def test_non_finite_state_ends_with_a_status_not_nans():
    builder = DiagramBuilder()
    system = builder.AddSystem(NanAfter())
    add_logger(builder, system.get_output_port(), "x", 0.01)
    diagram = builder.Build()
    result = simulate(diagram, 2.0, integrator="runge_kutta2", max_step=0.01)
    assert result.status.startswith(("diverged", "failed")), result.status
    assert result.end_time_s < 0.6
    assert np.all(np.isfinite(result["x"].data))
    np.testing.assert_allclose(result["x"].data[:, 0], result["x"].t, atol=1e-9)


def test_sampled_block_converts_to_autodiff_with_the_same_output(puma):
    """A zero-order-held output reads its discrete state for any scalar type."""
    from diagrams.robots import make_controller_model
    from systems.joint_pd.blocks import PdGravityController

    model = make_controller_model(puma)
    block = PdGravityController(model.plant, model.context, K_P=K_P, K_D=K_D, period=0.01)
    x = np.concatenate([Q_EQ + 0.1, np.full(6, 0.2)])
    xd = np.concatenate([Q_EQ, np.zeros(6)])
    values = []
    for system in (block, block.ToAutoDiffXd()):
        ctx = system.CreateDefaultContext()
        system.GetInputPort("estimated_state").FixValue(ctx, x)
        system.GetInputPort("desired_state").FixValue(ctx, xd)
        system.ExecuteInitializationEvents(ctx)  # as the simulator does at t = 0
        out = system.GetOutputPort("generalized_force").Eval(ctx)
        values.append(np.array([float(getattr(v, "value", lambda: v)()) for v in out]))
    expected = K_P @ (xd[:6] - x[:6]) + K_D @ (-x[6:])
    ctx = model.context.Clone()
    model.plant.SetPositionsAndVelocities(ctx, x)
    expected = expected - model.plant.CalcGravityGeneralizedForces(ctx)
    np.testing.assert_allclose(values[0], expected, atol=1e-9)
    np.testing.assert_allclose(values[1], expected, atol=1e-9)
