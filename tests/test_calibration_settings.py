"""The settings the calibration study's hypotheses add (issue 30), and the settings file.

* ``sensor_gain``: the reading is gain x force + noise + bias, by hand.
* ``plant_link_mass_scale`` / ``plant_platform_mass_scale``: the plant only is heavier; at rest
  on the ``hold`` path the sliders carry the extra weight (the sum of the six vertical force
  components rises by the extra weight), while the theory forces stay the model's.
* ``force_gain_scale``: the same run as the robot with both force gains scaled by hand.
* H1b's ``theory_*`` settings: F* moved by the slider weight of Kane's model with a massless
  slider at rest, by the rotor inertia times the sliders' accelerations (the reflected inertia
  from the motor's J and lead), and by c n; the plant's branches 1-5 do not notice F*, branch 6
  tracks the moved reference.
* ``--settings FILE``: a file written from settings reads back as the same settings; flags given
  override it; a bad file is a named error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu import load_robot
from pusupu.actuators import ForceSensor, SensorSpec
from pusupu.cli import main
from pusupu.description.robot import Robot
from pusupu.errors import SettingError
from pusupu.simulation import SimulationSettings, simulate
from pusupu.simulation.settings_file import (
    merge_settings,
    read_settings_file,
    settings_toml,
    write_settings_file,
)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.mark.parametrize("gain", [0.5, 1.25, 388.0])
def test_sensor_gain_scales_the_force_before_noise_and_bias(gain):
    sensor = ForceSensor(SensorSpec.from_bandwidth(0.0, 1e-3, bias=2.0, gain=gain), 0.0)
    assert sensor.read(10.0, 0.25) == gain * 10.0 + 0.25 + 2.0


def test_a_gain_of_zero_is_refused_by_name():
    with pytest.raises(SettingError, match="sensor_gain"):
        SimulationSettings(sensor_gain=0.0)


def test_a_heavier_plant_carries_its_extra_weight_on_the_sliders(robot):
    """At rest on the hold path: the slider forces rise by the extra weight in sum."""
    base = SimulationSettings(controller="force-pi", trajectory="hold", duration=0.5)
    nominal = simulate(robot, base)
    heavy = simulate(robot, dataclasses.replace(base, plant_platform_mass_scale=1.5))
    # Theory (the model's) is unchanged; the plant's forces are not.
    np.testing.assert_array_equal(heavy.forces_theory, nominal.forces_theory)
    extra = 0.5 * robot.params.inertia.platform_mass * robot.params.inertia.gravity
    rise = heavy.forces_actual[-1] - nominal.forces_actual[-1]
    # Sliders move vertically (the rails are vertical): the force sum is the vertical load.
    assert rise.sum() == pytest.approx(extra, rel=2e-3)


def test_force_gain_scale_is_the_robot_with_both_gains_scaled(robot):
    c = robot.params.controller
    scaled = Robot.from_params(dataclasses.replace(
        robot.params, controller=dataclasses.replace(c, force_kp=3 * c.force_kp,
                                                     force_ki=3 * c.force_ki)))
    s = SimulationSettings(controller="force-pi", duration=0.5, sensor_bias=5.0)
    a = simulate(robot, dataclasses.replace(s, force_gain_scale=3.0))
    b = simulate(scaled, s)
    np.testing.assert_array_equal(a.forces_actual, b.forces_actual)
    assert not np.array_equal(a.forces_actual, simulate(robot, s).forces_actual)


def test_a_settings_file_reads_back_as_the_same_settings(tmp_path):
    s = SimulationSettings(controller="force-pi", sensor_bias=42.5, sensor_gain=1.1,
                           speed_scale=1.3, assembly_error=(3e-4, 2), dt=5e-4, duration=2.0,
                           excitation6=(0.1, -3.0), delay=0.2, smith=True,
                           friction_viscous=1.0 / 3.0)
    path = write_settings_file(s, tmp_path / "row.toml", comment="best fit\nof H1")
    values = read_settings_file(path)
    assert SimulationSettings(**values) == s
    changed = read_settings_file(write_settings_file(s, tmp_path / "c.toml", only_changed=True))
    assert SimulationSettings(**changed) == s
    assert "dt" in changed and "record_dt" not in changed
    assert path.read_text(encoding="utf-8").splitlines()[:3] == [
        "# pusupu settings file", "# best fit", "# of H1"]
    assert settings_toml(s, "x").splitlines()[:2] == ["# pusupu settings file", "# x"]


def test_flags_given_override_the_file_and_the_rest_comes_from_it():
    merged = merge_settings({"sensor_bias": 7.0, "dt": 5e-4},
                            {"sensor_bias": 0.0, "dt": 1e-3, "seed": 0}, given={"dt"})
    assert (merged.sensor_bias, merged.dt) == (7.0, 1e-3)
    with pytest.raises(SettingError, match=r"sets \['controller'\], which 'pusupu compare'"):
        merge_settings({"controller": "force-pi"}, {}, (), {"controller": "fuzzy-pi"},
                       "compare")


@pytest.mark.parametrize("text, match", [
    ("sensor_bais = 5.0\n", "unknown setting 'sensor_bais' .did you mean 'sensor_bias'"),
    ("dt = -1\n", "setting 'dt': expected a number > 0"),
    ("dt = \n", "not valid TOML"),
    ("[dt]\nvalue = 1e-3\n", "setting 'dt': expected a value, got a table"),
    ("sensor_bias = 1.0\nsensor-bias = 2.0\n", "given twice"),
])
def test_a_bad_settings_file_is_a_named_error(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SettingError, match=match) as info:
        read_settings_file(path)
    assert str(path) in str(info.value)


def test_compare_and_simulate_read_the_file_and_flags_win(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("sensor_bias = 20.0\nduration = 0.3\nseed = 4\n", encoding="utf-8")
    assert main(["compare", "--settings", str(path), "--json", "--no-progress"]) == 0
    from_file = capsys.readouterr().out
    assert main(["compare", "--settings", str(path), "--sensor-bias", "0", "--json",
                 "--no-progress"]) == 0
    overridden = capsys.readouterr().out
    assert main(["compare", "--sensor-bias", "20", "--duration", "0.3", "--seed", "4",
                 "--json", "--no-progress"]) == 0
    by_flags = capsys.readouterr().out
    assert main(["compare", "--duration", "0.3", "--seed", "4", "--json",
                 "--no-progress"]) == 0
    plain = capsys.readouterr().out
    import json

    e = [json.loads(x)["table1"]["E_P"] for x in (from_file, overridden, by_flags, plain)]
    assert e[0] == e[2] and e[1] == e[3] and e[0] != e[3]
    assert main(["simulate", "--settings", str(path), "--controller", "force-pi", "--json",
                 "--no-progress"]) == 0
    assert "E" in json.loads(capsys.readouterr().out)


def _kane_static(robot: Robot, pose: np.ndarray) -> np.ndarray:
    from pusupu.dynamics import KaneModel

    zero = np.zeros(5)
    return KaneModel(robot).inverse_dynamics(pose, zero, zero).forces


def test_the_slider_weight_share_is_kane_with_lighter_sliders(robot):
    """At rest, F* without the slider weight is Kane's model of sliders with no mass."""
    base = SimulationSettings(controller="force-pi", trajectory="hold", duration=0.05)
    booked = simulate(robot, dataclasses.replace(base, theory_slider_weight_share=1.0))
    p = robot.params
    light = Robot.from_params(dataclasses.replace(
        p, inertia=dataclasses.replace(p.inertia, slider_mass=0.0)))
    np.testing.assert_allclose(booked.forces_theory[0],
                               _kane_static(light, booked.pose_desired[0]).reshape(6), atol=1e-9)


def test_the_rotor_share_adds_the_reflected_inertia_times_the_slider_acceleration(robot):
    base = SimulationSettings(controller="force-pi", duration=1.0)
    nominal = simulate(robot, base)
    booked = simulate(robot, dataclasses.replace(base, theory_rotor_share=0.5))
    m = robot.params.motor
    reflected = m.rotor_inertia * (2.0 * np.pi / m.screw_lead) ** 2
    t, s = nominal.t, nominal.slider_ref
    acc = np.gradient(np.gradient(s, t, axis=0), t, axis=0)
    got = booked.forces_theory - nominal.forces_theory
    inner = slice(5, -5)  # the finite differences' ends are one-sided
    np.testing.assert_allclose(got[inner], 0.5 * reflected * acc[inner],
                               atol=2e-3 * np.abs(got).max())


def test_an_internal_offset_moves_f_star_along_n_only(robot):
    """F* + c n: the platform wrench J^T F* is unchanged; branch 6 tracks the new reference."""
    base = SimulationSettings(controller="force-pi", trajectory="hold", duration=2.0)
    nominal = simulate(robot, base)
    booked = simulate(robot, dataclasses.replace(base, theory_internal_force=20.0))
    step = booked.forces_theory - nominal.forces_theory
    np.testing.assert_allclose(np.linalg.norm(step, axis=1), 20.0, rtol=1e-12)
    J = robot.jacobian(nominal.pose_desired[0])  # slider rates per task rate: J^T F the wrench
    np.testing.assert_allclose(J.T @ step[0], 0.0, atol=1e-9)
    # The force loop follows the moved reference: branch 6's force at the end near F*6.
    assert abs(booked.forces_actual[-1, 5] - booked.forces_theory[-1, 5]) < 0.1 * abs(step[0, 5])
    assert abs(nominal.forces_actual[-1, 5] - booked.forces_actual[-1, 5]) > 0.5 * abs(step[0, 5])
