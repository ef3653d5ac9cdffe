"""One servo axis: the continuous model's inputs, the speed feed-forward, the sampling contract.

Expected values come from python-control's block interconnection (tests/servo_loop.py), from
the continuous poles, or from properties of the step contract; none from the code under test.
"""

import control as ct
import numpy as np
import pytest
from servo_loop import interconnected_loop

from pusupu.controllers.servo import (
    closed_loop_state_space,
    simulate_single_axis,
    stability_margin,
    step_map_spectral_radius,
)
from pusupu.description.params import load_params

PARAMS = load_params()
MOTOR = PARAMS.motor
GAINS = PARAMS.controller
MASS = 90.0  # [kg] on the axis
FREQUENCIES = np.logspace(-3, 5, 17)  # [rad/s]
RESPONSE_TOL = 1e-7  # relative, two exact constructions of one linear system
AMPLITUDE, OMEGA = 1e-3, 4 * np.pi  # [m], [rad/s]: a 2 Hz sine reference


def _response(a, b, c, d, w):
    """C (jw I - A)^-1 B + D."""
    return c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b) + d


@pytest.mark.parametrize("speed_feedforward", [False, True])
def test_state_space_frequency_response_matches_interconnection(speed_feedforward):
    """From 1e-3 to 1e5 rad/s every input-output pair equals the block interconnection's."""
    if speed_feedforward:
        a, b, c, d = closed_loop_state_space(MOTOR, GAINS, MASS, speed_feedforward=True)
        loop = interconnected_loop(MOTOR, GAINS, MASS, True, ("s_ref", "v_ref", "F_ext"))
        columns = [0, 1, 2]
    else:
        a, b, c, d = closed_loop_state_space(MOTOR, GAINS, MASS)  # the default: off
        loop = interconnected_loop(MOTOR, GAINS, MASS)
        columns = [0, 2]
        np.testing.assert_array_equal(b[:, 1], 0.0)  # v_ref does nothing
    assert d.shape == (2, 3)
    for w in FREQUENCIES:
        ours = _response(a, b, c, d, w)[:, columns]
        ref = np.asarray(loop(1j * w))
        scale = np.max(np.abs(ref), axis=0)  # per input
        np.testing.assert_allclose(ours / scale, ref / scale, rtol=0, atol=RESPONSE_TOL,
                                   err_msg=f"at {w} rad/s")


def test_state_space_mass_is_the_axis_inertia():
    """M s'' = F: the external force enters v' as 1/m, also for a mass below 1 kg."""
    for mass in (0.5, 1.0, 90.0):
        a, b, _, _ = closed_loop_state_space(MOTOR, GAINS, mass)
        assert b[1, 2] == pytest.approx(1.0 / mass, rel=1e-15)
        assert a[1, 5] == pytest.approx(MOTOR.force_per_amp / mass, rel=1e-15)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_feedforward_tracking_follows_the_continuous_loop(scheme):
    """A 2 Hz sine with its speed fed forward follows the continuous closed loop."""
    # dt = 50 us: the first-order step error is 6e-4 A (explicit), 2e-4 A (implicit)
    res = simulate_single_axis(MOTOR, GAINS, MASS, 5e-5, 0.15,
                               lambda t: AMPLITUDE * np.sin(OMEGA * t),
                               reference_velocity=lambda t: AMPLITUDE * OMEGA * np.cos(OMEGA * t),
                               scheme=scheme, speed_feedforward=True)
    loop = interconnected_loop(MOTOR, GAINS, MASS, True, ("s_ref", "v_ref", "F_ext"))
    u = np.vstack((AMPLITUDE * np.sin(OMEGA * res.time),
                   AMPLITUDE * OMEGA * np.cos(OMEGA * res.time), np.zeros_like(res.time)))
    s_ct = ct.forced_response(loop, res.time, u).outputs[0]
    assert np.max(np.abs(res.position - s_ct)) < 2e-3 * AMPLITUDE
    # without the feed-forward the lag would be ~ A w / K_p = 0.84 mm; with it far less
    assert np.max(np.abs(res.following_error[len(res.time) // 2:])) < 0.05 * AMPLITUDE


def _first_motion(scheme, **kwargs):
    """Index of the first sample where the axis has moved (from rest at s = 0)."""
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.01, scheme=scheme, preload=False,
                               **kwargs)
    return int(np.flatnonzero(res.position != 0.0)[0])


@pytest.mark.parametrize(("scheme", "first"), [("explicit", 6), ("implicit", 5)])
def test_explicit_samples_the_start_of_a_step_implicit_its_end(scheme, first):
    """A reference leaving 0 at 5 ms moves the axis in the step that starts (ends) there.

    Explicit: the step that starts at 5 ms; implicit: the one that ends there; for the position
    reference and for the fed-forward speed alike.
    """
    late = 4.5e-3  # [s], between samples 4 and 5
    assert _first_motion(scheme, reference=lambda t: 1e-3 * (t > late)) == first
    assert _first_motion(scheme, reference=lambda t: 0.0,
                         reference_velocity=lambda t: 0.02 * (t > late),
                         speed_feedforward=True) == first


def test_step_map_radius_is_the_slowest_pole_over_one_step():
    """Implicit: rho = exp(-margin dt) to 1e-3 in the rate (the slow pole is the speed-PI's)."""
    margin = stability_margin(MOTOR, GAINS, MASS)  # [rad/s]
    for dt in (1e-4, 1e-3, 1e-2):
        rho = step_map_spectral_radius(MOTOR, GAINS, MASS, dt)  # the default scheme
        assert -np.log(rho) / dt == pytest.approx(margin, rel=1e-3)
        assert rho == step_map_spectral_radius(MOTOR, GAINS, MASS, dt, "implicit")


def test_explicit_scheme_diverges_where_its_step_map_is_unstable():
    """At dt = 2 ms the explicit step map has rho > 1: a 1 mm step blows up; implicit holds."""
    dt = 2e-3
    assert step_map_spectral_radius(MOTOR, GAINS, MASS, dt, "explicit") > 1.0
    explicit = simulate_single_axis(MOTOR, GAINS, MASS, dt, 0.5, lambda t: 1e-3,
                                    scheme="explicit")
    implicit = simulate_single_axis(MOTOR, GAINS, MASS, dt, 0.5, lambda t: 1e-3)
    assert np.max(np.abs(explicit.position)) > 1.0  # [m]
    assert abs(implicit.position[-1] - 1e-3) < 1e-5


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_axis_result_records_the_run(scheme):
    """Initial samples, semi-implicit Euler positions, float references, scheme and step."""
    load = -300.0  # [N]
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.05, lambda t: 1 if t > 0.02 else 0,
                               load_force=load, scheme=scheme, s0=2e-3)
    assert res.scheme == scheme and res.dt == 1e-3
    assert res.time.shape == res.position.shape == res.velocity.shape == (51,)
    assert res.force.shape == (50,)
    assert res.reference.dtype == np.float64 and res.reference[-1] == 1.0
    assert res.position[0] == 2e-3 and res.velocity[0] == 0.0
    assert res.current[0] == pytest.approx(-load / MOTOR.force_per_amp, rel=1e-15)
    np.testing.assert_allclose(np.diff(res.position), 1e-3 * res.velocity[1:], rtol=1e-12,
                               atol=1e-18)


def test_one_step_is_enough():
    """t_end = dt gives one step (two samples)."""
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 1e-3, lambda t: 1e-3)
    assert res.time.shape == (2,) and res.force.shape == (1,)


def test_an_unloaded_axis_at_its_reference_stays_at_rest():
    """No load (the default), no preload, s_ref = s0: nothing moves, no current flows."""
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.1, lambda t: 5e-3, preload=False,
                               s0=5e-3)
    np.testing.assert_array_equal(res.position, 5e-3)
    np.testing.assert_array_equal(res.current, 0.0)
