"""Plots with one look: labelled axes with units, the papers' quantity names.

Uses matplotlib's object API on figures it creates (no global pyplot state); the style is
set once in :data:`STYLE` and applied with :func:`figure`.  matplotlib is imported on the
first figure, not with this module, so a run that draws nothing (a test, a sweep, the
benchmark's simulations) does not pay its import (about 0.3 s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_BACKEND_SET = False

STYLE = {
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 9,
    "axes.titlesize": 10,
    "legend.fontsize": 8,
    "lines.linewidth": 1.4,
    "figure.dpi": 110,
}


#: Margins of the ``"fixed"`` layout, in inches, sized for the fonts of :data:`STYLE`: room
#: for tick labels and an axis label on the left and below, a title above each axes.
FIXED_MARGINS_IN = {"left": 0.85, "right": 0.2, "bottom": 0.5, "top": 0.35,
                    "between_columns": 0.8, "between_rows": 0.6}

#: Layouts :func:`figure` accepts.
LAYOUTS = ("fixed", "constrained")


def _fixed_layout(fig, nrows: int, ncols: int, width: float, height: float) -> None:
    m = FIXED_MARGINS_IN
    axes_w = (width - m["left"] - m["right"] - (ncols - 1) * m["between_columns"]) / ncols
    axes_h = (height - m["bottom"] - m["top"] - (nrows - 1) * m["between_rows"]) / nrows
    if axes_w <= 0 or axes_h <= 0:
        raise ValueError(f"width, height: {width} x {height} in leaves no room for "
                         f"{nrows} x {ncols} axes inside the fixed margins")
    fig.subplots_adjust(left=m["left"] / width, right=1 - m["right"] / width,
                        bottom=m["bottom"] / height, top=1 - m["top"] / height,
                        wspace=m["between_columns"] / axes_w,
                        hspace=m["between_rows"] / axes_h)


def figure(nrows: int = 1, ncols: int = 1, width: float = 6.4, height: float = 3.6,
           layout: str = "fixed", **kwargs):
    """A new ``Figure`` and its axes, in the project's style.

    ``layout="fixed"`` (default) places the axes inside the margins of
    :data:`FIXED_MARGINS_IN`: no layout pass when the figure is saved (matplotlib's
    constrained layout measures every text first, about 40 % of a figure's save time).
    ``"constrained"`` is for figures with content outside their axes (a legend beside
    them, a colour bar).
    """
    import matplotlib
    from matplotlib.figure import Figure

    if layout not in LAYOUTS:
        raise ValueError(f"layout: expected one of {list(LAYOUTS)}, got {layout!r}")
    global _BACKEND_SET
    if not _BACKEND_SET:  # as before the lazy import: the non-interactive Agg backend
        matplotlib.use("Agg", force=False)
        _BACKEND_SET = True
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(width, height),
                     layout="constrained" if layout == "constrained" else None)
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    if layout == "fixed":
        _fixed_layout(fig, nrows, ncols, width, height)
    return fig, axes


def joint_traces(t, values, ylabel: str, title: str, labels=None, scale: float = 1.0,
                 target=None) -> Figure:
    """Each column of ``values`` against time, optionally with dashed target lines."""
    fig, axes = figure()
    ax = axes[0, 0]
    values = np.atleast_2d(values) * scale
    for j in range(values.shape[1]):
        name = labels[j] if labels else f"$q_{j + 1}$"
        line, = ax.plot(t, values[:, j], label=name)
        if target is not None:
            ax.axhline(np.asarray(target)[j] * scale, color=line.get_color(), ls="--", lw=0.8)
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(ncols=min(values.shape[1], 6), loc="best")
    return fig
