"""A block's parameter record (docs/architecture.md, "Parameter records"): one frozen
dataclass, checked once on construction with the error naming the field, which is the
scenario's controller config (its YAML keys are the record's fields) and reaches the
block unchanged through the builder. The joint-PD and resolved-acceleration families follow
the rule."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from diagrams.errors import ScenarioError
from diagrams.experiments import family, joint_pd, resolved_acceleration
from diagrams.scenario import load_scenario, parse_scenario
from systems.common.validation import ParameterError
from systems.joint_pd.blocks import PdGravityController, PdGravityParams
from systems.resolved_acceleration.blocks import (
    ResolvedAccelerationController,
    ResolvedAccelerationParams,
)
from systems.resolved_acceleration.damping import ConstantDamping, GaussianShoulderDamping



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
