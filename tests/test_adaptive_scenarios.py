"""Tosunoglu (1986) model-reference adaptive control: whole diagrams and shipped scenarios.

Plant + DC motors + reference-model robot + adaptive controller, as one Drake diagram: the
linearisation of that graph, the Lyapunov function along its nonlinear runs, and the
thesis's claims on the shipped scenarios.
"""

import dataclasses as dc

import numpy as np
import pytest
from conftest import shipped_run

from diagrams.actuator_data import three_link_plant_motors
from diagrams.analysis import linearize
from diagrams.experiments.adaptive_control import (
    ADAPTATION_RATIO_MIN,
    ADAPTIVE_RUNS,
    INTEGRAL_OFFSET_RATIO_MIN,
    LYAPUNOV_DECREASE_MIN,
    LYAPUNOV_OUTSIDE_MIN,
    OFFSET_MIN_DEG,
    REFRESH_VISIBLE_REL,
    T3_STEADY_STATE_MAX_DEG,
    ModelReferenceAdaptive,
    ReferenceModel,
    ReferenceRobot,
    beyond_the_thesis,
    build,
    build_adaptive_loop,
    build_reference_model,
    twin_variant,
)
from diagrams.robots import RobotSource
from diagrams.runner import execute
from diagrams.scenario import ScenarioError, load_scenario
from diagrams.testing import assert_ok
from diagrams.simulation import simulate
from systems.adaptive_control.kernels import error_system_design

THREE = RobotSource(name="three_link")
Q_REST = np.deg2rad([10.0, 60.0, -10.0])
K_P_REF, K_D_REF = [2000.0, 2000, 1000], [1000.0, 1000, 500]
REFERENCE = ReferenceRobot(K_P=K_P_REF, K_D=K_D_REF)


def _matched_loop(gains, q0=Q_REST, **fields):
    """Plant = reference model = controller model (same motors, no payload), at rest;
    ``gains`` and ``fields``: of the controller's record (no adaptation; a voltage unit,
    unused without adaptation, since the motors have no rating)."""
    motors = three_link_plant_motors()
    reference = ReferenceModel(motors, Q_REST, REFERENCE)
    params = ModelReferenceAdaptive(**gains, adaptation="none", plant_actuator="second_order",
                                    voltage_base_V=[1500.0], **fields)
    return build_adaptive_loop(THREE, params, motors, reference, q0,
                               hand_frame="tip" if params.coordinates == "hand" else None)


def _reference_poles(motors):
    reference, _ = build_reference_model(THREE, ReferenceModel(motors, Q_REST, REFERENCE))
    ctx = reference.CreateDefaultContext()
    plant = reference.GetSubsystemByName("reference_plant")
    plant.SetPositions(plant.GetMyMutableContextFromRoot(ctx), Q_REST)
    return np.linalg.eigvals(linearize(reference, ctx, method="autodiff").A)


def _match(actual, expected, tol):
    """Greedy one-to-one matching of two eigenvalue multisets; the largest mismatch."""
    actual = list(actual)
    worst = 0.0
    for e in expected:
        k = int(np.argmin([abs(a - e) for a in actual]))
        worst = max(worst, abs(actual.pop(k) - e) / max(1.0, abs(e)))
    assert not actual, f"{len(actual)} eigenvalues left unmatched: {actual}"
    assert worst < tol, worst


@pytest.mark.parametrize("gains,coordinates", [
    (dict(K1=[-13.5, -13.5, -20], K2=[-10.5, -10.5, -12], Q=5.0), "joint"),
    (dict(K1=[-79, -79, -79], K2=[-17, -17, -17], K3=[63, 63, 63], Q=0.5), "joint"),
    (dict(K1=[-79, -79, -79], K2=[-17, -17, -17], K3=[63, 63, 63], Q=0.5), "hand"),
], ids=["three_link", "three_link_integral", "three_link_integral_hand"])
def test_linearised_error_poles_are_the_designed_eigenvalues(gains, coordinates):
    """Closed loop (plant + motors + reference model + controller), matched, at rest: its
    spectrum is the designed error poles plus the reference robot's own poles (in joint
    or in hand coordinates: the change of coordinates keeps the eigenvalues)."""
    design = error_system_design(**gains)
    built = _matched_loop(gains, coordinates=coordinates, task="position")
    lin = linearize(built.diagram, built.context(), method="autodiff")
    assert lin.method == "autodiff"
    expected = np.concatenate([np.asarray(design.designed_eigenvalues, complex),
                               _reference_poles(three_link_plant_motors())])
    _match(np.linalg.eigvals(lin.A), expected, 1e-6)


@pytest.fixture(scope="module")
def runs():
    """Metrics of shipped scenarios (optionally shortened to ``duration`` s), cached."""
    cache = {}

    def get(name, duration=None):
        key = (name, duration)
        if key not in cache:
            if duration is None:  # as shipped: the session's run, which the falsifier
                built, result, metrics = shipped_run(name)  # tests reuse
            else:
                scenario = load_scenario(name)
                scenario.duration = duration
                built, result, metrics = execute(scenario)
            assert_ok(result)
            cache[key] = metrics
        return cache[key]

    return get


def _family_scenarios():
    from diagrams.scenario import shipped_scenarios

    out = {}
    for name in shipped_scenarios():
        scenario = load_scenario(name)
        # the thesis's experiments (ur5_mrac: motor data inline on a published arm, no twin)
        if isinstance(scenario.controller, ModelReferenceAdaptive) \
                and scenario.experiment in {"three_link_mrac", "t3_776_mrac"}:
            out[name] = scenario
    return out


def _total_rms(m):
    return float(np.sqrt(np.sum(np.square(m["rms_tracking_error_deg"]))))


def test_every_adaptive_scenario_has_a_fixed_model_twin():
    """``<name>_no_adaptation``: the same scenario (same discrepancy, gains, motors, start,
    command, duration) with ``adaptation: none``, the same experiment and the variant
    ``<variant>_no_adaptation``; the claims list exactly these pairs."""
    family = _family_scenarios()
    adaptive = {n: s for n, s in family.items() if s.controller.adaptation != "none"
                and not beyond_the_thesis(s.experiment, s.variant)}
    assert len(adaptive) >= 10
    pairs = set()
    for name, scenario in adaptive.items():
        twin = family.get(name + "_no_adaptation")
        assert twin is not None, f"{name} has no _no_adaptation twin"
        assert twin.controller.adaptation == "none"
        assert twin.experiment == scenario.experiment
        assert twin.variant == twin_variant(scenario.variant)
        assert dc.replace(twin.controller, adaptation=scenario.controller.adaptation) \
            == scenario.controller, name
        for field in ("robot", "initial", "command", "duration", "simulation"):
            assert getattr(twin, field) == getattr(scenario, field), (name, field)
        pairs.add((scenario.experiment, scenario.variant))
    assert pairs == set(ADAPTIVE_RUNS)


#: Every adaptive scenario (its twin is ``<name>_no_adaptation``). The tests run them as
#: shipped: the session's runs, which the family's falsifier tests reuse (no run twice).
ADAPTIVE_SCENARIOS = [
    "three_link_mrac", "three_link_mrac_integral", "three_link_mrac_integral_same_gains",
    "three_link_mrac_hand", "three_link_mrac_refresh6", "t3_776_mrac_50hz",
    "t3_776_mrac_200hz", "t3_776_mrac_5hz", "t3_776_mrac_delay",
    "t3_776_mrac_implementation_delay", "t3_776_mrac_initial_error",
]


def test_the_suite_covers_every_adaptive_scenario():
    adaptive = {n for n, s in _family_scenarios().items() if s.controller.adaptation != "none"
                and not beyond_the_thesis(s.experiment, s.variant)}
    assert adaptive == set(ADAPTIVE_SCENARIOS)


def test_the_thesis_runs_use_its_model_order_and_the_variants_beside_them_do_not():
    """Every thesis run has the simplified (L = 0) plant motors and no voltage rating;
    each adaptive thesis run has a ``_third_order`` variant, equal but for the motor
    model (the report's model-order figure)."""
    family = _family_scenarios()
    for name, scenario in family.items():
        c = scenario.controller
        if beyond_the_thesis(scenario.experiment, scenario.variant):
            continue
        assert c.plant_actuator == "second_order", name
        assert not c.voltage_limit, name
        built = build(scenario)
        assert built.voltage_limit is None, name
    for name in ADAPTIVE_SCENARIOS:
        variant = family[name + "_third_order"]
        assert variant.controller.plant_actuator == "third_order"
        assert dc.replace(variant.controller, plant_actuator="second_order") \
            == family[name].controller, name


#: The adaptive runs the adaptation helps in (t3_776_mrac_initial_error: with the plant
#: starting 5 deg off, the adaptive term, driven by the large start error, adds to the
#: start transient; its claim row reports the ratio, which does not hold).
HELPED = [name for name in ADAPTIVE_SCENARIOS if name != "t3_776_mrac_initial_error"]


@pytest.mark.parametrize("name", HELPED)
def test_adaptation_reduces_the_tracking_error(runs, name):
    """Every adaptive scenario against its fixed-model twin, as shipped (the runs the
    claim rows judge): the twin tracks worse by at least the claimed ratio; with no rating
    the motors get what the controller demands."""
    adaptive = runs(name)
    fixed = runs(name + "_no_adaptation")
    assert _total_rms(fixed) >= ADAPTATION_RATIO_MIN * _total_rms(adaptive)
    for m in (adaptive, fixed):
        assert m["voltage_limit"] is None
        assert m["max_voltage"] == m["max_voltage_command"]
        assert m["saturated_fraction"] == 0.0


def test_three_link_offset_without_and_none_with_integral_feedback_same_gains(runs):
    """Same K1, K2: only the integral term differs. Without it the mismatch leaves an
    offset e1 = -K1^-1 z'' (> 0.1 deg); with it the offset is gone (10x smaller), for the
    adaptive runs and for their fixed-model twins."""
    for suffix in ("", "_no_adaptation"):
        plain = runs("three_link_mrac" + suffix)
        integral = runs("three_link_mrac_integral_same_gains" + suffix)
        a, b = plain["max_steady_state_error_deg"], integral["max_steady_state_error_deg"]
        assert a > OFFSET_MIN_DEG
        assert a >= INTEGRAL_OFFSET_RATIO_MIN * b


def test_fixed_model_offset_is_the_static_mismatch_over_K1(runs):
    """Without integral feedback and without adaptation, at rest, the model-based law
    gives ``M̂ K₁ e₁ = τ̂_g − τ_g``: the static offset is ``e₁ = K₁⁻¹ M̂⁻¹ Δτ_g`` with
    ``Δτ_g`` the gravity of the model's payload (the plant carries none; the motor tables
    differ in J and D only, which do not act at rest). The fixed-model run settles there."""
    from diagrams.actuator_data import three_link_reference_motors
    from diagrams.robots import ModelPerturbation, make_controller_model

    scenario = load_scenario("three_link_mrac_no_adaptation")
    m = runs("three_link_mrac_no_adaptation")
    q = np.deg2rad(scenario.command.q)
    J = three_link_reference_motors().J
    model = make_controller_model(
        THREE, ModelPerturbation(payload_kg=scenario.controller.reference.payload_kg),
        rotor_inertia=J)
    plant = make_controller_model(THREE, ModelPerturbation(), rotor_inertia=J)
    tau = []
    for cm in (model, plant):
        cm.plant.SetPositions(cm.context, q)
        tau.append(cm.plant.CalcGravityGeneralizedForces(cm.context))
    M_hat = model.plant.CalcMassMatrix(model.context)
    expected = np.rad2deg(np.abs(np.linalg.solve(M_hat, tau[0] - tau[1])
                                 / np.asarray(scenario.controller.K1)))
    measured = np.asarray(m["steady_state_error_deg"])
    assert expected.max() > OFFSET_MIN_DEG
    np.testing.assert_allclose(measured, expected, rtol=0.1, atol=0.01)


@pytest.mark.parametrize("name", ["t3_776_mrac_50hz", "t3_776_mrac_delay"])
def test_t3_776_tracks_the_reference_despite_the_payload(runs, name):
    """Integral feedback: the error vanishes (no offset, no limit cycle) by the end of
    the run, to a small fraction of the largest error along it."""
    m = runs(name)
    ss = max(m["steady_state_error_deg"])
    assert ss < T3_STEADY_STATE_MAX_DEG
    assert ss < 0.05 * max(m["max_tracking_error_deg"])


def test_refresh_rate_of_the_model_terms_matters_only_when_low(runs):
    """The reflected rotor inertias dominate the wrist's M(q) (J over M's diagonal at the
    start), so the held model terms are nearly right between refreshes: 50 Hz against
    200 Hz changes the overshoot of the reference motion by less than the claim's
    visibility threshold, 5 Hz by more (the shipped runs: the overshoot comes in the first
    second)."""
    from diagrams.actuator_data import t3_776_plant_motors

    fast, mid, slow = (runs(f"t3_776_mrac_{k}")["max_tracking_overshoot_deg"]
                       for k in ("200hz", "50hz", "5hz"))
    assert slow - fast > REFRESH_VISIBLE_REL * fast
    assert abs(mid - fast) < REFRESH_VISIBLE_REL * fast
    # why (in part): the rotors are more than 90 % of the wrist joints' inertia
    scenario = load_scenario("t3_776_mrac_200hz")
    built = build(scenario)
    ctx = built.plant.CreateDefaultContext()
    built.plant.SetPositionsAndVelocities(ctx, built.x0)
    share = t3_776_plant_motors().J / np.diag(built.plant.CalcMassMatrix(ctx))
    assert share[3:].min() > 0.9


def test_lyapunov_check_bites_on_the_fixed_model_run(runs):
    """The run whose error starts outside the bound region: most samples lie outside,
    and on them V = eᵀPe decreases; the numerical V̇ equals −eᵀQe + 2vᵀz′ (3.72)."""
    m = runs("three_link_initial_error_fixed_model")
    assert m["lyapunov_samples_tested"] > 100
    assert m["lyapunov_samples_outside"] >= LYAPUNOV_OUTSIDE_MIN * m["lyapunov_samples_tested"]
    assert m["lyapunov_max_bound_ratio"] > 1.0
    assert m["lyapunov_decrease_fraction"] >= LYAPUNOV_DECREASE_MIN
    assert m["lyapunov_bound_median_rel_error"] < 1e-3


@pytest.mark.parametrize("name", ["three_link_mrac", "three_link_mrac_integral"])
def test_lyapunov_rate_matches_the_bound_along_adaptive_runs(runs, name):
    """V̇ = −eᵀQe + 2vᵀz′ along the nonlinear adaptive runs; the count of samples outside
    the bound region is reported (and the decrease fraction is None when there are none)."""
    m = runs(name)
    assert m["lyapunov_bound_median_rel_error"] < 1e-3
    assert m["lyapunov_samples_tested"] > 100
    if m["lyapunov_samples_outside"] == 0:
        assert m["lyapunov_decrease_fraction"] is None
    else:
        assert m["lyapunov_decrease_fraction"] >= LYAPUNOV_DECREASE_MIN


def test_claim_rows_state_condition_and_margin(runs):
    """Every claim row of the family carries its conditions (value, threshold, basis) and
    margin; a claim whose runs are absent is a row marked not tested that names them."""
    from diagrams.claims import Runs, evaluate
    from diagrams.experiments.adaptive_control import CLAIMS

    class Outcome:
        def __init__(self, variant, metrics):
            self.experiment, self.variant, self.metrics = "three_link_mrac", variant, metrics
            self.status, self.scenario_path = "ok", ""

    a, b = runs("three_link_mrac"), runs("three_link_mrac_no_adaptation")
    rows = evaluate(CLAIMS, Runs([Outcome("plain", a), Outcome("plain_no_adaptation", b)]))
    tested = [r for r in rows if r["holds"] is not None]
    assert {r["key"] for r in tested} == {"tosunoglu.three_link.plain.adaptation_helps"}
    row = next(r for r in tested if r["key"].endswith("adaptation_helps"))
    assert row["condition"] and row["margin"] and "fixed model / adaptive" in row["measured"]
    assert row["conditions"][0]["basis_kind"] == "choice"
    assert row["holds"] == (_total_rms(b) / _total_rms(a) >= ADAPTATION_RATIO_MIN)
    untested = evaluate(CLAIMS, Runs([]))
    assert untested and all(r["holds"] is None for r in untested)
    assert all(r["measured"].startswith("not tested: no successful run of ")
               for r in untested)
    assert len(untested) == len(rows)  # the same claims, tested or not


@pytest.mark.parametrize("edit,field", [
    (("refresh_rate_hz: 50.0", "refresh_rate_hz: 0.0"), "controller.refresh_rate_hz"),
    (("K3: [63, 63, 63, 198, 198, 198]", "K3: [63, 63, 63, 198, 198, 9000]"), "K3"),
    (("Q: 0.5", "Q: -1.0"), "controller.Q"),
    (("K2: [-17, -17, -17, -22, -22, -22]", "K2: [-17, -17, -17, -22, -22, 22]"), "K2"),
    (("K1: [-79, -79, -79, -139, -139, -139]", "K1: [-79, -79, -79]"), "controller.K"),
    (("voltage_base_V: [1500.0]", "voltage_limit: [-5.0]"), "controller.voltage_limit"),
    (("voltage_base_V: [1500.0]", "voltage_limit: [1500.0, 1500.0]"),
     "controller.voltage_limit"),
    (("voltage_base_V: [1500.0]", "voltage_limit: [.inf]"), "controller.voltage_limit"),
    (("voltage_base_V: [1500.0]", "voltage_base_V: [0.0]"), "controller.voltage_base_V"),
    (("  voltage_base_V: [1500.0]\n", ""), "controller.voltage_base_V"),  # no rating, no base
    (("adaptation_exponent: 0.0", "adaptation_exponent: .nan"),
     "controller.adaptation_exponent"),
])
def test_bad_designs_are_clear_errors(tmp_path, edit, field):
    from diagrams.scenario import scenarios_dir

    text = (scenarios_dir() / "t3_776_mrac_50hz.yaml").read_text()
    assert edit[0] in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(*edit))
    with pytest.raises(ScenarioError, match=field):
        scenario = load_scenario(str(path))
        from diagrams.experiments import family

        family(scenario).build(scenario)


def test_hand_coordinates_emergency_stop_ends_the_run_with_a_status():
    gains = dict(K1=[-79] * 3, K2=[-17] * 3, K3=[63] * 3, Q=0.5)
    # the hand error (tens of cm at the start) is not within 1 mm after 0.2 s: stop
    built = _matched_loop(gains, q0=Q_REST + np.deg2rad([20, -20, 20]), coordinates="hand",
                          task="position", stop_after_s=0.2, stop_tolerance=1e-3)
    result = simulate(built.diagram, 2.0, built.context())
    assert result.status.startswith("failed: emergency stop: hand error"), result.status
    assert 0.2 <= result.end_time_s < 0.3
    # near a singular configuration (σ_min below the threshold) it stops at once
    built = _matched_loop(gains, coordinates="hand", task="position", min_singular_value=1e3)
    result = simulate(built.diagram, 1.0, built.context())
    assert "nearly singular" in result.status and result.end_time_s < 0.01


def test_hand_coordinate_scenario_tracks_without_offset(runs):
    m = runs("three_link_mrac_hand")
    assert max(m["steady_state_error_deg"]) < 0.1
    assert m["final_controller_error"] < 1e-3            # hand position error (m)
    assert m["lyapunov_bound_median_rel_error"] < 1e-3


def test_reference_input_law_is_replaceable():
    """A different u_r law (here PD without gravity compensation) changes where the ideal
    robot settles: under gravity it sags below the command by K_P⁻¹ τ_g."""
    from systems.joint_pd.blocks import PdGravityController

    motors = three_link_plant_motors()
    K = np.array([2.0e5, 2.0e5, 1.0e5])
    law = lambda model: PdGravityController(model.plant, model.context, K_P=K,  # noqa: E731
                                            K_D=0.5 * K, gravity_compensation=False)
    reference, plant = build_reference_model(THREE, ReferenceModel(motors, Q_REST, law=law))
    ctx = reference.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(ctx), Q_REST)
    result = simulate(reference, 3.0, ctx)
    assert_ok(result)
    final = reference.GetOutputPort("state").Eval(ctx)[:3]  # the simulator ran in ctx
    plant_ctx = plant.CreateDefaultContext()
    plant.SetPositions(plant_ctx, final)
    tau_g = plant.CalcGravityGeneralizedForces(plant_ctx)
    # static balance of the PD law and gravity: K (q_c − q) + τ_g = 0
    np.testing.assert_allclose(K * (Q_REST - final) + tau_g, 0.0, atol=0.05 * np.abs(tau_g).max())
    assert np.abs(final - Q_REST).max() > 1e-4


@pytest.mark.parametrize("name", ["t3_776_mrac_delay", "three_link_mrac_hand",
                                  "three_link_initial_error_fixed_model"])
def test_shipped_integration_is_within_the_claims_noise_band(name):
    """The shipped RK3 at 1e-4 against 1e-7 with 10× smaller steps (2 s runs): the claims'
    metrics move by less than NUMERICAL_NOISE_REL of the larger of the metric and the
    claim's threshold (the evaluator's noise band, ``diagrams.claims.judge_condition``), the Lyapunov counts not at all."""
    from diagrams.experiments.adaptive_control import T3_STEADY_STATE_MAX_DEG
    from diagrams.claims import NUMERICAL_NOISE_REL

    shipped = load_scenario(name)
    assert shipped.simulation.accuracy == 1e-4
    shipped.duration = 2.0
    tight = load_scenario(name)
    tight.duration = 2.0
    tight.simulation.accuracy, tight.simulation.max_step = 1e-7, 1e-3
    a, b = (execute(s)[2] for s in (shipped, tight))
    for key, threshold in (("rms_tracking_error_deg", 0.0),
                           ("max_steady_state_error_deg", T3_STEADY_STATE_MAX_DEG),
                           ("max_tracking_overshoot_deg", 0.0)):
        x, y = np.asarray(a[key], float), np.asarray(b[key], float)
        scale = np.maximum(np.abs(y), threshold)
        assert np.all(np.abs(x - y) <= NUMERICAL_NOISE_REL * scale), (key, x, y)
    assert a["lyapunov_samples_tested"] == b["lyapunov_samples_tested"]
    assert a["lyapunov_samples_outside"] == b["lyapunov_samples_outside"]



def test_the_thesis_numbers_against_ours(runs):
    """The report's thesis-vs-ours rows on the shipped runs: each verdict is the ratio to
    the thesis's figure judged with its factor (1.5, or 1.01 for the printed P entries).
    Measured: joint 3 settles 0.44 deg off (thesis 45: not reproduced, see the row's
    note), overshoots past 9 deg (reproduced), joint 6 overshoots about 1.1 deg at 50 Hz
    (thesis 0.9: reproduced); the P entries at the stated weights are the 3-link table
    and twice the T3-776 one (the open factor of 2)."""
    from diagrams.claims import Runs, evaluate_comparisons
    from diagrams.experiments.adaptive_control import COMPARISONS

    class Outcome:
        def __init__(self, experiment, variant, metrics):
            self.experiment, self.variant, self.metrics = experiment, variant, metrics
            self.status, self.scenario_path = "ok", ""

    plain, t3 = runs("three_link_mrac"), runs("t3_776_mrac_50hz")
    rows = {r["key"]: r for r in evaluate_comparisons(COMPARISONS, Runs([
        Outcome("three_link_mrac", "plain", plain), Outcome("t3_776_mrac", "50hz", t3)]))}
    assert len(rows) == len(COMPARISONS)
    offset = rows["tosunoglu.three_link.plain.offset_joint3"]
    assert offset["ours"] == pytest.approx(plain["steady_state_error_deg"][2])
    assert offset["verdict"] == "not reproduced" and offset["ratio"] < 0.1
    over3 = rows["tosunoglu.three_link.plain.overshoot_joint3"]
    assert (over3["verdict"] == "reproduced") == (plain["overshoot_deg"][2] >= 9.0 / 1.5)
    j6 = rows["tosunoglu.t3_776.50hz.overshoot_joint6"]
    assert j6["ratio"] == pytest.approx(t3["overshoot_deg"][5] / 0.9)
    assert (j6["verdict"] == "reproduced") == (1 / 1.5 <= j6["ratio"] <= 1.5)
    for key, row in rows.items():
        if ".P." in key:
            expected = 1.0 if "three_link" in key else 2.0
            # the small entries carry the table's rounding (5e-5 of e.g. 0.0013)
            assert row["ratio"] == pytest.approx(expected, rel=5e-5 / abs(row["document"]) + 1e-6)
            assert row["verdict"] == ("reproduced" if expected == 1.0 else "not reproduced")
