"""Tosunoglu (1986) as the thesis states it: its tables of P, the reference robot's own
poles, and the reasoning behind the comparisons the report makes with its figures.

Each test computes from the thesis's printed numbers or from the models independently of
the code under test (a Lyapunov residual of the printed table, a companion matrix of
``(M + J_m)s² + K_D s + K_P``, a static offset from Drake's mass matrix and gravity).
"""

import numpy as np
import pytest

from diagrams.actuator_data import (
    MOTOR_TABLES, constant_ratios, t3_776_plant_motors, three_link_plant_motors)
from diagrams.analysis import linearize
from diagrams.experiments import adaptive_control as fam
from diagrams.robots import ModelPerturbation, RobotSource, make_controller_model
from systems.adaptive_control.kernels import error_system_design, lyapunov_weight_of, p_from_blocks

THREE = RobotSource(name="three_link")
T3_K = ([-79.0, -139.0], [-17.0, -22.0], [63.0, 198.0])  # one joint of each gain group
#: The printed tables have 4 decimals: every entry within 5e-5 of the true value (a half
#: rounded up, as 0.21875 -> 0.2188, sits on the bound itself).
TABLE_ROUNDING = 5e-5


def _group_A(k1, k2, k3=None):
    if k3 is None:
        return np.array([[0.0, 1.0], [k1, k2]])
    return np.array([[0.0, 1.0, 0.0], [k1, k2, k3], [-1.0, 0.0, 0.0]])


def _residual_bound(A):
    """The largest error of −(AᵀP + PA) from rounding every entry of P by TABLE_ROUNDING."""
    return 2.0 * np.abs(A).sum(axis=0).max() * TABLE_ROUNDING


@pytest.mark.parametrize("experiment", ["three_link_mrac", "t3_776_mrac"])
def test_the_weight_each_printed_table_solves(experiment):
    """The 3-link table solves AᵀP + PA = −Q for the stated Q = 5 I; the T3-776 table, for
    which the text states Q = I, solves it for Q = ½ I, within what the tables' rounding
    allows (the Q factor recorded as open in the report)."""
    data = fam.THESIS_P_TABLES[experiment]
    expected = data["Q"] if experiment == "three_link_mrac" else 0.5 * data["Q"]
    if experiment == "three_link_mrac":
        groups = [(-13.5, -10.5, None), (-20.0, -12.0, None)]
    else:
        groups = list(zip(*T3_K))
    for g, (k1, k2, k3) in enumerate(groups):
        A = _group_A(k1, k2, k3)
        P = p_from_blocks({name: [v[g]] for name, v in data["P"].items()}, 1)
        Q = lyapunov_weight_of(A, P)
        np.testing.assert_allclose(Q, expected * np.eye(A.shape[0]), rtol=0,
                                   atol=_residual_bound(A))
        # and not the stated weight, for the T3-776 (the residual is 0.5 off, far outside)
        if experiment == "t3_776_mrac":
            assert np.abs(np.diag(Q) - data["Q"]).min() > 10 * _residual_bound(A)


def test_the_t3_776_table_is_half_our_P_in_every_entry_and_no_state_change_explains_it():
    """P is linear in Q, so a weight ½ I halves every entry. A reordering of the state
    only permutes the entries, and a scaling x → Dx of the rate or integral states leaves
    the (e₁, e₁) entry P₁ unchanged: the ratio of P₁ alone tells a factor on Q apart from
    those, and it is ½ (to the table's rounding)."""
    derivation = fam.q_factor_derivation(*T3_K, fam.THESIS_P_TABLES["t3_776_mrac"]["P"])
    table = fam.THESIS_P_TABLES["t3_776_mrac"]["P"]
    # the weight the printed table solves, per joint group: ½ on the diagonal
    for g, weights in enumerate(derivation["weights"]):
        A = _group_A(T3_K[0][g], T3_K[1][g], T3_K[2][g])
        np.testing.assert_allclose(weights, 0.5, rtol=0, atol=_residual_bound(A))
    for g, ratios in enumerate(derivation["ratios"]):
        for name, ratio in zip(table, ratios):
            value = table[name][g]
            tol = TABLE_ROUNDING / abs(value) * 0.5 + 1e-9  # relative rounding of the entry
            assert abs(ratio - 0.5) <= tol + 1e-4, (g, name, ratio)
    # P1 (the position-error block) is invariant under scaling the other states
    ours = error_system_design([T3_K[0][0]], [T3_K[1][0]], 1.0, K3=[T3_K[2][0]])
    D = np.diag([1.0, 3.0, 0.2])
    Ad = D @ ours.A @ np.linalg.inv(D)
    import scipy.linalg
    Pd = scipy.linalg.solve_continuous_lyapunov(Ad.T, -np.linalg.inv(D).T @ np.linalg.inv(D))
    np.testing.assert_allclose((D.T @ Pd @ D)[0, 0], ours.P[0, 0], rtol=1e-9)
    assert ours.P[0, 0] == pytest.approx(2 * table["P1"][0], rel=1e-4)


def test_the_shipped_designs_reproduce_both_tables():
    """The shipped weights (3-link Q = 5 I, T3-776 Q = 0.5 I) give every printed entry to
    its rounding (the comparisons at the stated Q, by linearity, report the factor)."""
    for experiment, gains, q in (("three_link_mrac", ([-13.5, -20.0], [-10.5, -12.0], None), 5.0),
                                 ("t3_776_mrac", T3_K, 0.5)):
        K1, K2, K3 = gains
        design = error_system_design(K1, K2, q, K3=K3)
        blocks = fam.p_blocks(design.P, 2)
        for name, values in fam.THESIS_P_TABLES[experiment]["P"].items():
            np.testing.assert_allclose(blocks[name], values, rtol=0, atol=TABLE_ROUNDING * (1 + 1e-9),
                                       err_msg=f"{experiment} {name}")


def test_the_reference_robots_poles_are_those_of_its_pd_law_on_the_arm_and_rotors():
    """At rest at its command the reference robot is ``(M + J_m) q̈ + K_D q̇ + K_P e = 0``
    (its PD + gravity law through the motor inverse ``voltage_for_torque``: the motor's
    back EMF and damping are compensated): the linearised reference sub-diagram has the
    roots of ``det((M + J_m)s² + K_D s + K_P)``, with ``M`` from Drake at the command and
    ``J_m`` the motors' reflected rotor inertias."""
    motors = three_link_plant_motors()
    q = np.deg2rad([10.0, 60.0, -10.0])
    K_P, K_D = np.array([2000.0, 2000, 1000]), np.array([1000.0, 1000, 500])
    reference, plant = fam.build_reference_model(
        THREE, fam.ReferenceModel(motors, q, fam.ReferenceRobot(K_P=K_P.tolist(),
                                                                K_D=K_D.tolist())))
    ctx = reference.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(ctx), q)
    poles = np.linalg.eigvals(linearize(reference, ctx, method="autodiff").A)
    # the links alone (rotor inertias zeroed), then the motors' reflected rotors added
    model = make_controller_model(THREE, ModelPerturbation(), rotor_inertia=np.zeros(3))
    model.plant.SetPositions(model.context, q)
    M = model.plant.CalcMassMatrix(model.context) + np.diag(motors.J)
    Minv = np.linalg.inv(M)
    companion = np.block([[np.zeros((3, 3)), np.eye(3)],
                          [-Minv @ np.diag(K_P), -Minv @ np.diag(K_D)]])
    expected = np.linalg.eigvals(companion)
    assert len(poles) == len(expected)
    for e in expected:
        assert np.min(np.abs(poles - e)) <= 1e-6 * max(1.0, abs(e)), (e, poles)


def test_no_payload_of_the_model_gives_the_thesis_45_degree_offset():
    """The reasoning of the offset comparison: the model-based law settles the fixed-model
    loop at ``e₁ = K₁⁻¹ M̂⁻¹ Δτ_g`` (tests/test_adaptive_scenarios.py checks this on a
    run). Evaluated from Drake's mass matrix and gravity of the plant and of models with
    0 ... 2000 kg at the wrist (the shipped 3-link discrepancy's kind), joint 3 never
    comes within a factor of 1.5 of 45 deg: the payload enters M̂ too, so the offset levels
    off (at about 5 deg)."""
    c = fam.ModelReferenceAdaptive(K1=[-13.5, -13.5, -20], K2=[-10.5, -10.5, -12], Q=5.0)
    K1 = np.asarray(c.K1)
    J = three_link_plant_motors().J
    q = np.deg2rad([-5.0, 70.0, -25.0])
    plant = make_controller_model(THREE, ModelPerturbation(), rotor_inertia=J)
    plant.plant.SetPositions(plant.context, q)
    tau_p = plant.plant.CalcGravityGeneralizedForces(plant.context)
    largest = 0.0
    for payload in (0.0, 60.0, 240.0, 960.0, 2000.0):
        model = make_controller_model(THREE, ModelPerturbation(payload_kg=payload),
                                      rotor_inertia=J)
        model.plant.SetPositions(model.context, q)
        M = model.plant.CalcMassMatrix(model.context)
        tau_m = model.plant.CalcGravityGeneralizedForces(model.context)
        e1 = np.rad2deg(np.linalg.solve(np.diag(K1), np.linalg.solve(M, tau_p - tau_m)))
        largest = max(largest, abs(e1[2]))
    assert largest < 45.0 / 1.5
    assert largest > 1.0  # the mechanism is there, just small


def test_the_thesis_motor_constants_read_as_gear_ratios():
    """Table 6.8's K_T / K_b (SI) per joint: about 170, 170, 170, 136, 58, 23, no single
    factor (units or per unit), decreasing from the base to the wrist; the consistent
    presets make K_b = K_T and change nothing else."""
    ratios = constant_ratios(t3_776_plant_motors())
    np.testing.assert_allclose(ratios, [169.5, 169.5, 169.5, 135.6, 58.1, 22.6], rtol=2e-3)
    assert np.all(np.diff(ratios) <= 0) and ratios.max() / ratios.min() > 5
    plant, _ = MOTOR_TABLES["t3_776_consistent"]
    consistent, printed = plant(), t3_776_plant_motors()
    np.testing.assert_array_equal(consistent.K_b, printed.K_T)
    for field in ("J", "D", "K_T", "R", "L"):
        np.testing.assert_array_equal(getattr(consistent, field), getattr(printed, field))
