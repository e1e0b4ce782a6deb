"""Task-augmentation constraints (systems.redundant_clik.constraints): obstacle distances and their rows
against independent formulas, joint-limit conventions, the activation logic, the stacking.

The planar four-link arm is the example of Sciavicco & Siciliano (1987): four 0.3 m links,
each carrying a collision capsule of radius 0.005 m along its axis (urdf/planar_4link.urdf);
the independent distance is the point-to-segment distance of the obstacle's centre to the
link axis minus the two radii, with the link ends from the closed-form kinematics.
"""

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

from diagrams.robots import (
    RobotSource,
    add_robot,
    add_robot_plant,
    example_robot_data_dir,
)
from systems.redundant_clik.constraints import (
    Closest,
    ConstraintManager,
    ConstraintRow,
    JointLimit,
    ObstacleAvoidance,
    ProximityModel,
    add_obstacle,
    extended_system,
)
from systems.common.validation import ParameterError

needs_erd = pytest.mark.skipif(example_robot_data_dir() is None,
                               reason="example-robot-data is not installed")

L = 0.3            # link length (m)
R_LINK = 0.005     # collision capsule radius (m)
R_OBS = 0.005      # obstacle sphere radius (m)
C = np.array([0.7, -0.28, 0.0])                  # the paper's obstacle
Q0 = np.deg2rad([-90.0, 30.0, 90.0, 30.0])       # the paper's initial posture (URDF angles)


def joints(q):
    """Closed-form planar kinematics: the base and the four link ends, (5, 3)."""
    psi = np.cumsum(q)
    ends = np.cumsum(L * np.stack([np.cos(psi), np.sin(psi), np.zeros(4)], axis=1), axis=0)
    return np.vstack([np.zeros(3), ends])


def point_to_segment(c, a, b) -> float:
    t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(c - (a + t * (b - a))))


def planar(obstacles=None):
    """The planar arm with ``obstacles`` (default: the paper's sphere)."""
    if obstacles is None:
        obstacles = [("obstacle", Sphere(R_OBS), C)]
    builder = DiagramBuilder()
    plant, scene_graph, _ = add_robot_plant(builder, RobotSource(name="planar_4link"))
    for name, shape, where in obstacles:
        add_obstacle(plant, scene_graph, name, shape, where)
    return ProximityModel(builder.Build(), plant, scene_graph)


@pytest.fixture(scope="module")
def four_link():
    return planar()


def random_postures(seed, count=20):
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(count, 4))


def central_difference(f, q, h):
    return np.array([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(q.size)])


# -- (a) distances --------------------------------------------------------------------------

def test_initial_posture_matches_the_paper(four_link):
    np.testing.assert_allclose(joints(Q0)[-1][:2], [0.5598, -0.15], atol=1e-4)
    four_link.set_positions(Q0)
    X = four_link.plant.GetFrameByName("tip").CalcPoseInWorld(
        four_link.plant.GetMyContextFromRoot(four_link.context))
    np.testing.assert_allclose(X.translation(), joints(Q0)[-1], atol=1e-12)


@pytest.mark.parametrize("link", [1, 2, 3, 4])
def test_link_distance_is_point_to_segment_minus_radii(four_link, link):
    for q in np.vstack([Q0, random_postures(link)]):
        p = joints(q)
        expected = point_to_segment(C, p[link - 1], p[link]) - R_LINK - R_OBS
        four_link.set_positions(q)
        c = four_link.closest(f"link{link}", "obstacle")
        assert isinstance(c, Closest) and c.body == f"link{link}"
        assert c.distance == pytest.approx(expected, abs=1e-9)
        # the witness points: on the link axis' offset surface and the obstacle's surface
        assert np.linalg.norm(c.p_WCa - c.p_WCb) == pytest.approx(abs(c.distance), abs=1e-9)
        assert np.linalg.norm(c.p_WCb - C) == pytest.approx(R_OBS, abs=1e-9)
        assert point_to_segment(c.p_WCa, p[link - 1], p[link]) == pytest.approx(R_LINK, abs=1e-9)
        # p_BCa is the same point, in the link frame
        X_WB = four_link.plant.EvalBodyPoseInWorld(
            four_link.plant.GetMyContextFromRoot(four_link.context),
            four_link.plant.GetBodyByName(f"link{link}"))
        np.testing.assert_allclose(X_WB.multiply(c.p_BCa), c.p_WCa, atol=1e-12)
        if c.distance > 1e-6:
            np.testing.assert_allclose(c.nhat_W, (c.p_WCa - c.p_WCb) / c.distance, atol=1e-9)


def test_margin_gives_axis_to_centre_distance(four_link):
    constraint = ObstacleAvoidance(four_link, link="link4", obstacle="obstacle",
                                   threshold=0.05, margin=R_LINK + R_OBS)
    for q in np.vstack([Q0, random_postures(7)]):
        p = joints(q)
        assert constraint.evaluate(q).quantity == pytest.approx(
            point_to_segment(C, p[3], p[4]), abs=1e-9)


@pytest.mark.parametrize("shape, centre, witness", [
    (Sphere(0.05), [1.2 + 0.03 + 0.05, 0, 0], [1.23, 0, 0]),
    (Box(0.1, 0.2, 0.3), [1.2 + 0.03 + 0.05, 0.02, 0], [1.23, 0, 0]),
    (Capsule(0.05, 0.4), [1.2 + 0.03 + 0.05, 0, 0.1], [1.23, 0, 0]),
    (Cylinder(0.05, 0.4), [1.2 + 0.03 + 0.05, 0, -0.1], [1.23, 0, 0]),
])
def test_every_obstacle_shape(shape, centre, witness):
    """Arm stretched along +x (tip at 1.2 m), obstacle 0.03 m beyond the tip's axis end."""
    model = planar([("thing", shape, centre)])
    model.set_positions(np.zeros(4))
    c = model.closest("link4", "thing")
    assert c.distance == pytest.approx(0.03 - R_LINK, abs=1e-6)
    np.testing.assert_allclose(c.p_WCb, witness, atol=1e-5)   # (GJK for the box)
    np.testing.assert_allclose(c.p_WCa, [1.2 + R_LINK, 0, 0], atol=1e-5)


def test_obstacle_registered_before_finalize():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, RobotSource(name="planar_4link"))
    geometry = add_obstacle(plant, scene_graph, "obstacle", Sphere(R_OBS), RigidTransform(C))
    plant.Finalize()
    model = ProximityModel(builder.Build(), plant, scene_graph)
    assert "obstacle" in model.obstacle_names
    model.set_positions(Q0)
    p = joints(Q0)
    expected = point_to_segment(C, p[3], p[4]) - R_LINK - R_OBS
    assert model.closest("link4", "obstacle").distance == pytest.approx(expected, abs=1e-9)
    # an explicit name -> GeometryId map works too
    model = ProximityModel(model.diagram, plant, scene_graph, obstacles={"o": geometry})
    model.set_positions(Q0)
    assert model.closest("link4", "o").distance == pytest.approx(expected, abs=1e-9)


def test_penetration_reports_a_negative_quantity_and_a_status():
    """An obstacle centred on link 4's axis: the signed distance is −(r_l + r_o)."""
    p = joints(Q0)
    inside = 0.5 * (p[3] + p[4])
    model = planar([("inside", Sphere(R_OBS), inside)])
    constraint = ObstacleAvoidance(model, link="link4", obstacle="inside", threshold=0.05)
    row = constraint.evaluate(Q0)
    assert row.quantity == pytest.approx(-(R_LINK + R_OBS), abs=1e-9)
    assert row.error > 0
    manager = ConstraintManager([constraint], max_active=2)
    step = manager.step(manager.inactive, [row.error], quantities=[row.quantity])
    assert step.violated == (constraint.name,)
    assert manager.status(step).startswith("constraint already violated: obstacle:link4:inside")


# -- (b) rows against finite differences ------------------------------------------------------

@pytest.mark.parametrize("link", [2, 3, 4])
def test_obstacle_rows_are_minus_error_gradients(four_link, link):
    linear = ObstacleAvoidance(four_link, link=f"link{link}", obstacle="obstacle",
                               threshold=0.05)
    quadratic = ObstacleAvoidance(four_link, link=f"link{link}", obstacle="obstacle",
                                  threshold=0.05, form="quadratic", margin=0.01)
    for q in np.vstack([Q0, random_postures(10 + link, 10)]):
        for constraint in (linear, quadratic):
            row = constraint.evaluate(q)
            assert isinstance(row, ConstraintRow) and row.row.shape == (4,)
            fd_error = central_difference(lambda x, c=constraint: c.evaluate(x).error, q, 1e-6)
            np.testing.assert_allclose(row.row, -fd_error, atol=1e-7)
            fd_quantity = central_difference(
                lambda x, c=constraint: c.evaluate(x).quantity, q, 1e-6)
            np.testing.assert_allclose(constraint.gradient(q), fd_quantity, atol=1e-7)
        # the forms' errors and rows as written in the paper
        s, grad = linear.evaluate(q).quantity, linear.gradient(q)
        assert linear.evaluate(q).error == pytest.approx(0.05 - s, abs=1e-15)
        sq = s + 0.01
        assert quadratic.evaluate(q).error == pytest.approx(0.5 * (0.05 ** 2 - sq ** 2), abs=1e-15)
        np.testing.assert_allclose(quadratic.evaluate(q).row, sq * grad, atol=1e-15)


def test_point_jacobian_is_the_derivative_of_the_link_point(four_link):
    for q in random_postures(3, 5):
        four_link.set_positions(q)
        c = four_link.closest("link3", "obstacle")
        J = four_link.point_jacobian("link3", c.p_BCa)
        assert J.shape == (3, 4)

        def point(x, c=c):
            four_link.set_positions(x)
            X_WB = four_link.plant.EvalBodyPoseInWorld(
                four_link.plant.GetMyContextFromRoot(four_link.context),
                four_link.plant.GetBodyByName("link3"))
            return X_WB.multiply(c.p_BCa)

        np.testing.assert_allclose(J, central_difference(point, q, 1e-6).T, atol=1e-8)


def test_active_row_pushes_the_distance_up(four_link):
    """A step q̇ = α k j e with e > 0 increases the distance (the sign convention)."""
    q = Q0.copy()
    for form in ("linear", "quadratic"):
        constraint = ObstacleAvoidance(four_link, link="link4", obstacle="obstacle",
                                       threshold=0.5, gain=2.0, form=form)
        row = constraint.evaluate(q)
        assert row.error > 0
        after = constraint.evaluate(q + 1e-4 * constraint.gain * row.row * row.error)
        assert after.quantity > row.quantity and after.error < row.error


# -- (c) joint limits ----------------------------------------------------------------------

def test_joint_limit_conventions():
    """The record's angles in degrees (60° limits, a 10° threshold), the rows in radians."""
    upper = JointLimit(joint=2, limit_deg=60.0, side="upper", threshold=10.0, gain=3.0)
    lower = JointLimit(joint=2, limit_deg=-60.0, side="lower", threshold=10.0)
    L, th = np.pi / 3, np.pi / 18
    assert upper.name == "joint_limit:2:upper" and lower.name == "joint_limit:2:lower"
    assert upper.gain == 3.0 and upper.threshold == pytest.approx(th, rel=1e-15)
    assert upper.limit == pytest.approx(L, rel=1e-15) and upper.params.limit_deg == 60.0
    for q2 in np.linspace(-1.5, 1.5, 31):
        q = np.array([0.3, -0.2, q2, 0.1])
        u, lo = upper.evaluate(q), lower.evaluate(q)
        assert u.quantity == pytest.approx(L - q2) and lo.quantity == pytest.approx(q2 + L)
        assert u.error == pytest.approx(th - (L - q2))
        assert lo.error == pytest.approx(th - (q2 + L))
        # e > 0 exactly when the margin is inside the threshold
        assert (u.error > 0) == (u.quantity < th) and (lo.error > 0) == (lo.quantity < th)
        np.testing.assert_array_equal(u.row, [0, 0, -1, 0])
        np.testing.assert_array_equal(lo.row, [0, 0, 1, 0])
        np.testing.assert_array_equal(upper.gradient(q), u.row)
        np.testing.assert_array_equal(lower.gradient(q), lo.row)
        for c, r in ((upper, u), (lower, lo)):   # row = −∂e/∂q
            np.testing.assert_allclose(
                r.row, -central_difference(lambda x, c=c: c.evaluate(x).error, q, 1e-6), atol=1e-8)
            # and a step along the row with e > 0 moves q_i away from the limit
            assert c.evaluate(q + 0.01 * r.row).quantity > r.quantity
    # beyond the limit: a negative margin
    assert upper.evaluate([0, 0, L + 0.1, 0]).quantity == pytest.approx(-0.1)


def test_a_joint_convention_maps_the_limit_and_swaps_a_mirrored_side():
    """A convention ``q_model = offset + sign · q`` (the robot catalogue's): the limit is
    mapped joint by joint and a joint with sign −1 has its upper limit as a lower one."""

    class Mirrored:
        offset_deg, sign = [0.0, 0.0, 90.0, 0.0], [1.0, 1.0, -1.0, 1.0]

        def to_model(self, q):
            return np.deg2rad(np.asarray(self.offset_deg)) + np.asarray(self.sign) * q

    limit = JointLimit(joint=2, limit_deg=-80.0, side="upper", threshold=2.0,
                       num_positions=4, convention=Mirrored())
    assert limit.side == "lower" and limit.limit == pytest.approx(np.deg2rad(170.0))
    # q3 = −82° in the convention (the threshold) is 172° in the model: error 0
    q = np.array([0.0, 0.0, np.deg2rad(172.0), 0.0])
    assert limit.evaluate(q).error == pytest.approx(0.0, abs=1e-12)
    step = np.array([0.0, 0.0, 0.01, 0.0])
    assert limit.evaluate(q + step).error < 0 < limit.evaluate(q - step).error


# -- (d) the manager -----------------------------------------------------------------------

class Named:
    def __init__(self, name):
        self.name = name


class _Flags:
    """A manager's flags carried by the caller, as a block carries them in its Context."""

    def __init__(self, manager):
        self.manager, self.active, self.last = manager, manager.inactive, None

    def update(self, errors, quantities=None):
        self.last = self.manager.step(self.active, errors, quantities)
        self.active = self.last.active
        return self.active


def test_manager_activates_above_zero_and_releases_below_zero():
    m = ConstraintManager([Named("a"), Named("b")], max_active=2)
    f = _Flags(m)
    assert f.active == (False, False) and m.priority == ("a", "b")
    assert f.update([0.0, -1.0]) == (False, False)        # e == 0: not yet
    assert f.update([1e-9, -1.0]) == (True, False)
    assert f.update([0.0, 0.5]) == (True, True)           # e == 0 keeps it active
    assert m.names_of(f.active) == ("a", "b")
    assert f.update([-1e-9, 0.1]) == (False, True)
    assert f.update([-1.0, -0.1]) == (False, False)
    assert f.last.saturated == () and m.status(f.last) == "ok"


def test_manager_priority_and_saturation():
    cs = [Named("a"), Named("b"), Named("c")]
    m = ConstraintManager(cs, max_active=1, priority=["c", "a"])
    f = _Flags(m)
    assert m.priority == ("c", "a", "b")
    assert f.update([1.0, 1.0, 1.0]) == (False, False, True)
    assert f.last.saturated == ("a", "b")
    assert m.status(f.last) == ("more active constraints than redundancy allows "
                                "(max_active=1): a, b")
    # an active constraint is not pre-empted; a released slot is taken in the same update
    assert f.update([1.0, 1.0, -1.0]) == (True, False, False)
    assert f.last.saturated == ("b",)
    # default priority: the order given
    m = ConstraintManager(cs, max_active=2)
    step = m.step(m.inactive, [1.0, 1.0, 1.0])
    assert step.active == (True, True, False) and step.saturated == ("c",)


def test_the_manager_is_a_pure_rule():
    """One manager, any number of callers: the same flags and errors give the same step,
    whatever was stepped before (no flags kept on the manager)."""
    m = ConstraintManager([Named("a"), Named("b")], max_active=1)
    first = m.step((False, True), [1.0, -0.5])
    m.step((True, False), [5.0, 5.0])
    m.step(m.inactive, [1.0, 1.0])
    assert m.step((False, True), [1.0, -0.5]) == first == ((True, False), (), ())
    with pytest.raises(ParameterError) as e:
        m.step((True,), [1.0, 1.0])
    assert e.value.parameter == "active"


def test_manager_with_no_redundancy_activates_nothing():
    m = ConstraintManager([Named("a")], max_active=0)
    step = m.step(m.inactive, [5.0])
    assert step.active == (False,) and step.saturated == ("a",)


def test_manager_bad_arguments():
    with pytest.raises(ParameterError) as e:
        ConstraintManager([Named("a")], max_active=-1)
    assert e.value.parameter == "max_active"
    with pytest.raises(ParameterError) as e:
        ConstraintManager([Named("a")], max_active=1, priority=["z"])
    assert e.value.parameter == "priority"
    with pytest.raises(ParameterError) as e:
        ConstraintManager([Named("a"), Named("a")], max_active=1)
    assert e.value.parameter == "constraints"
    m = ConstraintManager([Named("a")], max_active=1)
    with pytest.raises(ParameterError) as e:
        m.step(m.inactive, [1.0, 2.0])
    assert e.value.parameter == "errors"
    with pytest.raises(ParameterError) as e:
        m.step(m.inactive, [np.nan])
    assert e.value.parameter == "errors"


def test_manager_release_margin_holds_inside_the_band_and_releases_below_it():
    """A hand-made error sequence through a release margin r = 0.003: activation above 0
    (as without a margin), held while −r ≤ e ≤ 0, released below −r; an inactive
    constraint inside the band stays inactive; the second constraint (r = 0) keeps the
    paper's rule on the same sequence."""
    r = 0.003
    m = ConstraintManager([Named("a"), Named("b")], max_active=2, release_margins=[r, 0.0])
    assert m.release_margins == (r, 0.0)
    errors = [-0.001, 1e-4, -1e-4, -r, -0.0029, 0.002, -0.0031, -0.002, 1e-9]
    want_a = [False, True, True, True, True, True, False, False, True]
    want_b = [False, True, False, False, False, True, False, False, True]
    f = _Flags(m)
    got = [f.update([e, e]) for e in errors]
    assert [g[0] for g in got] == want_a
    assert [g[1] for g in got] == want_b
    # an independent statement of the rule, sample by sample
    state = [False, False]
    for e, g in zip(errors, got):
        for i, margin in enumerate((r, 0.0)):
            state[i] = (e > 0) if not state[i] else not (e < -margin)
        assert tuple(state) == g


def test_manager_without_margins_is_the_paper_rule_and_margins_are_checked():
    rng = np.random.default_rng(3)
    errors = rng.normal(0.0, 1e-3, size=(200, 2))
    plain = ConstraintManager([Named("a"), Named("b")], max_active=2)
    zero = ConstraintManager([Named("a"), Named("b")], max_active=2, release_margins=[0, 0])
    assert plain.release_margins == (0.0, 0.0)
    a, b = _Flags(plain), _Flags(zero)
    for e in errors:
        assert a.update(e) == b.update(e)
    for bad in ([-1e-3, 0.0], [np.inf, 0.0], [0.0]):
        with pytest.raises(ParameterError) as err:
            ConstraintManager([Named("a"), Named("b")], max_active=2, release_margins=bad)
        assert err.value.parameter == "release_margins"


def test_constraint_release_margins_in_the_unit_of_their_error():
    """Each constraint takes its margin in the unit of its quantity and gives it in the
    unit of its error: the error at ``s = threshold + margin`` is ``−release_error_margin``
    for the linear and the quadratic obstacle forms and for the joint limit."""
    model = planar([("c", Sphere(R_OBS), C)])
    s_o, r = 0.03, 0.004
    for form, error_at in (("linear", lambda s: s_o - s),
                           ("quadratic", lambda s: 0.5 * (s_o ** 2 - s ** 2))):
        c = ObstacleAvoidance(model, link="link4", obstacle="c", threshold=s_o, form=form,
                              release_margin=r)
        assert c.release_margin == r
        assert c.release_error_margin == pytest.approx(-error_at(s_o + r), rel=1e-12)
    limit = JointLimit(joint=2, limit_deg=60.0, side="upper", threshold=3.0, release_margin=0.5)
    q = np.array([0.0, 0.0, np.deg2rad(60.0 - 3.0 - 0.5), 0.0])  # threshold + margin inside
    assert limit.release_error_margin == pytest.approx(np.deg2rad(0.5), rel=1e-15)
    assert limit.evaluate(q).error == pytest.approx(-limit.release_error_margin, abs=1e-14)
    plain = ObstacleAvoidance(model, link="link4", obstacle="c", threshold=s_o)
    assert plain.release_error_margin == 0.0
    for bad in (-1e-3, np.nan, "x"):
        with pytest.raises(ParameterError) as err:
            ObstacleAvoidance(model, link="link4", obstacle="c", threshold=s_o,
                              release_margin=bad)
        assert err.value.parameter == "release_margin"
        with pytest.raises(ParameterError) as err:
            JointLimit(joint=2, limit_deg=60.0, threshold=3.0, release_margin=bad)
        assert err.value.parameter == "release_margin"


def test_extended_system_stacks_active_rows_with_their_gains():
    J = np.arange(8.0).reshape(2, 4)
    e = np.array([0.1, -0.2])
    rows = [ConstraintRow(0.3, np.array([1.0, 0, 0, 0]), 0.2),
            ConstraintRow(0.05, np.array([0, 0, -1.0, 0]), 0.1)]
    J_e, e_e, W = extended_system(J, e, rows, [2.0, 5.0])
    np.testing.assert_array_equal(J_e, np.vstack([J, [1, 0, 0, 0], [0, 0, -1, 0]]))
    np.testing.assert_array_equal(e_e, [0.1, -0.2, 0.3, 0.05])
    np.testing.assert_array_equal(W, np.diag([1, 1, 2.0, 5.0]))
    J_e, e_e, W = extended_system(J, e, [], [])
    np.testing.assert_array_equal(J_e, J) and np.testing.assert_array_equal(W, np.eye(2))
    with pytest.raises(ParameterError) as err:
        extended_system(J, e, rows, [1.0])
    assert err.value.parameter == "gains"
    with pytest.raises(ParameterError) as err:
        extended_system(J, e, [ConstraintRow(0.1, np.ones(3), 0.0)], [1.0])
    assert err.value.parameter == "active_rows[0]"


# -- (e) the xArm7 -------------------------------------------------------------------------

def exact_hull_distance(vertices_W, centre, radius):
    """Distance from a sphere to the convex hull of ``vertices_W`` (qhull facets, nearest
    point by SLSQP, as in tests/test_meshes.py) and the hull's nearest point."""
    hull = ConvexHull(vertices_W)
    A, b = hull.equations[:, :3], hull.equations[:, 3]
    result = minimize(lambda x: np.sum((x - centre) ** 2), vertices_W[hull.vertices].mean(0),
                      jac=lambda x: 2 * (x - centre), method="SLSQP",
                      constraints=[{"type": "ineq", "fun": lambda x: -(A @ x + b),
                                    "jac": lambda x: -A}],
                      options={"ftol": 1e-16, "maxiter": 1000})
    assert result.success, result.message
    return float(np.linalg.norm(result.x - centre)) - radius, result.x


@needs_erd
def test_xarm7_link7_distance_and_row():
    """Spheres leaving link7 sideways (as in tests/test_meshes.py): the distance falls with
    the gap and matches the exact distance to the link mesh's convex hull (Drake measures
    a Mesh by its hull, with GJK); the row is the gradient of that exact distance, to the
    accuracy of GJK's witness point (~1e-4 m along the face, module docstring)."""
    trimesh = pytest.importorskip("trimesh")
    radius = 0.05
    builder = DiagramBuilder()
    plant, scene_graph, robot = add_robot_plant(builder, RobotSource(name="xarm7"))
    q = robot.configuration("home")
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    link7 = plant.GetBodyByName("link7")
    p_WL = plant.EvalBodyPoseInWorld(context, link7).translation()
    gaps = (0.25, 0.2, 0.15, 0.12)
    centres = [p_WL + [0, gap, 0] for gap in gaps]
    for i, centre in enumerate(centres):
        add_obstacle(plant, scene_graph, f"sphere{i}", Sphere(radius), centre)
    model = ProximityModel(builder.Build(), plant, scene_graph)
    (geometry,) = plant.GetCollisionGeometriesForBody(link7)
    X_BG = scene_graph.model_inspector().GetPoseInFrame(geometry)
    stl = robot.path.parent.parent / "meshes" / "xarm7" / "visual" / "link7.stl"
    vertices_G = trimesh.load(str(stl), force="mesh").vertices.T

    def exact(x, centre):
        plant.SetPositions(context, x)
        X_WG = plant.EvalBodyPoseInWorld(context, link7) @ X_BG
        return exact_hull_distance(X_WG.multiply(vertices_G).T, centre, radius)

    constraints = [ObstacleAvoidance(model, link="link7", obstacle=f"sphere{i}", threshold=0.1)
                   for i in range(len(gaps))]
    rows = [c.evaluate(q) for c in constraints]
    distances = np.array([r.quantity for r in rows])
    assert np.all(np.diff(distances) < 0) and distances[-1] > 0.01
    np.testing.assert_allclose(-np.diff(distances), -np.diff(gaps), atol=0.02)
    for c, r, centre in zip(constraints, rows, centres):
        assert r.row.shape == (7,)
        distance, nearest = exact(q, centre)
        assert r.quantity == pytest.approx(distance, abs=2e-5)
        assert np.linalg.norm(c.closest(q).p_WCa - nearest) < 1e-3
        # the row against the exact distance's gradient (central differences, h = 1e-4)
        fd = central_difference(lambda x, centre=centre: exact(x, centre)[0], q, 1e-4)
        np.testing.assert_allclose(r.row, fd, atol=5e-3)
        # and against Drake's own distance (h = 1e-3: GJK's ~5e-8 m jumps)
        fd = central_difference(lambda x, c=c: c.evaluate(x).quantity, q, 1e-3)
        np.testing.assert_allclose(r.row, fd, atol=5e-3)
        # a small step along the row increases the distance at the predicted rate
        step = 1e-3 * r.row
        assert c.evaluate(q + step).quantity - r.quantity == pytest.approx(r.row @ step,
                                                                          rel=0.05)


# -- (f) bad parameters --------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, parameter", [
    ({"threshold": -0.1}, "threshold"),
    ({"threshold": 0.0}, "threshold"),
    ({"link": "link9"}, "link"),
    ({"link": "base"}, "link"),            # no collision geometry
    ({"link": ""}, "link"),
    ({"obstacle": "wall"}, "obstacle"),
    ({"form": "cubic"}, "form"),
    ({"gain": 0.0}, "gain"),
    ({"gain": -1.0}, "gain"),
    ({"margin": -0.01}, "margin"),
    ({"name": 5}, "name"),                 # empty: the default label
])
def test_obstacle_avoidance_bad_parameters(four_link, kwargs, parameter):
    args = {"link": "link4", "obstacle": "obstacle", "threshold": 0.05} | kwargs
    with pytest.raises(ParameterError) as e:
        ObstacleAvoidance(four_link, **args)
    assert e.value.parameter == parameter


@pytest.mark.parametrize("kwargs, parameter", [
    ({"threshold": -0.1}, "threshold"),
    ({"threshold": None}, "threshold"),
    ({"side": "middle"}, "side"),
    ({"gain": 0.0}, "gain"),
    ({"joint": -1}, "joint"),
    ({"joint": 1.5}, "joint"),
    ({"joint": 4, "num_positions": 4}, "joint"),
    ({"limit_deg": float("inf")}, "limit_deg"),
    ({"kind": "obstacle"}, "kind"),
])
def test_joint_limit_bad_parameters(kwargs, parameter):
    args = {"joint": 0, "limit_deg": 60.0, "side": "upper", "threshold": 5.0} | kwargs
    with pytest.raises(ParameterError) as e:
        JointLimit(**args)
    assert e.value.parameter == parameter


def test_bad_obstacles_and_positions(four_link):
    builder = DiagramBuilder()
    plant, scene_graph, _ = add_robot_plant(builder, RobotSource(name="planar_4link"))
    add_obstacle(plant, scene_graph, "o", Sphere(0.1), [1, 1, 0])
    for name, shape, where, parameter in [
            ("o", Sphere(0.1), [2, 2, 0], "name"),             # taken
            ("", Sphere(0.1), [2, 2, 0], "name"),
            ("e", Ellipsoid(0.1, 0.2, 0.3), [2, 2, 0], "shape"),
            ("p", Sphere(0.1), [2, 2], "X_WO"),
    ]:
        with pytest.raises(ParameterError) as e:
            add_obstacle(plant, scene_graph, name, shape, where)
        assert e.value.parameter == parameter
    with pytest.raises(ParameterError) as e:
        four_link.set_positions([0, 0, 0])
    assert e.value.parameter == "q"
    with pytest.raises(ParameterError) as e:
        four_link.closest("link4", "wall")
    assert e.value.parameter == "obstacle"
