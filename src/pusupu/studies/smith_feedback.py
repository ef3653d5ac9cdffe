r"""The paper-literal reading of Fig. 14: the predictor-augmented feedback that Eq. (47) transfers.

Eq. (47) gives :math:`W_s = C G / (1 + C G)` and the paper reads it as the input-output
transfer, with no delay left. The plant's force still arrives tau late (docs/smith_predictor.md,
"Eq. (47) erratum"); what :math:`C G / (1 + C G)` does transfer, with a perfect model, is the
signal the PI is fed back,

.. math:: y_{fb} = \hat y + (y - \hat y(t - \hat\tau)),

the model's undelayed force plus the model error. The paper's Fig. 14, "the same as Fig. 10b
which is without lag", is what this signal would look like; :func:`feedback_trace` runs a
scenario in the Python engine's closed loop and reads :math:`y_{fb}` of every recorded control
instant from the predictor (:attr:`~pusupu.controllers.SmithPredictor.feedback`), beside the
plant's own result.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..controllers.smith_predictor import SmithPredictor
from ..description.robot import Robot
from ..errors import DivergenceError, InputError
from ..simulation import SimulationResult, SimulationSettings, build_scenario, simulate
from ..simulation.engines.python import ClosedLoop
from ..simulation.recording import Divergence
from ..simulation.run import assemble, describe


@dataclass(frozen=True, eq=False)
class FeedbackTrace:
    r"""A run with the Smith predictor's feedback recorded.

    Attributes:
        result: The run, as :func:`~pusupu.simulation.simulate` with the Python engine
            returns it.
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


def feedback_trace(robot: Robot, settings: SimulationSettings,
                   branch6_model=None) -> FeedbackTrace:
    """Run ``settings`` (with a Smith predictor) and record the PI's feedback, Eq. (47)'s output.

    Args:
        robot: The robot.
        settings: A run with ``smith = True`` on the Pinocchio plant.
        branch6_model: The T–S feedback model for fuzzy-PI (``None``: the default fit).

    Returns:
        The trace, with the same scenario run without the delay and the predictor beside it.

    Raises:
        InputError: No Smith predictor in ``settings``.
        DivergenceError: The run diverged (with the partial result).
    """
    if not settings.smith:
        raise InputError("feedback_trace: the settings have no Smith predictor (smith = false);"
                         " without one the PI's feedback is the measurement itself")
    wall0 = time.perf_counter()
    sc = build_scenario(robot, settings, branch6_model)
    loop = ClosedLoop(sc)
    smith = loop.branch6_controller
    assert isinstance(smith, SmithPredictor)
    every = sc.record_every
    t, fb, yhat = [], [], []
    divergence: Divergence | None = None
    try:
        while loop.k < sc.n_steps:
            k = loop.k
            loop.step()
            if k % every == 0:
                t.append(k * sc.dt)
                fb.append(float(smith.feedback[0]))
                yhat.append(float(smith.model_output[0]))
    except Divergence as div:
        divergence = div
    finally:
        loop.plant.close()
    out = loop.output(divergence)
    result = assemble(sc, out, time.perf_counter() - wall0)
    if divergence is not None:
        raise DivergenceError(describe(sc, divergence)[0], time=divergence.time,
                              quantity=describe(sc, divergence)[1], partial=result)
    free = simulate(robot, dataclasses.replace(settings, delay=0.0, smith=False,
                                               smith_filter=0.0, delay_preview=False),
                    branch6_model)
    return FeedbackTrace(result=result, t=np.array(t), feedback=np.array(fb),
                         model_output=np.array(yhat), undelayed=free)
