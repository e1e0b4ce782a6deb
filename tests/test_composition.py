"""Loops that compose (#27 item 3): every shipped family's built Diagram exports its
logged signals as output ports of the same names (``docs/guide_compose.md``), a joint-PD
loop can take its command on an input port, and a shipped loop runs as a subsystem of a
larger diagram."""

import re
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.analysis import linearize
from diagrams.builders import begin_loop, close_loop
from diagrams.experiments import family
from diagrams.experiments.joint_pd import build_joint_pd_loop
from diagrams.robots import RobotSource
from diagrams.scenario import load_scenario
from diagrams.simulation import logged_names, simulate
from systems.joint_pd.blocks import PdGravityController, PdGravityParams

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide_compose.md"

#: One short shipped scenario per family and the main signals docs/guide_compose.md
#: names for it (plant state, actuation, task error where the family has them).
MAIN_SIGNALS = {
    "puma_pd_gravity": ["state", "torque"],
    "wu_lin_ex1_drrac": ["state", "torque", "p_WE"],
    "puma_ik_near_wrist": ["dls.q", "dls.qdot", "dls.task_error", "desired_pose"],
    "planar_4link_clik_both": ["q", "qdot", "task_error"],
    "trussarm_square_fine": ["configuration", "command", "tip", "desired"],
    "three_link_mrac": ["state", "voltage", "torque", "error"],
}


def _documented_names(tag: str) -> set:
    """The port names the guide's table lists in the row of family ``tag``."""
    for line in GUIDE.read_text().splitlines():
        if line.startswith("|") and f"`{tag}`" in line.split("|")[1]:
            return set(re.findall(r"`([^`]+)`", "|".join(line.split("|")[2:])))
    raise AssertionError(f"no row for {tag} in {GUIDE.name}")


@pytest.mark.parametrize("name", sorted(MAIN_SIGNALS))
def test_outputs_are_the_logged_signals(name):
    scenario = load_scenario(name)
    built = family(scenario).build(scenario)
    diagram = built.diagram
    names = built.output_names()
    # one output per logged signal, of the signal's name, and the main signals among them
    assert sorted(names) == sorted(logged_names(diagram))
    assert set(MAIN_SIGNALS[name]) <= set(names)
    tag = "!" + type(scenario.controller).__name__
    assert set(MAIN_SIGNALS[name]) <= _documented_names(tag)
    # the port carries the logger's signal: equal to the t = 0 sample of a short run
    simulator = Simulator(diagram, built.context())
    simulator.Initialize()
    context = simulator.get_context()
    result = simulate(diagram, 0.01, built.context())
    assert result.ok, result.status
    for port in names:
        assert result[port].t[0] == 0.0
        np.testing.assert_allclose(diagram.GetOutputPort(port).Eval(context),
                                   result[port].data[0], rtol=0, atol=1e-12, err_msg=port)
    if "state" in names:  # Drake's [q; v] of the simulated plant
        plant_context = built.plant.GetMyContextFromRoot(context)
        np.testing.assert_array_equal(diagram.GetOutputPort("state").Eval(context),
                                      built.plant.get_state_output_port().Eval(plant_context))
        np.testing.assert_array_equal(result["state"].data[0], built.x0)


PUMA = RobotSource(name="puma560")
Q_D = np.deg2rad([15.0, -75.0, 80.0, 10.0, 25.0, 30.0])
Q_0 = Q_D + np.deg2rad([3.0, -3.0, 3.0, 4.0, -4.0, 4.0])
# the PUMA gains of docs/guide_controller.md (N·m/rad, N·m·s/rad)
K_P = np.diag([300.0, 300.0, 150.0, 15.0, 15.0, 8.0])
K_D = np.diag([60.0, 60.0, 30.0, 1.5, 1.5, 0.8])


def _pd_loop(export: bool):
    start = begin_loop(PUMA, export_command=export)
    return build_joint_pd_loop(PUMA, PdGravityParams(K_P=K_P, K_D=K_D), Q_D, Q_0,
                               log_period=0.01, start=start)


def test_exported_command_replaces_the_source():
    closed, open_ = _pd_loop(False), _pd_loop(True)
    assert closed.input_names() == [] and open_.input_names() == ["desired_state"]
    assert open_.output_names() == closed.output_names() == ["state", "torque"]
    np.testing.assert_array_equal(open_.commands["desired_state"], np.r_[Q_D, np.zeros(6)])
    # no constant source left behind in the open loop
    assert "desired_state" not in [s.get_name() for s in open_.diagram.GetSystems()]
    # Built.context() fixes the command at the scenario's value: the same run
    a = simulate(closed.diagram, 0.1, closed.context())
    b = simulate(open_.diagram, 0.1, open_.context())
    assert a.ok and b.ok
    np.testing.assert_allclose(b["state"].data, a["state"].data, rtol=0, atol=1e-12)
    # a different command moves the arm elsewhere: the input is really read
    context = open_.context()
    open_.diagram.GetInputPort("desired_state").FixValue(context, np.r_[Q_0, np.zeros(6)])
    at_rest = simulate(open_.diagram, 0.1, context)
    np.testing.assert_allclose(at_rest["torque"].data[0],
                               a["torque"].data[0] + K_P @ (Q_0 - Q_D), rtol=0, atol=1e-9)


def test_unfixed_command_input_is_named():
    built = _pd_loop(True)
    bare = built.context(fix_commands=False)
    with pytest.raises(ValueError, match="input port 'desired_state' has no value"):
        linearize(built.diagram, bare)
    result = simulate(built.diagram, 0.05, bare)
    assert not result.ok and "desired_state" in result.status and "not connected" in result.status


def test_export_command_needs_a_constant_source():
    start = begin_loop(PUMA)
    controller = start.builder.AddSystem(
        PdGravityController(start.model.plant, start.model.context, K_P=K_P, K_D=K_D))
    desired = start.builder.AddSystem(LeafSystem())
    desired.DeclareVectorOutputPort("y", 12, lambda context, out: out.SetFromVector(
        np.zeros(12)))
    with pytest.raises(ValueError, match="export_command: .* not a constant"):
        close_loop(start, controller, desired, "desired_state", Q_0, export_command=True)


class PdLyapunov(LeafSystem):
    """``V = ½ vᵀ M(q) v + ½ (q − q_d)ᵀ K_P (q − q_d)`` from a ``[q; v]`` input: PD with
    exact gravity compensation has ``V̇ = −vᵀ K_D v ≤ 0`` (Spong, Hutchinson & Vidyasagar,
    Robot Modeling and Control, 2006, ch. 8)."""

    def __init__(self, plant, K_P, q_d):
        super().__init__()
        self._plant, self._context = plant, plant.CreateDefaultContext()
        self._K_P, self._q_d = np.asarray(K_P), np.asarray(q_d)
        n = plant.num_positions()
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorOutputPort("V", 1, self._calc)

    def _calc(self, context, out: BasicVector):
        x = self.get_input_port().Eval(context)
        n = self._q_d.size
        self._plant.SetPositionsAndVelocities(self._context, x)
        M = self._plant.CalcMassMatrix(self._context)
        e, v = x[:n] - self._q_d, x[n:]
        out.SetAtIndex(0, 0.5 * v @ M @ v + 0.5 * e @ self._K_P @ e)


def test_a_shipped_loop_embedded_in_a_larger_diagram():
    built = _pd_loop(True)
    outer = DiagramBuilder()
    loop = outer.AddSystem(built.diagram)
    command = outer.AddSystem(ConstantVectorSource(np.r_[Q_D, np.zeros(6)]))
    outer.Connect(command.get_output_port(), loop.GetInputPort("desired_state"))
    energy = outer.AddSystem(PdLyapunov(built.model.plant, K_P, Q_D))
    outer.Connect(loop.GetOutputPort("state"), energy.get_input_port())
    LogVectorOutput(energy.get_output_port(), outer, 0.01).set_name("V")
    LogVectorOutput(loop.GetOutputPort("state"), outer, 0.01).set_name("outer_state")
    diagram = outer.Build()
    context = diagram.CreateDefaultContext()
    built.plant.SetPositionsAndVelocities(built.plant.GetMyMutableContextFromRoot(context),
                                          built.x0)
    result = simulate(diagram, 0.2, context)
    assert result.ok, result.status
    inner = result[f"{built.diagram.get_name()}/state"]
    np.testing.assert_array_equal(result["outer_state"].t, inner.t)
    np.testing.assert_array_equal(result["outer_state"].data, inner.data)
    V = result["V"].data[:, 0]
    assert np.all(np.diff(V) <= 1e-9 * V[0])  # non-increasing, to integration error
    assert V[-1] < 0.5 * V[0]


def test_resolved_acceleration_loop_exports_its_pose_command():
    from pydrake.math import RigidTransform
    from diagrams.experiments.resolved_acceleration import build_resolved_acceleration_loop
    from systems.resolved_acceleration.blocks import ResolvedAccelerationParams, pose_vector

    start = begin_loop(PUMA, export_command=True)
    frame = start.robot.end_effector
    X_WD = RigidTransform([0.4, 0.1, 0.5])
    built = build_resolved_acceleration_loop(
        PUMA, ResolvedAccelerationParams(method="rac", period=0.0), frame, X_WD, Q_0,
        start=start)
    assert built.input_names() == ["desired_pose"]
    np.testing.assert_array_equal(built.commands["desired_pose"], pose_vector(X_WD))
    # the exported input feeds the controller: its torque at t = 0 depends on the command
    context = built.context()
    far = built.context()
    built.diagram.GetInputPort("desired_pose").FixValue(
        far, pose_vector(RigidTransform([0.5, 0.1, 0.5])))
    torque = built.diagram.GetOutputPort("torque")
    assert not np.allclose(torque.Eval(context), torque.Eval(far))


# --------------------------------------------------------------- every family's build(...)

#: One short shipped scenario per family and the command inputs its
#: ``build(scenario, export_command=True)`` has (docs/guide_compose.md, third column).
COMMAND_INPUTS = {
    "puma_pd_gravity": ["desired_state"],
    "wu_lin_ex1_drrac": ["desired_pose"],
    "puma_ik_near_wrist": ["desired_pose", "desired_twist"],
    "planar_4link_clik_both": ["desired_pose", "desired_twist"],
    "trussarm_square_fine": ["command", "command_rate", "desired_position"],
    "trussarm_velocity_nt20": ["held_velocity", "position"],
    "trussarm_performance": ["command"],
    "three_link_mrac": ["desired_state"],
}
RUN = 0.1  # s


def _open_run(built, duration=RUN):
    """A run of an exported loop reproducing its closed twin: the constant commands fixed
    by ``built.context()``, or the trajectory ``built.command_source`` wired by name."""
    if built.command_source is None:
        return simulate(built.diagram, duration, built.context())
    outer = DiagramBuilder()
    loop = outer.AddSystem(built.diagram)
    source = outer.AddSystem(built.command_source)
    for name in built.input_names():
        outer.Connect(source.GetOutputPort(name), loop.GetInputPort(name))
    diagram = outer.Build()
    return simulate(diagram, duration, diagram.CreateDefaultContext())


@pytest.mark.parametrize("name", sorted(COMMAND_INPUTS))
def test_every_family_exports_its_command(name):
    scenario = load_scenario(name)
    fam = family(scenario)
    closed = fam.build(scenario)
    again = fam.build(scenario, export_command=False)
    built = fam.build(scenario, export_command=True)
    assert closed.input_names() == again.input_names() == []
    assert built.input_names() == COMMAND_INPUTS[name]
    tag = "!" + type(scenario.controller).__name__
    assert set(built.input_names()) <= _documented_names(tag)
    a = simulate(closed.diagram, RUN, closed.context())
    a2 = simulate(again.diagram, RUN, again.context())
    b = _open_run(built)
    assert a.ok and a2.ok and b.ok, (a.status, a2.status, b.status)
    prefix = "" if built.command_source is None else f"{built.diagram.get_name()}/"
    for logger in closed.output_names():  # export_command=False: the run of today
        np.testing.assert_array_equal(a2[logger].data, a[logger].data, err_msg=logger)
        if logger in built.output_names():  # the exported loop: the same run
            np.testing.assert_array_equal(b[prefix + logger].t, a[logger].t)
            np.testing.assert_allclose(b[prefix + logger].data, a[logger].data, rtol=0,
                                       atol=1e-12, err_msg=logger)
    if built.command_source is not None:  # a trajectory: no value fixes it
        assert built.commands == {}
        with pytest.raises(ValueError, match=f"input port.*{built.input_names()[0]}.*"
                                             "command_source"):
            built.context()
    else:
        assert sorted(built.commands) == built.input_names()


def _fixed(built, **values):
    context = built.context(fix_commands=False)
    for port, value in values.items():
        built.diagram.GetInputPort(port).FixValue(context, np.asarray(value, float))
    return context


def test_joint_pd_command_input_moves_the_torque_by_K_P():
    scenario = load_scenario("puma_pd_gravity")
    built = family(scenario).build(scenario, export_command=True)
    dq = np.deg2rad([2.0, -1.0, 1.0, 3.0, -2.0, 1.0])
    x_d = built.commands["desired_state"]
    torque = built.diagram.GetOutputPort("torque")
    period = scenario.controller.period  # sampled: the torque held from the t = 0 update

    def first_torque(context):
        simulator = Simulator(built.diagram, context)
        simulator.AdvanceTo(0.5 * period if period > 0 else 0.0)
        return torque.Eval(simulator.get_context())

    shifted = _fixed(built, desired_state=x_d + np.r_[dq, np.zeros(6)])
    K_P = np.asarray(scenario.controller.K_P, float)  # the scenario's N·m/rad
    # both runs start at the same state: the law's difference is K_P (q_d' − q_d)
    np.testing.assert_allclose(first_torque(shifted) - first_torque(built.context()),
                               K_P * dq, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["wu_lin_ex1_drrac"])
def test_resolved_acceleration_end_point_moves_toward_a_new_target(name):
    from systems.resolved_acceleration.blocks import pose_vector
    from pydrake.math import RigidTransform

    scenario = load_scenario(name)
    built = family(scenario).build(scenario, export_command=True)
    dp = np.array([0.0, 0.0, 0.05])
    moved = RigidTransform(built.X_WD.rotation(), built.X_WD.translation() + dp)
    a = simulate(built.diagram, RUN, built.context())
    b = simulate(built.diagram, RUN, _fixed(built, desired_pose=pose_vector(moved)))
    assert a.ok and b.ok
    shift = b["p_WE"].data[-1] - a["p_WE"].data[-1]
    assert shift @ dp > 0.5 * np.linalg.norm(shift) * np.linalg.norm(dp)


@pytest.mark.parametrize("name,error", [("puma_ik_near_wrist", "dls.task_error"),
                                        ("planar_4link_clik_both", "task_error")])
def test_clik_tracks_a_pose_given_on_its_input(name, error):
    """A constant pose ``dp`` away from the start on ``desired_pose`` (zero twist): the
    first task error (position rows, ``p_d − p``) is ``dp`` and CLIK (``q̇ = J⁻¹ K e``)
    shrinks it."""
    from pydrake.math import RigidTransform
    from diagrams.experiments.singularity_robust import position_rows
    from systems.common.kinematics import pose_vector

    scenario = load_scenario(name)
    built = family(scenario).build(scenario, export_command=True)
    dp = np.array([0.01, -0.01, 0.0])
    target = RigidTransform(built.X_0.rotation(), built.X_0.translation() + dp)
    result = simulate(built.diagram, RUN, _fixed(built, desired_pose=pose_vector(target),
                                                 desired_twist=np.zeros(6)))
    assert result.ok, result.status
    rows = position_rows(built.task)
    e = result[error].data[:, rows]
    np.testing.assert_allclose(e[0], dp[:len(rows)] if len(rows) < 3 else dp, atol=1e-9)
    assert np.linalg.norm(e[-1]) < 0.5 * np.linalg.norm(e[0])


def test_trussarm_servos_follow_a_command_given_on_the_input():
    scenario = load_scenario("trussarm_square_fine")
    built = family(scenario).build(scenario, export_command=True)
    L0 = built.coarse.initial_lengths()
    desired = built.coarse.GetOutputPort("desired_position").Eval(
        built.coarse.CreateDefaultContext())
    delta = np.where(np.arange(L0.size) % 2 == 0, 1e-3, -1e-3)  # m

    def lengths(command):
        context = _fixed(built, command=command, command_rate=np.zeros(L0.size),
                         desired_position=desired)
        result = simulate(built.diagram, RUN, context)
        assert result.ok, result.status
        return result["lengths"].data[-1]

    moved = lengths(L0 + delta) - lengths(L0)
    assert moved @ delta > 0.5 * np.linalg.norm(moved) * np.linalg.norm(delta)


def test_mrac_reference_model_follows_the_command_input():
    scenario = load_scenario("three_link_mrac")
    built = family(scenario).build(scenario, export_command=True)
    x_d = built.commands["desired_state"]
    n = x_d.size // 2
    dq = np.full(n, np.deg2rad(5.0))
    a = simulate(built.diagram, RUN, built.context())
    b = simulate(built.diagram, RUN, _fixed(built, desired_state=x_d + np.r_[dq, np.zeros(n)]))
    assert a.ok and b.ok
    shift = b["reference_state"].data[-1, :n] - a["reference_state"].data[-1, :n]
    assert np.all(shift * dq > 0)
    # the plant itself is not commanded directly: at t = 0 only the reference differs
    np.testing.assert_array_equal(b["state"].data[0], a["state"].data[0])
