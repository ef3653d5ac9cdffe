"""Position servo and servo bank: the input contract, the step protocol, defaults and preload.

Every argument's error names it with its unit; each error text is pinned whole (it is the
user's only clue); a commit without a pending prepare is refused after every other call.
"""

import dataclasses

import numpy as np
import pytest

from pusupu.controllers import PositionServo, ServoBank
from pusupu.controllers.servo import (
    closed_loop_state_space,
    simulate_single_axis,
    step_map_spectral_radius,
)
from pusupu.description.params import load_params
from pusupu.errors import InputError, PusupuError

PARAMS = load_params()
MOTOR = PARAMS.motor
GAINS = PARAMS.controller
MASS = 90.0  # [kg] on the axis
N = 3
OK = np.zeros(N)
BAD = np.array([0.0, np.nan, 0.0])  # NaN at index 1


def _servo(ff=False):
    return PositionServo(GAINS, n=N, speed_feedforward=ff)


def _bank(ff=False):
    return ServoBank(MOTOR, GAINS, n=N, speed_feedforward=ff)


def _prepared_servo():
    servo = _servo()
    servo.prepare(OK, OK, 1e-3)
    return servo


def _prepared_bank():
    bank = _bank()
    bank.prepare(OK, OK, 1e-3)
    return bank


#: (call with one NaN argument, the label its error must quote)
NAN_ARGUMENTS = {
    "servo.step reference": (lambda: _servo().step(BAD, OK, speed=OK), "theta_ref [rad]"),
    "servo.step measurement": (lambda: _servo().step(OK, BAD, speed=OK), "theta [rad]"),
    "servo.step speed": (lambda: _servo().step(OK, OK, speed=BAD), "w [rad/s]"),
    "servo.step feedforward": (lambda: _servo(True).step(OK, OK, BAD, speed=OK),
                               "w_ref [rad/s]"),
    "servo.prepare theta_ref": (lambda: _servo().prepare(BAD, OK, 1e-3), "theta_ref [rad]"),
    "servo.prepare theta": (lambda: _servo().prepare(OK, BAD, 1e-3), "theta [rad]"),
    "servo.prepare w_ref": (lambda: _servo(True).prepare(OK, OK, 1e-3, BAD), "w_ref [rad/s]"),
    "servo.commit": (lambda: _prepared_servo().commit(BAD), "w_new [rad/s]"),
    "servo.preload": (lambda: _servo().preload(BAD), "current [A]"),
    "servo.speed_integral": (lambda: setattr(_servo(), "speed_integral", BAD),
                             "speed_integral [rad]"),
    "bank.step s_ref": (lambda: _bank().step(BAD, OK, OK, 1e-3), "s_ref [m]"),
    "bank.step s": (lambda: _bank().step(OK, BAD, OK, 1e-3), "s [m]"),
    "bank.step v": (lambda: _bank().step(OK, OK, BAD, 1e-3), "v [m/s]"),
    "bank.step v_ref": (lambda: _bank(True).step(OK, OK, OK, 1e-3, BAD), "v_ref [m/s]"),
    "bank.prepare s_ref": (lambda: _bank().prepare(BAD, OK, 1e-3), "s_ref [m]"),
    "bank.prepare s": (lambda: _bank().prepare(OK, BAD, 1e-3), "s [m]"),
    "bank.prepare v_ref": (lambda: _bank(True).prepare(OK, OK, 1e-3, BAD), "v_ref [m/s]"),
    "bank.commit": (lambda: _prepared_bank().commit(BAD), "v_new [m/s]"),
    "bank.preload": (lambda: _bank().preload(BAD), "force [N]"),
}


@pytest.mark.parametrize("case", list(NAN_ARGUMENTS))
def test_a_nan_argument_is_named_with_its_unit_and_index(case):
    """The error starts with the argument's name and unit and gives the NaN's index."""
    call, label = NAN_ARGUMENTS[case]
    with pytest.raises(InputError) as err:
        call()
    assert str(err.value).startswith(f"{label}: non-finite value nan at index 1")


#: (call, exception type, the whole message)
MESSAGES = {
    "servo.step without speed": (
        lambda: _servo().step(OK, OK), InputError,
        "PositionServo.step(theta_ref, theta[, w_ref], speed=w): pass the measured motor "
        "speed w [rad/s]"),
    "servo.step without feed-forward": (
        lambda: _servo(True).step(OK, OK, speed=OK), InputError,
        "speed_feedforward is on: pass the reference speed w_ref [rad/s]"),
    "servo.commit without prepare": (
        lambda: _servo().commit(OK), PusupuError,
        "PositionServo.commit() needs a preceding prepare()"),
    "bank.step without feed-forward": (
        lambda: _bank(True).step(OK, OK, OK, 1e-3), InputError,
        "speed_feedforward is on: pass the reference slider speed v_ref [m/s]"),
    "bank.commit without prepare": (
        lambda: _bank().commit(OK), PusupuError,
        "ServoBank.commit() needs a preceding prepare()"),
    "servo n": (lambda: PositionServo(GAINS, n=0), InputError,
                "n: expected a positive number of branches, got 0"),
    "state space mass": (lambda: closed_loop_state_space(MOTOR, GAINS, 0.0), InputError,
                         "mass: expected a positive mass in [kg], got 0.0"),
    "axis scheme": (
        lambda: simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.1, float, scheme="rk4"),
        InputError, "scheme: expected one of ('explicit', 'implicit'), got 'rk4'"),
    "axis t_end": (lambda: simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 4e-4, float),
                   InputError, "t_end = 0.0004 s is shorter than one step of 0.001 s"),
    "axis feed-forward": (
        lambda: simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.1, float,
                                     speed_feedforward=True),
        InputError, "speed_feedforward needs reference_velocity"),
    "axis reference NaN": (
        lambda: simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.01,
                                     lambda t: np.nan if t > 0.0045 else 0.0),
        InputError, "reference(t) at t = 0.005 s (sample 5): non-finite value nan"),
    "axis reference velocity not a number": (
        lambda: simulate_single_axis(MOTOR, GAINS, MASS, 1e-3, 0.01, float,
                                     reference_velocity=lambda t: "fast",
                                     speed_feedforward=True),
        InputError, "reference_velocity(t) at t = 0.0 s (sample 0): expected a number, "
                    "got 'fast'"),
    "step map scheme": (
        lambda: step_map_spectral_radius(MOTOR, GAINS, MASS, 1e-3, scheme="rk4"),
        InputError, "scheme: expected one of ('explicit', 'implicit'), got 'rk4'"),
}


@pytest.mark.parametrize("case", list(MESSAGES))
def test_error_messages_say_what_is_wrong(case):
    """Each refusal's text, whole: which call, which argument, what to pass."""
    call, kind, message = MESSAGES[case]
    with pytest.raises(kind) as err:
        call()
    assert str(err.value) == message


@pytest.mark.parametrize("n", [0, -2, True, 2.5, "3", None])
def test_servo_count_must_be_a_positive_integer(n):
    """A count of 0, negative, a bool, a float, a string or None is refused (not truncated)."""
    with pytest.raises(InputError, match="^n: expected a positive number of branches"):
        PositionServo(GAINS, n=n)


def test_defaults_are_the_robots_five_branches():
    """Without arguments: 5 branches (branches 1-5 of the robot), servo period 0.1 ms."""
    servo = PositionServo(GAINS)
    assert servo.n == 5
    assert servo.dt == 1e-4
    assert ServoBank(MOTOR, GAINS).n == 5


#: Calls after which no prepare is pending.
SERVO_CALLS = {
    "new": lambda s: None,
    "reset": lambda s: s.reset(),
    "preload": lambda s: s.preload(1.0),
    "speed_integral": lambda s: setattr(s, "speed_integral", OK),
    "step": lambda s: s.step(OK, OK, speed=OK),
    "commit": lambda s: (s.prepare(OK, OK, 1e-3), s.commit(OK)),
    "prepare then reset": lambda s: (s.prepare(OK, OK, 1e-3), s.reset()),
    "prepare then step": lambda s: (s.prepare(OK, OK, 1e-3), s.step(OK, OK, speed=OK)),
}
BANK_CALLS = {
    "new": lambda b: None,
    "reset": lambda b: b.reset(),
    "preload": lambda b: b.preload(10.0),
    "step": lambda b: b.step(OK, OK, OK, 1e-3),
    "commit": lambda b: (b.prepare(OK, OK, 1e-3), b.commit(OK)),
    "prepare then reset": lambda b: (b.prepare(OK, OK, 1e-3), b.reset()),
    "prepare then preload": lambda b: (b.prepare(OK, OK, 1e-3), b.preload(1.0)),
    "prepare then step": lambda b: (b.prepare(OK, OK, 1e-3), b.step(OK, OK, OK, 1e-3)),
}


@pytest.mark.parametrize("call", list(SERVO_CALLS))
def test_servo_commit_needs_a_pending_prepare(call):
    """commit() after anything but prepare() is refused, not applied to a stale step."""
    servo = _servo()
    SERVO_CALLS[call](servo)
    with pytest.raises(PusupuError, match=r"^PositionServo\.commit\(\) needs a preceding"):
        servo.commit(OK)


@pytest.mark.parametrize("call", list(BANK_CALLS))
def test_bank_commit_needs_a_pending_prepare(call):
    """The bank's commit() after anything but prepare() is refused by the bank itself."""
    bank = _bank()
    BANK_CALLS[call](bank)
    # the bank's own refusal, before its servo's (which would name PositionServo)
    with pytest.raises(PusupuError, match=r"^ServoBank\.commit\(\) needs a preceding"):
        bank.commit(OK)


def _bank_run(bank, steps=20):
    """Currents and forces of a few implicit steps towards a 1 mm reference."""
    s, v, out = np.zeros(N), np.zeros(N), []
    for _ in range(steps):
        f = bank.prepare(np.full(N, 1e-3), s, 1e-3)
        v = (MASS * v + 1e-3 * f.f0) / (MASS + f.armature)
        s = s + 1e-3 * v
        res = bank.commit(v)
        out.append(np.concatenate((res.force, res.current)))
    return np.array(out)


def test_bank_reset_then_reuse_repeats_a_fresh_run():
    """After reset() the bank repeats the run of a new bank exactly (no state left over)."""
    fresh = _bank_run(_bank())
    used = _bank()
    used.preload(50.0)
    _bank_run(used)
    used.prepare(OK, OK, 1e-3)  # a pending step is dropped too
    used.reset()
    np.testing.assert_array_equal(_bank_run(used), fresh)


def test_servo_preload_commands_the_current_at_zero_error():
    """preload(i) sets the integral to i T_v / K_v: zero errors then command exactly i."""
    gains = dataclasses.replace(GAINS, speed_kv=2.5)  # K_v != 1 tells i T_v / K_v apart
    servo = PositionServo(gains, n=N)
    current = np.array([1.5, -0.5, 0.0])  # [A]
    servo.preload(current)
    np.testing.assert_allclose(servo.speed_integral, current * gains.speed_tv / 2.5)
    np.testing.assert_allclose(servo.step(OK, OK, speed=OK), current, rtol=1e-15)


def test_bank_preload_holds_the_force():
    """A preloaded bank at zero error keeps exerting the preloaded force [N]."""
    force = np.array([800.0, -200.0, 0.0])
    bank = ServoBank(MOTOR, dataclasses.replace(GAINS, speed_kv=2.5), n=N)
    bank.preload(force)
    out = bank.step(OK, OK, OK, 1e-3)
    np.testing.assert_allclose(out.force, force, rtol=1e-9, atol=1e-9)


def test_prepared_current_law_carries_its_step():
    """prepare(..., dt) returns the affine current law of that very step [s]."""
    law = _servo().prepare(OK, OK, 2.5e-3)
    assert law.dt == 2.5e-3


def test_feedforward_enters_the_speed_reference():
    """Speed feed-forward on: i_ref = K_v (K_p (theta_ref - theta) + w_ff - w) from rest."""
    th_ref, th, w = np.array([0.3, 0.0, -0.1]), np.array([0.1, 0.2, 0.0]), np.array([2, 0, 1.0])
    w_ff = np.array([5.0, -3.0, 0.5])
    e_w = GAINS.position_kp * (th_ref - th) + w_ff - w
    np.testing.assert_allclose(_servo(True).step(th_ref, th, w_ff, speed=w),
                               GAINS.speed_kv * e_w, rtol=1e-15)
    # the implicit law at w_new = 0: g e_w0 with g = K_v (1 + dt / T_v)
    law = _servo(True).prepare(th_ref, th, 1e-3, w_ff)
    g = GAINS.speed_kv * (1.0 + 1e-3 / GAINS.speed_tv)
    np.testing.assert_allclose(law.i0, g * (GAINS.position_kp * (th_ref - th) + w_ff),
                               rtol=1e-15)
    # off by default: the feed-forward argument is ignored
    np.testing.assert_allclose(_servo().step(th_ref, th, w_ff, speed=w),
                               GAINS.speed_kv * (e_w - w_ff), rtol=1e-15)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_bank_feedforward_at_the_reference_speed_commands_nothing(scheme):
    """At s = s_ref moving at v = v_ref the speed error is zero: no current is asked for."""
    bank = _bank(True)
    s, v = np.array([0.01, 0.0, -0.02]), np.array([0.02, -0.01, 0.0])
    if scheme == "explicit":
        out = bank.step(s, s, v, 1e-3, v)
    else:
        bank.prepare(s + 1e-3 * v, s, 1e-3, v)
        out = bank.commit(v)
    np.testing.assert_allclose(out.current_reference, 0.0, atol=1e-12)
