"""diagrams.testing: each assertion passes on a good result and fails, clearly, on a bad one."""

import numpy as np
import pytest

from diagrams.analysis import Linearization, linearize, lyapunov
from diagrams.simulation import Result, Signal, simulate
from diagrams.testing import (
    SimulationAssertionError,
    assert_converges,
    assert_lyapunov_decreasing,
    assert_lyapunov_decreasing_along,
    assert_no_spike,
    assert_ok,
    assert_stable_linearization,
    assert_within_limits,
    get_signal,
    select_columns,
)

T = np.linspace(0.0, 2.0, 201)  # 0.01 s steps


def make_result(status="ok", state=None, **signals):
    return Result(signals={k: Signal(T if v.shape[0] == T.size else np.arange(len(v)) * 0.01, v)
                           for k, v in signals.items()},
                  status=status, duration_s=2.0, end_time_s=2.0, wall_time_s=0.0, state=state)


def converging():
    """Three columns tending to (1, -2, 0.5) as e^(-5t): error 3e-5 × initial at t = 2 s."""
    target = np.array([1.0, -2.0, 0.5])
    start = np.array([0.0, 0.0, 0.0])
    data = target + (start - target) * np.exp(-5 * T)[:, None]
    return make_result(state=None, x=data), target


# --- selection helpers --------------------------------------------------------------------


def test_unknown_logger_lists_available_ones():
    result, _ = converging()
    with pytest.raises(KeyError, match=r"no logger named 'nope'.*\['x'\]"):
        get_signal(result, "nope")
    with pytest.raises(KeyError, match="available loggers"):
        assert_no_spike(result, 1.0, signal="nope")


def test_column_selection():
    assert list(select_columns(4)) == [0, 1, 2, 3]
    assert list(select_columns(4, 2)) == [2]
    assert list(select_columns(4, [-1, 0])) == [3, 0]
    assert list(select_columns(4, slice(2, None))) == [2, 3]
    with pytest.raises(ValueError, match="index 4 out of range.*4 columns"):
        select_columns(4, [0, 4])
    with pytest.raises(ValueError, match="integer column indices"):
        select_columns(4, [0.5])
    with pytest.raises(ValueError, match="empty"):
        select_columns(4, slice(3, 1))


def test_bad_arguments_are_not_assertion_errors():
    result, target = converging()
    with pytest.raises(ValueError, match="target: expected a scalar or 3 values"):
        assert_converges(result, [1.0, 2.0], 1e-3, signal="x")
    with pytest.raises(ValueError, match="names: expected 2 names"):
        assert_within_limits(result, -5, 5, signal="x", columns=[0, 1], names=["a"])
    with pytest.raises(ValueError, match="tol: expected finite tolerances > 0"):
        assert_converges(result, target, 0.0, signal="x")


# --- assert_ok -------------------------------------------------------------------------------


def test_assert_ok():
    result, _ = converging()
    assert_ok(result)
    bad = make_result(status="diverged: non-finite state at t=1.2340 s", x=np.zeros((10, 1)))
    with pytest.raises(AssertionError, match=r"status 'diverged: non-finite state at t=1\.2340"):
        assert_ok(bad)
    assert issubclass(SimulationAssertionError, AssertionError)


# --- assert_converges ------------------------------------------------------------------------


def test_converges_passes_on_exponential_signal():
    result, target = converging()
    assert_converges(result, target, 1e-3, signal="x")
    # e^(-5t) * 2 < 1e-2 from t ≈ 1.06 s on
    assert_converges(result, target, 1e-2, within_s=1.2, signal="x")
    assert_converges(result, target[1], 1e-2, within_s=1.2, signal="x", columns=1)
    assert_converges(result, target, [1e-2, 2e-2, 1e-2], within_s=1.2, signal="x")


def test_converges_fails_naming_worst_column_value_target_and_time():
    result, target = converging()
    # column 1 (initial error 2) is within 1e-2 only from 1.06 s on (2 e^(-5t) = 1e-2 at 1.0597 s)
    with pytest.raises(AssertionError) as info:
        assert_converges(result, target, 1e-2, within_s=0.8, signal="x")
    msg = str(info.value)
    assert "from t=0.8 s on" in msg
    assert "column 1 is -1.9895 at t=1.0500 s" in msg  # -2 + 2 e^-5.25
    assert "target -2 ± 0.01" in msg
    assert "last outside the tolerance at t=1.0500 s" in msg
    assert "stays within the tolerance only from t=1.0600 s" in msg
    assert_converges(result, target, 1e-2, within_s=1.06, signal="x")
    # a target it never reaches
    with pytest.raises(AssertionError, match=r"by the end \(t=2\.0000 s\).*column 0 is 0\.99995"
                                             r".* target 1\.5 ± 0\.001.*final sample"):
        assert_converges(result, [1.5, -2.0, 0.5], 1e-3, signal="x")


def test_converges_checks_the_window_is_reached_and_the_run_finished():
    result, target = converging()
    with pytest.raises(AssertionError, match=r"samples end at t=2\.0000 s"):
        assert_converges(result, target, 1e-2, within_s=3.0, signal="x")
    stopped = make_result(status="bound: |state| = 2e6 exceeded 1e6 at t=1.0000 s",
                          x=result["x"].data)
    with pytest.raises(AssertionError, match="the run did not finish.*bound:"):
        assert_converges(stopped, target, 1e-2, signal="x")


# --- assert_within_limits / assert_no_spike --------------------------------------------------


def spiky():
    """Four smooth columns, |x| <= 0.5, and a spike of 3.0 in column 2 at t = 0.7 s."""
    data = 0.5 * np.sin(np.outer(T, [1.0, 2.0, 3.0, 4.0]))
    data[70, 2] = 3.0
    assert T[70] == pytest.approx(0.7)
    return make_result(x=data)


def test_within_limits():
    result = spiky()
    assert_within_limits(result, -0.5, 0.5, signal="x", columns=[0, 1, 3])
    assert_within_limits(result, lower=-1.0, signal="x")  # no upper limit
    with pytest.raises(AssertionError) as info:
        assert_within_limits(result, [-1, -1, -1, -1], [1, 1, 2.5, 1], signal="x",
                             names=["base", "shoulder", "elbow", "wrist"])
    msg = str(info.value)
    assert "first at t=0.7000 s, 'elbow' (column 2) is 3, above the upper limit 2.5" in msg
    assert "1 of 201 samples violate" in msg
    # lower-limit violation, unnamed: 0.5 sin(4t) < -0.1 first, for 4t > π + asin(0.2)
    with pytest.raises(AssertionError, match=r"t=0\.8400 s, column 3 is -0\.\d+, below the "
                                             r"lower limit -0\.1"):
        assert_within_limits(result, -0.1, None, signal="x")


def test_no_spike():
    result = spiky()
    assert_no_spike(result, 3.0, signal="x")
    assert_no_spike(result, 0.5, signal="x", columns=[0, 1, 3])
    with pytest.raises(AssertionError, match=r"at t=0\.7000 s column 2 is 3, \|value\| above "
                                             r"the limit 1.*peak 3 in column 2 at t=0\.7000 s"):
        assert_no_spike(result, 1.0, signal="x")


def test_non_finite_values_are_violations():
    data = np.zeros((T.size, 2))
    data[150, 1] = np.nan
    result = make_result(x=data)
    with pytest.raises(AssertionError, match=r"t=1\.5000 s, column 1 is not finite"):
        assert_within_limits(result, -1, 1, signal="x")
    with pytest.raises(AssertionError, match=r"t=1\.5000 s column 1 is nan"):
        assert_no_spike(result, 1.0, signal="x")


# --- Lyapunov --------------------------------------------------------------------------------


def test_lyapunov_decreasing():
    V = np.exp(-3 * T)
    assert_lyapunov_decreasing(T, V)
    bumped = V.copy()
    bumped[121:] += 0.01  # V increases at t = 1.21 s (from the 1.20 s sample)
    with pytest.raises(AssertionError, match=r"V increased .*at t=1\.2100 s: from 0\.0273237 at "
                                             r"t=1\.2000 s to .*, by 0\.009\d+"):
        assert_lyapunov_decreasing(T, bumped)
    # the increase happens where V < 0.05: allowed with that bound
    assert_lyapunov_decreasing(T, bumped, bound=0.05)
    with pytest.raises(AssertionError, match=r"outside the bound V <= 0\.02 at t=1\.2100 s"):
        assert_lyapunov_decreasing(T, bumped, bound=0.02)
    # noise below the tolerance passes
    assert_lyapunov_decreasing(T, V + 1e-11 * np.sin(100 * T))
    with pytest.raises(ValueError, match="equal length"):
        assert_lyapunov_decreasing(T[:-1], V)


def test_lyapunov_along_recorded_state():
    A = np.array([[0.0, 1.0], [-4.0, -1.0]])
    lyap = lyapunov(A)
    # x(t) of the stable system, sampled finely: V = xᵀPx decreases
    from scipy.linalg import expm

    x = np.array([expm(A * t) @ [1.0, 0.0] for t in T])
    good = make_result(x=x, state=Signal(T, x))
    assert_lyapunov_decreasing_along(good, lyap)
    # the time-reversed trajectory: V increases from the start
    reversed_ = make_result(x=x, state=Signal(T, x[::-1].copy()))
    with pytest.raises(AssertionError, match=r"V increased .*at t=0\.0100 s"):
        assert_lyapunov_decreasing_along(reversed_, lyap)
    with pytest.raises(ValueError, match=r"simulate\(\.\.\., record_state_period>0\)"):
        assert_lyapunov_decreasing_along(make_result(x=x), lyap)
    with pytest.raises(ValueError, match="P is 2x2 but the recorded state has 3"):
        assert_lyapunov_decreasing_along(make_result(x=x, state=Signal(T, np.zeros((T.size, 3)))),
                                         lyap)


# --- linearisation ---------------------------------------------------------------------------


def test_unstable_linearization_lists_the_eigenvalue():
    lin = Linearization(A=np.diag([1.0, -1.0]), x0=np.zeros(2), method="test")
    with pytest.raises(AssertionError, match=r"method 'test'.*1 of 2 eigenvalues .*: \[1\]"):
        assert_stable_linearization(lin)
    assert_stable_linearization(Linearization(A=-np.eye(2), x0=np.zeros(2), method="test"))
    with pytest.raises(AssertionError, match=r"margin 2.*>= -2: \[-1, -1\]"):
        assert_stable_linearization(-np.eye(2), margin=2.0)
    with pytest.raises(AssertionError, match=r"\[0\+2j, 0-2j\]"):
        assert_stable_linearization(np.array([[0.0, 2.0], [-2.0, 0.0]]))


# --- one real simulation: planar two-link arm, joint PD + gravity ----------------------------

Q_D = np.array([0.6, -0.4])
K_P = np.diag([100.0, 100.0])
K_D = np.diag([20.0, 20.0])


@pytest.fixture(scope="module")
def two_link():
    from diagrams.experiments.joint_pd import build_joint_pd_loop
    from systems.joint_pd.blocks import PdGravityParams
    from diagrams.robots import RobotSource

    built = build_joint_pd_loop(RobotSource(name="planar_2link"),
                                PdGravityParams(K_P=K_P, K_D=K_D, period=0.0), Q_D, [0.0, 0.0])
    return built, simulate(built.diagram, 2.0, built.context())


def test_real_pd_loop_converges(two_link):
    built, result = two_link
    assert_ok(result)
    nq = built.plant.num_positions()
    assert_converges(result, Q_D, 1e-3, within_s=1.5, columns=range(nq),
                     names=["shoulder", "elbow"])
    assert_converges(result, 0.0, 1e-2, within_s=1.5, columns=slice(nq, None))
    assert_within_limits(result, [-0.1, -0.5], [0.7, 0.1], columns=[0, 1])
    assert_no_spike(result, 10.0, columns=slice(nq, None))


def test_real_pd_loop_fails_unreachable_or_too_tight(two_link):
    built, result = two_link
    # the slow pole (≈ -5 /s) leaves ~1e-3 rad at 0.5 s: not within 1e-4 rad there
    with pytest.raises(AssertionError, match=r"does not converge from t=0\.5 s on: 'elbow' "
                                             r"\(column 1\) is .* target -0\.4 ± 0\.0001"):
        assert_converges(result, Q_D, 1e-4, within_s=0.5, columns=[0, 1],
                         names=["shoulder", "elbow"])
    # a target other than the commanded one is not reached by the end
    with pytest.raises(AssertionError, match=r"by the end \(t=2\.0000 s\): column 0 is 0\.\d+ "
                                             r"at t=2\.0000 s, target 1\.2"):
        assert_converges(result, [1.2, -0.4], 1e-3, columns=[0, 1])
    with pytest.raises(AssertionError, match=r"'shoulder' \(column 0\) is 0\.\d+, above the upper "
                                             r"limit 0\.3"):
        assert_within_limits(result, -1.0, 0.3, columns=[0, 1], names=["shoulder", "elbow"])


def test_real_pd_loop_linearization_is_stable(two_link):
    built, _ = two_link
    lin = linearize(built.diagram, built.context(np.concatenate([Q_D, np.zeros(2)])))
    assert_stable_linearization(lin)
    assert_stable_linearization(lin, margin=1.0)
    with pytest.raises(AssertionError, match="not stable with margin 100"):
        assert_stable_linearization(lin, margin=100.0)
