"""Delay in the redundant branch and its Smith-predictor compensation (paper Sect. 5, 6.3).

Three runs of the 7 s scenario (no delay; delay without the predictor; delay with it), plus the
beyond-the-paper fix (predictor and a previewed feed-forward), a robustness table over the
predictor's model delay and gain (of a loop that passes through the delay only), and a check of
the predictor's branch-6 model against a simulated step of the whole robot; on request
force-PI's K_I limit at the delay (:mod:`.delay_limit`), the compensators above it
(:mod:`.delay_compensators`) and the paper-literal Fig. 14 (:mod:`.smith_feedback`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..controllers.smith_model import branch6_linear_model
from ..description.robot import Robot
from ..errors import DivergenceError, InputError
from ..simulation import (
    ScenarioFailure,
    SimulationResult,
    SimulationSettings,
    simulate,
    simulate_many,
)
from ..simulation.metrics import RunMetrics, run_metrics
from ..simulation.settings import as_settings
from .delay_compensators import Compensator, CompensatorStudy, compensator_study
from .delay_limit import DelayLimitStudy, delay_limit_study
from .smith_feedback import FeedbackTrace, feedback_trace

#: Model-delay ratios and model-gain ratios of the robustness table (the issue's grid).
DELAY_RATIOS = (0.8, 0.9, 1.0, 1.1, 1.2)
GAIN_RATIOS = (0.75, 1.0, 1.25)


@dataclass(frozen=True)
class DelayStudy:
    """The delay scenarios of one controller.

    Attributes:
        labels: Scenario names, in order.
        results: One result per scenario.
        metrics: One metric set per scenario.
    """

    labels: tuple[str, ...]
    results: tuple[SimulationResult, ...]
    metrics: tuple[RunMetrics, ...]

    def table(self) -> str:
        """Markdown table: E per branch, peak internal force, peak force, position error.

        "peak force" is the largest magnitude of any branch's actual force (a ``|`` in a
        header would split the cell).
        """
        head = ("| scenario | E1 | E2 | E3 | E4 | E5 | E6 [N] | peak internal [N] | "
                "peak force [N] | max slider error [mm] |")
        lines = [head, "|---|---|---|---|---|---|---|---|---|---|"]
        for lab, m in zip(self.labels, self.metrics, strict=True):
            es = " | ".join(f"{e:.2f}" for e in m.E)
            lines.append(f"| {lab} | {es} | {m.peak_internal_force:.1f} | {m.peak_force:.1f} | "
                         f"{1e3 * m.max_position_error:.3f} |")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict keyed by scenario."""
        return {lab: m.to_dict() for lab, m in zip(self.labels, self.metrics, strict=True)}


def delay_study(robot: Robot, controller: str = "fuzzy-pi", delay: float = 0.2,
                delay_initial: str = "hold", base: SimulationSettings | None = None,
                branch6_model=None, with_preview: bool = True,
                engine: str | None = None) -> DelayStudy:
    """Run the delay scenarios.

    Args:
        robot: The robot.
        controller: Branch-6 controller variant.
        delay: Transport delay [s] (paper: 0.2 s).
        delay_initial: ``"hold"`` or ``"zero"`` (see :class:`SimulationSettings`).
        base: Other settings (dt, trajectory, ...); ``controller``/delay fields are overridden.
        branch6_model: T–S feedback model for fuzzy-PI (``None``: the default fit).
        with_preview: Also run predictor + previewed feed-forward.
        engine: Closed-loop engine (``None``: the default for the settings' plant).

    Returns:
        The study (runs in the order no delay, delay, delay + Smith[, + preview]).
    """
    b = dataclasses.replace(as_settings(base, "base"), controller=controller)
    cases = [("no delay", dataclasses.replace(b, delay=0.0, smith=False)),
             (f"delay {delay:g} s", dataclasses.replace(b, delay=delay, smith=False,
                                                        delay_initial=delay_initial)),
             (f"delay {delay:g} s + Smith", dataclasses.replace(b, delay=delay, smith=True,
                                                                delay_initial=delay_initial))]
    if with_preview:
        cases.append((f"delay {delay:g} s + Smith + preview", dataclasses.replace(
            b, delay=delay, smith=True, delay_initial=delay_initial, delay_preview=True)))
    results = tuple(_completed(simulate_many(robot, [s for _, s in cases], branch6_model,
                                             engine=engine)))
    return DelayStudy(labels=tuple(lab for lab, _ in cases), results=results,
                      metrics=tuple(run_metrics(r) for r in results))


@dataclass(frozen=True)
class RobustnessPoint:
    """One predictor-mismatch run.

    Attributes:
        delay_ratio: Model delay / true delay [-].
        gain_ratio: Model gain / true gain [-].
        stable: Whether the run completed without divergence.
        E: Force error per branch (6,) [N] (NaN when unstable: undefined; null in JSON).
        peak_internal_force: [N] (NaN when unstable: undefined; null in JSON).
        error: Divergence message, or "".
    """

    delay_ratio: float
    gain_ratio: float
    stable: bool
    E: np.ndarray
    peak_internal_force: float
    error: str = ""


def passes_through_delay(settings: SimulationSettings) -> bool:
    """Whether the branch-6 PI's feedback sees the delayed command (its loop has the delay).

    Force-PI feeds back the measured force, and so does fuzzy-PI read as
    ``"model-reference"`` (the T–S estimate is then its reference). Fuzzy-PI read as
    ``"model-feedback"`` (the default) feeds back the T–S estimate on the measured pose, which
    branches 1-5 hold: the delayed command barely reaches it, so a predictor around it is
    insensitive to its model by structure. The feed-forward-only and all-position controllers
    have no branch-6 loop.
    """
    return settings.controller == "force-pi" or (settings.controller == "fuzzy-pi"
                                                 and settings.reading == "model-reference")


def robustness(robot: Robot, controller: str = "fuzzy-pi", delay: float = 0.2,
               delay_ratios=DELAY_RATIOS, gain_ratios=GAIN_RATIOS,
               base: SimulationSettings | None = None, branch6_model=None,
               engine: str | None = None) -> tuple[RobustnessPoint, ...]:
    """Smith predictor with a mismatched model delay or gain: stable or not, and E.

    The grid is every delay ratio at gain 1 plus every gain ratio at delay ratio 1. Only a
    loop that passes through the delay (:func:`passes_through_delay`) tells the predictor's
    robustness; :func:`smith_study` runs force-PI's when the study's controller has none.

    Raises:
        InputError: ``controller`` (with ``base``'s reading) has no loop through the delay.
    """
    b = dataclasses.replace(as_settings(base, "base"), controller=controller)
    if not passes_through_delay(b):
        raise InputError(f"robustness: {controller!r} (reading {b.reading!r}) feeds back no "
                         f"signal that passes through the delay; its rows would show the "
                         f"structure, not the predictor's robustness (use 'force-pi')")
    pairs = [(r, 1.0) for r in delay_ratios] + [(1.0, g) for g in gain_ratios if g != 1.0]
    runs = [dataclasses.replace(b, delay=delay, smith=True, smith_delay_ratio=dr,
                                smith_gain_ratio=gr) for dr, gr in pairs]
    out = []
    for (dr, gr), entry in zip(pairs, simulate_many(robot, runs, branch6_model, engine=engine),
                               strict=True):
        if isinstance(entry, ScenarioFailure):
            if not isinstance(entry.error, DivergenceError):
                raise entry.error
            out.append(RobustnessPoint(dr, gr, False, np.full(6, np.nan), float("nan"),
                                       str(entry.error)))
        else:
            m = run_metrics(entry)
            out.append(RobustnessPoint(dr, gr, True, m.E, m.peak_internal_force))
    return tuple(out)


def _completed(entries: Sequence[SimulationResult | ScenarioFailure]
               ) -> list[SimulationResult]:
    """The results of :func:`simulate_many`; its first failure raised as the error it was."""
    for e in entries:
        if isinstance(e, ScenarioFailure):
            raise e.error
    return [e for e in entries if isinstance(e, SimulationResult)]


def robustness_table(points: tuple[RobustnessPoint, ...], controller: str = "force-pi") -> str:
    """Markdown table of :func:`robustness`, headed by whose loop it is and why only that one."""
    lines = [f"Rows of {controller}, whose feedback passes through the delay; fuzzy-PI's "
             "default loop (the T–S estimate on the pose branches 1-5 hold fed back) does not, "
             "and its rows, insensitive to the model by structure, are left out.", "",
             "| model delay / tau | model gain | stable | E1 | E2 | E3 | E4 | E5 | E6 [N] | "
             "peak internal [N] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for p in points:
        es = " | ".join(f"{e:.2f}" for e in p.E)
        lines.append(f"| {p.delay_ratio:.1f} | {p.gain_ratio:.2f} | "
                     f"{'yes' if p.stable else 'no'} | {es} | {p.peak_internal_force:.1f} |")
    return "\n".join(lines)


@dataclass(frozen=True)
class ModelCheck:
    """The Smith model of branch 6 against a simulated step of the whole robot.

    Attributes:
        t: Time since the step [s], shape (M,).
        simulated: Branch-6 force change of the robot (step-mean per step) [N], (M,).
        model: The linear model's response, averaged over each step the same way [N], (M,).
        amplitude: Step amplitude [N].
        rms_error: RMS of simulated - model over the window, relative to the amplitude [-].
        max_error: Largest |simulated - model| relative to the amplitude [-].
        final_ratio: Simulated over model change at the end of the window [-].
    """

    t: np.ndarray
    simulated: np.ndarray
    model: np.ndarray
    amplitude: float
    rms_error: float
    max_error: float
    final_ratio: float


def check_branch6_model(robot: Robot, dt: float = 1e-3, amplitude: float = 20.0,
                        window: float = 0.25, engine: str | None = None) -> ModelCheck:
    """Step the branch-6 command by ``amplitude`` [N] with the robot at rest; compare with Ĝ.

    The plant reports step-mean forces, so the model's response is averaged over each step
    too (trapezoid of its sampled outputs) before the comparison.
    """
    t0 = 0.05
    res = simulate(robot, SimulationSettings(controller="feedforward", trajectory="hold",
                                             duration=t0 + window, dt=dt, record_dt=dt,
                                             excitation6=(t0, amplitude)), engine=engine)
    k0 = int(round(t0 / dt))
    y = res.forces_actual[k0:, 5] - res.forces_actual[k0 - 1, 5]
    m = branch6_linear_model(robot, dt)
    x = np.zeros(m.a.shape[0])
    samples = [0.0]
    for _ in range(y.size):
        x = m.a @ x + m.b[:, 0] * amplitude
        samples.append(float((m.c @ x)[0]))
    s = np.array(samples)
    model = 0.5 * (s[:-1] + s[1:])
    err = (y - model) / amplitude
    return ModelCheck(t=res.t[k0:] - t0, simulated=y, model=model, amplitude=amplitude,
                      rms_error=float(np.sqrt(np.mean(err * err))),
                      max_error=float(np.abs(err).max()), final_ratio=float(y[-1] / model[-1]))


@dataclass(frozen=True, eq=False)
class SmithStudy:
    """The delay study of paper Sect. 5 and 6.3, with its robustness table and model check.

    Attributes:
        delay: Transport delay [s].
        scenarios: One :class:`DelayStudy` per delay-line initial mode run (``"hold"``,
            ``"zero"``).
        robustness: The predictor-mismatch runs, of a loop that passes through the delay only
            (:func:`passes_through_delay`): the study's controller's, or force-PI's when the
            study's controller has none (fuzzy-PI's default loop feeds back the T–S estimate
            on a pose branches 1-5 hold: its rows would show the structure, not robustness).
        model_check: The branch-6 model against a simulated step of the robot.
        limit: Force-PI's K_I stability limit at this delay, predicted and simulated
            (:mod:`pusupu.studies.delay_limit`), or ``None`` when not asked for.
        robustness_controller: Whose loop the robustness rows are.
        compensators: The compensators compared on force-PI above its limit
            (:mod:`pusupu.studies.delay_compensators`), or ``None`` when not asked for.
        paper_literal: The first mode's delay + Smith run with the PI's feedback recorded
            (Eq. (47)'s output, :mod:`pusupu.studies.smith_feedback`): the study's controller,
            then force-PI when that is another; empty when not asked for.
    """

    delay: float
    scenarios: dict[str, DelayStudy]
    robustness: tuple[RobustnessPoint, ...]
    model_check: ModelCheck
    limit: DelayLimitStudy | None = None
    robustness_controller: str = "force-pi"
    compensators: CompensatorStudy | None = None
    paper_literal: tuple[FeedbackTrace, ...] = ()

    def table(self) -> str:
        """Each scenario's table, the robustness table and the branch-6 model check (the CLI)."""
        c = self.model_check
        return "\n\n".join([*(st.table() for st in self.scenarios.values()),
                             robustness_table(self.robustness, self.robustness_controller),
                             *(() if self.limit is None else (
                                 "Force-PI's stability limit in K_I:\n\n" + self.limit.table(),)),
                             *(() if self.compensators is None else (
                                 "Compensators where the delay bites:\n\n"
                                 + self.compensators.table(),)),
                             *(_literal_line(t) for t in self.paper_literal),
                             f"branch-6 model vs simulated step: RMS mismatch "
                             f"{100 * c.rms_error:.1f} % of the step, max "
                             f"{100 * c.max_error:.1f} %, final ratio {c.final_ratio:.4f}"])

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu smith --json`` and the report's results.json).

        An unstable robustness point's ``E`` and ``peak_internal_force_N`` are ``None``
        (undefined: the run did not complete), never NaN.
        """
        return {**{mode: st.to_dict() for mode, st in self.scenarios.items()},
                "robustness_controller": self.robustness_controller,
                "robustness_note": ("only rows whose loop passes through the delay: "
                                    f"{self.robustness_controller}'s; fuzzy-PI's default "
                                    "feedback (the T-S estimate on the held pose) does not"),
                "robustness": [{"delay_ratio": p.delay_ratio, "gain_ratio": p.gain_ratio,
                                "stable": p.stable,
                                "E": p.E.tolist() if p.stable else None,
                                "peak_internal_force_N": (p.peak_internal_force if p.stable
                                                          else None),
                                "error": p.error} for p in self.robustness],
                "branch6_model_check": {"rms_error": self.model_check.rms_error,
                                        "max_error": self.model_check.max_error,
                                        "final_ratio": self.model_check.final_ratio},
                **({} if self.limit is None else {
                    "ki_limit_predicted": self.limit.ki_limit_predicted,
                    "ki_limit_simulated": self.limit.ki_limit_simulated,
                    "margins": [{"ki": d["ki"], "phase_margin_deg": d["phase_margin"],
                                 "delay_margin_s": d["delay_margin"],
                                 "crossover_rad_s": d["crossover"]}
                                for d in (r.to_dict() for r in self.limit.rows)],
                    "stability_limit": self.limit.to_dict()}),
                **({} if self.compensators is None else {
                    "compensators": self.compensators.to_dict()}),
                **({"paper_literal": [t.summary() for t in self.paper_literal]}
                   if self.paper_literal else {})}


def _literal_line(trace: FeedbackTrace) -> str:
    d = trace.summary()
    return (f"Eq. (47) read literally, {d['controller']}: branch 6's predictor-augmented "
            f"feedback y_fb minus the undelayed run's force, RMS "
            f"{d['rms_feedback_minus_undelayed_N']:.3g} N; the plant's delayed force minus it, "
            f"{d['rms_plant_minus_undelayed_N']:.3g} N")


def smith_study(robot: Robot, controller: str = "fuzzy-pi", delay: float = 0.2,
                modes: tuple[str, ...] = ("hold",), base: SimulationSettings | None = None,
                delay_ratios=DELAY_RATIOS, gain_ratios=GAIN_RATIOS,
                branch6_model=None, engine: str | None = None,
                stability_limit: bool = False, compensators: tuple[Compensator, ...] = (),
                paper_literal: bool = False) -> SmithStudy:
    """Delay scenarios for each delay-line mode, the robustness table and the model check.

    The first mode also runs predictor + previewed feed-forward; the others do not.

    Args:
        robot: The robot.
        controller: Branch-6 controller variant.
        delay: Transport delay [s] (paper: 0.2 s).
        modes: Delay-line initial modes to run (see :class:`SimulationSettings`).
        base: Other settings (dt, trajectory, duration, ...).
        delay_ratios: Model delay ratios of the robustness table.
        gain_ratios: Model gain ratios of the robustness table.
        branch6_model: T–S feedback model for fuzzy-PI (``None``: the default fit).
        engine: Closed-loop engine (``None``: the default for the settings' plant).
        stability_limit: Also find force-PI's K_I stability limit at ``delay`` (predicted and
            simulated, :func:`~pusupu.studies.delay_limit.delay_limit_study`; about 1-3 s).
        compensators: Compensators to compare on force-PI above that limit
            (:func:`~pusupu.studies.delay_compensators.compensator_study`; e.g.
            :data:`~pusupu.studies.delay_compensators.COMPENSATORS`, about 2-7 s); ``()``: none.
        paper_literal: Also rerun the first mode's delay + Smith case with the PI's
            feedback recorded (:func:`~pusupu.studies.smith_feedback.feedback_trace`), for the
            study's controller and for force-PI.

    Returns:
        The study. The robustness rows are the study's controller's when its loop passes
        through the delay, else force-PI's (:func:`passes_through_delay`).
    """
    base = as_settings(base, "base")
    rob_controller = (controller if passes_through_delay(
        dataclasses.replace(base, controller=controller)) else "force-pi")
    # The limit's bisection is a chain of single runs: a thread runs it beside the others.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="pusupu-limit") as pool:
        limit_job = (pool.submit(delay_limit_study, robot, delay,
                                 base=dataclasses.replace(base, duration=None), engine=engine)
                     if stability_limit and delay > 0 else None)
        scenarios = {m: delay_study(robot, controller, delay, m, base=base,
                                    branch6_model=branch6_model, with_preview=(i == 0),
                                    engine=engine)
                     for i, m in enumerate(modes)}
        rob = robustness(robot, rob_controller, delay, delay_ratios, gain_ratios, base=base,
                         branch6_model=branch6_model, engine=engine)
        limit = limit_job.result() if limit_job is not None else None
    dt = base.dt
    comp = (compensator_study(robot, delay, base=base, compensators=compensators,
                              engine=engine, ki_limit_predicted=None if limit is None
                              else limit.ki_limit_predicted)
            if compensators and delay > 0 else None)
    traces: tuple[FeedbackTrace, ...] = ()
    if paper_literal and delay > 0:
        first = dataclasses.replace(base, delay=delay, smith=True, delay_initial=modes[0])
        traces = tuple(feedback_trace(robot, dataclasses.replace(first, controller=c),
                                      branch6_model, engine=engine)
                       for c in dict.fromkeys((controller, "force-pi")))
    return SmithStudy(delay=delay, scenarios=scenarios, robustness=rob,
                      model_check=check_branch6_model(robot, dt=dt, engine=engine), limit=limit,
                      robustness_controller=rob_controller, compensators=comp,
                      paper_literal=traces)
