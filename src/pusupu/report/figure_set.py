"""Draw every figure of the report at once, in worker processes (matplotlib is not thread-safe).

The report's figures (:mod:`pusupu.report.figures`, 17 PNG files) are most of its own wall
time. :func:`render_figures` draws them before the sections are written, one group per study
(the figure functions of :mod:`~pusupu.report.figures`), on :data:`RENDER_PROCESSES` forked
processes: each inherits the reproduction from the parent's memory (nothing is pickled but a
group's name and its file paths back), draws its group and writes its files. Where ``fork``
is not available (macOS and Windows spawn by default) or one process is asked for, the groups
are drawn here, one after the other. Either way the files are the same.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from ..studies.reproduction import Reproduction
from .figures import (
    CLAIM_FIGURES,
    COMPARISON_FIGURES,
    IDENTIFICATION_FIGURES,
    REDUNDANCY_FIGURES,
    SMITH_FIGURES,
    TRAJECTORY_FIGURES,
    WORKSPACE_FIGURES,
    claim_figures,
    comparison_figures,
    identification_figures,
    redundancy_figures,
    smith_figures,
    trajectory_figures,
    workspace_figures,
)

#: Processes drawing the figures (``None``: the CPU count; 1: in this process).
RENDER_PROCESSES: int | None = None

#: Each group of figures: its figure function, the study it draws and the files it writes (in
#: its order), slowest first (so that the long ones start first).
GROUPS: dict[str, tuple[Callable[[Any, Path], list[Path]], Callable[[Reproduction], Any],
                        tuple[str, ...]]] = {
    "identification": (identification_figures, lambda r: r.identification,
                       IDENTIFICATION_FIGURES),
    "comparison": (comparison_figures, lambda r: r.controllers, COMPARISON_FIGURES),
    "workspace": (workspace_figures, lambda r: r.workspace, WORKSPACE_FIGURES),
    "smith": (smith_figures, lambda r: r.smith, SMITH_FIGURES),
    "claim": (claim_figures, lambda r: r.claim, CLAIM_FIGURES),
    "redundancy": (redundancy_figures, lambda r: r.redundancy, REDUNDANCY_FIGURES),
    "trajectory": (trajectory_figures, lambda r: r.identification, TRAJECTORY_FIGURES),
}

#: The reproduction and folder the forked workers draw from (set only while they run).
_JOB: tuple[Reproduction, Path] | None = None


def _draw(group: str) -> list[Path]:
    """One group of figures (in a forked worker: from the reproduction it inherited)."""
    assert _JOB is not None
    rep, out = _JOB
    fn, study, files = GROUPS[group]
    paths = fn(study(rep), out)
    if [Path(p) for p in paths] != [out / f for f in files]:  # the sections link these names
        raise RuntimeError(f"figures {group!r}: wrote {paths}, expected {files} in {out}")
    return paths


def drawn(out: Path, files: tuple[str, ...]) -> list[Path]:
    """The paths of a group's figure files in ``out`` (drawn by :func:`render_figures`)."""
    return [out / f for f in files]


def render_figures(rep: Reproduction, out: Path) -> dict[str, list[Path]]:
    """Draw every figure of the report into ``out``.

    Args:
        rep: The reproduction.
        out: The report folder.

    Returns:
        The files of each group (:data:`GROUPS`), as its figure function returns them.
    """
    global _JOB
    n = RENDER_PROCESSES if RENDER_PROCESSES is not None else (os.cpu_count() or 1)
    n = min(n, len(GROUPS))
    _JOB = (rep, out)
    try:
        if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            return {g: _draw(g) for g in GROUPS}
        with ProcessPoolExecutor(max_workers=n,
                                 mp_context=multiprocessing.get_context("fork")) as pool:
            futures = {g: pool.submit(_draw, g) for g in GROUPS}
            return {g: f.result() for g, f in futures.items()}
    finally:
        _JOB = None
