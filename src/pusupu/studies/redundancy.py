r"""Why redundant actuation needs force control: internal force against assembly-error size.

Six position-servoed sliders on a five-degree-of-freedom mechanism fight each other when the
real geometry differs from the nominal one the references come from: the rigid closures cannot
follow all six references and the servos' integrators build internal force along n. The study
runs each controller on plants drawn with assembly errors of growing size (the setting
``assembly_error = (size, seed)``, :mod:`pusupu.description.assembly`), with the drives' current
and bus-voltage limits on (``saturation``) and with rigid or compliant transmissions, and
records per run the internal-force RMS and peak :math:`|n \cdot F|`, the platform pose error,
the peak current and the first saturation time. Per controller it fits the seed-mean peak
internal force against the error size (slope, intercept, :math:`R^2`): the physics to be
checked, not assumed, is that all-position control grows with the misfit until the current limit
while the hybrid schemes (branch 6 force-controlled) and the internal-force PI hold it at their
force loop's error.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..description.trajectory_file import desired_path
from ..errors import DivergenceError, InputError
from ..simulation import (
    ScenarioFailure,
    SimulationResult,
    SimulationSettings,
    internal_force,
    simulate,
    simulate_many,
)
from ..simulation.settings import as_settings

#: The controllers compared: the paper's two hybrid schemes and the two all-position ones.
CONTROLLERS = ("force-pi", "fuzzy-pi", "position", "internal-force")
#: Assembly-error sizes [m] (the issue's grid: 0, 0.05, 0.1, 0.3, 1 mm).
SIZES = (0.0, 0.05e-3, 0.1e-3, 0.3e-3, 1.0e-3)
#: Seeds of the random assembly errors of each size > 0.
SEEDS = (0, 1, 2)
#: The reproduction's slice: (sizes [m], seeds, compliance cases, duration [s]); ``pusupu
#: redundancy`` runs the whole grid.
REPRODUCTION_SLICE = ((0.0, 0.1e-3, 0.3e-3, 1.0e-3), (0,), (False,), 3.0)


@dataclass(frozen=True)
class RedundancyRun:
    """One controller on one errored plant.

    Attributes:
        controller: The controller.
        size: Assembly-error size [m].
        seed: Seed of the draw.
        compliance: Whether the transmissions were compliant.
        completed: Whether the run reached its end (else ``error`` says why).
        internal_rms: RMS of the internal force n . F over the run [N].
        internal_peak: Peak |n . F| [N].
        internal_late: Mean |n . F| over the last tenth of the run [N] (what it settled at or
            ramped to).
        position_error: Largest platform position error [m].
        angle_error: Largest platform alpha / beta error [rad].
        peak_current: Largest |q-axis current| of any drive [A].
        first_saturation: Earliest time a drive sat on its limit [s], or ``None``.
        saturated_drives: Number of drives that ever saturated.
        error: The divergence message of a run that stopped, else ``""``.
    """

    controller: str
    size: float
    seed: int
    compliance: bool
    completed: bool
    internal_rms: float
    internal_peak: float
    internal_late: float
    position_error: float
    angle_error: float
    peak_current: float
    first_saturation: float | None
    saturated_drives: int
    error: str = ""

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable; sizes in [m])."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LinearFit:
    """Least squares of the seed-mean peak internal force on the error size.

    Attributes:
        slope: [N/m] of error size.
        intercept: [N].
        r2: Coefficient of determination [-] (1 for a perfect line; NaN, null in JSON, when the
            values do not vary).
    """

    slope: float
    intercept: float
    r2: float

    def to_dict(self) -> dict:
        """Plain dict, slope also per millimetre."""
        return {"slope_N_per_m": self.slope, "slope_N_per_mm": 1e-3 * self.slope,
                "intercept_N": self.intercept, "r2": None if math.isnan(self.r2) else self.r2}


@dataclass(frozen=True)
class RedundancyStudy:
    """All runs of the study and the fits.

    Attributes:
        controllers: The controllers, in order.
        sizes: The error sizes [m].
        seeds: The seeds of each size > 0.
        compliance: The transmission cases (False: rigid, True: compliant).
        duration: Simulated time of each run [s].
        runs: Every run.
        fits: (controller, compliance) -> fit of the peak internal force on the size.
    """

    controllers: tuple[str, ...]
    sizes: tuple[float, ...]
    seeds: tuple[int, ...]
    compliance: tuple[bool, ...]
    duration: float
    runs: tuple[RedundancyRun, ...]
    fits: dict[tuple[str, bool], LinearFit]

    def select(self, controller: str, compliance: bool) -> list[RedundancyRun]:
        """The runs of one controller and transmission case, by size then seed."""
        return [r for r in self.runs if r.controller == controller
                and r.compliance == compliance]

    def mean(self, controller: str, compliance: bool, field: str) -> np.ndarray:
        """Seed mean of a run field per size (len(sizes),) (NaN where no run completed)."""
        out = []
        for size in self.sizes:
            vals = [getattr(r, field) for r in self.select(controller, compliance)
                    if r.size == size and r.completed]
            out.append(float(np.mean(vals)) if vals else math.nan)
        return np.array(out)

    def table(self) -> str:
        """Markdown table: seed means of the peak, late and RMS |n . F| and the peak current.

        "late" is the mean over the last tenth of the run; the slope and R^2 are those of the
        peak's line (:attr:`fits`).
        """
        sizes = " | ".join(f"{1e3 * s:g} mm" for s in self.sizes)
        lines = [f"| controller | transmission | quantity | {sizes} | slope [N/mm] | R^2 |",
                 "|---|---|---|" + "---|" * (len(self.sizes) + 2)]
        for c in self.controllers:
            for comp in self.compliance:
                fit = self.fits[(c, comp)]
                for field, label in (("internal_peak", "peak n.F [N]"),
                                     ("internal_late", "late n.F [N]"),
                                     ("internal_rms", "RMS n.F [N]"),
                                     ("peak_current", "peak current [A]")):
                    vals = " | ".join(f"{v:.1f}" if field != "peak_current" else f"{v:.2f}"
                                      for v in self.mean(c, comp, field))
                    tail = (f"{1e-3 * fit.slope:.0f} | {fit.r2:.3f}"
                            if field == "internal_peak" else " | ")
                    lines.append(f"| {c} | {'compliant' if comp else 'rigid'} | {label} | "
                                 f"{vals} | {tail} |")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict: every run, and the fits keyed ``controller/rigid|compliant``."""
        return {"controllers": list(self.controllers), "sizes_m": list(self.sizes),
                "seeds": list(self.seeds), "compliance": list(self.compliance),
                "duration_s": self.duration, "runs": [r.to_dict() for r in self.runs],
                "fits": {f"{c}/{'compliant' if comp else 'rigid'}": fit.to_dict()
                         for (c, comp), fit in self.fits.items()}}


def _summary(result: SimulationResult, controller: str, size: float, seed: int,
             compliance: bool, error: str = "") -> RedundancyRun:
    n_f = np.abs(internal_force(result))
    late = n_f[-max(1, n_f.size // 10):]
    pose_err = np.abs(result.pose_actual - result.pose_desired)
    firsts = [t for t in result.first_saturation if t is not None]
    return RedundancyRun(
        controller=controller, size=size, seed=seed, compliance=compliance,
        completed=result.completed, internal_rms=float(np.sqrt(np.mean(n_f * n_f))),
        internal_peak=float(n_f.max()), internal_late=float(late.mean()),
        position_error=float(pose_err[:, :3].max()), angle_error=float(pose_err[:, 3:].max()),
        peak_current=float(np.abs(result.currents).max()),
        first_saturation=min(firsts) if firsts else None,
        saturated_drives=sum(1 for n in result.saturated_steps if n > 0), error=error)


_Job = tuple[Robot, SimulationSettings, str, float, int, bool, str | None]


def _one(job: _Job) -> RedundancyRun:
    robot, s, controller, size, seed, compliance, engine = job
    try:
        res = simulate(robot, s, engine=engine)
    except DivergenceError as exc:
        return _diverged(job, exc)
    return _summary(res, controller, size, seed, compliance)


def _diverged(job: _Job, exc: DivergenceError) -> RedundancyRun:
    """The summary of a run up to its divergence (re-raised when nothing was recorded)."""
    _, _, controller, size, seed, compliance, _ = job
    if not isinstance(exc.partial, SimulationResult) or exc.partial.t.size == 0:
        raise exc
    return _summary(exc.partial, controller, size, seed, compliance, str(exc))


def _threaded(robot: Robot, jobs: Sequence[_Job], engine: str | None) -> list[RedundancyRun]:
    """Every job in this process, through :func:`~pusupu.simulation.simulate_many`."""
    out = []
    for job, entry in zip(jobs, simulate_many(robot, [j[1] for j in jobs], engine=engine),
                          strict=True):
        if isinstance(entry, ScenarioFailure):
            if not isinstance(entry.error, DivergenceError):
                raise entry.error
            out.append(_diverged(job, entry.error))
        else:
            out.append(_summary(entry, *job[2:6]))
    return out


def fit_line(sizes: np.ndarray, values: np.ndarray) -> LinearFit:
    """Least-squares line values = slope size + intercept over the finite values."""
    ok = np.isfinite(values)
    x, y = np.asarray(sizes)[ok], np.asarray(values)[ok]
    if x.size < 2:
        return LinearFit(math.nan, math.nan, math.nan)
    slope, intercept = np.polyfit(x, y, 1)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum((y - (slope * x + intercept)) ** 2)) / ss if ss > 0 else math.nan
    return LinearFit(float(slope), float(intercept), r2)


def redundancy_study(robot: Robot, base: SimulationSettings | None = None, *,
                     controllers: Sequence[str] = CONTROLLERS,
                     sizes: Sequence[float] = SIZES, seeds: Sequence[int] = SEEDS,
                     compliance: Sequence[bool] = (False, True), workers: int = 1,
                     engine: str | None = None) -> RedundancyStudy:
    """Run every controller on plants with assembly errors of each size and seed.

    Args:
        robot: The nominal robot (the controllers', trajectory's and theory's model).
        base: Other settings (trajectory, duration, dt, ...); ``controller``,
            ``assembly_error``, ``compliance`` and ``saturation`` (always on) are set per run.
        controllers: Controllers to compare.
        sizes: Assembly-error sizes [m] (0: the nominal plant, one run).
        seeds: Seeds of each size > 0.
        compliance: Transmission cases to run (False rigid, True compliant).
        workers: Processes running the simulations (1: in this process, on threads:
            :func:`~pusupu.simulation.simulate_many`).
        engine: Closed-loop engine (``None``: the default for the settings).

    Returns:
        The study.

    Raises:
        InputError: An empty or invalid grid (negative size, no controller, workers < 1).
    """
    b = as_settings(base, "base")
    if not controllers or not sizes or not compliance:
        raise InputError("redundancy_study: controllers, sizes and compliance must not be "
                         "empty")
    if any(not (math.isfinite(s) and s >= 0.0) for s in sizes):
        raise InputError(f"redundancy_study: sizes must be finite and >= 0 m, got {sizes}")
    if not seeds and any(s > 0 for s in sizes):
        raise InputError("redundancy_study: sizes > 0 need at least one seed")
    if workers < 1:
        raise InputError(f"redundancy_study: workers must be >= 1, got {workers}")
    jobs = []
    for comp in compliance:
        for c in controllers:
            for size in sizes:
                for seed in (seeds if size > 0 else (0,)):
                    s = dataclasses.replace(b, controller=c, saturation=True,
                                            compliance=bool(comp),
                                            assembly_error=(float(size), int(seed))
                                            if size > 0 else None)
                    jobs.append((robot, s, c, float(size), int(seed), bool(comp), engine))
    if workers == 1:
        runs = _threaded(robot, jobs, engine)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            runs = list(pool.map(_one, jobs))
    partial = RedundancyStudy(controllers=tuple(controllers), sizes=tuple(sizes),
                              seeds=tuple(seeds), compliance=tuple(bool(c) for c in compliance),
                              duration=0.0, runs=tuple(runs), fits={})
    fits = {(c, bool(comp)): fit_line(np.asarray(sizes),
                                      partial.mean(c, bool(comp), "internal_peak"))
            for c in controllers for comp in compliance}
    first = jobs[0][1]
    duration = (first.duration if first.duration is not None
                else desired_path(robot, first.trajectory, first.speed_scale,
                                  first.amplitude_scale).duration)
    return dataclasses.replace(partial, duration=float(duration), fits=fits)
