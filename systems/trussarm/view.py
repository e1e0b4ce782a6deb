"""Draw the Trussarm's truss in Meshcat: every strut of every module, posed from the joints.

:func:`truss_members` computes, for a configuration ``q`` of the equivalent discrete model,
the world coordinates of both ends of every member of every module
(:data:`systems.trussarm.geometry.MEMBERS`, the module nodes of
:func:`systems.trussarm.geometry.module_nodes` carried through the chain: module ``i``'s
base frame is the top frame of module ``i − 1``, at ``Σ_{j<i} (Q₁⋯Q_{j−1}) r_j`` with
rotation ``Q₁⋯Q_{i−1}``).

:class:`TrussarmVisualizer` is a block that draws them (a cylinder per member, actuators
in a second colour, the tip as a sphere) at its periodic publish events; while recording
(:meth:`TrussarmVisualizer.StartRecording`, the same call as Drake's
``MeshcatVisualizer``) each member's pose and length are stored in the Meshcat animation
at the context's time, so ``Meshcat.StaticHtml()`` replays the truss moving.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem

from systems.trussarm import chain, geometry
from systems.common.validation import ParameterError, as_finite_vector, positive, whole_number

__all__ = ["truss_members", "TrussarmVisualizer"]


def _frames(q: np.ndarray, modules: int):
    """Base frame ``(R, p)`` of every module and the chain's top frame, in the world."""
    q = np.asarray(q, float).reshape(modules, 3)
    Q = chain.module_rotation(q[:, 0], q[:, 1])
    k = np.array([0.0, 0.0, 1.0])
    R, p = np.eye(3), np.zeros(3)
    frames = []
    for i in range(modules):
        frames.append((R, p))
        r = 0.5 * q[i, 2] * (k + Q[i] @ k)
        p = p + R @ r
        R = R @ Q[i]
    frames.append((R, p))
    return frames


def truss_members(q, modules: int, module_geometry=geometry.TRUSSARM_II):
    """``(start, end)``: arrays (modules·M, 3) of the world coordinates of both ends of
    every member (M = ``len(geometry.MEMBERS)`` per module, module by module)."""
    q = as_finite_vector("q", q, 3 * int(modules))
    nodes = geometry.module_nodes(q.reshape(modules, 3), module_geometry)  # (n, N, 3)
    pairs = np.asarray(geometry.MEMBERS)
    starts, ends = [], []
    for i, (R, p) in enumerate(_frames(q, modules)[:-1]):
        world = nodes[i] @ R.T + p
        starts.append(world[pairs[:, 0]])
        ends.append(world[pairs[:, 1]])
    return np.vstack(starts), np.vstack(ends)


def _member_pose(a: np.ndarray, b: np.ndarray):
    """The pose of a unit cylinder (axis z, centred) stretched from ``a`` to ``b``, and the
    length to scale it by."""
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length if length > 0 else np.array([0.0, 0.0, 1.0])
    return RigidTransform(RotationMatrix.MakeFromOneVector(z, 2), 0.5 * (a + b)), length


class TrussarmVisualizer(LeafSystem):
    """Draws the truss of the configuration on its ``configuration`` input (3n) in
    ``meshcat`` under ``prefix``, every ``period`` s (and at initialization).

    .. pydrake_system::

        name: TrussarmVisualizer
        input_ports:
        - configuration
    """

    def __init__(self, meshcat, modules: int, module_geometry=geometry.TRUSSARM_II,
                 tool=(0.0, 0.0, 0.0), period: float = 1 / 32, prefix: str = "trussarm",
                 radius: float = 0.006):
        super().__init__()
        if meshcat is None:
            raise ParameterError("meshcat", "expected a pydrake.geometry.Meshcat")
        self._meshcat = meshcat
        self._modules = whole_number("modules", modules)
        self._geometry = geometry.check_geometry(module_geometry)
        self._tool = as_finite_vector("tool", tool, 3)
        self._prefix = "/" + str(prefix).strip("/")
        self._radius = positive("radius", radius)
        self._recording = False
        self._input = self.DeclareVectorInputPort("configuration", 3 * self._modules)
        self.DeclarePeriodicPublishEvent(period_sec=positive("period", period),
                                         offset_sec=0.0, publish=self._publish)
        self.DeclareInitializationPublishEvent(publish=self._publish)
        self._drawn = False
        self._actuators = set(int(i) for i in geometry.ACTUATOR_MEMBERS)
        self._per_module = len(geometry.MEMBERS)

    def _path(self, index: int) -> str:
        module, member = divmod(index, self._per_module)
        return f"{self._prefix}/module{module}/member{member}"

    def _draw_objects(self):
        strut = Rgba(0.55, 0.6, 0.7, 1.0)
        actuator = Rgba(0.85, 0.35, 0.1, 1.0)
        for index in range(self._modules * self._per_module):
            colour = actuator if index % self._per_module in self._actuators else strut
            self._meshcat.SetObject(self._path(index) + "/bar", Cylinder(self._radius, 1.0),
                                    colour)
        self._meshcat.SetObject(f"{self._prefix}/tip", Sphere(2.5 * self._radius),
                                Rgba(0.1, 0.5, 0.1, 1.0))
        self._drawn = True

    def _publish(self, context):
        if not self._drawn:
            self._draw_objects()
        q = self._input.Eval(context)
        if not np.all(np.isfinite(q)):
            return EventStatus.DidNothing()
        time = context.get_time() if self._recording else None
        starts, ends = truss_members(q, self._modules, self._geometry)
        for index, (a, b) in enumerate(zip(starts, ends)):
            X, length = _member_pose(a, b)
            path = self._path(index)
            self._meshcat.SetTransform(path, X, time)
            self._meshcat.SetProperty(path + "/bar", "scale", [1.0, 1.0, length], time)
        R, p = _frames(q, self._modules)[-1]
        self._meshcat.SetTransform(f"{self._prefix}/tip", RigidTransform(p + R @ self._tool),
                                   time)
        return EventStatus.Succeeded()

    # the recording interface of Drake's MeshcatVisualizer
    def StartRecording(self, set_transforms_while_recording: bool = True):
        self._meshcat.StartRecording(set_visualizations_while_recording=bool(
            set_transforms_while_recording))
        self._recording = True

    def StopRecording(self):
        self._meshcat.StopRecording()
        self._recording = False

    def PublishRecording(self):
        self._meshcat.PublishRecording()
