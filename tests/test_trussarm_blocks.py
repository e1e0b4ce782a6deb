"""The Trussarm blocks (systems.trussarm.blocks, paths, view): each checked against an
independent formula or an identity of the model, in small diagrams."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from systems.trussarm import chain, geometry, redundancy
from systems.trussarm.blocks import (
    ActuatorServos,
    CoarsePositioning,
    FinePositioning,
    LinearErrorModel,
    PositionSensor,
    RateResolution,
    TrussarmArm,
)
from systems.trussarm.paths import (
    CircularReference,
    circle_control_points,
    square_control_points,
)
from systems.trussarm.measures import actuator_speed_limits
from systems.trussarm.view import truss_members
from systems.common.validation import ParameterError

ZERO_TOOL = (0.0, 0.0, 0.0)


# ------------------------------------------------------------------------------ paths


def test_square_control_points_follow_the_thesis_path():
    times, points = square_control_points([0.0, 0.0, 1.0], side=0.10, speed=0.0125,
                                          points_per_side=2, dwell=4.0)
    # 8 control points 4 s apart, plus the closing point and one dwell point
    assert np.allclose(np.diff(times), 4.0)
    assert len(points) == 10
    assert np.allclose(points[0], points[1])                      # the dwell
    assert np.allclose(points[1], [-0.05, 0.0, 0.95])             # the (-5, 0, -5) cm corner
    assert np.allclose(points[-1], points[1])                     # closed
    assert np.allclose(points[:, 1], 0.0)                         # xz-plane
    # clockwise seen from -y (x right, z up): first up the left side, then along the top
    assert np.allclose(points[3], [-0.05, 0.0, 1.05])
    assert np.allclose(points[5], [0.05, 0.0, 1.05])
    steps = np.linalg.norm(np.diff(points[1:], axis=0), axis=1)
    assert np.allclose(steps / 4.0, 0.0125)                       # 1.25 cm/s


def test_circle_control_points_lie_on_the_circle():
    times, points = circle_control_points([0.1, 0.0, 1.0], radius=0.05, speed=0.0125,
                                          points=16)
    assert np.allclose(np.linalg.norm(points - [0.1, 0.0, 1.0], axis=1), 0.05)
    arc = 2 * np.pi * 0.05 / 16
    assert np.allclose(np.diff(times), arc / 0.0125)


def test_circular_reference_velocity_is_the_derivative_and_the_hold_samples_it():
    ref = CircularReference(centre=[0.0, 0.0, 1.75], radius=0.4, rate=1.0, points=20)
    t = np.linspace(0.1, 6.0, 7)
    h = 1e-6
    fd = (ref.position_at(t + h) - ref.position_at(t - h)) / (2 * h)
    assert np.allclose(fd, ref.velocity_at(t), atol=1e-8)
    period = 2 * np.pi / 20
    assert ref.period == pytest.approx(period)
    sample = 3 * period + 0.4 * period
    assert np.allclose(ref.held_velocity_at(sample), ref.velocity_at(3 * period))
    # the block's held output is the sampled velocity
    context = ref.CreateDefaultContext()
    simulator = Simulator(ref, context)
    simulator.Initialize()
    simulator.AdvanceTo(sample)
    held = ref.GetOutputPort("held_velocity").Eval(context)
    assert np.allclose(held, ref.velocity_at(3 * period))


def test_paths_reject_bad_arguments_by_name():
    with pytest.raises(ParameterError, match="points_per_side"):
        square_control_points([0, 0, 1], points_per_side=0)
    with pytest.raises(ParameterError, match="radius"):
        circle_control_points([0, 0, 1], radius=-1.0)
    with pytest.raises(ParameterError, match="centre"):
        CircularReference(centre=[0, 0], radius=0.4)


# ---------------------------------------------------------------------- small pieces


def test_speed_limits_are_the_amplifier_limit_over_the_encoder_resolution():
    # spec: 37,440 counts/s over 2,771,638 / 1,422,878 / 1,767,652 / 2,660,782 counts/m
    cm_s = 100 * actuator_speed_limits(4)
    assert np.allclose(cm_s[::3], [1.35, 2.63, 2.12, 1.41], atol=0.006)
    assert np.all(cm_s.reshape(4, 3) == cm_s.reshape(4, 3)[:, :1])


def test_linear_error_model_formula():
    G = np.array([[0.01, 0.0, 0.002], [0.0, -0.004, 0.0], [0.003, 0.0, -0.01]])
    model = LinearErrorModel(gain=tuple(map(tuple, G)), offset=(1e-3, 0.0, -2e-3),
                             reference=(0.0, 0.0, 1.0))
    x = np.array([0.05, 0.01, 0.95])
    assert np.allclose(model.apply(x), x + G @ (x - [0, 0, 1.0]) + [1e-3, 0.0, -2e-3])
    assert np.allclose(LinearErrorModel().apply(x), x)
    with pytest.raises(ParameterError, match="gain"):
        LinearErrorModel(gain=((1.0, 0.0),))


def _run(systems_and_wiring, duration, log_ports):
    """Build a small diagram; return (diagram, context, {name: (t, data)})."""
    builder = DiagramBuilder()
    made = systems_and_wiring(builder)
    sinks = {}
    for name, port in log_ports(made).items():
        sink = builder.AddSystem(VectorLogSink(port.size()))
        builder.Connect(port, sink.get_input_port())
        sinks[name] = sink
    diagram = builder.Build()
    simulator = Simulator(diagram)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(1e-9)
    integrator.set_maximum_step_size(0.01)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    logs = {}
    for name, sink in sinks.items():
        log = sink.GetLog(sink.GetMyContextFromRoot(context))
        logs[name] = (log.sample_times(), log.data().T)
    return made, context, logs


def test_servos_saturate_at_their_speed_limit_then_converge():
    k0 = np.full(3, 0.388)
    target = k0 + np.array([0.02, -0.01, 0.0])
    limits = np.array([0.0135, 0.0135, 0.0135])

    def wire(builder):
        source = builder.AddSystem(ConstantVectorSource(target))
        servos = builder.AddSystem(ActuatorServos(k0, limits, gain=50.0))
        builder.Connect(source.get_output_port(), servos.GetInputPort("command"))
        return servos

    _, _, logs = _run(wire, 3.0, lambda servos: {"k": servos.GetOutputPort("lengths")})
    t, k = logs["k"]
    speed = np.abs(np.diff(k, axis=0)) / np.diff(t)[:, None]
    assert speed.max() <= 0.0135 * (1 + 1e-6)
    # the first actuator needs 0.02 m at 1.35 cm/s: still moving at 1 s, at rest by 3 s
    assert abs(np.interp(1.0, t, k[:, 0]) - (k0[0] + 0.0135)) < 1e-6
    assert np.allclose(k[-1], target, atol=1e-7)


def test_arm_outputs_the_module_forward_kinematics_and_the_error_model():
    q = np.array([0.1, -0.05, 0.47, -0.08, 0.12, 0.50])
    lengths = geometry.actuator_lengths(q.reshape(2, 3)).reshape(-1)
    error = LinearErrorModel(gain=((0.01, 0, 0), (0, 0, 0), (0, 0, -0.01)),
                             offset=(0.001, 0.0, 0.0))
    arm = TrussarmArm(2, tool=(0.0, 0.0, 0.1), error_model=error)
    context = arm.CreateDefaultContext()
    arm.GetInputPort("actuator_lengths").FixValue(context, lengths)
    assert np.allclose(arm.GetOutputPort("configuration").Eval(context), q, atol=1e-9)
    x, _ = chain.forward_kinematics(q, tool=(0.0, 0.0, 0.1))
    assert np.allclose(arm.GetOutputPort("model_tip_position").Eval(context), x, atol=1e-9)
    assert np.allclose(arm.GetOutputPort("tip_position").Eval(context), error.apply(x),
                       atol=1e-9)
    assert arm.GetOutputPort("assembled").Eval(context)[0] == 1.0
    arm.GetInputPort("actuator_lengths").FixValue(context, np.full(6, 1.0))
    assert arm.GetOutputPort("assembled").Eval(context)[0] == 0.0


def test_sensor_noise_is_reproducible_and_has_the_stated_size():
    sensor = PositionSensor(period=0.1, noise=1e-3, seed=7)
    context = sensor.CreateDefaultContext()
    sensor.get_input_port().FixValue(context, np.zeros(3))
    draws = []
    simulator = Simulator(sensor, context)
    simulator.Initialize()
    for k in range(1, 401):
        simulator.AdvanceTo(0.1 * k - 0.05)
        draws.append(sensor.GetOutputPort("measured").Eval(context).copy())
    draws = np.asarray(draws)
    assert 0.8e-3 < draws.std() < 1.2e-3
    again = PositionSensor(period=0.1, noise=1e-3, seed=7)
    c2 = again.CreateDefaultContext()
    again.get_input_port().FixValue(c2, np.zeros(3))
    s2 = Simulator(again, c2)
    s2.Initialize()
    s2.AdvanceTo(0.05)
    assert np.allclose(again.GetOutputPort("measured").Eval(c2), draws[0])


# ------------------------------------------------------------------- the two layers


def _tracking(points, times, fine, error, duration, modules=2):
    cost = redundancy.QuadraticCost.home(modules)

    def wire(builder):
        coarse = builder.AddSystem(CoarsePositioning(times, points, modules, tool=ZERO_TOOL,
                                                     cost=cost))
        servos = builder.AddSystem(ActuatorServos(coarse.initial_lengths(),
                                                  actuator_speed_limits(modules)))
        arm = builder.AddSystem(TrussarmArm(modules, error_model=error))
        builder.Connect(servos.GetOutputPort("lengths"), arm.GetInputPort("actuator_lengths"))
        builder.Connect(coarse.GetOutputPort("command_rate"),
                        servos.GetInputPort("command_rate"))
        command = coarse.GetOutputPort("command")
        if fine:
            sensor = builder.AddSystem(PositionSensor())
            layer = builder.AddSystem(FinePositioning(modules, period=0.1, cost=cost))
            builder.Connect(arm.GetOutputPort("tip_position"), sensor.get_input_port())
            builder.Connect(command, layer.GetInputPort("coarse_command"))
            builder.Connect(coarse.GetOutputPort("desired_position"),
                            layer.GetInputPort("desired_position"))
            builder.Connect(sensor.GetOutputPort("measured"),
                            layer.GetInputPort("measured_position"))
            builder.Connect(arm.GetOutputPort("configuration"),
                            layer.GetInputPort("configuration"))
            command = layer.GetOutputPort("command")
        builder.Connect(command, servos.GetInputPort("command"))
        return coarse, arm, servos

    def ports(made):
        coarse, arm, servos = made
        return {"desired": coarse.GetOutputPort("desired_position"),
                "tip": arm.GetOutputPort("tip_position"),
                "model_tip": arm.GetOutputPort("model_tip_position"),
                "lengths": servos.GetOutputPort("lengths")}

    return _run(wire, duration, ports)


ERROR = LinearErrorModel(gain=((0.008, 0.0, 0.004), (0.0, 0.0, 0.0), (0.003, 0.0, -0.01)),
                         offset=(0.0006, 0.0, -0.0008), reference=(0.0, 0.0, 0.93))


def test_coarse_positioning_reaches_each_control_point_in_the_model():
    times, points = square_control_points([0.0, 0.0, 0.93], 0.10, 0.0125, 2)
    times, points = times[:4], points[:4]
    (coarse, _, _), _, logs = _tracking(points, times, False, None, times[-1])
    t, model_tip = logs["model_tip"]
    t_l, lengths = logs["lengths"]
    for j, tj in enumerate(times):
        i = int(np.argmin(np.abs(t - tj)))
        assert abs(t[i] - tj) < 1e-9
        # the servos follow the ramp exactly (feed-forward), so at t_j the model's tip is
        # at the control point, and the lengths are the module IK of the solution there
        assert np.linalg.norm(model_tip[i] - points[j]) < 2e-6
        q_j = coarse.solution(j) if j else coarse.initial_configuration()
        assert np.allclose(lengths[i], geometry.actuator_lengths(q_j.reshape(2, 3)).ravel(),
                           atol=2e-6)
        ext = geometry.actuator_extensions(q_j.reshape(2, 3))
        assert np.all(np.abs(ext) <= geometry.TRUSSARM_II.stroke + 1e-9)
    # between points each actuator moves at the constant speed Δk/ΔT
    mid = (t_l > times[1] + 0.2) & (t_l < times[2] - 0.2)
    rate = np.diff(lengths[mid], axis=0) / np.diff(t_l[mid])[:, None]
    assert np.allclose(rate, rate[0], atol=1e-6)


def test_coarse_positioning_alone_keeps_the_model_error_and_fine_positioning_removes_it():
    point = np.array([0.02, 0.0, 0.92])
    times = np.array([0.0, 1.0, 2.0, 3.0])
    points = np.tile(point, (4, 1))
    _, _, coarse_logs = _tracking(points, times, False, ERROR, 3.0)
    _, _, fine_logs = _tracking(points, times, True, ERROR, 3.0)
    expected = np.linalg.norm(ERROR.apply(point) - point)  # G (x − x_ref) + b
    tip = coarse_logs["tip"][1][-1]
    assert np.linalg.norm(tip - point) == pytest.approx(expected, rel=1e-4)
    assert np.linalg.norm(fine_logs["tip"][1][-1] - point) < 1e-3 * expected


def test_fine_positioning_rejects_a_step_above_one():
    with pytest.raises(ParameterError, match="gain"):
        FinePositioning(2, period=0.1, gain=1.5)


def test_fine_positioning_ends_the_run_as_its_failure_on_a_non_finite_measurement():
    """A NaN measurement has no correction: the sample at t = T returns the kernel's
    refusal as ``EventStatus.Failed`` (the simulator's report of a failed event, not the
    kernel's ``ParameterError`` raised through it), the block named."""
    modules = 2
    layer = FinePositioning(modules, period=0.1, tool=ZERO_TOOL)
    layer.set_name("fine")
    context = layer.CreateDefaultContext()
    q = np.tile(geometry.home_configuration(geometry.TRUSSARM_II), modules)
    layer.GetInputPort("coarse_command").FixValue(context, np.zeros(3 * modules))
    layer.GetInputPort("desired_position").FixValue(context, [0.0, 0.0, 1.0])
    layer.GetInputPort("measured_position").FixValue(context, [np.nan, 0.0, 1.0])
    layer.GetInputPort("configuration").FixValue(context, q)
    simulator = Simulator(layer, context)
    simulator.AdvanceTo(0.05)  # no sample before T: nothing read yet
    with pytest.raises(RuntimeError) as err:
        simulator.AdvanceTo(0.2)
    text = str(err.value)
    assert text.startswith("Simulator stopped at time 0.1 because System failed with "
                           'message: "delta_v: expected finite values'), text
    assert text.endswith(' in block fine (FinePositioning)"'), text


def test_coarse_positioning_refuses_an_unreachable_first_point_by_name():
    with pytest.raises(ParameterError, match="points"):
        CoarsePositioning([0.0, 1.0], [[0.0, 0.0, 3.0], [0.0, 0.0, 3.0]], 2, tool=ZERO_TOOL)


def test_rate_resolution_moves_the_tip_at_the_commanded_velocity_on_the_optimal_manifold():
    modules = 4
    task = chain.Task(modules=modules, tool=ZERO_TOOL)
    cost = redundancy.QuadraticCost.home(modules)
    start = np.array([0.2, 0.0, 1.8])
    q0 = redundancy.solve_configuration(start, task, cost, cost.home).q
    velocity = np.array([-0.05, 0.0, 0.02])

    def wire(builder):
        source = builder.AddSystem(ConstantVectorSource(velocity))
        rmrc = builder.AddSystem(RateResolution(q0, modules, tool=ZERO_TOOL, cost=cost))
        builder.Connect(source.get_output_port(), rmrc.GetInputPort("desired_velocity"))
        return rmrc

    rmrc, context, logs = _run(wire, 1.0, lambda r: {"tip": r.GetOutputPort("tip_position")})
    t, tip = logs["tip"]
    assert np.allclose(tip, start + np.outer(t, velocity), atol=1e-6)
    q1 = rmrc.GetOutputPort("configuration").Eval(rmrc.GetMyContextFromRoot(context))
    assert np.max(np.abs(redundancy.optimality_residual(q1, task, cost))) < 1e-6


# --------------------------------------------------------------------------- the view


def test_truss_members_are_the_module_struts_carried_through_the_chain():
    q = np.array([0.1, -0.05, 0.47, -0.08, 0.12, 0.50])
    start, end = truss_members(q, 2)
    per = len(geometry.MEMBERS)
    assert start.shape == (2 * per, 3)
    lengths = np.linalg.norm(end - start, axis=1)
    for i in range(2):
        actuators = lengths[i * per + np.asarray(geometry.ACTUATOR_MEMBERS)]
        assert np.allclose(actuators, geometry.actuator_lengths(q.reshape(2, 3)[i]), atol=1e-12)
    # module 1 is drawn in the world frame as module_nodes gives it
    nodes = geometry.module_nodes(q[:3])
    pairs = np.asarray(geometry.MEMBERS)
    assert np.allclose(start[:per], nodes[pairs[:, 0]])
    # the chain's tip (no tool) is the centroid of the last module's top triangle
    x, _ = chain.forward_kinematics(q, tool=ZERO_TOOL)
    top = [k for k, name in enumerate(geometry.NODE_NAMES) if name.startswith("b1_")]
    world = geometry.module_nodes(q[3:])[top]
    R1 = chain.module_rotation(q[0], q[1])
    p1 = 0.5 * q[2] * (np.array([0, 0, 1.0]) + R1 @ [0, 0, 1.0])
    assert np.allclose((world @ R1.T + p1).mean(axis=0), x, atol=1e-12)


def test_a_shorter_chain_takes_the_first_modules_speed_limits():
    # the two-module tracking arm: modules 1 and 2 of Trussarm II (1.35 and 2.63 cm/s)
    assert np.allclose(actuator_speed_limits(2), actuator_speed_limits(4)[:6])


def test_two_contexts_of_one_tracking_loop_simulate_interleaved_as_each_alone():
    """Every piece of state in the Context: two Contexts of one two-layer loop (fine
    positioning on a built arm, a noisy sensor), the second started from a different
    servo state, advanced alternately in 0.1 s steps give the same logs as each simulated
    alone; evaluating the arm's outputs again, in another order, changes nothing."""
    import dataclasses as dc

    from pydrake.systems.analysis import Simulator

    from diagrams.experiments import trussarm as family
    from diagrams.scenario import load_scenario
    from diagrams.simulation import loggers

    scenario = load_scenario("trussarm_square_fine")
    c = dc.replace(scenario.controller, sensor=dc.replace(scenario.controller.sensor,
                                                          noise=2e-5))
    assert c.fine.enabled
    built = family.build_tracking_loop(c)
    diagram = built.diagram
    sinks = loggers(diagram)
    servos = diagram.GetSubsystemByName("actuator_servos")

    def fresh(offset):
        context = built.context()
        sub = servos.GetMyMutableContextFromRoot(context)
        x = sub.get_continuous_state_vector().CopyToVector()
        sub.get_mutable_continuous_state_vector().SetFromVector(x + offset)
        return context

    def logs(context):
        return {name: (s.GetLog(s.GetMyContextFromRoot(context)).sample_times().copy(),
                       s.GetLog(s.GetMyContextFromRoot(context)).data().copy())
                for name, s in sinks.items()}

    end, offsets = 6.0, (0.0, 2e-3)
    alone = []
    for offset in offsets:
        sim = Simulator(diagram, fresh(offset))
        sim.AdvanceTo(end)
        alone.append(logs(sim.get_context()))
    sims = [Simulator(diagram, fresh(offset)) for offset in offsets]
    for t in np.arange(0.1, end + 1e-9, 0.1):
        for sim in sims:
            sim.AdvanceTo(min(t, end))
    for sim, expected in zip(sims, alone):
        got = logs(sim.get_context())
        for name, (t, data) in expected.items():
            assert np.array_equal(got[name][0], t), name
            assert np.allclose(got[name][1], data, rtol=0, atol=1e-12), name
    assert not np.allclose(alone[0]["lengths"][1][:, 0], alone[1]["lengths"][1][:, 0])
    arm = diagram.GetSubsystemByName("trussarm")
    context = sims[0].get_context()
    sub = arm.GetMyContextFromRoot(context)
    names = ("tip_position", "configuration", "model_tip_position")
    first = [arm.GetOutputPort(n).Eval(sub).copy() for n in names]
    again = [arm.GetOutputPort(n).Eval(sub).copy() for n in reversed(names)][::-1]
    for a, b in zip(first, again):
        assert np.array_equal(a, b)
