"""DiscreteStateSpace.from_continuous: which argument is wrong, by name."""

import numpy as np
import pytest

from pusupu.controllers import DiscreteStateSpace
from pusupu.errors import InputError

A, B, C, D = [[-1.0]], [[1.0]], [[2.0]], [[0.0]]


@pytest.mark.parametrize("name", ["A", "B", "C", "D"])
def test_a_bad_continuous_matrix_is_named(name):
    """NaN in one matrix, or a 1-D one: the error names that matrix."""
    mats = {"A": A, "B": B, "C": C, "D": D}
    nan = dict(mats, **{name: [[np.nan]]})
    with pytest.raises(InputError) as err:
        DiscreteStateSpace.from_continuous(*nan.values(), 1e-3)
    assert str(err.value) == f"state-space matrix {name} holds NaN or inf values"
    flat = dict(mats, **{name: [1.0]})
    with pytest.raises(InputError) as err:
        DiscreteStateSpace.from_continuous(*flat.values(), 1e-3)
    assert str(err.value) == f"state-space matrix {name} must be 2-D, got shape (1,)"


@pytest.mark.parametrize("dt", [0.0, -1e-3, np.inf, np.nan])
def test_the_sampling_period_must_be_finite_and_positive(dt):
    """A sampling period of 0, negative, inf or NaN is refused before sampling, naming dt."""
    with pytest.raises(InputError) as err:
        DiscreteStateSpace.from_continuous(A, B, C, D, dt)
    assert str(err.value) == f"sampling period dt must be finite and > 0 [s], got {dt}"
