"""The linear closed loop and the robustness grid: argument checks, edge cases, row fields.

closed_loop() is held to simulate_loop() (a second algorithm: the loop stepped sample by
sample) where the Smith-predictor tests do not reach: no plant delay, a model with no model
delay, a model delay without a model. smith_robustness() is held to its documented defaults
and row fields; PIController.to_state_space() to its channel count for mixed gain shapes.
"""

import math

import numpy as np
import pytest

import pusupu.controllers.smith_predictor as smith_module
from pusupu.controllers import (
    DiscreteStateSpace,
    PIController,
    PIGains,
    SmithPredictor,
    smith_robustness,
)
from pusupu.controllers.smith_predictor import closed_loop, simulate_loop, spectral_radius
from pusupu.errors import InputError

DT = 1e-3  # [s]
STEPS = 400
LOOP_TOL = 1e-10  # closed_loop() response against simulate_loop(), absolute on O(1) outputs


def _plant(gain=10.0, dt=DT):
    """ZOH of K / (0.05 s + 1)."""
    return DiscreteStateSpace.from_transfer_function([gain], [0.05, 1.0], dt)


def _pi(dt=DT):
    return PIController(PIGains(0.05, 1.2), dt)


def _response(system: DiscreteStateSpace, r: np.ndarray) -> np.ndarray:
    """Output of ``system`` from rest for the input sequence r (N,)."""
    x, y = np.zeros(system.n_states), np.empty(r.size)
    for k, rk in enumerate(r):
        y[k] = (system.c @ x + system.d[:, 0] * rk)[0]
        x = system.a @ x + system.b[:, 0] * rk
    return y


STEP = np.ones(STEPS)


@pytest.mark.parametrize("delay", [0, 5])
def test_closed_loop_without_predictor_is_the_stepped_loop(delay):
    """The r -> y model of closed_loop() equals simulate_loop() of the PI, delayed plant."""
    plant = _plant()
    loop = closed_loop(plant, _pi().to_state_space(), delay)
    stepped = simulate_loop(_pi(), plant, STEP, plant_delay=delay * DT).output
    np.testing.assert_allclose(_response(loop, STEP), stepped, rtol=0, atol=LOOP_TOL)


def test_a_model_without_model_delay_feeds_the_measurement_back():
    """A model with model_delay = 0 (the default) feeds y back: the bare PI's loop.

    This is SmithPredictor's convention for n_hat = 0 (y_fb = y).
    """
    plant = _plant()
    with_model = closed_loop(plant, _pi().to_state_space(), 5, plant.scaled(0.5))
    bare = closed_loop(plant, _pi().to_state_space(), 5)
    np.testing.assert_allclose(_response(with_model, STEP), _response(bare, STEP), rtol=0,
                               atol=LOOP_TOL)
    stepped = simulate_loop(SmithPredictor(_pi(), plant.scaled(0.5), 0.0), plant, STEP,
                            plant_delay=5 * DT).output
    np.testing.assert_allclose(_response(with_model, STEP), stepped, rtol=0, atol=LOOP_TOL)


def test_a_model_delay_without_a_model_is_ignored():
    """model=None means no predictor, whatever model_delay says."""
    plant = _plant()
    ignored = closed_loop(plant, _pi().to_state_space(), 5, None, 7)
    bare = closed_loop(plant, _pi().to_state_space(), 5)
    assert ignored.n_states == bare.n_states
    np.testing.assert_allclose(_response(ignored, STEP), _response(bare, STEP), rtol=0,
                               atol=LOOP_TOL)


def _proper(dt=DT):
    return DiscreteStateSpace(np.array([[0.5]]), np.array([[1.0]]), np.array([[1.0]]),
                              np.array([[0.2]]), dt)


PROPER = ("has a nonzero D matrix: its output at sample k would depend on the command being "
          "computed (an algebraic loop through the controller); use a strictly proper model "
          "(ZOH of a strictly proper G)")
RESAMPLE = "resample the model at the control period"

#: call -> the whole message
MESSAGES = {
    "controller dt": (lambda: closed_loop(_plant(), _pi(2e-3).to_state_space(), 1),
                      f"the controller model is sampled at dt = 0.002 s but the controller at "
                      f"0.001 s; {RESAMPLE}"),
    "plant not strictly proper": (lambda: closed_loop(_proper(), _pi().to_state_space(), 1),
                                  f"the plant {PROPER}"),
    "controller shape": (lambda: closed_loop(_plant(), _pi().to_state_space(2), 1),
                         "controller maps 2 -> 2 signals, the loop needs 1 -> 1"),
    "negative plant delay": (lambda: closed_loop(_plant(), _pi().to_state_space(), -1),
                             "delays must be >= 0 samples, got -1, 0"),
    "negative model delay": (lambda: closed_loop(_plant(), _pi().to_state_space(), 3,
                                                 _plant(), -2),
                             "delays must be >= 0 samples, got 3, -2"),
    "model dt": (lambda: closed_loop(_plant(), _pi().to_state_space(), 1, _plant(dt=2e-3), 1),
                 f"the Smith model is sampled at dt = 0.002 s but the controller at 0.001 s; "
                 f"{RESAMPLE}"),
    "model not strictly proper": (lambda: closed_loop(_plant(), _pi().to_state_space(), 1,
                                                      _proper(), 1),
                                  f"the Smith model {PROPER}"),
    "robustness not SISO": (
        lambda: smith_robustness(DiscreteStateSpace(np.eye(1), np.ones((1, 1)),
                                                    np.ones((2, 1)), np.zeros((2, 1)), DT),
                                 0.01, _pi(), duration=0.1),
        "smith_robustness takes a single-input single-output plant"),
}


@pytest.mark.parametrize("case", list(MESSAGES))
def test_closed_loop_and_robustness_refusals_say_what_is_wrong(case):
    """Each refusal names the model at fault and what to do, whole."""
    call, message = MESSAGES[case]
    with pytest.raises(InputError) as err:
        call()
    assert str(err.value) == message


def test_robustness_rows_say_which_has_the_predictor_and_are_stable_below_rho_one():
    """The first row is the bare PI (no predictor); stable means rho < 1 in every row.

    A 0.2 s-delay gain-10 plant (the bare PI unstable); model delay ratios 1, 1.0025 (200.5
    samples, rounded to 201) and 2, model gains 0.5 and 1. (No module fixture: mutmut would
    credit its calls to the first test that asks for it only.)
    """
    grid = smith_robustness(_plant(), 0.2, _pi(), model_delay_ratios=(1.0, 1.0025, 2.0),
                            model_gain_ratios=(0.5, 1.0), duration=1.0)
    assert [r.predictor for r in grid] == [False] + [True] * 6
    assert [r.model_delay_ratio for r in grid[1:]] == [1.0, 1.0, 1.0025, 1.0025, 2.0, 2.0]
    assert all(r.stable == (r.spectral_radius < 1.0) for r in grid)
    unstable = [r for r in grid if not r.stable]
    assert unstable and all(1.0 < r.spectral_radius < 2.0 for r in unstable)  # near the edge
    assert math.isclose(grid[3].model_delay, 0.201)  # 200.5 samples, nearest (half up)


def test_a_loop_with_its_integrator_pole_at_one_is_not_stable():
    """An integrator pole at exactly 1 is marginal: not stable, with or without predictor.

    A plant that does not respond (C = 0) leaves the PI's integrator pole there.
    """
    dead = DiscreteStateSpace(np.array([[0.5]]), np.array([[1.0]]), np.array([[0.0]]),
                              np.array([[0.0]]), DT)
    rows = smith_robustness(dead, 0.01, _pi(), model_delay_ratios=(1.0,),
                            model_gain_ratios=(1.0,), duration=0.1)
    assert [r.spectral_radius for r in rows] == [1.0, 1.0]
    assert not any(r.stable for r in rows)


def test_robustness_model_is_scaled_from_the_nominal_model():
    """A nominal model of half the plant's gain at gain ratio 1 is the plant at ratio 0.5."""
    def row(**kwargs):
        (only,) = smith_robustness(_plant(), 0.2, _pi(), model_delay_ratios=(1.0,),
                                   duration=1.0, include_no_predictor=False, **kwargs)
        return only

    half = row(model_gain_ratios=(1.0,), model=_plant().scaled(0.5))
    scaled = row(model_gain_ratios=(0.5,))
    assert half.spectral_radius == pytest.approx(scaled.spectral_radius, rel=1e-12)
    assert half.iae == pytest.approx(scaled.iae, rel=1e-12)
    assert half.spectral_radius != pytest.approx(row(model_gain_ratios=(1.0,)).spectral_radius,
                                                 rel=1e-6)


def test_robustness_divergence_bound_is_the_factor_times_the_step(monkeypatch):
    """By default a response beyond 1000 x |amplitude| counts as diverged."""
    bounds = []
    real = smith_module.simulate_loop

    def spy(*args, **kwargs):
        bounds.append(kwargs["divergence_bound"])
        return real(*args, **kwargs)

    monkeypatch.setattr(smith_module, "simulate_loop", spy)
    smith_robustness(_plant(), 0.01, _pi(), model_delay_ratios=(1.0,), model_gain_ratios=(1.0,),
                     duration=0.1, amplitude=-2.0)
    assert bounds == [2000.0, 2000.0]  # the bare row first, then the one mismatch case


@pytest.mark.parametrize(("gains", "channels"), [
    (PIGains(1.0, [1.0, 2.0]), 2),
    (PIGains([1.0, 2.0, 3.0], 1.0), 3),
    (PIGains(1.0, 1.0, [0.1, 0.2]), 2),
])
def test_state_space_has_a_channel_per_entry_of_the_widest_gain(gains, channels):
    """Scalar and vector gains broadcast: the model has one channel per entry."""
    ss = PIController(gains, DT).to_state_space()
    assert (ss.n_inputs, ss.n_outputs) == (channels, channels)


def test_state_space_channels_can_be_asked_for_scalar_gains():
    """to_state_space(3) of a scalar PI: three identical channels."""
    ss = _pi().to_state_space(3)
    assert (ss.n_inputs, ss.n_outputs) == (3, 3)
    assert spectral_radius(ss) == pytest.approx(1.0)


@pytest.mark.parametrize("gain", [1 + 2j, [1.0, 2.0], "half"])
def test_a_model_gain_must_be_real_and_one_per_output(gain):
    """A complex gain, one gain too many or a word: refused, naming the gain and the count."""
    with pytest.raises(InputError) as err:
        _plant().scaled(gain)
    assert str(err.value) == (f"gain: expected a real number or 1 of them (one per output), "
                              f"got {gain!r}")


def test_robustness_refuses_a_primary_controller_of_two_channels():
    """A PI of two channels cannot close a single-output loop: the loop's own error."""
    two = PIController(PIGains([0.05, 0.05], 1.2), DT)
    with pytest.raises(InputError) as err:
        smith_robustness(_plant(), 0.01, two, duration=0.1)
    assert str(err.value) == "controller maps 2 -> 2 signals, the loop needs 1 -> 1"


def _loop_response(time, reference, output):
    from pusupu.controllers.smith_predictor import LoopResponse

    r, y = np.asarray(reference, float), np.asarray(output, float)
    return LoopResponse(np.asarray(time, float), r, y, np.zeros_like(y))


@pytest.mark.parametrize("start", [0.0, 2.0])
def test_step_metrics_by_hand(start):
    """Overshoot, IAE and final error of four samples 0.5 s apart, by hand.

    The final reference 2 is the target (a window may start later than t = 0): the peak 2.5
    is 25 % over; IAE = (0 + 0.5 + 1.5 + 0.5) x 0.5 s; final error 0.5.
    """
    from pusupu.controllers.smith_predictor import step_metrics

    m = step_metrics(_loop_response(start + np.array([0.0, 0.5, 1.0, 1.5]), [0, 1, 1, 2],
                                    [0, 0.5, 2.5, 1.5]))
    assert (m.overshoot, m.iae, m.final_error) == (0.25, 1.25, 0.5)
    neg = step_metrics(_loop_response([0.0, 0.5], [-1, -1], [-1.5, -1]))  # a negative step
    assert (neg.overshoot, neg.iae, neg.final_error) == (0.5, 0.25, 0.0)


def test_step_metrics_of_one_sample_has_no_duration():
    """A single sample spans no time: IAE 0 whatever its error."""
    from pusupu.controllers.smith_predictor import step_metrics

    m = step_metrics(_loop_response([0.0], [1.0], [0.25]))
    assert (m.overshoot, m.iae, m.final_error) == (0.0, 0.0, 0.75)


@pytest.mark.parametrize(("reference", "output", "message"), [
    ([[1.0, 1.0]], [[0.5, 0.5]], "step_metrics needs a single-output response (shape (N,))"),
    ([1.0, 0.0], [0.5, 0.5], "step_metrics needs a nonzero final reference"),
])
def test_step_metrics_refusals(reference, output, message):
    """Two outputs, or a final reference of 0 (no step to measure against): refused."""
    from pusupu.controllers.smith_predictor import step_metrics

    with pytest.raises(InputError) as err:
        step_metrics(_loop_response(np.arange(len(reference)) * 0.1, reference, output))
    assert str(err.value) == message
