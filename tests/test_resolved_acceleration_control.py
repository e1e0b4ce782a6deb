"""The resolved-acceleration controller block and the Wu & Lin (1996) PUMA examples.

The example assertions run the shipped scenarios (``diagrams/scenarios/wu_lin_*.yaml``)
at their full duration; each takes well under 2 s.
"""

from __future__ import annotations

import functools
import subprocess
import sys

import numpy as np
import pytest
from conftest import shipped_run
from pydrake.systems.analysis import Simulator

from diagrams.analysis import linearize
from diagrams.experiments import family
from diagrams.experiments.resolved_acceleration import build_resolved_acceleration_loop
from diagrams.robots import RobotSource, make_controller_model
from diagrams.runner import execute
from diagrams.scenario import ScenarioError, load_scenario, parse_scenario
from diagrams.simulation import simulate
from diagrams.testing import assert_converges, assert_ok, assert_within_limits
from systems.common.linalg import solve_generic
from systems.resolved_acceleration.blocks import (
    ResolvedAccelerationController,
    ResolvedAccelerationParams,
)
from systems.common.validation import ParameterError

PUMA = RobotSource(name="puma560")


class _Runs:
    """Shipped scenarios run once per module: ``runs(name)`` → metrics,
    ``runs.result(name)`` → the simulation :class:`~diagrams.simulation.Result`."""

    def __init__(self):
        self._cache = {}

    def _run(self, name):
        if name not in self._cache:
            built, result, metrics = shipped_run(name)
            assert_ok(result)
            self._cache[name] = (built, result, metrics)
        return self._cache[name]

    def __call__(self, name):
        return self._run(name)[2]

    def result(self, name):
        return self._run(name)[1]

    def built(self, name):
        return self._run(name)[0]


@pytest.fixture(scope="module")
def runs():
    return _Runs()


# ------------------------------------------------------------------ paper's examples


def test_example1_drrac_reaches_target_with_one_touch(runs):
    m = runs("wu_lin_ex1_drrac")
    assert m["final_position_error_m"] < 1e-3
    assert m["boundary_touches"] == 1   # one local minimum of sigma_min below the threshold
    # the same claim through the user-facing assertions: the logged wrist-centre position
    # p_WE settles within 1 mm of the target and stays there over the last second
    result = runs.result("wu_lin_ex1_drrac")
    assert_converges(result, [0.15, -0.15, 0.6], 1e-3, within_s=3.0, signal="p_WE")


@pytest.mark.parametrize("name", ["wu_lin_ex1_drrac", "wu_lin_ex2_drrac", "wu_lin_ex3_drrac"])
def test_drrac_examples_stay_within_the_puma_joint_limits(runs, name):
    """The Wu & Lin (1996) control examples must not be stopped by the PUMA 560 joint
    limits."""
    built = runs.built(name)
    plant = built.plant
    assert_within_limits(runs.result(name), plant.GetPositionLowerLimits(),
                         plant.GetPositionUpperLimits(), columns=list(range(6)),
                         names=[f"q{i + 1}" for i in range(6)])


def test_example1_darac_touches_repeatedly(runs):
    m = runs("wu_lin_ex1_darac")
    assert m["boundary_touches"] >= 2


def test_example2_drrac_stops_at_nearest_boundary_point(runs):
    m = runs("wu_lin_ex2_drrac")
    np.testing.assert_allclose(m["nearest_reachable_point_m"], [-0.10614, 0.10614, 0.8],
                               atol=1e-4)
    assert m["final_boundary_error_m"] < 2e-3
    assert m["residual_joint_speed"] < 1e-3


def test_example2_darac_keeps_moving(runs):
    dr, da = runs("wu_lin_ex2_drrac"), runs("wu_lin_ex2_darac")
    assert (da["residual_joint_speed"] >= 10 * dr["residual_joint_speed"]
            or da["boundary_touches"] >= 2)


def test_example3_darac_wrist_counter_rotates(runs):
    dr, da = runs("wu_lin_ex3_drrac"), runs("wu_lin_ex3_darac")
    assert abs(da["q4_q6_counter_rotation"]) >= 10 * abs(dr["q4_q6_counter_rotation"])
    assert abs(da["q4_q6_counter_rotation"]) > 0.05


def test_claims_rows_hold(runs):
    from diagrams.claims import Runs, evaluate
    from diagrams.experiments import resolved_acceleration as fam
    from diagrams.runner import RunOutcome

    outcomes = []
    for i in (1, 2, 3):
        for method in ("darac", "drrac"):
            name = f"wu_lin_ex{i}_{method}"
            scenario = load_scenario(name)
            assert (scenario.experiment, scenario.variant) == (f"wu_lin_ex{i}", method)
            outcomes.append(RunOutcome(name, "resolved_acceleration", "ok", 0.0, 0.0,
                                       runs(name), [], experiment=scenario.experiment,
                                       variant=scenario.variant))
    name = "wu_lin_ex1_darac_free_wrist"
    outcomes.append(RunOutcome(name, "resolved_acceleration", "ok", 0.0, 0.0, runs(name), [],
                               experiment="wu_lin_ex1", variant="darac_free_wrist"))
    rows = evaluate(fam.CLAIMS, Runs(outcomes))
    assert len(rows) == 6
    assert all(r["verdict"] == "holds" for r in rows), rows
    assert all(r["condition"] and r["margin"] and r["basis"] for r in rows), rows
    # without runs every claim is a row saying it was not tested, and which run is missing
    empty = evaluate(fam.CLAIMS, Runs([]))
    assert len(empty) == 6 and all(r["holds"] is None for r in empty)
    assert all(r["measured"].startswith("not tested: no successful run of wu_lin_ex")
               for r in empty)


# ------------------------------------------------------------------------- stability


def _puma_rac_loop(q_star, task="full", orientation="angle_axis"):
    model = make_controller_model(PUMA)
    ctx = model.plant.CreateDefaultContext()
    model.plant.SetPositions(ctx, q_star)
    X_WD = model.plant.GetFrameByName("wrist_center").CalcPoseInWorld(ctx)
    return build_resolved_acceleration_loop(
        PUMA, ResolvedAccelerationParams(method="rac", task=task, period=0.0,
                                         orientation_error=orientation),
        "wrist_center", X_WD, q_star)


def test_rac_continuous_loop_has_double_pole_at_minus_8():
    # Non-singular: wrist centre well off the shoulder cylinder, elbow bent, q5 = 45°.
    # The full 6-D task with the angle-axis error (de/dδ = I at zero error) makes the
    # exactly linearised task error obey ë + 16 ė + 64 e = 0 in all six directions: with
    # a square invertible J the 12 plant states map one-to-one to (e, ė), so all twelve
    # eigenvalues are the defective double pole −8, i.e. (A + 8I)² = 0.
    q_star = np.deg2rad([20.0, -60.0, 100.0, 10.0, 45.0, 30.0])
    built = _puma_rac_loop(q_star)
    lin = linearize(built.diagram, built.context(), method="autodiff")
    assert lin.method == "autodiff"
    A = lin.A
    assert A.shape == (12, 12)
    N = A + 8.0 * np.eye(12)
    assert np.linalg.norm(N @ N) < 1e-8 * np.linalg.norm(A) ** 2
    assert np.max(np.abs(lin.eigenvalues - (-8.0))) < 1e-3


def test_generic_solve_matches_numpy():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    b = rng.normal(size=6)
    np.testing.assert_allclose(solve_generic(A, b).astype(float), np.linalg.solve(A, b),
                               rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="singular"):
        solve_generic(np.zeros((2, 2)), np.ones(2))


def test_darac_to_autodiff_raises_clearly():
    model = make_controller_model(PUMA)
    block = ResolvedAccelerationController(model.plant, model.context, "wrist_center",
                                           method="darac", period=0.0)
    with pytest.raises(RuntimeError, match="float-only"):
        block.ToAutoDiffXd()


# --------------------------------------------------------------------- clear errors


@pytest.fixture(scope="module")
def puma_model():
    return make_controller_model(PUMA)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(K_P=-64.0), "K_P"),
        (dict(K_D=[[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "K_D"),
        (dict(K_P=np.ones(4)), "K_P"),
        (dict(K_D=np.eye(6)), "K_D"),
        (dict(method="drrac", period=0.0), "period"),
        (dict(method="drrac", period=-0.003), "period"),
        (dict(method="dls"), "method"),
        (dict(task="sideways"), "task"),
        (dict(end_effector="no_such_frame"), "end_effector"),
    ],
)
def test_invalid_parameters_raise_naming_the_parameter(puma_model, kwargs, field):
    kwargs = dict(kwargs)
    ee = kwargs.pop("end_effector", "wrist_center")
    with pytest.raises(ParameterError, match=rf"^{field}:") as info:
        ResolvedAccelerationController(puma_model.plant, puma_model.context, ee, **kwargs)
    assert info.value.parameter == field


BAD = """
name: bad_drrac
robot: {{name: puma560, end_effector: {ee}}}
controller: !ResolvedAcceleration {{method: drrac, period: {period}}}
initial: {{q: [-21.27, -82.41, 54.18, 0, 0, 0]}}
command: {{position: [0.15, -0.15, 0.6]}}
duration: 0.1
"""


def test_scenario_errors_name_the_field():
    with pytest.raises(ScenarioError, match="controller.period"):
        parse_scenario(BAD.format(ee="wrist_center", period=0.0), "bad")
    s = parse_scenario(BAD.format(ee="nowhere", period=0.003), "bad")
    with pytest.raises(ScenarioError, match="robot.end_effector"):
        execute(s)


def test_cli_exit_code_2_for_bad_scenario(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD.format(ee="wrist_center", period=0.0))
    proc = subprocess.run([sys.executable, "-m", "diagrams", "run", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "period" in proc.stderr


# ------------------------------------------------------------------- other scenarios


def test_planar_two_link_boundary():
    _, _, dr = execute(load_scenario("planar_2link_boundary_drrac"))
    _, _, da = execute(load_scenario("planar_2link_boundary_darac"))
    assert dr["final_boundary_error_m"] < 2e-3
    assert dr["residual_joint_speed"] < 1e-3
    assert da["residual_joint_speed"] >= 10 * max(dr["residual_joint_speed"], 1e-6)


# --------------------------------------------------- the xArm7 loop on a discrete plant


@functools.lru_cache(maxsize=None)
def _xarm7_loop(plant_time_step: float):
    """``(scenario, built)``: ``xarm7_drrac_pose`` logged at the controller's period, on a
    plant of step ``plant_time_step`` (0: continuous); built once per step."""
    s = load_scenario("xarm7_drrac_pose")
    s.simulation.plant_time_step = plant_time_step
    s.simulation.log_period = s.controller.period
    return s, family(s).build(s)


def _xarm7_state(plant_time_step: float, duration: float, accuracy: float = 1e-6,
                 integrator: str = "runge_kutta3"):
    """``(built, state signal)`` of a run of :func:`_xarm7_loop` over ``duration``."""
    s, built = _xarm7_loop(plant_time_step)
    result = simulate(built.diagram, duration, built.context(), settings=s.simulation,
                      accuracy=accuracy, integrator=integrator)
    assert_ok(result)
    return built, result["state"]


def _fastest_damping_time_constant(built) -> float:
    """The smallest time constant of the joints' viscous damping at the start, the
    smallest eigenvalue of ``D⁻¹M`` (s): how fast a held torque's transient dies."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, built.x0)
    M = plant.CalcMassMatrix(context)
    D = np.diag([plant.get_joint(j).default_damping_vector()[0]
                 for j in plant.GetJointIndices() if plant.get_joint(j).num_velocities()])
    return float(1.0 / np.max(np.linalg.eigvals(np.linalg.solve(M, D)).real))


def test_the_discrete_xarm7_plant_converges_to_the_continuous_one_at_first_order():
    """The discrete plant's step (semi-implicit, damping implicit) and the controller's
    samples moved one plant step later (to kT + h) are both first-order in the step h, so
    the error against a tight continuous run (RK3 at accuracy 1e-7, whose own error is far
    below) halves with h, up to relative corrections of order h/τ, τ the fastest damping
    time constant (the wrist's, about 69 µs): e(h/2)/e(h) = (1 ± h/τ)/2. For the same
    reason the Richardson estimate 2·max|q_h − q_{h/2}| is e(h) within a factor 1 ± h/τ.
    Steps T/16 and T/32 of the 0.3 ms controller period keep each plant step on a
    controller sample (h·2^k = T exactly in floating point)."""
    duration = 0.03
    built, reference = _xarm7_state(0.0, duration, accuracy=1e-7)
    tau = _fastest_damping_time_constant(built)
    T = built.controller.period
    h = T / 16
    assert 2e-5 < tau < 2e-4  # the stiffness the option is about: τ far below T
    _, coarse = _xarm7_state(h, duration)
    _, fine = _xarm7_state(h / 2, duration)
    for run in (coarse, fine):
        np.testing.assert_allclose(run.t, reference.t, rtol=0, atol=1e-12)
    n = built.plant.num_positions()
    e1 = np.max(np.abs(coarse.data[:, :n] - reference.data[:, :n]))
    e2 = np.max(np.abs(fine.data[:, :n] - reference.data[:, :n]))
    richardson = 2 * np.max(np.abs(coarse.data[:, :n] - fine.data[:, :n]))
    slack = h / tau
    assert 0.5 * (1 - slack) <= e2 / e1 <= 0.5 * (1 + slack), (e1, e2, slack)
    assert (1 - slack) * richardson <= e1 <= (1 + slack) * richardson, (e1, richardson)


def test_a_discrete_plant_loop_has_no_continuous_state_and_ignores_the_integrator():
    """With the plant discrete and the controller sampled, nothing is integrated: the
    diagram has no continuous state and two integrators give the same run bit for bit."""
    T = load_scenario("xarm7_drrac_pose").controller.period
    built, rk3 = _xarm7_state(T / 16, 10 * T)
    _, euler = _xarm7_state(T / 16, 10 * T, integrator="explicit_euler", accuracy=1e-3)
    assert built.plant.time_step() == T / 16
    assert built.diagram.CreateDefaultContext().num_continuous_states() == 0
    np.testing.assert_array_equal(rk3.t, euler.t)
    np.testing.assert_array_equal(rk3.data, euler.data)


@pytest.mark.parametrize("steps_per_period", [1, 16])
def test_the_controller_samples_the_state_the_plant_step_has_just_made(steps_per_period):
    """Drake processes the plant's unrestricted update before the controller's discrete
    update of the same instant, so the torque held after the sample at kT is the law at
    the plant state of kT + h: at the end of ``AdvanceTo(kT + h)`` (the updates at that
    time not yet made) the held torque is the law evaluated at the current state."""
    T = load_scenario("xarm7_drrac_pose").controller.period
    h = T / steps_per_period
    _, built = _xarm7_loop(h)
    context = built.context()
    simulator = Simulator(built.diagram, context)
    simulator.Initialize()
    controller = built.controller
    for k in (3, 4):
        simulator.AdvanceTo(k * T + h)
        own = controller.GetMyContextFromRoot(context)
        held = controller.GetOutputPort("generalized_force").Eval(own)
        n = built.plant.num_velocities()
        np.testing.assert_array_equal(held, controller.evaluate_law(own)[:n])


def test_the_analysis_refuses_a_discrete_plant_naming_the_option():
    T = load_scenario("xarm7_drrac_pose").controller.period
    _, built = _xarm7_loop(T / 16)
    with pytest.raises(ValueError, match=r"simulation\.plant_time_step: 0") as info:
        linearize(built.diagram, built.context())
    assert f"time_step {T / 16:g} s" in str(info.value)


@pytest.mark.parametrize("method, task, held, orientation, damping, desired", [
    ("rac", "full", (), "angle_axis", None, False),
    ("darac", "position", (3, 4, 5), "quaternion", None, True),
    ("drrac", "position", (3, 4, 5), "quaternion", None, False),
    ("drrac", "full", (), "rodrigues", None, True),
    ("drrac", [3, 4], (0, 5), "lwp", None, True),
    ("darac", "full", (), "lwp", 0.0, False),
    ("drrac", "planar", (), "quaternion", 0.0, True),
])
def test_float_law_is_the_kernels_law(puma_model, method, task, held, orientation, damping,
                                      desired):
    """The float law (choices resolved at construction, the kernels' arithmetic inlined)
    gives the law composed of the kernels (desired_pose_error, commanded_task_acceleration,
    resolve_acceleration, computed_torque) to the last bit, at random states and desired
    poses; wide, square and tall task Jacobians, held joints in and out of order, zero
    damping (the rank cut-off branch) and the optional desired twist and acceleration."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from systems.resolved_acceleration.damping import ConstantDamping
    from systems.common.kinematics import pose_vector

    schedule = {} if damping is None else {"damping": ConstantDamping(damping)}
    block = ResolvedAccelerationController(
        puma_model.plant, puma_model.context, "wrist_center", method=method, task=task,
        orientation_error=orientation, held_joints=list(held),
        hold_positions=np.linspace(-0.5, 0.5, len(held)) if held else None, **schedule)
    ctx = block.CreateDefaultContext()
    rng = np.random.default_rng(23)
    for _ in range(40):
        block.estimated_state.FixValue(ctx, np.concatenate([rng.uniform(-2, 2, 6),
                                                            rng.normal(size=6)]))
        X_WD = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-0.5, 0.5, 3))
        block.desired_pose.FixValue(ctx, pose_vector(X_WD))
        if desired:
            block.desired_twist.FixValue(ctx, rng.normal(size=6))
            block.desired_acceleration.FixValue(ctx, rng.normal(size=6))
        fast, kernels = block.evaluate_law(ctx), block.reference_law(ctx)
        assert np.array_equal(fast, kernels), (fast, kernels)
