"""A rule base's queries on new inputs: clamping, coverage, the regression matrix, both lookups.

Expected values are worked out by hand on a 3 x 3 grid on [0, 1]^2 (centres 0, 0.5, 1 on each
input; flat rule index 3 i + j) whose training samples fire the rules 0, 3, 4 and 8 only:
(0, 0) fires rule (0, 0); (1, 1) fires (2, 2); samples on the line x0 = 0.5 with x1 in
(0, 0.5) fire (1, 0) and (1, 1).
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from conftest import attributed_to_caller

from pusupu.errors import InputError
from pusupu.identification import ExtrapolationWarning, RuleBase, UncoveredInputWarning
from pusupu.identification.rule_base import DENSE_LOOKUP_MAX, EXTRAPOLATION_TOLERANCE

TRAINING = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.1], [0.5, 0.3]])


def _rule_base(tnorm: str = "product") -> RuleBase:
    return RuleBase.from_data(TRAINING, 3, tnorm, input_names=("a", "b"))


def test_the_hand_worked_grid_stores_the_rules_its_samples_fire():
    np.testing.assert_array_equal(_rule_base().rules, [0, 3, 4, 8])


@pytest.mark.parametrize(("tnorm", "expected"), [("product", 0.8), ("minimum", 1.0 / 1.4)])
def test_coverage_is_the_stored_share_of_the_firing_strength_under_the_models_tnorm(
        tnorm, expected):
    """(0.6, 0.1): cell (1, 0), t = (0.2, 0.2); stored corners (1, 0) and (1, 1).

    product: degrees 0.8 * 0.8 + 0.8 * 0.2 of a total 1; minimum: 0.8 + 0.2 of 0.8 + 3 * 0.2.
    """
    rb = _rule_base(tnorm)
    assert rb.coverage(np.array([[0.6, 0.1]]))[0] == pytest.approx(expected, rel=1e-12)


def _edges(rb: RuleBase) -> tuple[float, float, float]:
    lo, hi = float(rb.lower[0]), float(rb.upper[0])
    return lo, hi, EXTRAPOLATION_TOLERANCE * (hi - lo)


def test_values_up_to_the_tolerance_beyond_the_training_range_are_clamped_silently():
    """The training min and max, anything within 1e-6 of the range beyond, and the exact edges."""
    rb = _rule_base()
    lo, hi, tol = _edges(rb)
    values = [lo, hi, lo - tol, hi + tol, lo - 0.5 * tol, hi + 0.5 * tol]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u = rb.normalise(np.column_stack([values, np.full(len(values), 0.5)]))
    np.testing.assert_array_equal(u[:, 0], [0.0, 1.0, 0.0, 1.0, 0.0, 1.0])


@pytest.mark.parametrize(("side", "text"), [(-1, "below min 0"), (1, "above max 1")])
def test_beyond_the_tolerance_normalise_warns_at_its_caller(side, text):
    rb = _rule_base()
    lo, hi, tol = _edges(rb)
    value = lo - 2.0 * tol if side < 0 else hi + 2.0 * tol
    with pytest.warns(ExtrapolationWarning) as rec:
        u = rb.normalise(np.array([[0.5, 0.5], [value, 0.5]]))
    assert len(rec) == 1
    assert text + " at sample 1; 1 of 2 samples" in str(rec[0].message)
    assert attributed_to_caller(rec[0], __file__)
    assert u[1, 0] == (0.0 if side < 0 else 1.0)


def test_regression_matrix_warns_at_its_caller_for_samples_that_fire_no_stored_rule():
    """(0, 1) is the centre of rule (0, 2) = 2, which was never fired in training."""
    rb = _rule_base()
    with pytest.warns(UncoveredInputWarning) as rec:
        rb.regression_matrix(np.array([[0.6, 0.1], [0.0, 1.0], [0.0, 1.0]]))
    assert [str(r.message) for r in rec] == [
        "2 of 3 samples (first: sample 1) fire no stored rule (their grid cell was never "
        "visited in training); the local linear model of the nearest stored rule was "
        "extrapolated"]
    assert attributed_to_caller(rec[0], __file__)


def test_a_sample_on_a_grid_centre_fills_one_rules_columns_only():
    """Rule (0, 0) at (0, 0) with degree 1: entries 1, xi = (0, 0) in its 3 columns; no others.

    The RLS information form's cost follows the number of stored entries (at most 2**n (n + 1)
    per row, the rules a sample fires with a strength above zero).
    """
    x = _rule_base().regression_matrix(np.array([[0.0, 0.0], [0.6, 0.1]]))
    assert x.format == "csr"
    assert x.shape == (2, 4 * 3)
    assert x.indptr[1] - x.indptr[0] == 3
    np.testing.assert_array_equal(x.toarray()[0], [1.0, 0.0, 0.0] + [0.0] * 9)


def test_validate_names_the_inputs_and_the_expected_shape():
    with pytest.raises(InputError, match="^" + re.escape("inputs must have shape (N, 2), got "
                                                         "(3, 3)") + "$"):
        _rule_base().validate(np.zeros((3, 3)))


def _wide_grid(k: int) -> RuleBase:
    """A grid of k x k sets, trained on (0, 0), (1, 0) and (0, 1): rules 0, k - 1 and (k - 1) k."""
    return RuleBase.from_data(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), k)


@pytest.mark.parametrize("k", [1024, 1025])
def test_coverage_is_the_same_with_the_dense_and_the_sorted_rule_lookup(k):
    """1024**2 = DENSE_LOOKUP_MAX rules use the dense table, 1025**2 the sorted search.

    (1, 0) fires the stored rule of the highest index, (1, 1) the grid's last rule, above every
    stored one.
    """
    rb = _wide_grid(k)
    assert (rb.n_grid_rules <= DENSE_LOOKUP_MAX) == (k == 1024)
    np.testing.assert_array_equal(rb.rules, [0, k - 1, (k - 1) * k])
    np.testing.assert_array_equal(rb.coverage(np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 0.0]])),
                                  [1.0, 0.0, 1.0])


def test_the_stored_arrays_are_read_only_copies_and_the_callers_stay_writable():
    lower, upper = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    active, rules = np.array([True, True]), np.array([0, 4, 8])
    rb = RuleBase(("a", "b"), ("", ""), lower, upper, active, (3, 3), "product", rules)
    for mine, stored in ((lower, rb.lower), (upper, rb.upper), (active, rb.active),
                         (rules, rb.rules)):
        assert mine.flags.writeable
        assert not stored.flags.writeable
        assert not np.shares_memory(mine, stored)
    lower[0] = 5.0
    assert rb.lower[0] == 0.0


def test_rules_given_as_floats_are_stored_as_int64_grid_indices():
    rb = RuleBase(("a",), ("",), [0.0], [1.0], [True], (3,), "product", [0.0, 2.0])
    assert rb.rules.dtype == np.int64
    np.testing.assert_array_equal(rb.coverage(np.array([[0.0], [1.0]])), [1.0, 1.0])
