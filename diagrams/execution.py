"""Build and simulate one scenario: the step every front end shares (the runner, the
animations, notebooks and tests)."""

from __future__ import annotations

from diagrams.experiments import family
from diagrams.scenario import Scenario, check_run_size
from diagrams.simulation import simulate


def execute(scenario: Scenario, meshcat=None, progress=None, progress_interval_s: float = 5.0):
    """Build and simulate ``scenario``; return ``(built, result, metrics)``.

    Scenario errors (:class:`ScenarioError`, bad robot, bad gains, a run over its budget:
    :func:`diagrams.scenario.check_run_size`) propagate before the simulation starts; a
    diverging run returns with its status (and no metrics when it stopped before two
    samples were logged). ``progress``, ``progress_interval_s``: see
    :func:`diagrams.simulation.simulate`.
    """
    fam = family(scenario)
    built = fam.build(scenario, meshcat=meshcat)
    check_run_size(scenario, built.diagram)
    sim = scenario.simulation
    result = simulate(built.diagram, scenario.duration, built.context(),
                      state_bound=sim.state_bound, integrator=sim.integrator,
                      accuracy=sim.accuracy, max_step=sim.max_step,
                      max_steps=sim.budget.max_steps, progress=progress,
                      progress_interval_s=progress_interval_s,
                      check_period=sim.log_period)
    recorded = result.signals and all(len(s.t) >= 2 for s in result.signals.values())
    metrics = fam.metrics(scenario, built, result) if recorded else {}
    return built, result, metrics
