"""What build_scenario refuses before a run, and what the error says.

The run length (steps against one recording period, the memory hint), a path faster than the
motors (which sliders, when, the limit itself allowed), an unstable servo (the axis mass it
was judged on), an unusable feedback model; and that the plant carries the settings' friction.
"""

import dataclasses

import numpy as np
import pytest

import pusupu.simulation.scenario as scenario_module
import pusupu.validation as validation
from pusupu.description.robot import Robot
from pusupu.description.trajectory_file import desired_path
from pusupu.dynamics import KaneModel, SliderFriction
from pusupu.errors import DivergenceError, InputError, SettingError
from pusupu.simulation import SimulationSettings, build_scenario
from pusupu.simulation.engines import python
from pusupu.simulation.scenario import step_count


def test_one_step_is_a_run_when_every_step_is_recorded():
    """record_dt = dt: a single step records one sample after t = 0, so it is allowed."""
    assert step_count(1e-3, SimulationSettings(dt=1e-3, record_dt=1e-3)) == 1


def test_a_run_shorter_than_one_recording_period_is_refused():
    """5 steps of 1 ms with record_dt = 10 ms would record nothing: refused, field duration."""
    with pytest.raises(SettingError) as err:
        step_count(0.005, SimulationSettings(dt=1e-3, record_dt=1e-2))
    assert err.value.field == "duration"
    assert err.value.reason == ("0.005 s is 5 step(s) of dt = 0.001 s, shorter than one "
                                "recording period (record_dt = 0.01 s): the run would record "
                                "nothing after t = 0")


def test_a_run_too_long_for_the_memory_says_what_to_change(monkeypatch):
    """With 1 MB free a 7 s run is refused before allocating, naming duration and the fix."""
    monkeypatch.setattr(validation, "available_memory", lambda: 1_000_000)
    with pytest.raises(SettingError) as err:
        step_count(7.0, SimulationSettings())
    assert err.value.field == "duration"
    assert err.value.reason.startswith("7001 control steps (7 s at dt = 0.001 s) need about ")
    assert err.value.reason.endswith("GB available: use a larger dt or a shorter duration")


def _slider_speeds(robot, s: SimulationSettings, duration: float) -> np.ndarray:
    """|v_ref| of the six sliders along the settings' path (n + 1, 6) [m/s]."""
    spec = desired_path(robot, s.trajectory, s.speed_scale, s.amplitude_scale)
    t = np.arange(int(round(duration / s.dt)) + 1) * s.dt
    return np.abs(KaneModel(robot).slider_motion(*spec.evaluate(t))[1])


def test_a_path_faster_than_the_motors_names_sliders_time_and_limit(robot, monkeypatch):
    """A too fast path names the sliders over the limit, the instant and the limit.

    With the limit at the second-fastest slider's speed at the path's fastest instant, only the
    fastest slider is named (one at the limit is not faster than it).
    """
    s = SimulationSettings(controller="force-pi", duration=3.0)
    speed = _slider_speeds(robot, s, 3.0)  # fastest at t = 2.471 s: slider 3, then 2
    k = int(np.argmax(speed.max(axis=1)))  # the row of the fastest slider
    limit = float(np.sort(speed[k])[-2])
    monkeypatch.setattr(scenario_module, "max_slider_speed", lambda r: limit)
    legs = [j + 1 for j in range(6) if speed[k, j] > limit]
    assert 0 < k < speed.shape[0] - 1 and 0 < len(legs) < 6  # a case that tells them apart
    with pytest.raises(SettingError) as err:
        build_scenario(robot, s)
    assert err.value.field == "speed_scale"
    assert err.value.reason == (f"1 makes slider(s) {legs} of trajectory 'reference' reach "
                                f"{speed[k].max():.3f} m/s at t = {k * 1e-3:.4f} s, faster "
                                f"than the limit {limit:.3f} m/s")


def test_a_path_exactly_at_the_speed_limit_is_allowed(robot, monkeypatch):
    """The limit is a maximum: a top speed equal to it is not "faster than the limit"."""
    s = SimulationSettings(controller="force-pi", duration=0.5)
    top = float(_slider_speeds(robot, s, 0.5).max())
    monkeypatch.setattr(scenario_module, "max_slider_speed", lambda r: top)
    build_scenario(robot, s)
    monkeypatch.setattr(scenario_module, "max_slider_speed", lambda r: np.nextafter(top, 0))
    with pytest.raises(SettingError, match="faster than the limit"):
        build_scenario(robot, s)


def test_an_unstable_servo_is_refused_naming_the_axis_mass(robot):
    """An unstable servo (K_p = 1e5 1/s) is refused, naming the axis mass it was judged on.

    That mass is the reflected rotor inertia + the slider + one sixth of the moving mass.
    """
    p = robot.params
    fast = Robot.from_params(dataclasses.replace(
        p, controller=dataclasses.replace(p.controller, position_kp=1e5)))
    mass = p.motor.reflected_inertia + p.inertia.slider_mass + robot.total_mass / 6.0
    with pytest.raises(DivergenceError) as err:
        build_scenario(fast, SimulationSettings(duration=0.1))
    assert f"for a {mass:.1f} kg axis (t = 0 s, before the run)" in str(err.value)
    assert err.value.time == 0.0


def test_a_feedback_model_that_cannot_be_called_is_refused(robot):
    """A fuzzy-PI feedback that is neither callable nor has predict(): the whole message."""
    with pytest.raises(InputError) as err:
        build_scenario(robot, SimulationSettings(duration=0.1), 42.0)
    assert str(err.value) == ("branch6_model must be callable (pose (5,) -> F6 [N]) or have a "
                              "predict method")


def test_the_plant_carries_the_settings_friction(robot):
    """Friction settings reach the plant, and change the screw forces of the run."""
    base = dict(controller="force-pi", duration=0.2)
    rough = build_scenario(robot, SimulationSettings(friction_viscous=300.0,
                                                     friction_coulomb=30.0,
                                                     friction_speed=2e-3, **base))
    smooth = build_scenario(robot, SimulationSettings(**base))
    assert rough.plant.friction == SliderFriction(300.0, 30.0, 2e-3)
    assert smooth.plant.friction is None
    diff = np.abs(python.run(rough).forces - python.run(smooth).forces).max()
    assert diff > 1.0  # [N]
