"""The registry of experiment families: one module per family, one line per module here.

A family module holds everything about one kind of experiment:

``CONFIG``
    its controller config, a dataclass that is the scenario's ``controller:`` entry, chosen
    in YAML by the tag ``!<CONFIG.__name__>``; its ``validate()`` checks the values that
    need no robot (choices against the constants beside the kernels, signs, ranges) and
    raises :class:`diagrams.errors.ScenarioError` naming the field;
``SOURCE``
    its :class:`~diagrams.experiments.common.SourceDocument` (the report's section);
``build(scenario, meshcat=None) -> Built``, ``metrics(scenario, built, result) -> dict``,
``figures(scenario, built, result) -> {name: Figure}``
    the run;
``CLAIMS`` (optional)
    the document's claims as :class:`diagrams.claims.Claim` records, judged on the runs of
    a report (found by ``experiment``/``variant``) by :func:`diagrams.claims.evaluate`,
    each with its falsifiers (``docs/claims.md``);
``summary_figures(runs) -> {name: Figure}`` (optional)
    figures across the runs of a report (:class:`diagrams.claims.Runs`);
``summary_tables(runs) -> {name: SummaryTable}`` (optional)
    tables across the runs of a report (:class:`diagrams.tables.SummaryTable`: a caption,
    columns with their units, one row of values per run, a note), printed on the
    section's page and written to ``summary.json`` (``summary_tables``);
``USES_ROBOT`` (optional, default ``True``)
    ``False`` for a family that builds its own arm (the Trussarm's truss modules): its
    scenarios give no ``robot``;
``DISCRETE_PLANT`` (optional, default ``False``)
    ``True`` for a family whose ``build`` simulates its robot as a discrete plant when the
    scenario's ``simulation.plant_time_step`` is > 0 (passing it and
    ``simulation.plant_approximation`` to :func:`diagrams.builders.begin_loop`); a
    scenario of any other family with a step > 0 is refused, naming the field;
``task(scenario, built, result, metrics) -> str`` (optional)
    the family's success criterion, judged on a run whose status is ``ok``: ``"achieved"``
    or ``"not achieved: <reason with its numbers>"`` (the final task error, the
    convergence, the constraints kept); without it a run's task is ``not judged``;
``envelope(scenario, built, result, metrics) -> Optional[str]`` (optional)
    why a finished run lies outside the family's sane envelope (errors beyond the scale of
    its document), or ``None``: the run's status becomes ``outside envelope: <reason>``.
    Both are called by :func:`diagrams.execution.judge`, after the generic envelope (two
    samples logged, no controller period as long as the run).
``METRIC_UNITS`` (optional)
    ``{metric name: unit}`` for the metrics whose name carries no unit suffix
    (:func:`diagrams.metrics.unit_from_name`): ``"V"``, ``"rad/s"``, ``"1"`` for a
    dimensionless ratio or fraction, ``"count"``, ``"text"`` for a label. A table metric's
    columns are keyed ``"<metric>.<column>"``. The report prints every metric with its unit
    (:func:`metric_unit`).
``FIGURE_CAPTIONS`` (optional)
    ``{figure name: caption}`` for the figures of :func:`figures` and ``summary_figures``
    (the name is the key of their dict): what is drawn, and every shaded band or marker
    explained. The report prints it under the figure (:func:`figure_caption`).
``COMPARISONS`` (optional)
    a tuple of :class:`diagrams.claims.Comparison`: the document's stated numbers next to
    the same quantities of our runs (ratio, verdict, what was tried); the report's page of
    the section shows them as a table;
``SMALL_MULTIPLES`` (optional)
    ``{experiment: summary figure name}``: the runs of that experiment are drawn side by
    side as one figure of ``summary_figures`` (small multiples with shared axes), which the
    report shows in place of the runs' own figures next to each other.

The scenario schema's controller choice (:func:`diagrams.scenario.scenario_schema`), the
report's sections and ``python -m diagrams list`` are derived from :func:`families`. A
family outside the project is added with :func:`register` (or ``python -m diagrams
--family MODULE ...``).
"""

from __future__ import annotations

import dataclasses as dc
import importlib
from types import ModuleType
from typing import Dict, Tuple

from diagrams.metrics import unit_from_name

from diagrams.experiments import (
    adaptive_control,
    joint_pd,
    redundant_clik,
    resolved_acceleration,
    singularity_robust,
    trussarm,
)

_REQUIRED = ("CONFIG", "SOURCE", "build", "metrics", "figures")
_FAMILIES: list = []


def register(module: ModuleType) -> ModuleType:
    """Add a family module (see the module docstring for what it must define).

    Registering the same module twice is a no-op; two families with the same config tag
    name are an error.
    """
    missing = [name for name in _REQUIRED if not hasattr(module, name)]
    if missing:
        raise ValueError(f"family {module.__name__}: missing {missing}; "
                         f"a family module defines {list(_REQUIRED)} (and optionally CLAIMS)")
    if module in _FAMILIES:
        return module
    _check_config(module)
    tag = module.CONFIG.__name__
    for other in _FAMILIES:
        if other.CONFIG.__name__ == tag:
            raise ValueError(f"family {module.__name__}: tag !{tag} is already used by "
                             f"{other.__name__}")
    _FAMILIES.append(module)
    return module


def _check_config(module) -> None:
    """The config must be a dataclass whose field types are types, not strings: Drake's
    YAML reader takes ``field.type`` as written, so a module with
    ``from __future__ import annotations`` cannot define a config."""
    config = module.CONFIG
    if not dc.is_dataclass(config) or not hasattr(config, "validate"):
        raise ValueError(f"family {module.__name__}: CONFIG must be a dataclass with a "
                         "validate() method")
    for field in dc.fields(config):
        if isinstance(field.type, str):
            raise ValueError(
                f"family {module.__name__}: CONFIG field {field.name!r} has the string "
                f"annotation {field.type!r}; define the config without "
                "'from __future__ import annotations'")


def register_module(name: str) -> ModuleType:
    """Import the module ``name`` (e.g. ``my_lab.my_family``) and :func:`register` it."""
    try:
        module = importlib.import_module(name)
    except ImportError as exc:
        raise ValueError(f"--family: cannot import {name!r}: {exc}") from None
    return register(module)


for _module in (joint_pd, resolved_acceleration, singularity_robust, redundant_clik, trussarm,
                adaptive_control):
    register(_module)


def families() -> Tuple[ModuleType, ...]:
    """The registered family modules, in registration order (the first is the default)."""
    return tuple(_FAMILIES)


def controller_configs() -> tuple:
    """The config classes of every family, in the order of the YAML choice."""
    return tuple(module.CONFIG for module in _FAMILIES)


def sources() -> Dict[str, object]:
    """Source documents by section key, in registration order."""
    out: Dict[str, object] = {}
    for module in _FAMILIES:
        out.setdefault(module.SOURCE.key, module.SOURCE)
    return out


def family_of(config) -> ModuleType:
    """The family whose ``CONFIG`` is the type of ``config``."""
    for module in _FAMILIES:
        if type(config) is module.CONFIG:
            return module
    raise ValueError(f"controller: no experiment family for {type(config).__name__}")


def family(scenario) -> ModuleType:
    """The experiment family of ``scenario`` (by its controller config type)."""
    return family_of(scenario.controller)


def uses_robot(scenario) -> bool:
    """Whether ``scenario``'s family loads its arm from the scenario's ``robot`` (a URDF
    or a catalogue name). A family that builds its own arm (e.g. the Trussarm's truss
    modules) sets ``USES_ROBOT = False`` in its module."""
    return bool(getattr(family(scenario), "USES_ROBOT", True))


def discrete_plant(scenario) -> bool:
    """Whether ``scenario``'s family builds a discrete plant for a
    ``simulation.plant_time_step`` > 0 (its module sets ``DISCRETE_PLANT = True``)."""
    return bool(getattr(family(scenario), "DISCRETE_PLANT", False))


def _family_for_source(source: str):
    for module in _FAMILIES:
        if module.SOURCE.key == source:
            yield module


def metric_unit(source: str, name: str):
    """The unit of metric ``name`` (``"<metric>.<column>"`` for a table's column) of a run
    of section ``source``: the unit its name ends with
    (:func:`diagrams.metrics.unit_from_name`), else the one a family of that section
    declares in ``METRIC_UNITS``, else ``None``."""
    unit = unit_from_name(name)
    if unit is not None:
        return unit
    for module in _family_for_source(source):
        declared = getattr(module, "METRIC_UNITS", {})
        if name in declared:
            return declared[name]
    return None


def figure_caption(source: str, name: str) -> str:
    """The caption a family of section ``source`` declares for figure ``name``
    (``FIGURE_CAPTIONS``), or ``""``."""
    for module in _family_for_source(source):
        caption = getattr(module, "FIGURE_CAPTIONS", {}).get(name)
        if caption:
            return caption
    return ""


def small_multiples(source: str) -> Dict[str, str]:
    """``{experiment: summary figure name}`` of the families of section ``source``
    (``SMALL_MULTIPLES``)."""
    out: Dict[str, str] = {}
    for module in _family_for_source(source):
        out.update(getattr(module, "SMALL_MULTIPLES", {}))
    return out
