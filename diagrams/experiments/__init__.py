"""Experiment families: for each controller config, how to build, measure and plot a run.

Each family module provides ``build(scenario, meshcat=None) -> Built``,
``metrics(scenario, built, result) -> dict`` and ``figures(scenario, built, result) ->
{name: Figure}``; :data:`FAMILIES` maps the config class (the scenario's YAML tag) to it.
A new family adds its config to :mod:`diagrams.controller_configs` and its module here.
"""

from __future__ import annotations

from diagrams.controller_configs import JointPd, ModelReferenceAdaptive, ResolvedAcceleration
from diagrams.experiments import adaptive_control, joint_pd, resolved_acceleration

FAMILIES = {
    JointPd: joint_pd,
    ResolvedAcceleration: resolved_acceleration,
    ModelReferenceAdaptive: adaptive_control,
}


def family(scenario):
    """The experiment family of ``scenario`` (by its controller config type)."""
    try:
        return FAMILIES[type(scenario.controller)]
    except KeyError:
        raise ValueError(
            f"controller: no experiment family for {type(scenario.controller).__name__}"
        ) from None
