r"""The paper-literal reading of Fig. 14: the predictor-augmented feedback that Eq. (47) transfers.

Eq. (47) gives :math:`W_s = C G / (1 + C G)` and the paper reads it as the input-output
transfer, with no delay left. The plant's force still arrives tau late (docs/smith_predictor.md,
"Eq. (47) erratum"); what :math:`C G / (1 + C G)` does transfer, with a perfect model, is the
signal the PI is fed back,

.. math:: y_{fb} = \hat y + (y - \hat y(t - \hat\tau)),

the model's undelayed force plus the model error. The paper's Fig. 14, "the same as Fig. 10b
which is without lag", is what this signal would look like; :func:`feedback_trace` runs a
scenario with the predictor's feedback recorded (``Scenario.record_feedback``: both engines
record :math:`y_{fb}` and :math:`\hat y` of every recorded control instant, the values of
:attr:`~pusupu.controllers.SmithPredictor.feedback` and ``model_output``), beside the plant's
own result and the undelayed run, the two runs on two threads.
"""

from __future__ import annotations

import dataclasses
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import InputError
from ..force_models import default_branch6_model
from ..simulation import SimulationResult, SimulationSettings, build_scenario, simulate
from ..simulation.engines import get_engine, resolve_engine
from ..simulation.run import finish


@dataclass(frozen=True, eq=False)
class FeedbackTrace:
    r"""A run with the Smith predictor's feedback recorded.

    Attributes:
        result: The run, as :func:`~pusupu.simulation.simulate` returns it (the same
            numbers: recording the feedback changes none).
        t: Control instants of the feedback samples (K,) [s]: every recorded instant but the
            last (the feedback at t_k is formed from the force measured at t_k, in the step
            that follows).
        feedback: The PI's feedback :math:`y_{fb}` at those instants (K,) [N].
        model_output: The predictor model's undelayed output :math:`\hat y` (K,) [N], in
            deviation from the initial command.
        undelayed: The same scenario without the delay and the predictor (the default engine).
    """

    result: SimulationResult
    t: np.ndarray
    feedback: np.ndarray
    model_output: np.ndarray
    undelayed: SimulationResult

    def summary(self) -> dict:
        """RMS [N] of the feedback and of the plant's force minus the undelayed run's F6."""
        k = self.t.size
        free = self.undelayed.forces_actual[:k, 5]
        rms = lambda x: float(np.sqrt(np.mean(x * x)))  # noqa: E731
        return {"controller": self.result.settings.controller, "samples": k,
                "rms_feedback_minus_undelayed_N": rms(self.feedback - free),
                "rms_plant_minus_undelayed_N": rms(self.result.forces_actual[:k, 5] - free),
                "rms_feedback_minus_plant_N": rms(self.feedback
                                                  - self.result.forces_actual[:k, 5])}


def feedback_trace(robot: Robot, settings: SimulationSettings, branch6_model=None,
                   engine: str | None = None) -> FeedbackTrace:
    """Run ``settings`` (with a Smith predictor) and record the PI's feedback, Eq. (47)'s output.

    Args:
        robot: The robot.
        settings: A run with ``smith = True``.
        branch6_model: The T–S feedback model for fuzzy-PI (``None``: the default fit).
        engine: Closed-loop engine (``None``: the default for the settings), for both runs.

    Returns:
        The trace, with the same scenario run without the delay and the predictor beside it
        (on a second thread).

    Raises:
        InputError: No Smith predictor in ``settings``.
        DivergenceError: The run diverged (with the partial result).
    """
    if not settings.smith:
        raise InputError("feedback_trace: the settings have no Smith predictor (smith = false);"
                         " without one the PI's feedback is the measurement itself")
    name = resolve_engine(engine, settings)
    run_engine = get_engine(name)
    free_settings = dataclasses.replace(settings, delay=0.0, smith=False, smith_filter=0.0,
                                        delay_preview=False)
    if branch6_model is None and settings.controller == "fuzzy-pi":
        default_branch6_model(robot)  # fitted (and cached) once, before the threads read it
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="pusupu-free") as pool:
        free_run = pool.submit(simulate, robot, free_settings, branch6_model, engine=engine)
        wall0 = time.perf_counter()
        sc = dataclasses.replace(build_scenario(robot, settings, branch6_model),
                                 record_feedback=True)
        out = run_engine(sc, False)
        result = finish(sc, out, time.perf_counter() - wall0)  # DivergenceError if it diverged
        undelayed = free_run.result()
    return FeedbackTrace(result=result, t=out.t[:out.feedback.size].copy(),
                         feedback=out.feedback, model_output=out.model_output,
                         undelayed=undelayed)
