"""Plant and sensor realism and the readings of Fig. 4 (issue 16): each against a reference.

* friction: a passive run under constant forces loses energy at every step (and without
  friction it does not: the property is the friction's);
* every option off: the scenario is the frictionless plant with an ideal sensor on the shipped
  path, and a run equals, bit for bit, one whose inactive options are spelled otherwise;
* the sensor's low-pass against the exact first-order step response, its bias and
  quantisation against the formula;
* each reading's control law on a scalar plant against a hand calculation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pusupu import KaneModel, PinocchioModel, SimulationSettings, simulate
from pusupu.actuators import BankMatrices, ForceSensor, SensorSpec
from pusupu.controllers import ForceController, ForceGains
from pusupu.description.trajectory import TRAJECTORY_SPECS
from pusupu.dynamics import SliderFriction
from pusupu.errors import SettingError
from pusupu.simulation import build_scenario
from pusupu.simulation.engines import core, python
from pusupu.simulation.scenario import Branch6, ForceLaw

#: Relative tolerance of the exact first-order step response (a few ulp of 1).
STEP_RTOL = 1e-14
#: Steps of the passive runs (1 ms each).
PASSIVE_STEPS = 800


def _passive(robot, friction):
    """Passive run from home with a platform velocity, under the static holding forces."""
    pm = PinocchioModel(robot, slider_armature=robot.params.motor.reflected_inertia)
    pose = robot.home_pose[None]
    q, v, _ = pm.full_state(pose, np.array([[0.05, -0.03, 0.04, 0.1, -0.1]]))
    hold = KaneModel(robot).inverse_dynamics(pose, np.zeros((1, 5)), np.zeros((1, 5))).forces[0]
    return pm.passive_simulation(q[0], v[0], PASSIVE_STEPS * 1e-3, 1e-3, u=hold,
                                 friction=friction)


@pytest.mark.parametrize("friction", [SliderFriction(viscous=300.0),
                                      SliderFriction(coulomb=30.0),
                                      SliderFriction(viscous=300.0, coulomb=30.0, speed=1e-4),
                                      SliderFriction(coulomb=60.0, speed=1e-4)])
def test_friction_passive_run_loses_energy_monotonically(robot, friction):
    """With friction, kinetic + potential energy falls at every 1 ms step of a passive run."""
    res = _passive(robot, friction)
    assert np.all(np.diff(res.energy) < 0.0)
    assert res.energy[-1] < res.energy[0] - 0.1  # [J]: a real loss, not round-off


def test_frictionless_passive_run_does_not(robot):
    """Without friction the same run's energy rises on some steps: the fall is the friction's."""
    res = _passive(robot, None)
    assert np.any(np.diff(res.energy) > 0.0)


def test_passive_run_restores_the_armature(robot):
    """The implicit friction term is on the armature during the run only."""
    pm = PinocchioModel(robot, slider_armature=robot.params.motor.reflected_inertia)
    before = pm.slider_armature
    q, v, _ = pm.full_state(robot.home_pose[None])
    pm.passive_simulation(q[0], v[0], 0.01, 1e-3, friction=SliderFriction(50.0, 5.0))
    assert np.array_equal(pm.slider_armature, before)


def test_friction_force_and_its_slope():
    """F_f = -c_v v - F_c tanh(v / v_s); s = -dF_f/dv (c_v + F_c / v_s at rest)."""
    f = SliderFriction(viscous=200.0, coulomb=30.0, speed=2e-3)
    v = np.array([-0.1, -1e-3, 0.0, 5e-4, 0.2])
    force, slope = f.force_and_slope(v)
    assert np.allclose(force, -200.0 * v - 30.0 * np.tanh(v / 2e-3), rtol=0, atol=1e-12)
    h = 1e-9
    numeric = -(f.force(v + h) - f.force(v - h)) / (2 * h)
    assert np.allclose(slope, numeric, rtol=1e-5)
    assert slope[2] == pytest.approx(200.0 + 30.0 / 2e-3)
    assert np.all(slope >= 200.0)
    with pytest.raises(SettingError, match="SliderFriction.speed"):
        SliderFriction(speed=0.0)


def test_realism_off_is_the_frictionless_plant_ideal_sensor_and_shipped_path(robot):
    """By default: no friction, no armature beyond rotor + servos, ideal sensor, shipped path."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", duration=0.1))
    assert sc.plant.friction is None
    bank = BankMatrices.from_params(robot.params.motor, robot.params.controller, sc.dt)
    expected = robot.params.motor.reflected_inertia + bank.armature
    assert np.array_equal(sc.plant.model.slider_armature, expected)
    assert sc.branch6.sensor.ideal and sc.branch6.reading == "model-feedback"
    t = np.arange(sc.n_steps + 1) * sc.dt
    assert np.array_equal(sc.pose_desired, TRAJECTORY_SPECS["reference"](robot).evaluate(t)[0])


def test_ideal_sensor_reads_force_plus_noise_bit_for_bit():
    """The ideal sensor returns exactly F + noise, whatever its history."""
    rng = np.random.default_rng(5)
    sensor = ForceSensor(SensorSpec(), 123.0)
    for f, n in rng.normal(0.0, 300.0, (200, 2)):
        sensor.update(float(rng.normal()))
        assert sensor.read(np.float64(f), np.float64(n)) == np.float64(f) + np.float64(n)


@pytest.mark.parametrize("engine", ["python", "core"])
def test_inactive_options_do_not_touch_the_arithmetic(robot, engine):
    """A run equals bit for bit one whose inactive options are spelled otherwise.

    (Against main's code itself this was checked once, when the options were added: both
    engines, five scenarios, every recorded signal identical; docs/simulation.md.)
    """
    base = SimulationSettings(controller="force-pi", duration=0.3, force_noise=1.0)
    spelled = dataclasses.replace(base, friction_speed=0.5, sensor_bias=0.0, sensor_quantum=0.0,
                                  sensor_bandwidth=0.0, reading="model-reference",
                                  speed_scale=1.0, amplitude_scale=1.0)
    a, b = (simulate(robot, s, engine=engine) for s in (base, spelled))
    for name in ("forces_actual", "currents", "command6", "pose_actual", "sliders"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_sensor_low_pass_step_is_the_exact_first_order_response():
    """A unit step reads 1 - exp(-2 pi f_c k dt) after k steps, the continuous response."""
    fc, dt = 20.0, 1e-3
    sensor = ForceSensor(SensorSpec.from_bandwidth(fc, dt), 0.0)
    for k in range(1, 400):
        sensor.update(1.0)
        exact = 1.0 - math.exp(-2.0 * math.pi * fc * k * dt)
        assert sensor.read(0.0, 0.0) == pytest.approx(exact, rel=STEP_RTOL, abs=1e-16)


def test_sensor_bias_and_quantisation():
    """The reading is q * round((F + noise + b) / q), ties to even; no filter: F itself."""
    sensor = ForceSensor(SensorSpec.from_bandwidth(0.0, 1e-3, bias=2.5, quantum=0.5), 0.0)
    assert sensor.read(100.1, 0.3) == 103.0  # 102.9 / 0.5 = 205.8 -> 206
    assert sensor.read(100.0, 0.0) == 102.5
    assert sensor.read(0.0, 0.0) == 2.5
    assert sensor.read(-2.75, 0.0) == 0.0    # -0.25 / 0.5 = -0.5 -> -0 (ties to even)


def test_filtered_sensor_lags_in_the_closed_loop(robot):
    """In a run, a 2 Hz sensor's feedback differs from an ideal one's; both engines agree."""
    s = SimulationSettings(controller="force-pi", duration=0.3, sensor_bandwidth=2.0)
    sc = build_scenario(robot, s)
    a, b = python.run(sc), core.run(sc)
    ideal = python.run(build_scenario(robot, dataclasses.replace(s, sensor_bandwidth=0.0)))
    assert np.abs(a.command6 - ideal.command6).max() > 1e-3
    assert np.abs(a.command6 - b.command6).max() <= 1e-9 * np.abs(a.command6).max()


def _branch6(reading: str, entry: str, reference: np.ndarray, kp: float, ki: float,
             initial: float) -> Branch6:
    n = reference.size
    zeros = np.zeros(n)
    return Branch6(law=ForceLaw(kp=kp, ki=ki, entry=entry, initial_integral=initial),
                   smith=None, delay=None,
                   feedback="model" if reading == "model-feedback" else "measured",
                   tables=None, model_fn=lambda pose: 0.0, reference=reference,
                   feedforward=None, offset=0.0, inertia=zeros, excitation=zeros,
                   noise=zeros, reading=reading)


#: Gains, period and the scalar plant's signals of the hand calculations.
KP, KI, DT = 0.5, 10.0, 0.1   # [-], [1/s], [s]: K_I dt = 1
F_STAR = np.array([100.0, 102.0, 104.0, 106.0])   # planned F6* [N]
MODEL_ERROR = 3.0                                  # [N]: the model reads F6* + 3 N


def _run_scalar(reading: str, entry: str) -> list[float]:
    """The law on a scalar plant that delivers the last command: F_k = u_(k-1), F_0 = 100."""
    b6 = _branch6(reading, entry, F_STAR, KP, KI, 100.0 if entry == "current" else 0.0)
    ctl = ForceController(ForceGains(kp=KP, ki=KI), DT, entry=entry,
                          initial_integral=b6.law.initial_integral)
    force, out = 100.0, []
    for k1 in range(1, F_STAR.size):
        estimate = F_STAR[k1] + MODEL_ERROR
        measured = force if b6.feedback == "measured" else None
        u = ctl.step(*b6.law_inputs(k1, estimate, measured))
        out.append(u)
        force = u
    return out


def test_reading_a_on_a_scalar_plant():
    """(a): e = F6* - F6_hat = -3 N every step; u = F6* + K_P e + sum K_I dt e."""
    # I: -3, -6, -9; u: 102 - 1.5 - 3, 104 - 1.5 - 6, 106 - 1.5 - 9.
    assert _run_scalar("model-feedback", "feedforward") == [97.5, 96.5, 95.5]


def test_reading_b_on_a_scalar_plant():
    """(b): reference F6_hat = F6* + 3, fed forward; e = F6_hat - F_measured."""
    # k=1: r = 105, F = 100, e = 5, I = 5, u = 105 + 2.5 + 5 = 112.5
    # k=2: r = 107, F = 112.5, e = -5.5, I = -0.5, u = 107 - 2.75 - 0.5 = 103.75
    # k=3: r = 109, F = 103.75, e = 5.25, I = 4.75, u = 109 + 2.625 + 4.75 = 116.375
    assert _run_scalar("model-reference", "feedforward") == [112.5, 103.75, 116.375]


def test_reading_c_on_a_scalar_plant():
    """(c): no feed-forward, the PI is the command; I starts at the static 100 N."""
    # (a) without ff: e = -3 each step; I: 97, 94, 91; u = -1.5 + I
    assert _run_scalar("model-feedback", "current") == [95.5, 92.5, 89.5]
    # (b) without ff: k=1: e = 105 - 100 = 5, I = 105, u = 2.5 + 105 = 107.5
    # k=2: e = 107 - 107.5 = -0.5, I = 104.5, u = -0.25 + 104.5 = 104.25
    # k=3: e = 109 - 104.25 = 4.75, I = 109.25, u = 2.375 + 109.25 = 111.625
    assert _run_scalar("model-reference", "current") == [107.5, 104.25, 111.625]


def test_force_pi_ignores_the_reading(robot):
    """Without a model (force-PI) the reading changes nothing: e = F6* - F_measured."""
    b6 = _branch6("model-reference", "feedforward", F_STAR, KP, KI, 0.0)
    b6 = dataclasses.replace(b6, model_fn=None)
    assert b6.law_inputs(2, None, 99.0) == (F_STAR[2], 99.0, None)


def test_model_reference_excludes_preview():
    """Reading (b)'s reference is measured, so it cannot be sent ahead: a named error."""
    with pytest.raises(SettingError, match="reading"):
        SimulationSettings(controller="fuzzy-pi", reading="model-reference", delay=0.1,
                           delay_preview=True)


def test_speed_scale_runs_the_path_faster(robot):
    """speed_scale 2 halves the duration and doubles the rates of the same path."""
    fast = build_scenario(robot, SimulationSettings(speed_scale=2.0, controller="force-pi"))
    slow = build_scenario(robot, SimulationSettings(controller="force-pi"))
    assert fast.n_steps * 2 == slow.n_steps
    assert np.allclose(fast.pose_desired, slow.pose_desired[::2], rtol=0, atol=1e-15)
    assert np.allclose(np.abs(np.diff(fast.slider_ref_all[:, 0])).max(),
                       2 * np.abs(np.diff(slow.slider_ref_all[:, 0])).max(), rtol=1e-3)


def test_too_fast_a_path_is_a_named_error(robot):
    """A speed factor that drives a slider past the motors' speed is refused, legs named."""
    with pytest.raises(SettingError, match=r"speed_scale.*slider\(s\) \[.*\].*faster than"):
        build_scenario(robot, SimulationSettings(speed_scale=15.0, controller="force-pi"))
