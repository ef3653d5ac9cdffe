"""What a DiscreteStateSpace stores: read-only float copies of consistent shapes, dt a float."""

import numpy as np
import pytest

from pusupu.controllers import DiscreteStateSpace
from pusupu.errors import InputError


def test_matrices_are_read_only_float_copies():
    """Lists and integer arrays are stored as read-only float64 copies.

    The caller's array stays writable, and writing into it does not change the model.
    """
    a = np.array([[0.5]])
    model = DiscreteStateSpace(a, [[1]], np.array([[2]]), [[0]], 1)
    for m in (model.a, model.b, model.c, model.d):
        assert isinstance(m, np.ndarray) and m.dtype == np.float64 and not m.flags.writeable
    assert a.flags.writeable
    a[0, 0] = 0.9
    assert model.a[0, 0] == 0.5
    assert type(model.dt) is float


def test_a_non_square_state_matrix_is_refused_whatever_the_others():
    """A (2, 3) with B, C, D of a 2-state model: the shapes in the message, and the rule."""
    with pytest.raises(InputError) as err:
        DiscreteStateSpace(np.zeros((2, 3)), np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)),
                           1e-3)
    assert str(err.value) == ("inconsistent state-space shapes: A (2, 3), B (2, 1), C (1, 2), "
                              "D (1, 1); expected A (n, n), B (n, m), C (p, n), D (p, m)")
