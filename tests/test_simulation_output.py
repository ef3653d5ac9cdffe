"""An engine's output into a result: the assembled fields, the stop message, the T–S warnings.

The engine output is hand-built (a few samples with chosen counts), so each field of the
result and each number in a warning can be read off the inputs.
"""

from __future__ import annotations

import io
import math
import sys
import time
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import attributed_to_caller

from pusupu.errors import InputError
from pusupu.identification import ExtrapolationWarning, TSFuzzyModel, UncoveredInputWarning
from pusupu.identification.rule_tables import RuleTables
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.recording import Divergence, EngineOutput
from pusupu.simulation.run import _warn_feedback, assemble


def _output(m: int, dt: float, divergence: Divergence | None = None, clamped: int = 0,
            uncovered: int = 0, max_excess: np.ndarray | None = None) -> EngineOutput:
    """An output of m samples recorded every 5 control periods of dt [s]; signals k-dependent."""
    k = np.arange(m, dtype=float)
    return EngineOutput(t=k * 5 * dt, pose=np.tile(k[:, None], (1, 5)) * 1e-4,
                        sliders=np.tile(k[:, None], (1, 6)) * 1e-3,
                        forces=np.tile(k[:, None], (1, 6)) + 10.0, command6=k + 20.0,
                        currents=np.tile(k[:, None], (1, 6)) * 0.1, closure=k * 1e-12,
                        clamped_steps=clamped, uncovered_steps=uncovered,
                        max_excess=np.zeros(0) if max_excess is None else max_excess,
                        divergence=divergence)


@pytest.fixture(scope="module")
def scenario(robot):
    """A short force-PI scenario recorded every 5 steps of 1 ms (no T–S feedback)."""
    settings = SimulationSettings(controller="force-pi", dt=1e-3, record_dt=5e-3,
                                  duration=0.05, max_force_n=5000.0, seed=7)
    return build_scenario(robot, settings)


def test_a_completed_output_becomes_the_result_of_its_scenario(scenario):
    """Samples as recorded, references at every 5th step, the run's settings and counts."""
    out = _output(4, scenario.dt, clamped=3, uncovered=2)
    r = assemble(scenario, out, 1.25)
    assert scenario.record_every == 5
    np.testing.assert_array_equal(r.t, out.t)
    np.testing.assert_array_equal(r.forces_actual, out.forces)
    np.testing.assert_array_equal(r.pose_desired, scenario.pose_desired[[0, 5, 10, 15]])
    np.testing.assert_array_equal(r.slider_ref, scenario.slider_ref_all[[0, 5, 10, 15]])
    np.testing.assert_array_equal(r.forces_theory, scenario.forces_theory[[0, 5, 10, 15]])
    assert r.settings == scenario.settings and r.settings.seed == 7
    assert r.settings != SimulationSettings()
    assert r.wall_s == 1.25
    assert (r.completed, r.error) == (True, "")
    assert (r.feedback_clamped_steps, r.feedback_uncovered_steps) == (3, 2)


def test_a_stopped_output_carries_the_stop_message(scenario):
    """A divergence's message (not its quantity name); an exception's own text, not re-worded."""
    force = assemble(scenario, _output(3, scenario.dt, Divergence(0.01, "force", 6000.0, 1)),
                     0.5)
    assert force.completed is False
    assert force.error == ("slider force of branch 2 reached 6000 N (bound 5000 N) at "
                           "t = 0.0100 s")
    crash = assemble(scenario, _output(2, scenario.dt, Divergence(
        0.005, "exception", math.nan, -1, "ValueError: singular matrix")), 0.5)
    assert crash.completed is False
    assert crash.error == "ValueError: singular matrix"


def _tables() -> RuleTables:
    """T–S tables of four inputs a [m], d [N] (constant: dropped), b (no unit), c [rad]."""
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(0.0, 1.0, 200), np.full(200, 0.6),
                         rng.uniform(-1.0, 1.0, 200), rng.uniform(2.0, 3.0, 200)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the constant input's warning
        model = TSFuzzyModel.fit(x, x[:, 0] + x[:, 2] * x[:, 3], 2,
                                 input_names=("a", "d", "b", "c"),
                                 input_units=("m", "N", "", "rad"))
    return RuleTables.from_model(model)


def test_feedback_warnings_count_the_periods_and_name_the_inputs_beyond_tolerance():
    """3 clamped and 2 uncovered of 50 control periods (t ends at 0.05 s, dt = 1 ms).

    Inputs a and b went beyond their range by 0.25 m and 0.5; c only by its tolerance (it was
    never clamped, so it is not named); d is not an active input (a reading by the active
    index, not the position, names b).
    """
    tables = _tables()
    assert tables.active.tolist() == [0, 2, 3]
    sc = SimpleNamespace(branch6=SimpleNamespace(tables=tables), dt=1e-3)
    out = _output(11, 1e-3, clamped=3, uncovered=2,
                  max_excess=np.array([0.25, 0.5, tables.tolerance[2]]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _warn_feedback(sc, out)
    assert [w.category for w in caught] == [ExtrapolationWarning, UncoveredInputWarning]
    assert str(caught[0].message) == (
        "fuzzy-PI feedback: the measured pose left the T-S model's training range in 3 of 50 "
        "control periods and was clamped ('a' by up to 0.25 m; 'b' by up to 0.5)")
    assert str(caught[1].message) == (
        "fuzzy-PI feedback: in 2 of 50 control periods the measured pose fired no stored T-S "
        "rule (a grid cell never visited in training); the nearest rule's local model was "
        "extrapolated")


def test_no_feedback_warning_without_clamped_or_uncovered_periods_or_tables():
    """Zero counts warn nothing; a scenario without T–S tables (force-PI) never warns."""
    quiet = SimpleNamespace(branch6=SimpleNamespace(tables=_tables()), dt=1e-3)
    no_tables = SimpleNamespace(branch6=SimpleNamespace(tables=None), dt=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_feedback(quiet, _output(11, 1e-3))
        _warn_feedback(no_tables, _output(11, 1e-3, clamped=3, uncovered=2,
                                          max_excess=np.array([1.0, 1.0, 1.0])))


def test_a_runs_feedback_warnings_point_at_the_caller_of_simulate(robot):
    """A 20 ms hold at home with a T–S model that never saw home: both warnings, attributed.

    The model is trained with z 1 mm to 10 mm above home (so home's z is clamped in each of the
    20 control periods of 1 ms) and with x only in the outer tenths of its range (6 fuzzy sets:
    home's x, at the middle, lies in a cell whose corners no sample fired).
    """
    home = robot.home_pose
    rng = np.random.default_rng(0)
    lo = home - np.array([0.01, 0.01, -0.001, 0.02, 0.02])
    hi = home + np.array([0.01, 0.01, 0.01, 0.02, 0.02])
    x = np.vstack([lo + (hi - lo) * rng.uniform(0.0, 0.1, (200, 5)),
                   lo + (hi - lo) * rng.uniform(0.9, 1.0, (200, 5)), lo, hi])
    model = TSFuzzyModel.fit(x, 500.0 + 10.0 * x[:, 0], (6, 2, 2, 2, 2))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = simulate(robot, SimulationSettings(trajectory="hold", duration=0.02),
                     branch6_model=model)
    assert (r.feedback_clamped_steps, r.feedback_uncovered_steps) == (20, 20)
    ours = [w for w in caught if str(w.message).startswith("fuzzy-PI feedback")]
    assert [w.category for w in ours] == [ExtrapolationWarning, UncoveredInputWarning]
    assert str(ours[0].message).startswith("fuzzy-PI feedback: the measured pose left the T-S "
                                           "model's training range in 20 of 20 control "
                                           "periods and was clamped ('z' by up to ")
    assert all(attributed_to_caller(w, __file__) for w in ours), [w.filename for w in ours]


class _Terminal(io.StringIO):
    """A captured stderr that says it is a terminal (where the progress bar may show)."""

    def isatty(self) -> bool:
        return True


def test_the_progress_bar_shows_on_a_terminal_only_when_asked(robot, monkeypatch):
    """The reference engine's bar: off by default, drawn on a terminal with progress=True."""
    settings = SimulationSettings(controller="force-pi", duration=0.01)
    for kwargs, shown in (({}, False), ({"progress": True}, True)):
        terminal = _Terminal()
        monkeypatch.setattr(sys, "stderr", terminal)
        simulate(robot, settings, engine="python", **kwargs)
        monkeypatch.undo()
        assert ("simulate force-pi" in terminal.getvalue()) is shown, kwargs


def test_an_unknown_engine_is_named_with_the_choices(robot):
    """engine="matlab" is refused before any work, naming the choices and the value given."""
    with pytest.raises(InputError, match=r"^engine: expected one of \('core', 'python'\), "
                                         r"got 'matlab'$"):
        simulate(robot, engine="matlab")


def test_the_wall_time_is_that_of_the_call(robot):
    """A run's wall_s [s] is positive and at most the time the caller waited for simulate()."""
    t0 = time.perf_counter()
    r = simulate(robot, SimulationSettings(controller="force-pi", duration=0.01))
    waited = time.perf_counter() - t0
    assert 0.0 < r.wall_s <= waited
