"""3-D animations of a scenario: a Meshcat recording exported as one self-contained HTML file.

:func:`record_animation` *replays* a run: the joints logged in its result
(:meth:`diagrams.builders.Built.shown_positions`) drive a geometry-only copy of the arm
(with any obstacles of the diagram) in a small diagram stepped through the logged times, so
the scenario is never simulated a second time and the metrics never depend on
visualisation. ``Meshcat.StaticHtml()`` then gives the scene, the animation and Meshcat's
JavaScript in one page that plays offline from ``file://``.

One Meshcat server (``pydrake.geometry.StartMeshcat``, on localhost) is started on first use
and reused: starting one per scenario is slow. Its scene is cleared before each recording.

The camera is aimed at what the animation draws (:func:`camera_pose`): the points of the
drawn geometry over the replayed motion (every illustration geometry of the replay's
``SceneGraph``: the arm's bodies, their meshes' convex hulls, obstacles; for a view that
draws into Meshcat directly, e.g. the Trussarm's truss, the positions its recording
animates), seen from above at :data:`VIEW_ELEVATION_DEG`, broadside to the scene's
widest horizontal direction turned by :data:`VIEW_TURN_DEG` (a three-quarter view), close
enough that the scene fills :data:`FRAME_FILL` of the frame's height or width (whichever
binds). Each family thus gets the view its motion calls for, from its geometry, with no
per-robot numbers.
"""

from __future__ import annotations

import base64
import math
import re
import threading
from pathlib import Path
from typing import List, Optional, Tuple

import numpy as np
from pydrake.geometry import (Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh,
                              MeshcatVisualizer, Role, SceneGraph, Sphere, StartMeshcat)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.execution import execute
from diagrams.files import write_text
from diagrams.meshes import converted_obj
from diagrams.robots import ROBOTS
from diagrams.scenario import Scenario

_meshcat = None
_lock = threading.Lock()


#: How ``Meshcat.StaticHtml()`` embeds each scene command (msgpack, base64 in a data: URL).
_EMBEDDED = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)')

#: Vertical field of view of Meshcat's default camera (degrees: three.js's
#: ``PerspectiveCamera`` as Meshcat makes it, ``Meshcat.PerspectiveCamera().fov``).
CAMERA_FOV_DEG = 75.0
#: Width / height of the frame the camera is aimed for: a 1280 x 900 browser window (a
#: wider window only adds margin at the sides).
FRAME_ASPECT = 1280 / 900
#: Share of the frame's height or width (whichever binds) the drawn scene spans.
FRAME_FILL = 0.75
#: Height of the camera above the scene's centre, as an angle of elevation (degrees).
VIEW_ELEVATION_DEG = 20.0
#: Turn of the camera away from broadside to the scene's widest horizontal direction
#: (degrees): a three-quarter view, which shows depth.
VIEW_TURN_DEG = 30.0
#: Meshcat's own view ``(camera, target)`` in world coordinates: where a recording with
#: nothing to aim at (:func:`recorded_points` found nothing) is seen from.
DEFAULT_CAMERA = ((0.0, -3.0, 1.0), (0.0, 0.0, 0.0))
#: Sample times of the replayed motion at which the drawn geometry is measured.
FRAMING_SAMPLES = 24


def shared_meshcat():
    """The module's Meshcat instance, started on first call (a local server, no internet)."""
    global _meshcat
    with _lock:
        if _meshcat is None:
            _meshcat = StartMeshcat()
        return _meshcat


def spatial(scenario: Scenario) -> bool:
    """Whether ``scenario``'s robot is spatial (worth a 3-D animation): the robot
    catalogue marks the planar ones (:attr:`diagrams.robots.NamedRobot.planar`); a robot
    file is taken as spatial."""
    info = ROBOTS.get(scenario.robot.name)
    return not (info is not None and info.planar)


def _visualizers(diagram):
    """Every ``MeshcatVisualizer`` in ``diagram`` (searched recursively), and every other
    system with the same recording interface (``StartRecording``, ``StopRecording``,
    ``PublishRecording``; e.g. the Trussarm's truss view)."""
    found = []
    for system in diagram.GetSystems():
        if isinstance(system, MeshcatVisualizer) or callable(
                getattr(system, "PublishRecording", None)):
            found.append(system)
        elif hasattr(system, "GetSystems"):
            found.extend(_visualizers(system))
    return found


def _scene_graphs(diagram):
    found = []
    for system in diagram.GetSystems():
        if isinstance(system, SceneGraph):
            found.append(system)
        elif hasattr(system, "GetSystems"):
            found.extend(_scene_graphs(system))
    return found


def _hull(shape):
    """The convex hull of a ``Mesh`` or ``Convex`` shape (scaled), read by Drake; for a
    format Drake does not read back (COLLADA), from the mesh's cached OBJ conversion
    (:func:`diagrams.meshes.converted_obj`); ``None`` when neither can be had."""
    try:
        return shape.GetConvexHull()
    except Exception:  # noqa: BLE001 (Drake refuses the format: try the OBJ conversion)
        pass
    try:
        source = shape.source()
        if not source.is_path():
            return None
        obj = converted_obj(source.path())
        return type(shape)(str(obj), shape.scale3()).GetConvexHull()
    except Exception:  # noqa: BLE001 (no extent known: the shape is left out of the framing)
        return None


def _shape_corners(shape) -> Optional[np.ndarray]:
    """The corners (8, 3) of a box around ``shape`` in its own frame; ``None`` for a shape
    without a finite extent (a half space) or a mesh whose hull Drake cannot compute."""
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
    elif isinstance(shape, Sphere):
        half = np.full(3, shape.radius())
    elif isinstance(shape, Cylinder):
        half = np.array([shape.radius(), shape.radius(), 0.5 * shape.length()])
    elif isinstance(shape, Capsule):
        half = np.array([shape.radius(), shape.radius(), 0.5 * shape.length() + shape.radius()])
    elif isinstance(shape, Ellipsoid):
        half = np.array([shape.a(), shape.b(), shape.c()])
    elif isinstance(shape, (Mesh, Convex)):
        hull = _hull(shape)
        if hull is None:
            return None
        vertices = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                         for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    else:
        return None
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return signs * half


class _GeometryPoints:
    """The world points of the drawn (illustration) geometry of a diagram's
    ``SceneGraph`` objects, collected at the times :meth:`sample` is called."""

    def __init__(self, diagram):
        self._graphs = _scene_graphs(diagram)
        self._corners = {}
        self.points: List[np.ndarray] = []

    def sample(self, root_context) -> None:
        for graph in self._graphs:
            query = graph.get_query_output_port().Eval(graph.GetMyContextFromRoot(root_context))
            inspector = query.inspector()
            for gid in inspector.GetAllGeometryIds(Role.kIllustration):
                if gid not in self._corners:
                    self._corners[gid] = _shape_corners(inspector.GetShape(gid))
                corners = self._corners[gid]
                if corners is None:
                    continue
                X = query.GetPoseInWorld(gid)
                self.points.append(corners @ X.rotation().matrix().T + X.translation())

    def array(self) -> Optional[np.ndarray]:
        return np.vstack(self.points) if self.points else None


def recorded_points(commands) -> Optional[np.ndarray]:
    """The positions a Meshcat recording (the msgpack ``commands`` of a ``StaticHtml``
    page, :func:`embedded_commands`) animates: every key of every ``.position`` track, for
    the paths whose parents carry no transform of their own (the world frame: how a
    visualiser writes its frames); ``None`` when there is none."""
    try:
        import msgpack  # deferred: only views without a SceneGraph need it
    except ImportError:
        return None
    decoded = [msgpack.unpackb(c, raw=False, strict_map_key=False) for c in commands]
    moved = set()
    for command in decoded:
        if command.get("type") == "set_transform":
            moved.add(command.get("path", ""))
        for animation in command.get("animations", ()) if command.get("type") == \
                "set_animation" else ():
            moved.add(animation.get("path", ""))
    points = []
    for command in decoded:
        if command.get("type") != "set_animation":
            continue
        for animation in command.get("animations", ()):
            path = animation.get("path", "")
            parents = ["/".join(path.split("/")[:i]) for i in range(2, path.count("/") + 1)]
            if any(parent in moved for parent in parents):
                continue
            for track in animation.get("clip", {}).get("tracks", ()):
                if track.get("name") == ".position":
                    points.extend(key["value"] for key in track.get("keys", ())
                                  if len(key.get("value", ())) == 3)
    points = np.asarray(points, float).reshape(-1, 3)
    points = points[np.all(np.isfinite(points), axis=1)]
    return points if len(points) else None


#: The horizontal direction the camera's side is chosen toward (:func:`camera_pose`).
_SIDE = np.array([0.5, -1.0])


def camera_pose(points, fov_deg: float = CAMERA_FOV_DEG, aspect: float = FRAME_ASPECT,
                fill: float = FRAME_FILL, elevation_deg: float = VIEW_ELEVATION_DEG,
                turn_deg: float = VIEW_TURN_DEG) -> Tuple[np.ndarray, np.ndarray]:
    """``(camera_in_world, target_in_world)`` of a perspective camera (vertical field of
    view ``fov_deg``, frame ``aspect`` = width / height, world ``z`` up) that sees all of
    ``points`` (n, 3) with the farthest out at ``fill`` of the half-frame, in the
    direction that binds.

    The target is the centre of the points' bounding box. The camera looks from
    ``elevation_deg`` above the horizontal, from broadside to the widest horizontal
    direction of the points (the principal axis of their ``x, y`` spread) turned by
    ``turn_deg`` toward it, on the side of :data:`_SIDE` (toward ``-y``, where Meshcat's
    own view is, and off the axes, along which an arm often reaches). The
    distance is the smallest at which every point projects inside ``fill`` of the frame:
    for a point at ``(x, y)`` across and ``s`` toward the camera from the target,
    ``D >= s + |x| / (fill tan(h/2))`` and ``D >= s + |y| / (fill tan(v/2))``.
    """
    points = np.asarray(points, float).reshape(-1, 3)
    if not len(points) or not np.all(np.isfinite(points)):
        raise ValueError("points: expected finite (n, 3) points, n >= 1")
    if not (0 < fov_deg < 180 and aspect > 0 and 0 < fill <= 1):
        raise ValueError("fov_deg, aspect, fill: expected 0 < fov_deg < 180, aspect > 0, "
                         "0 < fill <= 1")
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lo + hi)
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    spread = xy.T @ xy
    if np.allclose(spread, 0):
        widest = np.array([0.0, 1.0])
    else:
        widest = np.linalg.eigh(spread)[1][:, -1]
    broadside = np.array([widest[1], -widest[0]])
    if broadside @ _SIDE < 0:
        broadside = -broadside
    turn = math.radians(turn_deg)
    across = np.cos(turn) * broadside + np.sin(turn) * widest
    elevation = math.radians(elevation_deg)
    toward = np.array([np.cos(elevation) * across[0], np.cos(elevation) * across[1],
                       np.sin(elevation)])
    right = np.cross(-toward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -toward)
    relative = points - target
    s, x, y = relative @ toward, relative @ right, relative @ up
    tan_v = math.tan(math.radians(fov_deg) / 2)
    tan_h = aspect * tan_v
    size = float(np.linalg.norm(hi - lo))
    distance = max(float(np.max(s + np.abs(x) / (fill * tan_h))),
                   float(np.max(s + np.abs(y) / (fill * tan_v))),
                   float(np.max(s)) + max(0.05, 0.1 * size))
    return target + distance * toward, target


def aim_camera(meshcat, points) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """Aim ``meshcat``'s camera at ``points`` (:func:`camera_pose`); nothing when there are
    none. Returns the pose set."""
    if points is None or not len(points):
        return None
    camera, target = camera_pose(points)
    meshcat.SetCameraPose(camera, target)
    return camera, target


def replay(built, result, meshcat) -> Optional[np.ndarray]:
    """Clear ``meshcat`` and publish, as its recording, the arm of ``built`` moving through
    the joints logged in ``result`` (:meth:`diagrams.builders.Built.shown_positions`, held
    linearly between samples), drawn by :meth:`diagrams.builders.Built.add_view` (the
    arm and the built diagram's extra geometry, e.g. obstacles).

    Nothing is simulated again: a small diagram of a ``TrajectorySource`` of the logged
    joints, a geometry-only plant and a ``MeshcatVisualizer`` is stepped through the
    logged times. Meanwhile the drawn geometry is measured at :data:`FRAMING_SAMPLES`
    times and the camera aimed at it (:func:`aim_camera`). Returns the points measured
    (``None`` for a view without a ``SceneGraph``: nothing was aimed).
    """
    t, q = built.shown_positions(result)
    keep = np.concatenate([[True], np.diff(t) > 0])  # drop repeated sample times
    t, q = t[keep], q[keep]
    if len(t) < 2:
        raise ValueError("result: fewer than two logged samples to replay")
    meshcat.Delete()
    meshcat.DeleteRecording()
    meshcat.SetCameraPose(*DEFAULT_CAMERA)  # (the camera outlives Delete)
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, q.T)))
    built.add_view(builder, source.get_output_port(), meshcat)
    diagram = builder.Build()
    visualizers = _visualizers(diagram)
    for vis in visualizers:
        vis.StartRecording(set_transforms_while_recording=False)
    simulator = Simulator(diagram)
    simulator.get_mutable_context().SetTime(float(t[0]))
    simulator.Initialize()
    measured = _GeometryPoints(diagram)
    for time in np.unique(np.linspace(float(t[0]), float(t[-1]), FRAMING_SAMPLES)):
        simulator.AdvanceTo(float(time))
        measured.sample(simulator.get_context())
    simulator.AdvanceTo(float(t[-1]))
    for vis in visualizers:
        vis.StopRecording()
        vis.PublishRecording()
    points = measured.array()
    aim_camera(meshcat, points)
    return points


def show(scenario: Scenario, meshcat=None, built=None, result=None) -> str:
    """Play ``scenario`` in a live Meshcat view (notebooks): replay its run (``built`` and
    ``result`` of :func:`diagrams.execution.execute`; run now when not given) into the
    shared Meshcat and return the view's URL (replay it with the animation controls)."""
    meshcat = shared_meshcat() if meshcat is None else meshcat
    if built is None or result is None:
        built, result, _ = execute(scenario)
    with _lock:
        replay(built, result, meshcat)
    return meshcat.web_url()


def record_animation(scenario: Scenario, path, meshcat=None, built=None, result=None) -> Path:
    """Write the animation of ``scenario``'s run to ``path`` as one self-contained page.

    ``built``/``result``: the run to replay (from :func:`diagrams.execution.execute`);
    when not given the scenario is run once here. ``meshcat`` defaults to the shared
    instance (:func:`shared_meshcat`). The file is written atomically. A run that stopped
    early (diverged) is replayed up to where it stopped. Returns ``path``.
    """
    meshcat = shared_meshcat() if meshcat is None else meshcat
    if built is None or result is None:
        built, result, _ = execute(scenario)
    with _lock:
        measured = replay(built, result, meshcat)
        page = meshcat.StaticHtml()
        if measured is None:  # a view drawing into Meshcat itself: frame what it recorded
            if aim_camera(meshcat, recorded_points(embedded_commands(page))) is not None:
                page = meshcat.StaticHtml()
    return write_text(path, page)


def embedded_commands(page: str) -> List[bytes]:
    """The Meshcat commands a ``StaticHtml`` page replays (msgpack bytes, in page order).

    Each holds its ``type`` (``set_object``, ``set_transform``, ``set_property``,
    ``set_animation``) and scene ``path`` as plain msgpack strings, so
    ``b"set_animation" in command`` finds the recording.
    """
    return [base64.b64decode(blob) for blob in _EMBEDDED.findall(page)]
