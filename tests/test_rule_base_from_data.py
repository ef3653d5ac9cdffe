"""RuleBase.from_data called directly: its refusals word for word, dropped inputs, fired rules.

The fired rules are worked out by hand on small grids: with K triangular sets on [0, 1] the
centres are at j / (K - 1), a sample exactly on a centre fires that one rule (its neighbour's
degree is exactly 0), a sample strictly inside a cell fires all 2**n corners.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from conftest import attributed_to_caller

from pusupu.errors import InputError
from pusupu.identification import ConstantInputWarning, IdentificationError, RuleBase
from pusupu.identification.rule_base import CONSTANT_INPUT_RTOL


def _raises(error: type[Exception], text: str):
    return pytest.raises(error, match="^" + re.escape(text) + "$")


def _x(n: int = 40) -> np.ndarray:
    return np.random.default_rng(31).uniform(size=(n, 2))


def test_one_dimensional_inputs_are_refused_with_their_shape():
    with _raises(InputError, "inputs must have shape (N, n), got (40,)"):
        RuleBase.from_data(_x()[:, 0], 3)


@pytest.mark.parametrize(("names", "units"), [(("a", "b"), ("m",)), (("a",), ("m", "m"))])
def test_names_and_units_must_each_match_the_input_count(names, units):
    with _raises(InputError, f"got {len(names)} input names and {len(units)} units for 2 "
                 "inputs"):
        RuleBase.from_data(_x(), 3, input_names=names, input_units=units)


def test_a_non_finite_training_input_is_named_by_its_input_name():
    x = _x()
    x[9, 1] = np.inf
    with _raises(InputError, "inputs holds inf at sample 9, column 'b' (1 non-finite entries "
                 "in all); remove or repair those samples"):
        RuleBase.from_data(x, 3, input_names=("a", "b"))


def test_a_bad_partition_is_named_by_its_input_name():
    with _raises(IdentificationError, "partitions for input 'b' is 1; a grid needs at least "
                 "K = 2 fuzzy sets"):
        RuleBase.from_data(_x(), (3, 1), input_names=("a", "b"))


def test_inputs_given_as_complex_numbers_are_refused_not_cut_to_their_real_part():
    """A list of complex inputs is refused by name at once (no ComplexWarning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with _raises(InputError, "inputs must be real numbers, got complex values"):
            RuleBase.from_data([[complex(a, 1.0), b] for a, b in _x()], 3)


def test_a_constant_input_warns_with_value_and_unit_at_the_caller_and_is_dropped():
    x = np.column_stack([_x()[:, 0], np.full(40, 2.5)])
    with pytest.warns(ConstantInputWarning) as rec:
        rb = RuleBase.from_data(x, 3, input_names=("a", "b"), input_units=("m", "rad"))
    assert [str(r.message) for r in rec] == [
        "input 'b' is constant (2.5 rad) in the training data; it is dropped from the model "
        "and predict() ignores it"]
    assert attributed_to_caller(rec[0], __file__)
    np.testing.assert_array_equal(rb.active, [True, False])


def test_a_constant_input_without_unit_has_no_trailing_space():
    x = np.column_stack([np.full(40, -1.0), _x()[:, 1]])
    with pytest.warns(ConstantInputWarning) as rec:
        RuleBase.from_data(x, 3, input_names=("a", "b"))
    assert str(rec[0].message).startswith("input 'a' is constant (-1) in the training data")


def test_every_input_constant_is_an_error():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConstantInputWarning)
        with _raises(IdentificationError, "every input is constant in the training data; there "
                     "is nothing to identify"):
            RuleBase.from_data(np.ones((10, 2)), 3)


#: (the second input's two values, whether it is constant): the range at, below and above
#: CONSTANT_INPUT_RTOL * max(1, |value|), absolute near zero and relative at 1e3.
THRESHOLD_CASES = [((0.0, 1.0e-12), True), ((0.0, 1.5e-12), False),
                   ((1.0e3, 1.0e3 + 5.0e-10), True), ((1.0e3, 1.0e3 + 2.0e-9), False)]


@pytest.mark.parametrize(("values", "constant"), THRESHOLD_CASES)
def test_an_input_is_constant_up_to_the_documented_relative_range(values, constant):
    assert CONSTANT_INPUT_RTOL == 1e-12  # the cases are written for this threshold
    x = np.column_stack([_x()[:, 0], np.where(np.arange(40) % 2 == 0, *values)])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        rb = RuleBase.from_data(x, 3)
    assert [r.category for r in rec] == ([ConstantInputWarning] if constant else [])
    np.testing.assert_array_equal(rb.active, [True, not constant])


def test_a_rule_fired_only_by_the_first_sample_is_stored():
    """K = 3 on [0, 1]: sample 0 at 0 fires rule 0 alone; the rest lie in [0.5, 1]: rules 1, 2."""
    x = np.concatenate([[0.0], np.linspace(0.6, 1.0, 30)])[:, None]
    rb = RuleBase.from_data(x, 3)
    np.testing.assert_array_equal(rb.rules, [0, 1, 2])


def test_a_rule_of_zero_strength_is_not_stored():
    """Samples exactly on the centres 0 and 1 of K = 3 fire rules 0 and 2, never the middle one."""
    rb = RuleBase.from_data(np.array([[0.0], [1.0], [0.0]]), 3)
    np.testing.assert_array_equal(rb.rules, [0, 2])


def test_the_grid_is_the_product_of_the_fired_cells():
    """2-D, K = (3, 2): samples inside the cell (0, 0) only, plus the corner (1, 1)."""
    x = np.array([[0.0, 0.0], [0.2, 0.3], [0.4, 0.7], [1.0, 1.0]])
    rb = RuleBase.from_data(x, (3, 2))
    # Flat index i * 2 + j: the cell (0, 0) has corners (0,0), (0,1), (1,0), (1,1); (2, 1) = 5.
    np.testing.assert_array_equal(rb.rules, [0, 1, 2, 3, 5])
