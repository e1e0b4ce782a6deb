"""Task-augmentation constraints for closed-loop inverse kinematics of redundant arms.

Sciavicco & Siciliano (1987) run the CLIK law ``q̇ = α J_eᵀ e_e`` (their eq. 23) on an
*extended* task ``J_e = [J; J_o; U]``, ``e_e = [e; e_o; e_q]``: every *active* constraint
adds one row. This module holds the pieces the CLIK block (``systems/redundant_clik/blocks.py``)
stacks; it is pure Python over a built Drake diagram, float only, and knows nothing of
``diagrams/``.

Contents
--------
- :func:`add_obstacle` registers an anchored obstacle (``Sphere``, ``Box``, ``Capsule``,
  ``Cylinder``) with a proximity role, before or after the plant is finalized.
- :class:`ProximityModel` wraps a built diagram holding a ``MultibodyPlant`` registered
  with a ``SceneGraph``: ``set_positions(q, context)``, ``closest(body, obstacle, context)
  -> Closest`` (the minimum signed distance over the body's collision geometries),
  ``point_jacobian``.
- :class:`ObstacleParams`: an obstacle's shape and pose (``drake_shape()``, ``pose()``),
  the record a scenario's ``obstacles:`` entry is.
- :class:`ConstraintParams`: one constraint task's parameter record (``kind: obstacle`` or
  ``joint_limit``), checked once on construction; the record a scenario's
  ``constraints:`` entry is.
- :class:`ObstacleAvoidance` and :class:`JointLimit`, made from a ``ConstraintParams``:
  ``evaluate(q, context=None) -> ConstraintRow`` and ``gradient(q, context=None)``
  (``context``: the proximity model's Context to query in, which a block keeps per
  Context; a joint limit needs none); attributes ``name``, ``gain``, ``threshold``.
- :class:`ConstraintManager`: the activation rule (at most ``n − m`` active rows), a pure
  function of the current flags and errors (:class:`Activation`); the flags are the
  caller's state.
- :func:`extended_system`: stacks the task and the active rows with their weights.

Sign conventions (one for every constraint)
-------------------------------------------
Each constraint has a *task quantity* ``s`` (a distance in m or a joint margin in rad,
``ConstraintRow.quantity``) that must stay above a threshold ``s_o > 0``
(``threshold``). Its error ``e`` grows as ``s`` shrinks and is positive exactly when the
threshold is violated (``s < s_o``); its row ``j`` is ``j = −∂e/∂q``, so that for a fixed
obstacle / fixed limit ``ė = −j q̇`` (the paper's convention for the task error
``ė = ẋ_d − J q̇``). Hence in ``q̇ = α J_eᵀ W e_e`` an active row contributes
``α k j e`` to ``q̇`` and ``ṡ ∝ (∂s/∂q)·jᵀ e``, which is ``> 0`` when ``e > 0``: the
constraint pushes ``s`` back up.

- Obstacle, linear form (the one that reproduces the paper's figures):
  ``e = s_o − s``, ``j = ∂s/∂q = d̂ᵀ J_po``.
- Obstacle, quadratic form (eq. 13–15 as written): ``e = ½ (s_o² − s²)``,
  ``j = s ∂s/∂q = dᵀ J_po``.
- Joint limit (eq. 17–19): ``s = q_i − q_i,min`` (``side="lower"``, ``j = +e_iᵀ``) or
  ``s = q_i,max − q_i`` (``side="upper"``, ``j = −e_iᵀ``); ``e = s_o − s``.

``gradient(q)`` is ``∂s/∂q`` (an ``(n,)`` array), for the null-space alternative
``q̇ = J†ẋ + (I − J†J) z``, ``z = Σ_c k_c ∇s_c``.

Obstacle distances
------------------
``s = signed_distance(link geometries, obstacle) + margin``, with ``d = p_o − c`` of norm
``s`` along Drake's normal ``n̂`` (from the obstacle to the link), ``p_o`` the link's
nearest point held fixed in the link (``J_po`` its translational Jacobian) and ``c`` the
obstacle's nearest point. ``margin`` lets a link modelled as a thin capsule of radius
``r_l`` and a sphere obstacle of radius ``r_o`` report the distance between the link's
axis and the obstacle's centre (the paper's point-obstacle distance): ``margin = r_l +
r_o``. (With a margin, ``p_o`` is still the point on the capsule surface; a rigid
shift along ``n̂`` changes neither ``n̂`` nor the gradient.) Drake measures a ``Mesh`` in
the proximity role by its convex hull, so for published arms the distance is to the hull,
found by an iterative (GJK) solver: measured on the xArm7's ``link7`` against a 0.05 m
sphere 0.15 m down to 0.02 m away, the distance is within 1e-7 to 1e-5 m of the exact hull
distance but the witness point is 1e-4 to 5e-4 m off along the face, so the row
``n̂ᵀ J_po`` is good to only ~2e-4 to 3e-3 (absolute, for a row of norm ~0.45), and the
distance jumps by ~5e-8 m between neighbouring postures (finite differences need steps
≳ 1e-4 rad). Primitive pairs are closed-form: the planar arm's capsules against a sphere
agree with the point-to-segment distance to ~1e-15 m.

A constraint whose quantity is already ``≤ 0`` (the obstacle inside the link, a joint
beyond its limit) still evaluates: ``quantity`` is then ``≤ 0`` (Drake's penetration depth
for overlapping geometry) and :meth:`ConstraintManager.step` with ``quantities`` lists
it in ``violated``; :meth:`ConstraintManager.status` turns it into a status string. The
quadratic form's row ``s ∂s/∂q`` changes sign with ``s`` and is meaningless there.

Activation (:class:`ConstraintManager`)
---------------------------------------
An inactive constraint becomes active when its error becomes ``> 0``; an active one is
released when its error becomes ``< 0`` (``e == 0`` keeps the current state): the paper's
rule. An optional *release margin* ``r ≥ 0`` per constraint (``release_margins``, in the
unit of the constraint's error) delays the release to ``e < −r``: a hysteresis band
``−r ≤ e ≤ 0`` in which an active constraint stays active (and an inactive one stays
inactive). ``r = 0`` is the paper's rule exactly (``e < −0.0`` is ``e < 0``). The
constraints take the margin in the unit of their quantity (``release_margin``: m of
distance, rad of joint margin, which a joint limit's record gives in degrees: the
constraint is released once the quantity is more than ``r`` above the threshold) and give
it in the unit of their error as
``release_error_margin`` (the same number for the linear forms; ``½((s_o + r)² − s_o²)``
for the quadratic obstacle form). Releases are
applied first, then activations in priority order while fewer than ``max_active`` (the
redundancy ``n − m``) are active; an active constraint is never pre-empted by a
higher-priority one. A constraint that wants activation but finds no free slot is listed
in ``saturated``. The manager has no clock: a block logs the flags and the
activation/release times are read from the log.
"""

import dataclasses as dc
from collections.abc import Mapping, Sequence
from typing import List, NamedTuple

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    Cylinder,
    GeometryInstance,
    MakePhongIllustrationProperties,
    ProximityProperties,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable

from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    one_of,
    positive,
    record_or_fields,
)

__all__ = [
    "CONSTRAINT_KINDS",
    "LIMIT_SIDES",
    "OBSTACLE_FORMS",
    "OBSTACLE_SHAPES",
    "Activation",
    "Closest",
    "ConstraintManager",
    "ConstraintParams",
    "ConstraintRow",
    "JointLimit",
    "ObstacleAvoidance",
    "ObstacleParams",
    "ProximityModel",
    "add_obstacle",
    "extended_system",
]

#: the obstacle shapes, by the name :class:`ObstacleParams` gives them: the pydrake shapes
#: :func:`add_obstacle` accepts
OBSTACLE_SHAPES = {"sphere": Sphere, "box": Box, "capsule": Capsule, "cylinder": Cylinder}
#: the obstacle-avoidance error forms
OBSTACLE_FORMS = ("linear", "quadratic")
#: the joint-limit sides
LIMIT_SIDES = ("lower", "upper")
#: the kinds of constraint task (:attr:`ConstraintParams.kind`): the class each is made as
#: is :class:`ObstacleAvoidance` or :class:`JointLimit`
CONSTRAINT_KINDS = ("obstacle", "joint_limit")


# -- results ------------------------------------------------------------------------------

@dc.dataclass(frozen=True)
class Closest:
    """The nearest points between a body and an obstacle, in metres.

    ``distance``: the signed distance (negative when they overlap); ``p_WCa``: the body's
    nearest point in world; ``p_WCb``: the obstacle's nearest point in world; ``body``: the
    body's name; ``p_BCa``: the body's nearest point in the body frame; ``nhat_W``: the unit
    normal from the obstacle towards the body (the direction in which moving the body
    point increases the distance; ``(p_WCa − p_WCb)/distance`` when ``distance > 0``).
    """

    distance: float
    p_WCa: np.ndarray
    p_WCb: np.ndarray
    body: str
    p_BCa: np.ndarray
    nhat_W: np.ndarray = dc.field(default_factory=lambda: np.full(3, np.nan))


@dc.dataclass(frozen=True)
class ConstraintRow:
    """One constraint's contribution at a configuration.

    ``error``: ``e`` (``> 0`` when the threshold is violated); ``row``: ``j = −∂e/∂q``, an
    ``(n,)`` array; ``quantity``: the task quantity ``s`` (distance in m or joint margin in
    rad; ``≤ 0`` means the constraint is already violated).
    """

    error: float
    row: np.ndarray
    quantity: float


# -- obstacles and proximity ---------------------------------------------------------------

def _as_pose(name: str, X) -> RigidTransform:
    if isinstance(X, RigidTransform):
        return X
    return RigidTransform(as_finite_vector(name, X, 3))


def add_obstacle(plant, scene_graph, name: str, shape, X_WO, rgba=(0.8, 0.2, 0.2, 0.6)):
    """Register an obstacle ``shape`` anchored at ``X_WO`` (a ``RigidTransform`` or a
    3-vector position) with proximity and illustration roles; return its ``GeometryId``.

    ``shape`` is a pydrake ``Sphere``, ``Box``, ``Capsule`` or ``Cylinder``. Before
    ``plant.Finalize()`` the obstacle is registered on the plant's world body
    (``plant.RegisterCollisionGeometry``); after it, directly with ``scene_graph`` under the
    plant's source (it must then be added before the diagram's context is created). The
    name is the geometry's name, which :class:`ProximityModel` looks obstacles up by.
    """
    if not isinstance(name, str) or not name:
        raise ParameterError("name", f"expected a non-empty string, got {name!r}")
    if not isinstance(shape, tuple(OBSTACLE_SHAPES.values())):
        raise ParameterError(
            "shape", f"expected one of {[s.__name__ for s in OBSTACLE_SHAPES.values()]}, "
                     f"got {shape!r}")
    X_WO = _as_pose("X_WO", X_WO)
    if not plant.geometry_source_is_registered():
        raise ParameterError("plant", "the plant is not registered with a SceneGraph")
    inspector = scene_graph.model_inspector()
    taken = {inspector.GetName(g)
             for g in inspector.GetGeometries(inspector.world_frame_id(), Role.kProximity)}
    if name in taken:
        raise ParameterError("name", f"an anchored proximity geometry {name!r} already exists")
    if not plant.is_finalized():
        world = plant.world_body()
        geometry = plant.RegisterCollisionGeometry(world, X_WO, shape, name,
                                                   ProximityProperties())
        plant.RegisterVisualGeometry(world, X_WO, shape, name + "_visual", np.asarray(rgba))
        return geometry
    instance = GeometryInstance(X_WO, shape, name)
    instance.set_proximity_properties(ProximityProperties())
    instance.set_illustration_properties(MakePhongIllustrationProperties(np.asarray(rgba)))
    return scene_graph.RegisterAnchoredGeometry(plant.get_source_id(), instance)


def _finite(name: str, values, size: int, what: str) -> None:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        a = np.full(0, np.nan)
    if a.shape != (size,) or not np.all(np.isfinite(a)):
        raise ParameterError(name, f"expected {what}, got {values!r}")


@dc.dataclass(frozen=True)
class ObstacleParams:
    """A convex obstacle fixed in the world, checked once, on construction: its ``name``
    (the geometry's, which constraints refer to), ``shape`` (:data:`OBSTACLE_SHAPES`;
    ``sphere``: ``radius``; ``box``: ``size``, 3 lengths; ``capsule`` / ``cylinder``:
    ``radius`` and ``length``; m), its ``position`` (m) and orientation ``rpy`` (deg,
    roll-pitch-yaw; empty: the world's). :meth:`drake_shape` and :meth:`pose` are what
    :func:`add_obstacle` takes. A scenario's ``obstacles:`` entries are this record."""

    name: str = "obstacle"
    shape: str = "sphere"
    radius: float = 0.01
    length: float = 0.0
    size: List[float] = dc.field(default_factory=list)
    position: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: List[float] = dc.field(default_factory=list)

    def __post_init__(self):
        one_of("shape", self.shape, OBSTACLE_SHAPES)
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", f"expected a non-empty name, got {self.name!r}")
        if self.shape == "box":
            _finite("size", self.size, 3, "3 lengths > 0 (m)")
            if not all(s > 0 for s in self.size):
                raise ParameterError("size", f"expected 3 lengths > 0 (m), got {self.size!r}")
        else:
            positive("radius", self.radius)
        if self.shape in ("capsule", "cylinder"):
            positive("length", self.length)
        _finite("position", self.position, 3, "3 finite values (m)")
        if len(self.rpy):
            _finite("rpy", self.rpy, 3, "3 finite angles (deg)")

    def drake_shape(self):
        """The pydrake shape (:data:`OBSTACLE_SHAPES`)."""
        if self.shape == "sphere":
            return Sphere(self.radius)
        if self.shape == "box":
            return Box(*self.size)
        if self.shape == "capsule":
            return Capsule(self.radius, self.length)
        return Cylinder(self.radius, self.length)

    def pose(self) -> RigidTransform:
        """``X_WO``: the position, rotated by ``rpy`` (deg) when given."""
        R = RotationMatrix(RollPitchYaw(np.deg2rad(self.rpy))) if self.rpy else RotationMatrix()
        return RigidTransform(R, np.asarray(self.position, float))


class ProximityModel:
    """Distances and point Jacobians of a built diagram's plant against its obstacles.

    ``ProximityModel(diagram, plant, scene_graph, obstacles=None)``: ``diagram`` is built
    and holds ``plant`` (finalized, registered with ``scene_graph``); the model creates
    and creates a context of it, ``context``. Every query takes the ``context`` to work
    in (a root Context of ``diagram``; default ``None``: the model's own, for direct use
    outside a diagram): a block gives its per-Context copy
    (:func:`systems.common.scratch.declare_scratch` with ``context`` as the prototype), so the
    model holds nothing that one simulation writes and another reads. Obstacles are the
    proximity geometries anchored to the world frame, by geometry name (``obstacles`` maps
    extra names to ``GeometryId`` s, e.g. the values :func:`add_obstacle` returned).
    Jacobians are with respect to ``q̇`` (``JacobianWrtVariable.kQDot``),
    ``3 × plant.num_positions()``.
    """

    def __init__(self, diagram, plant, scene_graph, obstacles: Mapping | None = None):
        if not plant.is_finalized():
            raise ParameterError("plant", "expected a finalized MultibodyPlant")
        if not plant.geometry_source_is_registered():
            raise ParameterError("plant", "the plant is not registered with a SceneGraph")
        self.diagram, self.plant, self.scene_graph = diagram, plant, scene_graph
        self.context = diagram.CreateDefaultContext()
        self._query_port = scene_graph.get_query_output_port()
        self.num_positions = plant.num_positions()
        inspector = scene_graph.model_inspector()
        self._world = plant.world_frame()
        world_geometries = inspector.GetGeometries(inspector.world_frame_id(), Role.kProximity)
        self._obstacles = {inspector.GetName(g): g for g in world_geometries}
        for key, geometry in (obstacles or {}).items():
            self._obstacles[str(key)] = geometry
        # per body: [(GeometryId, X_BG)] of its proximity geometries, and its frame
        self._bodies = {}
        for index in range(1, plant.num_bodies()):  # body 0 is the world
            body = plant.get_body(BodyIndex(index))
            geometries = plant.GetCollisionGeometriesForBody(body)
            if geometries:
                self._bodies.setdefault(body.name(), (
                    body, [(g, inspector.GetPoseInFrame(g)) for g in geometries]))

    # -- names ---------------------------------------------------------------------------
    @property
    def obstacle_names(self) -> tuple:
        return tuple(self._obstacles)

    @property
    def body_names(self) -> tuple:
        """Bodies with collision geometry, the ones :meth:`closest` accepts."""
        return tuple(self._bodies)

    def check_body(self, name: str, parameter: str = "body") -> str:
        if name not in self._bodies:
            raise ParameterError(parameter, f"unknown body {name!r} (or it has no collision "
                                            f"geometry); known: {sorted(self.body_names)}")
        return name

    def check_obstacle(self, name: str, parameter: str = "obstacle") -> str:
        if name not in self._obstacles:
            raise ParameterError(parameter,
                                 f"unknown obstacle {name!r}; known: {sorted(self._obstacles)}")
        return name

    # -- queries -------------------------------------------------------------------------
    def _plant_context(self, context):
        return self.plant.GetMyContextFromRoot(self.context if context is None else context)

    def set_positions(self, q, context=None) -> None:
        """Set the plant's positions in ``context`` (class docstring; a no-op when they are
        already ``q``, so Drake's caches stay valid between ``closest`` and
        ``point_jacobian`` calls)."""
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.size != self.num_positions:
            raise ParameterError("q", f"expected {self.num_positions} values, got {q.size}")
        pc = self._plant_context(context)
        if not np.array_equal(q, self.plant.GetPositions(pc)):
            self.plant.SetPositions(pc, q)

    def _nearest(self, geometries, obstacle, context):
        """``(pair, X_BG, p_GCa, p_OCb, nhat_W)`` of the body geometry nearest ``obstacle``."""
        root = self.context if context is None else context
        query = self._query_port.Eval(self.scene_graph.GetMyContextFromRoot(root))
        best, best_X_BG = None, None
        for geometry, X_BG in geometries:
            # the link first: for a mesh against a sphere, Drake's witness on the mesh is
            # ~1e-4 m off this way and ~1e-2 m off the other way round (measured, xArm7)
            pair = query.ComputeSignedDistancePairClosestPoints(geometry, obstacle)
            if best is None or pair.distance < best.distance:
                best, best_X_BG = pair, X_BG
        if best.id_A == obstacle:  # Drake keeps the argument order; guard anyway
            return query, best, best_X_BG, best.p_BCb, best.p_ACa, -best.nhat_BA_W
        return query, best, best_X_BG, best.p_ACa, best.p_BCb, best.nhat_BA_W

    def closest(self, body_name: str, obstacle_name: str, context=None) -> Closest:
        """The nearest points between ``body_name``'s collision geometries (the one at
        minimum signed distance) and the obstacle, at the positions of ``context``."""
        body, geometries = self._bodies[self.check_body(body_name)]
        obstacle = self._obstacles[self.check_obstacle(obstacle_name)]
        query, best, X_BG, p_GCa, p_OCb, nhat_W = self._nearest(geometries, obstacle, context)
        p_BCa = X_BG.multiply(p_GCa)
        X_WB = self.plant.EvalBodyPoseInWorld(self._plant_context(context), body)
        return Closest(distance=float(best.distance), p_WCa=X_WB.multiply(p_BCa),
                       p_WCb=query.GetPoseInWorld(obstacle).multiply(p_OCb),
                       body=body_name, p_BCa=p_BCa, nhat_W=np.array(nhat_W, dtype=float))

    def distance_and_gradient(self, body_name: str, obstacle_name: str, context=None):
        """``(signed distance, n̂ᵀ J_po)`` at the positions of ``context``: :meth:`closest`
        and :meth:`point_jacobian` in one call, without building a :class:`Closest`."""
        body, geometries = self._bodies[self.check_body(body_name)]
        obstacle = self._obstacles[self.check_obstacle(obstacle_name)]
        _, best, X_BG, p_GCa, _, nhat_W = self._nearest(geometries, obstacle, context)
        J = self.plant.CalcJacobianTranslationalVelocity(
            self._plant_context(context), JacobianWrtVariable.kQDot, body.body_frame(),
            X_BG.multiply(p_GCa), self._world, self._world)
        return float(best.distance), nhat_W @ J

    def point_jacobian(self, body_name: str, p_BCa, context=None) -> np.ndarray:
        """``∂p/∂q`` (3 × n) of the point ``p_BCa`` fixed in ``body_name``, in world, at the
        positions of ``context``."""
        body, _ = self._bodies[self.check_body(body_name)]
        return self.plant.CalcJacobianTranslationalVelocity(
            self._plant_context(context), JacobianWrtVariable.kQDot, body.body_frame(),
            np.asarray(p_BCa, dtype=float).reshape(3, 1), self._world, self._world)


# -- constraints ---------------------------------------------------------------------------

@dc.dataclass(frozen=True)
class ConstraintParams:
    """One constraint task's parameters, checked once, on construction (the fields of the
    other kind are not read).

    ``kind`` (:data:`CONSTRAINT_KINDS`): ``obstacle`` keeps body ``link`` at least
    ``threshold`` m from the obstacle named ``obstacle``, with the error ``form``
    (:data:`OBSTACLE_FORMS`: ``linear`` ``s_o − s`` or ``quadratic`` ``½(s_o² − s²)``,
    eqs. 13–15) and ``margin`` (m, ``>= 0``) added to the signed distance (e.g. the radii of
    a thin link capsule and a small sphere, to measure from the link's axis to the
    sphere's centre); ``joint_limit`` keeps joint ``joint`` (0-based index into ``q``)
    ``threshold`` deg inside ``limit_deg`` on ``side`` (:data:`LIMIT_SIDES`), eqs. 17–19,
    the angles in the convention :class:`JointLimit` is given (default: the model's).
    ``gain`` (> 0) weighs the row; ``release_margin`` (``>= 0``, the threshold's unit: m or
    deg; 0, the paper's rule): an active constraint is released only once its quantity is
    more than this beyond its threshold (module docstring, "Activation"). ``name`` (empty:
    :attr:`label`'s default). The threshold's default, 0.03, is the paper's d_o = 3 cm of
    an obstacle (a reading of its case study; configurable).

    A scenario's ``constraints:`` entries are this record (plus what is not the
    constraint's: the joint convention's name and whether it is enabled).
    """

    kind: str = "obstacle"
    name: str = ""
    link: str = ""
    obstacle: str = ""
    threshold: float = 0.03
    form: str = "linear"
    margin: float = 0.0
    joint: int = -1
    limit_deg: float = 0.0
    side: str = "upper"
    gain: float = 1.0
    release_margin: float = 0.0

    def __post_init__(self):
        one_of("kind", self.kind, CONSTRAINT_KINDS)
        if not isinstance(self.name, str):
            raise ParameterError("name", f"expected a string, got {self.name!r}")
        positive("threshold", self.threshold)
        positive("gain", self.gain)
        try:
            positive("release_margin", self.release_margin, allow_zero=True)
        except ParameterError:
            raise ParameterError("release_margin", "expected a finite margin >= 0 (m for an "
                                 "obstacle, deg for a joint limit; 0: the paper's release "
                                 f"rule), got {self.release_margin!r}") from None
        if self.kind == "obstacle":
            if not isinstance(self.link, str) or not self.link:
                raise ParameterError("link", f"expected the name of a body of the robot, got "
                                             f"{self.link!r}")
            if not isinstance(self.obstacle, str) or not self.obstacle:
                raise ParameterError("obstacle", f"expected an obstacle's name, got "
                                                 f"{self.obstacle!r}")
            one_of("form", self.form, OBSTACLE_FORMS)
            positive("margin", self.margin, allow_zero=True)
        else:
            if isinstance(self.joint, (bool, np.bool_)) or not isinstance(
                    self.joint, (int, np.integer)) or self.joint < 0:
                raise ParameterError("joint", f"expected a joint index >= 0, got "
                                              f"{self.joint!r}")
            try:
                limit = float(self.limit_deg)
            except (TypeError, ValueError):
                limit = np.nan
            if not np.isfinite(limit):
                raise ParameterError("limit_deg", f"expected a finite angle (deg), got "
                                                  f"{self.limit_deg!r}")
            one_of("side", self.side, LIMIT_SIDES)

    @property
    def label(self) -> str:
        """``name``, or ``obstacle:<link>:<obstacle>`` / ``joint_limit:<joint>:<side>``."""
        if self.name:
            return self.name
        if self.kind == "obstacle":
            return f"obstacle:{self.link}:{self.obstacle}"
        return f"joint_limit:{self.joint}:{self.side}"


def _record(params, fields, kind: str) -> ConstraintParams:
    """The record of a constraint of ``kind``: ``params``, or one made of ``fields``."""
    if params is None:
        if fields.get("kind", kind) != kind:
            raise ParameterError("kind", f"expected {kind!r} for this constraint, got "
                                         f"{fields['kind']!r}")
        return ConstraintParams(**{"kind": kind, **fields})
    params = record_or_fields(ConstraintParams, params, fields)
    if params.kind != kind:
        raise ParameterError("kind", f"expected {kind!r} for this constraint, got "
                                     f"{params.kind!r}")
    return params


class ObstacleAvoidance:
    """Keep body ``link`` at least ``threshold`` (m) from ``obstacle`` (module docstring).

    ``ObstacleAvoidance(proximity, params)`` with a :class:`ConstraintParams` of kind
    ``obstacle``, or ``ObstacleAvoidance(proximity, link=..., obstacle=..., threshold=...,
    form=..., gain=..., margin=..., name=..., release_margin=...)`` (its fields, never
    both); the body and the obstacle must be the proximity model's. The quantity is
    ``signed distance + margin``; ``release_margin`` (m): an active constraint is released
    only once the distance exceeds ``threshold + release_margin``. Attributes: ``body``,
    ``obstacle``, ``threshold``, ``form``, ``gain``, ``margin``, ``release_margin``,
    ``name`` (:attr:`ConstraintParams.label`), ``params``.
    """

    def __init__(self, proximity: ProximityModel, params: ConstraintParams | None = None,
                 **fields):
        params = _record(params, fields, "obstacle")
        self.params = params
        self.proximity = proximity
        self.body = proximity.check_body(params.link, "link")
        self.obstacle = proximity.check_obstacle(params.obstacle, "obstacle")
        self.threshold = float(params.threshold)
        self.form = params.form
        self.gain = float(params.gain)
        self.margin = float(params.margin)
        self.release_margin = float(params.release_margin)
        self.name = params.label

    def _distance_and_gradient(self, q, context):
        """``(s, ∂s/∂q)`` at ``q`` in the proximity model's ``context``."""
        self.proximity.set_positions(q, context)
        distance, grad = self.proximity.distance_and_gradient(self.body, self.obstacle,
                                                              context)
        return distance + self.margin, grad

    @property
    def release_error_margin(self) -> float:
        """The release margin in the unit of the error: the error is ``< −`` this exactly
        when the distance is above ``threshold + release_margin`` (linear: the margin
        itself, m; quadratic: ``½((s_o + r)² − s_o²)``, m²)."""
        if self.form == "linear":
            return self.release_margin
        return 0.5 * ((self.threshold + self.release_margin) ** 2 - self.threshold ** 2)

    def closest(self, q, context=None) -> Closest:
        """The nearest points at ``q`` (for plots and logs)."""
        self.proximity.set_positions(q, context)
        return self.proximity.closest(self.body, self.obstacle, context)

    def evaluate(self, q, context=None) -> ConstraintRow:
        """The row at ``q``; ``context``: the proximity model's Context to work in
        (:class:`ProximityModel`; default its own)."""
        s, grad = self._distance_and_gradient(q, context)
        if self.form == "linear":
            return ConstraintRow(error=self.threshold - s, row=grad, quantity=s)
        return ConstraintRow(error=0.5 * (self.threshold ** 2 - s * s), row=s * grad,
                             quantity=s)

    def gradient(self, q, context=None) -> np.ndarray:
        """``∂s/∂q = n̂ᵀ J_po`` (``d̂ᵀ J_po`` for a positive distance), ``(n,)``."""
        return self._distance_and_gradient(q, context)[1]

    def __repr__(self):
        return (f"ObstacleAvoidance({self.name!r}, threshold={self.threshold}, "
                f"form={self.form!r}, gain={self.gain}, margin={self.margin})")


class JointLimit:
    """Keep joint ``joint`` (an index into ``q``) at least ``threshold`` inside its limit on
    ``side`` (module docstring).

    ``JointLimit(params, num_positions=None, convention=None)`` with a
    :class:`ConstraintParams` of kind ``joint_limit``, or ``JointLimit(joint=...,
    limit_deg=..., side=..., threshold=..., gain=..., name=..., release_margin=...)`` (its
    fields, never both). The record's angles are in degrees (``limit_deg``, ``threshold``,
    ``release_margin``) in the joint convention ``convention``: an object with
    ``to_model(q)`` (radians of that convention → the model's, joint by joint
    ``offset + sign · q``) and ``sign`` (±1 per joint); none: the model's angles. A joint
    whose ``sign`` is −1 has its side swapped (an upper limit there is a lower one in the
    model). ``evaluate``/``gradient`` rows have ``len(q)`` entries (checked against
    ``num_positions`` when given, which also bounds ``joint``). ``release_margin``: an
    active constraint is released only once the joint is more than ``threshold +
    release_margin`` inside its limit; the error is linear in the margin, so
    ``release_error_margin`` is the same number (rad).

    Attributes, in the model's radians: ``joint_index``, ``limit``, ``side`` (the model's),
    ``threshold``, ``release_margin``; ``gain``, ``name`` (:attr:`ConstraintParams.label`),
    ``num_positions``, ``params``.
    """

    def __init__(self, params: ConstraintParams | None = None, num_positions: int | None = None,
                 convention=None, **fields):
        params = _record(params, fields, "joint_limit")
        self.params = params
        j = params.joint
        if num_positions is not None and j >= num_positions:
            raise ParameterError("joint", f"expected a joint index < {num_positions}, got {j}")
        self.joint_index = int(j)
        self.num_positions = num_positions
        limit, side = np.deg2rad(params.limit_deg), params.side
        if convention is not None:
            n = len(convention.sign)
            if j >= n:
                raise ParameterError("joint", f"expected a joint index < {n} (the "
                                              f"convention's joints), got {j}")
            limit = float(convention.to_model(np.where(np.arange(n) == j, limit, 0.0))[j])
            if convention.sign[j] < 0:
                side = "lower" if side == "upper" else "upper"
        self.limit = float(limit)
        self.side = side
        self.threshold = float(np.deg2rad(params.threshold))
        self.gain = float(params.gain)
        self.release_margin = float(np.deg2rad(params.release_margin))
        self.name = params.label
        self._sign = 1.0 if self.side == "lower" else -1.0

    def _q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if self.num_positions is not None and q.size != self.num_positions:
            raise ParameterError("q", f"expected {self.num_positions} values, got {q.size}")
        if q.size <= self.joint_index:
            raise ParameterError("q", f"expected more than {self.joint_index} values, "
                                      f"got {q.size}")
        return q

    @property
    def release_error_margin(self) -> float:
        """The release margin in the unit of the error (rad): ``release_margin``."""
        return self.release_margin

    def margin(self, q) -> float:
        """``d = q_i − limit`` (lower) or ``limit − q_i`` (upper)."""
        return self._sign * (float(self._q(q)[self.joint_index]) - self.limit)

    def evaluate(self, q, context=None) -> ConstraintRow:
        d = self.margin(q)
        return ConstraintRow(error=self.threshold - d, row=self.gradient(q), quantity=d)

    def gradient(self, q, context=None) -> np.ndarray:
        """``∂d/∂q = +e_i`` (lower) or ``−e_i`` (upper)."""
        row = np.zeros(self._q(q).size)
        row[self.joint_index] = self._sign
        return row

    def __repr__(self):
        return (f"JointLimit({self.name!r}, limit={self.limit}, side={self.side!r}, "
                f"threshold={self.threshold}, gain={self.gain})")


# -- activation ----------------------------------------------------------------------------

class Activation(NamedTuple):
    """One application of the activation rule (:meth:`ConstraintManager.step`): the new
    ``active`` flags (one per constraint, in the order given), the constraints that wanted
    activation but found no free slot (``saturated``) and those whose quantities were
    ``≤ 0`` (``violated``), by name."""

    active: tuple
    saturated: tuple = ()
    violated: tuple = ()


class ConstraintManager:
    """Which constraints are active (module docstring, "Activation"): the rule, not the
    flags. The flags are the caller's state (a block keeps them in its Context), so one
    manager serves any number of Contexts.

    ``ConstraintManager(constraints, max_active, priority=None, release_margins=None)``:
    ``constraints`` are objects with a unique ``name``; ``max_active`` (the redundancy
    ``n − m``) an integer ``>= 0``; ``priority`` a list of constraint names, highest first —
    names not listed follow in the order given; default: the order given;
    ``release_margins`` one finite value ``>= 0`` per constraint in the unit of its error
    (an active constraint is released when its error is ``< −margin``; default: all 0, the
    paper's rule). ``step(active, errors, quantities=None)`` applies the rule to the
    current flags and returns an :class:`Activation`; ``status(activation)`` words it.
    """

    SATURATED = "more active constraints than redundancy allows"
    VIOLATED = "constraint already violated"

    def __init__(self, constraints: Sequence, max_active: int, priority=None,
                 release_margins=None):
        self.constraints = tuple(constraints)
        self.names = tuple(getattr(c, "name", None) for c in self.constraints)
        if any(not isinstance(n, str) for n in self.names):
            raise ParameterError("constraints", "every constraint needs a string 'name'")
        if len(set(self.names)) != len(self.names):
            raise ParameterError("constraints", f"duplicate names in {list(self.names)}")
        if isinstance(max_active, bool) or not isinstance(max_active, (int, np.integer)) \
                or max_active < 0:
            raise ParameterError("max_active", f"expected an integer >= 0 (n - m), "
                                               f"got {max_active!r}")
        self.max_active = int(max_active)
        given = [] if priority is None else list(priority)
        unknown = [p for p in given if p not in self.names]
        if unknown:
            raise ParameterError("priority", f"unknown constraint names {unknown}; "
                                             f"known: {list(self.names)}")
        if len(set(given)) != len(given):
            raise ParameterError("priority", f"duplicate names in {given}")
        order = given + [n for n in self.names if n not in given]
        self.priority = tuple(order)
        self._order = tuple(self.names.index(n) for n in order)
        if release_margins is None:
            release_margins = np.zeros(len(self.constraints))
        margins = as_finite_vector("release_margins", release_margins, len(self.constraints))
        if np.any(margins < 0.0):
            raise ParameterError("release_margins", f"expected margins >= 0 (the unit of "
                                 f"each constraint's error), got {margins.tolist()}")
        self.release_margins = tuple(float(r) for r in margins)

    @property
    def inactive(self) -> tuple:
        """Every constraint inactive: the flags to start from."""
        return (False,) * len(self.constraints)

    def names_of(self, active) -> tuple:
        """The names of the constraints flagged in ``active``."""
        return tuple(n for n, a in zip(self.names, active) if a)

    def step(self, active, errors, quantities=None) -> Activation:
        """From the flags ``active`` (one truth value per constraint): release active
        constraints with ``error < −release_margin`` (``< 0`` with no margin), then
        activate inactive ones with ``error > 0`` in priority order while fewer than
        ``max_active`` are active. ``quantities`` (when given) mark the constraints whose
        quantity is ``≤ 0`` as ``violated``."""
        flags = [bool(f) for f in np.asarray(active).reshape(-1)]
        if len(flags) != len(self.constraints):
            raise ParameterError("active", f"expected {len(self.constraints)} flags, "
                                           f"got {len(flags)}")
        e = as_finite_vector("errors", errors, len(self.constraints))
        violated = ()
        if quantities is not None:
            s = as_finite_vector("quantities", quantities, len(self.constraints))
            violated = tuple(n for n, v in zip(self.names, s) if v <= 0.0)
        for i, ei in enumerate(e):
            if flags[i] and ei < -self.release_margins[i]:
                flags[i] = False
        count = sum(flags)
        saturated = []
        for i in self._order:
            if not flags[i] and e[i] > 0.0:
                if count < self.max_active:
                    flags[i] = True
                    count += 1
                else:
                    saturated.append(self.names[i])
        return Activation(tuple(flags), tuple(saturated), violated)

    def status(self, activation: Activation) -> str:
        """``"ok"`` or a message naming the violated / saturated constraints of
        ``activation``."""
        parts = []
        if activation.violated:
            parts.append(f"{self.VIOLATED}: {', '.join(activation.violated)}")
        if activation.saturated:
            parts.append(f"{self.SATURATED} (max_active={self.max_active}): "
                         f"{', '.join(activation.saturated)}")
        return "; ".join(parts) if parts else "ok"


def extended_system(task_J, task_e, active_rows: Sequence[ConstraintRow], gains):
    """Stack the task and the active constraint rows: ``(J_e, e_e, W)``.

    ``J_e = [task_J; j_1; …]`` (``(m + k) × n``), ``e_e = [task_e; e_1; …]``,
    ``W = diag(1, …, 1, k_1, …)``: the task rows weigh 1, each constraint row its gain,
    so the CLIK law reads ``q̇ = α J_eᵀ W e_e``.
    """
    J = np.asarray(task_J, dtype=float)
    if J.ndim != 2:
        raise ParameterError("task_J", f"expected a 2-D matrix, got shape {J.shape}")
    m, n = J.shape
    e = as_finite_vector("task_e", task_e, m)
    rows = list(active_rows)
    k = as_finite_vector("gains", gains, len(rows))
    if np.any(k <= 0.0):
        raise ParameterError("gains", f"expected gains > 0, got {k.tolist()}")
    J_e = np.empty((m + len(rows), n))
    e_e = np.empty(m + len(rows))
    J_e[:m], e_e[:m] = J, e
    for i, r in enumerate(rows):
        row = np.asarray(r.row, dtype=float).reshape(-1)
        if row.size != n:
            raise ParameterError(f"active_rows[{i}]", f"expected a row of {n}, got {row.size}")
        J_e[m + i], e_e[m + i] = row, r.error
    W = np.diag(np.concatenate([np.ones(m), k]))
    return J_e, e_e, W
