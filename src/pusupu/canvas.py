"""One way for every plot module to make a matplotlib figure and write it as a PNG.

The report's figures (:mod:`pusupu.report`) and the sweep's (:mod:`pusupu.sweep`) are drawn on
:class:`matplotlib.figure.Figure` objects with their own Agg canvas: nothing is registered with
pyplot, so no figure can leak or pick up a global style, and no display is needed. matplotlib is
imported inside the functions (``import pusupu`` must not import it).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

from .io import atomic_open

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def new_figure(figsize: tuple[float, float], *,
               margins: tuple[float, float, float, float] | None = None,
               layout: Literal["constrained"] | None = None, **adjust: float) -> Figure:
    """A Figure on its own Agg canvas, laid out by fixed margins or by a layout engine.

    Args:
        figsize: (width, height) [in].
        margins: (left, right, top, bottom) [in] from the figure's edges; ``None``: the
            fractions in ``adjust`` (or matplotlib's defaults).
        layout: ``"constrained"`` to let matplotlib place the axes (the sweep's figures, whose
            panel counts vary); ``None`` for fixed margins (the report's: the constrained layout
            took 40 % of the report's drawing time).
        **adjust: :meth:`~matplotlib.figure.Figure.subplots_adjust` keywords (``wspace``,
            ``hspace``, or margins as fractions of the figure).

    Returns:
        The empty figure.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    if margins is not None:
        w, h = figsize
        left, right, top, bottom = margins
        adjust = {"left": left / w, "right": 1 - right / w, "top": 1 - top / h,
                  "bottom": bottom / h, **adjust}
    if adjust:
        fig.subplots_adjust(**adjust)
    return fig


def png_path(path: str | Path) -> Path:
    """The output path with a ``.png`` suffix (as :meth:`SimulationResult.save` fixes ``.npz``)."""
    p = Path(path)
    if p.suffix.lower() != ".png":
        p = p.with_suffix(".png")
    return p


def save_png(fig: Figure, path: str | Path, dpi: float) -> Path:
    """Write ``fig`` as a PNG, atomically (a reader never sees half a file).

    Args:
        fig: The figure.
        path: Output file; a suffix other than ``.png`` is replaced by it.
        dpi: Resolution [dots per inch].

    Returns:
        The PNG path.
    """
    p = png_path(path)
    with atomic_open(p) as f:
        fig.savefig(f, dpi=dpi, format="png")
    return p
