"""systems.common.validation: every check accepts what it documents and raises ParameterError
naming the parameter (``exc.parameter``) for anything else."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from systems.adaptive_control.blocks import ADAPTATIONS, COORDINATES, OUTPUTS
from systems.resolved_acceleration.damping import DAMPING_SCHEDULES
from systems.adaptive_control.dc_motor import (
    ACTUATOR_MODELS,
    DcMotor,
    DcMotorParameters,
    DcMotorSimplified,
    motor_block,
)
from systems.common.kinematics import ORIENTATION_ERRORS, TASK_ROWS, task_rows
from systems.resolved_acceleration.kernels import METHODS
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    as_square_matrix,
    one_of,
    positive,
    symmetric_positive_definite,
)


def _raises(parameter, match, call, *args, **kwargs):
    with pytest.raises(ParameterError, match=match) as info:
        call(*args, **kwargs)
    assert info.value.parameter == parameter
    assert str(info.value) == f"{parameter}: {info.value.detail}"
    return info.value


# --------------------------------------------------------------- the exception


def test_parameter_error_carries_the_parameter_and_the_detail():
    exc = ParameterError("R_gains[1]", "expected a symmetric matrix")
    assert isinstance(exc, ValueError)
    assert exc.parameter == "R_gains[1]"
    assert exc.detail == "expected a symmetric matrix"
    assert str(exc) == "R_gains[1]: expected a symmetric matrix"
    copy = pickle.loads(pickle.dumps(exc))
    assert type(copy) is ParameterError
    assert (copy.parameter, copy.detail, str(copy)) == (exc.parameter, exc.detail, str(exc))


# --------------------------------------------------------------- as_finite_vector


def test_as_finite_vector_accepts_numbers_and_checks_the_size():
    np.testing.assert_array_equal(as_finite_vector("x", [1, 2, 3]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(as_finite_vector("x", 4.0), [4.0])
    np.testing.assert_array_equal(as_finite_vector("x", [[1.0, 2.0]], 2), [1.0, 2.0])
    assert as_finite_vector("x", (1, 2)).dtype == float


def test_as_finite_vector_rejects_with_the_parameter_name():
    _raises("q0", r"^q0: expected 3 values, got 2$", as_finite_vector, "q0", [1.0, 2.0], 3)
    _raises("motor.R", r"^motor\.R: expected finite values, got \[1\.0, nan\]$",
            as_finite_vector, "motor.R", [1.0, np.nan])
    _raises("x", "expected finite values", as_finite_vector, "x", [np.inf])
    _raises("x", r"^x: expected a vector of numbers, got 'abc'$", as_finite_vector, "x", "abc")
    _raises("x", "expected a vector of numbers", as_finite_vector, "x", [1.0, [2.0, 3.0]])


# --------------------------------------------------------------- as_square_matrix


def test_as_square_matrix_scalar_vector_and_matrix():
    np.testing.assert_array_equal(as_square_matrix("K", 3.0, 2), 3.0 * np.eye(2))
    np.testing.assert_array_equal(as_square_matrix("K", [1.0, 2.0, 3.0], 3),
                                  np.diag([1.0, 2.0, 3.0]))
    M = [[1.0, 2.0], [3.0, 4.0]]  # not symmetric: fine for a plain square matrix
    np.testing.assert_array_equal(as_square_matrix("K", M, 2), M)


def test_as_square_matrix_rejects_with_the_parameter_name():
    _raises("K_P", r"^K_P: expected 3 diagonal entries, got 2$", as_square_matrix, "K_P",
            [1.0, 2.0], 3)
    _raises("K_P", r"^K_P: expected a 2x2 matrix, got shape \(2, 3\)$", as_square_matrix,
            "K_P", np.ones((2, 3)), 2)
    _raises("K_D", r"^K_D: expected finite entries$", as_square_matrix, "K_D", np.nan, 2)
    _raises("K_D", "expected a matrix of numbers", as_square_matrix, "K_D", "stiff", 2)


# ---------------------------------------------------- symmetric_positive_definite


def test_spd_accepts_scalar_vector_and_symmetric_pd_matrix():
    np.testing.assert_array_equal(symmetric_positive_definite("K_P", 64.0, 3), 64.0 * np.eye(3))
    np.testing.assert_array_equal(symmetric_positive_definite("K_P", [1.0, 2.0], 2),
                                  np.diag([1.0, 2.0]))
    A = np.array([[2.0, 1.0], [1.0, 2.0]])
    np.testing.assert_array_equal(symmetric_positive_definite("Q", A, 2), A)


def test_spd_rejects_non_symmetric_and_non_positive_definite():
    _raises("R_gains[1]", r"^R_gains\[1\]: expected a symmetric matrix",
            symmetric_positive_definite, "R_gains[1]", [[1.0, 0.5], [0.0, 1.0]], 2)
    exc = _raises("Q", r"^Q: expected a positive-definite matrix, smallest eigenvalue is -1$",
                  symmetric_positive_definite, "Q", [[1.0, 2.0], [2.0, 1.0]], 2)
    assert exc.detail.startswith("expected a positive-definite matrix")
    _raises("K_D", "positive-definite", symmetric_positive_definite, "K_D", 0.0, 2)
    _raises("K_D", "positive-definite", symmetric_positive_definite, "K_D", [1.0, -1.0], 2)
    _raises("K_P", "expected a 3x3 matrix", symmetric_positive_definite, "K_P", np.eye(2), 3)


# ---------------------------------------------------------------------- positive


def test_positive_accepts_positive_numbers_and_zero_if_allowed():
    assert positive("mass_kg", 2) == 2.0
    assert positive("mass_kg", "1.5") == 1.5
    assert positive("t_step", 0.0, allow_zero=True) == 0.0


@pytest.mark.parametrize("value", [0.0, -1.0, np.inf, np.nan])
def test_positive_rejects_non_positive_or_non_finite(value):
    _raises("rho_max", r"^rho_max: expected a finite number > 0, got", positive, "rho_max",
            value)


def test_positive_allow_zero_rejects_negative_and_non_numbers():
    _raises("t_step", r"^t_step: expected a finite number >= 0, got -0\.5$", positive,
            "t_step", -0.5, allow_zero=True)
    _raises("t_step", r"^t_step: expected a number, got None$", positive, "t_step", None)
    _raises("t_step", "expected a number, got 'soon'", positive, "t_step", "soon")


# ------------------------------------------------------------------------ one_of


def test_one_of_accepts_members_of_tuples_sets_and_mappings():
    assert one_of("method", "rac", frozenset({"rac", "darac"})) == "rac"
    assert one_of("output", "torque", ("voltage", "torque")) == "torque"
    assert one_of("damping", "constant", {"constant": object, "wu_lin_eq26": object}) == "constant"


def test_one_of_rejects_naming_the_sorted_choices():
    _raises("method", r"^method: expected one of \['darac', 'rac'\], got 'pid'$", one_of,
            "method", "pid", frozenset({"rac", "darac"}))
    _raises("coordinates", r"expected one of \['hand', 'joint'\], got 'task'", one_of,
            "coordinates", "task", ("joint", "hand"))
    _raises("rows", r"got \['x'\]", one_of, "rows", ["x"], {"full": (0,), "xy": (3, 4)})


# ------------------------------------------------ the modules' own choice sets


def test_choice_sets_are_module_constants_and_blocks_check_them():
    assert COORDINATES == ("joint", "hand")
    assert ACTUATOR_MODELS == ("third_order", "second_order")
    assert set(ADAPTATIONS) == {"structure4", "pi", "none"}
    assert set(OUTPUTS) == {"voltage", "torque"}
    assert set(METHODS) == {"rac", "darac", "drrac"}
    assert set(DAMPING_SCHEDULES) == {"wu_lin_eq26", "constant"}
    assert "lwp" in ORIENTATION_ERRORS and "position" in TASK_ROWS
    _raises("rows", "expected one of", task_rows, "diagonal")
    motors = DcMotorParameters(J=[0.1], D=[0.0], K_T=[1.0], R=[2.0], K_b=[1.0], L=[0.01])
    assert isinstance(motor_block(motors, "third_order"), DcMotor)
    assert isinstance(motor_block(motors, "second_order"), DcMotorSimplified)
    _raises("actuator_model", "expected one of", motor_block, motors, "fourth_order")


def test_a_block_takes_its_record_or_its_fields_never_both():
    import dataclasses as dc

    from systems.common.validation import ParameterError, record_or_fields

    @dc.dataclass(frozen=True)
    class Gains:
        k: float = 1.0

        def __post_init__(self):
            if not self.k > 0:
                raise ParameterError("k", f"expected a gain > 0, got {self.k!r}")

    record = Gains(2.0)
    assert record_or_fields(Gains, record, {}) is record          # as given, not a copy
    assert record_or_fields(Gains, None, {"k": 3.0}) == Gains(3.0)
    for args, name in (((Gains, record, {"k": 3.0}), "k"),        # both: the field named
                       ((Gains, {"k": 3.0}, {}), "params"),        # not a record
                       ((Gains, None, {"k": -1.0}), "k")):         # the record's own check
        with pytest.raises(ParameterError) as info:
            record_or_fields(*args)
        assert info.value.parameter == name
