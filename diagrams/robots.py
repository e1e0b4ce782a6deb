"""Robot models: the named robots, the loader for any URDF/SDFormat file, and controller models.

Two plants come from one file:

* the **simulated plant**, continuous (``time_step = 0``) and registered with a
  ``SceneGraph`` so it can be drawn in Meshcat (:func:`add_robot_plant`);
* the **controller model**, a separate ``MultibodyPlant`` without geometry that a controller
  block owns (:func:`make_controller_model`). It can be perturbed (a payload welded at a
  frame, link masses scaled) without touching the simulated plant: that is how model
  mismatch is expressed (docs/architecture.md, "Block conventions").

Published URDFs load as they are: ``package://`` URIs resolve (the project's own
``manipulator_diagrams`` package and ``example-robot-data`` from PyPI are always known),
a floating base is welded to the world at a named frame, and Drake's warning about an
invalid inertia is an error here, naming the file.

Meshes Drake cannot use (STL anywhere; COLLADA for collision: see :mod:`diagrams.meshes`)
are converted once to cached OBJ files when the plant has a ``SceneGraph``, so published
arms are drawn in Meshcat and collide. The description is parsed as an XML tree
(:mod:`xml.etree.ElementTree`), each such mesh reference is pointed at its OBJ, every other
reference to a file (meshes, textures, SDFormat includes) is made an absolute ``file://``
URI (Drake resolves no relative or plain path in a string), and Drake parses the edited
text (``Parser.AddModelsFromString``), so it loads as the file itself would. The user's
file is never changed. A description whose meshes are all usable, and every controller
model (no ``SceneGraph``: meshes are never read), is parsed from the file itself. Joint
limits Drake would abort on (inverted position limits, a negative velocity limit) are
refused first, naming the file and the joint.
"""


import dataclasses as dc
import logging
import re
import warnings
import xml.etree.ElementTree as ET
from importlib import metadata, resources
from xml.parsers import expat
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia

from diagrams import meshes
from diagrams.errors import ScenarioError

PROJECT_PACKAGE = "manipulator_diagrams"


class RobotModelError(ScenarioError):
    """A robot description could not be loaded, or a frame or configuration is not in it;
    the message names the file (or the field, as ``field``) and the problem."""


def urdf_dir() -> Path:
    """Folder of the robot descriptions shipped with the project (``urdf/``).

    Installed, it is the package ``diagrams.urdf``; imported from a source checkout that
    was not installed, it is the ``urdf/`` folder beside ``diagrams/``.
    """
    try:
        return Path(str(resources.files("diagrams.urdf")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parent.parent / "urdf"


def example_robot_data_dir() -> Optional[Path]:
    """Share folder of the ``example-robot-data`` PyPI package, or ``None`` if absent."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    return path if path.is_dir() else None


@dc.dataclass(frozen=True)
class ReachBoundary:
    """A known workspace boundary of a named robot's frame: a vertical cylinder about the
    base ``z`` axis, ``radius`` m.

    ``side="inner"``: points with ``x² + y² < radius²`` cannot be reached (the PUMA 560's
    wrist centre stays outside the cylinder of radius ``d2 + d3``); ``side="outer"``:
    points beyond ``radius`` cannot be reached (a planar arm's reach circle).
    ``position_only``: the boundary holds for position tasks of ``frame`` only.
    """

    frame: str
    radius: float
    side: str
    label: str
    position_only: bool = False

    def nearest_reachable(self, p) -> Optional[np.ndarray]:
        """The reachable point nearest ``p`` (moved radially onto the cylinder at the same
        height) when ``p`` is on the unreachable side, else ``None``."""
        p = np.asarray(p, float)
        r = float(np.hypot(p[0], p[1]))
        unreachable = (0 < r < self.radius) if self.side == "inner" else (r > self.radius)
        if not unreachable:
            return None
        return np.array([p[0] * self.radius / r, p[1] * self.radius / r, p[2]])


@dc.dataclass(frozen=True)
class JointConvention:
    """Another way of measuring a robot's joint angles (e.g. a paper's), mapped to the
    model's: ``q_model = offset + sign · q_other`` joint by joint (``offset_deg`` in
    degrees for revolute joints, ``sign`` ±1)."""

    description: str
    offset_deg: Sequence[float]
    sign: Sequence[float]

    def to_model(self, q_other) -> np.ndarray:
        """Joint angles (rad) of the model from angles (rad) in this convention."""
        return np.deg2rad(np.asarray(self.offset_deg, float)) + np.asarray(self.sign, float) * q_other

    def from_model(self, q_model) -> np.ndarray:
        """Angles (rad) in this convention from the model's joint angles (rad)."""
        return (np.asarray(q_model, float) - np.deg2rad(np.asarray(self.offset_deg, float))) \
            / np.asarray(self.sign, float)


@dc.dataclass(frozen=True)
class NamedRobot:
    """A robot the toolkit knows by name.

    ``file`` is relative to ``root`` (``"project"`` for ``urdf/`` or ``"example-robot-data"``).
    ``configurations`` are named joint vectors in degrees (revolute) / metres (prismatic).
    ``strict`` models are parsed with every Drake warning treated as an error (the project's
    own files); published files are only held to the inertia check.
    """

    name: str
    description: str
    root: str
    file: str
    end_effector: str
    weld_frame: str = ""
    strict: bool = False
    reflected_inertia: bool = True
    configurations: Dict[str, Sequence[float]] = dc.field(default_factory=dict)
    #: moves in a plane (no 3-D animation is worth recording)
    planar: bool = False
    #: known workspace boundaries (:class:`ReachBoundary`), for metrics and figures
    boundaries: Sequence[ReachBoundary] = ()
    #: other joint-angle conventions by name (:class:`JointConvention`), e.g. a paper's
    conventions: Dict[str, JointConvention] = dc.field(default_factory=dict)

    def boundary_for(self, frame: str, position_task: bool) -> Optional[ReachBoundary]:
        """The boundary of ``frame`` that applies to this task, if the catalogue has one."""
        for b in self.boundaries:
            if b.frame == frame and (position_task or not b.position_only):
                return b
        return None

    def path(self) -> Path:
        if self.root == "project":
            return urdf_dir() / self.file
        base = example_robot_data_dir()
        if base is None:
            raise RobotModelError(
                f"robot {self.name!r}: needs the 'example-robot-data' package "
                "(pip install example-robot-data)"
            )
        return base / self.file


ROBOTS: Dict[str, NamedRobot] = {
    r.name: r
    for r in (
        NamedRobot(
            "puma560",
            "PUMA 560, Armstrong-Khatib-Burdick parameters, modified DH (Wu & Lin 1996)",
            "project",
            "puma560.urdf",
            "wrist_center",
            strict=True,
            reflected_inertia=False,
            configurations={"ready": (0, -90, 90, 0, 0, 0), "zero": (0,) * 6},
            # d2 + d3 = 0.2435 - 0.0934 m (Armstrong, Khatib & Burdick 1986)
            boundaries=(ReachBoundary("wrist_center", 0.1501, "inner",
                                      "singular circle $r = d_2 + d_3$", position_only=True),),
        ),
        NamedRobot(
            "planar_2link",
            "planar two-link arm, 0.5 m links (Wu & Lin 1996, Fig. 1)",
            "project",
            "planar_2link.urdf",
            "tip",
            strict=True,
            planar=True,
            boundaries=(ReachBoundary("tip", 1.0, "outer", "workspace boundary $r = l_1 + l_2$"),),
        ),
        NamedRobot(
            "planar_4link",
            "planar four-link arm, 0.3 m links (Sciavicco & Siciliano 1987)",
            "project",
            "planar_4link.urdf",
            "tip",
            strict=True,
            planar=True,
            # Sciavicco & Siciliano measure relative angles from the y axis:
            # q1 = 90 deg - q1_paper, qi = -qi_paper (see the URDF's header)
            conventions={"sciavicco_siciliano": JointConvention(
                "relative joint angles measured from the y axis (Sciavicco & Siciliano 1987)",
                (90.0, 0.0, 0.0, 0.0), (-1.0, -1.0, -1.0, -1.0))},
        ),
        NamedRobot(
            "t3_776",
            "Cincinnati Milacron T3-776, Tosunoglu (1986) tables 6.6-6.8, Duffy's notation",
            "project",
            "t3_776.urdf",
            "hand",
            strict=True,
            reflected_inertia=True,
            configurations={"initial": (0, 50, 10, 50, 0, -40), "home": (0, 90, 0, 0, 0, 0)},
        ),
        NamedRobot(
            "three_link",
            "Tosunoglu's 3-link spatial arm (reconstruction: T3-776 joints 1-3, lumped wrist)",
            "project",
            "three_link.urdf",
            "tip",
            strict=True,
            reflected_inertia=True,
            configurations={"initial": (0, 50, 10), "home": (0, 90, 0)},
        ),
        NamedRobot(
            "xarm7",
            "UFactory xArm7, 7-DOF, as published in example-robot-data",
            "example-robot-data",
            "robots/xarm_description/urdf/xarm7.urdf",
            "link_eef",
            configurations={"home": (0, -30, 0, 30, 0, 60, 0)},
        ),
        NamedRobot(
            "ur5",
            "Universal Robots UR5, as published in example-robot-data",
            "example-robot-data",
            "robots/ur_description/urdf/ur5_robot.urdf",
            "tool0",
        ),
        NamedRobot(
            "panda",
            "Franka Emika Panda arm, as published in example-robot-data",
            "example-robot-data",
            "robots/panda_description/urdf/panda.urdf",
            "panda_link8",
            weld_frame="panda_link0",
        ),
    )
}


@dc.dataclass
class RobotSource:
    """Where a robot comes from and how to mount it.

    Parameters
    ----------
    name
        A key of :data:`ROBOTS`, or empty when ``file`` is given.
    file
        Path of a URDF or SDFormat file (``.urdf``, ``.sdf``, ``.xml``).
    weld_frame
        Frame of the model welded to the world when the model has a floating base
        (default: the named robot's, else the root body's frame).
    packages
        Extra ``package://`` names mapped to folders.
    reflected_inertia
        ``True`` keeps the file's ``drake:rotor_inertia``/``drake:gear_ratio`` (reflected
        inertia ``J_m G²`` in the mass matrix), ``False`` zeroes it; ``None`` means the named
        robot's default (off for the PUMA 560, as in Wu & Lin) or, for files, as written.
    """

    name: str = ""
    file: str = ""
    weld_frame: str = ""
    packages: Dict[str, str] = dc.field(default_factory=dict)
    reflected_inertia: Optional[bool] = None

    def resolve(self) -> tuple[Path, Optional[NamedRobot]]:
        if bool(self.name) == bool(self.file):
            raise RobotModelError("robot", "give exactly one of 'name' or 'file'")
        if self.name:
            if self.name not in ROBOTS:
                raise RobotModelError(
                    "robot.name", f"unknown robot {self.name!r}; known robots: {sorted(ROBOTS)}"
                )
            info = ROBOTS[self.name]
            return info.path(), info
        path = Path(self.file).expanduser()
        if not path.is_file():
            raise RobotModelError("robot.file", f"no such file {str(path)!r}")
        if path.suffix.lower() not in (".urdf", ".sdf", ".xml"):
            raise RobotModelError(
                "robot.file", f"{str(path)!r} is not a URDF or SDFormat file "
                "(expected .urdf, .sdf or .xml)"
            )
        return path.resolve(), None


class _DrakeLogCapture(logging.Filter):
    """Takes Drake's parser warnings off the log while a file is parsed.

    They are promoted to errors (invalid inertia) or summarised in one Python warning
    (unsupported elements of a published file), instead of one stderr line each.
    """

    def __init__(self):
        super().__init__()
        self.messages: List[str] = []

    def filter(self, record):
        if record.levelno >= logging.WARNING:
            self.messages.append(record.getMessage())
            return False
        return True


def _summarise_parser_warnings(messages: List[str], path: Path) -> None:
    if not messages:
        return
    kinds: Dict[str, int] = {}
    for message in messages:
        text = message.split("warning:", 1)[-1].strip()
        kinds[text] = kinds.get(text, 0) + 1
    what = "; ".join(f"{n} x {text}" for text, n in kinds.items())
    warnings.warn(f"{path.name}: Drake ignored {len(messages)} unsupported element(s): {what}",
                  RuntimeWarning, stacklevel=3)


_INERTIA_WARNING = re.compile(r"inertia|physically valid|triangle inequality", re.IGNORECASE)


def _parse_xml(data: bytes) -> tuple[ET.Element, int]:
    """The element tree of an XML document, read *without* namespace processing, and the
    line on which its root element starts.

    Drake's parsers (tinyxml2) read ``drake:rotor_inertia`` as a plain element name, and
    accept such prefixes undeclared. Read the same way (expat without a namespace separator,
    into an :class:`~xml.etree.ElementTree.TreeBuilder`), prefixed names and ``xmlns:*``
    attributes stay plain names, and :func:`xml.etree.ElementTree.tostring` writes them back
    unchanged. Comments inside the root are kept (so are line breaks between elements);
    processing instructions and anything outside the root are dropped.
    """
    builder = ET.TreeBuilder(insert_comments=True)
    parser = expat.ParserCreate()
    parser.buffer_text = True
    root_line = []

    def start(tag, attributes):
        if not root_line:
            root_line.append(parser.CurrentLineNumber)
        builder.start(tag, attributes)

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.CommentHandler = builder.comment
    parser.Parse(data, True)
    return builder.close(), root_line[0]


def _file_uri(path: Path) -> str:
    """``file://`` + the absolute path, unescaped: how Drake reads a file URI."""
    return "file://" + str(path)


@dc.dataclass
class _MeshReference:
    """One mesh reference of a description: URDF ``<mesh filename=...>`` (``element`` is
    the ``mesh``) or SDFormat ``<mesh><uri>...</uri>`` (``element`` is the ``uri``)."""

    element: ET.Element
    role: str
    urdf: bool

    @property
    def uri(self) -> str:
        if self.urdf:
            return self.element.get("filename", "").strip()
        return (self.element.text or "").strip()

    @uri.setter
    def uri(self, value: str) -> None:
        if self.urdf:
            self.element.set("filename", value)
        else:
            self.element.text = value


def _mesh_references(root: ET.Element) -> List[_MeshReference]:
    """Every mesh reference under a ``visual`` or ``collision`` element of ``root``."""
    urdf = root.tag == "robot"
    found = []
    for role in meshes.ROLES:
        for holder in root.iter(role):
            for mesh in holder.iter("mesh"):
                element = mesh if urdf else mesh.find("uri")
                if element is not None:
                    found.append(_MeshReference(element, role, urdf))
    return found


def _file_references(root: ET.Element) -> List[_MeshReference]:
    """Every reference to another file in ``root``, meshes or not: URDF ``filename``
    attributes (meshes, textures), SDFormat ``uri`` elements (meshes, includes, material
    scripts) and ``*_map`` texture elements."""
    if root.tag == "robot":
        return [_MeshReference(e, "", True) for e in root.iter() if "filename" in e.attrib]
    return [_MeshReference(e, "", False) for e in root.iter()
            if isinstance(e.tag, str) and (e.tag == "uri" or e.tag.endswith("_map"))]


def _read_description(path: Path) -> Optional[tuple[ET.Element, int]]:
    """The element tree of the description ``path`` and its root's line (:func:`_parse_xml`),
    or ``None`` for a file that is neither URDF nor SDFormat."""
    try:
        root, root_line = _parse_xml(path.read_bytes())
    except expat.ExpatError as exc:
        raise RobotModelError(f"{path}: not well-formed XML: {exc}") from None
    except OSError as exc:
        raise RobotModelError(f"{path}: cannot read: {exc}") from None
    return (root, root_line) if root.tag in ("robot", "sdf") else None


def _number(text) -> Optional[float]:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None  # not a number: Drake's parser reports it, naming the line


def _check_joint_limits(root: ET.Element, path: Path) -> None:
    """Joint limits Drake would abort on (a lower position limit above the upper one, a
    negative URDF velocity limit) as a :class:`RobotModelError` naming the file and the
    joint."""
    urdf = root.tag == "robot"
    for joint in root.iter("joint"):
        name = joint.get("name", "?")
        if urdf:
            limit = joint.find("limit")
            if joint.get("type") not in ("revolute", "prismatic") or limit is None:
                continue
            bounds = [(_number(limit.get("lower", "0")), _number(limit.get("upper", "0")))]
            velocity = _number(limit.get("velocity"))
            if velocity is not None and velocity < 0:
                raise RobotModelError(f"{path}: joint {name!r}: velocity limit {velocity:g} "
                                      "< 0")
        else:
            bounds = []
            for axis in ("axis", "axis2"):
                limit = joint.find(f"{axis}/limit")
                if limit is not None:
                    bounds.append((_number(limit.findtext("lower", "-1e16")),
                                   _number(limit.findtext("upper", "1e16"))))
        for lower, upper in bounds:
            if lower is not None and upper is not None and not lower <= upper:
                raise RobotModelError(f"{path}: joint {name!r}: lower limit {lower:g} is "
                                      f"above the upper limit {upper:g}")


def _mesh_file(uri: str, folder: Path, parser: Parser) -> Optional[Path]:
    """The file a mesh URI names: ``package://``/``model://`` through the parser's package
    map (raises ``RuntimeError`` for an unknown package), ``file://``, absolute, or relative
    to ``folder``; ``None`` for another URL scheme (left to Drake)."""
    if uri.startswith(("package://", "model://")):
        return Path(parser.package_map().ResolveUrl(uri)).absolute()
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    if "://" in uri:
        return None
    return (folder / uri).absolute()


def _with_usable_meshes(path: Path, document, parser: Parser) -> Optional[tuple[str, str]]:
    """The description ``path`` (its tree ``document``: :func:`_read_description`) with
    every mesh Drake cannot use replaced by its OBJ.

    Returns ``(text, file_type)`` for ``Parser.AddModelsFromString``, with every reference
    to another file that resolves (meshes, textures, includes: :func:`_file_references`)
    written as an absolute ``file://`` URI, since Drake resolves no relative or plain path
    in a string; or ``None`` when the file needs no change (every mesh usable as it is, or
    not a URDF/SDFormat document).

    Raises
    ------
    RobotModelError
        A mesh that needs converting cannot be found or converted (the message names the
        file and the mesh).
    """
    if document is None:
        return None
    root, root_line = document
    file_type = {"robot": "urdf", "sdf": "sdf"}[root.tag]
    references = _mesh_references(root)
    unusable = [r for r in references
                if not meshes.usable(r.uri, r.role) and meshes.convertible(r.uri)]
    if not unusable:
        return None
    converted: Dict[Path, Path] = {}
    for reference in unusable:
        try:
            source = _mesh_file(reference.uri, path.parent, parser)
        except RuntimeError as exc:
            raise RobotModelError(f"{path}: mesh {reference.uri!r}: {exc}") from None
        if source is None:
            continue
        if source not in converted:
            try:
                converted[source] = meshes.converted_obj(source)
            except meshes.MeshConversionError as exc:
                raise RobotModelError(f"{path}: {reference.role} {exc}") from None
        reference.uri = _file_uri(converted[source])
    for reference in _file_references(root):
        if not reference.uri or reference.uri.startswith("file://"):
            continue
        try:
            target = _mesh_file(reference.uri, path.parent, parser)
        except RuntimeError:
            continue  # an unknown package: Drake reports it, naming the URI
        if target is not None:
            reference.uri = _file_uri(target)
    # Blank lines before the root keep Drake's line numbers those of the user's file.
    return "\n" * (root_line - 1) + ET.tostring(root, encoding="unicode"), file_type


def _make_parser(plant: MultibodyPlant, source: RobotSource, path: Path) -> Parser:
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    package_map = parser.package_map()
    package_map.Add(PROJECT_PACKAGE, str(urdf_dir()))
    erd = example_robot_data_dir()
    if erd is not None and not package_map.Contains("example-robot-data"):
        package_map.Add("example-robot-data", str(erd))
    for pkg_name, folder in source.packages.items():
        if not Path(folder).is_dir():
            raise RobotModelError(f"robot.packages[{pkg_name!r}]", f"no such folder {folder!r}")
        package_map.Add(pkg_name, str(Path(folder).resolve()))
    if (path.parent / "package.xml").is_file():
        try:
            package_map.AddPackageXml(str(path.parent / "package.xml"))
        except RuntimeError:
            pass  # already known under that name
    return parser


def add_robot(plant: MultibodyPlant, source: RobotSource) -> "LoadedRobot":
    """Parse ``source`` into ``plant`` (not yet finalized), weld a floating base, return it.

    When ``plant`` has a SceneGraph, meshes Drake cannot use are replaced by cached OBJ
    conversions (module docstring); the file itself is never changed.

    Raises :class:`RobotModelError` naming the file for a missing or malformed file, an
    invalid inertia, inverted joint limits, an unknown weld frame, or a mesh that cannot
    be converted; its ``field`` is the scenario's ``robot.file`` (or ``robot.name``) when
    no other field is to blame.
    """
    try:
        return _add_robot(plant, source)
    except RobotModelError as exc:
        if exc.field:
            raise
        raise RobotModelError("robot.file" if source.file else "robot.name", exc.detail) \
            from None


def _add_robot(plant: MultibodyPlant, source: RobotSource) -> "LoadedRobot":

    path, info = source.resolve()
    strict = info.strict if info else False
    parser = _make_parser(plant, source, path)
    if strict:
        parser.SetStrictParsing()
    document = _read_description(path)
    if document is not None:
        _check_joint_limits(document[0], path)
    # Only a plant with a SceneGraph registers geometry: only then are meshes converted.
    edited = _with_usable_meshes(path, document, parser) \
        if plant.geometry_source_is_registered() else None
    capture = _DrakeLogCapture()
    drake_logger = logging.getLogger("drake")
    drake_logger.addFilter(capture)
    try:
        if edited is None:
            models = parser.AddModels(str(path))
        else:
            models = parser.AddModelsFromString(*edited)
    except RuntimeError as exc:
        raise RobotModelError(f"{path}: {exc}") from None
    finally:
        drake_logger.removeFilter(capture)
    bad_inertia = [m for m in capture.messages if _INERTIA_WARNING.search(m)]
    if bad_inertia:
        raise RobotModelError(f"{path}: invalid inertia: {bad_inertia[0]}")
    if not models:
        raise RobotModelError(f"{path}: the file defines no model")
    _summarise_parser_warnings(capture.messages, path)
    model = models[0]
    _check_inertias(plant, model, path)
    weld = source.weld_frame or (info.weld_frame if info else "")
    _weld_floating_base(plant, model, weld, path)
    reflected = source.reflected_inertia
    if reflected is None and info is not None:
        reflected = info.reflected_inertia
    if reflected is False:
        # (GetJointActuatorIndices(model) is empty before Finalize: filter all of them)
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_mutable_joint_actuator(index)
            if actuator.model_instance() == model:
                actuator.set_default_rotor_inertia(0.0)
    ee = info.end_effector if info else ""
    return LoadedRobot(plant=plant, model=model, path=path, info=info, end_effector=ee)


def _check_inertias(plant: MultibodyPlant, model, path: Path) -> None:
    for index in plant.GetBodyIndices(model):
        body = plant.get_body(index)
        M = body.default_spatial_inertia()
        if not M.IsPhysicallyValid():
            raise RobotModelError(
                f"{path}: invalid inertia for body {body.name()!r}: "
                f"mass {M.get_mass()}, not a physically valid spatial inertia"
            )


def _weld_floating_base(plant: MultibodyPlant, model, weld_frame: str, path: Path) -> None:
    bodies = list(plant.GetBodyIndices(model))
    children = {plant.get_joint(j).child_body().index() for j in plant.GetJointIndices(model)}
    world = plant.world_body().index()
    roots = [b for b in bodies if b not in children and b != world]
    if weld_frame:
        if not plant.HasFrameNamed(weld_frame, model):
            raise RobotModelError(
                "robot.weld_frame", f"unknown frame {weld_frame!r} in {path.name}; "
                f"frames: {frame_names(plant, model)}"
            )
        frame = plant.GetFrameByName(weld_frame, model)
        if frame.body().index() not in roots:
            raise RobotModelError(
                "robot.weld_frame", f"frame {weld_frame!r} of {path.name} is not on a floating "
                "base body"
            )
        plant.WeldFrames(plant.world_frame(), frame, RigidTransform())
        roots.remove(frame.body().index())
    for b in roots:
        plant.WeldFrames(plant.world_frame(), plant.get_body(b).body_frame(), RigidTransform())


def frame_names(plant: MultibodyPlant, model) -> List[str]:
    """Names of the frames of ``model``, without Drake's generated joint frames."""
    names = [plant.get_frame(i).name() for i in plant.GetFrameIndices(model)]
    return sorted(n for n in names if not n.endswith(("_parent", "_child")) and n)


@dc.dataclass
class LoadedRobot:
    """A robot model inside a plant: the plant, its model instance, the file it came from."""

    plant: MultibodyPlant
    model: object
    path: Path
    info: Optional[NamedRobot] = None
    end_effector: str = ""

    def frame(self, name: str, parameter: str = "frame"):
        """The frame ``name`` of this robot, or an error listing the frames."""
        if not self.plant.HasFrameNamed(name, self.model):
            raise RobotModelError(
                parameter, f"unknown frame {name!r} in {self.path.name}; "
                f"frames: {frame_names(self.plant, self.model)}"
            )
        return self.plant.GetFrameByName(name, self.model)

    def configuration(self, name: str, parameter: str = "configuration") -> np.ndarray:
        """A named configuration (e.g. the PUMA's ``ready``) as joint positions in radians."""
        table = self.info.configurations if self.info else {}
        if name not in table:
            raise RobotModelError(parameter, f"unknown {name!r}; known: {sorted(table)}")
        return np.deg2rad(np.asarray(table[name], dtype=float))


def add_robot_plant(builder, source: RobotSource, gravity=(0.0, 0.0, -9.81)):
    """Add a continuous ``MultibodyPlant`` + ``SceneGraph`` holding ``source`` to ``builder``.

    Returns ``(plant, scene_graph, robot)``; the plant is finalized.
    """
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    robot = add_robot(plant, source)
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(gravity, dtype=float))
    plant.Finalize()
    return plant, scene_graph, robot


@dc.dataclass
class ModelPerturbation:
    """How the controller's model differs from the simulated plant.

    Parameters
    ----------
    payload_kg
        Extra point mass (kg) welded at ``payload_frame`` (default: the end effector),
        offset by ``payload_offset`` (m, in that frame). Held in the model's context, so a
        block can change it during a run.
    mass_scale
        Factor on every link's mass and rotational inertia (1 = exact model).
    """

    payload_kg: float = 0.0
    payload_frame: str = ""
    payload_offset: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    mass_scale: float = 1.0


@dc.dataclass
class ControllerModel:
    """A controller's own model of the arm: a plant without geometry and its parameters.

    ``context`` holds the (possibly perturbed) parameters; a block copies them into its own
    contexts with ``SetTimeStateAndParametersFrom`` (works across scalar types).
    """

    plant: MultibodyPlant
    robot: LoadedRobot
    context: object
    payload_body: Optional[object] = None

    def set_payload(self, context, mass_kg: float) -> None:
        """Set the payload mass in ``context`` (a context of ``plant``)."""
        if self.payload_body is None:
            raise ValueError("payload_kg: this model was built without a payload body")
        if mass_kg < 0 or not np.isfinite(mass_kg):
            raise ValueError(f"payload_kg: expected a finite mass >= 0, got {mass_kg}")
        self.payload_body.SetMass(context, max(float(mass_kg), 0.0))


def make_controller_model(
    source: RobotSource,
    perturbation: Optional[ModelPerturbation] = None,
    end_effector: str = "",
    gravity=(0.0, 0.0, -9.81),
    rotor_inertia=None,
) -> ControllerModel:
    """Build a controller's model plant from the same file as the simulated plant.

    The model has no SceneGraph (meshes are never read) and is finalized. A payload body is
    added (welded at the payload frame) whenever ``perturbation.payload_kg`` is given, so
    its mass can be changed at run time through the model's context. ``rotor_inertia``
    (one value per actuator, kg·m², in actuator order) replaces the file's reflected rotor
    inertias, e.g. for a reference model with other motors.
    """
    perturbation = perturbation or ModelPerturbation()
    if perturbation.mass_scale <= 0 or not np.isfinite(perturbation.mass_scale):
        raise ValueError(
            f"model.mass_scale: expected a finite factor > 0, got {perturbation.mass_scale}"
        )
    if perturbation.payload_kg < 0 or not np.isfinite(perturbation.payload_kg):
        raise ValueError(
            f"model.payload_kg: expected a finite mass >= 0, got {perturbation.payload_kg}"
        )
    plant = MultibodyPlant(time_step=0.0)
    plant.set_name("controller_model")
    robot = add_robot(plant, source)
    payload_body = None
    if perturbation.payload_kg > 0:
        frame_name = perturbation.payload_frame or end_effector or robot.end_effector
        frame = robot.frame(frame_name, "model.payload_frame")
        offset = np.asarray(perturbation.payload_offset, dtype=float)
        if offset.shape != (3,):
            raise ValueError("model.payload_offset: expected 3 values (m)")
        # A small solid sphere: a valid rigid body whose inertia is almost a point mass.
        payload_body = plant.AddRigidBody(
            "payload",
            robot.model,
            SpatialInertia(
                perturbation.payload_kg, np.zeros(3), UnitInertia.SolidSphere(0.01)
            ),
        )
        plant.WeldFrames(frame, payload_body.body_frame(), RigidTransform(offset))
    if rotor_inertia is not None:
        actuators = [plant.get_mutable_joint_actuator(i) for i in plant.GetJointActuatorIndices()
                     if plant.get_joint_actuator(i).model_instance() == robot.model]
        values = np.asarray(rotor_inertia, dtype=float).reshape(-1)
        if values.size != len(actuators) or np.any(values < 0) or not np.all(np.isfinite(values)):
            raise ValueError(f"rotor_inertia: expected {len(actuators)} finite values >= 0 "
                             f"(kg m^2), got {values.tolist()}")
        for actuator, value in zip(actuators, values):
            actuator.set_default_rotor_inertia(float(value))
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(gravity, dtype=float))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    if perturbation.mass_scale != 1.0:
        for index in plant.GetBodyIndices(robot.model):
            body = plant.get_body(index)
            if payload_body is not None and index == payload_body.index():
                continue
            M = body.CalcSpatialInertiaInBodyFrame(context)
            s = perturbation.mass_scale
            body.SetSpatialInertiaInBodyFrame(
                context,
                SpatialInertia(s * M.get_mass(), M.get_com(), M.get_unit_inertia()),
            )
    return ControllerModel(plant=plant, robot=robot, context=context, payload_body=payload_body)


def pose_from_xyz_rpy(xyz: Sequence[float], rpy_deg: Sequence[float]) -> RigidTransform:
    """``X`` from a position (m) and roll-pitch-yaw angles (degrees)."""
    return RigidTransform(RollPitchYaw(np.deg2rad(np.asarray(rpy_deg, float))),
                          np.asarray(xyz, float))
