"""The catalogue's published arms (Panda, UR5, xArm7) under the dynamics families (#27 item 1).

The Panda's file couples its two finger joints with a URDF ``<mimic>``, which Drake parses
into a coupler constraint that no continuous-time plant simulates ("Continuous time does
not support constraints" at t = 0). The catalogue welds the fingers closed
(``NamedRobot.welded_joints``), in the simulated plant and the controller model alike, so
the Panda is a 7-joint arm under every family.

Scenarios are the shipped ``ur5_pd_gravity`` (joint PD + gravity compensation) and
``xarm7_drrac_pose`` (DRRAC, full pose task) with the robot, the start, the command and the
duration edited; runs are 0.3 s (the xArm7's DRRAC 0.1 s: its 0.3 ms period and stiff wrist
damping make it the slowest).
"""

import dataclasses as dc
import re

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from diagrams.execution import execute
from diagrams.robots import (ROBOTS, RobotModelError, RobotSource, parse_xml,
                             weld_joints, add_robot_plant, example_robot_data_dir,
                             make_controller_model)
from diagrams.scenario import load_scenario, validate
from diagrams.testing import assert_lyapunov_decreasing

pytestmark = [
    pytest.mark.skipif(example_robot_data_dir() is None,
                       reason="example-robot-data is not installed"),
    pytest.mark.filterwarnings("ignore::diagrams.robots.ScenarioWarning"),
]

#: Start poses (deg): the Panda's catalogue 'ready' pose, ur5_pd_gravity's start, the
#: xArm7's catalogue 'home' pose; all away from singular configurations.
STARTS = {
    "panda": [0, -45, 0, -135, 0, 90, 45],
    "ur5": [0, -60, 60, -90, -90, 0],
    "xarm7": [0, -30, 0, 30, 0, 60, 0],
}
#: Natural frequency (rad/s) of the joint PD gains, the rule of ur5_pd_gravity.yaml:
#: K_P = M_ii w^2, K_D = 2 M_ii w (critical damping of each joint alone).
PD_OMEGA = 8.0
#: Initial joint speed (deg/s, every joint) the PD loop must absorb.
V0_DEG_S = 10.0
#: DRRAC gains of xarm7_drrac_pose.yaml: K_P = 64 = w^2, K_D = 16 = 2 w, w = 8 rad/s.
RAC_OMEGA = 8.0
#: The commanded pose: the end effector's at the start pose + this many degrees per joint.
RAC_OFFSET_DEG = 5.0


def _robot(scenario, name):
    scenario.robot.name = name
    scenario.robot.end_effector = ROBOTS[name].end_effector


def _model_at(name, q_deg):
    model = make_controller_model(RobotSource(name=name))
    context = model.context.Clone()
    model.plant.SetPositions(context, np.deg2rad(q_deg))
    return model, context


def test_catalogue_states_each_arms_joints():
    """Each entry's ``joints`` starts with the number of joint values its model takes."""
    for name, info in ROBOTS.items():
        plant = make_controller_model(RobotSource(name=name)).plant
        assert int(info.joints.split()[0]) == plant.num_positions(), (name, info.joints)


def test_panda_fingers_welded_in_both_plants():
    """7 joints and no constraint in the simulated plant and the controller model; the
    welded fingers are still there (their mass rides on the hand, their meshes drawn)."""
    source = RobotSource(name="panda")
    plant, scene_graph, robot = add_robot_plant(DiagramBuilder(), source)
    model = make_controller_model(source)
    for p in (plant, model.plant):
        assert (p.num_positions(), p.num_velocities(), p.num_constraints()) == (7, 7, 0)
    # the masses the file gives its links, fingers included
    file_mass = sum(float(m) for m in re.findall(r'<mass value="([^"]+)"',
                                                 robot.path.read_text()))
    context = model.plant.CreateDefaultContext()
    assert model.plant.CalcTotalMass(context) == pytest.approx(file_mass, rel=1e-12)
    finger = plant.GetBodyByName("panda_leftfinger")
    inspector = scene_graph.model_inspector()
    assert inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(finger.index()),
                                   Role.kIllustration)


def test_welding_a_mimicked_joint_alone_is_refused(tmp_path):
    text = """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="prismatic"><parent link="a"/><child link="b"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
      <joint name="j2" type="prismatic"><parent link="a"/><child link="c"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j1"/></joint>
    </robot>"""
    path = tmp_path / "r.urdf"
    with pytest.raises(RobotModelError, match="'j2' mimics the welded joint 'j1'"):
        weld_joints(parse_xml(text.encode()), ("j1",), path)
    with pytest.raises(RobotModelError, match="no joint 'j3' to weld"):
        weld_joints(parse_xml(text.encode()), ("j3",), path)
    document = parse_xml(text.encode())
    assert weld_joints(document, ("j1", "j2"), path)
    assert [j.get("type") for j in document[0].iter("joint")] == ["fixed", "fixed"]
    assert document[0].find("joint/mimic") is None


@pytest.mark.parametrize("name", sorted(STARTS))
def test_joint_pd_gravity_holds_each_arm(name):
    """Joint PD + gravity compensation, started at its target with every joint moving at
    10 deg/s. With the plant's own gravity cancelled, V = v'M(q)v/2 + e'K_P e/2 is a
    Lyapunov function (dV/dt = -v'(K_D + joint damping)v): it never increases, so no
    joint strays beyond sqrt(2 V(0) / K_P,i), and the loop dissipates: V(0.3 s) < V(0)/4
    (one joint alone, critically damped, keeps e^(-2wT)((1-wT)^2 + (wT)^2) = 6 % after
    wT = 2.4). The gravity the controller cancels is large against these gains: its static
    sag g_i / K_P,i would exceed 1 deg on some joint."""
    q0 = STARTS[name]
    model, context = _model_at(name, q0)
    plant = model.plant
    M = np.diag(plant.CalcMassMatrix(context))
    K_P, K_D = M * PD_OMEGA ** 2, 2 * M * PD_OMEGA
    g = plant.CalcGravityGeneralizedForces(context)
    assert np.rad2deg(np.max(np.abs(g) / K_P)) > 1.0
    s = load_scenario("ur5_pd_gravity")
    _robot(s, name)
    s.initial.q, s.command.q = list(q0), list(q0)
    s.initial.v = [V0_DEG_S] * len(q0)
    s.controller = dc.replace(s.controller, K_P=K_P.tolist(), K_D=K_D.tolist())
    s.duration = 0.3
    validate(s)
    built, result, metrics = execute(s)
    assert result.status == "ok"
    state = result["state"]
    n = len(q0)
    e = state.data[:, :n] - np.deg2rad(q0)
    V = []
    for e_k, x_k in zip(e, state.data):
        plant.SetPositions(context, x_k[:n])
        v = x_k[n:]
        V.append(0.5 * v @ plant.CalcMassMatrix(context) @ v + 0.5 * e_k @ (K_P * e_k))
    V = np.asarray(V)
    # (the sampled law's 1 ms hold: allow 1e-4 V(0) per logged step)
    assert_lyapunov_decreasing(state.t, V, tolerance=1e-4 * V[0])
    assert np.all(np.abs(e).max(axis=0) <= np.sqrt(2 * V[0] / K_P))
    assert V[-1] < V[0] / 4


@pytest.mark.parametrize("name", sorted(STARTS))
def test_resolved_acceleration_reaches_a_pose_on_each_arm(name):
    """DRRAC (exact model) on a full pose step: the closed loop is e'' + K_D e' + K_P e = 0
    per task component, so the position error from rest decays as (1 + wt) e^(-wt) with
    w = 8 rad/s; the measured error stays within 2 % of e0 of that curve, and the
    orientation error decreases too."""
    q0 = STARTS[name]
    model, context = _model_at(name, q0)
    frame = model.plant.GetFrameByName(ROBOTS[name].end_effector)
    X0 = frame.CalcPoseInWorld(context)
    model.plant.SetPositions(context, np.deg2rad(np.asarray(q0) + RAC_OFFSET_DEG))
    X_goal = frame.CalcPoseInWorld(context)
    s = load_scenario("xarm7_drrac_pose")
    _robot(s, name)
    s.initial.configuration, s.initial.q = "", list(q0)
    s.command.position = X_goal.translation().tolist()
    s.command.rpy = np.rad2deg(RollPitchYaw(X_goal.rotation()).vector()).tolist()
    s.duration = 0.1 if name == "xarm7" else 0.3
    validate(s)
    built, result, metrics = execute(s)
    assert result.status == "ok"
    p = result["p_WE"]
    e = np.linalg.norm(p.data - X_goal.translation(), axis=1)
    assert e[0] == pytest.approx(np.linalg.norm(X0.translation() - X_goal.translation()))
    ideal = e[0] * (1 + RAC_OMEGA * p.t) * np.exp(-RAC_OMEGA * p.t)
    assert np.max(np.abs(e - ideal)) < 0.02 * e[0]
    assert e[-1] < 0.9 * e[0]
    angle0 = X_goal.rotation().multiply(X0.rotation().inverse()).ToAngleAxis().angle()
    assert metrics["final_orientation_error_rad"] < 0.9 * angle0


def test_differential_ik_runs_the_seven_joint_panda():
    """The welded Panda (7 joints) under differential IK: a 0.3 s line to a point 8 cm
    away, tracked within 1 mm by the pseudoinverse and by DLS."""
    s = load_scenario("ur5_ik_near_wrist")
    _robot(s, "panda")
    s.initial.q = list(STARTS["panda"])
    s.controller = dc.replace(
        s.controller, strategies=[st for st in s.controller.strategies
                                  if st.kind in ("pseudoinverse", "dls")],
        singular_joint=6,
        trajectory=dc.replace(s.controller.trajectory, duration=0.3, start_time=0.0))
    s.command.position, s.command.rpy = [0.35, 0.05, 0.55], [180.0, 0.0, 0.0]
    s.duration = 0.4
    validate(s)
    built, result, metrics = execute(s)
    assert result.status == "ok"
    for kind in ("pseudoinverse", "dls"):
        assert metrics["strategies"][kind]["max_tracking_error"] < 1e-3


# ------------------------------------------------------------- MRAC on the published arms

#: Start poses of the 7-joint arms (deg): the catalogue's named configurations.
MRAC_START = {"panda": (0, -45, 0, -135, 0, 90, 45), "xarm7": (0, -30, 0, 30, 0, 60, 0)}


def _mrac_text(robot: str) -> str:
    """``ur5_mrac.yaml`` carried over to a 7-joint arm: the UR5's servo motors (three large
    at the shoulder and elbow, the rest small), its gains per joint, a 10° move of every
    joint from the catalogue's start pose, 0.2 s."""
    from diagrams.robots import ROBOTS

    q0 = MRAC_START[robot]
    big, small = 3, 4

    def joints(a, b):
        return "[" + ", ".join([repr(a)] * big + [repr(b)] * small) + "]"

    motors = "\n".join(f"    {key}: {joints(a, b)}" for key, (a, b) in {
        "J": (1.2e-4, 2.5e-5), "D": (5.0e-5, 2.0e-5), "K_T": (0.13, 0.05),
        "R": (0.4, 1.2), "K_b": (0.13, 0.05), "L": (8.0e-4, 1.0e-3),
        "gear_ratio": (101, 101), "rating": (48, 48)}.items())
    return f"""name: {robot}_mrac_short
robot: {{name: {robot}, end_effector: {ROBOTS[robot].end_effector}}}
controller: !ModelReferenceAdaptive
  K1: {[-100] * 7}
  K2: {[-25] * 7}
  adaptation: structure4
  R_gains: [0.5, 0.5, 0.5]
  S_gains: [0.5, 0.5, 0.5]
  plant_actuator: third_order
  plant_motors:
{motors}
  reference: {{K_P: {[55, 72, 33, 8, 8, 4.4, 4.4]}, K_D: {[27, 36, 17, 4, 4, 2.2, 2.2]},
              payload_kg: 1.0, q0: {list(q0)}}}
initial: {{q: {list(q0)}, unit: deg}}
command: {{q: {[q + 10 for q in q0]}, unit: deg}}
duration: 0.2
simulation: {{log_period: 0.005, accuracy: 1.0e-4}}
"""


@pytest.mark.parametrize("robot", sorted(MRAC_START))
def test_mrac_runs_on_the_seven_joint_arms(robot):
    """The adaptive family (DC motors, reference robot) on the Panda and the xArm7 with the
    UR5 scenario's motor data written inline: the run is ok, no motor is asked for more
    than its 48 V rating, and the arm follows the reference robot within a degree over
    the first 0.2 s of a 10° move (the error system's poles are at −5 and −20 1/s)."""
    from diagrams.scenario import parse_scenario

    scenario = parse_scenario(_mrac_text(robot), name=f"{robot}_mrac_short")
    built, result, metrics = execute(scenario)
    assert result.status == "ok", result.status
    assert max(metrics["max_demanded_voltage_per_motor"]) < 48.0
    assert max(metrics["max_tracking_error_deg"]) < 1.0, metrics["max_tracking_error_deg"]
