"""Cascaded position servo: continuous reference, poles, gravity hold, dt convergence, inputs."""

import dataclasses

import control as ct
import numpy as np
import pytest
from servo_loop import interconnected_loop

from pusupu.controllers import PositionServo, ServoBank
from pusupu.controllers.servo import (
    closed_loop_poles,
    closed_loop_state_space,
    simulate_single_axis,
    stability_margin,
    step_map_spectral_radius,
)
from pusupu.description.params import load_params
from pusupu.errors import InputError, PusupuError

PARAMS = load_params()
MOTOR = PARAMS.motor
GAINS = PARAMS.controller
LOAD_MASS = 10.0  # [kg] payload share on one slider
GRAVITY_MASS = PARAMS.inertia.slider_mass + LOAD_MASS  # [kg], what gravity pulls on
MASS = MOTOR.reflected_inertia + GRAVITY_MASS  # [kg], ~90.6 kg moving on the axis
GRAVITY_LOAD = -GRAVITY_MASS * PARAMS.inertia.gravity  # [N] along a vertical rail
RAMP_SPEED = 0.020  # [m/s], the paper's test speed
RECOMMENDED_DT = {"implicit": 1e-3, "explicit": 2e-4}  # [s], see docs/actuators.md

STEP_POSITION_TOL = 5e-4  # relative to the step height, at dt = 1e-5 (first-order error)
STEP_CURRENT_TOL = 2e-2  # relative to the peak current, at dt = 1e-5
POLE_TOL = 1e-6  # relative, state space vs python-control interconnection
CONVERGENCE_TOL = 1e-2  # halving dt changes error and force by less than 1 %
HOLD_POSITION_TOL = 1e-8  # [m] after the speed-PI integral took the gravity load
HOLD_CURRENT_TOL = 1e-6  # relative
FOLLOWING_TOL = 1e-3  # relative, v / Kp
AFFINE_TOL = 1e-9  # [N]


def _interconnected_loop(mass: float) -> ct.InputOutputSystem:
    """Closed loop built block by block from transfer functions (paper Tables 2 and 4)."""
    return interconnected_loop(MOTOR, GAINS, mass)


def _ramp(t: float) -> float:
    return RAMP_SPEED * t


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_step_response_matches_continuous_closed_loop(scheme):
    """A 1 mm step on a mass load follows python-control's continuous closed loop."""
    height = 1e-3  # [m]
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-5, 0.3, lambda t: height, scheme=scheme)
    loop = _interconnected_loop(MASS)
    u = np.vstack((np.full_like(res.time, height), np.zeros_like(res.time)))
    s_ct, i_ct = ct.forced_response(loop, res.time, u).outputs
    assert np.max(np.abs(res.position - s_ct)) < STEP_POSITION_TOL * height
    assert np.max(np.abs(res.current - i_ct)) < STEP_CURRENT_TOL * np.max(np.abs(i_ct))


def test_closed_loop_poles_match_interconnection_and_are_stable():
    """Paper gains: poles ~ -2.8e4 +- 2.4e4j, -1.9e3, -133, -15, -0.2 rad/s, all stable."""
    poles = closed_loop_poles(MOTOR, GAINS, MASS)
    ref = _interconnected_loop(MASS).poles()
    ref = ref[np.lexsort((ref.imag, ref.real))]
    np.testing.assert_allclose(poles, ref, rtol=POLE_TOL)
    assert np.all(poles.real < 0)
    expected = [-2.803e4 - 2.379e4j, -2.803e4 + 2.379e4j, -1.932e3, -133.5, -15.13, -0.2]
    np.testing.assert_allclose(poles, expected, rtol=2e-3)
    assert stability_margin(MOTOR, GAINS, MASS) == pytest.approx(0.2, rel=1e-3)


@pytest.mark.parametrize(
    "change",
    [
        {"position_kp": 1e5},  # [1/s], beyond the ~2.4e4 limit
        {"speed_kv": 100.0},  # [A s/rad], beyond the ~32 limit
        {"speed_kv": -1.0},
        {"position_kp": -15.0},
        {"current_ki": -5.98},
    ],
)
def test_unstable_gains_are_detected(change):
    """Gains beyond the stability limit or with the wrong sign give a negative margin."""
    gains = dataclasses.replace(GAINS, **change)
    assert stability_margin(MOTOR, gains, MASS) < 0


def test_state_space_input_matrix_matches_interconnection():
    """The closed-loop state space has the interconnection's DC gains (s_ref -> s, F -> i)."""
    a, b, c, d = closed_loop_state_space(MOTOR, GAINS, MASS)
    dc = ct.dcgain(ct.ss(a, b[:, [0, 2]], c, d[:, [0, 2]]))
    np.testing.assert_allclose(dc, ct.dcgain(_interconnected_loop(MASS)), atol=1e-9)
    np.testing.assert_allclose(dc, [[1.0, 0.0], [0.0, -1.0 / MOTOR.force_per_amp]], atol=1e-9)


def test_gravity_load_is_held_with_zero_error():
    """The speed-PI integral takes a gravity load: zero position error, i = m g / force_per_amp."""
    # the integral's pole is at -1/T_v = -0.2 rad/s: 60 s is 12 time constants
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-2, 60.0, lambda t: 0.0,
                               load_force=GRAVITY_LOAD, scheme="implicit", preload=False)
    assert np.min(res.position) < -1e-5  # the load did sag the axis first
    assert abs(res.position[-1]) < HOLD_POSITION_TOL
    assert res.current[-1] == pytest.approx(-GRAVITY_LOAD / MOTOR.force_per_amp,
                                            rel=HOLD_CURRENT_TOL)


@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
def test_ramp_converges_at_recommended_dt(scheme):
    """Halving the recommended dt changes the ramp following error and force by < 1 %."""
    dt = RECOMMENDED_DT[scheme]
    runs = [simulate_single_axis(MOTOR, GAINS, MASS, h, 0.5, _ramp, load_force=GRAVITY_LOAD,
                                 scheme=scheme) for h in (dt, dt / 2)]
    coarse, fine = runs
    e_fine = fine.following_error
    f_fine = 0.5 * (fine.force[0::2] + fine.force[1::2])  # same impulse per coarse step
    err_change = np.max(np.abs(coarse.following_error - e_fine[::2])) / np.max(np.abs(e_fine))
    force_change = np.max(np.abs(coarse.force - f_fine)) / np.max(np.abs(f_fine))
    assert err_change < CONVERGENCE_TOL
    assert force_change < CONVERGENCE_TOL


def test_following_error_is_speed_over_kp():
    """A 20 mm/s ramp settles to a following error v / Kp = 1.33 mm, below the paper's 1.5 mm."""
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 1.0, _ramp,
                               load_force=GRAVITY_LOAD)
    expected = RAMP_SPEED / GAINS.position_kp
    assert res.following_error[-1] == pytest.approx(expected, rel=FOLLOWING_TOL)
    assert res.following_error[-1] < 1.5e-3


def test_speed_feedforward_removes_following_error():
    """With the reference speed fed forward the ramp's following error vanishes."""
    res = simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 1.0, _ramp,
                               reference_velocity=lambda t: RAMP_SPEED,
                               load_force=GRAVITY_LOAD, speed_feedforward=True)
    assert abs(res.following_error[-1]) < 1e-3 * RAMP_SPEED / GAINS.position_kp


def test_stable_step_ranges():
    """Explicit coupling is stable only below ~1.15 ms; the implicit one at any tested step."""
    assert step_map_spectral_radius(MOTOR, GAINS, MASS, 1.1e-3, "explicit") < 1.0
    assert step_map_spectral_radius(MOTOR, GAINS, MASS, 1.2e-3, "explicit") > 1.0
    for dt in (1e-4, 1e-3, 1e-2, 0.1, 1.0):
        assert step_map_spectral_radius(MOTOR, GAINS, MASS, dt, "implicit") < 1.0


def test_implicit_contract_force_and_armature():
    """commit(v_new) returns f0 - (c + dt k) v_new; the armature form gives the same v_new."""
    rng = np.random.default_rng(3)
    n, dt = 5, 1e-3
    bank = ServoBank(MOTOR, GAINS, n=n)
    bank.preload(rng.normal(scale=100.0, size=n))
    s = 1e-3 * rng.normal(size=n)
    v = 1e-2 * rng.normal(size=n)
    s_ref = 1e-3 * rng.normal(size=n)
    tau = rng.normal(scale=50.0, size=n)  # [N], the other forces on the sliders
    servo = PositionServo(GAINS, n=n)
    servo.speed_integral = bank.servo.speed_integral
    r = MOTOR.screw_ratio
    servo.prepare(r * s_ref, r * s, dt)
    f = bank.prepare(s_ref, s, dt)
    v_new = (MASS * v + dt * (f.f0 + tau)) / (MASS + f.armature)
    acc = (f.joint_force(v) + tau) / (MASS + f.armature)
    np.testing.assert_allclose(v + dt * acc, v_new, rtol=1e-12)
    out = bank.commit(v_new)
    np.testing.assert_allclose(out.force, f.force(v_new), atol=AFFINE_TOL, rtol=0)
    np.testing.assert_allclose(out.current_reference, servo.commit(r * v_new), rtol=1e-12)
    # the servo's speed loop is the bulk of the damping: ~0.67 x Kv x ratio x force_per_amp
    assert np.all(f.damping > 1e5)
    assert np.all(f.stiffness > 0)


def test_position_servo_controller_interface():
    """PositionServo.step(theta_ref, theta, speed=w) is the cascade's P and PI law; reset too."""
    servo = PositionServo(GAINS, n=2, dt=1e-4)
    th_ref, th, w = np.array([1.0, -2.0]), np.array([0.5, -2.5]), np.array([3.0, -1.0])
    e_w = GAINS.position_kp * (th_ref - th) - w
    i1 = servo.step(th_ref, th, speed=w)
    np.testing.assert_allclose(i1, GAINS.speed_kv * e_w)
    i2 = servo.step(th_ref, th, speed=w)
    np.testing.assert_allclose(i2, GAINS.speed_kv * (e_w + 1e-4 * e_w / GAINS.speed_tv))
    servo.reset()
    np.testing.assert_allclose(servo.step(th_ref, th, speed=w), i1)


@pytest.mark.parametrize(
    ("args", "kwargs"),
    [
        ((np.zeros(4), np.zeros(5)), {"speed": np.zeros(5)}),
        ((np.zeros(5), np.full(5, np.nan)), {"speed": np.zeros(5)}),
        ((np.zeros(5), np.zeros(5)), {}),  # missing speed
        ((np.zeros(5), np.zeros(5)), {"speed": np.zeros((5, 1))}),
    ],
)
def test_position_servo_bad_inputs(args, kwargs):
    """Wrong shapes, NaN and a missing speed raise InputError."""
    servo = PositionServo(GAINS, n=5)
    with pytest.raises(InputError):
        servo.step(*args, **kwargs)


def test_bank_bad_inputs_and_protocol():
    """The bank rejects NaN, shapes, missing feed-forward and a commit without a pending step."""
    bank = ServoBank(MOTOR, GAINS, n=5)
    with pytest.raises(InputError):
        bank.step(np.zeros(5), np.zeros(5), np.full(5, np.nan), 1e-3)
    with pytest.raises(InputError):
        bank.prepare(np.zeros(3), np.zeros(5), 1e-3)
    with pytest.raises(InputError):
        bank.prepare(np.zeros(5), np.zeros(5), -1e-3)
    with pytest.raises(PusupuError):
        bank.commit(np.zeros(5))
    ff = ServoBank(MOTOR, GAINS, n=5, speed_feedforward=True)
    with pytest.raises(InputError):
        ff.step(np.zeros(5), np.zeros(5), np.zeros(5), 1e-3)
    with pytest.raises(InputError):
        simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.1, _ramp, scheme="rk4")
    with pytest.raises(InputError):
        closed_loop_poles(MOTOR, GAINS, -1.0)
