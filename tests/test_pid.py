"""Tests of the discrete PI(D) controller (Eq. (45))."""

import math

import numpy as np
import pytest

from pusupu.controllers import DiscreteStateSpace, PIController, PIGains, PISettings
from pusupu.controllers.smith_predictor import simulate_loop, step_metrics
from pusupu.errors import InputError

DT = 1e-3  # [s]
KP, KI = 0.05, 1.2  # paper Table 4, branch-6 force PI
RULES = ["backward_euler", "trapezoidal"]
EXACT_TOL = 1e-12  # relative, sums of a few thousand exactly representable terms
SS_TOL = 1e-12  # state-space form vs step(), absolute on O(1) commands


def run(controller: PIController, errors: np.ndarray) -> np.ndarray:
    """Commands for a sequence of errors (reference = error, measurement = 0)."""
    controller.reset()
    return np.array([controller.step(e, np.zeros_like(e)) for e in errors])


def test_backward_euler_integral_of_constant_error_is_ramp_at_interval_end():
    """Backward Euler integral of a constant error is the analytic ramp K_I e (t_k + dt)."""
    e, k = 0.7, np.arange(1000)
    pi = PIController(PIGains(kp=0.0, ki=KI), DT)
    u = run(pi, np.full(k.size, e))
    np.testing.assert_allclose(u, KI * e * (k * DT + DT), rtol=EXACT_TOL)


def test_trapezoidal_integral_of_ramp_error_is_exact():
    """Trapezoidal integral of a ramp error a t equals the analytic K_I a t^2 / 2."""
    a, t = 3.0, np.arange(1000) * DT
    pi = PIController(PIGains(kp=0.0, ki=KI), DT, PISettings(integration="trapezoidal"))
    u = run(pi, a * t)
    np.testing.assert_allclose(u, KI * a * t**2 / 2, rtol=EXACT_TOL, atol=EXACT_TOL)


def test_unfiltered_derivative_of_ramp_is_slope():
    """With T_f = 0 the derivative term of a ramp error a t is K_D a after the first sample."""
    a, kd = 2.0, 0.3
    pi = PIController(PIGains(kp=0.0, ki=0.0, kd=kd), DT)
    u = run(pi, a * np.arange(50) * DT)
    np.testing.assert_allclose(u[1:], kd * a, rtol=1e-9)


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("kd, tf", [(0.0, 0.0), (0.01, 0.0), (0.01, 0.004)])
def test_state_space_form_matches_step(rule, kd, tf):
    """to_state_space() reproduces step() on a seeded random error sequence (no limits)."""
    rng = np.random.default_rng(45)
    errors = rng.normal(size=500)
    pi = PIController(PIGains(KP, KI, kd, tf), DT, PISettings(integration=rule))
    u = run(pi, errors)
    ss = pi.to_state_space()
    x, u_ss = np.zeros(ss.n_states), []
    for e in errors:
        u_ss.append((ss.c @ x + ss.d @ [e])[0])
        x = ss.a @ x + ss.b @ [e]
    np.testing.assert_allclose(u, u_ss, atol=SS_TOL)


def test_vector_gains_equal_independent_scalar_controllers():
    """Array gains over 3 channels give bit for bit the commands of 3 scalar PIs."""
    rng = np.random.default_rng(7)
    kp, ki = np.array([0.05, 0.1, 1.0]), np.array([1.2, 0.5, 3.0])
    settings = PISettings(output_min=-0.5, output_max=np.array([0.4, 0.5, 0.6]))
    errors = rng.normal(size=(300, 3))
    u_vec = run(PIController(PIGains(kp, ki), DT, settings), errors)
    for j in range(3):
        single = PIController(PIGains(kp[j], ki[j]), DT,
                              PISettings(output_min=-0.5, output_max=[0.4, 0.5, 0.6][j]))
        np.testing.assert_array_equal(u_vec[:, j], run(single, errors[:, j]))


def test_from_time_constant_gives_parallel_gains():
    """K (1 + 1 / (T_i s) + T_d s) maps to K_P = K, K_I = K / T_i, K_D = K T_d (Table 4 form)."""
    pi = PIController.from_time_constant(5.98, 0.0075, DT, td=0.002)  # Table 4 current loop
    assert float(pi.gains.kp) == 5.98
    assert math.isclose(float(pi.gains.ki), 5.98 / 0.0075)
    assert math.isclose(float(pi.gains.kd), 5.98 * 0.002)
    assert float(PIController.from_time_constant(1.0, math.inf, DT).gains.ki) == 0.0
    with pytest.raises(InputError):
        PIController.from_time_constant(1.0, 0.0, DT)


def test_from_time_constant_defaults_to_pi_and_keeps_its_settings():
    """Without td the ideal form is a PI, and the settings given are the controller's.

    K_D = 0 and no derivative filter; a 0.5 output limit clips a 2.004 command.
    """
    pi = PIController.from_time_constant(2.0, 0.5, DT)
    assert float(pi.gains.kd) == 0.0 and pi.gains.derivative_filter == 0.0
    limited = PIController.from_time_constant(2.0, 0.5, DT,
                                              settings=PISettings(output_max=0.5))
    assert limited.settings.output_max == 0.5
    assert float(limited.step(1.0, 0.0)) == 0.5  # unclipped: K e + K / T_i dt e = 2.004


def test_output_is_clipped_to_limits():
    """Commands never leave [output_min, output_max]."""
    rng = np.random.default_rng(3)
    pi = PIController(PIGains(2.0, 50.0), DT, PISettings(output_min=-0.3, output_max=0.2))
    u = run(pi, rng.normal(size=2000))
    assert u.min() >= -0.3 and u.max() <= 0.2
    assert u.min() == -0.3 and u.max() == 0.2


@pytest.mark.parametrize("rule", RULES)
def test_clamping_stops_windup_and_recovers_at_once(rule):
    """Clamped integrator stops at the limit and leaves saturation on the first reversed error."""
    settings = dict(integration=rule, output_min=-1.0, output_max=1.0)
    errors = np.concatenate([np.full(3000, 1.0), np.full(500, -0.01)])
    clamped = PIController(PIGains(0.0, 10.0), DT, PISettings(**settings))
    wound = PIController(PIGains(0.0, 10.0), DT, PISettings(**settings, anti_windup="none"))
    u_c, u_w = run(clamped, errors), run(wound, errors)
    assert float(clamped.integral) <= 1.0  # held at the limit, ended below it
    assert float(wound.integral) > 25.0  # 10 * 3 s of windup, minus the small reversal
    assert u_c[3000 + 1] < 1.0  # out of saturation one sample after the reversal
    assert np.all(u_w[3000:] == 1.0)  # still saturated 0.5 s later


def test_clamping_reduces_overshoot_of_saturated_step():
    """On a saturating step into a first-order plant, clamping gives less overshoot than none."""
    plant = DiscreteStateSpace.from_transfer_function([1.0], [0.05, 1.0], DT)
    ref = np.full(4000, 1.0)
    metrics = {}
    for aw in ("clamping", "none"):
        pi = PIController(PIGains(2.0, 50.0), DT,
                          PISettings(output_min=-1.2, output_max=1.2, anti_windup=aw))
        metrics[aw] = step_metrics(simulate_loop(pi, plant, ref))
    # measured: 0.008 % with clamping, 13 % without
    assert metrics["clamping"].overshoot + 0.05 < metrics["none"].overshoot
    assert metrics["clamping"].iae < metrics["none"].iae


def test_reset_restores_initial_response():
    """After reset() the controller answers a sequence exactly as a fresh one does."""
    rng = np.random.default_rng(11)
    errors = rng.normal(size=200)
    pi = PIController(PIGains(KP, KI, 0.01, 0.002), DT, PISettings(integration="trapezoidal"))
    first = run(pi, errors)
    np.testing.assert_array_equal(first, run(pi, errors))


def test_bad_inputs_raise():
    """NaN signals, extra signals, channel-shape changes and inverted limits raise InputError."""
    pi = PIController(PIGains(KP, KI), DT)
    with pytest.raises(InputError, match="sample 0"):
        pi.step(math.nan, 0.0)
    with pytest.raises(InputError):
        pi.step(1.0, 0.0, 2.0)
    pi.reset()
    pi.step(np.zeros(3), np.zeros(3))
    with pytest.raises(InputError):
        pi.step(np.zeros(2), np.zeros(2))
    with pytest.raises(InputError):
        PISettings(output_min=1.0, output_max=0.0)
    with pytest.raises(InputError):
        PIController(PIGains(KP, KI), 0.0)
    with pytest.raises(InputError):
        PIGains(kp=np.ones(2), ki=np.ones(3))


def test_a_command_exactly_on_a_limit_still_integrates():
    """Clamping holds the integrator only for a command strictly beyond a limit.

    K_P = 0.5, K_I dt = 0.5, e = 1: the command is 0.5 + 0.5 = 1.0, exactly the upper limit,
    so I = 0.5 is kept and the next zero-error step commands 0.5; the mirror case at the
    lower limit -1.0 commands -0.5.
    """
    for sign in (1.0, -1.0):
        pi = PIController(PIGains(kp=0.5, ki=500.0), DT, PISettings(output_min=-1.0,
                                                                     output_max=1.0))
        assert float(pi.step(sign, 0.0)) == sign * 1.0
        assert float(pi.integral) == sign * 0.5
        assert float(pi.step(0.0, 0.0)) == sign * 0.5


def test_below_the_lower_limit_an_inward_increment_still_integrates():
    """Below output_min the integrator holds only increments that push further down.

    A falling error (5 then 0.1) gives a large negative derivative term: the command is far
    below the lower limit while the increment K_I dt e = 0.05 is positive (inward), so it is
    integrated: I = 2.5 + 0.05, by hand.
    """
    pi = PIController(PIGains(kp=1.0, ki=500.0, kd=0.01), DT, PISettings(output_min=-1.0))
    pi.step(5.0, 0.0)
    assert float(pi.integral) == 2.5
    assert float(pi.step(0.1, 0.0)) == -1.0  # 0.1 + 2.55 - 49 = -46.35, clipped
    assert float(pi.integral) == pytest.approx(2.55, abs=1e-12)


@pytest.mark.parametrize("field", ["ki", "kd", "output_min", "output_max"])
def test_a_gain_or_limit_of_another_width_is_named_on_the_first_step(field):
    """Three channels in one gain or limit and a two-channel signal are refused by name.

    On the first step; each of K_I, K_D and both limits takes part in the shape check.
    """
    gains = {"kp": 1.0, "ki": 1.0, "kd": 0.0}
    limits = {"output_min": -10.0, "output_max": 10.0}
    (gains if field in gains else limits)[field] = (np.array([0.0, 0.0, 0.0]) if field == "kd"
                                                    else np.full(3, gains.get(field) or
                                                                 limits.get(field)))
    pi = PIController(PIGains(**gains), DT, PISettings(**limits))
    with pytest.raises(InputError, match=r"^signal shape \(2,\) does not broadcast with the "
                                         r"gain and limit shapes$"):
        pi.step(np.ones(2), np.zeros(2))
