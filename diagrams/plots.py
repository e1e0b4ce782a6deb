"""Plots with one look: labelled axes with units, the papers' quantity names.

Uses matplotlib's object API on figures it creates (no global pyplot state); the style is
set once in :data:`STYLE` and applied with :func:`figure`.  matplotlib is imported on the
first figure, not with this module, so a run that draws nothing (a test, a sweep, the
benchmark's simulations) does not pay its import (about 0.3 s).

No backend is selected and pyplot is never imported: a ``Figure`` saves itself to PNG on
the Agg canvas whatever the backend (the CLI, the workers and the tests need no display).
In a Jupyter kernel, the first :func:`figure` registers PNG as the way IPython shows a
``Figure`` (:func:`show_inline`), so a notebook cell ending in a figure shows the picture.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_INLINE_CHECKED = False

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


def _jupyter_shell():
    """The running IPython shell when this process is a Jupyter kernel, else ``None``.

    IPython is not imported here: outside a kernel (the CLI, a worker, a test) it is not
    in ``sys.modules`` or has no shell with a kernel."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    return shell if getattr(shell, "kernel", None) is not None else None


def show_inline(shell) -> None:
    """Have IPython ``shell`` show every matplotlib ``Figure`` as a PNG image.

    What the inline backend does when pyplot is imported in a kernel, without importing
    pyplot or selecting a backend: the shell's ``image/png`` formatter draws the figure
    (cropped to its content, as the inline backend does). :func:`figure` calls it in a
    Jupyter kernel; call it yourself for another IPython front end that shows images.
    """
    from IPython.core.pylabtools import print_figure
    from matplotlib.figure import Figure

    formatters = getattr(getattr(shell, "display_formatter", None), "formatters", None)
    if not formatters or "image/png" not in formatters:
        raise ValueError(f"shell: expected an IPython shell with an image/png display "
                         f"formatter, got {type(shell).__name__}")
    formatters["image/png"].for_type(
        Figure, lambda fig: print_figure(fig, fmt="png", base64=True))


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
    global _INLINE_CHECKED
    if not _INLINE_CHECKED:
        _INLINE_CHECKED = True
        shell = _jupyter_shell()
        if shell is not None:
            show_inline(shell)
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(width, height),
                     layout="constrained" if layout == "constrained" else None)
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    if layout == "fixed":
        _fixed_layout(fig, nrows, ncols, width, height)
    return fig, axes


def joint_traces(t, values=None, ylabel: str = "", title: str = "", labels=None,
                 scale: float = 1.0, target=None) -> Figure:
    """Each column of ``values`` against time ``t``, optionally with dashed target lines.

    ``t`` and ``values`` are arrays (``values``: one row per time, one column per joint),
    or one :class:`diagrams.simulation.Signal`: ``joint_traces(signal, ylabel, title)``
    plots its ``data`` against its ``t`` (``values`` left out), and
    ``joint_traces(t, signal, ...)`` plots ``signal.data`` (its ``t`` must have as many
    samples; ``t=None`` takes the signal's). Anything else is a ``TypeError``, values of
    the wrong shape a ``ValueError``, each naming the argument.
    """
    from diagrams.simulation import Signal  # here: importing plots does not load Drake

    if isinstance(t, Signal):
        if isinstance(values, str):  # joint_traces(signal, ylabel, title): no values
            if ylabel and title:
                raise TypeError("joint_traces(signal, ylabel, title): a Signal carries its "
                                f"values; got three labels {values!r}, {ylabel!r}, {title!r}")
            values, ylabel, title = None, values, title or ylabel
        if values is not None:
            raise TypeError("values: t is a Signal, which carries its values; leave values "
                            "out, or pass t=signal.t and values=signal.data")
        t, values = t.t, t.data
    elif isinstance(values, Signal):
        if t is None:
            t = values.t
        elif np.shape(t) != np.shape(values.t):
            raise ValueError(f"t: {np.shape(t)[0] if np.ndim(t) else 'a scalar'} times for a "
                             f"Signal of {len(values.t)} samples; pass t=None to use the "
                             "signal's own times")
        values = values.data
    elif values is None:
        raise TypeError("values: expected the values to plot against t (one column per "
                        "joint), or a diagrams.simulation.Signal as t")
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t: expected a 1-D array of times, got shape {t.shape}")
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] != t.shape[0]:
        raise ValueError(f"values: expected one row per time ({t.shape[0]} rows), got "
                         f"shape {values.shape}")
    values = values * scale
    fig, axes = figure()
    ax = axes[0, 0]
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


def legend_beside(fig, ax, **kwargs) -> None:
    """The legend of ``ax`` to the right of the axes, outside the data (the figure's
    layout becomes constrained, so the legend stays inside the figure)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kwargs)
    fig.set_layout_engine("constrained")


def drop_empty(axes, used: int) -> None:
    """Hide the axes of a grid of small multiples past the first ``used``; the axes above
    a hidden one shows the x tick labels and x label the hidden one would have had."""
    nrows, ncols = axes.shape
    for k in range(used, nrows * ncols):
        r, c = divmod(k, ncols)
        axes[r, c].set_visible(False)
        if r > 0:
            axes[r - 1, c].xaxis.set_tick_params(labelbottom=True)
            axes[r - 1, c].set_xlabel(axes[-1, 0].get_xlabel())
