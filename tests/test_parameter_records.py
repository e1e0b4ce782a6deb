"""A block's parameter record (docs/architecture.md, "Parameter records"): one frozen
dataclass, checked once on construction with the error naming the field, which is the
scenario's controller config (its YAML keys are the record's fields) and reaches the
block unchanged through the builder. The joint-PD and Trussarm families follow the rule."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from diagrams.errors import ScenarioError
from diagrams.experiments import family, joint_pd
from diagrams.scenario import load_scenario, parse_scenario
from systems.common.validation import ParameterError
from systems.joint_pd.blocks import PdGravityController, PdGravityParams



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


def load_scenario_text(name: str) -> str:
    from diagrams.scenario import shipped_scenarios

    return shipped_scenarios()[name].read_text()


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
