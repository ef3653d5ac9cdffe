"""The whole paper reproduction as one study: every other study, timed, with the run's notices.

:func:`reproduce` computes; :func:`pusupu.report.write_report` presents (figures, animation,
report.md, index.html, results.json).
"""

from __future__ import annotations

import dataclasses
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy
import pinocchio

from ..description.robot import Robot, load_robot
from ..errors import MissingDependencyError
from ..simulation import SimulationSettings
from .claim_map import CLAIM_SLICE, CLAIM_SLICE_PLANT, ClaimMapStudy, claim_map_study
from .comparison import ControllerComparison, compare_controllers
from .delay_compensators import COMPENSATORS
from .dynamics_check import DynamicsCheck, check_dynamics
from .identification import IdentificationStudy, identification_study
from .identification_loop import TRAINING_RUNS, InLoopStudy, in_loop_study
from .redundancy import REPRODUCTION_SLICE, RedundancyStudy, redundancy_study
from .smith import DELAY_RATIOS, GAIN_RATIOS, SmithStudy, smith_study
from .workspace import WorkspaceStudy, workspace_study

if TYPE_CHECKING:  # an optional dependency: imported when the check runs
    from .cross_engine import MujocoCheck

T = TypeVar("T")

#: The plant of the delay stage: the minimal-coordinate one. The stage is about branch 6's
#: loop, and on its scenarios (both controllers, delay + Smith) the two plants agree to 4e-8 m
#: and 5e-4 N at 0.125 ms (docs/simulation.md); the whole `pusupu smith` differs by at most
#: 0.17 N on a 392 N internal-force peak and 0.006 N in E, the same limits (docs/report.md).
DELAY_STAGE_PLANT = "minimal"
#: The computing stages, in order (the report adds "animation" and "report").
STAGES = ("trajectory and dynamics", "MuJoCo cross-check", "identification", "controllers",
          "delay and Smith", "workspace", "claim map", "redundancy", "identification in the loop")

#: Trajectory samples of the dynamics check and simulated time per run in ``quick`` mode.
QUICK_SAMPLES = 200
QUICK_DURATION = 1.0  # [s]
#: Simulated time of the in-loop stage's training and held-out logs in ``quick`` mode [s].
QUICK_LOG_DURATION = 5.0  # the LPV T–S model has 832 parameters per branch
#: The compensators of a quick reproduction: the bare loop, the predictor, the filtered one.
QUICK_COMPENSATORS = tuple(c for c in COMPENSATORS
                           if c.name in ("none", "Smith", "filtered Smith"))


@dataclass(frozen=True, eq=False)
class Reproduction:
    """Every study of the paper, as one run computed them.

    Attributes:
        robot: The robot.
        quick: Whether the short variant ran (1 s simulations, fewer robustness points).
        dynamics: Kane against Pinocchio (Sect. 2).
        identification: T–S identification (Sect. 3, Fig. 9).
        controllers: Fuzzy-PI against force-PI (Sect. 6.2, Table 1, Figs. 10-12).
        smith: Delay and Smith predictor (Sects. 5, 6.3, Figs. 13-14), on the plant
            :data:`DELAY_STAGE_PLANT` (the minimal one).
        mujoco: MuJoCo (an engine nobody here wrote) against Kane and Pinocchio, or ``None``
            when MuJoCo is not installed (the ``mujoco`` extra).
        workspace: Workspace, conditioning and force maps, ours beside the paper's literal
            layout (coarse grids).
        claim: Where the paper's claim holds: both controllers over the fixed slice
            :data:`~pusupu.studies.claim_map.CLAIM_SLICE` of the claim map, on the plant
            :data:`~pusupu.studies.claim_map.CLAIM_SLICE_PLANT` (the minimal one).
        redundancy: Why redundant actuation needs force control: the four controllers on
            plants with assembly errors (:data:`~pusupu.studies.redundancy.REPRODUCTION_SLICE`).
        in_loop: Models identified on a log of a 10 % heavier plant with friction, in branch 6
            of that plant's loop (:mod:`~pusupu.studies.identification_loop`; the reference
            run's log only, ``pusupu identify --in-loop`` adds the excitation's).
        stage_s: Wall time of each stage of :data:`STAGES` [s].
        notices: Warnings raised during the run, prefixed with their stage, without repeats.
        machine: Python, platform, CPU count and library versions.
    """

    robot: Robot
    quick: bool
    dynamics: DynamicsCheck
    identification: IdentificationStudy
    controllers: ControllerComparison
    smith: SmithStudy
    mujoco: MujocoCheck | None
    workspace: WorkspaceStudy
    claim: ClaimMapStudy
    redundancy: RedundancyStudy
    in_loop: InLoopStudy
    stage_s: dict[str, float]
    notices: tuple[str, ...]
    machine: dict[str, object]

    def to_dict(self) -> dict:
        """JSON-friendly dict of every number (the report adds its own stages)."""
        return {"dynamics": self.dynamics.to_dict()["cases"],
                "mujoco": None if self.mujoco is None else self.mujoco.to_dict(),
                "identification": self.identification.to_dict(),
                "controllers": self.controllers.to_dict(),
                "delay": self.smith.to_dict(),
                "workspace": self.workspace.to_dict(),
                "claim_map": self.claim.to_dict(),
                "redundancy": self.redundancy.to_dict(),
                "in_loop": self.in_loop.to_dict(),
                "notices": list(self.notices), "machine": self.machine, "quick": self.quick,
                "stage_wall_s": dict(self.stage_s)}


def machine() -> dict[str, object]:
    """The machine and library versions a result was computed with."""
    return {"python": sys.version.split()[0], "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "numpy": numpy.__version__, "pinocchio": pinocchio.__version__}


def _mujoco_check(robot: Robot, quick: bool) -> MujocoCheck | None:
    """MuJoCo against Kane and Pinocchio, or None without the ``mujoco`` extra (a notice)."""
    try:
        from .cross_engine import cross_engine_check  # MuJoCo: an optional dependency
    except MissingDependencyError as exc:
        warnings.warn(f"{exc}; the report has no MuJoCo cross-check", UserWarning, stacklevel=2)
        return None
    return cross_engine_check(robot, samples=50 if quick else 200,
                              duration=0.3 if quick else 1.0)


def reproduce(robot: Robot | None = None, quick: bool = False,
              progress: Callable[[str], None] | None = None,
              engine: str | None = None, trajectory: str = "reference",
              on_stage: Callable[[str, object], None] | None = None) -> Reproduction:
    """Run every study of the paper.

    Args:
        robot: The robot (default: the shipped parameters).
        quick: Shorter runs (1 s simulations, 200 trajectory samples, fewer robustness points)
            for smoke tests.
        progress: Called with a line of text at each stage start and end.
        engine: Closed-loop engine of the simulations (``None``: the default for the plant).
        trajectory: The desired path of the closed-loop stages (controllers, delay, claim map):
            a shipped name or a user's trajectory file (:mod:`pusupu.description.trajectory_file`).
        on_stage: Called with each stage's name and its study as soon as it is computed,
            outside its timing and its warnings (``pusupu reproduce`` starts drawing that
            study's figures there: :class:`pusupu.report.stage_figures.StageFigures`).

    Returns:
        The reproduction.
    """
    robot = load_robot() if robot is None else robot
    say = progress or (lambda s: None)
    base = SimulationSettings(duration=QUICK_DURATION if quick else None, trajectory=trajectory)
    ratios = (0.8, 1.2) if quick else DELAY_RATIOS
    gains = (1.0,) if quick else GAIN_RATIOS
    fuzzy_base = dataclasses.replace(base, controller="fuzzy-pi", plant=DELAY_STAGE_PLANT)
    stage_s: dict[str, float] = {}
    notices: list[str] = []
    total = len(STAGES) + 2  # the report's animation and writing stages follow

    def timed(name: str, run: Callable[[], T]) -> T:
        i = len(stage_s) + 1
        say(f"[{i}/{total}] {name} ...")
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = run()
        for w in caught:
            msg = f"{name}: {w.message}"
            if msg not in notices:
                notices.append(msg)
        stage_s[name] = time.perf_counter() - t0
        say(f"[{i}/{total}] {name}: {stage_s[name]:.1f} s")
        if on_stage is not None:
            on_stage(name, value)
        return value

    dyn = timed(STAGES[0], lambda: check_dynamics(
        robot, trajectory_samples=QUICK_SAMPLES if quick else None))
    mujoco_check = timed(STAGES[1], lambda: _mujoco_check(robot, quick))
    ident = timed(STAGES[2], lambda: identification_study(robot))
    ctl = timed(STAGES[3], lambda: compare_controllers(robot, base, engine=engine))
    smith = timed(STAGES[4], lambda: smith_study(
        robot, "fuzzy-pi", 0.2, ("hold", "zero"), fuzzy_base, ratios, gains, engine=engine,
        stability_limit=True, compensators=QUICK_COMPENSATORS if quick else COMPENSATORS,
        paper_literal=True))
    ws = timed(STAGES[5], lambda: workspace_study(robot))
    claim = timed(STAGES[6], lambda: claim_map_study(
        robot, CLAIM_SLICE, dataclasses.replace(base, plant=CLAIM_SLICE_PLANT), engine=engine))
    sizes, seeds, cases, red_duration = REPRODUCTION_SLICE
    red_base = dataclasses.replace(base, duration=QUICK_DURATION if quick else red_duration)
    red = timed(STAGES[7], lambda: redundancy_study(
        robot, red_base, sizes=(sizes[0], sizes[-1]) if quick else sizes, seeds=seeds,
        compliance=cases, engine=engine))
    train = TRAINING_RUNS[0]
    if quick:
        train = dataclasses.replace(train, duration=QUICK_LOG_DURATION)
    loop = timed(STAGES[8], lambda: in_loop_study(
        robot, training=(train,), engine=engine,
        duration=QUICK_DURATION if quick else None))
    return Reproduction(robot=robot, quick=quick, dynamics=dyn, identification=ident,
                        controllers=ctl, smith=smith, mujoco=mujoco_check, workspace=ws,
                        claim=claim, redundancy=red, in_loop=loop, stage_s=stage_s,
                        notices=tuple(notices), machine=machine())
