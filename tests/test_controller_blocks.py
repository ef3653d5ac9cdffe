"""The controllers' building blocks by hand: the delay line, the LTI model, the PI's options.

Each expected value is a hand calculation (written in the comments) or a closed form
(e^{-a dt} for a sampled first-order lag), and each bad input a named error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pusupu.controllers import (
    DelayLine,
    DiscreteStateSpace,
    PIController,
    PIGains,
    PISettings,
)
from pusupu.controllers.delay import delay_samples
from pusupu.errors import InputError

HAND = 1e-12  # [-] a few float64 operations
DT = 0.01  # [s]


# --- delay line ------------------------------------------------------------------------------
def test_delay_line_returns_the_initial_value_then_the_inputs_n_samples_late():
    """With n = 3 the first three pushes return the initial value, then x_{k-3} (arrays)."""
    line = DelayLine(0.03, DT, initial=[7.0, -1.0])
    assert line.samples == 3 and line.delay == pytest.approx(0.03) and line.dt == DT
    out = [line.push(np.array([k, 10.0 * k])) for k in range(6)]
    for k in range(3):
        np.testing.assert_array_equal(out[k], [7.0, -1.0])
    for k in range(3, 6):
        np.testing.assert_array_equal(out[k], [k - 3, 10.0 * (k - 3)])
    line.reset()
    np.testing.assert_array_equal(line.push(np.array([5.0, 5.0])), [7.0, -1.0])


@pytest.mark.parametrize("n", [1, 2])
def test_a_reset_line_answers_as_a_fresh_one(n):
    """After reset() an n-sample line replays a fresh line's outputs for the same inputs.

    One- and two-sample rings, where a wrong start index reads past the ring or off by one;
    its sample count restarts too: a NaN on the first push after reset is sample 0.
    """
    inputs = [3.0, -1.0, 4.0, 1.5, -9.0]
    fresh_line = DelayLine(n * DT, DT, initial=2.0)
    fresh = [fresh_line.push(x) for x in inputs]
    used = DelayLine(n * DT, DT, initial=2.0)
    for x in (8.0, 7.0, 6.0):
        used.push(x)
    used.reset()
    assert [used.push(x) for x in inputs] == fresh == [2.0] * n + inputs[:len(inputs) - n]
    used.reset()
    with pytest.raises(InputError, match=r"got NaN or inf at sample 0 \(0-based"):
        used.push(math.nan)


def test_a_scalar_line_returns_floats_and_zero_delay_is_the_identity():
    """A scalar line returns floats; n = 0 returns the very object pushed."""
    line = DelayLine(0.02, DT)
    assert [line.push(float(k)) for k in range(4)] == [0.0, 0.0, 0.0, 1.0]
    assert isinstance(line.push(9.0), float)
    ident = DelayLine(0.0, DT)
    x = np.array([1.0, 2.0])
    assert ident.push(x) is x and ident.samples == 0 and ident.delay == 0.0


def test_rounded_line_reports_requested_and_realised_delay():
    """rounding='nearest': 0.026 s at 10 ms is 3 samples, 0.03 s realised, 0.026 requested."""
    line = DelayLine(0.026, DT, rounding="nearest")
    assert line.samples == 3
    assert line.delay == pytest.approx(0.03, rel=HAND)
    assert line.requested_delay == 0.026


def test_delay_line_names_its_bad_inputs():
    """NaN (with the push count), a changed shape, a non-broadcasting or NaN initial value."""
    line = DelayLine(0.02, DT)
    line.push(np.zeros(2))
    line.push(np.zeros(2))
    with pytest.raises(InputError, match=r"^delay line \(n = 2 samples\) got NaN or inf at "
                                         r"sample 2 \(0-based"):
        line.push(np.array([0.0, np.nan]))
    with pytest.raises(InputError, match=r"^delay line holds samples of shape \(2,\), got shape "
                                         r"\(3,\) at sample 2$"):
        line.push(np.zeros(3))
    bad = DelayLine(0.02, DT, initial=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match=r"^initial value of shape \(3,\) does not broadcast to "
                                         r"the sample shape \(2,\)$"):
        bad.push(np.zeros(2))
    with pytest.raises(InputError, match="^initial value of the delay line holds NaN or inf"):
        DelayLine(0.02, DT, initial=[np.nan])


def test_exact_delay_counts_and_their_errors():
    """'exact' accepts float noise (0.2 / 0.001), refuses 0.0255 / 0.01, names bad tau and dt."""
    assert delay_samples(0.2, 0.001) == 200
    assert delay_samples(0.0, 0.001) == 0
    with pytest.raises(InputError, match=r"^delay 0\.0255 s is 2\.55 samples of dt = 0\.01 s, "
                                         r"not a whole number; pick a multiple"):
        delay_samples(0.0255, DT)
    with pytest.raises(InputError, match=r"^sampling period dt must be finite and > 0 \[s\], "
                                         r"got 0\.0$"):
        delay_samples(0.1, 0.0)
    for tau in (-0.01, math.nan, math.inf):
        with pytest.raises(InputError, match=r"^transport delay must be finite and >= 0 \[s\]"):
            delay_samples(tau, DT)
    with pytest.raises(InputError, match=r"^rounding must be 'exact' or 'nearest', got 'up'$"):
        delay_samples(0.02, DT, "up")


def test_exact_mode_tolerance_scales_with_the_ratio():
    """A ratio within 1e-9 relative of a whole number counts as whole, beyond it does not."""
    assert delay_samples(1000 * DT * (1 + 5e-10), DT) == 1000
    with pytest.raises(InputError, match="not a whole number"):
        delay_samples(1000 * DT * (1 + 5e-9), DT)
    assert delay_samples(DT * (1 + 5e-10), DT) == 1  # below one sample: absolute 1e-9


# --- the LTI model ---------------------------------------------------------------------------
def test_a_sampled_first_order_lag_has_the_closed_form_pole_and_gain():
    """ZOH of 1/(tau s + 1): a = e^{-dt/tau}, b c = 1 - a, unit DC gain, strictly proper."""
    tau = 0.05
    sys = DiscreteStateSpace.from_transfer_function([1.0], [tau, 1.0], DT)
    assert (sys.n_states, sys.n_inputs, sys.n_outputs) == (1, 1, 1)
    assert sys.a[0, 0] == pytest.approx(math.exp(-DT / tau), rel=HAND)
    assert sys.b[0, 0] * sys.c[0, 0] == pytest.approx(1.0 - math.exp(-DT / tau), rel=1e-10)
    np.testing.assert_allclose(sys.dc_gain(), [[1.0]], rtol=1e-10)
    assert sys.strictly_proper and sys.dt == DT
    cont = DiscreteStateSpace.from_continuous([[-2.0]], [[2.0]], [[1.0]], [[0.5]], DT)
    assert cont.a[0, 0] == pytest.approx(math.exp(-0.02), rel=HAND)
    assert not cont.strictly_proper
    np.testing.assert_allclose(cont.dc_gain(), [[1.5]], rtol=1e-10)


def test_scaling_multiplies_each_output_by_its_own_gain():
    """scaled([2, 3]) multiplies row 1 of C and D by 2, row 2 by 3; A and B unchanged."""
    sys = DiscreteStateSpace(np.eye(2) * 0.5, [[1.0], [2.0]], [[1.0, 0.0], [1.0, 1.0]],
                             [[0.0], [0.25]], DT)
    s = sys.scaled([2.0, 3.0])
    np.testing.assert_array_equal(s.c, [[2.0, 0.0], [3.0, 3.0]])
    np.testing.assert_array_equal(s.d, [[0.0], [0.75]])
    np.testing.assert_array_equal(s.a, sys.a)
    np.testing.assert_array_equal(s.b, sys.b)
    np.testing.assert_allclose(s.dc_gain(), sys.dc_gain() * [[2.0], [3.0]], rtol=HAND)
    assert not s.a.flags.writeable and not s.c.flags.writeable


def test_lti_model_names_its_bad_matrices_and_step():
    """A 1-D matrix, NaN, inconsistent shapes and a bad dt are named errors."""
    with pytest.raises(InputError, match=r"^state-space matrix b must be 2-D, got shape \(2,\)$"):
        DiscreteStateSpace(np.eye(2), [1.0, 2.0], np.eye(2), np.zeros((2, 1)), DT)
    with pytest.raises(InputError, match="^state-space matrix c holds NaN or inf values$"):
        DiscreteStateSpace([[1.0]], [[1.0]], [[np.nan]], [[0.0]], DT)
    with pytest.raises(InputError, match=r"^inconsistent state-space shapes: A \(1, 1\), "
                                         r"B \(1, 1\), C \(1, 2\), D \(1, 1\)"):
        DiscreteStateSpace([[1.0]], [[1.0]], [[1.0, 2.0]], [[0.0]], DT)
    for dt in (0.0, -1.0, math.nan):
        with pytest.raises(InputError, match=r"^sampling period dt must be finite and > 0"):
            DiscreteStateSpace([[1.0]], [[1.0]], [[1.0]], [[0.0]], dt)
        with pytest.raises(InputError, match=r"^sampling period dt must be finite and > 0"):
            DiscreteStateSpace.from_continuous([[1.0]], [[1.0]], [[1.0]], [[0.0]], dt)


# --- the PI's options ------------------------------------------------------------------------
def test_filtered_derivative_by_hand():
    """D_k = (T_f D_{k-1} + K_D (e_k - e_{k-1})) / (T_f + dt): e = 1, 1, 3 gives 100, 50, 225."""
    pi = PIController(PIGains(0.0, 0.0, kd=2.0, derivative_filter=0.01), DT)
    # D0 = 2 (1 - 0) / 0.02; D1 = (0.01 * 100) / 0.02; D2 = (0.01 * 50 + 2 * 2) / 0.02
    got = [pi.step(e, 0.0) for e in (1.0, 1.0, 3.0)]
    assert got == pytest.approx([100.0, 50.0, 225.0], rel=HAND)
    clipped = PIController(PIGains(0.0, 0.0, kd=2.0, derivative_filter=0.01), DT,
                           PISettings(output_min=-60.0, output_max=60.0))
    assert [clipped.step(e, 0.0) for e in (1.0, 1.0)] == pytest.approx([60.0, 50.0])


def test_clamped_pid_keeps_its_derivative_in_the_recomputed_command():
    """When the integrator is held, the command is K_P e + I_held + D_k (the derivative kept)."""
    pi = PIController(PIGains(0.0, 100.0, kd=0.01), DT,
                      PISettings(output_min=-10.0, output_max=1.5))
    # k = 0: I = 1, D = 0.01 * 1 / 0.01 = 1, u = 2 > 1.5 and rising: I held at 0 -> u = 1.
    # The clip then gives 1.0 (the held integral 0 plus the derivative 1).
    assert pi.step(1.0, 0.0) == pytest.approx(1.0, rel=HAND)
    assert float(pi.integral) == 0.0


def test_ideal_form_gains_and_its_errors():
    """K (1 + 1/(T_i s) + T_d s): K_P = K, K_I = K / T_i, K_D = K T_d; T_i <= 0 refused."""
    pi = PIController.from_time_constant(2.0, 0.5, DT, td=0.1, derivative_filter=0.02)
    assert float(pi.gains.kp) == 2.0 and float(pi.gains.ki) == 4.0
    assert float(pi.gains.kd) == pytest.approx(0.2) and pi.gains.derivative_filter == 0.02
    for ti in (0.0, -1.0, math.nan):
        with pytest.raises(InputError, match=r"^integral time ti must be > 0 \[s\]"):
            PIController.from_time_constant(1.0, ti, DT)
    assert PIController.from_time_constant(1.0, math.inf, DT).gains.ki == 0.0


def test_pi_option_checks_name_the_option():
    """Bad gains, filter, integration rule, anti-windup mode and limits are named errors."""
    with pytest.raises(InputError, match=r"^gain ki holds NaN or inf values"):
        PIGains(1.0, math.nan)
    with pytest.raises(InputError, match=r"^gain kp must be a scalar or of shape \(channels,\)"):
        PIGains(np.ones((2, 2)))
    with pytest.raises(InputError, match=r"^derivative_filter must be finite and >= 0 \[s\], "
                                         r"got -1\.0$"):
        PIGains(1.0, derivative_filter=-1.0)
    with pytest.raises(InputError, match=r"^gain shapes \(2,\), \(3,\), \(\) do not broadcast$"):
        PIGains(np.ones(2), np.ones(3))
    with pytest.raises(InputError, match="^integration must be 'backward_euler' or "
                                         "'trapezoidal', got 'rk4'$"):
        PISettings(integration="rk4")
    with pytest.raises(InputError, match="^anti_windup must be 'clamping' or 'none', got 'x'$"):
        PISettings(anti_windup="x")
    for lo, hi in ((1.0, 0.0), (math.nan, 1.0), (0.0, math.nan)):
        with pytest.raises(InputError, match="^need output_min <= output_max"):
            PISettings(output_min=lo, output_max=hi)
    assert not PISettings().limited and PISettings(output_max=1.0).limited
    assert PISettings(output_min=-1.0).limited
    with pytest.raises(InputError, match=r"^control period dt must be finite and > 0 \[s\]"):
        PIController(PIGains(1.0), 0.0)


def test_pi_signal_checks_name_the_sample_and_shape():
    """A feed-forward, a NaN at sample k and a changed channel shape are named errors."""
    pi = PIController(PIGains(np.array([1.0, 2.0])), DT)
    with pytest.raises(InputError, match="^PIController.step takes no feed-forward"):
        pi.step(0.0, 0.0, 1.0)
    np.testing.assert_array_equal(pi.step(1.0, 0.0), [1.0, 2.0])  # scalar e broadcast
    with pytest.raises(InputError, match=r"^PI got a NaN or inf reference or measurement at "
                                         r"sample 1"):
        pi.step(np.nan, 0.0)
    with pytest.raises(InputError, match=r"^PI channels have shape \(2,\), got a signal of "
                                         r"shape \(3,\) at sample 1$"):
        pi.step(np.zeros(3), 0.0)
    with pytest.raises(InputError, match=r"^signal shape \(3,\) does not broadcast with the gain"):
        PIController(PIGains(np.array([1.0, 2.0])), DT).step(np.zeros(3), 0.0)
    assert PIController(PIGains(1.0), DT).integral is None
