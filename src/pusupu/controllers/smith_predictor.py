r"""Smith predictor around any controller (paper Sect. 5, Fig. 8b), and its robustness check.

With a delay-free model :math:`\hat G` and a model delay :math:`\hat\tau`, the primary
controller C sees the feedback

.. math:: y_{fb} = y + \hat y(t) - \hat y(t - \hat\tau),

so with a perfect model (:math:`\hat G = G`, :math:`\hat\tau = \tau`) the loop is

.. math:: \frac{Y}{R} = \frac{C G}{1 + C G} e^{-\tau s}.

The paper's Eq. (47) drops the remaining :math:`e^{-\tau s}`: the predictor removes the delay
from the characteristic equation, not from the response. What Eq. (47) does transfer is the
feedback the controller sees: with a perfect model :math:`Y_{fb}/R = C G / (1 + C G)`
(:attr:`SmithPredictor.feedback`). See ``docs/smith_predictor.md``.

The *filtered* Smith predictor (Normey-Rico and Camacho) passes the model error
:math:`y - \hat y(t - \hat\tau)` through a filter :math:`F_r` before it joins
:math:`\hat y`; here :math:`F_r` is a first-order low-pass of time constant :math:`T_f`
(:func:`error_filter_pole`), unit gain at zero frequency, so steady states and, with a
perfect model (zero model error), the whole reference response are the plain predictor's.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import DivergenceError, InputError, PusupuError
from .base import Controller
from .delay import DelayLine, DelayRounding, delay_samples
from .lti import DiscreteStateSpace
from .pid import PIController

#: Relative tolerance on equal sampling periods of a controller and a model.
DT_TOLERANCE = 1e-12


def error_filter_pole(time_constant: float, dt: float) -> float:
    r"""Pole a of the model-error low-pass :math:`f_k = a f_{k-1} + (1 - a) e_k` [-].

    The pole-matched first-order low-pass :math:`1/(T_f s + 1)`: :math:`a = e^{-dt/T_f}`, unit
    gain at zero frequency, no sample of delay added (0 for ``time_constant`` 0: no filter).

    Args:
        time_constant: T_f in [s], >= 0.
        dt: Sampling period in [s], > 0.

    Raises:
        InputError: T_f negative or not finite.
    """
    if not (math.isfinite(time_constant) and time_constant >= 0.0):
        raise InputError(f"model-error filter time constant must be finite and >= 0 s, got "
                         f"{time_constant!r}")
    return math.exp(-dt / time_constant) if time_constant > 0.0 else 0.0


def _check_same_dt(what: str, dt: float, other: float) -> None:
    if not math.isclose(dt, other, rel_tol=DT_TOLERANCE):  # both > 0 (DiscreteStateSpace)
        raise InputError(f"{what} is sampled at dt = {other} s but the controller at {dt} s; "
                         "resample the model at the control period")


def _check_strictly_proper(what: str, model: DiscreteStateSpace) -> None:
    if not model.strictly_proper:
        raise InputError(f"{what} has a nonzero D matrix: its output at sample k would depend on "
                         "the command being computed (an algebraic loop through the "
                         "controller); use a strictly proper model (ZOH of a strictly proper G)")


class SmithPredictor(Controller):
    r"""Smith predictor (Fig. 8b) around a primary controller and a delay-free model.

    Causality, at sample k (model state :math:`\hat x_0 = 0`, model output history zero):

    1. :math:`\hat y_k = \hat C \hat x_k` from model states up to sample k (inputs up to
       :math:`u_{k-1}`); :math:`\hat D` must be zero;
    2. :math:`y_{fb,k} = \hat y_k + (y_k - \hat y_{k-\hat n})`, :math:`\hat n = \hat\tau / dt`
       (the model error is formed first, so a perfect model feeds C exactly
       :math:`\hat y_k`); with :math:`\hat n = 0`, :math:`y_{fb,k} = y_k`. With an error
       filter (the filtered Smith predictor) the model error is first low-passed,
       :math:`f_k = a f_{k-1} + (1 - a) e_k`, the filter starting at its first input
       (:math:`f_{-1} = e_0`: a plant that starts away from the model's zero, e.g. at a
       static force, is no step to the filter);
    3. :math:`u_k = C(r_k, y_{fb,k})`;
    4. :math:`\hat x_{k+1} = \hat A \hat x_k + \hat B u_k`: u_k enters the model at sample k,
       exactly as it enters a delay-free ZOH plant.

    With a perfect model and a plant whose input is delayed by n samples, C sees the
    delay-free loop's output, so the plant output is that loop's output shifted by n samples.

    Attributes:
        controller: The primary controller C (reset and stepped by this object).
        model: The delay-free model :math:`\hat G`, p outputs and m inputs.
        dt: Control period in [s] (the controller's).
    """

    def __init__(self, controller: Controller, model: DiscreteStateSpace, model_delay: float,
                 *, rounding: DelayRounding = "exact", error_filter: float = 0.0):
        r"""Wrap ``controller`` with a predictor.

        Args:
            controller: Primary controller C; its measurement input receives
                :math:`y_{fb}` and its output u drives the model.
            model: Delay-free plant model sampled at ``controller.dt``, strictly proper. A
                gain mismatch is ``plant.scaled(ratio)``.
            model_delay: Model delay :math:`\hat\tau` in [s], >= 0.
            rounding: How a ``model_delay`` that is not a multiple of dt is handled
                (see :func:`pusupu.controllers.delay.delay_samples`).
            error_filter: Time constant T_f in [s] of the low-pass on the model error (the
                filtered Smith predictor); 0 (default): the plain predictor.
        """
        _check_same_dt("the Smith model", controller.dt, model.dt)
        self.error_filter = float(error_filter)
        self._pole = error_filter_pole(self.error_filter, controller.dt)
        _check_strictly_proper("the Smith model", model)
        self.controller = controller
        self.model = model
        self.dt = controller.dt
        self._line = DelayLine(model_delay, controller.dt, rounding=rounding)
        self.reset()

    @property
    def model_delay(self) -> float:
        """Realised model delay n dt in [s]."""
        return self._line.delay

    @property
    def model_delay_samples(self) -> int:
        """Model delay in samples."""
        return self._line.samples

    @property
    def model_output(self) -> np.ndarray:
        r"""Model output :math:`\hat y_k` of shape (p,) used at the last step."""
        return self._yhat.copy()

    @property
    def feedback(self) -> np.ndarray:
        r"""The feedback :math:`y_{fb,k}` of shape (p,) the controller saw at the last step.

        What the paper's Eq. (47) transfers: with a perfect model, r -> y_fb is
        C G / (1 + C G), the delay-free loop (the plant output is that delayed by tau).
        """
        return np.array(self._fb, dtype=float).reshape(self.model.n_outputs)

    def reset(self) -> None:
        """Reset the primary controller, the model state and the model-output history."""
        self.controller.reset()
        self._line.reset()
        self._x = np.zeros(self.model.n_states)
        self._yhat = np.zeros(self.model.n_outputs)
        self._fb: np.ndarray | float = np.zeros(self.model.n_outputs)
        self._filtered: np.ndarray | float | None = None
        self._sample = 0

    def step(self, reference: np.ndarray | float, measurement: np.ndarray | float,
             feedforward: np.ndarray | float | None = None) -> np.ndarray | float:
        """Advance one sample.

        Args:
            reference: Set point r_k, a float (p = 1) or of shape (p,).
            measurement: Measured (delayed) plant output y_k, same shape as ``reference``.
            feedforward: Passed on to the primary controller.

        Returns:
            The primary controller's command u_k (float or shape (m,)).

        Raises:
            InputError: A measurement of the wrong shape or holding NaN or inf.
            PusupuError: The primary controller returned a command of the wrong size or a
                non-finite one.
        """
        p, m = self.model.n_outputs, self.model.n_inputs
        y = np.asarray(measurement, dtype=float)
        scalar = y.ndim == 0
        if (scalar and p != 1) or (not scalar and y.shape != (p,)):
            raise InputError(f"Smith predictor model has {p} outputs, got a measurement of "
                             f"shape {y.shape}")
        if not np.all(np.isfinite(y)):
            raise InputError(f"Smith predictor got a NaN or inf measurement at sample "
                             f"{self._sample}: {measurement}")
        yhat = self.model.c @ self._x
        self._yhat = yhat
        if self._line.samples == 0:
            feedback: np.ndarray | float = measurement
        else:
            yhat_now = float(yhat[0]) if scalar else yhat
            error = y - self._line.push(yhat_now)
            if self._pole > 0.0:  # the filtered Smith predictor
                previous = error if self._filtered is None else self._filtered
                error = self._pole * previous + (1.0 - self._pole) * error
                self._filtered = error
            feedback = yhat_now + error
        self._fb = feedback
        command = self.controller.step(reference, feedback, feedforward)
        u = np.asarray(command, dtype=float).reshape(-1)
        if u.shape != (m,) or not np.all(np.isfinite(u)):
            raise PusupuError(f"primary controller returned {command!r} at sample {self._sample}; "
                              f"the Smith model needs {m} finite input(s)")
        self._x = self.model.a @ self._x + self.model.b @ u
        self._sample += 1
        return command


@dataclass(frozen=True, eq=False)
class LoopResponse:
    """Sampled closed-loop response from rest.

    Attributes:
        time: Sample times t_k = k dt in [s], of shape (N,).
        reference: r_k, of shape (N,) for a single output or (N, p).
        output: Plant output y_k, same shape as ``reference``.
        command: Controller output u_k, of shape (N,) for a single input or (N, m).
    """

    time: np.ndarray
    reference: np.ndarray
    output: np.ndarray
    command: np.ndarray


def simulate_loop(controller: Controller, plant: DiscreteStateSpace, reference: object, *,
                  plant_delay: float = 0.0, rounding: DelayRounding = "exact",
                  divergence_bound: float = math.inf) -> LoopResponse:
    """Run controller and plant, from rest, with an exact input delay on the plant.

    At sample k: y_k = C x_k; u_k = controller.step(r_k, y_k);
    x_{k+1} = A x_k + B u_{k-n} with n = plant_delay / dt (u_{j<0} = 0). The controller is
    reset first.

    Args:
        controller: Any controller (a bare PI, or a :class:`SmithPredictor` around one).
        plant: Strictly proper discrete plant at the controller's dt.
        reference: r_k of shape (N,) (single output) or (N, p).
        plant_delay: Plant input delay tau in [s].
        rounding: Handling of a tau that is not a multiple of dt.
        divergence_bound: Largest |y_k| accepted (in the output's units).

    Returns:
        The response.

    Raises:
        DivergenceError: |y_k| exceeded ``divergence_bound`` or became non-finite; ``partial``
            holds the response up to that sample.
    """
    _check_same_dt("the plant", controller.dt, plant.dt)
    _check_strictly_proper("the plant", plant)
    ref = np.asarray(reference, dtype=float)
    single = ref.ndim == 1
    p, m = plant.n_outputs, plant.n_inputs
    if not ((single and p == 1) or (ref.ndim == 2 and ref.shape[1] == p)):
        raise InputError(f"reference must be of shape (N,) or (N, {p}), got {ref.shape}")
    n_samples = ref.shape[0]
    line = DelayLine(plant_delay, plant.dt, rounding=rounding)
    time = np.arange(n_samples) * plant.dt
    out = np.zeros((n_samples, p))
    cmd = np.zeros((n_samples, m))
    x = np.zeros(plant.n_states)
    controller.reset()

    def response(k: int) -> LoopResponse:
        return LoopResponse(time[:k], ref[:k], out[:k, 0] if single else out[:k],
                            cmd[:k, 0] if single and m == 1 else cmd[:k])

    for k in range(n_samples):
        y = plant.c @ x
        if not np.all(np.abs(y) <= divergence_bound):
            raise DivergenceError(f"closed-loop output {y} left the bound {divergence_bound} at "
                                  f"sample {k} (t = {time[k]:.6g} s)", time=float(time[k]),
                                  quantity="output", partial=response(k))
        out[k] = y
        u = controller.step(ref[k], y[0] if single else y)
        u_vec = np.asarray(u, dtype=float).reshape(-1)
        if u_vec.shape != (m,):
            raise InputError(f"controller returned {u_vec.size} values at sample {k}, the "
                             f"plant takes {m} inputs")
        cmd[k] = u_vec
        x = plant.a @ x + plant.b @ line.push(u_vec)
    return response(n_samples)


def closed_loop(plant: DiscreteStateSpace, controller: DiscreteStateSpace, plant_delay: int,
                model: DiscreteStateSpace | None = None, model_delay: int = 0,
                error_filter: float = 0.0) -> DiscreteStateSpace:
    r"""The linear closed loop r -> y, with or without a Smith predictor, as one model.

    Same sample convention as :func:`simulate_loop` and :class:`SmithPredictor`; the state
    stacks plant, model, controller, the n-sample register of u, the
    :math:`\hat n`-sample register of :math:`\hat y` and the model-error filter's state
    :math:`f_{k-1}`. Its spectral radius decides stability exactly (for a PI this is the
    unsaturated loop).

    Args:
        plant: Strictly proper plant, p outputs and m inputs.
        controller: Linear controller from e = r - y_fb (p inputs) to u (m outputs), e.g.
            :meth:`PIController.to_state_space`.
        plant_delay: Plant input delay n in samples.
        model: Smith model (``None``: no predictor, y_fb = y).
        model_delay: Model delay in samples.
        error_filter: Time constant T_f in [s] of the filtered predictor's model-error
            low-pass (0: the plain predictor; :func:`error_filter_pole`).

    Returns:
        The closed loop with input r (p) and output y (p).
    """
    _check_same_dt("the controller model", plant.dt, controller.dt)
    _check_strictly_proper("the plant", plant)
    p, m = plant.n_outputs, plant.n_inputs
    if (controller.n_inputs, controller.n_outputs) != (p, m):
        raise InputError(f"controller maps {controller.n_inputs} -> {controller.n_outputs} "
                         f"signals, the loop needs {p} -> {m}")
    if plant_delay < 0 or model_delay < 0:
        raise InputError(f"delays must be >= 0 samples, got {plant_delay}, {model_delay}")
    if model is not None:
        _check_same_dt("the Smith model", plant.dt, model.dt)
        _check_strictly_proper("the Smith model", model)
    n_model = model.n_states if model is not None else 0
    n_hist = model_delay if model is not None else 0
    pole = error_filter_pole(error_filter, plant.dt) if n_hist else 0.0
    n_filter = p if pole > 0.0 else 0
    sizes = [plant.n_states, n_model, controller.n_states, plant_delay * m, n_hist * p,
             n_filter]
    start = np.concatenate([[0], np.cumsum(sizes)])
    eye = np.eye(int(start[-1]))

    def rows(block: int, first: int = 0, count: int | None = None) -> np.ndarray:
        lo = start[block] + first
        return eye[lo:(start[block + 1] if count is None else lo + count)]

    def u_reg(j: int) -> np.ndarray:  # u_{k-j}, j = 1..n
        return rows(3, (j - 1) * m, m)

    def y_reg(j: int) -> np.ndarray:  # yhat_{k-j}, j = 1..n_hist
        return rows(4, (j - 1) * p, p)

    y = plant.c @ rows(0)
    if model is not None and n_hist > 0:
        yhat = model.c @ rows(1)
        error = y - y_reg(n_hist)
        if n_filter:  # f_k = a f_{k-1} + (1 - a) e_k, f_{k-1} the filter block's state
            error = pole * rows(5) + (1.0 - pole) * error
        feedback = yhat + error
    else:
        feedback = y
    e_x, e_r = -feedback, np.eye(p)
    u_x = controller.c @ rows(2) + controller.d @ e_x
    u_r = controller.d @ e_r

    a_rows = [plant.a @ rows(0) + plant.b @ (u_reg(plant_delay) if plant_delay else u_x)]
    b_rows = [np.zeros((plant.n_states, p)) if plant_delay else plant.b @ u_r]
    if model is not None:
        a_rows.append(model.a @ rows(1) + model.b @ u_x)
        b_rows.append(model.b @ u_r)
    a_rows.append(controller.a @ rows(2) + controller.b @ e_x)
    b_rows.append(controller.b @ e_r)
    if plant_delay:
        a_rows += [u_x] + [u_reg(j - 1) for j in range(2, plant_delay + 1)]
        b_rows += [u_r] + [np.zeros((m, p))] * (plant_delay - 1)
    if n_hist:
        assert model is not None  # n_hist > 0 only with a model
        a_rows += [model.c @ rows(1)] + [y_reg(j - 1) for j in range(2, n_hist + 1)]
        b_rows += [np.zeros((p, p))] * n_hist
    if n_filter:
        a_rows.append(error)
        b_rows.append(np.zeros((p, p)))
    return DiscreteStateSpace(np.vstack(a_rows), np.vstack(b_rows), y, np.zeros((p, p)),
                              plant.dt)


_ONE_BLAS_THREAD = threading.Lock()


def spectral_radius(system: DiscreteStateSpace) -> float:
    """Largest eigenvalue modulus of A (the model is asymptotically stable iff it is < 1).

    LAPACK runs on one BLAS thread: a delay loop's A (hundreds of states, almost all of them
    a shift register) is too small to gain from more, and on a shared machine threaded
    OpenBLAS took 6-10x longer (measured 2026-12-24, docs/core.md); one thread also makes the
    value independent of the machine's core count (a delay loop's clustered eigenvalues are
    ill-conditioned: the thread count moved the 11th digit). The limit is process-wide and
    threadpoolctl's contexts do not nest across threads, so calls from several threads take
    turns.
    """
    if system.n_states == 0:
        return 0.0
    with _ONE_BLAS_THREAD, threadpool_limits(limits=1, user_api="blas"):
        return float(np.max(np.abs(np.linalg.eigvals(system.a))))


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of a single-output loop.

    Attributes:
        overshoot: (max y - r_final) / |r_final|, at least 0 [-] (a fraction, not percent).
        iae: Integrated absolute error sum |r_k - y_k| dt over the record [output unit x s];
            it includes the unavoidable dead time tau |r_final|.
        final_error: |r - y| at the last sample [output unit].
    """

    overshoot: float
    iae: float
    final_error: float


def step_metrics(response: LoopResponse) -> StepMetrics:
    """Overshoot, IAE and final error of a single-output step response.

    Args:
        response: Response to a reference of shape (N,) whose last value is nonzero.

    Returns:
        The metrics.
    """
    if response.output.ndim != 1:
        raise InputError("step_metrics needs a single-output response (shape (N,))")
    r_final = float(response.reference[-1])
    if r_final == 0.0:
        raise InputError("step_metrics needs a nonzero final reference")
    err = response.reference - response.output
    dt = float(response.time[1] - response.time[0]) if response.time.size > 1 else 0.0
    peak = float(np.max(response.output * math.copysign(1.0, r_final)))
    return StepMetrics(overshoot=max(0.0, (peak - abs(r_final)) / abs(r_final)),
                       iae=float(np.sum(np.abs(err)) * dt), final_error=float(abs(err[-1])))


@dataclass(frozen=True)
class RobustnessRow:
    """One mismatch case of :func:`smith_robustness`.

    Attributes:
        predictor: False for the reference row without a Smith predictor.
        model_delay_ratio: Model delay over plant delay [-] (``None`` without predictor).
        model_gain_ratio: Model gain over plant gain [-] (``None`` without predictor).
        model_delay: Realised model delay in [s] (``None`` without predictor).
        spectral_radius: Of the linear closed loop (< 1: stable).
        stable: ``spectral_radius < 1``.
        overshoot: Step overshoot [-] over the record; ``inf`` if the response diverged.
        iae: IAE over the record [output unit x s]; ``inf`` if the response diverged.
    """

    predictor: bool
    model_delay_ratio: float | None
    model_gain_ratio: float | None
    model_delay: float | None
    spectral_radius: float
    stable: bool
    overshoot: float
    iae: float


def smith_robustness(plant: DiscreteStateSpace, delay: float, controller: PIController,
                     model_delay_ratios: Iterable[float] = (0.8, 0.9, 1.0, 1.1, 1.2),
                     model_gain_ratios: Iterable[float] = (0.75, 1.0, 1.25), *,
                     duration: float, amplitude: float = 1.0,
                     model: DiscreteStateSpace | None = None, include_no_predictor: bool = True,
                     divergence_factor: float = 1e3) -> tuple[RobustnessRow, ...]:
    r"""Step responses of the Smith loop for each model delay and gain mismatch.

    Each case uses the model ``(model or plant).scaled(gain_ratio)`` with delay
    ``delay_ratio * delay`` rounded to the nearest sample, simulates a step of ``amplitude``
    for ``duration`` seconds through :func:`simulate_loop` and reports the linear loop's
    spectral radius (:func:`closed_loop`) with the step metrics.

    Args:
        plant: Strictly proper single-input single-output plant.
        delay: Plant input delay tau in [s], a multiple of ``plant.dt``.
        controller: Primary PI (reused; reset for every case). Its limits act in the
            simulation but not in the spectral radius.
        model_delay_ratios: Values of :math:`\hat\tau / \tau` [-].
        model_gain_ratios: Values of the model's gain over the plant's [-].
        duration: Simulated time per case in [s].
        amplitude: Step size [output unit].
        model: Nominal model (default: the plant itself, i.e. a perfect structure).
        include_no_predictor: Prepend the row of the bare PI on the delayed plant.
        divergence_factor: A response beyond this multiple of ``amplitude`` counts as diverged.

    Returns:
        The no-predictor row (if asked) then one row per (delay ratio, gain ratio), delay
        ratio major.
    """
    if plant.n_inputs != 1 or plant.n_outputs != 1:
        raise InputError("smith_robustness takes a single-input single-output plant")
    nominal = plant if model is None else model
    n_plant = delay_samples(delay, plant.dt)
    ref = np.full(int(round(duration / plant.dt)), float(amplitude))
    c_ss = controller.to_state_space()
    bound = divergence_factor * abs(amplitude)

    def run(ctrl: Controller) -> tuple[float, float]:
        try:
            metrics = step_metrics(simulate_loop(ctrl, plant, ref, plant_delay=delay,
                                                 divergence_bound=bound))
        except DivergenceError:
            return math.inf, math.inf
        return metrics.overshoot, metrics.iae

    rows = []
    if include_no_predictor:
        rho = spectral_radius(closed_loop(plant, c_ss, n_plant))
        rows.append(RobustnessRow(False, None, None, None, rho, rho < 1.0, *run(controller)))
    for ratio in model_delay_ratios:
        for gain in model_gain_ratios:
            scaled = nominal.scaled(gain)
            smith = SmithPredictor(controller, scaled, ratio * delay, rounding="nearest")
            rho = spectral_radius(closed_loop(plant, c_ss, n_plant, scaled,
                                              smith.model_delay_samples))
            rows.append(RobustnessRow(True, float(ratio), float(gain), smith.model_delay, rho,
                                      rho < 1.0, *run(smith)))
    return tuple(rows)
