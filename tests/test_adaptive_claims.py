"""Tosunoglu (1986) claims as data: the metrics they read, checked independently.

* the demanded voltage (the controller's output before the ``Saturation`` block) against
  the model-based law written out here, and the applied voltage as its clipped value;
* the disturbance ``z′`` of the Lyapunov check (``designed_mismatch``) against the thesis's
  mismatch form written out from the plant's and the model's matrices (a small case:
  simplified motors, so the plant's torque is algebraic in the voltage);
* the Lyapunov identity (3.72) failing when the controller's gains differ from the design
  its ``P`` came from (the falsifier's physics);
* the reference robot's motor inverse (``voltage_for_torque``) as the inverse of the motor;
* the declarations (``CLAIMS``) on metrics dicts.

Runs are shortened (fractions of a second to 1 s) to keep the suite fast.
"""

import dataclasses

import numpy as np
import pytest

from diagrams.actuator_data import three_link_plant_motors, three_link_reference_motors
from diagrams.claims import Runs, evaluate
from diagrams.experiments import adaptive_control as fam
from diagrams.experiments.adaptive_control import (
    ModelReferenceAdaptive,
    ReferenceModel,
    ReferenceRobot,
    build_adaptive_loop,
    designed_mismatch,
    lyapunov_check,
)
from diagrams.robots import ModelPerturbation, RobotSource, make_controller_model
from diagrams.runner import execute
from diagrams.scenario import load_scenario
from diagrams.simulation import simulate
from diagrams.testing import assert_ok
from systems.adaptive_control.kernels import error_system_design
from systems.adaptive_control.dc_motor import (
    DcMotor,
    DcMotorParameters,
    DcMotorSimplified,
    MotorVoltageForTorque,
    voltage_for_torque,
)

THREE = RobotSource(name="three_link")


def _run(name, duration, **controller):
    scenario = load_scenario(name)
    scenario.duration = duration
    scenario.controller = dataclasses.replace(scenario.controller, **controller)
    built, result, metrics = execute(scenario)
    assert_ok(result)
    return scenario, built, result, metrics


@pytest.fixture(scope="module")
def fixed_model_run():
    return _run("three_link_initial_error_fixed_model", 1.0)


# ----------------------------------------------------------------- demanded voltage


def test_demanded_voltage_is_the_model_based_law_and_applied_is_its_clipped_value():
    """The fixed-model run (adaptation none, joint space, continuous model terms) with a
    1200 V rating (the thesis's runs have none): the logged demand equals
    ``(R̂/K̂_T)[M̂ (θ̈_r − K₁e₁ − K₂e₂) + Ĉv − τ̂_g + (D̂ + K̂_T K̂_b/R̂) θ̇]``
    written out from the controller's model, the applied voltage is the demand clipped to
    the rating (equal to it wherever |V| < rating), and the metrics are the demand's
    maxima and the clipped time."""
    scenario, built, result, m = _run("three_link_initial_error_fixed_model", 1.0,
                                      voltage_limit=[1200.0])
    c = scenario.controller
    n = 3
    motors = three_link_reference_motors()
    model = make_controller_model(THREE, ModelPerturbation(payload_kg=c.reference.payload_kg),
                                  rotor_inertia=motors.J)
    x_p, x_r = result["state"].data, result["reference_state"].data
    qdd_r = result["reference_acceleration"].data
    demanded = result["voltage_command"].data
    K1, K2 = np.asarray(c.K1), np.asarray(c.K2)
    for k in np.linspace(0, len(x_p) - 1, 9).astype(int):
        e = x_r[k] - x_p[k]
        qdd = qdd_r[k] - K1 * e[:n] - K2 * e[n:]
        model.plant.SetPositionsAndVelocities(model.context, x_p[k])
        M = model.plant.CalcMassMatrix(model.context)
        h = model.plant.CalcBiasTerm(model.context) \
            - model.plant.CalcGravityGeneralizedForces(model.context)
        damping = motors.D + motors.K_T * motors.K_b / motors.R
        V = motors.R / motors.K_T * (M @ qdd + h + damping * x_p[k, n:])
        np.testing.assert_allclose(demanded[k], V, rtol=1e-9, atol=1e-9 * np.abs(V).max())
    limit = np.asarray(m["voltage_limit"])
    applied = result["voltage"].data
    np.testing.assert_array_equal(applied, np.clip(demanded, -limit, limit))
    inside = np.abs(demanded) < limit
    np.testing.assert_array_equal(applied[inside], demanded[inside])
    np.testing.assert_allclose(m["max_demanded_voltage_per_motor"],
                               np.abs(demanded).max(axis=0))
    np.testing.assert_allclose(m["max_voltage_per_motor"], np.abs(applied).max(axis=0))


def test_saturated_time_counts_the_clipped_samples():
    """A run whose demand exceeds a lowered rating: the time each motor spends clipped is
    about its count of clipped samples times the log period, and the applied voltage never
    exceeds the rating while the demand does."""
    scenario, built, result, m = _run("three_link_initial_error_fixed_model", 0.5,
                                      voltage_limit=[300.0])
    demanded = np.abs(result["voltage_command"].data)
    t = result["voltage_command"].t
    over = demanded > 300.0
    assert over.any(), "the lowered rating must clip something"
    period = scenario.simulation.log_period
    # the clipped share of the samples times the run's length: within one log period of
    # the count of clipped samples times the period
    assert np.all(np.abs(np.asarray(m["saturated_time_s"]) - over.sum(axis=0) * period)
                  <= period * (1 + 1e-9))
    assert np.all(np.asarray(m["saturated_time_s"]) <= t[-1] - t[0])
    np.testing.assert_allclose(m["saturated_fraction_per_motor"], over.mean(axis=0))
    assert max(m["max_demanded_voltage_per_motor"]) > 300.0
    assert np.abs(result["voltage"].data).max() <= 300.0
    np.testing.assert_allclose(m["max_clipped_voltage_per_motor"],
                               np.maximum(0.0, demanded.max(axis=0) - 300.0))


def test_electrical_power_is_voltage_times_the_motor_current(fixed_model_run):
    """The simplified (L = 0) motor's armature current from its own equation,
    ``i = (V − K_b θ̇)/R``, against the metric's, which comes from the logged torque
    (``i = (τ + D θ̇)/K_T``): equal, and the power metrics are ``V i``'s maxima and its
    integral over the run."""
    from diagrams.experiments.adaptive_control import electrical

    scenario, built, result, m = fixed_model_run
    assert scenario.controller.plant_actuator == "second_order"
    motors = built.plant_motors
    n = 3
    V = result["voltage"].data
    rates = result["state"].data[:, n:]
    assert np.array_equal(result["voltage"].t, result["state"].t)
    i_motor = (V - motors.K_b * rates) / motors.R
    current, power = electrical(built, result)
    np.testing.assert_allclose(current, i_motor, rtol=1e-9, atol=1e-9 * np.abs(i_motor).max())
    np.testing.assert_allclose(power, V * i_motor, rtol=1e-9, atol=1e-6 * np.abs(power).max())
    np.testing.assert_allclose(m["max_electrical_power_per_motor_W"], power.max(axis=0))
    np.testing.assert_allclose(m["max_current_per_motor_A"], np.abs(current).max(axis=0))
    t = result["torque"].t
    np.testing.assert_allclose(m["electrical_energy_per_motor_J"],
                               np.trapezoid(power, t, axis=0), rtol=1e-12)
    # holding the arm against gravity: the power is the armature's R i² at rest
    assert power[0, 1] == pytest.approx(motors.R[1] * i_motor[0, 1] ** 2, rel=1e-3)


# ----------------------------------------------------------------- z′


def test_designed_mismatch_is_the_thesis_mismatch_term_on_a_small_case():
    """Simplified (L = 0) motors on the plant, so the plant's torque is algebraic in the
    voltage: ``(M_p) θ̈_p + h_p + D′_p θ̇ = B_p V`` with ``B_p = K_T/R`` and the law
    ``V = B̂⁻¹(M̂ θ̈* + ĥ + D̂′ θ̇)``. Then ``z′ = θ̈* − θ̈_p`` is the mismatch
    ``M_p⁻¹[(M_p − B_p B̂⁻¹ M̂) θ̈* + (h_p − B_p B̂⁻¹ ĥ) + (D′_p − B_p B̂⁻¹ D̂′) θ̇]`` (the plant
    and the model differ in their motors and a payload): no acceleration of the plant
    enters it."""
    params = ModelReferenceAdaptive(K1=[-13.5, -13.5, -20], K2=[-10.5, -10.5, -12], Q=5.0,
                                    adaptation="none", plant_actuator="second_order",
                                    voltage_base_V=[1500.0])
    design = params.design()
    plant_motors, model_motors = three_link_plant_motors(), three_link_reference_motors()
    q_c = np.deg2rad([-5.0, 70.0, -25.0])
    reference = ReferenceModel(model_motors, q_c, ReferenceRobot(
        K_P=[2000.0, 2000, 1000], K_D=[1000.0, 1000, 500], payload_kg=5.0, q0=[0.0, 50.0, 10.0]))
    built = build_adaptive_loop(THREE, params, plant_motors, reference,
                                np.deg2rad([10.0, 40.0, 20.0]), log_period=0.01)
    result = simulate(built.diagram, 0.3, built.context())
    assert_ok(result)
    z = designed_mismatch(built, result)
    n = 3
    model = make_controller_model(THREE, ModelPerturbation(payload_kg=5.0),
                                  rotor_inertia=model_motors.J)
    plant = make_controller_model(THREE, ModelPerturbation(), rotor_inertia=plant_motors.J)
    B_p, B_m = plant_motors.K_T / plant_motors.R, model_motors.K_T / model_motors.R
    D_p = plant_motors.D + plant_motors.K_T * plant_motors.K_b / plant_motors.R
    D_m = model_motors.D + model_motors.K_T * model_motors.K_b / model_motors.R
    x_p, x_r = result["state"].data, result["reference_state"].data
    qdd_r = result["reference_acceleration"].data
    worst = 0.0
    for k in range(0, len(x_p), 3):
        e = x_r[k] - x_p[k]
        qdd_star = qdd_r[k] - design.K1 * e[:n] - design.K2 * e[n:]
        mats = []
        for cm in (plant, model):
            cm.plant.SetPositionsAndVelocities(cm.context, x_p[k])
            mats.append((cm.plant.CalcMassMatrix(cm.context),
                         cm.plant.CalcBiasTerm(cm.context)
                         - cm.plant.CalcGravityGeneralizedForces(cm.context)))
        (M_p, h_p), (M_m, h_m) = mats
        ratio = np.diag(B_p / B_m)
        qdot = x_p[k, n:]
        expected = np.linalg.solve(M_p, (M_p - ratio @ M_m) @ qdd_star
                                   + (h_p - ratio @ h_m) + (D_p - B_p / B_m * D_m) * qdot)
        scale = max(np.abs(expected).max(), 1e-3)
        worst = max(worst, np.abs(z[k] - expected).max() / scale)
    assert worst < 1e-6, worst


def test_lyapunov_identity_holds_for_the_design_and_fails_for_other_gains(fixed_model_run):
    """The designed controller: ``V̇`` (numerical) and ``−eᵀQe + 2vᵀz′`` agree to the
    claim's tolerance. A controller implementing K₁, K₂ × 0.5 while ``P`` (so v and V)
    keeps the design: the identity misses by far more (the residual is ≈ 2vᵀ(K_d − K_c)e,
    not numerical)."""
    *_, m = fixed_model_run
    assert m["lyapunov_bound_median_rel_error"] < fam.LYAPUNOV_IDENTITY_MAX_REL
    _, built, result, scaled = _run("three_link_initial_error_fixed_model", 1.0,
                                    implemented_gain_scale=0.5)
    assert scaled["lyapunov_bound_median_rel_error"] > 10 * fam.LYAPUNOV_IDENTITY_MAX_REL
    # the residual has the sign and the size of 2 vᵀ (K_d − K_c) e (plant ≈ model)
    t, Vdot, bound, _ = lyapunov_check(built, result)
    e, v = result["error"].data, result["v"].data
    d = built.design
    expected = 2.0 * np.einsum("ki,ki->k", v, 0.5 * (d.K1 * e[:, :3] + d.K2 * e[:, 3:]))
    interior = slice(5, -5)
    residual = (bound - Vdot)[interior]
    big = np.abs(expected[interior]) > 0.1 * np.abs(expected[interior]).max()
    assert np.mean(np.sign(residual[big]) == np.sign(expected[interior][big])) > 0.9
    ratio = np.median(residual[big] / expected[interior][big])
    assert 0.3 < ratio < 3.0, ratio


def test_gain_scale_one_is_the_design_and_other_gains_must_stay_hurwitz():
    from systems.common.validation import ParameterError

    scenario = load_scenario("t3_776_mrac_50hz")
    for scale in (0.05, -1.0):  # 0.05: K1 K2 s^2 < K3 s on joints 1-3, not Hurwitz
        with pytest.raises(ParameterError) as info:
            dataclasses.replace(scenario.controller, implemented_gain_scale=scale)
        assert info.value.parameter == "implemented_gain_scale"


# ----------------------------------------------------------------- motor inverse


def _eval(system, inputs):
    ctx = system.CreateDefaultContext()
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(ctx, value)
    return ctx


def test_voltage_for_torque_inverts_the_motor():
    """``torque(voltage_for_torque(τ, θ̇), θ̇) = τ`` at θ̇ ≠ 0: the simplified motor block
    driven by the inverse block's voltage, and the third-order motor at the current of
    that voltage's steady state (di/dt = 0), deliver the desired torque."""
    rng = np.random.default_rng(3)
    n = 4
    p = DcMotorParameters(J=rng.uniform(0.1, 1, n), D=rng.uniform(0.1, 2, n),
                          K_T=rng.uniform(0.5, 5, n), R=rng.uniform(1, 20, n),
                          K_b=rng.uniform(0.2, 3, n), L=rng.uniform(0.01, 0.5, n))
    for _ in range(5):
        tau = rng.uniform(-50, 50, n)
        qdot = rng.uniform(0.5, 3, n) * rng.choice([-1, 1], n)
        x = np.concatenate([rng.uniform(-1, 1, n), qdot])
        inverse = MotorVoltageForTorque(p)
        V = inverse.GetOutputPort("voltage").Eval(
            _eval(inverse, {"desired_force": tau, "estimated_state": x}))
        np.testing.assert_allclose(V, voltage_for_torque(p, tau, qdot), rtol=1e-12)
        motor = DcMotorSimplified(p)
        out = motor.GetOutputPort("generalized_force").Eval(
            _eval(motor, {"voltage": V, "estimated_state": x}))
        np.testing.assert_allclose(out, tau, rtol=1e-10, atol=1e-10)
        # third order at the steady-state current of V: L di/dt = V − R i − K_b θ̇ = 0
        third = DcMotor(p)
        ctx = _eval(third, {"voltage": V, "estimated_state": x})
        i_ss = (V - p.K_b * qdot) / p.R
        ctx.SetContinuousState(i_ss)
        np.testing.assert_allclose(third.GetOutputPort("generalized_force").Eval(ctx), tau,
                                   rtol=1e-10, atol=1e-10)
        derivative = third.EvalTimeDerivatives(ctx).CopyToVector()
        np.testing.assert_allclose(derivative, 0.0, atol=1e-9 * np.abs(V).max())
        # and the back-EMF and damping matter: without θ̇ the same V gives another torque
        out0 = motor.GetOutputPort("generalized_force").Eval(
            _eval(motor, {"voltage": V, "estimated_state": np.concatenate([x[:n], 0 * qdot])}))
        assert np.all(np.abs(out0 - tau) > 1e-6)


# ----------------------------------------------------------------- declarations


class _Outcome:
    def __init__(self, experiment, variant, metrics, status="ok"):
        self.experiment, self.variant, self.metrics, self.status = (experiment, variant,
                                                                    metrics, status)
        self.scenario_path = ""


def test_every_claim_is_declared_with_falsifiers_and_unique_keys():
    keys = [c.key for c in fam.CLAIMS]
    assert len(keys) == len(set(keys))
    assert all(k.startswith("tosunoglu.") for k in keys)
    assert not hasattr(fam, "claims")
    for c in fam.CLAIMS:
        assert c.section == fam.SOURCE.key
        assert c.source.startswith(("Tosunoglu 1986", "beyond the thesis"))
        assert c.falsifiers
    # one adaptation claim per adaptive run; no voltage claim (the thesis states no rating)
    for experiment, variant in fam.ADAPTIVE_RUNS:
        short = {"three_link_mrac": "three_link", "t3_776_mrac": "t3_776"}[experiment]
        assert f"tosunoglu.{short}.{variant}.adaptation_helps" in keys
    assert not [k for k in keys if "voltage" in k]
    tuned = [c for c in fam.CLAIMS if c.tuning]
    assert {tuple(c.runs["adaptive"]) for c in tuned} == set(fam.TUNED_ADAPTIVE_RUNS)
    for c in tuned:
        scan = c.tuning[0]
        assert scan.scan and scan.param == "controller.adaptation_exponent"
        # the range: k from -3 to +1 in steps of 0.5, the shipped k among them
        np.testing.assert_allclose(scan.values, np.arange(-3.0, 1.01, 0.5))
        assert scan.shipped in scan.values
    # the declared shipped k is the shipped files' k
    from diagrams.scenario import load_scenario as load, shipped_scenarios
    files = {(x.experiment, x.variant): x for x in map(load, shipped_scenarios())}
    for c in tuned:
        run = files[tuple(c.runs["adaptive"])]
        assert run.controller.adaptation_exponent == c.tuning[0].shipped


def _pair_metrics(rms_adaptive, rms_fixed, demanded, limit=1500.0):
    def one(rms):
        return {"total_rms_tracking_error_deg": rms, "rms_tracking_error_deg": [rms],
                "max_demanded_voltage_per_motor": list(demanded), "voltage_limit":
                [limit] * len(demanded), "max_voltage_per_motor":
                [min(d, limit) for d in demanded], "max_clipped_voltage_per_motor":
                [max(0.0, d - limit) for d in demanded], "saturated_time_s":
                [0.0] * len(demanded), "saturated_fraction": 0.0}
    return one(rms_adaptive), one(rms_fixed)


def test_adaptation_claims_judge_the_metrics():
    """The adaptation claim compares the fixed/adaptive rms ratio with its threshold; the
    PI-adaptation claim reads the plain run's twin; a claim whose run is missing is not
    tested."""
    a, b = _pair_metrics(1.0, 2.0, [100.0, 1200.0])
    rows = {r["key"]: r for r in evaluate(fam.CLAIMS, Runs([
        _Outcome("three_link_mrac", "plain", a), _Outcome("three_link_mrac", "pi", a),
        _Outcome("three_link_mrac", "plain_no_adaptation", b)]))}
    assert rows["tosunoglu.three_link.plain.adaptation_helps"]["verdict"] == "holds"
    assert rows["tosunoglu.three_link.pi.adaptation_helps"]["verdict"] == "holds"
    assert rows["tosunoglu.t3_776.50hz.adaptation_helps"]["verdict"] == "not tested"
    a, b = _pair_metrics(1.0, 1.1, [100.0, 1600.0])
    rows = {r["key"]: r for r in evaluate(fam.CLAIMS, Runs([
        _Outcome("three_link_mrac", "plain", a),
        _Outcome("three_link_mrac", "plain_no_adaptation", b)]))}
    assert rows["tosunoglu.three_link.plain.adaptation_helps"]["verdict"] == "does not hold"
    assert rows["tosunoglu.three_link.pi.adaptation_helps"]["verdict"] == "not tested"


def test_lyapunov_claim_reads_the_samples_and_the_identity():
    base = {"lyapunov_samples_tested": 1000, "lyapunov_samples_outside": 900,
            "lyapunov_decrease_fraction": 1.0, "lyapunov_bound_median_rel_error": 1e-5,
            "lyapunov_max_bound_ratio": 3.0}
    claim = [c for c in fam.CLAIMS if c.key.endswith("lyapunov_decreases_outside_region")]

    def verdict(**changes):
        m = dict(base, **changes)
        return evaluate(claim, Runs([_Outcome("three_link_mrac", "initial_error_fixed_model",
                                              m)]))[0]["verdict"]

    assert verdict() == "holds"
    assert verdict(lyapunov_bound_median_rel_error=0.05) == "does not hold"
    assert verdict(lyapunov_decrease_fraction=0.9) == "does not hold"
    assert verdict(lyapunov_samples_outside=10) == "does not hold"
    assert verdict(lyapunov_samples_outside=0, lyapunov_decrease_fraction=None) \
        == "does not hold"


def test_a_run_of_two_logged_samples_has_its_metrics():
    """A run stopped after two log samples (a probe that goes unstable at once, stopped by
    its budget) still gets metrics: the Lyapunov ratios over both samples, no empty
    reduction (which failed such probes as ``failed: zero-size array``)."""
    scenario, built, result, m = _run("three_link_initial_error_fixed_model", 0.005)
    assert len(result["state"].t) == 2
    assert np.isfinite(m["lyapunov_max_bound_ratio"]) and m["lyapunov_samples_tested"] == 2
