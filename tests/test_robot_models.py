"""Kinematic and inertial checks of the robot descriptions in ``diagrams.urdf``.

Every model is loaded with plain pydrake and compared against closed-form
expressions written out independently here (modified-DH matrix products for
the PUMA 560, sums of cosines/sines for the planar arms).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from model_helpers import (  # noqa: E402
    URDF_DIR, all_bodies, frame_pose, load, modified_dh, random_q,
)


N_SAMPLES = 25
POS_TOL = 1e-9
ROT_TOL = 1e-9


# --------------------------------------------------------------------------
# loading helpers
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def puma():
    return load(filename="puma560.urdf")


@pytest.fixture(scope="module")
def two_link():
    return load(filename="planar_2link.urdf")


@pytest.fixture(scope="module")
def four_link():
    return load(filename="planar_4link.urdf")






# --------------------------------------------------------------------------
# package map
# --------------------------------------------------------------------------
def test_package_xml_names_the_package():
    parser = Parser(MultibodyPlant(0.0))
    parser.package_map().PopulateFromFolder(str(URDF_DIR))
    assert parser.package_map().Contains("manipulator_diagrams")
    resolved = Path(parser.package_map().GetPath("manipulator_diagrams"))
    assert resolved.resolve() == URDF_DIR.resolve()


# --------------------------------------------------------------------------
# PUMA 560, modified DH (Craig): T = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)
# --------------------------------------------------------------------------
DEG = np.pi / 180.0
#                alpha_{i-1}  a_{i-1}    d_i
PUMA_MDH = [
    (0.0, 0.0, 0.0),
    (-90 * DEG, 0.0, 0.2435),
    (0.0, 0.4318, -0.0934),
    (90 * DEG, -0.0203, 0.4331),
    (-90 * DEG, 0.0, 0.0),
    (90 * DEG, 0.0, 0.0),
]


def puma_mdh_frames(q):
    """Closed-form ^0T_i for i = 1..6 (list of 4x4 arrays)."""
    T = np.eye(4)
    out = []
    for (alpha, a, d), theta in zip(PUMA_MDH, q):
        T = T @ modified_dh(alpha, a, theta, d)
        out.append(T)
    return out


def test_puma_forward_kinematics_matches_modified_dh(puma):
    plant, context = puma
    assert plant.num_positions() == 6
    for q in random_q(seed=560, n=6):
        plant.SetPositions(context, q)
        frames = puma_mdh_frames(q)
        for i, T in enumerate(frames, start=1):
            p, R = frame_pose(plant, context, f"link{i}")
            np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=POS_TOL)
            np.testing.assert_allclose(R, T[:3, :3], rtol=0, atol=ROT_TOL)
        # wrist_center (and the default tool frame) coincide with frame 6
        for name in ("wrist_center", "tool"):
            p, R = frame_pose(plant, context, name)
            np.testing.assert_allclose(p, frames[5][:3, 3], rtol=0, atol=POS_TOL)
            np.testing.assert_allclose(R, frames[5][:3, :3], rtol=0, atol=ROT_TOL)


def test_puma_readyframe_pose(puma):
    plant, context = puma
    plant.SetPositions(context, np.array([0, -90, 90, 0, 0, 0]) * DEG)
    p, R = frame_pose(plant, context, "wrist_center")
    np.testing.assert_allclose(p, [-0.0203, 0.1501, 0.8649], rtol=0, atol=1e-9)
    np.testing.assert_allclose(R, np.eye(3), rtol=0, atol=1e-9)


def test_puma_wrist_centre_stays_outside_shoulder_cylinder(puma):
    """Joint axes 2 and 3 are parallel to y1, and the offsets d2 + d3 are along
    that axis, so the wrist centre always has y1 = d2 + d3 = 0.1501 m in frame 1
    and hence px^2 + py^2 >= (d2 + d3)^2 in the base frame."""
    plant, context = puma
    r_min = 0.2435 - 0.0934
    link1 = plant.GetFrameByName("link1")
    wc = plant.GetFrameByName("wrist_center")
    radii = []
    for q in random_q(seed=1501, n=6, count=200):
        plant.SetPositions(context, q)
        p = wc.CalcPoseInWorld(context).translation()
        radii.append(np.hypot(p[0], p[1]))
        p_1 = wc.CalcPose(context, link1).translation()
        assert abs(p_1[1] - r_min) < 1e-12
    assert min(radii) >= r_min - 1e-12
    # The bound is attained (radius exactly d2 + d3) when the wrist centre is
    # over the joint-1 axis in frame 1, e.g. at the ready pose.
    plant.SetPositions(context, np.array([0, -90, 90, 0, 0, 0]) * DEG)
    p = wc.CalcPoseInWorld(context).translation()
    assert abs(np.hypot(p[0], p[1]) - np.hypot(-0.0203, r_min)) < 1e-12


def test_puma_limits_and_actuators(puma):
    plant, _ = puma
    lower = np.array([-160, -225, -45, -110, -100, -266]) * DEG
    upper = np.array([160, 45, 225, 170, 100, 266]) * DEG
    np.testing.assert_allclose(plant.GetPositionLowerLimits(), lower, atol=1e-12)
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), upper, atol=1e-12)
    assert plant.num_actuators() == 6
    rotor = [291e-6, 409e-6, 299e-6, 35e-6, 35e-6, 35e-6]
    gear = [-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686]
    for i in range(1, 7):
        actuator = plant.GetJointActuatorByName(f"motor{i}")
        assert actuator.joint().name() == f"joint{i}"
        assert actuator.default_rotor_inertia() == pytest.approx(rotor[i - 1])
        assert actuator.default_gear_ratio() == pytest.approx(gear[i - 1])


@pytest.mark.parametrize(
    "filename", ["puma560.urdf", "planar_2link.urdf", "planar_4link.urdf"]
)
def test_spatial_inertias_are_physically_valid(filename):
    plant, context = load(filename=filename)
    for body in all_bodies(plant):
        if body.index() == plant.world_body().index():
            continue  # the world body's default spatial inertia is NaN
        M = body.default_spatial_inertia()
        assert M.IsPhysicallyValid(), body.name()
    # ... and the inertia of the whole arm about the base origin is too.
    moving = [b.index() for b in all_bodies(plant) if b.name() not in ("world", "base")]
    total = plant.CalcSpatialInertia(context, plant.GetFrameByName("base"), moving)
    assert total.IsPhysicallyValid()
    assert total.get_mass() > 0


def _alter_link1_inertial(text: str, mass: float, ixx: float, iyy: float) -> str:
    """Change link1's mass, Ixx, Iyy in the URDF text (COM stays at the origin)."""
    block = re.search(r'<link name="link1">.*?</link>', text, flags=re.S)
    assert block is not None
    old = block.group(0)
    assert re.search(r'<origin xyz="0 0 0"', old), "link1 COM must be at the origin"
    new = re.sub(r'<mass value="[^"]*"/>', f'<mass value="{mass!r}"/>', old, count=1)
    new = re.sub(r'ixx="[^"]*"', f'ixx="{ixx!r}"', new, count=1)
    new = re.sub(r'iyy="[^"]*"', f'iyy="{iyy!r}"', new, count=1)
    assert new != old
    return text.replace(old, new)


def _dynamics_terms(plant, context, q):
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context)


def test_puma_link1_mass_and_transverse_inertia_do_not_enter_dynamics(puma):
    plant, context = puma
    text = (URDF_DIR / "puma560.urdf").read_text()
    altered, altered_context = load(text=_alter_link1_inertial(text, 7.5, 0.9, 0.6))
    # negative control: changing Izz of link 1 *must* show up in M11
    izz_text = re.sub(
        r'(<link name="link1">.*?)izz="0\.35"', r'\1izz="0.30"', text, count=1, flags=re.S
    )
    assert izz_text != text
    izz_plant, izz_context = load(text=izz_text)
    for q in random_q(seed=11, n=6):
        M, g = _dynamics_terms(plant, context, q)
        M_alt, g_alt = _dynamics_terms(altered, altered_context, q)
        np.testing.assert_allclose(M_alt, M, rtol=0, atol=1e-12)
        np.testing.assert_allclose(g_alt, g, rtol=0, atol=1e-12)
        M_izz, _ = _dynamics_terms(izz_plant, izz_context, q)
        assert M_izz[0, 0] - M[0, 0] == pytest.approx(-0.05, abs=1e-12)


# --------------------------------------------------------------------------
# planar two-link arm
# --------------------------------------------------------------------------
L1 = L2 = 0.5
M1 = M2 = 1.0
LC1, LC2 = L1 / 2, L2 / 2
I1, I2 = M1 * L1**2 / 12, M2 * L2**2 / 12


def test_two_link_forward_kinematics(two_link):
    plant, context = two_link
    assert plant.num_positions() == 2
    for q1, q2 in random_q(seed=2, n=2):
        plant.SetPositions(context, [q1, q2])
        p_elbow = np.array([L1 * np.cos(q1), L1 * np.sin(q1), 0.0])
        p_tip = p_elbow + [L2 * np.cos(q1 + q2), L2 * np.sin(q1 + q2), 0.0]
        np.testing.assert_allclose(frame_pose(plant, context, "link2")[0], p_elbow, atol=POS_TOL)
        np.testing.assert_allclose(frame_pose(plant, context, "tip")[0], p_tip, atol=POS_TOL)
    plant.SetPositions(context, [0.0, 0.0])
    np.testing.assert_allclose(frame_pose(plant, context, "tip")[0], [1.0, 0, 0], atol=POS_TOL)


def test_two_link_mass_matrix_closed_form(two_link):
    plant, context = two_link
    for q1, q2 in random_q(seed=22, n=2):
        plant.SetPositions(context, [q1, q2])
        c2 = np.cos(q2)
        m11 = I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2)
        m12 = I2 + M2 * (LC2**2 + L1 * LC2 * c2)
        m22 = I2 + M2 * LC2**2
        expected = np.array([[m11, m12], [m12, m22]])
        np.testing.assert_allclose(plant.CalcMassMatrix(context), expected, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------
# planar four-link arm
# --------------------------------------------------------------------------
L4 = 0.3
FOUR_LINK_FRAMES = ["link1_end", "link2_end", "link3_end", "tip"]


def four_link_points_x_convention(q):
    """Distal end of each link, URDF/x-axis convention."""
    psi = np.cumsum(q)
    return np.cumsum(L4 * np.stack([np.cos(psi), np.sin(psi)], axis=1), axis=0)


def four_link_points_paper_convention(q_paper):
    """Distal end of each link, paper convention (angles from the y-axis)."""
    phi = np.cumsum(q_paper)
    return np.cumsum(L4 * np.stack([np.sin(phi), np.cos(phi)], axis=1), axis=0)


def paper_to_urdf(q_paper):
    q = -np.asarray(q_paper, dtype=float)
    q[0] = np.pi / 2 - q_paper[0]
    return q


def test_four_link_forward_kinematics(four_link):
    plant, context = four_link
    assert plant.num_positions() == 4
    for q in random_q(seed=4, n=4):
        plant.SetPositions(context, q)
        points = four_link_points_x_convention(q)
        for name, pt in zip(FOUR_LINK_FRAMES, points):
            p = frame_pose(plant, context, name)[0]
            np.testing.assert_allclose(p, [pt[0], pt[1], 0.0], rtol=0, atol=POS_TOL)


def test_four_link_paper_convention_mapping(four_link):
    plant, context = four_link
    for q_paper in random_q(seed=44, n=4):
        plant.SetPositions(context, paper_to_urdf(q_paper))
        points = four_link_points_paper_convention(q_paper)
        for name, pt in zip(FOUR_LINK_FRAMES, points):
            p = frame_pose(plant, context, name)[0]
            np.testing.assert_allclose(p, [pt[0], pt[1], 0.0], rtol=0, atol=POS_TOL)


def test_four_link_paper_initial_posture(four_link):
    plant, context = four_link
    q0_paper = np.array([180, -30, -90, -30]) * DEG
    q0_urdf = paper_to_urdf(q0_paper)
    np.testing.assert_allclose(q0_urdf, np.array([-90, 30, 90, 30]) * DEG, atol=1e-15)
    plant.SetPositions(context, q0_urdf)
    tip = frame_pose(plant, context, "tip")[0]
    # phi = (180, 150, 60, 30) deg: x = 0.3 (0 + 1/2 + sqrt(3)/2 + 1/2),
    # y = 0.3 (-1 - sqrt(3)/2 + 1/2 + sqrt(3)/2) = -0.15
    exact = [0.3 * (1 + np.sqrt(3) / 2), -0.15, 0.0]
    np.testing.assert_allclose(tip, exact, rtol=0, atol=POS_TOL)
    np.testing.assert_allclose(tip[:2], [0.5598, -0.15], atol=1e-4)
