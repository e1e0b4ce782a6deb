"""Two Contexts of one Diagram simulate side by side: the controller blocks keep their
model plant's scratch Context per Context (a cache entry, :mod:`systems.common.scratch`), not as
a member.

For each block, in a shipped closed loop shortened to a fraction of a second (or a small
loop built here): two Contexts, the second from a different initial state, advanced
alternately in short steps, each by its own Simulator, log exactly what each logs when
simulated alone; evaluating the block's outputs again, in another order and after the
other Context, gives the same values.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, Multiplexer

from diagrams.builders import add_logger
from diagrams.experiments import family
from diagrams.robots import RobotSource, make_controller_model
from diagrams.scenario import load_scenario, shipped_scenarios
from diagrams.simulation import leaf_systems, loggers
from systems.singularity_robust.blocks import (
    ClosedLoopInverseKinematics,
    ClosedLoopInverseKinematicsBank,
    ResolvedRateController,
)
from systems.singularity_robust.kernels import make_strategy
from systems.common.kinematics import pose, pose_vector


def _logs(sinks, context):
    out = {}
    for name, sink in sinks.items():
        log = sink.GetLog(sink.GetMyContextFromRoot(context))
        out[name] = (log.sample_times().copy(), log.data().copy())
    return out


def _interleaved_as_alone(diagram, fresh, end, step, configure=None):
    """Simulate ``fresh(0)`` and ``fresh(1)`` (root Contexts of ``diagram``) alone to
    ``end`` in ``step`` s increments, then both again advanced alternately in the same
    increments; assert the logs equal and the two runs different. Returns the interleaved Simulators."""
    sinks = loggers(diagram)

    def simulator(k):
        sim = Simulator(diagram, fresh(k))
        if configure is not None:
            configure(sim)
        return sim

    # the same stops alone and interleaved (a stop ends an error-controlled step)
    stops = [min(t, end) for t in np.arange(step, end + 1e-9, step)]
    alone = []
    for k in (0, 1):
        sim = simulator(k)
        for t in stops:
            sim.AdvanceTo(t)
        alone.append(_logs(sinks, sim.get_context()))
    sims = [simulator(k) for k in (0, 1)]
    for t in stops:
        for sim in sims:
            sim.AdvanceTo(t)
    for sim, expected in zip(sims, alone):
        got = _logs(sinks, sim.get_context())
        assert got.keys() == expected.keys()
        for name, (t, data) in expected.items():
            assert np.array_equal(got[name][0], t), name
            np.testing.assert_allclose(got[name][1], data, rtol=0, atol=1e-12, err_msg=name)
    differing = [name for name in alone[0]
                 if alone[0][name][1].shape != alone[1][name][1].shape
                 or not np.allclose(alone[0][name][1], alone[1][name][1])]
    assert differing, "the two initial states gave the same run: the test shows nothing"
    return sims


def _outputs_are_order_independent(block, contexts):
    """Every output of ``block`` evaluated in the first root Context, then (after the
    block is evaluated in the second) again in reverse order: the same values."""
    a, b = (block.GetMyContextFromRoot(c) for c in contexts)
    ports = [block.get_output_port(i) for i in range(block.num_output_ports())]
    first = [np.array(p.Eval(a), copy=True) for p in ports]
    for p in ports:
        p.Eval(b)
    again = [np.array(p.Eval(a), copy=True) for p in reversed(ports)][::-1]
    for port, x, y in zip(ports, first, again):
        assert np.array_equal(x, y), port.get_name()
    # and the second Context's values are its own: recomputed from a clone, not shared
    clone = contexts[1].Clone()
    for p in ports:
        np.testing.assert_array_equal(p.Eval(block.GetMyContextFromRoot(clone)), p.Eval(b))


def _shortened(name, duration):
    scenario = load_scenario(name)
    return dc.replace(scenario, duration=duration)


def _plant_loop(name, duration, dq):
    scenario = _shortened(name, duration)
    built = family(scenario).build(scenario)
    x0 = np.asarray(built.x0, float)
    n = x0.size // 2

    def fresh(k):
        x = x0.copy()
        x[:n] += k * dq
        return built.context(x)

    accuracy = scenario.simulation.accuracy

    def configure(sim):
        if accuracy:
            sim.get_mutable_integrator().set_target_accuracy(accuracy)

    return built, fresh, configure


@pytest.mark.parametrize("name", ["three_link_mrac", "three_link_mrac_hand",
                                  "three_link_mrac_refresh6", "three_link_mrac_pi"])
def test_adaptive_loop_contexts_simulate_interleaved_as_each_alone(name):
    built, fresh, configure = _plant_loop(name, 0.3, 0.05)
    sims = _interleaved_as_alone(built.diagram, fresh, 0.3, 0.05, configure)
    block = built.diagram.GetSubsystemByName("controller")
    _outputs_are_order_independent(block, [s.get_context() for s in sims])


@pytest.mark.parametrize("name", ["wu_lin_ex1_drrac", "puma_pd_gravity"])
def test_resolved_acceleration_and_pd_loop_contexts_simulate_interleaved(name):
    built, fresh, configure = _plant_loop(name, 0.3, 0.05)
    sims = _interleaved_as_alone(built.diagram, fresh, 0.3, 0.05, configure)
    blocks = [s for s in built.diagram.GetSystems()
              if type(s).__name__.startswith(("ResolvedAcceleration", "PdGravity"))]
    assert blocks
    for block in blocks:
        _outputs_are_order_independent(block, [s.get_context() for s in sims])


def test_clik_comparison_contexts_simulate_interleaved_as_each_alone():
    """The nine strategies of the PUMA's through-the-wrist comparison, all in one bank
    block (the modified pseudoinverse among them, which evaluates ``J`` at other
    configurations in the second scratch Context), started at ``q₀`` and at
    ``q₀ + 0.05 rad``; and a per-strategy CLIK block alone, the same way."""
    scenario = _shortened("puma_ik_through_wrist", 0.2)
    built = family(scenario).build(scenario)
    bank = built.bank
    assert isinstance(bank, ClosedLoopInverseKinematicsBank) and len(bank.labels) > 1

    def fresh(k):
        context = built.context()
        sub = bank.GetMyMutableContextFromRoot(context)
        bank.set_q(sub, bank.get_q(sub) + 0.05 * k)
        return context

    sims = _interleaved_as_alone(built.diagram, fresh, 0.2, 0.05)
    _outputs_are_order_independent(bank, [s.get_context() for s in sims])

    model = make_controller_model(scenario.robot.source(), end_effector="wrist_center")
    builder = DiagramBuilder()
    goal = builder.AddSystem(ConstantVectorSource(np.asarray(
        built.controller.evaluate(1.0)[:12], float)))
    strategy = built.strategies[built.labels.index("modified_pseudoinverse")]
    clik = builder.AddSystem(ClosedLoopInverseKinematics(
        model.plant, model.context, "wrist_center", strategy, K=50.0, period=0.001,
        q0=built.x0[:6]))
    builder.Connect(goal.get_output_port(), clik.GetInputPort("desired_pose"))
    add_logger(builder, clik.GetOutputPort("q"), "q", 0.001, export=False)
    diagram = builder.Build()

    def fresh_block(k):
        context = diagram.CreateDefaultContext()
        sub = clik.GetMyMutableContextFromRoot(context)
        clik.set_q(sub, clik.get_q(sub) + 0.05 * k)
        return context

    sims = _interleaved_as_alone(diagram, fresh_block, 0.2, 0.05)
    _outputs_are_order_independent(clik, [s.get_context() for s in sims])


def test_resolved_rate_loop_contexts_simulate_interleaved_as_each_alone():
    """A kinematic arm (``q̇ = q̇_c``) under continuous resolved-rate control towards a
    fixed pose of the planar two-link arm, from two initial configurations."""
    model = make_controller_model(RobotSource(name="planar_2link"))
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [0.4, 1.1])
    target = pose_vector(pose(plant, context, plant.GetFrameByName("tip")))
    builder = DiagramBuilder()
    rrc = builder.AddSystem(ResolvedRateController(
        plant, model.context, "tip", make_strategy("dls", damping=0.05), task="xy", K=5.0))
    integrator = builder.AddSystem(Integrator(2))
    mux = builder.AddSystem(Multiplexer([2, 2]))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    goal = builder.AddSystem(ConstantVectorSource(target))
    builder.Connect(integrator.get_output_port(), mux.get_input_port(0))
    builder.Connect(zero.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), rrc.GetInputPort("estimated_state"))
    builder.Connect(goal.get_output_port(), rrc.GetInputPort("desired_pose"))
    builder.Connect(rrc.GetOutputPort("commanded_velocity"), integrator.get_input_port())
    add_logger(builder, integrator.get_output_port(), "q", export=False)
    add_logger(builder, rrc.GetOutputPort("task_error"), "task_error", export=False)
    diagram = builder.Build()

    def fresh(k):
        root = diagram.CreateDefaultContext()
        integrator.set_integral_value(integrator.GetMyMutableContextFromRoot(root),
                                      [1.0 - 0.5 * k, 0.6 + 0.3 * k])
        return root

    sims = _interleaved_as_alone(diagram, fresh, 0.4, 0.05)
    _outputs_are_order_independent(rrc, [s.get_context() for s in sims])
    # each run is its own law's: d/dt ½|e|² = −eᵀ J J^# K e ≤ 0 for DLS (J J^# ⪰ 0),
    # so each Context's logged error never grows
    sinks = loggers(diagram)
    for sim in sims:
        log = sinks["task_error"].GetLog(sinks["task_error"].GetMyContextFromRoot(
            sim.get_context()))
        size = np.linalg.norm(log.data(), axis=0)
        assert size[-1] < 0.5 * size[0] and np.all(np.diff(size) <= 1e-12)


def test_autodiff_controller_has_autodiff_scratch_per_context():
    """The AutoDiffXd instance of the adaptive controller (scalar conversion) allocates
    AutoDiff scratch Contexts, one per Context, and evaluates at each Context's inputs
    what the float instance does."""
    scenario = _shortened("three_link_mrac_hand", 0.1)
    built = family(scenario).build(scenario)
    block = built.diagram.GetSubsystemByName("controller")
    ad_diagram = built.diagram.ToAutoDiffXd()
    ad_block = ad_diagram.GetSubsystemByName("controller")
    x0 = np.asarray(built.x0, float)
    roots = [built.context(x0), built.context(x0 + np.r_[0.05, -0.03, 0.02, 0, 0, 0])]
    ad_roots = []
    for root in roots:
        ad_root = ad_diagram.CreateDefaultContext()
        ad_root.SetTimeStateAndParametersFrom(root)
        ad_roots.append(ad_root)
    subs = [ad_block.GetMyContextFromRoot(r) for r in ad_roots]
    pairs = [ad_block.model_contexts(s) for s in subs]  # (at x_p, at x_r) of each Context
    assert len({id(c) for pair in pairs for c in pair}) == 4
    for pair in pairs:
        for c in pair:
            assert "AutoDiffXd" in type(c).__name__
    port = ad_block.GetOutputPort("control")
    values = [np.array([u.value() for u in port.Eval(s)]) for s in subs]
    values += [np.array([u.value() for u in port.Eval(s)]) for s in reversed(subs)][::-1]
    expected = [block.GetOutputPort("control").Eval(block.GetMyContextFromRoot(r))
                for r in roots]
    assert not np.allclose(expected[0], expected[1])
    for got, want in zip(values, expected + expected):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_evaluating_one_context_leaves_the_others_model_state_alone():
    """After the adaptive controller evaluates its law in Context A and then in Context
    B, A's model Context still holds A's measured state (a shared member Context would
    hold B's)."""
    built, fresh, _ = _plant_loop("three_link_mrac", 0.1, 0.05)
    block = built.diagram.GetSubsystemByName("controller")
    plant = block.model_plant
    roots = [fresh(0), fresh(1)]
    subs = [block.GetMyContextFromRoot(r) for r in roots]
    states = [block.GetInputPort("estimated_state").Eval(s).copy() for s in subs]
    assert not np.allclose(states[0], states[1])
    for sub in subs:
        block.GetOutputPort("control").Eval(sub)
    for sub, x in zip(subs, states):
        np.testing.assert_array_equal(
            plant.GetPositionsAndVelocities(block.model_context(sub)), x)


# ------------------------------------------------------------ every shipped scenario


def _fingerprint(obj, seen=None):
    """What a block holds, as comparable data: numbers, strings and arrays by value,
    containers and plain Python objects (dataclasses, kernels) member by member, Drake
    objects (bound C++: no ``__dict__`` of their own to write) by identity."""
    seen = set() if seen is None else seen
    if isinstance(obj, (bool, int, float, complex, str, bytes, type(None))):
        return obj
    if isinstance(obj, np.ndarray):
        return ("array", obj.dtype.str, obj.shape, obj.tobytes())
    if id(obj) in seen:
        return ("seen", id(obj))
    seen.add(id(obj))
    if isinstance(obj, dict):
        return ("dict", tuple((repr(k), _fingerprint(v, seen)) for k, v in obj.items()))
    if isinstance(obj, (list, tuple, set, frozenset)):
        items = sorted(obj, key=repr) if isinstance(obj, (set, frozenset)) else obj
        return (type(obj).__name__, tuple(_fingerprint(v, seen) for v in items))
    if callable(obj) and not hasattr(obj, "__dict__"):
        return ("callable", id(obj))
    module = type(obj).__module__ or ""
    state = getattr(obj, "__dict__", None)
    if module.startswith("pydrake") or state is None:
        return ("object", type(obj).__qualname__, id(obj))
    return (type(obj).__qualname__, _fingerprint(state, seen))


SHIPPED = sorted(shipped_scenarios())


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_diagram_runs_two_contexts_interleaved_and_no_block_writes_itself(name):
    """Every shipped scenario's Diagram, run for 0.1 s: two Contexts (the second with its
    continuous state and its inverse-kinematics joints moved a little) advanced
    alternately log what each logs alone, and no block's Python attributes (nor those of
    the plain Python objects it holds) differ after the four simulations from what they
    were after construction."""
    scenario = load_scenario(name)
    end = min(0.1, scenario.duration)
    built = family(scenario).build(dc.replace(scenario, duration=end))
    diagram = built.diagram
    blocks = list(leaf_systems(diagram))
    before = {system.get_name(): _fingerprint(vars(system)) for system in blocks}

    def fresh(k):
        context = built.context()
        if k:
            xc = context.get_mutable_continuous_state_vector()
            if xc.size():
                x = xc.CopyToVector()
                xc.SetFromVector(x + 1e-3 * (1.0 + np.abs(x)))
            for system in blocks:
                if hasattr(system, "set_q") and hasattr(system, "get_q"):
                    sub = system.GetMyMutableContextFromRoot(context)
                    system.set_q(sub, system.get_q(sub) + 0.01)
        return context

    accuracy = scenario.simulation.accuracy

    def configure(sim):
        if accuracy:
            sim.get_mutable_integrator().set_target_accuracy(accuracy)

    _interleaved_as_alone(diagram, fresh, end, end / 4, configure)
    after = {system.get_name(): _fingerprint(vars(system)) for system in blocks}
    changed = [n for n in before if before[n] != after[n]]
    assert not changed, f"blocks that wrote their own attributes: {changed}"
