"""Trussarm performance measures (Lee 2000, chapter 5): workspace by the extension and
sweeping methods, the boundary approximation, controllable workspace versus the reach
hierarchy, dexterity, actuator-limited tip speed.

Every check is an identity or a bound of the maths (agreement with the one-at-a-time
forward kinematics, reach bounds, symmetry, singular-value identities, the speed's binding
actuator); the only numbers taken from elsewhere are the thesis's actuator speed limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from systems.trussarm import chain, measures, redundancy
from systems.trussarm import geometry as geo
from systems.trussarm.geometry import TRUSSARM_II
from systems.trussarm.measures import (
    Boundary, boundary_from_points, dexterity, extension_workspace, module_settings,
    postures, reach_hierarchy, spread_subsample, sweep_workspace, tip_speed, workspace_loop)
from systems.common.validation import ParameterError

ZERO = (0.0, 0.0, 0.0)
L_MAX = redundancy.max_module_length(TRUSSARM_II)   # every actuator at its shortest


@pytest.fixture(scope="module")
def full():
    return extension_workspace(4, ZERO)


@pytest.fixture(scope="module")
def section():
    return extension_workspace(4, ZERO, plane="xz")


@pytest.fixture(scope="module")
def swept():
    return sweep_workspace(4, ZERO)


# ----------------------------------------------------------------------------- extension method

def test_module_settings_are_the_actuator_grid():
    s = module_settings(3)
    assert s.count == 27
    k = geo.actuator_extensions(s.q, TRUSSARM_II)      # round trip through the module IK
    np.testing.assert_allclose(k, s.extensions, atol=1e-10)
    assert set(np.unique(s.extensions)) == {-TRUSSARM_II.stroke, 0.0, TRUSSARM_II.stroke}
    Q = chain.module_rotation(s.q[:, 0], s.q[:, 1])
    np.testing.assert_allclose(s.position, 0.5 * s.q[:, 2:3] * (chain.K + Q[:, :, 2]),
                               atol=1e-15)


@pytest.mark.parametrize("modules, tool, plane", [(2, ZERO, None),
                                                  (2, chain.PEN_TOOL, None),
                                                  (3, ZERO, "xz")])
def test_vectorised_equals_loop_in_full(modules, tool, plane):
    vec = extension_workspace(modules, tool, plane=plane)
    loop = workspace_loop(modules, tool, plane=plane)
    assert vec.points.shape == loop.shape == ((9 if plane else 27) ** modules, 3)
    np.testing.assert_allclose(vec.points, loop, rtol=0, atol=1e-12)


def test_vectorised_equals_loop_on_a_random_subset_of_four_modules(full):
    assert full.points.shape == (3 ** 12, 3)
    idx = np.random.default_rng(7).choice(len(full.points), 300, replace=False)
    np.testing.assert_allclose(workspace_loop(4, ZERO, indices=idx), full.points[idx],
                               rtol=0, atol=1e-12)
    # the configurations the workspace reports give its points under the chain's FK
    x, _ = chain.forward_kinematics(full.configurations(idx), ZERO)
    np.testing.assert_allclose(x, full.points[idx], atol=1e-12)
    k = full.extensions(idx).reshape(-1, 4, 3)
    np.testing.assert_allclose(geo.actuator_extensions(full.configurations(idx).reshape(-1, 4, 3)),
                               k, atol=1e-10)


def test_home_tip_is_in_the_set(full):
    home = np.tile(geo.home_configuration(), 4)
    x, _ = chain.forward_kinematics(home, ZERO)
    assert np.min(np.linalg.norm(full.points - x, axis=1)) < 1e-12
    j = np.ravel_multi_index((13, 13, 13, 13), (27,) * 4)   # every actuator at 0
    np.testing.assert_allclose(full.points[j], x, atol=1e-12)
    assert np.all(full.extensions(j) == 0.0)


def test_every_point_within_n_times_the_longest_module(full):
    d = np.linalg.norm(full.points, axis=1)
    assert np.all(d <= 4 * L_MAX + 1e-12)
    # attained by the straight arm with every actuator at its shortest (k = −stroke)
    assert abs(d.max() - 4 * L_MAX) < 1e-12
    assert np.all(np.isfinite(full.points))


def test_xz_section_lies_in_y0_and_is_a_subset_of_the_full_set(full, section):
    assert section.points.shape == (9 ** 4, 3)
    xz = module_settings(3, "xz")
    # the symmetric triples (a, b, b) bend the module in its xz-plane: θ = 0
    q, ok = geo.module_from_actuators(xz.extensions + TRUSSARM_II.actuator_base)
    assert np.all(ok) and np.max(np.abs(q[:, 0])) < 1e-12
    np.testing.assert_array_equal(xz.extensions[:, 1], xz.extensions[:, 2])
    assert np.max(np.abs(section.points[:, 1])) < 1e-12
    # map each section setting to its triple among the 27 and compare the points
    full_settings = module_settings(3)
    lookup = {tuple(e): i for i, e in enumerate(full_settings.extensions)}
    per_module = np.array([lookup[tuple(e)] for e in xz.extensions])
    sec_idx = np.arange(len(section.points))
    full_idx = np.ravel_multi_index(tuple(per_module[section.settings(sec_idx)].T), (27,) * 4)
    np.testing.assert_allclose(full.points[full_idx], section.points, atol=1e-12)
    np.testing.assert_array_equal(full.extensions(full_idx), section.extensions(sec_idx))


# ----------------------------------------------------------------------------- boundary

def test_boundary_of_an_annular_sector():
    a, r = np.meshgrid(np.radians(np.linspace(-30, 30, 121)), np.linspace(1.0, 2.0, 21))
    pts = np.stack([r * np.sin(a), 0 * r, r * np.cos(a)], axis=-1).reshape(-1, 3)
    b = boundary_from_points(pts, bins=30)
    assert b.contains(pts).all()

    def at(angle_deg, radius, y=0.0):
        t = math.radians(angle_deg)
        return np.array([radius * math.sin(t), y, radius * math.cos(t)])

    assert b.contains(np.array([at(0, 1.5), at(29, 1.01), at(-29, 1.99)])).all()
    assert not b.contains(np.array([at(0, 2.05), at(0, 0.95), at(30.5, 1.5), at(-30.5, 1.5),
                                    at(180, 1.5), at(0, 1.5, y=1e-3)])).any()
    assert b.margin(at(0, 1.5)) > b.margin(at(0, 1.9)) > 0 > b.margin(at(0, 2.05))


def test_boundary_of_the_workspace(section, swept):
    b = boundary_from_points(section.points)
    assert b.contains(section.points).all()
    rng = np.random.default_rng(3)
    ang = rng.uniform(-np.pi, np.pi, 500)
    rad = 4 * L_MAX * rng.uniform(1.0 + 1e-6, 1.5, 500)
    far = np.stack([rad * np.sin(ang), 0 * rad, rad * np.cos(ang)], axis=-1)
    assert not b.contains(far).any()
    assert not swept.boundary(4).contains(far).any()
    # W₁ of the sweep holds every section point (they are added to its points) and the
    # swept boundaries grow with the chain: the reach of m modules is at most m·l_max
    assert swept.boundary(4).contains(section.points).all()
    for m in range(1, 5):
        assert np.nanmax(swept.boundary(m).r_max) <= m * L_MAX + 1e-12


def test_sweep_contains_a_finer_extension_of_two_modules():
    """The sweep carries only boundary points; it must still enclose the region."""
    sw = sweep_workspace(2, ZERO, with_extension=False)
    fine = extension_workspace(2, ZERO, levels=7, plane="xz").points   # 49² points
    inside = sw.boundary(2).contains(fine, tolerance=1e-3)
    assert inside.mean() > 0.99


# ------------------------------------------------------------------ controllable vs hierarchy

def test_spread_subsample_is_deterministic_and_distinct(section):
    a = spread_subsample(section.points, 40)
    b = spread_subsample(section.points, 40)
    np.testing.assert_array_equal(a, b)
    pts = section.points[a]
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts))
    assert d.min() > 1e-6


def test_reach_hierarchy_beats_the_plain_controllable_workspace(swept):
    """The issue's done-when: on the same goals, the reach hierarchy reaches more of the
    xz-section than the limited inverse kinematics.  The 24 goals are the first of the
    farthest-point subsample, mostly near the edge of the workspace, where the inverse
    kinematics fails most; the paired difference was about three of its standard errors
    when this was written, and the assertion asks for more than one."""
    result = measures.section_reach(samples=24, workspace=swept)
    ctrl, hier = result.controllable, result.hierarchy
    assert ctrl.samples == hier.samples == 24
    assert hier.fraction > ctrl.fraction
    assert result.difference > result.difference_error > 0
    assert 0.0 < ctrl.standard_error and hier.standard_error < 0.5
    task = chain.Task(modules=4, tool=ZERO)
    for method in (ctrl, hier):
        q = method.q[method.success]
        x, _ = chain.forward_kinematics(q, ZERO)
        np.testing.assert_allclose(x, method.points[method.success], atol=1e-8)
        k = geo.actuator_extensions(q.reshape(-1, 4, 3))
        assert np.all(np.abs(k) <= TRUSSARM_II.stroke + 1e-9)
        assert task.p == q.shape[1]


def test_reach_hierarchy_with_a_tool_and_unreachable_goals():
    tool = (0.05, 0.0, 0.03)
    sw = sweep_workspace(2, tool)
    pts = extension_workspace(2, tool, plane="xz").points
    for x in pts[::7]:
        r = reach_hierarchy(x, sw)
        assert r.success, r
        y, _ = chain.forward_kinematics(r.q, tool)
        assert np.linalg.norm(y - x) < 1e-8
    far = reach_hierarchy((0.0, 0.0, 5.0), sw)
    off_plane = reach_hierarchy((0.0, 0.3, 0.9), sw)
    assert (far.status, off_plane.status) == ("outside", "outside")
    assert not far.success and np.isnan(far.q).all()
    ctrl = measures.controllable_workspace([(0.0, 0.0, 5.0)], chain.Task(modules=2, tool=tool))
    assert ctrl.successes == 0


# ----------------------------------------------------------------------------- dexterity

def test_dexterity_identities():
    rng = np.random.default_rng(11)
    q = np.tile(geo.home_configuration(), (50, 4)) + rng.uniform(-0.3, 0.3, (50, 12)) * \
        np.tile([1.0, 1.0, 0.1], 4)
    d = dexterity(q, chain.PEN_TOOL)
    np.testing.assert_allclose(d.manipulability, np.prod(d.singular_values, axis=-1),
                               rtol=1e-9)
    assert np.all(d.condition >= 1.0)
    np.testing.assert_allclose(d.condition, d.sigma_max / d.sigma_min, rtol=1e-12)
    one = dexterity(q[3], chain.PEN_TOOL)
    assert one.manipulability == pytest.approx(d.manipulability[3], rel=1e-12)
    J = chain.position_jacobian(q[3], chain.PEN_TOOL)
    assert one.sigma_min == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-12)
    home = dexterity(np.tile(geo.home_configuration(), 4))
    assert home.joint_range == pytest.approx(0.0, abs=1e-18)


@pytest.mark.parametrize("make", [measures.curve_trajectory, measures.line_trajectory])
def test_joint_trajectories(make):
    kappa, q = make(21)
    d = dexterity(q)
    s = TRUSSARM_II.stroke
    # every actuator at ±κ: Σ (k/(2s))² = 12 (κ/(2s))²
    np.testing.assert_allclose(d.joint_range, 12 * (kappa / (2 * s)) ** 2, atol=1e-12)
    x, _ = chain.forward_kinematics(q, ZERO)
    assert np.max(np.abs(x[:, 1])) < 1e-12                 # both stay in the xz-plane
    if make is measures.line_trajectory:
        assert np.max(np.abs(x[:, 0])) < 1e-12
        assert np.all(np.diff(x[:, 2]) < 0)                # longer actuators, shorter arm
    np.testing.assert_allclose(d.manipulability, np.prod(d.singular_values, axis=-1),
                               rtol=1e-9)


def test_four_postures_at_the_same_tip():
    ps = postures()
    assert len(ps) == 4
    for p in ps:
        x, _ = chain.forward_kinematics(p.q, ZERO)
        np.testing.assert_allclose(x, measures.POSTURE_TIP, atol=1e-6)
        k = geo.actuator_extensions(p.q.reshape(4, 3))
        assert np.all(np.abs(k) <= TRUSSARM_II.stroke)
    for i in range(4):
        for j in range(i):
            assert np.max(np.abs(ps[i].q - ps[j].q)) > 1e-3
    d = dexterity(np.stack([p.q for p in ps]))
    assert np.all(d.condition >= 1.0) and np.all(d.manipulability > 0)


# ----------------------------------------------------------------------------- speed

def test_actuator_speed_limits_from_the_encoders():
    v = measures.actuator_speed_limits()
    # thesis 5.4.1 / notes: 1.35, 2.63, 2.12, 1.41 cm/s
    np.testing.assert_allclose(v[::3] * 100, [1.35, 2.63, 2.12, 1.41], atol=0.005)
    assert np.all(v[0:3] == v[0])


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, -2.0, 0.5)])
def test_tip_speed_binds_exactly_one_actuator(direction):
    task = chain.Task()
    cost = redundancy.QuadraticCost()
    ts = tip_speed(cost.home, direction, task, cost)
    ratio = np.abs(ts.actuator_rates) / ts.limits
    assert ratio[ts.limiting] == pytest.approx(1.0, abs=1e-12)
    assert np.all(ratio <= 1.0 + 1e-12)
    # the rates move the tip at that speed along the direction
    u = np.asarray(direction) / np.linalg.norm(direction)
    J = chain.position_jacobian(cost.home, task.tool)
    np.testing.assert_allclose(J @ ts.joint_rates, ts.speed * u, atol=1e-12)
    Jk = geo.actuator_jacobian(cost.home.reshape(4, 3))
    np.testing.assert_allclose(
        np.einsum("iab,ib->ia", Jk, ts.joint_rates.reshape(4, 3)).ravel(), ts.actuator_rates,
        atol=1e-15)


def test_path_time_is_bounded_by_the_extreme_speeds():
    task = chain.Task()
    cost = redundancy.QuadraticCost()
    a, b = measures.pick_and_place_path(task, cost, "x")
    assert np.linalg.norm(b - a) == pytest.approx(12 * 0.0254)
    home, _ = chain.forward_kinematics(cost.home, task.tool)
    np.testing.assert_allclose((a + b) / 2, home, atol=1e-15)
    pt = measures.path_time(a, b, task, cost, samples=7)
    assert pt.status == "ok" and pt.within_limits.all()
    L = np.linalg.norm(b - a)
    assert L / pt.speeds.max() <= pt.time <= L / pt.speeds.min()
    far = measures.path_time((0, 0, 5.0), (0, 0, 5.3), task, cost, samples=3)
    assert far.status == "unreachable" and far.time == math.inf


# ----------------------------------------------------------------------------- validation

@pytest.mark.parametrize("call, parameter", [
    (lambda: extension_workspace(0), "modules"),
    (lambda: extension_workspace(2, levels=1), "levels"),
    (lambda: extension_workspace(2, plane="yz"), "plane"),
    (lambda: extension_workspace(2, tool=(0, 0)), "tool"),
    (lambda: workspace_loop(2, indices=[10 ** 6]), "indices"),
    (lambda: boundary_from_points(np.zeros((3, 2))), "points"),
    (lambda: boundary_from_points([(0.0, 1.0, 1.0)]), "points"),
    (lambda: sweep_workspace(2, tool=(0.0, 0.1, 0.0)), "tool"),
    (lambda: spread_subsample(np.zeros((5, 3)), 0), "samples"),
    (lambda: reach_hierarchy((0, 0, 1), "not a workspace"), "workspace"),
    (lambda: dexterity(np.zeros(5)), "q"),
    (lambda: tip_speed(np.zeros(12), (0, 0, 0), chain.Task()), "direction"),
    (lambda: measures.actuator_speed_limits(3, counts_per_metre=(1e6, 2e6)), "counts_per_metre"),
    (lambda: postures(tip=(0.1, 0.0, 1.85)), "tip"),
    (lambda: measures.pick_and_place_path(chain.Task(), axis="w"), "axis"),
])
def test_bad_arguments_raise_parameter_error(call, parameter):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == parameter


def test_boundary_is_a_plain_dataclass(swept):
    b = swept.boundary(1)
    assert isinstance(b, Boundary) and b.r_min.shape == (b.bins,)
    assert np.all(np.nan_to_num(b.r_min) <= np.nan_to_num(b.r_max))


def test_boundary_interpolates_towards_the_neighbour_on_the_side_of_the_angle():
    """Bins of different radii (outer radius growing, inner radius shrinking bin by bin):
    within a bin the band follows the straight line towards the neighbour on the side of
    the angle (not the other one), and never inside the bin's own extremes. Expected values
    from the construction (radii per bin), not from the class."""
    bins, span = 10, np.radians(90.0)
    edges = np.linspace(-span / 2, span / 2, bins + 1)
    r_out = 1.0 + 0.1 * np.arange(bins)              # growing outward
    r_in = 0.6 - 0.03 * np.arange(bins)              # shrinking
    pts = []
    for b in range(bins):
        for a in np.linspace(edges[b], edges[b + 1], 9):
            for r in np.linspace(r_in[b], r_out[b], 5):
                pts.append((r * math.sin(a), 0.0, r * math.cos(a)))
    boundary = boundary_from_points(np.array(pts), bins=bins)
    np.testing.assert_allclose(boundary.r_max, r_out, rtol=1e-12)
    np.testing.assert_allclose(boundary.r_min, r_in, rtol=1e-12)
    w = span / bins
    centres = 0.5 * (edges[:-1] + edges[1:])
    for b in range(bins):
        for f in (-0.4, -0.1, 0.1, 0.4):
            a = centres[b] + f * w
            nb = b + 1 if f > 0 else b - 1
            if 0 <= nb < bins:
                up = max(r_out[b], (1 - abs(f)) * r_out[b] + abs(f) * r_out[nb])
                lo = min(r_in[b], (1 - abs(f)) * r_in[b] + abs(f) * r_in[nb])
            else:
                up, lo = r_out[b], r_in[b]
            point = np.array([[math.sin(a), 0.0, math.cos(a)]])
            lower, upper = boundary.band(point)
            assert upper[0] == pytest.approx(up, rel=1e-9), (b, f)
            assert lower[0] == pytest.approx(lo, rel=1e-9), (b, f)
    # at an inner edge the band is continuous from the bin whose neighbour lies further
    # out, and steps to the bin's own extreme on the other side: no point of a bin is ever
    # outside its band
    assert boundary.contains(np.array(pts)).all()
    for b in range(bins - 1):
        eps = 1e-9
        below = boundary.band(np.array([[math.sin(edges[b + 1] - eps), 0.0,
                                         math.cos(edges[b + 1] - eps)]]))[1][0]
        above = boundary.band(np.array([[math.sin(edges[b + 1] + eps), 0.0,
                                         math.cos(edges[b + 1] + eps)]]))[1][0]
        assert below == pytest.approx(0.5 * (r_out[b] + r_out[b + 1]), abs=1e-6)
        assert above == pytest.approx(r_out[b + 1], abs=1e-6)


def test_posture_dexterity_from_an_independent_jacobian():
    """η, σ_min and the condition number at the four postures from a Jacobian of central
    differences of the forward kinematics (step 1e-6 in every joint coordinate), not from
    the chain's analytic one: the same numbers to the differences' accuracy."""
    ps = postures()
    d = dexterity(np.stack([p.q for p in ps]))
    h = 1e-6
    for i, p in enumerate(ps):
        J = np.empty((3, p.q.size))
        for j in range(p.q.size):
            dq = np.zeros(p.q.size)
            dq[j] = h
            xp, _ = chain.forward_kinematics(p.q + dq, ZERO)
            xm, _ = chain.forward_kinematics(p.q - dq, ZERO)
            J[:, j] = (xp - xm) / (2 * h)
        sv = np.linalg.svd(J, compute_uv=False)
        assert d.manipulability[i] == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-6)
        assert d.sigma_min[i] == pytest.approx(sv[-1], rel=1e-6)
        assert d.condition[i] == pytest.approx(sv[0] / sv[-1], rel=1e-6)


# ----------------------------------------------------------------- workspace-fraction readings

def test_two_module_section_counted_by_brute_force():
    """The 9² = 81 in-plane settings of two modules, one at a time: the actuator lengths
    ``(a, b, b)``, each module's forward kinematics, then the chain's; the same point set
    as the broadcast composition of :func:`extension_workspace`."""
    s = TRUSSARM_II.stroke
    levels = (-s, 0.0, s)
    brute = []
    for a1 in levels:
        for b1 in levels:
            for a2 in levels:
                for b2 in levels:
                    q = []
                    for a, b in ((a1, b1), (a2, b2)):
                        qm, ok = geo.module_from_actuators(
                            np.array([a, b, b]) + TRUSSARM_II.actuator_base)
                        assert ok
                        q.append(qm)
                    x, _ = chain.forward_kinematics(np.concatenate(q), ZERO)
                    brute.append(x)
    brute = np.array(brute)
    vec = extension_workspace(2, ZERO, plane="xz").points
    assert brute.shape == vec.shape == (81, 3)
    assert np.abs(brute[:, 1]).max() < 1e-12
    key = lambda p: p[np.lexsort((p[:, 2], p[:, 0]))]   # noqa: E731
    np.testing.assert_allclose(key(brute), key(vec), atol=1e-12)


def _module_two_excess(goals_local, limit):
    """Largest actuator excess beyond ``limit`` (m) of the module-2 solution putting its
    tip (t = 0) at each of ``goals_local (N, 3)`` (module 1's top frame); ``inf`` where no
    module solution exists.  The tip of a module is ``(l/2)(k + n₂)``: its direction
    bisects ``k`` and ``n₂``, so the goal fixes ``n₂ = 2(ĝ·k)ĝ − k`` and
    ``l = ‖g‖/(ĝ·k)``, a unique solution (each checked by the chain's forward kinematics)."""
    norm = np.linalg.norm(goals_local, axis=1)
    n1 = goals_local / norm[:, None]
    n2 = 2.0 * n1[:, 2:3] * n1 - np.array([0.0, 0.0, 1.0])
    q2 = np.stack([np.arctan2(-n2[:, 1], n2[:, 2]), np.arcsin(np.clip(n2[:, 0], -1, 1)),
                   norm / np.where(n1[:, 2] > 0, n1[:, 2], 1.0)], -1)
    valid = (n1[:, 2] > 0) & (n2[:, 2] > 0) \
        & np.all(np.abs(q2[:, :2]) < 0.5 * np.pi - 1e-9, axis=1)
    x2, _ = chain.forward_kinematics(q2[valid], ZERO)
    np.testing.assert_allclose(x2, goals_local[valid], atol=1e-10)
    excess = np.full(len(q2), np.inf)
    with np.errstate(invalid="ignore"):
        excess[valid] = np.max(np.abs(geo.actuator_extensions(q2[valid])), axis=1) - limit
    return np.where(np.isfinite(excess), excess, np.inf)


def _module_one(k1):
    q1, ok = geo.module_from_actuators(k1 + TRUSSARM_II.actuator_base)
    assert ok.all()
    return chain.forward_kinematics(q1, ZERO)


def _brute_force_reach(goals, limit, levels=21, refine=9, best=6, unreachable_margin=2e-3):
    """Per goal, by a dense scan of module 1's three actuators within ``limit`` (all of its
    settings, in and out of the plane): True when a scanned setting puts the goal where
    module 2 reaches it within ``limit``; False (unreachable) when the smallest module-2
    excess over the ``levels³`` grid, and over a ``refine³`` grid spanning the two cells
    around each of its ``best`` nodes, stays above ``unreachable_margin``; None otherwise."""
    v = np.linspace(-limit, limit, levels)
    k1 = np.stack(np.meshgrid(v, v, v, indexing="ij"), -1).reshape(-1, 3)
    r1, Q1 = _module_one(k1)
    h = v[1] - v[0]
    u = np.linspace(-h, h, refine)
    local_grid = np.stack(np.meshgrid(u, u, u, indexing="ij"), -1).reshape(-1, 3)
    out = []
    for goal in np.asarray(goals, float):
        excess = _module_two_excess(np.einsum("aji,aj->ai", Q1, goal - r1), limit)
        if excess.min() <= 1e-9:
            out.append(True)
            continue
        if not np.isfinite(excess).any():
            out.append(False)                  # module 2 reaches it from no scanned setting
            continue
        fine = np.clip((k1[np.argsort(excess)[:best]][:, None] + local_grid).reshape(-1, 3),
                       -limit, limit)
        r1f, Q1f = _module_one(fine)
        low = min(excess.min(), _module_two_excess(np.einsum("aji,aj->ai", Q1f, goal - r1f),
                                                   limit).min())
        out.append(True if low <= 1e-9 else (False if low > unreachable_margin else None))
    return out


@pytest.fixture(scope="module")
def two_module_reach():
    """Two modules, 14 spread goals of the full-stroke extension section; both fractions at
    the stroke and at a 0.05 m limit, with the brute-force answer at each limit."""
    out = {}
    for limit in (TRUSSARM_II.stroke, 0.05):
        r = measures.section_reach(14, 2, limit=limit, branching=1, last_levels=3,
                                   with_extension=False)
        out[limit] = (r, _brute_force_reach(r.goals.points, limit))
    return out


def test_two_module_fractions_never_claim_a_goal_brute_force_rules_out(two_module_reach):
    proven_out = 0
    for limit, (r, brute) in two_module_reach.items():
        assert len(brute) == r.controllable.samples == r.hierarchy.samples == 14
        for method in (r.controllable, r.hierarchy):
            for j in np.flatnonzero(method.success):
                assert brute[j] is not False, (limit, j, method.status[j])
            q = method.q[method.success]
            x, _ = chain.forward_kinematics(q, ZERO)
            np.testing.assert_allclose(x, method.points[method.success], atol=1e-8)
            k = geo.actuator_extensions(q.reshape(-1, 2, 3))
            assert np.all(np.abs(k) <= limit + 1e-9)
        proven_out += sum(b is False for b in brute)
        # the extension goals were generated within the full stroke
        if limit == TRUSSARM_II.stroke:
            assert all(b is True for b in brute)
    assert proven_out > 0          # the 0.05 m limit rules some goals out: not vacuous


def test_a_tighter_limit_lowers_the_controllable_fraction(two_module_reach):
    full, _ = two_module_reach[TRUSSARM_II.stroke]
    tight, brute = two_module_reach[0.05]
    np.testing.assert_array_equal(full.goals.points, tight.goals.points)
    assert (full.limit, tight.limit) == (TRUSSARM_II.stroke, 0.05)
    assert tight.controllable.fraction < full.controllable.fraction
    # at most the goals brute force leaves open can count at the tighter limit
    assert tight.controllable.successes <= sum(b is not False for b in brute)
    assert tight.hierarchy.fraction < full.hierarchy.fraction


def test_the_coarse_single_pass_hierarchy_reaches_fewer_goals_than_the_fine_one():
    """The thesis's coarse workspace model (3 extension settings of the last module, no
    added extension points) leaves out part of each sub-chain's workspace (its boundary
    is that of fewer points), so the single pass discards settings that would have led
    to a solution: a parameter that must change the hierarchy's fraction does."""
    goals = measures.section_goals(3, samples=30).points
    fine = measures.reach_hierarchy_workspace(goals, sweep_workspace(3, ZERO), 21, 4)
    coarse = measures.reach_hierarchy_workspace(
        goals, sweep_workspace(3, ZERO, last_levels=3, with_extension=False), 21, 1)
    assert coarse.successes < fine.successes
    assert np.all(fine.success[coarse.success])     # what the coarse pass reaches, so does the fine


def test_grid_goals_lie_inside_the_swept_section():
    sg = measures.section_goals(2, samples=10, goals="grid", grid_step=0.05)
    sw = sweep_workspace(2, ZERO)
    assert sw.boundary(2).contains(sg.candidates).all()
    spacing = np.diff(np.unique(np.round(sg.candidates[:, 0], 9)))
    np.testing.assert_allclose(spacing, 0.05, atol=1e-9)
    assert len(sg.points) == 10 and np.all(sg.points[:, 1] == 0.0)
    rnd = measures.section_goals(2, samples=10, goals="grid", grid_step=0.05,
                                 sampling="random", seed=3)
    again = measures.section_goals(2, samples=10, goals="grid", grid_step=0.05,
                                   sampling="random", seed=3)
    np.testing.assert_array_equal(rnd.indices, again.indices)
    assert len(np.unique(rnd.indices)) == 10


def test_previous_start_chains_the_solutions(monkeypatch):
    """With ``start="previous"`` the solver starts each goal from the last successful
    solution (``"home"``: always from ``q0``): the starts passed to the solver, recorded."""
    from systems.trussarm import redundancy

    task = chain.Task(modules=2, tool=ZERO)
    points = extension_workspace(2, ZERO, plane="xz").points
    goals = [points[40], points[41], points[42]]
    solve = redundancy.solve_within_limits
    for start in ("previous", "home"):
        seen = []

        def recording(goal, task_, cost, q0, **kw):
            seen.append(None if q0 is None else np.array(q0))
            return solve(goal, task_, cost, q0, **kw)

        monkeypatch.setattr(redundancy, "solve_within_limits", recording)
        r = measures.controllable_workspace(goals, task, start=start)
        monkeypatch.setattr(redundancy, "solve_within_limits", solve)
        assert r.successes == 3 and seen[0] is None
        for k in (1, 2):
            if start == "previous":
                np.testing.assert_array_equal(seen[k], r.q[k - 1])
            else:
                assert seen[k] is None


@pytest.mark.parametrize("call, parameter", [
    (lambda: measures.section_goals(2, goals="lattice"), "goals"),
    (lambda: measures.section_goals(2, sampling="sobol"), "sampling"),
    (lambda: measures.section_goals(2, goals="grid", grid_step=0.0), "grid_step"),
    (lambda: measures.section_goals(2, goals="grid", grid_step=1e-5), "grid_step"),
    (lambda: measures.section_goals(2, seed=-1), "seed"),
    (lambda: measures.section_goals(2, samples=0), "samples"),
    (lambda: measures.limited_geometry(TRUSSARM_II, 0.08), "limit"),
    (lambda: measures.limited_geometry(TRUSSARM_II, -0.01), "limit"),
    (lambda: measures.section_reach(4, 2, limit=0.1), "limit"),
    (lambda: measures.section_reach(4, 2, start="nearest"), "start"),
    (lambda: measures.section_reach(4, 2, with_extension="yes"), "with_extension"),
    (lambda: measures.section_reach(4, 2, last_levels=1), "levels"),
    (lambda: measures.section_reach(4, 2, sweep_levels=1), "levels"),
    (lambda: measures.section_reach(4, 2, bins=0), "bins"),
    (lambda: measures.section_reach(4, 2, search_levels=1), "search_levels"),
    (lambda: measures.section_reach(4, 2, branching=0), "branching"),
    (lambda: measures.section_reach(4, 2, options={"max_stages": 0}), "max_stages"),
    (lambda: measures.section_reach(4, 2, options={"tol": -1.0}), "tol"),
    (lambda: measures.section_reach(4, 2, options={"gamma": 1.0}), "gamma"),
    (lambda: measures.section_reach(4, 2, options={"r_p": 0.0}), "r_p"),
    (lambda: measures.section_reach(4, 2, options={"r_p_max": 0.0}), "r_p_max"),
    (lambda: measures.section_reach(4, 2, options={"max_iterations": 0}), "max_iterations"),
])
def test_workspace_reading_parameters_are_validated(call, parameter):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == parameter
