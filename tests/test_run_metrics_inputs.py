"""Run metrics against a nonzero desired pose, their NaN checks, and the split's input shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.simulation import SimulationResult, SimulationSettings, run_metrics
from pusupu.simulation.decomposition import SIGMA, error_parts

HAND = 1e-12  # [-] a few float64 operations


def _result(**over) -> SimulationResult:
    m = 2
    z6 = np.zeros((m, 6))
    desired = np.tile([0.01, -0.02, -0.6, 0.03, -0.01], (m, 1))
    actual = desired + np.array([[1e-4, 0.0, -2e-4, 0.0, 5e-4], [0.0, 3e-4, 0.0, -1e-3, 0.0]])
    n = np.tile(SIGMA / math.sqrt(6.0), (m, 1))
    fields = dict(t=np.array([0.0, 0.005]), pose_desired=desired, pose_actual=actual,
                  slider_ref=z6, sliders=z6, forces_actual=z6 + 100.0 + 2.0 * SIGMA,
                  forces_theory=z6 + 100.0, internal_direction=n, command6=np.zeros(m),
                  currents=z6, closure_residual=np.zeros(m), settings=SimulationSettings())
    fields.update(over)
    return SimulationResult(**fields)


def test_pose_error_is_actual_minus_desired_per_coordinate():
    """The pose error is max abs(actual - desired) per coordinate, desired far from zero."""
    m = run_metrics(_result())
    np.testing.assert_allclose(m.max_pose_error, [1e-4, 3e-4, 2e-4, 1e-3, 5e-4], rtol=1e-9)
    assert m.internal_force_error == pytest.approx(2.0 * math.sqrt(6.0), rel=HAND)
    np.testing.assert_allclose(m.E_internal, 2.0, rtol=HAND)
    np.testing.assert_allclose(m.E_common, 0.0, atol=1e-12)


def test_a_nan_closure_residual_is_named():
    """A NaN in the closure residual is refused with the signal's name."""
    with pytest.raises(InputError, match="run_metrics: closure_residual"):
        run_metrics(_result(closure_residual=np.array([0.0, np.nan])))
    with pytest.raises(InputError, match=r"^run_metrics: the result has no recorded samples "
                                         r"\(a run of zero steps\); nothing to summarise$"):
        run_metrics(_result(t=np.zeros(0)))


def test_the_split_refuses_anything_but_three_m_by_6_arrays():
    """1-D arrays, five columns everywhere, or mismatched rows are InputErrors, not crashes."""
    a = np.zeros((4, 6))
    for args in ((np.zeros(6), np.zeros(6), np.zeros(6)),
                 (np.zeros((4, 5)), np.zeros((4, 5)), np.zeros((4, 5))),
                 (a, np.zeros((3, 6)), a)):
        with pytest.raises(InputError, match=r"^error_parts: expected three \(M, 6\) arrays"):
            error_parts(*args)


def test_a_missing_sample_is_refused_as_non_finite_with_the_signals_name():
    """A None entry (JSON null, read as an object array) counts as NaN in every signal.

    It is refused as an InputError naming the signal and the sample, not a TypeError of
    ``np.isfinite`` on objects.
    """
    forces = np.array(_result().forces_actual, dtype=object)
    forces[1, 3] = None
    with pytest.raises(InputError, match=r"^run_metrics: forces_actual: non-finite value nan "
                                         r"at sample 1, column 3$"):
        run_metrics(_result(forces_actual=forces))
    closure = np.array([0.0, None], dtype=object)
    with pytest.raises(InputError, match=r"^run_metrics: closure_residual: non-finite value "
                                         r"nan at sample 1, column 0$"):
        run_metrics(_result(closure_residual=closure))
