"""systems.common.sampling.declare_law_outputs: one law evaluation per context (continuous) or per
sample (sampled), for float and AutoDiffXd; and the resolved-acceleration block in a loop.
declare_samples: its sample times (offset, initialization), its refusals, and a failure
detected in a sample returned as EventStatus.Failed and reported as the run's status."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from pydrake.systems.scalar_conversion import TemplateSystem

import systems.resolved_acceleration.blocks as rac_module
from diagrams.robots import RobotSource, make_controller_model
from systems.resolved_acceleration.blocks import ResolvedAccelerationController, pose_vector
from systems.common.sampling import check_period, declare_law_outputs
from systems.common.validation import ParameterError

OUTPUTS = [("a", 2), ("b", 1), ("c", 2)]


class Counter:
    def __init__(self):
        self.calls = 0
        self.times = []


@TemplateSystem.define("CountingLaw_", T_list=(float, AutoDiffXd))
def CountingLaw_(T):
    class Impl(LeafSystem_[T]):
        """Input ``u`` (2), continuous state ``x`` (1, ẋ = 0); the law returns
        ``[u; t + x; 2u + x]`` split over the ports ``a`` (2), ``b`` (1), ``c`` (2)."""

        def _construct(self, counter, period=0.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._counter = counter
            self._period = period
            self.u = self.DeclareVectorInputPort("u", 2)
            self.DeclareContinuousState(1)
            self.ports = declare_law_outputs(self, OUTPUTS, self._law, period)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._counter, other._period, converter=converter)

        def _law(self, context):
            self._counter.calls += 1
            self._counter.times.append(context.get_time())
            u = self.u.Eval(context)
            x = context.get_continuous_state_vector().GetAtIndex(0)
            return np.concatenate([u, [context.get_time() + x], 2.0 * u + x])

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.get_mutable_vector().SetAtIndex(0, T(0.0))

    return Impl


CountingLaw = CountingLaw_[None]


def _eval_all(system, context):
    return [np.asarray(port.Eval(context)) for port in system.ports]


# ------------------------------------------------------------------ continuous


def test_continuous_law_runs_once_per_context_and_ports_slice_it():
    counter = Counter()
    system = CountingLaw(counter)
    assert [p.get_name() for p in system.ports] == ["a", "b", "c"]
    assert all(system.HasDirectFeedthrough(0, k) for k in range(3))
    context = system.CreateDefaultContext()
    system.get_input_port(0).FixValue(context, [1.0, 2.0])
    context.SetContinuousState([0.5])
    context.SetTime(0.25)

    a, b, c = _eval_all(system, context)
    assert counter.calls == 1
    np.testing.assert_array_equal(a, [1.0, 2.0])
    np.testing.assert_array_equal(b, [0.75])
    np.testing.assert_array_equal(c, [2.5, 4.5])
    _eval_all(system, context)  # same context: all cached
    assert counter.calls == 1

    system.get_input_port(0).FixValue(context, [3.0, -1.0])  # input
    a, _, c = _eval_all(system, context)
    assert counter.calls == 2
    np.testing.assert_array_equal(a, [3.0, -1.0])
    np.testing.assert_array_equal(c, [6.5, -1.5])

    context.SetContinuousState([1.5])  # state
    _, b, _ = _eval_all(system, context)
    assert counter.calls == 3
    np.testing.assert_array_equal(b, [1.75])

    context.SetTime(1.0)  # time
    _, b, _ = _eval_all(system, context)
    assert counter.calls == 4
    np.testing.assert_array_equal(b, [2.5])


def test_continuous_law_autodiff_once_per_context_with_derivatives():
    counter = Counter()
    system = CountingLaw(counter).ToAutoDiffXd()
    context = system.CreateDefaultContext()
    u = InitializeAutoDiff(np.array([1.0, 2.0])).reshape(-1)  # d/du, 2 derivatives
    system.get_input_port(0).FixValue(context, u)
    context.SetContinuousState([AutoDiffXd(0.5, np.zeros(2))])
    a, b, c = _eval_all(system, context)
    assert counter.calls == 1
    assert a.dtype == object
    np.testing.assert_array_equal(ExtractValue(c).reshape(-1), [2.5, 4.5])
    np.testing.assert_array_equal(ExtractGradient(a), np.eye(2))
    np.testing.assert_array_equal(ExtractGradient(c), 2.0 * np.eye(2))
    np.testing.assert_array_equal(ExtractGradient(b), np.zeros((1, 2)))


# -------------------------------------------------------------------- sampled


def test_sampled_law_runs_at_initialization_and_each_period_and_holds():
    counter = Counter()
    period = 0.1
    builder = DiagramBuilder()
    system = builder.AddSystem(CountingLaw(counter, period))
    source = builder.AddSystem(ConstantVectorSource([1.0, 2.0]))
    builder.Connect(source.get_output_port(), system.get_input_port(0))
    diagram = builder.Build()
    assert not any(system.HasDirectFeedthrough(0, k) for k in range(3))
    simulator = Simulator(diagram)
    context = system.GetMyContextFromRoot(simulator.get_context())
    simulator.get_mutable_context().SetContinuousState([0.5])
    simulator.Initialize()
    # the initialization event (t = 0)
    assert counter.calls == 1
    for k, t_end in enumerate((0.05, 0.15, 0.25, 0.35)):
        simulator.AdvanceTo(t_end)
        # ... plus the periodic samples at t = 0, 0.1, ..., k·0.1 (offset 0)
        assert counter.calls == 1 + (k + 1)
        t_sample = k * period
        a, b, c = _eval_all(system, context)
        _eval_all(system, context)
        assert counter.calls == 1 + (k + 1)  # ports read the held state only
        np.testing.assert_array_equal(a, [1.0, 2.0])
        assert b[0] == pytest.approx(t_sample + 0.5, abs=1e-12)  # held since the sample
        np.testing.assert_array_equal(c, [2.5, 4.5])
    np.testing.assert_allclose(counter.times, [0.0, 0.0, 0.1, 0.2, 0.3], atol=1e-12)


def test_sampled_law_autodiff_reads_the_held_state():
    counter = Counter()
    system = CountingLaw(counter, 0.1).ToAutoDiffXd()
    context = system.CreateDefaultContext()
    u = InitializeAutoDiff(np.array([1.0, 2.0])).reshape(-1)
    system.get_input_port(0).FixValue(context, u)
    context.SetContinuousState([AutoDiffXd(0.5, np.zeros(2))])
    system.ExecuteInitializationEvents(context)
    assert counter.calls == 1
    a, _, c = _eval_all(system, context)
    assert counter.calls == 1
    np.testing.assert_array_equal(ExtractValue(a).reshape(-1), [1.0, 2.0])
    np.testing.assert_array_equal(ExtractGradient(c), 2.0 * np.eye(2))


def test_check_period_names_the_parameter():
    assert check_period(0) == 0.0
    assert check_period("0.5") == 0.5
    with pytest.raises(ParameterError, match=r"^refresh_period: expected a finite period") as info:
        check_period(-1.0, "refresh_period")
    assert info.value.parameter == "refresh_period"
    with pytest.raises(ParameterError, match=r"^period: expected a finite period > 0 s"):
        check_period(0.0, allow_zero=False)
    with pytest.raises(ParameterError, match="expected a number of seconds") as info:
        check_period("fast")
    assert info.value.parameter == "period"
    with pytest.raises(ParameterError, match="finite period"):
        check_period(float("inf"))


# -------------------------------------------- the resolved-acceleration block


@pytest.fixture(scope="module")
def puma():
    source = RobotSource(name="puma560")
    return (make_controller_model(source, end_effector="wrist_center"),
            make_controller_model(source, end_effector="wrist_center"))


@pytest.fixture
def count_laws(monkeypatch):
    """Counts the controller's law evaluations: each runs the computed torque once."""
    counter = Counter()
    original = rac_module.computed_torque

    def counting(*args, **kwargs):
        counter.calls += 1
        return original(*args, **kwargs)

    monkeypatch.setattr(rac_module, "computed_torque", counting)
    return counter


Q0 = np.deg2rad([20.0, -60.0, 100.0, 10.0, 45.0, 30.0])
PORTS = ("generalized_force", "qdd_star", "sigma_min", "rho", "p_WE")


def _target(model, q):
    context = model.plant.CreateDefaultContext()
    model.plant.SetPositions(context, q)
    return model.plant.GetFrameByName("wrist_center").CalcPoseInWorld(context)


def test_continuous_rac_block_runs_its_law_once_per_context(puma, count_laws):
    model, _ = puma
    block = ResolvedAccelerationController(model.plant, model.context, "wrist_center",
                                           method="rac", task="full", period=0.0,
                                           orientation_error="angle_axis")
    context = block.CreateDefaultContext()
    block.GetInputPort("estimated_state").FixValue(context, np.concatenate([Q0, np.full(6, 0.1)]))
    block.GetInputPort("desired_pose").FixValue(context, pose_vector(_target(model, Q0 + 0.05)))
    outputs = {name: np.array(block.GetOutputPort(name).Eval(context)) for name in PORTS}
    assert count_laws.calls == 1
    for name in PORTS:
        block.GetOutputPort(name).Eval(context)
    assert count_laws.calls == 1
    block.GetInputPort("estimated_state").FixValue(context, np.concatenate([Q0, np.zeros(6)]))
    for name in PORTS:
        block.GetOutputPort(name).Eval(context)
    assert count_laws.calls == 2
    assert outputs["sigma_min"][0] > 0 and outputs["rho"][0] == 0.0


def test_continuous_rac_loop_runs_the_law_once_per_evaluation_event(puma, count_laws):
    """In a closed loop whose loggers read all five outputs at every step, the law runs at
    most once per derivative evaluation (the plant needs the torque) plus once per publish
    (the loggers at the step's end): ≤ derivatives + publishes; port-by-port evaluation
    would cost derivatives + 5·publishes."""
    model, simulated = puma
    builder = DiagramBuilder()
    plant = builder.AddSystem(simulated.plant)
    block = builder.AddSystem(ResolvedAccelerationController(
        model.plant, model.context, "wrist_center", method="rac", task="full", period=0.0,
        orientation_error="angle_axis"))
    desired = builder.AddSystem(ConstantVectorSource(pose_vector(_target(model, Q0 + 0.05))))
    builder.Connect(plant.get_state_output_port(), block.GetInputPort("estimated_state"))
    builder.Connect(desired.get_output_port(), block.GetInputPort("desired_pose"))
    builder.Connect(block.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    for name in PORTS:
        LogVectorOutput(block.GetOutputPort(name), builder)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context()), np.concatenate([Q0, np.zeros(6)]))
    integrator = simulator.get_mutable_integrator()
    integrator.set_maximum_step_size(0.01)
    integrator.set_target_accuracy(1e-6)
    simulator.Initialize()
    simulator.AdvanceTo(0.2)
    derivatives = integrator.get_num_derivative_evaluations()
    publishes = simulator.get_num_publishes()
    assert integrator.get_num_steps_taken() >= 20 and publishes >= 20
    assert derivatives <= count_laws.calls <= derivatives + publishes


def test_integrated_samples_step_once_per_period_from_the_initial_joints():
    """``declare_integrated_samples``: the law sampled at initialization (``start``) at
    ``q_0`` and then once at every ``t_k = kT`` at ``q_k = q_{k−1} + T q̇_{k−1}``, never
    twice at the initial time (Drake's periodic event there is skipped)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import LeafSystem

    from systems.common.sampling import declare_integrated_samples

    T = 0.01

    class Loop(LeafSystem):
        def __init__(self):
            super().__init__()
            self.q = self.DeclareDiscreteState(np.array([1.0, -2.0]))
            self.qdot = self.DeclareDiscreteState(2)
            self.calls = self.DeclareDiscreteState(2)  # [samples, starts]
            self.clock = declare_integrated_samples(self, self.q, self.qdot, T, self.sample)

        def sample(self, context, discrete_state, q, start):
            # the law: q̇ = −q (so q_k = (1 − T)^k q_0), counted
            discrete_state.get_mutable_vector(self.q).SetFromVector(q)
            discrete_state.get_mutable_vector(self.qdot).SetFromVector(-q)
            calls = context.get_discrete_state(self.calls).CopyToVector()
            discrete_state.get_mutable_vector(self.calls).SetFromVector(
                calls + [1.0, 1.0 if start else 0.0])

    loop = Loop()
    sim = Simulator(loop)
    context = sim.get_mutable_context()
    sim.Initialize()
    assert np.array_equal(context.get_discrete_state(loop.calls).value(), [1.0, 1.0])
    sim.AdvanceTo(10 * T + 1e-9)
    samples, starts = context.get_discrete_state(loop.calls).value()
    assert (samples, starts) == (11.0, 1.0)  # t = 0 once, then 0.01 … 0.1
    np.testing.assert_allclose(context.get_discrete_state(loop.q).value(),
                               (1 - T) ** 10 * np.array([1.0, -2.0]), rtol=1e-12)
    assert context.get_discrete_state(loop.clock).GetAtIndex(0) == pytest.approx(10 * T)
    with pytest.raises(ValueError):
        declare_integrated_samples(LeafSystem(), 0, 1, 0.0, lambda *a: None)


# ------------------------------------------------------------------ declare_samples


class _Sampled:
    """A LeafSystem class whose periodic and initialization handlers are kept (the
    callables Drake calls), so a test calls them itself."""

    @staticmethod
    def make(period, sample, **kwargs):
        from pydrake.systems.framework import LeafSystem

        from systems.common.sampling import declare_samples

        class Block(LeafSystem):
            def __init__(self):
                super().__init__()
                self.handlers = {}
                self.times = self.DeclareDiscreteState(np.array([0.0]))  # samples taken
                declare_samples(self, period, lambda c, d: sample(self, c, d), **kwargs)

            def DeclarePeriodicDiscreteUpdateEvent(self, period_sec, offset_sec, update):
                self.handlers["periodic"] = (period_sec, offset_sec, update)
                return LeafSystem.DeclarePeriodicDiscreteUpdateEvent(
                    self, period_sec=period_sec, offset_sec=offset_sec, update=update)

            def DeclareInitializationDiscreteUpdateEvent(self, update):
                self.handlers["initialization"] = update
                return LeafSystem.DeclareInitializationDiscreteUpdateEvent(self, update=update)

        return Block()


def _count(block, context, discrete_state):
    n = context.get_discrete_state(block.times).GetAtIndex(0)
    discrete_state.get_mutable_vector(block.times).SetAtIndex(0, n + 1.0)


def test_samples_at_an_offset_without_initialization():
    """``offset = 0.25``, ``T = 0.5``, no initialization sample: by t = 1.3 s the samples
    are those at 0.25 and 0.75 and 1.25 s, three; with the initialization sample, four."""
    from pydrake.systems.analysis import Simulator

    for at_init, expected in ((False, 3.0), (True, 4.0)):
        block = _Sampled.make(0.5, _count, offset=0.25, at_initialization=at_init)
        assert block.handlers["periodic"][:2] == (0.5, 0.25)
        assert ("initialization" in block.handlers) is at_init
        sim = Simulator(block)
        sim.AdvanceTo(1.3)
        assert sim.get_context().get_discrete_state(block.times).GetAtIndex(0) == expected


@pytest.mark.parametrize("period, kwargs, parameter", [
    (0.0, {}, "period"), (-1.0, {}, "period"),
    (0.0, dict(name="refresh_period"), "refresh_period"),
    (0.1, dict(offset=float("nan")), "offset"), (0.1, dict(offset="x"), "offset")])
def test_samples_refuse_a_bad_period_or_offset(period, kwargs, parameter):
    with pytest.raises(ParameterError) as err:
        _Sampled.make(period, _count, **kwargs)
    assert err.value.parameter == parameter


def _fail_late(block, context, discrete_state):
    if context.get_time() > 0.25:
        return "sampled value out of range\nsecond line of detail"
    _count(block, context, discrete_state)
    return None


def test_a_failure_in_a_sample_is_returned_as_event_status_failed_naming_the_block():
    """The handler returns ``EventStatus.Failed`` (no system: a Python system there
    crashes pydrake 1.51.1) whose message ends its first line with the block's name and
    class; it raises nothing. Before the failure it returns ``Succeeded``."""
    from pydrake.systems.framework import EventStatus

    block = _Sampled.make(0.1, _fail_late)
    block.set_name("checker")
    update = block.handlers["periodic"][2]
    context = block.CreateDefaultContext()
    state = block.AllocateDiscreteVariables()
    context.SetTime(0.2)
    assert update(context, state).severity() == EventStatus.Severity.kSucceeded
    assert state.get_vector(block.times).GetAtIndex(0) == 1.0
    context.SetTime(0.3)
    status = update(context, state)  # no exception: the failure is the return value
    assert status.severity() == EventStatus.Severity.kFailed
    assert status.system() is None
    assert status.message() == ("sampled value out of range in block checker (Block)\n"
                                "second line of detail")


def test_a_failure_in_a_sample_ends_the_run_with_the_failed_status():
    """Through the simulator: it stops at the failing sample (t = 0.3 s, the first after
    0.25 s) with its report of a failed event, and ``simulate`` turns that into
    ``failed: <first line> in block <name> (<class>) (t=…)``, the words of a block
    that raised."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from diagrams.simulation import simulate

    def diagram():
        builder = DiagramBuilder()
        builder.AddSystem(_Sampled.make(0.1, _fail_late)).set_name("checker")
        return builder.Build()

    with pytest.raises(RuntimeError) as err:
        Simulator(diagram()).AdvanceTo(1.0)
    assert str(err.value).startswith("Simulator stopped at time 0.3")
    assert "because System failed with message: \"sampled value out of range in block " \
           "checker (Block)\nsecond line of detail\"" in str(err.value)
    result = simulate(diagram(), 1.0)
    assert result.status == ("failed: sampled value out of range in block checker (Block) "
                             "(t=0.3000 s)")
    assert result.end_time_s == pytest.approx(0.3, abs=1e-12)


def test_integrated_samples_pass_a_failure_on_from_the_initial_sample():
    """A failure of the sample at initialization (``start``): ``Initialize`` stops at
    t = 0 through the event status, the sample's text in the report."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import LeafSystem

    from systems.common.sampling import declare_integrated_samples

    class Loop(LeafSystem):
        def __init__(self):
            super().__init__()
            self.q = self.DeclareDiscreteState(np.array([1.0]))
            self.qdot = self.DeclareDiscreteState(1)
            declare_integrated_samples(self, self.q, self.qdot, 0.01,
                                       lambda c, d, q, start: "bad start" if start else None)

    loop = Loop()
    loop.set_name("loop")
    with pytest.raises(RuntimeError, match='because System failed with message: '
                                           '"bad start in block loop \\(Loop\\)"'):
        Simulator(loop).Initialize()
