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


def checked(group: str, paths: list[Path], out: Path) -> list[Path]:
    """``paths``, which a group's figure function wrote, if they are some of its files in order.

    Raises:
        RuntimeError: A file the report does not link (by name) or in another order.
    """
    files = GROUPS[group][2]
    expected = [out / f for f in files]
    if [Path(p) for p in paths] != [p for p in expected if p in paths]:  # linked by these names
        raise RuntimeError(f"figures {group!r}: wrote {paths}, expected some of {files} in "
                           f"this order in {out}")
    return paths


def _draw(group: str) -> list[Path]:
    """One group of figures (in a forked worker: from the reproduction it inherited)."""
    assert _JOB is not None
    rep, out = _JOB
    fn, study, _ = GROUPS[group]
    return checked(group, fn(study(rep), out), out)


def drawn(out: Path, files: tuple[str, ...]) -> list[Path]:
    """The paths of a group's figure files in ``out`` that were drawn.

    A study that did not run a part draws no figure of it.
    """
    return [out / f for f in files if (out / f).exists()]


class FigureJob:
    """Figures being drawn on worker processes while this one does something else.

    :meth:`start` forks the workers (each inherits the reproduction as it is then) for every
    group of :data:`GROUPS` but those in ``skip`` (drawn elsewhere) and returns at once;
    :meth:`wait` collects the files (re-raising a worker's error); leaving a ``with`` block
    stops the workers. Without ``fork``, or with one process, :meth:`start` draws every figure
    before it returns.
    """

    def __init__(self, rep: Reproduction, out: Path, skip: tuple[str, ...] = ()):
        self.rep, self.out = rep, out
        self.groups = tuple(g for g in GROUPS if g not in skip)
        self._pool: ProcessPoolExecutor | None = None
        self._futures: dict[str, Any] = {}
        self._done: dict[str, list[Path]] = {}

    def start(self) -> FigureJob:
        """Start drawing (or draw, in this process: see the class)."""
        global _JOB
        n = RENDER_PROCESSES if RENDER_PROCESSES is not None else (os.cpu_count() or 1)
        n = min(n, len(self.groups))
        _JOB = (self.rep, self.out)
        try:
            if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
                self._done = {g: _draw(g) for g in self.groups}
                return self
            self._pool = ProcessPoolExecutor(max_workers=n,
                                             mp_context=multiprocessing.get_context("fork"))
            # The workers fork inside these submits: they inherit _JOB.
            self._futures = {g: self._pool.submit(_draw, g) for g in self.groups}
        finally:
            _JOB = None
        return self

    def __enter__(self) -> FigureJob:
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop the workers: those not started are cancelled, running ones finish."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def wait(self) -> dict[str, list[Path]]:
        """The files of each of its groups, once all are written."""
        if self._pool is not None:
            try:
                self._done = {g: f.result() for g, f in self._futures.items()}
            finally:
                self._pool.shutdown(cancel_futures=True)
                self._pool = None
        return self._done


def render_figures(rep: Reproduction, out: Path) -> dict[str, list[Path]]:
    """Draw every figure of the report into ``out`` (:class:`FigureJob`, waited for).

    Args:
        rep: The reproduction.
        out: The report folder.

    Returns:
        The files of each group (:data:`GROUPS`), as its figure function returns them.
    """
    return FigureJob(rep, out).start().wait()
