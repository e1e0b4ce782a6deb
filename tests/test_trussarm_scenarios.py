"""The Trussarm family on its shipped scenarios: the issue's acceptance figures (fine vs
coarse positioning, velocity tracking against n_t, reach hierarchy vs controllable
workspace), the claims, the strict reading and the animation."""

import dataclasses as dc

import numpy as np
import pytest
from conftest import shipped_run

from diagrams import animation, report
from diagrams.errors import ScenarioError
from diagrams.execution import execute
from diagrams.experiments import trussarm
from diagrams.claims import Runs, evaluate
from diagrams.runner import RunOutcome
from diagrams.scenario import load_scenario, parse_scenario

TRACKING = ("trussarm_square_coarse", "trussarm_square_fine", "trussarm_circle_coarse",
            "trussarm_circle_fine", "trussarm_square_four_modules_coarse")
VELOCITY = tuple(f"trussarm_velocity_nt{n}" for n in trussarm.VELOCITY_POINTS)


def _outcome(scenario, result, metrics):
    return RunOutcome(scenario=scenario.name, source=scenario.source, status=result.status,
                      duration_s=result.end_time_s, wall_time_s=0.0, metrics=metrics,
                      figures=[], experiment=scenario.experiment, variant=scenario.variant)


@pytest.fixture(scope="module")
def tracking_runs():
    out = {}
    for name in TRACKING:
        scenario = load_scenario(name)
        built, result, metrics = shipped_run(name)
        assert result.status == "ok", (name, result.status)
        out[name] = (scenario, built, result, metrics)
    return out


def test_fine_positioning_cuts_the_maximum_error_as_the_thesis_does(tracking_runs):
    for shape in ("square", "circle"):
        coarse = tracking_runs[f"trussarm_{shape}_coarse"][3]
        fine = tracking_runs[f"trussarm_{shape}_fine"][3]
        # the thesis: 1.3 mm -> 0.2 mm, 6.5x (Lee 2000, section 6.2)
        assert (coarse["max_tracking_error_mm"]
                >= trussarm.FINE_RATIO * fine["max_tracking_error_mm"]), shape
        # the coarse error is the model's own (ramps between control points) plus the
        # built arm's difference from the model: no more than their sum
        assert coarse["max_tracking_error_mm"] <= (coarse["max_model_tracking_error_mm"]
                                                   + coarse["max_arm_error_mm"] + 1e-9)
        # the fine layer measures the real tip: it removes the arm's difference, so its
        # error is far below the arm's difference it corrects
        assert fine["max_tracking_error_mm"] < 0.2 * fine["max_arm_error_mm"]
        for m in (coarse, fine):
            assert m["within_limits"] and m["unreachable_point"] == 0
            assert m["max_actuator_speed_mm_s"] <= 26.4  # the fastest module's limit


def test_the_coarse_error_is_the_built_arm_at_the_control_points(tracking_runs):
    """At each control point the model's tip is on the path (the coarse layer is exact
    there) and the real tip misses it by what the arm's actuator errors (zero offsets,
    encoder rounding) predict to first order, ``J_x (∂L/∂q)⁻¹ δL``: an independent
    formula; what is left is the module dimensions' part, whose tolerance is a tenth of
    the zeros' (0.05 vs 0.5 mm), so well under a fifth of the miss."""
    from systems.trussarm import chain, geometry
    from systems.trussarm.imperfections import realise

    scenario, built, result, _ = tracking_runs["trussarm_square_coarse"]
    assert built.imperfections is not None and built.imperfections.zero_tolerance == 5e-4
    arm = realise(built.imperfections, built.modules, built.geometry)
    times, points, _ = scenario.controller.path.control_points()
    tip, model_tip = result["tip"], result["model_tip"]
    for t_j, x_j in zip(times[1:], points[1:]):
        assert np.linalg.norm(model_tip.at(t_j) - x_j) < 2e-5
        q = result["configuration"].at(t_j)
        L = result["lengths"].at(t_j)
        dL_dq = np.zeros((6, 6))
        for i, block in enumerate(geometry.actuator_jacobian(q.reshape(2, 3), built.geometry)):
            dL_dq[3 * i:3 * i + 3, 3 * i:3 * i + 3] = block
        predicted = (chain.position_jacobian(q, tool=(0.0, 0.0, 0.0))
                     @ np.linalg.solve(dL_dq, arm.lengths(L) - L))
        miss = tip.at(t_j) - x_j
        assert np.linalg.norm(miss) > 1e-3  # the arm misses the point by millimetres
        assert np.linalg.norm(miss - predicted) < 0.2 * np.linalg.norm(miss)


def test_tracking_claims_hold_and_a_weak_fine_layer_makes_them_fail(tracking_runs):
    outcomes = [_outcome(s, r, m) for s, _, r, m in tracking_runs.values()]
    rows = [r for r in evaluate(trussarm.CLAIMS, Runs(outcomes))
            if r["key"].endswith("fine_cuts_error")]
    assert len(rows) == 2 and all(r["verdict"] == "holds" for r in rows), rows
    # perturb: a fine layer that only takes 1 % steps cannot follow the path
    scenario = load_scenario("trussarm_square_fine")
    weak = dc.replace(scenario, controller=dc.replace(
        scenario.controller, fine=dc.replace(scenario.controller.fine, gain=0.01)))
    _, result, metrics = execute(weak)
    assert result.status == "ok"
    outcomes = [o for o in outcomes if o.scenario != "trussarm_square_fine"]
    outcomes.append(_outcome(weak, result, metrics))
    square = [r for r in evaluate(trussarm.CLAIMS, Runs(outcomes))
              if r["key"] == "trussarm.square.fine_cuts_error"]
    assert len(square) == 1 and square[0]["verdict"] == "does not hold"
    rows = report.claims(outcomes)
    summary = report.summary(outcomes)
    assert any("fine positioning" in claim for claim in summary["claims_failing"])
    page = report.render_pages(outcomes, rows)[report.page_name("trussarm")]
    assert "does not hold" in page


def _quarter(name):
    scenario = load_scenario(name)
    return dc.replace(scenario, duration=np.pi / 2)


def test_velocity_tracking_error_falls_monotonically_with_the_trajectory_points():
    errors = []
    for name in VELOCITY:
        scenario = _quarter(name)
        built, result, metrics = execute(scenario)
        assert result.status == "ok"
        errors.append(metrics["velocity_tracking_error_norm"])
        if name.endswith("nt20"):
            # the tip is the integral of the held velocity (no feedback): an independent
            # formula for the whole trajectory
            ref = built.reference
            t = result["tip"].t
            period = ref.period
            k = np.floor(t / period + 1e-9)
            starts = k * period
            integral = np.array([
                sum((ref.velocity_at(i * period) * period for i in range(int(kk))),
                    np.zeros(3)) for kk in k])
            integral += ref.velocity_at(starts) * (t - starts)[:, None]
            expected = ref.position_at(0.0) + integral
            assert np.allclose(result["tip"].data, expected, atol=2e-5)
    assert all(a > b for a, b in zip(errors[:-1], errors[1:])), errors


def test_a_robot_for_the_trussarm_is_refused_by_field():
    text = """
name: x
controller: !Trussarm {study: tracking}
robot: {name: puma560}
"""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, name="x")
    assert info.value.field == "robot"


@pytest.mark.parametrize("body, field", [
    ("{study: walking}", "controller.study"),
    ("{modules: 0}", "controller.modules"),
    ("{path: {shape: square, points: 6}}", "controller.path.points"),
    # 1e12 m/s: 1e-13 s between control points, 4 s of dwell would be 4e13 of them
    ("{path: {shape: circle, speed: 1.0e12}}", "controller.path.dwell"),
    ("{fine: {gain: 2.0}}", "controller.fine.gain"),
    ("{fine: {period: 0.0}}", "controller.fine.period"),
    ("{sensor: {noise: -1.0}}", "controller.sensor.noise"),
    ("{servos: {gain: 0.0}}", "controller.servos.gain"),
    ("{imperfections: {seed: -1}}", "controller.imperfections.seed"),
    ("{modules: 5, imperfections: {enabled: true}}", "controller.imperfections.counts_per_metre"),
    ("{fine_gain: 0.5}", "controller.fine_gain"),  # an old key: unknown
    ("{fine: true}", "controller.fine"),  # the old switch: fine is a record now
    ("{error_model: {gain: [1, 0, 0, 1]}}", "controller.error_model.gain"),
    ("{velocity: {radius: -0.4}}", "controller.velocity.radius"),
    ("{performance: {section_samples: 100000}}", "controller.performance.section_samples"),
    *((f"{{performance: {{workspace: {{{k}: {v}}}}}}}", f"controller.performance.workspace.{k}")
      for k, v in (("goals", "lattice"), ("sampling", "sobol"), ("start", "nearest"),
                   ("limit", 0.08), ("limit", 0.0), ("grid_step", 0.0001), ("tol", 0.0),
                   ("r_p", -1.0), ("gamma", 1.0), ("r_p_max", 0.0), ("seed", -1),
                   ("max_iterations", 0), ("max_stages", 0), ("search_levels", 1),
                   ("branching", 0), ("last_levels", 1), ("sweep_levels", 1), ("bins", 0),
                   ("accurate_last_levels", 1), ("accurate_branching", 0),
                   ("with_extension", "maybe"))),
])
def test_bad_trussarm_values_name_their_field(body, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(f"name: x\ncontroller: !Trussarm {body}\n", name="x")
    assert info.value.field == field


def test_the_animation_draws_every_truss_member_moving(tracking_runs, tmp_path):
    scenario, built, result, _ = tracking_runs["trussarm_circle_fine"]
    assert animation.spatial(scenario)
    page = animation.record_animation(scenario, tmp_path / "a.html", built=built,
                                      result=result).read_text()
    commands = animation.embedded_commands(page)
    assert any(b"set_animation" in c for c in commands)
    blob = b"".join(commands)
    per = len(trussarm.geometry.MEMBERS)
    for module in range(built.modules):
        assert f"trussarm/module{module}/member{per - 1}".encode() in blob


def test_performance_study_measures_the_arm_of_its_diagram():
    scenario = load_scenario("trussarm_performance")
    small = trussarm.PerformanceConfig(section_samples=16, dexterity_samples=5,
                                       optimisation_goals=4)
    scenario = dc.replace(scenario, controller=dc.replace(scenario.controller,
                                                          performance=small))
    built, result, metrics = execute(scenario)
    assert result.status == "ok"
    # the thesis's stack heights (Lee 2000, chapter 3) within 2 mm
    assert metrics["home_stack_m"] == pytest.approx(1.9345, abs=2e-3)
    assert metrics["stack_plus_6cm_m"] == pytest.approx(1.675, abs=2e-3)
    assert metrics["stack_minus_6cm_m"] == pytest.approx(2.109, abs=2e-3)
    assert metrics["workspace_configurations"] == 3 ** 12
    assert metrics["section_points"] == 9 ** 4
    # no tip beyond four fully extended modules (the longest module: all actuators short)
    longest = trussarm.stack_height(-trussarm.geometry.TRUSSARM_II.stroke, 1)
    assert metrics["max_reach_m"] <= 4 * longest + 1e-9
    # the shipped reading: the thesis's single pass on its coarse workspace model, and
    # beside it the accurate model (larger sub-chain workspaces, four branches)
    assert metrics["reach_hierarchy_accurate_fraction"] > metrics["controllable_fraction"]
    assert metrics["reach_hierarchy_accurate_fraction"] >= metrics["reach_hierarchy_fraction"]
    assert metrics["actuator_limit_m"] == trussarm.geometry.TRUSSARM_II.stroke
    assert metrics["section_candidates"] == 9 ** 4
    o = metrics["optimisation"]
    assert o["goals"] == o["broyden_ok"] == o["scipy_ok"] == 4
    assert o["max_cost_difference"] < 1e-6
    assert metrics["tip_speed_x_cm_s"] > 2 * metrics["tip_speed_z_cm_s"]
    rows = evaluate(trussarm.CLAIMS, Runs([_outcome(scenario, result, metrics)]))
    stacks = [r for r in rows if r["key"] == "trussarm.performance.stack_heights"]
    assert stacks[0]["verdict"] == "holds"
    # the tip-speed claim compares with the thesis's 20 and 5 cm/s (section 5.4.2)
    speed = [r for r in rows if r["key"] == "trussarm.performance.tip_speed"][0]
    assert speed["verdict"] in ("holds", "fragile")
    assert set(trussarm.figures(scenario, built, result)) == {"workspace", "dexterity"}


def test_the_report_draws_the_error_against_the_trajectory_points(tmp_path):
    outcomes = []
    for n, error in zip(trussarm.VELOCITY_POINTS, (0.09, 0.035, 0.018, 0.012, 0.009, 0.002)):
        outcomes.append(RunOutcome(
            scenario=f"trussarm_velocity_nt{n}", source="trussarm", status="ok",
            duration_s=6.28, wall_time_s=1.0, metrics={"velocity_tracking_error_norm": error},
            figures=[], experiment="trussarm_velocity", variant=f"nt{n}"))
    report.write_report(tmp_path, outcomes)
    name = "trussarm.velocity_error_vs_points.png"
    assert (tmp_path / name).stat().st_size > 1000
    assert f"src='{name}'" in (tmp_path / report.page_name("trussarm")).read_text()
    # a later report without those runs drops the figure it no longer draws
    report.write_report(tmp_path, outcomes[:1])
    assert not (tmp_path / name).exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_the_thesis_numbers_against_ours(tracking_runs):
    """The report's thesis-vs-ours rows on the shipped runs (the performance run is the
    session's, which the falsifier tests reuse): each verdict is the ratio to the thesis's
    number judged with its factor; the coarse error comes from the built arm, so it is
    judged like the others (no ``fitted`` row is left)."""
    from diagrams.claims import Runs, evaluate_comparisons

    perf = shipped_run("trussarm_performance")
    outcomes = [_outcome(s, r, m) for s, _, r, m in tracking_runs.values()]
    outcomes.append(_outcome(load_scenario("trussarm_performance"), perf[1], perf[2]))
    rows = {r["key"]: r for r in evaluate_comparisons(trussarm.COMPARISONS, Runs(outcomes))}
    assert len(rows) == len(trussarm.COMPARISONS) and all(r["ours"] is not None
                                                          for r in rows.values())
    fraction = rows["trussarm.performance.controllable_fraction"]
    ratio = perf[2]["controllable_fraction"] / 0.69
    assert fraction["ratio"] == pytest.approx(ratio)
    assert (fraction["verdict"] == "reproduced") == (1 / 1.1 <= ratio <= 1.1)
    assert not any(r["fitted"] for r in rows.values())
    coarse = tracking_runs["trussarm_square_coarse"][3]
    for key, ours in (("coarse_error", coarse["max_tracking_error_mm"]),
                      ("model_coarse_error", coarse["max_model_tracking_error_mm"]),
                      ("coarse_error_other_arms",
                       coarse["max_tracking_error_other_arms_mm"]["median"])):
        ratio = ours / 1.3
        assert rows[f"trussarm.square.{key}"]["ratio"] == pytest.approx(ratio)
        assert (rows[f"trussarm.square.{key}"]["verdict"] == "reproduced") == \
            (1 / 1.5 <= ratio <= 1.5)
    spread = coarse["max_tracking_error_other_arms_mm"]
    assert spread["arms"] == 10 and spread["min"] <= spread["median"] <= spread["max"]
    fine = tracking_runs["trussarm_square_fine"][3]["max_tracking_error_mm"]
    assert (rows["trussarm.square.fine_error"]["verdict"] == "reproduced") == (fine <= 0.2 * 1.5)
    square = tracking_runs["trussarm_square_coarse"][3]["max_tracking_error_mm"]
    # percent of the 10 cm side
    assert rows["trussarm.square.tracking_percent"]["ours"] == pytest.approx(100 * square / 100.0)
    # the two-module square is compared with the thesis's two-module experiment (2 %)
    assert rows["trussarm.square.tracking_percent"]["document"] == 2.0


def test_posture_ranks_count_strictly_better_postures_and_share_ties():
    """The posture-ranking rows: rank = 1 + postures strictly better, ties shared, with
    the direction of each measure (η, σ_min larger; condition, joint range smaller)."""
    values = {1: (8.0, 1.0, 1.2, 0.7), 2: (8.0, 1.0, 1.2, 0.7), 3: (9.0, 2.0, 1.0, 0.2),
              4: (7.0, 0.5, 1.5, 0.9)}
    keys = [key for key, _, _ in trussarm.POSTURE_MEASURES]
    m = {"perf": {f"dexterity_posture_{k}": dict(zip(keys, v)) for k, v in values.items()}}
    for key in keys:
        ranks = [trussarm.posture_rank(m, k, key) for k in range(1, 5)]
        assert ranks == [2, 2, 1, 4], (key, ranks)


def test_the_coarse_task_is_the_model_tip_on_every_control_point():
    """Coarse positioning answers for the model's tip at its control points (the built
    arm's imperfections are outcomes): a path four times the thesis's speed needs the
    actuators faster than their encoder-speed limits, the servos fall behind the ramps and
    the task fails; at the thesis's speed it is achieved."""
    scenario = load_scenario("trussarm_square_coarse")
    c = scenario.controller
    fast = dc.replace(scenario, duration=12.0,
                      controller=dc.replace(c, path=dc.replace(c.path, speed=0.05)))
    built, result, metrics = execute(fast)
    assert result.status == "ok"
    assert metrics["max_actuator_speed_mm_s"] == pytest.approx(26.3, abs=0.1)  # module 2's limit
    verdict = trussarm.task(fast, built, result, metrics)
    assert verdict.startswith("not achieved: the model's tip misses a control point")
    # half the path one log period spans (the nearest logged sample) plus the servos' lag
    bound = 1e3 * 0.05 * fast.simulation.log_period / 2 + trussarm.CONTROL_POINT_LAG_MM
    assert metrics["max_model_error_at_control_points_mm"] > bound
