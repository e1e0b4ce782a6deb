"""Hyper-redundancy resolution of Trussarm (systems.trussarm.redundancy): Broyden on the
normality conditions against scipy's constrained minimisation, the exterior-penalty
actuator limits, and the velocity-level identities."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

from systems.trussarm import chain, geometry as geo, redundancy as rd
from systems.trussarm.chain import Task
from systems.common.validation import ParameterError

G = geo.TRUSSARM_II
ZERO_TOOL = (0.0, 0.0, 0.0)


def configuration_from_extensions(extensions):
    """The chain configuration whose actuators (3 per module) have these extensions (m)."""
    k = np.asarray(extensions, float)
    q, ok = geo.module_from_actuators(G.actuator_base + k, G)
    assert np.all(ok)
    return q.reshape(-1)


def random_reachable_goals(count, task, seed):
    """Goals = tool positions of random configurations within the working ranges (every
    actuator uniformly within its stroke), hence reachable within the limits."""
    rng = np.random.default_rng(seed)
    return [chain.forward_kinematics(
        configuration_from_extensions(rng.uniform(-G.stroke, G.stroke, (task.modules, 3))),
        tool=task.tool)[0] for _ in range(count)]


def extensions(q):
    return geo.actuator_extensions(np.asarray(q).reshape(-1, 3), G)


def lagrangian_gradient_by_differences(q, lam, goal, task, cost, h=1e-6):
    """∇_q [Z + λᵀ(w − v)] by central differences (independent of the analytic J)."""
    def lagrangian(z):
        return cost.value(z) + lam @ (chain.constraints(z, task) - goal)
    return np.array([(lagrangian(q + h * e) - lagrangian(q - h * e)) / (2 * h)
                     for e in np.eye(q.size)])


@pytest.fixture(scope="module")
def cost():
    return rd.QuadraticCost()


# --------------------------------------------------------------------------- cost

def test_default_cost_is_zero_at_home_and_quadratic(cost):
    home = np.tile(geo.home_configuration(G), 4)
    assert np.allclose(cost.home, home)
    assert cost.value(home) == 0.0
    q = home + np.arange(12) * 1e-2
    e = q - home
    assert np.isclose(cost.value(q), 0.5 * e @ np.diag(cost.weights) @ e)
    h = 1e-6
    fd = [(cost.value(q + h * u) - cost.value(q - h * u)) / (2 * h) for u in np.eye(12)]
    assert np.allclose(cost.gradient(q), fd, atol=1e-8)
    assert np.allclose(cost.hessian(q), np.diag(cost.weights))


def test_cost_spellings_used_by_the_blocks():
    c = rd.QuadraticCost.home(3, G)              # on the class: a constructor
    assert isinstance(c, rd.QuadraticCost) and c.size == 9
    assert np.allclose(c.home, np.tile(geo.home_configuration(G), 3))  # on an instance
    custom = rd.QuadraticCost(weights=np.ones(6), home=np.zeros(6))
    assert custom.size == 6 and np.allclose(custom.weights, 1.0)


# --------------------------------------------------------------------------- plain optimum

@pytest.mark.parametrize("tool, seed", [(chain.PEN_TOOL, 1), (ZERO_TOOL, 2)])
def test_broyden_and_scipy_reach_the_same_optimum_on_20_random_goals(cost, tool, seed):
    """The issue's done-when: the same optimum configuration, cost within 1e-6."""
    task = Task(tool=tool)
    for goal in random_reachable_goals(20, task, seed):
        b = rd.solve_configuration(goal, task, cost, method="broyden")
        s = rd.solve_configuration(goal, task, cost, method="scipy")
        assert b.status == "ok", b.message
        assert s.status == "ok", s.message
        assert abs(b.cost - s.cost) < 1e-6
        assert b.residual < 1e-9 and s.residual < 1e-8
        assert np.allclose(chain.forward_kinematics(b.q, tool=tool)[0], goal, atol=1e-9)
        assert np.max(np.abs(b.q - s.q)) < 1e-4


def test_trust_constr_baseline_agrees(cost):
    task = Task()
    for goal in random_reachable_goals(3, task, 3):
        b = rd.solve_configuration(goal, task, cost)
        t = rd.solve_configuration(goal, task, cost, method="scipy",
                                   scipy_method="trust-constr")
        assert b.status == t.status == "ok"
        assert abs(b.cost - t.cost) < 1e-6


def test_normality_conditions_hold_at_the_solution(cost):
    task = Task()
    for goal in random_reachable_goals(5, task, 4):
        sol = rd.solve_configuration(goal, task, cost)
        assert sol.status == "ok"
        # (3.14): the gradient of the Lagrangian vanishes (by differences, not the
        # analytic Jacobian); (3.15): the constraints hold
        grad = lagrangian_gradient_by_differences(sol.q, sol.lam, goal, task, cost)
        assert np.max(np.abs(grad)) < 1e-7
        assert np.max(np.abs(rd.normality_residual(sol.q, sol.lam, goal, task, cost))) < 1e-9
        # a constrained minimum: feasible neighbours (tangent steps pulled back onto
        # w = v by Gauss-Newton) cost more
        basis = scipy.linalg.null_space(chain.constraint_jacobian(sol.q, task))
        rng = np.random.default_rng(0)
        for _ in range(10):
            z = sol.q + 1e-3 * basis @ rng.normal(size=basis.shape[1])
            for _ in range(20):
                z = z - np.linalg.lstsq(chain.constraint_jacobian(z, task),
                                        chain.constraints(z, task) - goal, rcond=None)[0]
            assert np.linalg.norm(chain.constraints(z, task) - goal) < 1e-12
            assert cost.value(z) > sol.cost


def test_goal_at_home_is_solved_by_home(cost):
    task = Task()
    goal = chain.forward_kinematics(cost.home, tool=task.tool)[0]
    sol = rd.solve_configuration(goal, task, cost)
    assert sol.status == "ok" and sol.iterations == 0
    assert np.allclose(sol.q, cost.home) and np.allclose(sol.lam, 0.0)


def test_orientation_task_agrees_with_scipy(cost):
    task = Task(orientation_rows=(0, 1), tool_axis=(0.0, 0.0, 1.0))
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = configuration_from_extensions(rng.uniform(-0.5 * G.stroke, 0.5 * G.stroke, (4, 3)))
        goal = task.goal(chain.forward_kinematics(q, tool=task.tool)[0])
        b = rd.solve_configuration(goal, task, cost)
        s = rd.solve_configuration(goal[:3], task, cost, method="scipy")  # 3-vector goal
        assert b.status == s.status == "ok"
        assert abs(b.cost - s.cost) < 1e-6
        # the tool axis is vertical: the first two components of R k vanish
        R = chain.forward_kinematics(b.q, tool=task.tool)[1]
        assert np.allclose(R[:2, 2], 0.0, atol=1e-9)


def test_symmetric_compressed_goal_finds_the_buckled_minimum(cost):
    """On the axis, below home, with no tool offset, the straight arm solves the normality
    conditions but is a saddle (it buckles): the solver must return a minimum instead."""
    task = Task(tool=ZERO_TOOL)
    goal = np.array([0.0, 0.0, 1.75])
    sol = rd.solve_configuration(goal, task, cost)
    assert sol.status == "ok"
    assert sol.residual < 1e-9
    straight = np.tile([0.0, 0.0, 1.75 / 4], 4)   # the symmetric stationary point
    assert sol.cost < cost.value(straight)
    assert np.max(np.abs(sol.q[0::3])) + np.max(np.abs(sol.q[1::3])) > 0.1


# --------------------------------------------------------------------------- unreachable

@pytest.mark.parametrize("goal", [(5.0, 0.0, 0.0), (0.0, 0.0, 2.2), (-3.0, 1.0, 2.0)])
def test_unreachable_goal_returns_a_status(cost, goal):
    task = Task(tool=ZERO_TOOL)
    assert np.linalg.norm(goal) > 4 * rd.max_module_length(G)
    for solve in (rd.solve_configuration, rd.solve_within_limits):
        sol = solve(goal, task, cost)
        assert sol.status == "unreachable"
        assert np.all(np.isfinite(sol.q)) and sol.residual > 0.05
    assert rd.solve_configuration(goal, task, cost, method="scipy").status == "unreachable"


def test_reach_is_the_straight_stretched_stack():
    # every actuator at its shortest: the longest module
    q = configuration_from_extensions(np.full((1, 3), -G.stroke))
    assert np.allclose(q[:2], 0.0)
    assert np.isclose(rd.max_module_length(G), q[2])
    assert np.isclose(rd.reach(Task(tool=(0.3, 0.4, 0.0))), 4 * q[2] + 0.5)


# --------------------------------------------------------------------------- actuator limits

LIMIT_CASES = [
    # (tool, extensions of the configuration that defines the goal: within the stroke)
    (chain.PEN_TOOL, [[-0.95 * G.stroke] * 3] * 4),                        # stretched
    (chain.PEN_TOOL, [[-G.stroke, -G.stroke, 0.9 * G.stroke]] * 4),         # bent
    (chain.PEN_TOOL, [[0.07, -0.07, 0.0]] * 4),                             # bent sideways
    (ZERO_TOOL, [[-G.stroke, -G.stroke, 0.9 * G.stroke]] * 4),
    (ZERO_TOOL, [[0.95 * G.stroke] * 3] * 4),                               # compressed
]


def limited_optimum_by_scipy(goal, task, cost, q0):
    """SLSQP on min Z s.t. w = v, |k_j| <= stroke (an independent check, from q0)."""
    def inequality(q):
        qm = q.reshape(-1, 3)
        if np.any(np.abs(qm[:, :2]) >= 1.5) or np.any(qm[:, 2] <= 0):
            return -np.ones(q.size)
        return G.stroke - np.abs(extensions(q)).reshape(-1)
    return scipy.optimize.minimize(
        cost.value, q0, jac=cost.gradient, method="SLSQP",
        constraints=[{"type": "eq", "fun": lambda q: chain.constraints(q, task) - goal,
                      "jac": lambda q: chain.constraint_jacobian(q, task)},
                     {"type": "ineq", "fun": inequality}],
        options={"ftol": 1e-14, "maxiter": 500})


@pytest.mark.parametrize("tool, ext", LIMIT_CASES)
def test_penalty_solution_respects_the_limits_where_the_plain_optimum_does_not(cost, tool, ext):
    task = Task(tool=tool)
    q_goal = configuration_from_extensions(ext)
    assert np.max(np.abs(extensions(q_goal))) <= G.stroke   # so the goal is reachable
    goal = chain.forward_kinematics(q_goal, tool=tool)[0]
    plain = rd.solve_configuration(goal, task, cost)
    assert plain.status == "ok"
    assert np.max(np.abs(extensions(plain.q))) > G.stroke + 1e-3   # the plain one violates
    sol = rd.solve_within_limits(goal, task, cost)
    assert sol.status == "ok", sol.message
    assert np.max(np.abs(extensions(sol.q))) <= G.stroke + 1e-9
    assert np.linalg.norm(chain.forward_kinematics(sol.q, tool=tool)[0] - goal) < 1e-8
    # an independent constrained optimiser started there finds no better neighbour
    ref = limited_optimum_by_scipy(goal, task, cost, sol.q)
    feasible = (np.linalg.norm(chain.constraints(ref.x, task) - goal) < 1e-8
                and np.max(np.abs(extensions(ref.x))) <= G.stroke + 1e-9)
    if feasible:
        assert ref.fun > sol.cost - 1e-4


def test_every_ok_penalty_solution_is_within_the_limits(cost):
    task = Task()
    goals = random_reachable_goals(6, task, 6)
    for goal in goals:
        sol = rd.solve_within_limits(goal, task, cost)
        assert sol.status == "ok", sol.message
        assert np.max(np.abs(extensions(sol.q))) <= G.stroke + 1e-9
        assert np.linalg.norm(chain.forward_kinematics(sol.q, tool=task.tool)[0] - goal) < 1e-8
        assert sol.limit_excess <= 1e-9


def test_plain_optimum_within_the_limits_is_returned_unchanged(cost):
    task = Task()
    goal = chain.forward_kinematics(
        configuration_from_extensions(np.full((4, 3), 0.01)), tool=task.tool)[0]
    plain = rd.solve_configuration(goal, task, cost)
    assert np.max(np.abs(extensions(plain.q))) < G.stroke
    sol = rd.solve_within_limits(goal, task, cost)
    assert sol.status == "ok" and sol.stages == 0
    assert np.allclose(sol.q, plain.q)


def test_goal_reachable_only_beyond_the_limits(cost):
    """(2.1, 0, 0) with no tool: 2.1 m < reach = 4 l_max ≈ 2.146 m, but within the limits
    the first module's translation r₁ (along its actuator-plane normal, at half its tilt,
    tilt < 90° since the top normal has n̂₂z > 0) is at most 45° from z, so its x-component
    is at most l_max cos 45°, and x ≤ l_max (3 + cos 45°) ≈ 1.99 m < 2.1 m."""
    task = Task(tool=ZERO_TOOL)
    goal = np.array([2.1, 0.0, 0.0])
    l_max = rd.max_module_length(G)
    assert np.linalg.norm(goal) < rd.reach(task)
    assert l_max * (3 + np.cos(np.pi / 4)) < goal[0]
    sol = rd.solve_within_limits(goal, task, cost)
    assert sol.status == "limits", sol.message
    assert sol.residual < 1e-8        # the chain model reaches it ...
    assert not sol.limit_excess <= 1e-9  # ... but not within the stroke (or not assembled)


def test_penalty_value():
    q = configuration_from_extensions([[0.08, -0.08, 0.0]])
    k = extensions(q)
    expected = 10.0 * np.sum(np.maximum(0.0, np.abs(k) - G.stroke) ** 2)
    assert np.isclose(rd.penalty(q, 10.0, G), expected) and expected > 0
    assert rd.penalty(np.tile(geo.home_configuration(G), 2), 10.0, G) == 0.0


# --------------------------------------------------------------------------- velocity level

@pytest.fixture(scope="module")
def optimum(cost):
    task = Task()
    goal = random_reachable_goals(1, task, 7)[0]
    sol = rd.solve_configuration(goal, task, cost)
    assert sol.status == "ok"
    return task, goal, sol


def test_partition_is_well_conditioned_at_home(cost):
    for task in (Task(), Task(tool=ZERO_TOOL), Task(orientation_rows=(0, 1))):
        rows1, rows2 = rd.default_partition(task, cost)
        assert len(rows1) == task.size and sorted(rows1 + rows2) == list(range(12))
        J = chain.constraint_jacobian(cost.home, task)
        assert np.linalg.cond(J[:, list(rows1)]) < 10.0
        # column pivoting starts with the largest column of J
        assert int(np.argmax(np.linalg.norm(J, axis=0))) in rows1


def test_optimality_residual_vanishes_exactly_on_optima(cost, optimum):
    task, goal, sol = optimum
    assert np.max(np.abs(rd.optimality_residual(sol.q, task, cost))) < 1e-8
    # the manifold does not depend on the partition (any invertible W₁)
    assert np.max(np.abs(rd.optimality_residual(sol.q, task, cost, partition=(1, 5, 9)))) < 1e-8
    # a feasible configuration that is not optimal
    q_other = configuration_from_extensions(np.full((4, 3), 0.03))
    assert np.max(np.abs(rd.optimality_residual(q_other, task, cost))) > 1e-3


def test_extended_jacobian_matches_differences(cost, optimum):
    task, goal, sol = optimum
    for q in (sol.q, sol.q + 0.02 * np.sin(np.arange(12))):
        We = rd.extended_jacobian(q, task, cost)
        assert We.shape == (12, 12)
        h = 1e-6
        fd = np.stack([(rd.optimality_residual(q + h * e, task, cost)
                        - rd.optimality_residual(q - h * e, task, cost)) / (2 * h)
                       for e in np.eye(12)], axis=-1)
        assert np.allclose(We[:3], chain.constraint_jacobian(q, task))
        assert np.allclose(We[3:], fd, atol=1e-7)


def test_resolved_rates_move_the_tip_and_stay_optimal(cost, optimum):
    task, goal, sol = optimum
    v_dot = np.array([0.1, -0.05, 0.2])
    q_dot = rd.resolve_rates(sol.q, v_dot, task, cost)
    assert np.allclose(chain.constraint_jacobian(sol.q, task) @ q_dot, v_dot, atol=1e-12)
    # N stays 0 to first order along q̇ (differences of N, not the analytic ∂N/∂q)
    h = 1e-5
    dN = (rd.optimality_residual(sol.q + h * q_dot, task, cost)
          - rd.optimality_residual(sol.q - h * q_dot, task, cost)) / (2 * h)
    assert np.max(np.abs(dN)) < 1e-7
    # whereas the minimum-norm rates leave the manifold
    q_pinv = np.linalg.pinv(chain.constraint_jacobian(sol.q, task)) @ v_dot
    dN_pinv = (rd.optimality_residual(sol.q + h * q_pinv, task, cost)
               - rd.optimality_residual(sol.q - h * q_pinv, task, cost)) / (2 * h)
    assert np.max(np.abs(dN_pinv)) > 1e-3


def test_integrated_rates_follow_the_optimal_manifold(cost, optimum):
    task, goal, sol = optimum
    delta = np.array([0.06, 0.04, -0.05])      # the goal moves by delta in 1 s
    ivp = scipy.integrate.solve_ivp(lambda t, q: rd.resolve_rates(q, delta, task, cost),
                                    (0.0, 1.0), sol.q, method="DOP853",
                                    rtol=1e-11, atol=1e-12, dense_output=True)
    assert ivp.status == 0
    for t in (0.5, 1.0):
        q = ivp.sol(t)
        assert np.max(np.abs(rd.optimality_residual(q, task, cost))) < 1e-7
        assert np.allclose(chain.constraints(q, task), goal + t * delta, atol=1e-9)
    end = rd.solve_configuration(goal + delta, task, cost, q0=sol.q)
    assert end.status == "ok"
    assert np.max(np.abs(ivp.y[:, -1] - end.q)) < 1e-7


def test_fine_correction_is_a_second_order_step(cost, optimum):
    task, goal, sol = optimum
    direction = np.array([1.0, -2.0, 1.5]) / np.sqrt(7.25)

    def error_after_one_step(size):
        target = goal + size * direction
        dq = rd.fine_correction(sol.q, target - goal, task, cost)
        return np.linalg.norm(chain.constraints(sol.q + dq, task) - target)

    e1, e2 = error_after_one_step(4e-3), error_after_one_step(2e-3)
    assert e1 < 4e-3 * 1e-2
    assert 3.0 < e1 / e2 < 5.0      # the error is quadratic in the correction


def test_iterated_fine_positioning_converges(cost, optimum):
    """Chapter 6: δv = v − v̂, δq = W_e⁻¹[δv; 0], q ← q + δq, iterated."""
    task, goal, sol = optimum
    target = goal + np.array([0.01, 0.005, -0.008])
    q = sol.q.copy()
    errors = []
    for _ in range(5):
        dv = target - chain.constraints(q, task)
        errors.append(np.linalg.norm(dv))
        q = q + rd.fine_correction(q, dv, task, cost)
    assert np.linalg.norm(chain.constraints(q, task) - target) < 1e-12
    assert errors[2] < errors[1] ** 2 * 1e3   # quadratic convergence
    # the configuration stays near-optimal (only first-order drift of N is corrected)
    assert np.max(np.abs(rd.optimality_residual(q, task, cost))) < 1e-3


def test_singular_partition_raises(cost):
    task = Task()
    # at home the three length columns of J are all k: W₁ from them is singular
    with pytest.raises(ParameterError) as info:
        rd.extended_jacobian(cost.home, task, cost, partition=(2, 5, 8))
    assert info.value.parameter == "q"


# --------------------------------------------------------------------------- validation

@pytest.mark.parametrize("call, parameter", [
    (lambda c: rd.solve_configuration([0, 0], Task(), c), "goal"),
    (lambda c: rd.solve_configuration([0, 0, np.nan], Task(), c), "goal"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), c, method="newton"), "method"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), c, q0=np.zeros(9)), "q0"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), c, tol=0.0), "tol"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), c, max_iterations=0),
     "max_iterations"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), c, method="scipy",
                                      scipy_method="BFGS"), "scipy_method"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], "xyz", c), "task"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(modules=3), c), "cost"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), object()), "cost"),
    (lambda c: rd.solve_configuration([0, 0, 1.8], Task(), c, geometry="II"), "geometry"),
    (lambda c: rd.solve_within_limits([0, 0, 1.8], Task(), c, gamma=1.0), "gamma"),
    (lambda c: rd.solve_within_limits([0, 0, 1.8], Task(), c, r_p=-1.0), "r_p"),
    (lambda c: rd.solve_within_limits([0, 0, 1.8], Task(), c, margin=0.1), "margin"),
    (lambda c: rd.solve_within_limits([0, 0, 1.8], Task(), c, geometry=None), "geometry"),
    (lambda c: rd.resolve_rates(c.home, [0, 0], Task(), c), "v_dot"),
    (lambda c: rd.fine_correction(c.home, [0, 0, 0, 1], Task(), c), "delta_v"),
    (lambda c: rd.extended_jacobian(c.home, Task(), c, partition=(0, 1)), "partition"),
    (lambda c: rd.extended_jacobian(c.home, Task(), c, partition=(0, 1, 12)), "partition"),
    (lambda c: rd.optimality_residual(np.zeros(5), Task(), c), "q"),
    (lambda c: rd.QuadraticCost(weights=-np.ones(12)), "weights"),
    (lambda c: rd.QuadraticCost(weights=np.ones(7)), "weights"),
    (lambda c: rd.QuadraticCost(home=np.ones(12), weights=np.ones(9)), "home"),
    (lambda c: rd.QuadraticCost(modules=0), "modules"),
])
def test_bad_arguments_raise_parameter_error(cost, call, parameter):
    with pytest.raises(ParameterError) as info:
        call(cost)
    assert info.value.parameter == parameter
