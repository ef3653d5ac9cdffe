"""Compensators where the delay bites (force-PI above its K_I limit), and Eq. (47)'s feedback."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.simulation import SimulationSettings, simulate
from pusupu.studies.delay_compensators import (
    BAND,
    COMPENSATORS,
    STEP,
    compensator_study,
    settling_time,
)
from pusupu.studies.delay_limit import DelayLimitStudy, MarginRow
from pusupu.studies.smith import passes_through_delay, robustness
from pusupu.studies.smith_feedback import feedback_trace

#: The rows this file runs (the full table is `pusupu smith`'s).
NAMES = ("none", "preview", "Smith", "Smith, model delay 0.8 tau", "Smith, model delay 1.2 tau",
         "filtered Smith")


@pytest.fixture(scope="module")
def study(robot):
    chosen = tuple(c for c in COMPENSATORS if c.name in NAMES)
    return compensator_study(robot, 0.2, base=SimulationSettings(duration=1.0),
                             compensators=chosen)


def test_settling_time_of_a_known_decay():
    """An exp(-t/T) decay after a step leaves a band b for the last time at T ln(1/b)."""
    t = np.arange(0.0, 3.0, 1e-3)
    e = np.where(t >= 0.5, np.exp(-(t - 0.5) / 0.1), 0.0)
    assert settling_time(t, e, 0.5, 0.02) == pytest.approx(0.1 * math.log(50.0), abs=2e-3)
    assert settling_time(t, 0.0 * e, 0.5, 0.02) == 0.0
    assert math.isinf(settling_time(t, np.where(t >= 0.5, 1.0, 0.0), 0.5, 0.02))


def test_the_bare_loop_is_unstable_and_smith_restores_it(study):
    """Above the limit the bare loop neither settles nor is linearly stable; Smith does both."""
    assert study.ki > study.ki_limit_predicted
    none, smith = study.row("none"), study.row("Smith")
    assert none.spectral_radius > 1.0 > smith.spectral_radius
    assert math.isinf(none.settling_time) and none.peak_step_error > 3 * abs(STEP[1])
    assert math.isfinite(smith.settling_time) and smith.trajectory_completed
    assert smith.peak_step_error < 1.1 * abs(STEP[1])  # the step itself, tau late, no more
    assert abs(smith.step_response[-1]) < BAND * abs(STEP[1])


def test_preview_cannot_stabilise_the_loop(study):
    """The previewed feed-forward changes no loop: same spectral radius, still unsettled."""
    assert study.row("preview").spectral_radius == study.row("none").spectral_radius
    assert math.isinf(study.row("preview").settling_time)


def test_a_model_delay_error_slows_the_rejection(study):
    """What is seen: a model delay of 0.8 or 1.2 tau settles later than the nominal model."""
    nominal = study.row("Smith").settling_time
    for name in ("Smith, model delay 0.8 tau", "Smith, model delay 1.2 tau"):
        r = study.row(name)
        assert nominal < r.settling_time < math.inf
        assert r.spectral_radius > study.row("Smith").spectral_radius


def test_the_filter_costs_rejection_speed(study):
    """The filtered predictor's low-pass delays the correction of the load step."""
    assert study.row("filtered Smith").settling_time > study.row("Smith").settling_time


def test_the_table_and_json_say_what_diverged(study):
    """Not-settled settling times are None in JSON and named in the table; no NaN anywhere."""
    d = study.to_dict()
    rows = {r["name"]: r for r in d["rows"]}
    assert rows["none"]["settling_time_s"] is None
    assert rows["Smith"]["settling_time_s"] == pytest.approx(study.row("Smith").settling_time)
    assert d["ki"] == pytest.approx(study.ki) and d["ki_limit_predicted"] > 0
    assert "not settled" in study.table() or "diverged" in study.table()
    with pytest.raises(InputError, match="no compensator"):
        study.row("nothing")


def test_bad_delay_is_refused(robot):
    """A zero delay has no limit to bite above: a named error."""
    with pytest.raises(InputError, match="delay"):
        compensator_study(robot, 0.0)


def test_robustness_keeps_only_loops_through_the_delay(robot):
    """Fuzzy-PI's default loop is refused by name; force-PI and reading (b) pass."""
    assert passes_through_delay(SimulationSettings(controller="force-pi"))
    assert passes_through_delay(SimulationSettings(controller="fuzzy-pi",
                                                   reading="model-reference"))
    assert not passes_through_delay(SimulationSettings(controller="fuzzy-pi"))
    with pytest.raises(InputError, match="passes through the delay"):
        robustness(robot, "fuzzy-pi")


@pytest.fixture(scope="module")
def literal(robot):
    s = SimulationSettings(controller="force-pi", delay=0.2, smith=True, duration=1.0)
    return s, feedback_trace(robot, s)


def test_the_trace_does_not_perturb_the_run(robot, literal):
    """Recording the feedback leaves the run bit for bit the default engine's."""
    s, trace = literal
    plain = simulate(robot, s)
    np.testing.assert_array_equal(trace.result.forces_actual, plain.forces_actual)
    assert trace.t.size == plain.t.size - 1
    np.testing.assert_array_equal(trace.t, plain.t[:-1])


def test_the_trace_is_the_same_in_both_engines(robot, literal):
    """The compiled engine's recorded y_fb equals the Python predictor's to REL_TOL."""
    s, trace = literal
    ref = feedback_trace(robot, s, engine="python")
    for name in ("feedback", "model_output"):
        x, y = getattr(ref, name), getattr(trace, name)
        assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max(), name


def test_feedback_is_the_undelayed_force_the_plant_is_not(robot, literal):
    """Eq. (47) read literally: force-PI's y_fb follows the undelayed run; the plant lags it."""
    s, trace = literal
    free = simulate(robot, dataclasses.replace(s, delay=0.0, smith=False))
    np.testing.assert_array_equal(trace.undelayed.forces_actual, free.forces_actual)
    d = trace.summary()
    assert d["rms_feedback_minus_undelayed_N"] < 0.1 * d["rms_plant_minus_undelayed_N"]
    with pytest.raises(InputError, match="Smith"):
        feedback_trace(robot, dataclasses.replace(s, smith=False))


def test_new_figures_are_readable(tmp_path, robot, study, literal):
    """The redrawn Figs. 13-14, the literal Fig. 14, the limit and the compensators: readable."""
    from readability import readability_problems

    from pusupu.report import delay_plots

    s, trace = literal
    free = trace.undelayed
    zero = simulate(robot, dataclasses.replace(s, delay_initial="zero"))
    rows = tuple(MarginRow(ki, ki, 80.0 - 10 * ki, 1.0, 0.99 + 0.002 * ki, g, 0.1, g > 1)
                 for ki, g in ((1.2, 0.05), (4.0, 0.01), (12.0, math.inf)))
    limit = DelayLimitStudy(0.2, 0.05, 7.95, 7.85, math.pi / 0.4, rows)
    figs = {"fig13": delay_plots.draw_delay_forces(trace.result, free, zero, "fig 13"),
            "literal": delay_plots.draw_paper_literal([trace, trace], "fig 14 literal"),
            "limit": delay_plots.draw_stability_limit(limit),
            "compensators": delay_plots.draw_compensators(study)}
    problems = [p for name, fig in figs.items() for p in readability_problems(fig, name)]
    assert not problems, "\n".join(problems)
    assert delay_plots.compensators_figure(study, tmp_path / "c.png").stat().st_size > 0
