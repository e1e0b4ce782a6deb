"""The built Trussarm (systems.trussarm.imperfections): what each imperfection does to the
tip, checked against independent formulas."""

import dataclasses as dc

import numpy as np
import pytest

from systems.trussarm import chain, geometry
from systems.trussarm.blocks import TrussarmArm
from systems.trussarm.imperfections import Imperfections, realise
from systems.trussarm.measures import ENCODER_COUNTS_PER_METRE
from systems.common.validation import ParameterError

G = geometry.TRUSSARM_II
# a bent two-module configuration within the strokes
Q = np.array([0.12, -0.2, 0.47, -0.05, 0.15, 0.50])


def _lengths(q):
    return geometry.actuator_lengths(q.reshape(-1, 3), G).reshape(-1)


def test_a_perfect_arm_is_the_model():
    arm = realise(Imperfections(0.0, 0.0, (0.0, 0.0)), 2)
    x_real, ok = arm.tip(_lengths(Q))
    x_model, _ = chain.forward_kinematics(Q, tool=(0.0, 0.0, 0.0))
    assert ok and np.allclose(x_real, x_model, atol=1e-12)


def test_zero_offsets_move_the_tip_by_the_chain_jacobian_over_the_actuator_jacobian():
    """Only the actuator zeros: to first order the tip moves by J_x (∂L/∂q)⁻¹ δL
    (the position Jacobian of the chain and the modules' analytical actuator Jacobians),
    an independent formula; the remainder is second order in δL."""
    arm = realise(Imperfections(0.0, 5e-4, (0.0, 0.0), seed=3), 2)
    assert np.all(np.abs(arm.zero_offsets) <= 5e-4) and np.any(arm.zero_offsets != 0)
    x_real, ok = arm.tip(_lengths(Q))
    x_model, _ = chain.forward_kinematics(Q, tool=(0.0, 0.0, 0.0))
    J = chain.position_jacobian(Q, tool=(0.0, 0.0, 0.0))
    dL_dq = np.zeros((6, 6))
    for i, block in enumerate(geometry.actuator_jacobian(Q.reshape(2, 3), G)):
        dL_dq[3 * i:3 * i + 3, 3 * i:3 * i + 3] = block
    predicted = J @ np.linalg.solve(dL_dq, arm.zero_offsets)
    moved = x_real - x_model
    assert ok and np.linalg.norm(predicted) > 1e-4  # a tip error of a fraction of a mm
    assert np.linalg.norm(moved - predicted) < 0.02 * np.linalg.norm(predicted)
    # halving the offsets halves the first-order error and quarters the remainder
    half = dc.replace(arm, zero_offsets=arm.zero_offsets / 2)
    moved_half = half.tip(_lengths(Q))[0] - x_model
    assert np.linalg.norm(moved_half - predicted / 2) < \
        0.3 * np.linalg.norm(moved - predicted) + 1e-12


def test_the_encoder_holds_each_actuator_at_a_whole_count():
    arm = realise(Imperfections(0.0, 0.0), 2)  # the first two modules, as the speed limits
    assert np.array_equal(arm.counts, np.repeat(ENCODER_COUNTS_PER_METRE[:2], 3))
    L = _lengths(Q)
    real = arm.lengths(L)
    counts = (real - G.actuator_base) * arm.counts
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    assert np.all(np.abs(real - L) <= 0.5 / arm.counts + 1e-15)


def test_dimensions_are_drawn_within_their_tolerance_per_module_and_by_seed():
    a = realise(Imperfections(5e-5, 0.0, seed=7), 4)
    b = realise(Imperfections(5e-5, 0.0, seed=7), 4)
    c = realise(Imperfections(5e-5, 0.0, seed=8), 4)
    assert a.geometries == b.geometries and a.geometries != c.geometries
    for g in a.geometries:
        for name in ("h1", "lm", "delta1", "delta2"):
            assert abs(getattr(g, name) - getattr(G, name)) <= 5e-5
        assert g.actuator_base == G.actuator_base and g.stroke == G.stroke
    assert len({g.h1 for g in a.geometries}) == 4  # one draw per module


def test_the_arm_block_reports_the_built_arm_and_the_model_side_by_side():
    arm = realise(Imperfections(5e-5, 5e-4, seed=1), 2)
    block = TrussarmArm(2, real_arm=arm)
    context = block.CreateDefaultContext()
    block.GetInputPort("actuator_lengths").FixValue(context, _lengths(Q))
    model = block.GetOutputPort("model_tip_position").Eval(context)
    real = block.GetOutputPort("tip_position").Eval(context)
    assert np.allclose(model, chain.forward_kinematics(Q, tool=(0.0, 0.0, 0.0))[0], atol=1e-9)
    assert np.allclose(real, arm.tip(_lengths(Q))[0], atol=1e-12)
    assert 1e-4 < np.linalg.norm(real - model) < 1e-2
    with pytest.raises(ParameterError) as info:
        TrussarmArm(3, real_arm=arm)
    assert info.value.parameter == "real_arm"


@pytest.mark.parametrize("kwargs, name", [
    (dict(dimension_tolerance=-1e-5), "dimension_tolerance"),
    (dict(zero_tolerance=float("nan")), "zero_tolerance"),
    (dict(zero_tolerance=0.05), "zero_tolerance"),
    (dict(counts_per_metre=(1.0, -2.0)), "counts_per_metre"),
    (dict(seed=-1), "seed"),
])
def test_bad_imperfections_name_their_field(kwargs, name):
    with pytest.raises(ParameterError) as info:
        Imperfections(**kwargs)
    assert info.value.parameter == name


def test_counts_must_match_the_modules():
    with pytest.raises(ParameterError) as info:
        realise(Imperfections(counts_per_metre=(1e6, 1e6, 1e6)), 2)
    assert info.value.parameter == "counts_per_metre"
    with pytest.raises(ParameterError):
        realise(Imperfections(), 5)  # the thesis states four modules' ratios
