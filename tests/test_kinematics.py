"""Tests of systems/common/kinematics.py: Jacobians, bias accelerations and orientation errors.

Every test checks mathematics: Jacobians against finite differences of the pose,
``J̇ v`` against the time derivative of ``J v`` along a motion with ``v̇ = 0``, the four
orientation errors against their closed forms in (u, θ), and AutoDiffXd derivatives
against the float results.  The arms are defined here as URDF strings so the tests do
not depend on any project robot file.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RigidTransform_, RollPitchYaw, RollPitchYaw_, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from systems.common import kinematics as kin
from systems.common.validation import ParameterError

# ----------------------------------------------------------------------------- arms

_INERTIAL = """
    <inertial>
      <origin xyz="{c}"/>
      <mass value="{m}"/>
      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>
    </inertial>"""


def _arm_urdf(name: str, joints, ee_xyz="0.05 0.02 0.12", ee_rpy="0.3 -0.2 0.5") -> str:
    """URDF of a serial revolute chain welded to the world, ending in a frame link ``ee``.

    ``joints`` is a list of (origin xyz, origin rpy, axis) for each revolute joint; the
    last link carries a fixed joint (offset ``ee_xyz``, ``ee_rpy``) to a massless link ``ee``.
    """
    links, js = [], []
    parent = "world"
    for k, (xyz, rpy, axis) in enumerate(joints, start=1):
        child = f"link{k}"
        links.append(
            f'  <link name="{child}">'
            + _INERTIAL.format(c="0.02 0.01 0.05", m=1.0 + 0.3 * k, i=0.01 + 0.002 * k)
            + "\n  </link>"
        )
        js.append(
            f'  <joint name="joint{k}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>\n    <axis xyz="{axis}"/>\n'
            f'    <limit lower="-3.14" upper="3.14" effort="100" velocity="10"/>\n'
            "  </joint>"
        )
        parent = child
    links.append('  <link name="ee"/>')
    js.append(
        '  <joint name="ee_joint" type="fixed">\n'
        f'    <parent link="{parent}"/>\n    <child link="ee"/>\n'
        f'    <origin xyz="{ee_xyz}" rpy="{ee_rpy}"/>\n  </joint>'
    )
    body = "\n".join(links + js)
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}\n</robot>\n'


# A 6-DOF spatial arm: axes z, y, y, x, z, x with offsets in every direction.
ARM6 = _arm_urdf(
    "arm6",
    [
        ("0 0 0.3", "0 0 0", "0 0 1"),
        ("0.05 0.1 0.1", "0 0 0", "0 1 0"),
        ("0.4 0 0.02", "0.1 0 0", "0 1 0"),
        ("0.3 -0.05 0", "0 0.2 0", "1 0 0"),
        ("0.1 0 0.03", "0 0 0.3", "0 0 1"),
        ("0.08 0.02 0", "0 0 0", "1 0 0"),
    ],
)

# A 3-DOF arm (z, y, y) for the position-only 3×3 Jacobian.
ARM3 = _arm_urdf(
    "arm3",
    [
        ("0 0 0.3", "0 0 0", "0 0 1"),
        ("0 0.12 0.05", "0 0 0", "0 1 0"),
        ("0.45 0 0", "0 0 0", "0 1 0"),
    ],
    ee_xyz="0.35 0 0.02",
)


class Arm:
    """A float plant and its AutoDiffXd twin, with contexts and the ``ee`` frames."""

    def __init__(self, urdf: str):
        self.plant = MultibodyPlant(0.0)
        Parser(self.plant).AddModelsFromString(urdf, "urdf")
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.ee = self.plant.GetFrameByName("ee")
        self.nq = self.plant.num_positions()
        self.nv = self.plant.num_velocities()
        self.plant_ad = self.plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()
        self.ee_ad = self.plant_ad.GetFrameByName("ee")

    def set(self, q, v=None):
        self.plant.SetPositions(self.context, np.asarray(q, dtype=float))
        if v is not None:
            self.plant.SetVelocities(self.context, np.asarray(v, dtype=float))
        return self.context

    def X(self, q) -> RigidTransform:
        return kin.pose(self.plant, self.set(q), self.ee)


@pytest.fixture(scope="module")
def arm6():
    return Arm(ARM6)


@pytest.fixture(scope="module")
def arm3():
    return Arm(ARM3)


def _vee(S):
    """Vector of a (nearly) skew-symmetric 3×3 matrix, from its skew part."""
    A = 0.5 * (S - S.T)
    return np.array([A[2, 1], A[0, 2], A[1, 0]])


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rot(u, theta):
    """Rodrigues' formula: rotation by ``theta`` about the unit axis ``u``."""
    K = _skew(u)
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def _random_axis(rng):
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


def _random_rotation(rng):
    return _rot(_random_axis(rng), rng.uniform(0.0, np.pi))


def _ad(x, grad=None):
    """AutoDiffXd array of ``x`` (any shape) with the given or identity-seeded gradients."""
    x = np.asarray(x, dtype=float)
    if grad is None:
        return InitializeAutoDiff(x.reshape(-1)).reshape(x.shape)
    grads = np.asarray(grad, float).reshape(x.size, -1)
    flat = [AutoDiffXd(v, g) for v, g in zip(x.reshape(-1), grads)]
    return np.array(flat, dtype=object).reshape(x.shape)


# -------------------------------------------------------------------------- rows


def test_task_rows_names_and_order():
    assert kin.task_rows("full") == (0, 1, 2, 3, 4, 5)
    assert kin.task_rows("position") == (3, 4, 5)
    assert kin.task_rows("orientation") == (0, 1, 2)
    assert kin.task_rows("xy") == (3, 4)
    assert kin.task_rows("planar") == (2, 3, 4)
    assert kin.task_rows([5, 0, np.int64(3)]) == (5, 0, 3)
    assert kin.task_rows(np.array([2, 3])) == (2, 3)


@pytest.mark.parametrize("bad", [[7], [0, 0], [-1], [], "elbow", [1.5], [True], 3])
def test_task_rows_rejects_invalid(bad):
    with pytest.raises(ValueError, match="rows"):
        kin.task_rows(bad)


def test_jacobian_rejects_invalid_rows(arm6):
    ctx = arm6.set(np.zeros(arm6.nq))
    for bad in ([6], [1, 2, 1], "yaw"):
        with pytest.raises(ValueError, match="rows"):
            kin.jacobian(arm6.plant, ctx, arm6.ee, rows=bad)


def test_unknown_orientation_kind_raises():
    with pytest.raises(ValueError, match="kind"):
        kin.orientation_error(np.eye(3), np.eye(3), kind="euler")
    X = RigidTransform()
    with pytest.raises(ValueError, match="orientation"):
        kin.task_error(X, X, "full", orientation="euler")


def test_orientation_error_rejects_bad_shape():
    with pytest.raises(ValueError, match="R_d"):
        kin.orientation_error(np.eye(2), np.eye(3))
    with pytest.raises(ValueError, match="R"):
        kin.orientation_error(np.eye(3), np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="R: expected a proper rotation"):
        kin.orientation_error(np.eye(3), 1.1 * np.eye(3))
    with pytest.raises(ValueError, match="R_d: expected a proper rotation"):
        kin.orientation_error(-np.eye(3), np.eye(3))


# ---------------------------------------------------------------------- Jacobians


def _fd_jacobian(arm: Arm, q, h=1e-6):
    """Central differences of the pose: rows [ω; v] from dR/dq Rᵀ and dp/dq."""
    X0 = arm.X(q)
    R0 = X0.rotation().matrix()
    J = np.zeros((6, arm.nq))
    for i in range(arm.nq):
        dq = np.zeros(arm.nq)
        dq[i] = h
        Xp, Xm = arm.X(q + dq), arm.X(q - dq)
        dR = (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * h)
        J[:3, i] = _vee(dR @ R0.T)
        J[3:, i] = (Xp.translation() - Xm.translation()) / (2 * h)
    return J


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_finite_differences_of_pose(arm6, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, arm6.nq)
    J_fd = _fd_jacobian(arm6, q)
    J = kin.jacobian(arm6.plant, arm6.set(q), arm6.ee)
    assert J.shape == (6, arm6.nv)
    np.testing.assert_allclose(J, J_fd, atol=1e-6)
    # Row selection picks the same rows, in the requested order.
    for rows, expected in [("position", J[3:]), ("orientation", J[:3]), ([4, 0], J[[4, 0]])]:
        np.testing.assert_allclose(kin.jacobian(arm6.plant, arm6.context, arm6.ee, rows), expected)


def test_position_jacobian_of_3dof_arm_is_square_and_matches_fd(arm3):
    q = np.array([0.4, -0.6, 1.2])  # elbow bent: away from the singular stretched arm
    Jp = kin.jacobian(arm3.plant, arm3.set(q), arm3.ee, "position")
    assert Jp.shape == (3, 3)
    np.testing.assert_allclose(Jp, _fd_jacobian(arm3, q)[3:], atol=1e-6)
    # Full rank here (a square, invertible task Jacobian).
    assert abs(np.linalg.det(Jp)) > 1e-3


@pytest.mark.parametrize("arm_name", ["arm6", "arm3"])
def test_jdot_v_is_time_derivative_of_jv(arm_name, request):
    arm = request.getfixturevalue(arm_name)
    rng = np.random.default_rng(11)
    q0 = rng.uniform(-np.pi, np.pi, arm.nq)
    v = rng.uniform(-1.5, 1.5, arm.nv)

    def Jv(t):  # along q(t) = q0 + v t, v constant: d/dt (J v) = J̇ v
        return kin.jacobian(arm.plant, arm.set(q0 + v * t), arm.ee) @ v

    h = 1e-4
    fd = (Jv(h) - Jv(-h)) / (2 * h)
    jdv = kin.jdot_v(arm.plant, arm.set(q0, v), arm.ee)
    assert jdv.shape == (6,)
    np.testing.assert_allclose(jdv, fd, atol=1e-5)
    np.testing.assert_allclose(kin.jdot_v(arm.plant, arm.context, arm.ee, "xy"), jdv[[3, 4]])
    assert np.abs(jdv).max() > 1e-2  # the check is not vacuous


def test_task_velocity_equals_jacobian_times_v(arm6):
    rng = np.random.default_rng(5)
    q, v = rng.uniform(-3, 3, arm6.nq), rng.uniform(-1, 1, arm6.nv)
    ctx = arm6.set(q, v)
    J = kin.jacobian(arm6.plant, ctx, arm6.ee)
    np.testing.assert_allclose(kin.task_velocity(arm6.plant, ctx, arm6.ee), J @ v, atol=1e-12)
    V_51 = kin.task_velocity(arm6.plant, ctx, arm6.ee, [5, 1])
    np.testing.assert_allclose(V_51, (J @ v)[[5, 1]], atol=1e-12)


def test_pose_relative_to_other_frame(arm6):
    rng = np.random.default_rng(6)
    ctx = arm6.set(rng.uniform(-3, 3, arm6.nq))
    A = arm6.plant.GetFrameByName("link2")
    X_WE = kin.pose(arm6.plant, ctx, arm6.ee)
    X_WA = kin.pose(arm6.plant, ctx, A)
    X_AE = kin.pose(arm6.plant, ctx, arm6.ee, A)
    X_AE_expected = X_WA.inverse() @ X_WE
    np.testing.assert_allclose(X_AE_expected.GetAsMatrix4(), X_AE.GetAsMatrix4(), atol=1e-12)


# ---------------------------------------------------------------- AutoDiff plants


@pytest.mark.parametrize("arm_name", ["arm6", "arm3"])
def test_autodiff_plant_matches_float_and_pose_gradient_is_jacobian(arm_name, request):
    arm = request.getfixturevalue(arm_name)
    rng = np.random.default_rng(21)
    q, v = rng.uniform(-3, 3, arm.nq), rng.uniform(-1, 1, arm.nv)
    ctx = arm.set(q, v)
    J = kin.jacobian(arm.plant, ctx, arm.ee)
    jdv = kin.jdot_v(arm.plant, ctx, arm.ee)

    arm.plant_ad.SetPositions(arm.context_ad, _ad(q))  # dq/dq = I
    arm.plant_ad.SetVelocities(arm.context_ad, _ad(v, np.zeros((arm.nv, arm.nq))))
    J_ad = kin.jacobian(arm.plant_ad, arm.context_ad, arm.ee_ad)
    assert J_ad.dtype == object and J_ad.shape == (6, arm.nv)
    np.testing.assert_allclose(ExtractValue(J_ad), J, atol=1e-14)
    jdv_ad = kin.jdot_v(arm.plant_ad, arm.context_ad, arm.ee_ad)
    np.testing.assert_allclose(ExtractValue(jdv_ad).reshape(-1), jdv, atol=1e-14)

    X_ad = kin.pose(arm.plant_ad, arm.context_ad, arm.ee_ad)
    # d p_WE / dq = translational rows of J (q̇ = v for revolute joints).
    np.testing.assert_allclose(ExtractGradient(X_ad.translation()), J[3:], atol=1e-12)
    # d R / dq_i Rᵀ = [ω_i]×, ω_i the i-th angular column.
    R_val = ExtractValue(X_ad.rotation().matrix())
    dR = np.stack([ExtractGradient(r) for r in X_ad.rotation().matrix()])  # (3, 3, nq)
    for i in range(arm.nq):
        np.testing.assert_allclose(_vee(dR[:, :, i] @ R_val.T), J[:3, i], atol=1e-12)


# ------------------------------------------------------------- orientation errors

CLOSED_FORM = {
    "angle_axis": lambda u, th: th * u,
    "rodrigues": lambda u, th: np.tan(th / 2) * u,
    "lwp": lambda u, th: np.sin(th) * u,
    "quaternion": lambda u, th: np.sin(th / 2) * u,
}
SLOPE_AT_ZERO = {"angle_axis": 1.0, "rodrigues": 0.5, "lwp": 1.0, "quaternion": 0.5}


def test_orientation_error_names():
    assert set(kin.ORIENTATION_ERRORS) == set(CLOSED_FORM)


def _as_scalar(M, scalar, rng):
    """Matrix as float, as RotationMatrix, or as AutoDiffXd with random gradients."""
    if scalar == "float":
        return M
    if scalar == "RotationMatrix":
        return RotationMatrix(M)
    return _ad(M, rng.normal(size=(9, 2)))


@pytest.mark.parametrize("scalar", ["float", "RotationMatrix", "autodiff"])
@pytest.mark.parametrize("kind", kin.ORIENTATION_ERRORS)
def test_orientation_error_matches_closed_form(kind, scalar):
    rng = np.random.default_rng(100)
    for _ in range(20):
        u = _random_axis(rng)
        theta = rng.uniform(1e-3, 0.95 * np.pi)
        R = _random_rotation(rng)
        R_d = _rot(u, theta) @ R  # R_e = R_d Rᵀ = Rot(u, θ)
        e = kin.orientation_error(_as_scalar(R_d, scalar, rng), _as_scalar(R, scalar, rng), kind)
        e_val = ExtractValue(e).reshape(-1) if scalar == "autodiff" else e
        assert e.shape == (3,)
        np.testing.assert_allclose(e_val, CLOSED_FORM[kind](u, theta), atol=1e-9)


def test_lwp_equals_half_sum_of_column_cross_products():
    rng = np.random.default_rng(7)
    for _ in range(20):
        u, theta = _random_axis(rng), rng.uniform(0.0, np.pi)
        R = _random_rotation(rng)
        R_d = _rot(u, theta) @ R
        (n, s, a), (n_d, s_d, a_d) = R.T, R_d.T
        half_sum = 0.5 * (np.cross(n, n_d) + np.cross(s, s_d) + np.cross(a, a_d))
        np.testing.assert_allclose(half_sum, np.sin(theta) * u, atol=1e-12)
        np.testing.assert_allclose(kin.orientation_error(R_d, R, "lwp"), half_sum, atol=1e-12)


@pytest.mark.parametrize("kind", kin.ORIENTATION_ERRORS)
def test_orientation_error_at_zero_is_zero_with_expected_slope(kind):
    """R = Rot(δ) R_d gives R_e = Rot(−δ): de/dδ = −c I with c = 1 or ½ at δ = 0."""
    rng = np.random.default_rng(8)
    R_d = _random_rotation(rng)
    delta = _ad(np.zeros(3))  # roll-pitch-yaw at 0: dR/dδ_k = [e_k]× R_d
    R = RollPitchYaw_[AutoDiffXd](delta).ToRotationMatrix().matrix() @ R_d
    e = kin.orientation_error(R_d, R, kind)
    assert np.all(ExtractValue(e) == 0.0)
    G = ExtractGradient(e)
    assert np.all(np.isfinite(G))
    np.testing.assert_allclose(G, -SLOPE_AT_ZERO[kind] * np.eye(3), atol=1e-12)
    # Same with both arguments AutoDiffXd and R exactly equal to R_d.
    R_ad = _ad(R_d, rng.normal(size=(9, 4)))
    e2 = kin.orientation_error(R_ad, R_ad, kind)
    assert np.all(ExtractValue(e2) == 0.0) and np.all(ExtractGradient(e2) == 0.0)


@pytest.mark.parametrize("theta", [1e-9, 5e-5, 1.999e-4, 2.001e-4, 1e-2, 0.7, 2.5])
@pytest.mark.parametrize("kind", kin.ORIENTATION_ERRORS)
def test_orientation_error_gradient_matches_finite_differences(kind, theta):
    """AutoDiff gradients (incl. the small-angle series branch of θu) vs central differences."""
    rng = np.random.default_rng(9)
    u, R0 = _random_axis(rng), _random_rotation(rng)
    R_d = _rot(u, theta) @ R0

    def R_of(x):  # R = RPY(x) R0, so the error angle stays ≈ θ for small x
        return RollPitchYaw_[float](x).ToRotationMatrix().matrix() @ R0

    x0 = np.zeros(3)
    R_ad = RollPitchYaw_[AutoDiffXd](_ad(x0)).ToRotationMatrix().matrix() @ R0
    e = kin.orientation_error(R_d, R_ad, kind)
    np.testing.assert_allclose(ExtractValue(e).reshape(-1), CLOSED_FORM[kind](u, theta), atol=1e-12)
    h = 1e-6 * max(theta, 1.0) if theta > 1e-3 else 1e-9
    G_fd = np.zeros((3, 3))
    for k in range(3):
        dx = np.zeros(3)
        dx[k] = h
        G_fd[:, k] = (kin.orientation_error(R_d, R_of(x0 + dx), kind)
                      - kin.orientation_error(R_d, R_of(x0 - dx), kind)) / (2 * h)
    np.testing.assert_allclose(ExtractGradient(e), G_fd, atol=1e-6)


def test_angle_axis_continuous_across_series_threshold():
    rng = np.random.default_rng(10)
    u = _random_axis(rng)
    for theta in [1e-12, 1e-8, 1.9999e-4, 2e-4, 2.0001e-4, 3e-4]:
        e = kin.orientation_error(_rot(u, theta), np.eye(3), "angle_axis")
        np.testing.assert_allclose(e, theta * u, rtol=1e-8, atol=1e-18)


def test_rodrigues_raises_at_half_turn():
    R_d = _rot(np.array([0.0, 0.0, 1.0]), np.pi)
    with pytest.raises(ValueError, match="rodrigues"):
        kin.orientation_error(R_d, np.eye(3), "rodrigues")
    # The other three stay finite at θ = π.
    for kind in ("angle_axis", "lwp", "quaternion"):
        assert np.all(np.isfinite(kin.orientation_error(R_d, np.eye(3), kind)))


@pytest.mark.parametrize("kind", kin.ORIENTATION_ERRORS)
def test_orientation_error_drives_rotation_to_target(kind):
    """Sign convention: integrating ω_W = e(R_d, R), Ṙ = [ω]× R, makes θ decrease to 0."""
    rng = np.random.default_rng(12)
    R = _random_rotation(rng)
    R_d = _rot(_random_axis(rng), 2.0) @ R
    dt = 0.1
    angles = []
    for _ in range(200):
        w = kin.orientation_error(R_d, R, kind)
        R = _rot(w / max(np.linalg.norm(w), 1e-300), np.linalg.norm(w) * dt) @ R
        angles.append(np.arccos(np.clip((np.trace(R_d @ R.T) - 1) / 2, -1, 1)))
    assert np.all(np.diff(angles) < 1e-7)  # arccos resolves angles to ~1e-8
    assert angles[-1] < 1e-3


# ------------------------------------------------------------------- task errors


def test_position_error_is_difference():
    np.testing.assert_allclose(kin.position_error([1, 2, 3], [0.5, -1, 4]), [0.5, 3, -1])
    with pytest.raises(ValueError, match="p_d"):
        kin.position_error([1, 2], [0, 0, 0])


@pytest.mark.parametrize("kind", kin.ORIENTATION_ERRORS)
def test_task_error_rows_and_order(kind):
    rng = np.random.default_rng(13)
    u, theta = _random_axis(rng), 0.8
    R = _random_rotation(rng)
    p, p_d = rng.normal(size=3), rng.normal(size=3)
    X_WE = RigidTransform(RotationMatrix(R), p)
    X_WD = RigidTransform(RotationMatrix(_rot(u, theta) @ R), p_d)
    full = kin.task_error(X_WD, X_WE, "full", orientation=kind)
    np.testing.assert_allclose(full[:3], CLOSED_FORM[kind](u, theta), atol=1e-12)
    np.testing.assert_allclose(full[3:], p_d - p, atol=1e-15)
    np.testing.assert_allclose(kin.task_error(X_WD, X_WE, "position"), p_d - p, atol=1e-15)
    np.testing.assert_allclose(kin.task_error(X_WD, X_WE, "xy"), (p_d - p)[:2], atol=1e-15)
    np.testing.assert_allclose(kin.task_error(X_WD, X_WE, [5, 1], kind), full[[5, 1]], atol=1e-15)
    np.testing.assert_allclose(kin.task_error(X_WE, X_WE, "full", kind), np.zeros(6), atol=1e-15)


def test_task_error_with_autodiff_pose_has_minus_jacobian_gradient(arm6):
    """d e / dq at X_WE = X_WD is −J for the first-order-exact kinds (θu, u sin θ)."""
    rng = np.random.default_rng(14)
    q = rng.uniform(-3, 3, arm6.nq)
    J = kin.jacobian(arm6.plant, arm6.set(q), arm6.ee)
    X_WD = kin.pose(arm6.plant, arm6.context, arm6.ee)
    arm6.plant_ad.SetPositions(arm6.context_ad, _ad(q))
    X_ad = kin.pose(arm6.plant_ad, arm6.context_ad, arm6.ee_ad)
    assert isinstance(X_ad, RigidTransform_[AutoDiffXd])
    for kind, c in SLOPE_AT_ZERO.items():
        e = kin.task_error(X_WD, X_ad, "full", orientation=kind)
        assert e.dtype == object
        np.testing.assert_allclose(ExtractValue(e).reshape(-1), np.zeros(6), atol=1e-14)
        G = ExtractGradient(e)
        np.testing.assert_allclose(G[:3], -c * J[:3], atol=1e-10)
        np.testing.assert_allclose(G[3:], -J[3:], atol=1e-12)


@pytest.mark.parametrize("rows", ["full", "position", "orientation", "xy", [5, 0, 3]])
@pytest.mark.parametrize("kind", ["angle_axis", "quaternion", "lwp", "rodrigues"])
def test_desired_pose_error_is_task_error_on_the_pose_vector(rows, kind):
    """The per-sample kernel the blocks use (12-vector desired pose) equals task_error."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from systems.common.kinematics import desired_pose_error, pose_vector, task_error, task_rows

    rng = np.random.default_rng(7)
    for _ in range(5):
        X_WD = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        X_WE = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        expected = task_error(X_WD, X_WE, rows, kind)
        got = desired_pose_error(pose_vector(X_WD), X_WE, list(task_rows(rows)), kind)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("rows", ["full", "position", "orientation", "xy", [5, 0, 3], [4, 3]])
@pytest.mark.parametrize("kind", ["angle_axis", "quaternion", "lwp", "rodrigues"])
@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_float_pose_error_is_desired_pose_error(rows, kind, scale):
    """The kernel with its choices resolved once gives the general per-sample error to
    the last bit, and the pose's translation."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from systems.common.kinematics import (desired_pose_error, float_pose_error, pose_vector,
                                    task_rows)

    error = float_pose_error(rows, kind, scale)
    rng = np.random.default_rng(11)
    for _ in range(5):
        X_WD = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        X_WE = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        pose_d = pose_vector(X_WD)
        e, p = error(pose_d, X_WE)
        expected = desired_pose_error(pose_d, X_WE, list(task_rows(rows)), kind, scale)
        assert np.array_equal(e, expected)
        assert np.array_equal(p, X_WE.translation())


def test_float_pose_error_checks_its_choices():
    from systems.common.kinematics import float_pose_error

    with pytest.raises(ParameterError, match="orientation"):
        float_pose_error("full", "euler")
    with pytest.raises(ParameterError, match="rows"):
        float_pose_error([7], "quaternion")


def _random_rotations(count, seed):
    rng = np.random.default_rng(seed)
    out = [RotationMatrix(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3))).matrix()
           for _ in range(count)]
    # every branch of the conversion: near the identity (trace form), and half-turns
    # about x, y and z (each diagonal-led form), slightly perturbed
    for axis in np.eye(3):
        for angle in (np.pi, np.pi - 1e-3, 1e-9):
            out.append(RotationMatrix(AngleAxis(angle, axis)).matrix())
    return out


def test_float_quaternion_matches_drake():
    """The plain-float conversion of the controller's hot path gives Drake's quaternion
    (``RotationMatrix.ToQuaternion``, made canonical with q_w >= 0) to rounding, on
    random rotations and on each branch of the conversion."""
    from systems.common.kinematics import float_quaternion
    for R in _random_rotations(200, 3):
        q = RotationMatrix(R).ToQuaternion()
        w_ref, v_ref = q.w(), np.asarray(q.xyz())
        if w_ref < 0:
            w_ref, v_ref = -w_ref, -v_ref
        w, v = float_quaternion(np.asarray(R))
        assert w >= 0.0
        if w_ref < 1e-12:  # a half-turn: q and -q are both canonical
            sign = np.sign(v_ref @ v)
            v_ref = sign * v_ref
        np.testing.assert_allclose(w, w_ref, atol=1e-15)
        np.testing.assert_allclose(v, v_ref, atol=2e-15)
        np.testing.assert_allclose(w * w + v @ v, 1.0, atol=4e-16)


@pytest.mark.parametrize("kind", ["quaternion", "rodrigues", "angle_axis"])
@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_desired_pose_error_float_path_matches_the_autodiff_path(kind, scale):
    """The controllers' float path of ``desired_pose_error`` gives the values of the
    scalar-generic path (AutoDiffXd entries, Drake's own quaternion conversion), for every
    task row selection with an angular row."""
    rng = np.random.default_rng(7)
    for R_d, R in zip(_random_rotations(30, 11), _random_rotations(30, 12)):
        if kind == "rodrigues" and np.trace(R_d @ R.T) < -0.9:
            continue  # tan(θ/2) near θ = π: refused by design
        p_d, p = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        pose_d = kin.pose_vector(RigidTransform(RotationMatrix(R_d), p_d))
        X = RigidTransform(RotationMatrix(R), p)
        X_ad = X.cast[AutoDiffXd]()
        for rows in ([0, 1, 2, 3, 4, 5], [0, 1, 2], [2, 3, 5]):
            fast = kin.desired_pose_error(pose_d, X, rows, kind, scale)
            general = ExtractValue(kin.desired_pose_error(pose_d, X_ad, rows, kind, scale))
            np.testing.assert_allclose(fast, general.reshape(-1), atol=1e-14)
