"""The branch-6 signals build_scenario prepares, against the settings that ask for them.

The engine-agreement tests run one scenario through both engines, so a wrong signal there would
be wrong in both alike. Here each signal is checked against its definition: the force-PI's
initial integral, the delay's sample count and initial value, the preview's index shift, the
inertia feed-forward (against a second difference of the slider path), the sensor noise's
statistics, the excitation's first sample, which signal is fed back, the Smith offset, the
plant's first pose, the amplitude scale, and the refusals of a bad plant robot or servo.
"""

import dataclasses

import numpy as np
import pytest

from pusupu.controllers.servo import closed_loop_poles
from pusupu.description.kinematics import middle_pose
from pusupu.description.robot import Robot
from pusupu.errors import DivergenceError, InputError
from pusupu.simulation import SimulationSettings, build_scenario

DT = 1e-3  # [s], the default step


def _b6(robot, **settings):
    sc = build_scenario(robot, SimulationSettings(**{"controller": "force-pi",
                                                     "duration": 0.6, **settings}))
    return sc, sc.branch6


@pytest.mark.parametrize(("entry", "integral"), [("current", "F0"), ("feedforward", 0.0)])
def test_force_pi_starts_from_the_static_force_only_at_the_current_entry(robot, entry,
                                                                         integral):
    """With the current entry the PI's integral starts at F6(0) (the command is all PI)."""
    sc, b6 = _b6(robot, force_entry=entry)
    expected = sc.initial_forces[5] if integral == "F0" else 0.0
    assert b6.law.initial_integral == expected
    assert sc.initial_forces[5] > 100.0  # [N]: a case that tells the two apart


def test_delay_rounds_to_the_nearest_sample_half_up_and_starts_held(robot):
    """10.5 ms at dt = 1 ms is 11 samples; "hold" starts the line at F6(0), "zero" at 0."""
    sc, b6 = _b6(robot, delay=0.0105)
    assert b6.delay.samples == 11 and b6.delay.initial == sc.initial_forces[5]
    _, zero = _b6(robot, delay=0.0105, delay_initial="zero")
    assert zero.delay.initial == 0.0
    assert _b6(robot)[1].delay is None  # no delay: no line at all


def _theory6(sc, k):
    return sc.forces_theory[np.minimum(k, sc.n_steps), 5]


@pytest.mark.parametrize(("smith", "shift"), [(False, 100), (True, 110)])
def test_preview_shifts_the_planned_force_by_the_modelled_delay(robot, smith, shift):
    """Preview shifts the feed-forward by the modelled delay, the reference only with Smith.

    A 0.1 s delay: F6* 100 samples ahead (110 with a Smith model of delay ratio 1.1), clamped
    at the end of the path.
    """
    sc, b6 = _b6(robot, delay=0.1, delay_preview=True, smith=smith, smith_delay_ratio=1.1)
    k = np.arange(sc.n_steps + 1)
    np.testing.assert_array_equal(b6.feedforward, _theory6(sc, k + shift))
    np.testing.assert_array_equal(b6.reference, _theory6(sc, k + shift if smith else k))
    np.testing.assert_array_equal(b6.inertia, 0.0)


def test_without_preview_the_reference_is_fed_forward(robot):
    """No preview: no separate feed-forward (the PI feeds its reference forward), F6* now."""
    sc, b6 = _b6(robot, delay=0.1)
    assert b6.feedforward is None
    np.testing.assert_array_equal(b6.reference, sc.forces_theory[:, 5])


def _slider6_acceleration(sc):
    """Second difference of slider 6's desired position [m/s^2] (interior samples)."""
    s6 = sc.slider_ref_all[:, 5]
    return (s6[2:] - 2 * s6[1:-1] + s6[:-2]) / sc.dt ** 2


@pytest.mark.parametrize("preview", [False, True])
def test_inertia_feedforward_is_the_rotor_inertia_times_slider_6s_acceleration(robot,
                                                                               preview):
    """J (2 pi / lead)^2 a6, added after the PI, or inside the previewed feed-forward."""
    sc, b6 = _b6(robot, inertia_feedforward=True, delay=0.05 if preview else 0.0,
                 delay_preview=preview, duration=2.0)
    inertia = robot.params.motor.reflected_inertia * _slider6_acceleration(sc)  # k = 1..n-1
    if preview:  # feed-forward[k] = F6*[k + 50] + inertia[k + 50], for k + 50 in 1..n-1
        k = np.arange(sc.n_steps - 50)
        got = b6.feedforward[k] - sc.forces_theory[k + 50, 5]
        expected = inertia[k + 49]
    else:
        got, expected = b6.inertia[1:-1], inertia
    scale = np.abs(expected).max()
    assert scale > 0.1  # [N]
    assert np.abs(got - expected).max() < 1e-3 * scale


def test_sensor_noise_is_a_seeded_zero_mean_normal_draw(robot):
    """The noise of force_noise = sigma has zero mean and std sigma, and is the seed's draw.

    Statistics to sampling error; also for a sigma below 1 N; none without it.
    """
    n = 4001
    b6 = _b6(robot, force_noise=2.0, seed=5, duration=4.0)[1]
    assert b6.noise.shape == (n,)
    assert abs(b6.noise.mean()) < 4 * 2.0 / np.sqrt(n)
    assert b6.noise.std() == pytest.approx(2.0, rel=0.05)
    np.testing.assert_array_equal(_b6(robot, force_noise=2.0, seed=5, duration=4.0)[1].noise,
                                  b6.noise)
    assert not np.array_equal(_b6(robot, force_noise=2.0, seed=6, duration=4.0)[1].noise,
                              b6.noise)
    assert _b6(robot, force_noise=0.5, seed=5)[1].noise.std() == pytest.approx(0.5, rel=0.15)
    np.testing.assert_array_equal(_b6(robot)[1].noise, 0.0)


@pytest.mark.parametrize("start", [0.2, 0.2 + 1e-12])
def test_excitation_starts_at_the_first_sample_at_or_after_its_time(robot, start):
    """A step excitation at 0.2 s (or 1e-12 s later: float noise) is on from sample 200."""
    b6 = _b6(robot, excitation6=(start, 20.0))[1]
    assert b6.excitation[199] == 0.0 and b6.excitation[200] == 20.0
    np.testing.assert_array_equal(b6.excitation[200:], 20.0)


@pytest.mark.parametrize(("settings", "feedback"), [
    ({"controller": "fuzzy-pi"}, "model"),
    ({"controller": "fuzzy-pi", "reading": "model-reference"}, "measured"),
    ({"controller": "force-pi"}, "measured"),
])
def test_the_model_is_fed_back_only_in_the_papers_literal_reading(robot, settings, feedback):
    """Fig. 4 read literally (model-feedback, the default) feeds the model back.

    Otherwise (reading model-reference, or no model) the sensor's reading is the feedback.
    """
    assert _b6(robot, **settings)[1].feedback == feedback


def test_smith_offset_is_the_static_force(robot):
    """The Smith predictor's model works about F6(0): its offset; none without Smith."""
    sc, b6 = _b6(robot, delay=0.1, smith=True)
    assert b6.offset == sc.initial_forces[5]
    assert _b6(robot, delay=0.1)[1].offset == 0.0


def test_the_plant_starts_at_the_first_desired_pose(robot):
    """The plant's initial configuration is the desired pose at t = 0 (not at t = dt)."""
    sc, _ = _b6(robot)
    pose0 = middle_pose(sc.plant.q0[sc.plant.middle_q])
    assert np.abs(pose0 - sc.pose_desired[0]).max() < 1e-13
    assert np.abs(sc.pose_desired[1] - sc.pose_desired[0]).max() > 1e-12  # tells them apart


def test_amplitude_scale_scales_the_excursion_about_home(robot):
    """amplitude_scale = 1.5: every desired pose is 1.5 times as far from home."""
    home = np.asarray(robot.home_pose)
    one, _ = _b6(robot, trajectory="validation")
    big, _ = _b6(robot, trajectory="validation", amplitude_scale=1.5)
    np.testing.assert_allclose(big.pose_desired - home, 1.5 * (one.pose_desired - home),
                               rtol=1e-12, atol=1e-15)


def test_a_plant_robot_that_is_no_robot_is_named(robot):
    """The plant_robot argument is checked like robot: its name and the type given."""
    with pytest.raises(InputError) as err:
        build_scenario(robot, SimulationSettings(duration=0.1), plant_robot="heavy")
    assert str(err.value) == "plant_robot: expected a pusupu Robot (load_robot()), got str"


def test_a_plant_robot_of_another_geometry_is_its_own_plant(robot):
    """A plant of another geometry is built from it, sliders 1-5 at the model's references."""
    p = robot.params
    other = Robot.from_params(dataclasses.replace(
        p, geometry=dataclasses.replace(p.geometry, link_length=1.01 * p.geometry.link_length)))
    sc = build_scenario(robot, SimulationSettings(duration=0.1), plant_robot=other)
    assert sc.plant.model.robot is other
    assert np.max(np.abs(sc.plant.q0[sc.plant.slider_q[:5]] - sc.slider_ref[0])) < 1e-11
    assert sc.plant.model.closure_residuals(sc.plant.q0).max_norms()[0] < 1e-12


@pytest.mark.parametrize("change", [{"position_kp": 0.0}, {"speed_tv": -5.0}])
def test_a_servo_with_a_pole_at_zero_or_right_of_it_is_refused(robot, change):
    """A pole at 0 (K_p = 0: no position feedback) or at +0.2 rad/s (T_v = -5 s) is refused.

    The message names the rightmost pole.
    """
    p = robot.params
    gains = dataclasses.replace(p.controller, **change)
    bad = Robot.from_params(dataclasses.replace(p, controller=gains))
    mass = p.motor.reflected_inertia + p.inertia.slider_mass + robot.total_mass / 6.0
    poles = closed_loop_poles(p.motor, gains, mass)
    worst = poles[np.argmax(poles.real)]
    assert 0.0 <= worst.real < 1.0
    with pytest.raises(DivergenceError) as err:
        build_scenario(bad, SimulationSettings(duration=0.1))
    assert f"closed-loop pole {worst:.4g} rad/s" in str(err.value)
