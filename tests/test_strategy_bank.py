"""systems.singularity_robust.blocks.ClosedLoopInverseKinematicsBank: every strategy in one block.

The independent computation is the per-strategy block
(:class:`systems.singularity_robust.blocks.ClosedLoopInverseKinematics`), one per strategy in the
same diagram around the same reference: the bank must log exactly (bit for bit, tolerance
0) what they log, sample for sample, on short runs of the shipped comparison. The runs
start inside the modified pseudoinverse's singular region (|q5| < 10°), so its second
scratch Context and the singular values the block computes for strategies that report
none are exercised, and one case takes a subset of the task rows with another
orientation error. The float pose error and the singular values the bank uses are checked
against the general functions they replace, and the one logger of the bank's state
(:class:`diagrams.builders.SplitLogSink`) against one Drake logger per signal.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from diagrams.builders import add_command_inputs, add_logger, add_split_logger
from diagrams.experiments import family
from diagrams.robots import make_controller_model
from diagrams.scenario import load_scenario
from diagrams.simulation import simulate
from systems.singularity_robust.blocks import (
    BANK_SIGNALS,
    ClosedLoopInverseKinematics,
    ClosedLoopInverseKinematicsBank,
)
from systems.singularity_robust.kernels import make_strategy
from systems.common.kinematics import desired_pose_error, float_pose_errors, pose_vector
from systems.common.linalg import singular_values
from systems.common.trajectories import CartesianLine
from systems.common.validation import ParameterError


def _per_strategy_blocks(scenario, built, q0):
    """The comparison as it was built strategy by strategy: one sampled CLIK block each."""
    c = scenario.controller
    model = make_controller_model(scenario.robot.source(), end_effector=built.end_effector)
    builder = DiagramBuilder()
    t = c.trajectory
    line = CartesianLine(built.X_0, built.X_1, t.duration, t.start_time, t.time_law)
    reference = add_command_inputs(builder, line, ("desired_pose", "desired_twist"), False)
    for label, entry in zip(built.labels, c.strategies):
        clik = builder.AddSystem(ClosedLoopInverseKinematics(
            model.plant, model.context, built.end_effector, entry, c, q0=q0))
        clik.set_name(f"clik_{label}")
        builder.Connect(reference["desired_pose"], clik.GetInputPort("desired_pose"))
        builder.Connect(reference["desired_twist"], clik.GetInputPort("desired_twist"))
        for port in ("q", "qdot", "task_error", "damping", "sigma_min"):
            add_logger(builder, clik.GetOutputPort(port), f"{label}.{port}", c.period)
    add_logger(builder, reference["desired_pose"], "desired_pose", c.period)
    return builder.Build()


def _moving(scenario, duration, q5_deg, **controller):
    """``scenario`` for ``duration`` s, its line starting at once and lasting 1 s (so the
    reference moves from the first sample), ``q5`` at ``q5_deg``, controller edits."""
    q = np.array(scenario.initial.q, float)
    q[4] = q5_deg
    c = scenario.controller
    timing = dc.replace(c.trajectory, start_time=0.0, duration=1.0)
    return dc.replace(scenario, duration=duration,
                      initial=dc.replace(scenario.initial, q=list(q)),
                      controller=dc.replace(c, trajectory=timing, **controller))


@pytest.mark.parametrize("name, duration, edit", [
    ("puma_ik_through_wrist", 0.2, {}),
    ("ur5_ik_through_wrist", 0.1, {"task": "position", "orientation_error": "quaternion"}),
])
def test_the_bank_logs_what_the_per_strategy_blocks_log(name, duration, edit):
    scenario = _moving(load_scenario(name), duration, 4.0, **edit)
    built = family(scenario).build(scenario)
    assert built.bank is not None and not built.integrators
    n = built.plant.num_positions()
    q0 = built.x0[:n]
    labels = built.labels
    # each strategy starts off the line by its own offset: a task error from the start
    Q0 = q0 + 0.002 * np.arange(1, len(labels) + 1)[:, None] * np.ones(n)
    assert np.all(np.abs(np.rad2deg(Q0[:, 4])) < 10.0)  # inside the modified region
    context = built.context()
    built.bank.set_q(built.bank.GetMyMutableContextFromRoot(context), Q0)
    bank = simulate(built.diagram, duration, context, settings=scenario.simulation)
    blocks_diagram = _per_strategy_blocks(scenario, built, q0)
    context = blocks_diagram.CreateDefaultContext()
    for label, q in zip(labels, Q0):
        block = blocks_diagram.GetSubsystemByName(f"clik_{label}")
        block.set_q(block.GetMyMutableContextFromRoot(context), q)
    blocks = simulate(blocks_diagram, duration, context, settings=scenario.simulation)
    assert bank.ok and blocks.ok
    assert sorted(bank.signals) == sorted(blocks.signals)
    samples = round(duration / scenario.controller.period) + 1
    for key, signal in blocks.signals.items():
        assert len(signal.t) == samples, key
        np.testing.assert_array_equal(bank[key].t, signal.t, err_msg=key)
        np.testing.assert_array_equal(bank[key].data, signal.data, err_msg=key)
    for label in labels:  # the runs move and err: the comparison is not of constants
        assert np.ptp(bank[f"{label}.q"].data, axis=0).max() > 1e-4, label
        assert np.abs(bank[f"{label}.task_error"].data).max() > 1e-4, label
    # the region was entered: the modified pseudoinverse reports no σ_min of its own
    # there, the block's singular values stand in for it
    modified = bank["modified_pseudoinverse.sigma_min"].data[:, 0]
    assert np.all(np.isfinite(modified)) and np.all(modified > 0)


def test_bank_ports_state_and_joints(puma_bank):
    bank, plant, q0 = puma_bank
    labels = bank.labels
    names = {bank.get_output_port(i).get_name() for i in range(bank.num_output_ports())}
    assert names == {f"{label}.{s}" for label in labels for s in BANK_SIGNALS} | {"state"}
    context = bank.CreateDefaultContext()
    bank.GetInputPort("desired_pose").FixValue(context, pose_vector(RigidTransform()))
    np.testing.assert_array_equal(bank.get_q(context), np.tile(q0, (len(labels), 1)))
    Q = q0 + 0.01 * np.arange(len(labels))[:, None]
    bank.set_q(context, Q)
    np.testing.assert_array_equal(bank.get_q(context), Q)
    for i, label in enumerate(labels):
        np.testing.assert_array_equal(bank.GetOutputPort(f"{label}.q").Eval(context), Q[i])
    # the columns of the whole state are the signals' own ports (a logger of it stands
    # for one per signal)
    state = bank.GetOutputPort("state").Eval(context)
    columns = bank.signal_columns()
    assert len(columns) == len(labels) * len(BANK_SIGNALS)
    for name, part in columns:
        np.testing.assert_array_equal(state[part], bank.GetOutputPort(name).Eval(context))
    with pytest.raises(ParameterError, match="q"):
        bank.set_q(context, np.zeros((len(labels) + 1, plant.num_positions())))


@pytest.fixture(scope="module")
def puma_bank():
    scenario = load_scenario("puma_ik_through_wrist")
    built = family(scenario).build(dc.replace(scenario, duration=0.01))
    return built.bank, built.plant, built.x0[:built.plant.num_positions()]


def test_bank_bad_arguments_raise():
    scenario = load_scenario("puma_ik_through_wrist")
    model = make_controller_model(scenario.robot.source())
    args = (model.plant, model.context, "wrist_center")
    dls = make_strategy("dls", damping=0.05)
    with pytest.raises(ParameterError, match="strategies"):
        ClosedLoopInverseKinematicsBank(*args, [])
    with pytest.raises(ParameterError, match=r"strategies\[1\]"):
        ClosedLoopInverseKinematicsBank(*args, [dls, object()])
    with pytest.raises(ParameterError, match="labels"):
        ClosedLoopInverseKinematicsBank(*args, [dls, dls], labels=["a", "a"])
    with pytest.raises(ParameterError, match="period"):
        ClosedLoopInverseKinematicsBank(*args, [dls], period=0.0)
    with pytest.raises(ParameterError, match="q0"):
        ClosedLoopInverseKinematicsBank(*args, [dls], q0=np.zeros((2, 6)))
    with pytest.raises(ParameterError, match=r"strategies\[0\]"):
        ClosedLoopInverseKinematicsBank(*args, [make_strategy("transpose", K=np.ones(3))])


def test_float_pose_errors_are_the_general_function_to_the_bit():
    rng = np.random.default_rng(7)
    for _ in range(200):
        X_d = RigidTransform(RotationMatrix(RollPitchYaw(rng.uniform(-3.2, 3.2, 3))),
                             rng.normal(size=3))
        # near the desired rotation (the series branch of the angle-axis error) and far
        poses = [RigidTransform(X_d.rotation().multiply(RotationMatrix(RollPitchYaw(
            rng.normal(0.0, 10.0 ** rng.uniform(-9, 0.5), 3)))), rng.normal(size=3))
            for _ in range(5)]
        pose_d = pose_vector(X_d)
        H = np.array([X.GetAsMatrix4() for X in poses])
        for kind in ("angle_axis", "quaternion", "rodrigues"):
            got = float_pose_errors(pose_d[3:12].reshape(3, 3, order="F"),
                                    pose_d[:3].tolist(), H, kind)
            for X, row in zip(poses, got):
                np.testing.assert_array_equal(
                    row, desired_pose_error(pose_d, X, [0, 1, 2, 3, 4, 5], kind))


def test_singular_values_are_numpys():
    rng = np.random.default_rng(8)
    for shape in ((6, 6), (3, 7), (6, 4)):
        for scale in (1.0, 1e-9):
            J = rng.normal(size=shape)
            J[-1] *= scale  # nearly rank deficient
            np.testing.assert_array_equal(singular_values(J),
                                          np.linalg.svd(J, compute_uv=False))


class _Ramp(LeafSystem):
    """Output ``[t, 2t, 1/(0.25 − t) or nan from t = 0.25 on, 3]``: the third entry becomes
    non-finite part way."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("y", 4, self._calc)

    def _calc(self, context, output):
        t = context.get_time()
        output.SetFromVector([t, 2 * t, 1 / (0.25 - t) if t < 0.25 else np.nan, 3.0])


def test_a_split_logger_gives_each_signal_as_its_own_logger_would():
    """One SplitLogSink of a 4-vector against one LogVectorOutput per signal of the same
    port (Drake's own loggers, the independent record): the same times and values under
    the same names, and each signal cut at its own first non-finite sample."""
    builder = DiagramBuilder()
    ramp = builder.AddSystem(_Ramp())
    columns = [("a", slice(0, 2)), ("b", slice(2, 3)), ("c", slice(3, 4))]
    add_split_logger(builder, ramp.get_output_port(), columns, "split", 0.05)
    single = DiagramBuilder()
    ramp_alone = single.AddSystem(_Ramp())
    pick = single.AddSystem(Demultiplexer([2, 1, 1]))
    single.Connect(ramp_alone.get_output_port(), pick.get_input_port())
    for k, (name, _) in enumerate(columns):
        add_logger(single, pick.get_output_port(k), name, 0.05, export=False)
    split = simulate(builder.Build(), 0.4)
    alone = simulate(single.Build(), 0.4)
    assert sorted(split.signals) == ["a", "b", "c"] == sorted(alone.signals)
    for name in "abc":
        np.testing.assert_array_equal(split[name].t, alone[name].t)
        np.testing.assert_array_equal(split[name].data, alone[name].data)
    assert len(split["a"].t) == 9 and len(split["b"].t) == 5  # b is cut at t = 0.25
    assert split.status == alone.status and split.status.startswith("diverged: non-finite b")
