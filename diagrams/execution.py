"""Build and simulate one scenario: the step every front end shares (the runner, the
animations, notebooks and tests)."""

from __future__ import annotations

from diagrams.experiments import family
from diagrams.scenario import Scenario
from diagrams.simulation import simulate


def execute(scenario: Scenario, meshcat=None):
    """Build and simulate ``scenario``; return ``(built, result, metrics)``.

    Scenario errors (:class:`ScenarioError`, bad robot, bad gains) propagate; a diverging
    run returns with its status.
    """
    fam = family(scenario)
    built = fam.build(scenario, meshcat=meshcat)
    sim = scenario.simulation
    result = simulate(built.diagram, scenario.duration, built.context(),
                      state_bound=sim.state_bound, integrator=sim.integrator,
                      accuracy=sim.accuracy, max_step=sim.max_step)
    recorded = result.signals and all(len(s.t) for s in result.signals.values())
    metrics = fam.metrics(scenario, built, result) if recorded else {}
    return built, result, metrics
