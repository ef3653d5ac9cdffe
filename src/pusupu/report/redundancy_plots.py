"""The redundancy study's figure: internal force against assembly-error size, per controller."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..canvas import new_figure
from ..errors import InputError
from ..studies.redundancy import RedundancyStudy
from . import plots
from .plots import LEGEND_ROW_IN, _title, legend_below

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Line style per controller (the hybrid schemes solid, the all-position ones dashed).
_STYLE = {"force-pi": ("C0", "-", "o"), "fuzzy-pi": ("C1", "-", "s"),
          "position": ("C3", "--", "^"), "internal-force": ("C2", "--", "v")}
#: Floor of the log axis [N] (a run with no internal force is drawn there).
FLOOR_N = 0.1


def redundancy_figure(study: RedundancyStudy, path: str | Path) -> Path:
    """Draw :func:`draw_redundancy` and write it as a PNG; returns its path."""
    return plots._finish(draw_redundancy(study), path, False)  # type: ignore[return-value]


def draw_redundancy(study: RedundancyStudy) -> Figure:
    """Late and peak |n . F| [N] against the error size [mm]: one panel per transmission case.

    Solid markers: the seed mean of the last tenth's mean |n . F| (what the controller holds or
    ramps to); open markers: the seed mean of the peak (start-up included). Log y axis,
    values below :data:`FLOOR_N` drawn at it.

    Raises:
        InputError: A study without runs.
    """
    if not study.runs:
        raise InputError("redundancy_figure: the study has no runs")
    cases = study.compliance
    fig = new_figure((12.0, 5.2), margins=(0.85, 0.2, 0.5, 0.6 + 2 * LEGEND_ROW_IN),
                     wspace=0.18)
    axes = fig.subplots(1, len(cases), sharey=True, squeeze=False)[0]
    mm = 1e3 * np.asarray(study.sizes)
    for ax, comp in zip(axes, cases, strict=True):
        for c in study.controllers:
            color, line, marker = _STYLE.get(c, ("C7", ":", "x"))
            late = np.maximum(study.mean(c, comp, "internal_late"), FLOOR_N)
            peak = np.maximum(study.mean(c, comp, "internal_peak"), FLOOR_N)
            ax.plot(mm, late, color=color, linestyle=line, marker=marker,
                    label=f"{c}: late (last tenth)")
            ax.plot(mm, peak, color=color, linestyle="none", marker=marker,
                    markerfacecolor="none", label=f"{c}: peak")
        ax.set_yscale("log")
        ax.set_xlabel("assembly-error size [mm] (each component uniform in +-size)")
        ax.grid(True, which="both", alpha=0.3)
        _title(ax, "compliant ball screws" if comp else "rigid transmissions")
    axes[0].set_ylabel("internal force $|n^T F|$ [N]")
    legend_below(fig, ncols=4)
    return fig
