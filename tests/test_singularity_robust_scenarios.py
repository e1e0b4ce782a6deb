"""Inverse differential kinematics through singularities: the shipped comparisons.

One diagram per scenario: a straight task line tracked by one CLIK integrator per strategy.
The tests check the construction of the lines (through, near and past the wrist
singularity), the paper's accuracy-against-robustness trade-off on them, and that bad
strategy parameters are refused naming the field.
"""

import dataclasses as dc

import numpy as np
import pytest
from conftest import shipped_run

from diagrams.errors import ScenarioError
from diagrams.experiments import singularity_robust as fam
from diagrams.claims import Runs, evaluate
from diagrams.runner import RunOutcome, execute
from diagrams.scenario import load_scenario, parse_scenario

DAMPED = ("modified_pseudoinverse", "dls", "dls_manipulability",
          "dls_smallest_singular_value", "dls_selective", "dls_region")


def _only(name, kinds, duration=None):
    """A shipped scenario restricted to some strategies (and optionally shortened)."""
    scenario = load_scenario(name)
    c = scenario.controller
    scenario.controller = dc.replace(c, strategies=[s for s in c.strategies if s.kind in kinds])
    if duration is not None:
        scenario.duration = duration
    return scenario


@pytest.fixture(scope="module", params=["puma_ik_through_wrist", "ur5_ik_through_wrist"])
def through(request):
    scenario = load_scenario(request.param)
    built, result, metrics = shipped_run(request.param)
    return scenario, built, result, metrics["strategies"]


def test_the_line_passes_through_the_wrist_singularity(through):
    """q5 changes sign along the damped runs and σ_min(J) of the exact pseudoinverse run
    drops to ~0: the constructed line really crosses the singularity."""
    _, _, result, table = through
    q5 = result["dls.q"].data[:, 4]
    assert q5[0] * q5[-1] < 0 and abs(q5[0]) > np.deg2rad(15) and abs(q5[-1]) > np.deg2rad(15)
    assert table["pseudoinverse"]["min_sigma_min"] < 1e-5
    assert table["dls"]["min_abs_q_singular_deg"] < 0.1


def test_pseudoinverse_rates_are_ten_times_every_damped_strategy(through):
    _, _, _, table = through
    plain = table["pseudoinverse"]["max_joint_speed"]
    for kind in DAMPED:
        assert plain >= 10 * table[kind]["max_joint_speed"], kind


def test_damped_strategies_track_within_the_stated_bound(through):
    """Every damped strategy keeps the position error under DAMPED_ERROR_BOUND_M (10 mm)
    through the singularity, and back under 1 mm at the end of the line."""
    _, _, _, table = through
    for kind in DAMPED:
        assert table[kind]["max_tracking_error"] < fam.DAMPED_ERROR_BOUND_M, kind
        assert table[kind]["final_tracking_error"] < 1e-3, kind
        assert table[kind]["status"] == "ok"


def test_modified_pseudoinverse_has_no_velocity_jump(through):
    _, _, _, table = through
    assert (table["modified_pseudoinverse"]["max_joint_velocity_jump"]
            < table["pseudoinverse"]["max_joint_velocity_jump"])
    # bounded as the damped schemes, not merely smaller
    assert table["modified_pseudoinverse"]["max_joint_velocity_jump"] < 0.1


@pytest.mark.parametrize("through", ["puma_ik_through_wrist"], indirect=True)
def test_pseudoinverse_is_exact_away_from_the_degenerate_direction(through):
    """Accuracy: on the PUMA's line the plain pseudoinverse's error stays at the level of
    the discretisation (µm), far below the damped strategies' (the trade-off). (On the
    UR5's exact crossing the pseudoinverse diverges instead.)"""
    _, _, _, table = through
    assert table["pseudoinverse"]["max_tracking_error"] < 1e-5
    assert table["dls"]["max_tracking_error"] > 10 * table["pseudoinverse"]["max_tracking_error"]


def test_the_near_line_keeps_two_degrees_from_the_singularity():
    scenario = _only("puma_ik_near_wrist", ("pseudoinverse", "dls"))
    _, result, metrics = execute(scenario)
    table = metrics["strategies"]
    assert table["pseudoinverse"]["min_abs_q_singular_deg"] == pytest.approx(2.0, abs=0.2)
    # exact but fast near the singularity; DLS slower and less accurate
    p, d = table["pseudoinverse"], table["dls"]
    assert p["max_tracking_error"] < 1e-5 < d["max_tracking_error"]
    assert d["max_joint_speed"] < p["max_joint_speed"]


def test_outside_the_workspace_dls_stays_bounded_and_the_pseudoinverse_diverges():
    scenario = _only("puma_ik_outside_workspace", ("pseudoinverse", "dls"))
    _, result, metrics = execute(scenario)
    table = metrics["strategies"]
    assert table["pseudoinverse"]["status"] == "diverged"
    assert table["dls"]["status"] == "ok" and table["dls"]["max_joint_speed"] < 10.0
    # DLS ends at the boundary point of the line: the residual is the unreachable part
    p_end = scenario.command.position
    reach = np.linalg.norm(np.asarray(p_end[:2]))
    assert 0.1 < table["dls"]["final_tracking_error"] < reach


def test_claim_rows_hold_on_the_shipped_comparison(through):
    """The four through-the-singularity claims of this arm hold on the shipped run (the
    other variants' claims are not tested without their runs)."""
    scenario, _, _, table = through
    outcome = RunOutcome(scenario.name, "singularity_robust", "ok", 5.0, 0.0,
                         {"strategies": table}, [], experiment=scenario.experiment,
                         variant=scenario.variant)
    rows = evaluate(fam.CLAIMS, Runs([outcome]))
    arm = scenario.experiment.split("_")[0]
    mine = [r for r in rows if r["key"].startswith(f"singularity_robust.{arm}.through_wrist.")]
    assert len(mine) == 4 and all(r["verdict"] == "holds" for r in mine), mine
    assert all(r["condition"] and r["margin"] and r["basis"] for r in mine)
    others = [r for r in rows if r not in mine]
    assert others and all(r["verdict"] == "not tested" for r in others)


@pytest.mark.parametrize("edit,field", [
    ("{kind: dls, damping: 0.05}", "controller.strategies[4].damping"),
    ("{kind: dls_smallest_singular_value, epsilon: 0.1}", "controller.strategies[6].epsilon"),
    ("{kind: dls_manipulability, w0: 0.02, damping_max: 0.05}", "controller.strategies[5].w0"),
])
def test_invalid_damping_parameters_name_the_field(edit, field):
    bad = {"{kind: dls, damping: 0.05}": "{kind: dls, damping: -0.05}",
           "{kind: dls_smallest_singular_value, epsilon: 0.1}":
               "{kind: dls_smallest_singular_value, epsilon: 0.0}",
           "{kind: dls_manipulability, w0: 0.02, damping_max: 0.05}":
               "{kind: dls_manipulability, w0: -1, damping_max: 0.05}"}[edit]
    from diagrams.scenario import scenarios_dir

    text = (scenarios_dir() / "puma_ik_through_wrist.yaml").read_text()
    assert edit in text
    with pytest.raises(ScenarioError) as info:  # refused when the file is read
        parse_scenario(text.replace(edit, bad), "bad")
    assert info.value.field == field


def test_a_parameter_the_kind_does_not_take_is_refused():
    from diagrams.scenario import scenarios_dir

    text = (scenarios_dir() / "puma_ik_through_wrist.yaml").read_text()
    with pytest.raises(ScenarioError, match=r"controller.strategies\[0\].epsilon"):
        parse_scenario(text.replace("{kind: pseudoinverse}", "{kind: pseudoinverse, epsilon: 1}"),
                       "bad")
    with pytest.raises(ScenarioError, match=r"controller.strategies\[0\].kind"):
        parse_scenario(text.replace("{kind: pseudoinverse}", "{kind: magic}"), "bad")


def test_every_strategy_row_has_the_issue_metrics():
    scenario = _only("puma_ik_near_wrist", ("transpose",), duration=0.5)
    _, _, metrics = execute(scenario)
    row = metrics["strategies"]["transpose"]
    for key in ("max_joint_speed", "rms_tracking_error", "max_tracking_error",
                "max_joint_velocity_jump", "mean_step_cost_us"):
        assert np.isfinite(row[key]) and row[key] >= 0, key
    assert dc.is_dataclass(scenario.controller)
