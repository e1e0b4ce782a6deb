"""Every metric has a unit and every figure reads on its own (issue #24, item 3).

On one short run per experiment family (a shipped scenario with a reduced ``duration``):

* every scalar metric and every table column has a unit, in its name or declared by its
  family (:func:`diagrams.experiments.metric_unit`);
* every figure of ``figures()`` and of ``summary_figures()`` (fed the short runs as a
  report's runs) has a caption (:func:`diagrams.experiments.figure_caption`);
* drawn by matplotlib's renderer, every axes names its quantity with a unit in
  parentheses or brackets on both axes (on a shared axis, the label of the row or column
  that carries it), every title lies inside the figure, and no legend hides the data: at
  most :data:`COVERED_MAX` of any plotted line (its points, and its segments sampled
  in display space) lies under a legend inside the axes; a lone marker (a target, a start)
  under a legend is covered entirely. The check is shown to catch a legend put over the
  data on purpose.
"""

from __future__ import annotations

import dataclasses as dc
import re
from types import SimpleNamespace

import numpy as np
import pytest

from diagrams import experiments
from diagrams.claims import Runs
from diagrams.execution import execute
from diagrams.experiments import trussarm
from diagrams.scenario import load_scenario

#: One shipped scenario per family and the duration (s) of its short run.
SHORT_RUNS = (("puma_pd_gravity", 0.3), ("planar_2link_boundary_darac", 0.6),
              ("ur5_ik_near_wrist", 0.7), ("planar_4link_clik_both", 0.6),
              ("trussarm_velocity_nt20", 1.0), ("three_link_mrac", 0.4),
              ("trussarm_performance", 0.5))
#: The largest share of a line that a legend may cover.
COVERED_MAX = 0.02
_UNIT = re.compile(r"\(.+\)|\[.+\]")
_RECORD = ("scenario", "experiment", "variant", "source", "status", "task")


def _scenario(name: str, duration: float):
    scenario = dc.replace(load_scenario(name), duration=duration)
    if name == "trussarm_performance":  # the measures on a few samples (as its own test)
        small = trussarm.PerformanceConfig(section_samples=16, dexterity_samples=5,
                                           optimisation_goals=4)
        scenario = dc.replace(scenario, controller=dc.replace(scenario.controller,
                                                              performance=small))
    return scenario


@pytest.fixture(scope="module")
def short_runs():
    out = []
    for name, duration in SHORT_RUNS:
        scenario = _scenario(name, duration)
        built, result, metrics = execute(scenario)
        assert result.status == "ok", (name, result.status)
        family = experiments.family(scenario)
        out.append((scenario, family, built, result, metrics))
    return out


def _metric_names(metrics: dict):
    """``(name, value)`` of every scalar metric and ``("<metric>.<column>", value)`` of
    every column of a table (a dict of rows) or of a record (a dict of scalars)."""
    for key, value in metrics.items():
        if key in _RECORD:
            continue
        if isinstance(value, dict):
            for row_key, row in value.items():
                if isinstance(row, dict):
                    for column in row:
                        yield f"{key}.{column}"
                else:
                    yield f"{key}.{row_key}"
        else:
            yield key


def test_every_metric_has_a_unit(short_runs):
    for scenario, family, _, _, metrics in short_runs:
        section = family.SOURCE.key
        missing = sorted({name for name in _metric_names(metrics)
                          if experiments.metric_unit(section, name) is None})
        assert not missing, f"{scenario.name}: metrics without a unit: {missing}"


def _short_run_figures(short_runs):
    """``(section, figure name, Figure)`` of every family's figures on the short runs and
    of the summary figures of those runs read as a report's (each run found under its
    experiment and variant, and under the variants its family draws side by side)."""
    out = []
    for scenario, family, built, result, _ in short_runs:
        for name, fig in family.figures(scenario, built, result).items():
            out.append((family.SOURCE.key, name, fig))
    outcomes = []
    for scenario, family, _, _, metrics in short_runs:
        for experiment, variant in _keys(scenario, family):
            outcomes.append(SimpleNamespace(status="ok", metrics=metrics,
                                            experiment=experiment, variant=variant))
    runs = Runs(outcomes)
    for family in experiments.families():
        if hasattr(family, "summary_figures"):
            for name, fig in family.summary_figures(runs).items():
                out.append((family.SOURCE.key, name, fig))
    return out


def _keys(scenario, family):
    """The run's own (experiment, variant) and, for a family with small multiples, four
    variants of each experiment it draws so (the short run standing for each), so that
    the panels' grid has a partly empty last row."""
    keys = [(scenario.experiment, scenario.variant)]
    variants = {"three_link_mrac": family.__dict__.get("MULTIPLE_VARIANTS", {}).get(
                    "three_link_mrac", ()),
                "planar_4link_clik": family.__dict__.get("CASE_STUDY_VARIANTS", ()),
                "trussarm_velocity": ("nt20", "nt50", "nt100", "nt1000")}
    for experiment in getattr(family, "SMALL_MULTIPLES", {}):
        keys += [(experiment, v) for v in variants.get(experiment, ())[:4]]
    return keys


@pytest.fixture(scope="module")
def drawn(short_runs):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    out = []
    for section, name, fig in _short_run_figures(short_runs):
        FigureCanvasAgg(fig).draw()
        out.append((section, name, fig))
    return out


def test_every_figure_has_a_caption_and_the_small_multiples_are_drawn(drawn):
    names = {(section, name) for section, name, _ in drawn}
    for section, name in sorted(names):
        assert experiments.figure_caption(section, name), f"{section}: {name} has no caption"
    # every experiment drawn side by side has its figure of small multiples, at most
    # three panels per row, the panels sharing their axes
    by_name = {(s, n): f for s, n, f in drawn}
    for family in experiments.families():
        for experiment, name in getattr(family, "SMALL_MULTIPLES", {}).items():
            if experiment not in ("three_link_mrac", "planar_4link_clik",
                                  "trussarm_velocity"):
                continue  # no short run stands for it
            fig = by_name[(family.SOURCE.key, name)]
            panels = [ax for ax in fig.axes if ax.get_visible()]
            assert len(panels) >= 4, (name, len(panels))
            columns = {round(ax.get_position().x0, 3) for ax in panels}
            assert len(columns) <= 3, name
            first = panels[0]
            for ax in panels[1:]:
                assert first.get_shared_x_axes().joined(first, ax), name
                assert first.get_shared_y_axes().joined(first, ax), name
                assert ax.get_ylim() == first.get_ylim()


def _label(ax, which: str) -> str:
    """The axis label of ``ax``, or, on a shared axis, the one a sibling carries."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    if axis.label.get_text():
        return axis.label.get_text()
    shared = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
    for other in shared.get_siblings(ax):
        text = (other.xaxis if which == "x" else other.yaxis).label.get_text()
        if text:
            return text
    return ""


def _has_data(ax) -> bool:
    return bool(ax.lines or ax.collections or ax.patches or ax.images)


def covered_fraction(ax, legend, renderer) -> float:
    """The largest share of any line of ``ax`` lying under ``legend`` (display space): of
    its points inside the axes, and of its segments sampled every few pixels (a lone
    marker counts as a line of one point)."""
    box = legend.get_window_extent(renderer)
    frame = ax.get_window_extent(renderer)
    worst = 0.0
    for line in ax.lines:
        xy = line.get_transform().transform(np.column_stack(line.get_data(orig=False))
                                            .astype(float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if line.get_linestyle() not in ("None", "", " ") and len(xy) > 1:
            # sample each segment every ~2 px, so that a straight line counts as drawn
            steps = np.maximum(1, (np.linalg.norm(np.diff(xy, axis=0), axis=1) // 2)
                               .astype(int))
            steps = np.minimum(steps, 200)
            parts = [xy[:-1][k] + np.outer(np.arange(n) / n, xy[k + 1] - xy[k])
                     for k, n in enumerate(steps)]
            xy = np.vstack(parts + [xy[-1:]])
        inside_axes = ((xy[:, 0] >= frame.x0) & (xy[:, 0] <= frame.x1)
                       & (xy[:, 1] >= frame.y0) & (xy[:, 1] <= frame.y1))
        xy = xy[inside_axes]
        if not len(xy):
            continue
        under = ((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1)
                 & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1))
        worst = max(worst, float(np.mean(under)))
    return worst


def _problems(fig, section, name):
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    out = []
    titles = [ax.title for ax in fig.axes if ax.get_visible() and ax.title.get_text()]
    if fig.get_suptitle():  # the figure's title is one of its texts
        titles += [t for t in fig.texts if t.get_text() == fig.get_suptitle()]
    if not titles:
        out.append("no title")
    for title in titles:
        box = title.get_window_extent(renderer)
        if box.x0 < -1 or box.y0 < -1 or box.x1 > W + 1 or box.y1 > H + 1:
            out.append(f"title {title.get_text()!r} outside the figure ({box})")
    for ax in fig.axes:
        if not ax.get_visible() or not _has_data(ax):
            continue
        for which in ("x", "y"):
            text = _label(ax, which)
            if not _UNIT.search(text):
                out.append(f"{ax.get_title()!r}: {which} label {text!r} names no unit")
        legend = ax.get_legend()
        if legend is not None:
            share = covered_fraction(ax, legend, renderer)
            if share > COVERED_MAX:
                out.append(f"{ax.get_title()!r}: the legend covers {100 * share:.0f} % of "
                           "a line")
    return [f"{section}.{name}: {p}" for p in out]


def test_every_axes_has_units_titles_inside_and_no_legend_over_the_data(drawn):
    problems = []
    for section, name, fig in drawn:
        problems += _problems(fig, section, name)
    assert not problems, "\n".join(problems)


def test_the_legend_check_catches_a_legend_over_the_target():
    """A figure like the x–y path with its legend put over the target marker and the path:
    the check reports it; the same legend beside the axes passes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from diagrams import plots

    fig, axes = plots.figure(width=4.8, height=4.4)
    ax = axes[0, 0]
    t = np.linspace(0.0, 1.0, 200)
    ax.plot(t, 1.0 - t, label="path")
    ax.plot([1.0], [0.0], "x", label="target")
    legend = ax.legend(loc="lower right")
    FigureCanvasAgg(fig).draw()
    assert covered_fraction(ax, legend, fig.canvas.get_renderer()) == 1.0  # the target
    legend = ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.set_layout_engine("constrained")
    FigureCanvasAgg(fig).draw()
    assert covered_fraction(ax, legend, fig.canvas.get_renderer()) == 0.0


def test_the_stability_map_names_the_unit_of_each_swept_initial_value():
    """``initial.q[i]``/``initial.v[i]`` in the scenario's ``initial.unit``: deg and deg/s
    for a revolute joint (the initial state changes by π/180 rad per unit), m and m/s for
    a prismatic joint (changed by 1 m per unit)."""
    from diagrams.sweep import axis_unit

    def made(unit, J):
        return SimpleNamespace(
            region=SimpleNamespace(axes=("initial.q[1]", "initial.v[1]"),
                                   J=np.asarray(J, float)),
            result=SimpleNamespace(plan=SimpleNamespace(base={"initial": {"unit": unit}})))

    revolute = made("deg", [[np.pi / 180, 0.0], [0.0, -np.pi / 180]])
    assert [axis_unit(revolute, k) for k in (0, 1)] == ["deg", "deg/s"]
    prismatic = made("deg", [[1.0, 0.0], [0.0, np.pi / 180]])
    assert [axis_unit(prismatic, k) for k in (0, 1)] == ["m", "deg/s"]
    assert axis_unit(made("rad", [[1.0, 0.0], [0.0, 1.0]]), 0) == "rad or m"
