"""The filtered Smith predictor (a low-pass on the model error) and the Eq. (47) feedback."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from pusupu.controllers import DiscreteStateSpace, PIController, PIGains, SmithPredictor
from pusupu.controllers.smith_predictor import (
    closed_loop,
    error_filter_pole,
    simulate_loop,
    spectral_radius,
)
from pusupu.errors import InputError, SettingError
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines import core_lacks

DT = 1e-3  # [s]
TAU = 0.2  # [s]
N = int(round(TAU / DT))
#: A gain-1 first-order plant with a 50 ms lag, sampled exactly (ZOH).
PLANT = DiscreteStateSpace.from_continuous(np.array([[-20.0]]), np.array([[20.0]]),
                                           np.array([[1.0]]), np.array([[0.0]]), DT)
#: A fast PI the bare loop cannot carry through 0.2 s (K_I tau well above pi / 2).
GAINS = PIGains(kp=0.05, ki=12.0)


def _pi() -> PIController:
    return PIController(GAINS, DT)


def test_filter_pole_is_the_matched_low_pass():
    """The pole is exp(-dt / T_f), 0 for no filter; a negative T_f is refused by name."""
    assert error_filter_pole(0.1, DT) == pytest.approx(math.exp(-0.01), rel=1e-15)
    assert error_filter_pole(0.0, DT) == 0.0
    with pytest.raises(InputError, match="time constant"):
        error_filter_pole(-0.1, DT)


def test_filter_changes_nothing_with_a_perfect_model():
    """Zero model error: the filtered predictor's reference response is the plain one's."""
    ref = np.ones(2000)
    plain = simulate_loop(SmithPredictor(_pi(), PLANT, TAU), PLANT, ref, plant_delay=TAU)
    filt = simulate_loop(SmithPredictor(_pi(), PLANT, TAU, error_filter=0.1), PLANT, ref,
                         plant_delay=TAU)
    np.testing.assert_allclose(filt.output, plain.output, rtol=0, atol=1e-12)


def test_closed_loop_with_the_filter_matches_the_simulated_loop():
    """The linear closed-loop model with the filter reproduces the sampled loop's output."""
    model = PLANT.scaled(1.2)
    ref = np.ones(1500)
    sim = simulate_loop(SmithPredictor(_pi(), model, 1.5 * TAU, error_filter=0.05), PLANT, ref,
                        plant_delay=TAU)
    cl = closed_loop(PLANT, _pi().to_state_space(), N, model, int(1.5 * N), error_filter=0.05)
    x = np.zeros(cl.n_states)
    out = np.empty(ref.size)
    for k in range(ref.size):
        out[k] = (cl.c @ x)[0]
        x = cl.a @ x + cl.b[:, 0] * ref[k]
    np.testing.assert_allclose(out, sim.output, rtol=0, atol=1e-10)


def test_filter_widens_the_tolerated_model_delay():
    """A model delay of 2.5 tau: the plain predictor's loop is unstable, the filtered one's not."""
    pi = _pi().to_state_space()
    plain = spectral_radius(closed_loop(PLANT, pi, N, PLANT, int(2.5 * N)))
    filt = spectral_radius(closed_loop(PLANT, pi, N, PLANT, int(2.5 * N), error_filter=0.3))
    assert plain > 1.0 > filt


def test_filter_keeps_zero_steady_state_error_under_a_load_step():
    """Unit gain at zero frequency: a constant load disturbance is still rejected fully."""
    class Disturbed(SmithPredictor):
        def step(self, reference, measurement, feedforward=None):
            return super().step(reference, measurement, feedforward) + 0.5  # a load step

    resp = simulate_loop(Disturbed(_pi(), PLANT, TAU, error_filter=0.1), PLANT, np.ones(20000),
                         plant_delay=TAU)
    assert abs(resp.output[-1] - 1.0) < 1e-6


def test_feedback_is_what_eq47_transfers():
    """With a perfect model y_fb is C G / (1 + C G) of r: python-control's delay-free loop."""
    ref = np.ones(1200)
    feedback: list[float] = []

    class Recording(SmithPredictor):
        def step(self, reference, measurement, feedforward=None):
            u = super().step(reference, measurement, feedforward)
            feedback.append(float(self.feedback[0]))
            return u

    loop = simulate_loop(Recording(_pi(), PLANT, TAU), PLANT, ref, plant_delay=TAU)
    # Eq. (47): W = C G / (1 + C G); the PI is backward Euler, K_P + K_I dt z / (z - 1).
    c = control.tf([GAINS.kp + GAINS.ki * DT, -GAINS.kp], [1.0, -1.0], DT)
    g = control.sample_system(control.tf([20.0], [1.0, 20.0]), DT, "zoh")  # PLANT, independently
    w = control.feedback(c * g, 1)
    expected = control.forced_response(w, T=np.arange(ref.size) * DT, U=ref).outputs
    np.testing.assert_allclose(feedback, expected, rtol=0, atol=1e-9)
    # ... while the plant's output is that, tau later.
    np.testing.assert_allclose(loop.output[N:], expected[:-N], rtol=0, atol=1e-9)


def test_smith_filter_setting_runs_in_the_compiled_engine(robot):
    """smith_filter needs smith; the compiled engine runs it (the default engine choice)."""
    with pytest.raises(SettingError, match="smith_filter"):
        SimulationSettings(delay=0.2, smith_filter=0.1)
    s = SimulationSettings(controller="force-pi", delay=0.2, smith=True, smith_filter=0.1,
                           duration=0.5)
    assert core_lacks(s) == ""
    assert build_scenario(robot, s).branch6.smith.error_filter == 0.1
    a, b = simulate(robot, s), simulate(robot, s, engine="core")
    np.testing.assert_array_equal(a.forces_actual, b.forces_actual)


def test_smith_filter_acts_on_the_robot_only_through_the_model_error(robot):
    """On the robot the filter changes the run (the model is not perfect), but only a little."""
    base = SimulationSettings(controller="force-pi", delay=0.2, smith=True, duration=1.0,
                              trajectory="hold", excitation6=(0.2, 20.0))
    plain = simulate(robot, base, engine="python")
    filt = simulate(robot, dataclasses.replace(base, smith_filter=0.1))
    diff = np.abs(filt.forces_actual[:, 5] - plain.forces_actual[:, 5]).max()
    assert 1e-3 < diff < 20.0  # the step is 20 N; the filter reshapes its rejection
