"""What every figure of :mod:`penrisk.plotting` shares: a new Figure, the Axes to draw
into, and the optional PNG write.

Figures are built as :class:`matplotlib.figure.Figure` objects on the Agg canvas, never
through pyplot, and the library never sets a backend: a script writes them headless, and a
notebook shows a returned Figure inline.
"""

from __future__ import annotations

from pathlib import Path

DPI = 110
"""Resolution of the PNG files [dots per inch]."""


def new_figure(width: float, height: float):
    """A new :class:`~matplotlib.figure.Figure` of ``width`` x ``height`` inches with the
    constrained layout, on an Agg canvas (no pyplot, no backend change)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def root_figure(ax):
    """The top-level Figure that holds ``ax`` (``ax.figure`` unless ``ax`` lies in a
    SubFigure)."""
    try:
        return ax.get_figure(root=True)
    except TypeError:  # matplotlib < 3.10
        fig = ax.figure
        while getattr(fig, "figure", fig) is not fig:
            fig = fig.figure
        return fig


def single_axes(ax, width: float, height: float):
    """``(figure, axes)`` for a one-panel plot: a new figure with one Axes when ``ax`` is
    None, else the Figure that holds ``ax`` and ``ax`` itself."""
    if ax is None:
        fig = new_figure(width, height)
        return fig, fig.subplots()
    return root_figure(ax), ax


def save_figure(fig, path, dpi: int = DPI) -> Path | None:
    """Write ``fig`` to ``path`` as a PNG, atomically (through
    :func:`penrisk.io.files.atomic_path`); nothing when ``path`` is None.  Returns the
    path written, or None."""
    if path is None:
        return None
    from penrisk.io.files import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path


__all__ = ["DPI", "new_figure", "root_figure", "save_figure", "single_axes"]
