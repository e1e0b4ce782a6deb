"""Checks of the robot models of Tosunoglu's adaptive-control thesis (1986).

* ``t3_776.urdf``: Cincinnati Milacron T3-776, thesis tables 6.6-6.8 (inches, lbm)
  converted to SI;
* ``three_link.urdf``: the reconstructed 3-link spatial arm (T3-776 joints 1-3, wrist
  links lumped into link 3 as a point mass at the wrist centre).

The kinematics are compared with an independent implementation of Duffy's notation
(joint offset S_j, link length a_j(j+1), twist alpha_j(j+1)), written here from the
table in inches: ^(j-1)T_j = Rot_x(alpha_(j-1)j) Trans_x(a_(j-1)j) Rot_z(theta_j)
Trans_z(S_j) (the recursion of the thesis' eqs. 2.4-2.6), plus a vector-sum check.
The inertial data are compared with the tables through the exact unit factors.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from diagrams.robots import ROBOTS, RobotSource, add_robot_plant
from model_helpers import (  # noqa: E402
    URDF_DIR, all_bodies, frame_pose, load, modified_dh, random_q,
)


N_SAMPLES = 25
POS_TOL = 1e-9
ROT_TOL = 1e-9
DEG = np.pi / 180.0

# exact unit factors
IN = 0.0254                      # in -> m
LBM = 0.45359237                 # lbm -> kg
KLBM_IN2 = 1000 * LBM * IN**2    # 10^3 lbm in^2 -> kg m^2
LBM_FT2 = LBM * 0.3048**2        # lbm ft^2 -> kg m^2

# Table 6.6, Duffy's notation, row j: S_j (in), a_j(j+1) (in), alpha_j(j+1) (deg)
S_IN = [32.0, 0.0, 0.0, 55.0, 0.0, 6.0]
A_IN = [0.0, 44.0, 0.0, 0.0, 0.0]
ALPHA_DEG = [90.0, 0.0, 90.0, 61.0, 61.0]
LIMITS_DEG = [(-135, 135), (30, 117), (-45, 60), (-180, 180), (-180, 180), (-180, 180)]

# Table 6.7: centroid (in) in the link's own frame, mass (lbm), principal moments
# (10^3 lbm in^2).  Link 1 (Ixx, Iyy) and link 2 (Iyy) are changed in the URDF
# (documented in its header); these are the values the file must hold.
CENTROID_IN = [(0, 0, -17), (20, -1, 0), (4, -7, 0), (0, 0, -20), (0, 0, 0), (0, 0, -4)]
MASS_LBM = [700, 1500, 1000, 150, 80, 60]
MOMENTS = [(100, 100, 100), (20, 168, 150), (170, 26, 170),
           (2, 2, 1.2), (0.8, 0.8, 0.3), (0.4, 0.4, 0.2)]

# Table 6.8 (plant): J = (100, 50, 50, 30, 30, 20) x 10^k lbm ft^2, k = 2 chosen.
ROTOR_K = 2
ROTOR_SI = [j * 10.0**ROTOR_K * LBM_FT2 for j in (100, 50, 50, 30, 30, 20)]


# --------------------------------------------------------------------------
# loading helpers
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def t3():
    return load(filename="t3_776.urdf")


@pytest.fixture(scope="module")
def three():
    return load(filename="three_link.urdf")






# --------------------------------------------------------------------------
# independent Duffy-notation kinematics (inches, converted at the end)
# --------------------------------------------------------------------------
def _to_m(T):
    T = T.copy()
    T[:3, 3] *= IN
    return T


def duffy_frames(q):
    """^0T_j (4x4, metres) of the link frames F_1..F_len(q), from Duffy's parameters."""
    T = np.eye(4)
    out = []
    for j, theta in enumerate(q):
        alpha = 0.0 if j == 0 else ALPHA_DEG[j - 1] * DEG
        a = 0.0 if j == 0 else A_IN[j - 1]
        T = T @ modified_dh(alpha, a, theta, S_IN[j])
        out.append(T)
    return [_to_m(X) for X in out]


def duffy_wrist_centre(q3):
    """Frame F_4 at theta_4 = 0: the wrist centre with z along the forearm."""
    T3 = duffy_frames(q3)[2].copy()
    T3[:3, 3] /= IN
    T = T3 @ modified_dh(ALPHA_DEG[2] * DEG, A_IN[2], 0.0, S_IN[3])
    return _to_m(T)


# --------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------
def test_t3_forward_kinematics_matches_duffy(t3):
    plant, context = t3
    assert plant.num_positions() == 6
    for q in random_q(seed=776, n=6):
        plant.SetPositions(context, q)
        frames = duffy_frames(q)
        for j, T in enumerate(frames, start=1):
            p, R = frame_pose(plant, context, f"link{j}")
            np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=POS_TOL)
            np.testing.assert_allclose(R, T[:3, :3], rtol=0, atol=ROT_TOL)
        p, R = frame_pose(plant, context, "hand")
        np.testing.assert_allclose(p, frames[5][:3, 3], rtol=0, atol=POS_TOL)
        np.testing.assert_allclose(R, frames[5][:3, :3], rtol=0, atol=ROT_TOL)
        W = duffy_wrist_centre(q[:3])
        p, R = frame_pose(plant, context, "wrist_center")
        np.testing.assert_allclose(p, W[:3, 3], rtol=0, atol=POS_TOL)
        np.testing.assert_allclose(R, W[:3, :3], rtol=0, atol=ROT_TOL)


def test_t3_wrist_and_tool_point_as_vector_sums(t3):
    """Duffy's loop: wrist = S1 s1 + a23 r2 + S4 s4 (a12 = S2 = S3 = a34 = 0), and
    the tool point = wrist + S6 s6, with s_j = z_j and r_j = x_j of the Drake frames;
    axes 4, 5, 6 meet at the wrist centre (F_4, F_5 share its origin)."""
    plant, context = t3
    for q in random_q(seed=61, n=6):
        plant.SetPositions(context, q)
        axes = {j: frame_pose(plant, context, f"link{j}")[1] for j in range(1, 7)}
        s = {j: R[:, 2] for j, R in axes.items()}
        r2 = axes[2][:, 0]
        wrist = (S_IN[0] * s[1] + A_IN[1] * r2 + S_IN[3] * s[4]) * IN
        np.testing.assert_allclose(frame_pose(plant, context, "wrist_center")[0], wrist,
                                   rtol=0, atol=POS_TOL)
        for j in (4, 5):
            np.testing.assert_allclose(frame_pose(plant, context, f"link{j}")[0], wrist,
                                       rtol=0, atol=POS_TOL)
        np.testing.assert_allclose(frame_pose(plant, context, "hand")[0],
                                   wrist + S_IN[5] * IN * s[6], rtol=0, atol=POS_TOL)
        # twist angles between successive axes
        for j, alpha in enumerate(ALPHA_DEG, start=1):
            assert np.dot(s[j], s[j + 1]) == pytest.approx(np.cos(alpha * DEG), abs=1e-12)


def test_t3_homeframe_pose(t3):
    """theta_2 = 90 deg: upper arm straight up; theta_3 = 0: forearm horizontal along
    +x0.  Wrist centre at (55, 0, 32 + 44) in, forearm axis = +x0."""
    plant, context = t3
    plant.SetPositions(context, np.array([0, 90, 0, 0, 0, 0]) * DEG)
    p, R = frame_pose(plant, context, "wrist_center")
    np.testing.assert_allclose(p, np.array([55.0, 0.0, 76.0]) * IN, rtol=0, atol=1e-12)
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-12)
    # initial plant pose of the thesis' T3-776 simulation is inside the limits
    q0 = np.array([0, 50, 10, 50, 0, -40]) * DEG
    assert np.all(q0 >= plant.GetPositionLowerLimits())
    assert np.all(q0 <= plant.GetPositionUpperLimits())


def test_three_link_kinematics_matches_duffy_and_t3_wrist(t3, three):
    plant3, context3 = three
    plant6, context6 = t3
    assert plant3.num_positions() == 3
    for q in random_q(seed=3, n=6):
        plant3.SetPositions(context3, q[:3])
        plant6.SetPositions(context6, q)
        for j, T in enumerate(duffy_frames(q[:3]), start=1):
            p, R = frame_pose(plant3, context3, f"link{j}")
            np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=POS_TOL)
            np.testing.assert_allclose(R, T[:3, :3], rtol=0, atol=ROT_TOL)
        p_tip, R_tip = frame_pose(plant3, context3, "tip")
        W = duffy_wrist_centre(q[:3])
        np.testing.assert_allclose(p_tip, W[:3, 3], rtol=0, atol=POS_TOL)
        np.testing.assert_allclose(R_tip, W[:3, :3], rtol=0, atol=ROT_TOL)
        p_wc, R_wc = frame_pose(plant6, context6, "wrist_center")
        np.testing.assert_allclose(p_tip, p_wc, rtol=0, atol=POS_TOL)
        np.testing.assert_allclose(R_tip, R_wc, rtol=0, atol=ROT_TOL)


# --------------------------------------------------------------------------
# limits and actuators
# --------------------------------------------------------------------------
@pytest.mark.parametrize("filename, n", [("t3_776.urdf", 6), ("three_link.urdf", 3)])
def test_joint_limits_in_radians(filename, n):
    plant, _ = load(filename=filename)
    lower = np.array([lo for lo, _ in LIMITS_DEG[:n]]) * DEG
    upper = np.array([hi for _, hi in LIMITS_DEG[:n]]) * DEG
    np.testing.assert_allclose(plant.GetPositionLowerLimits(), lower, rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), upper, rtol=0, atol=1e-12)


@pytest.mark.parametrize("filename, n", [("t3_776.urdf", 6), ("three_link.urdf", 3)])
def test_actuators_rotor_inertia_si(filename, n):
    plant, context = load(filename=filename)
    assert plant.num_actuators() == n
    for j in range(1, n + 1):
        actuator = plant.GetJointActuatorByName(f"motor{j}")
        assert actuator.joint().name() == f"joint{j}"
        assert actuator.default_gear_ratio() == 1.0
        assert actuator.default_rotor_inertia() == pytest.approx(ROTOR_SI[j - 1], rel=1e-12)
    # the stated SI values
    np.testing.assert_allclose(
        ROTOR_SI, [421.4011009, 210.7005505, 210.7005505, 126.4203303, 126.4203303,
                   84.28022019], rtol=1e-9)
    # ... and Drake adds them (J G^2, G = 1) to the diagonal of M(q)
    plant.SetPositions(context, np.array([0, 50, 10, 50, 0, -40][:n]) * DEG)
    M = plant.CalcMassMatrix(context)
    for index in plant.GetJointActuatorIndices():
        plant.get_joint_actuator(index).set_default_rotor_inertia(0.0)
    context0 = plant.CreateDefaultContext()
    plant.SetPositions(context0, np.array([0, 50, 10, 50, 0, -40][:n]) * DEG)
    np.testing.assert_allclose(M - plant.CalcMassMatrix(context0), np.diag(ROTOR_SI[:n]),
                               rtol=0, atol=1e-9)


# --------------------------------------------------------------------------
# inertial data
# --------------------------------------------------------------------------
@pytest.mark.parametrize("filename", ["t3_776.urdf", "three_link.urdf"])
def test_spatial_inertias_are_physically_valid(filename):
    plant, context = load(filename=filename)
    for body in all_bodies(plant):
        if body.name() in ("world", "base"):
            continue
        M = body.default_spatial_inertia()
        assert M.IsPhysicallyValid(), body.name()
        if body.name().startswith("link"):
            assert M.get_mass() > 0, body.name()
    moving = [b.index() for b in all_bodies(plant) if b.name() not in ("world", "base")]
    total = plant.CalcSpatialInertia(context, plant.GetFrameByName("base"), moving)
    assert total.IsPhysicallyValid()


@pytest.mark.parametrize("name", ["t3_776", "three_link"])
def test_registry_entries_load(name):
    """The project's loader (strict parsing, inertia warnings are errors) accepts them."""
    info = ROBOTS[name]
    assert info.strict and info.reflected_inertia
    plant, _, robot = add_robot_plant(DiagramBuilder(), RobotSource(name=name))
    robot.frame(info.end_effector)
    assert plant.num_actuators() == plant.num_positions()
    for config in info.configurations:
        q = robot.configuration(config)
        assert np.all(q >= plant.GetPositionLowerLimits() - 1e-12), config
        assert np.all(q <= plant.GetPositionUpperLimits() + 1e-12), config
    assert plant.get_joint_actuator(plant.GetJointActuatorIndices()[0]).default_rotor_inertia() > 0


def test_t3_link_inertias_match_table_in_si(t3):
    plant, _ = t3
    for j in range(1, 7):
        M = plant.GetBodyByName(f"link{j}").default_spatial_inertia()
        assert M.get_mass() == pytest.approx(MASS_LBM[j - 1] * LBM, rel=1e-12)
        np.testing.assert_allclose(M.get_com(), np.array(CENTROID_IN[j - 1]) * IN,
                                   rtol=0, atol=1e-12)
        I_com = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(I_com, np.diag(MOMENTS[j - 1]) * KLBM_IN2,
                                   rtol=1e-10, atol=1e-12)


def _set_link_inertial_origin(text: str, link: str, xyz: str) -> str:
    block = re.search(rf'<link name="{link}">.*?</link>', text, flags=re.S)
    old = block.group(0)
    new = re.sub(r'(<inertial>\s*<origin xyz=")[^"]*"', rf'\g<1>{xyz}"', old, count=1)
    assert new != old
    return text.replace(old, new)


def _com_in_world(plant, context, names):
    """Centre of mass of the named bodies (mass-weighted centroids in world)."""
    total, moment = 0.0, np.zeros(3)
    for name in names:
        body = plant.GetBodyByName(name)
        M = body.CalcSpatialInertiaInBodyFrame(context)
        X = plant.EvalBodyPoseInWorld(context, body)
        total += M.get_mass()
        moment += M.get_mass() * (X @ M.get_com())
    return moment / total


def test_t3_link1_transverse_inertia_does_not_enter_dynamics(t3):
    """Link 1's Ixx, Iyy were invented (the table's zeros are not a valid body):
    they must not enter M(q) or g(q)."""
    plant, context = t3
    text = (URDF_DIR / "t3_776.urdf").read_text()
    block = re.search(r'<link name="link1">.*?</link>', text, flags=re.S).group(0)
    new = re.sub(r'ixx="[^"]*"', 'ixx="40"', block, count=1)
    new = re.sub(r'iyy="[^"]*"', 'iyy="55"', new, count=1)
    altered, altered_context = load(text=text.replace(block, new))
    for q in random_q(seed=100, n=6, count=10):
        plant.SetPositions(context, q)
        altered.SetPositions(altered_context, q)
        np.testing.assert_allclose(altered.CalcMassMatrix(altered_context),
                                   plant.CalcMassMatrix(context), rtol=0, atol=1e-9)


def test_three_link_lumped_link3_formula(three):
    """Link 3 of the 3-link arm = T3 link 3 + point mass (m4 + m5 + m6) at the wrist
    centre (0, -S4, 0) of frame 3, by the parallel-axis theorem."""
    plant, _ = three
    m3, c3 = MASS_LBM[2] * LBM, np.array(CENTROID_IN[2]) * IN
    mw, w = sum(MASS_LBM[3:]) * LBM, np.array([0.0, -S_IN[3], 0.0]) * IN
    m = m3 + mw
    c = (m3 * c3 + mw * w) / m

    def steiner(mass, d):
        return mass * (d @ d * np.eye(3) - np.outer(d, d))

    I_expected = np.diag(MOMENTS[2]) * KLBM_IN2 + steiner(m3, c3 - c) + steiner(mw, w - c)
    M = plant.GetBodyByName("link3").default_spatial_inertia()
    assert M.get_mass() == pytest.approx(m, rel=1e-12)
    assert M.get_mass() == pytest.approx(1290 * LBM, rel=1e-12)
    np.testing.assert_allclose(M.get_com(), c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(M.get_com(), np.array([4000, -22950, 0]) / 1290 * IN,
                               rtol=0, atol=1e-12)
    I_com = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
    np.testing.assert_allclose(I_com, I_expected, rtol=1e-10, atol=1e-9)
    # links 1, 2 are the T3-776's
    for j in (1, 2):
        Mj = plant.GetBodyByName(f"link{j}").default_spatial_inertia()
        assert Mj.get_mass() == pytest.approx(MASS_LBM[j - 1] * LBM, rel=1e-12)


def test_three_link_lump_is_exact_for_mass_and_gravity(t3, three):
    """The lump keeps the total mass (sum of the T3's six link masses).  It is exact for
    gravity only if the wrist links' centroids lie at the wrist centre, so the T3-776 is
    altered that way (link 4's centroid at its frame origin, link 6's at
    (0, 0, -S6)): then, for any joints 4-6, the centre of mass of links 3..6 equals that
    of the 3-link arm's link 3 and the gravity torques on joints 1-3 agree.  The
    unaltered T3 must differ (the check has teeth)."""
    plant3, context3 = three
    plant6, context6 = t3
    total6 = sum(plant6.GetBodyByName(f"link{j}").default_mass() for j in range(1, 7))
    total3 = sum(plant3.GetBodyByName(f"link{j}").default_mass() for j in range(1, 4))
    assert total3 == pytest.approx(total6, rel=1e-12)
    assert total6 == pytest.approx(sum(MASS_LBM) * LBM, rel=1e-12)

    text = (URDF_DIR / "t3_776.urdf").read_text()
    text = _set_link_inertial_origin(text, "link4", "0 0 0")
    # (link 5's centroid is already at the wrist centre)
    text = _set_link_inertial_origin(text, "link6", f"0 0 {-S_IN[5] * IN!r}")
    moved, moved_context = load(text=text)
    max_difference = 0.0
    for q in random_q(seed=290, n=6):
        moved.SetPositions(moved_context, q)
        plant3.SetPositions(context3, q[:3])
        plant6.SetPositions(context6, q)
        np.testing.assert_allclose(
            _com_in_world(moved, moved_context, ["link3", "link4", "link5", "link6"]),
            _com_in_world(plant3, context3, ["link3"]),
            rtol=0, atol=1e-12)
        g_moved = moved.CalcGravityGeneralizedForces(moved_context)[:3]
        g_three = plant3.CalcGravityGeneralizedForces(context3)
        np.testing.assert_allclose(g_three, g_moved, rtol=0, atol=1e-8 * np.abs(g_moved).max())
        g_true = plant6.CalcGravityGeneralizedForces(context6)[:3]
        max_difference = max(max_difference, np.abs(g_true - g_three).max())
    assert max_difference > 1.0  # N m: the wrist centroid offsets do matter
