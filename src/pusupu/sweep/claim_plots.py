"""The claim map's heat map: in how many branches fuzzy-PI wins, over every grid point.

Columns are the combinations of the first varied settings (in axis order; as many as keep the
map roughly square), rows the combinations of the others; a cell's colour is the number of
branches (0-6) in which fuzzy-PI has the smaller force error, and, when the map is small
enough, its text gives that count and the mean improvement (E_P - E_T) / E_P. A blank cell with
a red x is a point where a run diverged. Used by the claim SPECs of ``pusupu sweep``; the
report draws its fixed slice from the same cells (:mod:`pusupu.studies.claim_grid`).
matplotlib is imported inside the function.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..canvas import new_figure, save_png
from ..studies.claim_grid import claim_grid
from ..studies.claim_map import ClaimRow
from .plots import DPI

#: Largest map whose cells get their text.
ANNOTATE_CELLS = 160


def claim_map_figure(rows: Sequence[ClaimRow], axes: Mapping[str, Sequence[Any]],
                     path: str | Path, col_axes: int | None = None, title: str = "") -> Path:
    """Draw the claim heat map of a grid of claim points and write it as PNG (any size).

    Args:
        rows: One row per grid point.
        axes: The varied settings and their values.
        path: The PNG file.
        col_axes: How many of the first axes make the columns (the others the rows); default
            :func:`~pusupu.studies.claim_grid.default_col_axes`.
        title: Figure title.

    Returns:
        The PNG path.
    """
    g = claim_grid(rows, axes, col_axes)
    n_rows, n_cols = g.wins.shape
    wide = n_cols > 10  # one rotated line per column, else stacked labels
    w_in = 1.6 + (0.3 if wide else 0.75) * n_cols + 1.2 * max(len(g.row_names), 1)
    h_in = 1.6 + 0.32 * n_rows + (1.6 if wide else 0.5 * len(g.col_names))
    fig = new_figure((min(max(w_in, 7.0), 16.0), min(max(h_in, 3.0), 24.0)),
                     layout="constrained")
    ax = fig.add_subplot()
    im = ax.imshow(g.wins, cmap="RdYlGn", vmin=0, vmax=6, aspect="auto",
                   interpolation="nearest")
    ax.set_xticks(range(n_cols), [g.col_label(j, ", " if wide else "\n") for j in range(n_cols)],
                  fontsize=7, rotation=90 if wide else 0)
    ax.xaxis.tick_top()
    ax.set_yticks(range(n_rows), [g.row_label(i) for i in range(n_rows)], fontsize=7)
    if g.wins.size <= ANNOTATE_CELLS:
        for i, j in itertools.product(range(n_rows), range(n_cols)):
            if np.isfinite(g.wins[i, j]):
                ax.text(j, i, f"{g.wins[i, j]:.0f}/6\n{100 * g.gain[i, j]:+.0f}%", ha="center",
                        va="center", fontsize=6.5)
    for i, j in zip(*np.nonzero(g.failed), strict=True):
        ax.text(j, i, "x", ha="center", va="center", color="red", fontsize=12,
                fontweight="bold")
    fig.colorbar(im, ax=ax, label="branches fuzzy-PI wins", shrink=0.8, ticks=range(7))
    n_ok = int(np.isfinite(g.wins).sum())
    all6 = int((g.wins == 6).sum())
    fig.suptitle(title or f"Fuzzy-PI better in all six branches in {all6} of {n_ok} points\n"
                 f"(cell: branches won, mean (E_P - E_T) / E_P)", fontsize=9)
    return save_png(fig, path, DPI)


def claim_rows(points: Sequence[Any], results: Mapping[str, Any]) -> list[ClaimRow]:
    """Claim rows of a sweep's points and their stored results (missing: failed rows)."""
    out = []
    for p in points:
        r = results.get(p.key)
        ok = r is not None and r.stable and not any(
            isinstance(v, float) and math.isnan(v) for k, v in r.metrics.items()
            if k in ("fuzzy_wins", "mean_gain"))
        out.append(ClaimRow(values=tuple(p.values),
                            columns=dict(r.metrics) if ok and r is not None else {},
                            error="" if ok else (r.error if r is not None else "no result")))
    return out
