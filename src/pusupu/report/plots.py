r"""Figures of the paper's Sect. 6 drawn from our own results (PNG, matplotlib Agg).

Each function draws one analogue of a paper figure, writes it as a PNG and returns the path:

* :func:`trajectory_figure` -- Fig. 7: the five pose components of a desired trajectory against
  time, and the platform centre's path in 3-D.
* :func:`identification_figure` -- Fig. 9: T–S model output against the theoretical (Kane
  minimum-norm) force of each branch, with the model error underneath (on the training path,
  and on a held-out test trajectory).
* :func:`forces_figure` -- Figs. 10, 13, 14: actual driving force of each run against the
  theoretical force.
* :func:`force_error_figure` -- Fig. 11: :math:`F_{actual} - F_{theory}` per branch and run.
* :func:`slider_figure` -- Fig. 12: slider positions of the five position branches and their
  errors [mm].
* :func:`internal_force_figure` -- no paper figure: the internal-force component
  :math:`n^T F_{actual}` the paper only describes in words for the delay study ("huge internal
  force", Sect. 6.3).

matplotlib is imported inside the functions (the package must import without it), and figures
are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas
(:func:`pusupu.canvas.new_figure`): nothing is registered with pyplot and the global backend is
left alone.

Readability at the report's width (checked by tests/test_plots.py on every figure of a report):
figures are at most :data:`FIGURE_WIDTH_IN` inches wide at :data:`DPI`, i.e. at most
:data:`PAGE_MAX_WIDTH_PX` pixels, the report page's maximum width, so the browser never shrinks
them; every text is at least :data:`MIN_FONT_PT` points, 11 px at 100 dpi. Legends sit outside
the axes (below them, or in a panel of their own), never over the data; per-panel numbers that
used to be legend entries are in the panel titles.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from ..canvas import new_figure, save_png
from ..errors import InputError
from ..simulation import SimulationResult
from ..simulation.metrics import force_error, internal_force

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Resolution of the PNGs [dots per inch].
DPI = 100
#: Widest figure [in]: FIGURE_WIDTH_IN x DPI = PAGE_MAX_WIDTH_PX, drawn 1:1 in the report.
FIGURE_WIDTH_IN = 12.0
#: The report page's maximum width [CSS px] (index.html's ``max-width``).
PAGE_MAX_WIDTH_PX = 1200
#: Smallest font in a figure [pt]; at DPI = 100 it is 11 px on the page.
MIN_FONT_PT = 8.0
#: Font sizes used [pt]: legends and small panel titles, and everything else's default.
LEGEND_FONT_PT = 9.0
#: Height of one legend row below the axes [in].
LEGEND_ROW_IN = 0.3
#: Relative and absolute [N] tolerance when checking that runs share one theoretical force.
THEORY_RTOL = 1e-6
THEORY_ATOL_N = 1e-6
_PANELS = "abcdef"
_THEORY_STYLE: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 1.4}


# --------------------------------------------------------------------------- helpers


def legend_below(fig: Figure, handles: Sequence[Any] | None = None,
                 labels: Sequence[str] | None = None, ncols: int | None = None) -> Any:
    """One legend for the whole figure, centred at its bottom edge, below every axes.

    The figure's bottom margin must leave it room (:data:`LEGEND_ROW_IN` per row).

    Args:
        fig: The figure.
        handles: Legend handles; default: those of every axes, without repeated labels.
        labels: Their labels; default: each handle's own label.
        ncols: Columns; default: all entries on one row, at most 3 per row.

    Returns:
        The figure legend.
    """
    if handles is None:
        seen: dict[str, Any] = {}
        for ax in fig.get_axes():
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                seen.setdefault(lab, h)
        handles, labels = list(seen.values()), list(seen)
    elif labels is None:
        labels = [h.get_label() for h in handles]
    n = len(handles)
    return fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                      ncols=ncols or min(n, 3), fontsize=LEGEND_FONT_PT, frameon=False,
                      borderaxespad=0.2)


def _finish(fig: Figure, path: str | Path, return_figure: bool) -> Path | tuple[Path, Figure]:
    """Save ``fig`` as PNG at :data:`DPI`; return the path, and the figure when asked."""
    p = save_png(fig, path, DPI)
    return (p, fig) if return_figure else p


def _check_array(name: str, a: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """``a`` as a finite float array of ``shape`` (``None`` = any length >= 2)."""
    arr = np.asarray(a, dtype=float)
    ok = arr.ndim == len(shape) and all(
        s is None or n == s for n, s in zip(arr.shape, shape, strict=True))
    want = "(" + ", ".join("M" if s is None else str(s) for s in shape)
    want += ",)" if len(shape) == 1 else ")"
    if not ok:
        raise InputError(f"{name}: expected shape {want}, got {arr.shape}")
    if arr.shape[0] < 2:
        raise InputError(f"{name}: need at least 2 samples to draw a curve, got {arr.shape[0]}")
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.argwhere(bad)[0][0])
        raise InputError(f"{name}: non-finite value at sample {k}; plot only the finite part")
    return arr


def _check_result(r: object, i: int, fields: Sequence[str]) -> SimulationResult:
    """Validate the fields of run ``i`` that a figure reads (all (M, ...) with one M)."""
    if not isinstance(r, SimulationResult):
        raise InputError(f"results[{i}]: expected a SimulationResult, got {type(r).__name__}")
    t = _check_array(f"results[{i}].t", r.t, (None,))
    m = t.shape[0]
    for f in fields:
        a = getattr(r, f)
        width = None if np.ndim(a) == 1 else 6
        _check_array(f"results[{i}].{f}", a, (m,) if width is None else (m, width))
    return r


def _check_results(results: Sequence[SimulationResult], labels: Sequence[str] | None,
                   fields: Sequence[str]) -> tuple[list[SimulationResult], list[str]]:
    """Non-empty list of valid runs and one label per run."""
    if isinstance(results, SimulationResult):
        results = [results]
    runs = list(results)
    if not runs:
        raise InputError("results: empty sequence; pass at least one SimulationResult")
    runs = [_check_result(r, i, fields) for i, r in enumerate(runs)]
    if labels is None:
        names = [run_label(r) for r in runs]
    else:
        names = [str(s) for s in labels]
        if len(names) != len(runs):
            raise InputError(f"labels: got {len(names)} label(s) for {len(runs)} result(s)")
    return runs, names


def _check_same_theory(runs: Sequence[SimulationResult]) -> None:
    """All runs must share one time base and one theoretical force (it is drawn once)."""
    t0, f0 = runs[0].t, runs[0].forces_theory
    for i, r in enumerate(runs[1:], start=1):
        if r.t.shape != t0.shape or not np.allclose(r.t, t0, rtol=0, atol=1e-9):
            raise InputError(f"results[{i}]: time base differs from results[0] "
                             f"({r.t.size} vs {t0.size} samples); compare runs of the same "
                             f"trajectory, duration and record_dt")
        if not np.allclose(r.forces_theory, f0, rtol=THEORY_RTOL, atol=THEORY_ATOL_N):
            dev = float(np.abs(r.forces_theory - f0).max())
            raise InputError(f"results[{i}]: theoretical force differs from results[0] by up to "
                             f"{dev:.3g} N (different trajectory or robot?); plot them "
                             f"separately")


def run_label(result: SimulationResult) -> str:
    """Legend label of a run from its settings, e.g. ``"fuzzy-pi, τ = 0.2 s, Smith"``."""
    s = result.settings
    parts = [s.controller]
    if s.delay > 0:
        parts.append(f"τ = {s.delay:g} s")
    if s.smith:
        parts.append("Smith")
    if not result.completed:
        parts.append("diverged")
    return ", ".join(parts)


def _title(ax: Axes, text: str, **kwargs: Any) -> None:
    """``ax.set_title`` at an explicit height: skips matplotlib's automatic title placement.

    The automatic placement measures every axes' tick labels at each draw (a fifth of the
    report's drawing time); the hand-made margins leave the titles room.
    """
    ax.set_title(text, y=1.0, **kwargs)


def _grid_box(fig: Figure) -> dict[str, float]:
    """The figure's subplot parameters, for a gridspec of its own."""
    sp = fig.subplotpars
    return {"left": sp.left, "right": sp.right, "top": sp.top, "bottom": sp.bottom,
            "wspace": sp.wspace, "hspace": sp.hspace}


def _math(name: str) -> str:
    """``E_P`` as mathtext (a subscript, narrower than the plain text), ``E`` as it is."""
    return f"${name}$" if "_" in name else name


def _colored_title(ax: Axes, parts: Sequence[tuple[str, str]]) -> None:
    """Text pieces of their own colours above the right end of ``ax`` (a right title)."""
    from matplotlib.offsetbox import AnchoredOffsetbox, HPacker, TextArea

    boxes: list[Any] = [TextArea(text, textprops={"color": color,
                                                  "fontsize": LEGEND_FONT_PT + 1})
                        for text, color in parts]
    box = AnchoredOffsetbox(loc="lower right", child=HPacker(children=boxes, pad=0, sep=8),
                            pad=0.1, frameon=False, bbox_to_anchor=(1.0, 1.0),
                            bbox_transform=ax.transAxes, borderpad=0.2)
    ax.add_artist(box)


def _six_panels(fig: Figure) -> list[Axes]:
    """Six axes in a 2 x 3 grid sharing the time axis, panel (a)..(f) = branch 1..6."""
    axes = fig.subplots(2, 3, sharex=True).ravel().tolist()
    for i, ax in enumerate(axes):
        _title(ax, f"({_PANELS[i]}) branch {i + 1}")
        ax.grid(True, alpha=0.3)
    for ax in axes[3:]:
        ax.set_xlabel("time t [s]")
    return axes


# --------------------------------------------------------------------------- figures


#: Display scale and unit of each pose coordinate (mm for positions, deg for tilts).
_POSE_UNITS = (("x", 1e3, "mm"), ("y", 1e3, "mm"), ("z", 1e3, "mm"),
               ("α", 180.0 / np.pi, "deg"), ("β", 180.0 / np.pi, "deg"))


@overload
def trajectory_figure(t: object, pose: object, path: str | Path, title: str = ..., *,
                      return_figure: Literal[False] = ...) -> Path: ...
@overload
def trajectory_figure(t: object, pose: object, path: str | Path, title: str = ..., *,
                      return_figure: Literal[True]) -> tuple[Path, Figure]: ...
def trajectory_figure(
    t: object, pose: object, path: str | Path,
    title: str = "Desired trajectory: the five pose components and the platform path "
                 "(cf. paper Fig. 7)",
    *, return_figure: bool = False,
) -> Path | tuple[Path, Figure]:
    """Fig. 7 analogue: x, y, z [mm], alpha, beta [deg] against time, and the 3-D path [mm].

    Args:
        t: Sample times of shape (N,) [s].
        pose: Poses of shape (N, 5) (x, y, z [m], alpha, beta [rad]).
        path: Output file; its suffix is replaced by ``.png``.
        title: Figure title.
        return_figure: Also return the Figure (5 time axes, then the 3-D axes).

    Returns:
        The PNG path, or ``(path, figure)`` when ``return_figure``.

    Raises:
        InputError: Wrong shapes, fewer than 2 samples, or non-finite values.
    """
    tt = _check_array("t", t, (None,))
    pp = _check_array("pose", pose, (tt.shape[0], 5))
    fig = new_figure((FIGURE_WIDTH_IN, 6.5), margins=(0.75, 0.2, 0.65, 0.55 + LEGEND_ROW_IN),
                     wspace=0.28, hspace=0.45)
    grid = fig.add_gridspec(2, 3, **_grid_box(fig))
    for j, (name, scale, unit) in enumerate(_POSE_UNITS):
        ax = fig.add_subplot(grid[j // 3, j % 3])
        ax.plot(tt, scale * pp[:, j], color=f"C{j}", linewidth=1.3)
        lo, hi = scale * pp[:, j].min(), scale * pp[:, j].max()
        _title(ax, f"({_PANELS[j]}) {name}: {lo:.3g} .. {hi:.3g} {unit}",
                     fontsize=LEGEND_FONT_PT + 1)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
    ax3 = fig.add_subplot(grid[1, 2], projection="3d")
    mm = 1e3 * pp[:, :3]
    ax3.plot(mm[:, 0], mm[:, 1], mm[:, 2], color="0.2", linewidth=1.2, label="platform centre")
    ax3.scatter(*mm[0], color="tab:green", s=25, label="start")
    ax3.scatter(*mm[-1], color="tab:red", s=25, marker="x", label="end")
    _title(ax3, "(f) platform centre path [mm]", fontsize=LEGEND_FONT_PT + 1)
    ax3.set_xlabel("x [mm]", fontsize=LEGEND_FONT_PT, labelpad=10)
    ax3.set_ylabel("y [mm]", fontsize=LEGEND_FONT_PT, labelpad=10)
    ax3.set_zlabel("z [mm]", fontsize=LEGEND_FONT_PT, labelpad=10)
    ax3.tick_params(labelsize=MIN_FONT_PT)
    legend_below(fig)
    fig.suptitle(title)
    return _finish(fig, path, return_figure)



@overload
def identification_figure(t: object, theory: object, model: object, path: str | Path,
                          title: str = ..., *, return_figure: Literal[False] = ...) -> Path: ...
@overload
def identification_figure(t: object, theory: object, model: object, path: str | Path,
                          title: str = ..., *,
                          return_figure: Literal[True]) -> tuple[Path, Figure]: ...
def identification_figure(
    t: object, theory: object, model: object, path: str | Path,
    title: str = "T–S fuzzy identification of the driving forces (cf. paper Fig. 9)",
    *, return_figure: bool = False,
) -> Path | tuple[Path, Figure]:
    """Fig. 9 analogue: model output against the theoretical force of each branch.

    Panels (a)-(f) are branches 1-6; under each, a short panel shows model minus theory.

    Args:
        t: Sample times of shape (N,) [s].
        theory: Theoretical (Kane minimum-norm) forces of shape (N, 6) [N].
        model: Identified-model forces of shape (N, 6) [N].
        path: Output file; its suffix is replaced by ``.png``.
        title: Figure title.
        return_figure: Also return the :class:`~matplotlib.figure.Figure` (12 axes: forces in
            rows 0 and 2, errors in rows 1 and 3).

    Returns:
        The PNG path, or ``(path, figure)`` when ``return_figure``.

    Raises:
        InputError: Wrong shapes, fewer than 2 samples, or non-finite values.
    """
    tt = _check_array("t", t, (None,))
    n = tt.shape[0]
    th = _check_array("theory", theory, (n, 6))
    mo = _check_array("model", model, (n, 6))
    err = mo - th

    # wspace leaves each error panel's label clear of the panel on its left.
    fig = new_figure((FIGURE_WIDTH_IN, 8.5), margins=(0.75, 0.15, 0.65, 0.55 + LEGEND_ROW_IN),
                     wspace=0.3, hspace=0.28)
    outer = fig.add_gridspec(2, 3, **_grid_box(fig))
    for i in range(6):
        row, col = 2 * (i // 3), i % 3
        inner = outer[i // 3, col].subgridspec(2, 1, height_ratios=[3, 1], hspace=0.12)
        ax = fig.add_subplot(inner[0])
        ax_e = fig.add_subplot(inner[1], sharex=ax)
        ax.plot(tt, th[:, i], label="theory (Kane)", **_THEORY_STYLE)
        ax.plot(tt, mo[:, i], color="tab:blue", linewidth=1.0, label="T–S model")
        _title(ax, f"({_PANELS[i]}) force {i + 1}: error RMS "
                     f"{np.sqrt(np.mean(err[:, i] ** 2)):.3g} N, max "
                     f"{np.abs(err[:, i]).max():.3g} N", fontsize=LEGEND_FONT_PT + 1)
        ax.set_ylabel(f"$F_{i + 1}$ [N]")
        ax.tick_params(labelbottom=False)
        ax.grid(True, alpha=0.3)
        ax_e.plot(tt, err[:, i], color="tab:red", linewidth=0.9,
                  label="error: T–S model - theory")
        ax_e.axhline(0.0, color="0.5", linewidth=0.6)
        ax_e.set_ylabel("err. [N]")  # short: the thin panel is lower than "error [N]"
        ax_e.grid(True, alpha=0.3)
        if row == 2:
            ax_e.set_xlabel("time t [s]")
    legend_below(fig)
    fig.suptitle(title)
    return _finish(fig, path, return_figure)


@overload
def forces_figure(results: Sequence[SimulationResult], path: str | Path,
                  labels: Sequence[str] | None = ..., title: str = ..., *,
                  return_figure: Literal[False] = ...) -> Path: ...
@overload
def forces_figure(results: Sequence[SimulationResult], path: str | Path,
                  labels: Sequence[str] | None = ..., title: str = ..., *,
                  return_figure: Literal[True]) -> tuple[Path, Figure]: ...
def forces_figure(
    results: Sequence[SimulationResult], path: str | Path,
    labels: Sequence[str] | None = None,
    title: str = "Actual vs theoretical driving forces (cf. paper Figs. 10, 13, 14)",
    *, return_figure: bool = False,
) -> Path | tuple[Path, Figure]:
    """Figs. 10/13/14 analogue: actual driving force of each run against the theory.

    The theoretical force (shared by all runs, drawn once, dashed black) and the ball-screw
    force of each run, one panel per branch.

    Args:
        results: Runs of the same trajectory (one time base, one theoretical force).
        path: Output file; its suffix is replaced by ``.png``.
        labels: One legend label per run; default from each run's settings (:func:`run_label`).
        title: Figure title.
        return_figure: Also return the Figure (6 axes).

    Returns:
        The PNG path, or ``(path, figure)`` when ``return_figure``.

    Raises:
        InputError: Empty ``results``, a label count that does not match, malformed arrays, or
            runs whose time base or theoretical force differ.
    """
    runs, names = _check_results(results, labels, ("forces_actual", "forces_theory"))
    _check_same_theory(runs)
    fig = new_figure((FIGURE_WIDTH_IN, 7.0), margins=(0.9, 0.15, 0.65, 0.55 + LEGEND_ROW_IN),
                     wspace=0.25, hspace=0.2)
    axes = _six_panels(fig)
    for i, ax in enumerate(axes):
        for r, name in zip(runs, names, strict=True):
            ax.plot(r.t, r.forces_actual[:, i], linewidth=1.0, label=name)
        ax.plot(runs[0].t, runs[0].forces_theory[:, i], label="theory", **_THEORY_STYLE)
        ax.set_ylabel(f"$F_{i + 1}$ [N]")
    legend_below(fig)
    fig.suptitle(title)
    return _finish(fig, path, return_figure)


@overload
def force_error_figure(results: Sequence[SimulationResult], path: str | Path,
                       labels: Sequence[str] | None = ..., title: str = ..., *,
                       return_figure: Literal[False] = ...,
                       error_names: Sequence[str] | None = ...) -> Path: ...
@overload
def force_error_figure(results: Sequence[SimulationResult], path: str | Path,
                       labels: Sequence[str] | None = ..., title: str = ..., *,
                       return_figure: Literal[True],
                       error_names: Sequence[str] | None = ...) -> tuple[Path, Figure]: ...
def force_error_figure(
    results: Sequence[SimulationResult], path: str | Path,
    labels: Sequence[str] | None = None,
    title: str = "Driving-force error $F_{actual} - F_{theory}$ (cf. paper Fig. 11)",
    *, return_figure: bool = False, error_names: Sequence[str] | None = None,
) -> Path | tuple[Path, Figure]:
    """Fig. 11 analogue: force error of each run, one panel per branch.

    Each panel's legend gives the run's mean absolute error E_i (paper Table 1,
    :func:`pusupu.simulation.metrics.force_error`).

    Args:
        results: Runs to compare (each against its own theoretical force).
        path: Output file; its suffix is replaced by ``.png``.
        labels: One legend label per run; default from each run's settings.
        title: Figure title.
        return_figure: Also return the Figure (6 axes).
        error_names: The name of each run's E in the panels (the report's E_P, E_T); default
            ``E``.

    Returns:
        The PNG path, or ``(path, figure)`` when ``return_figure``.

    Raises:
        InputError: Empty ``results``, a label count that does not match, or malformed arrays.
    """
    runs, names = _check_results(results, labels, ("forces_actual", "forces_theory"))
    e_names = list(error_names) if error_names is not None else ["E"] * len(runs)
    if len(e_names) != len(runs):
        raise InputError(f"error_names: {len(e_names)} names for {len(runs)} runs")
    fig = new_figure((FIGURE_WIDTH_IN, 7.5), margins=(0.8, 0.15, 0.65, 0.55 + LEGEND_ROW_IN),
                     wspace=0.27, hspace=0.2)
    axes = _six_panels(fig)
    errors = [force_error(r) for r in runs]
    for i, ax in enumerate(axes):
        for k, (r, name) in enumerate(zip(runs, names, strict=True)):
            ax.plot(r.t, r.forces_actual[:, i] - r.forces_theory[:, i], linewidth=1.0,
                    color=f"C{k}", label=name)
        ax.axhline(0.0, color="0.4", linewidth=0.6)
        ax.set_ylabel(f"$F_{i + 1} - F^*_{i + 1}$ [N]")
        _title(ax, "")
        _title(ax, f"({_PANELS[i]}) branch {i + 1}", loc="left")
        _colored_title(ax, [(f"{_math(e_names[k])} = {e[i]:.3g} N", f"C{k}")
                            for k, e in enumerate(errors)])
    legend_below(fig)
    fig.suptitle(title)
    return _finish(fig, path, return_figure)


@overload
def slider_figure(result: SimulationResult, path: str | Path, title: str = ..., *,
                  return_figure: Literal[False] = ...) -> Path: ...
@overload
def slider_figure(result: SimulationResult, path: str | Path, title: str = ..., *,
                  return_figure: Literal[True]) -> tuple[Path, Figure]: ...
def slider_figure(
    result: SimulationResult, path: str | Path,
    title: str = "Slider positions of the position branches (cf. paper Fig. 12)",
    *, return_figure: bool = False,
) -> Path | tuple[Path, Figure]:
    """Fig. 12 analogue: (a) slider positions and references, (b) position errors, in mm.

    Only branches 1-5 are drawn: branch 6 is force controlled and has no position reference
    to track (paper Fig. 12 likewise shows five branches).

    Args:
        result: One run.
        path: Output file; its suffix is replaced by ``.png``.
        title: Figure title.
        return_figure: Also return the Figure (2 axes).

    Returns:
        The PNG path, or ``(path, figure)`` when ``return_figure``.

    Raises:
        InputError: Not a SimulationResult, or malformed arrays.
    """
    r = _check_result(result, 0, ("sliders", "slider_ref"))
    mm = 1e3  # [mm/m]
    pos, ref = r.sliders[:, :5] * mm, r.slider_ref[:, :5] * mm
    err = pos - ref
    fig = new_figure((FIGURE_WIDTH_IN, 5.5),
                     margins=(0.8, 0.15, 0.65, 0.55 + 2 * LEGEND_ROW_IN), wspace=0.22)
    ax_p, ax_e = fig.subplots(1, 2)
    colors = [f"C{i}" for i in range(5)]
    for i in range(5):
        ax_p.plot(r.t, pos[:, i], color=colors[i], linewidth=1.2,
                  label=f"slider {i + 1} (max error {np.abs(err[:, i]).max():.2f} mm)")
        ax_p.plot(r.t, ref[:, i], color=colors[i], linestyle=":", linewidth=1.6)
        ax_e.plot(r.t, err[:, i], color=colors[i], linewidth=1.0)
    ax_p.plot([], [], color="0.3", linestyle=":", label="reference (dotted)")
    _title(ax_p, f"(a) slider positions, {run_label(r)}")
    ax_p.set_ylabel("slider position s [mm]")
    _title(ax_e, "(b) slider position errors")
    ax_e.set_ylabel("position error $s - s_{ref}$ [mm]")
    ax_e.axhline(0.0, color="0.4", linewidth=0.6)
    for ax in (ax_p, ax_e):
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
    legend_below(fig)
    fig.suptitle(title)
    return _finish(fig, path, return_figure)


@overload
def internal_force_figure(results: Sequence[SimulationResult], path: str | Path,
                          labels: Sequence[str] | None = ..., title: str = ..., *,
                          return_figure: Literal[False] = ...) -> Path: ...
@overload
def internal_force_figure(results: Sequence[SimulationResult], path: str | Path,
                          labels: Sequence[str] | None = ..., title: str = ..., *,
                          return_figure: Literal[True]) -> tuple[Path, Figure]: ...
def internal_force_figure(
    results: Sequence[SimulationResult], path: str | Path,
    labels: Sequence[str] | None = None,
    title: str = "Internal force $n^T F_{actual}$ (delay / Smith study, Sect. 6.3)",
    *, return_figure: bool = False,
) -> Path | tuple[Path, Figure]:
    r"""Internal-force component :math:`n^T F_{actual}` of each run over time.

    The theoretical minimum-norm forces have no internal component, so the ideal curve is
    zero; the legend gives each run's peak :math:`|n^T F|`.

    Args:
        results: Runs to compare.
        path: Output file; its suffix is replaced by ``.png``.
        labels: One legend label per run; default from each run's settings.
        title: Figure title.
        return_figure: Also return the Figure (1 axes).

    Returns:
        The PNG path, or ``(path, figure)`` when ``return_figure``.

    Raises:
        InputError: Empty ``results``, a label count that does not match, or malformed arrays.
    """
    runs, names = _check_results(results, labels, ("forces_actual", "internal_direction"))
    fig = new_figure((10.0, 5.0), margins=(0.8, 0.15, 0.45, 0.55 + 2 * LEGEND_ROW_IN))
    ax = fig.subplots()
    for r, name in zip(runs, names, strict=True):
        f = internal_force(r)
        ax.plot(r.t, f, linewidth=1.1, label=f"{name} (peak {np.abs(f).max():.3g} N)")
    ax.axhline(0.0, label="theory (0)", **_THEORY_STYLE)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("internal force $n^T F$ [N]")
    ax.grid(True, alpha=0.3)
    legend_below(fig, ncols=2)
    _title(ax, title)
    return _finish(fig, path, return_figure)
