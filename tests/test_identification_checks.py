"""The identification layer's shared argument checks, word for word (what a user reads)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.identification import IdentificationError
from pusupu.identification.membership import check_partitions, check_tnorm
from pusupu.identification.validation import as_matrix


def _raises(error: type[Exception], text: str):
    return pytest.raises(error, match="^" + re.escape(text) + "$")


def test_as_matrix_returns_float64_for_integer_input():
    a = as_matrix([[1, 2], [3, 4]], "poses")
    assert a.dtype == np.float64
    np.testing.assert_array_equal(a, [[1.0, 2.0], [3.0, 4.0]])


def test_as_matrix_refuses_an_empty_batch():
    with _raises(InputError, "poses must have at least one sample, got shape (0, 5)"):
        as_matrix(np.zeros((0, 5)), "poses", 5)


def test_as_matrix_accepts_a_batch_of_samples_without_columns():
    """Zero columns with no expected count is a shape, not an empty batch."""
    assert as_matrix(np.zeros((3, 0)), "poses").shape == (3, 0)


def test_a_non_finite_entry_without_column_names_is_located_by_column_index():
    a = np.zeros((4, 3))
    a[2, 1] = np.nan
    a[3, 0] = np.inf
    with _raises(InputError, "forces holds nan at sample 2, column 1 (2 non-finite entries in "
                 "all); remove or repair those samples"):
        as_matrix(a, "forces")


def test_a_partition_list_of_the_wrong_length_says_what_to_give():
    with _raises(IdentificationError, "partitions has 2 entries but there are 5 inputs; give "
                 "one K per input or a single int"):
        check_partitions((3, 3), 5)


def test_an_unknown_tnorm_lists_the_known_ones():
    with _raises(IdentificationError, "unknown t-norm 'max'; expected one of 'minimum', "
                 "'product'"):
        check_tnorm("max")
