"""Draw the report's figures and its animation while the reproduction still computes.

:class:`StageFigures` is the ``on_stage`` hook of :func:`~pusupu.studies.reproduction.reproduce`
(``pusupu reproduce`` passes it): when a stage whose study has figures finishes, it forks one
process per figure group of that study (:data:`STAGE_GROUPS`) and, after the controllers stage,
one for the animation of the fuzzy-PI run. Each child inherits the study from the parent's
memory (nothing is pickled but the paths and the animation's summary back), draws into the
report folder and exits. The stages compute in the parent meanwhile, so on two cores the
figures take the core the computing leaves free. While the parent computes, at most
``cpus - 1`` children draw at once (a shared semaphore; the others wait without using a
core); when the report stage starts waiting for them, all cores draw.

Forks happen only between stages, in the parent's main thread, when no simulation thread
runs. Where ``fork`` is not available, or :data:`~pusupu.report.figure_set.RENDER_PROCESSES`
is 1, the hook does nothing and :func:`~pusupu.report.write_report` draws every figure itself;
a group whose stage never reached the hook is drawn there too. Either way the files are the
same (``tests/test_reproduce.py``).
"""

from __future__ import annotations

import multiprocessing
import os
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from ..description.robot import Robot
from ..simulation import SimulationResult
from ..studies.comparison import CONTROLLER_LABELS, ControllerComparison
from ..visualization import ExportInfo, export_html
from . import figure_set

#: Motion magnification of the report's animation (the reference moves +-15 mm; the page's
#: legend and section 5 state it).
ANIMATION_MAGNIFY = 4.0
#: The figure groups (:data:`~pusupu.report.figure_set.GROUPS`) each stage's study draws.
STAGE_GROUPS = {"identification": ("identification", "trajectory"),
                "controllers": ("comparison",), "delay and Smith": ("smith",),
                "workspace": ("workspace",), "claim map": ("claim",),
                "redundancy": ("redundancy",)}
#: The stage whose study the animation shows (its fuzzy-PI run).
ANIMATION_STAGE = "controllers"


def draw_animation(robot: Robot, run: SimulationResult, out: Path, quick: bool,
                   run_id: str) -> ExportInfo:
    """The report's standalone Meshcat animation of a run, ``out/animation.html``.

    Args:
        robot: The robot.
        run: The fuzzy-PI run.
        out: The report folder.
        quick: A quick reproduction (15 frames per second instead of 30).
        run_id: The report's run id (shown on the page).
    """
    return export_html(robot, run.t, run.pose_actual, run.forces_actual, run.forces_theory,
                       fps=15.0 if quick else 30.0, path=out / "animation.html",
                       magnify=ANIMATION_MAGNIFY,
                       run=f"pusupu reproduce{' --quick' if quick else ''} {run_id}",
                       controller=CONTROLLER_LABELS["fuzzy-pi"])


class _Child:
    """One forked drawing process and the pipe its result comes back on."""

    def __init__(self, ctx: Any, gate: Any, job: Callable[[], Any]):
        self._recv, send = ctx.Pipe(duplex=False)
        self.process = ctx.Process(target=_child_main, args=(gate, job, send), daemon=True)
        self.process.start()
        send.close()
        self._result: tuple[Any, float] | None = None

    def result(self) -> tuple[Any, float]:
        """What the job returned and its wall time [s] (re-raising the child's error)."""
        if self._result is None:
            try:
                status, value, wall = self._recv.recv()
            except EOFError:
                status, value, wall = "error", f"exit code {self.process.exitcode}", 0.0
            self.process.join()
            self._recv.close()
            if status != "ok":
                raise RuntimeError(f"a report drawing process failed: {value}")
            self._result = (value, wall)
        return self._result

    def stop(self) -> None:
        """End the process if it still runs (the report was abandoned)."""
        if self.process.is_alive():
            self.process.terminate()
        self.process.join()
        self._recv.close()


def _child_main(gate: Any, job: Callable[[], Any], send: Connection) -> None:
    """A child's body: wait for a drawing slot, run the job, send its result back."""
    with gate:
        t0 = time.perf_counter()
        try:
            value = job()
        except BaseException:  # noqa: BLE001 - the parent re-raises it with its traceback
            send.send(("error", traceback.format_exc(), 0.0))
        else:
            send.send(("ok", value, time.perf_counter() - t0))
    send.close()


class StageFigures:
    """Figures and the animation drawn on forked processes as the stages finish.

    Use it as a context manager around the reproduction and the report (leaving the block
    ends any child still drawing) and pass it as ``reproduce(..., on_stage=...)`` and
    ``write_report(..., early=...)``.

    Args:
        robot: The robot (the animation's).
        out: The report folder being written (an :class:`~pusupu.io.OutputFolder`'s path).
        quick: A quick reproduction.
        run_id: The report's run id.
    """

    def __init__(self, robot: Robot, out: Path, quick: bool, run_id: str):
        self.robot, self.out, self.quick, self.run_id = robot, Path(out), quick, run_id
        self.t0 = time.perf_counter()
        n = figure_set.RENDER_PROCESSES or os.cpu_count() or 1
        self.enabled = n > 1 and "fork" in multiprocessing.get_all_start_methods()
        self._ctx = multiprocessing.get_context("fork") if self.enabled else None
        self._cpus = n
        self._while_computing = max(1, n - 1)
        self._gate = self._ctx.Semaphore(self._while_computing) if self._ctx else None
        self._groups: dict[str, _Child] = {}
        self._animation: _Child | None = None
        if self.enabled:  # once here, not in every child
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot  # noqa: F401

    def __call__(self, stage: str, study: object) -> None:
        """Start drawing what ``stage``'s study shows (the ``on_stage`` hook)."""
        if not self.enabled:
            return
        if stage == ANIMATION_STAGE and isinstance(study, ControllerComparison):
            run = study.runs["fuzzy-pi"]
            self._animation = self._fork(lambda: draw_animation(
                self.robot, run, self.out, self.quick, self.run_id))
        for group in STAGE_GROUPS.get(stage, ()):
            self._groups[group] = self._fork(self._drawer(group, study))

    def _drawer(self, group: str, study: object) -> Callable[[], list[str]]:
        """A child's job: draw one group of figures from its study."""
        fn = figure_set.GROUPS[group][0]

        def draw() -> list[str]:
            return [str(p) for p in figure_set.checked(group, fn(study, self.out), self.out)]

        return draw

    def _fork(self, job: Callable[[], Any]) -> _Child:
        assert self._ctx is not None
        return _Child(self._ctx, self._gate, job)

    @property
    def groups(self) -> tuple[str, ...]:
        """The figure groups being drawn here."""
        return tuple(self._groups)

    @property
    def animating(self) -> bool:
        """Whether the animation is being drawn here."""
        return self._animation is not None

    def _all_cores(self) -> None:
        """Let every core draw from now on (the computing is over)."""
        if self._gate is not None:
            for _ in range(self._cpus - self._while_computing):
                self._gate.release()
            self._while_computing = self._cpus

    def animation(self) -> tuple[ExportInfo, float]:
        """The animation's summary and the child's wall time for it [s], once written."""
        assert self._animation is not None
        self._all_cores()
        info, wall = self._animation.result()
        return info, wall

    def wait(self) -> dict[str, list[Path]]:
        """The files of each group drawn here, once all are written."""
        self._all_cores()
        return {g: [Path(p) for p in c.result()[0]] for g, c in self._groups.items()}

    def __enter__(self) -> StageFigures:
        return self

    def __exit__(self, *exc: object) -> None:
        """End every child still drawing (after an error; after :meth:`wait` none is left)."""
        for child in [*self._groups.values(), *([self._animation] if self._animation else [])]:
            child.stop()
