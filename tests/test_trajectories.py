"""systems.common.trajectories: the straight Cartesian line, its time laws and the block."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from systems.common.kinematics import orientation_error
from systems.common.kinematics import pose_from_vector, pose_vector
from systems.common.trajectories import (
    TIME_LAWS,
    CartesianLine,
    line_acceleration,
    line_pose,
    line_twist,
    time_law,
    trapezoid_accel_fraction,
)
from systems.common.validation import ParameterError

X0 = RigidTransform(RollPitchYaw(0.1, -0.4, 0.3), [0.4, -0.1, 0.6])
X1 = RigidTransform(RollPitchYaw(-0.5, 0.2, 1.4), [0.1, 0.5, 0.3])


def _rotation_rate(R_plus, R_minus, h):
    """ω ≈ log(R(t+h) R(t−h)ᵀ) / 2h (world frame)."""
    return orientation_error(R_plus, R_minus, "angle_axis") / (2 * h)


def _poses():
    angles = st.floats(-3.0, 3.0)
    coords = st.floats(-1.0, 1.0)
    return st.builds(
        lambda r, p, y, a, b, c: RigidTransform(RollPitchYaw(r, p, y), [a, b, c]),
        angles, angles, angles, coords, coords, coords)


# ------------------------------------------------------------------ pure functions


def test_endpoints_are_exact():
    assert line_pose(X0, X1, 0.0).IsExactlyEqualTo(X0)
    assert line_pose(X0, X1, 1.0).IsExactlyEqualTo(X1)
    line = CartesianLine(X0, X1, duration=2.0, start_time=0.5)
    assert line.pose(0.0).IsExactlyEqualTo(X0)
    assert line.pose(0.5).IsExactlyEqualTo(X0)
    assert line.pose(2.5).IsExactlyEqualTo(X1)
    assert line.pose(10.0).IsExactlyEqualTo(X1)


def test_near_endpoints_pose_is_continuous():
    for s, X in ((1e-12, X0), (1.0 - 1e-12, X1)):
        assert line_pose(X0, X1, s).IsNearlyEqualTo(X, 1e-10)


def test_position_is_linear_and_rotation_is_slerp():
    for s in (0.25, 0.5, 0.8):
        X = line_pose(X0, X1, s)
        p = (1 - s) * X0.translation() + s * X1.translation()
        np.testing.assert_allclose(X.translation(), p, atol=1e-15)
        q = X0.rotation().ToQuaternion().slerp(s, X1.rotation().ToQuaternion())
        np.testing.assert_allclose(X.rotation().matrix(), RotationMatrix(q).matrix(),
                                   atol=1e-12)


def test_no_rotation_line_keeps_orientation():
    Xa = RigidTransform(RollPitchYaw(0.2, 0.3, 0.4), [0, 0, 0])
    Xb = RigidTransform(Xa.rotation(), [1, 2, 3])
    for s in (0.3, 0.7):
        np.testing.assert_allclose(line_pose(Xa, Xb, s).rotation().matrix(),
                                   Xa.rotation().matrix(), atol=1e-15)
    np.testing.assert_allclose(line_twist(Xa, Xb, 0.5, 2.0), [0, 0, 0, 2, 4, 6])


@settings(max_examples=40, deadline=None)
@given(_poses(), _poses(), st.floats(0.05, 0.95), st.floats(-3.0, 3.0))
def test_twist_is_the_derivative_of_the_pose(Xa, Xb, s, sdot):
    """ω from R(s+h)R(s−h)ᵀ and v from the central difference of p, with ds = ṡ dt."""
    h = 1e-6
    dt = h / sdot if abs(sdot) > 1e-3 else None
    V = line_twist(Xa, Xb, s, sdot)
    if dt is None:
        np.testing.assert_allclose(V, line_twist(Xa, Xb, s, 1.0) * sdot, atol=1e-15)
        return
    Xp, Xm = line_pose(Xa, Xb, s + h), line_pose(Xa, Xb, s - h)
    w = _rotation_rate(Xp.rotation(), Xm.rotation(), dt)
    v = (Xp.translation() - Xm.translation()) / (2 * dt)
    np.testing.assert_allclose(V, np.concatenate([w, v]), atol=1e-6 * max(1.0, abs(sdot)))


def test_acceleration_is_the_derivative_of_the_twist():
    line = CartesianLine(X0, X1, duration=1.5, start_time=0.2)
    h = 1e-6
    for t in (0.3, 0.6, 0.95, 1.5):
        a = line.evaluate(t)[18:]
        d = (line.evaluate(t + h)[12:18] - line.evaluate(t - h)[12:18]) / (2 * h)
        np.testing.assert_allclose(a, d, atol=1e-6)
        s, sdot, sddot = line.path_parameter(t)
        np.testing.assert_allclose(a, line_acceleration(X0, X1, s, sdot, sddot), atol=1e-15)


# ------------------------------------------------------------------ time laws


def test_quintic_boundary_conditions():
    T, t0 = 2.0, 0.5
    assert time_law("quintic", t0, t0, T) == (0.0, 0.0, 0.0)
    assert time_law("quintic", t0 + T, t0, T) == (1.0, 0.0, 0.0)
    for eps in (1e-6, 1e-4):
        s, sd, sdd = time_law("quintic", t0 + eps, t0, T)
        assert s < 1e-10 and sd < 1e-6 and abs(sdd) < 1e-3
        s, sd, sdd = time_law("quintic", t0 + T - eps, t0, T)
        assert 1 - s < 1e-10 and sd < 1e-6 and abs(sdd) < 1e-3
    s, sd, sdd = time_law("quintic", t0 + T / 2, t0, T)
    assert s == pytest.approx(0.5) and sd == pytest.approx(15 / (8 * T)) and sdd == pytest.approx(0)
    # velocity and acceleration are the derivatives of s and ṡ
    h = 1e-6
    for t in np.linspace(t0 + 0.1, t0 + T - 0.1, 7):
        s_p, sd_p, _ = time_law("quintic", t + h, t0, T)
        s_m, sd_m, _ = time_law("quintic", t - h, t0, T)
        _, sd, sdd = time_law("quintic", t, t0, T)
        assert sd == pytest.approx((s_p - s_m) / (2 * h), abs=1e-8)
        assert sdd == pytest.approx((sd_p - sd_m) / (2 * h), abs=1e-6)
    # held before and after, monotone in between
    assert time_law("quintic", -5.0, t0, T) == (0.0, 0.0, 0.0)
    assert time_law("quintic", 99.0, t0, T) == (1.0, 0.0, 0.0)
    values = [time_law("quintic", t, t0, T)[0] for t in np.linspace(t0, t0 + T, 101)]
    assert np.all(np.diff(values) > 0)


def test_linear_time_law():
    assert time_law("linear", 0.75, 0.5, 1.0) == (0.25, 1.0, 0.0)
    assert time_law("linear", 0.4, 0.5, 1.0) == (0.0, 0.0, 0.0)
    assert time_law("linear", 1.6, 0.5, 1.0) == (1.0, 0.0, 0.0)
    assert set(TIME_LAWS) == {"quintic", "linear", "trapezoidal"}


# Sciavicco & Siciliano's path: (0.5598, −0.15) → (0.8, −0.2) m, in 3 s at 0.12 m/s.
PAPER_LENGTH = float(np.hypot(0.8 - 0.5598, -0.2 + 0.15))


def test_trapezoid_accel_fraction_of_the_paper_path():
    assert PAPER_LENGTH == pytest.approx(0.24535, abs=1e-5)
    f = trapezoid_accel_fraction(PAPER_LENGTH, 3.0, 0.12)
    assert f * 3.0 == pytest.approx(0.9554, abs=1e-4)  # acceleration time (s)
    # the profile covers the length: v_max (T − t_a) = L
    assert 0.12 * (3.0 - f * 3.0) == pytest.approx(PAPER_LENGTH, rel=1e-12)
    assert trapezoid_accel_fraction(1.0, 2.0, 1.0) == 0.5  # triangular at v T = 2 L


@pytest.mark.parametrize("f", [0.1, 0.31847, 0.5])
def test_trapezoidal_time_law(f):
    T, t0 = 3.0, 0.25
    assert time_law("trapezoidal", t0, t0, T, f) == (0.0, 0.0, 0.0)
    assert time_law("trapezoidal", t0 + T, t0, T, f) == (1.0, 0.0, 0.0)
    assert time_law("trapezoidal", t0 - 1.0, t0, T, f) == (0.0, 0.0, 0.0)
    assert time_law("trapezoidal", t0 + T + 1.0, t0, T, f) == (1.0, 0.0, 0.0)
    t = np.linspace(t0, t0 + T, 30001)
    s, sd, sdd = np.array([time_law("trapezoidal", ti, t0, T, f) for ti in t]).T
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0.0)
    peak = 1.0 / ((1.0 - f) * T)
    assert sd.max() == pytest.approx(peak, rel=1e-12)
    # ṡ continuous (no jump bigger than one step of the acceleration), s continuous
    dt = t[1] - t[0]
    acc = peak / (f * T)
    assert np.abs(np.diff(sd)).max() <= acc * dt * (1 + 1e-9)
    assert np.abs(np.diff(s)).max() <= peak * dt * (1 + 1e-9)
    # phases: +acc on [0, fT), 0 on [fT, (1−f)T], −acc after, of the right lengths
    tau = (t - t0) / T
    inside = (tau > 0) & (tau < 1)
    assert np.all(np.isclose(sdd[inside & (tau < f - 1e-9)], acc, rtol=1e-12))
    assert np.all(sdd[inside & (tau > f + 1e-9) & (tau < 1 - f - 1e-9)] == 0.0)
    assert np.all(np.isclose(sdd[inside & (tau > 1 - f + 1e-9)], -acc, rtol=1e-12))
    accelerating = t[inside & (sdd > 0)]
    decelerating = t[inside & (sdd < 0)]
    assert accelerating.max() - t0 == pytest.approx(f * T, abs=2 * dt)
    assert t0 + T - decelerating.min() == pytest.approx(f * T, abs=2 * dt)
    assert np.all(sd[inside & (sdd == 0.0)] == pytest.approx(peak, rel=1e-12))
    # ṡ and s̈ are the derivatives of s and ṡ away from the phase switches
    h = 1e-6
    interior = [0.5 * f, 1 - 0.5 * f] + ([0.5, f + 0.01, 1 - f - 0.01] if f < 0.45 else [])
    for tt in t0 + T * np.array(interior):
        s_p, sd_p, _ = time_law("trapezoidal", tt + h, t0, T, f)
        s_m, sd_m, _ = time_law("trapezoidal", tt - h, t0, T, f)
        _, sdv, sddv = time_law("trapezoidal", tt, t0, T, f)
        assert sdv == pytest.approx((s_p - s_m) / (2 * h), abs=1e-8)
        assert sddv == pytest.approx((sd_p - sd_m) / (2 * h), abs=1e-5)
    # symmetric: s(T − t) = 1 − s(t)
    np.testing.assert_allclose(s[::-1], 1.0 - s, atol=1e-14)


def test_trapezoidal_line_of_the_paper():
    X_a = RigidTransform([0.5598, -0.15, 0.0])
    X_b = RigidTransform([0.8, -0.2, 0.0])
    f = trapezoid_accel_fraction(PAPER_LENGTH, 3.0, 0.12)
    line = CartesianLine(X_a, X_b, 3.0, time_law="trapezoidal", accel_fraction=f)
    assert line.accel_fraction == f
    assert line.max_speed() == pytest.approx(0.12, rel=1e-12)
    peak_sdot = max(line.path_parameter(t)[1] for t in np.linspace(0, 3, 3001))
    assert peak_sdot == pytest.approx(0.12 / PAPER_LENGTH, rel=1e-12)  # ṡ_max = v_max / L
    speeds = [np.linalg.norm(line.evaluate(t)[15:18]) for t in np.linspace(0, 3, 3001)]
    assert max(speeds) == pytest.approx(0.12, rel=1e-12)
    np.testing.assert_allclose(line.evaluate(1.5)[15:18] / 0.12,
                               (X_b.translation() - X_a.translation()) / PAPER_LENGTH)
    assert line.pose(3.0).IsExactlyEqualTo(X_b)
    # the default fraction is 1/3
    assert CartesianLine(X_a, X_b, 3.0, time_law="trapezoidal").accel_fraction == 1 / 3


# ------------------------------------------------------------------ the block


@pytest.mark.parametrize("law", TIME_LAWS)
def test_block_outputs_match_the_functions(law):
    f = {"trapezoidal": 0.3}.get(law)
    line = CartesianLine(X0, X1, duration=2.0, start_time=0.25, time_law=law,
                         accel_fraction=f)
    context = line.CreateDefaultContext()
    for t in (0.0, 0.25, 0.7, 1.25, 2.0, 2.25, 3.0):
        context.SetTime(t)
        s, sdot, sddot = time_law(law, t, 0.25, 2.0, f)
        pose = line.GetOutputPort("desired_pose").Eval(context)
        np.testing.assert_array_equal(pose, pose_vector(line_pose(X0, X1, s)))
        np.testing.assert_array_equal(line.GetOutputPort("desired_twist").Eval(context),
                                      line_twist(X0, X1, s, sdot))
        np.testing.assert_array_equal(line.GetOutputPort("desired_acceleration").Eval(context),
                                      line_acceleration(X0, X1, s, sdot, sddot))
    assert line.end_time == 2.25


def test_block_twist_is_the_time_derivative_of_its_pose():
    line = CartesianLine(X0, X1, duration=1.0)
    context = line.CreateDefaultContext()
    h = 1e-6

    def pose_at(t):
        context.SetTime(t)
        return pose_from_vector(line.GetOutputPort("desired_pose").Eval(context).copy())

    for t in (0.1, 0.5, 0.9):
        (pp, Rp), (pm, Rm) = pose_at(t + h), pose_at(t - h)
        context.SetTime(t)
        V = line.GetOutputPort("desired_twist").Eval(context)
        np.testing.assert_allclose(V[:3], _rotation_rate(Rp, Rm, h), atol=1e-7)
        np.testing.assert_allclose(V[3:], (pp - pm) / (2 * h), atol=1e-7)
    peak = max(np.linalg.norm(line.evaluate(t)[12:18]) for t in np.linspace(0, 1, 201))
    assert peak == pytest.approx(line.max_speed(), rel=1e-9)


def test_block_ports():
    line = CartesianLine(X0, X1, duration=1.0)
    assert line.num_input_ports() == 0
    sizes = {line.get_output_port(i).get_name(): line.get_output_port(i).size()
             for i in range(line.num_output_ports())}
    assert sizes == {"desired_pose": 12, "desired_twist": 6, "desired_acceleration": 6}


# ------------------------------------------------------------------ bad parameters


@pytest.mark.parametrize("kwargs, parameter", [
    (dict(duration=0.0), "duration"),
    (dict(duration=-1.0), "duration"),
    (dict(duration=float("nan")), "duration"),
    (dict(duration="long"), "duration"),
    (dict(start_time=float("inf")), "start_time"),
    (dict(start_time="now"), "start_time"),
    (dict(time_law="cubic"), "time_law"),
    (dict(time_law="trapezoidal", accel_fraction=0.0), "accel_fraction"),
    (dict(time_law="trapezoidal", accel_fraction=0.6), "accel_fraction"),
    (dict(time_law="trapezoidal", accel_fraction="some"), "accel_fraction"),
    (dict(time_law="quintic", accel_fraction=0.3), "accel_fraction"),
    (dict(X_0=np.eye(4)), "X_0"),
    (dict(X_1="there"), "X_1"),
])
def test_bad_parameters_raise(kwargs, parameter):
    args = dict(X_0=X0, X_1=X1, duration=1.0)
    args.update(kwargs)
    with pytest.raises(ParameterError) as info:
        CartesianLine(**args)
    assert info.value.parameter == parameter


def test_bad_function_arguments_raise():
    for s in (-0.1, 1.1, "half"):
        with pytest.raises(ParameterError) as info:
            line_pose(X0, X1, s)
        assert info.value.parameter == "s"
    with pytest.raises(ParameterError) as info:
        line_twist(None, X1, 0.5, 1.0)
    assert info.value.parameter == "X0"
    with pytest.raises(ParameterError) as info:
        time_law("cubic", 0.0)
    assert info.value.parameter == "time_law"
    with pytest.raises(ParameterError) as info:
        time_law("linear", 0.0, duration=0.0)
    assert info.value.parameter == "duration"
    with pytest.raises(ParameterError) as info:
        time_law("trapezoidal", 0.0, accel_fraction=float("nan"))
    assert info.value.parameter == "accel_fraction"
    for length, duration, speed, parameter in (
            (PAPER_LENGTH, 3.0, 0.08, "peak_speed"),   # v T < L: cannot cover it
            (PAPER_LENGTH, 3.0, PAPER_LENGTH / 3.0, "peak_speed"),  # v T = L: linear
            (PAPER_LENGTH, 3.0, 0.2, "peak_speed"),    # v T > 2 L: never reached
            (0.0, 3.0, 0.12, "length"), (PAPER_LENGTH, -1.0, 0.12, "duration"),
            (PAPER_LENGTH, 3.0, 0.0, "peak_speed")):
        with pytest.raises(ParameterError) as info:
            trapezoid_accel_fraction(length, duration, speed)
        assert info.value.parameter == parameter
