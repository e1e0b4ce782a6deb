"""Sciavicco & Siciliano's case study: the shipped four-link runs and the xArm7 sphere.

Each run is one diagram (line reference → extended-Jacobian CLIK block); the assertions
are the paper's figures with the issue's tolerances, read from the logged trajectories.
"""

import numpy as np
import pytest
from conftest import shipped_run

from diagrams.errors import ScenarioError
from diagrams.claims import Runs, evaluate
from diagrams.experiments import redundant_clik as fam
from diagrams.robots import ROBOTS
from diagrams.runner import RunOutcome, execute
from diagrams.scenario import load_scenario, parse_scenario, scenarios_dir

RUNS = ("unconstrained", "obstacle", "obstacle_law10", "joint_limit", "both", "both_law10")


@pytest.fixture(scope="module")
def case():
    out = {}
    for variant in RUNS:
        scenario = load_scenario(f"planar_4link_clik_{variant}")
        built, result, metrics = shipped_run(f"planar_4link_clik_{variant}")
        assert result.status == "ok", (variant, result.status)
        out[variant] = (scenario, built, result, metrics)
    return out


def test_the_paper_joint_convention_is_mapped_explicitly():
    """q(0) = (180, −30, −90, −30)° in the paper's convention puts the tip at
    (0.5598, −0.15) m (relative angles from the y axis)."""
    scenario = load_scenario("planar_4link_clik_obstacle")
    built = fam.build(scenario)
    convention = ROBOTS["planar_4link"].conventions["sciavicco_siciliano"]
    q_paper = np.deg2rad([180.0, -30.0, -90.0, -30.0])
    np.testing.assert_allclose(built.x0[:4], convention.to_model(q_paper), atol=1e-12)
    np.testing.assert_allclose(built.X_0.translation()[:2], [0.5598, -0.15], atol=1e-4)
    # the independent formula of the paper: p = Σ lᵢ [sin φᵢ, cos φᵢ], φᵢ = q₁ + … + qᵢ
    phi = np.cumsum(q_paper)
    np.testing.assert_allclose(built.X_0.translation()[:2],
                               0.3 * np.array([np.sin(phi).sum(), np.cos(phi).sum()]), atol=1e-12)


def test_unconstrained_link4_hits_the_obstacle_and_q3_passes_its_limit(case):
    m = case["unconstrained"][3]
    assert m["min_obstacle_distance_m"] < 1e-3
    assert m["max_q3_deg"] > -80.0
    assert m["max_tracking_error_m"] < 1e-3


def test_obstacle_law23_dips_below_the_threshold_then_tends_to_it(case):
    m = case["obstacle"][3]
    assert 0.0 < m["min_obstacle_distance_m"] < 0.03      # below d_o, never in contact
    assert abs(m["final_obstacle_distance_m"] - 0.03) < 1e-3
    assert m["final_tracking_error_m"] < 1e-4
    assert m["max_tracking_error_m"] < 0.05                # stated in the note: 32 mm


def test_obstacle_law10_meets_the_constraint_all_along(case):
    m = case["obstacle_law10"][3]
    assert m["min_obstacle_distance_m"] >= 0.03 - 1e-3
    assert m["max_tracking_error_m"] < 1e-3


def test_joint_limit_brakes_q3_at_minus_82(case):
    m = case["joint_limit"][3]
    assert m["max_q3_deg"] <= -80.0
    assert abs(m["final_q3_deg"] + 82.0) < 0.1
    assert m["max_tracking_error_m"] <= 2e-3


def test_both_constraints_law23_release_the_joint_limit(case):
    m = case["both"][3]
    assert m["max_q3_deg"] <= -80.0
    assert abs(m["final_obstacle_distance_m"] - 0.03) < 1e-3
    assert m["min_obstacle_distance_m"] > 0.0
    events = m["constraint_events"]["joint_limit_q3"]
    assert events["released_s"] and not events["active_at_end"]
    assert events["activated_s"][0] < events["released_s"][-1]
    # the release follows the obstacle constraint's activation and q3 leaves -82 deg
    assert m["obstacle_activation_s"] < m["joint_limit_release_s"] < 5.0
    assert m["final_q3_deg"] < -82.0 - 0.1
    assert m["max_tracking_error_m"] < 0.05                # stated in the note: 22 mm


def test_both_constraints_law10_hold_all_along(case):
    m = case["both_law10"][3]
    assert m["max_q3_deg"] <= -80.0 + 0.1
    assert m["min_obstacle_distance_m"] >= 0.03 - 1e-3
    assert m["max_tracking_error_m"] < 1e-3


def test_activation_follows_the_error_sign(case):
    """Logged flags: a constraint is active only where its error is ≥ 0 (it is released
    when the error turns negative), and it is active somewhere the error is > 0."""
    _, built, result, _ = case["joint_limit"]
    active = result["active"].data[:, 0] > 0.5
    error = result["constraint_error"].data[:, 0]
    # the flag of a sample is decided on the error of that sample's update
    assert np.all(error[1:][active[1:] & ~active[:-1]] > 0)  # activations at e > 0
    assert np.all(error[1:][~active[1:] & active[:-1]] < 0)  # releases at e < 0


def test_claims_of_the_case_study_are_judged(case):
    """Every claim on the six case-study runs is judged (none ``not tested``); those the
    paper states from its figures hold (the tracking-error reading may not: see its
    claim)."""
    outcomes = [RunOutcome(f"planar_4link_clik_{v}", fam.SOURCE.key, "ok", 5.0, 0.0, m, [],
                           experiment="planar_4link_clik", variant=v)
                for v, (_, _, _, m) in case.items()]
    rows = {r["key"]: r for r in evaluate(fam.CLAIMS, Runs(outcomes))}
    mine = [c for c in fam.CLAIMS if all(e == "planar_4link_clik" for e, _ in c.runs.values())]
    assert len(mine) == 9
    for c in mine:
        assert rows[c.key]["verdict"] != "not tested", rows[c.key]
        assert all(r["basis"] for r in rows[c.key]["conditions"])
    for key in ("run1.collides_and_passes_limit", "run2.distance_tends_to_threshold",
                "run3.joint_braked_at_threshold", "run4.constraints_met",
                "run4.release_follows_obstacle", "tracking.steady_state_zero",
                "law10.obstacle_held", "law10.both_held"):
        assert rows[f"sciavicco87.{key}"]["holds"], rows[f"sciavicco87.{key}"]


def test_xarm7_constraint_keeps_the_forearm_out_of_the_sphere():
    free = shipped_run("xarm7_clik_sphere_unconstrained")[2]
    kept = shipped_run("xarm7_clik_sphere")[2]
    assert free["min_obstacle_distance_m"] < 0.0            # the forearm enters the sphere
    assert kept["min_obstacle_distance_m"] >= 0.03 - 1e-3
    assert kept["max_tracking_error_m"] < 1e-3


def _text(name):
    return (scenarios_dir() / f"{name}.yaml").read_text()


def test_an_obstacle_on_the_end_point_path_ends_in_deadlock():
    """Over-constrained on purpose: a big obstacle around the end of the line, guarding
    link 4 and the tip's own link, so the task cannot be met: a clear deadlock status."""
    text = _text("planar_4link_clik_obstacle").replace(
        "{name: c, shape: sphere, radius: 0.001, position: [0.7, -0.28, 0.0]}",
        "{name: c, shape: sphere, radius: 0.03, position: [0.84, -0.2, 0.0]}")
    scenario = parse_scenario(text, "deadlock")
    _, result, _ = execute(scenario)
    assert result.status.startswith("failed: deadlock"), result.status


def test_bad_constraints_are_clear_errors():
    text = _text("planar_4link_clik_both")
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace("threshold: 0.03,", "threshold: -0.03,"), "bad")
    assert info.value.field == "controller.constraints[0].threshold"
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text.replace("obstacle: c,", "obstacle: nowhere,"), "bad")
    assert info.value.field == "controller.constraints[0].obstacle"
    inside = parse_scenario(text.replace("position: [0.7, -0.28, 0.0]",
                                         "position: [0.485, -0.28, 0.0]").replace(
        "radius: 0.001", "radius: 0.05"), "inside")
    _, result, _ = execute(inside)  # the obstacle overlaps link 4 at the start
    assert result.status.startswith("failed:") and "obstacle" in result.status, result.status
