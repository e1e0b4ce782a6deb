"""Geometry of one Trussarm module: joint variables ``q = (θ, φ, l)`` ↔ actuator lengths.

Lee, "Kinematic control experiments with Trussarm, a variable-geometry-truss manipulator",
PhD thesis, University of Toronto, 2000: section 2.2 (the module and its coordinate
system), section 3.2 (module kinematics by the petal-angle method, eqs. (3.29)–(3.60)),
restated in the project's Trussarm specification, section "Trussarm module geometry:
petal-angle method".  Units: metres and radians.

A module is a double-octahedral variable-geometry truss: a base triangle (side ``h1``),
three isosceles petals (sides ``lm``, height ``h_p = √(lm² − (h1/2)²)``) hinged about
the base edges on an axis ``δ1`` above the base plane, three prismatic actuators forming
the actuator-plane triangle (offset ``δ2`` from the petal apexes along its normal), and a
top half that is the mirror image of the base half through the actuator plane.

Conventions (base frame of the module)
    * Origin at the base-triangle centroid, ``z`` out of the base plane, base vertex
      ``b0_1`` on +x; ``b0_1, b0_2, b0_3`` clockwise seen from +z (thesis 2.2.3), i.e. at
      azimuths 0°, −120°, −240°.
    * Petal ``i`` stands on the edge ``(b0_{i−1}, b0_i)`` (indices mod 3), outward edge
      normal ``êᵢ`` at azimuth 60°, −60°, 180°, edge midpoint ``cᵢ = h1/(2√3) êᵢ``.
      Petal apex ``rᵢ = cᵢ + h_p cos γᵢ êᵢ + (δ1 + h_p sin γᵢ) k`` (γᵢ the petal angle
      from the base plane, ≈ 52.8° at home); actuator-plane node ``aᵢ = rᵢ + δ2 n̂₁``.
    * Actuator ``j`` joins ``a_j`` and ``a_{j+1}``: it lies above base vertex ``b0_j``
      ("the actuator above b01 is actuator 1, actuators 2 and 3 numbered clockwise").
      Since ``a_{j+1} − a_j = r_{j+1} − r_j``, ``L_j = ‖r_{j+1} − r_j‖``.
    * Joint variables: ``n̂₂ = Q k``, ``Q = R_x(θ) R_y(φ)`` (active rotations), so
      ``n̂₂ = [sin φ, −sin θ cos φ, cos θ cos φ]``.  The thesis's text (positive φ moves
      the tip toward −x) suggests passive matrices, ``n̂₂ = [−sin φ, sin θ cos φ, cos θ
      cos φ]``; this module uses the active convention throughout.  ``a = ‖k + n̂₂‖ =
      2 n̂₁z``, ``n̂₁ = (k + n̂₂)/a`` (actuator-plane normal), translation
      ``d = (l/2)(k + n̂₂) = (l a/2) n̂₁``; the actuator plane passes through ``d/2``.
    * The top nodes are the base nodes mirrored through the actuator plane,
      ``x' = (I − 2 n̂₁n̂₁ᵀ) x + d``: the top centroid is ``d`` and its normal ``n̂₂``.  The
      true top-frame orientation is that mirror composed with the reflection ``z → −z``
      (a rotation with zero twist about the tilt axis), which equals ``Q`` only up to a
      second-order twist about ``n̂₂``; ``Q`` is the equivalent-chain model's choice.

Performance: the ``_``-prefixed kernels take float arrays of shape ``(..., 3)`` and do no
checks; the public functions check their arguments (:class:`ParameterError`) and call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from systems.common.validation import ParameterError, as_finite_points

__all__ = [
    "ModuleGeometry", "TRUSSARM_II", "NODE_NAMES", "MEMBERS", "MEMBER_KINDS",
    "ACTUATOR_MEMBERS", "actuator_lengths", "actuator_extensions", "petal_angles",
    "module_nodes", "module_from_actuators", "actuator_jacobian", "home_configuration",
]

_NEXT = np.array([1, 2, 0])   # index j+1 (mod 3)
_NEXT2 = np.array([2, 0, 1])  # index j+2 (mod 3)
_EDGE_AZIMUTH = np.deg2rad([60.0, -60.0, 180.0])
_EX, _EY = np.cos(_EDGE_AZIMUTH), np.sin(_EDGE_AZIMUTH)      # êᵢ, xy components
_E3 = np.stack([_EX, _EY, np.zeros(3)], axis=1)              # êᵢ as rows, (3, 3)
_VERTEX_AZIMUTH = np.deg2rad([0.0, -120.0, -240.0])
_U3 = np.stack([np.cos(_VERTEX_AZIMUTH), np.sin(_VERTEX_AZIMUTH), np.zeros(3)], axis=1)
_K = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ModuleGeometry:
    """Geometric constants of a Trussarm module (metres).

    Defaults: Trussarm Mark II, thesis eqs. (3.44)–(3.47) (``h1`` = 29.14 cm, ``lm`` =
    27.33 cm, ``δ1`` = 0.95 cm, ``δ2`` = 4.83 cm) and section 2.2 (actuators 38.8 cm at
    zero extension, ±7.62 cm stroke: 31.2–46.4 cm); these are the specification's
    "calibrated" values, with which the model reproduces the thesis's stack heights.
    """

    h1: float = 0.2914            # base/top triangle side
    lm: float = 0.2733            # petal side
    delta1: float = 0.0095        # petal hinge axis above the base plane
    delta2: float = 0.0483        # actuator-plane offset from the petal apexes
    actuator_base: float = 0.388  # actuator length at zero extension
    stroke: float = 0.0762        # ± extension limit

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                x = float(value)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f.name, f"expected a number, got {value!r}") from exc
            if not (math.isfinite(x) and x > 0.0):
                raise ParameterError(f.name, f"expected a finite length > 0 m, got {x!r}")
            object.__setattr__(self, f.name, x)
        if self.lm <= self.h1 / 2:
            raise ParameterError("lm", f"expected lm > h1/2 = {self.h1 / 2:g} m, got {self.lm:g}")
        if self.stroke >= self.actuator_base:
            raise ParameterError("stroke", f"expected stroke < actuator_base "
                                 f"= {self.actuator_base:g} m, got {self.stroke:g}")

    @property
    def petal_height(self) -> float:
        """``h_p = √(lm² − (h1/2)²)``: apex of a petal above its hinge axis (0.23122 m)."""
        return math.sqrt(self.lm ** 2 - (self.h1 / 2) ** 2)

    @property
    def circumradius(self) -> float:
        """``h1/√3``: distance of a base (or top) vertex from the triangle's centroid."""
        return self.h1 / math.sqrt(3.0)

    @property
    def inradius(self) -> float:
        """``h1/(2√3)``: distance of a base-edge midpoint ``cᵢ`` from the centroid."""
        return self.h1 / (2.0 * math.sqrt(3.0))

    @property
    def min_length(self) -> float:
        """Shortest actuator, ``actuator_base − stroke`` (0.3118 m)."""
        return self.actuator_base - self.stroke

    @property
    def max_length(self) -> float:
        """Longest actuator, ``actuator_base + stroke`` (0.4642 m)."""
        return self.actuator_base + self.stroke


TRUSSARM_II = ModuleGeometry()


def _members():
    """Struts of the module as (node, node) pairs, with their kinds (see NODE_NAMES)."""
    b0, h0, r, a, s, h1, b1 = (list(range(3 * g, 3 * g + 3)) for g in range(7))
    pairs, kinds = [], []

    def add(kind, items):
        pairs.extend(items)
        kinds.extend([kind] * len(items))

    add("base", [(b0[i], b0[(i + 1) % 3]) for i in range(3)])
    add("post", [(b0[i], h0[i]) for i in range(3)])
    add("petal", [(r[i], h0[j]) for i in range(3) for j in ((i - 1) % 3, i)])
    add("offset", [(r[i], a[i]) for i in range(3)])
    add("actuator", [(a[j], a[(j + 1) % 3]) for j in range(3)])
    add("offset", [(a[i], s[i]) for i in range(3)])
    add("petal", [(s[i], h1[j]) for i in range(3) for j in ((i - 1) % 3, i)])
    add("post", [(h1[i], b1[i]) for i in range(3)])
    add("top", [(b1[i], b1[(i + 1) % 3]) for i in range(3)])
    return tuple(pairs), tuple(kinds)


#: Node names of :func:`module_nodes`, in order (index = 3·group + i − 1): base vertices
#: ``b0_i``; hinge-axis ends ``h0_i = b0_i + δ1 k``; petal apexes ``r_i``; actuator-plane
#: nodes ``a_i = r_i + δ2 n̂₁``; top petal apexes ``s_i = r_i + 2δ2 n̂₁``; top hinge-axis
#: ends ``h1_i``; top vertices ``b1_i`` (the last three groups mirror the first three).
NODE_NAMES = tuple(f"{group}_{i}" for group in ("b0", "h0", "r", "a", "s", "h1", "b1")
                   for i in (1, 2, 3))
#: Struts as node-index pairs: base triangle (h1), posts (δ1), petal sides (lm), offsets
#: (δ2), the actuators, then the mirrored top half; MEMBER_KINDS names each one.
MEMBERS, MEMBER_KINDS = _members()
#: Indices into MEMBERS of actuators 1, 2, 3 (actuator j joins a_j and a_{j+1}).
ACTUATOR_MEMBERS = tuple(k for k, kind in enumerate(MEMBER_KINDS) if kind == "actuator")


# ----------------------------------------------------------------------------- kernels

def _petal_state(q, g: ModuleGeometry):
    """Petal angles by the petal-angle method and the actuator-plane normal.

    With ``pᵢ = êᵢ·n̂₁`` the petal equations ``(rᵢ + δ2 n̂₁ − d/2)·n̂₁ = 0`` read
    ``fᵢ cos γᵢ + gᵢ sin γᵢ = hᵢ``, ``fᵢ = h_p pᵢ``, ``gᵢ = h_p n̂₁z``,
    ``hᵢ = l a/4 − δ2 − h1/(2√3) pᵢ − δ1 n̂₁z``; the root near 53° is
    ``γᵢ = atan2(gᵢ, fᵢ) − acos(hᵢ/√(fᵢ² + gᵢ²))`` (NaN where ``|hᵢ| > √(fᵢ² + gᵢ²)``:
    the module cannot assemble).  Returns ``(γ, n̂₁ (x, y, z), p, a)``.
    """
    th, ph, l = q[..., 0], q[..., 1], q[..., 2]
    ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    a = np.sqrt(2.0 * (1.0 + ct * cp))
    n1x, n1y, n1z = sp / a, -st * cp / a, (1.0 + ct * cp) / a
    p = n1x[..., None] * _EX + n1y[..., None] * _EY
    nz = n1z[..., None]
    rhs = (0.25 * l * a - g.delta2 - g.delta1 * n1z)[..., None] - g.inradius * p
    ratio = rhs / (g.petal_height * np.sqrt(p * p + nz * nz))
    ratio = np.where(np.abs(ratio) <= 1.0, ratio, np.nan)
    gamma = np.arctan2(nz, p) - np.arccos(ratio)
    return gamma, (n1x, n1y, n1z), p, a


def _lengths_from_angles(gamma, g: ModuleGeometry):
    """``L_j = ‖r_{j+1} − r_j‖``; with ``ê_j·ê_{j+1} = −½``, ``L_j² = R_j² + R_{j+1}² +
    R_j R_{j+1} + (z_{j+1} − z_j)²`` where ``R = h1/(2√3) + h_p cos γ`` is a petal apex's
    distance from the module axis and ``z = h_p sin γ`` its height (δ1 cancels)."""
    R = g.inradius + g.petal_height * np.cos(gamma)
    z = g.petal_height * np.sin(gamma)
    R1, dz = R[..., _NEXT], z[..., _NEXT] - z
    return np.sqrt(R * R + R1 * R1 + R * R1 + dz * dz)


def _actuator_lengths(q, g: ModuleGeometry = TRUSSARM_II):
    """Unchecked :func:`actuator_lengths`: ``q`` a float array ``(..., 3)``."""
    return _lengths_from_angles(_petal_state(q, g)[0], g)


def _actuator_jacobian(q, g: ModuleGeometry = TRUSSARM_II):
    """Unchecked :func:`actuator_jacobian`.

    Implicit differentiation of ``Hᵢ = rᵢ(γᵢ)·m + δ2 a − l a²/4 = 0`` (the petal equation
    times ``a``, ``m = k + n̂₂ = [sφ, −sθcφ, 1 + cθcφ]``, ``a² = 2(1 + cθcφ)``) gives
    ``∂γᵢ/∂q = −(∂Hᵢ/∂q)/(∂Hᵢ/∂γᵢ)``; then ``∂L_j/∂q = (∂(L_j²)/∂γ_j ∂γ_j/∂q +
    ∂(L_j²)/∂γ_{j+1} ∂γ_{j+1}/∂q)/(2 L_j)``.
    """
    gamma, (_, _, n1z), p, a = _petal_state(q, g)
    th, ph, l = q[..., 0], q[..., 1], q[..., 2]
    ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    hp = g.petal_height
    cg, sg = np.cos(gamma), np.sin(gamma)
    R, z = g.inradius + hp * cg, g.delta1 + hp * sg

    def ex(v):  # one value per module → one per petal
        return v[..., None]

    h_gamma = hp * ex(a) * (-sg * p + cg * ex(n1z))
    da2_th, da2_ph = -2.0 * st * cp, -2.0 * ct * sp
    h_th = (R * ex(-ct * cp) * _EY + z * ex(-st * cp)
            + ex(g.delta2 * da2_th / (2.0 * a) - 0.25 * l * da2_th))
    h_ph = (R * (ex(cp) * _EX + ex(st * sp) * _EY) + z * ex(-ct * sp)
            + ex(g.delta2 * da2_ph / (2.0 * a) - 0.25 * l * da2_ph))
    h_l = np.broadcast_to(ex(-0.25 * a * a), R.shape)
    dgamma = -np.stack([h_th, h_ph, h_l], axis=-1) / h_gamma[..., None]  # (..., i, k)
    R1, z1, cg1, sg1 = R[..., _NEXT], z[..., _NEXT], cg[..., _NEXT], sg[..., _NEXT]
    dz = z1 - z
    L = np.sqrt(R * R + R1 * R1 + R * R1 + dz * dz)
    A = -(2.0 * R + R1) * hp * sg - 2.0 * dz * hp * cg      # ∂(L_j²)/∂γ_j
    B = -(2.0 * R1 + R) * hp * sg1 + 2.0 * dz * hp * cg1    # ∂(L_j²)/∂γ_{j+1}
    return (A[..., None] * dgamma + B[..., None] * dgamma[..., _NEXT, :]) / (2.0 * L[..., None])


def _home_length(g: ModuleGeometry) -> float:
    """``l₀``: untilted, all ``L = actuator_base``: ``cos γ₀ = (L/√3 − h1/(2√3))/h_p``,
    ``l₀ = 2(δ1 + h_p sin γ₀ + δ2)`` (the plane through ``d/2`` is ``δ2`` above the apexes)."""
    c = (g.actuator_base / math.sqrt(3.0) - g.inradius) / g.petal_height
    if not 0.0 <= c <= 1.0:
        raise ParameterError("geometry.actuator_base", "the module cannot assemble untilted "
                             f"with all actuators {g.actuator_base:g} m long")
    return 2.0 * (g.delta1 + g.petal_height * math.sqrt(1.0 - c * c) + g.delta2)


def _module_from_actuators(L, g, gamma0, tol, max_iterations):
    """Unchecked :func:`module_from_actuators` from starting petal angles ``gamma0``.

    Works on the petal/actuator index as the leading axis (``(3, ...)``), so that the
    sums and products over the three petals are element-wise operations.
    """
    hp, c = g.petal_height, g.inradius
    Lt = np.moveaxis(L, -1, 0)
    L2, gamma = Lt * Lt, np.moveaxis(gamma0, -1, 0).copy()
    done = np.zeros(L.shape[:-1], dtype=bool)
    for iteration in range(max_iterations + 1):
        cg, sg = np.cos(gamma), np.sin(gamma)
        R, z = c + hp * cg, hp * sg
        R1, dz = R[_NEXT], z[_NEXT] - z
        F = R * R + R1 * R1 + R * R1 + dz * dz - L2        # L_j(γ)² − L_j²
        small = np.abs(F) <= (2.0 * tol) * Lt               # |L_j(γ) − L_j| ≲ tol
        done |= small[0] & small[1] & small[2]
        if iteration == max_iterations or done.all():
            break
        A = -hp * ((2.0 * R + R1) * sg + 2.0 * dz * cg)            # ∂(L_j²)/∂γ_j
        B = hp * (2.0 * dz * cg[_NEXT] - (2.0 * R1 + R) * sg[_NEXT])  # ∂(L_j²)/∂γ_{j+1}
        # Newton step of the cyclic system A_j x_j + B_j x_{j+1} = −F_j, in closed form
        det = A[0] * A[1] * A[2] + B[0] * B[1] * B[2]
        ok = (np.abs(det) > 1e-30) & ~done
        A1, A2 = A[_NEXT], A[_NEXT2]
        x = (B * A2 * F[_NEXT] - F * A1 * A2 - B * B[_NEXT] * F[_NEXT2]) / np.where(ok, det, 1.0)
        gamma += np.where(ok, np.clip(x, -0.3, 0.3), 0.0)
    # actuator-plane normal and the joint variables from the petal apexes rᵢ
    with np.errstate(divide="ignore", invalid="ignore"):  # only non-converged entries
        cg, sg = np.cos(gamma), np.sin(gamma)
        R = c + hp * cg
        shape = (3,) + (1,) * (R.ndim - 1)
        rx, ry, rz = R * _EX.reshape(shape), R * _EY.reshape(shape), g.delta1 + hp * sg
        ux, uy, uz = rx[1] - rx[0], ry[1] - ry[0], rz[1] - rz[0]
        vx, vy, vz = rx[2] - rx[0], ry[2] - ry[0], rz[2] - rz[0]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        scale = np.sign(nz) / np.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx * scale, ny * scale, nz * scale          # n̂₁ with n̂₁z > 0
        half_d = (rx * nx + ry * ny + rz * nz).mean(axis=0) + g.delta2  # ‖d‖/2 = rᵢ·n̂₁ + δ2
        n2x, n2y, n2z = 2.0 * nz * nx, 2.0 * nz * ny, 2.0 * nz * nz - 1.0  # n̂₂ = 2n̂₁z n̂₁ − k
        q = np.stack([np.arctan2(-n2y, n2z), np.arcsin(np.clip(n2x, -1.0, 1.0)),
                      2.0 * half_d / nz], axis=-1)                       # l = 2‖d‖/a, a = 2n̂₁z
        # the inverse kinematics' root has ∂(rᵢ·n̂₁)/∂γᵢ = h_p(−sin γᵢ êᵢ·n̂₁ + cos γᵢ n̂₁z) > 0
        branch = cg * nz - sg * (_EX.reshape(shape) * nx + _EY.reshape(shape) * ny) > 0.0
        converged = done & branch[0] & branch[1] & branch[2] & (n2z > 0.0) & (q[..., 2] > 0.0)
        converged &= np.isfinite(q).all(axis=-1)
    return np.where(converged[..., None], q, np.nan), converged


# ----------------------------------------------------------------------- public API

def check_geometry(geometry) -> ModuleGeometry:
    """``geometry`` if it is a :class:`ModuleGeometry`, else a ``ParameterError``."""
    if not isinstance(geometry, ModuleGeometry):
        raise ParameterError("geometry", "expected a systems.trussarm.geometry."
                                         f"ModuleGeometry, got {geometry!r}")
    return geometry


def _as_triples(name: str, value) -> np.ndarray:
    return as_finite_points(name, value, 3)


def _check_q(q, name: str = "q") -> np.ndarray:
    q = _as_triples(name, q)
    if q.size and np.max(np.abs(q[..., :2])) >= 0.5 * math.pi:
        raise ParameterError(name, "expected |θ| < π/2 and |φ| < π/2 (q[..., 0:2], rad)")
    if q.size and np.min(q[..., 2]) <= 0.0:
        raise ParameterError(name, "expected a module length l > 0 m (q[..., 2])")
    return q


def actuator_lengths(q, geometry: ModuleGeometry = TRUSSARM_II) -> np.ndarray:
    """Actuator lengths ``(..., 3)`` (m) of modules at ``q = (θ, φ, l)`` ``(..., 3)``
    (inverse kinematics, petal-angle method, thesis 3.2.1); NaN where the module cannot
    assemble."""
    return _actuator_lengths(_check_q(q), check_geometry(geometry))


def actuator_extensions(q, geometry: ModuleGeometry = TRUSSARM_II) -> np.ndarray:
    """Actuator extensions ``k_j = L_j − actuator_base`` ``(..., 3)`` (m)."""
    g = check_geometry(geometry)
    return _actuator_lengths(_check_q(q), g) - g.actuator_base


def petal_angles(q, geometry: ModuleGeometry = TRUSSARM_II) -> np.ndarray:
    """Petal angles ``γ`` ``(..., 3)`` (rad, from the base plane) at ``q``."""
    return _petal_state(_check_q(q), check_geometry(geometry))[0]


def module_nodes(q, geometry: ModuleGeometry = TRUSSARM_II) -> np.ndarray:
    """Every node of the module ``(..., 21, 3)`` (m, base frame), ordered as NODE_NAMES."""
    g = check_geometry(geometry)
    q = _check_q(q)
    gamma, (n1x, n1y, n1z), _, a = _petal_state(q, g)
    n1 = np.stack([n1x, n1y, n1z], axis=-1)[..., None, :]
    r = (g.inradius + g.petal_height * np.cos(gamma))[..., None] * _E3
    r[..., 2] = g.delta1 + g.petal_height * np.sin(gamma)
    b0 = np.broadcast_to(g.circumradius * _U3, r.shape)
    h0 = b0 + g.delta1 * _K
    d = 0.5 * (q[..., 2] * a)[..., None, None] * n1

    def mirror(x):
        return x - 2.0 * np.sum(x * n1, axis=-1, keepdims=True) * n1 + d

    return np.concatenate([b0, h0, r, r + g.delta2 * n1, r + 2.0 * g.delta2 * n1,
                           mirror(h0), mirror(b0)], axis=-2)


def module_from_actuators(lengths, geometry: ModuleGeometry = TRUSSARM_II, q_guess=None,
                          tol: float = 1e-12, max_iterations: int = 50):
    """Forward kinematics: ``(q (..., 3), converged (...,))`` from actuator lengths (m).

    Newton's method on the three distance equations ``‖r_{j+1}(γ) − r_j(γ)‖² = L_j²``
    (cyclic Jacobian, solved in closed form; steps limited to 0.3 rad), started from
    the petal angles of ``q_guess`` or else from the untilted module with the mean
    length; converged when every ``|L_j(γ) − L_j| ≲ tol`` (m).  Then (thesis 3.2.2)
    ``n̂₁ ∝ (r₂ − r₁) × (r₃ − r₁)`` with ``n̂₁z > 0``, ``‖d‖ = 2(rᵢ·n̂₁ + δ2)``,
    ``n̂₂ = 2 n̂₁z n̂₁ − k``, ``θ = atan2(−n̂₂y, n̂₂z)``, ``φ = asin n̂₂x``, ``l = 2‖d‖/a``.
    Entries that do not converge, or converge to a branch the inverse kinematics would not
    choose (a petal folded past the actuator-plane normal, ``n̂₂z ≤ 0``), have
    ``converged = False`` and ``q = NaN``; no exception is raised for them.
    """
    g = check_geometry(geometry)
    L = _as_triples("lengths", lengths)
    if L.size and np.min(L) <= 0.0:
        raise ParameterError("lengths", "expected actuator lengths > 0 m")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0.0):
        raise ParameterError("tol", f"expected a finite tolerance > 0 m, got {tol!r}")
    if not (isinstance(max_iterations, (int, np.integer)) and max_iterations >= 1):
        raise ParameterError("max_iterations", f"expected an integer >= 1, got {max_iterations!r}")
    cos0 = (np.mean(L, axis=-1, keepdims=True) / math.sqrt(3.0) - g.inradius) / g.petal_height
    gamma0 = np.broadcast_to(np.arccos(np.clip(cos0, -0.5, 0.95)), L.shape)
    if q_guess is not None:
        guess = _petal_state(_check_q(q_guess, "q_guess"), g)[0]
        try:
            guess = np.broadcast_to(guess, L.shape)
        except ValueError as exc:
            raise ParameterError("q_guess", f"shape {guess.shape} does not broadcast to "
                                 f"the lengths' {L.shape}") from exc
        gamma0 = np.where(np.isfinite(guess), guess, gamma0)
    q, converged = _module_from_actuators(L, g, np.array(gamma0), float(tol), int(max_iterations))
    return q, converged[()]


def actuator_jacobian(q, geometry: ModuleGeometry = TRUSSARM_II) -> np.ndarray:
    """``∂L/∂q`` ``(..., 3, 3)`` (rows: actuators; columns: θ, φ in rad, l in m)."""
    return _actuator_jacobian(_check_q(q), check_geometry(geometry))


def home_configuration(geometry: ModuleGeometry = TRUSSARM_II) -> np.ndarray:
    """``(0, 0, l₀)``: the untilted module with every actuator at zero extension
    (``l₀`` ≈ 0.4838 m for Trussarm II, four modules ≈ 1.935 m; thesis 1.9345 m)."""
    return np.array([0.0, 0.0, _home_length(check_geometry(geometry))])
