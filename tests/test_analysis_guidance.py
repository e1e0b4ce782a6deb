"""Analysis that guides the user: sampled loops, equilibria, the scenario's simulation
settings, recorded state and the stability verdict (issue #27, item 5)."""

import dataclasses as dc
import warnings

import numpy as np
import pytest
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource

from diagrams.analysis import (
    Linearization,
    NotAnEquilibriumWarning,
    discrete_state,
    find_equilibrium,
    linearize,
    lyapunov,
    lyapunov_along,
    set_discrete_state,
    time_domain,
)
from diagrams.experiments import family
from diagrams.experiments.joint_pd import build_joint_pd_loop
from systems.joint_pd.blocks import PdGravityParams
from diagrams.robots import RobotSource, make_controller_model
from diagrams.scenario import SimulationConfig, load_scenario
from diagrams.simulation import simulate
from diagrams.testing import SimulationAssertionError, assert_stable_linearization
from systems.singularity_robust.blocks import ClosedLoopInverseKinematics
from systems.singularity_robust.kernels import make_strategy
from systems.common.kinematics import pose_vector
from model_helpers import PD_K_D, PD_K_P, PD_Q_EQ, pd_poles

Q_EQ, K_P, K_D = PD_Q_EQ, PD_K_P, PD_K_D
OFFSET = np.deg2rad([4, -3, 3, 5, -5, 5])


@pytest.fixture(scope="module")
def pd_loop():
    """The PUMA's continuous joint PD loop (diagrams/experiments/joint_pd.py), started off
    its equilibrium ``q = Q_EQ``, ``v = 0``."""
    return build_joint_pd_loop(RobotSource(name="puma560"), PdGravityParams(K_P=K_P, K_D=K_D),
                               Q_EQ, Q_EQ + OFFSET)



# ------------------------------------------------------------------ sampled loops


@pytest.mark.parametrize("name, block", [("puma_pd_gravity", "PdGravityController"),
                                         ("wu_lin_ex1_darac", "ResolvedAccelerationController"),
                                         ("wu_lin_ex1_drrac", "ResolvedAccelerationController")])
def test_a_sampled_controller_on_a_continuous_plant_says_what_to_do(name, block):
    scenario = load_scenario(name)
    built = family(scenario).build(scenario)
    with pytest.raises(ValueError) as info:
        linearize(built.diagram, built.context())
    message = str(info.value)
    # names the sampled block, its type and its period, and the way to the continuous loop
    assert f"controller ({block}, period {scenario.controller.period:g} s)" in message
    assert "controller.period: 0" in message
    assert "12 continuous states" in message
    assert "exactly one group" not in message  # not Drake's raw error


def test_the_continuous_variant_of_a_sampled_scenario_linearises():
    scenario = load_scenario("puma_pd_gravity")
    scenario.controller = dc.replace(scenario.controller, period=0.0)
    built = family(scenario).build(scenario)
    lin = linearize(built.diagram, built.context(), equilibrium="find")
    assert lin.time == "continuous" and lin.residual <= 1e-6
    assert lin.is_stable  # a well-damped PD about the ready pose


def test_drrac_has_no_continuous_form_and_says_why(tmp_path):
    """DRRAC's law holds the sample period (its rate damping is a step over δt): a
    ``period: 0`` DRRAC is refused naming the field, the reason and the loop to linearise
    instead, which does linearise (DARAC with period 0)."""
    from diagrams.errors import ScenarioError
    from diagrams.scenario import parse_scenario, shipped_scenarios

    text = shipped_scenarios()["wu_lin_ex1_drrac"].read_text()
    assert text.count("  period: 0.003\n") == 1
    zero = text.replace("  period: 0.003\n", "  period: 0\n")
    with pytest.raises(ScenarioError) as info:
        parse_scenario(zero, name="drrac_zero")
    assert info.value.field == "controller.period"
    assert "eq. 21" in str(info.value) and "method: darac" in str(info.value)
    darac = parse_scenario(zero.replace("method: drrac", "method: darac"), name="darac_zero")
    built = family(darac).build(darac)
    lin = linearize(built.diagram, built.context(), equilibrium="ignore")
    assert lin.time == "continuous" and lin.A.shape == (12, 12)


CLIK_K, CLIK_T = 20.0, 0.01
Q_STAR = np.deg2rad([10, -60, 120, 20, 40, 10])  # σ_min(J) ≈ 0.08: full rank


@pytest.fixture(scope="module")
def clik():
    """A sampled CLIK loop (pseudoinverse, full task, gain K, period T): all of its state is
    discrete (the arm is the block's integrator ``q_k = q_{k-1} + T q̇_{k-1}``). Returns the
    diagram and its context one period after the start (the block has sampled at t = 0)."""
    model = make_controller_model(RobotSource(name="puma560"))
    plant, ctx = model.plant, model.context.Clone()
    plant.SetPositions(ctx, Q_STAR)
    X_WD = plant.CalcRelativeTransform(ctx, plant.world_frame(),
                                       plant.GetFrameByName("wrist_center"))
    builder = DiagramBuilder()
    block = builder.AddSystem(ClosedLoopInverseKinematics(
        plant, model.context, "wrist_center", make_strategy("pseudoinverse"), task="full",
        K=CLIK_K, period=CLIK_T, q0=Q_STAR + np.deg2rad([3, -2, 2, 1, 2, -3])))
    source = builder.AddSystem(ConstantVectorSource(pose_vector(X_WD)))
    builder.Connect(source.get_output_port(), block.GetInputPort("desired_pose"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(CLIK_T)  # stops before the update at T
    return diagram, simulator.get_context().Clone()


def one_period(diagram, context, z):
    """The state one sample later, by the simulator (independent of the linearisation):
    start at ``z`` (no initialization events), handle the update at t, stop before the
    next."""
    start = context.Clone()
    set_discrete_state(start, z)
    simulator = Simulator(diagram, start)
    simulator.Initialize(InitializeParams(suppress_initialization_events=True))
    simulator.AdvanceTo(context.get_time() + CLIK_T)
    return discrete_state(simulator.get_context()).copy()


def test_an_all_discrete_loop_linearises_over_one_period(clik):
    diagram, context = clik
    assert time_domain(diagram, context) == "discrete"
    with pytest.warns(NotAnEquilibriumWarning, match="max \\|x⁺ − x\\|"):
        lin = linearize(diagram, context)  # 3° off the target: not at rest
    assert lin.time == "discrete" and lin.period == CLIK_T
    assert lin.method == "finite_difference"  # the CLIK block is float-only
    # the Jacobian against central differences of the simulator's one-period map
    z0 = discrete_state(context)
    assert lin.x0.shape == z0.shape == (24,)
    A = np.zeros((z0.size, z0.size))
    for j in range(z0.size):
        h = 1e-6 * max(1.0, abs(z0[j]))
        e = np.zeros(z0.size)
        e[j] = h
        A[:, j] = (one_period(diagram, context, z0 + e)
                   - one_period(diagram, context, z0 - e)) / (2 * h)
    np.testing.assert_allclose(lin.A, A, atol=1e-6)
    assert lin.residual == pytest.approx(
        np.max(np.abs((one_period(diagram, context, z0) - z0)[np.any(A != 0, axis=1)])))


def test_the_discrete_equilibrium_and_its_poles(clik):
    diagram, context = clik
    lin = linearize(diagram, context, equilibrium="find", tolerance=1e-10)
    np.testing.assert_allclose(lin.x0[:6], Q_STAR, atol=1e-10)  # q rests on the target
    assert lin.residual <= 1e-10
    # q⁺ = q + T r, r⁺ = −K J⁺J (q⁺ − q*): per joint [[1, T], [−K, −KT]], whose
    # eigenvalues are 0 and 1 − KT; the other held outputs and the clock add zeros
    moduli = np.sort(np.abs(lin.eigenvalues))
    np.testing.assert_allclose(moduli[-6:], 1 - CLIK_K * CLIK_T, atol=1e-7)
    np.testing.assert_allclose(moduli[:-6], 0.0, atol=1e-7)
    rate = -np.log(1 - CLIK_K * CLIK_T) / CLIK_T  # 22.3 /s
    assert lin.is_stable and lin.is_stable(rate - 1.0) and not lin.is_stable(rate + 1.0)
    assert_stable_linearization(lin, margin=rate - 1.0)
    with pytest.raises(SimulationAssertionError, match="modulus >= "):
        assert_stable_linearization(lin, margin=rate + 1.0)


# ------------------------------------------------------------------ equilibria


def test_off_equilibrium_the_residual_is_reported_and_warned(pd_loop):
    context = pd_loop.context()
    derivatives = pd_loop.diagram.AllocateTimeDerivatives()
    pd_loop.diagram.CalcTimeDerivatives(context, derivatives)
    expected = np.max(np.abs(derivatives.CopyToVector()))
    assert expected > 1.0  # the PD's torque accelerates the arm at the start
    with pytest.warns(NotAnEquilibriumWarning, match="not an equilibrium"):
        lin = linearize(pd_loop.diagram, context)
    assert lin.residual == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ValueError, match="not an equilibrium .*equilibrium='find'"):
        linearize(pd_loop.diagram, context, equilibrium="require")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert linearize(pd_loop.diagram, context, equilibrium="ignore").residual == \
            pytest.approx(expected, rel=1e-12)


def test_find_moves_to_the_equilibrium_and_gives_the_gains_poles(pd_loop):
    lin = linearize(pd_loop.diagram, pd_loop.context(), equilibrium="find", tolerance=1e-9)
    np.testing.assert_allclose(lin.x0[:6], Q_EQ, atol=1e-9)
    np.testing.assert_allclose(lin.x0[6:], 0.0, atol=1e-9)
    assert lin.residual <= 1e-9
    expected = pd_poles(pd_loop.plant)
    distance = np.abs(lin.eigenvalues[:, None] - expected[None, :])
    assert np.all(distance.min(axis=0) <= 1e-7 * np.abs(expected))


def test_at_the_equilibrium_nothing_is_said(pd_loop):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lin = linearize(pd_loop.diagram, pd_loop.context(np.concatenate([Q_EQ, np.zeros(6)])),
                        equilibrium="require")
    assert lin.residual < 1e-9


def test_settling_by_simulation_then_newton(pd_loop):
    start = pd_loop.context()
    context = find_equilibrium(pd_loop.diagram, start, settle_s=0.05, tolerance=1e-9)
    assert context.get_time() == pytest.approx(0.05)
    x = context.get_continuous_state_vector().CopyToVector()
    np.testing.assert_allclose(x[:6], Q_EQ, atol=1e-9)
    # the caller's context is untouched
    np.testing.assert_allclose(start.get_continuous_state_vector().CopyToVector()[:6],
                               Q_EQ + OFFSET)
    with pytest.raises(ValueError, match="equilibrium: expected one of"):
        linearize(pd_loop.diagram, start, equilibrium="maybe")
    with pytest.raises(ValueError, match="settle_s: expected a time >= 0"):
        find_equilibrium(pd_loop.diagram, start, settle_s=-1.0)


def test_no_equilibrium_is_an_error_with_the_residual():
    """ẋ = 1 has no equilibrium: find says so with the residual it reached."""
    builder = DiagramBuilder()
    builder.AddSystem(AffineSystem(A=[[0.0]], B=np.zeros((1, 0)), f0=[1.0],
                                   C=np.zeros((0, 1)), D=np.zeros((0, 0)), y0=np.zeros(0)))
    drift = builder.Build()
    with pytest.raises(ValueError, match="no equilibrium found .*residual 1 "):
        find_equilibrium(drift)
    with pytest.raises(ValueError, match="max \\|ẋ\\| = 1 > tolerance"):
        linearize(drift, equilibrium="require")


# ------------------------------------------------------------------ simulate(settings=...)


def test_simulate_applies_the_scenario_settings_as_execute_does(pd_loop):
    settings = SimulationConfig(integrator="runge_kutta2", max_step=1e-4, state_bound=1e6,
                                log_period=0.01)
    with_settings = simulate(pd_loop.diagram, 0.05, pd_loop.context(), settings=settings)
    by_hand = simulate(pd_loop.diagram, 0.05, pd_loop.context(), integrator="runge_kutta2",
                       max_step=1e-4, accuracy=settings.accuracy, state_bound=1e6,
                       check_period=0.01, max_steps=settings.budget.max_steps,
                       max_wall_s=settings.budget.max_wall_s)
    assert with_settings.ok and by_hand.ok
    np.testing.assert_array_equal(with_settings["state"].data, by_hand["state"].data)
    # runge_kutta2 is fixed-step: 0.05 s at 0.1 ms is 500 steps, so 499 is over the budget
    tight = dc.replace(settings, budget=dc.replace(settings.budget, max_steps=499))
    assert simulate(pd_loop.diagram, 0.05, pd_loop.context(),
                    settings=tight).status.startswith("budget: more than 499 steps")
    assert simulate(pd_loop.diagram, 0.05, pd_loop.context(), settings=tight,
                    max_steps=1000).ok  # an explicit keyword overrides its setting
    # the state bound: the PUMA's joint velocities pass 0.1 rad/s within 50 ms
    low = dc.replace(settings, state_bound=0.1)
    assert simulate(pd_loop.diagram, 0.05, pd_loop.context(),
                    settings=low).status.startswith("bound: |state|")
    short = dc.replace(settings, budget=dc.replace(settings.budget, max_duration_s=0.01))
    with pytest.raises(ValueError, match="max_duration_s"):
        simulate(pd_loop.diagram, 0.05, pd_loop.context(), settings=short)
    with pytest.raises(ValueError, match="settings: expected a scenario's simulation"):
        simulate(pd_loop.diagram, 0.05, pd_loop.context(), settings={"integrator": "x"})


# ------------------------------------------------------------------ recorded state, verdict


def test_lyapunov_along_without_recorded_state_says_how(pd_loop):
    lin = linearize(pd_loop.diagram, pd_loop.context(), equilibrium="find")
    lyap = lyapunov(lin.A)
    bare = simulate(pd_loop.diagram, 0.02, pd_loop.context())
    for states in (bare, bare.state):
        with pytest.raises(ValueError, match="record_state_period=0.005"):
            lyapunov_along(lyap, states, lin.x0)
    recorded = simulate(pd_loop.diagram, 0.02, pd_loop.context(), record_state_period=0.005)
    V = lyapunov_along(lyap, recorded, lin.x0)
    np.testing.assert_allclose(V, lyapunov_along(lyap, recorded.state.data, lin.x0))
    x = recorded.state.data[0] - lin.x0
    assert V[0] == pytest.approx(x @ lyap.P @ x)


def test_is_stable_reads_as_a_truth_value_and_takes_a_margin():
    stable = Linearization(A=np.diag([-1.0, -2.0]), x0=np.zeros(2), method="test")
    unstable = Linearization(A=np.diag([0.5, -2.0]), x0=np.zeros(2), method="test")
    assert stable.is_stable and stable.is_stable() is True
    assert not unstable.is_stable and unstable.is_stable() is False
    assert stable.is_stable(0.5) is True and stable.is_stable(1.5) is False
    assert stable.is_stable == True  # noqa: E712  (compares as the bool it stands for)
    assert repr(unstable.is_stable) == "False"
    with pytest.raises(ValueError, match="margin: expected a decay rate"):
        stable.is_stable(-1.0)
