"""Wu & Lin 1996 measured as the spec defines it: the orientation loop's gain, the held
wrist of the position-only examples, end-state claims, the noise band of the claims, and a
perturbed scenario whose claim must fail in the report.

Every Wu & Lin run takes under 2 s at its full 6 s.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from diagrams.analysis import linearize
from diagrams.experiments import resolved_acceleration as fam
from diagrams.claims import NUMERICAL_NOISE_REL, Condition, Quantity, Runs, judge_condition, noise
from diagrams.experiments.resolved_acceleration import build_resolved_acceleration_loop
from diagrams.robots import RobotSource, make_controller_model
from diagrams.runner import execute, run_scenario
from diagrams.scenario import ScenarioError, load_scenario, parse_scenario
from diagrams.testing import assert_ok
from systems.common.kinematics import (
    ORIENTATION_ERRORS,
    jacobian,
    jdot_v,
    orientation_error,
    orientation_error_scale,
)
from systems.resolved_acceleration.blocks import (
    ResolvedAccelerationController,
    ResolvedAccelerationParams,
    pose_vector,
)
from systems.common.validation import ParameterError

PUMA = RobotSource(name="puma560")


# ----------------------------------------------------------------- orientation gain (item 2)


@pytest.mark.parametrize("kind", ORIENTATION_ERRORS)
def test_unit_gain_scaling_makes_every_error_theta_u_to_first_order(kind):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    theta = 1e-4
    R = RotationMatrix(RollPitchYaw(0.4, -0.2, 1.1))
    R_d = RotationMatrix(AngleAxis(theta, axis)).multiply(R)  # R_d Rᵀ = Rot(u, θ)
    expected = theta * axis
    e = orientation_error_scale(kind) * orientation_error(R_d, R, kind)
    np.testing.assert_allclose(e, expected, rtol=1e-6, atol=1e-13)
    raw = orientation_error_scale(kind, "as_defined") * orientation_error(R_d, R, kind)
    half = kind in ("quaternion", "rodrigues")
    np.testing.assert_allclose(raw, expected * (0.5 if half else 1.0), rtol=1e-6,
                               atol=1e-13)


def _ex3_orientation_loop(scale):
    """Example 3's gains and orientation error (from the shipped file) in the continuous
    loop, at a non-singular equilibrium (q5 = 40°), linearised by AutoDiff."""
    c = load_scenario("wu_lin_ex3_darac").controller
    assert c.task == "full" and c.orientation_error == "quaternion"
    q_star = np.deg2rad([-21.27, -82.41, 54.18, 10.0, 40.0, 21.3])
    model = make_controller_model(PUMA)
    ctx = model.plant.CreateDefaultContext()
    model.plant.SetPositions(ctx, q_star)
    X_WD = model.plant.GetFrameByName("wrist_center").CalcPoseInWorld(ctx)
    params = ResolvedAccelerationParams(
        method="rac", task=c.task, K_P=c.K_P, K_D=c.K_D, period=0.0,
        orientation_error=c.orientation_error, orientation_scale=scale)
    built = build_resolved_acceleration_loop(PUMA, params, "wrist_center", X_WD, q_star)
    lin = linearize(built.diagram, built.context(), method="autodiff")
    return c, lin


def test_example3_orientation_loop_has_the_double_pole_at_minus_8():
    c, lin = _ex3_orientation_loop(load_scenario("wu_lin_ex3_darac").controller
                                   .orientation_scale)
    # the spec's double pole: s² + K_D s + K_P = (s + 8)² for K_P = 64, K_D = 16
    pole = -c.K_D / 2
    assert c.K_P == pytest.approx(pole ** 2)
    A = lin.A
    N = A - pole * np.eye(A.shape[0])
    assert np.linalg.norm(N @ N) < 1e-8 * np.linalg.norm(A) ** 2  # (A + 8I)² = 0
    assert np.max(np.abs(lin.eigenvalues - pole)) < 1e-3


def test_half_angle_error_as_printed_halves_the_rotational_stiffness():
    c, lin = _ex3_orientation_loop("as_defined")
    # rotational rows: s² + K_D s + K_P/2; translational rows: s² + K_D s + K_P
    rot = np.roots([1.0, c.K_D, c.K_P / 2])
    expected = np.sort(np.concatenate([np.repeat(rot, 3), np.full(6, -c.K_D / 2)]).real)
    got = np.sort(lin.eigenvalues.real)
    assert np.max(np.abs(lin.eigenvalues.imag)) < 1e-3
    np.testing.assert_allclose(got, expected, atol=1e-3)
    assert min(rot.real) == pytest.approx(-8 - np.sqrt(32), rel=1e-9)  # ≈ −13.66, −2.34


def test_bad_orientation_scale_names_the_field():
    yaml = open(_shipped("wu_lin_ex3_darac")).read()
    assert "orientation_scale: unit_gain" in yaml
    with pytest.raises(ScenarioError, match="orientation_scale"):
        parse_scenario(yaml.replace("orientation_scale: unit_gain",
                                    "orientation_scale: doubled"), "bad")


def _shipped(name):
    from diagrams.scenario import shipped_scenarios
    return shipped_scenarios()[name]


# ------------------------------------------------------------------- held wrist (item 3)


@pytest.mark.parametrize("name", ["wu_lin_ex1_darac", "wu_lin_ex1_drrac",
                                  "wu_lin_ex2_darac", "wu_lin_ex2_drrac"])
def test_position_examples_hold_the_wrist(name):
    assert load_scenario(name).controller.held_joints == [3, 4, 5]


def test_held_wrist_resolves_with_the_3x3_jacobian_of_joints_1_to_3():
    """The block's q̈* with joints 4-6 held equals an independent 3×3 solve over joints
    1-3 (Drake's Jacobian and bias directly) plus the hold's PD on joints 4-6."""
    model = make_controller_model(PUMA)
    plant = model.plant
    q = np.deg2rad([-15.0, -70.0, 60.0, 20.0, 35.0, -10.0])
    v = np.array([0.3, -0.2, 0.4, 0.5, -0.3, 0.2])
    hold = np.deg2rad([0.0, 30.0, 0.0])
    p_d = np.array([0.05, 0.25, 0.7])
    K_P, K_D = 64.0, 16.0
    block = ResolvedAccelerationController(
        plant, model.context, "wrist_center", method="rac", task="position", K_P=K_P,
        K_D=K_D, period=0.0, held_joints=[3, 4, 5], hold_positions=hold)
    ctx = block.CreateDefaultContext()
    block.estimated_state.FixValue(ctx, np.concatenate([q, v]))
    block.desired_pose.FixValue(ctx, pose_vector(RigidTransform(p_d)))
    qdd = block.GetOutputPort("qdd_star").Eval(ctx)

    pc = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(pc, np.concatenate([q, v]))
    frame = plant.GetFrameByName("wrist_center")
    J = jacobian(plant, pc, frame, "position")
    assert np.max(np.abs(J[:, 3:])) < 1e-12  # the wrist centre ignores joints 4-6
    p = frame.CalcPoseInWorld(pc).translation()
    a = K_P * (p_d - p) - K_D * (J @ v) - jdot_v(plant, pc, frame, "position")
    expected = np.concatenate([np.linalg.solve(J[:, :3], a),
                               K_P * (hold - q[3:]) - K_D * v[3:]])
    np.testing.assert_allclose(qdd, expected, rtol=1e-9, atol=1e-9)


def test_held_wrist_stays_put_and_the_free_wrist_drifts_under_darac():
    built, held, m_held = execute(load_scenario("wu_lin_ex1_darac"))
    _, free, m_free = execute(load_scenario("wu_lin_ex1_darac_free_wrist"))
    assert_ok(held)
    assert_ok(free)
    q0 = held["state"].data[0, 3:6]
    wrist = held["state"].data[:, 3:6]
    # the hold is a critically damped PD: the sampled torque near the singular circle
    # (arm accelerations of tens of rad/s²) nudges the wrist by about a degree, and the
    # hold brings it back to its start angles
    assert np.max(np.abs(wrist - q0)) < np.deg2rad(3.0)
    assert np.max(np.abs(wrist[-1] - q0)) < 1e-9
    assert m_held["residual_joint_speed"] < 1e-6
    assert np.max(np.abs(free["state"].data[-1, 3:6] - q0)) > 1.0  # free: radians away
    # free: the arm still reaches the target, but the wrist keeps spinning
    assert m_free["end_position_error_m"] < 1e-3
    v_end = free["state"].data[-1, 6:]
    assert np.linalg.norm(v_end[3:]) > 0.1
    assert np.linalg.norm(v_end[3:]) > 100 * np.linalg.norm(v_end[:3])


def test_held_joints_errors_name_the_field():
    yaml = open(_shipped("wu_lin_ex1_darac")).read()
    for bad in ("[3, 4, 9]", "[3, 3]", "[-1]", "[0, 1, 2, 3, 4, 5]"):
        with pytest.raises(ScenarioError, match="held_joints"):
            execute(parse_scenario(yaml.replace("held_joints: [3, 4, 5]", f"held_joints: {bad}"),
                "bad"))
    model = make_controller_model(PUMA)
    with pytest.raises(ParameterError, match="^hold_positions:"):
        ResolvedAccelerationController(model.plant, model.context, "wrist_center",
                                       held_joints=[3, 4, 5])


# --------------------------------------------------------- end state and noise (items 4, 9)


def test_end_state_metrics_are_the_largest_over_the_final_second():
    """Recomputed independently (common.end_effector_position at every logged state of
    the final second, and not before)."""
    from diagrams.experiments.common import end_effector_position

    built, result, m = execute(load_scenario("wu_lin_ex2_drrac"))
    t, x = result["state"].t, result["state"].data
    end = t >= t[-1] - 1.0
    p = np.array([end_effector_position(built.plant, "wrist_center", q) for q in x[end, :6]])
    nearest = np.asarray(m["nearest_reachable_point_m"])
    target = built.X_WD.translation()
    assert m["end_boundary_error_m"] == pytest.approx(
        np.max(np.linalg.norm(p - nearest, axis=1)), rel=1e-12)
    assert m["end_position_error_m"] == pytest.approx(
        np.max(np.linalg.norm(p - target, axis=1)), rel=1e-12)
    assert m["end_boundary_error_m"] >= m["final_boundary_error_m"]
    assert fam.END_STATE_WINDOW_S == 1.0 and t[-1] == pytest.approx(6.0)


#: The metrics the Wu & Lin claims are judged on, with the smallest threshold a claim
#: compares each with (the scale of the evaluator's noise band, :func:`diagrams.claims.judge_condition`).
CLAIM_METRICS = {"end_position_error_m": 1e-3, "end_boundary_error_m": 2e-3,
                 "residual_joint_speed": 1e-3, "q4_q6_counter_rotation": 0.0}
WU_LIN = ["wu_lin_ex1_darac", "wu_lin_ex1_darac_free_wrist", "wu_lin_ex1_drrac",
          "wu_lin_ex2_darac", "wu_lin_ex2_drrac", "wu_lin_ex3_darac", "wu_lin_ex3_drrac"]


@pytest.mark.parametrize("name", WU_LIN)
def test_shipped_integration_is_within_the_stated_numerical_noise(name):
    """The shipped integration (RK3 at 1e-4) against one 1000× tighter with 10× smaller
    steps: the claims' metrics move by less than NUMERICAL_NOISE_REL relative to the larger
    of the metric and the claim's threshold (the band the evaluator uses), touch counts
    not at all; and a second run is bit-identical (run-to-run noise zero)."""
    _, _, a = execute(load_scenario(name))
    _, _, again = execute(load_scenario(name))
    tight = load_scenario(name)
    tight.simulation.accuracy = tight.simulation.accuracy * 1e-3
    tight.simulation.max_step = tight.simulation.max_step / 10
    _, _, b = execute(tight)
    assert a == again
    assert a["boundary_touches"] == b["boundary_touches"]
    for key, threshold in CLAIM_METRICS.items():
        if key in b:
            scale = max(abs(b[key]), threshold)
            assert abs(a[key] - b[key]) <= NUMERICAL_NOISE_REL * scale, key


def test_a_difference_inside_the_noise_is_never_a_clear_verdict():
    below = Condition(Quantity("x", "", lambda m: 0.0), "<", 8.7690, noise("test"))
    inside = judge_condition(below, 8.7673)  # 0.02 %: inside 10x the noise
    assert inside.holds and inside.fragile
    assert judge_condition(below, 8.7700).holds is False
    clear = judge_condition(below, 7.0)
    assert clear.holds and not clear.fragile
    above = Condition(Quantity("x", "", lambda m: 0.0), ">", 1.0, noise("test"))
    r = judge_condition(above, 2.0)
    assert r.holds and r.margin == 1.0
    assert judge_condition(above, float("nan")).holds is False


def test_a_perturbed_scenario_fails_its_claim_in_the_report(tmp_path):
    """Run example 1 with DRRAC replaced by DARAC under the DRRAC variant: the claim that
    DRRAC touches once must be reported as not holding (in summary.json and the page)."""
    from diagrams.report import write_report
    outcomes = [run_scenario(load_scenario("wu_lin_ex1_darac"), None)]
    yaml = open(_shipped("wu_lin_ex1_drrac")).read().replace("method: drrac",
                                                             "method: darac")
    perturbed = parse_scenario(yaml, "wu_lin_ex1_drrac")
    outcomes.append(run_scenario(perturbed, None))
    assert all(o.status == "ok" for o in outcomes)
    write_report(tmp_path, outcomes)
    summary = json.loads((tmp_path / "summary.json").read_text())
    failing = summary["claims_failing"]
    assert any(c.startswith("DRRAC touches the singular circle once") for c in failing)
    assert any(c.startswith("DARAC touches the singular circle several") for c in failing)
    rows = {r["claim"]: r for r in summary["claims"]}
    once = next(r for c, r in rows.items() if c.startswith("DRRAC touches the singular"))
    assert once["holds"] is False and "touch" in once["measured"]
    # claims without their runs are listed as not tested, not as holding
    assert any("wu_lin_ex3" in r["measured"] for r in summary["claims"]
               if r["holds"] is None)
    section = (tmp_path / summary["pages"]["resolved_acceleration"]).read_text()
    row = section.split("DRRAC touches the singular circle once")[1].split("</tr>")[0]
    assert "does not hold" in row
    assert "not tested" in section
