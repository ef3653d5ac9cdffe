r"""Delay compensators compared where the delay bites: force-PI above its K_I limit (issue 31).

At the paper's gains force-PI keeps about 79 deg of phase margin at tau = 0.2 s and needs no
compensator, and fuzzy-PI's feedback (the T–S estimate on a held pose) barely passes through
the delay. So the comparison runs force-PI with K_I = :data:`BITE` times the predicted stability
limit (:func:`~pusupu.studies.delay_limit.predicted_limit`; K_P the robot's), where the bare
loop is unstable, and each compensator of :data:`COMPENSATORS`:

* none; the previewed feed-forward alone (``delay_preview``, the project's own: the planned F6*
  sent tau early, which cannot touch the loop's characteristic equation);
* the Smith predictor with its nominal branch-6 model, with the model delay at 0.8 and 1.2 tau
  and with the model gain at 0.75 and 1.25 (the issue's mismatch rows), and with the model
  delay at 2 tau (beyond the plain predictor's linear stability);
* the *filtered* Smith predictor (Normey-Rico and Camacho): the model error
  :math:`y - \hat y(t - \hat\tau)` low-passed by :math:`1/(T_f s + 1)`,
  :math:`T_f` = :data:`FILTER_TIME_CONSTANT`, nominal and with the model delay at 1.2 and 2 tau
  (its purpose: robustness to a model error, at the price of a slower disturbance rejection;
  the branch-6 plant is neither integrating nor slow, poles at -89.8 rad/s and faster, so the
  filter's other use, a steady-state error-free rejection on an integrating plant, has nothing
  to fix here);
* the Smith predictor with the previewed feed-forward.

Each runs twice, on the Pinocchio plant:

* the 7 s reference trajectory: E per branch (the paper's Table-1 metric) and the peak internal
  force;
* the robot held at home with a :data:`~pusupu.studies.delay_limit.STEP` (20 N at 0.5 s) force
  step added to the branch-6 command after the PI, before the delay: a load disturbance none of
  the predictors' models knows. Its **settling time** is the time from the step to the last
  recorded sample at which :math:`|F_6 - F_6^*|` exceeds :data:`BAND` of the step (inf: still
  outside the band at the end of the run, or diverged). A reference step would say less: with
  a good model the Smith loop's set-point response is the delay-free one shifted by tau by
  construction, and the filter then does nothing (zero model error).

Beside the runs, the spectral radius of the linear branch-6 loop
(:func:`~pusupu.controllers.smith_predictor.closed_loop`, the filter included) says which loops
are stable before any nonlinearity.
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..controllers.delay import delay_samples
from ..controllers.pid import PIController, PIGains
from ..controllers.smith_model import branch6_linear_model
from ..controllers.smith_predictor import closed_loop, spectral_radius
from ..description.robot import Robot
from ..errors import DivergenceError, InputError
from ..simulation import (
    ScenarioFailure,
    SimulationResult,
    SimulationSettings,
    run_metrics,
    simulate_many,
)
from .delay_limit import STEP, predicted_limit, tuned_robot

#: K_I of the comparison as a multiple of the predicted limit [-] (the issue: 1.2-1.5).
BITE = 1.3
#: Time constant of the filtered Smith predictor's model-error low-pass [s]: half the paper's
#: 0.2 s delay, the shortest of 0.02, 0.05, 0.1 and 0.2 s with which the linear branch-6 loop at
#: the BITE gain stays stable with the model delay at 2 tau (spectral radius 0.99956; 1.00053
#: without the filter, 1.00014 with 0.05 s; docs/smith_predictor.md).
FILTER_TIME_CONSTANT = 0.1
#: Settling band, a share of the step [-].
BAND = 0.02
#: Simulated time of the force-step runs [s].
STEP_DURATION = 3.0


@dataclass(frozen=True)
class Compensator:
    """One way of running force-PI through the delay.

    Attributes:
        name: Row label.
        smith: Whether a Smith predictor wraps the PI.
        delay_ratio: Model delay / true delay [-].
        gain_ratio: Model gain / true gain [-].
        error_filter: Filtered predictor's time constant [s] (0: none).
        preview: Whether the planned feed-forward is sent tau early.
    """

    name: str
    smith: bool = False
    delay_ratio: float = 1.0
    gain_ratio: float = 1.0
    error_filter: float = 0.0
    preview: bool = False

    @property
    def mismatched(self) -> bool:
        """Whether the predictor's model differs from the nominal one."""
        return self.delay_ratio != 1.0 or self.gain_ratio != 1.0

    def settings(self, base: SimulationSettings, delay: float) -> SimulationSettings:
        """``base`` with this compensator on force-PI at ``delay`` [s]."""
        return dataclasses.replace(base, controller="force-pi", delay=delay, smith=self.smith,
                                   smith_delay_ratio=self.delay_ratio,
                                   smith_gain_ratio=self.gain_ratio,
                                   smith_filter=self.error_filter, delay_preview=self.preview)


#: The compared compensators, in table order.
COMPENSATORS = (
    Compensator("none"),
    Compensator("preview", preview=True),
    Compensator("Smith", smith=True),
    Compensator("Smith, model delay 0.8 tau", smith=True, delay_ratio=0.8),
    Compensator("Smith, model delay 1.2 tau", smith=True, delay_ratio=1.2),
    Compensator("Smith, model gain 0.75", smith=True, gain_ratio=0.75),
    Compensator("Smith, model gain 1.25", smith=True, gain_ratio=1.25),
    Compensator("Smith, model delay 2 tau", smith=True, delay_ratio=2.0),
    Compensator("filtered Smith", smith=True, error_filter=FILTER_TIME_CONSTANT),
    Compensator("filtered Smith, model delay 1.2 tau", smith=True, delay_ratio=1.2,
                error_filter=FILTER_TIME_CONSTANT),
    Compensator("filtered Smith, model delay 2 tau", smith=True, delay_ratio=2.0,
                error_filter=FILTER_TIME_CONSTANT),
    Compensator("Smith + preview", smith=True, preview=True),
)


@dataclass(frozen=True, eq=False)
class CompensatorRow:
    """One compensator's runs.

    Attributes:
        compensator: What ran.
        spectral_radius: Of the linear branch-6 loop with this compensator [-] (< 1: stable;
            the preview changes no loop, so its row is the bare loop's).
        trajectory_completed: Whether the 7 s trajectory run completed without divergence.
        E: Mean absolute force error per branch (6,) [N] (NaN, ``None`` in JSON, if diverged).
        peak_internal_force: Largest |n^T F| on the trajectory [N] (NaN if diverged).
        trajectory_error: The divergence message of the trajectory run, or "".
        step_completed: Whether the force-step run completed.
        settling_time: From the step to the last sample outside the band [s] (inf: never
            settled or diverged; ``None`` in JSON).
        peak_step_error: Largest |F6 - F6*| after the step [N] (inf if diverged).
        step_error: The divergence message of the step run, or "".
        step_t: Time since the step of the step run's samples (K,) [s] (up to a divergence).
        step_response: F6 - F6* over those samples (K,) [N].
    """

    compensator: Compensator
    spectral_radius: float
    trajectory_completed: bool
    E: np.ndarray
    peak_internal_force: float
    trajectory_error: str
    step_completed: bool
    settling_time: float
    peak_step_error: float
    step_error: str
    step_t: np.ndarray
    step_response: np.ndarray

    def to_dict(self) -> dict:
        """JSON-friendly dict; undefined numbers (a diverged run's) as ``None``."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        c = self.compensator
        return {"name": c.name, "smith": c.smith, "model_delay_ratio": c.delay_ratio,
                "model_gain_ratio": c.gain_ratio, "error_filter_s": c.error_filter,
                "preview": c.preview, "spectral_radius": self.spectral_radius,
                "trajectory_completed": self.trajectory_completed,
                "E": self.E.tolist() if self.trajectory_completed else None,
                "peak_internal_force_N": num(self.peak_internal_force),
                "trajectory_error": self.trajectory_error,
                "step_completed": self.step_completed,
                "settling_time_s": num(self.settling_time),
                "peak_step_error_N": num(self.peak_step_error),
                "step_error": self.step_error}


@dataclass(frozen=True, eq=False)
class CompensatorStudy:
    """Force-PI through the delay above its stability limit, per compensator.

    Attributes:
        delay: Transport delay in the branch-6 command [s].
        kp: Force-PI's proportional gain [-].
        ki: Its integral gain, :data:`BITE` times the predicted limit [1/s].
        ki_limit_predicted: The linear loop's K_I limit at this delay [1/s].
        step: The force step (time [s], amplitude [N]).
        band: Settling band, share of the step [-].
        rows: One row per compensator.
    """

    delay: float
    kp: float
    ki: float
    ki_limit_predicted: float
    step: tuple[float, float]
    band: float
    rows: tuple[CompensatorRow, ...]

    def row(self, name: str) -> CompensatorRow:
        """The row of the compensator called ``name``."""
        for r in self.rows:
            if r.compensator.name == name:
                return r
        raise InputError(f"no compensator {name!r}; have {[r.compensator.name for r in self.rows]}")

    def table(self) -> str:
        """Markdown table: stability, E per branch, internal-force peak, settling."""
        lines = [f"Force-PI at K_P = {self.kp:g}, K_I = {self.ki:.3g} 1/s ({BITE:g} x the "
                 f"predicted limit {self.ki_limit_predicted:.3g} 1/s), delay {self.delay:g} s; "
                 f"E and peak internal force on the reference trajectory; settling: robot held, "
                 f"{self.step[1]:g} N step on the branch-6 command at {self.step[0]:g} s, band "
                 f"{100 * self.band:g} % of the step.", "",
                 "| compensator | linear spectral radius | E1 | E2 | E3 | E4 | E5 | E6 [N] | "
                 "peak internal [N] | settling [s] | peak step error [N] |",
                 "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in self.rows:
            if r.trajectory_completed:
                es = " | ".join(f"{e:.2f}" for e in r.E)
                internal = f"{r.peak_internal_force:.1f}"
            else:
                es = " | ".join(["diverged"] + ["–"] * 5)
                internal = "–"
            settle = (f"{r.settling_time:.3f}" if math.isfinite(r.settling_time) else
                      "not settled" if r.step_completed else "diverged")
            peak = f"{r.peak_step_error:.2f}" if math.isfinite(r.peak_step_error) else "–"
            lines.append(f"| {r.compensator.name} | {r.spectral_radius:.5f} | {es} | "
                         f"{internal} | {settle} | {peak} |")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu smith --json``: ``compensators``)."""
        return {"delay_s": self.delay, "kp": self.kp, "ki": self.ki,
                "ki_limit_predicted": self.ki_limit_predicted, "bite": BITE,
                "step": {"time_s": self.step[0], "amplitude_N": self.step[1]},
                "settling_band": self.band, "filter_time_constant_s": FILTER_TIME_CONSTANT,
                "rows": [r.to_dict() for r in self.rows]}


def settling_time(t: np.ndarray, error: np.ndarray, t_step: float, band: float) -> float:
    """From ``t_step`` to the last sample at which ``|error| > band`` [s].

    Args:
        t: Sample times (M,) [s].
        error: The error at those times (M,) [any unit].
        t_step: When the step was applied [s].
        band: Half-width of the band, same unit as ``error`` (> 0).

    Returns:
        0 if the error never leaves the band after the step, inf if it is outside at the last
        sample (not settled within the record).
    """
    after = t >= t_step - 1e-12
    out = np.flatnonzero(after & (np.abs(error) > band))
    if out.size == 0:
        return 0.0
    if out[-1] == t.size - 1:
        return math.inf
    return float(t[out[-1] + 1] - t_step)


def _linear_radius(robot: Robot, kp: float, ki: float, delay: float, dt: float,
                   c: Compensator) -> float:
    plant = branch6_linear_model(robot, dt)
    pi = PIController(PIGains(kp=kp, ki=ki), dt).to_state_space()
    n = delay_samples(delay, dt, "nearest")
    if not c.smith:
        return spectral_radius(closed_loop(plant, pi, n))
    return spectral_radius(closed_loop(plant, pi, n, plant.scaled(c.gain_ratio),
                                       delay_samples(c.delay_ratio * delay, dt, "nearest"),
                                       error_filter=c.error_filter))


def _loop(c: Compensator) -> tuple:
    """What of a compensator the linear loop depends on (the preview changes no loop)."""
    return (c.delay_ratio, c.gain_ratio, c.error_filter) if c.smith else ()


def _outcome(entry: SimulationResult | ScenarioFailure
             ) -> tuple[SimulationResult | None, str, SimulationResult | None]:
    """(result or ``None`` if it diverged, the divergence message, what was recorded).

    Raises:
        Exception: What a scenario raised other than a divergence (bad settings, say).
    """
    if isinstance(entry, SimulationResult):
        return entry, "", entry
    if not isinstance(entry.error, DivergenceError):
        raise entry.error
    partial = entry.error.partial
    return None, str(entry.error), partial if isinstance(partial, SimulationResult) else None


def compensator_study(robot: Robot, delay: float = 0.2, base: SimulationSettings | None = None,
                      compensators: tuple[Compensator, ...] = COMPENSATORS,
                      bite: float = BITE, engine: str | None = None,
                      ki_limit_predicted: float | None = None) -> CompensatorStudy:
    """Each compensator on force-PI at ``bite`` times the predicted K_I limit.

    Args:
        robot: The robot (K_P and the rest of its gains are kept; K_I is set here).
        delay: Transport delay in the branch-6 command [s], > 0.
        base: Other settings (dt, record_dt, the trajectory run's duration: default the
            trajectory's); controller, delay, predictor and preview are set per compensator,
            the delay sits in the command channel (the preview needs it there), and the step
            run holds the robot for :data:`STEP_DURATION`.
        compensators: What to compare.
        bite: K_I over the predicted limit [-].
        engine: Closed-loop engine (``None``: the default). The 2 x len(compensators) runs
            go through :func:`~pusupu.simulation.simulate_many` (threads; each run's numbers
            are those of its single :func:`~pusupu.simulation.simulate` call).
        ki_limit_predicted: The predicted K_I limit [1/s] at this delay, K_P and dt when the
            caller has it (:func:`~pusupu.studies.delay_limit.delay_limit_study`'s);
            ``None``: computed here (:func:`~pusupu.studies.delay_limit.predicted_limit`).

    Raises:
        InputError: A delay <= 0.
    """
    if not delay > 0.0:
        raise InputError(f"compensator_study: delay must be > 0 s, got {delay!r}")
    b = base if base is not None else SimulationSettings()
    b = dataclasses.replace(b, excitation6=None, delay_channel="command")
    kp = robot.params.controller.force_kp
    limit = (predicted_limit(robot, kp, delay, b.dt) if ki_limit_predicted is None
             else float(ki_limit_predicted))
    ki = bite * limit
    tuned = tuned_robot(robot, kp, ki)
    step_base = dataclasses.replace(b, trajectory="hold", duration=STEP_DURATION,
                                    excitation6=STEP)
    runs = [c.settings(base_, delay) for c in compensators for base_ in (b, step_base)]
    loops: dict[tuple, Compensator] = {}  # the preview changes no loop: its rows share one
    for c in compensators:
        loops.setdefault(_loop(c), c)
    # The linear radii (LAPACK, without the GIL) on a thread beside the runs.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="pusupu-radii") as pool:
        radii_job = pool.submit(lambda: {key: _linear_radius(robot, kp, ki, delay, b.dt, c)
                                         for key, c in loops.items()})
        entries = simulate_many(tuned, runs, engine=engine)
        radii = radii_job.result()
    rows = []
    for i, c in enumerate(compensators):
        traj, traj_err, _ = _outcome(entries[2 * i])
        step, step_err, recorded = _outcome(entries[2 * i + 1])
        st, sr = np.zeros(0), np.zeros(0)
        if recorded is not None:
            e = recorded.forces_actual[:, 5] - recorded.forces_theory[:, 5]
            after = recorded.t >= STEP[0] - 1e-12
            st, sr = recorded.t[after] - STEP[0], e[after]
        settle, peak = math.inf, math.inf
        if step is not None:
            settle = settling_time(step.t, e, STEP[0], BAND * abs(STEP[1]))
            peak = float(np.abs(sr).max())
        if traj is not None:
            m = run_metrics(traj)
            E, internal = m.E, m.peak_internal_force
        else:
            E, internal = np.full(6, np.nan), math.nan
        rows.append(CompensatorRow(
            compensator=c, spectral_radius=radii[_loop(c)],
            trajectory_completed=traj is not None, E=E, peak_internal_force=internal,
            trajectory_error=traj_err, step_completed=step is not None, settling_time=settle,
            peak_step_error=peak, step_error=step_err, step_t=st, step_response=sr))
    return CompensatorStudy(delay=float(delay), kp=kp, ki=ki, ki_limit_predicted=limit,
                            step=STEP, band=BAND, rows=tuple(rows))
