"""The kernels' ``check=False`` paths (what the blocks run per sample) give exactly the
checked results; the choices are checked once, at the blocks' construction."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

from systems.common import kinematics as kin
from systems.resolved_acceleration.damping import DAMPING_SCHEDULES, GaussianShoulderDamping
from systems.resolved_acceleration.kernels import resolve_acceleration
from systems.common.validation import ParameterError


def _rotation(rpy):
    return RotationMatrix(RollPitchYaw(rpy))


@pytest.mark.parametrize("kind", kin.ORIENTATION_ERRORS)
def test_orientation_error_unchecked_is_identical(kind):
    rng = np.random.default_rng(7)
    for _ in range(50):
        R_d, R = _rotation(rng.normal(size=3)), _rotation(rng.normal(size=3))
        for a, b in ((R_d, R), (R_d.matrix(), R.matrix()),
                     (np.asfortranarray(R_d.matrix()), R)):
            np.testing.assert_array_equal(kin.orientation_error(a, b, kind, check=False),
                                          kin.orientation_error(a, b, kind))
    R_ad = InitializeAutoDiff(R.matrix().reshape(-1)).reshape(3, 3)
    e, e_unchecked = (kin.orientation_error(R_d, R_ad, kind),
                      kin.orientation_error(R_d, R_ad, kind, check=False))
    np.testing.assert_array_equal(ExtractGradient(e_unchecked), ExtractGradient(e))


def _two_link():
    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia.SolidBoxWithMass(1.0, 1.0, 0.1, 0.1)
    parent = plant.world_body()
    for i in range(2):
        body = plant.AddRigidBody(f"link{i}", inertia)
        on_parent = plant.AddFrame(FixedOffsetFrame(
            f"joint{i}_parent", parent.body_frame(), RigidTransform([1.0 * i, 0.0, 0.0])))
        plant.AddJoint(RevoluteJoint(f"joint{i}", on_parent, body.body_frame(),
                                     [0.0, 0.3, 1.0]))
        parent = body
    tip = plant.AddFrame(FixedOffsetFrame("tip", parent.body_frame(),
                                          RigidTransform([1.0, 0.1, 0.0])))
    plant.Finalize()
    return plant, tip


@pytest.mark.parametrize("rows", ["full", "position", "planar", (5, 0, 3)])
def test_jacobian_bias_velocity_and_task_error_unchecked_are_identical(rows):
    plant, frame = _two_link()
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, [0.3, -0.7, 0.5, 0.2])
    idx = list(kin.task_rows(rows))
    for f in (kin.jacobian, kin.jdot_v, kin.task_velocity):
        np.testing.assert_array_equal(f(plant, context, frame, idx, check=False),
                                      f(plant, context, frame, rows))
    X_WE = kin.pose(plant, context, frame)
    X_WD = RigidTransform(RollPitchYaw(0.1, 0.2, -0.3), [0.5, 0.4, 0.3])
    for kind in kin.ORIENTATION_ERRORS:
        np.testing.assert_array_equal(
            kin.task_error(X_WD, X_WE, idx, orientation=kind, check=False),
            kin.task_error(X_WD, X_WE, rows, orientation=kind))


def test_resolve_acceleration_checks_the_method_only_when_asked():
    J = np.array([[1.0, 0.2, 0.0], [0.0, 1.0, 0.3]])
    a = np.array([0.5, -0.2])
    with pytest.raises(ParameterError, match=r"^method: expected one of") as info:
        resolve_acceleration("dls", J, a)
    assert info.value.parameter == "method"
    for method in ("rac", "darac", "drrac"):
        checked = resolve_acceleration(method, J, a, np.ones(3), 0.003,
                                       GaussianShoulderDamping())
        unchecked = resolve_acceleration(method, J, a, np.ones(3), 0.003,
                                         GaussianShoulderDamping(), check=False)
        np.testing.assert_array_equal(unchecked.qdd_star, checked.qdd_star)
        assert (unchecked.sigma_min, unchecked.rho) == (checked.sigma_min, checked.rho)


def test_choice_constants_are_read_only():
    with pytest.raises(TypeError, match="does not support item assignment"):
        kin.TASK_ROWS["diagonal"] = (0, 4)
    with pytest.raises(TypeError, match="does not support item assignment"):
        DAMPING_SCHEDULES["zero"] = object
