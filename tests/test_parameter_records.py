"""A block's parameter record (docs/architecture.md, "Parameter records"): one frozen
dataclass, checked once on construction with the error naming the field, which is the
scenario's controller config (its YAML keys are the record's fields) and reaches the
block unchanged through the builder. The joint-PD, resolved-acceleration and redundant-CLIK
families follow the rule."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from diagrams.errors import ScenarioError
from diagrams.experiments import (family, joint_pd, redundant_clik, resolved_acceleration,
                                  singularity_robust)
from diagrams.robots import make_controller_model
from diagrams.scenario import load_scenario, parse_scenario
from diagrams.sweep import plan_sweep
from systems.common.validation import ParameterError
from systems.joint_pd.blocks import PdGravityController, PdGravityParams
from systems.resolved_acceleration.blocks import (
    ResolvedAccelerationController,
    ResolvedAccelerationParams,
)
from systems.resolved_acceleration.damping import ConstantDamping, GaussianShoulderDamping
from systems.redundant_clik.blocks import RedundantClik, RedundantClikParams
from systems.redundant_clik.constraints import ConstraintParams, JointLimit, ObstacleParams
from systems.singularity_robust.blocks import (
    ClikParams,
    ClosedLoopInverseKinematics,
    ClosedLoopInverseKinematicsBank,
    ResolvedRateController,
)
from systems.singularity_robust.kernels import StrategyParams, make_strategy



def test_the_record_checks_every_field_once_and_names_it():
    PdGravityParams(K_P=[1.0], K_D=[0.5], period=0.01)
    for fields, name in (({"K_P": [-1.0]}, "K_P"), ({"K_D": []}, "K_D"),
                         ({"K_P": [[1.0, 2.0], [0.0, 1.0]]}, "K_P"),  # not symmetric
                         ({"K_D": [float("nan")]}, "K_D"), ({"period": -0.1}, "period"),
                         ({"gravity_compensation": "yes"}, "gravity_compensation")):
        with pytest.raises(ParameterError) as info:
            PdGravityParams(**fields)
        assert info.value.parameter == name
    record = PdGravityParams()
    with pytest.raises(dc.FrozenInstanceError):
        record.period = 0.1


def test_gains_are_made_for_the_arm_the_block_controls():
    K_P, K_D = PdGravityParams(K_P=[5.0], K_D=[1.0, 2.0, 3.0]).gain_matrices(3)
    assert np.array_equal(K_P, 5.0 * np.eye(3)) and np.array_equal(K_D, np.diag([1, 2, 3.0]))
    with pytest.raises(ParameterError) as info:
        PdGravityParams(K_D=[1.0, 2.0]).gain_matrices(3)
    assert info.value.parameter == "K_D"


def test_the_scenario_config_is_the_record_and_reaches_the_block_unchanged():
    scenario = load_scenario("puma_pd_gravity")
    c = scenario.controller
    assert isinstance(c, joint_pd.JointPd) and isinstance(c, PdGravityParams)
    # the YAML keys are the record's fields: the config adds only the model perturbation
    record_fields = [f.name for f in dc.fields(PdGravityParams)]
    assert [f.name for f in dc.fields(joint_pd.JointPd)] == record_fields + ["model"]
    built = family(scenario).build(scenario)
    blocks = [s for s in built.diagram.GetSystems() if isinstance(s, PdGravityController)]
    assert len(blocks) == 1 and blocks[0].params is c  # the same object, not a copy
    K_P, K_D = c.gain_matrices(6)
    assert np.array_equal(np.diag(K_P), c.K_P) and np.array_equal(np.diag(K_D), c.K_D)


def test_a_bad_field_in_a_file_is_the_records_error_at_its_controller_field(tmp_path):
    text = load_scenario_text("puma_pd_gravity").replace("period: 0.003", "period: -1.0")
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, name="bad")
    assert info.value.field == "controller.period"
    assert "period" in str(info.value) and "-1" in str(info.value)


def test_a_block_takes_its_record_or_the_records_fields_never_both():
    scenario = load_scenario("puma_pd_gravity")
    built = family(scenario).build(scenario)
    model = built.model
    by_fields = PdGravityController(model.plant, model.context, K_P=[3.0], K_D=[1.0])
    assert by_fields.params == PdGravityParams(K_P=[3.0], K_D=[1.0])
    with pytest.raises(ParameterError) as info:
        PdGravityController(model.plant, model.context, PdGravityParams(), period=0.1)
    assert info.value.parameter == "period"
    # the AutoDiff copy keeps the record (the scalar conversion passes it on)
    assert by_fields.ToAutoDiffXd().params is by_fields.params


# ------------------------------------------------------------- resolved acceleration


def test_the_resolved_acceleration_record_checks_every_field_and_names_it():
    ResolvedAccelerationParams(method="rac", task="full", period=0.0, held_joints=[3, 4, 5])
    for fields, name in (({"method": "dls"}, "method"), ({"task": "sideways"}, "task"),
                         ({"task": [0, 0]}, "task"),
                         ({"orientation_error": "euler"}, "orientation_error"),
                         ({"orientation_scale": "half"}, "orientation_scale"),
                         ({"K_P": -64.0}, "K_P"),
                         ({"K_D": np.eye(6)}, "K_D"),  # 6×6 for the 3 rows of a position task
                         ({"period": -0.003}, "period"),
                         ({"method": "drrac", "period": 0.0}, "period"),
                         ({"damping": "quadratic"}, "damping"),
                         ({"rho_max": 0.0}, "rho_max"), ({"sigma_0": 1e-300}, "sigma_0"),
                         ({"rho": -0.1}, "rho"),  # checked whichever schedule is chosen
                         ({"held_joints": [3, 3]}, "held_joints"),
                         ({"held_joints": [-1]}, "held_joints"),
                         ({"held_joints": [True]}, "held_joints"),
                         ({"hold_K_D": 0.0}, "hold_K_D"),
                         # a hold needs scalar gains to inherit the task's
                         ({"K_P": [1.0, 2.0, 3.0], "held_joints": [3]}, "hold_K_P")):
        with pytest.raises(ParameterError) as info:
            ResolvedAccelerationParams(**fields)
        assert info.value.parameter == name, fields
    record = ResolvedAccelerationParams()
    with pytest.raises(dc.FrozenInstanceError):
        record.sigma_0 = 0.03


def test_what_needs_the_arm_is_checked_for_the_arms_size():
    record = ResolvedAccelerationParams(held_joints=[3, 5], hold_K_P=9.0)
    held, angles = record.hold(6, [0.25, -0.5])
    assert held == [3, 5] and angles.tolist() == [0.25, -0.5]
    assert record.hold_gains() == (9.0, 16.0)  # hold_K_D omitted: the task's K_D
    for n, angles, name in ((5, [0.0, 0.0], "held_joints"),  # joint 5 of a 5-joint arm
                            (6, None, "hold_positions"), (6, [0.0], "hold_positions"),
                            (6, [0.0, float("inf")], "hold_positions")):
        with pytest.raises(ParameterError) as info:
            record.hold(n, angles)
        assert info.value.parameter == name, (n, angles)
    with pytest.raises(ParameterError) as info:
        ResolvedAccelerationParams(held_joints=[0, 1]).hold(2, [0.0, 0.0])
    assert info.value.parameter == "held_joints"  # no joint left to the task
    with pytest.raises(ParameterError) as info:
        ResolvedAccelerationParams().hold(6, [0.0])
    assert info.value.parameter == "hold_positions"  # angles without held joints


def test_the_damping_schedule_is_made_from_the_records_fields():
    record = ResolvedAccelerationParams(rho_max=0.05, sigma_0=0.01, rho=0.3)
    assert record.damping_schedule() == GaussianShoulderDamping(rho_max=0.05, sigma_0=0.01)
    constant = dc.replace(record, damping="constant").damping_schedule()
    assert constant == ConstantDamping(0.3, threshold=0.01)


def test_the_resolved_acceleration_config_is_the_record_and_reaches_the_block():
    text = load_scenario_text("wu_lin_ex1_drrac").replace("sigma_0: 0.02", "sigma_0: 0.03")
    scenario = parse_scenario(text, name="wu_lin_ex1_drrac")
    c = scenario.controller
    assert isinstance(c, resolved_acceleration.ResolvedAcceleration)
    assert isinstance(c, ResolvedAccelerationParams)
    record_fields = [f.name for f in dc.fields(ResolvedAccelerationParams)]
    assert [f.name for f in dc.fields(resolved_acceleration.ResolvedAcceleration)] == (
        record_fields + ["model"])
    built = family(scenario).build(scenario)
    blocks = [s for s in built.diagram.GetSystems()
              if isinstance(s, ResolvedAccelerationController)]
    assert len(blocks) == 1 and blocks[0].params is c  # the same object, not a copy
    # sigma_0 from the file to its use: the schedule's plateau edge and the touch threshold
    assert c.sigma_0 == 0.03
    assert blocks[0].damping == GaussianShoulderDamping(rho_max=0.02, sigma_0=0.03)
    assert built.damping is blocks[0].damping and built.damping.threshold == 0.03
    assert blocks[0].held_joints == (3, 4, 5)


@pytest.mark.parametrize("edit, field", [
    (("task: position", "task: sideways"), "controller.task"),
    (("sigma_0: 0.02", "sigma_0: -0.02"), "controller.sigma_0"),
    (("period: 0.003", "period: 0"), "controller.period"),  # DRRAC has no continuous form
])
def test_a_bad_resolved_acceleration_field_is_named_at_its_controller_field(edit, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(load_scenario_text("wu_lin_ex1_drrac").replace(*edit), name="bad")
    assert info.value.field == field


def test_a_held_joint_beyond_the_arm_is_named_when_the_block_is_made():
    text = load_scenario_text("wu_lin_ex1_drrac").replace("held_joints: [3, 4, 5]",
                                                          "held_joints: [3, 4, 6]")
    scenario = parse_scenario(text, name="bad")  # no arm yet: the record cannot tell
    with pytest.raises(ScenarioError) as info:
        family(scenario).build(scenario)
    assert info.value.field == "controller.held_joints"


def test_the_resolved_acceleration_block_takes_its_record_or_its_fields_never_both():
    scenario = load_scenario("wu_lin_ex1_drrac")
    model = family(scenario).build(scenario).model
    by_fields = ResolvedAccelerationController(model.plant, model.context, "wrist_center",
                                               method="rac", task="full", period=0.0,
                                               orientation_error="angle_axis")
    assert by_fields.params == ResolvedAccelerationParams(
        method="rac", task="full", period=0.0, orientation_error="angle_axis")
    with pytest.raises(ParameterError) as info:
        ResolvedAccelerationController(model.plant, model.context, "wrist_center",
                                       ResolvedAccelerationParams(), period=0.01)
    assert info.value.parameter == "period"
    # the AutoDiff copy keeps the record (the scalar conversion passes it on)
    assert by_fields.ToAutoDiffXd().params is by_fields.params


def load_scenario_text(name: str) -> str:
    from diagrams.scenario import shipped_scenarios

    return shipped_scenarios()[name].read_text()


def test_a_schedule_of_ones_own_is_used_as_is():
    from systems.resolved_acceleration.damping import GaussianShoulderDamping
    from systems.resolved_acceleration.params import ResolvedAccelerationParams

    mine = GaussianShoulderDamping(rho_max=0.05, sigma_0=0.03, width=2.0)
    assert ResolvedAccelerationParams(damping=mine).damping_schedule() is mine
    with pytest.raises(ParameterError) as info:
        ResolvedAccelerationParams(damping=lambda sigma: 0.1)  # no threshold
    assert info.value.parameter == "damping"


# ------------------------------------------------------------ the redundant-CLIK family


def test_the_clik_records_check_their_fields_once_and_name_them():
    RedundantClikParams(law="null_space", K=5.0, max_active=1, priority=["a"])
    for fields, name in (({"law": "jacobian"}, "law"), ({"alpha": 0.0}, "alpha"),
                         ({"K": -1.0}, "K"), ({"task": "xyz"}, "task"),
                         ({"orientation_error": "euler"}, "orientation_error"),
                         ({"period": 0.0}, "period"), ({"priority": "a"}, "priority"),
                         ({"max_active": -1}, "max_active"), ({"max_active": True}, "max_active"),
                         ({"deadlock_speed": 0.0}, "deadlock_speed"),
                         ({"deadlock_time": -1.0}, "deadlock_time"),
                         ({"null_space_gain": float("nan")}, "null_space_gain"),
                         ({"raise_on_failure": "yes"}, "raise_on_failure")):
        with pytest.raises(ParameterError) as info:
            RedundantClikParams(**fields)
        assert info.value.parameter == name, fields
    # what needs the arm: max_active within the redundancy n − m
    assert RedundantClikParams().max_active_for(4, 2) == 2
    assert RedundantClikParams(max_active=1).max_active_for(4, 2) == 1
    with pytest.raises(ParameterError) as info:
        RedundantClikParams(max_active=3).max_active_for(4, 2)
    assert info.value.parameter == "max_active"
    assert RedundantClikParams(period=0.004).scalar_gain() == 1.0 / 0.004
    obstacle = {"link": "link4", "obstacle": "c"}
    limit = {"kind": "joint_limit", "joint": 2, "limit_deg": -80.0}
    ConstraintParams(**obstacle), ConstraintParams(**limit)
    for fields, name in (({"kind": "wall"}, "kind"), ({**obstacle, "threshold": 0.0}, "threshold"),
                         ({"obstacle": "c"}, "link"), ({"link": "link4"}, "obstacle"),
                         ({**obstacle, "form": "cubic"}, "form"),
                         ({**obstacle, "margin": -0.1}, "margin"),
                         ({**obstacle, "gain": 0.0}, "gain"),
                         ({**obstacle, "release_margin": -1e-3}, "release_margin"),
                         ({**limit, "joint": -1}, "joint"),
                         ({**limit, "limit_deg": float("inf")}, "limit_deg"),
                         ({**limit, "side": "middle"}, "side"),
                         ({**limit, "threshold": float("nan")}, "threshold")):
        with pytest.raises(ParameterError) as info:
            ConstraintParams(**fields)
        assert info.value.parameter == name, fields
    # the fields of the other kind are not read: a joint limit has no link
    assert ConstraintParams(**limit, form="cubic").label == "joint_limit:2:upper"
    for fields, name in (({"shape": "cone"}, "shape"), ({"name": ""}, "name"),
                         ({"radius": 0.0}, "radius"), ({"shape": "box", "size": [1, 2]}, "size"),
                         ({"shape": "capsule", "length": 0.0}, "length"),
                         ({"position": [0, 0]}, "position"),
                         ({"rpy": [0, float("nan"), 0]}, "rpy")):
        with pytest.raises(ParameterError) as info:
            ObstacleParams(**fields)
        assert info.value.parameter == name, fields
    for record in (RedundantClikParams(), ConstraintParams(**obstacle), ObstacleParams()):
        with pytest.raises(dc.FrozenInstanceError):
            record.name = "x"


def test_the_clik_config_is_the_blocks_record_and_each_entry_its_constraints():
    scenario = load_scenario("planar_4link_clik_both")
    c = scenario.controller
    assert isinstance(c, redundant_clik.ConstrainedClik) and isinstance(c, RedundantClikParams)
    # the config adds only what is not the block's: the lists, the line and the report
    record_fields = [f.name for f in dc.fields(RedundantClikParams)]
    assert [f.name for f in dc.fields(redundant_clik.ConstrainedClik)] == record_fields + [
        "constraints", "obstacles", "trajectory", "report_convention", "watch_joint"]
    assert [f.name for f in dc.fields(redundant_clik.ConstraintConfig)] == [
        f.name for f in dc.fields(ConstraintParams)] + ["convention", "enabled"]
    assert all(isinstance(o, ObstacleParams) for o in c.obstacles)
    assert isinstance(c.trajectory, redundant_clik.LineTiming)
    built = family(scenario).build(scenario)
    blocks = [s for s in built.diagram.GetSystems() if isinstance(s, RedundantClik)]
    assert len(blocks) == 1 and blocks[0].params is c   # the same object, not a copy
    obstacle, limit = built.constraints
    assert obstacle.params is c.constraints[0] and limit.params is c.constraints[1]
    # the block's and the constraints' values are the records', in the model's units:
    # q3 <= −80° in the paper's convention is a bound on the model's angle, mapped by the
    # catalogue's convention, its side swapped where the convention's sign is −1
    convention = built.robot.info.conventions["sciavicco_siciliano"]
    expected = convention.to_model(np.where(np.arange(4) == 2, np.deg2rad(-80.0), 0.0))[2]
    assert limit.limit == expected and limit.threshold == np.deg2rad(2.0)
    assert limit.side == ("upper" if convention.sign[2] > 0 else "lower")
    assert obstacle.threshold == 0.03 and obstacle.margin == 0.006
    assert blocks[0].period == c.period and blocks[0].alpha == c.alpha
    assert blocks[0].max_active == 2 and blocks[0].gain == 1.0 / c.period


def test_a_new_clik_field_travels_from_the_file_to_the_block():
    """``max_active`` and ``deadlock_time``: keys of the file because they are fields of
    the block's record, read by the block (the manager's bound) with no other code."""
    text = load_scenario_text("planar_4link_clik_both").replace(
        "  period: 0.001\n", "  period: 0.001\n  max_active: 1\n  deadlock_time: 0.2\n")
    scenario = parse_scenario(text, name="one_row")
    assert scenario.controller.max_active == 1
    block = family(scenario).build(scenario).controller
    assert block.max_active == 1 and block.manager.max_active == 1
    assert block.params.deadlock_time == 0.2


@pytest.mark.parametrize("old, new, field", [
    ("alpha: 1000", "alpha: 0", "controller.alpha"),
    ("period: 0.001", "period: -0.001", "controller.period"),
    ("side: upper", "side: above", "controller.constraints[1].side"),
    ("form: linear", "form: cubic", "controller.constraints[0].form"),
    ("radius: 0.001", "radius: -1", "controller.obstacles[0].radius"),
    ("duration: 3.0", "duration: 0.0", "controller.trajectory.duration"),
    ("time_law: trapezoidal", "time_law: cubic", "controller.trajectory.time_law"),
    ("  watch_joint: 2", "  watch_joint: -2", "controller.watch_joint"),
    ("  period: 0.001", "  period: 0.001\n  max_active: -1", "controller.max_active"),
    ("name: joint_limit_q3", "name: obstacle_link4", "controller.constraints[1].name"),
    ("obstacle: c,", "obstacle: d,", "controller.constraints[0].obstacle"),
])
def test_a_bad_clik_value_is_its_records_error_at_its_dotted_field(old, new, field):
    text = load_scenario_text("planar_4link_clik_both")
    assert old in text
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace(old, new, 1), name="bad")
    assert info.value.field == field, str(info.value)


def test_what_needs_the_robot_names_its_field_when_the_loop_is_built():
    text = load_scenario_text("planar_4link_clik_both")
    for old, new, field in (("joint: 2,", "joint: 7,", "controller.constraints[1].joint"),
                            ("convention: sciavicco_siciliano, gain",
                             "convention: nowhere, gain", "controller.constraints[1].convention"),
                            ("link: link4,", "link: link9,", "controller.constraints[0].link")):
        scenario = parse_scenario(text.replace(old, new), name="bad")
        with pytest.raises(ScenarioError) as info:
            family(scenario).build(scenario)
        assert info.value.field == field, str(info.value)


def test_nested_records_are_filled_from_defaults_and_edited_by_the_sweep():
    """A file without ``trajectory:`` gets the record's default (made through the
    loader's twin), and the sweep's editor reaches a field of a list's record."""
    text = load_scenario_text("planar_4link_clik_both")
    line = next(x for x in text.splitlines() if x.strip().startswith("trajectory:"))
    scenario = parse_scenario(text.replace(line + "\n", ""), name="default_line")
    assert scenario.controller.trajectory == redundant_clik.LineTiming()
    assert type(scenario.controller.trajectory) is redundant_clik.LineTiming
    plan = plan_sweep("planar_4link_clik_both", ["controller.constraints[1].threshold=4",
                                                  "controller.trajectory.duration=2.5"])
    edited = parse_scenario(plan.variants[0].text, name="edited")
    assert edited.controller.constraints[1].threshold == 4.0
    assert edited.controller.trajectory.duration == 2.5
    assert edited.controller.constraints[0] == load_scenario(
        "planar_4link_clik_both").controller.constraints[0]


def test_a_constraint_takes_its_record_or_the_records_fields_never_both():
    record = ConstraintParams(kind="joint_limit", joint=1, limit_deg=30.0, threshold=5.0)
    assert JointLimit(joint=1, limit_deg=30.0, threshold=5.0).params == record
    with pytest.raises(ParameterError) as info:
        JointLimit(record, gain=2.0)
    assert info.value.parameter == "gain"
    with pytest.raises(ParameterError) as info:
        JointLimit(ConstraintParams(link="link4", obstacle="c"))
    assert info.value.parameter == "kind"


# ------------------------------------------------ inverse differential kinematics


def test_the_ik_records_check_their_fields_once_and_name_them():
    for fields, name in (({"task": "xyz"}, "task"), ({"orientation_error": "euler"},
                                                      "orientation_error"),
                         ({"K": 0.0}, "K"), ({"K": float("nan")}, "K"),
                         ({"period": -1e-3}, "period")):
        with pytest.raises(ParameterError) as info:
            ClikParams(**fields)
        assert info.value.parameter == name, fields
    for fields, name in (({"kind": "magic"}, "kind"),
                         ({"kind": "pseudoinverse", "epsilon": 1.0}, "epsilon"),
                         ({"kind": "dls"}, "damping"), ({"kind": "dls", "damping": -0.1}, "damping"),
                         ({"kind": "transpose", "K": 0.0}, "K"),
                         ({"kind": "modified_pseudoinverse", "joint": 4, "border_deg": -1.0},
                          "border_deg"),
                         ({"kind": "modified_pseudoinverse", "joint": -1, "border_deg": 10.0},
                          "joint"),
                         ({"kind": "dls_region", "joint": 4, "epsilon": 0.1, "damping_max": 0.05,
                           "use_sine": "yes"}, "use_sine"),
                         ({"label": "a b"}, "label")):
        with pytest.raises(ParameterError) as info:
            StrategyParams(**fields)
        assert info.value.parameter == name, fields
    for fields, name in (({"duration": 0.0}, "duration"), ({"start_time": -1.0}, "start_time"),
                         ({"time_law": "cubic"}, "time_law")):
        with pytest.raises(ParameterError) as info:
            singularity_robust.TrajectoryTiming(**fields)
        assert info.value.parameter == name, fields
    two = [StrategyParams("dls", damping=0.1), StrategyParams("dls", damping=0.2)]
    for fields, name in (({"period": 0.0}, "period"), ({"strategies": []}, "strategies"),
                         ({"strategies": two}, "strategies[1].label"),
                         ({"show": "dls"}, "show"), ({"singular_joint": -2}, "singular_joint"),
                         ({"K": -1.0}, "K")):
        with pytest.raises(ParameterError) as info:
            singularity_robust.DifferentialIk(**fields)
        assert info.value.parameter == name, fields
    for record in (ClikParams(), StrategyParams(), singularity_robust.TrajectoryTiming(),
                   singularity_robust.DifferentialIk()):
        with pytest.raises(dc.FrozenInstanceError):
            record.period = 1.0


def test_the_strategy_is_made_from_its_entry_in_one_place():
    """``make_strategy`` reads the entry: its fields are the strategy's parameters, a
    ``_deg`` field in radians (10° = π/18 rad)."""
    entry = StrategyParams("modified_pseudoinverse", joint=4, border_deg=10.0)
    strategy = make_strategy(entry)
    assert strategy == make_strategy("modified_pseudoinverse", joint=4, border=np.pi / 18)
    assert strategy.border == pytest.approx(np.pi / 18, rel=1e-15)
    assert make_strategy(StrategyParams("dls", damping=0.05)).damping == 0.05
    assert StrategyParams("dls", "dls_0.05", damping=0.05).name() == "dls_0.05"
    assert StrategyParams("dls", damping=0.05).name() == "dls"
    with pytest.raises(ParameterError):
        make_strategy(entry, joint=3)


def test_the_ik_config_is_the_records_and_reaches_the_blocks_unchanged():
    """The DLS entry's ``damping: 0.05`` of the file: a field of its entry record, which
    the bank's strategy is made from; the config itself is the bank's CLIK record."""
    scenario = load_scenario("puma_ik_through_wrist")
    c = scenario.controller
    assert isinstance(c, ClikParams) and isinstance(c.trajectory, singularity_robust.TrajectoryTiming)
    assert all(isinstance(s, StrategyParams) for s in c.strategies)
    built = family(scenario).build(scenario)
    assert built.bank.params is c
    assert all(a is b for a, b in zip(built.bank.entries, c.strategies))
    dls = c.labels().index("dls")
    assert c.strategies[dls].damping == 0.05 == built.bank.strategies[dls].damping
    np.testing.assert_array_equal(built.bank.bank.law.K, 50.0 * np.eye(6))
    assert built.bank.period == c.period == 0.001
    assert built.controller.duration == c.trajectory.duration
    # continuous from Python: one integrator per entry, each with the record as given
    params = ClikParams(K=5.0, period=0.0)
    continuous = singularity_robust.build_differential_ik_comparison(
        scenario.robot.source(), built.end_effector, built.x0[:6], built.X_1, params,
        c.strategies[:2])
    assert [b.params for b in continuous.integrators.values()] == [params, params]
    assert continuous.integrators["pseudoinverse"].law.strategy == make_strategy("pseudoinverse")


@pytest.mark.parametrize("old, new, field", [
    ("  task: full", "  task: xyz", "controller.task"),
    ("  K: 50\n", "  K: 0\n", "controller.K"),
    ("  period: 0.001", "  period: 0", "controller.period"),
    ("time_law: quintic", "time_law: cubic", "controller.trajectory.time_law"),
    ("{kind: transpose, K: 50}", "{kind: transpose, K: -1}", "controller.strategies[3].K"),
    ("border_deg: 10", "border_deg: -1", "controller.strategies[2].border_deg"),
    ("{kind: pseudoinverse_rows}", "{kind: pseudoinverse_rows, label: pseudoinverse}",
     "controller.strategies[1].label"),
    ("{kind: pseudoinverse}", "{kind: pseudoinverse, damping: 1}",
     "controller.strategies[0].damping"),
    ("  singular_joint: 4", "  singular_joint: 4\n  show: none", "controller.show"),
])
def test_a_bad_ik_value_is_its_records_error_at_its_dotted_field(old, new, field):
    text = load_scenario_text("puma_ik_through_wrist")
    assert old in text
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace(old, new), name="bad")
    assert info.value.field == field


def test_a_clik_block_takes_its_record_or_its_fields_never_both():
    scenario = load_scenario("puma_ik_through_wrist")
    model = make_controller_model(scenario.robot.source())
    args = (model.plant, model.context, "wrist_center", StrategyParams("dls", damping=0.05))
    block = ClosedLoopInverseKinematics(*args, K=5.0, period=0.002)
    assert block.params == ClikParams(K=5.0, period=0.002) and block.period == 0.002
    assert ResolvedRateController(*args, ClikParams(task="position")).law.m == 3
    with pytest.raises(ParameterError) as info:
        ClosedLoopInverseKinematics(*args, ClikParams(), K=5.0)
    assert info.value.parameter == "K"
    with pytest.raises(ParameterError) as info:
        ClosedLoopInverseKinematics(*args, {"K": 5.0})
    assert info.value.parameter == "params"
    with pytest.raises(ParameterError) as info:  # an entry that is no strategy, by index
        ClosedLoopInverseKinematicsBank(*args[:3], [args[3], object()])
    assert info.value.parameter == "strategies[1]"
    bank = ClosedLoopInverseKinematicsBank(*args[:3], [args[3]])
    assert bank.labels == ("dls",) and bank.period == 0.001  # BANK_PERIOD without a record
