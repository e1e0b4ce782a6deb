"""The joint PD's gains are Drake numeric parameters: each Context holds its own.

A sweep or an analysis changes them per Context (``PdGravityController.set_gains``)
instead of rebuilding the Diagram: two Contexts of one Diagram with two gains, simulated
side by side, each give the run of a Diagram built with that gain; a linearisation at a
Context's gains has the poles of ``det(M s² + K_D s + K_P) = 0`` for those gains.
"""

import dataclasses as dc

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.analysis import linearize
from diagrams.experiments import family
from diagrams.experiments.joint_pd import build_joint_pd_loop
from diagrams.robots import RobotSource
from diagrams.scenario import load_scenario
from diagrams.simulation import loggers
from systems.common.validation import ParameterError
from systems.joint_pd.blocks import PdGravityController, PdGravityParams
from model_helpers import PD_K_D, PD_K_P, PD_Q_EQ, pd_poles

#: Other gains for the PUMA's shipped PD loop (its file's are 400 ... 10 and 80 ... 1).
K_P_OTHER = [250.0, 300.0, 120.0, 12.0, 15.0, 6.0]
K_D_OTHER = [50.0, 60.0, 25.0, 1.2, 1.5, 0.7]


def _shortened(duration=0.3, **gains):
    scenario = load_scenario("puma_pd_gravity")
    return dc.replace(scenario, duration=duration,
                      controller=dc.replace(scenario.controller, **gains))


def _final_logs(diagram, context):
    return {name: sink.FindLog(context).data().copy() for name, sink in loggers(diagram).items()}


def _sorted(poles):
    """Poles by real part (to 1e-6, so a conjugate pair's order is its imaginary parts'),
    then imaginary part."""
    poles = np.asarray(poles)
    return poles[np.lexsort((poles.imag, np.round(poles.real, 6)))]


def _run(diagram, context, stops):
    simulator = Simulator(diagram, context)
    for t in stops:
        simulator.AdvanceTo(t)
    return simulator


def test_two_contexts_hold_two_gains_and_each_runs_as_a_diagram_built_with_it():
    scenario = _shortened()
    built = family(scenario).build(scenario)
    controller = built.controller
    assert isinstance(controller, PdGravityController)
    stops = np.arange(0.03, scenario.duration + 1e-9, 0.03)
    first, second = built.context(), built.context()
    controller.set_gains(controller.GetMyMutableContextFromRoot(second),
                         K_P=K_P_OTHER, K_D=K_D_OTHER)
    # side by side, in alternate steps
    simulators = [Simulator(built.diagram, c) for c in (first, second)]
    for t in stops:
        for simulator in simulators:
            simulator.AdvanceTo(t)
    # alone: the same Diagram at its own gains, and a Diagram built with the other gains
    other = _shortened(K_P=K_P_OTHER, K_D=K_D_OTHER)
    rebuilt = family(other).build(other)
    expected = [_final_logs(built.diagram, _run(built.diagram, built.context(), stops)
                            .get_context()),
                _final_logs(rebuilt.diagram, _run(rebuilt.diagram, rebuilt.context(), stops)
                            .get_context())]
    for simulator, alone in zip(simulators, expected):
        got = _final_logs(built.diagram, simulator.get_context())
        assert got.keys() == alone.keys()
        for name in alone:
            assert np.array_equal(got[name], alone[name]), name
    # the gains matter: the two runs differ
    assert not np.allclose(expected[0]["state"], expected[1]["state"])
    K_P, K_D = controller.gains(controller.GetMyContextFromRoot(second))
    np.testing.assert_array_equal(K_P, np.diag(K_P_OTHER))
    np.testing.assert_array_equal(K_D, np.diag(K_D_OTHER))
    # the record keeps the construction's gains
    assert list(controller.params.K_P) == list(scenario.controller.K_P)


def test_a_linearisation_sees_the_contexts_gains():
    loop = build_joint_pd_loop(RobotSource(name="puma560"),
                               PdGravityParams(K_P=np.diag(PD_K_P).tolist(),
                                               K_D=np.diag(PD_K_D).tolist()),
                               PD_Q_EQ, PD_Q_EQ)
    controller = loop.controller
    context = loop.context()
    built_poles = _sorted(linearize(loop.diagram, context, method="autodiff")
                                  .eigenvalues)
    np.testing.assert_allclose(built_poles, _sorted(pd_poles(loop.plant)),
                               rtol=1e-8, atol=1e-8)
    K_P, K_D = 2.0 * PD_K_P, 0.5 * PD_K_D
    controller.set_gains(controller.GetMyMutableContextFromRoot(context), K_P=K_P, K_D=K_D)
    poles = _sorted(linearize(loop.diagram, context, method="autodiff").eigenvalues)
    expected = _sorted(pd_poles(loop.plant, K_P, K_D))
    np.testing.assert_allclose(poles, expected, rtol=1e-8, atol=1e-8)
    assert not np.allclose(poles, built_poles, rtol=1e-3)
    # a fresh Context still holds the built gains
    fresh = _sorted(linearize(loop.diagram, loop.context(), method="autodiff")
                            .eigenvalues)
    np.testing.assert_allclose(fresh, built_poles, rtol=0, atol=0)


def test_set_gains_checks_the_gains_as_the_record_does():
    scenario = _shortened()
    built = family(scenario).build(scenario)
    controller = built.controller
    context = controller.GetMyMutableContextFromRoot(built.context())
    before = controller.gains(context)
    with pytest.raises(ParameterError, match="K_P"):
        controller.set_gains(context, K_P=[1.0, 2.0])  # two values for six joints
    with pytest.raises(ParameterError, match="K_D"):
        controller.set_gains(context, K_D=[-1.0])
    with pytest.raises(ParameterError, match="K_P"):
        controller.set_gains(context, K_P=np.ones((6, 6)))  # not positive definite
    for a, b in zip(before, controller.gains(context)):
        np.testing.assert_array_equal(a, b)
    controller.set_gains(context, K_D=3.0)  # one value times I; K_P left as it is
    K_P, K_D = controller.gains(context)
    np.testing.assert_array_equal(K_P, before[0])
    np.testing.assert_array_equal(K_D, 3.0 * np.eye(6))
