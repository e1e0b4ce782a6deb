"""A robot's description is read and checked once, and Drake parses what was checked.

:func:`diagrams.robots.describe_robot` reads the file, checks every file it names, and
writes the text Drake parses (``Parser.AddModelsFromString``) for every plant made from
it; a loop that makes several plants of one robot describes it once. These tests count
the reads of the file and the plants Drake parses during real builds, change the file
after it was checked, and compare Drake's plant of the checked text with Drake's plant of
the file itself, bit for bit.
"""

import os
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FrameIndex
from pydrake.systems.framework import DiagramBuilder

from diagrams import meshes, robots
from diagrams.experiments import family
from diagrams.robots import (
    ROBOTS,
    RobotDescription,
    RobotModelError,
    RobotSource,
    add_robot,
    add_robot_plant,
    describe_robot,
    make_controller_model,
    package_folders,
)
from diagrams.scenario import load_scenario

INERTIAL = ('<inertial><mass value="{mass}"/><inertia ixx="0.1" iyy="0.1" izz="{izz}" '
            'ixy="0" ixz="0" iyz="0"/></inertial>')

#: An OBJ triangle; ``{mtllib}`` is the material-library line (may be empty).
TRIANGLE_OBJ = "{mtllib}v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n"


def arm(folder: Path, mesh: str, mass: float = 1.0, izz: str = "0.1",
        name: str = "arm.urdf") -> Path:
    """A one-joint arm (about ``z``) whose link has mass ``mass``, inertia ``izz`` about
    the axis and a visual mesh ``mesh``."""
    path = folder / name
    path.write_text(
        f'<robot name="r"><link name="base"/><link name="l1">'
        f'{INERTIAL.format(mass=mass, izz=izz)}'
        f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/></joint></robot>')
    return path


@pytest.fixture
def model(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "ok.obj").write_text(TRIANGLE_OBJ.format(mtllib=""))
    return folder


@pytest.fixture
def counts(monkeypatch):
    """``{"reads": [paths read], "plants": [plants parsed into]}`` from here on: every
    file the loader reads (:func:`diagrams.meshes.read_regular_file`) and every parser
    the loader makes (one per plant)."""
    seen = {"reads": [], "plants": []}
    read, parser = meshes.read_regular_file, robots.Parser

    def counted_read(path, *args, **kwargs):
        seen["reads"].append(Path(path))
        return read(path, *args, **kwargs)

    def counted_parser(plant):
        seen["plants"].append(plant)
        return parser(plant)

    monkeypatch.setattr(meshes, "read_regular_file", counted_read)
    monkeypatch.setattr(robots, "Parser", counted_parser)
    return seen


# -- one read per loop -------------------------------------------------------------------------

#: Shipped scenarios whose loops make several plants of one robot: the simulated plant and
#: the controller's model (joint PD, resolved acceleration, with a discrete plant too), the
#: adaptive loop's plant, reference robot, the reference law's model and the controller's
#: model, and the constrained CLIK's model and its obstacles' distance model.
SEVERAL_PLANTS = {
    "puma_pd_gravity": 2,
    "wu_lin_ex1_drrac": 2,
    "three_link_mrac": 4,
    "xarm7_clik_sphere": 2,
}


@pytest.mark.parametrize("name", sorted(SEVERAL_PLANTS))
def test_a_loop_reads_its_robot_file_once_for_all_its_plants(name, counts):
    scenario = load_scenario(name)
    path = scenario.robot.source().resolve()[0]
    counts["reads"].clear()
    counts["plants"].clear()
    family(scenario).build(scenario)
    plants = len(counts["plants"])
    assert plants == SEVERAL_PLANTS[name], plants
    assert counts["reads"].count(path) == 1, counts["reads"]


def test_each_plant_of_a_source_reads_the_file_and_of_a_description_does_not(model, counts):
    source = RobotSource(file=str(arm(model, "ok.obj")))
    path = source.resolve()[0]
    for _ in range(3):
        make_controller_model(source)
    assert counts["reads"].count(path) == 3  # the count sees every read
    description = describe_robot(source)
    for _ in range(3):
        make_controller_model(description)
        add_robot_plant(DiagramBuilder(), description)
    assert counts["reads"].count(path) == 4
    assert len(counts["plants"]) == 9


# -- Drake parses what was checked -------------------------------------------------------------

def test_a_plant_holds_the_description_as_checked_whatever_the_file_became(model, tmp_path):
    canary = tmp_path / "outside.obj"
    canary.write_text(TRIANGLE_OBJ.format(mtllib=""))
    path = arm(model, "ok.obj", mass=1.0)
    description = describe_robot(RobotSource(file=str(path)))
    # the file now names a mesh outside its folder and has another mass
    arm(model, str(canary), mass=5.0)
    with pytest.raises(RobotModelError, match="outside the folders"):
        describe_robot(RobotSource(file=str(path)))  # the check sees the new file
    plant, scene_graph, robot = add_robot_plant(DiagramBuilder(), description)
    link = plant.GetBodyByName("l1", robot.model)
    assert link.default_mass() == 1.0
    inspector = scene_graph.model_inspector()
    shown = [Path(inspector.GetShape(g).source().path())
             for g in inspector.GetAllGeometryIds() if hasattr(inspector.GetShape(g), "source")]
    assert shown == [model / "ok.obj"]
    assert make_controller_model(description).plant.GetBodyByName("l1").default_mass() == 1.0


def _dynamics(plant: MultibodyPlant, seed: int = 0):
    """Names, mass matrix, bias and gravity terms of ``plant`` at three random states."""
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    names = ([plant.get_joint(i).name() for i in plant.GetJointIndices()],
             [plant.get_frame(FrameIndex(i)).name() for i in range(plant.num_frames())])
    values = []
    for _ in range(3):
        plant.SetPositions(context, rng.uniform(-1, 1, plant.num_positions()))
        plant.SetVelocities(context, rng.uniform(-1, 1, plant.num_velocities()))
        values.append((plant.CalcMassMatrix(context), plant.CalcBiasTerm(context),
                       plant.CalcGravityGeneralizedForces(context)))
    return names, values


@pytest.mark.parametrize("name", sorted(n for n, r in ROBOTS.items() if not r.welded_joints))
def test_the_checked_text_makes_the_plant_the_file_makes(name):
    """Drake's plant of the rewritten text (parsed from a string, every reference made
    absolute) and Drake's plant of the file itself agree to the bit."""
    info = ROBOTS[name]
    if info.root == "example-robot-data" and robots.example_robot_data_dir() is None:
        pytest.skip("example-robot-data is not installed")
    ours = MultibodyPlant(0.0)
    add_robot(ours, RobotSource(name=name, reflected_inertia=True))
    ours.Finalize()
    theirs = MultibodyPlant(0.0)
    parser = Parser(theirs)
    for package, folder in package_folders().items():
        if not parser.package_map().Contains(package):
            parser.package_map().Add(package, str(folder))
    model = parser.AddModels(str(info.path()))[0]
    # the loader welds a floating base at its root body (the project's files have no
    # world joint): the same weld, found here from the joints
    children = {theirs.get_joint(i).child_body().index() for i in theirs.GetJointIndices()}
    roots = [i for i in theirs.GetBodyIndices(model) if i not in children]
    if theirs.world_body().index() not in {theirs.get_joint(i).parent_body().index()
                                           for i in theirs.GetJointIndices()}:
        theirs.WeldFrames(theirs.world_frame(), theirs.get_body(roots[0]).body_frame())
    theirs.Finalize()
    assert ours.num_positions() == theirs.num_positions() > 0
    (names_a, values_a), (names_b, values_b) = _dynamics(ours), _dynamics(theirs)
    assert names_a == names_b
    for a, b in zip(values_a, values_b):
        for x, y in zip(a, b):
            assert np.array_equal(x, y)


def test_a_changed_description_makes_another_plant(model):
    """The comparison above can fail: a text whose one inertia differs in its 13th digit
    gives other dynamics."""
    plants = []
    for name, izz in (("a.urdf", "0.1"), ("b.urdf", "0.1000000000001")):
        plant = MultibodyPlant(0.0)
        add_robot(plant, RobotSource(file=str(arm(model, "ok.obj", izz=izz, name=name))))
        plant.Finalize()
        plants.append(plant)
    (_, a), (_, b) = _dynamics(plants[0]), _dynamics(plants[1])
    assert not np.array_equal(a[0][0], b[0][0])


# -- meshes: a description checked without them ------------------------------------------------

def test_a_description_checked_without_meshes_is_checked_again_for_a_plant_that_reads_them(
        model, tmp_path, counts):
    (tmp_path / "outside.mtl").write_text("newmtl m\nKd 1 0 0\n")
    up = os.pardir + os.sep  # (assembled: the repository test refuses paths out of it)
    (model / "lib.obj").write_text(TRIANGLE_OBJ.format(mtllib=f"mtllib {up}outside.mtl\n"))
    source = RobotSource(file=str(arm(model, "lib.obj")))
    path = source.resolve()[0]
    bare = describe_robot(source, read_meshes=False)
    assert not bare.read_meshes
    assert describe_robot(bare, read_meshes=False) is bare
    make_controller_model(bare)  # no SceneGraph: meshes never read, nothing to refuse
    assert counts["reads"].count(path) == 1
    # a plant with a SceneGraph reads the mesh: its material library outside is refused
    with pytest.raises(RobotModelError, match="material library"):
        add_robot_plant(DiagramBuilder(), bare)
    assert counts["reads"].count(path) == 2
    with pytest.raises(RobotModelError, match="material library"):
        describe_robot(source)


def test_a_description_checked_with_meshes_serves_every_plant(model):
    description = describe_robot(RobotSource(file=str(arm(model, "ok.obj"))))
    assert isinstance(description, RobotDescription) and description.read_meshes
    assert describe_robot(description, read_meshes=False) is description
    assert describe_robot(description) is description
    assert description.text is not None and description.file_type == "urdf"
    assert f'filename="file://{model / "ok.obj"}"' in description.text


@pytest.mark.parametrize("bad", [42, "puma560", None])
def test_a_robot_that_is_neither_a_source_nor_a_description_is_refused(bad):
    with pytest.raises(TypeError, match="robot: expected a RobotSource or a RobotDescription"):
        describe_robot(bad)
    with pytest.raises(TypeError, match="robot: expected a RobotSource or a RobotDescription"):
        add_robot(MultibodyPlant(0.0), bad)
