"""simulate_many: N scenarios on threads equal N single simulate calls, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu.errors import DivergenceError, InputError, SettingError
from pusupu.simulation import (
    ScenarioFailure,
    SimulationResult,
    SimulationSettings,
    simulate,
    simulate_many,
)

#: Short runs [s]: long enough for the force loop, the noise and the delay line to act.
DURATION = 0.25

#: Scenarios that exercise different blocks of the loop (T–S tables, sensor noise, Smith
#: predictor and delay, all-position servos with the internal-force PI, saturation, friction).
CASES = (
    SimulationSettings(duration=DURATION),
    SimulationSettings(duration=DURATION, controller="force-pi", force_noise=2.0, seed=7),
    SimulationSettings(duration=DURATION, delay=0.01, smith=True, reading="model-reference"),
    SimulationSettings(duration=DURATION, controller="internal-force", friction_coulomb=20.0),
    SimulationSettings(duration=DURATION, controller="force-pi", saturation=True,
                       speed_scale=2.0),
)


def assert_same(a: SimulationResult, b: SimulationResult) -> None:
    """Every field of two results is identical (arrays bit for bit), the wall time aside."""
    for f in dataclasses.fields(SimulationResult):
        if f.name == "wall_s":
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


@pytest.fixture(scope="module")
def singles(robot):
    """One simulate call per case, in order."""
    return [simulate(robot, s) for s in CASES]


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_equal_to_single_calls(robot, singles, threads):
    """Each scenario's result is the single call's, bit for bit, for 1, 2 and 3 threads."""
    many = simulate_many(robot, CASES, threads=threads)
    assert len(many) == len(CASES)
    for single, got in zip(singles, many, strict=True):
        assert isinstance(got, SimulationResult)
        assert_same(single, got)


def test_order_does_not_matter(robot, singles):
    """A permutation of the settings permutes the results and changes no bit of them."""
    order = [3, 0, 4, 2, 1]
    many = simulate_many(robot, [CASES[i] for i in order], threads=2)
    for i, got in zip(order, many, strict=True):
        assert_same(singles[i], got)  # type: ignore[arg-type]


def test_failures_are_named_and_others_kept(robot, singles):
    """A diverging and a malformed scenario become named failures; the rest are unchanged."""
    diverging = SimulationSettings(duration=DURATION, max_force_n=50.0)
    with pytest.raises(DivergenceError) as single_exc:
        simulate(robot, diverging)
    many = simulate_many(robot, [CASES[0], diverging, {"dt": 1e-3}, CASES[1]], threads=2)
    assert_same(singles[0], many[0])  # type: ignore[arg-type]
    assert_same(singles[1], many[3])  # type: ignore[arg-type]
    div, bad = many[1], many[2]
    assert isinstance(div, ScenarioFailure) and isinstance(bad, ScenarioFailure)
    assert div.index == 1 and div.settings is diverging
    assert isinstance(div.error, DivergenceError)
    assert str(div.error) == str(single_exc.value)
    assert_same(single_exc.value.partial, div.error.partial)
    assert div.message.startswith("scenario 1 (duration=0.25, max_force_n=50.0): "
                                  "DivergenceError: ")
    assert bad.index == 2 and isinstance(bad.error, SettingError)
    assert "scenario 2 (not a SimulationSettings: dict)" in bad.message


def test_python_feedback_callable(robot):
    """A Python feedback callable (the loop then holds the GIL) gives the single call's result."""
    def feedback(pose: np.ndarray) -> float:
        return 180.0 + 100.0 * float(pose[2])

    cases = [SimulationSettings(duration=0.1), SimulationSettings(duration=0.1, seed=3,
                                                                  force_noise=1.0)]
    singles = [simulate(robot, s, feedback) for s in cases]
    for single, got in zip(singles, simulate_many(robot, cases, feedback, threads=2),
                           strict=True):
        assert_same(single, got)  # type: ignore[arg-type]


def test_python_engine(robot):
    """The Python engine's scenarios go through the same path (the same numbers)."""
    s = SimulationSettings(duration=0.05, controller="force-pi")
    (got,) = simulate_many(robot, [s], engine="python", threads=2)
    assert_same(simulate(robot, s, engine="python"), got)  # type: ignore[arg-type]


@pytest.mark.parametrize("threads", [0, -1, 1.5, True])
def test_bad_thread_count(robot, threads):
    """A thread count that is not a positive integer is refused before anything runs."""
    with pytest.raises(InputError, match="threads"):
        simulate_many(robot, CASES[:1], threads=threads)


def test_empty(robot):
    """No settings, no results."""
    assert simulate_many(robot, []) == ()
