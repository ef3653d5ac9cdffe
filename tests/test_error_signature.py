"""The error signature (pusupu.simulation.signature): windows and regression by construction.

A real run's recorded references, with the actual forces replaced by the theory plus an error
made of known parts (3 N offset, 200 N s/m x v, 40 N s^2/m x a, -0.05 s x dF*/dt): the
regression returns those coefficients and R^2 = 1, and the windows are the error's mean
absolute value over each third, computed here by hand.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu import load_robot
from pusupu.errors import InputError
from pusupu.simulation import SimulationSettings, simulate
from pusupu.simulation.signature import error_signature


@pytest.fixture(scope="module")
def run():
    return simulate(load_robot(), SimulationSettings(controller="force-pi", duration=1.5))


def test_known_error_parts_come_back_as_the_coefficients(run):
    t = run.t
    v = np.gradient(run.slider_ref, t, axis=0)
    a = np.gradient(v, t, axis=0)
    df = np.gradient(run.forces_theory, t, axis=0)
    truth = np.array([3.0, 200.0, 40.0, -0.05])
    e = truth[0] + truth[1] * v + truth[2] * a + truth[3] * df
    sig = error_signature(dataclasses.replace(run, forces_actual=run.forces_theory + e))
    np.testing.assert_allclose(sig.coefficients, np.tile(truth, (6, 1)), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(sig.r_squared, 1.0, atol=1e-12)
    m = t.size
    thirds = [slice(0, round(m / 3)), slice(round(m / 3), round(2 * m / 3)),
              slice(round(2 * m / 3), m)]
    hand = np.array([np.abs(e[s]).mean(axis=0) for s in thirds])
    np.testing.assert_allclose(sig.E_windows, hand, rtol=1e-12)


def test_a_start_up_transient_sits_in_the_first_window(run):
    e = np.zeros_like(run.forces_actual)
    e[:10] = 50.0
    sig = error_signature(dataclasses.replace(run, forces_actual=run.forces_theory + e))
    assert np.all(sig.largest_window == 0) and np.all(sig.E_windows[1:] == 0)


def test_a_non_finite_force_is_named(run):
    bad = run.forces_actual.copy()
    bad[7, 2] = np.nan
    with pytest.raises(InputError, match="forces_actual is not finite at sample 7, branch 3"):
        error_signature(dataclasses.replace(run, forces_actual=bad))
