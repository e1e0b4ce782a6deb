"""The declared claims of the singularity-robust inverses (Chiaverini, Sciavicco &
Siciliano) and of the Trussarm (Lee 2000): the pseudoinverse's exactness metric against an
independent computation, the claims' structure (every falsifier edits the row it means),
and each condition judged on hand-made metrics (the known mutations: comparing against the
slowest damped inverse, dropping the actuator-limit condition)."""

import dataclasses as dc
import types

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from diagrams.claims import Runs, evaluate
from diagrams.execution import execute
from diagrams.experiments import singularity_robust as sr
from diagrams.experiments import trussarm
from diagrams.robots import make_controller_model
from diagrams.scenario import load_scenario
from diagrams.simulation import Signal
from systems.singularity_robust.blocks import ClikParams
from systems.singularity_robust.kernels import StrategyParams

DAMPED = ("modified_pseudoinverse", "dls", "dls_manipulability",
          "dls_smallest_singular_value", "dls_selective", "dls_region")


def _runs(by_key):
    """``Runs`` of hand-made metrics: ``by_key[(experiment, variant)] = metrics``."""
    outcomes = [types.SimpleNamespace(status="ok", metrics=m, experiment=e, variant=v,
                                      scenario_path="")
                for (e, v), m in by_key.items()]
    return Runs(outcomes)


def _row(rows, key):
    return next(r for r in rows if r["key"] == key)


# ------------------------------------------------------------------ exactness metric


def _pose_fd_twist(line, t, h=1e-6):
    """``[ω; v]`` of the reference at ``t`` by central differences of its pose."""
    Xp, Xm = line.pose(t + h), line.pose(t - h)
    v = (Xp.translation() - Xm.translation()) / (2 * h)
    dR = (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * h)
    W = dR @ line.pose(t).rotation().matrix().T
    return np.concatenate([[W[2, 1], W[0, 2], W[1, 0]], v])


def _fd_jacobian(plant, frame, q, h=1e-7):
    """The 6×n spatial Jacobian ``[ω; v]`` of ``frame`` by central differences."""
    ctx = plant.CreateDefaultContext()
    cols = []
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = h
        plant.SetPositions(ctx, q + dq)
        Xp = frame.CalcPoseInWorld(ctx)
        plant.SetPositions(ctx, q - dq)
        Xm = frame.CalcPoseInWorld(ctx)
        plant.SetPositions(ctx, q)
        R = frame.CalcPoseInWorld(ctx).rotation().matrix()
        W = (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * h) @ R.T
        cols.append(np.concatenate([[W[2, 1], W[0, 2], W[1, 0]],
                                    (Xp.translation() - Xm.translation()) / (2 * h)]))
    return np.array(cols).T


def test_rate_residual_away_matches_an_independent_computation():
    """Hand-made samples on the PUMA's comparison diagram: rates that realise a known
    fraction (1 − α) of ẋ, checked against finite-difference Jacobians and twists; a sample
    near the singular joint (|q5| < 10°) is left out, and the transpose has no residual."""
    scenario = load_scenario("puma_ik_through_wrist")
    source = scenario.robot.source()
    q0 = np.deg2rad(np.asarray(scenario.initial.q, float))
    X_1 = RigidTransform(RollPitchYaw(np.deg2rad(scenario.command.rpy)),
                         np.asarray(scenario.command.position, float))
    strategies = [StrategyParams("pseudoinverse"), StrategyParams("transpose", K=50.0)]
    T, K = 0.001, 7.0
    built = sr.build_differential_ik_comparison(
        source, "wrist_center", q0, X_1, ClikParams(K=K, period=T), strategies,
        singular_joint=4)
    model = make_controller_model(source, end_effector="wrist_center")
    plant = model.plant
    frame = plant.GetFrameByName("wrist_center")
    rng = np.random.default_rng(3)
    times = np.array([1.2, 2.0, 2.5, 3.1])
    qs = [q0 + rng.normal(0, 0.05, 6) for _ in times]
    qs[2][4] = np.deg2rad(3.0)          # inside the singular region: excluded
    for q in (qs[0], qs[1], qs[3]):
        q[4] = np.deg2rad(25.0) * np.sign(q[4] or 1.0)
    errors = [rng.normal(0, 1e-3, 6) for _ in times]
    alphas = (0.3, 0.05, 0.0, 0.1)
    qdots, xdots = [], []
    for t, q, e, a in zip(times, qs, errors, alphas):
        xdot = K * e + _pose_fd_twist(built.controller, t - T)
        J = _fd_jacobian(plant, frame, q)
        qdots.append((1 - a) * np.linalg.solve(J, xdot) if a else 100.0 * np.ones(6))
        xdots.append(xdot)
    signals = {}
    for label in ("pseudoinverse", "transpose"):
        signals[f"{label}.q"] = Signal(times, np.array(qs))
        signals[f"{label}.qdot"] = Signal(times, np.array(qdots))
        signals[f"{label}.task_error"] = Signal(times, np.array(errors))
    keep = [0, 1, 3]
    expected = (max(alphas[k] * np.linalg.norm(xdots[k]) for k in keep)
                / max(np.linalg.norm(xdots[k]) for k in keep))
    got = sr.rate_residual_away(built, signals, "pseudoinverse")
    assert got == pytest.approx(expected, rel=1e-5)
    assert sr.rate_residual_away(built, signals, "transpose") is None
    # every sample inside the region: nothing to judge
    assert sr.rate_residual_away(built, signals, "pseudoinverse", away_deg=30.0) is None


def test_the_pseudoinverse_is_exact_and_dls_is_not_on_a_short_line():
    scenario = load_scenario("puma_ik_through_wrist")
    scenario.controller = dc.replace(
        scenario.controller, strategies=[s for s in scenario.controller.strategies
                                         if s.kind in ("pseudoinverse", "dls")])
    scenario.duration = 1.5
    _, _, metrics = execute(scenario)
    table = metrics["strategies"]
    assert table["pseudoinverse"]["max_rate_residual_away"] < 1e-12
    # DLS leaves λ²/(σ²+λ²) of the small directions unrealised: far from rounding
    assert table["dls"]["max_rate_residual_away"] > 1e-4
    assert "max_rate_residual_away" not in table.get("transpose", {})


# ------------------------------------------------------------------ claims' structure


@pytest.mark.parametrize("family", [sr, trussarm])
def test_every_claim_has_a_basis_and_a_falsifier(family):
    assert family.CLAIMS and not hasattr(family, "claims")
    keys = [c.key for c in family.CLAIMS]
    assert len(set(keys)) == len(keys)
    for c in family.CLAIMS:
        assert c.key.startswith(family.SOURCE.key + ".") and c.section == family.SOURCE.key
        assert c.falsifiers and c.conditions
        for cond in c.conditions:
            assert cond.basis.text.strip()


@pytest.mark.parametrize("name", ["puma_ik_through_wrist", "puma_ik_near_wrist",
                                  "puma_ik_outside_workspace", "ur5_ik_through_wrist",
                                  "ur5_ik_near_wrist", "ur5_ik_outside_workspace"])
def test_the_falsifiers_edit_the_rows_they_name(name):
    kinds = [s.kind for s in load_scenario(name).controller.strategies]
    for kind, index in sr.STRATEGY_INDEX.items():
        assert kinds[index] == kind, (name, kind)


def test_thresholds_come_from_the_thesis():
    assert trussarm.FINE_RATIO == pytest.approx(1.3 / 0.2)
    fine = next(c for c in trussarm.CLAIMS if c.key == "trussarm.square.fine_cuts_error")
    assert fine.conditions[0].threshold == pytest.approx(6.5)
    assert fine.conditions[0].basis.kind == "document"


# ------------------------------------------------------------------ SR-IK conditions


def _through(pinv_speed=1000.0, damped_speed=0.3, fastest=None, jump=2000.0,
             modified_jump=1e-3, error=1e-3, final=1e-12, residual=1e-15):
    rows = {"pseudoinverse": {"max_joint_speed": pinv_speed, "max_tracking_error": 0.0,
                              "final_tracking_error": 0.0,
                              "max_joint_velocity_jump": jump,
                              "max_rate_residual_away": residual},
            "pseudoinverse_rows": {"max_joint_speed": pinv_speed},
            "transpose": {"max_joint_speed": 0.3, "max_tracking_error": 0.05,
                          "final_tracking_error": 0.02}}
    for kind in DAMPED:
        rows[kind] = {"max_joint_speed": damped_speed, "max_tracking_error": error,
                      "final_tracking_error": final, "max_joint_velocity_jump": modified_jump,
                      "max_rate_residual_away": 0.05}
    if fastest is not None:
        rows["dls_selective"]["max_joint_speed"] = fastest
    return {"strategies": rows}


def _sr_rows(metrics):
    return evaluate(sr.CLAIMS, _runs({("puma_ik", "through_wrist"): metrics}))


def test_the_speed_claim_is_judged_on_the_fastest_damped_inverse():
    key = "singularity_robust.puma.through_wrist.damped_rates_bounded"
    assert _row(_sr_rows(_through()), key)["verdict"] == "holds"
    # one damped inverse as fast as the pseudoinverse: "every damped inverse" fails,
    # though the slowest is still 3000× below
    assert _row(_sr_rows(_through(fastest=500.0)), key)["verdict"] == "does not hold"


def test_the_exactness_claim_fails_on_a_residual_above_rounding():
    key = "singularity_robust.puma.through_wrist.pseudoinverse_exact_away"
    assert _row(_sr_rows(_through()), key)["verdict"] == "holds"
    assert _row(_sr_rows(_through(residual=1e-6)), key)["verdict"] == "does not hold"


def test_each_accuracy_condition_fails_alone():
    key = "singularity_robust.puma.through_wrist.damped_accuracy"
    assert _row(_sr_rows(_through()), key)["verdict"] == "holds"
    assert _row(_sr_rows(_through(error=0.02)), key)["verdict"] == "does not hold"
    assert _row(_sr_rows(_through(final=2e-4)), key)["verdict"] == "does not hold"


def test_each_jump_condition_fails_alone():
    key = "singularity_robust.puma.through_wrist.modified_removes_jump"
    assert _row(_sr_rows(_through()), key)["verdict"] == "holds"
    # the pseudoinverse's jump not an order above the modified one's
    assert _row(_sr_rows(_through(jump=5e-3)), key)["verdict"] == "does not hold"
    # the modified rate itself jumps (a third of its peak in one sample)
    assert _row(_sr_rows(_through(modified_jump=0.1)), key)["verdict"] == "does not hold"


def test_near_and_outside_claims_need_every_condition():
    def near(p_speed, d_speed, p_err, d_err):
        return {"strategies": {"pseudoinverse": {"max_joint_speed": p_speed,
                                                 "max_tracking_error": p_err},
                               "dls": {"max_joint_speed": d_speed,
                                       "max_tracking_error": d_err}}}

    def judge(variant, metrics):
        rows = evaluate(sr.CLAIMS, _runs({("puma_ik", variant): metrics}))
        return _row(rows, f"singularity_robust.puma.{variant}."
                    + ("dls_trades_accuracy" if variant == "near_wrist" else "dls_bounded"))

    assert judge("near_wrist", near(9.0, 3.0, 1e-7, 0.015))["verdict"] == "holds"
    assert judge("near_wrist", near(9.0, 6.0, 1e-7, 0.015))["verdict"] == "does not hold"
    assert judge("near_wrist", near(9.0, 3.0, 1e-3, 0.005))["verdict"] == "does not hold"
    assert judge("outside_workspace", near(3e6, 2.0, 1, 1))["verdict"] == "holds"
    assert judge("outside_workspace", near(3e6, 1e5, 1, 1))["verdict"] == "does not hold"
    assert judge("outside_workspace", near(15.0, 2.0, 1, 1))["verdict"] == "does not hold"


# ------------------------------------------------------------------ Trussarm conditions


def _tracking(coarse=1.5, fine=0.1, ext_coarse=59.0, ext_fine=59.0):
    def m(err, ext):
        return {"max_tracking_error_mm": err, "rms_tracking_error_mm": err / 2,
                "max_actuator_extension_mm": ext, "max_model_tracking_error_mm": err / 3,
                "max_arm_error_mm": err}
    return {("trussarm_square", "coarse"): m(coarse, ext_coarse),
            ("trussarm_square", "fine"): m(fine, ext_fine)}


def _fine_verdict(**kw):
    rows = evaluate(trussarm.CLAIMS, _runs(_tracking(**kw)))
    return _row(rows, "trussarm.square.fine_cuts_error")["verdict"]


def test_fine_positioning_claim_needs_each_condition():
    assert _fine_verdict() == "holds"
    assert _fine_verdict(fine=0.3) == "does not hold"              # 5× only, and > 0.2 mm
    assert _fine_verdict(coarse=1.2, fine=0.19) == "does not hold"  # 6.3× < 6.5×
    # the coarse error's size is the built arm's outcome, judged in the comparisons, not
    # a condition of the claim: a small or a large one with the thesis's ratio holds
    assert _fine_verdict(coarse=0.9, fine=0.1) == "holds"
    assert _fine_verdict(coarse=3.0, fine=0.1) == "holds"
    # the actuator limit of either run, on its own
    assert _fine_verdict(ext_fine=80.0) == "does not hold"
    assert _fine_verdict(ext_coarse=80.0) == "does not hold"


def _velocity(errors):
    return {("trussarm_velocity", f"nt{n}"): {"velocity_tracking_error_norm": e}
            for n, e in zip(trussarm.VELOCITY_POINTS, errors)}


def test_velocity_claim_follows_the_first_order_fall():
    key = "trussarm.velocity.error_falls_with_nt"
    first_order = [1.777 / n for n in trussarm.VELOCITY_POINTS]
    rows = evaluate(trussarm.CLAIMS, _runs(_velocity(first_order)))
    assert _row(rows, key)["verdict"] == "holds"
    for i in range(len(first_order) - 1):
        flat = list(first_order)
        flat[i + 1] = flat[i]        # no gain between n_t[i] and n_t[i+1]
        rows = evaluate(trussarm.CLAIMS, _runs(_velocity(flat)))
        assert _row(rows, key)["verdict"] == "does not hold", i


def test_tip_speed_is_compared_with_the_thesis():
    def verdict(vx, vz):
        m = {"tip_speed_x_cm_s": vx, "tip_speed_z_cm_s": vz}
        rows = evaluate(trussarm.CLAIMS, _runs({("trussarm_performance", ""): m}))
        return _row(rows, "trussarm.performance.tip_speed")["verdict"]

    assert verdict(20.0, 5.0) == "holds"
    assert verdict(8.0, 5.0) == "does not hold"     # x below half the thesis's 20 cm/s
    assert verdict(20.0, 11.0) == "does not hold"   # z above twice 5 cm/s
    assert verdict(13.0, 9.0) == "does not hold"    # sideways not 2× faster
