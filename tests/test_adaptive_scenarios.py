"""Tosunoglu (1986) model-reference adaptive control: whole diagrams and shipped scenarios.

Plant + DC motors + reference-model robot + adaptive controller, as one Drake diagram: the
linearisation of that graph, the Lyapunov function along its nonlinear runs, and the
thesis's claims on the shipped scenarios.
"""

import numpy as np
import pytest

from diagrams.actuator_data import three_link_plant_motors
from diagrams.analysis import linearize
from diagrams.experiments.adaptive_control import (
    ReferenceModel,
    build_adaptive_loop,
    build_reference_model,
)
from diagrams.robots import RobotSource
from diagrams.runner import execute
from diagrams.scenario import ScenarioError, load_scenario
from diagrams.testing import assert_ok
from diagrams.simulation import simulate
from systems.adaptive_control import error_system_design
from systems.adaptive_controller import HandCoordinates

THREE = RobotSource(name="three_link")
Q_REST = np.deg2rad([10.0, 60.0, -10.0])
K_P_REF, K_D_REF = np.array([2000.0, 2000, 1000]), np.array([1000.0, 1000, 500])


def _matched_loop(design, hand=None, q0=Q_REST):
    """Plant = reference model = controller model (same motors, no payload), at rest."""
    motors = three_link_plant_motors()
    reference = ReferenceModel(motors, Q_REST, K_P=K_P_REF, K_D=K_D_REF)
    return build_adaptive_loop(THREE, design, motors, reference, q0,
                               plant_actuator="second_order", adaptation="none", hand=hand)


def _reference_poles(motors):
    reference, _ = build_reference_model(THREE, ReferenceModel(motors, Q_REST, K_P_REF, K_D_REF))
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


@pytest.mark.parametrize("gains,hand", [
    (dict(K1=[-13.5, -13.5, -20], K2=[-10.5, -10.5, -12], Q=5.0), None),
    (dict(K1=[-79, -79, -79], K2=[-17, -17, -17], K3=[63, 63, 63], Q=0.5), None),
    (dict(K1=[-79, -79, -79], K2=[-17, -17, -17], K3=[63, 63, 63], Q=0.5),
     HandCoordinates(frame="tip", rows="position")),
], ids=["three_link", "three_link_integral", "three_link_integral_hand"])
def test_linearised_error_poles_are_the_designed_eigenvalues(gains, hand):
    """Closed loop (plant + motors + reference model + controller), matched, at rest: its
    spectrum is the designed error poles plus the reference robot's own poles (in joint
    or in hand coordinates: the change of coordinates keeps the eigenvalues)."""
    design = error_system_design(**gains)
    built = _matched_loop(design, hand)
    lin = linearize(built.diagram, built.context(), method="autodiff")
    assert lin.method == "autodiff"
    expected = np.concatenate([np.asarray(design.designed_eigenvalues, complex),
                               _reference_poles(three_link_plant_motors())])
    _match(np.linalg.eigvals(lin.A), expected, 1e-6)


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(name):
        if name not in cache:
            built, result, metrics = execute(load_scenario(name))
            assert_ok(result)
            cache[name] = metrics
        return cache[name]

    return get


def test_three_link_offset_without_and_none_with_integral_feedback(runs):
    plain, integral = runs("three_link_mrac"), runs("three_link_mrac_integral")
    assert max(plain["steady_state_error_deg"]) > 0.1       # an offset remains
    assert max(integral["steady_state_error_deg"]) < 0.1    # on every joint


@pytest.mark.parametrize("name", ["t3_776_mrac_50hz", "t3_776_mrac_200hz", "t3_776_mrac_delay"])
def test_t3_776_tracks_the_reference_despite_the_payload(runs, name):
    m = runs(name)
    assert max(m["steady_state_error_deg"]) < 0.1
    assert m["final_lyapunov"] < 1e-3 * m["max_tracking_error_deg"][0] ** 2


def test_t3_776_faster_refresh_does_not_overshoot_more(runs):
    assert runs("t3_776_mrac_200hz")["max_overshoot_deg"] <= runs("t3_776_mrac_50hz")["max_overshoot_deg"]


@pytest.mark.parametrize("name", ["three_link_mrac", "three_link_mrac_integral",
                                  "t3_776_mrac_50hz", "t3_776_mrac_delay"])
def test_lyapunov_rate_matches_the_bound_and_decreases_outside_it(runs, name):
    """V = eᵀPe logged from the controller, differentiated numerically, equals
    −eᵀQe + 2vᵀz′ (3.72) with z′ from the logged accelerations, and V decreases wherever
    ‖e‖ exceeds the bound 2 λ_max(P)‖z′‖/λ_min(Q)."""
    m = runs(name)
    assert m["lyapunov_bound_median_rel_error"] < 1e-3
    assert m["lyapunov_decrease_fraction"] > 0.99


@pytest.mark.parametrize("edit,field", [
    (("refresh_rate_hz: 50.0", "refresh_rate_hz: 0.0"), "controller.refresh_rate_hz"),
    (("K3: [63, 63, 63, 198, 198, 198]", "K3: [63, 63, 63, 198, 198, 9000]"), "K3"),
    (("Q: 0.5", "Q: -1.0"), "controller.Q"),
    (("K2: [-17, -17, -17, -22, -22, -22]", "K2: [-17, -17, -17, -22, -22, 22]"), "K2"),
    (("K1: [-79, -79, -79, -139, -139, -139]", "K1: [-79, -79, -79]"), "controller.K"),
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
    design = error_system_design([-79] * 3, [-17] * 3, 0.5, K3=[63] * 3)
    # the hand error (tens of cm at the start) is not within 1 mm after 0.2 s: stop
    built = _matched_loop(design, HandCoordinates(frame="tip", rows="position",
                                                  stop_after_s=0.2, stop_tolerance=1e-3),
                          q0=Q_REST + np.deg2rad([20, -20, 20]))
    result = simulate(built.diagram, 2.0, built.context())
    assert result.status.startswith("failed: emergency stop: hand error"), result.status
    assert 0.2 <= result.end_time_s < 0.3
    # near a singular configuration (σ_min below the threshold) it stops at once
    built = _matched_loop(design, HandCoordinates(frame="tip", rows="position",
                                                  min_singular_value=1e3))
    result = simulate(built.diagram, 1.0, built.context())
    assert "nearly singular" in result.status and result.end_time_s < 0.01


def test_hand_coordinate_scenario_tracks_without_offset(runs):
    m = runs("three_link_mrac_hand")
    assert max(m["steady_state_error_deg"]) < 0.1
    assert m["final_controller_error"] < 1e-3            # hand position error (m)
    assert m["lyapunov_bound_median_rel_error"] < 1e-3
    assert m["lyapunov_decrease_fraction"] > 0.99


def test_reference_input_law_is_replaceable():
    """A different u_r law (here PD without gravity compensation) changes where the ideal
    robot settles: under gravity it sags below the command by K_P⁻¹ τ_g."""
    from systems.joint_control import PdGravityController

    motors = three_link_plant_motors()
    K = np.array([2.0e5, 2.0e5, 1.0e5])
    law = lambda model: PdGravityController(model.plant, model.context, K, 0.5 * K,  # noqa: E731
                                            gravity_compensation=False)
    reference, plant = build_reference_model(THREE, ReferenceModel(motors, Q_REST, K, 0.5 * K,
                                                                   law=law))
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
