"""Trussarm module geometry (Lee 2000, sections 2.2 and 3.2): the petal-angle inverse
kinematics, the numerical forward kinematics and the truss drawn from them.

Expected numbers are the thesis's (Trussarm II constants, stack heights of four modules,
actuator range) and the specification's ("calibrated" model: l₀, l range, tilt range);
everything else is checked against independent identities (symmetries, strut lengths,
finite differences, round trips)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from systems.trussarm import geometry as geo
from systems.trussarm.geometry import (
    ACTUATOR_MEMBERS, MEMBER_KINDS, MEMBERS, NODE_NAMES, TRUSSARM_II, ModuleGeometry,
    actuator_extensions, actuator_jacobian, actuator_lengths, home_configuration,
    module_from_actuators, module_nodes, petal_angles)
from systems.common.validation import ParameterError

N_MODULES = 4


def _random_q(rng, n, max_tilt_deg=40.0, l_range=(0.40, 0.53)):
    """Module configurations with the top normal tilted up to ``max_tilt_deg`` in any
    direction (θ, φ recovered from n̂₂ = [sφ, −sθcφ, cθcφ])."""
    tilt = np.deg2rad(rng.uniform(0.0, max_tilt_deg, n))
    azimuth = rng.uniform(0.0, 2 * np.pi, n)
    n2 = np.stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                   np.cos(tilt)], axis=-1)
    theta, phi = np.arctan2(-n2[:, 1], n2[:, 2]), np.arcsin(n2[:, 0])
    return np.stack([theta, phi, rng.uniform(*l_range, n)], axis=-1)


def _n2(q):
    th, ph = q[..., 0], q[..., 1]
    return np.stack([np.sin(ph), -np.sin(th) * np.cos(ph), np.cos(th) * np.cos(ph)], -1)


# ------------------------------------------------------------------ thesis numbers

def test_constants_are_the_thesis_values():
    g = TRUSSARM_II
    assert (g.h1, g.lm, g.delta1, g.delta2) == (0.2914, 0.2733, 0.0095, 0.0483)  # (3.44)–(3.47)
    assert math.isclose(g.petal_height, 0.23122, abs_tol=1e-5)
    assert math.isclose(g.petal_height, math.sqrt(0.2733 ** 2 - 0.1457 ** 2), rel_tol=1e-12)
    assert math.isclose(g.circumradius, 0.2914 / math.sqrt(3), rel_tol=1e-12)
    # thesis 2.2.1: fully retracted 31.2 cm, fully extended 46.4 cm (0.388 ± 0.0762 m)
    assert math.isclose(g.min_length, 0.312, abs_tol=5e-4)
    assert math.isclose(g.max_length, 0.464, abs_tol=5e-4)


def test_home_length_and_stack_height():
    q0 = home_configuration()
    assert q0[0] == 0.0 and q0[1] == 0.0
    assert abs(q0[2] - 0.4838) < 1e-4                       # specification
    assert abs(N_MODULES * q0[2] - 1.9345) < 2e-3           # thesis: 1.9345 m at home
    np.testing.assert_allclose(actuator_lengths(q0), 0.388, atol=1e-12)
    np.testing.assert_allclose(actuator_extensions(q0), 0.0, atol=1e-12)


@pytest.mark.parametrize("extension, stack", [(+0.06, 1.675), (-0.06, 2.109)])
def test_stack_height_with_all_actuators_extended_or_retracted(extension, stack):
    # thesis 5.4.2: tip at z = 1.675 m (all +6 cm) and 2.109 m (all −6 cm); the pen offset
    # has no z component, so that is the height of the stack of four modules
    q, ok = module_from_actuators(np.full(3, 0.388 + extension))
    assert ok
    assert abs(q[0]) < 1e-12 and abs(q[1]) < 1e-12
    assert abs(N_MODULES * q[2] - stack) < 2e-3
    np.testing.assert_allclose(actuator_extensions(q), extension, atol=1e-12)


def test_length_and_tilt_ranges_of_the_specification():
    g = TRUSSARM_II
    l_short = module_from_actuators(np.full(3, g.max_length))[0][2]
    l_long = module_from_actuators(np.full(3, g.min_length))[0][2]
    assert abs(l_short - 0.396) < 1e-3 and abs(l_long - 0.536) < 1e-3   # l ∈ [0.396, 0.536]
    # one actuator at one limit, the other two at the other: about ±50° of tilt
    q, ok = module_from_actuators([[g.max_length, g.min_length, g.min_length],
                                   [g.min_length, g.max_length, g.max_length]])
    assert ok.all()
    tilt = np.degrees(np.arccos(_n2(q)[:, 2]))
    assert np.all((tilt > 40.0) & (tilt < 55.0))


# ------------------------------------------------------------------ symmetries and signs

def test_untilted_module_has_equal_actuators_and_petals():
    q = np.stack([np.zeros(5), np.zeros(5), np.linspace(0.40, 0.53, 5)], -1)
    L, gamma = actuator_lengths(q), petal_angles(q)
    np.testing.assert_allclose(L - L[:, :1], 0.0, atol=1e-14)
    np.testing.assert_allclose(gamma - gamma[:, :1], 0.0, atol=1e-14)
    assert np.all(np.diff(L[:, 0]) < 0)  # a longer module has shorter actuators
    assert 52.0 < np.degrees(petal_angles(home_configuration())[0]) < 54.0  # root near 53°


def test_rotating_the_tilt_by_120_degrees_permutes_the_actuators():
    rng = np.random.default_rng(3)
    q = _random_q(rng, 50)
    c, s = math.cos(-2 * math.pi / 3), math.sin(-2 * math.pi / 3)  # clockwise from +z
    n2 = _n2(q) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    q_rot = np.stack([np.arctan2(-n2[:, 1], n2[:, 2]), np.arcsin(n2[:, 0]), q[:, 2]], -1)
    # actuator j lies above base vertex b0_j, numbered clockwise: j → j + 1
    np.testing.assert_allclose(actuator_lengths(q_rot), np.roll(actuator_lengths(q), 1, -1),
                               atol=1e-12)
    # mirror y → −y (θ → −θ) keeps actuator 1 (above +x) and swaps actuators 2 and 3
    q_mir = q * [-1, 1, 1]
    np.testing.assert_allclose(actuator_lengths(q_mir), actuator_lengths(q)[:, [0, 2, 1]],
                               atol=1e-12)


def test_tilting_toward_an_actuator_lengthens_it():
    # active convention: φ > 0 tilts n̂₂ toward +x, compressing the +x side where actuator 1 is
    L = actuator_lengths([0.0, 0.2, 0.48])
    assert L[0] > L[1] and math.isclose(L[1], L[2], rel_tol=1e-12)
    L = actuator_lengths([0.2, 0.0, 0.48])  # n̂₂ toward −y: actuator 2 (above b0_2, y < 0)
    assert L[1] > L[0] > L[2]


# ------------------------------------------------------------------ round trips, Jacobian

def test_round_trip_q_to_lengths_to_q():
    rng = np.random.default_rng(11)
    q = _random_q(rng, 400)
    L = actuator_lengths(q)
    assert np.all(np.isfinite(L))
    q_back, ok = module_from_actuators(L)
    assert ok.all()
    np.testing.assert_allclose(q_back, q, atol=1e-9, rtol=0)


def test_round_trip_lengths_to_q_to_lengths():
    rng = np.random.default_rng(12)
    L = rng.uniform(TRUSSARM_II.min_length, TRUSSARM_II.max_length, (400, 3))
    q, ok = module_from_actuators(L)
    assert ok.all()
    np.testing.assert_allclose(actuator_lengths(q), L, atol=1e-9, rtol=0)
    q_warm, ok_warm = module_from_actuators(L, q_guess=q + 1e-3)
    assert ok_warm.all()
    np.testing.assert_allclose(q_warm, q, atol=1e-9, rtol=0)


def test_actuator_jacobian_matches_central_differences():
    rng = np.random.default_rng(5)
    q = _random_q(rng, 60)
    J = actuator_jacobian(q)
    h = 1e-6
    J_fd = np.stack([(actuator_lengths(q + h * e) - actuator_lengths(q - h * e)) / (2 * h)
                     for e in np.eye(3)], axis=-1)
    scale = np.abs(J_fd).max(axis=(-2, -1), keepdims=True)
    assert np.all(np.abs(J - J_fd) <= 1e-6 * scale)
    # at home ∂L/∂l is equal for the three actuators and ∂L/∂(θ, φ) sums to zero
    J0 = actuator_jacobian(home_configuration())
    np.testing.assert_allclose(J0[:, 2], J0[0, 2], rtol=1e-12)
    np.testing.assert_allclose(J0[:, :2].sum(axis=0), 0.0, atol=1e-12)


# ------------------------------------------------------------------ the truss

def _distance(nodes, pairs):
    i, j = np.array(pairs).T
    return np.linalg.norm(nodes[..., i, :] - nodes[..., j, :], axis=-1)


def test_truss_members_have_their_design_lengths():
    g = TRUSSARM_II
    rng = np.random.default_rng(8)
    q = _random_q(rng, 30)
    nodes = module_nodes(q)
    assert nodes.shape == (30, len(NODE_NAMES), 3)
    design = {"base": g.h1, "top": g.h1, "petal": g.lm, "post": g.delta1, "offset": g.delta2}
    for kind, length in design.items():
        members = [m for m, k in zip(MEMBERS, MEMBER_KINDS) if k == kind]
        np.testing.assert_allclose(_distance(nodes, members), length, rtol=1e-12)
    assert [MEMBER_KINDS[k] for k in ACTUATOR_MEMBERS] == ["actuator"] * 3
    np.testing.assert_allclose(_distance(nodes, [MEMBERS[k] for k in ACTUATOR_MEMBERS]),
                               actuator_lengths(q), rtol=1e-12)


def test_base_numbering_and_actuator_placement():
    nodes = module_nodes(home_configuration())
    b = nodes[[NODE_NAMES.index(f"b0_{i}") for i in (1, 2, 3)]]
    assert b[0, 0] > 0 and abs(b[0, 1]) < 1e-15 and np.all(b[:, 2] == 0)   # b0_1 on +x
    assert np.cross(b[1] - b[0], b[2] - b[0])[2] < 0                          # clockwise from +z
    for j, k in enumerate(ACTUATOR_MEMBERS):                                   # above b0_j
        mid = nodes[list(MEMBERS[k])].mean(axis=0)
        assert np.dot(mid[:2], b[j, :2]) / (np.linalg.norm(mid[:2]) * np.linalg.norm(b[j, :2])) \
            > 1 - 1e-12


def test_top_is_the_mirror_of_the_base_through_the_actuator_plane():
    rng = np.random.default_rng(9)
    q = _random_q(rng, 30)
    nodes = module_nodes(q)
    idx = {name: k for k, name in enumerate(NODE_NAMES)}
    base = nodes[:, [idx[f"b0_{i}"] for i in (1, 2, 3)]]
    top = nodes[:, [idx[f"b1_{i}"] for i in (1, 2, 3)]]
    act = nodes[:, [idx[f"a_{i}"] for i in (1, 2, 3)]]
    n2 = _n2(q)
    d = 0.5 * q[:, 2:] * (np.array([0, 0, 1.0]) + n2)                   # d = (l/2)(k + n̂₂)
    n1 = (np.array([0, 0, 1.0]) + n2) / np.linalg.norm(np.array([0, 0, 1.0]) + n2, axis=-1,
                                                      keepdims=True)
    np.testing.assert_allclose(top.mean(axis=1), d, atol=1e-12)         # top centroid at d
    pairs = [(0, 1), (1, 2), (2, 0)]
    np.testing.assert_allclose(_distance(top, pairs), _distance(base, pairs), rtol=1e-12)
    # same numbering seen from outside the module: right-hand normal −n̂₂ (base: −k)
    normal = np.cross(top[:, 1] - top[:, 0], top[:, 2] - top[:, 0])
    np.testing.assert_allclose(normal / np.linalg.norm(normal, axis=-1, keepdims=True), -n2,
                               atol=1e-12)
    # the actuator plane has normal n̂₁ and passes through d/2 (the mirror plane)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", act - 0.5 * d[:, None], n1), 0.0,
                               atol=1e-12)
    # mirroring: every base node and its top image are symmetric about that plane
    for lo, hi in (("b0", "b1"), ("h0", "h1"), ("r", "s")):
        x = nodes[:, [idx[f"{lo}_{i}"] for i in (1, 2, 3)]]
        y = nodes[:, [idx[f"{hi}_{i}"] for i in (1, 2, 3)]]
        chord = y - x
        np.testing.assert_allclose(np.cross(chord, n1[:, None]), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.einsum("nij,nj->ni", 0.5 * (x + y) - 0.5 * d[:, None], n1),
                                   0.0, atol=1e-12)


# ------------------------------------------------------------------ failures and checks

def test_unassemblable_lengths_do_not_converge():
    L = np.array([[0.1, 0.1, 0.1], [1.0, 1.0, 1.0], [0.30, 0.30, 0.70], [0.388, 0.388, 0.388]])
    q, ok = module_from_actuators(L)
    assert ok.tolist() == [False, False, False, True]
    assert np.all(np.isnan(q[:3])) and np.all(np.isfinite(q[3]))
    q1, ok1 = module_from_actuators([0.1, 0.1, 0.1])
    assert not ok1 and q1.shape == (3,)
    assert np.all(np.isnan(actuator_lengths([0.0, 0.0, 2.0])))  # IK: cannot assemble → NaN


@pytest.mark.parametrize("call, parameter", [
    (lambda: actuator_lengths([0.0, 0.48]), "q"),
    (lambda: actuator_lengths(np.zeros((4, 2))), "q"),
    (lambda: actuator_lengths([0.0, np.nan, 0.48]), "q"),
    (lambda: actuator_lengths([2.0, 0.0, 0.48]), "q"),
    (lambda: actuator_lengths([0.0, 0.0, -0.48]), "q"),
    (lambda: actuator_jacobian("abc"), "q"),
    (lambda: petal_angles([0.0, 0.0, 0.48], geometry="Trussarm II"), "geometry"),
    (lambda: module_nodes([[0.0, 0.0, np.inf]]), "q"),
    (lambda: module_from_actuators([0.4, 0.4]), "lengths"),
    (lambda: module_from_actuators([0.4, np.nan, 0.4]), "lengths"),
    (lambda: module_from_actuators([0.4, 0.0, 0.4]), "lengths"),
    (lambda: module_from_actuators([0.4, 0.4, 0.4], tol=0.0), "tol"),
    (lambda: module_from_actuators([0.4, 0.4, 0.4], tol="small"), "tol"),
    (lambda: module_from_actuators([0.4, 0.4, 0.4], max_iterations=0), "max_iterations"),
    (lambda: module_from_actuators([0.4, 0.4, 0.4], max_iterations=2.5), "max_iterations"),
    (lambda: module_from_actuators(np.full((5, 3), 0.4), q_guess=np.zeros((4, 3)) + 0.4),
     "q_guess"),
    (lambda: ModuleGeometry(h1=-0.29), "h1"),
    (lambda: ModuleGeometry(delta2=float("nan")), "delta2"),
    (lambda: ModuleGeometry(lm=0.14), "lm"),
    (lambda: ModuleGeometry(stroke=0.5), "stroke"),
])
def test_bad_arguments_raise_naming_the_parameter(call, parameter):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == parameter


# ------------------------------------------------------------------ vectorisation

def test_batch_of_729_equals_a_loop():
    rng = np.random.default_rng(21)
    q = _random_q(rng, 729).reshape(9, 81, 3)
    L = actuator_lengths(q)
    q_fk, ok = module_from_actuators(L)
    assert L.shape == (9, 81, 3) and q_fk.shape == (9, 81, 3) and ok.shape == (9, 81)
    flat = q.reshape(-1, 3)
    loop_L = np.array([actuator_lengths(x) for x in flat])
    np.testing.assert_allclose(L.reshape(-1, 3), loop_L, atol=1e-12, rtol=0)
    loop_fk = np.array([module_from_actuators(x)[0] for x in loop_L])
    np.testing.assert_allclose(q_fk.reshape(-1, 3), loop_fk, atol=1e-12, rtol=0)
    for batch_fn in (actuator_jacobian, module_nodes, petal_angles):
        batch = batch_fn(q).reshape((729,) + batch_fn(flat[0]).shape)
        np.testing.assert_allclose(batch, np.array([batch_fn(x) for x in flat]),
                                   atol=1e-12, rtol=0)
    np.testing.assert_array_equal(actuator_lengths(flat, TRUSSARM_II),
                                  L.reshape(-1, 3))
