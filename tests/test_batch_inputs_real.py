"""The shared batch check refuses complex data by name (kinematics and dynamics entry points).

A plain float conversion of a complex array keeps its real part with only NumPy's
ComplexWarning: a complex pose would be solved as the real pose, silently under default filters.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import pusupu
from pusupu.errors import InputError
from pusupu.validation import as_batch


def test_as_batch_refuses_complex_values_by_name():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="^" + re.escape("pose: complex values; expected real "
                                                             "numbers") + "$"):
            as_batch(np.ones(5) + 1j, 5, "pose")


@pytest.mark.parametrize("value", [[[1.0, 2.0], [3.0]], ["a", "b"], [object(), 1.0]])
def test_as_batch_names_data_that_are_not_numbers(value):
    with pytest.raises(InputError, match="^sliders: cannot convert to a float array \\("):
        as_batch(value, 2, "sliders")


def test_as_batch_keeps_real_numbers_of_any_kind_as_float64():
    arr, single = as_batch([1, 2, 3], 3, "x")
    assert single and arr.dtype == np.float64
    np.testing.assert_array_equal(arr, [[1.0, 2.0, 3.0]])


def test_kane_inverse_dynamics_refuses_a_complex_pose(robot):
    home = robot.home_pose
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="^pose: complex values"):
            pusupu.KaneModel(robot).inverse_dynamics(home + 0j, np.zeros(5), np.zeros(5))
