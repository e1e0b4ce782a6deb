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

A description is read once and checked (:func:`describe_robot`): the file is read and
parsed as an XML tree (:func:`parse_xml`), checked, edited where needed, and written back
as text, with every reference to another file (meshes, textures, SDFormat includes) made
an absolute ``file://`` URI (Drake resolves no relative or plain path in a string). That
text, a :class:`RobotDescription`, is what Drake parses (``Parser.AddModelsFromString``)
for every plant made from it: the file is not read again, so a plant holds exactly what
was checked. Drake's parser reports no file reference before it opens it, which is why the
tree is read here at all: it is where a reference is refused in time. A builder that makes
several plants of one robot (the simulated plant, controller models, a reference model, a
drawn view) describes it once. Joint limits Drake would abort on (inverted position
limits, a negative velocity limit) are refused first, naming the file and the joint.

Joints a catalogue entry lists in ``welded_joints`` (the Panda's fingers, which its file
couples with a URDF ``<mimic>``: a coupler constraint to Drake, which a continuous-time
plant cannot simulate) are made fixed at their zero position in the description
(:func:`weld_joints`), for the simulated plant and every controller model alike. A file
given as ``robot.file`` loads its joints as written.

Meshes Drake cannot use (STL anywhere; COLLADA for collision: see :mod:`diagrams.meshes`)
are converted once to cached OBJ files when the description is made for a plant with a
``SceneGraph`` (``read_meshes``), and the text points at the OBJ, so published arms are
drawn in Meshcat and collide. The user's file is never changed. A plant without a
``SceneGraph`` (a controller model) never reads meshes.

Every file a description names is checked before Drake parses it, for the simulated
plant and for controller models alike (:func:`_check_named_files`): meshes, textures,
``package://``/``model://`` and ``file://`` targets, SDFormat includes (and the files *they* name), and, when meshes are read (a
``SceneGraph``), the files a mesh names that Drake's Meshcat embeds in a recording (an
OBJ's material library and its textures, a glTF's buffers and images:
:func:`diagrams.meshes.check_supporting_files`). Each is resolved as Drake resolves it
(its ``ResolveUri``: a lexically normal path), then with symbolic links followed, and must
lie inside a folder a model may name: the description's own folder, a registered package
(the project's, ``example-robot-data``'s, a ``robot.packages`` entry, a ``package.xml``
beside the file) or the mesh cache (:func:`diagrams.meshes.cache_dir`). Only regular files
of at most :data:`diagrams.meshes.MAX_FILE_BYTES` are accepted (a FIFO or a device is
refused from its ``stat``, never opened). Anything else is a :class:`RobotModelError`
naming the description, the element and the path; ``robot.allow_outside_paths: true``
lifts the folder rule (not the regular-file rule). A file that does not exist is left to
Drake, which reports it naming the URI. A package folder that is the filesystem root is
refused.
"""


import dataclasses as dc
import logging
import os
import re
import warnings
import xml.etree.ElementTree as ET
from importlib import metadata, resources
from xml.parsers import expat
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    DiscreteContactApproximation,
    MultibodyPlant,
)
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
    ``joints`` says how many joint values the model takes (initial ``q``, joint gains,
    commands) and what they are, starting with the count: ``"7 revolute (arm); fingers
    welded"``. ``welded_joints`` names joints of the file that the loader turns into fixed
    joints at their zero position (:func:`add_robot`), in the simulated plant and the
    controller model alike: the Panda's two finger joints, one of which the file couples to
    the other with a URDF ``<mimic>``, which Drake parses into a coupler constraint that a
    continuous-time plant cannot simulate (every dynamics family integrates one).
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
    #: the joint values the model takes: their count first, then what they are
    joints: str = ""
    #: joints of the file made fixed at their zero position when the model is loaded
    welded_joints: Sequence[str] = ()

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
            joints="6 revolute",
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
            joints="2 revolute (planar)",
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
            joints="4 revolute (planar)",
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
            joints="6 revolute",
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
            joints="3 revolute",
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
            joints="7 revolute (no gripper in the file)",
            configurations={"home": (0, -30, 0, 30, 0, 60, 0)},
        ),
        NamedRobot(
            "ur5",
            "Universal Robots UR5, as published in example-robot-data",
            "example-robot-data",
            "robots/ur_description/urdf/ur5_robot.urdf",
            "tool0",
            joints="6 revolute (no gripper in the file)",
        ),
        NamedRobot(
            "panda",
            "Franka Emika Panda arm and hand, as published in example-robot-data, fingers "
            "welded closed",
            "example-robot-data",
            "robots/panda_description/urdf/panda.urdf",
            "panda_link8",
            weld_frame="panda_link0",
            joints="7 revolute (arm); the hand's 2 prismatic finger joints welded closed",
            # The file couples panda_finger_joint2 to panda_finger_joint1 (<mimic>): Drake
            # makes that a coupler constraint, which no continuous-time plant simulates.
            # Welded at q = 0 (closed, their lower limit), the fingers' 2 x 0.015 kg ride on
            # the hand: the arm's dynamics are those of the arm holding a closed hand.
            welded_joints=("panda_finger_joint1", "panda_finger_joint2"),
            # 'ready': (0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4) rad, the start pose of
            # libfranka's examples (q_goal in examples/*.cpp) and franka_ros's 'ready' state.
            # q = 0 is outside panda_joint4's limits (-3.0718, -0.0698) rad.
            configurations={"ready": (0, -45, 0, -135, 0, 90, 45)},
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
        Path of a URDF or SDFormat file (``.urdf``, ``.sdf``, ``.xml``); or the file inside
        an installed package: ``package://<package>/<path>``, or the ``<path>`` with
        ``package`` given.
    package
        The package ``file`` is inside (``file`` is then a path relative to its folder):
        one the loader's package map knows, the same map the robot file's own
        ``package://`` references are resolved through (:func:`package_folders`): the
        project's, ``example-robot-data`` when installed, and ``packages``. The file so
        found is loaded as if given by its path: the confinement rules
        (``allow_outside_paths``) are those of any file.
    weld_frame
        Frame of the model welded to the world when the model has a floating base
        (default: the named robot's, else the root body's frame).
    packages
        Extra ``package://`` names mapped to folders (existing folders, not the filesystem
        root).
    reflected_inertia
        ``True`` keeps the file's ``drake:rotor_inertia``/``drake:gear_ratio`` (reflected
        inertia ``J_m G²`` in the mass matrix), ``False`` zeroes it; ``None`` means the named
        robot's default (off for the PUMA 560, as in Wu & Lin) or, for files, as written.
    allow_outside_paths
        ``False`` (default): every file the description names (meshes, textures, package
        and ``file://`` targets, includes, a mesh's material library and textures) must
        resolve, symbolic links followed, inside the description's folder, a registered
        package or the mesh cache, or loading fails naming the file. ``True`` lifts that
        rule. **Risk:** a model file then reads any file the user can read, and what a
        visual mesh names is embedded in a recorded animation (``animation.html``), so any
        file the user can read may end up in a shared report. Only regular files of at
        most :data:`diagrams.meshes.MAX_FILE_BYTES` are read either way.
    """

    name: str = ""
    file: str = ""
    weld_frame: str = ""
    packages: Dict[str, str] = dc.field(default_factory=dict)
    reflected_inertia: Optional[bool] = None
    allow_outside_paths: bool = False
    package: str = ""
    #: name of the scenario the robot belongs to, named in the model's warnings
    #: (:class:`ScenarioWarning`); set by the scenario loader, not part of the model
    scenario: str = dc.field(default="", compare=False)

    def resolve(self) -> tuple[Path, Optional[NamedRobot]]:
        if bool(self.name) == bool(self.file):
            raise RobotModelError("robot", "give exactly one of 'name' or 'file'")
        if self.package and not self.file:
            raise RobotModelError("robot.package", "names the package robot.file is in; "
                                                   "give robot.file, not robot.name")
        if self.name:
            if self.name not in ROBOTS:
                raise RobotModelError(
                    "robot.name", f"unknown robot {self.name!r}; known robots: {sorted(ROBOTS)}"
                )
            info = ROBOTS[self.name]
            return info.path(), info
        if self.package or self.file.startswith("package://"):
            path = self.package_file()
        else:
            path = Path(self.file).expanduser()
        if not path.is_file():
            raise RobotModelError("robot.file", f"no such file {str(path)!r}")
        if path.suffix.lower() not in (".urdf", ".sdf", ".xml"):
            raise RobotModelError(
                "robot.file", f"{str(path)!r} is not a URDF or SDFormat file "
                "(expected .urdf, .sdf or .xml)"
            )
        return path.resolve(), None

    def package_file(self) -> Path:
        """The path of ``file`` in its package (``package`` given, or a ``package://``
        URI), lexically normal, not checked to exist; :class:`RobotModelError` naming
        ``robot.package`` (or ``robot.file`` for a URI) for a package the loader does not
        know, and ``robot.file`` for a path that is empty, absolute or leaves the
        package's folder."""
        package, rest, field = self.package, self.file, "robot.package"
        if rest.startswith("package://"):
            named, _, rest = rest[len("package://"):].partition("/")
            if package and named != package:
                raise RobotModelError("robot.file", f"names the package {named!r}, "
                                                    f"robot.package {package!r}")
            package, field = named, "robot.file"
        folders = package_folders(self.packages)
        if package not in folders:
            hint = ("; install it with: pip install example-robot-data"
                    if package == "example-robot-data" else "")
            raise RobotModelError(field, f"unknown package {package!r}; known: "
                                         f"{sorted(folders)}{hint}")
        root = folders[package]
        if not rest or Path(rest).is_absolute():
            raise RobotModelError("robot.file", f"expected a path inside the package "
                                                f"{package!r}, got {rest!r}")
        path = Path(os.path.normpath(root / rest))
        if path != root and root not in path.parents:
            raise RobotModelError("robot.file", f"{rest!r} leaves the folder of the package "
                                                f"{package!r}")
        if not path.is_file():
            raise RobotModelError("robot.file", f"no such file {rest!r} in the package "
                                                f"{package!r} ({root})")
        return path


def package_folders(packages: Optional[Dict[str, str]] = None) -> Dict[str, Path]:
    """The packages the loader's package map has for every robot file (name → folder):
    the project's (:data:`PROJECT_PACKAGE`), ``example-robot-data`` when installed, and
    ``packages`` (a scenario's ``robot.packages``; checked as the loader checks them).
    Drake's own packages and a ``package.xml`` beside a robot file are added for that
    file only (:func:`_package_map`)."""
    _, folders = _package_map(RobotSource(packages=dict(packages or {})), None)
    return folders


class ScenarioWarning(RuntimeWarning):
    """A problem of a scenario's model or values that lets the run go on (Drake ignoring
    elements of a robot file, joints outside their limits with ``robot.joint_limits:
    warn``).

    ``scenario`` (the scenario's name; empty when not known), ``where`` (the robot file's
    name or the scenario field) and ``detail`` are data; the message is
    ``"<scenario>: <where>: <detail>"``. ``key`` says which warnings are the same: the
    command line prints each key once per command, whatever the number of scenarios and
    worker processes (:func:`diagrams.workers.configure_console`). A subclass of
    ``RuntimeWarning``: a library user's ``warnings`` filters apply as before (e.g.
    ``warnings.simplefilter("ignore", ScenarioWarning)``).
    """

    def __init__(self, scenario: str, where: str, detail: str, key=None):
        self.scenario, self.where, self.detail = scenario, where, detail
        self.key = key if key is not None else (scenario, where, detail)
        super().__init__(": ".join(part for part in (scenario, where, detail) if part))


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


def _summarise_parser_warnings(messages: List[str], path: Path, scenario: str = "") -> None:
    """One :class:`ScenarioWarning` for Drake's parser warnings of the file ``path``
    (counted by kind); the same file with the same warnings is the same warning, whichever
    scenario loads it."""
    if not messages:
        return
    kinds: Dict[str, int] = {}
    for message in messages:
        text = " ".join(message.split("warning:", 1)[-1].split())
        kinds[text] = kinds.get(text, 0) + 1
    what = "; ".join(f"{n} x {text}" for text, n in kinds.items())
    detail = f"Drake ignored {len(messages)} unsupported element(s): {what}"
    warnings.warn(ScenarioWarning(scenario, path.name, detail, key=(str(path), detail)),
                  stacklevel=3)


_INERTIA_WARNING = re.compile(r"inertia|physically valid|triangle inequality", re.IGNORECASE)


def parse_xml(data: bytes) -> tuple[ET.Element, int]:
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
    """The element tree of the description ``path`` and its root's line (:func:`parse_xml`),
    or ``None`` for a file that is neither URDF nor SDFormat."""
    try:
        root, root_line = parse_xml(meshes.read_regular_file(path))
    except expat.ExpatError as exc:
        raise RobotModelError(f"{path}: not well-formed XML: {exc}") from None
    except meshes.RefusedFileError as exc:
        raise RobotModelError(f"{path}: {exc}") from None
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


#: How Drake splits a URI (``ResolveUri`` in ``multibody/parsing/detail_path_utils.cc``,
#: matched against the whole text): scheme, package (or host), path. Anything else is a
#: plain path. (``.`` of Drake's expression matches no line break: ``[^\r\n]``.)
_URI = re.compile(r"([a-z0-9+.-]+)://([^/]*)/+([^\r\n]*)")

#: The schemes whose "host" is a package of the parser's package map.
_PACKAGE_SCHEMES = ("package", "model")


def _drake_path(uri: str, folder: Path, package_map) -> Optional[str]:
    """The path Drake opens for ``uri`` written in a description in ``folder``, as Drake's
    ``ResolveUri`` makes it: ``file://`` (any host ignored), ``package://``/``model://``
    through ``package_map``, an absolute path, or a path relative to ``folder``; then
    lexically normal (``..`` removed without following symbolic links, which the system
    then follows when the file is opened). ``None`` for another scheme, which Drake
    refuses naming the URI.

    Raises ``RuntimeError`` for a package ``package_map`` does not know.
    """
    match = _URI.fullmatch(uri)
    if match is None:
        joined = os.path.join(str(folder), uri)
    else:
        scheme, package, rest = match.groups()
        if scheme == "file":
            joined = "/" + rest
        elif scheme in _PACKAGE_SCHEMES:
            if not package_map.Contains(package):
                raise RuntimeError(f"URI {uri!r} refers to unknown package {package!r}")
            joined = os.path.join(package_map.GetPath(package), rest)
        else:
            return None
    return os.path.normpath(joined)


def _mesh_file(uri: str, folder: Path, package_map: PackageMap) -> Optional[Path]:
    """The file a mesh URI names, as Drake resolves it (:func:`_drake_path`: raises
    ``RuntimeError`` for an unknown package); ``None`` for another URL scheme (left to
    Drake)."""
    target = _drake_path(uri, folder, package_map)
    return None if target is None else Path(target)


class _Refused(Exception):
    """A file a description names is refused; the message says which and why (without the
    description's path, which :func:`_check_named_files` adds)."""


@dc.dataclass
class _Confinement:
    """The rules the files named by the description being loaded are checked against.

    ``roots``: the folders they must resolve inside (resolved; ``None`` with
    ``robot.allow_outside_paths``); ``packages``: the packages the toolkit registered, by
    name (their roots are among ``roots``); ``read_meshes``: whether meshes are read (a
    ``SceneGraph``), so the files a mesh names are checked too; ``package_map``: the
    package map Drake resolves URIs with; ``seen``: the paths checked so far, each checked
    once per description.
    """

    roots: Optional[Tuple[Path, ...]]
    packages: Dict[str, Path]
    read_meshes: bool
    package_map: PackageMap
    seen: set = dc.field(default_factory=set)


def _allowed_roots(path: Path, packages: Dict[str, Path]) -> Tuple[Path, ...]:
    """The folders a description ``path`` may name files in, resolved: its own folder, the
    registered packages' roots and the mesh cache (never the filesystem root, which would
    allow every file: a description there may name files of its packages only)."""
    roots: List[Path] = []
    for folder in (path.parent, *packages.values(), meshes.cache_dir()):
        resolved = Path(os.path.realpath(folder))
        if resolved != Path(resolved.anchor) and resolved not in roots:
            roots.append(resolved)
    return tuple(roots)


def _element_label(element: ET.Element, parents: Dict[ET.Element, ET.Element]) -> str:
    """How an error names the element holding a file reference: ``visual mesh``,
    ``collision mesh``, ``include``, ``texture``, ``diffuse_map``, ..."""
    holder = parents.get(element) if element.tag == "uri" else element
    if holder is None:
        return element.tag
    if holder.tag == "include":
        return "include"
    if holder.tag != "mesh":
        return f"{holder.tag} uri" if element.tag == "uri" else element.tag
    node = holder
    while node is not None and node.tag not in meshes.ROLES:
        node = parents.get(node)
    return f"{node.tag} mesh" if node is not None else "mesh"


def _named_files(root: ET.Element) -> List[tuple[ET.Element, str]]:
    """Every file reference of ``root``, as written: URDF ``filename`` attributes (meshes,
    textures, anything else), SDFormat ``uri`` (meshes, includes, material scripts),
    ``filename`` and ``*_map`` elements."""
    if root.tag == "robot":
        return [(e, e.get("filename")) for e in root.iter() if "filename" in e.attrib]
    return [(e, e.text or "") for e in root.iter() if isinstance(e.tag, str)
            and (e.tag in ("uri", "filename") or e.tag.endswith("_map"))]


def _check_target(target, confinement: _Confinement, written: str = "",
                  folder_ok: bool = False) -> bool:
    """Refuse the path ``target`` (as Drake opens it; ``written``: as the description names
    it) when, symbolic links followed, it is outside ``confinement.roots``, or is not a
    regular file (a folder too, unless ``folder_ok``) of at most
    :data:`diagrams.meshes.MAX_FILE_BYTES`. Returns whether it exists. Only ``stat`` is
    called: nothing is opened."""
    try:
        resolved = Path(os.path.realpath(target))
    except ValueError:  # a NUL byte (a mesh's material library may hold one)
        raise _Refused(f"{str(target)!r} is not a valid path") from None
    roots = confinement.roots
    if roots is not None and not any(resolved.is_relative_to(root) for root in roots):
        where = "" if str(resolved) == written else f"resolves to {str(resolved)!r}, "
        raise _Refused(f"{where}outside the folders a model may name "
                       f"({', '.join(str(r) for r in roots)}); set "
                       "robot.allow_outside_paths: true to allow it")
    if folder_ok and resolved.is_dir():
        return True
    try:
        return meshes.check_regular_file(target) is not None
    except meshes.RefusedFileError as exc:
        raise _Refused(str(exc)) from None


def _check_reference(uri: str, folder: Path, label: str, confinement: _Confinement) -> None:
    """Check the file ``uri`` (written in a description in ``folder``) names, and the files
    it names in turn (an included description's references; a mesh's material library,
    textures, buffers). Raises :class:`_Refused`."""
    confined = confinement.roots is not None
    package_map = confinement.package_map
    match = _URI.fullmatch(uri)
    if confined and match is not None and match.group(1) in _PACKAGE_SCHEMES \
            and match.group(2) not in confinement.packages:
        known = ", ".join(sorted(confinement.packages))
        if package_map.Contains(match.group(2)):  # Drake's own: drake, drake_models
            raise _Refused(f"package {match.group(2)!r} is not one a model may name (known: "
                           f"{known}); set robot.allow_outside_paths: true to allow it")
        raise _Refused(f"unknown package {match.group(2)!r} (known: {known}; a folder of "
                       "your own is named under robot.packages)")
    try:
        target = _drake_path(uri, folder, package_map)
    except RuntimeError:
        return  # an unknown package: Drake reports it, naming the URI
    if target is None:
        return  # another scheme: Drake refuses it, naming the URI
    if target in confinement.seen:
        return
    include = label == "include"
    if not _check_target(target, confinement, uri, folder_ok=include):
        if include and confined:  # a search path of sdformat's must not find it elsewhere
            raise _Refused(f"no such file or model folder {target!r}")
        return  # no such file: Drake reports it, naming the URI
    confinement.seen.add(target)
    if include:
        _check_included(Path(target), folder, confinement)
    elif confinement.read_meshes:
        def check(what: str, name: str, supporting: Path) -> bool:
            try:
                return _check_target(supporting, confinement, name)
            except _Refused as exc:
                raise _Refused(f"its {what} {name!r}: {exc}") from None

        meshes.check_supporting_files(target, check)


def _included_files(target: Path, confinement: _Confinement) -> List[Path]:
    """The descriptions an SDFormat ``<include>`` of ``target`` reads: the file, or, for a
    model folder, its ``model.config`` and every ``<sdf>`` file that names (else
    ``model.sdf``)."""
    if not target.is_dir():
        return [target]
    config = target / "model.config"
    names = []
    if _check_target(config, confinement, str(config)):
        try:
            names = [e.text.strip() for e in ET.fromstring(meshes.read_regular_file(config))
                     .iter("sdf") if e.text and e.text.strip()]
        except (ET.ParseError, OSError):
            names = []  # sdformat cannot read it either, and reports it
    return [target / name for name in names or ["model.sdf"]]


def _check_included(target: Path, folder: Path, confinement: _Confinement) -> None:
    """Check every file an included description names (relative names taken from its own
    folder and, as well, from the including description's ``folder``)."""
    for file in _included_files(target, confinement):
        if str(file) != str(target):
            if not _check_target(file, confinement, str(file)) \
                    or str(file) in confinement.seen:
                continue
            confinement.seen.add(str(file))
        try:
            document = _read_description(file)
        except RobotModelError as exc:
            raise _Refused(str(exc)) from None
        if document is None:
            raise _Refused(f"{str(file)!r} is not a URDF or SDFormat description, so the "
                           "files it names cannot be checked; set "
                           "robot.allow_outside_paths: true to load it anyway")
        try:
            _check_references(document[0], (file.parent, folder), confinement)
        except _Refused as exc:
            raise _Refused(f"{file}: {exc}") from None


def _check_references(root: ET.Element, folders: Sequence[Path],
                      confinement: _Confinement) -> None:
    """Check every file the description ``root`` names (:func:`_named_files`), each as
    written and without surrounding white space, relative names taken from each of
    ``folders``. Raises :class:`_Refused` naming the element and the path."""
    parents = {child: parent for parent in root.iter() for child in parent}
    for element, written in _named_files(root):
        label = _element_label(element, parents)
        for uri in dict.fromkeys((written, written.strip())):
            if not uri:
                continue
            for folder in dict.fromkeys(folders):
                try:
                    _check_reference(uri, folder, label, confinement)
                except _Refused as exc:
                    raise _Refused(f"{label} {uri!r}: {exc}") from None


def _check_named_files(path: Path, document, confinement: _Confinement) -> None:
    """Check the files the description ``path`` (its tree ``document``) names before Drake
    parses it (module docstring), raising :class:`RobotModelError` naming ``path``, the
    element and the offending path."""
    if document is None:
        if confinement.roots is None:
            return
        raise RobotModelError(f"{path}: not a URDF (<robot>) or SDFormat (<sdf>) "
                              "description, so the files it names cannot be checked; set "
                              "robot.allow_outside_paths: true to load it anyway")
    try:
        _check_references(document[0], (path.parent,), confinement)
    except _Refused as exc:
        raise RobotModelError(f"{path}: {exc}") from None


#: Children of a URDF joint that mean nothing for a fixed joint (its origin, parent and
#: child stay).
_MOVING_JOINT_ELEMENTS = ("axis", "limit", "dynamics", "mimic", "safety_controller",
                          "calibration")


def weld_joints(document, names: Sequence[str], path: Path) -> bool:
    """Turn the URDF joints ``names`` of ``document`` (its tree, edited in place) into
    fixed joints at their zero position: ``type="fixed"``, their axis, limits, dynamics
    and ``<mimic>`` removed, and every ``<transmission>`` naming one of them dropped.
    Returns whether anything was welded.

    Raises :class:`RobotModelError` naming the file for a description that is no URDF, a
    joint the file does not have, and a joint left free that mimics a welded one (it
    would then follow a joint that is gone: weld it too).
    """
    if not names:
        return False
    if document is None or document[0].tag != "robot":
        raise RobotModelError(f"{path}: welding joints ({', '.join(names)}) needs a URDF "
                              "description")
    root = document[0]
    joints = {joint.get("name"): joint for joint in root.iter("joint")}
    missing = [name for name in names if name not in joints]
    if missing:
        raise RobotModelError(f"{path}: no joint {missing[0]!r} to weld; joints: "
                              f"{sorted(n for n in joints if n)}")
    for name, joint in joints.items():
        mimic = joint.find("mimic")
        if name not in names and mimic is not None and mimic.get("joint") in names:
            raise RobotModelError(f"{path}: joint {name!r} mimics the welded joint "
                                  f"{mimic.get('joint')!r}: weld it too")
    for name in names:
        joint = joints[name]
        joint.set("type", "fixed")
        for child in [c for c in joint if c.tag in _MOVING_JOINT_ELEMENTS]:
            joint.remove(child)
    for transmission in [t for t in root.iter("transmission")
                         if any(j.get("name") in names for j in t.iter("joint"))]:
        root.remove(transmission)
    return True


def _checked_text(path: Path, document, package_map: PackageMap,
                  convert: bool) -> tuple[str, str, bool]:
    """The text Drake parses for the description ``path`` (its tree ``document``:
    :func:`_read_description`, already checked and edited, e.g. joints welded by
    :func:`weld_joints`), its type (``urdf`` or ``sdf``) for
    ``Parser.AddModelsFromString``, and whether a mesh was pointed at its conversion.

    With ``convert`` (meshes are read: a ``SceneGraph``), every mesh Drake cannot use is
    pointed at its cached OBJ (:func:`diagrams.meshes.converted_obj`). Every reference to
    another file that resolves (meshes, textures, includes: :func:`_file_references`) is
    written as an absolute ``file://`` URI, since Drake resolves no relative or plain path
    in a string. Blank lines before the root keep Drake's line numbers those of the file.

    Raises
    ------
    RobotModelError
        A mesh that needs converting cannot be found or converted (the message names the
        file and the mesh).
    """
    root, root_line = document
    file_type = {"robot": "urdf", "sdf": "sdf"}[root.tag]
    converted: Dict[Path, Path] = {}
    for reference in _mesh_references(root) if convert else ():
        if meshes.usable(reference.uri, reference.role) \
                or not meshes.convertible(reference.uri):
            continue
        try:
            source = _mesh_file(reference.uri, path.parent, package_map)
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
            target = _mesh_file(reference.uri, path.parent, package_map)
        except RuntimeError:
            continue  # an unknown package: Drake reports it, naming the URI
        if target is not None:
            reference.uri = _file_uri(target)
    text = "\n" * (root_line - 1) + ET.tostring(root, encoding="unicode")
    return text, file_type, bool(converted)


def _package_map(source: RobotSource, path: Optional[Path]
                 ) -> tuple[PackageMap, Dict[str, Path]]:
    """The package map for the description ``path``: Drake's own packages, the project's
    package, ``example-robot-data``, the user's ``robot.packages`` and a ``package.xml``
    beside the file (none when ``path`` is ``None``); and the packages the toolkit so
    registered (name → root folder).

    Raises :class:`RobotModelError` for a ``robot.packages`` entry that is no folder or
    is the filesystem root (through which every file could be named).
    """
    package_map = PackageMap()
    package_map.Add(PROJECT_PACKAGE, str(urdf_dir()))
    names = [PROJECT_PACKAGE]
    erd = example_robot_data_dir()
    if erd is not None:
        if not package_map.Contains("example-robot-data"):
            package_map.Add("example-robot-data", str(erd))
        names.append("example-robot-data")
    for pkg_name, folder in source.packages.items():
        where = f"robot.packages[{pkg_name!r}]"
        if not Path(folder).is_dir():
            raise RobotModelError(where, f"no such folder {folder!r}")
        resolved = Path(folder).resolve()
        if resolved == Path(resolved.anchor):
            raise RobotModelError(where, f"{folder!r} is the filesystem root: every file "
                                         "could be named through it; give the package's own "
                                         "folder")
        package_map.Add(pkg_name, str(resolved))
        names.append(pkg_name)
    if path is not None and (path.parent / "package.xml").is_file():
        before = set(package_map.GetPackageNames())
        try:
            package_map.AddPackageXml(str(path.parent / "package.xml"))
        except RuntimeError:
            pass  # already known under that name
        names.extend(sorted(set(package_map.GetPackageNames()) - before))
    return package_map, {name: Path(package_map.GetPath(name))
                         for name in dict.fromkeys(names)}


@dc.dataclass(frozen=True, eq=False)
class RobotDescription:
    """A robot's description, read once and checked: what Drake parses for every plant
    made from it (:func:`describe_robot`).

    ``text`` is the description as checked, with every file reference absolute and, with
    ``read_meshes``, unusable meshes pointed at their OBJ conversions; Drake parses it
    (``Parser.AddModelsFromString``, type ``file_type``), never the file again, so a plant
    holds exactly what was checked, whatever happened to the file since. ``text`` is
    ``None`` (Drake then parses the file at ``path``, checked as above) for

    * a format the toolkit does not read (neither URDF nor SDFormat, e.g. MJCF), which
      loads only with ``robot.allow_outside_paths``;
    * an SDFormat description with an ``<include>`` that needs no edit: Drake resolves
      the references of an included file against the including file's folder, and a
      string has none (it refuses even an absolute plain path there). With a mesh to
      convert, such a description is parsed from its text, and an included file must
      then name its files by URI (``file://``, ``package://``, ``model://``).

    ``read_meshes``: whether the description was checked for a plant that reads its
    meshes (a ``SceneGraph``): its meshes converted and the files *they* name checked as
    well. One checked without is checked again, meshes included, by a plant that reads
    them (:func:`add_robot`).

    Every function that takes a robot (:func:`add_robot`, :func:`add_robot_plant`,
    :func:`make_controller_model`, the builders) takes a :class:`RobotSource` or a
    ``RobotDescription``; a builder that makes several plants of one robot describes it
    once and gives each plant the description.
    """

    source: RobotSource
    path: Path
    info: Optional[NamedRobot]
    text: Optional[str]
    file_type: str
    package_map: PackageMap
    read_meshes: bool


#: What the functions that load a robot take: where it comes from, or its checked text.
Robot = Union[RobotSource, RobotDescription]


def _with_field(source: RobotSource, exc: RobotModelError) -> RobotModelError:
    """``exc`` with the scenario's ``robot.file`` (or ``robot.name``) as its field when no
    other field is to blame."""
    if exc.field:
        return exc
    return RobotModelError("robot.file" if source.file else "robot.name", exc.detail)


def describe_robot(robot: Robot, read_meshes: bool = True) -> RobotDescription:
    """Read the description file of ``robot`` (a :class:`RobotSource`) once, check it, and
    return what Drake will parse for every plant made from it (:class:`RobotDescription`).
    A description is returned as it is, unless it was checked without its meshes and
    ``read_meshes`` asks for them: its source is then described again, meshes included.

    The file is read and parsed as an XML tree once (:func:`parse_xml`); joint limits
    Drake would abort on are refused; the catalogue's welded joints are made fixed
    (:func:`weld_joints`); every file the description names is checked (module docstring)
    before anything opens it, and, after meshes are converted (``read_meshes``), the
    references as rewritten are checked again (the converted OBJs and the files they
    name). Drake's parser reports no file reference before it opens it, so this tree is
    where a reference can be refused in time.

    Raises :class:`RobotModelError` naming the file for a missing or malformed file,
    inverted joint limits, a mesh that cannot be converted, or a file it names that is
    refused; its ``field`` is the scenario's ``robot.file`` (or ``robot.name``) when no
    other field is to blame.
    """
    if isinstance(robot, RobotDescription):
        if robot.read_meshes or not read_meshes:
            return robot
        robot = robot.source
    if not isinstance(robot, RobotSource):
        raise TypeError(f"robot: expected a RobotSource or a RobotDescription, got "
                        f"{type(robot).__name__}")
    try:
        return _describe_robot(robot, bool(read_meshes))
    except RobotModelError as exc:
        raise _with_field(robot, exc) from None


def _describe_robot(source: RobotSource, read_meshes: bool) -> RobotDescription:
    path, info = source.resolve()
    package_map, packages = _package_map(source, path)
    document = _read_description(path)
    if document is not None:
        _check_joint_limits(document[0], path)
    # The catalogue's welded joints (the Panda's fingers), in every plant made from it.
    welded = weld_joints(document, tuple(info.welded_joints) if info else (), path)
    roots = None if source.allow_outside_paths else _allowed_roots(path, packages)
    confinement = _Confinement(roots, packages, read_meshes, package_map)
    _check_named_files(path, document, confinement)
    text, file_type = None, ""
    if document is not None:
        text, file_type, converted = _checked_text(path, document, package_map,
                                                   convert=read_meshes)
        # What Drake reads now: converted meshes and file:// URIs (the files already
        # checked are in confinement.seen, so only the new ones are looked at).
        _check_named_files(path, document, confinement)
        if not (welded or converted) and any(document[0].iter("include")):
            text, file_type = None, ""  # Drake reads the file (RobotDescription)
    return RobotDescription(source=source, path=path, info=info, text=text,
                            file_type=file_type, package_map=package_map,
                            read_meshes=read_meshes)


def add_robot(plant: MultibodyPlant, robot: Robot) -> "LoadedRobot":
    """Parse ``robot`` (a :class:`RobotSource`, described here, or a
    :class:`RobotDescription` already checked) into ``plant`` (not yet finalized), weld a
    floating base, return it.

    When ``plant`` has a SceneGraph, meshes Drake cannot use are replaced by cached OBJ
    conversions (module docstring); the file itself is never changed. Drake parses the
    checked text (:attr:`RobotDescription.text`), not the file.

    Raises :class:`RobotModelError` naming the file for what :func:`describe_robot`
    refuses, and for an invalid inertia or an unknown weld frame; its ``field`` is the
    scenario's ``robot.file`` (or ``robot.name``) when no other field is to blame.
    """
    # Only a plant with a SceneGraph registers geometry: only then are meshes read (and
    # converted), and only then are the files a mesh names checked.
    description = describe_robot(robot, read_meshes=plant.geometry_source_is_registered())
    try:
        return _parse_description(plant, description)
    except RobotModelError as exc:
        raise _with_field(description.source, exc) from None


def _parse_description(plant: MultibodyPlant, description: RobotDescription) -> "LoadedRobot":
    """Drake's parse of ``description`` into ``plant``, its warnings judged, the floating
    base welded and the joints actuated."""
    path, info, source = description.path, description.info, description.source
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    parser.package_map().AddMap(description.package_map)
    if info is not None and info.strict:
        parser.SetStrictParsing()
    capture = _DrakeLogCapture()
    drake_logger = logging.getLogger("drake")
    drake_logger.addFilter(capture)
    try:
        if description.text is None:  # a format not read here (allow_outside_paths)
            models = parser.AddModels(str(path))
        else:
            models = parser.AddModelsFromString(description.text, description.file_type)
    except RuntimeError as exc:
        raise RobotModelError(f"{path}: {exc}") from None
    finally:
        drake_logger.removeFilter(capture)
    bad_inertia = [m for m in capture.messages if _INERTIA_WARNING.search(m)]
    if bad_inertia:
        raise RobotModelError(f"{path}: invalid inertia: {bad_inertia[0]}")
    if not models:
        raise RobotModelError(f"{path}: the file defines no model")
    _summarise_parser_warnings(capture.messages, path, source.scenario)
    model = models[0]
    _check_inertias(plant, model, path)
    weld = source.weld_frame or (info.weld_frame if info else "")
    _weld_floating_base(plant, model, weld, path)
    _actuate_joints(plant, model)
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


def _actuate_joints(plant: MultibodyPlant, model) -> None:
    """A model whose file declares no actuator at all (a URDF without ``<transmission>``,
    e.g. the published Panda) gets one per joint of one degree of freedom, in joint order,
    named ``<joint>_actuator``, with no effort limit, gear ratio 1 and no rotor inertia: a
    family that drives actuators (the adaptive family's motors, which set the reflected
    rotor inertia on them) then works on it. Torques applied as generalized forces (the
    other families) are unchanged. A file with actuators keeps them as written."""
    # (GetJointActuatorIndices(model) is empty before Finalize: filter all of them)
    if any(plant.get_joint_actuator(i).model_instance() == model
           for i in plant.GetJointActuatorIndices()):
        return
    for index in plant.GetJointIndices(model):
        joint = plant.get_joint(index)
        if joint.num_velocities() == 1:
            plant.AddJointActuator(f"{joint.name()}_actuator", joint)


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


#: Drake's discrete solvers of a discrete plant (``time_step > 0``), by the names of
#: ``MultibodyPlantConfig.discrete_contact_approximation``: ``tamsi`` (Drake's TAMSI
#: solver) or one of the convex approximations of its SAP solver (``sap``, ``similar``,
#: ``lagged``). Each takes the joints' viscous damping implicitly; they differ in cost, in
#: how joint limits are kept and in their step (on ``xarm7_drrac_pose`` at 0.3 ms,
#: ``tamsi`` and ``lagged`` end 0.04 and 0.01 rad from a tight continuous run).
DISCRETE_APPROXIMATIONS = {
    "tamsi": DiscreteContactApproximation.kTamsi,
    "sap": DiscreteContactApproximation.kSap,
    "similar": DiscreteContactApproximation.kSimilar,
    "lagged": DiscreteContactApproximation.kLagged,
}


def add_robot_plant(builder, source: Robot, gravity=(0.0, 0.0, -9.81),
                    time_step: float = 0.0, approximation: str = "tamsi"):
    """Add a ``MultibodyPlant`` + ``SceneGraph`` holding ``source`` (a
    :class:`RobotSource` or its :class:`RobotDescription`) to ``builder``.

    ``time_step`` 0 (the default): a continuous plant, integrated by the simulator's
    integrator. ``time_step > 0`` (s): a discrete plant, stepped every ``time_step`` by
    Drake's discrete solver ``approximation`` (:data:`DISCRETE_APPROXIMATIONS`), which
    treats the joints' viscous damping implicitly: a damping time constant far below the
    step (the light wrist links of the xArm7) no longer makes the model stiff. A discrete
    plant also keeps the joints within their position limits (a continuous one ignores
    them) and reads its actuation input once per step, at the step's start. Drake steps it
    by an unrestricted update, which comes before the discrete updates of the same
    instant: a controller sampled at a plant step time reads the state that step has just
    produced (its samples fall at ``kT + time_step``, one plant step after a continuous
    loop's, and each torque acts from the plant step that starts there).

    Returns ``(plant, scene_graph, robot)``; the plant is finalized.
    """
    time_step = float(time_step)
    if not (np.isfinite(time_step) and time_step >= 0):
        raise ValueError(f"time_step: expected a step >= 0 s (0 = continuous), got {time_step!r}")
    if approximation not in DISCRETE_APPROXIMATIONS:
        raise ValueError(f"approximation: expected one of {list(DISCRETE_APPROXIMATIONS)}, "
                         f"got {approximation!r}")
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    if time_step > 0:
        plant.set_discrete_contact_approximation(DISCRETE_APPROXIMATIONS[approximation])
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


def make_controller_model(
    source: Robot,
    perturbation: Optional[ModelPerturbation] = None,
    end_effector: str = "",
    gravity=(0.0, 0.0, -9.81),
    rotor_inertia=None,
) -> ControllerModel:
    """Build a controller's model plant from the same file as the simulated plant
    (``source``: a :class:`RobotSource` or its :class:`RobotDescription`).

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
