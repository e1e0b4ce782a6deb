"""Performance measures of Trussarm's equivalent discrete model (Lee 2000, chapter 5).

Source: Lee, "Kinematic control experiments with Trussarm, a variable-geometry-truss
manipulator", PhD thesis, University of Toronto, 2000: section 5.1 (workspace: extension
and sweeping methods, boundary approximation, controllable workspace, reach hierarchy after
Korein 1985), 5.2 (dexterity, after Yoshikawa, Salisbury & Craig, Klein & Blaho,
Liégeois), 5.4 (actuator and tip speed, the 12-inch pick-and-place manoeuvre); restated in
the project's Trussarm notes, section "Performance measures".  Units: metres, radians,
seconds.  Joint vectors ``q = [θ₁, φ₁, l₁, θ₂, …]`` and the active rotation convention are
those of :mod:`systems.trussarm.chain`; actuator numbering that of
:mod:`systems.trussarm.geometry` (actuator 1 above the base vertex on +x, 2 and 3 clockwise).

Reachable workspace (section 5.1.2)
-----------------------------------
*Extension method* (:func:`extension_workspace`): every actuator steps through ``levels``
settings (default 3: ``−stroke, 0, +stroke``), so one module takes ``levels³`` actuator
triples (27); the module forward kinematics (:func:`geometry.module_from_actuators`) runs
once for those, giving each setting's module rotation ``Q`` and position
``r = (l/2)(I + Q)k``.  The ``27ⁿ`` tip positions (3¹² = 531,441 for four modules) are
then composed from the tip inward by broadcasting, ``P ← r_n + Q_n t`` and
``P ← r_i + Q_i P`` over a grid that grows by a factor 27 per module (one ``einsum`` per
module; no Python loop over configurations).  Point ``j`` belongs to the module settings
``np.unravel_index(j, (27,)*n)``, module 1 first (:meth:`Workspace.settings`).
:func:`workspace_loop` computes the same points one configuration at a time (actuator
lengths → module forward kinematics of the ``n`` modules → :func:`chain.forward_kinematics`):
the slow reference for the benchmark and the tests.

*xz-section*: the thesis's "symmetric" joint states ``k_{3i+1} = k_{3i+2}``: a module
bends in its xz-plane when the two actuators that mirror each other about that plane are
equal — actuators 2 and 3 here (vertices at azimuths −120° and −240°, mirror images in
``y → −y``; the thesis numbers the actuators differently).  The 9 triples
``(k₁, k₂, k₃) = (a, b, b)``, ``a, b ∈ {−s, 0, s}``, give ``θ = 0`` (checked) and
``9ⁿ = 6,561`` points in ``y = 0`` for a tool with ``t_y = 0`` (``plane="xz"``).

*Sweeping method* and *boundary* (:func:`sweep_workspace`, :class:`Boundary`): the
extension method on module ``n`` alone, then module ``n−1``, …, 1 are each swept through a
finer grid of their own (in-plane) settings, carrying only the boundary points of the
workspace built so far: ``W(m+1) = {r(c) + Q(c) p : p ∈ ∂W(m), c a setting}``.  That is
enough because the union of rigidly moved copies of a set has its boundary within the
moved copies' boundaries (Korein's sweep).  The boundary approximation (thesis Fig. 5.3):
choose a centre ``c`` (default the chain's base origin), compute each point's radius ``ρ``
and angle ``α`` about ``c`` in the xz-plane, and keep the largest and smallest radius per
angular bin.  :meth:`Boundary.contains` is True when a point's radius lies between its
bin's smallest and largest radius, interpolated linearly toward the adjacent bin's (see
the method; the interpolation only widens the band, so every point the boundary was built
from is inside).  Boundaries are of the xz-section only (points off ``y = 0`` are outside),
the 3-D extension the thesis mentions is not made.

Controllable workspace and reach hierarchy (sections 5.1.4–5.1.5)
------------------------------------------------------------------
:func:`controllable_workspace`: the fraction of a set of reachable section points where
:func:`redundancy.solve_within_limits` (configuration optimisation with the exterior
actuator-limit penalty, from the home configuration or the previous solution) returns
status ``"ok"``, i.e. the kinematic constraints hold to 1e-8 m and every actuator is
within the limit (+1e-9 m).  The goals (:func:`section_goals`) are the 9ⁿ extension
section points or a regular grid over the swept section's interior, subsampled evenly in
space (:func:`spread_subsample`, farthest-point) or uniformly at random; the actuator
limit is the stroke or a smaller one (:func:`limited_geometry`); the fraction comes
with its binomial standard error ``√(f(1 − f)/N)`` (and a Wilson interval, which does
not collapse at 0 or 100 %).  :func:`section_reach` runs both methods on one subsample,
every choice a keyword, and gives the paired difference with its standard error.

*Which reading.*  The text fixes the method, not the sample: it marks O's and X's over
"the reachable workspace on the xz-plane", the 6,561 extension points of its Fig. 5.2,
and puts the IK's failures at "points near the edge".  Here the limited IK fails almost
only on goals at the edge of the extension set (actuators at their limits, where the
exterior penalty must approach a feasible set of one point): a uniform random subsample
of the 9⁴ points (their share per point) is ≈ 98 % controllable, an even spread in space
(their share by area, the reading of a fraction "of the workspace") 73–89 % for 30–240
goals (fewer goals, lower: farthest-point sampling starts at the edge); a grid over the
swept interior 91–99 %, but that grid takes in points the swept boundary wrongly
encloses (the accurate hierarchy reaches only 79–100 % of it), so it is not the
reachable set.  A limit below the stroke (the ±4–6 cm margin of Table 5.1, chosen for
the experiments on the arm, not for the model of section 5.1) loses the goals only the
full stroke reaches and lowers both fractions alike (random goals: 0.06 m ≈ 90 %,
0.05 m ≈ 77 %, 0.04 m ≈ 51 %), so it cannot give the thesis's 23-point gap; cutting the
penalty's stage budget lowers the IK's share alone (15 stages: 63 %, 10: 35 %, of 60
spread goals; 25 or more change nothing) but the thesis gives no budget; starting each
solve from the previous solution (``start="previous"``) gives 93 % of a 0.1 m grid in
raster order (98 % from home) and 48–57 % of spread goals, whose order jumps across the
section, so that reading depends on an order the thesis does not give.  No reading
tried gives 69 % without such an arbitrary choice.  The hierarchy the text describes is
a single pass on its approximate sweep model ("the workspace model is only an
approximation"): 3 extension settings of the last module, no added points,
``branching=1``; it reaches 89–95 % of the spread goals (the thesis's 92 %), where the
accurate model (31 settings, the extension points added, 4 branches) reaches all of
them.  The shipped scenario takes 120 spread extension goals at the full stroke, the
solver's defaults from home, and that single pass, and measures the accurate-model
hierarchy beside it (diagrams.experiments.trussarm, ``performance.workspace``).

:func:`reach_hierarchy` (Korein's reach hierarchy as the thesis modifies it): with ``W_i``
the workspace of the chain of modules ``i..n`` (its :class:`Boundary`, in the frame of
module ``i``'s base), (1) halt if the goal is not in ``W₁``; (2) for ``i = 1, …, n−1``
search module ``i``'s own in-plane settings (a ``search_levels × search_levels`` grid of
``(k₁, k₂ = k₃)`` within the stroke) for those that bring the goal, expressed in module
``i``'s top frame, ``gᵢ₊₁ = Qᵢᵀ(gᵢ − rᵢ)``, into ``W_{i+1}``; take the one with the goal
deepest inside (largest radial margin over its bin and the two adjacent ones) and carry on;
if it later fails, back-track to the next best (at most ``branching`` settings per module;
``branching=1`` is the thesis's single pass); (3) solve the last module exactly: its
three variables from the goal in closed form when ``t = 0`` (``n̂₁ = g/‖g‖``,
``n̂₂ = 2n̂₁z n̂₁ − k``, ``l = ‖g‖/n̂₁z``), otherwise by Newton's method from that start.
Success: every actuator within its stroke (+1e-9 m, the tolerance of
:func:`redundancy.solve_within_limits`) and the chain's tip within ``tolerance`` of the
goal (default 1e-8 m, the solver's constraint tolerance, so the two fractions use the
same standard; a looser 1 mm would change nothing, the last module being solved exactly
the errors are ~1e-15 m).  The sub-chain boundaries are the sweep's, with the section
points of the extension method of that many modules added (so every generated section
point lies in ``W₁``).  :func:`reach_hierarchy_workspace` gives the fraction over the same
subsample.  Note that the default 21-level search grid contains the three extension
settings ``−s, 0, s``, so the configuration that generated a section goal is among the
candidates; a grid without 0 (e.g. 20 levels), or the thesis's coarse boundaries
(``last_levels=3``, no added extension points) and ``branching=1``, reach fewer goals.

Dexterity (section 5.2)
-----------------------
:func:`dexterity` of ``J`` (the 3×3n position Jacobian, or a task's constraint Jacobian):
manipulability ``η = √det(JJᵀ)`` (Yoshikawa, computed from the determinant), condition
number ``σ_max/σ_min`` (optimum 1), ``σ_min``, and the joint-range availability
``Σ_j ((k_j − k_jᶜ)/(k_max − k_min))²`` over the 3n actuators (Liégeois; ``k_jᶜ = 0`` the
mid-range, ``k_max − k_min = 2·stroke``); vectorised over configurations.  The thesis's two
"simple joint trajectories" (its figures are lost): :func:`curve_trajectory` bends every
module equally in the xz-plane, actuators ``(κ, −κ, −κ)``, ``κ`` from ``−s`` to ``s`` (the
tip traces a curve in the xz-plane); :func:`line_trajectory` extends every actuator
equally from ``−s`` to ``s`` (the tip moves down the z axis).  Any other curve, e.g. the
velocity-tracking circle, goes through :func:`optimal_configurations` then
:func:`dexterity`.  :func:`postures` returns four postures with the tip at ``(0, 0, 1.85)`` m
(tool ``t = 0``), after the thesis's descriptions (see the function).

Speed (section 5.4)
-------------------
Per-module actuator speed limits from the encoder resolution and the amplifier limit
(:data:`ENCODER_COUNTS_PER_METRE`, :data:`AMPLIFIER_LIMIT_COUNTS_PER_SECOND`):
1.35 / 2.63 / 2.12 / 1.41 cm/s.  :func:`tip_speed`: under resolved-motion-rate control a
unit tip velocity ``u`` needs ``k̇ = (∂k/∂q) W_e⁻¹ [u; 0]``; the largest tip speed is
``s = min_j k̇_j,max / |k̇_j|`` (the slowest actuator relative to its load binds).
:func:`path_time` integrates ``∫ ds / s(x)`` along a straight path on the optimal
manifold (configurations from :func:`redundancy.solve_configuration`, warm-started):
accelerations, the servo's trapezoidal profile and structural limits are ignored.
:func:`pick_and_place_path` places the thesis's 12-inch leg (0.3048 m) centred on the home
tip along a base axis (the manoeuvre goes 6 inches either side of the home position).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from systems.trussarm import chain, redundancy
from systems.trussarm import geometry as geo
from systems.trussarm.chain import Task
from systems.common.validation import (
    ParameterError,
    as_finite_points,
    as_finite_vector,
    positive,
    whole_number,
)

__all__ = [
    "ENCODER_COUNTS_PER_METRE",
    "AMPLIFIER_LIMIT_COUNTS_PER_SECOND",
    "PLANES",
    "LIMIT_TOLERANCE",
    "PICK_AND_PLACE_LENGTH",
    "POSTURE_TIP",
    "ModuleSettings",
    "module_settings",
    "Workspace",
    "extension_workspace",
    "workspace_loop",
    "Boundary",
    "boundary_from_points",
    "SweptWorkspace",
    "sweep_workspace",
    "spread_subsample",
    "GOAL_SETS",
    "SAMPLINGS",
    "STARTS",
    "limited_geometry",
    "SectionGoals",
    "section_goals",
    "ReachFraction",
    "controllable_workspace",
    "HierarchyResult",
    "reach_hierarchy",
    "reach_hierarchy_workspace",
    "paired_difference",
    "SectionReach",
    "section_reach",
    "Dexterity",
    "dexterity",
    "curve_trajectory",
    "line_trajectory",
    "optimal_configurations",
    "Posture",
    "postures",
    "actuator_speed_limits",
    "TipSpeed",
    "tip_speed",
    "PathTiming",
    "path_time",
    "pick_and_place_path",
]

#: Encoder counts per metre of actuator travel, modules 1–4 (thesis section 5.4.1 and its
#: servo set-up; the specification's "Trussarm module geometry").
ENCODER_COUNTS_PER_METRE = (2_771_638.0, 1_422_878.0, 1_767_652.0, 2_660_782.0)
#: Amplifier speed limit, counts/s, every axis (thesis section 5.4.1: the amplifiers limit
#: the motors to 2,925 rpm, "37,440 counts/sec"; the scanned derivation is garbled, 37,440
#: is 48.75 rev/s × 768 counts/rev; the figure 37,440 is the one the thesis uses).
AMPLIFIER_LIMIT_COUNTS_PER_SECOND = 37_440.0

PLANES = (None, "xz")
"""``plane`` choices: ``None`` (all actuators independent) or ``"xz"`` (k₂ = k₃)."""

LIMIT_TOLERANCE = 1e-9
"""m: an actuator is within its stroke if ``|k| <= stroke + LIMIT_TOLERANCE`` (the same
tolerance as :func:`redundancy.solve_within_limits`)."""

CONSTRAINT_TOLERANCE = 1e-8
"""m: tip error below which a goal counts as reached (the solver's constraint tolerance)."""

PICK_AND_PLACE_LENGTH = 12 * 0.0254
"""The 12-inch leg of the pick-and-place manoeuvre, m (thesis section 5.4.2)."""

POSTURE_TIP = (0.0, 0.0, 1.85)
"""Tip position shared by the thesis's four dexterity postures, m (section 5.2.2)."""

_K = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------- checks

def _plane(plane):
    if plane not in PLANES:
        raise ParameterError("plane", f"expected None or 'xz', got {plane!r}")
    return plane


def _tool(tool):
    return as_finite_vector("tool", tool, 3)


def _task(task):
    if not isinstance(task, Task):
        raise ParameterError("task", f"expected a systems.trussarm.chain.Task, got "
                                     f"{type(task).__name__}")
    return task


# ----------------------------------------------------------------------------- module settings

@dataclass(frozen=True)
class ModuleSettings:
    """The discrete settings of one module: actuator extensions ``(m, 3)`` (m), joint
    variables ``q (m, 3)``, rotations ``Q (m, 3, 3)`` and positions
    ``r = (l/2)(I + Q)k (m, 3)`` from one vectorised module forward kinematics."""

    extensions: np.ndarray
    q: np.ndarray
    rotation: np.ndarray
    position: np.ndarray

    @property
    def count(self) -> int:
        return self.q.shape[0]


def _levels(name, levels):
    return whole_number(name, levels, 2)


@lru_cache(maxsize=32)
def _module_settings(levels: int, plane, geometry: geo.ModuleGeometry) -> ModuleSettings:
    s = geometry.stroke
    v = s * np.linspace(-1.0, 1.0, levels)
    if levels % 2:
        v[levels // 2] = 0.0
    if plane == "xz":
        a, b = np.meshgrid(v, v, indexing="ij")
        ext = np.stack([a.ravel(), b.ravel(), b.ravel()], axis=-1)
    else:
        a, b, c = np.meshgrid(v, v, v, indexing="ij")
        ext = np.stack([a.ravel(), b.ravel(), c.ravel()], axis=-1)
    q, ok = geo.module_from_actuators(ext + geometry.actuator_base, geometry)
    if not np.all(ok):
        raise ParameterError("geometry", "the module does not assemble at every actuator "
                                         "setting within the stroke")
    if plane == "xz":
        q[:, 0] = 0.0  # θ = 0 by symmetry (|θ| ~ 1e-16 from the numerical FK)
    Q = chain.module_rotation(q[:, 0], q[:, 1])
    r = 0.5 * q[:, 2:3] * (_K + Q[:, :, 2])
    for a_ in (ext, q, Q, r):
        a_.setflags(write=False)
    return ModuleSettings(ext, q, Q, r)


def module_settings(levels: int = 3, plane=None,
                    geometry: geo.ModuleGeometry = geo.TRUSSARM_II) -> ModuleSettings:
    """One module's settings: every actuator at ``levels`` evenly spaced extensions from
    ``−stroke`` to ``+stroke`` (``levels³`` triples; with ``plane="xz"`` the ``levels²``
    triples ``(a, b, b)``), ordered as ``itertools.product`` (first actuator slowest).
    The arrays are read-only (cached)."""
    return _module_settings(_levels("levels", levels), _plane(plane), geo.check_geometry(geometry))


# ----------------------------------------------------------------------------- extension method

def _compose(settings: ModuleSettings, modules: int, tool: np.ndarray) -> np.ndarray:
    """Tip positions of every combination of module settings, module 1 most significant:
    ``P = r + Q t``, then ``P ← r + Q P`` over the growing grid (C order)."""
    Q, r = settings.rotation, settings.position
    P = r + Q @ tool                                               # (m, 3): module n
    for _ in range(modules - 1):
        P = (r[:, None, :] + np.einsum("aij,bj->abi", Q, P)).reshape(-1, 3)
    return P


@dataclass(frozen=True)
class Workspace:
    """Tip positions of the extension method, with the settings that produced them.

    ``points (Nⁿ, 3)``; point ``j`` has module settings :meth:`settings` (j) (indices into
    ``module.q``/``module.extensions``, module 1 first).
    """

    points: np.ndarray
    modules: int
    tool: np.ndarray
    plane: object
    module: ModuleSettings

    def settings(self, index) -> np.ndarray:
        """Module-setting indices ``(..., n)`` of points ``index``."""
        idx = np.asarray(index)
        if idx.dtype.kind not in "iu" or np.any(idx < 0) or np.any(idx >= len(self.points)):
            raise ParameterError("index", f"expected point indices in 0..{len(self.points) - 1}")
        return np.stack(np.unravel_index(idx, (self.module.count,) * self.modules), axis=-1)

    def configurations(self, index) -> np.ndarray:
        """Joint vectors ``(..., 3n)`` of points ``index``."""
        s = self.settings(index)
        return self.module.q[s].reshape(s.shape[:-1] + (3 * self.modules,))

    def extensions(self, index) -> np.ndarray:
        """Actuator extensions ``(..., 3n)`` (m) of points ``index``."""
        s = self.settings(index)
        return self.module.extensions[s].reshape(s.shape[:-1] + (3 * self.modules,))


def extension_workspace(modules: int = chain.N_MODULES, tool=(0.0, 0.0, 0.0),
                        geometry: geo.ModuleGeometry = geo.TRUSSARM_II, levels: int = 3,
                        plane=None) -> Workspace:
    """The extension method, vectorised (module docstring): ``levels³ⁿ`` tip positions
    (``levels²ⁿ`` with ``plane="xz"``).  Default: 3 settings, 4 modules, 531,441 points."""
    modules = whole_number("modules", modules)
    t = _tool(tool)
    settings = module_settings(levels, plane, geometry)
    if settings.count ** modules > 50_000_000:
        raise ParameterError("levels", f"{settings.count}^{modules} configurations is too many "
                                       "(limit 5e7)")
    P = _compose(settings, modules, t)
    P.setflags(write=False)
    return Workspace(P, modules, t, plane, settings)


def workspace_loop(modules: int = chain.N_MODULES, tool=(0.0, 0.0, 0.0),
                   geometry: geo.ModuleGeometry = geo.TRUSSARM_II, levels: int = 3,
                   plane=None, indices=None) -> np.ndarray:
    """The extension method one configuration at a time (the slow reference).

    For each configuration index (all ``Nⁿ`` by default, else ``indices`` in the order of
    :func:`extension_workspace`): its actuator lengths, the module forward kinematics of its
    ``n`` modules (one :func:`geometry.module_from_actuators` call) and
    :func:`chain.forward_kinematics`.  Returns the tip positions ``(len, 3)``.
    """
    modules = whole_number("modules", modules)
    g = geo.check_geometry(geometry)
    t = _tool(tool)
    levels = _levels("levels", levels)
    _plane(plane)
    s = g.stroke
    v = s * np.linspace(-1.0, 1.0, levels)
    if levels % 2:
        v[levels // 2] = 0.0
    per_module = levels ** (2 if plane == "xz" else 3)
    total = per_module ** modules
    if indices is None:
        indices = range(total)
    else:
        indices = np.asarray(indices)
        if indices.dtype.kind not in "iu" or np.any(indices < 0) or np.any(indices >= total):
            raise ParameterError("indices", f"expected configuration indices in 0..{total - 1}")
        indices = indices.reshape(-1).tolist()
    out = []
    for j in indices:
        lengths = np.empty((modules, 3))
        for i, c in enumerate(np.unravel_index(j, (per_module,) * modules)):
            if plane == "xz":
                a, b = divmod(int(c), levels)
                lengths[i] = (v[a], v[b], v[b])
            else:
                a, rest = divmod(int(c), levels * levels)
                b, cc = divmod(rest, levels)
                lengths[i] = (v[a], v[b], v[cc])
        q, ok = geo.module_from_actuators(lengths + g.actuator_base, g)
        if not np.all(ok):
            out.append(np.full(3, np.nan))
            continue
        if plane == "xz":
            q[:, 0] = 0.0
        x, _ = chain.forward_kinematics(q.reshape(-1), t)
        out.append(x)
    return np.array(out).reshape(-1, 3)


# ----------------------------------------------------------------------------- boundary

@dataclass(frozen=True)
class Boundary:
    """Polar boundary approximation of a workspace's xz-section (thesis Fig. 5.3).

    ``centre`` (3,), the pole; angles ``α = atan2(x − c_x, z − c_z) − reference`` (rad,
    from the ``reference`` direction, within ``(−π, π]``); ``edges (bins + 1,)`` the bin
    edges spanning the points' angles; ``r_min``, ``r_max (bins,)`` the smallest and
    largest radius per bin (NaN where a bin holds no point); ``inner``, ``outer
    (bins, 3)`` the points that attain them (NaN where empty).
    """

    centre: np.ndarray
    reference: float
    edges: np.ndarray
    r_min: np.ndarray
    r_max: np.ndarray
    inner: np.ndarray
    outer: np.ndarray
    y_tolerance: float = 1e-9

    @property
    def bins(self) -> int:
        return self.r_min.size

    def polar(self, points):
        """``(angle, radius, y offset)`` of ``points (..., 3)`` about the centre."""
        p = as_finite_points("points", points)
        d = p - self.centre
        alpha = np.arctan2(d[..., 0], d[..., 2]) - self.reference
        alpha = (alpha + np.pi) % (2.0 * np.pi) - np.pi
        return alpha, np.hypot(d[..., 0], d[..., 2]), d[..., 1]

    def band(self, points):
        """``(lower, upper)`` radius bounds at the points' angles (NaN outside the bins).

        Bin ``b`` (centre ``α_b``) with neighbour ``b'`` on the side of ``α``, fraction
        ``f = |α − α_b|/w ∈ [0, ½]``: ``lower = min(r_min,b, (1−f) r_min,b + f r_min,b')``,
        ``upper = max(r_max,b, (1−f) r_max,b + f r_max,b')``; without a (non-empty)
        neighbour the bin's own values.  The band never excludes a point the bin was built
        from; it is continuous across an edge where the bin beyond reaches further (its
        radius is the interpolation's), and steps to the bin's own extreme where it does
        not (``tests/test_trussarm_measures.py`` checks both on bins of unequal radii).
        """
        return self._band(self.polar(points)[0])[:2]

    def _band(self, alpha):
        w = (self.edges[-1] - self.edges[0]) / self.bins
        u = (alpha - self.edges[0]) / w
        b = np.floor(u).astype(int)
        eps = 1e-12 * max(1.0, abs(self.edges[0]), abs(self.edges[-1]))  # rad, roundoff
        valid = (alpha >= self.edges[0] - eps) & (alpha <= self.edges[-1] + eps)
        b = np.clip(b, 0, self.bins - 1)
        frac = u - (b + 0.5)                    # in [-½, ½]
        nb = np.where(frac >= 0.0, b + 1, b - 1)
        has_nb = (nb >= 0) & (nb < self.bins)
        nb = np.clip(nb, 0, self.bins - 1)
        lo_b, hi_b = self.r_min[b], self.r_max[b]
        lo_n, hi_n = self.r_min[nb], self.r_max[nb]
        has_nb &= np.isfinite(lo_n)
        f = np.abs(frac)
        lo = np.where(has_nb, np.minimum(lo_b, (1.0 - f) * lo_b + f * lo_n), lo_b)
        hi = np.where(has_nb, np.maximum(hi_b, (1.0 - f) * hi_b + f * hi_n), hi_b)
        valid &= np.isfinite(lo_b)
        return np.where(valid, lo, np.nan), np.where(valid, hi, np.nan), b, valid

    def contains(self, points, tolerance: float = 1e-9) -> np.ndarray:
        """True where a point (``(..., 3)``) lies in the section (``|y − c_y| <=
        y_tolerance``), within the bins' angular span, in a non-empty bin, with
        ``lower − tolerance <= ρ <= upper + tolerance`` (:meth:`band`).  Vectorised."""
        tolerance = positive("tolerance", tolerance, allow_zero=True)
        alpha, rho, dy = self.polar(points)
        lo, hi, _, valid = self._band(alpha)
        with np.errstate(invalid="ignore"):
            inside = valid & (rho >= lo - tolerance) & (rho <= hi + tolerance)
        return inside & (np.abs(dy) <= self.y_tolerance)

    def margin(self, points) -> np.ndarray:
        """Radial depth inside the boundary (m): the smallest of ``ρ − lower`` and
        ``upper − ρ`` over the point's bin and the two adjacent bins (own-bin values,
        no interpolation); ``−inf`` outside the section, the span or an empty bin, and in
        the first and last bins of the span (no depth beyond the angular edge)."""
        alpha, rho, dy = self.polar(points)
        _, _, b, valid = self._band(alpha)
        out = np.full(np.shape(rho), np.inf)
        for shift in (-1, 0, 1):
            j = b + shift
            ok = (j >= 0) & (j < self.bins)
            jj = np.clip(j, 0, self.bins - 1)
            lo, hi = self.r_min[jj], self.r_max[jj]
            m = np.minimum(rho - lo, hi - rho)
            m = np.where(ok & np.isfinite(m), m, -np.inf)
            out = np.minimum(out, m)
        return np.where(valid & (np.abs(dy) <= self.y_tolerance), out, -np.inf)

    def extremes(self) -> np.ndarray:
        """The points attaining each bin's smallest and largest radius, ``(k, 3)``."""
        p = np.concatenate([self.inner, self.outer])
        return p[np.all(np.isfinite(p), axis=1)]


def boundary_from_points(points, centre=(0.0, 0.0, 0.0), bins: int = 90,
                         y_tolerance: float = 1e-9, fill_gaps: bool = True) -> Boundary:
    """The polar boundary of ``points (N, 3)`` (their xz coordinates) about ``centre``.

    The ``bins`` equal angular bins span exactly the points' angles, measured from the
    direction of their mean offset from the centre (so a set never straddles the ±π cut
    unless it surrounds the centre).  Points off the section (``|y − c_y| > y_tolerance``)
    are ignored.  ``fill_gaps``: an empty bin between non-empty ones (too few points at
    that angle) takes radii interpolated linearly from the nearest non-empty bins (its
    ``inner``/``outer`` points stay NaN).
    """
    p = as_finite_points("points", points).reshape(-1, 3)
    c = as_finite_vector("centre", centre, 3)
    bins = whole_number("bins", bins)
    y_tolerance = positive("y_tolerance", y_tolerance, allow_zero=True)
    p = p[np.abs(p[:, 1] - c[1]) <= y_tolerance]
    if len(p) == 0:
        raise ParameterError("points", "expected at least one point in the xz-section")
    d = p - c
    mean = d.mean(axis=0)
    reference = math.atan2(mean[0], mean[2]) if np.hypot(mean[0], mean[2]) > 0 else 0.0
    alpha = np.arctan2(d[:, 0], d[:, 2]) - reference
    alpha = (alpha + np.pi) % (2.0 * np.pi) - np.pi
    rho = np.hypot(d[:, 0], d[:, 2])
    a0, a1 = float(alpha.min()), float(alpha.max())
    if a1 - a0 < 1e-12:
        a0, a1 = a0 - 1e-9, a1 + 1e-9
    edges = np.linspace(a0, a1, bins + 1)
    b = np.clip(((alpha - a0) / (a1 - a0) * bins).astype(int), 0, bins - 1)
    r_min = np.full(bins, np.inf)
    r_max = np.full(bins, -np.inf)
    np.minimum.at(r_min, b, rho)
    np.maximum.at(r_max, b, rho)
    empty = ~np.isfinite(r_min)
    # the points attaining the extremes (first of ties)
    order = np.lexsort((rho, b))                 # by bin, then radius
    bs = b[order]
    first = np.r_[True, bs[1:] != bs[:-1]]
    last = np.r_[bs[1:] != bs[:-1], True]
    inner = np.full((bins, 3), np.nan)
    outer = np.full((bins, 3), np.nan)
    inner[bs[first]] = p[order[first]]
    outer[bs[last]] = p[order[last]]
    r_min[empty] = np.nan
    r_max[empty] = np.nan
    if fill_gaps and np.any(empty) and not np.all(empty):
        # an empty bin between filled ones is a sampling gap: interpolate across it
        full = np.flatnonzero(~empty)
        gap = np.flatnonzero(empty)
        gap = gap[(gap > full[0]) & (gap < full[-1])]
        r_min[gap] = np.interp(gap, full, r_min[full])
        r_max[gap] = np.interp(gap, full, r_max[full])
    return Boundary(c, reference, edges, r_min, r_max, inner, outer, float(y_tolerance))


@dataclass(frozen=True)
class SweptWorkspace:
    """Workspaces of the sub-chains by the sweeping method (xz-section).

    ``boundaries[m − 1]`` is the :class:`Boundary` of the chain of the last ``m`` modules
    (with the tool), in the frame of its first module's base; ``points[m − 1]`` the points
    it was built from.
    """

    boundaries: tuple
    points: tuple
    tool: np.ndarray
    geometry: geo.ModuleGeometry

    @property
    def modules(self) -> int:
        return len(self.boundaries)

    def boundary(self, modules: int) -> Boundary:
        """The boundary of the chain of the last ``modules`` modules."""
        m = whole_number("modules", modules)
        if m > self.modules:
            raise ParameterError("modules", f"expected at most {self.modules}, got {m}")
        return self.boundaries[m - 1]


def sweep_workspace(modules: int = chain.N_MODULES, tool=(0.0, 0.0, 0.0),
                    geometry: geo.ModuleGeometry = geo.TRUSSARM_II, last_levels: int = 31,
                    sweep_levels: int = 11, bins: int = 90, centre=(0.0, 0.0, 0.0),
                    with_extension: bool = True) -> SweptWorkspace:
    """The sweeping method on the xz-section (thesis 5.1.2, after Korein 1985).

    Module ``n``: the extension method with ``last_levels`` settings per actuator group
    (``last_levels²`` in-plane triples ``(a, b, b)``; the thesis used 3, a finer grid
    makes the last module's boundary, on which the reach hierarchy's last step relies,
    accurate).  Then modules ``n−1, …, 1``: each swept through ``sweep_levels²`` in-plane
    settings, applied to the extreme points of the previous boundary; ``bins`` angular bins
    per boundary about ``centre``.  ``with_extension``: add the section points of the
    3-setting extension method of that many modules (9ᵐ points) to each boundary's points.
    """
    modules = whole_number("modules", modules)
    g = geo.check_geometry(geometry)
    t = _tool(tool)
    if abs(t[1]) > 0.0:
        raise ParameterError("tool", "the xz-section needs a tool with t_y = 0")
    last = module_settings(last_levels, "xz", g)
    sweep = module_settings(sweep_levels, "xz", g)
    coarse = module_settings(3, "xz", g)
    boundaries, sets = [], []
    P = last.position + last.rotation @ t
    for m in range(1, modules + 1):
        if m > 1:
            prev = boundaries[-1].extremes()
            P = (sweep.position[:, None, :]
                 + np.einsum("aij,bj->abi", sweep.rotation, prev)).reshape(-1, 3)
        pts = P
        if with_extension and m <= 6:
            pts = np.concatenate([P, _compose(coarse, m, t)])
        boundaries.append(boundary_from_points(pts, centre, bins))
        sets.append(pts)
    return SweptWorkspace(tuple(boundaries), tuple(sets), t, g)


# ------------------------------------------------------------------ subsample, fractions

def _distinct(points) -> np.ndarray:
    """Indices of the first of each set of points equal within 1e-9 m, in order."""
    _, first = np.unique(np.round(points / 1e-9).astype(np.int64), axis=0,
                         return_index=True)
    return np.sort(first)


def spread_subsample(points, samples: int) -> np.ndarray:
    """Indices of ``samples`` evenly spread points: farthest-point sampling (each next
    point the one farthest from those chosen), starting from the point nearest the
    centroid; duplicates (within 1e-9 m) are never chosen twice.  Deterministic."""
    p = as_finite_points("points", points).reshape(-1, 3)
    samples = whole_number("samples", samples)
    first = _distinct(p)
    u = p[first]
    samples = min(samples, len(u))
    chosen = [int(np.argmin(np.sum((u - u.mean(axis=0)) ** 2, axis=1)))]
    dist = np.sum((u - u[chosen[0]]) ** 2, axis=1)
    for _ in range(samples - 1):
        j = int(np.argmax(dist))
        chosen.append(j)
        dist = np.minimum(dist, np.sum((u - u[j]) ** 2, axis=1))
    return first[np.array(chosen)]


GOAL_SETS = ("extension", "grid")
"""Goal sets of :func:`section_goals`: ``"extension"``, the ``9ⁿ`` xz-section points of the
3-setting extension method (thesis Fig. 5.2); ``"grid"``, a regular square grid over the
interior of the swept section (:func:`sweep_workspace` at its defaults, its
:meth:`Boundary.contains`), whose points weight the section by area."""

SAMPLINGS = ("spread", "random")
"""Subsample designs of :func:`section_goals`: ``"spread"``, farthest-point sampling
(:func:`spread_subsample`; even in space, so it weights the section by area, and at small
sizes it over-weights the edge, where it starts); ``"random"``, a seeded uniform draw
without replacement from the distinct candidates (an unbiased estimate of the fraction
over the candidate set)."""

STARTS = ("home", "previous")
"""Starting guesses of the limited inverse kinematics (:func:`controllable_workspace`)."""


def limited_geometry(geometry: geo.ModuleGeometry = geo.TRUSSARM_II, limit=None
                     ) -> geo.ModuleGeometry:
    """``geometry`` with its stroke cut to ``limit`` (m, ``0 < limit <= geometry.stroke``;
    ``None``: unchanged): the actuator limit the limited inverse kinematics and the
    reach hierarchy enforce.  The thesis's actuators travel ±0.0762 m; its workspace
    experiments (Table 5.1) used ±4 to 6 cm "to allow for a safety margin"."""
    g = geo.check_geometry(geometry)
    if limit is None:
        return g
    limit = positive("limit", limit)
    if limit > g.stroke:
        raise ParameterError("limit", f"expected an actuator limit within the stroke "
                                      f"{g.stroke:g} m, got {limit!r}")
    return dataclasses.replace(g, stroke=limit)


@dataclass(frozen=True)
class SectionGoals:
    """The goals of a section study: ``candidates (M, 3)`` (the goal set before
    subsampling), ``indices`` of the chosen ones and ``points = candidates[indices]``;
    ``kind`` and ``sampling`` as given to :func:`section_goals`."""

    candidates: np.ndarray
    indices: np.ndarray
    points: np.ndarray
    kind: str
    sampling: str


def section_goals(modules: int = chain.N_MODULES, geometry: geo.ModuleGeometry = geo.TRUSSARM_II,
                  samples: int = 80, goals: str = "extension", sampling: str = "spread",
                  grid_step: float = 0.02, seed: int = 0) -> SectionGoals:
    """Goals on the xz-section (tool ``t = 0``) of the arm of ``modules`` modules at the
    full stroke of ``geometry``: the goal set ``goals`` (:data:`GOAL_SETS`; ``grid_step``
    the grid's spacing, m, for ``"grid"``), subsampled to ``samples`` by ``sampling``
    (:data:`SAMPLINGS`; ``seed`` for ``"random"``).  Never more than the distinct
    candidates."""
    modules = whole_number("modules", modules)
    g = geo.check_geometry(geometry)
    samples = whole_number("samples", samples)
    if goals not in GOAL_SETS:
        raise ParameterError("goals", f"expected one of {GOAL_SETS}, got {goals!r}")
    if sampling not in SAMPLINGS:
        raise ParameterError("sampling", f"expected one of {SAMPLINGS}, got {sampling!r}")
    grid_step = positive("grid_step", grid_step)
    seed = whole_number("seed", seed, 0)
    if goals == "extension":
        cand = extension_workspace(modules, (0.0, 0.0, 0.0), g, 3, "xz").points
    else:
        swept = sweep_workspace(modules, (0.0, 0.0, 0.0), g)
        pts = swept.points[modules - 1]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        nx = int(math.floor((hi[0] - lo[0]) / grid_step)) + 1
        nz = int(math.floor((hi[2] - lo[2]) / grid_step)) + 1
        if nx * nz > 4_000_000:
            raise ParameterError("grid_step", f"a {grid_step:g} m grid has {nx * nz} points "
                                              "(limit 4e6)")
        X, Z = np.meshgrid(lo[0] + grid_step * np.arange(nx), lo[2] + grid_step * np.arange(nz),
                           indexing="ij")
        grid = np.stack([X.ravel(), np.zeros(X.size), Z.ravel()], axis=-1)
        cand = grid[swept.boundary(modules).contains(grid)]
        if len(cand) == 0:
            raise ParameterError("grid_step", f"no point of a {grid_step:g} m grid lies in "
                                              "the section")
    if sampling == "spread":
        idx = spread_subsample(cand, samples)
    else:
        first = _distinct(cand)
        take = min(samples, len(first))
        idx = np.sort(np.random.default_rng(seed).choice(first, take, replace=False))
    return SectionGoals(cand, idx, cand[idx], goals, sampling)


@dataclass(frozen=True)
class ReachFraction:
    """Which goals a method reached: ``points (N, 3)``, ``success (N,)``, ``status (N,)``
    (the method's status strings), ``q (N, 3n)`` (NaN where none), ``seconds`` wall time."""

    points: np.ndarray
    success: np.ndarray
    status: tuple
    q: np.ndarray
    seconds: float

    @property
    def samples(self) -> int:
        return int(self.success.size)

    @property
    def successes(self) -> int:
        return int(np.count_nonzero(self.success))

    @property
    def fraction(self) -> float:
        return self.successes / self.samples if self.samples else math.nan

    @property
    def standard_error(self) -> float:
        """Binomial standard error ``√(f(1 − f)/N)``."""
        f = self.fraction
        return math.sqrt(f * (1.0 - f) / self.samples) if self.samples else math.nan

    def interval(self, z: float = 1.96) -> tuple:
        """Wilson score interval of the fraction (``z`` = 1.96: 95 %); unlike the
        standard error it does not collapse to a point at 0 % or 100 %."""
        z = positive("z", z)
        n, f = self.samples, self.fraction
        if not n:
            return (math.nan, math.nan)
        centre = (f + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(f * (1 - f) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return (max(0.0, centre - half), min(1.0, centre + half))


def controllable_workspace(points, task: Task, cost=None,
                           geometry: geo.ModuleGeometry = geo.TRUSSARM_II,
                           q0=None, options=None, start: str = "home") -> ReachFraction:
    """The controllable workspace (thesis 5.1.4): for each goal of ``points (N, 3)``,
    :func:`redundancy.solve_within_limits` with the keyword arguments ``options`` (a
    dict, default none: the solver's defaults); success where its status is ``"ok"``.
    The actuator limit is ``geometry.stroke`` (:func:`limited_geometry` makes a geometry
    with a smaller one).  ``start`` (one of :data:`STARTS`): ``"home"`` starts every goal
    from ``q0`` (default the cost's home); ``"previous"`` from the last successful
    solution, in the order of ``points`` (``q0`` for the first; a reading of an arm
    that moves from goal to goal, the thesis does not say where its solver started).
    ``cost`` defaults to :class:`redundancy.QuadraticCost` for the task's modules."""
    task = _task(task)
    g = geo.check_geometry(geometry)
    p = as_finite_points("points", points).reshape(-1, 3)
    if start not in STARTS:
        raise ParameterError("start", f"expected one of {STARTS}, got {start!r}")
    if cost is None:
        cost = redundancy.QuadraticCost(modules=task.modules, geometry=g)
    if q0 is not None:
        q0 = as_finite_vector("q0", q0, task.p)
    if options is None:
        options = {}
    elif not isinstance(options, dict) or \
            {"goal", "task", "cost", "q0", "geometry"} & set(options):
        raise ParameterError("options", "expected a dict of solve_within_limits keyword "
                                        "arguments (not goal/task/cost/q0/geometry), "
                                        f"got {options!r}")
    began = time.perf_counter()
    success, status, qs = [], [], []
    q_start = q0
    for x in p:
        sol = redundancy.solve_within_limits(x, task, cost, q_start, geometry=g, **options)
        if start == "previous" and sol.status == "ok":
            q_start = sol.q
        success.append(sol.status == "ok")
        status.append(sol.status)
        qs.append(sol.q if sol.status == "ok" else np.full(task.p, np.nan))
    return ReachFraction(p, np.array(success, dtype=bool), tuple(status),
                         np.array(qs).reshape(len(p), task.p), time.perf_counter() - began)


# ----------------------------------------------------------------------------- reach hierarchy

@dataclass(frozen=True)
class HierarchyResult:
    """Outcome of :func:`reach_hierarchy`.

    ``status``: ``"ok"``; ``"outside"`` (the goal is not in ``W₁``); ``"stuck"`` (no branch
    got as far as the last module: for some module no searched setting brought the goal
    into the next sub-chain's workspace); ``"limits"`` (some branch reached the last module,
    but on every branch tried its exact solution was beyond the stroke or did not exist);
    ``"error"`` (the tip missed by more than the
    tolerance).  ``q (3n,)`` the configuration (NaN unless found), ``error`` its tip error
    (m), ``tries`` the number of last-module solves.
    """

    status: str
    q: np.ndarray
    error: float
    tries: int

    @property
    def success(self) -> bool:
        return self.status == "ok"


def _last_module(goal, tool, geometry, iterations=30):
    """``q (3,)`` of one module with ``r(q) + Q(q) t = goal``, or None."""
    gx = np.asarray(goal, float)

    def closed_form(x):
        norm = float(np.linalg.norm(x))
        if norm <= 0.0 or x[2] <= 0.0:
            return None
        n1 = x / norm
        n2 = 2.0 * n1[2] * n1 - _K
        if n2[2] <= 0.0:
            return None
        return np.array([math.atan2(-n2[1], n2[2]), math.asin(max(-1.0, min(1.0, n2[0]))),
                         norm / n1[2]])

    q = closed_form(gx if not np.any(tool) else gx - tool)
    if q is None:
        return None
    if not np.any(tool):
        return q
    for _ in range(iterations):
        if abs(q[0]) >= 0.5 * math.pi or abs(q[1]) >= 0.5 * math.pi or q[2] <= 0.0:
            return None
        x, _ = chain.forward_kinematics(q, tool)
        e = x - gx
        if np.linalg.norm(e) < 1e-13:
            return q
        J = chain.position_jacobian(q, tool)
        try:
            q = q - np.linalg.solve(J, e)
        except np.linalg.LinAlgError:
            return None
    x, _ = chain.forward_kinematics(q, tool)
    return q if np.linalg.norm(x - gx) < 1e-10 else None


def _within_stroke(q_module, geometry):
    q = np.asarray(q_module, float).reshape(-1, 3)
    if np.any(np.abs(q[:, :2]) >= 0.5 * math.pi) or np.any(q[:, 2] <= 0.0):
        return False
    k = geo.actuator_extensions(q, geometry)
    return bool(np.all(np.isfinite(k)) and np.all(np.abs(k) <= geometry.stroke + LIMIT_TOLERANCE))


def reach_hierarchy(goal, workspace: SweptWorkspace, search_levels: int = 21,
                    branching: int = 4, tolerance: float = CONSTRAINT_TOLERANCE
                    ) -> HierarchyResult:
    """Korein's reach hierarchy, modified for Trussarm (module docstring, thesis 5.1.5).

    ``goal (3,)`` in the base frame; ``workspace`` the sub-chains' boundaries
    (:func:`sweep_workspace`, which fixes the number of modules, the tool and the
    geometry); ``search_levels`` the in-plane grid searched for each of modules 1..n−1;
    ``branching`` how many of the best settings per module are tried before giving up.
    Never raises for an unreachable goal.
    """
    g = as_finite_vector("goal", goal, 3)
    if not isinstance(workspace, SweptWorkspace):
        raise ParameterError("workspace", f"expected a SweptWorkspace, got {workspace!r}")
    search_levels = _levels("search_levels", search_levels)
    branching = whole_number("branching", branching)
    tolerance = positive("tolerance", tolerance)
    n, t, geometry = workspace.modules, workspace.tool, workspace.geometry
    nan_q = np.full(3 * n, np.nan)
    if not bool(workspace.boundaries[n - 1].contains(g)):
        return HierarchyResult("outside", nan_q, math.nan, 0)
    grid = module_settings(search_levels, "xz", geometry)
    tries = 0
    failure = ["stuck"]

    def search(i, gi, prefix):
        nonlocal tries
        if i == n - 1:
            tries += 1
            q_last = _last_module(gi, t, geometry)
            if q_last is None or not _within_stroke(q_last, geometry):
                failure[0] = "limits"
                return None
            return prefix + [q_last]
        local = np.einsum("aji,aj->ai", grid.rotation, gi - grid.position)  # Qᵀ(g − r)
        sub = workspace.boundaries[n - i - 2]
        margin = sub.margin(local)
        inside = sub.contains(local)
        candidates = np.flatnonzero(inside)
        if candidates.size == 0:
            return None
        order = candidates[np.argsort(-margin[candidates], kind="stable")][:branching]
        for c in order:
            found = search(i + 1, local[c], prefix + [grid.q[c]])
            if found is not None:
                return found
        return None

    found = search(0, g, [])
    if found is None:
        return HierarchyResult(failure[0], nan_q, math.nan, tries)
    q = np.concatenate(found)
    x, _ = chain.forward_kinematics(q, t)
    error = float(np.linalg.norm(x - g))
    if error > tolerance or not _within_stroke(q, geometry):
        return HierarchyResult("error", q, error, tries)
    return HierarchyResult("ok", q, error, tries)


def reach_hierarchy_workspace(points, workspace: SweptWorkspace, search_levels: int = 21,
                              branching: int = 4,
                              tolerance: float = CONSTRAINT_TOLERANCE) -> ReachFraction:
    """:func:`reach_hierarchy` for each goal of ``points (N, 3)``."""
    p = as_finite_points("points", points).reshape(-1, 3)
    start = time.perf_counter()
    results = [reach_hierarchy(x, workspace, search_levels, branching, tolerance) for x in p]
    return ReachFraction(p, np.array([r.success for r in results], dtype=bool),
                         tuple(r.status for r in results),
                         np.array([r.q for r in results]).reshape(len(p), -1),
                         time.perf_counter() - start)


def paired_difference(first: ReachFraction, second: ReachFraction) -> tuple:
    """``(second − first fraction, its standard error)`` for two methods' outcomes on the
    same goals: ``√(((b + c) − (b − c)²/N)/N²)`` with ``b``, ``c`` the goals only one method
    reached (McNemar's set-up)."""
    a, b = first.success, second.success
    if a.shape != b.shape:
        raise ParameterError("second", f"expected outcomes on the same {a.size} goals, got "
                                       f"{b.size}")
    n = a.size
    only_b, only_a = np.count_nonzero(b & ~a), np.count_nonzero(a & ~b)
    error = math.sqrt(max(0.0, (only_b + only_a) - (only_b - only_a) ** 2 / n)) / n
    return second.fraction - first.fraction, error


@dataclass(frozen=True)
class SectionReach:
    """The xz-section comparison of thesis 5.1.4–5.1.5 on one subsample: ``indices`` into
    the goal set's ``candidates`` (:class:`SectionGoals`), ``controllable`` and
    ``hierarchy`` (:class:`ReachFraction`), and ``limit``, the actuator limit both
    enforced (m)."""

    indices: np.ndarray
    controllable: ReachFraction
    hierarchy: ReachFraction
    goals: SectionGoals | None = None
    limit: float = math.nan

    @property
    def difference(self) -> float:
        """Hierarchy minus controllable fraction."""
        return self.hierarchy.fraction - self.controllable.fraction

    @property
    def difference_error(self) -> float:
        """Standard error of :attr:`difference` for paired outcomes on the same goals:
        ``√(((b + c) − (b − c)²/N)/N²)`` with ``b``, ``c`` the goals only one method
        reached (McNemar's set-up, :func:`paired_difference`)."""
        return paired_difference(self.controllable, self.hierarchy)[1]


def section_reach(samples: int = 80, modules: int = chain.N_MODULES,
                  geometry: geo.ModuleGeometry = geo.TRUSSARM_II, cost=None,
                  workspace: SweptWorkspace | None = None, search_levels: int = 21,
                  branching: int = 4, options=None, *, goals: str = "extension",
                  sampling: str = "spread", grid_step: float = 0.02, seed: int = 0,
                  limit=None, start: str = "home", last_levels: int = 31,
                  sweep_levels: int = 11, bins: int = 90,
                  with_extension: bool = True) -> SectionReach:
    """Controllable workspace versus reach hierarchy on the xz-section (tool ``t = 0``).

    Goals: :func:`section_goals` (``samples``, ``goals``, ``sampling``, ``grid_step``,
    ``seed``) at the full stroke of ``geometry``: the reachable workspace is the arm's.
    Both methods then enforce the actuator limit ``limit`` (m, default the stroke;
    :func:`limited_geometry`), so a limit below the stroke loses the goals only the full
    stroke reaches.  :func:`controllable_workspace` with ``start`` and ``options``
    (keyword arguments of :func:`redundancy.solve_within_limits`: ``tol``,
    ``max_iterations``, ``max_stages``, ``r_p``, ``gamma``, ``r_p_max``, ``margin``);
    :func:`reach_hierarchy_workspace` with ``search_levels`` and ``branching`` on
    ``workspace``, by default :func:`sweep_workspace` of the limited geometry with
    ``last_levels``, ``sweep_levels``, ``bins`` and ``with_extension``.  The default 80
    spread goals take about 25 s on a loaded 2-core machine (the limited inverse
    kinematics costs 0.01–3 s a goal, most near the edge of the workspace); the hierarchy
    about 0.2 s in all."""
    modules = whole_number("modules", modules)
    g = geo.check_geometry(geometry)
    lim = limited_geometry(g, limit)
    if not isinstance(with_extension, bool):
        raise ParameterError("with_extension", f"expected True or False, got {with_extension!r}")
    chosen = section_goals(modules, g, samples, goals, sampling, grid_step, seed)
    task = Task(modules=modules, tool=(0.0, 0.0, 0.0))
    if workspace is None:
        workspace = sweep_workspace(modules, (0.0, 0.0, 0.0), lim, last_levels, sweep_levels,
                                    bins, with_extension=with_extension)
    elif not isinstance(workspace, SweptWorkspace) or workspace.modules != modules \
            or np.any(workspace.tool != 0.0):
        raise ParameterError("workspace", f"expected a SweptWorkspace of {modules} modules "
                                          "with tool t = 0")
    if cost is None:
        cost = redundancy.QuadraticCost(modules=modules, geometry=g)
    ctrl = controllable_workspace(chosen.points, task, cost, lim, options=options, start=start)
    hier = reach_hierarchy_workspace(chosen.points, workspace, search_levels, branching)
    return SectionReach(chosen.indices, ctrl, hier, chosen, float(lim.stroke))


# ----------------------------------------------------------------------------- dexterity

@dataclass(frozen=True)
class Dexterity:
    """Local dexterity measures, one value per configuration (shape ``batch``):
    ``manipulability`` ``η = √det(JJᵀ)``, ``condition`` ``σ_max/σ_min`` (inf at a
    singularity), ``sigma_min``, ``sigma_max``, ``singular_values (batch, m)`` (descending)
    and ``joint_range`` ``Σ_j (k_j/(2·stroke))²`` (NaN where a module cannot assemble)."""

    manipulability: np.ndarray
    condition: np.ndarray
    sigma_min: np.ndarray
    sigma_max: np.ndarray
    singular_values: np.ndarray
    joint_range: np.ndarray


def dexterity(q, tool=(0.0, 0.0, 0.0), geometry: geo.ModuleGeometry = geo.TRUSSARM_II,
              task: Task | None = None) -> Dexterity:
    """Dexterity measures (thesis 5.2.2) at configurations ``q (..., 3n)``.

    ``J`` is :func:`chain.position_jacobian` with ``tool`` or, given a ``task``, its
    constraint Jacobian (then ``tool`` is ignored).  ``η`` from ``det(JJᵀ)`` (clipped at
    0 against roundoff), the singular values by a batched SVD, the joint-range
    availability from :func:`geometry.actuator_extensions` (mid-range ``k_jᶜ = 0``).
    """
    g = geo.check_geometry(geometry)
    if task is None:
        J = chain.position_jacobian(q, _tool(tool))
    else:
        J = chain.constraint_jacobian(q, _task(task))
    qa = np.asarray(q, float)
    sv = np.linalg.svd(J, compute_uv=False)
    det = np.linalg.det(J @ np.swapaxes(J, -1, -2))
    eta = np.sqrt(np.maximum(det, 0.0))
    smax, smin = sv[..., 0], sv[..., -1]
    with np.errstate(divide="ignore"):
        cond = np.where(smin > 0.0, smax / np.where(smin > 0.0, smin, 1.0), np.inf)
    modules = qa.reshape(qa.shape[:-1] + (-1, 3))
    with np.errstate(invalid="ignore"):
        k = geo.actuator_extensions(modules, g)
    jr = np.sum((k / (2.0 * g.stroke)) ** 2, axis=(-1, -2))
    return Dexterity(eta, cond, smin, smax, sv, jr)


def _trajectory(pattern, samples, modules, geometry):
    g = geo.check_geometry(geometry)
    samples = whole_number("samples", samples, 2)
    modules = whole_number("modules", modules)
    kappa = g.stroke * np.linspace(-1.0, 1.0, samples)
    ext = kappa[:, None] * np.asarray(pattern, float)
    q, ok = geo.module_from_actuators(ext + g.actuator_base, g)
    if not np.all(ok):
        raise ParameterError("geometry", "the module does not assemble along the trajectory")
    q[:, 0] = 0.0  # both patterns are symmetric about the xz-plane
    return kappa, np.tile(q, (1, modules))


def curve_trajectory(samples: int = 101, modules: int = chain.N_MODULES,
                     geometry: geo.ModuleGeometry = geo.TRUSSARM_II):
    """The "curve" joint trajectory (a guess at the thesis's): every module's actuators at
    ``(κ, −κ, −κ)``, ``κ`` from ``−stroke`` to ``+stroke``: equal in-plane bending of all
    modules from one side to the other.  Returns ``(κ (samples,), q (samples, 3n))``."""
    return _trajectory((1.0, -1.0, -1.0), samples, modules, geometry)


def line_trajectory(samples: int = 101, modules: int = chain.N_MODULES,
                    geometry: geo.ModuleGeometry = geo.TRUSSARM_II):
    """The "straight line" joint trajectory: every actuator at ``κ`` from ``−stroke`` to
    ``+stroke`` (the straight arm shortens; the tip, with ``t = 0``, moves down the z
    axis).  Returns ``(κ (samples,), q (samples, 3n))``."""
    return _trajectory((1.0, 1.0, 1.0), samples, modules, geometry)


def optimal_configurations(points, task: Task, cost=None,
                           geometry: geo.ModuleGeometry = geo.TRUSSARM_II, q0=None,
                           within_limits: bool = False):
    """Optimal configurations along a path ``points (N, 3)``, each solve warm-started from
    the previous one (:func:`redundancy.solve_configuration`, or
    :func:`redundancy.solve_within_limits` with ``within_limits``).  Returns
    ``(q (N, 3n), ok (N,))``; rows that failed are NaN (and the next solve starts from the
    last good one)."""
    task = _task(task)
    g = geo.check_geometry(geometry)
    p = as_finite_points("points", points).reshape(-1, 3)
    if cost is None:
        cost = redundancy.QuadraticCost(modules=task.modules, geometry=g)
    q_prev = np.array(cost.home, float) if q0 is None else as_finite_vector("q0", q0, task.p)
    out = np.full((len(p), task.p), np.nan)
    ok = np.zeros(len(p), dtype=bool)
    for j, x in enumerate(p):
        if within_limits:
            sol = redundancy.solve_within_limits(x, task, cost, q_prev, geometry=g)
        else:
            sol = redundancy.solve_configuration(x, task, cost, q_prev, geometry=g)
        if sol.status == "ok":
            out[j], ok[j], q_prev = sol.q, True, sol.q
    return out, ok


@dataclass(frozen=True)
class Posture:
    """A named configuration ``q (3n,)`` with the description of how it was made."""

    name: str
    q: np.ndarray
    description: str


def postures(geometry: geo.ModuleGeometry = geo.TRUSSARM_II, tip=POSTURE_TIP) -> tuple:
    """Four distinct 4-module postures with the tip (tool ``t = 0``) at ``tip``
    (default ``(0, 0, 1.85)`` m), after the thesis's descriptions (its figures are lost):

    1. "constant positive curvature": an S in the xz-plane, ``φ = (a, −a, −a, a)``,
       ``θ = 0``, every ``l = l₀`` (home length).  The mid-module directions are
       ``±a/2``, so ``x = 0`` and ``z = 4 l₀ cos²(a/2)``: ``a = 2 acos √(z/(4 l₀))``
       (a curvature of one sign cannot end on the axis; this is the closest reading);
    2. "constant negative curvature": the mirror S, ``φ = (−a, a, a, −a)`` (same ``η`` by
       symmetry in the discrete model, different actuator extensions: the triangle is not
       symmetric in ``x → −x``);
    3. "equal changes in actuator lengths throughout all four modules": straight, every
       ``l = z/4``;
    4. "module 1's actuators changed, the others unmodified": straight, modules 2–4 at
       home, ``l₁ = z − 3 l₀``.

    Requires ``tip = (0, 0, z)``; raises :class:`ParameterError` when a posture leaves the
    actuator limits.
    """
    g = geo.check_geometry(geometry)
    tip = as_finite_vector("tip", tip, 3)
    if abs(tip[0]) > 0 or abs(tip[1]) > 0 or tip[2] <= 0:
        raise ParameterError("tip", f"expected (0, 0, z) with z > 0, got {tip.tolist()}")
    z = float(tip[2])
    l0 = float(geo.home_configuration(g)[2])
    c = z / (4.0 * l0)
    if c > 1.0:
        raise ParameterError("tip", f"an S posture of home-length modules reaches at most "
                                    f"z = {4 * l0:.4g} m")
    a = 2.0 * math.acos(math.sqrt(c))

    def planar(phis, lengths):
        q = np.zeros((4, 3))
        q[:, 1], q[:, 2] = phis, lengths
        return q.reshape(-1)

    out = (
        Posture("posture 1", planar([a, -a, -a, a], l0),
                f"S-bend in the xz-plane, φ = (a, −a, −a, a), a = {math.degrees(a):.3f}°, "
                "l = l₀"),
        Posture("posture 2", planar([-a, a, a, -a], l0),
                f"mirror S-bend, φ = (−a, a, a, −a), a = {math.degrees(a):.3f}°, l = l₀"),
        Posture("posture 3", planar([0.0] * 4, z / 4.0),
                f"straight, every module l = {z / 4:.5f} m (equal actuator changes)"),
        Posture("posture 4", planar([0.0] * 4, [z - 3 * l0, l0, l0, l0]),
                f"straight, module 1 l = {z - 3 * l0:.5f} m, modules 2-4 at home"),
    )
    for p in out:
        if not _within_stroke(p.q, g):
            raise ParameterError("tip", f"{p.name} leaves the actuator limits for this tip")
    return out


# ----------------------------------------------------------------------------- speed

def actuator_speed_limits(modules: int = chain.N_MODULES, counts_per_metre=None,
                          limit_counts_per_second: float = AMPLIFIER_LIMIT_COUNTS_PER_SECOND
                          ) -> np.ndarray:
    """Per-actuator speed limits ``(3n,)`` (m/s): ``limit / counts_per_metre`` of each
    module, three actuators per module (1.35 / 2.63 / 2.12 / 1.41 cm/s for Trussarm II).

    ``counts_per_metre``: one value per module; default :data:`ENCODER_COUNTS_PER_METRE`,
    the first ``modules`` entries for a shorter chain (repeated for a longer one)."""
    modules = whole_number("modules", modules)
    if counts_per_metre is None:
        table = np.asarray(ENCODER_COUNTS_PER_METRE, float)
        counts = table[np.arange(modules) % table.size]
    else:
        counts = as_finite_vector("counts_per_metre", counts_per_metre)
    if counts.size != modules:
        raise ParameterError("counts_per_metre", f"expected {modules} values, got {counts.size}")
    if np.any(counts <= 0):
        raise ParameterError("counts_per_metre", "expected positive counts per metre")
    limit = positive("limit_counts_per_second", limit_counts_per_second)
    return np.repeat(limit / counts, 3)


@dataclass(frozen=True)
class TipSpeed:
    """The largest tip speed along ``direction`` (m/s) at a configuration, the actuator
    rates at that speed ``(3n,)`` (m/s), the joint rates ``(3n,)``, the limits ``(3n,)``
    and the index of the binding actuator (``3(module − 1) + actuator − 1``)."""

    speed: float
    direction: np.ndarray
    actuator_rates: np.ndarray
    joint_rates: np.ndarray
    limits: np.ndarray
    limiting: int


def _speed_limits_for(task, speed_limits):
    if speed_limits is None:
        if task.modules != len(ENCODER_COUNTS_PER_METRE):
            raise ParameterError("speed_limits", f"give the limits for {task.modules} modules")
        return actuator_speed_limits(task.modules)
    lim = as_finite_vector("speed_limits", speed_limits)
    if lim.size == task.modules:
        lim = np.repeat(lim, 3)
    if lim.size != task.p or np.any(lim <= 0):
        raise ParameterError("speed_limits", f"expected {task.modules} or {task.p} positive "
                                             f"speeds (m/s)")
    return lim


def tip_speed(q, direction, task: Task, cost=None,
              geometry: geo.ModuleGeometry = geo.TRUSSARM_II, speed_limits=None,
              partition=None) -> TipSpeed:
    """Actuator-limited tip speed along ``direction`` at ``q`` (thesis 5.4.2).

    ``q̇ = W_e⁻¹[u; 0]`` (:func:`redundancy.resolve_rates`, ``u`` the unit direction),
    ``k̇ = (∂k/∂q) q̇`` (block diagonal, :func:`geometry.actuator_jacobian`), speed
    ``s = min_j limit_j/|k̇_j|``.  ``speed_limits``: per module or per actuator (m/s),
    default :func:`actuator_speed_limits`.  ``q`` should lie on the optimal manifold of
    ``cost`` (the resolved rates keep it there).
    """
    task = _task(task)
    g = geo.check_geometry(geometry)
    if cost is None:
        cost = redundancy.QuadraticCost(modules=task.modules, geometry=g)
    qv = as_finite_vector("q", q, task.p)
    u = as_finite_vector("direction", direction, 3)
    norm = float(np.linalg.norm(u))
    if norm <= 0.0:
        raise ParameterError("direction", "expected a nonzero direction")
    u = u / norm
    lim = _speed_limits_for(task, speed_limits)
    qdot = redundancy.resolve_rates(qv, u, task, cost, partition)
    Jk = geo.actuator_jacobian(qv.reshape(-1, 3), g)                  # (n, 3, 3)
    kdot = np.einsum("iab,ib->ia", Jk, qdot.reshape(-1, 3)).reshape(-1)
    with np.errstate(divide="ignore"):
        ratio = np.where(np.abs(kdot) > 0.0, lim / np.abs(kdot), np.inf)
    j = int(np.argmin(ratio))
    s = float(ratio[j])
    return TipSpeed(s, u, s * kdot, s * qdot, lim, j)


@dataclass(frozen=True)
class PathTiming:
    """Traverse time of a straight path at the actuator-limited tip speed: ``time`` (s,
    inf if any sample failed), ``points (N, 3)``, ``speeds (N,)`` (m/s), ``q (N, 3n)``,
    ``within_limits (N,)`` (every actuator within its stroke), ``status`` ``"ok"`` or
    ``"unreachable"`` (some sample had no optimal configuration)."""

    time: float
    length: float
    points: np.ndarray
    speeds: np.ndarray
    q: np.ndarray
    within_limits: np.ndarray
    status: str


def path_time(start, end, task: Task, cost=None,
              geometry: geo.ModuleGeometry = geo.TRUSSARM_II, samples: int = 25, q0=None,
              speed_limits=None) -> PathTiming:
    """Time to traverse the straight path ``start → end`` at the largest speed the
    actuators allow, ``T = ∫ ds / s(x)`` (trapezoidal rule on ``samples`` evenly spaced
    points).  Each point's configuration is the optimum of ``cost``
    (:func:`redundancy.solve_configuration`, warm-started from ``q0`` (default the
    home) and then from the previous point): the resolved-rate manifold."""
    task = _task(task)
    g = geo.check_geometry(geometry)
    a = as_finite_vector("start", start, 3)
    b = as_finite_vector("end", end, 3)
    samples = whole_number("samples", samples, 2)
    if cost is None:
        cost = redundancy.QuadraticCost(modules=task.modules, geometry=g)
    lim = _speed_limits_for(task, speed_limits)
    length = float(np.linalg.norm(b - a))
    if length <= 0.0:
        raise ParameterError("end", "expected end different from start")
    u = (b - a) / length
    pts = a + np.linspace(0.0, 1.0, samples)[:, None] * (b - a)
    q, ok = optimal_configurations(pts, task, cost, g, q0)
    speeds = np.full(samples, np.nan)
    within = np.zeros(samples, dtype=bool)
    for j in np.flatnonzero(ok):
        try:
            speeds[j] = tip_speed(q[j], u, task, cost, g, lim).speed
        except ParameterError:   # W₁ singular at this point
            ok[j] = False
            continue
        within[j] = _within_stroke(q[j], g)
    if not np.all(ok):
        return PathTiming(math.inf, length, pts, speeds, q, within, "unreachable")
    ds = length / (samples - 1)
    inv = 1.0 / speeds
    total = float(ds * (inv.sum() - 0.5 * (inv[0] + inv[-1])))
    return PathTiming(total, length, pts, speeds, q, within, "ok")


def pick_and_place_path(task: Task, cost=None, axis: str = "x",
                        length: float = PICK_AND_PLACE_LENGTH,
                        geometry: geo.ModuleGeometry = geo.TRUSSARM_II):
    """``(start, end)`` of the pick-and-place manoeuvre's long leg: ``length`` (12 inches)
    along the base ``axis`` ("x", "y" or "z"), centred on the home tip of the cost's home
    configuration with the task's tool (the thesis moves 6 inches either side of home)."""
    task = _task(task)
    g = geo.check_geometry(geometry)
    if axis not in ("x", "y", "z"):
        raise ParameterError("axis", f"expected 'x', 'y' or 'z', got {axis!r}")
    length = positive("length", length)
    if cost is None:
        cost = redundancy.QuadraticCost(modules=task.modules, geometry=g)
    home, _ = chain.forward_kinematics(np.asarray(cost.home, float), task.tool)
    e = np.zeros(3)
    e["xyz".index(axis)] = 1.0
    return home - 0.5 * length * e, home + 0.5 * length * e
