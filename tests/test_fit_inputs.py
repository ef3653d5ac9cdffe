"""The fit pipeline's own input checks: the input-name count and inputs that are not real."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.identification.fitting import fit_consequents


def test_input_names_must_match_the_input_columns():
    """Three names for two inputs: the message gives both counts."""
    x = np.random.default_rng(1).uniform(size=(50, 2))
    with pytest.raises(InputError, match="^got 3 input names for 2 inputs$"):
        fit_consequents(x, x[:, :1], 3, input_names=("a", "b", "c"))


def test_inputs_given_as_complex_numbers_are_refused_not_cut_to_their_real_part():
    """A list of complex inputs is refused by name before any fit (no ComplexWarning)."""
    x = np.random.default_rng(2).uniform(size=(50, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="^inputs must be real numbers, got complex values$"):
            fit_consequents([[complex(a, 1.0), b] for a, b in x], x[:, :1], 3)
