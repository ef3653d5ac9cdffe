"""The report's claim-map figure: the fixed slice as a heat map, readable at the page's width.

The cells come from :func:`pusupu.studies.claim_grid.claim_grid` (the sweep draws the whole map
with the same layout); here they are drawn in the report's style (:mod:`pusupu.report.plots`):
at most :data:`~pusupu.report.plots.FIGURE_WIDTH_IN` wide, every text at least
:data:`~pusupu.report.plots.MIN_FONT_PT`, fixed margins (:func:`pusupu.canvas.new_figure`),
saved through the report's ``_finish``. matplotlib is imported by those helpers, inside them.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import TYPE_CHECKING, overload

import numpy as np

from ..canvas import new_figure
from ..studies.claim_grid import claim_grid
from ..studies.claim_map import ClaimMapStudy
from . import plots

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Height of one row of cells [in], and of one line of the column labels [in].
ROW_IN = 0.62
LABEL_LINE_IN = 0.17
#: Font of the cell texts [pt] (the minimum is plots.MIN_FONT_PT).
CELL_FONT_PT = 8.5
#: What the short column and row labels of :func:`pusupu.studies.claim_grid.short_label` mean
#: (printed under the map, one line each, only for the labels the map uses).
LABEL_KEY = {
    "(a) T-S fb": "(a) T-S fb: the T–S model of F6 at the measured pose is the fuzzy-PI's "
                  "feedback, e = F6* - F6_hat (the default reading of the paper's Fig. 4)",
    "(b) T-S ref": "(b) T-S ref: the T–S model is the PI's reference, the measured force its "
                   "feedback, e = F6_hat - F6_meas",
    "with ff": "with ff: the theoretical force F6* is fed forward and the PI corrects it",
    "no ff (c)": "no ff (c): no feed-forward, the PI output is the current command (reading (c))",
    "speed x": "speed xk: the reference trajectory run k times faster",
    "ampl x": "ampl xk: the reference motion's amplitude scaled by k",
    "bias ": "bias: constant offset of the branch-6 force sensor",
    "F_c ": "F_c: Coulomb friction force of each slider",
    "f_c ": "f_c: force-sensor bandwidth",
    "noise ": "noise: standard deviation of the force sensor's white noise",
}


@overload
def claim_map_figure(study: ClaimMapStudy, path: str | Path) -> Path: ...
@overload
def claim_map_figure(study: ClaimMapStudy, path: str | Path,
                     return_figure: bool) -> Path | tuple[Path, Figure]: ...
def claim_map_figure(study: ClaimMapStudy, path: str | Path,
                     return_figure: bool = False) -> Path | tuple[Path, Figure]:
    """Branches where fuzzy-PI wins, and the mean improvement, at each point of the slice.

    Args:
        study: The claim map (its axes: the first ones make the columns).
        path: The PNG file.
        return_figure: Also return the figure (for the readability tests).

    Returns:
        The PNG path (and the figure).
    """
    g = claim_grid(study.rows, study.axes)
    n_rows, n_cols = g.wins.shape
    labels = [g.col_label(j) for j in range(n_cols)] + [g.row_label(i) for i in range(n_rows)]
    key = [text for short, text in LABEL_KEY.items() if any(short in lab for lab in labels)]
    left, right = 1.9, 1.3
    bottom = 0.2 + LABEL_LINE_IN * 1.15 * len(key)  # the key, one line per label used
    top = 0.5 + LABEL_LINE_IN * len(g.col_names)  # the title, then one label line per axis
    height = top + bottom + ROW_IN * n_rows
    fig = new_figure((plots.FIGURE_WIDTH_IN, height), margins=(left, right, top, bottom))
    ax = fig.add_subplot()
    im = ax.imshow(g.wins, cmap="RdYlGn", vmin=0, vmax=6, aspect="auto",
                   interpolation="nearest")
    ax.set_xticks(range(n_cols), [g.col_label(j) for j in range(n_cols)],
                  fontsize=plots.MIN_FONT_PT)
    ax.xaxis.tick_top()
    ax.set_yticks(range(n_rows), [g.row_label(i) for i in range(n_rows)],
                  fontsize=plots.MIN_FONT_PT)
    for i, j in itertools.product(range(n_rows), range(n_cols)):
        if np.isfinite(g.wins[i, j]):
            ax.text(j, i, f"{g.wins[i, j]:.0f}/6\n{100 * g.gain[i, j]:+.0f} %", ha="center",
                    va="center", fontsize=CELL_FONT_PT)
        elif g.failed[i, j]:
            ax.text(j, i, "diverged", ha="center", va="center", color="red",
                    fontsize=CELL_FONT_PT)
    cax = fig.add_axes((1 - (right - 0.35) / plots.FIGURE_WIDTH_IN, bottom / height,
                        0.18 / plots.FIGURE_WIDTH_IN, ROW_IN * n_rows / height))
    bar = fig.colorbar(im, cax=cax, ticks=range(7))
    bar.ax.tick_params(labelsize=plots.MIN_FONT_PT)
    bar.set_label("branches where fuzzy-PI wins", fontsize=plots.LEGEND_FONT_PT)
    for k, text in enumerate(key):
        fig.text(0.01, (bottom - 0.1 - LABEL_LINE_IN * 1.15 * (k + 0.5)) / height, text,
                 fontsize=plots.MIN_FONT_PT, va="center")
    all6 = int((g.wins == 6).sum())
    fig.suptitle(f"Fuzzy-PI better than force-PI in all six branches at {all6} of "
                 f"{int(np.isfinite(g.wins).sum())} points (cell: branches won, mean "
                 f"(E_P - E_T) / E_P)", fontsize=plots.LEGEND_FONT_PT + 1, y=1 - 0.12 / height)
    return plots._finish(fig, path, return_figure)
