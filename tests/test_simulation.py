"""Closed-loop simulation on the Pinocchio plant: equilibrium, tracking, convergence, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu.description.robot import Robot
from pusupu.errors import DivergenceError, InputError
from pusupu.simulation import SimulationResult, SimulationSettings, run_metrics, simulate

#: Relative change allowed when halving the step (the issue's bound).
DT_CONVERGENCE = 0.01


@pytest.fixture(scope="module")
def runs(robot):
    """The 7 s scenario with both controllers (shared by several tests)."""
    return {c: simulate(robot, SimulationSettings(controller=c)) for c in ("force-pi", "fuzzy-pi")}


def test_starts_in_equilibrium(robot):
    """At t = 0 the plant is at rest holding its weight: actual forces equal the theory."""
    res = simulate(robot, SimulationSettings(controller="feedforward", duration=0.1))
    assert np.allclose(res.forces_actual[0], res.forces_theory[0], atol=1e-9)
    # The minimum-jerk start is gentle: 0.1 s in, the forces are still within 0.1 N.
    assert np.abs(res.forces_actual - res.forces_theory).max() < 0.1


def test_both_controllers_complete_the_scenario(runs):
    """Both variants run the 7 s scenario without divergence, loops closed to < 1e-6 m."""
    for res in runs.values():
        m = run_metrics(res)
        assert res.completed and res.t[-1] == pytest.approx(7.0)
        assert m.max_closure_residual < 1e-6
        assert np.all(np.isfinite(res.forces_actual))


def test_following_error_is_v_over_kp(robot, runs):
    """Without speed feed-forward the slider error is the P loop's v / K_p (paper Fig. 12b)."""
    res = runs["force-pi"]
    v = np.abs(np.gradient(res.slider_ref[:, :5], res.t, axis=0)).max()
    expected = v / robot.params.controller.position_kp
    assert run_metrics(res).max_position_error == pytest.approx(expected, rel=0.05)


def test_ideal_feedforward_forces_equal_theory(robot):
    """With tracking made exact (speed and inertia feed-forward), forces equal the theory."""
    res = simulate(robot, SimulationSettings(controller="feedforward", speed_feedforward=True,
                                             inertia_feedforward=True))
    m = run_metrics(res)
    assert m.max_position_error < 2e-5
    # What remains (~1 %) is branch 6's current loop lagging its back-EMF (docs/simulation.md).
    assert np.abs(res.forces_actual - res.forces_theory).max() < 0.02 * np.abs(
        res.forces_theory).max()
    loose = run_metrics(simulate(robot, SimulationSettings(controller="feedforward")))
    assert np.all(m.E < loose.E)  # the remaining error follows the servo error


def test_halving_dt_changes_errors_below_one_percent(robot, runs):
    """Halving the 1 ms step changes every branch's E and the position error by < 1 %."""
    coarse = run_metrics(runs["force-pi"])
    fine = run_metrics(simulate(robot, SimulationSettings(controller="force-pi", dt=5e-4)))
    assert np.all(np.abs(coarse.E - fine.E) < DT_CONVERGENCE * fine.E)
    assert abs(coarse.max_position_error - fine.max_position_error) < (
        DT_CONVERGENCE * fine.max_position_error)


def test_zero_delay_is_bit_identical(robot):
    """A zero delay reproduces the undelayed run bit for bit."""
    a = simulate(robot, SimulationSettings(controller="force-pi", duration=0.5))
    b = simulate(robot, SimulationSettings(controller="force-pi", duration=0.5, delay=0.0))
    assert np.array_equal(a.forces_actual, b.forces_actual)
    assert np.array_equal(a.sliders, b.sliders)


def test_save_load_is_lossless(runs, tmp_path):
    """A result saved to .npz loads back with identical arrays and settings."""
    res = runs["fuzzy-pi"]
    back = SimulationResult.load(res.save(tmp_path / "run.npz"))
    for f in dataclasses.fields(SimulationResult):
        a, b = getattr(res, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b), f.name
        else:
            assert a == b, f.name


def test_gains_beyond_the_stability_limit_are_refused(robot):
    """A position gain past the servo's stability limit is reported before the run."""
    ctl = dataclasses.replace(robot.params.controller, position_kp=5.0e4)
    bad = Robot.from_params(dataclasses.replace(robot.params, controller=ctl))
    with pytest.raises(DivergenceError, match="unstable: closed-loop pole") as info:
        simulate(bad, SimulationSettings(controller="force-pi", duration=0.1))
    assert info.value.time == 0.0 and info.value.quantity == "servo closed-loop poles"


def test_unstable_gains_report_divergence(robot):
    """A force PI with the wrong sign diverges in the run; the error names time and quantity."""
    ctl = dataclasses.replace(robot.params.controller, force_ki=-50.0)
    bad = Robot.from_params(dataclasses.replace(robot.params, controller=ctl))
    with pytest.raises(DivergenceError) as info:
        simulate(bad, SimulationSettings(controller="force-pi", duration=2.0))
    err = info.value
    assert 0 < err.time < 2.0 and err.quantity
    assert f"{err.time:.4f}" in str(err)
    assert isinstance(err.partial, SimulationResult) and not err.partial.completed
    assert err.partial.t.size >= 1 and err.partial.error


@pytest.mark.parametrize("kwargs, field", [
    ({"controller": "pid"}, "controller"),
    ({"dt": -1e-3}, "dt"),
    ({"record_dt": 0.0033}, "record_dt"),
    ({"delay": -0.1}, "delay"),
    ({"smith": True}, "delay"),
    ({"force_entry": "voltage"}, "force_entry"),
    ({"trajectory": "circle"}, "trajectory"),
])
def test_invalid_settings(kwargs, field):
    """Invalid options raise InputError naming the option."""
    with pytest.raises(InputError, match=field):
        SimulationSettings(**kwargs)


def test_load_rejects_other_files(tmp_path):
    """Loading a file that is not a pusupu result names the file and the problem."""
    p = tmp_path / "x.npz"
    np.savez(p, t=np.zeros(3))
    with pytest.raises(InputError, match="not a pusupu simulation result"):
        SimulationResult.load(p)
    with pytest.raises(InputError, match="missing.npz"):
        SimulationResult.load(tmp_path / "missing.npz")


def test_plant_model_mismatch(robot):
    """A heavier plant than the model changes the forces; another geometry runs as the plant."""
    heavier = Robot.from_params(dataclasses.replace(robot.params, inertia=dataclasses.replace(
        robot.params.inertia, platform_mass=1.2 * robot.params.inertia.platform_mass)))
    s = SimulationSettings(controller="force-pi", duration=0.5)
    same = simulate(robot, s)
    off = simulate(robot, s, plant_robot=heavier)
    # The theory is the model's, the measured forces carry the extra 6.5 kg of platform.
    assert np.array_equal(off.forces_theory, same.forces_theory)
    assert np.sum(off.forces_actual[-1]) > np.sum(same.forces_actual[-1]) + 40.0
    moved = Robot.from_params(dataclasses.replace(robot.params, geometry=dataclasses.replace(
        robot.params.geometry, rail_radius=0.36)))
    run = simulate(robot, s, plant_robot=moved)  # the plant assembled from its own geometry
    assert run.completed and np.array_equal(run.forces_theory, same.forces_theory)
    assert np.max(np.abs(run.sliders[0, :5] - run.slider_ref[0, :5])) < 1e-11
