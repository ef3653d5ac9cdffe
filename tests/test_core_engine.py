"""The compiled closed-loop engine equals the Python reference engine on the same scenario.

Both engines run one :class:`~pusupu.simulation.Scenario` (built once), so any difference is the
engines' own arithmetic. Why the tolerances hold (docs/core.md):

* the C++ loop performs python.py's operations in the same order on the same numbers and calls
  the same libpinocchio ``constraintDynamics``; what differs is how a few sums are associated
  (numpy's BLAS dot/gemv with FMA and SIMD partial sums against a plain C++ loop in the actuator
  matrices and the T–S dot product): a few ulp per step;
* the closed loop is stable, so those ulp do not grow: measured worst over these cases and the
  full 7 s scenario of both controllers (2026-12-15) 1.5e-12 relative on the screw forces and
  1.4e-12 on the currents (the screw force differences velocities:
  F = F_em - J (2 pi / lead)^2 (v+ - v) / dt), 5.2e-14 on the command, 1.2e-15 on poses and
  6.5e-16 on sliders. ``REL_TOL`` = 1e-9 leaves three orders of magnitude;
* the closure gap is itself round-off (~1e-10 m, a difference of ~0.3 m positions whose ulp is
  5.6e-17 m): it is compared absolutely, to ``CLOSURE_ATOL`` = 1e-13 m (measured 2.0e-16 m);
* the internal-force command lambda (``command6`` of controller ``internal-force``) is the PI of
  n . F, the internal component of ~200 N screw forces: on the nominal plant over 0.6 s it
  stays at 0.02 N, so the forces' round-off (~3e-10 N) is 1.4e-8 of its own largest value. It
  is compared at REL_TOL of the forces' scale (``FORCE_SCALED``); with an assembly error
  (lambda ~1.3 kN) it meets REL_TOL of its own (measured 2.3e-13);
* drive saturation is counted exactly: the steps on a limit and the first time per drive;
* on the minimal-coordinate plant (``plant="minimal"``, issue 28) both engines step on the same
  compiled Kane terms, but numpy's BLAS/LAPACK form J^T A J and solve the 5x5 system where the
  C++ loops, and the Python plant reports the pose x where the C++ engine reads it back from
  the middle branch's joints (middle_pose, 1 ulp): the same few-ulp-per-step differences, held
  by the same stable loop, so the same ``REL_TOL``;
* the delay in the measurement channel, the filtered predictor and the recorded y_fb, y-hat
  (issue 28) add operations, not new sums: the same ``REL_TOL`` (measured worst 3.5e-12, the
  predictor's y-hat, docs/core.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from plant_robots import weak_misfit

from pusupu.description.robot import Robot
from pusupu.errors import CoreUnavailableError, DivergenceError, InputError
from pusupu.force_data import training_data
from pusupu.identification import TSFuzzyModel
from pusupu.identification.rule_base import DENSE_LOOKUP_MAX, RuleBase
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines import core, python

#: Relative agreement of every recorded signal (relative to the signal's largest |value|).
REL_TOL = 1e-9
#: Absolute agreement of the loop-closure gap [m] (a round-off-level signal).
CLOSURE_ATOL = 1e-13
#: Signals compared relatively.
SIGNALS = ("t", "pose", "sliders", "forces", "command6", "currents")
#: A 0.3 mm assembly error (seed 1), the issue-27 plant of the all-position controllers.
ERROR = (0.3e-3, 1)
#: A platform wrench [N at O_B, N m about O_B, frame A].
WRENCH = (20.0, -10.0, -50.0, 2.0, -1.0, 3.0)


def _heavy(robot: Robot) -> Robot:
    p = robot.params
    inertia = dataclasses.replace(p.inertia, platform_mass=1.2 * p.inertia.platform_mass)
    return Robot.from_params(dataclasses.replace(p, inertia=inertia))


def _assert_same(a, b, command_scale: float = 0.0):
    assert a.t.shape == b.t.shape, (a.t.shape, b.t.shape)
    for name in SIGNALS:
        x, y = getattr(a, name), getattr(b, name)
        scale = max(float(np.abs(x).max()), 1e-300)
        if name == "command6":
            scale = max(scale, command_scale)
        assert np.abs(x - y).max() <= REL_TOL * scale, name
    assert np.array_equal(a.saturated_steps, b.saturated_steps)
    assert np.array_equal(a.first_saturation, b.first_saturation)
    assert np.abs(a.closure - b.closure).max() <= CLOSURE_ATOL
    assert (a.clamped_steps, a.uncovered_steps) == (b.clamped_steps, b.uncovered_steps)
    assert a.max_excess.shape == b.max_excess.shape
    assert np.allclose(a.max_excess, b.max_excess, rtol=REL_TOL, atol=1e-15)
    if a.divergence is None or b.divergence is None:
        assert a.divergence is None and b.divergence is None, (a.divergence, b.divergence)
    else:
        da, db = a.divergence, b.divergence
        assert (da.time, da.kind, da.branch, da.detail) == (db.time, db.kind, db.branch,
                                                            db.detail)
        assert np.isnan(da.value) == np.isnan(db.value)
        tol = CLOSURE_ATOL if da.kind == "closure_residual" else REL_TOL * abs(da.value)
        assert np.isnan(da.value) or abs(da.value - db.value) <= tol


def _both(robot, settings, model=None, plant_robot=None, force_scaled=False):
    sc = build_scenario(robot, settings, model, plant_robot=plant_robot)
    a, b = python.run(sc), core.run(sc)
    _assert_same(a, b, float(np.abs(a.forces).max()) if force_scaled else 0.0)
    return a, b


CASES = {
    "fuzzy-pi": dict(controller="fuzzy-pi"),
    "force-pi": dict(controller="force-pi"),
    "feedforward": dict(controller="feedforward"),
    "force-pi current entry": dict(controller="force-pi", force_entry="current"),
    "fuzzy-pi current entry": dict(controller="fuzzy-pi", force_entry="current"),
    "delay, hold": dict(controller="fuzzy-pi", delay=0.2),
    "delay, zero": dict(controller="force-pi", delay=0.2, delay_initial="zero"),
    "smith, delay and gain mismatch": dict(controller="fuzzy-pi", delay=0.2, smith=True,
                                           smith_delay_ratio=1.1, smith_gain_ratio=0.9),
    "smith, preview": dict(controller="force-pi", delay=0.2, smith=True, delay_preview=True),
    "preview, inertia ff": dict(controller="fuzzy-pi", delay=0.1, delay_preview=True,
                                inertia_feedforward=True),
    "sensor noise": dict(controller="force-pi", force_noise=5.0, seed=3),
    "dt 0.5 ms": dict(controller="fuzzy-pi", dt=5e-4),
    "excitation, speed ff": dict(controller="feedforward", excitation6=(0.2, 20.0),
                                 speed_feedforward=True),
    # Issue 16: plant and sensor realism, the readings of Fig. 4, scaled paths.
    "slider friction": dict(controller="force-pi", friction_viscous=300.0,
                            friction_coulomb=30.0, friction_speed=2e-3),
    "sensor low-pass, bias, quantum, noise": dict(controller="force-pi", sensor_bandwidth=20.0,
                                                  sensor_bias=5.0, sensor_quantum=0.5,
                                                  force_noise=2.0, seed=7),
    "reading (b)": dict(controller="fuzzy-pi", reading="model-reference", sensor_bias=3.0,
                        sensor_bandwidth=50.0),
    "reading (b) without feed-forward": dict(controller="fuzzy-pi", reading="model-reference",
                                             force_entry="current"),
    "reading (b), smith": dict(controller="fuzzy-pi", reading="model-reference", delay=0.2,
                               smith=True, friction_coulomb=10.0),
    "speed and amplitude scale": dict(controller="fuzzy-pi", speed_scale=3.0,
                                      amplitude_scale=1.5, friction_viscous=100.0),
    # Issue 27: the all-position controllers, drive saturation, compliance, platform loads.
    "position": dict(controller="position"),
    "position, assembly error": dict(controller="position", assembly_error=ERROR),
    "internal-force": dict(controller="internal-force"),
    "internal-force, assembly error": dict(controller="internal-force", assembly_error=ERROR),
    "saturation, position": dict(controller="position", saturation=True),
    "saturation, internal-force": dict(controller="internal-force", saturation=True),
    "saturation, force-pi, excitation": dict(controller="force-pi", saturation=True,
                                             excitation6=(0.2, 300.0)),
    "saturation, compliance, friction": dict(controller="position", saturation=True,
                                             compliance=True, friction_coulomb=10.0),
    "compliance": dict(controller="force-pi", compliance=True),
    "compliance, fuzzy-pi, friction": dict(controller="fuzzy-pi", compliance=True,
                                           friction_viscous=100.0),
    "compliance, internal-force, assembly error": dict(controller="internal-force",
                                                       compliance=True, assembly_error=ERROR),
    "wrench": dict(controller="force-pi", wrench=WRENCH),
    "wrench, fuzzy-pi, friction": dict(controller="fuzzy-pi", wrench=WRENCH,
                                       friction_viscous=100.0),
    "tool mass": dict(controller="force-pi", tool_mass=5.0),
    # Issue 30: the calibration hypotheses' own settings.
    "sensor gain, bias, low-pass": dict(controller="force-pi", sensor_gain=1.2, sensor_bias=-4.0,
                                        sensor_bandwidth=30.0),
    "plant masses, force-gain scale": dict(controller="force-pi", plant_link_mass_scale=1.3,
                                           plant_platform_mass_scale=0.9, force_gain_scale=3.0),
    "tool mass, wrench, internal-force": dict(controller="internal-force", tool_mass=5.0,
                                              wrench=WRENCH, assembly_error=ERROR),
    # Issue 28: the delay in the measurement channel and the filtered Smith predictor.
    "measurement delay, hold": dict(controller="force-pi", delay=0.2,
                                    delay_channel="measurement"),
    "measurement delay, zero, fuzzy-pi": dict(controller="fuzzy-pi", delay=0.1,
                                              delay_initial="zero",
                                              delay_channel="measurement"),
    "measurement delay, smith, sensor chain": dict(controller="force-pi", delay=0.2, smith=True,
                                                   delay_channel="measurement",
                                                   sensor_bandwidth=30.0, sensor_quantum=0.5,
                                                   force_noise=2.0, seed=5),
    "measurement delay, reading (b), smith": dict(controller="fuzzy-pi",
                                                  reading="model-reference", delay=0.2,
                                                  smith=True, delay_channel="measurement"),
    "filtered smith": dict(controller="force-pi", delay=0.2, smith=True, smith_filter=0.1),
    "filtered smith, mismatch, preview": dict(controller="force-pi", delay=0.2, smith=True,
                                              smith_delay_ratio=1.2, smith_gain_ratio=0.9,
                                              smith_filter=0.05, delay_preview=True),
    "filtered smith, fuzzy-pi, zero": dict(controller="fuzzy-pi", delay=0.1, smith=True,
                                           smith_filter=0.02, delay_initial="zero"),
    "filtered smith, measurement delay": dict(controller="force-pi", delay=0.2, smith=True,
                                              smith_filter=0.1, delay_channel="measurement",
                                              smith_delay_ratio=2.0),
}
#: Cases run on another plant robot than the model: the weak drives saturate there.
PLANT_ROBOTS = {case: weak_misfit for case in CASES if case.startswith("saturation")}
#: Cases whose command6 is compared at the forces' scale (module doc).
FORCE_SCALED = {"internal-force"}


@pytest.mark.parametrize("case", list(CASES))
def test_engines_agree(robot, case):
    """Every recorded signal of the core equals the reference engine's (see module doc)."""
    plant = PLANT_ROBOTS[case](robot) if case in PLANT_ROBOTS else None
    a, _ = _both(robot, SimulationSettings(duration=0.6, **CASES[case]), plant_robot=plant,
                 force_scaled=case in FORCE_SCALED)
    assert a.divergence is None and a.t.size == 121
    if case in PLANT_ROBOTS:  # the limits are reached, and counted alike
        assert a.saturated_steps.sum() > 0 and np.isfinite(a.first_saturation).any()
    if CASES[case]["controller"] == "position":
        assert np.all(a.command6 == 0.0)


#: The minimal-coordinate plant's cases: each path of its step (wrench, tool mass, friction's
#: slope, a saturated step's G, the transmission's slider gain) and the delay with Smith.
MINIMAL_CASES = ("fuzzy-pi", "force-pi", "smith, delay and gain mismatch", "slider friction",
                 "saturation, position", "saturation, compliance, friction",
                 "compliance, internal-force, assembly error", "wrench, fuzzy-pi, friction",
                 "tool mass, wrench, internal-force", "measurement delay, smith, sensor chain",
                 "filtered smith, measurement delay")


@pytest.mark.parametrize("case", MINIMAL_CASES)
def test_engines_agree_on_the_minimal_plant(robot, case):
    """The compiled minimal plant runs as the Python one (REL_TOL, see the module doc)."""
    plant = PLANT_ROBOTS[case](robot) if case in PLANT_ROBOTS else None
    a, _ = _both(robot, SimulationSettings(duration=0.6, plant="minimal", **CASES[case]),
                 plant_robot=plant)
    assert a.divergence is None and a.t.size == 121
    assert np.all(a.closure == 0.0)
    if case in PLANT_ROBOTS:
        assert a.saturated_steps.sum() > 0


#: The minimal plant's RK4 (``plant_integrator="rk4"``): each case that allows it (RK4
#: excludes compliance); the stages evaluate the held law, friction and wrench.
RK4_CASES = tuple(case for case in MINIMAL_CASES if "compliance" not in case)


@pytest.mark.parametrize("case", RK4_CASES)
def test_engines_agree_on_the_minimal_plants_rk4(robot, case):
    """The compiled minimal plant's RK4 runs as the Python one's (REL_TOL)."""
    plant = PLANT_ROBOTS[case](robot) if case in PLANT_ROBOTS else None
    a, _ = _both(robot, SimulationSettings(duration=0.6, plant="minimal", plant_integrator="rk4",
                                           **CASES[case]), plant_robot=plant)
    assert a.divergence is None and a.t.size == 121
    if case in PLANT_ROBOTS:
        assert a.saturated_steps.sum() > 0


#: Each issue-28 option against the same run without it: (case, the settings undone).
WITHOUT = {"measurement delay, hold": dict(delay_channel="command"),
           "filtered smith": dict(smith_filter=0.0)}


@pytest.mark.parametrize("case", list(WITHOUT))
def test_the_delay_options_change_the_run(robot, case):
    """The measurement-channel delay and the model-error filter act (the equality is not moot)."""
    s = SimulationSettings(duration=0.6, **CASES[case])
    a = core.run(build_scenario(robot, s))
    b = core.run(build_scenario(robot, dataclasses.replace(s, **WITHOUT[case])))
    assert np.abs(a.forces[:, 5] - b.forces[:, 5]).max() > 1e3 * REL_TOL * np.abs(
        a.forces).max()


@pytest.mark.parametrize("plant", ["pinocchio", "minimal"])
@pytest.mark.parametrize("case", ["smith, delay and gain mismatch", "filtered smith, measurement "
                                  "delay", "measurement delay, reading (b), smith"])
def test_recorded_smith_feedback_agrees(robot, case, plant):
    """Both engines record the same y_fb and y-hat, those the predictor saw step by step."""
    s = SimulationSettings(duration=0.6, plant=plant, record_dt=0.01, **CASES[case])
    sc = dataclasses.replace(build_scenario(robot, s), record_feedback=True)
    a, b = python.run(sc), core.run(sc)
    _assert_same(a, b)
    assert a.feedback.shape == b.feedback.shape == (a.t.size - 1,)
    for name in ("feedback", "model_output"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= REL_TOL * np.abs(x).max(), name
    # The reference: the Python predictor's own attributes, read after each step.
    loop = python.ClosedLoop(sc)
    smith = loop.branch6_controller
    fb, yhat = [], []
    while loop.k < sc.n_steps:
        k = loop.k
        loop.step()
        if k % sc.record_every == 0:
            fb.append(float(smith.feedback[0]))
            yhat.append(float(smith.model_output[0]))
    loop.plant.close()
    assert np.array_equal(a.feedback, fb) and np.array_equal(a.model_output, yhat)
    assert np.abs(a.model_output).max() > 0.0


def test_recorded_feedback_stops_with_a_divergence(robot):
    """A diverging run records y_fb of its completed steps only, alike in both engines."""
    s = SimulationSettings(controller="force-pi", duration=0.5, delay=0.1, smith=True,
                           smith_filter=0.05, record_dt=0.01, **DIVERGING["force"])
    sc = dataclasses.replace(build_scenario(robot, s), record_feedback=True)
    a, b = python.run(sc), core.run(sc)
    _assert_same(a, b)
    assert a.divergence is not None and a.divergence.kind == "force"
    steps = int(round(a.divergence.time / sc.dt)) - 1  # the steps that completed
    assert a.feedback.size == b.feedback.size == -(-steps // sc.record_every)
    assert np.abs(a.feedback - b.feedback).max() <= REL_TOL * np.abs(a.feedback).max()


def test_recording_feedback_needs_a_predictor(robot):
    """record_feedback without a Smith predictor is a named error, before any engine runs."""
    sc = build_scenario(robot, SimulationSettings(duration=0.1, delay=0.1))
    with pytest.raises(InputError, match="no Smith predictor"):
        dataclasses.replace(sc, record_feedback=True)


def test_engines_agree_with_a_plant_model_mismatch(robot):
    """With a 20 % heavier platform in the plant than in the model, the engines agree."""
    _both(robot, SimulationSettings(duration=0.6), plant_robot=_heavy(robot))


def test_engines_agree_with_a_python_feedback_model(robot, reference):
    """A feedback model that is no T–S model is called back per step: same results."""
    coef = np.polyfit(reference.pose[:, 0], training_data(robot).forces[:, 5], 1)

    def affine(pose):
        return coef[0] * pose[0] + coef[1]

    _both(robot, SimulationSettings(duration=0.6), affine)


def _small_box_model(robot, tnorm: str) -> TSFuzzyModel:
    """Branch-6 model fitted on the first 2 s of the reference path only."""
    data = training_data(robot)
    return TSFuzzyModel.fit(data.poses[:400], data.forces[:400, 5], (2, 2, 2, 3, 3),
                            tnorm=tnorm)


def _model_with_holes(robot, partitions: int) -> TSFuzzyModel:
    """A T–S model over the whole path's range storing only the nodes nearest its first 2 s.

    Later cells have no stored rule; the consequents are a seeded draw around F6(0).
    """
    data = training_data(robot)
    lo, hi = data.poses.min(0), data.poses.max(0)
    parts = (partitions,) * 5
    strides = np.cumprod((1,) + parts[:0:-1])[::-1]
    nodes = np.rint((data.poses - lo) / (hi - lo) * (partitions - 1)).astype(np.int64)
    rules = np.unique(nodes[:400] @ strides)
    rb = RuleBase(("x", "y", "z", "alpha", "beta"), ("m", "m", "m", "rad", "rad"), lo, hi,
                  np.ones(5, bool), parts, "product", rules)
    theta = np.zeros((rules.size, 6))
    theta[:, 0] = data.forces[0, 5] + np.random.default_rng(4).normal(0.0, 2.0, rules.size)
    return TSFuzzyModel(rb, theta)


@pytest.mark.parametrize("kind", ["clamped, product", "clamped, minimum", "uncovered, dense",
                                  "uncovered, sparse"])
def test_feedback_counts_agree(robot, kind):
    """Clamped and uncovered T–S evaluations are counted alike (and the excursions equal)."""
    if kind.startswith("clamped"):
        model = _small_box_model(robot, "product" if kind.endswith("product") else "minimum")
    else:  # 9^5 nodes: a dense lookup table; 40^5: beyond it, the sorted-rule search
        model = _model_with_holes(robot, 9 if kind.endswith("dense") else 40)
        assert (model.rule_base._c.get("lookup") is not None) == kind.endswith("dense")
        assert (np.prod(model.rule_base.partitions) <= DENSE_LOOKUP_MAX) == kind.endswith(
            "dense")
    a, _ = _both(robot, SimulationSettings(duration=3.0), model)
    if kind.startswith("clamped"):
        assert a.clamped_steps > 0 and a.max_excess.size == 5
    else:
        assert a.uncovered_steps > 0


def _first_gap(robot) -> float:
    res = simulate(robot, SimulationSettings(controller="force-pi", duration=0.005),
                   engine="python")
    return float(res.closure_residual[1])


DIVERGING = {
    "force": dict(excitation6=(0.1, 300.0), max_force_n=400.0),
    "current": dict(excitation6=(0.1, 300.0), max_current_a=0.9),
    "state": dict(excitation6=(0.1022, 1e300), max_force_n=1e308, max_current_a=1e308),
}


@pytest.mark.parametrize("kind", ["force", "current", "closure_residual", "state"])
def test_divergence_stops_both_at_the_same_step(robot, kind):
    """A diverging run stops at the same step, on the same quantity and value, in both."""
    over = (dict(max_closure_m=0.5 * _first_gap(robot)) if kind == "closure_residual"
            else DIVERGING[kind])
    a, _ = _both(robot, SimulationSettings(controller="force-pi", duration=0.5, **over))
    assert a.divergence is not None and a.divergence.kind == kind


@pytest.mark.parametrize("smith", [False, True])
def test_non_finite_feedback_fails_alike(robot, smith):
    """A feedback model that returns NaN stops both engines with the same named error."""

    def nan_later(pose):
        return np.nan if abs(pose[0]) > 1e-4 else 180.0

    s = SimulationSettings(duration=0.5, delay=0.1 if smith else 0.0, smith=smith)
    a, _ = _both(robot, s, nan_later)
    assert a.divergence.kind == "exception"
    assert ("Smith predictor" if smith else "force controller") in a.divergence.detail


def test_non_finite_feedback_through_the_measurement_delay_fails_alike(robot):
    """A NaN feedback reaching the measurement channel's delay line: one named error in both."""

    def nan_later(pose):
        return np.nan if abs(pose[0]) > 1e-4 else 180.0

    s = SimulationSettings(duration=0.5, delay=0.1, smith=True, delay_channel="measurement")
    a, _ = _both(robot, s, nan_later)
    assert a.divergence.kind == "exception"
    assert a.divergence.detail.startswith("InputError: delay line (n = 100 samples) got NaN")


def test_non_finite_model_reference_fails_alike(robot):
    """A NaN T–S estimate as reading (b)'s reference stops both engines with one message."""

    def nan_later(pose):
        return np.nan if abs(pose[0]) > 1e-4 else 180.0

    s = SimulationSettings(duration=0.5, reading="model-reference", sensor_quantum=0.1)
    a, _ = _both(robot, s, nan_later)
    assert a.divergence.kind == "exception"
    assert "non-finite reference nan or measurement" in a.divergence.detail


def test_engines_agree_on_a_users_trajectory_file(robot, tmp_path):
    """A waypoint file of the user's, with friction and a filtered sensor: same in both."""
    path = tmp_path / "moves.toml"
    path.write_text("kind = 'waypoints'\nt = [0.0, 0.3, 0.6]\nx = [0.0, 0.01, 0.0]\n"
                    "y = [0.0, 0.0, 0.005]\nz = [-0.6, -0.59, -0.6]\n"
                    "alpha = [0.0, 0.01, 0.0]\nbeta = [0.0, 0.0, 0.01]\n", encoding="utf-8")
    a, _ = _both(robot, SimulationSettings(controller="force-pi", trajectory=str(path),
                                           friction_coulomb=20.0, sensor_bandwidth=30.0))
    assert a.divergence is None and a.t.size == 121


def test_engines_agree_on_a_wrench_file(robot, tmp_path):
    """A wrench file's profile (a step in fz, fx, mx) added to a constant wrench: same in both."""
    path = tmp_path / "load.csv"
    path.write_text("t,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0\n0.2,0,0,0,0,0,0\n"
                    "0.3,5,0,-40,1,0,0\n", encoding="utf-8")
    a, _ = _both(robot, SimulationSettings(controller="fuzzy-pi", duration=0.6,
                                           wrench_file=str(path), wrench=(0, 0, -5.0, 0, 0, 0)))
    assert a.divergence is None and a.t.size == 121


def test_all_position_divergence_stops_both_at_the_same_step(robot):
    """The internal-force controller on a misfit past a current bound stops alike."""
    a, _ = _both(robot, SimulationSettings(controller="internal-force", duration=0.5,
                                           assembly_error=(1e-3, 1), max_current_a=2.0))
    assert a.divergence is not None and a.divergence.kind == "current"


def test_feedback_model_exception_is_reported_alike(robot):
    """An exception raised by a Python feedback model becomes the same divergence in both."""

    def broken(pose):
        raise ValueError("no model here")

    a, _ = _both(robot, SimulationSettings(duration=0.1), broken)
    assert a.divergence.detail == "ValueError: no model here"


def test_simulate_raises_the_same_error_with_either_engine(robot):
    """simulate() turns the core's divergence into the same DivergenceError and partial."""
    s = SimulationSettings(controller="force-pi", duration=0.5, **DIVERGING["force"])
    errors = {}
    for engine in ("python", "core"):
        with pytest.raises(DivergenceError) as info:
            simulate(robot, s, engine=engine)
        errors[engine] = info.value
    assert str(errors["python"]) == str(errors["core"])
    assert errors["python"].quantity == errors["core"].quantity == "force[4]"
    assert errors["python"].partial.t.size == errors["core"].partial.t.size > 0


def test_core_is_the_default_engine(robot):
    """simulate() runs the compiled engine unless told otherwise (same result as engine=)."""
    s = SimulationSettings(controller="force-pi", duration=0.1)
    a, b = simulate(robot, s), simulate(robot, s, engine="core")
    assert np.array_equal(a.forces_actual, b.forces_actual)


def test_missing_extension_is_a_named_error(robot, monkeypatch):
    """Without the extension, engine='core' raises CoreUnavailableError saying how to rebuild."""
    import sys

    import pusupu
    from pusupu import compiled
    from pusupu.simulation import engines
    from pusupu.simulation.engines import get_engine

    monkeypatch.setattr(compiled, "_MODULE", None)
    monkeypatch.setitem(sys.modules, "pusupu._core", None)  # import raises ImportError
    monkeypatch.delattr(pusupu, "_core")
    monkeypatch.delitem(sys.modules, "pusupu.simulation.engines.core")
    monkeypatch.delattr(engines, "core")
    with pytest.raises(CoreUnavailableError, match="pip install -e"):
        get_engine("core")
    assert get_engine("python") is python.run
