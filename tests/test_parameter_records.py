"""A block's parameter record (docs/architecture.md, "Parameter records"): one frozen
dataclass, checked once on construction with the error naming the field, which is the
scenario's controller config (its YAML keys are the record's fields) and reaches the
block unchanged through the builder. The joint-PD and the model-reference adaptive
families follow the rule."""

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
