"""A block's parameter record (docs/architecture.md, "Parameter records"): one frozen
dataclass, checked once on construction with the error naming the field, which is the
scenario's controller config (its YAML keys are the record's fields) and reaches the
block unchanged through the builder. Every family follows the rule; the last test checks
that no family maps parameter names by a hand-written table."""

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


# ------------------------------------------------------------------ the Trussarm family
# Several blocks, one record each, nested in the family's config.

def test_each_trussarm_record_checks_its_fields_once_and_names_them():
    from systems.trussarm.blocks import FineParams, SensorParams, ServoParams
    from systems.trussarm.paths import CircleParams

    for kind, fields, name in ((ServoParams, {"gain": 0.0}, "gain"),
                               (SensorParams, {"period": -0.1}, "period"),
                               (SensorParams, {"noise": float("nan")}, "noise"),
                               (SensorParams, {"seed": -1}, "seed"),
                               (FineParams, {"gain": 1.5}, "gain"),
                               (FineParams, {"period": 0.0}, "period"),
                               (CircleParams, {"centre": [0.0, 1.0]}, "centre"),
                               (CircleParams, {"points": 2}, "points")):
        with pytest.raises(ParameterError) as info:
            kind(**fields)
        assert info.value.parameter == name, (kind, fields)
    with pytest.raises(dc.FrozenInstanceError):
        FineParams().gain = 0.5


def test_the_trussarm_config_is_made_of_the_blocks_records_and_they_reach_the_blocks():
    from systems.trussarm.blocks import (
        ActuatorServos, FineParams, FinePositioning, PositionSensor, SensorParams,
        ServoParams)
    from systems.trussarm.imperfections import Imperfections
    from systems.trussarm.paths import CircleParams, CircularReference

    scenario = load_scenario("trussarm_square_fine")
    c = scenario.controller
    assert isinstance(c.servos, ServoParams) and isinstance(c.sensor, SensorParams)
    assert isinstance(c.fine, FineParams) and isinstance(c.velocity, CircleParams)
    assert isinstance(c.imperfections, Imperfections)
    # the fine layer's config is its record plus only the switch of the layer
    assert ([f.name for f in dc.fields(type(c.fine))]
            == [f.name for f in dc.fields(FineParams)] + ["enabled"])
    with pytest.raises(dc.FrozenInstanceError):
        c.fine = None
    built = family(scenario).build(scenario)
    by_type = {type(s): s for s in built.diagram.GetSystems()}
    assert by_type[ActuatorServos].params is c.servos  # the same objects, not copies
    assert by_type[PositionSensor].params is c.sensor
    assert by_type[FinePositioning].params is c.fine
    assert built.imperfections is c.imperfections
    velocity = load_scenario("trussarm_velocity_nt20")
    assert family(velocity).build(velocity).reference.params is velocity.controller.velocity
    assert velocity.controller.velocity.points == 20  # the file's n_t, in the record


@pytest.mark.parametrize("edit, field", [
    (("fine: {enabled: true, period: 0.1}", "fine: {enabled: true, period: -0.1}"),
     "controller.fine.period"),
    (("fine: {enabled: true, period: 0.1}", "fine: {enabled: true, gain: 0.0}"),
     "controller.fine.gain"),
    (("seed: 0}", "seed: 0}\n  sensor: {noise: -1.0e-3}"), "controller.sensor.noise"),
    (("seed: 0}", "seed: 0.5}"), "controller.imperfections.seed"),
    (("seed: 0}", "seed: 0}\n  performance: {workspace: {bins: 0}}"),
     "controller.performance.workspace.bins"),
    # the keys before the records: a user's old file fails on its key
    (("fine: {enabled: true, period: 0.1}", "fine: true\n  fine_period: 0.1"),
     "controller.fine"),
    (("fine: {enabled: true, period: 0.1}", "fine: {enabled: true}\n  fine_gain: 0.5"),
     "controller.fine_gain"),
    (("fine: {enabled: true, period: 0.1}", "fine: {enabled: true}\n  servo_gain: 20.0"),
     "controller.servo_gain"),
])
def test_a_bad_trussarm_value_is_its_records_error_at_its_dotted_field(edit, field):
    text = load_scenario_text("trussarm_square_fine")
    assert edit[0] in text
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace(edit[0], edit[1]), name="bad")
    assert info.value.field == field, str(info.value)


def test_a_nested_record_is_read_into_a_twin_and_defaults_to_one():
    from diagrams import scenario as loader
    from diagrams.experiments import trussarm

    twin = loader.loadable(trussarm.Trussarm)
    hints = {f.name: f.type for f in dc.fields(twin)}
    assert hints["fine"] is loader.loadable(trussarm.FineConfig)
    assert hints["performance"] is loader.loadable(trussarm.PerformanceConfig)
    workspace = {f.name: f.type for f in dc.fields(hints["performance"])}["workspace"]
    assert workspace is loader.loadable(trussarm.WorkspaceStudyConfig)
    default = twin()
    assert type(default.fine) is hints["fine"]  # filled field by field, not the record
    default.fine.gain = 0.25
    record = loader.records_of(default)
    assert isinstance(record, trussarm.Trussarm) and record.fine.gain == 0.25
    assert record.fine == dc.replace(trussarm.FineConfig(), gain=0.25)
    assert record.performance == trussarm.PerformanceConfig()


def test_a_trussarm_block_takes_its_record_or_its_fields_never_both():
    from systems.trussarm.blocks import FineParams, FinePositioning, PositionSensor, SensorParams

    assert PositionSensor(period=0.2, noise=1e-3).params == SensorParams(0.2, 1e-3)
    assert FinePositioning(2, gain=0.5).params == FineParams(gain=0.5)
    with pytest.raises(ParameterError) as info:
        FinePositioning(2, FineParams(), gain=0.5)
    assert info.value.parameter == "gain"
    with pytest.raises(ParameterError) as info:
        PositionSensor(FineParams())
    assert info.value.parameter == "params"


# ------------------------------------------------- the model-reference adaptive family

from diagrams.experiments import adaptive_control as mrac  # noqa: E402
from systems.adaptive_control.blocks import (  # noqa: E402
    ModelReferenceAdaptiveController,
    MracParams,
)
from systems.adaptive_control.dc_motor import (  # noqa: E402
    DcMotorParameters,
    DcMotorSimplified,
    MotorVoltageForTorque,
)
from systems.adaptive_control.payload import PayloadStep, PayloadStepParams  # noqa: E402

GAINS = dict(K1=[-13.5, -13.5, -20.0], K2=[-10.5, -10.5, -12.0], Q=5.0)


def test_the_controllers_record_checks_its_fields_once_and_names_them():
    MracParams(**GAINS)
    for fields, name in (({"K2": [-1.0]}, "K2"), ({"K3": [1.0]}, "K3"), ({"Q": 0.0}, "Q"),
                         ({"K1": [1.0, -13.5, -20.0]}, "K1"),  # not Hurwitz
                         ({"adaptation": "mit"}, "adaptation"), ({"R_gains": [1.0]}, "R_gains"),
                         ({"S_gains": [1.0, 0.0, 1.0]}, "S_gains"),
                         ({"voltage_base_V": [1.0, 2.0]}, "voltage_base_V"),
                         ({"adaptation_exponent": 13.0}, "adaptation_exponent"),
                         ({"refresh_rate_hz": 0.0}, "refresh_rate_hz"),
                         ({"coordinates": "task"}, "coordinates"), ({"task": "xyz"}, "task"),
                         ({"stop_tolerance": -1.0}, "stop_tolerance"),
                         ({"implemented_gain_scale": 0.0}, "implemented_gain_scale")):
        with pytest.raises(ParameterError) as info:
            MracParams(**dict(GAINS, **fields))
        assert info.value.parameter == name, fields
    with pytest.raises(dc.FrozenInstanceError):
        MracParams(**GAINS).Q = 1.0
    for fields, name in (({"mass_kg": -1.0}, "mass_kg"), ({"t_step": float("nan")}, "t_step")):
        with pytest.raises(ParameterError) as info:
            PayloadStepParams(**fields)
        assert info.value.parameter == name


def test_what_needs_the_arm_or_the_motors_is_made_for_them():
    record = MracParams(**GAINS, adaptation_exponent=1.0)
    assert np.array_equal(record.voltage_base(3, [100.0]), [100.0] * 3)
    assert np.array_equal(dc.replace(record, voltage_base_V=[5.0]).voltage_base(3, [100.0]),
                          [5.0] * 3)  # the record's unit before the rating
    with pytest.raises(ParameterError) as info:
        record.voltage_base(3, None)
    assert info.value.parameter == "voltage_base_V"
    # R_i = 10^k r_i diag(u) / sigma_max(C), S_1 = 10^k s_1 I, S_3 = 10^k s_3 diag(u)^-2
    design = record.design()
    R, S = record.adaptation_gains(design, np.array([100.0, 200.0, 300.0]))
    sigma = np.linalg.svd(design.C, compute_uv=False).max()
    np.testing.assert_allclose(R[1], 30.0 * np.diag([100.0, 200.0, 300.0]) / sigma, rtol=1e-14)
    np.testing.assert_allclose(S[0], 20.0 * np.eye(3), rtol=1e-14)
    np.testing.assert_allclose(S[2], 10.0 * np.diag([1e-4, 1 / 4e4, 1 / 9e4]), rtol=1e-14)
    assert dc.replace(record, refresh_rate_hz=50.0).refresh_period == 1.0 / 50.0


def test_the_adaptive_config_is_the_record_and_its_parts_reach_their_blocks_unchanged():
    scenario = load_scenario("t3_776_mrac_50hz")
    c = scenario.controller
    assert isinstance(c, mrac.ModelReferenceAdaptive) and isinstance(c, MracParams)
    record_fields = [f.name for f in dc.fields(MracParams)]
    assert [f.name for f in dc.fields(mrac.ModelReferenceAdaptive)][:len(record_fields)] \
        == record_fields
    assert isinstance(c.reference, PdGravityParams)  # the reference law's record
    assert c.reference.payload_step == PayloadStepParams(mass_kg=2.26796, t_step=0.7)
    built = family(scenario).build(scenario)
    systems = list(built.diagram.GetSystems()) + list(built.reference.GetSystems())
    of = {kind: [s for s in systems if isinstance(s, kind)] for kind in
          (ModelReferenceAdaptiveController, PdGravityController, PayloadStep,
           MotorVoltageForTorque, DcMotorSimplified)}
    (controller,), (law,), (step,) = (of[k] for k in (ModelReferenceAdaptiveController,
                                                      PdGravityController, PayloadStep))
    assert controller.params is c and built.params is c  # the same objects, not copies
    assert law.params is c.reference and step.params is c.reference.payload_step
    # the refresh rate, from the file to the block: 50 Hz is a 20 ms hold of the model terms
    assert c.refresh_rate_hz == 50.0 and controller.refresh_period == 1.0 / 50.0
    # the reference robot's motors (both of its blocks) carry one record
    inside = [s for s in built.reference.GetSystems()
              if isinstance(s, (MotorVoltageForTorque, DcMotorSimplified))]
    assert len(inside) == 2 and inside[0].params is inside[1].params
    assert isinstance(inside[0].params, DcMotorParameters)
    assert controller.ToAutoDiffXd().params is c


@pytest.mark.parametrize("edit, field", [
    (("Q: 0.5", "Q: -0.5"), "controller.Q"),
    (("refresh_rate_hz: 50.0", "refresh_rate_hz: -50.0"), "controller.refresh_rate_hz"),
    (("K_D: [5000,", "K_D: [-5000,"), "controller.reference.K_D"),
    (("mass_kg: 2.26796", "mass_kg: -2.0"), "controller.reference.payload_step.mass_kg"),
    (("t_step: 0.7", "t_step: .inf"), "controller.reference.payload_step.t_step"),
])
def test_a_bad_adaptive_field_is_its_records_error_at_its_dotted_field(edit, field):
    text = load_scenario_text("t3_776_mrac_50hz")
    assert edit[0] in text
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace(edit[0], edit[1], 1), name="bad")
    assert info.value.field == field


def test_a_file_without_a_payload_step_has_none_and_the_loop_no_step_block():
    scenario = load_scenario("three_link_mrac")
    assert scenario.controller.reference.payload_step is None
    built = family(scenario).build(scenario)
    assert not [s for s in built.reference.GetSystems() if isinstance(s, PayloadStep)]


def test_the_adaptive_block_takes_its_record_or_its_fields_never_both():
    scenario = load_scenario("three_link_mrac")
    built = family(scenario).build(scenario)
    model, options = built.controller_model, built.controller_options
    by_fields = ModelReferenceAdaptiveController(model.plant, model.context, **options,
                                                 **GAINS, voltage_base_V=[1500.0])
    assert by_fields.params == MracParams(**GAINS, voltage_base_V=[1500.0])
    with pytest.raises(ParameterError) as info:
        ModelReferenceAdaptiveController(model.plant, model.context, MracParams(**GAINS),
                                         Q=2.0, **options)
    assert info.value.parameter == "Q"
    motor = DcMotorSimplified(J=[0.1], D=[0.2], K_T=[0.3], R=[0.4], K_b=[0.5], L=[0.0])
    assert [float(getattr(motor.params, name)[0]) for name in ("J", "D", "K_T", "R", "K_b")] \
        == [0.1, 0.2, 0.3, 0.4, 0.5]
    with pytest.raises(ParameterError) as info:
        DcMotorSimplified(motor.params, R=[2.0])
    assert info.value.parameter == "R"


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


def test_no_family_maps_parameter_names_by_a_table():
    """A field reaches its block under its own name: no family passes ``fields_of`` a
    mapping of names (the tables that used to translate block parameters to config
    fields), and no family module keeps such a table."""
    import ast
    from pathlib import Path

    import diagrams.experiments as registry

    folder = Path(registry.__file__).parent
    tables = []
    for path in sorted(folder.glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and getattr(node.func, "id", "") == "fields_of"
                    and (len(node.args) > 1 or node.keywords)):
                tables.append(f"{path.name}:{node.lineno}")
            if isinstance(node, ast.Assign) and any(
                    getattr(t, "id", "").endswith("_FIELDS") for t in node.targets):
                tables.append(f"{path.name}:{node.lineno}")
    assert not tables, tables
