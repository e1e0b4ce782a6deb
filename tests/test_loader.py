"""The robot loader: named robots, published URDFs, controller models, errors."""

import warnings

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from diagrams.robots import (
    ModelPerturbation,
    RobotModelError,
    RobotSource,
    add_robot,
    add_robot_plant,
    example_robot_data_dir,
    make_controller_model,
)

GOOD_LINK = """<link name="l1"><inertial><mass value="1"/>
<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>"""
JOINT = """<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
<axis xyz="0 0 1"/></joint>"""


def write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_invalid_inertia_is_an_error_naming_the_file(tmp_path):
    bad = GOOD_LINK.replace('ixx="0.1"', 'ixx="5"')
    path = write(tmp_path, f'<robot name="r"><link name="base"/>{bad}{JOINT}</robot>')
    with pytest.raises(RobotModelError, match=r"arm\.urdf.*inertia"):
        add_robot(MultibodyPlant(0.0), RobotSource(file=str(path)))


def test_malformed_file_names_the_file(tmp_path):
    path = write(tmp_path, '<robot name="r"><link name="base">')
    with pytest.raises(RobotModelError, match=r"arm\.urdf"):
        add_robot(MultibodyPlant(0.0), RobotSource(file=str(path)))


def test_missing_file_and_unknown_robot():
    with pytest.raises(RobotModelError, match="robot.file: no such file"):
        RobotSource(file="/nonexistent/arm.urdf").resolve()
    with pytest.raises(RobotModelError, match="robot.name: unknown robot 'puma9'"):
        RobotSource(name="puma9").resolve()


def test_unknown_frame_lists_the_frames(puma):
    plant, _, robot = add_robot_plant(DiagramBuilder(), puma)
    with pytest.raises(RobotModelError, match="robot.end_effector: unknown frame 'hand'.*wrist_center"):
        robot.frame("hand", "robot.end_effector")


def test_floating_base_is_welded_at_named_frame(tmp_path):
    path = write(tmp_path, f'<robot name="r"><link name="base"/>{GOOD_LINK}{JOINT}</robot>')
    plant = MultibodyPlant(0.0)
    add_robot(plant, RobotSource(file=str(path), weld_frame="base"))
    plant.Finalize()
    assert plant.num_positions() == 1  # no 7-DOF floating joint
    with pytest.raises(RobotModelError, match="weld_frame: unknown frame 'nope'"):
        add_robot(MultibodyPlant(0.0), RobotSource(file=str(path), weld_frame="nope"))


def test_project_package_uri_resolves(tmp_path):
    text = '<robot name="w"><link name="base"/><link name="l1"><visual><geometry>' \
           '<mesh filename="package://manipulator_diagrams/none.obj"/></geometry></visual>' \
           '<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ' \
           'ixz="0" iyz="0"/></inertial></link>' + JOINT + '</robot>'
    path = write(tmp_path, text)
    # The URI resolves to the project folder; the mesh itself is missing, and the error
    # names the resolved path, which shows the package was found.
    from diagrams.robots import urdf_dir

    resolved = str(urdf_dir() / "none.obj")
    with pytest.raises(RobotModelError, match="resolved to") as info:
        add_robot_plant(DiagramBuilder(), RobotSource(file=str(path)))
    assert resolved in str(info.value) and "arm.urdf" in str(info.value)
    # an unknown package is an error naming the file and the package
    write(tmp_path, text.replace("manipulator_diagrams", "nopkg"), "other.urdf")
    with pytest.raises(RobotModelError, match=r"other\.urdf.*unknown package 'nopkg'"):
        add_robot_plant(DiagramBuilder(), RobotSource(file=str(tmp_path / "other.urdf")))


needs_erd = pytest.mark.skipif(example_robot_data_dir() is None,
                               reason="example-robot-data is not installed")


@needs_erd
@pytest.mark.parametrize("name,dofs", [("xarm7", 7), ("ur5", 6), ("panda", 7)])
def test_published_arms_load_as_they_are(name, dofs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plant, scene_graph, robot = add_robot_plant(DiagramBuilder(), RobotSource(name=name))
    assert plant.num_positions() == dofs  # the catalogue's Panda: fingers welded (ROBOTS['panda'].welded_joints)
    assert plant.num_velocities() == dofs
    robot.frame(robot.end_effector)
    # STL collision meshes are converted (tests/test_meshes.py), not dropped: no warning
    # about meshes, and every link that is drawn also collides.
    assert not [w for w in caught if "mesh" in str(w.message)], [str(w.message) for w in caught]
    inspector = scene_graph.model_inspector()
    for body in (plant.get_body(i) for i in plant.GetBodyIndices(robot.model)):
        frame = plant.GetBodyFrameIdOrThrow(body.index())
        if inspector.GetGeometries(frame, Role.kIllustration):
            assert inspector.GetGeometries(frame, Role.kProximity), body.name()
    assert inspector.NumGeometriesWithRole(Role.kProximity) >= dofs
    model = make_controller_model(RobotSource(name=name))
    ctx = model.plant.CreateDefaultContext()
    M = model.plant.CalcMassMatrix(ctx)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_payload_changes_model_only(puma):
    q = np.deg2rad([10, -70, 80, 20, 30, 40])
    builder = DiagramBuilder()
    plant, _, _ = add_robot_plant(builder, puma)
    exact = make_controller_model(puma)
    heavy = make_controller_model(puma, ModelPerturbation(payload_kg=2.0))

    def terms(p, ctx):
        p.SetPositions(ctx, q)
        return p.CalcMassMatrix(ctx), p.CalcGravityGeneralizedForces(ctx)

    M_plant, g_plant = terms(plant, plant.CreateDefaultContext())
    M0, g0 = terms(exact.plant, exact.context.Clone())
    M1, g1 = terms(heavy.plant, heavy.context.Clone())
    np.testing.assert_allclose(M0, M_plant, atol=1e-12)
    np.testing.assert_allclose(g0, g_plant, atol=1e-12)
    # Independent check of the gravity change: a 2 kg point at the wrist centre adds
    # -J_vᵀ m g to the generalized gravity force.
    ctx = exact.context.Clone()
    exact.plant.SetPositions(ctx, q)
    frame = exact.plant.GetFrameByName("wrist_center")
    from pydrake.multibody.tree import JacobianWrtVariable

    Jv = exact.plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, frame, np.zeros(3), exact.plant.world_frame(),
        exact.plant.world_frame())
    np.testing.assert_allclose(g1 - g0, Jv.T @ np.array([0, 0, -9.81 * 2.0]), atol=1e-9)
    # Mass matrix: point mass m adds m J_vᵀ J_v plus the tiny sphere's rotational part.
    dM = M1 - M0
    np.testing.assert_allclose(dM, 2.0 * Jv.T @ Jv, atol=2.0 * 0.4 * 0.01**2 * 10)
    assert np.abs(dM).max() > 0.1
    # and the simulated plant was not touched by building the heavy model
    M_after, g_after = terms(plant, plant.CreateDefaultContext())
    np.testing.assert_allclose(M_after, M_plant, atol=0)
    np.testing.assert_allclose(g_after, g_plant, atol=0)


def test_mass_scale_scales_the_model(puma):
    q = np.deg2rad([0, -60, 70, 10, 20, 30])
    a = make_controller_model(puma)
    b = make_controller_model(puma, ModelPerturbation(mass_scale=1.5))
    ca, cb = a.context.Clone(), b.context.Clone()
    a.plant.SetPositions(ca, q)
    b.plant.SetPositions(cb, q)
    np.testing.assert_allclose(b.plant.CalcMassMatrix(cb), 1.5 * a.plant.CalcMassMatrix(ca),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.plant.CalcGravityGeneralizedForces(cb),
                               1.5 * a.plant.CalcGravityGeneralizedForces(ca), atol=1e-12)


def test_puma_reflected_inertia_is_optional(puma):
    def M(source):
        model = make_controller_model(source)
        ctx = model.context.Clone()
        model.plant.SetPositions(ctx, np.deg2rad([0, -90, 90, 0, 0, 0]))
        return model.plant.CalcMassMatrix(ctx)

    off = M(puma)
    on = M(RobotSource(name="puma560", reflected_inertia=True))
    J_m = np.array([291, 409, 299, 35, 35, 35]) * 1e-6
    G = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    np.testing.assert_allclose(np.diag(on - off), J_m * G**2, rtol=1e-9)
    np.testing.assert_allclose(on - off - np.diag(np.diag(on - off)), 0, atol=1e-12)


def test_manipulator_terms_match_the_equations_of_motion(puma):
    """M v̇ + C v = τ_g + τ: the terms reproduce the plant's own forward dynamics."""
    from systems.common.dynamics import computed_torque, manipulator_terms

    model = make_controller_model(puma)
    plant, ctx = model.plant, model.context.Clone()
    rng = np.random.default_rng(3)
    plant.SetPositionsAndVelocities(ctx, rng.uniform(-1, 1, 12))
    vdot = rng.uniform(-2, 2, 6)
    terms = manipulator_terms(plant, ctx)
    tau = computed_torque(plant, ctx, vdot)
    np.testing.assert_allclose(terms.M @ vdot + terms.Cv - terms.tau_g, tau, atol=1e-9)
