"""Trussarm's equivalent discrete model (systems.trussarm.chain) against independent
formulas: hand-written module kinematics, scipy's rotations and central differences."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from systems.trussarm import chain
from systems.trussarm.chain import (Task, axis_hessian, axis_jacobian, constraint_hessian,
                                    constraint_jacobian, constraints, forward_kinematics,
                                    module_rotation, module_rotation_derivatives,
                                    module_rotation_partial, position_hessian,
                                    position_jacobian, task_derivatives, tool_axis)
from systems.common.validation import ParameterError

RNG = np.random.default_rng(20000)
L0 = 0.4838  # the thesis's home module length (m); any positive length would do below


def random_q(n=4, rng=RNG, size=()):
    """Configurations inside the working ranges (|θ|, |φ| ≤ 0.7 rad, l in 0.40–0.53 m)."""
    q = np.empty(size + (3 * n,))
    q[..., 0::3] = rng.uniform(-0.7, 0.7, size + (n,))
    q[..., 1::3] = rng.uniform(-0.7, 0.7, size + (n,))
    q[..., 2::3] = rng.uniform(0.40, 0.53, size + (n,))
    return q


def central(f, q, h=1e-6):
    """Central differences of ``f`` w.r.t. ``q``, the new axis last."""
    cols = []
    for j in range(q.size):
        e = np.zeros_like(q)
        e[j] = h
        cols.append((np.asarray(f(q + e)) - np.asarray(f(q - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def rx(a):
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


TOOLS = [chain.PEN_TOOL, (0.0, 0.0, 0.0), (0.05, -0.1, 0.2)]


# --------------------------------------------------------------------------- rotations

def test_module_rotation_is_rx_then_ry():
    for theta, phi in RNG.uniform(-1.2, 1.2, (10, 2)):
        Q = module_rotation(theta, phi)
        # intrinsic X then Y: R_x(θ) R_y(φ)
        assert np.allclose(Q, Rotation.from_euler("XY", [theta, phi]).as_matrix(), atol=1e-14)
        assert np.allclose(Q, rx(theta) @ ry(phi), atol=1e-14)
        # the notes' top-plane normal n̂₂ = Q k = [sφ, −sθcφ, cθcφ]
        n2 = [np.sin(phi), -np.sin(theta) * np.cos(phi), np.cos(theta) * np.cos(phi)]
        assert np.allclose(Q[:, 2], n2, atol=1e-14)


def test_module_rotation_broadcasts():
    theta = RNG.uniform(-1, 1, (4, 5))
    phi = RNG.uniform(-1, 1, (5,))
    Q = module_rotation(theta, phi)
    assert Q.shape == (4, 5, 3, 3)
    assert np.allclose(Q[2, 3], rx(theta[2, 3]) @ ry(phi[3]), atol=1e-14)
    assert np.allclose(np.einsum("...ji,...jk->...ik", Q, Q), np.eye(3), atol=1e-13)
    assert np.allclose(np.linalg.det(Q), 1.0)


def test_module_rotation_derivatives_match_differences():
    h = 1e-6
    for theta, phi in RNG.uniform(-1.2, 1.2, (5, 2)):
        d_theta, d_phi = module_rotation_derivatives(theta, phi)
        fd_theta = (module_rotation(theta + h, phi) - module_rotation(theta - h, phi)) / (2 * h)
        fd_phi = (module_rotation(theta, phi + h) - module_rotation(theta, phi - h)) / (2 * h)
        assert np.allclose(d_theta, fd_theta, atol=1e-9)
        assert np.allclose(d_phi, fd_phi, atol=1e-9)
        assert np.allclose(module_rotation_partial(theta, phi), module_rotation(theta, phi))
        assert np.allclose(module_rotation_partial(theta, phi, 1, 0), d_theta)
        # second partials: differences of the first ones
        for a, b, f, step in [(2, 0, lambda t: module_rotation_partial(t, phi, 1, 0), "t"),
                              (1, 1, lambda p: module_rotation_partial(theta, p, 1, 0), "p"),
                              (0, 2, lambda p: module_rotation_partial(theta, p, 0, 1), "p")]:
            x = theta if step == "t" else phi
            fd = (f(x + h) - f(x - h)) / (2 * h)
            assert np.allclose(module_rotation_partial(theta, phi, a, b), fd, atol=1e-9)


# --------------------------------------------------------------------------- forward kinematics

@pytest.mark.parametrize("n", [1, 2, 4, 6])
@pytest.mark.parametrize("tool", TOOLS)
def test_home_is_the_stacked_height_plus_the_tool(n, tool):
    q = np.tile([0.0, 0.0, L0], n)
    x, R = forward_kinematics(q, tool=tool)
    assert np.allclose(R, np.eye(3), atol=1e-15)
    assert np.allclose(x, np.array(tool) + [0.0, 0.0, n * L0], atol=1e-14)


def test_default_tool_is_the_thesis_pen():
    q = np.tile([0.0, 0.0, L0], 4)
    x, _ = forward_kinematics(q)
    assert np.allclose(x, [-0.15, 0.28, 4 * L0])


@pytest.mark.parametrize("tool", TOOLS)
def test_one_module_by_hand(tool):
    t = np.array(tool)
    for theta, phi, length in RNG.uniform([-1, -1, 0.3], [1, 1, 0.6], (10, 3)):
        # independent formula: the top centre is the half-length along k plus the
        # half-length along the top normal n̂₂; the tool is carried by the top frame
        n2 = np.array([np.sin(phi), -np.sin(theta) * np.cos(phi),
                       np.cos(theta) * np.cos(phi)])
        top = 0.5 * length * (np.array([0, 0, 1.0]) + n2)
        Rm = Rotation.from_euler("XY", [theta, phi]).as_matrix()
        x, R = forward_kinematics([theta, phi, length], tool=tool)
        assert np.allclose(x, top + Rm @ t, atol=1e-14)
        assert np.allclose(R, Rm, atol=1e-14)
        # the module translation has length l cos(tilt/2) and bisects k and n̂₂
        tilt = np.arccos(n2[2])
        assert np.isclose(np.linalg.norm(top), length * np.cos(tilt / 2))


def test_chain_composes_module_frames():
    t = np.array(chain.PEN_TOOL)
    for q in random_q(3, size=(5,)):
        frames, x, A = [], np.zeros(3), np.eye(3)
        for i in range(3):
            th, ph, ln = q[3 * i:3 * i + 3]
            Qi = rx(th) @ ry(ph)
            x = x + A @ (0.5 * ln * (np.eye(3) + Qi) @ [0, 0, 1.0])
            A = A @ Qi
        xf, Rf = forward_kinematics(q, tool=t)
        assert np.allclose(xf, x + A @ t, atol=1e-13)
        assert np.allclose(Rf, A, atol=1e-13)
        assert np.allclose(tool_axis(q), A[:, 2], atol=1e-13)


def test_batch_forward_kinematics_equals_single_configurations():
    Q = random_q(4, size=(40,))
    x, R = forward_kinematics(Q, tool=chain.PEN_TOOL)
    assert x.shape == (40, 3) and R.shape == (40, 3, 3)
    for k in range(40):
        xk, Rk = forward_kinematics(Q[k], tool=chain.PEN_TOOL)
        assert np.allclose(x[k], xk, atol=1e-14) and np.allclose(R[k], Rk, atol=1e-14)
    Q2 = random_q(2, size=(2, 3))
    x2, R2 = forward_kinematics(Q2, tool=(0, 0, 0))
    assert x2.shape == (2, 3, 3) and R2.shape == (2, 3, 3, 3)
    assert np.allclose(x2[1, 2], forward_kinematics(Q2[1, 2], tool=(0, 0, 0))[0])


def test_batch_of_the_workspace_size_runs_as_one_array_call():
    """3^10 configurations of 4 modules at once (the workspace code uses 3^12)."""
    Q = random_q(4, size=(3 ** 10,))
    x, R = forward_kinematics(Q, tool=(0.0, 0.0, 0.0))
    assert x.shape == (3 ** 10, 3)
    for k in (0, 777, 3 ** 10 - 1):
        assert np.allclose(x[k], forward_kinematics(Q[k], tool=(0.0, 0.0, 0.0))[0], atol=1e-14)
    assert np.allclose(np.einsum("nij,nik->njk", R, R), np.eye(3), atol=1e-12)


# --------------------------------------------------------------------------- Jacobians

@pytest.mark.parametrize("tool", TOOLS)
def test_position_jacobian_matches_central_differences(tool):
    for q in random_q(4, size=(4,)):
        J = position_jacobian(q, tool=tool)
        fd = central(lambda z: forward_kinematics(z, tool=tool)[0], q)
        assert J.shape == (3, 12)
        assert np.allclose(J, fd, atol=1e-8)


def test_position_jacobian_columns_are_joint_screws():
    """∂x/∂θⱼ = ω × (x − oⱼ): ω the joint axis, oⱼ the universal joint, half the module
    length above the module's base centre (the first prismatic half comes before it)."""
    q = random_q(4)
    t = np.array(chain.PEN_TOOL)
    x, _ = forward_kinematics(q, tool=t)
    J = position_jacobian(q, tool=t)
    for j in range(4):
        base, A = forward_kinematics(q[:3 * j], tool=(0, 0, 0)) if j else (np.zeros(3), np.eye(3))
        Qx = rx(q[3 * j])
        pivot = base + A @ [0.0, 0.0, 0.5 * q[3 * j + 2]]
        assert np.allclose(J[:, 3 * j], np.cross(A @ [1, 0, 0.0], x - pivot), atol=1e-12)
        assert np.allclose(J[:, 3 * j + 1], np.cross(A @ Qx @ [0, 1, 0.0], x - pivot),
                           atol=1e-12)


def test_batch_jacobian_equals_single():
    Q = random_q(3, size=(6,))
    J = position_jacobian(Q, tool=chain.PEN_TOOL)
    assert J.shape == (6, 3, 9)
    for k in range(6):
        assert np.allclose(J[k], position_jacobian(Q[k], tool=chain.PEN_TOOL), atol=1e-14)


def test_axis_jacobian_matches_central_differences():
    for q in random_q(4, size=(3,)):
        Ja = axis_jacobian(q)
        assert np.allclose(Ja, central(tool_axis, q), atol=1e-8)
        assert np.allclose(Ja[:, 2::3], 0.0)            # lengths do not turn the tool
        assert np.allclose(tool_axis(q) @ Ja, 0.0, atol=1e-12)  # R k stays a unit vector


@pytest.mark.parametrize("rows", [(), (0,), (2,), (0, 1), (1, 2)])
def test_orientation_rows(rows):
    n_d = np.array([0.2, -0.3, 0.9])
    task = Task(tool=chain.PEN_TOOL, orientation_rows=rows, tool_axis=tuple(n_d))
    assert task.size == 3 + len(rows)
    n_d = n_d / np.linalg.norm(n_d)
    for q in random_q(4, size=(3,)):
        x, R = forward_kinematics(q, tool=chain.PEN_TOOL)
        w = constraints(q, task)
        assert np.allclose(w[:3], x)
        assert np.allclose(w[3:], (R @ [0, 0, 1.0] - n_d)[list(rows)])
        J = constraint_jacobian(q, task)
        assert J.shape == (task.size, 12)
        assert np.allclose(J, central(lambda z: constraints(z, task), q), atol=1e-8)


def test_task_goal_pads_the_orientation_rows():
    task = Task(orientation_rows=(0, 1))
    assert np.array_equal(task.goal([1, 2, 3]), [1, 2, 3, 0, 0])
    assert Task().goal([1, 2, 3]).tolist() == [1, 2, 3]


# --------------------------------------------------------------------------- second derivatives

@pytest.mark.parametrize("tool", TOOLS[:2])
def test_position_hessian_matches_differences_of_the_jacobian(tool):
    for q in random_q(4, size=(3,)):
        H = position_hessian(q, tool=tool)
        assert H.shape == (3, 12, 12)
        assert np.allclose(H, np.swapaxes(H, 1, 2), atol=1e-14)
        assert np.allclose(H, central(lambda z: position_jacobian(z, tool=tool), q), atol=1e-8)


def test_axis_hessian_matches_differences_of_the_jacobian():
    for q in random_q(3, size=(3,)):
        H = axis_hessian(q)
        assert np.allclose(H, central(axis_jacobian, q), atol=1e-8)


def test_constraint_hessian_with_orientation_rows():
    task = Task(orientation_rows=(0, 2), tool_axis=(0.1, 0.0, 1.0))
    for q in random_q(4, size=(3,)):
        w, J, H = task_derivatives(q, task, order=2)
        assert np.allclose(H, constraint_hessian(q, task))
        assert np.allclose(H, central(lambda z: constraint_jacobian(z, task), q), atol=1e-8)
        assert np.allclose(w, constraints(q, task))
        assert np.allclose(J, constraint_jacobian(q, task))


def test_batch_hessian_equals_single():
    Q = random_q(2, size=(3,))
    H = position_hessian(Q, tool=chain.PEN_TOOL)
    assert H.shape == (3, 3, 6, 6)
    for k in range(3):
        assert np.allclose(H[k], position_hessian(Q[k], tool=chain.PEN_TOOL), atol=1e-14)


# --------------------------------------------------------------------------- validation

@pytest.mark.parametrize("call, parameter", [
    (lambda: forward_kinematics(np.zeros(4)), "q"),
    (lambda: forward_kinematics(np.zeros(0)), "q"),
    (lambda: forward_kinematics([0, 0, np.nan]), "q"),
    (lambda: forward_kinematics(["a", 0, 1]), "q"),
    (lambda: forward_kinematics([0, 0, 0.5], tool=(0, 0)), "tool"),
    (lambda: forward_kinematics([0, 0, 0.5], tool=(0, 0, np.inf)), "tool"),
    (lambda: position_jacobian(np.zeros(5)), "q"),
    (lambda: position_hessian([0, 0, 0.5], tool="pen"), "tool"),
    (lambda: module_rotation(np.nan, 0.0), "theta"),
    (lambda: module_rotation(0.0, [np.inf]), "phi"),
    (lambda: module_rotation(np.zeros(3), np.zeros(2)), "phi"),
    (lambda: module_rotation_partial(0.0, 0.0, -1, 0), "d_theta"),
    (lambda: module_rotation_partial(0.0, 0.0, 0, 1.5), "d_phi"),
    (lambda: Task(orientation_rows=(0, 1, 2)), "orientation_rows"),
    (lambda: Task(orientation_rows=(3,)), "orientation_rows"),
    (lambda: Task(orientation_rows=(1, 1)), "orientation_rows"),
    (lambda: Task(orientation_rows="xy"), "orientation_rows"),
    (lambda: Task(tool_axis=(0, 0, 0)), "tool_axis"),
    (lambda: Task(tool=(1, 2)), "tool"),
    (lambda: Task(modules=0), "modules"),
    (lambda: Task(modules=2.5), "modules"),
    (lambda: constraints(np.zeros(9), Task()), "q"),
    (lambda: constraints(np.zeros(12), "position"), "task"),
    (lambda: task_derivatives(np.zeros(12), Task(), order=3), "order"),
])
def test_bad_input_raises_parameter_error(call, parameter):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == parameter
