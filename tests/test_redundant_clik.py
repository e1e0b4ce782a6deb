"""systems.redundant_clik.blocks: CLIK of a redundant arm with constraint rows (Sciavicco &
Siciliano 1987).

On the planar four-link arm (0.3 m links, frame ``tip``, task ``"xy"``: n = 4, m = 2) from
the paper's initial posture (URDF angles (−90, 30, 90, 30) deg, tip at (0.5598, −0.15) m)
along the paper's line to (0.8, −0.2) m: 0.24535 m in 3 s, trapezoidal at 0.12 m/s.
Constraints are the real :mod:`systems.redundant_clik.constraints` ones (``JointLimit``, and
``ObstacleAvoidance`` against a small sphere with capsule links) plus a counting wrapper.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.geometry import Capsule, ProximityProperties, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.robots import RobotSource, add_robot, make_controller_model
from diagrams.simulation import simulate
from systems.redundant_clik.constraints import (
    JointLimit,
    ObstacleAvoidance,
    ProximityModel,
    add_obstacle,
)
from systems.common.kinematics import jacobian
from systems.redundant_clik.blocks import LAWS, STATUS, RedundantClik
from systems.common.kinematics import pose_vector
from systems.common.trajectories import CartesianLine, trapezoid_accel_fraction
from systems.common.validation import ParameterError

T = 1e-3
Q0 = np.deg2rad([-90.0, 30.0, 90.0, 30.0])
P0 = np.array([0.5598, -0.15])
TARGET = np.array([0.8, -0.2])
DURATION, V_MAX = 3.0, 0.12
OUTPUTS = ("q", "qdot", "task_error", "constraint_error", "constraint_quantity", "active",
           "p_WE", "status")


@pytest.fixture(scope="module")
def model():
    return make_controller_model(RobotSource(name="planar_4link"))


def tip_pose(model, q) -> RigidTransform:
    context = model.plant.CreateDefaultContext()
    model.plant.SetPositions(context, q)
    return model.plant.GetFrameByName("tip").CalcPoseInWorld(context)


def task_jacobian(model, q) -> np.ndarray:
    context = model.plant.CreateDefaultContext()
    model.plant.SetPositions(context, q)
    return jacobian(model.plant, context, model.plant.GetFrameByName("tip"), "xy")


def paper_line(model, target=TARGET, duration=DURATION):
    X_0 = tip_pose(model, Q0)
    X_1 = RigidTransform(X_0.rotation(), [target[0], target[1], X_0.translation()[2]])
    length = float(np.linalg.norm(X_1.translation() - X_0.translation()))
    f = trapezoid_accel_fraction(length, duration, V_MAX) if target is TARGET else None
    return CartesianLine(X_0, X_1, duration, time_law="trapezoidal", accel_fraction=f)


def build(model, constraints, *, line=None, pose=None, log=True, **kwargs):
    """RedundantClik fed by ``line`` (default: the paper's line, pose and twist) or a
    constant ``pose``; a logger (period T, named as the port) on every output."""
    builder = DiagramBuilder()
    kwargs.setdefault("q0", Q0)
    clik = builder.AddSystem(RedundantClik(model.plant, model.context, "tip", constraints,
                                           **kwargs))
    clik.set_name("clik")
    if pose is not None:
        source = builder.AddSystem(ConstantVectorSource(pose_vector(pose)))
        builder.Connect(source.get_output_port(), clik.GetInputPort("desired_pose"))
    else:
        line = builder.AddSystem(line if line is not None else paper_line(model))
        builder.Connect(line.GetOutputPort("desired_pose"), clik.GetInputPort("desired_pose"))
        builder.Connect(line.GetOutputPort("desired_twist"), clik.GetInputPort("desired_twist"))
    if log:
        for name in OUTPUTS:
            LogVectorOutput(clik.GetOutputPort(name), builder, T).set_name(name)
    return builder.Build(), clik


def samples(result, name):
    """The logged samples of ``name``: entry i ≥ 1 (t = iT) holds sample i − 1."""
    return result[name].data[1:]


def limit(joint, deg, side="lower", threshold_deg=3.0, **kwargs):
    return JointLimit(joint=joint, limit_deg=deg, side=side, threshold=threshold_deg,
                      num_positions=4, **kwargs)


class Counting:
    """A constraint (same interface) counting its ``evaluate`` calls."""

    def __init__(self, inner):
        self.inner = inner
        self.name, self.gain, self.threshold = inner.name, inner.gain, inner.threshold
        self.calls = 0

    def evaluate(self, q):
        self.calls += 1
        return self.inner.evaluate(q)

    def gradient(self, q):
        return self.inner.gradient(q)


def proximity_model(obstacles):
    """The four-link arm with 1-cm capsule links and 1-cm sphere obstacles at z = 0."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_robot(plant, RobotSource(name="planar_4link"))
    X_BG = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.15, 0.0, 0.0])
    for i in range(1, 5):
        plant.RegisterCollisionGeometry(plant.GetBodyByName(f"link{i}"), X_BG,
                                        Capsule(0.01, 0.3), f"link{i}", ProximityProperties())
    for name, (x, y) in obstacles.items():
        add_obstacle(plant, scene_graph, name, Sphere(0.01), [x, y, 0.0])
    plant.Finalize()
    return ProximityModel(builder.Build(), plant, scene_graph)


def obstacle(body="link3", at=(0.5, -0.5), threshold=0.1, margin=0.02, **kwargs):
    """A point obstacle: margin = link radius + sphere radius, so the quantity is the
    distance from the link's axis to the centre (margin 0: between the surfaces)."""
    return ObstacleAvoidance(proximity_model({"ball": at}), link=body, obstacle="ball",
                             threshold=threshold, margin=margin, **kwargs)


def switching_rule_holds(errors, active):
    """Each sample's flags from its errors: on if e > 0, off if e < 0, kept if e == 0."""
    previous = np.zeros(active.shape[1])
    for e, a in zip(errors, active):
        expected = np.where(e > 0, 1.0, np.where(e < 0, 0.0, previous))
        if not np.array_equal(a, expected):
            return False
        previous = a
    return True


# ------------------------------------------------------------------ geometry of the case


def test_the_paper_case(model):
    np.testing.assert_allclose(tip_pose(model, Q0).translation()[:2], P0, atol=1e-4)
    line = paper_line(model)
    assert line.max_speed() == pytest.approx(V_MAX, rel=1e-9)
    assert line.accel_fraction * DURATION == pytest.approx(0.9554, abs=1e-3)


# ------------------------------------------------------------------ law (23), no constraint


def test_transpose_tracks_the_line_with_bounded_error(model):
    """``q̇ = α Jᵀ e``, α T = 1, no constraint.  Frozen-Jacobian bound of the discrete loop
    ``e⁺ = (I − αT JJᵀ) e + Δx_d``: ``|e| ≤ T v_max / (1 − ρ)``, ``ρ = max_k max_i |1 −
    αT λ_i(J Jᵀ)|`` along the run (≈ 7.1e-4 m here; observed ≈ 6.1e-4 m)."""
    diagram, _ = build(model, [], law="transpose", alpha=1000.0)
    result = simulate(diagram, DURATION + 0.5)
    assert result.ok, result.status
    e = np.linalg.norm(samples(result, "task_error"), axis=1)
    q = samples(result, "q")
    jacobians = [task_jacobian(model, qk) for qk in q[::25]]
    rho = max(np.abs(1.0 - 1000.0 * T * np.linalg.eigvalsh(J @ J.T)).max() for J in jacobians)
    assert rho < 1.0
    bound = T * V_MAX / (1.0 - rho)
    assert 5e-4 < bound < 1e-3
    assert e.max() <= bound
    assert e.max() > 0.3 * bound  # the bound is not vacuous
    assert e[-1] < 1e-9  # converged 0.5 s after the end of the line
    np.testing.assert_allclose(samples(result, "p_WE")[-1][:2], TARGET, atol=1e-9)
    assert not samples(result, "status").any()


# ------------------------------------------------------------------ sampling


def test_one_law_evaluation_per_sample_and_exact_state_update(model):
    counting = Counting(limit(2, 80.0))
    diagram, clik = build(model, [counting], log=False, law="transpose")
    assert counting.calls == 1  # construction: the row size is checked once
    simulator = Simulator(diagram)
    context = clik.GetMyContextFromRoot(simulator.get_context())
    simulator.Initialize()
    assert counting.calls == 2  # the initialization sample
    held = []
    for k in range(10):
        simulator.AdvanceTo((k + 0.3) * T)
        first = {p: clik.GetOutputPort(p).Eval(context).copy() for p in OUTPUTS}
        simulator.AdvanceTo((k + 0.8) * T)
        for p, value in first.items():  # held between samples
            np.testing.assert_array_equal(clik.GetOutputPort(p).Eval(context), value)
        held.append(first)
    # samples at 0 (the initialization; the periodic event at t = 0 does not step), T, …
    assert counting.calls == 2 + 9
    np.testing.assert_array_equal(held[0]["q"], Q0)
    for a, b in zip(held, held[1:]):
        np.testing.assert_array_equal(b["q"], a["q"] + T * a["qdot"])
    for h in held:  # sample k's outputs belong to q_k
        J = task_jacobian(model, h["q"])
        np.testing.assert_allclose(h["qdot"], 1000.0 * J.T @ h["task_error"], atol=1e-12)
    for i in range(clik.num_input_ports()):
        for j in range(clik.num_output_ports()):
            assert not clik.HasDirectFeedthrough(i, j)


def test_ports(model):
    _, clik = build(model, [limit(2, 80.0), limit(3, 20.0)], log=False)
    sizes = {clik.get_output_port(i).get_name(): clik.get_output_port(i).size()
             for i in range(clik.num_output_ports())}
    assert sizes == {"q": 4, "qdot": 4, "task_error": 2, "constraint_error": 2,
                     "constraint_quantity": 2, "active": 2, "p_WE": 3, "status": 1}
    assert {clik.get_input_port(i).get_name(): clik.get_input_port(i).size()
            for i in range(clik.num_input_ports())} == {"desired_pose": 12, "desired_twist": 6}
    assert clik.period == T and clik.max_active == 2 and clik.gain == 1.0 / T
    assert set(LAWS) == {"transpose", "pseudoinverse", "null_space"}


# ------------------------------------------------------------------ joint limit, law (23)


def test_transpose_joint_limit_keeps_the_joint_inside_and_switches_on_the_error_sign(model):
    """Unconstrained, θ3 goes from 90° down to ≈ 69.6°; a lower limit at 80° (threshold
    3°) keeps it above 80° (the row is soft: it may dip below the 83° threshold by the
    balance of task and constraint errors, ≤ 1e-3 rad here)."""
    joint_limit = limit(2, 80.0)
    diagram, _ = build(model, [joint_limit], law="transpose")
    result = simulate(diagram, DURATION + 0.5)
    assert result.ok, result.status
    margin = samples(result, "constraint_quantity")[:, 0]
    q = samples(result, "q")
    np.testing.assert_allclose(margin, q[:, 2] - np.deg2rad(80.0), atol=1e-15)
    assert margin.min() > 0.0                                # never past the limit
    assert margin.min() > joint_limit.threshold - 1e-3       # threshold − tolerance
    errors, active = samples(result, "constraint_error"), samples(result, "active")
    np.testing.assert_allclose(errors[:, 0], joint_limit.threshold - margin, atol=1e-15)
    assert switching_rule_holds(errors, active)
    switches = np.diff(active[:, 0])
    assert (switches > 0).sum() >= 1 and (switches < 0).sum() >= 1  # on and off
    assert active[0, 0] == 0.0
    e = np.linalg.norm(samples(result, "task_error"), axis=1)
    assert e.max() < 2e-3 and e[-1] < 1e-9  # the task is still met
    free, _ = build(model, [], law="transpose")
    q_free = samples(simulate(free, DURATION + 0.5), "q")
    assert np.rad2deg(q_free[:, 2].min()) < 70.0  # without it the limit is crossed


# ------------------------------------------------------------------ law (10), extended


@pytest.mark.parametrize("kind", ["joint_limit", "obstacle"])
def test_pseudoinverse_meets_an_active_constraint_exactly(model, kind):
    """``q̇ = J_e†(ẏ_d + M W e_e)`` with ``T M k = 1``: one sample after the law acted on a
    row its error is 0 — exactly for a joint limit (linear in q), within 1e-6 for the
    obstacle distance (second-order remainder) — and the task is tracked to 1e-7."""
    constraint = limit(2, 80.0) if kind == "joint_limit" else obstacle()
    diagram, _ = build(model, [constraint], law="pseudoinverse")
    result = simulate(diagram, DURATION + 0.5)
    assert result.ok, result.status
    errors, active = samples(result, "constraint_error"), samples(result, "active")
    acted = active[:-1, 0] > 0.5  # the law held the row at the previous sample
    assert acted.sum() > 100
    assert np.abs(errors[1:, 0][acted]).max() <= (1e-12 if kind == "joint_limit" else 1e-6)
    assert switching_rule_holds(errors, active)
    quantity = samples(result, "constraint_quantity")[:, 0]
    assert quantity.min() > constraint.threshold - 2e-4
    assert np.linalg.norm(samples(result, "task_error"), axis=1).max() < 1e-7
    # while active the rows hold exactly: J q̇ = v_d + M e and j_c q̇ = M k_c e_c
    q, qdot = samples(result, "q"), samples(result, "qdot")
    e = samples(result, "task_error")
    line = paper_line(model)
    for k in np.flatnonzero(active[:, 0] > 0.5)[::40]:
        row = constraint.evaluate(q[k]).row
        assert row @ qdot[k] == pytest.approx(errors[k, 0] / T, abs=1e-9)
        np.testing.assert_allclose(task_jacobian(model, q[k]) @ qdot[k],
                                   line.evaluate(k * T)[15:17] + e[k] / T, atol=1e-9)


def test_pseudoinverse_half_gain_decays_geometrically(model):
    """``T M k = ½``: an active joint-limit error halves every sample, exactly."""
    diagram, _ = build(model, [limit(2, 80.0, gain=0.5)], law="pseudoinverse")
    result = simulate(diagram, DURATION)
    errors, active = samples(result, "constraint_error")[:, 0], samples(result, "active")[:, 0]
    start = int(np.argmax(active))
    assert active[start:].all()  # never released: e_c stays > 0
    assert errors[start] > 1e-6
    np.testing.assert_allclose(errors[start:start + 30], errors[start] * 0.5 ** np.arange(30),
                               rtol=0, atol=1e-14)  # (q is ≈ 1.4 rad: eps·q ≈ 3e-16)


# ------------------------------------------------------------------ null space


def test_null_space_law_task_error_is_that_of_the_free_arm(model):
    """``q̇ = J†(v_d + K e) + (I − J†J) z``: ``J q̇ = v_d + K e`` as without constraints (to
    1e-10), so the task errors of the two runs differ only by the second-order remainder
    of one sample (``e_{k+1} = Δx_d − T v_d + O(T²|q̇|²)``, ≤ 7e-8 m in either run; the
    difference ≤ 2e-8 m), while the limit's gradient moves the self-motion by > 5°."""
    joint_limit = limit(2, 80.0)
    runs = {}
    for name, constraints in (("free", []), ("limited", [joint_limit])):
        diagram, _ = build(model, constraints, law="null_space")
        runs[name] = simulate(diagram, DURATION + 0.5)
        assert runs[name].ok
    e_free = samples(runs["free"], "task_error")
    e_lim = samples(runs["limited"], "task_error")
    assert np.abs(e_lim - e_free).max() < 2e-8
    assert np.linalg.norm(e_lim, axis=1).max() < 1e-7
    q_free, q_lim = samples(runs["free"], "q"), samples(runs["limited"], "q")
    assert np.abs(q_lim - q_free).max() > np.deg2rad(5.0)  # a different self-motion
    assert q_lim[:, 2].min() > np.deg2rad(80.0)            # kept above the limit
    assert q_free[:, 2].min() < np.deg2rad(70.0)
    active = samples(runs["limited"], "active")[:, 0]
    qdot = samples(runs["limited"], "qdot")
    lines = paper_line(model)
    for k in np.flatnonzero(active > 0.5)[::20]:
        J = task_jacobian(model, q_lim[k])
        v_d = lines.evaluate(k * T)[15:17]
        np.testing.assert_allclose(J @ qdot[k], v_d + e_lim[k] / T, atol=1e-10)
    assert switching_rule_holds(samples(runs["limited"], "constraint_error"),
                                samples(runs["limited"], "active"))


# ------------------------------------------------------------------ deadlock


DEADLOCK_TARGET = np.array([1.0, -0.2])  # 1.02 m from the base: reachable (1.2 m) …
DEADLOCK_LIMITS = ((1, 25.0), (2, 85.0))  # … but not with θ2 ≥ 25°, θ3 ≥ 85° (≤ 0.922 m)


def _deadlock_case(model, **kwargs):
    constraints = [limit(j, deg) for j, deg in DEADLOCK_LIMITS]
    line = paper_line(model, target=DEADLOCK_TARGET)
    return build(model, constraints, line=line, law="transpose", alpha=500.0, **kwargs)


def test_deadlock_ends_the_run(model):
    """Remark 4: the two limits active, J_e singular, ``q̇ → 0`` with ``‖e_e‖ ≈ 0.12``.
    (α = 500: at α T = 1 this pose has α T λ_max(J_e W J_eᵀ) ≈ 2.2 > 2 and the discrete
    transpose law oscillates with period 2 instead of stalling.)"""
    diagram, _ = _deadlock_case(model)
    result = simulate(diagram, 8.0)
    assert result.status.startswith("failed: deadlock: ‖q̇‖ = "), result.status
    assert "rad/s with ‖e_e‖ = " in result.status and "\n" not in result.status
    assert DURATION < result.end_time_s < 8.0
    # the logs are kept up to the failing sample, which the logger did not see
    assert result["q"].t[-1] == pytest.approx(result.end_time_s, abs=1.5 * T)
    status = samples(result, "status")[:, 0]
    stalled = np.flatnonzero(status == STATUS["deadlock"])
    assert len(stalled) >= 45 and stalled[-1] == len(status) - 1  # the stall in progress
    assert np.all(np.diff(stalled) == 1)
    assert samples(result, "active")[-1].tolist() == [1.0, 1.0]
    assert np.linalg.norm(samples(result, "qdot")[-1]) < 1e-6
    assert np.linalg.norm(samples(result, "task_error")[-1]) > 0.1
    q = samples(result, "q")[-1]
    J_e = np.vstack([task_jacobian(model, q), np.eye(4)[1:3]])
    s = np.linalg.svd(J_e, compute_uv=False)
    assert s[-1] < 1e-3 * s[0]  # the extended Jacobian is singular
    lam_max = np.linalg.eigvalsh(J_e @ J_e.T).max()
    assert 1000.0 * T * lam_max > 2.0 > 500.0 * T * lam_max


def test_deadlock_without_raising_holds_status(model):
    diagram, _ = _deadlock_case(model, raise_on_failure=False, deadlock_time=0.0)
    result = simulate(diagram, 4.5)
    assert result.ok, result.status
    status = samples(result, "status")[:, 0]
    assert status[-1] == STATUS["deadlock"] and status[0] == STATUS["ok"]


# ------------------------------------------------------------------ over-constrained


def test_over_constrained_ends_the_run(model):
    diagram, _ = _deadlock_case(model, max_active=1)
    result = simulate(diagram, 8.0)
    assert result.status.startswith("failed: over-constrained: "), result.status
    assert "max_active = 1" in result.status
    active = samples(result, "active")
    assert active.sum(axis=1).max() == 1.0


def test_over_constrained_without_raising_sets_status(model):
    """θ3's limit activates first (t ≈ 0.49 s), θ2's wants in from t ≈ 0.71 s: with one
    slot it stays out and every such sample has status 2."""
    names = [f"joint_limit:{j}:lower" for j, _ in DEADLOCK_LIMITS]
    diagram, clik = _deadlock_case(model, max_active=1, raise_on_failure=False,
                                   priority=names[::-1])
    assert clik.manager.priority == tuple(names[::-1])
    result = simulate(diagram, 4.0)
    assert result.ok, result.status
    status = samples(result, "status")[:, 0]
    errors, active = samples(result, "constraint_error"), samples(result, "active")
    both = (errors > 0).all(axis=1)
    assert both.sum() > 1000
    np.testing.assert_array_equal(status == STATUS["saturated"], both)
    assert active[:, 0].max() == 0.0 and active[-1, 1] == 1.0


# ------------------------------------------------------------------ violated at the start


def test_joint_beyond_its_limit_at_the_start(model):
    diagram, _ = build(model, [limit(2, 95.0)])  # θ3 = 90° < 95°
    result = simulate(diagram, 1.0)
    assert result.status.startswith("failed: joint beyond its limit: 'joint_limit:2:lower'"), \
        result.status
    assert result.end_time_s == 0.0


def test_a_failure_is_the_event_status_of_the_sample_not_an_exception(model):
    """The violated start is returned by the initialization sample as
    ``EventStatus.Failed``: ``Initialize`` stops with the simulator's report of a failed
    event (not the block's own exception raised through it), the block named in it."""
    diagram, _ = build(model, [limit(2, 95.0)], log=False)
    with pytest.raises(RuntimeError) as err:
        Simulator(diagram).Initialize()
    text = str(err.value)
    assert text.startswith("Simulator stopped at time 0 because System failed with "
                           "message: \"joint beyond its limit: 'joint_limit:2:lower' "
                           "margin = "), text
    assert text.endswith(' <= 0 at the start in block clik (RedundantClik)"'), text


def test_obstacle_inside_a_link_at_the_start(model):
    # on link 2's axis: the midpoint of (0, −0.3) and (0.15, −0.5598)
    inside = obstacle("link2", at=(0.075, -0.43), margin=0.0)
    assert inside.evaluate(Q0).quantity <= 0.0
    diagram, _ = build(model, [obstacle("link3"), inside])
    result = simulate(diagram, 1.0)
    assert result.status.startswith("failed: obstacle inside link link2: "), result.status


# ------------------------------------------------------------------ bad parameters


class NoEvaluate:
    name, gain, threshold = "x", 1.0, 0.1


@pytest.mark.parametrize("kwargs, parameter", [
    (dict(law="jacobian"), "law"),
    (dict(alpha=0.0), "alpha"),
    (dict(alpha=-5.0), "alpha"),
    (dict(period=0.0), "period"),
    (dict(period=-1e-3), "period"),
    (dict(K=0.0), "K"),
    (dict(max_active=3), "max_active"),
    (dict(max_active=-1), "max_active"),
    (dict(max_active=1.5), "max_active"),
    (dict(end_effector="hand"), "end_effector"),
    (dict(q0=[0.0, 0.0]), "q0"),
    (dict(q0=[0.0, 0.0, np.nan, 0.0]), "q0"),
    (dict(constraints=[NoEvaluate()]), "constraints"),
    (dict(constraints=5), "constraints"),
    (dict(constraints=[JointLimit(joint=5, limit_deg=0.0, threshold=5.0)]), "constraints"),
    (dict(priority=["nope"]), "priority"),
    (dict(task="bogus"), "task"),
    (dict(orientation_error="euler"), "orientation_error"),
    (dict(deadlock_speed=0.0), "deadlock_speed"),
    (dict(deadlock_time=-1.0), "deadlock_time"),
    (dict(null_space_gain=0.0), "null_space_gain"),
    (dict(raise_on_failure="yes"), "raise_on_failure"),
])
def test_bad_parameters_raise(model, kwargs, parameter):
    args = dict(model_plant=model.plant, model_context=model.context, end_effector="tip",
                constraints=[limit(2, 80.0)], q0=Q0)
    args.update(kwargs)
    with pytest.raises(ParameterError) as info:
        RedundantClik(**args)
    assert info.value.parameter == parameter


def test_two_contexts_simulate_interleaved_as_each_alone(model):
    """All state in the Context: the active flags in the discrete state, the proximity
    queries in a per-Context copy of the model's Context (systems.common.scratch). Two Contexts
    of one diagram with an obstacle and a joint-limit constraint, the second started from
    other joints, advanced alternately in 0.05 s steps, log what each logs alone; the
    first run switches its obstacle constraint, so the flags matter."""
    diagram, clik = build(model, [obstacle(at=(0.45, -0.45), threshold=0.12),
                                  limit(2, -80.0, "lower")])
    sinks = {name: diagram.GetSubsystemByName(name) for name in OUTPUTS}

    def start(offset):
        context = diagram.CreateDefaultContext()
        clik.set_q(clik.GetMyMutableContextFromRoot(context), Q0 + offset)
        return context

    def logs(context):
        return {name: s.GetLog(s.GetMyContextFromRoot(context)).data().copy()
                for name, s in sinks.items()}

    offsets, end = (np.zeros(4), np.array([0.02, -0.01, 0.0, 0.01])), 1.0
    alone = []
    for offset in offsets:
        sim = Simulator(diagram, start(offset))
        sim.AdvanceTo(end)
        alone.append(logs(sim.get_context()))
    assert np.any(alone[0]["active"][:, 0] > 0.5)
    assert not np.allclose(alone[0]["q"], alone[1]["q"])
    sims = [Simulator(diagram, start(offset)) for offset in offsets]
    for t in np.arange(0.05, end + 1e-9, 0.05):
        for sim in sims:
            sim.AdvanceTo(min(t, end))
    for sim, expected in zip(sims, alone):
        got = logs(sim.get_context())
        for name in OUTPUTS:
            assert np.array_equal(got[name], expected[name]), name
