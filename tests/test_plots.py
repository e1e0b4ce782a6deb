"""The fixed figure layout: every label, tick label and title of the grids the scenario
figures use lies inside the figure, and no two axes overlap (geometry of the drawn figure,
measured by matplotlib's renderer)."""

from __future__ import annotations

import pytest

from diagrams import plots

#: (rows, columns, width, height) of the per-scenario figures that use the fixed layout.
GRIDS = [(1, 1, 6.4, 3.6), (1, 1, 4.8, 4.4), (1, 1, 6.4, 3.0), (1, 1, 5.0, 3.4),
         (1, 2, 9.6, 3.8), (1, 3, 13.0, 3.6), (1, 2, 8.8, 4.2), (3, 1, 6.4, 7.2)]


def _boxes(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the canvas savefig draws on
    canvas.draw()
    renderer = canvas.get_renderer()
    texts = []
    for ax in fig.axes:
        texts += [ax.title, ax.xaxis.label, ax.yaxis.label]
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            # the labels of the ticks inside the view (the others are not drawn)
            texts += [label for loc, label in zip(axis.get_majorticklocs(),
                                                  axis.get_majorticklabels())
                      if min(lo, hi) <= loc <= max(lo, hi)]
    return renderer, [t.get_window_extent(renderer) for t in texts if t.get_text()]


@pytest.mark.parametrize("rows,cols,width,height", GRIDS)
def test_fixed_layout_keeps_every_text_inside_the_figure(rows, cols, width, height):
    fig, axes = plots.figure(rows, cols, width=width, height=height)
    for ax in axes.flat:
        # the widest labels the scenario figures carry: five-digit torques, signed ticks
        ax.plot([0.0, 8.0], [-16745.0, 16745.0])
        ax.set(xlabel="time $t$ (s)", ylabel="torque (N m)", title="tracking errors (deg)")
    renderer, boxes = _boxes(fig)
    W, H = fig.bbox.width, fig.bbox.height
    for box in boxes:
        assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= W and box.y1 <= H, box
    frames = [ax.get_window_extent(renderer) for ax in axes.flat]
    for i, a in enumerate(frames):
        for b in frames[i + 1:]:
            assert not a.overlaps(b)


def test_a_figure_too_small_for_the_margins_is_refused():
    with pytest.raises(ValueError, match="width, height"):
        plots.figure(1, 4, width=2.0, height=3.0)
    with pytest.raises(ValueError, match="layout"):
        plots.figure(layout="tight")
