"""Figures of a sweep table: a heat map of a metric over two parameters, or a line over one.

One panel per combination of the other grid parameters (e.g. one per controller); rows that
share a cell (random draws) are summarised by their median. Cells or points where some run was
unstable are marked with a red x. matplotlib is imported inside the functions and figures live
on their own Agg canvas (no pyplot state).
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..canvas import new_figure, save_png
from ..studies.claim_map import CLAIM_UNITS
from .spec import WORKSPACE_METRICS, GridAxis, PlotSpec, SweepSpec

if TYPE_CHECKING:
    import pandas as pd

#: Resolution of the sweep's PNGs [dots per inch] (the claim map's too).
DPI = 110
#: Largest heat map whose cells get their value written in them.
ANNOTATE_CELLS = 144


def metric_unit(column: str) -> str:
    """Unit of a table column, e.g. ``"N"`` for ``"E6"``, ``"L"`` for ``"volume_L"``."""
    if column in WORKSPACE_METRICS:
        return WORKSPACE_METRICS[column]
    base = re.sub(r"\d$", "", column)
    if base in CLAIM_UNITS and base != "E":
        return CLAIM_UNITS[base]
    if re.fullmatch(r"(E|max_force_error|E_internal|E_common)\d", column) or column in (
            "peak_internal_force", "internal_force_error", "peak_force"):
        return "N"
    if column in ("max_position_error", "rms_position_error", "max_closure_residual",
                  "max_pose_error_x", "max_pose_error_y", "max_pose_error_z"):
        return "m"
    if column in ("max_pose_error_alpha", "max_pose_error_beta"):
        return "rad"
    if column in ("wall_s", "sim_wall_s"):
        return "s"
    return "-"


def facet_names(spec: SweepSpec, plot: PlotSpec) -> list[str]:
    """Grid parameters not on the plot's axes: one panel per combination of their values."""
    return [a.name for a in spec.axes if isinstance(a, GridAxis) and a.name not in
            (plot.x, plot.y)]


def _axis_values(spec: SweepSpec, name: str) -> tuple[Any, ...] | None:
    for a in spec.axes:
        if a.name == name and isinstance(a, GridAxis):
            return a.values
    return None


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _label(facets: list[str], combo: tuple) -> str:
    return ", ".join(f"{k}={_fmt(v)}" for k, v in zip(facets, combo, strict=True))


def plot_path(out_dir: str | Path, plot: PlotSpec) -> Path:
    """``<out_dir>/<metric>_vs_<x>[_<y>].png``."""
    tail = plot.x if plot.y is None else f"{plot.x}_{plot.y}"
    return Path(out_dir) / f"{plot.metric}_vs_{tail}.png"


def plot_sweep(frame: pd.DataFrame, plot: PlotSpec, spec: SweepSpec, out_dir: str | Path) -> Path:
    """Draw one figure of the sweep table and write it as PNG.

    A heat map when ``plot.y`` is set and both axes are grids; a scatter coloured by the
    metric when an axis is drawn at random; a line (one per panel combination) without y.

    Args:
        frame: The sweep table (one row per point).
        plot: Metric and axes.
        spec: The SPEC (which parameters are grids, their value order).
        out_dir: Folder of the PNG.

    Returns:
        The PNG path (:func:`plot_path`).
    """
    facets = facet_names(spec, plot)
    combos = list(itertools.product(*(_axis_values(spec, f) or () for f in facets)))
    ncols = min(len(combos), 3)
    nrows = math.ceil(len(combos) / ncols)
    unit = metric_unit(plot.metric)
    values = frame[plot.metric].to_numpy(dtype=float)
    finite = values[np.isfinite(values)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if plot.y is None:
        fig = new_figure((6.4, 4.2), layout="constrained")
        ax = fig.add_subplot()
        _line(ax, frame, plot, spec, facets, combos)
    else:
        fig = new_figure((4.6 * ncols + 0.8, 3.8 * nrows), layout="constrained")
        axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(len(combos))]
        mappable = None
        for ax, combo in zip(axes, combos, strict=True):
            rows = _select(frame, facets, combo)
            mappable = _heat(ax, rows, plot, spec, vmin, vmax)
            if facets:
                ax.set_title(_label(facets, combo), fontsize=9)
        if mappable is not None:
            fig.colorbar(mappable, ax=axes, label=f"{plot.metric} [{unit}]")
    on_axes_random = any(_axis_values(spec, n) is None for n in (plot.x, plot.y) if n)
    medians = spec.has_random and not on_axes_random  # several draws share each grid cell
    fig.suptitle(f"{spec.name}: {plot.metric} [{unit}]" + (" (median over draws)" if medians
                                                          else ""), fontsize=10)
    return save_png(fig, plot_path(out_dir, plot), DPI)


def _select(frame: pd.DataFrame, facets: list[str], combo: tuple) -> pd.DataFrame:
    mask = np.ones(len(frame), dtype=bool)
    for k, v in zip(facets, combo, strict=True):
        mask &= (frame[k] == v).to_numpy()
    return frame[mask]


def _heat(ax, rows: pd.DataFrame, plot: PlotSpec, spec: SweepSpec, vmin: float, vmax: float):
    assert plot.y is not None
    xs, ys = _axis_values(spec, plot.x), _axis_values(spec, plot.y)
    stable = rows["stable"].astype(bool).to_numpy()
    if xs is None or ys is None:  # a random axis: scatter
        sc = ax.scatter(rows[plot.x], rows[plot.y], c=rows[plot.metric], vmin=vmin, vmax=vmax,
                        cmap="viridis", s=22)
        bad = rows[~stable]
        ax.scatter(bad[plot.x], bad[plot.y], marker="x", color="red", s=30)
        ax.set_xlabel(plot.x)
        ax.set_ylabel(plot.y)
        return sc
    grid = np.full((len(ys), len(xs)), np.nan)
    unstable = np.zeros_like(grid, dtype=bool)
    for (iy, y), (ix, x) in itertools.product(enumerate(ys), enumerate(xs)):
        cell = rows[(rows[plot.x] == x).to_numpy() & (rows[plot.y] == y).to_numpy()]
        if len(cell):
            v = cell[plot.metric].to_numpy(dtype=float)
            grid[iy, ix] = np.nanmedian(v) if np.isfinite(v).any() else np.nan
            unstable[iy, ix] = not cell["stable"].astype(bool).all()
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax,
                   interpolation="nearest")
    ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs], rotation=45 if len(xs) > 6 else 0,
                  fontsize=8)
    ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys], fontsize=8)
    ax.set_xlabel(plot.x)
    ax.set_ylabel(plot.y)
    for iy, ix in zip(*np.nonzero(unstable), strict=True):
        ax.text(ix, iy, "x", ha="center", va="center", color="red", fontsize=12,
                fontweight="bold")
    if grid.size <= ANNOTATE_CELLS:
        span = vmax - vmin if vmax > vmin else 1.0
        for iy, ix in zip(*np.nonzero(np.isfinite(grid) & ~unstable), strict=True):
            bright = (grid[iy, ix] - vmin) / span > 0.6  # viridis turns light: write in black
            ax.text(ix, iy, f"{grid[iy, ix]:.3g}", ha="center", va="center", fontsize=7,
                    color="black" if bright else "white")
    return im


def _line(ax, frame: pd.DataFrame, plot: PlotSpec, spec: SweepSpec, facets: list[str],
          combos: list[tuple]) -> None:
    xs = _axis_values(spec, plot.x)
    for combo in combos:
        rows = _select(frame, facets, combo)
        label = _label(facets, combo) or None
        if xs is None:  # random x: every draw is a point
            ax.plot(rows[plot.x], rows[plot.metric], "o", ms=4, label=label)
            bad = rows[~rows["stable"].astype(bool)][plot.x].to_numpy(dtype=float)
        else:
            numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
            pos = np.asarray(xs, dtype=float) if numeric else np.arange(len(xs))
            med = []
            bad_pos = []
            for i, x in enumerate(xs):
                cell = rows[(rows[plot.x] == x).to_numpy()]
                v = cell[plot.metric].to_numpy(dtype=float)
                med.append(np.nanmedian(v) if np.isfinite(v).any() else np.nan)
                if len(cell) and not cell["stable"].astype(bool).all():
                    bad_pos.append(pos[i])
            ax.plot(pos, med, "o-", ms=4, label=label)
            bad = np.asarray(bad_pos, dtype=float)
        if len(bad):
            ax.plot(bad, np.zeros(len(bad)), "x", color="red", ms=8, mew=2,
                    transform=ax.get_xaxis_transform(), clip_on=False,
                    label=f"unstable ({label})" if label else "unstable")
    if xs is not None and not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                  for v in xs):
        ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs], fontsize=8)
    ax.set_xlabel(plot.x)
    ax.set_ylabel(f"{plot.metric} [{metric_unit(plot.metric)}]")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
