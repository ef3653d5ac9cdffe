"""What an engine hands back: the recorded samples, the feedback counts and how the run ended.

Both engines fill the same :class:`EngineOutput`; :func:`pusupu.simulation.simulate` turns it
into a :class:`~pusupu.simulation.SimulationResult` and a divergence into the same named
:class:`~pusupu.errors.DivergenceError` (with the partial result), whichever engine ran.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class Divergence(Exception):  # noqa: N818 - an engine-internal signal, not a user error
    """A divergence check that fired inside an engine's loop.

    Args:
        time: Simulated time of the step that failed [s].
        kind: ``"state"`` (non-finite), ``"force"``, ``"current"``, ``"closure_residual"`` or
            ``"exception"``.
        value: The offending value ([N], [A], [m]; NaN for the others).
        branch: 0-based branch of a force or current, else -1.
        detail: For ``"exception"``: the exception's type and message; for ``"state"``: the
            plant's reason when it gives one (``MinimalPlant.failure``), else ``""``.
    """

    def __init__(self, time: float, kind: str, value: float, branch: int, detail: str = ""):
        super().__init__(kind)
        self.time, self.kind, self.value, self.branch, self.detail = (time, kind, value,
                                                                     branch, detail)


@dataclass(frozen=True, eq=False)
class EngineOutput:
    """Recorded samples of one run (M rows; fewer than planned when it diverged).

    Attributes:
        t: Times (M,) [s].
        pose: Platform poses (M, 5) [m, rad].
        sliders: Slider positions (M, 6) [m].
        forces: Screw forces (M, 6) [N].
        command6: Branch-6 command as it reaches the actuator (M,) [N].
        currents: q-axis currents (M, 6) [A].
        closure: Loop-closure gap (M,) [m].
        clamped_steps: Control periods whose T–S input was clamped to the training range.
        uncovered_steps: Control periods whose T–S input fired no stored rule.
        max_excess: Largest excursion of each active T–S input beyond its training range
            (n_a,) [input units] (empty without a T–S feedback).
        divergence: What stopped the run, or ``None`` when it completed.
        saturated_steps: Control periods in which each drive sat on its limit (6,) (all 0
            without ``saturation``).
        first_saturation: Time of each drive's first saturated step (6,) [s], inf if none.
        feedback: With ``Scenario.record_feedback``: the Smith predictor's feedback y_fb the
            PI saw in the step that starts at each recorded instant but the last (K,) [N]
            (K = M - 1 for a completed run; the samples of the steps that completed); else
            empty.
        model_output: With ``record_feedback``: the predictor model's undelayed output
            y-hat in those steps (K,) [N], in deviation from the operating point; else empty.
    """

    t: np.ndarray
    pose: np.ndarray
    sliders: np.ndarray
    forces: np.ndarray
    command6: np.ndarray
    currents: np.ndarray
    closure: np.ndarray
    clamped_steps: int
    uncovered_steps: int
    max_excess: np.ndarray
    divergence: Divergence | None
    saturated_steps: np.ndarray = field(default_factory=lambda: np.zeros(6, dtype=int))
    first_saturation: np.ndarray = field(default_factory=lambda: np.full(6, np.inf))
    feedback: np.ndarray = field(default_factory=lambda: np.zeros(0))
    model_output: np.ndarray = field(default_factory=lambda: np.zeros(0))


class Recorder:
    """Preallocated buffers of the reference engine."""

    def __init__(self, m: int, feedback: bool = False):
        self.k = 0
        self.n_feedback = 0
        self.fb = np.empty(m if feedback else 0)
        self.model_output = np.empty(m if feedback else 0)
        self.t = np.empty(m)
        self.pose = np.empty((m, 5))
        self.sliders = np.empty((m, 6))
        self.forces = np.empty((m, 6))
        self.command6 = np.empty(m)
        self.currents = np.empty((m, 6))
        self.closure = np.empty(m)
        self.clamped_steps = 0
        self.uncovered_steps = 0
        self.max_excess = np.zeros(0)
        self.saturated_steps = np.zeros(6, dtype=int)
        self.first_saturation = np.full(6, np.inf)

    def add(self, t: float, pose: np.ndarray, sliders: np.ndarray, forces: np.ndarray,
            cmd6: float, currents: np.ndarray, closure: float) -> None:
        """Store one sample."""
        k = self.k
        self.t[k] = t
        self.pose[k] = pose
        self.sliders[k] = sliders
        self.forces[k] = forces
        self.command6[k] = cmd6
        self.currents[k] = currents
        self.closure[k] = closure
        self.k = k + 1

    def feedback(self, fb: float, yhat: float) -> None:
        """Store the Smith predictor's y_fb [N] and y-hat [N] of a step from a recording instant."""
        self.fb[self.n_feedback] = fb
        self.model_output[self.n_feedback] = yhat
        self.n_feedback += 1

    def clamped(self, excess: np.ndarray) -> None:
        """Count one clamped T–S evaluation with its excursion per active input."""
        self.clamped_steps += 1
        self.max_excess = excess if self.max_excess.size == 0 else np.maximum(self.max_excess,
                                                                              excess)

    def saturated(self, t: float, branches: np.ndarray) -> None:
        """Count a step at time t [s] in which ``branches`` (6,) bool sat on a drive limit."""
        self.saturated_steps += branches
        self.first_saturation = np.where(branches & np.isinf(self.first_saturation), t,
                                         self.first_saturation)

    def output(self, divergence: Divergence | None) -> EngineOutput:
        """The samples recorded so far."""
        m = self.k
        return EngineOutput(t=self.t[:m].copy(), pose=self.pose[:m].copy(),
                            sliders=self.sliders[:m].copy(), forces=self.forces[:m].copy(),
                            command6=self.command6[:m].copy(), currents=self.currents[:m].copy(),
                            closure=self.closure[:m].copy(), clamped_steps=self.clamped_steps,
                            uncovered_steps=self.uncovered_steps,
                            max_excess=self.max_excess.copy(), divergence=divergence,
                            saturated_steps=self.saturated_steps.copy(),
                            first_saturation=self.first_saturation.copy(),
                            feedback=self.fb[:self.n_feedback].copy(),
                            model_output=self.model_output[:self.n_feedback].copy())
