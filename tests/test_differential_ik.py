"""systems.singularity_robust.blocks: closed-loop inverse kinematics and resolved-rate control.

On the PUMA 560 controller model (frame ``wrist_center``, the 6-D ``"full"`` task) and the
planar two-link arm (frame ``tip``, task ``"xy"``), with small stand-in strategies written
here (same interface as :mod:`systems.singularity_robust.kernels`) and with the real ones.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    Integrator,
    LogVectorOutput,
    Multiplexer,
)

from diagrams.robots import RobotSource, add_robot_plant, make_controller_model
from systems.singularity_robust.blocks import ClosedLoopInverseKinematics, ResolvedRateController
from systems.singularity_robust.kernels import make_strategy
from systems.joint_pd.blocks import PdGravityController
from systems.common.kinematics import jacobian, task_error, task_rows
from systems.common.kinematics import pose_vector
from systems.common.trajectories import CartesianLine
from systems.common.validation import ParameterError

# ------------------------------------------------------------------ stand-in strategies


@dataclasses.dataclass(frozen=True)
class Solution:
    qdot: np.ndarray
    damping: float
    sigma_min: float


class StandInPseudoinverse:
    name = "pseudoinverse"
    uses_error_gain = False

    def solve(self, J, xdot, q, jacobian_at=None):
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        return Solution(Vt.T @ ((U.T @ xdot) / s), 0.0, float(s[-1]))


class StandInDls:
    name = "dls"
    uses_error_gain = False

    def __init__(self, damping):
        self.damping = damping

    def solve(self, J, xdot, q, jacobian_at=None):
        m = J.shape[0]
        y = np.linalg.solve(J @ J.T + self.damping**2 * np.eye(m), xdot)
        return Solution(J.T @ y, self.damping, float("nan"))


class StandInTranspose:
    name = "transpose"
    uses_error_gain = True

    def __init__(self, K):
        self.K = K

    def solve(self, J, xdot, q, jacobian_at=None):
        return Solution(J.T @ (np.asarray(self.K) @ xdot if np.ndim(self.K) == 2
                               else self.K * xdot), 0.0, float("nan"))


class Counting:
    """Wraps a strategy and counts its ``solve`` and ``jacobian_at`` calls."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.uses_error_gain = inner.uses_error_gain
        self.K = getattr(inner, "K", None)
        self.calls = 0
        self.jacobian_at_calls = 0

    def solve(self, J, xdot, q, jacobian_at=None):
        self.calls += 1

        def counted(q_other):
            self.jacobian_at_calls += 1
            return jacobian_at(q_other)

        return self.inner.solve(J, xdot, q, jacobian_at=counted)


# ------------------------------------------------------------------ robots and targets


@dataclasses.dataclass
class Arm:
    name: str
    model: object
    frame: str
    task: str
    q0: np.ndarray      # start, far from singularities
    q_star: np.ndarray  # a reachable target configuration

    @property
    def n(self):
        return self.model.plant.num_positions()

    @property
    def m(self):
        return len(task_rows(self.task))

    def pose(self, q) -> RigidTransform:
        plant = self.model.plant
        context = plant.CreateDefaultContext()
        context.SetTimeStateAndParametersFrom(self.model.context)
        plant.SetPositions(context, q)
        return plant.GetFrameByName(self.frame).CalcPoseInWorld(context)

    def jacobian(self, q) -> np.ndarray:
        plant = self.model.plant
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        return jacobian(plant, context, plant.GetFrameByName(self.frame), self.task)

    def error(self, q, X_WD) -> np.ndarray:
        return task_error(X_WD, self.pose(q), self.task, "angle_axis")


@pytest.fixture(scope="module")
def puma():
    q0 = np.deg2rad([10, -60, 120, 20, 40, 10])  # σ_min(J) ≈ 0.08
    return Arm("puma560", make_controller_model(RobotSource(name="puma560")), "wrist_center",
               "full", q0, q0 + np.deg2rad([5, -5, 5, 5, 5, 5]))


@pytest.fixture(scope="module")
def planar():
    return Arm("planar_2link", make_controller_model(RobotSource(name="planar_2link")), "tip",
               "xy", np.array([0.3, 1.2]), np.array([0.6, 0.9]))


@pytest.fixture(scope="module")
def arms(puma, planar):
    return {"puma560": puma, "planar_2link": planar}


def build_clik(arm, strategy, *, K=20.0, period=0.0, q0=None, pose=None, line=None,
               feedforward=True, log_period=None):
    """CLIK fed by a constant pose (default: the pose at ``arm.q_star``) or a line."""
    builder = DiagramBuilder()
    clik = builder.AddSystem(ClosedLoopInverseKinematics(
        arm.model.plant, arm.model.context, arm.frame, strategy, task=arm.task, K=K,
        period=period, q0=arm.q0 if q0 is None else q0))
    if line is not None:
        builder.AddSystem(line)
        builder.Connect(line.GetOutputPort("desired_pose"), clik.GetInputPort("desired_pose"))
        if feedforward:
            builder.Connect(line.GetOutputPort("desired_twist"),
                            clik.GetInputPort("desired_twist"))
    else:
        X = arm.pose(arm.q_star) if pose is None else pose
        source = builder.AddSystem(ConstantVectorSource(pose_vector(X)))
        builder.Connect(source.get_output_port(), clik.GetInputPort("desired_pose"))
    loggers = {}
    if log_period is not None:
        for name in ("task_error", "sigma_min", "q"):
            loggers[name] = LogVectorOutput(clik.GetOutputPort(name), builder, log_period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-7)
    return simulator, clik, loggers


def own_context(system, simulator):
    return system.GetMyContextFromRoot(simulator.get_context())


def metric_gain(arm, k):
    """``K = k (J Jᵀ)⁻¹`` at the target: the transpose law's linearised rates all equal k."""
    J = arm.jacobian(arm.q_star)
    K = np.linalg.inv(J @ J.T)
    return k * (K + K.T) / 2


# ------------------------------------------------------------------ convergence


def _strategies(arm_name):
    """(id, strategy factory, K of the block) per arm; transpose gains are the strategy's."""
    common = [
        ("standin-pinv", lambda arm: StandInPseudoinverse(), 20.0),
        ("standin-dls", lambda arm: StandInDls(0.05), 20.0),
        ("pseudoinverse", lambda arm: make_strategy("pseudoinverse"), 20.0),
        ("dls", lambda arm: make_strategy("dls", damping=0.05), 20.0),
        ("pseudoinverse_rows", lambda arm: make_strategy("pseudoinverse_rows"), 20.0),
        ("dls_manipulability",
         lambda arm: make_strategy("dls_manipulability", w0=0.02, damping_max=0.05), 20.0),
        ("dls_smallest_singular_value",
         lambda arm: make_strategy("dls_smallest_singular_value", epsilon=0.1), 20.0),
        ("dls_selective", lambda arm: make_strategy("dls_selective", epsilon=0.1), 20.0),
    ]
    if arm_name == "puma560":
        return common + [
            ("standin-transpose", lambda arm: StandInTranspose(metric_gain(arm, 20.0)), 1.0),
            ("transpose", lambda arm: make_strategy("transpose", K=metric_gain(arm, 20.0)), 1.0),
            ("modified_pseudoinverse",
             lambda arm: make_strategy("modified_pseudoinverse", joint=4, border=0.1), 20.0),
            ("dls_region", lambda arm: make_strategy("dls_region", joint=4, epsilon=0.1745,
                                                     damping_max=0.05), 20.0),
        ]
    return common + [
        ("standin-transpose", lambda arm: StandInTranspose(1000.0), 1.0),
        ("transpose", lambda arm: make_strategy("transpose", K=1000.0), 1.0),
    ]


CASES = [(arm, sid, factory, K) for arm in ("puma560", "planar_2link")
         for sid, factory, K in _strategies(arm)]


def test_every_strategy_has_a_convergence_case():
    from systems.singularity_robust.kernels import STRATEGIES

    assert set(STRATEGIES) <= {sid for _, sid, _, _ in CASES}


@pytest.mark.parametrize("arm_name, sid, factory, K", CASES,
                         ids=[f"{a}-{s}" for a, s, _, _ in CASES])
def test_continuous_clik_converges_to_a_constant_target(arms, arm_name, sid, factory, K):
    arm = arms[arm_name]
    strategy = Counting(factory(arm))
    q0 = arm.q0
    if sid == "modified_pseudoinverse":
        q0 = arm.q0.copy()
        q0[4] = np.deg2rad(5.0)  # start inside the wrist region |θ5| < 0.1 rad
    simulator, clik, _ = build_clik(arm, strategy, K=K, q0=q0)
    simulator.AdvanceTo(1.0)
    context = own_context(clik, simulator)
    e = clik.GetOutputPort("task_error").Eval(context)
    assert np.linalg.norm(e) < 1e-6
    X_d = arm.pose(arm.q_star)
    np.testing.assert_allclose(e, arm.error(clik.get_q(context), X_d), atol=1e-12)
    np.testing.assert_allclose(clik.GetOutputPort("p_WE").Eval(context), X_d.translation(),
                               atol=1e-6)
    if sid == "modified_pseudoinverse":
        assert strategy.jacobian_at_calls > 0  # the region was used


# ------------------------------------------------------------------ transpose: Lyapunov


@pytest.mark.parametrize("arm_name, K", [
    ("puma560", np.array([100.0, 100.0, 100.0, 1000.0, 1000.0, 1000.0])),
    ("planar_2link", 500.0),
])
@pytest.mark.parametrize("kind", ["standin", "real"])
def test_sampled_transpose_decreases_weighted_error_every_sample(arms, arm_name, K, kind):
    """``V = ½ eᵀ K e`` strictly decreases at every 1-ms sample (q̇ = Jᵀ K e)."""
    arm = arms[arm_name]
    strategy = (StandInTranspose(np.diag(K) if np.ndim(K) else K) if kind == "standin"
                else make_strategy("transpose", K=K))
    T = 1e-3
    simulator, clik, logs = build_clik(arm, strategy, period=T, log_period=T)
    Kmat = np.diag(K) if np.ndim(K) else K * np.eye(arm.m)
    simulator.AdvanceTo(0.4)
    log = logs["task_error"].FindLog(simulator.get_context())
    # The logger publishes at initialization and every T: entry i >= 1 (t = iT) holds
    # sample i − 1 (zero-order hold); entry 0 repeats sample 0.
    e = log.data()[:, 1:]
    assert e.shape[1] == 400
    V = 0.5 * np.einsum("ik,ij,jk->k", e, Kmat, e)
    assert V[0] > 1e-2
    assert np.all(np.diff(V) < 0.0), np.flatnonzero(np.diff(V) >= 0.0)
    assert V[-1] < 0.5 * V[0]


# ------------------------------------------------------------------ sampled update


@pytest.mark.parametrize("arm_name", ["puma560", "planar_2link"])
def test_sampled_state_update_is_exactly_q_plus_T_qdot(arms, arm_name):
    arm = arms[arm_name]
    T = 0.01
    simulator, clik, _ = build_clik(arm, make_strategy("pseudoinverse"), K=10.0, period=T)
    context = own_context(clik, simulator)
    X_d = arm.pose(arm.q_star)
    simulator.Initialize()
    np.testing.assert_array_equal(clik.get_q(context), arm.q0)
    held = []
    for k in range(6):
        simulator.AdvanceTo((k + 0.3) * T)
        first = {p: clik.GetOutputPort(p).Eval(context).copy()
                 for p in ("q", "qdot", "task_error", "damping", "sigma_min", "p_WE")}
        simulator.AdvanceTo((k + 0.8) * T)
        for p, value in first.items():  # held between samples
            np.testing.assert_array_equal(clik.GetOutputPort(p).Eval(context), value)
        held.append(first)
    np.testing.assert_array_equal(held[0]["q"], arm.q0)  # no extra step at t = 0
    for a, b in zip(held, held[1:]):
        np.testing.assert_array_equal(b["q"], a["q"] + T * a["qdot"])
    for h in held:  # the outputs of sample k belong to q_k
        np.testing.assert_allclose(h["task_error"], arm.error(h["q"], X_d), atol=1e-14)
        J = arm.jacobian(h["q"])
        np.testing.assert_allclose(J @ h["qdot"], 10.0 * h["task_error"], atol=1e-12)
    # discrete CLIK with the pseudoinverse: e_{k+1} ≈ (1 − T k) e_k
    ratio = np.linalg.norm(held[-1]["task_error"]) / np.linalg.norm(held[-2]["task_error"])
    assert ratio == pytest.approx(1 - T * 10.0, abs=0.01)


def test_sampled_clik_converges(puma):
    simulator, clik, _ = build_clik(puma, make_strategy("pseudoinverse"), K=50.0, period=1e-3)
    simulator.AdvanceTo(0.5)
    e = clik.GetOutputPort("task_error").Eval(own_context(clik, simulator))
    assert np.linalg.norm(e) < 1e-8


# ------------------------------------------------------------------ tracking a line


@pytest.mark.parametrize("arm_name, q_end", [
    ("puma560", np.deg2rad([30, -75, 135, 40, 60, 30])),
    ("planar_2link", np.array([0.9, 0.6])),
])
def test_tracking_a_line_error_bound(arms, arm_name, q_end):
    """Pseudoinverse, ``K = k I``, angle-axis error, square J far from singularities:
    ``d/dt ½|e|² = −k|e|² + eᵀ(V_d − v_ff)``, so from ``e(0) = 0``

    * without feedforward ``|e(t)| <= max|V_d| / k`` (the lag of a first-order loop);
    * with the feedforward twist ``e`` stays 0 up to integration error: asserted
      ``<= 1e-4 · max|V_d| / k``.
    """
    arm = arms[arm_name]
    k = 10.0
    X_0, X_1 = arm.pose(arm.q0), arm.pose(q_end)
    bound = None
    results = {}
    for feedforward in (True, False):
        line = CartesianLine(X_0, X_1, duration=1.0, start_time=0.1)
        simulator, clik, logs = build_clik(arm, make_strategy("pseudoinverse"), K=k, line=line,
                                           feedforward=feedforward, log_period=0.005)
        simulator.AdvanceTo(1.3)
        context = own_context(clik, simulator)
        e = logs["task_error"].FindLog(simulator.get_context()).data()
        sigma = logs["sigma_min"].FindLog(simulator.get_context()).data()
        assert sigma.min() > 0.05  # far from singularities all along
        bound = line.max_speed() / k
        results[feedforward] = np.linalg.norm(e, axis=0).max()
        if feedforward:
            np.testing.assert_allclose(clik.GetOutputPort("p_WE").Eval(context),
                                       X_1.translation(), atol=1e-6)
    assert results[True] <= 1e-4 * bound
    assert 0.3 * bound <= results[False] <= bound


# ------------------------------------------------------------------ one evaluation


@pytest.mark.parametrize("period", [0.0, 0.01])
def test_one_law_evaluation_per_context_or_sample(puma, period):
    strategy = Counting(make_strategy("pseudoinverse"))
    simulator, clik, _ = build_clik(puma, strategy, period=period)
    ports = [clik.get_output_port(i) for i in range(clik.num_output_ports())]
    context = own_context(clik, simulator)
    if period == 0.0:
        for _ in range(3):
            for p in ports:
                p.Eval(context)
            clik.EvalTimeDerivatives(context)
        assert strategy.calls == 1
        simulator.get_mutable_context().SetTime(0.5)
        for p in ports:
            p.Eval(context)
        clik.EvalTimeDerivatives(context)
        assert strategy.calls == 2
        return
    simulator.Initialize()
    assert strategy.calls == 1  # the initialization event
    for k in range(10):
        simulator.AdvanceTo((k + 0.5) * period)
        for p in ports:
            p.Eval(context)
    # samples at t = 0 (taken at initialization, not repeated), T, 2T, ..., 9T
    assert strategy.calls == 10


def test_rrc_one_law_evaluation(puma):
    strategy = Counting(make_strategy("dls", damping=0.05))
    rrc = ResolvedRateController(puma.model.plant, puma.model.context, puma.frame, strategy,
                                 task=puma.task, K=5.0)
    context = rrc.CreateDefaultContext()
    rrc.GetInputPort("estimated_state").FixValue(context, np.concatenate([puma.q0, np.zeros(6)]))
    rrc.GetInputPort("desired_pose").FixValue(context, pose_vector(puma.pose(puma.q_star)))
    for _ in range(2):
        for i in range(rrc.num_output_ports()):
            rrc.get_output_port(i).Eval(context)
    assert strategy.calls == 1


# ------------------------------------------------------------------ ResolvedRateController


def _rrc_cases(puma, planar):
    K6 = np.diag([4.0, 5.0, 6.0, 7.0, 8.0, 9.0]) + 0.5  # a full SPD matrix
    return [
        (puma, StandInPseudoinverse(), K6, puma.q0),
        (puma, make_strategy("dls", damping=0.1), 3.0, puma.q0),
        (puma, make_strategy("transpose", K=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), 3.0, puma.q0),
        (puma, make_strategy("modified_pseudoinverse", joint=4, border=0.1), 3.0,
         np.r_[puma.q0[:4], 0.03, puma.q0[5]]),
        (planar, StandInDls(0.02), np.array([[3.0, 1.0], [1.0, 2.0]]), planar.q0),
        (planar, make_strategy("pseudoinverse"), 7.0, planar.q0),
    ]


def test_rrc_commanded_velocity_is_the_formula(puma, planar):
    """``q̇_c = strategy(J, v_d + K e)`` (``strategy(J, e)`` for the transpose)."""
    twist = np.array([0.1, -0.2, 0.3, 0.05, -0.04, 0.02])
    for arm, strategy, K, q in _rrc_cases(puma, planar):
        rrc = ResolvedRateController(arm.model.plant, arm.model.context, arm.frame, strategy,
                                     task=arm.task, K=K)
        X_d = arm.pose(arm.q_star)
        context = rrc.CreateDefaultContext()
        v = np.linspace(0.1, 0.5, arm.n)  # the measured velocity is not used
        rrc.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
        rrc.GetInputPort("desired_pose").FixValue(context, pose_vector(X_d))
        rrc.GetInputPort("desired_twist").FixValue(context, twist)
        e = arm.error(q, X_d)
        J = arm.jacobian(q)
        rows = list(task_rows(arm.task))
        Kmat = K * np.eye(arm.m) if np.ndim(K) == 0 else np.asarray(K)
        xdot = e if strategy.uses_error_gain else twist[rows] + Kmat @ e
        expected = strategy.solve(J, xdot, q, jacobian_at=arm.jacobian)
        out = {name: rrc.GetOutputPort(name).Eval(context)
               for name in ("commanded_velocity", "task_error", "damping", "sigma_min", "p_WE")}
        np.testing.assert_allclose(out["commanded_velocity"], expected.qdot, rtol=1e-10,
                                   atol=1e-12)
        np.testing.assert_allclose(out["task_error"], e, atol=1e-14)
        assert out["damping"][0] == expected.damping
        sigma = np.linalg.svd(J, compute_uv=False)[-1]
        if np.isfinite(expected.sigma_min):
            assert out["sigma_min"][0] == pytest.approx(expected.sigma_min, rel=1e-12)
        else:  # computed by the block
            assert out["sigma_min"][0] == pytest.approx(sigma, rel=1e-10)
        np.testing.assert_allclose(out["p_WE"], arm.pose(q).translation(), atol=1e-15)


def test_rrc_without_twist_input_uses_zero_feedforward(planar):
    strategy = make_strategy("pseudoinverse")
    rrc = ResolvedRateController(planar.model.plant, planar.model.context, "tip", strategy,
                                 task="xy", K=4.0)
    context = rrc.CreateDefaultContext()
    rrc.GetInputPort("estimated_state").FixValue(context, np.r_[planar.q0, 0.0, 0.0])
    X_d = planar.pose(planar.q_star)
    rrc.GetInputPort("desired_pose").FixValue(context, pose_vector(X_d))
    e = planar.error(planar.q0, X_d)
    expected = strategy.solve(planar.jacobian(planar.q0), 4.0 * e, planar.q0).qdot
    np.testing.assert_allclose(rrc.GetOutputPort("commanded_velocity").Eval(context), expected,
                               rtol=1e-12)


def test_transpose_has_no_feedforward(puma):
    strategy = make_strategy("transpose", K=2.0)
    outputs = []
    for twist in (None, np.ones(6)):
        rrc = ResolvedRateController(puma.model.plant, puma.model.context, puma.frame,
                                     strategy, task="full")
        context = rrc.CreateDefaultContext()
        rrc.GetInputPort("estimated_state").FixValue(context, np.r_[puma.q0, np.zeros(6)])
        rrc.GetInputPort("desired_pose").FixValue(context, pose_vector(puma.pose(puma.q_star)))
        if twist is not None:
            rrc.GetInputPort("desired_twist").FixValue(context, twist)
        outputs.append(rrc.GetOutputPort("commanded_velocity").Eval(context).copy())
    np.testing.assert_array_equal(outputs[0], outputs[1])


def test_sampled_rrc_holds_its_command(planar):
    builder = DiagramBuilder()
    rrc = builder.AddSystem(ResolvedRateController(
        planar.model.plant, planar.model.context, "tip", make_strategy("pseudoinverse"),
        task="xy", K=4.0, period=0.1))
    assert not rrc.HasDirectFeedthrough(0, 0)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    own = rrc.GetMyMutableContextFromRoot(context)
    rrc.GetInputPort("estimated_state").FixValue(own, np.r_[planar.q0, 0.0, 0.0])
    rrc.GetInputPort("desired_pose").FixValue(own, pose_vector(planar.pose(planar.q_star)))
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.01)  # samples at initialization and t = 0
    held = rrc.GetOutputPort("commanded_velocity").Eval(own).copy()
    assert np.linalg.norm(held) > 0.1
    rrc.GetInputPort("estimated_state").FixValue(own, np.r_[planar.q_star, 0.0, 0.0])
    simulator.AdvanceTo(0.09)
    np.testing.assert_array_equal(rrc.GetOutputPort("commanded_velocity").Eval(own), held)
    simulator.AdvanceTo(0.11)  # sample at t = 0.1 sees the new state: at the target
    np.testing.assert_allclose(rrc.GetOutputPort("commanded_velocity").Eval(own), 0.0,
                               atol=1e-12)


def test_rrc_with_an_integrator_is_the_continuous_clik(planar):
    """A kinematic plant (``q̇ = q̇_c``) under resolved-rate control follows CLIK's ``q``."""
    strategy = make_strategy("dls", damping=0.05)
    builder = DiagramBuilder()
    rrc = builder.AddSystem(ResolvedRateController(
        planar.model.plant, planar.model.context, "tip", strategy, task="xy", K=20.0))
    integrator = builder.AddSystem(Integrator(planar.q0))
    mux = builder.AddSystem(Multiplexer([2, 2]))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    target = builder.AddSystem(ConstantVectorSource(pose_vector(planar.pose(planar.q_star))))
    builder.Connect(integrator.get_output_port(), mux.get_input_port(0))
    builder.Connect(zero.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), rrc.GetInputPort("estimated_state"))
    builder.Connect(target.get_output_port(), rrc.GetInputPort("desired_pose"))
    builder.Connect(rrc.GetOutputPort("commanded_velocity"), integrator.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(1e-7)
    reference, clik, _ = build_clik(planar, strategy, K=20.0)
    for t in (0.05, 0.2, 1.0):
        simulator.AdvanceTo(t)
        reference.AdvanceTo(t)
        q = integrator.get_output_port().Eval(integrator.GetMyContextFromRoot(
            simulator.get_context()))
        np.testing.assert_allclose(q, clik.get_q(own_context(clik, reference)), atol=1e-6)
    np.testing.assert_allclose(q, planar.q_star, atol=1e-6)


def test_rrc_drives_a_velocity_servo_on_the_dynamic_arm(puma):
    """PUMA 560 dynamics, ``τ = K_v (q̇_c − v) − τ_g`` (PdGravityController given the
    measured q as its desired position), sampled resolved-rate command: reaches the
    target."""
    builder = DiagramBuilder()
    plant, _, _ = add_robot_plant(builder, RobotSource(name="puma560"))
    rrc = builder.AddSystem(ResolvedRateController(
        puma.model.plant, puma.model.context, puma.frame, make_strategy("pseudoinverse"),
        task=puma.task, K=5.0, period=0.002))
    # K_D = 30 M(q0): a velocity loop of about 30 rad/s on every joint (a scalar K_D
    # would make the light wrist joints stiff: M55 is 6e-4 kg m²).
    model_context = puma.model.plant.CreateDefaultContext()
    puma.model.plant.SetPositions(model_context, puma.q0)
    M = puma.model.plant.CalcMassMatrix(model_context)
    servo = builder.AddSystem(PdGravityController(
        puma.model.plant, puma.model.context, K_P=1.0, K_D=30.0 * (M + M.T) / 2))
    split = builder.AddSystem(Demultiplexer([6, 6]))
    desired = builder.AddSystem(Multiplexer([6, 6]))
    target = builder.AddSystem(ConstantVectorSource(pose_vector(puma.pose(puma.q_star))))
    state = plant.get_state_output_port()
    builder.Connect(state, rrc.GetInputPort("estimated_state"))
    builder.Connect(state, servo.GetInputPort("estimated_state"))
    builder.Connect(state, split.get_input_port())
    builder.Connect(split.get_output_port(0), desired.get_input_port(0))  # K_P (q − q) = 0
    builder.Connect(rrc.GetOutputPort("commanded_velocity"), desired.get_input_port(1))
    builder.Connect(desired.get_output_port(), servo.GetInputPort("desired_state"))
    builder.Connect(target.get_output_port(), rrc.GetInputPort("desired_pose"))
    builder.Connect(servo.GetOutputPort("generalized_force"), plant.get_actuation_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), puma.q0)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(2.0)
    e = rrc.GetOutputPort("task_error").Eval(rrc.GetMyContextFromRoot(context))
    assert np.linalg.norm(e) < 1e-5


# ------------------------------------------------------------------ ports and context


def test_ports_and_feedthrough(puma):
    for period in (0.0, 0.01):
        clik = ClosedLoopInverseKinematics(puma.model.plant, puma.model.context, puma.frame,
                                           make_strategy("pseudoinverse"), period=period,
                                           q0=puma.q0)
        inputs = {clik.get_input_port(i).get_name(): clik.get_input_port(i).size()
                  for i in range(clik.num_input_ports())}
        outputs = {clik.get_output_port(i).get_name(): clik.get_output_port(i).size()
                   for i in range(clik.num_output_ports())}
        assert inputs == {"desired_pose": 12, "desired_twist": 6}
        assert outputs == {"q": 6, "qdot": 6, "task_error": 6, "damping": 1, "sigma_min": 1,
                           "p_WE": 3}
        q_port = clik.GetOutputPort("q").get_index()
        assert not any(clik.HasDirectFeedthrough(i, q_port) for i in range(2))
        if period > 0:
            assert not clik.HasAnyDirectFeedthrough()
        else:
            assert clik.HasDirectFeedthrough(0, clik.GetOutputPort("qdot").get_index())
    rrc = ResolvedRateController(puma.model.plant, puma.model.context, puma.frame,
                                 make_strategy("pseudoinverse"), task="position")
    sizes = {rrc.get_output_port(i).get_name(): rrc.get_output_port(i).size()
             for i in range(rrc.num_output_ports())}
    assert sizes == {"commanded_velocity": 6, "task_error": 3, "damping": 1, "sigma_min": 1,
                     "p_WE": 3}
    assert rrc.GetInputPort("estimated_state").size() == 12


@pytest.mark.parametrize("period", [0.0, 0.01])
def test_q0_settable_through_the_context(planar, period):
    simulator, clik, _ = build_clik(planar, make_strategy("pseudoinverse"), period=period)
    context = own_context(clik, simulator)
    np.testing.assert_array_equal(clik.get_q(context), planar.q0)
    q_start = np.array([0.5, 1.0])
    clik.set_q(clik.GetMyMutableContextFromRoot(simulator.get_mutable_context()), q_start)
    simulator.Initialize()
    np.testing.assert_array_equal(clik.GetOutputPort("q").Eval(context), q_start)
    np.testing.assert_allclose(clik.GetOutputPort("p_WE").Eval(context),
                               planar.pose(q_start).translation(), atol=1e-15)
    with pytest.raises(ParameterError) as info:
        clik.set_q(context, [1.0])
    assert info.value.parameter == "q"


def test_default_q0_is_the_model_context(planar):
    context = planar.model.plant.CreateDefaultContext()
    planar.model.plant.SetPositions(context, [0.2, 0.4])
    clik = ClosedLoopInverseKinematics(planar.model.plant, context, "tip",
                                       make_strategy("pseudoinverse"), task="xy")
    np.testing.assert_array_equal(clik.get_q(clik.CreateDefaultContext()), [0.2, 0.4])


def test_jacobian_at_leaves_the_current_configuration_alone(puma):
    """A strategy that evaluates J elsewhere before solving does not change the block's
    pose and error at the current q."""

    class Peeking(StandInPseudoinverse):
        def solve(self, J, xdot, q, jacobian_at=None):
            J_other = jacobian_at(q + 0.3)
            np.testing.assert_allclose(J_other, puma.jacobian(q + 0.3), atol=1e-14)
            return super().solve(J, xdot, q)

    X_d = puma.pose(puma.q_star)
    outputs = []
    for strategy in (StandInPseudoinverse(), Peeking()):
        clik = ClosedLoopInverseKinematics(puma.model.plant, puma.model.context, puma.frame,
                                           strategy, q0=puma.q0)
        context = clik.CreateDefaultContext()
        clik.GetInputPort("desired_pose").FixValue(context, pose_vector(X_d))
        outputs.append(np.concatenate([clik.GetOutputPort(p).Eval(context)
                                       for p in ("qdot", "task_error", "p_WE")]))
    np.testing.assert_array_equal(outputs[0], outputs[1])


# ------------------------------------------------------------------ bad parameters


def _bad_cases(puma):
    plant, context = puma.model.plant, puma.model.context
    other = make_controller_model(RobotSource(name="planar_2link"))
    return [
        (dict(end_effector="hand"), "end_effector"),
        (dict(end_effector=3), "end_effector"),
        (dict(K=-1.0), "K"),
        (dict(K=np.array([[1.0, 2.0], [0.0, 1.0]])), "K"),
        (dict(K=np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])), "K"),
        (dict(K=np.triu(np.ones((6, 6)))), "K"),  # not symmetric
        (dict(period=-0.001), "period"),
        (dict(period="fast"), "period"),
        (dict(strategy=object()), "strategy"),
        (dict(strategy="pseudoinverse"), "strategy"),
        (dict(strategy=make_strategy("transpose", K=[1.0, 2.0, 3.0])), "strategy"),
        (dict(task="diagonal"), "task"),
        (dict(task=[0, 7]), "task"),
        (dict(orientation_error="euler"), "orientation_error"),
        (dict(model_context=other.context), "model_context"),
        (dict(model_plant=other.plant), "model_context"),
        (dict(model_plant="puma"), "model_plant"),
    ], plant, context


@pytest.mark.parametrize("block", ["clik", "rrc"])
def test_bad_parameters_raise(puma, block):
    cases, plant, context = _bad_cases(puma)
    if block == "clik":
        cases = cases + [(dict(q0=np.zeros(5)), "q0"), (dict(q0=[np.nan] * 6), "q0")]
    for change, parameter in cases:
        args = dict(model_plant=plant, model_context=context, end_effector="wrist_center",
                    strategy=make_strategy("pseudoinverse"), task="full", K=10.0, period=0.0)
        if block == "clik":
            args["q0"] = puma.q0
        args.update(change)
        cls = ClosedLoopInverseKinematics if block == "clik" else ResolvedRateController
        with pytest.raises(ParameterError) as info:
            cls(**args)
        assert info.value.parameter == parameter, (change, str(info.value))
