"""The delay study's figures: Figs. 13-14 redrawn, paper-literal Fig. 14, limit, compensators.

Paper Sect. 6.3 and issue 31: the held-line runs per branch with the zero line's start-up on an
axis of its own, the predictor-augmented feedback Eq. (47) transfers, force-PI's K_I sweep at
the delay, and the force-step responses of each compensator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..canvas import new_figure
from ..errors import InputError
from ..simulation import SimulationResult
from ..studies.delay_compensators import CompensatorStudy
from ..studies.delay_limit import DelayLimitStudy
from ..studies.smith_feedback import FeedbackTrace
from . import plots
from .plots import _THEORY_STYLE, FIGURE_WIDTH_IN, LEGEND_ROW_IN, _title, legend_below

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Colour of the undelayed reference run.
_REFERENCE: dict[str, Any] = {"color": "0.55", "linewidth": 1.0}
#: Start-up window of the zero-line panel, in delays [-].
STARTUP_DELAYS = 3.0
#: The compensator figure's y range, in step amplitudes (a diverging response is cut there).
STEP_CLIP = 2.5
#: One colour per branch in the start-up panel (neither the runs' blue nor the reference grey).
_BRANCH_COLOURS = ("C1", "C2", "C3", "C4", "C5", "C9")
#: Panel letters.
_LETTERS = "abcdefghijklmnopqrstuvwxyz"
#: One colour per compensator row (matplotlib's ten, then two more).
_COLOURS = (*(f"C{i}" for i in range(10)), "black", "darkgoldenrod")


def _save(fig: Figure, path: str | Path) -> Path:
    return plots._finish(fig, path, False)  # type: ignore[return-value]


def delay_forces_figure(held: SimulationResult, reference: SimulationResult,
                        startup: SimulationResult | None, path: str | Path, title: str) -> Path:
    """Draw :func:`draw_delay_forces` and write it as a PNG; returns its path."""
    return _save(draw_delay_forces(held, reference, startup, title), path)


def draw_delay_forces(held: SimulationResult, reference: SimulationResult,
                      startup: SimulationResult | None, title: str) -> Figure:
    """Figs. 13/14 redrawn: the held-line run per branch, the zero-line start-up on its own axis.

    Top, one panel per branch: the delayed run with the delay line holding the static command
    (no start-up spike, so the axis shows the delay's and the predictor's effect), the
    undelayed run (grey) and the theoretical force (dashed). Bottom, when ``startup`` is given:
    the same delayed run with the line starting at zero, force error per branch over the first
    :data:`STARTUP_DELAYS` delays, on its own axis (its peak sets no other panel's scale).
    When ``held`` itself starts at zero (``delay_initial = "zero"``), the top panels' axes are
    scaled to the samples after that window and say so.

    Raises:
        InputError: Runs of different trajectories, or malformed arrays.
    """
    runs = [held, reference] + ([startup] if startup is not None else [])
    plots._check_results(runs, None, ("forces_actual", "forces_theory"))
    plots._check_same_theory([held, reference])
    height = 10.0 if startup is not None else 7.0
    fig = new_figure((FIGURE_WIDTH_IN, height),
                     margins=(0.9, 0.15, 0.65, 0.6 + 2 * LEGEND_ROW_IN))
    rows = 3 if startup is not None else 2
    grid = fig.add_gridspec(rows, 3, height_ratios=[1.0, 1.0, 1.1][:rows], hspace=0.45,
                            wspace=0.27)
    tau = held.settings.delay
    window_s = STARTUP_DELAYS * tau
    zero = held.settings.delay_initial == "zero" and tau > 0
    line = ("delay line starting at zero, start-up cut from the axis" if zero else
            "delay line holding")
    late = held.t > window_s
    for i in range(6):
        ax = fig.add_subplot(grid[i // 3, i % 3])
        ax.plot(reference.t, reference.forces_actual[:, i], label="no delay", **_REFERENCE)
        ax.plot(held.t, held.forces_actual[:, i], color="C0", linewidth=1.0,
                label=f"{plots.run_label(held)}, {line}")
        ax.plot(held.t, held.forces_theory[:, i], label="theory", **_THEORY_STYLE)
        if zero and late.sum() > 1:
            shown = np.concatenate([held.forces_actual[late, i], reference.forces_actual[:, i],
                                    held.forces_theory[:, i]])
            lo, hi = float(shown.min()), float(shown.max())
            pad = 0.05 * max(hi - lo, 1.0)
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f"$F_{i + 1}$ [N]")
        ax.grid(True, alpha=0.3)
        _title(ax, f"({'abcdef'[i]}) branch {i + 1}")
        if i >= 3:
            ax.set_xlabel("time t [s]")
    if startup is not None:
        ax = fig.add_subplot(grid[2, :])
        window = startup.t <= STARTUP_DELAYS * startup.settings.delay + 1e-12
        err = startup.forces_actual[window] - startup.forces_theory[window]
        for i in range(6):
            ax.plot(startup.t[window], err[:, i], color=_BRANCH_COLOURS[i], linewidth=1.1,
                    label=f"branch {i + 1}")
        ax.axhline(0.0, color="0.4", linewidth=0.6)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("$F_i - F^*_i$ [N]")
        ax.grid(True, alpha=0.3)
        _title(ax, f"(g) start-up with the delay line starting at zero (own axis): force "
                   f"error, peak {np.abs(err).max():.0f} N")
    legend_below(fig, ncols=5)
    fig.suptitle(title)
    return fig


def paper_literal_figure(traces: Sequence[FeedbackTrace], path: str | Path, title: str) -> Path:
    """Draw :func:`draw_paper_literal` and write it as a PNG; returns its path."""
    return _save(draw_paper_literal(traces, title), path)


def draw_paper_literal(traces: Sequence[FeedbackTrace], title: str) -> Figure:
    r"""Fig. 14 read literally: branch 6's predictor-augmented feedback beside the plant's force.

    One row per trace (controller): (a) the PI's feedback :math:`y_{fb}` (Eq. (47)'s output),
    the plant's delayed force, the undelayed run's force and the theory; (b) the feedback and
    the plant's force minus the undelayed run's force, which shows which of the two the paper's
    "same as Fig. 10b" fits.

    Raises:
        InputError: No trace, a trace without samples, or runs of different trajectories.
    """
    if not traces:
        raise InputError("paper_literal_figure: no trace to draw")
    n = len(traces)
    fig = new_figure((FIGURE_WIDTH_IN, 0.8 + 4.1 * n + LEGEND_ROW_IN),
                     margins=(0.9, 0.15, 0.75, 0.6 + LEGEND_ROW_IN), wspace=0.25, hspace=0.32)
    axes = fig.subplots(n, 2, squeeze=False)
    for row, trace in enumerate(traces):
        r, free_run = trace.result, trace.undelayed
        plots._check_results([r, free_run], None, ("forces_actual", "forces_theory"))
        plots._check_same_theory([r, free_run])
        if trace.t.size < 2:
            raise InputError("paper_literal_figure: a trace has fewer than 2 feedback samples")
        k = trace.t.size
        ax_f, ax_d = axes[row]
        free = free_run.forces_actual[:k, 5]
        ax_f.plot(free_run.t[:k], free, label="no delay: plant force", **_REFERENCE)
        ax_f.plot(r.t[:k], r.forces_actual[:k, 5], color="C0", linewidth=1.0,
                  label="delay + Smith: plant force")
        ax_f.plot(trace.t, trace.feedback, color="C3", linewidth=1.1,
                  label="delay + Smith: PI feedback $y_{fb}$ (Eq. 47)")
        ax_f.plot(r.t[:k], r.forces_theory[:k, 5], label="theory", **_THEORY_STYLE)
        ax_f.set_ylabel("$F_6$ [N]")
        name = r.settings.controller
        _title(ax_f, f"({_LETTERS[2 * row]}) {name}, branch 6")
        d = trace.summary()
        ax_d.plot(r.t[:k], r.forces_actual[:k, 5] - free, color="C0", linewidth=1.0)
        ax_d.plot(trace.t, trace.feedback - free, color="C3", linewidth=1.1)
        ax_d.axhline(0.0, color="0.4", linewidth=0.6)
        ax_d.set_ylabel("minus the undelayed force [N]")
        _title(ax_d, f"({_LETTERS[2 * row + 1]}) RMS: feedback "
                     f"{d['rms_feedback_minus_undelayed_N']:.3g} N, plant "
                     f"{d['rms_plant_minus_undelayed_N']:.3g} N")
        for ax in (ax_f, ax_d):
            ax.grid(True, alpha=0.3)
            if row == n - 1:
                ax.set_xlabel("time t [s]")
    legend_below(fig, ncols=4)
    fig.suptitle(title)
    return fig


def stability_limit_figure(study: DelayLimitStudy, path: str | Path) -> Path:
    """Draw :func:`draw_stability_limit` and write it as a PNG; returns its path."""
    return _save(draw_stability_limit(study), path)


def draw_stability_limit(study: DelayLimitStudy) -> Figure:
    """Force-PI's K_I sweep: the linear loop's phase margin and the simulated growth.

    Both panels mark the predicted and the simulated limit; in (b) a filled marker is a run
    judged unstable (diverged runs at the top of the axis).

    Raises:
        InputError: A study without a sweep.
    """
    if not study.rows:
        raise InputError("stability_limit_figure: the study has no sweep rows")
    ki = np.array([r.ki for r in study.rows])
    order = np.argsort(ki)
    fig = new_figure((FIGURE_WIDTH_IN, 5.0), margins=(0.9, 0.15, 0.65, 0.6 + LEGEND_ROW_IN),
                     wspace=0.25)
    ax_m, ax_g = fig.subplots(1, 2, sharex=True)
    pm = np.array([r.phase_margin for r in study.rows])
    ax_m.plot(ki[order], pm[order], "o-", color="C0", label="phase margin (linear loop)")
    ax_m.axhline(0.0, color="0.4", linewidth=0.6)
    ax_m.set_ylabel("phase margin [deg]")
    _title(ax_m, f"(a) linear branch-6 loop, K_P = {study.kp:g}, tau = {study.delay:g} s")
    growth = np.array([r.growth for r in study.rows])
    finite = np.isfinite(growth)
    top = float(np.max(growth[finite])) * 3.0 if finite.any() else 10.0
    shown = np.where(finite, growth, top)
    for r, g in zip(study.rows, shown, strict=True):
        ax_g.plot([r.ki], [g], "o", color="C3", markerfacecolor="C3" if r.unstable else "none")
    ax_g.plot([], [], "o", color="C3", label="simulated unstable (filled)")
    ax_g.axhline(1.0, color="0.4", linewidth=0.6)
    ax_g.set_yscale("log")
    ax_g.set_ylabel("error RMS, last / middle third [-]")
    _title(ax_g, "(b) robot held, force step: error growth (diverged: at the top)")
    for ax in (ax_m, ax_g):
        ax.axvline(study.ki_limit_predicted, color="C0", linestyle="--", linewidth=1.0,
                   label=f"predicted limit {study.ki_limit_predicted:.3g} 1/s")
        ax.axvline(study.ki_limit_simulated, color="C3", linestyle=":", linewidth=1.4,
                   label=f"simulated limit {study.ki_limit_simulated:.3g} 1/s")
        ax.set_xlabel("integral gain $K_I$ [1/s]")
        ax.grid(True, alpha=0.3)
    legend_below(fig, ncols=4)
    fig.suptitle("Force-PI's stability limit in $K_I$ at the transport delay")
    return fig


def compensators_figure(study: CompensatorStudy, path: str | Path) -> Path:
    """Draw :func:`draw_compensators` and write it as a PNG; returns its path."""
    return _save(draw_compensators(study), path)


def _groups(study: CompensatorStudy) -> Sequence[tuple[str, Sequence[int]]]:
    """Panels of rows: the nominal compensators, and the mismatched predictors."""
    nominal = [i for i, r in enumerate(study.rows) if not r.compensator.mismatched]
    mismatched = [i for i, r in enumerate(study.rows) if r.compensator.mismatched
                  or r.compensator.name == "Smith"]
    return (("(a) nominal models", nominal), ("(b) mismatched models (Smith for reference)",
                                               mismatched))


def draw_compensators(study: CompensatorStudy) -> Figure:
    """Branch 6's error after the force step, per compensator (the comparison's settling).

    The band is shaded; a response that leaves :data:`STEP_CLIP` step amplitudes is cut at the
    axis (the bare loop's growing oscillation).

    Raises:
        InputError: A study without rows.
    """
    if not study.rows:
        raise InputError("compensators_figure: the study has no rows")
    amp = abs(study.step[1])
    fig = new_figure((FIGURE_WIDTH_IN, 5.6), margins=(0.9, 0.15, 0.65, 0.6 + 4 * LEGEND_ROW_IN),
                     wspace=0.2)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (name, idx) in zip(axes, _groups(study), strict=True):
        for i in idx:
            r = study.rows[i]
            settle = (f"{r.settling_time:.2f} s" if math.isfinite(r.settling_time) else
                      "not settled" if r.step_completed else "diverged")
            ax.plot(r.step_t, np.clip(r.step_response, -STEP_CLIP * amp, STEP_CLIP * amp),
                    color=_COLOURS[i % len(_COLOURS)], linewidth=1.1,
                    label=f"{r.compensator.name} ({settle})")
        ax.axhspan(-study.band * amp, study.band * amp, color="0.85", zorder=0)
        ax.axhline(0.0, color="0.4", linewidth=0.6)
        ax.set_xlabel("time since the step [s]")
        ax.set_ylim(-STEP_CLIP * amp, STEP_CLIP * amp)
        ax.grid(True, alpha=0.3)
        _title(ax, name)
    axes[0].set_ylabel("$F_6 - F_6^*$ [N]")
    legend_below(fig, ncols=3)
    fig.suptitle(f"Force-PI at K_I = {study.ki:.3g} 1/s through a {study.delay:g} s delay: "
                 f"a {study.step[1]:g} N force step, per compensator")
    return fig
