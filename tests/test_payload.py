"""systems.adaptive_control.payload.PayloadStep: zero before the step, the weight m·g at the body point after,
switched by an event at the step time (the simulator lands on it), from force lists built
once; bad arguments raise ParameterError naming the parameter."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

import systems.adaptive_control.payload as payload_module
from systems.adaptive_control.payload import PayloadStep, PayloadStepParams
from systems.common.validation import ParameterError

BODY = BodyIndex(4)
POINT = [0.0, 0.02, 0.15]
GRAVITY = (0.0, 0.0, -9.81)


def _force(step, t):
    """The output after simulating the step system alone from 0 to ``t``."""
    simulator = Simulator(step)
    simulator.AdvanceTo(t)
    forces = step.get_output_port().Eval(simulator.get_context())
    assert len(forces) == 1
    return forces[0]


def test_the_simulator_stops_exactly_at_the_step():
    """A block downstream sees the switch at t_step exactly: the event is a step boundary."""
    step = PayloadStep(BODY, POINT, PayloadStepParams(2.5, 0.7), GRAVITY)
    simulator = Simulator(step)
    times = []
    simulator.set_monitor(lambda ctx: times.append(ctx.get_time()) or EventStatus.Succeeded())
    simulator.AdvanceTo(2.0)
    assert 0.7 in times  # the event time itself, to the bit


def test_force_is_zero_before_the_step_and_the_weight_after():
    step = PayloadStep(BODY, POINT, PayloadStepParams(2.5, 0.7), GRAVITY)
    for t in (0.0, 0.3, 0.6999):
        f = _force(step, t)
        assert f.body_index == BODY
        np.testing.assert_array_equal(f.p_BoBq_B, POINT)
        np.testing.assert_array_equal(f.F_Bq_W.rotational(), np.zeros(3))
        np.testing.assert_array_equal(f.F_Bq_W.translational(), np.zeros(3))
    # Drake applies the update at t_step when it integrates on from t_step: a simulation
    # stopped exactly at 0.7 has not processed it yet, any later time has
    for t in (0.7 + 1e-9, 1.0, 5.0):
        f = _force(step, t)
        assert f.body_index == BODY
        np.testing.assert_array_equal(f.p_BoBq_B, POINT)
        np.testing.assert_array_equal(f.F_Bq_W.rotational(), np.zeros(3))
        np.testing.assert_allclose(f.F_Bq_W.translational(), [0.0, 0.0, -2.5 * 9.81],
                                   rtol=1e-15)


def test_step_at_time_zero_is_on_from_the_start():
    f = _force(PayloadStep(BODY, POINT, mass_kg=1.0, t_step=0.0, gravity=(0.0, -9.8, 0.0)), 0.0)
    np.testing.assert_allclose(f.F_Bq_W.translational(), [0.0, -9.8, 0.0])


def test_the_same_force_lists_are_output_every_time(monkeypatch):
    step = PayloadStep(BODY, POINT, PayloadStepParams(2.5, 0.7), GRAVITY)

    def no_allocation(*args, **kwargs):
        raise AssertionError("PayloadStep allocated a force while evaluating its output")

    monkeypatch.setattr(payload_module, "ExternallyAppliedSpatialForce", no_allocation)
    monkeypatch.setattr(payload_module, "SpatialForce", no_allocation)
    context = step.CreateDefaultContext()
    values = []
    for on in (0.0, 0.0, 1.0, 1.0, 0.0):
        context.get_mutable_discrete_state(0).SetAtIndex(0, on)
        values.append(step.forces(context))
        port = step.get_output_port().Eval(context)  # the port allocates nothing either
        # and carries a copy of the chosen list
        np.testing.assert_array_equal(port[0].F_Bq_W.translational(),
                                      values[-1][0].F_Bq_W.translational())
    off, _, on, on_again, off_again = values
    assert off is values[1] is off_again
    assert on is on_again
    assert on is not off
    np.testing.assert_allclose(on[0].F_Bq_W.translational(), [0.0, 0.0, -2.5 * 9.81])


@pytest.mark.parametrize("mass", [-1.0, float("nan"), "heavy"])
def test_bad_mass_names_mass_kg(mass):
    with pytest.raises(ParameterError, match=r"^mass_kg: expected") as info:
        PayloadStep(BODY, POINT, mass_kg=mass, t_step=0.7)
    assert info.value.parameter == "mass_kg"


@pytest.mark.parametrize("t_step", [-0.1, float("inf"), None])
def test_bad_step_time_names_t_step(t_step):
    with pytest.raises(ParameterError, match=r"^t_step: expected") as info:
        PayloadStepParams(1.0, t_step)
    assert info.value.parameter == "t_step"


def test_bad_point_and_gravity_name_their_parameter():
    with pytest.raises(ParameterError, match=r"^p_BoBq_B: expected 3 values, got 2") as info:
        PayloadStep(BODY, [0.0, 1.0], PayloadStepParams(1.0, 0.5))
    assert info.value.parameter == "p_BoBq_B"
    with pytest.raises(ParameterError, match=r"^gravity: expected finite values") as info:
        PayloadStep(BODY, POINT, PayloadStepParams(1.0, 0.5), gravity=(0.0, 0.0, float("nan")))
    assert info.value.parameter == "gravity"


def test_the_block_takes_its_record_or_its_fields_never_both():
    record = PayloadStepParams(mass_kg=2.5, t_step=0.7)
    step = PayloadStep(BODY, POINT, record, GRAVITY)
    assert step.params is record and step.t_step == 0.7
    assert PayloadStep(BODY, POINT, mass_kg=2.5, t_step=0.7).params == record
    with pytest.raises(ParameterError) as info:
        PayloadStep(BODY, POINT, record, t_step=0.1)
    assert info.value.parameter == "t_step"
    # a zero mass is a zero weight: the force after the step is 0
    f = _force(PayloadStep(BODY, POINT, mass_kg=0.0, t_step=0.0), 1.0)
    np.testing.assert_array_equal(f.F_Bq_W.translational(), np.zeros(3))
