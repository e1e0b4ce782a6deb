"""Per-Context scratch Contexts (systems.common.scratch): each Context of a block, and each
clone of one, holds its own copy, for float and AutoDiffXd models."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.framework import LeafSystem

from systems.common.scratch import declare_scratch, declare_workspace


def _pendulum():
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("b", SpatialInertia(1.0, np.zeros(3),
                                                  UnitInertia(0.1, 0.1, 0.1)))
    plant.AddJoint(RevoluteJoint("j", plant.world_frame(), body.body_frame(), [0, 0, 1]))
    plant.Finalize()
    return plant


class _Echo(LeafSystem):
    """Writes the time into its scratch plant Context and reads it back."""

    def __init__(self, plant):
        super().__init__()
        self.plant = plant
        self.scratch = declare_scratch(self, plant.CreateDefaultContext())
        self.DeclareVectorOutputPort("q", 1, self._calc, {self.time_ticket()})

    def _calc(self, context, output):
        pc = self.scratch(context)
        self.plant.SetPositions(pc, [context.get_time()])
        output.SetAtIndex(0, self.plant.GetPositions(pc)[0])


@pytest.mark.parametrize("convert", [False, True])
def test_every_context_and_clone_has_its_own_scratch(convert):
    plant = _pendulum()
    if convert:
        plant = plant.ToScalarType[AutoDiffXd]()
    block = _Echo(plant) if not convert else None
    if convert:  # an AutoDiff prototype in a float block: storage only, any Context type
        block = LeafSystem()
        scratch = declare_scratch(block, plant.CreateDefaultContext())
    else:
        scratch = block.scratch
    a, b = block.CreateDefaultContext(), block.CreateDefaultContext()
    assert scratch(a) is not scratch(b)
    assert scratch(a) is scratch(a)  # the same copy on every call
    plant.SetPositions(scratch(a), [0.5] if not convert else [AutoDiffXd(0.5)])
    c = a.Clone()
    assert scratch(c) is not scratch(a)
    value = plant.GetPositions(scratch(c))[0]
    assert (value if not convert else value.value()) == 0.5  # the clone copied it
    plant.SetPositions(scratch(c), [0.25] if not convert else [AutoDiffXd(0.25)])
    value = plant.GetPositions(scratch(a))[0]
    assert (value if not convert else value.value()) == 0.5  # and does not share it


def test_outputs_of_two_contexts_do_not_interfere():
    block = _Echo(_pendulum())
    a, b = block.CreateDefaultContext(), block.CreateDefaultContext()
    a.SetTime(1.0)
    b.SetTime(2.0)
    port = block.get_output_port()
    assert port.Eval(a)[0] == 1.0 and port.Eval(b)[0] == 2.0 and port.Eval(a)[0] == 1.0


def test_a_prototype_must_be_a_context():
    with pytest.raises(TypeError, match="prototype"):
        declare_scratch(LeafSystem(), object())


@pytest.mark.parametrize("convert", [False, True])
def test_a_workspace_is_allocated_per_context_and_deep_copied_by_a_clone(convert):
    """declare_workspace: a tuple of a model Context and a MultibodyForces, one per
    Context; a clone of a Context holds copies (the value set before cloning, and
    independent of the original afterwards)."""
    from pydrake.multibody.tree import MultibodyForces_

    plant = _pendulum()
    T = float
    if convert:
        plant, T = plant.ToScalarType[AutoDiffXd](), AutoDiffXd
    prototype = plant.CreateDefaultContext()
    block = LeafSystem()
    workspace = declare_workspace(
        block, lambda: (prototype.Clone(), MultibodyForces_[T](plant)))
    a, b = block.CreateDefaultContext(), block.CreateDefaultContext()
    assert workspace(a) is workspace(a)
    assert all(x is not y for x, y in zip(workspace(a), workspace(b)))
    plant.SetPositions(workspace(a)[0], [T(0.5)])
    if T is float:  # (an AutoDiff MultibodyForces gives its vectors by copy only)
        workspace(a)[1].mutable_generalized_forces()[:] = [2.0]
    c = a.Clone()
    assert all(x is not y for x, y in zip(workspace(c), workspace(a)))

    def value(x):
        return x if T is float else x.value()

    assert value(plant.GetPositions(workspace(c)[0])[0]) == 0.5
    if T is float:
        assert workspace(c)[1].generalized_forces()[0] == 2.0
    plant.SetPositions(workspace(c)[0], [T(0.25)])
    assert value(plant.GetPositions(workspace(a)[0])[0]) == 0.5
    assert value(plant.GetPositions(workspace(b)[0])[0]) == 0.0  # the prototype's


def test_a_workspace_needs_a_factory():
    with pytest.raises(TypeError, match="make"):
        declare_workspace(LeafSystem(), object())


def test_controller_blocks_expose_their_model_and_law_publicly():
    """The bench times a block's law through public names (``systems.common.scratch.ModelLaw``):
    the model plant, the block's own scratch Context of it per Context, and one
    evaluation of the law, equal to what the block's output holds."""
    from diagrams.experiments import family
    from diagrams.scenario import load_scenario
    from systems.common.scratch import ModelLaw

    scenario = load_scenario("wu_lin_ex1_drrac")
    built = family(scenario).build(scenario)
    blocks = [s for s in built.diagram.GetSystems() if isinstance(s, ModelLaw)]
    assert len(blocks) == 1
    block = blocks[0]
    a, b = (block.GetMyContextFromRoot(built.context()) for _ in range(2))
    assert block.model_context(a) is not block.model_context(b)
    assert block.model_context(a) is block.model_context(a)
    assert block.model_plant.num_positions() == 6
    assert block.end_effector_frame.name() == block.model_plant.GetFrameByName(
        block.end_effector_frame.name()).name()
    from pydrake.systems.analysis import Simulator

    sim = Simulator(built.diagram, built.context())
    sim.Initialize()  # the sampled law's first sample, held on the output
    c = block.GetMyContextFromRoot(sim.get_context())
    law = np.asarray(block.evaluate_law(c))
    torque = block.GetOutputPort("generalized_force").Eval(c)
    assert np.any(torque != 0)
    np.testing.assert_array_equal(law[:6], torque)
