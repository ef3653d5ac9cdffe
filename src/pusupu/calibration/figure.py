"""The calibration's figure: each family's residual, the best fit's branches, the profiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..canvas import new_figure, save_png
from .objective import PAPER_E
from .result import IDENTIFIED_WITHIN, CalibrationResult


def calibration_figure(result: CalibrationResult, path: str | Path, dpi: float = 110) -> Path:
    """Draw the calibration's three panels into a PNG.

    (a) each family's best residual (hatched: Fig. 12 broken); (b) the paper's twelve E values
    against the closest family's; (c) every parameter's profile.

    Returns:
        The PNG's path.
    """
    fits = result.fits
    fig = new_figure((12.0, 3.8), margins=(0.7, 0.2, 0.45, 1.0), wspace=0.32)
    ax = fig.subplots(1, 3)
    r = [f.distance.residual for f in fits]
    bars = ax[0].bar(range(len(fits)), r, color=["tab:green" if f.distance.pattern
                                                 else "tab:gray" for f in fits])
    for b, f in zip(bars, fits, strict=True):
        if not f.distance.fig12_holds:
            b.set_hatch("//")
    ax[0].set_xticks(range(len(fits)), [f.name for f in fits], rotation=45, ha="right")
    ax[0].set_ylabel("RMS ln(E / E_paper) [-]")
    ax[0].set_title("(a) best residual (green: pattern; //: Fig. 12 broken)", fontsize=9)
    best = min(fits, key=lambda f: f.distance.objective)
    x = np.arange(12)
    ax[1].semilogy(x, PAPER_E, "ko", label="paper Table 1")
    ax[1].semilogy(x, np.concatenate([best.distance.E_T, best.distance.E_P]), "s",
                   color="tab:blue", label=f"best: {best.name}")
    ax[1].set_xticks(x, [f"T{i}" for i in range(1, 7)] + [f"P{i}" for i in range(1, 7)])
    ax[1].set_ylabel("E [N]")
    ax[1].set_title("(b) E_T (fuzzy-PI), E_P (force-PI) per branch", fontsize=9)
    ax[1].legend(fontsize=8)
    for f in fits:
        for p in f.profiles:
            span = np.linspace(0.0, 1.0, p.values.size)
            ax[2].plot(span, p.objective - p.best_objective, ".-", lw=0.8,
                       label=f"{f.name}: {p.name}")
    ax[2].axhline(IDENTIFIED_WITHIN, color="k", ls=":", lw=0.8)
    ax[2].set_yscale("symlog", linthresh=0.1)
    ax[2].set_xlabel("parameter, low to high bound [-]")
    ax[2].set_ylabel("objective - best [-]")
    ax[2].set_title("(c) profiles (dotted: identified above)", fontsize=9)
    if any(f.profiles for f in fits):
        ax[2].legend(fontsize=6, ncol=2)
    return save_png(fig, path, dpi)
