"""Meshes Drake cannot use: converted once to cached OBJ files, so published arms are drawn
and collide (diagrams.meshes, and its use by diagrams.robots.add_robot)."""

import hashlib
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pydrake.geometry import (
    GeometryInstance,
    MakePhongIllustrationProperties,
    ProximityProperties,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

from diagrams import meshes
from diagrams.robots import (
    RobotModelError,
    RobotSource,
    add_robot_plant,
    example_robot_data_dir,
    make_controller_model,
)

needs_erd = pytest.mark.skipif(example_robot_data_dir() is None,
                               reason="example-robot-data is not installed")

XARM_LINKS = ["link_base"] + [f"link{i}" for i in range(1, 8)]

INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" '
            'ixz="0" iyz="0"/></inertial>')


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh mesh cache: ``$XDG_CACHE_HOME`` pointed into ``tmp_path``."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return tmp_path / "xdg" / "manipulator-diagrams" / "meshes"


@pytest.fixture
def conversions(monkeypatch):
    """Counts the conversions (calls of ``meshes.obj_text``), by source file name."""
    calls = []
    original = meshes.obj_text

    def counting(path):
        calls.append(os.path.basename(path))
        return original(path)

    monkeypatch.setattr(meshes, "obj_text", counting)
    return calls


def one_link_urdf(folder, geometry: str, name="arm.urdf", extra="") -> str:
    """A one-joint arm whose link ``l1`` holds ``geometry`` (visual/collision elements)."""
    path = folder / name
    path.write_text(
        f'<robot name="r" xmlns:drake="http://drake.mit.edu"><link name="base"/>'
        f'<link name="l1">{INERTIAL}{geometry}</link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        f'<axis xyz="0 0 1"/></joint>{extra}</robot>')
    return str(path)


def box_stl(folder, size=0.1) -> str:
    """A cube of edge ``size`` centred on the origin, as a binary STL made with trimesh."""
    (folder / "meshes").mkdir(exist_ok=True)
    path = folder / "meshes" / "box.stl"
    trimesh.creation.box((size, size, size)).export(str(path))
    return str(path)


def distance_to_convex_hull(points, point) -> float:
    """Euclidean distance from ``point`` (outside) to the convex hull of ``points``: the
    nearest point of the hull polytope ``{x : A x + b <= 0}`` (qhull facets), by SLSQP."""
    hull = ConvexHull(points)
    A, b = hull.equations[:, :3], hull.equations[:, 3]
    result = minimize(lambda x: np.sum((x - point) ** 2), points[hull.vertices].mean(axis=0),
                      jac=lambda x: 2 * (x - point), method="SLSQP",
                      constraints=[{"type": "ineq", "fun": lambda x: -(A @ x + b),
                                    "jac": lambda x: -A}],
                      options={"ftol": 1e-14, "maxiter": 500})
    assert result.success, result.message
    return float(np.linalg.norm(result.x - point))


def geometries(scene_graph, plant, body_name, role):
    inspector = scene_graph.model_inspector()
    frame = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(body_name).index())
    return inspector.GetGeometries(frame, role)


# -- the cache -------------------------------------------------------------------------------

def test_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert meshes.cache_dir() == tmp_path / "manipulator-diagrams" / "meshes"
    default = Path.home() / ".cache" / "manipulator-diagrams" / "meshes"
    for unusable in ("", "relative/cache"):  # the XDG spec: ignore empty or relative values
        monkeypatch.setenv("XDG_CACHE_HOME", unusable)
        assert meshes.cache_dir() == default
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert meshes.cache_dir() == default


def test_conversion_is_keyed_by_content_and_done_once(cache, conversions, tmp_path):
    stl = box_stl(tmp_path)
    obj = meshes.converted_obj(stl)
    assert obj == cache / f"{sha256(stl)}.obj" and obj.is_absolute()
    assert conversions == ["box.stl"]
    converted = trimesh.load(str(obj), force="mesh")
    np.testing.assert_allclose(converted.bounds, [[-0.05] * 3, [0.05] * 3], atol=1e-9)
    # Same content under another name: the same OBJ, no second conversion.
    (tmp_path / "copy").mkdir()
    copy = tmp_path / "copy" / "other.stl"
    copy.write_bytes(Path(stl).read_bytes())
    assert meshes.converted_obj(copy) == obj
    assert conversions == ["box.stl"]
    # Other content: another OBJ.
    trimesh.creation.box((0.2, 0.1, 0.1)).export(str(copy))
    assert meshes.converted_obj(copy) != obj
    assert conversions == ["box.stl", "other.stl"]
    assert sorted(p.name for p in cache.iterdir()) == sorted(
        [f"{sha256(stl)}.obj", f"{sha256(copy)}.obj"])  # no temporary file left behind


def two_box_collada(path) -> None:
    """A COLLADA file in millimetres: two 10 mm cubes, each placed by its own node's
    translation, (100, 0, 0) and (0, 0, -100) mm (written with pycollada)."""
    collada = pytest.importorskip("collada")
    from collada import geometry, scene, source

    doc = collada.Collada()
    doc.assetInfo.unitmeter, doc.assetInfo.unitname = 0.001, "millimeter"
    box = trimesh.creation.box((10, 10, 10))
    nodes = []
    for name, offset in (("a", (100, 0, 0)), ("b", (0, 0, -100))):
        vertices = source.FloatSource(f"{name}-vertices", box.vertices.ravel(), ("X", "Y", "Z"))
        geom = geometry.Geometry(doc, f"{name}-geometry", name, [vertices])
        inputs = source.InputList()
        inputs.addInput(0, "VERTEX", f"#{name}-vertices")
        geom.primitives.append(geom.createTriangleSet(box.faces.ravel(), inputs, "none"))
        doc.geometries.append(geom)
        nodes.append(scene.Node(name, children=[scene.GeometryNode(geom)],
                                transforms=[scene.TranslateTransform(*offset)]))
    doc.scenes.append(scene.Scene("scene", nodes))
    doc.scene = doc.scenes[0]
    doc.write(str(path))


def test_collada_scene_is_baked_into_the_file_frame(cache, tmp_path):
    """Every geometry of a COLLADA scene, moved by its node, in metres."""
    dae = tmp_path / "two.dae"
    two_box_collada(dae)
    converted = trimesh.load(str(meshes.converted_obj(dae)), force="mesh")
    np.testing.assert_allclose(converted.bounds, [[-0.005, -0.005, -0.105],
                                                  [0.105, 0.005, 0.005]], atol=1e-9)


def test_unreadable_mesh_is_an_error_naming_it(cache, tmp_path):
    bad = tmp_path / "bad.stl"
    bad.write_text("not a mesh")
    with pytest.raises(meshes.MeshConversionError, match="bad.stl"):
        meshes.converted_obj(bad)
    with pytest.raises(meshes.MeshConversionError, match="missing.stl"):
        meshes.converted_obj(tmp_path / "missing.stl")
    path = one_link_urdf(tmp_path, '<collision><geometry><mesh filename="bad.stl"/>'
                                   '</geometry></collision>')
    with pytest.raises(RobotModelError, match=r"arm\.urdf: collision mesh .*bad\.stl"):
        add_robot_plant(DiagramBuilder(), RobotSource(file=path))


def test_malformed_description_names_the_file(cache, tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text('<robot name="r"><link name="base">')
    with pytest.raises(RobotModelError, match=r"arm\.urdf"):
        add_robot_plant(DiagramBuilder(), RobotSource(file=str(path)))


def test_usable_formats():
    assert meshes.usable("a.OBJ", "collision") and meshes.usable("a.obj", "visual")
    assert not meshes.usable("a.stl", "collision") and not meshes.usable("a.stl", "visual")
    assert meshes.usable("a.dae", "visual") and not meshes.usable("a.dae", "collision")
    with pytest.raises(ValueError, match="role"):
        meshes.usable("a.obj", "perception")


# -- descriptions with relative, absolute and package paths -----------------------------------

@pytest.mark.parametrize("where", ["relative", "absolute", "file-uri"])
def test_plain_path_collision_mesh_loads_and_collides(cache, tmp_path, where):
    stl = box_stl(tmp_path)
    trimesh.creation.box((0.1, 0.1, 0.1)).export(str(tmp_path / "meshes" / "box.obj"))
    name = {"relative": "meshes/box.stl", "absolute": stl, "file-uri": "file://" + stl}[where]
    path = one_link_urdf(
        tmp_path,
        # A usable OBJ visual by relative path, beside the converted collision mesh: it
        # must be made absolute too, or Drake cannot resolve it in a string.
        '<visual><geometry><mesh filename="meshes/box.obj"/></geometry></visual>'
        f'<collision><origin xyz="0.5 0 0"/><geometry><mesh filename="{name}" scale="2 2 2"/>'
        '</geometry></collision>',
        extra='<transmission name="t"><type>transmission_interface/SimpleTransmission</type>'
              '<joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface>'
              '</joint><actuator name="m1"><drake:rotor_inertia value="0.25"/>'
              '<mechanicalReduction>1</mechanicalReduction></actuator></transmission>')
    before = sha256(path)
    builder = DiagramBuilder()
    plant, scene_graph, _ = add_robot_plant(builder, RobotSource(file=path))
    assert sha256(path) == before  # the user's file is never edited
    collision = geometries(scene_graph, plant, "l1", Role.kProximity)
    assert len(collision) == 1
    assert len(geometries(scene_graph, plant, "l1", Role.kIllustration)) == 1
    shape = scene_graph.model_inspector().GetShape(collision[0])
    assert shape.source().path() == cache / f"{sha256(stl)}.obj"
    np.testing.assert_allclose(shape.scale3(), [2, 2, 2])  # the URDF's scale is kept
    # drake:rotor_inertia survived the round trip through the XML tree
    actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices()[0])
    assert actuator.default_rotor_inertia() == 0.25
    # The box collides where the file puts it: 0.5 m out, 0.2 m wide after scaling.
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context))
    nearest = {d.id_G: d.distance for d in query.ComputeSignedDistanceToPoint([1.0, 0, 0])}
    assert nearest[collision[0]] == pytest.approx(1.0 - 0.5 - 0.1, abs=1e-9)


def test_sdformat_mesh_uri_is_converted(cache, tmp_path):
    box_stl(tmp_path)
    path = tmp_path / "model.sdf"
    path.write_text(
        '<sdf version="1.9"><model name="m"><static>true</static><link name="l">'
        '<collision name="c"><geometry><mesh><uri>meshes/box.stl</uri></mesh></geometry>'
        '</collision><visual name="v"><geometry><mesh><uri>meshes/box.stl</uri></mesh>'
        '</geometry></visual></link></model></sdf>')
    plant, scene_graph, _ = add_robot_plant(DiagramBuilder(), RobotSource(file=str(path)))
    assert len(geometries(scene_graph, plant, "l", Role.kProximity)) == 1
    visual = geometries(scene_graph, plant, "l", Role.kIllustration)
    assert scene_graph.model_inspector().GetShape(visual[0]).extension() == ".obj"


def test_controller_model_reads_no_mesh(cache, conversions, tmp_path):
    box_stl(tmp_path)
    path = one_link_urdf(tmp_path, '<collision><geometry><mesh filename="meshes/box.stl"/>'
                                   '</geometry></collision>')
    make_controller_model(RobotSource(file=path))
    assert conversions == [] and not cache.exists()


# -- the published xArm7 ----------------------------------------------------------------------

@needs_erd
def test_xarm7_meshes_converted_once_and_file_unchanged(cache, conversions):
    source = RobotSource(name="xarm7")
    urdf, _ = source.resolve()
    stls = sorted(urdf.parent.parent.glob("meshes/xarm7/visual/*.stl"))
    watched = [urdf, *stls]
    before = {p: sha256(p) for p in watched}
    plant, scene_graph, _ = add_robot_plant(DiagramBuilder(), source)
    # one conversion per distinct mesh (visual and collision share the files)
    assert sorted(conversions) == sorted(p.name for p in stls if p.stem in XARM_LINKS)
    objs = {p.name: p.stat().st_mtime_ns for p in cache.iterdir()}
    assert set(objs) == {f"{before[p]}.obj" for p in stls if p.stem in XARM_LINKS}
    for link in XARM_LINKS:
        assert len(geometries(scene_graph, plant, link, Role.kProximity)) > 0, link
        assert len(geometries(scene_graph, plant, link, Role.kIllustration)) > 0, link
    # A second load converts nothing and rewrites no file.
    conversions.clear()
    add_robot_plant(DiagramBuilder(), source)
    assert conversions == []
    assert {p.name: p.stat().st_mtime_ns for p in cache.iterdir()} == objs
    assert {p: sha256(p) for p in watched} == before


@needs_erd
def test_xarm7_link_to_sphere_signed_distance(cache):
    """Drake's distance from ``link7`` to a sphere matches one computed from the mesh file.

    Drake measures a Mesh in the proximity role by its convex hull; the independent estimate
    is the distance from the sphere's centre to the convex hull of the original STL's
    vertices (read by trimesh, posed by the plant's forward kinematics; hull by qhull,
    nearest point by SLSQP) minus the radius.
    """
    radius = 0.05
    builder = DiagramBuilder()
    plant, scene_graph, robot = add_robot_plant(builder, RobotSource(name="xarm7"))
    q = robot.configuration("home")
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    X_WL = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("link7"))
    # Two spheres on a line leaving link7 sideways (world +y), 0.25 m and 0.15 m out.
    centres = [X_WL.translation() + [0, d, 0] for d in (0.25, 0.15)]
    source_id = scene_graph.RegisterSource("test_spheres")
    spheres = []
    for i, centre in enumerate(centres):
        instance = GeometryInstance(RigidTransform(centre), Sphere(radius), f"sphere{i}")
        instance.set_proximity_properties(ProximityProperties())
        instance.set_illustration_properties(MakePhongIllustrationProperties([1, 0, 0, 1]))
        spheres.append(scene_graph.RegisterAnchoredGeometry(source_id, instance))
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyContextFromRoot(root), q)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(root))
    inspector = scene_graph.model_inspector()
    (link_geometry,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("link7"))

    stl = robot.path.parent.parent / "meshes" / "xarm7" / "visual" / "link7.stl"
    X_WG = X_WL @ inspector.GetPoseInFrame(link_geometry)
    vertices_W = X_WG.multiply(trimesh.load(str(stl), force="mesh").vertices.T).T
    distances = []
    for centre, sphere in zip(centres, spheres):
        pair = query.ComputeSignedDistancePairClosestPoints(link_geometry, sphere)
        estimate = distance_to_convex_hull(vertices_W, centre) - radius
        assert pair.distance == pytest.approx(estimate, abs=1e-3)
        # the nearest vertex is no nearer than the hull's surface
        assert np.min(np.linalg.norm(vertices_W - centre, axis=1)) - radius >= pair.distance - 1e-6
        distances.append(pair.distance)
    assert distances[0] > 0.05 and 0 < distances[1] < distances[0]
    assert distances[0] - distances[1] == pytest.approx(0.10, abs=0.02)
